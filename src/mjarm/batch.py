"""Many closed-loop simulations of one model at once: ``mujoco.batch`` with the controller in numpy.

:class:`BatchData` makes a :class:`mujoco.batch.Batch` look like the ``MjData`` the controllers
read (``time`` a scalar, ``qpos``/``qvel``/``ctrl``/``act`` live ``(nsim, ...)`` arrays), so the
unchanged :class:`~mjarm.controllers.curve_following.CurveFollower`, its
:class:`~mjarm.controllers.curve_following.JointEncoders` and the drives run vectorised across the
simulations: one Python loop around ``Batch.step()``, the controller called once per physics step
before it (the same zero-order hold as :func:`mjarm.sim.simulate`).

:class:`RectangularBatch` is the rectangular arm of seed 000 (:mod:`mjarm.systems.rectangular`) as
such a batch: every simulation has its own :class:`~mjarm.params.ParamSet` (the motor constants
Kt, Kv, R, L, Bm, Jm, the masses, Km1-3, the commanded step) and its own payload, written into the
batch's per-simulation model fields.  The fields and their values mirror
:func:`mjarm.systems.rectangular.build_spec`; what MuJoCo's compiler makes of a ``<dcmotor>``
(checked against compiled models, ``tests/test_sweep_batch.py``) is

=====================  ===========================================================
``actuator_gainprm``   [0] = R [Ω], [1] = K = sqrt(Kt·Ke) [N·m/A] (SI)
``actuator_dynprm``    [0] = L/R [s] (the current's time constant)
``actuator_biasprm``   all zero
``actuator_armature``  Jm + TM·(r^p − r²) [kg·m²] (as-run extra; p = ``jm_r_power``)
``actuator_damping``   [0] = Bm [N·m·s/rad]
``actuator_ctrlrange`` ±Vsat·s, s = sqrt(Kt/Ke) (the drive's voltage scale)
``body_mass``          x_carriage m1 + mm, z_link m3 + mm, y_link m2, payload Load
``body_inertia``       payload 1e-9 (Load > 0) or 0
=====================  ===========================================================

followed by ``Batch.set_const()`` for the derived constants (``body_subtreemass``, ``dof_M0`` ...).
Every simulation of the batch is then bit-identical to :func:`mjarm.systems.rectangular.run` of its
parameters (a plain loop over one ``MjData``), which the tests check, metrics and critical loads
included.

A simulation that fails (state non-finite, a MuJoCo instability warning, a MuJoCo error) stops
alone, with the error :func:`mjarm.sim.simulate` would have raised for it; the others go on.
"""
from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
from mujoco.batch import Batch, SimulationError

from .actuators import DCMotorDrive, dcmotor_voltage_scale, positive_per_actuator
from .controllers.curve_following import CurveFollower, JointEncoders
from .errors import NonFiniteStateError, ParameterError, check_finite_number
from .moves import check_bracket, lower_end_message
from .params import ParamSet

_WARN = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS,
         mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADCTRL)
_WARN_IDX = np.array([int(w) for w in _WARN])


class BatchData:
    """The ``MjData`` face of a :class:`mujoco.batch.Batch` for controllers, drives and encoders.

    Attributes:
        qpos, qvel, act, ctrl: live views of the batch's state rows, shapes (nsim, nq), (nsim, nv),
            (nsim, na), (nsim, nu); a write is the simulation's state at its next step.
        time: the time [s] of simulation ``ref`` (a float; the simulations of a call share it).
    """

    def __init__(self, batch: Batch, *, ref: int = 0):
        self.batch = batch
        self.nsim = batch.nsim
        self.qpos = batch.bind("qpos")
        self.qvel = batch.bind("qvel")
        self.act = batch.bind("act")
        self.ctrl = batch.bind("ctrl")
        self._time = batch.bind("time")
        self.ref = int(ref)

    @property
    def time(self) -> float:
        return float(self._time[self.ref])


class BatchDCMotorDrive(DCMotorDrive):
    """:class:`~mjarm.actuators.DCMotorDrive` with a per-simulation voltage scale s = sqrt(Kt/Ke).

    Args:
        voltage_scale: shape (nsim, n) (or broadcastable to it).
    """

    def __init__(self, model: mujoco.MjModel, names, voltage_scale, *, nsim: int):
        super().__init__(model, names, 1.0)
        self.scale = positive_per_actuator("voltage_scale", voltage_scale, (nsim, len(self.ids)))
        self.inv_scale = 1.0 / self.scale


class _Warning:
    __slots__ = ("number", "lastinfo")

    def __init__(self, number, lastinfo):
        self.number, self.lastinfo = int(number), int(lastinfo)


class _OneSim:
    """Simulation ``i`` of a batch as the few MjData attributes :func:`mjarm.sim.check_state` reads."""

    def __init__(self, data: "BatchData", i: int):
        self.qpos, self.qvel, self.act, self.ctrl = (getattr(data, n)[i] for n in ("qpos", "qvel", "act", "ctrl"))
        self.time = float(data._time[i])
        self.warning = _WarningTable(data.batch.warning[i])


class _WarningTable:
    def __init__(self, w):
        self._w = w

    def __getitem__(self, k):
        k = int(k)
        return _Warning(self._w[k, 1], self._w[k, 0])


def step_batch(batch: Batch, ids, data: BatchData, system: str) -> dict | None:
    """``batch.step(ids)``; the simulations MuJoCo stopped with an error as ``{sim: message}`` (None: none)."""
    try:
        batch.step(ids)
    except SimulationError as exc:
        return {int(i): f"{system}: MuJoCo error at t = {float(data._time[i]):.6g} s: {batch.error(int(i))}"
                for i in exc.ids}
    return None


def check_state(data: BatchData, warn0: np.ndarray, rows: np.ndarray, system: str, t_now: float,
                t_prev: float) -> dict[int, str]:
    """Failures among simulations ``rows``, with the message :func:`mjarm.sim.simulate` gives.

    The whole batch is screened with array tests (non-finite ``qpos``, ``qvel``, ``act``, ``ctrl``;
    MuJoCo's BADQACC, BADQPOS, BADQVEL, BADCTRL counters above ``warn0``, shape (nsim, 4)); each
    flagged simulation is then judged by :func:`mjarm.sim.check_state` itself, so the messages are
    simulate's, word for word (``t_now``: the time by step count; ``t_prev``: the previous check's).

    Returns:
        ``{sim: message of the NonFiniteStateError}`` (empty when all are healthy).
    """
    from . import sim
    out: dict[int, str] = {}
    if rows.size == 0:
        return out
    # whole-array tests (no fancy-index copies), then restricted to the rows asked about
    bad_rows = np.zeros(data.nsim, bool)
    for name in ("qpos", "qvel", "act", "ctrl"):
        arr = getattr(data, name)
        if arr.shape[-1]:
            bad_rows |= ~np.isfinite(arr).all(axis=1)
    warn = data.batch.warning[:, _WARN_IDX, 1]
    bad_rows |= (warn > warn0).any(axis=1)
    if not bad_rows.any():
        return out
    sel = np.zeros(data.nsim, bool)
    sel[rows] = True
    bad_rows &= sel
    for i in np.flatnonzero(bad_rows):
        try:
            sim.check_state(system, None, _OneSim(data, int(i)), [int(x) for x in warn0[i]], t_now, t_prev)
            msg = f"{system}: flagged at t = {t_now:.6g} s but passed simulate's checks"  # pragma: no cover
        except NonFiniteStateError as exc:
            msg = str(exc)
        out[int(i)] = msg
    return out


# ----------------------------------------------------------------------------------------------
# The rectangular arm
# ----------------------------------------------------------------------------------------------
#: ParamSet names a simulation of a :class:`RectangularBatch` may vary (model fields, Km0, command).
RECT_BATCHABLE = ("Kt", "Kv", "R", "L", "Bm", "Jm", "m1", "m2", "m3", "mm", "Km1", "Km2", "Km3", "RX", "RY", "RZ")


def _setup_arm_batch(obj, S, params: list[ParamSet], batchable, *, gravity: bool, timestep, nthread: int,
                     skip_unused: bool) -> None:
    """The common set-up of a seed-000 arm's batch (system module ``S``): check that ``params`` differ
    only in ``batchable``, build the model at the step ``timestep`` (a divisor of T; default the
    system's), optionally skip the collision and sensor stages, make the Batch, the encoders, the
    per-simulation dcmotor voltage scales and the initial model gains Km0."""
    if not params:
        raise ParameterError("params", params, "at least one ParamSet")
    p0 = params[0]
    for i, p in enumerate(params[1:], 1):
        for k, (a, b) in p.differences(p0).items():
            if k not in batchable:
                raise ParameterError(f"params[{i}].{k}", a, f"the batch's common value {b} "
                                     f"(a batch may vary only {', '.join(batchable)})")
    obj.params = list(params)
    obj.nsim = len(params)
    obj.gravity = bool(gravity)
    obj.h = S.MUJOCO_TIMESTEP if timestep is None else float(timestep)
    ratio = p0.v("T") / obj.h
    if abs(ratio - round(ratio)) > 1e-6:
        raise ParameterError("timestep", timestep, f"a divisor of the sampling interval T = {p0.v('T')} s")
    obj.arm = S.build(p0, load=0.0, gravity=gravity, timestep=obj.h)
    obj.model = m = obj.arm.model
    if skip_unused:
        # no geom can collide (all contype = conaffinity = 0) and no sensor is read: skipping
        # collision detection and the sensor stages changes no state (tests: bit-identical to run())
        if np.any(m.geom_contype) or np.any(m.geom_conaffinity):
            raise ParameterError("skip_unused", skip_unused, "False for a model with collidable geoms")
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_SENSOR)
    obj.batch = Batch(m, obj.nsim, nthread)
    obj.data = BatchData(obj.batch)
    obj._home = m.key("home").id
    obj.enc = JointEncoders(m, S.ACTUATORS)
    scale = np.array([[dcmotor_voltage_scale(p.si("Kt"), p.si("Kv"))] * 3 for p in params])
    obj.drive = BatchDCMotorDrive(m, S.ACTUATORS, scale, nsim=obj.nsim)
    obj.km0 = np.array([[p.v("Km1"), p.v("Km2"), p.v("Km3")] for p in params])


@dataclasses.dataclass
class MoveResult:
    """Per-simulation outcome of one batched move (thesis units, axis order x, y, z).

    Arrays have a leading dimension nsim; rows of simulations not run are nan.
    ``failed`` maps a simulation to its error message; ``steps`` counts its physics steps.
    """

    move_time_s: np.ndarray          # (nsim,)
    axis_move_time_s: np.ndarray     # (nsim, 3)
    settle_time_s: np.ndarray        # (nsim, 3)
    overshoot: np.ndarray            # (nsim, 3) [in], running max (exact unless stopped early)
    steady_state_error: np.ndarray   # (nsim, 3) [in]
    stopped_early: np.ndarray        # (nsim,) bool: stopped when the overshoot criterion was exceeded
    steps: np.ndarray                # (nsim,) int
    failed: dict
    stopped_settled: np.ndarray | None = None        # (nsim,) bool: stopped by the settled test
    settled_at: np.ndarray | None = None             # (nsim,) [s] first time the settled test held (nan: never)
    overshoot_after_settled: np.ndarray | None = None  # (nsim,) [in] largest overshoot from then on (verify)


class RectangularBatch:
    """``nsim`` rectangular arms (seed 000) stepped together, each with its own parameters.

    Args:
        params: one :class:`ParamSet` per simulation; they may differ only in
            :data:`RECT_BATCHABLE` (anything else would change the controller's scalars or the
            model's structure: ParameterError).
        gravity: App. E/F gravity on z (one value for the batch).
        timestep: physics step [s] (default the system's :data:`~mjarm.systems.rectangular.MUJOCO_TIMESTEP`).
        nthread: MuJoCo batch threads (1: the calling thread only).
        skip_unused: disable MuJoCo's collision and sensor stages (the arm has no collidable geom
            and the run reads no sensor; ~30 % of a step here).  The results do not change.
    """

    SYSTEM = "rectangular"

    def __init__(self, params: list[ParamSet], *, gravity: bool = False, timestep: float | None = None,
                 nthread: int = 1, skip_unused: bool = True):
        from .systems import rectangular as R
        self.R = R
        _setup_arm_batch(self, R, params, RECT_BATCHABLE, gravity=gravity, timestep=timestep, nthread=nthread,
                         skip_unused=skip_unused)
        p0, m = self.params[0], self.model
        self._bid = {n: m.body(n).id for n in ("x_carriage", "z_link", "y_link", "payload")}
        self.r_in = p0.v("r")
        self.targets_rad = np.array([[p.v("RX"), p.v("RY"), p.v("RZ")] for p in params]) / self.r_in
        self.loads = np.zeros(self.nsim)
        self._write_motor_fields()
        self.set_loads(np.zeros(self.nsim))
        self.sim_steps = np.zeros(self.nsim, np.int64)   # physics steps run per simulation, cumulative

    # -- per-simulation model fields ----------------------------------------------------------
    def _write_motor_fields(self) -> None:
        b, R, MASS = self.batch, self.R, self.R.MASS
        gain, dyn = b.expand("actuator_gainprm"), b.expand("actuator_dynprm")
        damp, crange = b.expand("actuator_damping"), b.expand("actuator_ctrlrange")
        mass = b.expand("body_mass")
        ids = self.drive.ids
        for i, p in enumerate(self.params):
            kt, kv, res = p.si("Kt"), p.si("Kv"), p.si("R")
            gain[i, ids, 0] = res
            gain[i, ids, 1] = math.sqrt(kt * kv)          # MuJoCo's K = sqrt(Kt·Ke)
            dyn[i, ids, 0] = p.si("L") / res               # time constant L/R
            damp[i, ids] = p.si("Bm")
            vmax = p.v("Vsat") * dcmotor_voltage_scale(kt, kv)
            crange[i, ids, 0] = -vmax
            crange[i, ids, 1] = vmax
            m1, m2, m3, mm = (p.v(k) for k in ("m1", "m2", "m3", "mm"))
            mass[i, self._bid["x_carriage"]] = (m1 + mm) * MASS
            mass[i, self._bid["z_link"]] = (m3 + mm) * MASS
            mass[i, self._bid["y_link"]] = m2 * MASS
        del R

    def set_loads(self, loads, ids=None) -> None:
        """Payload [oz·s²/in] of simulations ``ids`` (all by default): mass, inertia, rotor extra."""
        b, R = self.batch, self.R
        ids = np.arange(self.nsim) if ids is None else np.asarray(ids)
        loads = np.broadcast_to(np.asarray(loads, float), ids.shape)
        mass, inertia, arm = b.expand("body_mass"), b.expand("body_inertia"), b.expand("actuator_armature")
        pid = self._bid["payload"]
        for i, load in zip(ids, loads):
            load = check_finite_number("load", load, lo=0.0, hi=R.LOAD_MAX)
            mass[i, pid] = load * R.MASS
            inertia[i, pid] = 1e-9 if load > 0 else 0.0
            arm[i, self.drive.ids] = R._armature_si(self.params[i], load)
            self.loads[i] = load
        b.set_const(None if len(ids) == self.nsim else np.ascontiguousarray(ids, np.int32))

    # -- one batched move ---------------------------------------------------------------------
    def run_moves(self, *, duration: float = 0.08, ids=None, stop_overshoot: float | None = None,
                  record_every: int | None = None, stop_settled=None, verify_settled: bool = False) -> MoveResult:
        """Reset simulations ``ids`` to ``home`` and run the unit-step move of each, in parallel.

        The metrics are those of :func:`mjarm.systems.rectangular.metrics` on
        :func:`~mjarm.systems.rectangular.run`'s record (every 50 µs, from t = 0), computed on the
        fly: the same samples, the same arithmetic.  ``stop_overshoot``: a simulation stops as soon
        as its largest overshoot exceeds this [in] (its other metrics are then incomplete).
        ``stop_settled``: (nsim,) speeds v_s [in/s] (nan: never): a simulation also stops at the first
        sample where every axis is within the move band (|error| ≤ 1e-4 in) and moves slower than
        v_s (see :meth:`settled_speeds`; with ``stop_overshoot``, its overshoot verdict is then
        final).  ``verify_settled``: do not stop there, run on and record in ``settled_at`` the first
        such time and in ``overshoot_after_settled`` the largest overshoot from then on.
        """
        R, m, b, bd = self.R, self.model, self.batch, self.data
        n = self.nsim
        rows = np.arange(n) if ids is None else np.asarray(ids, np.int64)
        nan3 = np.full((n, 3), np.nan)
        res = MoveResult(np.full(n, np.nan), nan3.copy(), nan3.copy(), nan3.copy(), nan3.copy(),
                         np.zeros(n, bool), np.zeros(n, np.int64), {})
        if rows.size == 0:
            return res
        h = self.h
        duration = check_finite_number("duration", duration, lo=R.DURATION_RANGE_S[0], hi=R.DURATION_RANGE_S[1])
        nsteps = int(round(duration / h))
        if record_every is None:
            record_every = max(1, int(round(5e-5 / h)))
        rows32 = np.ascontiguousarray(rows, np.int32)
        b.reset(None if rows.size == n else rows32, keyframe=self._home, stage=mujoco.mjtStage.mjSTAGE_NONE)
        active = np.zeros(n, bool)
        active[rows] = True
        warn0 = b.warning[:, _WARN_IDX, 1].copy()
        bd.ref = int(rows[0])
        p0 = self.params[0]
        ctl = CurveFollower(self.drive, self.enc, km0=self.km0, command=self.targets_rad, vsat=p0.v("Vsat"),
                            k1=p0.v("K1"), k2=p0.v("K2"), k=p0.v("K"), t_sample=p0.v("T"))
        r_in = self.r_in
        # the recorder's sample times: t advances by h per step (mj_step: time += timestep)
        t_last = 0.0
        for _ in range(nsteps // record_every * record_every):
            t_last += h
        t_tail = t_last - 0.010
        # metric state, (n, 3)
        with np.errstate(invalid="ignore", over="ignore"):
            ctl.reset(m, bd)
            r_final = ctl.rth * r_in
            start = self.enc.angle(bd) * r_in
        step_in = r_final - start
        direction = np.where(step_in >= 0, 1.0, -1.0)
        band_settle = R.SETTLE_FRACTION * np.maximum(np.abs(step_in), 1e-12)
        t0 = float(bd._time[rows[0]])
        t_start = t_prev = t0
        exit_move = np.full((n, 3), t0)
        exit_settle = np.full((n, 3), t0)
        out_move = np.zeros((n, 3), bool)
        out_settle = np.zeros((n, 3), bool)
        over = np.full((n, 3), -np.inf)
        sse = np.zeros((n, 3))
        steps = np.zeros(n, np.int64)
        step_ids = None if rows.size == n else rows32
        err = np.empty((n, 3))
        aerr = np.empty((n, 3))
        res.stopped_settled = np.zeros(n, bool)
        res.settled_at = np.full(n, np.nan)
        res.overshoot_after_settled = np.full(n, -np.inf)
        vs = None if stop_settled is None else np.broadcast_to(np.asarray(stop_settled, float), (n,))[:, None]
        fired = np.zeros(n, bool)

        def deactivate(which):
            nonlocal step_ids
            active[which] = False
            live = np.flatnonzero(active)
            if live.size:
                bd.ref = int(live[0])
            step_ids = None if live.size == n else np.ascontiguousarray(live, np.int32)

        with np.errstate(invalid="ignore", over="ignore"):
            for k in range(nsteps + 1):
                if k % record_every == 0:
                    t = bd.time
                    t_now = t_start + k * h          # simulate()'s time by step count
                    cr = self.enc.angle(bd)
                    cr *= r_in
                    np.subtract(r_final, cr, out=err)
                    np.abs(err, out=aerr)
                    # last exit from a band: the first sample after the last excursion
                    np.copyto(exit_move, t, where=out_move)
                    np.copyto(exit_settle, t, where=out_settle)
                    np.greater(aerr, R.MOVE_BAND_IN, out=out_move)
                    np.greater(aerr, band_settle, out=out_settle)
                    cr -= r_final
                    cr *= direction
                    np.maximum(over, cr, out=over)
                    if t >= t_tail:             # metrics(): tail = t >= t[-1] − 10 ms
                        np.maximum(sse, aerr, out=sse)
                    live = np.flatnonzero(active)
                    bad = check_state(bd, warn0, live, self.SYSTEM, t_now, t_prev)
                    t_prev = t_now
                    if bad:
                        res.failed.update(bad)
                        deactivate(list(bad))
                    if stop_overshoot is not None:
                        hit = active & (over.max(axis=1) > stop_overshoot)
                        if hit.any():
                            res.stopped_early |= hit
                            deactivate(hit)
                    if vs is not None:
                        if fired.any():
                            np.maximum(res.overshoot_after_settled, cr.max(axis=1), out=res.overshoot_after_settled,
                                       where=fired & active)
                        rate = self.enc.rate(bd)
                        rate *= r_in
                        np.abs(rate, out=rate)
                        calm = active & ~fired & (aerr <= R.MOVE_BAND_IN).all(axis=1) & (rate <= vs).all(axis=1)
                        if calm.any():
                            fired |= calm
                            res.settled_at[calm] = t - t0
                            np.maximum(res.overshoot_after_settled, cr.max(axis=1), out=res.overshoot_after_settled,
                                       where=calm)
                            if not verify_settled:
                                res.stopped_settled |= calm
                                deactivate(calm)
                    if not active.any():
                        break
                if k == nsteps:
                    break
                ctl(m, bd)
                bad = step_batch(b, step_ids, bd, self.SYSTEM)
                if bad:
                    res.failed.update(bad)
                    deactivate(list(bad))
                steps += active                      # no temporary (bool adds as 0/1)
            if nsteps % record_every and active.any():       # simulate()'s check after the loop
                bad = check_state(bd, warn0, np.flatnonzero(active), self.SYSTEM, t_start + nsteps * h, t_prev)
                if bad:
                    res.failed.update(bad)
                    deactivate(list(bad))
        self.sim_steps += steps
        done = np.zeros(n, bool)
        done[rows] = True
        ok = done.copy()
        ok[list(res.failed)] = False
        # a band still exceeded at the last sample: never held (nan), as metrics()'s _last_exit
        mv_axes = np.where(out_move, np.nan, exit_move) - t0
        st_axes = np.where(out_settle, np.nan, exit_settle) - t0
        res.axis_move_time_s[ok] = mv_axes[ok]
        res.move_time_s[ok] = np.max(mv_axes[ok], axis=1) if ok.any() else res.move_time_s[ok]
        res.settle_time_s[ok] = st_axes[ok]
        res.overshoot[ok] = over[ok]
        res.steady_state_error[ok] = sse[ok]
        res.steps[:] = steps
        return res

    # -- the critical load, each simulation with its own bracket -------------------------------
    def settled_speeds(self, loads, ids) -> np.ndarray:
        """Per simulation ``ids`` at payload ``loads``: the speed v_s [in/s] below which an arm inside
        the move band (|e| ≤ e_s = 1e-4 in) cannot overshoot by more than half the criterion.

        An axis at |e| ≤ e_s moving outward at v ≤ v_s keeps going for at most τ = T + L/R (the
        controller sees the motor at its next sample, then drives full reverse voltage, the current
        follows with the time constant L/R), then brakes at no less than a = (Kt·Vsat/R − TL)/J
        (full reverse voltage; the back-emf and Bm only help; TL the gravity load on z; J the
        axis's total inertia at this payload, :func:`~mjarm.systems.rectangular.effective_inertia`):
        its excursion is at most e_s + v·τ + v²/(2a).  v_s solves e_s + v_s·τ + v_s²/(2a) = crit/2
        on the slowest-braking axis.
        """
        R = self.R
        crit, e_s = R.OVERSHOOT_CRITERION_IN, R.MOVE_BAND_IN
        out = np.empty(len(ids))
        for k, (i, load) in enumerate(zip(ids, loads)):
            p = self.params[i]
            r = p.v("r")
            torque = p.v("Kt") * p.v("Vsat") / p.v("R")                     # oz·in
            tl = np.zeros(3)
            if self.gravity:
                tl[2] = (p.v("m2") + p.v("m3") + p.v("mm") + float(load)) * p.v("g") * r
            a = (torque - tl) / R.effective_inertia(p, float(load)) * r      # in/s²
            tau = p.v("T") + p.si("L") / p.si("R")
            b = 0.5 * crit - e_s
            v = np.where(a > 0, a * (-tau + np.sqrt(tau * tau + 2.0 * b / np.maximum(a, 1e-300))), 0.0)
            out[k] = float(v.min())
        return out

    def critical_load(self, *, lo: float = 0.0, hi: float = 2.0, tol: float = 0.005,
                      duration: float = 0.12, search: str = "bisection", settle_stop: bool = False,
                      pilot: int | None = None) -> dict:
        """Bisection of :func:`mjarm.systems.rectangular.critical_load` (``probes=1``), vectorised.

        ``search="bisection"``: every simulation bisects its own bracket [lo_i, hi_i]; a round runs,
        in one batch, the midpoint probe of every simulation whose bracket is still wider than
        ``tol``.  ``search="predicted"``: the same bisection's grid searched from a predicted
        critical load (:func:`predicted_threshold_search`: a linear fit on the closed-form
        :func:`~mjarm.systems.rectangular.critical_load_analytic` over a pilot of ``pilot``
        simulations searched in full), 2 probes per simulation when the prediction's cell is right;
        the identical brackets and values if overshooting is monotone in the payload.
        A probe overshoots when any axis overshoots by more than
        :data:`~mjarm.systems.rectangular.OVERSHOOT_CRITERION_IN`; it stops as soon as it does, and
        with ``settle_stop`` also as soon as the arm has settled (:meth:`settled_speeds`).

        Returns:
            ``{"critical_load": (nsim,) (nan: no overshoot up to hi, or failed), "bracket": (nsim, 2),
            "evaluations": (nsim,), "failed": {sim: error}}``.
        """
        R = self.R
        n = self.nsim
        crit = R.OVERSHOOT_CRITERION_IN
        if search not in ("bisection", "predicted"):
            raise ParameterError("search", search, "'bisection' or 'predicted'")

        def probe(ids, x):
            ids = np.asarray(ids)
            self.set_loads(x, ids)
            vs = None
            if settle_stop:
                vs = np.full(n, np.nan)
                vs[ids] = self.settled_speeds(x, ids)
            mv = self.run_moves(duration=duration, ids=ids, stop_overshoot=crit, stop_settled=vs)
            return mv.overshoot[ids].max(axis=1) > crit, mv.failed

        if search == "bisection":
            res = ksection_search(probe, n, lo=lo, hi=hi, tol=tol, probes=1)
        else:
            feats = np.array([[1.0, float(np.min(R.critical_load_analytic(p, gravity=self.gravity)))]
                              for p in self.params])
            res = predicted_threshold_search(probe, n, feats, lo=lo, hi=hi, tol=tol, probes=1, pilot=pilot)
        return _search_result(res, n)


def _search_result(res: dict, n: int) -> dict:
    """The critical-load dict (as :meth:`RectangularBatch.critical_load`) of a search result."""
    value = np.full(n, np.nan)
    for i in range(n):
        if res["fails_at_hi"][i] and i not in res["failed"]:
            value[i] = round(0.5 * (res["lo"][i] + res["hi"][i]), 4)
    return {"critical_load": value, "bracket": np.stack([res["lo"], res["hi"]], axis=1),
            "evaluations": res["evaluations"], "failed": res["failed"]}


def check_lower_end(probe, res: dict, lo: float) -> dict:
    """A search assumes its lower end ``lo`` does not fail (true for lo = 0, the unloaded arm, which is
    never probed).  For lo > 0, every simulation whose bracket still ends at ``lo`` (no probe above
    it passed) has ``lo`` probed; one that fails there becomes a failure with
    :func:`lower_end_message` instead of a value just above ``lo``.  ``res`` is a search result
    (:func:`ksection_search`), updated in place; lo = 0 leaves it untouched."""
    if not lo > 0:
        return res
    sus = np.flatnonzero(res["fails_at_hi"] & (res["lo"] == lo))      # failed rows: fails_at_hi False
    if sus.size == 0:
        return res
    o, f = probe(sus, np.full(sus.size, float(lo)))
    res["evaluations"][sus] += 1
    for i in f:
        res["failed"].setdefault(i, f[i])
    for i, bad in zip(sus, o):
        if bad:
            res["failed"].setdefault(int(i), lower_end_message(lo))
    for i in set(f) | {int(i) for i, bad in zip(sus, o) if bad}:      # only the rows failed here
        res["lo"][i] = res["hi"][i] = np.nan
        res["fails_at_hi"][i] = False
    return res


# ----------------------------------------------------------------------------------------------
# Threshold searches, batched: the full k-section and the predicted-bracket search on its grid
# ----------------------------------------------------------------------------------------------
def search_grid(lo: float, hi: float, tol: float, probes: int = 1) -> np.ndarray:
    """Every point :func:`mjarm.moves.threshold_search` (``probes`` per round) can end a bracket on.

    The k-section of [lo, hi] to ``tol`` is a tree: a node [a, b] wider than ``tol`` has the
    children cut at ``np.linspace(a, b, probes + 2)`` (the search's own arithmetic, so the same
    floats), a node no wider is a leaf.  The search always ends on one leaf; the leaves tile
    [lo, hi] and neighbours share their end point (the same float, inherited from a common
    ancestor).  Returns the sorted leaf end points g_0 = lo < g_1 < ... < g_M = hi.
    """
    pts = [float(lo)]

    def node(a, b):
        if b - a > tol:
            xs = [float(x) for x in np.linspace(a, b, probes + 2)[1:-1]]
            edges = [a] + xs + [b]
            for u, v in zip(edges[:-1], edges[1:]):
                node(u, v)
        else:
            pts.append(b)

    node(float(lo), float(hi))
    g = np.array(pts)
    if not np.all(np.diff(g) > 0):      # pragma: no cover -- the linspace cuts are increasing
        raise ValueError("search grid not strictly increasing")
    return g


def ksection_search(probe, n: int, *, lo: float, hi: float, tol: float, probes: int = 1, ids=None) -> dict:
    """:func:`mjarm.moves.threshold_search` for ``n`` simulations at once, each its own bracket.

    ``probe(ids, x) -> (fails (len(ids),) bool, failed {sim: message})`` runs simulations ``ids``
    at the values ``x`` in one batch.  A round probes the ``probes`` cut points of every open
    bracket in order, one batch per cut; a simulation whose first cut already fails skips its later
    cuts (threshold_search evaluates them but discards them: the same bracket, fewer runs).
    Returns ``{"lo", "hi", "fails_at_hi", "evaluations", "failed"}`` arrays of length n (entries
    outside ``ids`` untouched: lo = hi = nan).
    """
    lo, hi, tol, probes = check_bracket(lo, hi, tol, probes)
    ids = np.arange(n) if ids is None else np.asarray(ids, np.int64)
    lo_a, hi_a = np.full(n, np.nan), np.full(n, np.nan)
    lo_a[ids], hi_a[ids] = float(lo), float(hi)
    nev = np.zeros(n, np.int64)
    failed: dict[int, str] = {}
    ok = np.zeros(n, bool)
    ok[ids] = True
    fails_hi = np.zeros(n, bool)
    o, f = probe(ids, hi_a[ids])
    nev[ids] += 1
    failed.update(f)
    ok[list(failed)] = False
    fails_hi[ids] = o
    todo = ok & fails_hi & (hi_a - lo_a > tol)
    while todo.any():
        rid = np.flatnonzero(todo)
        cuts = np.linspace(lo_a[rid], hi_a[rid], probes + 2)[1:-1]      # (probes, len(rid))
        open_ = np.ones(rid.size, bool)
        for c in cuts:
            sub = rid[open_]
            if sub.size == 0:
                break
            o, f = probe(sub, c[open_])
            nev[sub] += 1
            for i in f:
                failed.setdefault(i, f[i])
            x = c[open_]
            hi_a[sub] = np.where(o, x, hi_a[sub])
            lo_a[sub] = np.where(o, lo_a[sub], x)
            still = np.zeros(rid.size, bool)
            still[np.flatnonzero(open_)[~o]] = True
            open_ = still
        ok[list(failed)] = False
        todo = ok & fails_hi & (hi_a - lo_a > tol)
    none = ok & ~fails_hi
    lo_a[none] = hi_a[none]              # no failure up to hi: threshold_search's (hi, hi)
    for i in failed:
        lo_a[i] = hi_a[i] = np.nan
    return check_lower_end(probe, {"lo": lo_a, "hi": hi_a, "fails_at_hi": fails_hi & ok, "evaluations": nev,
                                   "failed": failed}, float(lo))


def grid_search(probe, n: int, grid: np.ndarray, predicted, *, ids=None) -> dict:
    """The threshold search of :func:`ksection_search` done on its grid from a predicted value.

    **Assumption: the predicate is monotone in x** (fails at x ⇒ fails at every x' > x on the
    grid; for the critical load: a payload that overshoots makes every heavier one overshoot).
    Then the k-section's final bracket is the unique pair of neighbouring grid points (g_j, g_j+1)
    with the predicate false at g_j (or j = 0: lo is never probed) and true at g_j+1, and *any*
    search that finds that pair returns the identical bracket, hence the identical value.

    Per simulation: the grid cell holding the prediction [g_j, g_j+1] is verified by probing its
    two ends (g_j+1 must fail, g_j must not); a verification that fails moves the cell one step
    (then again one, then 2, 4, ... grid steps: galloping) in the direction it shows, until a passing and a failing
    point bracket the answer, which is then bisected on the grid.  A prediction of nan runs the
    plain search on the grid (hi first, then bisection).  Reaching hi without a failure: no
    threshold (as the k-section's check at hi).  Cost: 2 runs when the prediction's cell is right.

    Returns the same dict as :func:`ksection_search`.
    """
    ids = np.arange(n) if ids is None else np.asarray(ids, np.int64)
    g = np.asarray(grid, float)
    M = g.size - 1
    pred = np.broadcast_to(np.asarray(predicted, float), (n,))
    L = np.zeros(n, np.int64)            # largest index known not to fail (0: lo, by convention)
    H = np.full(n, M, np.int64)          # smallest index known to fail (valid when h_known)
    h_known = np.zeros(n, bool)
    l_probed = np.zeros(n, bool)
    step = np.zeros(n, np.int64)         # gallop probes made so far
    nev = np.zeros(n, np.int64)
    failed: dict[int, str] = {}
    active = np.zeros(n, bool)
    active[ids] = True
    q = np.full(n, M, np.int64)
    with np.errstate(invalid="ignore"):
        j = np.clip(np.searchsorted(g, pred, side="right") - 1, 0, M - 1)
    has_pred = np.isfinite(pred)
    q[has_pred] = j[has_pred] + 1
    no_thr = np.zeros(n, bool)
    while active.any():
        rid = np.flatnonzero(active)
        o, f = probe(rid, g[q[rid]])
        nev[rid] += 1
        for i in f:
            failed.setdefault(i, f[i])
        qq = q[rid]
        H[rid] = np.where(o, qq, H[rid])
        h_known[rid] |= o
        L[rid] = np.where(o, L[rid], qq)
        l_probed[rid] |= ~o
        # next probe of each simulation still open
        for i in rid:
            if i in failed:
                active[i] = False
                continue
            if h_known[i]:
                if H[i] - L[i] <= 1:
                    active[i] = False
                elif not l_probed[i] and has_pred[i] and H[i] - _gallop(step[i]) > 0:
                    q[i] = H[i] - _gallop(step[i])     # gallop down towards a passing point
                    step[i] += 1
                else:
                    q[i] = (L[i] + H[i]) // 2      # bisect on the grid
            else:
                if L[i] >= M:
                    active[i] = False              # no failure up to hi
                    no_thr[i] = True
                elif has_pred[i]:
                    q[i] = min(M, L[i] + _gallop(step[i]))  # gallop up towards a failing point
                    step[i] += 1
                else:                              # pragma: no cover -- nan prediction probes M first
                    q[i] = M
    lo_a, hi_a = np.full(n, np.nan), np.full(n, np.nan)
    lo_a[ids], hi_a[ids] = g[L[ids]], g[H[ids]]
    fails_hi = np.zeros(n, bool)
    fails_hi[ids] = h_known[ids]
    lo_a[no_thr] = hi_a[no_thr] = g[M]
    for i in failed:
        lo_a[i] = hi_a[i] = np.nan
        fails_hi[i] = False
    return check_lower_end(probe, {"lo": lo_a, "hi": hi_a, "fails_at_hi": fails_hi, "evaluations": nev,
                                   "failed": failed}, float(g[0]))


def _gallop(k: int) -> int:
    """Grid steps of the k-th gallop probe: 1, 1, 2, 4, 8, ... (the first is the predicted cell's
    other end, the second the neighbouring cell's, then doubling)."""
    return 1 if k < 2 else 1 << (k - 1)


def fit_predictor(features: np.ndarray, values: np.ndarray):
    """Least-squares linear predictor ``features @ coef`` fitted on the finite ``values``
    (``features``: (m, k), a column of ones included by the caller).  None if underdetermined."""
    ok = np.isfinite(values) & np.all(np.isfinite(features), axis=1)
    if ok.sum() < features.shape[1] + 1:
        return None
    coef, *_ = np.linalg.lstsq(features[ok], values[ok], rcond=None)
    return coef


def predicted_threshold_search(probe, n: int, features: np.ndarray, *, lo: float, hi: float, tol: float,
                               probes: int = 1, pilot: int | None = None) -> dict:
    """:func:`grid_search` with a prediction fitted on a pilot: the first ``pilot`` simulations are
    searched without prediction, a linear model of their results on ``features`` (n, k) predicts
    the others.  The returned brackets equal :func:`ksection_search`'s under the monotonicity
    assumption whatever the prediction (it only changes the number of runs)."""
    lo, hi, tol, probes = check_bracket(lo, hi, tol, probes)
    g = search_grid(lo, hi, tol, probes)
    features = np.asarray(features, float)
    k = features.shape[1]
    pilot = min(n, max(8, 3 * k) if pilot is None else int(pilot))
    first = grid_search(probe, n, g, np.nan, ids=np.arange(pilot))
    out = first
    if pilot < n:
        val = np.where(first["fails_at_hi"], 0.5 * (first["lo"] + first["hi"]), np.nan)[:pilot]
        coef = fit_predictor(features[:pilot], val)
        pred = np.full(n, np.nan) if coef is None else features @ coef
        rest = np.arange(pilot, n)
        second = grid_search(probe, n, g, pred, ids=rest)
        for key in ("lo", "hi", "evaluations"):
            out[key][rest] = second[key][rest]
        out["fails_at_hi"][rest] = second["fails_at_hi"][rest]
        out["failed"].update(second["failed"])
    out["grid_points"] = g.size
    return out


# ----------------------------------------------------------------------------------------------
# The revolute arm
# ----------------------------------------------------------------------------------------------
#: ParamSet names a simulation of a :class:`RevoluteBatch` may vary (model fields, Km0, command).
REV_BATCHABLE = ("Kt", "Kv", "R", "L", "Bm", "Jm", "m1", "m2", "m3", "Km1", "Km2", "Km3", "REF1", "REF2", "REF3")


@dataclasses.dataclass
class RevoluteMoves:
    """Per-simulation outcome of one batched revolute move.

    ``metrics``: for every finished, unfailed simulation run to the end, the dict of
    :func:`mjarm.systems.revolute.metrics` on its record (None otherwise); ``overshoot``: (nsim, 3)
    running max [rad] (exact unless stopped early); ``failed``, ``steps`` as :class:`MoveResult`.
    """

    metrics: list
    overshoot: np.ndarray
    stopped_early: np.ndarray
    steps: np.ndarray
    failed: dict


class RevoluteBatch:
    """``nsim`` revolute arms (seed 000, :mod:`mjarm.systems.revolute`) stepped together.

    The same pattern as :class:`RectangularBatch`: one ``mujoco.batch.Batch`` of the model
    :func:`~mjarm.systems.revolute.build` compiles for ``params[0]``, each simulation's own motor
    constants, masses and payload written into its per-simulation fields (what MuJoCo's compiler
    makes of them, checked against compiled models in ``tests/test_sweep_revolute.py``):

    =====================  ===========================================================
    ``actuator_gainprm``   [0] = R, [1] = sqrt(Kt·Ke) (SI)
    ``actuator_dynprm``    [0] = L/R
    ``actuator_armature``  Jm (direct drive, gear 1)
    ``actuator_damping``   [0] = Bm
    ``actuator_ctrlrange`` ±Vsat·sqrt(Kt/Ke)
    ``body_mass``          link1 m1, link2 m2, link3 m3, payload Load (point masses; inertias fixed)
    =====================  ===========================================================

    then ``Batch.set_const()``.  The unchanged :class:`CurveFollower` runs vectorised across the
    simulations (JOINT3's step at t = 0: ``delay3`` is not batched; the delay map uses the plain
    loop).  Each simulation is bit-identical to :func:`mjarm.systems.revolute.run` (tests).
    Nothing here changes :mod:`mjarm.systems.revolute`; it is only imported.
    """

    SYSTEM = "revolute"

    def __init__(self, params: list[ParamSet], *, gravity: bool = False, timestep: float | None = None,
                 nthread: int = 1, skip_unused: bool = True):
        from .systems import revolute as V
        self.V = V
        _setup_arm_batch(self, V, params, REV_BATCHABLE, gravity=gravity, timestep=timestep, nthread=nthread,
                         skip_unused=skip_unused)
        m = self.model
        self._bid = {n: m.body(n).id for n in ("link1", "link2", "link3", "payload")}
        self.targets = np.array([[p.v("REF1"), p.v("REF2"), p.v("REF3")] for p in params])
        self.loads = np.zeros(self.nsim)
        self._write_fields()
        self.set_loads(np.zeros(self.nsim))
        self.sim_steps = np.zeros(self.nsim, np.int64)

    def _write_fields(self) -> None:
        b = self.batch
        gain, dyn = b.expand("actuator_gainprm"), b.expand("actuator_dynprm")
        damp, crange, arm = b.expand("actuator_damping"), b.expand("actuator_ctrlrange"), b.expand("actuator_armature")
        mass = b.expand("body_mass")
        ids = self.drive.ids
        for i, p in enumerate(self.params):
            kt, kv, res = p.si("Kt"), p.si("Kv"), p.si("R")
            gain[i, ids, 0] = res
            gain[i, ids, 1] = math.sqrt(kt * kv)
            dyn[i, ids, 0] = p.si("L") / res
            damp[i, ids] = p.si("Bm")
            arm[i, ids] = p.si("Jm")
            vmax = p.v("Vsat") * dcmotor_voltage_scale(kt, kv)
            crange[i, ids, 0] = -vmax
            crange[i, ids, 1] = vmax
            for k, body in (("m1", "link1"), ("m2", "link2"), ("m3", "link3")):
                mass[i, self._bid[body]] = p.si(k)

    def set_loads(self, loads, ids=None) -> None:
        """Payload [oz·s²/in] of simulations ``ids`` (all by default): the payload body's mass."""
        b, V = self.batch, self.V
        ids = np.arange(self.nsim) if ids is None else np.asarray(ids)
        loads = np.broadcast_to(np.asarray(loads, float), ids.shape)
        mass = b.expand("body_mass")
        pid = self._bid["payload"]
        for i, load in zip(ids, loads):
            load = check_finite_number("load", load, lo=0.0, hi=V.LOAD_MAX)
            mass[i, pid] = load * V.MASS
            self.loads[i] = load
        b.set_const(None if len(ids) == self.nsim else np.ascontiguousarray(ids, np.int32))

    def run_moves(self, *, duration: float | None = None, ids=None, stop_overshoot: float | None = None,
                  metrics: bool = True, record_every: int | None = None) -> RevoluteMoves:
        """Reset simulations ``ids`` to ``home`` and run each one's step move, in parallel.

        With ``metrics``, every simulation's record (every 250 µs from t = 0, as
        :func:`~mjarm.systems.revolute.run`) is kept and :func:`~mjarm.systems.revolute.metrics`
        itself computes its metrics.  ``stop_overshoot`` [rad]: a simulation stops as soon as a
        joint overshoots by more than this (its metrics are then None).
        """
        V, m, b, bd = self.V, self.model, self.batch, self.data
        from .moves import Move
        n = self.nsim
        duration = V.DURATION if duration is None else \
            check_finite_number("duration", duration, lo=V.DURATION_RANGE_S[0], hi=V.DURATION_RANGE_S[1])
        rows = np.arange(n) if ids is None else np.asarray(ids, np.int64)
        res = RevoluteMoves([None] * n, np.full((n, 3), np.nan), np.zeros(n, bool), np.zeros(n, np.int64), {})
        if rows.size == 0:
            return res
        h = self.h
        nsteps = int(round(duration / h))
        if record_every is None:
            record_every = max(1, int(round(2.5e-4 / h)))
        rows32 = np.ascontiguousarray(rows, np.int32)
        b.reset(None if rows.size == n else rows32, keyframe=self._home, stage=mujoco.mjtStage.mjSTAGE_NONE)
        active = np.zeros(n, bool)
        active[rows] = True
        warn0 = b.warning[:, _WARN_IDX, 1].copy()
        bd.ref = int(rows[0])
        p0 = self.params[0]
        ctl = CurveFollower(self.drive, self.enc, km0=self.km0, command=self.targets, vsat=p0.v("Vsat"),
                            k1=p0.v("K1"), k2=p0.v("K2"), k=p0.v("K"), t_sample=p0.v("T"),
                            new_move_on_command_change=False)
        nrec = nsteps // record_every + 1
        if metrics:
            rec_t = np.empty(nrec)
            rec_cr = np.empty((nrec, n, 3))
            rec_crdot = np.empty((nrec, n, 3))
        with np.errstate(invalid="ignore", over="ignore"):
            ctl.reset(m, bd)
            r_final = ctl.rth.copy()
            start = self.enc.angle(bd)
        direction = np.where(r_final - start >= 0, 1.0, -1.0)
        over = np.full((n, 3), -np.inf)
        steps = np.zeros(n, np.int64)
        t_start = t_prev = float(bd._time[rows[0]])
        step_ids = None if rows.size == n else rows32
        irec = 0

        def deactivate(which):
            nonlocal step_ids
            active[which] = False
            live = np.flatnonzero(active)
            if live.size:
                bd.ref = int(live[0])
            step_ids = None if live.size == n else np.ascontiguousarray(live, np.int32)

        with np.errstate(invalid="ignore", over="ignore"):
            for k in range(nsteps + 1):
                if k % record_every == 0:
                    t_now = t_start + k * h
                    live = np.flatnonzero(active)
                    bad = check_state(bd, warn0, live, self.SYSTEM, t_now, t_prev)
                    t_prev = t_now
                    if bad:
                        res.failed.update(bad)
                        deactivate(list(bad))
                    cr = self.enc.angle(bd)
                    if metrics:
                        rec_t[irec] = bd.time
                        rec_cr[irec] = cr
                        rec_crdot[irec] = self.enc.rate(bd)
                        irec += 1
                    cr -= r_final
                    cr *= direction
                    np.maximum(over, cr, out=over)
                    if stop_overshoot is not None:
                        hit = active & (over.max(axis=1) > stop_overshoot)
                        if hit.any():
                            res.stopped_early |= hit
                            deactivate(hit)
                    if not active.any():
                        break
                if k == nsteps:
                    break
                ctl(m, bd)
                bad = step_batch(b, step_ids, bd, self.SYSTEM)
                if bad:
                    res.failed.update(bad)
                    deactivate(list(bad))
                steps += active                      # no temporary (bool adds as 0/1)
            if active.any():                      # simulate()'s check after the loop
                bad = check_state(bd, warn0, np.flatnonzero(active), self.SYSTEM, t_start + nsteps * h, t_prev)
                if bad:
                    res.failed.update(bad)
                    deactivate(list(bad))
        self.sim_steps += steps
        res.steps[:] = steps
        done = np.zeros(n, bool)
        done[rows] = True
        done[list(res.failed)] = False
        res.overshoot[done] = over[done]
        if metrics and irec == nrec:
            empty = np.zeros((nrec, 0))
            for i in np.flatnonzero(done & ~res.stopped_early):
                mv = Move(rec_t, empty, empty, empty, rec_cr[:, i], rec_crdot[:, i],
                          np.broadcast_to(r_final[i], (nrec, 3)), empty, empty, empty, meta={})
                res.metrics[i] = V.metrics(mv)
        return res

    def critical_load(self, *, lo: float = 0.0, hi: float = 0.4, tol: float = 0.002, probes: int = 2,
                      duration: float | None = None, search: str = "ksection", pilot: int | None = None) -> dict:
        """:func:`mjarm.systems.revolute.critical_load` (``kind="overshoot"``, engine mujoco), batched.

        ``search="ksection"``: its k-section (``probes`` cuts a round, lo/hi/tol its defaults), every
        simulation its own bracket (:func:`ksection_search`); ``"predicted"``: the same grid searched
        from a prediction (:func:`predicted_threshold_search`, a linear fit on Kt/R, Kv, L over a
        pilot): the same brackets if overshooting is monotone in the payload.
        Returns ``{"critical_load", "bracket", "evaluations", "failed"}`` as :meth:`RectangularBatch.critical_load`.
        """
        V = self.V
        n = self.nsim
        crit = V.OVERSHOOT_CRITERION_RAD
        duration = (1.0 if self.gravity else V.DURATION) if duration is None else \
            check_finite_number("duration", duration, lo=V.DURATION_RANGE_S[0], hi=V.DURATION_RANGE_S[1])

        def probe(ids, x):
            ids = np.asarray(ids)
            self.set_loads(x, ids)
            mv = self.run_moves(duration=duration, ids=ids, stop_overshoot=crit, metrics=False)
            return mv.overshoot[ids].max(axis=1) > crit, mv.failed

        if search == "ksection":
            res = ksection_search(probe, n, lo=lo, hi=hi, tol=tol, probes=probes)
        elif search == "predicted":
            feats = np.array([[1.0, p.v("Kt") / p.v("R"), p.v("Kv"), p.v("L") * 1e4] for p in self.params])
            res = predicted_threshold_search(probe, n, feats, lo=lo, hi=hi, tol=tol, probes=probes, pilot=pilot)
        else:
            raise ParameterError("search", search, "'ksection' or 'predicted'")
        return _search_result(res, n)
