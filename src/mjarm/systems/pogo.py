"""RoboPogo: the reaction-wheel inverted pendulum of seed 003, reproduced and balanced.

Source: internship report "RoboPogo" (seed 003): sec. 2.2-2.4 (model, inertia, motor and gearbox,
figs 6-8), sec. 3 (model verification, figs 10-12), appendix A2 (parameter block and the
gear-selection bisection), appendix C (the DFT).  The OCR text lacks the equation images; the
equations of motion used (and how they are read) are stated in :mod:`mjarm.reference.pogo`.

The MuJoCo model (``models/pogo/pogo.xml``) has two hinges, ``foot`` (α1, absolute rod angle,
0 = upright) and ``wheel_spin`` (α2, wheel relative to rod), and one native ``<dcmotor>``
``motor`` (ctrl = terminal voltage, act = armature current) through gear κ::

    (Ipa + Imc)·α̈1 + Imc·α̈2 = mp·g·l·sin α1
    Imc·α̈1 + Imc·α̈2 = κ·Km·i,        L·di/dt = V − R·i − κ·Km·α̇2

(MuJoCo's mass matrix for the bodies rod + module + wheel equals this with the module's inertia
about y set to c_rr·mm·Rr², see :func:`build_spec`).  "0 V applied" (sec. 3) is read as the
terminals shorted by the amplifier (V = 0 across the armature), so back-EMF current brakes the
wheel relative to the rod: this is the only damping in the model.

Experiments: ``pogo.free_swing`` (quick), ``pogo.feasibility``, ``pogo.crossval``, ``pogo.balance``;
CLI ``mjarm run pogo``; :class:`SweepAdapter` implements mjarm.sweep's adapter protocol for
``mjarm sweep pogo`` (factors e.g. kappa, mw; metrics max_angle_deg, fine_angle_deg, inertia_ratio).

Integrator: ``Euler`` (semi-implicit) at h = 0.5 ms.  MuJoCo integrates the dcmotor current
exactly over a step under Euler/implicitfast (first order only under RK4, where the activation
is advanced with the stage derivatives); the mechanical part is first order in h under Euler, and
the tests show the angle error against the scipy reference shrinking ∝ h.
"""
from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import mujoco
import numpy as np

from ..actuators import DCMotorDrive
from ..errors import NonFiniteStateError, ParameterError, check_finite_number
from ..models import compile_spec, integrator_by_name, load_spec
from ..bench import BenchCase
from ..params import P, ParamSet, apply_set_arguments, refuse_overrides
from ..reference import pogo as ref
from ..registry import ExperimentContext, System, experiment, register_system
from ..results import Comparison, ExperimentResult
from ..sim import Signal, simulate

SYSTEM = "pogo"
SOURCE = "seed 003 (RoboPogo internship report: reaction-wheel inverted pendulum)"
RPM = math.pi / 30.0          # rpm -> rad/s
DEG = math.pi / 180.0
ERRATA = "docs/errata/pogo.md"


# ----------------------------------------------------------------------------------------------
# Parameters
# ----------------------------------------------------------------------------------------------
#: the largest voltage a parameter (Vmax, Vm, V_feas), a run, a feasibility map or a sweep takes [V]: twice
#: the 24 V supply (A2 'Vmax = 24'), room for the report's over-voltage what-ifs; and the longest run [s]:
#: 30× the 4 s closed-loop default, a bound on the record, not physics
VOLTS_MAX = 48.0
DURATION_MAX_S = 120.0


def _common() -> list:
    A2 = "seed 003, appendix A2"
    return [
        P("l", 0.35, "m", 1, "m", A2 + " 'l = .35'", "rod length; γ = 1 puts the module at l", lo_open=True, lo=0.0, hi=2.0),
        P("r", 0.1, "m", 1, "m", A2 + " 'r = 0.1'", "width of the rod", hi=1.0),
        P("mr", 1.0, "kg", 1, "kg", A2 + " 'mr = 1'", "rod mass including motor stator", lo=0.0, lo_open=True, hi=20.0),
        P("beta", 0.5, "-", 1, "-", A2 + " 'beta = 1/2'", "centre of gravity at β·l", hi=1.0),
        P("mu", 1 / 12, "-", 1, "-", A2 + " 'mu = 1/12'", "rod inertia μ·mr·l² about its centre", hi=1.0),
        P("nu", 1 / 12, "-", 1, "-", A2 + " 'nu = 1/12'", "rod inertia ν·mr·r² (beam)", hi=1.0),
        P("me", 0.6, "kg", 1, "kg", A2 + " 'me = 0.6'", "motors, batteries, electronics (point mass at l)", hi=20.0),
        P("Rr", 0.1, "m", 1, "m", A2 + " 'Rr = 0.1'", "wheel radius (hoops)", lo=0.0, lo_open=True, hi=1.0),
        P("mw", 0.26, "kg", 1, "kg", A2 + " 'for j = 14:1:34, mw = j/100'",
          "one wheel; nominal 0.26 = the grid value where Imc/Ipa = 0.020 (the report's optimum ratio, sec. 2.4)",
          lo=0.0, lo_open=True, hi=5.0),
        P("gamma", 1.0, "-", 1, "-", A2 + " 'gamma = 1'", "module at γ·l", hi=1.0),
        P("tau", 1.0, "-", 1, "-", A2 + " 'tau = 1' (1 for hoop)", "Imc = τ·mm·Rr²", hi=1.0),
        P("g", 9.807, "m/s²", 1, "m/s²", A2 + " / sec. 2.3 'g = 9.807'", hi=100.0),
        P("rpm_noload", 8790, "rpm", RPM, "rad/s", A2 + " 'Ke = Vmax/(8790*pi/30)'", "no-load speed at Vmax", lo_open=True),
        P("Vmax", 24.0, "V", 1, "V", A2 + " 'Vmax = 24' ; sec. 2.1 '24V'", "supply / amplifier saturation", lo_open=True, hi=VOLTS_MAX),
        P("Vm", 12.0, "V", 1, "V", A2 + " 'Vm = 12' (size of input step)", "", hi=VOLTS_MAX),
        P("Rm", 2.45, "ohm", 1, "ohm", A2 + " 'Rm = 2.45'", "", lo_open=True, hi=100.0),
        P("LmoverRm", 0.01, "s", 1, "s", A2 + " 'LmoverRm = 0.01'", "electrical time constant", lo_open=True, hi=1.0),
        P("acc", 0.1, "-", 1, "-", A2 + " 'acc = 0.1'", "accelerometer at acc·l along the rod", hi=1.0),
        P("VperG", 1.0, "V/g", 1 / 9.807, "V/(m/s²)", A2 + " 'VperG = 1'", "accelerometer sensitivity"),
        P("VsecperDeg", 2.5 / 50, "V/(deg/s)", 1 / DEG, "V/(rad/s)", A2 + " 'VsecperDeg = 2.5/50'", "gyro sensitivity"),
        P("gyro_gain", 1.0, "-", 1, "-", A2 + " 'gyro_gain = 1'"),
        P("encoder_res", 512, "counts/rev", 1, "counts/rev", A2 + " 'encoder_res = 512'", "on the wheel shaft", lo_open=True),
        P("nbits", 8, "bits", 1, "bits", A2 + " 'nbits = 8'", "AD converters", lo=1, hi=24),
        P("Ts", 0.01, "s", 1, "s", A2 + " 'Ts = 1/100'", "discrete-time control sample time", lo_open=True, hi=1.0),
        P("a0_swing", 160.0, "deg", DEG, "rad", "seed 003, sec. 3 'initial angle set to 160 degrees'", hi=180.0),
        P("Fs", 20.0, "Hz", 1, "Hz", "seed 003, appendix C 'Fs = 20'", lo_open=True),
        P("L_dft", 401, "samples", 1, "samples", "seed 003, appendix C 'L = 401'", lo=2),
        P("accuracy", 0.5, "deg", DEG, "rad", A2 + " 'accuracy = .5'", "bisection stop width", lo_open=True, hi=90.0),
        P("a_hi", 90.0, "deg", DEG, "rad", A2 + " 'b = 90'", "bisection upper bracket", lo_open=True, hi=180.0),
        P("wheel_mass_min", 0.14, "kg", 1, "kg", A2 + " 'for j = 14:1:34'"),
        P("wheel_mass_max", 0.34, "kg", 1, "kg", A2 + " 'for j = 14:1:34'"),
    ]


def _make(name, description, *, kappa_lo, kappa_hi, kappa_src, V_feas, V_src, V_note):
    ps = _common() + [
        P("kappa", 8.0, "-", 1, "-", "seed 003, sec. 2.4 'gear ratio of between 7 and 10'",
          "nominal design κ = 8 (inside the report's 7-10); CLI --gear", lo=0.5, hi=100.0),
        P("kappa_min", kappa_lo, "-", 1, "-", kappa_src, lo_open=True),
        P("kappa_max", kappa_hi, "-", 1, "-", kappa_src, lo_open=True),
        P("V_feas", V_feas, "V", 1, "V", V_src, V_note, hi=VOLTS_MAX),
        P("c_rr", 3.0, "-", 1, "-", "seed 003, appendix A2 'Ipa = ... + 3*mm*Rr^2 + 2*mm*l^2'",
          "coefficient of mm·Rr² in Ipa; first principles give ½ for the perpendicular hoops (errata E003-01); "
          "the sec. 2.2 equation image is not in the OCR text, so the text cannot be checked", hi=10.0),
    ]
    return ParamSet(name, ps, description=description)


AS_RUN = _make("as-run", "appendix A2 listing values (the program the figures came from)",
               kappa_lo=4, kappa_hi=10, kappa_src="seed 003, appendix A2 'for i = 4:1:10, kappa = i'",
               V_feas=12.0, V_src="seed 003, appendix A2 'Vm = 12' (size of input step on motor)",
               V_note="the listing's step input; Vmax = 24 is its saturation")
PUBLISHED = _make("published", "values the report's text states where they differ from the listing",
                  kappa_lo=1, kappa_hi=40, kappa_src="seed 003, sec. 2.4 'for a gear ratio from 1 to 40'",
                  V_feas=24.0, V_src="seed 003, sec. 2.1 'full voltage (24V) is applied'", V_note="")
PARAM_SETS = {"as-run": AS_RUN, "published": PUBLISHED}

# First principles: the perpendicular wheel pair (hoops) turned about a diameter: ½·mm·Rr².
C_PERP_FIRST_PRINCIPLES = 0.5


def param_set(name: str) -> ParamSet:
    try:
        return PARAM_SETS[name]
    except KeyError:
        raise ParameterError("--params", name, "one of " + ", ".join(PARAM_SETS)) from None


def motor_constant(p: ParamSet) -> float:
    """Km = Ke = Kt [V·s/rad = N·m/A]: Vmax / no-load speed (appendix A2)."""
    return p.si("Vmax") / p.si("rpm_noload")


def constants(p: ParamSet = AS_RUN, **over) -> ref.Constants:
    """The reference's plain SI constants from a ParamSet (``over``: SI overrides, e.g. kappa=7)."""
    c = ref.Constants(l=p.si("l"), r=p.si("r"), mr=p.si("mr"), beta=p.si("beta"), mu=p.si("mu"), nu=p.si("nu"),
                      me=p.si("me"), Rr=p.si("Rr"), mw=p.si("mw"), gamma=p.si("gamma"), tau=p.si("tau"),
                      c_rr=p.si("c_rr"), c_perp=C_PERP_FIRST_PRINCIPLES, g=p.si("g"), kappa=p.si("kappa"),
                      Km=motor_constant(p), R=p.si("Rm"), L=p.si("LmoverRm") * p.si("Rm"))
    return dataclasses.replace(c, **over) if over else c


# ----------------------------------------------------------------------------------------------
# Model
# ----------------------------------------------------------------------------------------------
#: MuJoCo step [s]: Euler at 0.5 ms, 1/20 of the motor's L/R (appendix A2 'LmoverRm = 0.01') and of the
#: control sample time Ts = 10 ms (models/pogo/README.md item 7; the free-swing experiment's convergence
#: table halves it from 2 ms to 0.25 ms)
TIMESTEP = 5e-4


def build_spec(p: ParamSet = AS_RUN, *, kappa: float | None = None, mw: float | None = None,
               c_rr: float | None = None, timestep: float = TIMESTEP, integrator: str = "euler",
               scene: bool = False) -> mujoco.MjSpec:
    """``models/pogo`` as an MjSpec with every parameter-dependent number rewritten from ``p``.

    Args:
        kappa, mw, c_rr: overrides (SI / dimensionless) of the set's gear, wheel mass, Ipa coefficient.
        scene: load ``scene.xml`` (floor, stand, camera ``side``) instead of the bare robot.
    The module body's inertia about y is c_rr·mm·Rr², so the compiled mass matrix reproduces the
    report's Ipa exactly (rod-equation inertia = rod + me·l² + 2·mm·l² + c_rr·mm·Rr²).
    """
    c = constants(p)
    kappa = c.kappa if kappa is None else check_finite_number("kappa", kappa, lo=0.0, lo_open=True, hi=100.0)
    mw = c.mw if mw is None else check_finite_number("mw", mw, lo=0.0, lo_open=True, hi=5.0)
    c_rr = c.c_rr if c_rr is None else check_finite_number("c_rr", c_rr, lo=0.0, hi=10.0)
    spec = load_spec(SYSTEM, "scene.xml" if scene else "pogo.xml")
    spec.option.timestep = float(timestep)
    spec.option.integrator = integrator_by_name(integrator)
    spec.option.gravity = [0.0, 0.0, -c.g]
    l, mm, Rr = c.l, 2.0 * mw, c.Rr

    rod = spec.body("rod")
    rod.mass = c.mr
    rod.ipos = [0.0, 0.0, c.beta * l]
    iyy = c.mu * c.mr * l ** 2 + c.nu * c.mr * c.r ** 2
    rod.inertia = [iyy, iyy, max(c.nu * c.mr * c.r ** 2, 1e-9)]
    spec.geom("rod_bar").pos = [0.0, 0.0, l / 2]
    spec.geom("rod_bar").size = [c.r / 2, 0.01, l / 2]
    spec.site("imu").pos = [0.0, 0.0, p.si("acc") * l]

    module = spec.body("module")
    module.pos = [0.0, 0.0, c.gamma * l]
    module.mass = c.me + mm                                   # me + perpendicular wheel pair
    i_mod = c_rr * mm * Rr ** 2
    module.inertia = [max(i_mod, 1e-9)] * 3                   # only y matters; x, z keep it physical

    wheel = spec.body("wheel")
    wheel.mass = mm
    wheel.inertia = [0.5 * mm * Rr ** 2, c.tau * mm * Rr ** 2, 0.5 * mm * Rr ** 2]
    for gname in ("wheel_front", "wheel_back"):
        spec.geom(gname).size = [Rr, 0.004, 0]
    for gname in ("perp_wheel_left", "perp_wheel_right"):
        spec.geom(gname).size = [Rr, 0.004, 0]

    act = spec.actuator("motor")
    act.set_to_dcmotor(motorconst=[c.Km, c.Km], resistance=c.R, inductance=[c.L, 0.0])
    act.gear[0] = kappa
    act.ctrllimited = 1
    act.ctrlrange = [-p.si("Vmax"), p.si("Vmax")]
    return spec


def build(p: ParamSet = AS_RUN, **kw) -> mujoco.MjModel:
    """Compiled model (see :func:`build_spec` for the keywords)."""
    return compile_spec(build_spec(p, **kw))


def _ids(model):
    foot = model.joint("foot")
    wheel = model.joint("wheel_spin")
    return int(foot.qposadr[0]), int(wheel.qposadr[0]), int(foot.dofadr[0]), int(wheel.dofadr[0])


def set_state(model, data, x) -> None:
    """Write x = (α1, α2, α̇1, α̇2, i) into ``data`` (current via the dcmotor activation)."""
    qa, qw, da, dw = _ids(model)
    mujoco.mj_resetData(model, data)
    data.qpos[qa], data.qpos[qw], data.qvel[da], data.qvel[dw] = x[0], x[1], x[2], x[3]
    data.act[model.actuator("motor").actadr[0]] = x[4]
    mujoco.mj_forward(model, data)


def state_signals(model) -> dict:
    qa, qw, da, dw = _ids(model)
    aadr = int(model.actuator("motor").actadr[0])
    iid = int(model.actuator("motor").id)
    buf = np.empty(5)           # reused every record (simulate copies it into its own array)

    def x(m, d):
        buf[0], buf[1], buf[2], buf[3], buf[4] = d.qpos[qa], d.qpos[qw], d.qvel[da], d.qvel[dw], d.act[aadr]
        return buf

    return {"x": Signal(x, "rad, rad, rad/s, rad/s, A"), "V": Signal(lambda m, d: d.ctrl[iid], "V")}


class ConstantVoltage:
    """Open loop: the same terminal voltage every step (0 V = terminals shorted)."""

    def __init__(self, model, volts: float):
        self.drive = DCMotorDrive(model, ["motor"])
        self.u = np.array([float(volts)])

    def reset(self, model, data) -> None:
        self.drive.apply(data, self.u)

    def __call__(self, model, data) -> None:
        self.drive.apply(data, self.u)


def mj_run(model, x0, *, duration: float, controller=None, volts: float = 0.0, record_every: int = 1):
    """Simulate from x0 and return the :class:`~mjarm.sim.Trace` (signals ``x`` (k, 5) and ``V``)."""
    data = mujoco.MjData(model)
    set_state(model, data, x0)
    ctl = controller if controller is not None else ConstantVoltage(model, volts)
    return simulate(model, data, ctl, duration=duration, signals=state_signals(model),
                    record_every=record_every, system=SYSTEM)


# ----------------------------------------------------------------------------------------------
# Batched MuJoCo runs (feasibility map): mujoco.rollout over one model per (κ, mw)
# ----------------------------------------------------------------------------------------------
class GridRollout:
    """One compiled model per grid configuration; open-loop constant-voltage rollouts in C threads.

    Fast path: the models are compiled without sensors and with the (empty) constraint stage
    disabled, which changes no dynamics (there are no contacts or constraints); the tests check it
    against a plain ``mj_step`` loop for exact equality.  Runs are advanced in chunks of
    ``chunk_s`` and a run stops once it is decided (α1 ≤ 0: reached upright; α1 ≥ 90°: fell).
    """

    def __init__(self, p: ParamSet, kappas, mws, *, timestep: float = TIMESTEP, nthread: int = 2,
                 chunk_s: float = 0.25):
        self.kappas = np.asarray(kappas, float)
        self.mws = np.asarray(mws, float)
        K, MW = np.meshgrid(self.kappas, self.mws, indexing="ij")
        self.K, self.MW = K, MW
        base = fast_spec(p, timestep=timestep)
        self._init([compile_spec(_respec(base, p, kappa=k, mw=m)) for k, m in zip(K.ravel(), MW.ravel())],
                   timestep=timestep, nthread=nthread, chunk_s=chunk_s)

    @classmethod
    def from_params(cls, psets, *, timestep: float = TIMESTEP, nthread: int = 2, chunk_s: float = 0.25) -> "GridRollout":
        """One model per ParamSet (any parameters may differ, the model structure is the same)."""
        self = cls.__new__(cls)
        self.kappas = np.array([q.si("kappa") for q in psets])
        self.mws = np.array([q.si("mw") for q in psets])
        self.K, self.MW = self.kappas, self.mws
        self._init([compile_spec(fast_spec(q, timestep=timestep)) for q in psets], timestep=timestep,
                   nthread=nthread, chunk_s=chunk_s)
        return self

    def _init(self, models, *, timestep, nthread, chunk_s) -> None:
        from mujoco import rollout
        self.models = models
        for m in self.models:
            m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
        m0 = self.models[0]
        self.qa = _ids(m0)[0]
        self.nstate = mujoco.mj_stateSize(m0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        self.datas = [mujoco.MjData(m0) for _ in range(nthread)]
        self._rollout = rollout.Rollout(nthread=nthread)
        d = mujoco.MjData(m0)
        s0 = np.zeros(self.nstate)
        mujoco.mj_getState(m0, d, s0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        self._state0 = np.tile(s0, (len(self.models), 1))
        self._qcol = 1 + self.qa                      # FULLPHYSICS = (time, qpos, qvel, act, ...)
        self.h = timestep
        self.chunk = max(1, int(round(chunk_s / timestep)))
        self.steps = 0                                # physics steps taken (for the cost report)

    def close(self) -> None:
        self._rollout.close()

    def min_angle(self, a0_rad, *, volts: float, duration: float, stop_above: float = math.pi / 2):
        """min α1 over each run from rest at a0 (one per grid point, ``K.ravel()`` order).

        Samples after the first α1 ≥ ``stop_above`` (a fall) are ignored, so a rod that goes over
        and swings back cannot count as recovered (the reference applies the same rule).
        """
        n = len(self.models)
        state = self._state0.copy()
        a0 = np.broadcast_to(np.asarray(a0_rad, float).ravel(), (n,))
        state[:, self._qcol] = a0
        ymin = a0.copy()
        live = np.ones(n, bool)
        nstep_total = int(round(duration / self.h))
        done = 0
        while done < nstep_total and live.any():
            k = min(self.chunk, nstep_total - done)
            idx = np.flatnonzero(live)
            ctrl = np.full((len(idx), 1, 1), float(volts))
            st, _ = self._rollout.rollout([self.models[i] for i in idx], self.datas, state[idx], ctrl, nstep=k)
            self.steps += len(idx) * k
            a1 = st[:, :, self._qcol]
            fell = np.maximum.accumulate(a1 >= stop_above, axis=1)
            ymin[idx] = np.minimum(ymin[idx], np.where(fell, np.inf, a1).min(axis=1))
            state[idx] = st[:, -1, :]
            live[idx] = (ymin[idx] > 0.0) & ~fell[:, -1]
            done += k
        return ymin


def fast_spec(p: ParamSet = AS_RUN, **kw) -> mujoco.MjSpec:
    """:func:`build_spec` without sensors (identical dynamics; used for batched rollouts)."""
    spec = build_spec(p, **kw)
    for s in list(spec.sensors):
        spec.delete(s)
    return spec


def _respec(spec, p, *, kappa, mw):
    """Apply the grid point's κ and mw to a spec built by :func:`build_spec` (same edits)."""
    c = constants(p)
    mm, Rr = 2.0 * mw, c.Rr
    spec.body("module").mass = c.me + mm
    spec.body("module").inertia = [max(c.c_rr * mm * Rr ** 2, 1e-9)] * 3
    spec.body("wheel").mass = mm
    spec.body("wheel").inertia = [0.5 * mm * Rr ** 2, c.tau * mm * Rr ** 2, 0.5 * mm * Rr ** 2]
    spec.actuator("motor").gear[0] = float(kappa)
    return spec
# ----------------------------------------------------------------------------------------------
# Feasibility map (sec. 2.4, figs 7-8, appendix A2)
# ----------------------------------------------------------------------------------------------


def steps_per_sample(Ts: float, timestep: float) -> int:
    """Physics steps per control sample; ParameterError unless ``timestep`` divides ``Ts`` (else the
    law's sample period would silently change)."""
    every = max(1, int(round(Ts / timestep)))
    if abs(every * timestep - Ts) > 1e-9 * Ts:
        raise ParameterError("timestep", timestep, f"a divisor of the sensors' sample time Ts = {Ts:g} s")
    return every
FEAS_DURATION = 2.0     # s; the Simulink stop time is not printed.  Runs are decided (upright or
                        # past 90°) well inside 2 s; the test doubles it and gets the same map.


def grid_axes(p: ParamSet):
    """κ = kappa_min..kappa_max step 1 and mw = wheel_mass_min..max step 0.01 kg (appendix A2 loops)."""
    kap = np.arange(round(p.v("kappa_min")), round(p.v("kappa_max")) + 1, 1.0)
    mws = np.round(np.arange(round(p.v("wheel_mass_min") * 100), round(p.v("wheel_mass_max") * 100) + 1) / 100, 2)
    return kap, mws


def inertia_ratio(p: ParamSet, mw):
    """X(j) = Imc/Ipa of appendix A2 for wheel mass mw (array ok)."""
    mw = np.asarray(mw, float)
    c = constants(p)
    mm = 2 * mw
    Ipa = ((c.beta ** 2 + c.mu) * c.mr * c.l ** 2 + c.nu * c.mr * c.r ** 2 + c.me * c.l ** 2
           + c.c_rr * mm * c.Rr ** 2 + 2 * mm * c.l ** 2)
    return c.tau * mm * c.Rr ** 2 / Ipa


def _reference_reaches(p: ParamSet, K, MW, volts, duration, h=1e-3):
    """Vectorised RK4 of the report's equations (h = 1 ms: 1/10 of L/R; RK4's error ~h⁴ is far
    below the bisection widths used; tested against DOP853)."""
    c = constants(p)
    mm = 2 * MW.ravel()
    Ipa = ((c.beta ** 2 + c.mu) * c.mr * c.l ** 2 + c.nu * c.mr * c.r ** 2 + c.me * c.l ** 2
           + c.c_rr * mm * c.Rr ** 2 + 2 * mm * c.l ** 2)
    mp = c.mr * c.beta + c.gamma * (mm + 2 * MW.ravel() + c.me)
    kw = dict(Ipa=Ipa, mpgl=mp * c.g * c.l, Imc=c.tau * mm * c.Rr ** 2, kt=K.ravel() * c.Km, R=c.R, L=c.L,
              volts=volts, duration=duration, h=h, stop_above=math.pi / 2)
    return lambda a0_deg: ref.batch_rk4(np.radians(a0_deg), **kw) <= 0.0


def feasibility_map(p: ParamSet = AS_RUN, *, volts: float | None = None, engine: str = "mujoco",
                    accuracy_deg: float | None = None, fine_deg: float | None = 0.01,
                    duration: float = FEAS_DURATION, kappas=None, mws=None, grid: GridRollout | None = None) -> dict:
    """Largest initial angle that reaches upright under full voltage, per (κ, mw).

    The appendix A2 bisection (a = 0, b = 90°, stop when |b − a| < accuracy, result a) and, when
    ``fine_deg`` is given, the same bisection continued inside the final bracket to ``fine_deg``.
    ``engine``: "mujoco" (batched rollouts) or "reference" (vectorised RK4 of the report's equations).
    Returns arrays of shape (nκ, nmw) in degrees and the argmax summary.
    """
    kap, mw_axis = grid_axes(p)
    kap = kap if kappas is None else np.asarray(kappas, float).ravel()
    mw_axis = mw_axis if mws is None else np.asarray(mws, float).ravel()
    for name, arr, hi in (("kappas", kap, 100.0), ("mws", mw_axis, 5.0)):
        if arr.size == 0 or not np.all(np.isfinite(arr)) or not np.all((arr > 0) & (arr <= hi)):
            raise ParameterError(name, arr.tolist(), f"a non-empty list of finite values in (0, {hi:g}]")
    K, MW = np.meshgrid(kap, mw_axis, indexing="ij")
    V = p.si("V_feas") if volts is None else check_finite_number("volts", volts, lo=0.0, lo_open=True, hi=VOLTS_MAX)
    acc = p.v("accuracy") if accuracy_deg is None else \
        check_finite_number("accuracy_deg", accuracy_deg, lo=0.0, lo_open=True, hi=90.0)   # 0 never ends
    if fine_deg is not None:
        fine_deg = check_finite_number("fine_deg", fine_deg, lo=0.0, lo_open=True, hi=90.0)
    duration = check_finite_number("duration", duration, lo=0.0, lo_open=True, hi=DURATION_MAX_S)
    t0 = time.perf_counter()
    own = None
    if engine == "mujoco":
        own = grid if grid is not None else GridRollout(p, kap, mw_axis)
        reaches = lambda a0: own.min_angle(np.radians(a0), volts=V, duration=duration) <= 0.0  # noqa: E731
    elif engine == "reference":
        reaches = _reference_reaches(p, K, MW, V, duration)
    else:
        raise ParameterError("engine", engine, "'mujoco' or 'reference'")
    n = K.size
    a, nsim = ref.bisect_max_angle(reaches, np.zeros(n), np.full(n, p.v("a_hi")), acc)
    out = {"kappa": kap, "mw": mw_axis, "ratio": inertia_ratio(p, mw_axis), "volts": V, "accuracy_deg": acc,
           "engine": engine, "max_angle_deg": a.reshape(K.shape), "simulations": nsim}
    if fine_deg:
        step = p.v("a_hi") / 2 ** nsim                # the final bracket width of the coarse search
        b = np.where(a > 0, a + step, step)
        af, nf = ref.bisect_max_angle(reaches, a, b, fine_deg)
        out["fine_angle_deg"] = af.reshape(K.shape)
        out["fine_deg"] = fine_deg
        out["simulations"] += nf
    out["runtime_s"] = time.perf_counter() - t0
    if own is not None:
        out["physics_steps"] = own.steps
        if grid is None:
            own.close()
    for key in ("max_angle_deg", "fine_angle_deg"):
        if key in out:
            A = out[key]
            i, j = np.unravel_index(int(np.argmax(A)), A.shape)
            out[key.replace("_deg", "") + "_best"] = {"angle_deg": float(A[i, j]), "kappa": float(kap[i]),
                                                       "mw": float(mw_axis[j]), "ratio": float(out["ratio"][j])}
    return out


def plot_feasibility(fm: dict, out_dir: Path, stem: str) -> list[Path]:
    """Figs 7-8: the surface over (inertia ratio, gear ratio) and its two side views."""
    from .. import plots
    A = fm.get("fine_angle_deg", fm["max_angle_deg"])
    R, K = np.meshgrid(fm["ratio"], fm["kappa"])
    paths = []
    fig, ax = plots.new_figure_3d(
        title=f"max initial angle, {fm['volts']:g} V ({fm['engine']}; cf. seed 003 fig. 7)")
    ax.plot_surface(R, K, A, cmap="viridis", edgecolor="k", linewidth=0.2)
    ax.set_xlabel("inertia ratio Imc/Ipa [-]")
    ax.set_ylabel("gear ratio κ [-]")
    ax.set_zlabel("max angle to upright [deg]")
    paths.append(plots.save(fig, out_dir / f"{stem}_surface.png"))
    fig, axes = plots.new_figure(1, 2, figsize=(9.0, 3.6),
                                 title=f"side views of the surface, {fm['volts']:g} V (cf. seed 003 figs 7-8)")
    for k in range(len(fm["kappa"])):
        axes[0, 0].plot(fm["ratio"], A[k], marker=".", label=f"κ = {fm['kappa'][k]:g}")
    axes[0, 0].set_xlabel("inertia ratio Imc/Ipa [-]")
    axes[0, 0].set_ylabel("max angle [deg]")
    axes[0, 0].legend(ncol=2)
    for j in range(0, len(fm["mw"]), 4):
        axes[0, 1].plot(fm["kappa"], A[:, j], marker=".", label=f"mw = {fm['mw'][j]:.2f} kg")
    axes[0, 1].set_xlabel("gear ratio κ [-]")
    axes[0, 1].set_ylabel("max angle [deg]")
    axes[0, 1].legend()
    paths.append(plots.save(fig, out_dir / f"{stem}_sides.png"))
    return paths


# ----------------------------------------------------------------------------------------------
# Free swing (sec. 3, figs 10-12, appendix C)
# ----------------------------------------------------------------------------------------------
def free_swing(p: ParamSet = AS_RUN, *, kappa=None, mw=None, integrator="euler", timestep=TIMESTEP,
               duration=None) -> dict:
    """0 V (shorted) swing from a0_swing; frequency by the appendix-C DFT and by zero crossings."""
    Fs, L = p.v("Fs"), int(p.v("L_dft"))
    duration = (L - 1) / Fs if duration is None else duration
    m = build(p, kappa=kappa, mw=mw, timestep=timestep, integrator=integrator)
    x0 = [p.si("a0_swing"), 0.0, 0.0, 0.0, 0.0]
    every = int(round(1.0 / (Fs * timestep)))
    tr = mj_run(m, x0, duration=duration, volts=0.0, record_every=1)
    a_deg = np.degrees(tr["x"][:, 0])
    f, amp, f_dft = ref.report_dft(a_deg[::every], Fs=Fs, L=L)
    f_cross, ncross = ref.crossing_frequency(tr.t, tr["x"][:, 0], math.pi)
    return {"t": tr.t, "x": tr["x"], "f": f, "amp": amp, "f_dft": f_dft, "f_cross": f_cross,
            "n_crossings": ncross, "every": every, "model": m}


def linear_hanging_frequency(c: ref.Constants) -> float:
    """Damped frequency [Hz] of the oscillatory pair of the linear model about hanging."""
    A, _ = ref.linear_model(c, about="hanging")
    ev = np.linalg.eigvals(A)
    return float(np.max(np.abs(ev.imag)) / (2 * math.pi))


def grid_swing_frequencies(p: ParamSet = AS_RUN) -> dict:
    """Free-swing frequency (reference, zero crossings and the appendix-C DFT) over the whole grid."""
    kap, mws = grid_axes(p)
    K, MW = np.meshgrid(kap, mws, indexing="ij")
    c = constants(p)
    mm = 2 * MW.ravel()
    Ipa = ((c.beta ** 2 + c.mu) * c.mr * c.l ** 2 + c.nu * c.mr * c.r ** 2 + c.me * c.l ** 2
           + c.c_rr * mm * c.Rr ** 2 + 2 * mm * c.l ** 2)
    mp = c.mr * c.beta + c.gamma * (mm + 2 * MW.ravel() + c.me)
    Fs, L = p.v("Fs"), int(p.v("L_dft"))
    t, a1 = ref.batch_swing(np.full(K.size, p.si("a0_swing")), Ipa=Ipa, mpgl=mp * c.g * c.l, Imc=c.tau * mm * c.Rr ** 2,
                            kt=K.ravel() * c.Km, R=c.R, L=c.L, duration=(L - 1) / Fs, h=2.5e-3, record_every=1)
    every = int(round(1 / (Fs * 2.5e-3)))
    f_dft = np.array([ref.report_dft(np.degrees(a1[::every, i]), Fs=Fs, L=L)[2] for i in range(K.size)])
    f_cross = np.array([ref.crossing_frequency(t, a1[:, i], math.pi)[0] for i in range(K.size)])
    return {"kappa": kap, "mw": mws, "f_dft": f_dft.reshape(K.shape), "f_cross": f_cross.reshape(K.shape)}


# ----------------------------------------------------------------------------------------------
# Experiments
# ----------------------------------------------------------------------------------------------
def _dft_bin(p: ParamSet) -> float:
    """Spacing of the appendix-C frequency axis f = Fs/2·linspace(0, 1, NFFT/2) [Hz]."""
    nfft = 1 << int(math.ceil(math.log2(int(p.v("L_dft")))))
    return p.v("Fs") / 2 / (nfft // 2 - 1)


@experiment(SYSTEM, "free_swing", title="Free swing at 0 V from 160°: frequency by the report's DFT and finer",
            reproduces="seed 003 sec. 3, figs 10-12, appendix C", source=SOURCE, quick=True, cost_s=8.0)
def exp_free_swing(ctx: ExperimentContext) -> ExperimentResult:
    from .. import plots
    t0 = time.perf_counter()
    p = AS_RUN
    res = ExperimentResult(f"{SYSTEM}.free_swing", SYSTEM, "Free swing at 0 V (terminals shorted) from 160°",
                           "seed 003 sec. 3, figs 10-12, appendix C")
    c = constants(p)
    x0 = [p.si("a0_swing"), 0.0, 0.0, 0.0, 0.0]
    runs = {name: free_swing(p, integrator=name) for name in ("euler", "implicitfast", "rk4")}
    eu = runs["euler"]
    xr = ref.integrate(c, x0, eu["t"])                        # DOP853, rtol 1e-11
    f_ref_cross = ref.crossing_frequency(eu["t"], xr[:, 0], math.pi)[0]
    _, amp_ref, f_ref_dft = ref.report_dft(np.degrees(xr[:: eu["every"], 0]), Fs=p.v("Fs"), L=int(p.v("L_dft")))
    f_lin = linear_hanging_frequency(c)
    fine = [r["f_cross"] for r in runs.values()] + [f_ref_cross]
    spread = (max(fine) - min(fine)) / min(fine)
    bin_hz = _dft_bin(p)
    band = grid_swing_frequencies(p) if not ctx.quick else None
    # diagnostic (not a fit): the report's mp without the perpendicular pair 2·mw
    mp_nop = c.mr * c.beta + c.gamma * (c.mm + c.me)
    f_nop = math.sqrt(mp_nop * c.g * c.l / c.Ipa) / (2 * math.pi)
    res.crossval["swing_alpha1_mujoco_vs_reference"] = {
        "max_error": float(np.max(np.abs(eu["x"][:, 0] - xr[:, 0]))), "tolerance": 2e-3, "unit": "rad"}
    res.crossval["swing_frequency_integrator_spread"] = {"max_error": spread, "tolerance": 1e-3, "unit": "relative"}
    src = "seed 003, sec. 3 / fig. 12"
    res.add(Comparison(f"{SYSTEM}.free_swing.f_dft_simulink", SOURCE, src,
                       "free-swing frequency, appendix-C DFT (Fs = 20 Hz, L = 401), vs Simulink", "Hz",
                       0.74, eu["f_dft"], atol=bin_hz / 2, errata="E003-02",
                       note=f"κ = {c.kappa:g}, mw = {c.mw:g} kg; DFT bin {bin_hz:.4f} Hz; reference DFT {f_ref_dft:.4f} Hz"))
    res.add(Comparison(f"{SYSTEM}.free_swing.f_fine_simulink", SOURCE, src,
                       "free-swing frequency, interpolated zero crossings (2 kHz record), vs Simulink", "Hz",
                       0.74, eu["f_cross"], rtol=0.02, errata="E003-02",
                       note=f"reference {f_ref_cross:.5f} Hz; small-amplitude linear model {f_lin:.5f} Hz"))
    res.add(Comparison(f"{SYSTEM}.free_swing.f_fine_working_model", SOURCE, src,
                       "free-swing frequency, zero crossings, vs Working Model 2D", "Hz",
                       0.78, eu["f_cross"], rtol=0.02, errata="E003-02"))
    res.add(Comparison(f"{SYSTEM}.free_swing.solver_difference", SOURCE, "seed 003, sec. 3 and 5.1",
                       "relative frequency difference attributable to the integrator", "-",
                       0.05, spread, rtol=0.5, errata="E003-03",
                       note="report: '5% higher', blamed on ode45 vs Kutta-Merson; here Euler, implicitfast, "
                            "RK4 (MuJoCo) and DOP853 (scipy) agree; 0.74 and 0.78 Hz are adjacent bins "
                            f"({bin_hz:.4f} Hz apart) of the appendix-C DFT"))
    res.metrics.update({"f_dft_hz": {k: r["f_dft"] for k, r in runs.items()},
                        "f_cross_hz": {k: r["f_cross"] for k, r in runs.items()},
                        "f_reference_cross_hz": f_ref_cross, "f_reference_dft_hz": f_ref_dft,
                        "f_linear_small_amplitude_hz": f_lin, "dft_bin_hz": bin_hz,
                        "dft_resolution_1_over_T_hz": p.v("Fs") / p.v("L_dft"),
                        "diagnostic_f_without_perpendicular_mass_hz": f_nop,
                        "kappa": c.kappa, "mw_kg": c.mw})
    if band is not None:
        res.metrics["grid_f_cross_hz_range"] = [float(band["f_cross"].min()), float(band["f_cross"].max())]
        res.metrics["grid_f_dft_hz_range"] = [float(band["f_dft"].min()), float(band["f_dft"].max())]
    res.notes.append("0 V is read as terminals shorted: back-EMF current brakes the wheel relative to the rod.")
    if ctx.plots:
        out = Path(ctx.out_dir)
        fig, axes = plots.new_figure(2, 1, figsize=(7.0, 6.0),
                                     title=f"free swing from 160°, 0 V, κ = {c.kappa:g}, mw = {c.mw:g} kg")
        ax = axes[0, 0]
        ax.plot(eu["t"], np.degrees(eu["x"][:, 0]) - 180, color=plots.COLORS["motor"], label="MuJoCo (Euler)")
        ax.plot(eu["t"], np.degrees(xr[:, 0]) - 180, "--", color=plots.COLORS["reference"], label="reference (DOP853)")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("α1 − 180 [deg]")
        ax.set_title("cf. seed 003 figs 10-11", fontsize=9)
        ax.legend()
        ax = axes[1, 0]
        ax.plot(eu["f"], eu["amp"], marker=".", color=plots.COLORS["motor"], label="MuJoCo, appendix-C DFT")
        ax.plot(eu["f"], amp_ref, "--", color=plots.COLORS["reference"], label="reference, appendix-C DFT")
        for fv, lab in ((0.74, "report: Simulink 0.74 Hz"), (0.78, "report: WM2D 0.78 Hz")):
            ax.axvline(fv, color=plots.COLORS["command"], lw=0.8, ls=":" if fv > 0.75 else "-")
            ax.text(fv, ax.get_ylim()[1] * 0.9 if fv < 0.75 else ax.get_ylim()[1] * 0.75, lab, fontsize=7)
        ax.set_xlim(0, 3)
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel("|Y(f)| [deg]")
        ax.set_title("single-sided amplitude spectrum (cf. seed 003 fig. 12)", fontsize=9)
        ax.legend(loc="center right")
        res.figure(plots.save(fig, out / "pogo_free_swing.png"),
                   "Free swing at 0 V from 160° (cf. seed 003 figs 10-12): time history and the appendix-C spectrum")
    res.runtime_s = time.perf_counter() - t0
    return res


def analytic_transition(c: ref.Constants, h: float):
    """MuJoCo's one-step map about upright under Euler with actearly, from the analytic linear model.

    i⁺ = e·i + (1−e)/R·(V − κ·Km·α̇2),  v⁺ = v + h·(G·q + b·i⁺),  q⁺ = q + h·v⁺,  e = exp(−h·R/L),
    with G, b the position and current columns of :func:`mjarm.reference.pogo.linear_model`.
    Returns (A_d, B_d) in the state order of ``mjd_transitionFD``: (α1, α2, α̇1, α̇2, i).
    """
    Ac, _ = ref.linear_model(c)
    e = math.exp(-h * c.R / c.L)
    ai = np.zeros(5)
    ai[4], ai[3] = e, -(1 - e) / c.R * c.kappa * c.Km
    bi = (1 - e) / c.R
    Av = np.eye(5)[2:4] + h * (Ac[2:4, :4] @ np.eye(4, 5)) + h * np.outer(Ac[2:4, 4], ai)
    Bv = h * Ac[2:4, 4] * bi
    Ad = np.vstack([np.eye(5)[0:2] + h * Av, Av, ai])
    Bd = np.concatenate([h * Bv, Bv, [bi]]).reshape(5, 1)
    return Ad, Bd


@experiment(SYSTEM, "crossval", title="MuJoCo vs the scipy reference: convergence with h, linearisation",
            reproduces="seed 003 sec. 2.3 equations (cross-validation)", source=SOURCE, cost_s=8.0)
def exp_crossval(ctx: ExperimentContext) -> ExperimentResult:
    from .. import plots
    t0 = time.perf_counter()
    p = AS_RUN
    c = constants(p)
    res = ExperimentResult(f"{SYSTEM}.crossval", SYSTEM, "Cross-validation of the MuJoCo model",
                           "seed 003 sec. 2.3 (equations of motion), appendix A2")
    cases = {"swing_0V_160deg_3s": ([math.radians(160), 0, 0, 0, 0], 0.0, 3.0),
             "full_24V_5deg_1s": ([math.radians(5), 0, 0, 0, 0], 24.0, 1.0)}
    hs = [1e-3, 5e-4, 2.5e-4] if ctx.quick else [2e-3, 1e-3, 5e-4, 2.5e-4]
    table = {}
    for name, (x0, V, dur) in cases.items():
        errs = []
        for h in hs:
            tr = mj_run(build(p, timestep=h), x0, duration=dur, volts=V)
            xr = ref.integrate(c, x0, tr.t, volts=V)
            errs.append(float(np.max(np.abs(tr["x"][:, 0] - xr[:, 0]))))
        table[name] = errs
        k = hs.index(TIMESTEP)
        res.crossval[f"{name}_max_alpha1_error_h0.5ms"] = {"max_error": errs[k],
                                                           "tolerance": 1e-3 if V == 0 else 2e-2, "unit": "rad"}
        res.crossval[f"{name}_error_ratio_per_halving"] = {
            "max_error": float(max(abs(errs[i] / errs[i + 1] - 2.0) for i in range(len(errs) - 1))),
            "tolerance": 0.2, "unit": "|ratio − 2| (first order)"}
    worst = 0.0
    for kappa, mw in ((8.0, 0.26), (4.0, 0.14), (10.0, 0.34)):
        m = build(p, kappa=kappa, mw=mw)
        d = mujoco.MjData(m)
        set_state(m, d, [0.0] * 5)
        A = np.zeros((5, 5))
        B = np.zeros((5, 1))
        mujoco.mjd_transitionFD(m, d, 1e-6, 1, A, B, None, None)
        Ad, Bd = analytic_transition(constants(p, kappa=kappa, mw=mw), m.opt.timestep)
        worst = max(worst, float(np.abs(A - Ad).max()), float(np.abs(B - Bd).max()))
    res.crossval["transitionFD_vs_analytic_linear_model"] = {"max_error": worst, "tolerance": 1e-8, "unit": "-"}
    res.metrics.update({"timesteps_s": hs, "max_alpha1_error_rad": table, "integrator": "euler",
                        "why_euler": "dcmotor current exact under Euler/implicitfast, first order under RK4"})
    if ctx.plots:
        fig, axes = plots.new_figure(1, 1, figsize=(5.5, 4.0), title="largest α1 error, MuJoCo (Euler) vs DOP853")
        ax = axes[0, 0]
        for name, errs in table.items():
            ax.loglog(hs, errs, marker="o", label=name)
        ax.loglog(hs, [table["swing_0V_160deg_3s"][0] * h / hs[0] for h in hs], ":",
                  color=plots.COLORS["reference"], label="∝ h")
        ax.set_xlabel("timestep h [s]")
        ax.set_ylabel("max |α1 − α1_ref| [rad]")
        ax.legend()
        res.figure(plots.save(fig, Path(ctx.out_dir) / "pogo_convergence.png"),
                   "Convergence of the MuJoCo model to the reference of the report's equations (sec. 2.3)")
    res.runtime_s = time.perf_counter() - t0
    return res


@experiment(SYSTEM, "feasibility", title="Largest recoverable initial angle over gear ratio and wheel mass",
            reproduces="seed 003 sec. 2.1/2.4, figs 7-8, appendix A2", source=SOURCE, cost_s=30.0)
def exp_feasibility(ctx: ExperimentContext) -> ExperimentResult:
    t0 = time.perf_counter()
    res = ExperimentResult(f"{SYSTEM}.feasibility", SYSTEM, "Feasibility: largest initial angle from which full "
                           "voltage brings the rod upright", "seed 003 sec. 2.1/2.4, figs 7-8, appendix A2")
    p = AS_RUN
    kap, mws = grid_axes(p)
    grid = GridRollout(p, kap, mws)
    try:
        mj24 = feasibility_map(p, volts=PUBLISHED.si("V_feas"), fine_deg=0.05, grid=grid)
        mj12 = feasibility_map(p, volts=p.si("V_feas"), fine_deg=None, grid=grid)
    finally:
        grid.close()
    rf24 = feasibility_map(p, volts=PUBLISHED.si("V_feas"), engine="reference", fine_deg=0.01)
    rf12 = feasibility_map(p, volts=p.si("V_feas"), engine="reference", fine_deg=0.01)
    wide = feasibility_map(PUBLISHED, engine="reference", fine_deg=0.01) if not ctx.quick else None
    step = p.v("a_hi") / 2 ** 8
    d_coarse = np.abs(mj24["max_angle_deg"] - rf24["max_angle_deg"])
    res.crossval["feasibility_coarse_map_mujoco_vs_reference"] = {
        "max_error": float(d_coarse.max()), "tolerance": step, "unit": "deg",
        "cells_differing": int(np.count_nonzero(d_coarse))}
    res.crossval["feasibility_fine_map_mujoco_vs_reference"] = {
        "max_error": float(np.max(np.abs(mj24["fine_angle_deg"] - rf24["fine_angle_deg"]))), "tolerance": 0.1,
        "unit": "deg"}
    src = "seed 003, sec. 2.1 ('maximum angle of 8 degrees') and figs 7-8"
    b12, b24 = mj12["max_angle_best"], mj24["max_angle_best"]
    res.add(Comparison(f"{SYSTEM}.feasibility.max_angle", SOURCE, src,
                       "largest recoverable initial angle, appendix bisection (0.5°)", "deg", 8.0,
                       b12["angle_deg"], b24["angle_deg"], atol=0.5, errata="E003-04",
                       note=f"as-run = the listing's Vm = 12 V step; text params = 24 V; the report's 'about 8°' lies "
                            f"between; fine bisection at 24 V: {mj24['fine_angle_best']['angle_deg']:.3f}° (MuJoCo), "
                            f"{rf24['fine_angle_best']['angle_deg']:.3f}° (reference)"))
    fb = rf24["fine_angle_best"]
    res.add(Comparison(f"{SYSTEM}.feasibility.best_ratio", SOURCE, "seed 003, sec. 2.4 / fig. 7",
                       "inertia ratio Imc/Ipa at the maximum (fine bisection, 24 V)", "-", 0.02,
                       mj24["fine_angle_best"]["ratio"], fb["ratio"], atol=0.0025,
                       note="the surface is flat near its top (within 0.2° over a wide band); the argmax is "
                            "ill-conditioned: second value = reference"))
    res.add(Comparison(f"{SYSTEM}.feasibility.best_gear", SOURCE, "seed 003, sec. 2.4 / fig. 8",
                       "gear ratio at the maximum (fine bisection, 24 V)", "-", [7.0, 10.0],
                       mj24["fine_angle_best"]["kappa"], fb["kappa"],
                       note="source value is the band 'between 7 and 10'"))
    if wide is not None:
        wb = wide["fine_angle_best"]
        res.add(Comparison(f"{SYSTEM}.feasibility.best_gear_text_range", SOURCE, "seed 003, sec. 2.4",
                           "gear ratio at the maximum over the text's range κ = 1..40 (reference, 24 V)", "-",
                           [7.0, 10.0], wb["kappa"], note=f"max {wb['angle_deg']:.3f}° at mw = {wb['mw']:g} kg"))
        res.metrics["text_range_best"] = wb
    res.metrics.update({
        "mujoco_24V": {"best_coarse": b24, "best_fine": mj24["fine_angle_best"], "runtime_s": mj24["runtime_s"],
                       "physics_steps": mj24["physics_steps"], "simulations": mj24["simulations"]},
        "mujoco_12V": {"best_coarse": b12, "runtime_s": mj12["runtime_s"], "physics_steps": mj12["physics_steps"]},
        "reference_24V": {"best_coarse": rf24["max_angle_best"], "best_fine": rf24["fine_angle_best"]},
        "reference_12V": {"best_coarse": rf12["max_angle_best"], "best_fine": rf12["fine_angle_best"]},
        "kappa": kap, "mw_kg": mws, "ratio": mj24["ratio"],
        "map_24V_fine_deg": mj24["fine_angle_deg"], "map_24V_coarse_deg": mj24["max_angle_deg"],
        "map_12V_coarse_deg": mj12["max_angle_deg"], "duration_s": FEAS_DURATION})
    out = Path(ctx.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    import json
    from ..results import jsonable
    (out / "pogo_feasibility_map.json").write_text(json.dumps(jsonable({
        "kappa": kap, "mw_kg": mws, "inertia_ratio": mj24["ratio"], "duration_s": FEAS_DURATION,
        "mujoco": {"24V_coarse_deg": mj24["max_angle_deg"], "24V_fine_deg": mj24["fine_angle_deg"],
                   "12V_coarse_deg": mj12["max_angle_deg"]},
        "reference": {"24V_fine_deg": rf24["fine_angle_deg"], "12V_fine_deg": rf12["fine_angle_deg"]}})))
    if ctx.plots:
        for fm, stem, what in ((mj24, "pogo_feasibility_24V", "24 V (text)"),
                               (mj12, "pogo_feasibility_12V", "12 V (listing's Vm)")):
            s, sides = plot_feasibility(fm, out, stem)
            res.figure(s, f"Largest recoverable angle over inertia ratio and gear ratio, {what} (cf. seed 003 fig. 7)")
            res.figure(sides, f"Side views of the surface, {what} (cf. seed 003 figs 7-8)")
    res.runtime_s = time.perf_counter() - t0
    return res


# ----------------------------------------------------------------------------------------------
# Beyond the report: balancing (bang-bang recovery on a switching curve + discrete LQR)
# ----------------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class SensorModel:
    """The appendix-A2 measurement chain, vectorised over a batch.

    * motor encoder, ``encoder_res`` counts per motor revolution (motor angle κ·α2); wheel speed by
      the count difference over Ts (resolution 2π/(512·κ·Ts) rad/s);
    * gyro: VsecperDeg·gyro_gain volts per deg/s into an ``nbits`` ADC spanning ±2.5 V (so ±50 °/s);
    * accelerometer at acc·l along the rod, tangential channel a_x: read as ±20 m/s² onto the
      ±2.5 V ADC span (the listing's ``acc_gain = (2.5/20)/(VperG*g)``); tilt = asin(−a_x/g);
    * angle estimate: complementary filter θ̂ ← λ(θ̂ + ω_gyro·Ts) + (1 − λ)·θ_acc, λ = 0.98.
    ``ideal=True`` bypasses all of it (true α1, α̇1, α̇2).
    """

    Ts: float
    kappa: float
    counts: float
    gyro_v_per_rad_s: float
    adc_lsb: float
    adc_half: float = 2.5
    acc_full_scale: float = 20.0
    g: float = 9.807
    lam: float = 0.98
    ideal: bool = False

    @classmethod
    def from_params(cls, p: ParamSet, *, kappa: float, ideal: bool = False) -> "SensorModel":
        return cls(Ts=p.si("Ts"), kappa=kappa, counts=p.si("encoder_res"),
                   gyro_v_per_rad_s=p.si("VsecperDeg") * p.si("gyro_gain"),
                   adc_lsb=5.0 / 2 ** int(p.v("nbits")), g=p.si("g"), ideal=ideal)

    # Each function takes arrays (or numbers) and, given ``out`` (a float array of the input's shape),
    # writes into it without allocating (the sampled law's path); the operations and their order are
    # the same either way, so both give the same floats.
    def adc(self, v, out=None):
        """``nbits`` ADC over ±adc_half volts: round(clip(v, −h, h − lsb)/lsb)·lsb."""
        out = np.maximum(v, -self.adc_half, out=_buffer(v, out))
        np.minimum(out, self.adc_half - self.adc_lsb, out=out)
        np.divide(out, self.adc_lsb, out=out)
        np.rint(out, out=out)
        return np.multiply(out, self.adc_lsb, out=out)

    def encoder_counts(self, alpha2, out=None):
        """Whole encoder counts of the motor angle κ·α2."""
        out = np.multiply(alpha2, self.kappa, out=_buffer(alpha2, out))
        np.multiply(out, self.counts, out=out)
        np.divide(out, 2 * math.pi, out=out)
        return np.floor(out, out=out)

    def gyro(self, rate, out=None):
        """Rod rate through the gyro and its ADC [rad/s]."""
        out = np.multiply(rate, self.gyro_v_per_rad_s, out=_buffer(rate, out))
        self.adc(out, out=out)
        return np.divide(out, self.gyro_v_per_rad_s, out=out)

    def tilt(self, ax, out=None):
        """Rod tilt [rad] from the accelerometer's tangential channel through its ADC: asin(−a_x/g)."""
        out = np.multiply(ax, self.adc_half, out=_buffer(ax, out))
        np.divide(out, self.acc_full_scale, out=out)
        self.adc(out, out=out)
        np.multiply(out, self.acc_full_scale, out=out)
        np.divide(out, self.adc_half, out=out)
        np.negative(out, out=out)
        np.divide(out, self.g, out=out)
        np.maximum(out, -1.0, out=out)
        np.minimum(out, 1.0, out=out)
        return np.arcsin(out, out=out)


def _buffer(x, out):
    """``out``, or a new float array holding ``x`` (0-d for a number) for the in-place steps."""
    return np.array(x, float) if out is None else out


class BalanceLaw:
    """Hybrid balancing law at sample time Ts, vectorised over a batch of n pendulums.

    Recovery (curve following, cf. seed 000 eq. 3.14): commanded rod rate on the switching curve
    Ẋ = −sign(α̂1)·A·sqrt|α̂1|, A = sqrt(2·a_dec), and a saturating amplifier
    V = LIMIT(−Vmax, Vmax, K2·(α̂̇1 − Ẋ)); once |α̂1| < ``handover`` the mode latches to holding:
    discrete LQR (python-control ``dlqr`` on the ZOH discretisation at Ts of the report's 3rd-order
    model, states (α1, α̇1, α̇2), input V), V = LIMIT(−Vmax, Vmax, −K·x̂).
    """

    def __init__(self, c: ref.Constants, sensors: SensorModel, *, vmax: float = 24.0, mode: str = "bangbang",
                 handover_deg: float = 1.0, a_dec_fraction: float = 0.5, k2: float = 240.0,
                 q=(1.0 / math.radians(1.0) ** 2, 1.0 / math.radians(20.0) ** 2, 1.0 / 200.0 ** 2)):
        import control
        if mode not in ("bangbang", "lqr"):
            raise ParameterError("--controller", mode, "'none', 'bangbang' or 'lqr'")
        self.c, self.s, self.vmax, self.mode = c, sensors, float(vmax), mode
        A, B = ref.linear_model(c, with_current=False)
        sysd = control.c2d(control.ss(A, B, np.eye(3), np.zeros((3, 1))), sensors.Ts, "zoh")
        K, _, E = control.dlqr(sysd.A, sysd.B, np.diag(q), np.array([[1.0 / vmax ** 2]]))
        self.K = np.asarray(K, float).ravel()
        self.closed_loop_poles = np.asarray(E)
        a_dec = a_dec_fraction * c.kappa * c.Km * vmax / (c.R * c.Ipa)
        self.A_curve = math.sqrt(2.0 * a_dec)
        self.k2 = float(k2)
        self.handover = math.radians(handover_deg)

    def reset(self, alpha2, ax):
        """Initialise the estimators from the first measurement (arrays of shape (n,)) and the buffers
        every sample writes into (a sample allocates nothing)."""
        n = np.shape(alpha2)[0]
        # new arrays of shape (n,) (a scalar or (1,) measurement is the same for every pendulum)
        self.count_prev = np.broadcast_to(self.s.encoder_counts(alpha2), (n,)).copy()
        self.theta = np.broadcast_to(self.s.tilt(ax), (n,)).copy()
        self.holding = np.full(n, self.mode == "lqr")
        self._cnt, self._w1, self._w2, self._tilt = (np.zeros(n) for _ in range(4))
        self._abs, self._tmp, self._xdot, self._vlqr, self._vbb = (np.zeros(n) for _ in range(5))
        self._near = np.zeros(n, bool)
        self.last = np.zeros(n)

    def estimate(self, a1, w1, a2, w2, ax):
        """(θ̂, ω̂1, ω̂2) at this sample: encoder-difference wheel speed, ADC'd gyro, complementary filter.

        Returns the law's buffers (overwritten by the next sample); with ideal sensors the inputs."""
        if self.s.ideal:
            return a1, w1, w2
        s = self.s
        cnt = s.encoder_counts(a2, out=self._cnt)
        w2_hat = np.subtract(cnt, self.count_prev, out=self._w2)
        np.multiply(w2_hat, 2 * math.pi / s.counts, out=w2_hat)
        np.divide(w2_hat, s.kappa * s.Ts, out=w2_hat)
        self.count_prev, self._cnt = cnt, self.count_prev          # this sample's counts are next one's previous
        w1_hat = s.gyro(w1, out=self._w1)
        # θ̂ ← λ(θ̂ + ω̂1·Ts) + (1 − λ)·θ_acc
        np.multiply(w1_hat, s.Ts, out=self._tmp)
        np.add(self.theta, self._tmp, out=self._tmp)
        np.multiply(self._tmp, s.lam, out=self._tmp)
        np.multiply(s.tilt(ax, out=self._tilt), 1 - s.lam, out=self._tilt)
        np.add(self._tmp, self._tilt, out=self.theta)
        return self.theta, w1_hat, w2_hat

    def __call__(self, a1, w1, a2, w2, ax):
        """Terminal voltage for the next sample period, shape (n,): the law's buffer :attr:`last`,
        overwritten by the next call (copy it to keep it)."""
        th, w1h, w2h = self.estimate(a1, w1, a2, w2, ax)
        abs_th = np.abs(th, out=self._abs)
        self.holding |= np.less(abs_th, self.handover, out=self._near)
        v_lqr, tmp = self._vlqr, self._tmp                       # −(K0·θ̂ + K1·ω̂1 + K2·ω̂2)
        np.multiply(th, self.K[0], out=v_lqr)
        np.add(v_lqr, np.multiply(w1h, self.K[1], out=tmp), out=v_lqr)
        np.add(v_lqr, np.multiply(w2h, self.K[2], out=tmp), out=v_lqr)
        np.negative(v_lqr, out=v_lqr)
        xdot = np.sign(th, out=self._xdot)                       # Ẋ = −sign(θ̂)·A·sqrt|θ̂|
        np.negative(xdot, out=xdot)
        np.multiply(xdot, self.A_curve, out=xdot)
        np.multiply(xdot, np.sqrt(abs_th, out=tmp), out=xdot)
        v_bb = np.subtract(w1h, xdot, out=self._vbb)             # K2·(ω̂1 − Ẋ)
        np.multiply(v_bb, self.k2, out=v_bb)
        v = self.last
        np.copyto(v, v_bb)
        np.copyto(v, v_lqr, where=self.holding)
        np.maximum(v, -self.vmax, out=v)
        return np.minimum(v, self.vmax, out=v)


# "Holding upright": |α1| < 2° from the settling time on.  After a recovery from the feasibility angle
# the wheel spins near the motor's no-load speed; to brake it the rod must lean against the braking
# torque (lean ≈ T_brake/(mp·g·l)), which the LQR does at about 1° for several seconds (its slowest
# closed-loop pole, |z| = 0.9975 at Ts = 10 ms, τ ≈ 4 s).  A 1° band would sit on that lean.
HOLD_BAND_DEG = 2.0


class SampledController:
    """Runs a :class:`BalanceLaw` (n = 1) every Ts inside :func:`mjarm.sim.simulate` (ZOH)."""

    def __init__(self, model, law: BalanceLaw):
        self.law = law
        self.drive = DCMotorDrive(model, ["motor"])
        self.every = steps_per_sample(law.s.Ts, model.opt.timestep)
        self.qa, self.qw, self.da, self.dw = _ids(model)
        self.acc_adr = int(model.sensor("accel").adr[0])
        self.k = 0
        self.u = np.zeros(1)

    def _meas(self, data):
        return (data.qpos[self.qa:self.qa + 1], data.qvel[self.da:self.da + 1], data.qpos[self.qw:self.qw + 1],
                data.qvel[self.dw:self.dw + 1], data.sensordata[self.acc_adr:self.acc_adr + 1])

    def reset(self, model, data) -> None:
        mujoco.mj_forward(model, data)
        m = self._meas(data)
        self.law.reset(m[2], m[4])
        self.k = 0

    def __call__(self, model, data) -> None:
        if self.k % self.every == 0:
            self.u[:] = self.law(*self._meas(data))
            self.drive.apply(data, self.u)
        self.k += 1


def make_law(p: ParamSet = AS_RUN, *, mode: str = "bangbang", ideal: bool = False, kappa=None, mw=None,
             vmax=None) -> BalanceLaw:
    c = constants(p, **({"kappa": kappa} if kappa is not None else {}), **({"mw": mw} if mw is not None else {}))
    return BalanceLaw(c, SensorModel.from_params(p, kappa=c.kappa, ideal=ideal),
                      vmax=p.si("Vmax") if vmax is None else vmax, mode=mode)


def balance_batch(p: ParamSet, a0_rad, w0, *, mode: str = "bangbang", ideal: bool = False, duration: float = 3.0,
                  timestep: float = TIMESTEP, impulse=None, nthread: int = 2) -> dict:
    """Closed-loop runs from many initial (α1, α̇1) at once: rollouts of Ts, the law vectorised.

    ``impulse``: optional array of angular impulses H [N·m·s] on the rod at t = 0 (the pendulum at
    rest otherwise).  With M = [[Ipa + Imc, Imc], [Imc, Imc]], M·Δq̇ = (H, 0) gives
    Δα̇1 = H/Ipa and Δα̇2 = −H/Ipa (the wheel keeps its absolute speed).
    Returns recovered flags, settling times (|α1| < HOLD_BAND_DEG to the end), final states and peaks.
    Runs use a copy of the model with only the accelerometer sensor (sensors do not act on the
    dynamics); the wheel/rod states are read from the rollout's full physics state.
    """
    from mujoco import rollout
    a0_chk = np.asarray(a0_rad, float).ravel()
    for name, arr in (("a0_rad", a0_chk), ("w0", np.asarray(w0, float)),
                      ("impulse", np.asarray(0.0 if impulse is None else impulse, float))):
        if not np.all(np.isfinite(arr)):
            raise ParameterError(name, arr.tolist() if arr.size < 8 else f"array with {int((~np.isfinite(arr)).sum())} "
                                 "non-finite entries", "finite numbers")
    if not np.all(np.abs(a0_chk) <= math.pi):
        raise ParameterError("a0_rad", float(np.max(np.abs(a0_chk))), "angles in [-pi, pi] rad")
    check_finite_number("duration", duration, lo=p.si("Ts"), hi=DURATION_MAX_S)     # at least one sample
    spec = build_spec(p, timestep=timestep)
    for s in list(spec.sensors):                 # keep only what the law reads (same dynamics)
        if s.name != "accel":
            spec.delete(s)
    model = compile_spec(spec)
    a0 = np.asarray(a0_rad, float).ravel()
    w0 = np.broadcast_to(np.asarray(w0, float), a0.shape).copy()
    law = make_law(p, mode=mode, ideal=ideal)
    w20 = np.zeros(a0.shape)
    if impulse is not None:
        dw = np.broadcast_to(np.asarray(impulse, float), a0.shape) / law.c.Ipa
        w0, w20 = w0 + dw, w20 - dw
    n = a0.size
    qa, qw, da, dw = _ids(model)
    spec_full = mujoco.mjtState.mjSTATE_FULLPHYSICS
    nstate = mujoco.mj_stateSize(model, spec_full)
    d = mujoco.MjData(model)
    state = np.zeros((n, nstate))
    acc = np.zeros(n)
    sadr = int(model.sensor("accel").adr[0])
    for i in range(n):
        set_state(model, d, [a0[i], 0.0, w0[i], w20[i], 0.0])
        mujoco.mj_getState(model, d, state[i], spec_full)
        acc[i] = d.sensordata[sadr]
    col = {"a1": 1 + qa, "a2": 1 + qw, "w1": 1 + model.nq + da, "w2": 1 + model.nq + dw,
           "i": 1 + model.nq + model.nv + int(model.actuator("motor").actadr[0])}
    law.reset(state[:, col["a2"]], acc)
    every = steps_per_sample(law.s.Ts, timestep)
    nsamp = int(round(duration / law.s.Ts))
    peak = {"abs_a1": np.abs(a0), "abs_w2": np.zeros(n), "abs_i": np.zeros(n), "abs_v": np.zeros(n)}
    fell = np.zeros(n, bool)
    settle_t = np.full(n, np.nan)
    datas = [mujoco.MjData(model) for _ in range(nthread)]
    band = math.radians(HOLD_BAND_DEG)
    models = [model] * n
    st = np.zeros((n, every, nstate))
    sd = np.zeros((n, every, model.nsensordata))
    ctrl = np.zeros((n, every, model.nu))
    with rollout.Rollout(nthread=nthread) as pool:
        for k in range(nsamp):
            v = law(state[:, col["a1"]], state[:, col["w1"]], state[:, col["a2"]], state[:, col["w2"]], acc)
            ctrl[:] = v[:, None, None]
            pool.rollout(models, datas, np.ascontiguousarray(state), ctrl, nstep=every, skip_checks=True,
                         state=st, sensordata=sd)
            state = st[:, -1, :].copy()
            # MuJoCo resets a diverged simulation to t = 0 and the upright qpos0, which would read as a
            # recovery: the state's clock (column 0) must have advanced by every step of the sample
            bad = ~(np.abs(state[:, 0] - (k + 1) * every * timestep) < 0.5 * timestep) | \
                ~np.all(np.isfinite(state), axis=1)
            if bad.any():
                raise NonFiniteStateError(SYSTEM, (k + 1) * law.s.Ts, f"balance_batch simulation "
                                          f"{int(np.flatnonzero(bad)[0])} (MuJoCo reset its diverged state)")
            acc = sd[:, -1, sadr]
            a1 = st[:, :, col["a1"]]
            peak["abs_a1"] = np.maximum(peak["abs_a1"], np.abs(a1).max(axis=1))
            peak["abs_w2"] = np.maximum(peak["abs_w2"], np.abs(st[:, :, col["w2"]]).max(axis=1))
            peak["abs_i"] = np.maximum(peak["abs_i"], np.abs(st[:, :, col["i"]]).max(axis=1))
            peak["abs_v"] = np.maximum(peak["abs_v"], np.abs(v))
            fell |= np.abs(a1).max(axis=1) > math.pi / 2
            inside = np.abs(a1).max(axis=1) < band
            settle_t = np.where(~inside, np.nan, np.where(np.isnan(settle_t), (k + 1) * law.s.Ts, settle_t))
    final = state[:, col["a1"]]
    ok = (~fell) & (np.abs(final) < band) & ~np.isnan(settle_t)
    return {"a0": a0, "w0": w0, "recovered": ok, "final_a1": final, "settle_s": settle_t,
            "peak_abs_alpha1": peak["abs_a1"], "peak_motor_speed": peak["abs_w2"] * law.c.kappa,
            "peak_current": peak["abs_i"], "peak_voltage": peak["abs_v"], "final_w2": state[:, col["w2"]],
            "law": law}


def design_feasibility_angle(p: ParamSet = AS_RUN, *, volts: float | None = None, fine_deg: float = 0.01) -> float:
    """Largest recoverable angle [deg] under full voltage at the set's own (κ, mw) (MuJoCo, fine bisection)."""
    V = p.si("Vmax") if volts is None else volts
    fm = feasibility_map(p, volts=V, kappas=[p.si("kappa")], mws=[p.si("mw")], fine_deg=fine_deg)
    return float(fm["fine_angle_deg"][0, 0])


def run_recovery(p: ParamSet = AS_RUN, *, a0_deg: float, mode: str = "bangbang", ideal: bool = False,
                 duration: float = 4.0, kappa=None, mw=None, timestep: float = TIMESTEP):
    """One closed-loop MuJoCo run from rest at a0 (single-run path through mjarm.sim.simulate)."""
    m = build(p, kappa=kappa, mw=mw, timestep=timestep)
    law = make_law(p, mode=mode, ideal=ideal, kappa=kappa, mw=mw)
    tr = mj_run(m, [math.radians(a0_deg), 0.0, 0.0, 0.0, 0.0], duration=duration,
                controller=SampledController(m, law))
    return tr, law, m


def _settle(t, a1_deg, band_deg: float) -> float:
    """First time after which |α1| stays below ``band_deg`` (nan if it is outside at the end)."""
    outside = np.flatnonzero(np.abs(a1_deg) >= band_deg)
    if not len(outside):
        return 0.0
    return float(t[outside[-1] + 1]) if outside[-1] + 1 < len(t) else float("nan")


def recovery_metrics(tr, kappa: float, *, band_deg: float = HOLD_BAND_DEG) -> dict:
    """Metrics of one run: ``settle_time_s`` in the ``band_deg`` band (default HOLD_BAND_DEG = 2°),
    ``settle_time_1deg_s`` in a 1° band (nan while the rod still leans ~1° to brake the wheel)."""
    x = tr["x"]
    a1 = np.degrees(x[:, 0])
    side = 1.0 if a1[0] >= 0.0 else -1.0        # upright is reached when α1 reaches 0 from its start side
    below = np.flatnonzero(side * a1 <= 0.0)
    return {"reached_upright": bool(len(below)), "time_to_upright_s": float(tr.t[below[0]]) if len(below) else None,
            "settle_time_s": _settle(tr.t, a1, band_deg), "settle_time_1deg_s": _settle(tr.t, a1, 1.0),
            "final_angle_deg": float(a1[-1]), "min_angle_deg": float(a1.min()),
            "max_abs_angle_deg": float(np.abs(a1).max()), "fell": bool(np.any(np.abs(a1) > 90.0)),
            "peak_current_A": float(np.abs(x[:, 4]).max()), "peak_voltage_V": float(np.abs(tr["V"]).max()),
            "peak_motor_speed_rpm": float(np.abs(x[:, 3]).max() * kappa / RPM),
            "final_wheel_speed_rad_s": float(x[-1, 3])}


@experiment(SYSTEM, "balance", title="Beyond the report: recovery from the feasibility angle and holding upright",
            reproduces="seed 003 sec. 5 (next step: a controller), appendix A2 sensor models", source=SOURCE,
            cost_s=20.0)
def exp_balance(ctx: ExperimentContext) -> ExperimentResult:
    from .. import plots
    t0 = time.perf_counter()
    p = AS_RUN
    c = constants(p)
    res = ExperimentResult(f"{SYSTEM}.balance", SYSTEM, "Balancing controller: bang-bang recovery + discrete LQR",
                           "beyond seed 003 (its stated next step)")
    a_feas = design_feasibility_angle(p)
    tr, law, m = run_recovery(p, a0_deg=a_feas, mode="bangbang")
    met = recovery_metrics(tr, c.kappa)
    tr_i, _, _ = run_recovery(p, a0_deg=a_feas, mode="bangbang", ideal=True)
    met_i = recovery_metrics(tr_i, c.kappa)
    na, nw = (9, 7) if ctx.quick else (17, 13)
    A0, W0 = np.meshgrid(np.linspace(-12, 12, na), np.linspace(-60, 60, nw), indexing="ij")
    roa = balance_batch(p, np.radians(A0.ravel()), np.radians(W0.ravel()), mode="bangbang", duration=2.5)
    rec = roa["recovered"].reshape(A0.shape)
    j0 = int(np.argmin(np.abs(W0[0])))
    at_rest = A0[:, j0][rec[:, j0]]
    roa_rest = float(np.min(np.abs(A0[:, j0][~rec[:, j0]]))) if (~rec[:, j0]).any() else float("inf")
    kicks = np.linspace(0.0, 0.4, 41)                      # N·m·s
    imp = balance_batch(p, np.zeros_like(kicks), 0.0, impulse=kicks, mode="bangbang", duration=2.5)
    okk = imp["recovered"]
    first_fail = int(np.argmin(okk)) if not okk.all() else len(kicks)
    h_max = float(kicks[first_fail - 1]) if first_fail > 0 else 0.0
    nls = c.no_load_speed / RPM
    res.metrics.update({"design": {"kappa": c.kappa, "mw_kg": c.mw, "Vmax": p.si("Vmax"), "Ts_s": p.si("Ts")},
                        "lqr_gain_V_per_state": law.K, "lqr_closed_loop_poles_abs": np.abs(law.closed_loop_poles),
                        "feasibility_angle_deg": a_feas, "recovery_with_sensors": met, "recovery_ideal_sensors": met_i,
                        "roa_largest_angle_at_rest_deg": float(np.max(np.abs(at_rest))) if len(at_rest) else 0.0,
                        "roa_first_failure_at_rest_deg": roa_rest, "roa_recovered_fraction": float(rec.mean()),
                        "largest_impulse_rejected_Nms": h_max, "impulse_grid_step_Nms": float(kicks[1] - kicks[0]),
                        "motor_no_load_speed_rpm": nls})
    res.crossval["recovery_sensor_vs_ideal_settle_s"] = {
        "max_error": abs((met["settle_time_s"] or 0) - (met_i["settle_time_s"] or 0)), "tolerance": 0.5, "unit": "s"}
    res.notes.append(f"recovered from the feasibility angle {a_feas:.2f}° with sensor models: {met['reached_upright']} "
                     f"and held within {HOLD_BAND_DEG:g}° after {met['settle_time_s']:.2f} s; peak motor speed "
                     f"{met['peak_motor_speed_rpm']:.0f} rpm vs no-load {nls:.0f} rpm")
    if ctx.plots:
        out = Path(ctx.out_dir)
        fig, axes = plots.new_figure(3, 1, figsize=(7.0, 6.5), sharex=True,
                                     title=f"recovery from {a_feas:.2f}° (κ = {c.kappa:g}, mw = {c.mw:g} kg, sensors on)")
        axes[0, 0].plot(tr.t, np.degrees(tr["x"][:, 0]), color=plots.COLORS["motor"], label="α1 (sensors)")
        axes[0, 0].plot(tr_i.t, np.degrees(tr_i["x"][:, 0]), "--", color=plots.COLORS["reference"], label="α1 (ideal)")
        axes[0, 0].set_ylabel("α1 [deg]")
        axes[0, 0].legend()
        axes[1, 0].plot(tr.t, tr["V"], color=plots.COLORS["command"])
        axes[1, 0].set_ylabel("V [V]")
        axes[2, 0].plot(tr.t, tr["x"][:, 3] * c.kappa / RPM, color=plots.COLORS["model"], label="motor speed")
        axes[2, 0].axhline(nls, color=plots.COLORS["reference"], ls=":", label="no-load speed")
        axes[2, 0].set_ylabel("motor speed [rpm]")
        axes[2, 0].set_xlabel("time [s]")
        axes[2, 0].legend()
        res.figure(plots.save(fig, out / "pogo_balance_recovery.png"),
                   "Recovery from the feasibility angle and holding (beyond seed 003)")
        fig, axes = plots.new_figure(1, 1, figsize=(6.0, 4.2), title="region of attraction (bang-bang + LQR, sensors on)")
        ax = axes[0, 0]
        ax.pcolormesh(A0, W0, rec.astype(float), shading="nearest", cmap="RdYlGn", vmin=0, vmax=1)
        ax.axvline(a_feas, color="k", ls="--", lw=0.8)
        ax.axvline(-a_feas, color="k", ls="--", lw=0.8, label="feasibility angle (full voltage, at rest)")
        ax.set_xlabel("initial α1 [deg]")
        ax.set_ylabel("initial α̇1 [deg/s]")
        ax.legend(loc="upper right")
        res.figure(plots.save(fig, out / "pogo_region_of_attraction.png"),
                   f"Initial states recovered to |α1| < {HOLD_BAND_DEG:g}° and held to t = 2.5 s (green) (beyond seed 003)")
    if ctx.video:
        vid = render_recovery(tr, Path(ctx.out_dir) / "pogo_recovery.mp4", p, label=f"recovery from {a_feas:.1f} deg")
        res.videos.append({"path": vid["path"], "poster": vid.get("poster"), "caption": "recovery from the feasibility angle"})
    res.runtime_s = time.perf_counter() - t0
    return res


def render_recovery(tr, path, p: ParamSet = AS_RUN, *, label: str = "", time_scale: float = 1.0) -> dict:
    """Render a recorded run (camera ``side`` of scene.xml) with mjarm.render.render_states."""
    from ..render import render_states
    m = build(p, scene=True)
    qpos = tr["x"][:, :2]
    return render_states(m, tr.t, qpos, path, camera="side", time_scale=time_scale, label=label or "pogo",
                         width=320, height=240, fps=15)


# ----------------------------------------------------------------------------------------------
# CLI: mjarm run pogo
# ----------------------------------------------------------------------------------------------
def add_run_arguments(parser) -> None:
    parser.add_argument("--angle", default=5.0, help="initial rod angle from upright [deg]")
    parser.add_argument("--gear", default=None, help="gear ratio κ (default 8)")
    parser.add_argument("--wheel-mass", default=None, dest="wheel_mass", help="mass of one wheel mw [kg] (default 0.26)")
    parser.add_argument("--voltage", default=None,
                        help="open loop (--controller none): constant terminal voltage toward upright [V] (default 24); "
                             "closed loop: amplifier saturation [V]")
    parser.add_argument("--controller", default="none", help="none | bangbang | lqr")
    parser.add_argument("--duration", default=None, help="simulated time [s] (default 2 open loop, 4 closed)")
    parser.add_argument("--ideal-sensors", action="store_true", help="closed loop with true states (no sensor models)")
    parser.add_argument("--params", default="as-run", help="as-run (appendix A2, default) | published (text)")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="override a parameter in the source's units (e.g. --set Rm=2.2; see mjarm params pogo); repeatable, each NAME once")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--plots", default=None, metavar="DIR", help="write the time-history plot here")
    parser.add_argument("--video", default=None, metavar="FILE", help="render the run to an mp4 (OSMesa)")


#: parameters a single ``mjarm run pogo`` never reads (the free swing's, the feasibility study's)
RUN_UNUSED = ("a0_swing", "Fs", "L_dft", "accuracy", "a_hi", "V_feas", "kappa_min", "kappa_max",
              "wheel_mass_min", "wheel_mass_max")
#: the sensor models' parameters (read by the closed loops with sensor models only)
SENSOR_PARAMS = ("Ts", "encoder_res", "VsecperDeg", "gyro_gain", "nbits")


def _resolve(args):
    base = param_set(getattr(args, "params", "as-run"))
    (p,) = apply_set_arguments(getattr(args, "set", None), base)
    refuse_overrides(p, base, RUN_UNUSED, "the free-swing / feasibility studies' (mjarm reproduce, mjarm sweep pogo)")
    if args.controller == "none":
        refuse_overrides(p, base, SENSOR_PARAMS, "the sensor models', read by --controller bangbang or lqr")
        if args.ideal_sensors:
            raise ParameterError("--ideal-sensors", True, "only with --controller bangbang or lqr (the open loop "
                                 "reads no sensors)")
    if args.gear is not None:
        refuse_overrides(p, base, ("kappa",), "given by --gear")
    if args.wheel_mass is not None:
        refuse_overrides(p, base, ("mw",), "given by --wheel-mass")
    angle = check_finite_number("--angle", args.angle, lo=-180.0, hi=180.0)
    kappa = None if args.gear is None else check_finite_number("--gear", args.gear, lo=0.0, lo_open=True, hi=100.0)
    mw = None if args.wheel_mass is None else check_finite_number("--wheel-mass", args.wheel_mass, lo=0.0,
                                                                  lo_open=True, hi=5.0)
    volts = p.si("Vmax") if args.voltage is None else check_finite_number("--voltage", args.voltage, lo=0.0, hi=VOLTS_MAX)
    if args.controller not in ("none", "bangbang", "lqr"):
        raise ParameterError("--controller", args.controller, "'none', 'bangbang' or 'lqr'")
    if args.controller != "none" and volts <= 0:
        raise ParameterError("--voltage", args.voltage, "a positive saturation voltage for a closed loop")
    dur = args.duration if args.duration is not None else (2.0 if args.controller == "none" else 4.0)
    dur = check_finite_number("--duration", dur, lo=TIMESTEP, hi=DURATION_MAX_S)       # at least one step
    return p, angle, kappa, mw, volts, dur


def run_cli(args) -> dict:
    p, angle, kappa, mw, volts, dur = _resolve(args)
    c = constants(p, **({"kappa": kappa} if kappa else {}), **({"mw": mw} if mw else {}))
    m = build(p, kappa=kappa, mw=mw)
    x0 = [math.radians(angle), 0.0, 0.0, 0.0, 0.0]
    if args.controller == "none":
        v = math.copysign(volts, angle) if angle != 0 else 0.0     # toward upright
        tr = mj_run(m, x0, duration=dur, volts=v)
    else:
        law = make_law(p, mode=args.controller, ideal=args.ideal_sensors, kappa=kappa, mw=mw, vmax=volts)
        tr = mj_run(m, x0, duration=dur, controller=SampledController(m, law))
    met = recovery_metrics(tr, c.kappa)
    met["inertia_ratio"] = c.Imc / c.Ipa
    out = {"system": SYSTEM,
           "params": {"set": p.name, "angle_deg": angle, "kappa": c.kappa, "mw_kg": c.mw, "voltage_V": volts,
                      "controller": args.controller, "duration_s": dur, **p.as_dict()},
           "metrics": met,
           "units": {"time_to_upright_s": "s", "settle_time_s": "s", "settle_time_1deg_s": "s", "final_angle_deg": "deg",
                     "min_angle_deg": "deg", "max_abs_angle_deg": "deg", "peak_current_A": "A",
                     "peak_voltage_V": "V", "peak_motor_speed_rpm": "rpm", "final_wheel_speed_rad_s": "rad/s",
                     "inertia_ratio": "-"}}
    if args.plots:
        from .. import plots
        fig, axes = plots.new_figure(2, 1, sharex=True, title=f"pogo from {angle:g}°, controller {args.controller}")
        axes[0, 0].plot(tr.t, np.degrees(tr["x"][:, 0]))
        axes[0, 0].set_ylabel("α1 [deg]")
        axes[1, 0].plot(tr.t, tr["x"][:, 4])
        axes[1, 0].set_ylabel("current [A]")
        axes[1, 0].set_xlabel("time [s]")
        out["plots"] = [str(plots.save(fig, Path(args.plots) / "pogo_run.png"))]
    if args.video:
        out["video"] = render_recovery(tr, args.video, p, label=f"pogo {args.controller} from {angle:g} deg")
    return out


def summarize(out: dict) -> str:
    m, q = out["metrics"], out["params"]
    tu = m["time_to_upright_s"]
    return (f"pogo, params {q['set']}, κ = {q['kappa']:g}, mw = {q['mw_kg']:g} kg, from {q['angle_deg']:g}°, "
            f"controller {q['controller']}\n"
            f"  reached upright: {m['reached_upright']}" + (f" at {tu:.3f} s" if tu is not None else "") +
            f"; fell: {m['fell']}; final angle {m['final_angle_deg']:.3f}°\n"
            f"  peak current {m['peak_current_A']:.2f} A, peak voltage {m['peak_voltage_V']:.1f} V, "
            f"peak motor speed {m['peak_motor_speed_rpm']:.0f} rpm")


# ----------------------------------------------------------------------------------------------
# Sweep adapter (the protocol of mjarm.sweep's system adapters) for `mjarm sweep pogo`
# ----------------------------------------------------------------------------------------------
class SweepAdapter:
    """Feasibility sweeps: each row a parameter set (e.g. factors kappa, mw), metrics from the
    appendix-A2 bisection run as batched MuJoCo rollouts over the whole chunk at once.

    Metrics: ``max_angle_deg`` (bisection to ``accuracy`` deg, default the appendix's 0.5),
    ``fine_angle_deg`` (continued to ``fine`` deg, default 0.05), ``inertia_ratio`` (Imc/Ipa).
    Options: ``volts`` (default the set's V_feas), ``duration`` (2 s), ``accuracy``, ``fine``.
    """

    # `mjarm sweep pogo` without --grid: the feasibility map of appendix A2 (κ = 4..10 step 1,
    # mw = 0.14..0.34 kg step 0.01, the code's ranges)
    DEFAULT_GRID = ("kappa=4:10:7", "mw=0.14:0.34:21")

    name = SYSTEM
    METRICS = ("max_angle_deg", "fine_angle_deg", "inertia_ratio")
    DEFAULT_METRICS = ("max_angle_deg", "fine_angle_deg", "inertia_ratio")
    UNITS = {"max_angle_deg": "deg", "fine_angle_deg": "deg", "inertia_ratio": "-"}
    OPTIONS = {"volts": float("nan"), "duration": FEAS_DURATION, "accuracy": 0.5, "fine": 0.05}
    # (lo, hi, "open" = (lo, hi]) as `mjarm run pogo` takes them; the bisections need positive widths
    OPTION_RANGES = {"volts": (0.0, VOLTS_MAX, "open"), "duration": (0.0, DURATION_MAX_S, "open"),
                     "accuracy": (0.0, 90.0, "open"), "fine": (0.0, 90.0, "open")}   # 90°: A2's b = 90

    def base(self, params: str, sets: dict) -> ParamSet:
        p = param_set(params)
        return p.replace(label=p.name + "+set", **sets) if sets else p

    def factor_names(self) -> tuple[str, ...]:
        return tuple(AS_RUN)

    def nominal(self, p: ParamSet, name: str) -> float:
        return p.v(name)

    def validate(self, factors, metrics) -> None:
        for m in metrics:
            if m not in self.METRICS:
                raise ParameterError("--metric", m, "one of " + ", ".join(self.METRICS))

    def method_for(self, factors) -> str:
        return "batch"

    def run_chunk(self, spec) -> list[dict]:
        base = self.base(spec.params, dict(spec.sets))
        opts = {**self.OPTIONS, **dict(spec.options)}
        rows, ps = [], []
        for rid, vals in zip(spec.run_ids, spec.values):
            row = {"run_id": rid, **{m: math.nan for m in spec.metrics}, "status": "ok", "error": "", "steps": 0}
            try:
                ps.append(base.replace(**dict(zip(spec.factors, vals))))
            except ParameterError as exc:
                row.update(status="failed", error=str(exc))
                ps.append(None)
            rows.append(row)
        live = [i for i, q in enumerate(ps) if q is not None]
        if not live:
            return rows
        V = opts["volts"] if math.isfinite(opts["volts"]) else base.si("V_feas")
        grid = GridRollout.from_params([ps[i] for i in live], nthread=max(1, spec.nthread))
        try:
            reaches = lambda a0: grid.min_angle(np.radians(a0), volts=V, duration=opts["duration"]) <= 0.0  # noqa: E731
            n = len(live)
            a, nsim = ref.bisect_max_angle(reaches, np.zeros(n), np.full(n, base.v("a_hi")), opts["accuracy"])
            af = a
            if "fine_angle_deg" in spec.metrics:
                step = base.v("a_hi") / 2 ** nsim
                af, _ = ref.bisect_max_angle(reaches, a, np.where(a > 0, a + step, step), opts["fine"])
        finally:
            grid.close()
        per = grid.steps // max(1, len(live))
        for j, i in enumerate(live):
            q = ps[i]
            vals = {"max_angle_deg": a[j], "fine_angle_deg": af[j],
                    "inertia_ratio": float(inertia_ratio(q, q.si("mw")))}
            for m in spec.metrics:
                rows[i][m] = float(vals[m])
            rows[i]["steps"] = int(per)
        return rows


def bench_cases():
    """``mjarm bench``: the free swing at 0 V (MuJoCo vs the report's equations, DOP853: the pair the
    free-swing experiment cross-validates) and the sampled balance recovery (no time-domain reference)."""
    p = AS_RUN
    x0 = [p.si("a0_swing"), 0.0, 0.0, 0.0, 0.0]
    c = constants(p)
    h = TIMESTEP
    return [
        BenchCase(system=SYSTEM, name="free swing 0 V", duration_s=2.0, model=lambda: build(p),
                  run_what=f"shorted motor (0 V), Euler at {h * 1e3:g} ms (mj_run)",
                  run=lambda T: mj_run(build(p), x0, duration=T, volts=0.0),
                  reference_what=f"the report's equations, DOP853 rtol 1e-11, states every {h * 1e3:g} ms "
                                 "(reference.pogo.integrate)",
                  reference=lambda T: ref.integrate(c, x0, np.arange(0.0, T + h / 2, h))),
        BenchCase(system=SYSTEM, name="balance recovery", duration_s=1.0, model=lambda: build(p),
                  run_what=f"bang-bang + LQR balance law with sensor models from 5°, Euler at {h * 1e3:g} ms "
                           "(run_recovery)",
                  run=lambda T: run_recovery(p, a0_deg=5.0, duration=T),
                  reference_what="none (the closed loop is checked sensors vs ideal sensors, not against an "
                                 "integration)")]


register_system(System(name=SYSTEM, title="RoboPogo reaction-wheel inverted pendulum (seed 003)", source=SOURCE,
                       add_run_arguments=add_run_arguments, run=run_cli, summarize=summarize, bench=bench_cases))
