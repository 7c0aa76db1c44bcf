"""The three-axis rectangular rack-and-pinion arm of seed 000 (Kalogiros 1987, ch. III-VI).

One module owns the system: its parameters (with provenance), the MjSpec builder of
``models/rectangular_arm``, the closed-loop run (CurveFollower on three native dcmotors), the
cross-check against the independent DSL replay (:mod:`mjarm.reference.curve_following_dsl`), the
metrics, the critical-load bisection, the experiments of ch. III and VI, and the CLI handler.

Units at the interface are the thesis': inches, in/s, oz·s²/in for loads, seconds.  Motor angles
(the controller's world) are in rad: θ = x / r.
"""
from __future__ import annotations

import dataclasses
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import mujoco
import numpy as np

from .. import units as U
from ..actuators import DCMotorDrive, dcmotor_voltage_scale
from ..controllers.curve_following import CurveFollower, JointEncoders
from ..errors import ParameterError, check_finite_number
from ..models import compile_spec, integrator_by_name, load_spec
from ..params import P, ParamSet, parse_assignments
from ..registry import ExperimentContext, System, experiment, register_system
from ..results import Comparison, ExperimentResult
from ..sim import Signal, simulate

SYSTEM = "rectangular"
SOURCE = "seed 000 (Kalogiros 1987, NPS thesis)"
AXES = ("x", "y", "z")
ACTUATORS = tuple(f"{a}_motor" for a in AXES)
MASS = U.OZS2_PER_IN_KG
INERTIA = U.OZINS2_KGM2

# ----------------------------------------------------------------------------------------------
# Parameters (thesis units as printed; SI by the factor)
# ----------------------------------------------------------------------------------------------
_COMMON = [
    P("Jm", 0.033, "oz-in-sec²/rad", INERTIA, "kg·m²", "seed 000, Table 1 (total inertia Jm); App. C J1-J3"),
    P("Kt", 14.4, "oz-in/amp", U.OZIN_PER_A_NM_PER_A, "N·m/A", "seed 000, Table 1; App. C KT1-KT3", lo_open=True),
    P("Kv", 0.1012, "volts-sec/rad", 1.0, "V·s/rad", "seed 000, Table 1; App. C KV1-KV3", lo_open=True),
    P("Bm", 0.04297, "oz-in-sec/rad", U.OZINS_NMS, "N·m·s/rad", "seed 000, Table 1; App. C BM1-BM3"),
    P("R", 0.91, "ohms", 1.0, "Ω", "seed 000, Table 1 (ave. terminal resistance); App. C R1-R3", lo_open=True),
    P("L", 1.0e-4, "H", 1.0, "H", "seed 000, Table 1 (100.0 μH); App. C L1-L3 = .0001", lo_open=True),
    P("m1", 0.082, "oz/in/sec² (oz·s²/in)", MASS, "kg", "seed 000, eq. 5.6 list; App. C M1"),
    P("m2", 0.041, "oz/in/sec² (oz·s²/in)", MASS, "kg", "seed 000, eq. 5.6 list; App. C M2"),
    P("m3", 0.041, "oz/in/sec² (oz·s²/in)", MASS, "kg", "seed 000, eq. 5.6 list; App. C M3"),
    P("mm", 0.186, "oz/in/sec² (oz·s²/in)", MASS, "kg", "seed 000, eq. 5.6 list (motor mass); App. C MM"),
    P("r", 0.5, "in", U.IN_M, "m", "seed 000, eq. 5.6 list r = 0.5 in; ch. III.C and App. C RO = 0.5",
      "ch. IV.B says 'a pinion gear of radius 1.0 inch', but ch. IV's own J_EF values (0.167, 0.043, "
      "0.100) need r = 0.5 in (errata E000-R02)", lo_open=True),
    P("Km1", 59.29, "rad/volt (rad/(V·s²))", 1.0, "rad/(V·s²)", "seed 000, ch. III.B and ch. IV.B (7.7²); App. C KM1", lo_open=True),
    P("Km3", 77.44, "rad/volt (rad/(V·s²))", 1.0, "rad/(V·s²)", "seed 000, ch. III.B and ch. IV.B (8.8²); App. C KM3", lo_open=True),
    P("K1", 0.6, "-", 1.0, "-", "seed 000, ch. III.B; App. C K1", lo_open=True),
    P("K2", 10000.0, "-", 1.0, "-", "seed 000, ch. III.B; App. C K2", lo_open=True),
    P("K", 1.0, "-", 1.0, "-", "seed 000, ch. III.B (K = 1 gave the best curve following); App. C K", lo_open=True),
    P("Vsat", 150.0, "volts", 1.0, "V", "seed 000, ch. III.B (±150 V); App. C VSAT", lo_open=True),
    P("T", 0.00025, "sec", 1.0, "s", "seed 000, App. C T = DELS = 0.00025 (ch. IV.C: DELT = T/5)", lo_open=True, hi=0.01),
    P("DELT", 0.00005, "sec", 1.0, "s", "seed 000, App. C CONTRL DELT = 0.00005 (RKSFX: fixed-step RK4)", lo_open=True, hi=0.001),
    P("g", 386.4, "in/sec²", U.IN_M, "m/s²", "seed 000, eq. 5.6 list; App. E G = 386.4"),
    P("RX", 1.0, "in", U.IN_M, "m", "seed 000, App. C RX (unit step command)", lo=-10.0, hi=10.0),
    P("RY", 1.0, "in", U.IN_M, "m", "seed 000, App. C RY", lo=-10.0, hi=10.0),
    P("RZ", 1.0, "in", U.IN_M, "m", "seed 000, App. C RZ", lo=-10.0, hi=10.0),
]

AS_RUN = ParamSet("as-run", _COMMON + [
    P("Km2", 90.25, "rad/volt (rad/(V·s²))", 1.0, "rad/(V·s²)", "seed 000, ch. III.B and App. C KM2 = 90.25 (= 9.5²)", lo_open=True),
    P("jm_r_power", 1.0, "-", 1.0, "-", "seed 000, App. C/E: JM = TM*RO (power 1)",
      "the text's eq. 4.1 is M·r² + Jm (power 2); errata E000-R01", lo=1.0, hi=2.0),
    P("gravity_load_in_TL3", 0.0, "flag", 1.0, "-", "seed 000, App. E INITIAL: TL3 = (M2+M3+MM)*G*RO, set once, without LOAD",
      "eq. 5.6 includes Load in M3 g r; errata E000-R04", lo=0.0, hi=1.0),
], description="the values of the DSL listings (Appendices C-F), which the published figures came from")

PUBLISHED = ParamSet("published", _COMMON + [
    P("Km2", 90.29, "rad/volt (rad/(V·s²))", 1.0, "rad/(V·s²)", "seed 000, ch. IV.B 'Km2 = 9.5² = 90.29'",
      "9.5² = 90.25 (ch. III.B and App. C); 90.29 is a typo, errata E000-R03", lo_open=True),
    P("jm_r_power", 2.0, "-", 1.0, "-", "seed 000, eq. 4.1 J_EF = M r² + Jm; eqs. 5.4-5.6", lo=1.0, hi=2.0),
    P("gravity_load_in_TL3", 1.0, "flag", 1.0, "-", "seed 000, eq. 5.6: T3 = (M3 r² + Jm) θ̈3 − M3 g r, M3 includes Load", lo=0.0, hi=1.0),
], description="the values the text states (ch. III-V)")

PARAM_SETS = {"as-run": AS_RUN, "published": PUBLISHED}

STROKE_IN = 1.0
MOVE_BAND_IN = 1.0e-4     # move complete: error stays below 1e-4 in (a decade above the 1e-5 in floor, ch. VI.B.1.a)
SETTLE_FRACTION = 0.02    # 2 % settling band
OVERSHOOT_CRITERION_IN = 1.0e-3   # critical load: the largest load with overshoot ≤ 1e-3 in on every axis
# MuJoCo step: Euler (integrates the dcmotor current exactly) at 10 µs, chosen by convergence: the
# move time is 41.70 / 41.85 / 41.85 / 41.90 ms at 50 / 25 / 10 / 5 µs and the steady-state chatter
# of the zero-order-held bang-bang amplifier falls from 2.2e-4 to 5e-5 in (y axis) at 10 µs (docs/errata,
# E000-R05).  The controller samples every T = 250 µs = 25 steps.
MUJOCO_TIMESTEP = 1.0e-5


def param_set(name: str) -> ParamSet:
    try:
        return PARAM_SETS[name]
    except KeyError:
        raise ParameterError("--params", name, "one of " + ", ".join(PARAM_SETS)) from None


def moving_masses(p: ParamSet, load: float) -> np.ndarray:
    """TM1, TM2, TM3 of App. C (= M1, M2, M3 of eqs. 5.4-5.6) [oz·s²/in], axis order x, y, z."""
    m1, m2, m3, mm = p.v("m1"), p.v("m2"), p.v("m3"), p.v("mm")
    return np.array([m1 + m2 + m3 + 2 * mm + load, m2 + load, m2 + m3 + mm + load])


def effective_inertia(p: ParamSet, load: float) -> np.ndarray:
    """Total inertia seen by each motor [oz·in·s²]: Jm + TM·r^p (p = 2: eq. 4.1; p = 1: App. C JM = TM*RO)."""
    return p.v("Jm") + moving_masses(p, load) * p.v("r") ** p.v("jm_r_power")


# ----------------------------------------------------------------------------------------------
# Model
# ----------------------------------------------------------------------------------------------
@dataclasses.dataclass
class Arm:
    """A compiled arm with its drive and encoders."""

    model: mujoco.MjModel
    params: ParamSet
    load: float
    gravity: bool
    drive: DCMotorDrive
    encoders: JointEncoders

    def set_payload(self, load: float) -> None:
        """Change the payload of the compiled model in place (mass and, as-run, the rotor-side extra)."""
        check_finite_number("load", load, lo=0.0)
        m = self.model
        pid = m.body("payload").id
        m.body_mass[pid] = load * MASS
        m.actuator_armature[:] = _armature_si(self.params, load)
        self.load = load


def _armature_si(p: ParamSet, load: float) -> np.ndarray:
    """Rotor-side inertia per motor [kg·m²]: Jm + TM·(r^p − r²) (zero extra for the text's p = 2)."""
    tm = moving_masses(p, load)
    r = p.v("r")
    return (p.v("Jm") + tm * (r ** p.v("jm_r_power") - r ** 2)) * INERTIA


def build_spec(p: ParamSet = AS_RUN, *, load: float = 0.0, gravity: bool = False,
               timestep: float = 5.0e-5, integrator: str = "euler") -> mujoco.MjSpec:
    """The arm as an ``MjSpec`` with parameters ``p``, payload ``load`` [oz·s²/in] and gravity on/off.

    Masses (eqs. 5.4-5.6): x carriage m1 + mm, z link m3 + mm, y link m2, payload Load.  Each
    dcmotor: gear 1/r, motorconst (Kt, Kv), R, L, damping Bm, armature Jm (+ the as-run extra
    TM·(r − r²), which makes MuJoCo's M r² + armature equal the listing's TM·RO + J).
    Gravity (App. E): −g along z; with the as-run set the payload is gravity-compensated
    (``gravcomp = 1``), since the listing's TL3 omits the load.
    """
    load = check_finite_number("load", load, lo=0.0, hi=100.0)
    timestep = check_finite_number("timestep", timestep, lo=1e-7, hi=1e-3)
    spec = load_spec("rectangular_arm", "scene.xml")
    spec.option.timestep = timestep
    spec.option.integrator = integrator_by_name(integrator)
    spec.option.gravity = [0.0, 0.0, -p.si("g") if gravity else 0.0]
    m1, m2, m3, mm = (p.v(k) for k in ("m1", "m2", "m3", "mm"))
    spec.body("x_carriage").mass = (m1 + mm) * MASS
    spec.body("z_link").mass = (m3 + mm) * MASS
    spec.body("y_link").mass = m2 * MASS
    payload = spec.body("payload")
    payload.mass = load * MASS
    payload.inertia = [1e-9, 1e-9, 1e-9] if load > 0 else [0.0, 0.0, 0.0]
    payload.gravcomp = 1.0 if (gravity and p.v("gravity_load_in_TL3") < 0.5) else 0.0
    arm = _armature_si(p, load)
    s = dcmotor_voltage_scale(p.si("Kt"), p.si("Kv"))
    vmax = p.v("Vsat") * s
    for i, name in enumerate(ACTUATORS):
        a = spec.actuator(name)
        a.gear[0] = 1.0 / p.si("r")
        a.set_to_dcmotor(motorconst=[p.si("Kt"), p.si("Kv")], resistance=p.si("R"),
                         inductance=[p.si("L"), 0.0])
        a.armature = float(arm[i])
        a.damping = [p.si("Bm"), 0.0, 0.0]
        a.ctrllimited = 1
        a.ctrlrange = [-vmax, vmax]
    return spec


def build(p: ParamSet = AS_RUN, *, load: float = 0.0, gravity: bool = False, timestep: float = 5.0e-5,
          integrator: str = "euler") -> Arm:
    spec = build_spec(p, load=load, gravity=gravity, timestep=timestep, integrator=integrator)
    model = compile_spec(spec)
    s = dcmotor_voltage_scale(p.si("Kt"), p.si("Kv"))
    return Arm(model, p, load, gravity, DCMotorDrive(model, ACTUATORS, s), JointEncoders(model, ACTUATORS))


# ----------------------------------------------------------------------------------------------
# Closed-loop runs
# ----------------------------------------------------------------------------------------------
@dataclasses.dataclass
class Move:
    """One closed-loop run in thesis units (inches, in/s, V, A), axis order x, y, z."""

    t: np.ndarray
    c: np.ndarray        # model position C [in]
    cdot: np.ndarray     # model velocity Ċ [in/s]
    xdot: np.ndarray     # commanded velocity Ẋ [in/s]
    cr: np.ndarray       # motor (arm) position CR [in]
    crdot: np.ndarray    # motor velocity ĊR [in/s]
    r: np.ndarray        # command R [in]
    v: np.ndarray        # amplifier output [V]
    current: np.ndarray  # armature current [A]
    km: np.ndarray       # model gain Km
    meta: dict

    @property
    def error(self) -> np.ndarray:
        return self.r - self.cr


def _command_fn(targets_rad: np.ndarray, disturbance: dict | None):
    """R(t) in motor rad: the step, plus App. D's pulse 10·(STEP(t0) − STEP(t0 + 2 ms)) if asked."""
    if not disturbance:
        return lambda t: targets_rad
    t0, dur, amp = disturbance["t0"], disturbance.get("duration", 0.002), disturbance.get("amplitude_rad", 10.0)
    pulsed = targets_rad + amp

    def cmd(t):
        return pulsed if (t0 - 1e-12) <= t < (t0 + dur - 1e-12) else targets_rad
    return cmd


def run(p: ParamSet = AS_RUN, *, load: float = 0.0, gravity: bool = False, duration: float = 0.08,
        targets_in=None, disturbance: dict | None = None, pickup: dict | None = None,
        velocity: str = "measured", timestep: float = MUJOCO_TIMESTEP, integrator: str = "euler",
        record_every: int | None = None) -> Move:
    """Simulate one move of the MuJoCo arm under the curve follower.

    Args:
        p: parameter set; load: payload [oz·s²/in]; gravity: App. E/F.
        targets_in: commanded (RX, RY, RZ) [in] (default from ``p``).
        disturbance: ``{"t0": s}`` adds App. D's 2 ms, 10 rad command pulse at t0.
        pickup: ``{"load": L}``: when the slowest axis has completed the move, the payload L is
            picked up and the arm returns to 0 (Figs 6.13-6.15).
        timestep: physics step [s] (default :data:`MUJOCO_TIMESTEP`); must divide T.
        record_every: record every k-th step (default: every 50 µs).
    """
    duration = check_finite_number("duration", duration, lo=1e-4, hi=10.0)
    h = check_finite_number("timestep", timestep, lo=1e-7, hi=p.v("T"))
    ratio = p.v("T") / h
    if abs(ratio - round(ratio)) > 1e-6:
        raise ParameterError("timestep", timestep, f"a divisor of the sampling interval T = {p.v('T')} s")
    if record_every is None:
        record_every = max(1, int(round(5e-5 / h)))
    arm = build(p, load=load, gravity=gravity, timestep=h, integrator=integrator)
    m = arm.model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    r_in = p.v("r")
    targets = np.array([p.v("RX"), p.v("RY"), p.v("RZ")] if targets_in is None else targets_in, float)
    targets_rad = targets / r_in
    state = {"picked_at": None}
    if pickup:
        zero = np.zeros(3)

        def command(t):
            return targets_rad if state["picked_at"] is None else zero
    else:
        command = _command_fn(targets_rad, disturbance)
    ctl = CurveFollower(arm.drive, arm.encoders, km0=[p.v("Km1"), p.v("Km2"), p.v("Km3")], command=command,
                        vsat=p.v("Vsat"), k1=p.v("K1"), k2=p.v("K2"), k=p.v("K"), t_sample=p.v("T"),
                        velocity=velocity, new_move_on_command_change=not disturbance)
    events = None
    if pickup:
        band_rad = MOVE_BAND_IN / r_in

        def events(model, data):
            if state["picked_at"] is None and np.all(np.abs(arm.encoders.angle(data) - targets_rad) < band_rad):
                state["picked_at"] = data.time
                arm.set_payload(pickup["load"])
    enc = arm.encoders
    to_in = r_in
    sig = {
        "c": Signal(lambda m_, d_: ctl.c * to_in, "in"),
        "cdot": Signal(lambda m_, d_: ctl.cdot * to_in, "in/s"),
        "xdot": Signal(lambda m_, d_: ctl.xdot * to_in, "in/s"),
        "cr": Signal(lambda m_, d_: enc.angle(d_) * to_in, "in"),
        "crdot": Signal(lambda m_, d_: enc.rate(d_) * to_in, "in/s"),
        "r": Signal(lambda m_, d_: ctl.rth * to_in, "in"),
        "v": Signal(lambda m_, d_: ctl.v, "V"),
        "current": Signal(lambda m_, d_: arm.drive.current(d_), "A"),
        "km": Signal(lambda m_, d_: ctl.km, "rad/(V·s²)"),
    }
    tr = simulate(m, d, ctl, duration=duration, signals=sig, record_every=record_every, system=SYSTEM,
                  events=events)
    meta = {"params": p.name, "load": load, "gravity": gravity, "timestep": h, "integrator": integrator,
            "velocity": velocity, "picked_at": state["picked_at"], "disturbance": disturbance}
    # the recorder sees the controller's values of the previous step at t_k; the first row is the reset state
    return Move(tr.t, *(tr[k] for k in ("c", "cdot", "xdot", "cr", "crdot", "r", "v", "current", "km")), meta=meta)


def reference_run(p: ParamSet = AS_RUN, *, load: float = 0.0, gravity: bool = False, duration: float = 0.08,
                  targets_in=None, disturbance: dict | None = None, velocity: str = "measured") -> Move:
    """The same move by the independent DSL replay (RK4 at DELT, SAMPLE at T), thesis units."""
    from ..reference.curve_following_dsl import DSLAxes, DSLController, simulate as dsl_simulate
    r = p.v("r")
    targets = np.array([p.v("RX"), p.v("RY"), p.v("RZ")] if targets_in is None else targets_in, float)
    ref = targets / r
    tm = moving_masses(p, load)
    tl = np.zeros(3)
    if gravity:
        m2, m3, mm = p.v("m2"), p.v("m3"), p.v("mm")
        m_grav = m2 + m3 + mm + (load if p.v("gravity_load_in_TL3") > 0.5 else 0.0)
        tl[2] = m_grav * p.v("g") * r      # App. E: TL3 = (M2+M3+MM)*G*RO
    ones = np.ones(3)
    axes = DSLAxes(jtot=p.v("Jm") + tm * r ** p.v("jm_r_power"), kt=p.v("Kt") * ones, kv=p.v("Kv") * ones,
                   r=p.v("R") * ones, l=p.v("L") * ones, bm=p.v("Bm") * ones, tl=tl,
                   km0=np.array([p.v("Km1"), p.v("Km2"), p.v("Km3")]), ref=ref)
    ctl = DSLController(k=p.v("K"), k1=p.v("K1"), k2=p.v("K2"), vsat=p.v("Vsat"), t_sample=p.v("T"),
                        delt=p.v("DELT"), signed_switch=True, velocity=velocity)
    command = None
    if disturbance:
        t0, dur, amp = disturbance["t0"], disturbance.get("duration", 0.002), disturbance.get("amplitude_rad", 10.0)
        command = lambda t: ref + (amp if (t0 - 1e-12) <= t < (t0 + dur - 1e-12) else 0.0)  # noqa: E731
    tr = dsl_simulate(axes, ctl, duration, command=command)
    return Move(tr.t, tr.c * r, tr.cdot * r, tr.xdot * r, tr.cr * r, tr.crdot * r, tr.rth * r, tr.v,
                tr.current, tr.km, meta={"params": p.name, "load": load, "gravity": gravity, "reference": "DSL replay"})


# ----------------------------------------------------------------------------------------------
# Metrics
# ----------------------------------------------------------------------------------------------
def _last_exit(t, err, band):
    """Time after which |err| stays ≤ band (the first sample after the last excursion); nan if never."""
    out = np.abs(err) > band
    if not out.any():
        return float(t[0])
    i = int(np.flatnonzero(out)[-1])
    return float(t[i + 1]) if i + 1 < len(t) else float("nan")


def metrics(mv: Move, *, t_from: float = 0.0) -> dict:
    """Move time, 2 % settling times, overshoot and steady-state error band (thesis units).

    * ``move_time_s``: time after which every axis stays within 1e-4 in of its command (the thesis
      reads the move as complete when the slowest axis reaches the commanded position; its stated
      steady-state accuracy is of the order of 1e-5 in, ch. VI.B.1.a).
    * ``settle_time_s``: per axis, time after which |error| ≤ 2 % of the step.
    * ``overshoot``: per axis, the largest excursion beyond the command in the direction of the
      move [in] (≤ 0: none).
    * ``steady_state_error``: per axis, max |error| over the last 10 ms [in].
    """
    sel = mv.t >= t_from - 1e-12
    t, cr, r = mv.t[sel], mv.cr[sel], mv.r[sel]
    r_final = r[-1]
    start = cr[0]
    step = r_final - start
    direction = np.where(step >= 0, 1.0, -1.0)
    err = r_final - cr
    settle = [_last_exit(t, err[:, i], SETTLE_FRACTION * max(abs(step[i]), 1e-12)) - t[0] for i in range(3)]
    move_axes = [_last_exit(t, err[:, i], MOVE_BAND_IN) - t[0] for i in range(3)]
    overshoot = ((cr - r_final) * direction).max(axis=0)
    tail = t >= t[-1] - 0.010
    sse = np.abs(err[tail]).max(axis=0)
    return {"move_time_s": float(np.max(move_axes)), "axis_move_time_s": move_axes,
            "settle_time_s": settle, "overshoot": overshoot.tolist(), "steady_state_error": sse.tolist(),
            "axis_order": [AXES[i] for i in np.argsort(move_axes)]}


def compare_moves(a: Move, b: Move) -> dict:
    """MuJoCo vs reference: largest position difference (fraction of the stroke) and time differences."""
    n = min(len(a.t), len(b.t))
    if not np.allclose(a.t[:n], b.t[:n], atol=1e-9):
        tb = b.t
        cr_b = np.stack([np.interp(a.t, tb, b.cr[:, i]) for i in range(3)], axis=1)
        n = len(a.t)
    else:
        cr_b = b.cr[:n]
    stroke = np.maximum(np.abs(a.r[-1] - a.cr[0]), 1e-12)
    dpos = np.abs(a.cr[:n] - cr_b[:n]).max(axis=0) / stroke
    ma, mb = metrics(a), metrics(b)
    return {"max_position_diff_fraction_of_stroke": dpos.tolist(),
            "move_time_diff_s": ma["move_time_s"] - mb["move_time_s"],
            "settle_time_diff_s": (np.array(ma["settle_time_s"]) - np.array(mb["settle_time_s"])).tolist()}


# ----------------------------------------------------------------------------------------------
# Critical load
# ----------------------------------------------------------------------------------------------
CRITERION = (f"critical load = the largest payload for which no axis overshoots its command by more than "
             f"{OVERSHOOT_CRITERION_IN:g} in (0.1 % of the 1 in stroke; the sub-critical overshoot floor set by the "
             f"amplifier's chattering is ~1e-4 in) — the thesis' 'no overshoot' (ch. VI.B.1.a, VI.C), found by "
             f"bisection to ±0.005 oz·s²/in")


def _overshoots(args) -> bool:
    p, load, gravity, targets, duration = args
    mv = run(p, load=load, gravity=gravity, targets_in=targets, duration=duration)
    return max(metrics(mv)["overshoot"]) > OVERSHOOT_CRITERION_IN


def _overshoots_reference(args) -> bool:
    p, load, gravity, targets, duration = args
    mv = reference_run(p, load=load, gravity=gravity, targets_in=targets, duration=duration)
    return max(metrics(mv)["overshoot"]) > OVERSHOOT_CRITERION_IN


def critical_load(p: ParamSet = AS_RUN, *, gravity: bool = False, targets_in=None, lo: float = 0.0,
                  hi: float = 2.0, tol: float = 0.005, probes: int = 1, engine: str = "mujoco",
                  duration: float = 0.12) -> dict:
    """Bisection (``probes`` > 1: a k-section, the probes of each round run in parallel processes).

    Returns ``{"critical_load", "criterion", "evaluations", "wall_time_s"}``.
    """
    fn = _overshoots if engine == "mujoco" else _overshoots_reference
    t0 = time.perf_counter()
    nev = 0
    pool = ProcessPoolExecutor(probes) if probes > 1 else None
    try:
        if fn((p, hi, gravity, targets_in, duration)) is False:
            return {"critical_load": None, "criterion": CRITERION, "evaluations": 1,
                    "wall_time_s": time.perf_counter() - t0, "note": f"no overshoot up to {hi}"}
        while hi - lo > tol:
            loads = np.linspace(lo, hi, probes + 2)[1:-1]
            args = [(p, float(x), gravity, targets_in, duration) for x in loads]
            res = list(pool.map(fn, args)) if pool else [fn(a) for a in args]
            nev += len(res)
            for x, over in zip(loads, res):
                if over:
                    hi = float(x)
                    break
                lo = float(x)
    finally:
        if pool:
            pool.shutdown()
    return {"critical_load": round(0.5 * (lo + hi), 4), "bracket": [lo, hi], "criterion": CRITERION,
            "evaluations": nev, "wall_time_s": time.perf_counter() - t0}


def critical_load_analytic(p: ParamSet, *, gravity: bool = False) -> np.ndarray:
    """Closed-form critical load per axis [oz·s²/in].

    Following the curve Ẋ = A·K1·sqrt(E) needs the constant deceleration K1²·Km·Vsat (d/dt of
    eq. 3.14 with A² = 2·Km·Vsat); at full reverse voltage near rest the motor's deceleration is
    (Kt·Vsat/R ± TL)/J.  They are equal at J* = (Kt·Vsat/R + TL)/(K1²·Km·Vsat) (TL: gravity helping
    the upward move brake, App. E), and the critical load solves J(load) = J*.  This neglects the
    armature lag L/R, the viscous term and the sampled reset: an estimate, not the bisection.
    """
    km = np.array([p.v("Km1"), p.v("Km2"), p.v("Km3")])
    tl = np.zeros(3)
    if gravity:
        tl[2] = (p.v("m2") + p.v("m3") + p.v("mm")) * p.v("g") * p.v("r")
    j_star = (p.v("Kt") * p.v("Vsat") / p.v("R") + tl) / (p.v("K1") ** 2 * km * p.v("Vsat"))
    tm0 = moving_masses(p, 0.0)
    return (j_star - p.v("Jm")) / p.v("r") ** p.v("jm_r_power") - tm0


# ----------------------------------------------------------------------------------------------
# Plots: the thesis' three per experiment (phase plane, step response, error vs time)
# ----------------------------------------------------------------------------------------------
def plot_move(mv: Move, out_dir: Path, stem: str, title: str, *, ref: Move | None = None) -> list[Path]:
    from ..plots import AXIS_COLORS, COLORS, new_figure, save
    out_dir = Path(out_dir)
    paths = []
    fig, ax = new_figure(3, 1, title=f"Phase plane (Ċ, ĊR, Ẋ vs CR) — {title}", figsize=(6.5, 7.5))
    for i, a in enumerate(AXES):
        x = ax[i, 0]
        x.plot(mv.cr[:, i], mv.cdot[:, i], color=COLORS["model"], lw=0.8, label="Ċ (model)")
        x.plot(mv.cr[:, i], mv.crdot[:, i], color=COLORS["motor"], label="ĊR (arm, MuJoCo)")
        x.plot(mv.cr[:, i], mv.xdot[:, i], color=COLORS["command"], ls="--", label="Ẋ (commanded velocity)")
        if ref is not None:
            x.plot(ref.cr[:, i], ref.crdot[:, i], color=COLORS["reference"], ls=":", label="ĊR (DSL replay)")
        x.set_xlabel(f"CR{a.upper()} (in)")
        x.set_ylabel(f"{a}-axis velocity (in/s)")
        x.legend(loc="upper right")
    paths.append(save(fig, out_dir / f"{stem}_phase.png"))
    fig, ax = new_figure(3, 1, title=f"Step response (C, CR, R vs time) — {title}", figsize=(6.5, 7.5), sharex=True)
    for i, a in enumerate(AXES):
        x = ax[i, 0]
        x.plot(mv.t * 1e3, mv.c[:, i], color=COLORS["model"], lw=0.8, label="C (model)")
        x.plot(mv.t * 1e3, mv.cr[:, i], color=COLORS["motor"], label="CR (arm, MuJoCo)")
        x.plot(mv.t * 1e3, mv.r[:, i], color=COLORS["command"], ls="--", label="R (command)")
        if ref is not None:
            x.plot(ref.t * 1e3, ref.cr[:, i], color=COLORS["reference"], ls=":", label="CR (DSL replay)")
        x.set_ylabel(f"{a} (in)")
        x.legend(loc="lower right")
    ax[2, 0].set_xlabel("time (ms)")
    paths.append(save(fig, out_dir / f"{stem}_step.png"))
    fig, ax = new_figure(1, 1, title=f"Error vs time — {title}")
    for i, a in enumerate(AXES):
        ax[0, 0].plot(mv.t * 1e3, mv.error[:, i], color=AXIS_COLORS[i], label=f"ER{a.upper()} = R{a.upper()} − CR{a.upper()}")
    ax[0, 0].set_xlabel("time (ms)")
    ax[0, 0].set_ylabel("error (in)")
    ax[0, 0].legend()
    paths.append(save(fig, out_dir / f"{stem}_error.png"))
    return paths


# ----------------------------------------------------------------------------------------------
# CLI
# ----------------------------------------------------------------------------------------------
def _add_common(parser) -> None:
    parser.add_argument("--load", type=float, default=0.0, help="payload [oz·s²/in] (thesis 'LOAD')")
    parser.add_argument("--gravity", action="store_true", help="include gravity on the z axis (App. E)")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="override a parameter in thesis units (e.g. --set Kt=15.84); repeatable")
    parser.add_argument("--params", default="as-run", help="as-run (App. C-F, default) | published (text)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--step", default=None, help="commanded RX,RY,RZ in inches (default 1,1,1)")


def add_run_arguments(parser) -> None:
    _add_common(parser)
    parser.add_argument("--duration", type=float, default=0.08, help="simulated time [s]")
    parser.add_argument("--velocity", default="measured", help="measured | estimator (eqs. 4.10-4.11)")
    parser.add_argument("--plots", default=None, metavar="DIR", help="write the thesis' three plots here")
    parser.add_argument("--video", default=None, metavar="FILE", help="render the move to an mp4 (OSMesa)")


def _resolve(args) -> tuple[ParamSet, float, list | None]:
    p = param_set(args.params)
    sets = parse_assignments(args.set)
    if sets:
        p = p.replace(label=p.name + "+set", **sets)
    load = check_finite_number("--load", args.load, lo=0.0, hi=100.0)
    targets = None
    if args.step:
        try:
            targets = [float(s) for s in args.step.split(",")]
        except ValueError:
            raise ParameterError("--step", args.step, "three comma-separated numbers (inches)") from None
        if len(targets) != 3:
            raise ParameterError("--step", args.step, "three comma-separated numbers (inches)")
        for i, x in enumerate(targets):
            check_finite_number(f"--step[{i}]", x, lo=-10.0, hi=10.0)
    return p, load, targets


def run_cli(args) -> dict:
    p, load, targets = _resolve(args)
    if args.velocity not in ("measured", "estimator"):
        raise ParameterError("--velocity", args.velocity, "'measured' or 'estimator'")
    mv = run(p, load=load, gravity=args.gravity, duration=args.duration, targets_in=targets, velocity=args.velocity)
    out = {"system": SYSTEM, "params": {"set": p.name, "load": load, "gravity": args.gravity, **p.as_dict()},
           "metrics": metrics(mv),
           "units": {"move_time_s": "s", "settle_time_s": "s", "overshoot": "in", "steady_state_error": "in",
                     "load": "oz·s²/in"}}
    if args.plots:
        out["plots"] = [str(x) for x in plot_move(mv, Path(args.plots), "rectangular", f"load {load:g}")]
    if args.video:
        out["video"] = render_move(mv, args.video, p, load=load, gravity=args.gravity)
    return out


def summarize(out: dict) -> str:
    m = out["metrics"]
    f = lambda xs, k=1e3: ", ".join(f"{a}={x * k:.2f}" for a, x in zip(AXES, xs))  # noqa: E731
    return (f"rectangular arm, params {out['params']['set']}, load {out['params']['load']:g} oz·s²/in, "
            f"gravity {'on' if out['params']['gravity'] else 'off'}\n"
            f"  move time {m['move_time_s'] * 1e3:.2f} ms (axis order {' '.join(m['axis_order'])})\n"
            f"  2% settling [ms]: {f(m['settle_time_s'])}\n"
            f"  overshoot [in]: {', '.join(f'{a}={x:.2e}' for a, x in zip(AXES, m['overshoot']))}\n"
            f"  steady-state error band [in]: {', '.join(f'{a}={x:.1e}' for a, x in zip(AXES, m['steady_state_error']))}")


def add_critical_load_arguments(parser) -> None:
    _add_common(parser)
    parser.add_argument("--probes", type=int, default=1, help="parallel probes per bisection round (processes)")


def critical_load_cli(args) -> dict:
    p, _, targets = _resolve(args)
    if args.probes < 1 or args.probes > 64:
        raise ParameterError("--probes", args.probes, "an integer in [1, 64]")
    res = critical_load(p, gravity=args.gravity, targets_in=targets, probes=args.probes)
    res["params"] = p.name
    return res


def render_move(mv: Move, path, p: ParamSet, *, load: float = 0.0, gravity: bool = False,
                time_scale: float = 50.0) -> dict:
    """Render a recorded move (50× slow motion), pinions turning with the motor angle."""
    from ..render import render_states
    arm = build(p, load=load, gravity=gravity)
    m = arm.model
    qpos = mv.cr * U.IN_M
    pinions = [(m.geom(f"{a}_pinion").id, ax) for a, ax in zip(AXES, ((0, 1, 0), (0, 0, 1), (1, 0, 0)))]
    r_si = p.si("r")

    def spin(model, data, scene):
        for g in range(scene.ngeom):
            geom = scene.geoms[g]
            for gid, _ in pinions:
                if geom.objtype == mujoco.mjtObj.mjOBJ_GEOM and geom.objid == gid:
                    jnt = AXES[[x[0] for x in pinions].index(gid)]
                    theta = data.joint(jnt).qpos[0] / r_si
                    c, s = np.cos(theta), np.sin(theta)
                    rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])   # about the cylinder's own axis
                    geom.mat = geom.mat @ rot
    return render_states(m, mv.t, qpos, path, camera="overview", time_scale=time_scale,
                         label=f"rectangular arm, load {load:g}", before_render=spin)


register_system(System(name=SYSTEM, title="Rectangular rack-and-pinion arm (seed 000, ch. III-VI)", source=SOURCE,
                       add_run_arguments=add_run_arguments, run=run_cli, summarize=summarize,
                       add_critical_load_arguments=add_critical_load_arguments, critical_load=critical_load_cli))
