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

from .actuators import DCMotorDrive, dcmotor_voltage_scale
from .controllers.curve_following import CurveFollower, JointEncoders
from .errors import NonFiniteStateError, ParameterError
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
        self.scale = np.broadcast_to(np.asarray(voltage_scale, float), (nsim, len(self.ids))).copy()
        self.inv_scale = 1.0 / self.scale


class _Warning:
    __slots__ = ("number", "lastinfo")

    def __init__(self, number, lastinfo):
        self.number, self.lastinfo = int(number), int(lastinfo)


class _OneSim:
    """Simulation ``i`` of a batch as the few MjData attributes :func:`mjarm.sim._check_state` reads."""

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


def check_state(data: BatchData, warn0: np.ndarray, rows: np.ndarray, system: str, t_now: float,
                t_prev: float) -> dict[int, str]:
    """Failures among simulations ``rows``, with the message :func:`mjarm.sim.simulate` gives.

    The whole batch is screened with array tests (non-finite ``qpos``, ``qvel``, ``act``, ``ctrl``;
    MuJoCo's BADQACC, BADQPOS, BADQVEL, BADCTRL counters above ``warn0``, shape (nsim, 4)); each
    flagged simulation is then judged by :func:`mjarm.sim._check_state` itself, so the messages are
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
            sim._check_state(system, None, _OneSim(data, int(i)), [int(x) for x in warn0[i]], t_now, t_prev)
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
        if not params:
            raise ParameterError("params", params, "at least one ParamSet")
        p0 = params[0]
        for i, p in enumerate(params[1:], 1):
            for k, (a, b) in p.differences(p0).items():
                if k not in RECT_BATCHABLE:
                    raise ParameterError(f"params[{i}].{k}", a, f"the batch's common value {b} "
                                         f"(a batch may vary only {', '.join(RECT_BATCHABLE)})")
        self.params = list(params)
        self.nsim = len(params)
        self.gravity = bool(gravity)
        self.h = R.MUJOCO_TIMESTEP if timestep is None else float(timestep)
        ratio = p0.v("T") / self.h
        if abs(ratio - round(ratio)) > 1e-6:
            raise ParameterError("timestep", timestep, f"a divisor of the sampling interval T = {p0.v('T')} s")
        self.arm = R.build(p0, load=0.0, gravity=gravity, timestep=self.h)
        self.model = self.arm.model
        if skip_unused:
            # no geom can collide (all contype = conaffinity = 0) and no sensor is read: skipping
            # collision detection and the sensor stages changes no state (tests: bit-identical to run())
            if np.any(self.model.geom_contype) or np.any(self.model.geom_conaffinity):
                raise ParameterError("skip_unused", skip_unused, "False for a model with collidable geoms")
            self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_SENSOR)
        self.batch = Batch(self.model, self.nsim, nthread)
        self.data = BatchData(self.batch)
        m = self.model
        self._home = m.key("home").id
        self._bid = {n: m.body(n).id for n in ("x_carriage", "z_link", "y_link", "payload")}
        self.r_in = p0.v("r")
        self.enc = JointEncoders(m, R.ACTUATORS)
        s = np.array([[dcmotor_voltage_scale(p.si("Kt"), p.si("Kv"))] * 3 for p in params])
        self.drive = BatchDCMotorDrive(m, R.ACTUATORS, s, nsim=self.nsim)
        self.km0 = np.array([[p.v("Km1"), p.v("Km2"), p.v("Km3")] for p in params])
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
            load = float(load)
            mass[i, pid] = load * R.MASS
            inertia[i, pid] = 1e-9 if load > 0 else 0.0
            arm[i, self.drive.ids] = R._armature_si(self.params[i], load)
            self.loads[i] = load
        b.set_const(None if len(ids) == self.nsim else np.ascontiguousarray(ids, np.int32))

    # -- one batched move ---------------------------------------------------------------------
    def run_moves(self, *, duration: float = 0.08, ids=None, stop_overshoot: float | None = None,
                  record_every: int | None = None) -> MoveResult:
        """Reset simulations ``ids`` to ``home`` and run the unit-step move of each, in parallel.

        The metrics are those of :func:`mjarm.systems.rectangular.metrics` on
        :func:`~mjarm.systems.rectangular.run`'s record (every 50 µs, from t = 0), computed on the
        fly: the same samples, the same arithmetic.  ``stop_overshoot``: a simulation stops as soon
        as its largest overshoot exceeds this [in] (its other metrics are then incomplete).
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
                    if not active.any():
                        break
                if k == nsteps:
                    break
                ctl(m, bd)
                try:
                    b.step(step_ids)
                except SimulationError as exc:
                    bad = {int(i): f"{self.SYSTEM}: MuJoCo error at t = {float(bd._time[i]):.6g} s: {b.error(int(i))}"
                           for i in exc.ids}
                    res.failed.update(bad)
                    deactivate(list(bad))
                steps[active] += 1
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
    def critical_load(self, *, lo: float = 0.0, hi: float = 2.0, tol: float = 0.005,
                      duration: float = 0.12) -> dict:
        """Bisection of :func:`mjarm.systems.rectangular.critical_load` (``probes=1``), vectorised.

        Every simulation bisects its own bracket [lo_i, hi_i]; a round runs, in one batch, the
        midpoint probe of every simulation whose bracket is still wider than ``tol``.  A probe
        overshoots when any axis overshoots by more than
        :data:`~mjarm.systems.rectangular.OVERSHOOT_CRITERION_IN`; it stops as soon as it does.

        Returns:
            ``{"critical_load": (nsim,) (nan: no overshoot up to hi, or failed), "bracket": (nsim, 2),
            "evaluations": (nsim,), "failed": {sim: error}}``.
        """
        R = self.R
        n = self.nsim
        crit = R.OVERSHOOT_CRITERION_IN
        failed: dict[int, str] = {}
        lo_a, hi_a = np.full(n, float(lo)), np.full(n, float(hi))
        nev = np.ones(n, np.int64)       # the check at hi counts (as rectangular.critical_load counts it)
        self.set_loads(hi_a)
        first = self.run_moves(duration=duration, stop_overshoot=crit)
        failed.update(first.failed)
        ok = np.ones(n, bool)
        ok[list(failed)] = False
        over_hi = first.overshoot.max(axis=1) > crit
        todo = ok & over_hi & (hi_a - lo_a > tol)
        while todo.any():
            ids = np.flatnonzero(todo)
            mid = np.linspace(lo_a[ids], hi_a[ids], 3)[1]        # = np.linspace(lo, hi, probes + 2)[1:-1]
            self.set_loads(mid, ids)
            mv = self.run_moves(duration=duration, ids=ids, stop_overshoot=crit)
            for i in mv.failed:
                failed.setdefault(i, mv.failed[i])
            nev[ids] += 1
            o = mv.overshoot[ids].max(axis=1) > crit
            hi_a[ids] = np.where(o, mid, hi_a[ids])
            lo_a[ids] = np.where(o, lo_a[ids], mid)
            ok[list(failed)] = False
            todo = ok & over_hi & (hi_a - lo_a > tol)
        value = np.full(n, np.nan)
        for i in range(n):
            if ok[i] and over_hi[i]:
                value[i] = round(0.5 * (lo_a[i] + hi_a[i]), 4)
        return {"critical_load": value, "bracket": np.stack([lo_a, hi_a], axis=1), "evaluations": nev,
                "failed": failed}
