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
from ..errors import ParameterError, check_count, check_finite_number, whole_number
from ..models import compile_spec, integrator_by_name, load_spec
from ..moves import Move, compare_moves as _compare_moves, last_exit as _last_exit, overshoot as _overshoot
from ..moves import parse_vector, threshold_search
from ..bench import BenchCase
from ..params import P, ParamSet, apply_set_arguments, refuse_override
from ..registry import ExperimentContext, System, experiment, register_system
from ..results import Comparison, ExperimentResult
from ..sim import Signal, StateGuard, simulate

SYSTEM = "rectangular"
SOURCE = "seed 000 (Kalogiros 1987, NPS thesis)"
AXES = ("x", "y", "z")
ACTUATORS = tuple(f"{a}_motor" for a in AXES)
MASS = U.OZS2_PER_IN_KG
CRITICAL_LOAD_HI = 2.0   # oz·s²/in: the bisection's upper end (2.4× the thesis' 0.83; the text's parameters need 4)
LOAD_MAX = 100.0  # oz·s²/in: the largest payload any entry point accepts (0.83 is the critical load)
DURATION_RANGE_S = (1e-4, 10.0)  # simulated time any entry point accepts: two DELT steps to ~240× the 42 ms move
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
# steady-state chatter of the zero-order-held bang-bang amplifier (y axis) is 2.3e-4 / 1.2e-4 / 6.2e-5 /
# 2.8e-5 in at 50 / 25 / 10 / 5 µs, inside the 1e-4 in move band from 10 µs on, and the move time is
# 41.90 ms at both 10 and 5 µs (docs/errata, E000-R05).  The controller samples every T = 250 µs = 25 steps.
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
        load = check_finite_number("load", load, lo=0.0, hi=LOAD_MAX)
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
    load = check_finite_number("load", load, lo=0.0, hi=LOAD_MAX)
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
    duration = check_finite_number("duration", duration, lo=DURATION_RANGE_S[0], hi=DURATION_RANGE_S[1])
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
    if pickup and disturbance:
        raise ParameterError("disturbance", disturbance, "None with pickup (the pick-up run has its own command: "
                             "the move, then the return)")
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
        err, inside = np.zeros(3), np.zeros(3, bool)     # per-step buffers

        def events(model, data):
            if state["picked_at"] is None:
                np.subtract(arm.encoders.angle(data, out=err), targets_rad, out=err)
                np.less(np.abs(err, out=err), band_rad, out=inside)
                if inside.all():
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
    load = check_finite_number("load", load, lo=0.0, hi=LOAD_MAX)
    duration = check_finite_number("duration", duration, lo=DURATION_RANGE_S[0], hi=DURATION_RANGE_S[1])
    if velocity not in ("measured", "estimator"):       # CurveFollower's choices (it checks its own)
        raise ParameterError("velocity", velocity, "'measured' or 'estimator'")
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
    err = r_final - cr
    settle = [_last_exit(t, err[:, i], SETTLE_FRACTION * max(abs(step[i]), 1e-12)) - t[0] for i in range(3)]
    move_axes = [_last_exit(t, err[:, i], MOVE_BAND_IN) - t[0] for i in range(3)]
    overshoot = _overshoot(cr, r_final)
    tail = t >= t[-1] - 0.010
    sse = np.abs(err[tail]).max(axis=0)
    return {"move_time_s": float(np.max(move_axes)), "axis_move_time_s": move_axes,
            "settle_time_s": settle, "overshoot": overshoot.tolist(), "steady_state_error": sse.tolist(),
            "axis_order": [AXES[i] for i in np.argsort(move_axes)]}


def compare_moves(a: Move, b: Move) -> dict:
    """MuJoCo vs reference: largest position difference (fraction of the stroke) and time differences."""
    return _compare_moves(a, b, metrics)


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
                  hi: float = CRITICAL_LOAD_HI, tol: float = 0.005, probes: int = 1, engine: str = "mujoco",
                  duration: float = 0.12) -> dict:
    """Bisection (``probes`` > 1: a k-section, the probes of each round run in parallel processes).

    Returns ``{"critical_load", "criterion", "evaluations", "wall_time_s"}``.
    """
    if engine not in ("mujoco", "reference"):
        raise ParameterError("engine", engine, "'mujoco' or 'reference'")
    check_count("probes", probes, what="probes per round")
    duration = check_finite_number("duration", duration, lo=DURATION_RANGE_S[0], hi=DURATION_RANGE_S[1])
    fn = _overshoots if engine == "mujoco" else _overshoots_reference
    t0 = time.perf_counter()
    pool = ProcessPoolExecutor(probes) if probes > 1 else None
    try:
        res = threshold_search(fn, lambda x: (p, x, gravity, targets_in, duration), lo=lo, hi=hi, tol=tol,
                               probes=probes, pool=pool)
    finally:
        if pool:
            pool.shutdown()
    if not res["failed_at_hi"]:
        return {"critical_load": None, "criterion": CRITERION, "evaluations": res["evaluations"],
                "wall_time_s": time.perf_counter() - t0,
                "note": f"no overshoot up to {hi} (the search's upper end; CLI --max-load)"}
    return {"critical_load": round(0.5 * (res["lo"] + res["hi"]), 4), "bracket": [res["lo"], res["hi"]],
            "criterion": CRITERION, "evaluations": res["evaluations"], "wall_time_s": time.perf_counter() - t0}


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
        x.plot(mv.cr[:, i], mv.cdot[:, i], color=COLORS["model"], lw=0.8, zorder=3, label="Ċ (model)")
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
        x.plot(mv.t * 1e3, mv.c[:, i], color=COLORS["model"], lw=0.8, zorder=3, label="C (model)")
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
def _add_common(parser, *, with_load: bool = True) -> None:
    if with_load:  # critical-load searches the load: no --load there
        parser.add_argument("--load", default=0.0, help="payload [oz·s²/in] (thesis 'LOAD')")
    parser.add_argument("--gravity", action="store_true", help="include gravity on the z axis (App. E)")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="override a parameter in thesis units (e.g. --set Kt=15.84); repeatable, each NAME once")
    parser.add_argument("--params", default="as-run", help="as-run (App. C-F, default) | published (text)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--step", default=None, help="commanded RX,RY,RZ in inches (default 1,1,1)")


def add_run_arguments(parser) -> None:
    _add_common(parser)
    parser.add_argument("--duration", default=0.08, help="simulated time [s]")
    parser.add_argument("--velocity", default="measured", help="measured | estimator (eqs. 4.10-4.11)")
    parser.add_argument("--plots", default=None, metavar="DIR", help="write the thesis' three plots here")
    parser.add_argument("--video", default=None, metavar="FILE", help="render the move to an mp4 (OSMesa)")


def unread_parameters(*, gravity: bool, step_given: bool = False) -> dict[str, str]:
    """The parameters a MuJoCo run with these options does not read, each with where it acts instead
    (``mjarm run`` and ``mjarm sweep`` refuse an override of any of them)."""
    out = {"DELT": f"the DSL replay's RK4 step; the MuJoCo run steps at {MUJOCO_TIMESTEP:g} s (errata E000-R05)"}
    if not gravity:
        out.update(dict.fromkeys(("g", "gravity_load_in_TL3"), "the gravity runs' constants: add --gravity"))
    if step_given:
        out.update(dict.fromkeys(("RX", "RY", "RZ"), "the default step; --step gives the commanded move"))
    return out


def _resolve(args) -> tuple[ParamSet, float, list | None]:
    base = param_set(args.params)
    (p,) = apply_set_arguments(args.set, base)
    load = check_finite_number("--load", getattr(args, "load", 0.0), lo=0.0, hi=LOAD_MAX)
    targets = parse_vector("--step", args.step, 3, lo=-10.0, hi=10.0, unit="inches")
    for name, why in unread_parameters(gravity=getattr(args, "gravity", False),
                                       step_given=targets is not None).items():
        refuse_override(p, base, name, why)
    return p, load, targets


def run_cli(args) -> dict:
    p, load, targets = _resolve(args)
    if args.velocity not in ("measured", "estimator"):
        raise ParameterError("--velocity", args.velocity, "'measured' or 'estimator'")
    duration = check_finite_number("--duration", args.duration, lo=DURATION_RANGE_S[0], hi=DURATION_RANGE_S[1])
    mv = run(p, load=load, gravity=args.gravity, duration=duration, targets_in=targets, velocity=args.velocity)
    out = {"system": SYSTEM, "params": {"set": p.name, "load": load, "gravity": args.gravity, **p.as_dict()},
           "metrics": metrics(mv),
           "units": {"move_time_s": "s", "settle_time_s": "s", "overshoot": "in", "steady_state_error": "in",
                     "load": "oz·s²/in"}}
    if args.plots:
        title = f"load {load:g}, {'gravity' if args.gravity else 'no gravity'}, {p.name} parameters"
        out["plots"] = [str(x) for x in plot_move(mv, Path(args.plots), "rectangular", title)]
    if args.video:
        out["video"] = render_move(mv, args.video, p, load=load, gravity=args.gravity)
    return out


def _ms(t: float) -> str:
    return "not reached (the 1e-4 in band is not held within the run)" if not np.isfinite(t) else f"{t * 1e3:.2f} ms"


def summarize(out: dict) -> str:
    m = out["metrics"]
    f = lambda xs, k=1e3: ", ".join(f"{a}={x * k:.2f}" for a, x in zip(AXES, xs))  # noqa: E731
    return (f"rectangular arm, params {out['params']['set']}, load {out['params']['load']:g} oz·s²/in, "
            f"gravity {'on' if out['params']['gravity'] else 'off'}\n"
            f"  move time {_ms(m['move_time_s'])} (axis order {' '.join(m['axis_order'])})\n"
            f"  2% settling [ms]: {f(m['settle_time_s'])}\n"
            f"  overshoot [in]: {', '.join(f'{a}={x:.2e}' for a, x in zip(AXES, m['overshoot']))}\n"
            f"  steady-state error band [in]: {', '.join(f'{a}={x:.1e}' for a, x in zip(AXES, m['steady_state_error']))}")


def add_critical_load_arguments(parser) -> None:
    _add_common(parser, with_load=False)
    parser.add_argument("--probes", type=whole_number, default=1, help="parallel probes per bisection round (processes)")
    parser.add_argument("--max-load", default=CRITICAL_LOAD_HI,
                        help=f"upper end of the search [oz·s²/in] (default {CRITICAL_LOAD_HI:g}; the text's "
                             f"parameters need 4)")


def critical_load_cli(args) -> dict:
    p, _, targets = _resolve(args)
    if args.probes < 1 or args.probes > 64:
        raise ParameterError("--probes", args.probes, "an integer in [1, 64]")
    hi = check_finite_number("--max-load", getattr(args, "max_load", CRITICAL_LOAD_HI), lo=0.0, hi=LOAD_MAX,
                             lo_open=True)
    res = critical_load(p, gravity=args.gravity, targets_in=targets, probes=args.probes, hi=hi)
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


def bench_cases():
    """``mjarm bench``: the unloaded move (App. B as run) in MuJoCo vs the DSL replay."""
    return [BenchCase(system=SYSTEM, name="unloaded move", duration_s=0.04,
                      model=lambda: build(AS_RUN, timestep=MUJOCO_TIMESTEP).model,
                      run_what="curve follower, dcmotor, Euler at 10 µs (run)",
                      run=lambda T: run(AS_RUN, duration=T),
                      reference_what="DSL replay of App. B, RK4 at DELT = 50 µs (reference_run)",
                      reference=lambda T: reference_run(AS_RUN, duration=T))]


register_system(System(name=SYSTEM, title="Rectangular rack-and-pinion arm (seed 000, ch. III-VI)", source=SOURCE,
                       add_run_arguments=add_run_arguments, run=run_cli, summarize=summarize,
                       add_critical_load_arguments=add_critical_load_arguments, critical_load=critical_load_cli,
                       bench=bench_cases))


# ----------------------------------------------------------------------------------------------
# Experiments (ch. III and VI)
# ----------------------------------------------------------------------------------------------
ROBUSTNESS_CASES = {
    # name: (factors, thesis critical load, source)
    "nominal": ({}, 0.83, "Figs 6.4-6.12, ch. VI.B.1.a"),
    "R-10%, L+10%": ({"R": 0.9, "L": 1.1}, 0.94, "Figs 6.26-6.31, ch. VI.C"),
    "R-10%, L+10%, Kt,Kv+10%": ({"R": 0.9, "L": 1.1, "Kt": 1.1, "Kv": 1.1}, 1.08, "Figs 6.32-6.35, ch. VI.C"),
    "R-10%, L+10%, Kt,Kv-10%": ({"R": 0.9, "L": 1.1, "Kt": 0.9, "Kv": 0.9}, 0.80, "Figs 6.36-6.39, ch. VI.C"),
}
# The loads the thesis plots for each robustness case (at and just above its critical load)
ROBUSTNESS_FIGURES = {
    "R-10%, L+10%": [(0.0, "Figs 6.26-6.27"), (0.94, "Figs 6.28-6.29"), (0.98, "Figs 6.30-6.31")],
    "R-10%, L+10%, Kt,Kv+10%": [(1.08, "Figs 6.32-6.33"), (1.12, "Figs 6.34-6.35")],
    "R-10%, L+10%, Kt,Kv-10%": [(0.80, "Figs 6.36-6.37"), (0.84, "Figs 6.38-6.39")],
}


def _fig_dir(ctx: ExperimentContext) -> Path:
    d = Path(ctx.out_dir)
    d.mkdir(parents=True, exist_ok=True)
    return d


def _move_comparisons(res: ExperimentResult, key: str, fig: str, mv: Move, mv_pub: Move, ref: Move) -> None:
    m, mp = metrics(mv), metrics(mv_pub)
    res.add(Comparison(f"{SYSTEM}.{key}.move_time", SOURCE, fig, "move time (slowest axis within 1e-4 in)", "ms",
                       42.0, m["move_time_s"] * 1e3, mp["move_time_s"] * 1e3, atol=1.0,
                       errata="E000-R06" if abs(m["move_time_s"] * 1e3 - 42.0) > 1.0 else None,
                       note="thesis: 'from Figure 6.2 this time is read 42 msec' (read off a plot: ±1 ms)"))
    res.add(Comparison(f"{SYSTEM}.{key}.axis_order", SOURCE, fig, "order in which the axes complete", "-",
                       "y z x", " ".join(m["axis_order"]), " ".join(mp["axis_order"]),
                       note="ch. VI.B.1.a: y first, x last, z intermediate"))
    res.add(Comparison(f"{SYSTEM}.{key}.steady_state_error", SOURCE, fig, "steady-state error band (largest axis)",
                       "in", [1e-6, 1e-4], max(m["steady_state_error"]), max(mp["steady_state_error"]),
                       note="'a steady state accuracy of the order of 1e-5 inches': band one decade either side"))
    cv = compare_moves(mv, ref)
    res.crossval["MuJoCo vs DSL replay: max |ΔCR| / stroke"] = {
        "max_error": max(cv["max_position_diff_fraction_of_stroke"]), "tolerance": 0.01, "unit": "-"}
    res.crossval["MuJoCo vs DSL replay: 2% settling time"] = {
        "max_error": float(np.max(np.abs(cv["settle_time_diff_s"]))), "tolerance": 1e-3, "unit": "s"}
    res.crossval["MuJoCo vs DSL replay: move time"] = {
        "max_error": abs(cv["move_time_diff_s"]), "tolerance": 1e-3, "unit": "s"}


@experiment(SYSTEM, "unloaded", title="Unloaded arm, no gravity", reproduces="Figs 6.1-6.3", source=SOURCE,
            quick=True, cost_s=3)
def exp_unloaded(ctx: ExperimentContext) -> ExperimentResult:
    res = ExperimentResult(f"{SYSTEM}.unloaded", SYSTEM, "Unloaded arm, no gravity", "Figs 6.1-6.3")
    mv, mv_pub = run(AS_RUN), run(PUBLISHED)
    ref = reference_run(AS_RUN)
    _move_comparisons(res, "unloaded", "Figs 6.1-6.3, ch. VI.B.1.a", mv, mv_pub, ref)
    res.metrics = {"as-run": metrics(mv), "published": metrics(mv_pub), "dsl_replay": metrics(ref)}
    if ctx.plots:
        for path, cap in zip(plot_move(mv, _fig_dir(ctx), "unloaded", "unloaded arm, no gravity", ref=ref),
                             ("Fig. 6.1 phase plane", "Fig. 6.2 step response", "Fig. 6.3 error curves")):
            res.figure(path, f"{cap} (unloaded, no gravity; as-run parameters; dotted: DSL replay)")
    if ctx.video:
        v = render_move(mv, _fig_dir(ctx) / "unloaded.mp4", AS_RUN)
        v["caption"] = "Unloaded unit step on all three axes (Figs 6.1-6.3), 50× slow motion"
        res.videos.append(v)
    return res


def _critical_pair(factors: dict, *, gravity: bool = False, targets=None) -> tuple[dict, dict]:
    a = critical_load(AS_RUN.scaled(**factors) if factors else AS_RUN, gravity=gravity, targets_in=targets)
    b = critical_load(PUBLISHED.scaled(**factors) if factors else PUBLISHED, gravity=gravity, targets_in=targets,
                      hi=4.0)
    return a, b


@experiment(SYSTEM, "loads", title="Loaded arm and the critical load, no gravity", reproduces="Figs 6.4-6.12",
            source=SOURCE, cost_s=20)
def exp_loads(ctx: ExperimentContext) -> ExperimentResult:
    res = ExperimentResult(f"{SYSTEM}.loads", SYSTEM, "Loaded arm and the critical load, no gravity", "Figs 6.4-6.12")
    figs = {0.83: "Figs 6.4-6.6", 0.9: "Figs 6.7-6.9", 1.5: "Figs 6.10-6.12"}
    for load, fig in figs.items():
        mv = run(AS_RUN, load=load, duration=0.12)
        res.metrics[f"load {load}"] = metrics(mv)
        if ctx.plots and not ctx.quick:
            for path, cap in zip(plot_move(mv, _fig_dir(ctx), f"load_{load:g}", f"load {load:g}, no gravity"),
                                 ("phase plane", "step response", "error curves")):
                res.figure(path, f"{fig}: {cap}, load {load:g} oz·s²/in (as-run)")
    over_15 = res.metrics["load 1.5"]["overshoot"]
    res.add(Comparison(f"{SYSTEM}.loads.overshoot_at_1.5", SOURCE, "Figs 6.10-6.12", "all axes overshoot at load 1.5",
                       "-", "yes", "yes" if min(over_15) > OVERSHOOT_CRITERION_IN else "no",
                       note=f"overshoot x, y, z = {', '.join(f'{x:.3f}' for x in over_15)} in"))
    a, b = _critical_pair({})
    res.add(Comparison(f"{SYSTEM}.critical_load.nominal", SOURCE, "Figs 6.4-6.12, ch. VI.B.1.a", "critical load",
                       "oz/in/sec²", 0.83, a["critical_load"], b["critical_load"], rtol=0.05,
                       note=CRITERION + f"; closed form (z axis) {critical_load_analytic(AS_RUN)[2]:.3f}; "
                       "text parameters give their own value (errata E000-R01)"))
    res.metrics["critical_load"] = {"as-run": a, "published": b,
                                    "analytic_per_axis_as_run": critical_load_analytic(AS_RUN).tolist(),
                                    "analytic_per_axis_published": critical_load_analytic(PUBLISHED).tolist()}
    ref = critical_load(AS_RUN, engine="reference")
    res.crossval["critical load: MuJoCo vs DSL replay"] = {
        "max_error": abs(a["critical_load"] - ref["critical_load"]), "tolerance": 0.02, "unit": "oz·s²/in"}
    res.metrics["critical_load"]["dsl_replay"] = ref
    return res


@experiment(SYSTEM, "robustness", title="Robustness to ±10 % motor parameters, no gravity",
            reproduces="Figs 6.22-6.39", source=SOURCE, cost_s=40)
def exp_robustness(ctx: ExperimentContext) -> ExperimentResult:
    res = ExperimentResult(f"{SYSTEM}.robustness", SYSTEM, "Robustness to ±10 % motor parameters", "Figs 6.22-6.39")
    base = metrics(run(AS_RUN))["settle_time_s"]
    for sign, fig in ((1.1, "Figs 6.22-6.23"), (0.9, "Figs 6.24-6.25")):
        p = AS_RUN.scaled(Kt=sign, Kv=sign)
        mv = run(p)
        st = metrics(mv)["settle_time_s"]
        dst = np.array(st) - np.array(base)
        same_sign = bool(np.all(np.sign(dst) == np.sign(sign - 1.0)) or np.all(np.abs(dst) < 2e-4))
        res.metrics[f"Kt,Kv x{sign}"] = {"settle_time_s": st, "change_s": dst.tolist()}
        res.add(Comparison(f"{SYSTEM}.robustness.ktkv_{sign}", SOURCE, fig,
                           f"settling-time change with Kt, Kv ×{sign} has the sign of the variation (all axes)", "-",
                           "yes", "yes" if same_sign else "no", None,
                           errata=None if same_sign else "E000-R09",
                           note=f"Δ 2 % settling x, y, z = {', '.join(f'{x * 1e3:+.2f}' for x in dst)} ms "
                                "(thesis: 'very small ... has the same sign with the variation')"))
        if ctx.plots:
            paths = plot_move(mv, _fig_dir(ctx), f"ktkv_{sign}", f"Kt, Kv ×{sign}, unloaded")
            res.figure(paths[0], f"{fig}: phase plane with Kt and Kv ×{sign} (unloaded, as-run)")
    for name, (factors, thesis, fig) in ROBUSTNESS_CASES.items():
        if name == "nominal":
            continue
        a, b = _critical_pair(factors)
        res.add(Comparison(f"{SYSTEM}.critical_load.{name}", SOURCE, fig, f"critical load, {name}", "oz/in/sec²",
                           thesis, a["critical_load"], b["critical_load"], rtol=0.05, note=CRITERION))
        res.metrics[f"critical_load {name}"] = {"as-run": a, "published": b,
                                                "analytic_as_run": float(critical_load_analytic(AS_RUN.scaled(**factors)).min())}
        if ctx.plots and not ctx.quick:
            for load, figs in ROBUSTNESS_FIGURES[name]:
                mv = run(AS_RUN.scaled(**factors), load=load, duration=0.12)
                stem = f"robust_{name.replace('%', 'pct').replace(',', '').replace(' ', '_')}_load_{load:g}"
                ph, st, _ = plot_move(mv, _fig_dir(ctx), stem, f"{name}, load {load:g}")
                first, _, last = figs.partition("-")
                res.figure(ph, f"{first}: phase plane, {name}, load {load:g} (as-run)")
                res.figure(st, f"{figs}: step response, {name}, load {load:g} (as-run)")
    return res


@experiment(SYSTEM, "disturbance", title="Disturbance rejection, no gravity", reproduces="Figs 6.16-6.21",
            source=SOURCE, cost_s=6)
def exp_disturbance(ctx: ExperimentContext) -> ExperimentResult:
    res = ExperimentResult(f"{SYSTEM}.disturbance", SYSTEM, "Disturbance rejection", "Figs 6.16-6.21")
    figs = {0.010: "Figs 6.16-6.17", 0.020: "Figs 6.18-6.19", 0.050: "Figs 6.20-6.21"}
    for t0, fig in figs.items():
        mv = run(AS_RUN, disturbance={"t0": t0}, duration=0.12)
        ref = reference_run(AS_RUN, disturbance={"t0": t0}, duration=0.12)
        final = np.abs(mv.error[-1])
        res.add(Comparison(f"{SYSTEM}.disturbance.{int(t0 * 1e3)}ms", SOURCE, fig,
                           f"final error after the 2 ms pulse at {t0 * 1e3:.0f} ms (largest axis)", "in",
                           [0.0, 1e-4], float(final.max()), None,
                           note="App. D: RTH = REF + 10·(STEP(t0) − STEP(t0 + 2 ms)) [motor rad]; 'all links go to the commanded position'"))
        cv = compare_moves(mv, ref)
        res.crossval[f"disturbance {t0 * 1e3:.0f} ms: max |ΔCR| / stroke"] = {
            "max_error": max(cv["max_position_diff_fraction_of_stroke"]), "tolerance": 0.01, "unit": "-"}
        if ctx.plots:
            paths = plot_move(mv, _fig_dir(ctx), f"disturbance_{int(t0 * 1e3)}ms", f"disturbance at {t0 * 1e3:.0f} ms", ref=ref)
            res.figure(paths[0], f"{fig.split('-')[0]}: phase plane, disturbance at {t0 * 1e3:.0f} ms")
            res.figure(paths[1], f"{fig}: step response, disturbance at {t0 * 1e3:.0f} ms")
    return res


@experiment(SYSTEM, "pickup", title="Load pick-up and return", reproduces="Figs 6.13-6.15", source=SOURCE, cost_s=3)
def exp_pickup(ctx: ExperimentContext) -> ExperimentResult:
    res = ExperimentResult(f"{SYSTEM}.pickup", SYSTEM, "Load pick-up (0.3) and return", "Figs 6.13-6.15")
    mv = run(AS_RUN, pickup={"load": 0.3}, duration=0.12)
    t_pick = mv.meta["picked_at"]
    back = metrics(mv, t_from=t_pick)
    res.metrics = {"picked_at_s": t_pick, "return": back}
    res.add(Comparison(f"{SYSTEM}.pickup.return_overshoot", SOURCE, "Figs 6.13-6.15",
                       "largest overshoot on the return with load 0.3", "in", [-1.0, OVERSHOOT_CRITERION_IN],
                       max(back["overshoot"]), None,
                       note="'good curve following characteristics for all joints' (0.3 < critical load); "
                            "the load is picked when the slowest axis completes the move (1e-4 in)"))
    if ctx.plots:
        for path, cap in zip(plot_move(mv, _fig_dir(ctx), "pickup", "pick-up (load 0.3) and return"),
                             ("Fig. 6.13 phase plane", "Fig. 6.14 time response", "Fig. 6.15 error curves")):
            res.figure(path, f"{cap}, load pick-up 0.3 and return (as-run)")
    return res


@experiment(SYSTEM, "gravity", title="Gravitational torques included", reproduces="Figs 6.40-6.49",
            source=SOURCE, cost_s=40)
def exp_gravity(ctx: ExperimentContext) -> ExperimentResult:
    res = ExperimentResult(f"{SYSTEM}.gravity", SYSTEM, "Gravitational torques included", "Figs 6.40-6.49")
    mv = run(AS_RUN, gravity=True)
    ref = reference_run(AS_RUN, gravity=True)
    m = metrics(mv)
    tail = mv.t >= mv.t[-1] - 0.010
    z_err = float(np.mean(mv.error[tail, 2]))
    res.add(Comparison(f"{SYSTEM}.gravity.z_steady_state_error", SOURCE, "Figs 6.40-6.42, ch. VI.B.2",
                       "z-axis mean steady-state error (positive: stops below the command)", "in", [1e-6, 1e-4],
                       z_err, None, note="'stops 1e-5 inches lower than the desired position'"))
    cv = compare_moves(mv, ref)
    res.crossval["gravity: MuJoCo vs DSL replay max |ΔCR| / stroke"] = {
        "max_error": max(cv["max_position_diff_fraction_of_stroke"]), "tolerance": 0.01, "unit": "-"}
    nominal = critical_load(AS_RUN)["critical_load"]
    up_a, up_b = _critical_pair({}, gravity=True)
    res.add(Comparison(f"{SYSTEM}.critical_load.gravity_against", SOURCE, "Figs 6.43-6.45, ch. VI.B.2",
                       "critical load moving against gravity (z up)", "oz/in/sec²", 0.86, up_a["critical_load"],
                       up_b["critical_load"], rtol=0.05, note=CRITERION))
    dn_a = critical_load(AS_RUN, gravity=True, targets_in=[1.0, 1.0, -1.0])
    change_up = up_a["critical_load"] / nominal - 1.0
    change_dn = dn_a["critical_load"] / nominal - 1.0
    res.add(Comparison(f"{SYSTEM}.critical_load.gravity_change_against", SOURCE, "ch. VI.B.2",
                       "change of the critical load moving against gravity", "%", 3.0, 100 * change_up, None,
                       atol=1.5, note="thesis: 'a small (3%) change ... positive against gravity'"))
    res.add(Comparison(f"{SYSTEM}.critical_load.gravity_change_with", SOURCE, "ch. VI.B.2",
                       "change of the critical load moving with gravity (z down)", "%", -3.0, 100 * change_dn, None,
                       atol=1.5, note="thesis: '... negative if it is moving with gravity'"))
    res.metrics = {"unloaded": m, "critical_load_against": up_a, "critical_load_against_published": up_b,
                   "critical_load_with": dn_a, "nominal_no_gravity": nominal}
    mvd = run(AS_RUN, gravity=True, disturbance={"t0": 0.050}, duration=0.12)
    res.add(Comparison(f"{SYSTEM}.gravity.disturbance_50ms", SOURCE, "Figs 6.46-6.47",
                       "final error after the pulse at 50 ms, with gravity", "in", [0.0, 1e-4],
                       float(np.abs(mvd.error[-1]).max()), None, note="'all links go to the commanded position'"))
    mvr = run(AS_RUN.scaled(Kt=0.9, Kv=0.9, R=0.9, L=1.1), gravity=True, load=0.82, duration=0.12)
    res.add(Comparison(f"{SYSTEM}.gravity.robust_0.82", SOURCE, "Figs 6.48-6.49",
                       "overshoot with Kt, Kv, R −10 %, L +10 %, load 0.82, gravity", "in", [-1.0, OVERSHOOT_CRITERION_IN],
                       max(metrics(mvr)["overshoot"]), None, note="'behaves exactly as under no gravity'"))
    if ctx.plots:
        for path, cap in zip(plot_move(mv, _fig_dir(ctx), "gravity", "unloaded, with gravity", ref=ref),
                             ("Fig. 6.40 phase plane", "Fig. 6.41 step response", "Fig. 6.42 error curves")):
            res.figure(path, f"{cap} (unloaded, with gravity, as-run)")
        mv86 = run(AS_RUN, gravity=True, load=0.86, duration=0.12)
        paths = plot_move(mv86, _fig_dir(ctx), "gravity_load_0.86", "load 0.86, with gravity")
        res.figure(paths[1], "Fig. 6.44 step response, load 0.86 with gravity (as-run)")
    return res


@experiment(SYSTEM, "model_alone", title="The second-order model alone (ch. III)", reproduces="Figs 3.2-3.3",
            source=SOURCE, quick=True, cost_s=1)
def exp_model_alone(ctx: ExperimentContext) -> ExperimentResult:
    """App. A: the ideal model C̈ = Km·V under curve following, Km = 59.29, 1 in step (RO = 0.5).

    Closed form: full acceleration until Km·Vsat·t equals A·K1·sqrt(R − ½·Km·Vsat·t²), then the
    curve Ė = −A·K1·sqrt(E), reached in 2·sqrt(E_s)/(A·K1).  The simulation (exact per-step
    integration, 1 µs) must agree.
    """
    res = ExperimentResult(f"{SYSTEM}.model_alone", SYSTEM, "Second-order model alone", "Figs 3.2-3.3")
    km, vsat, k1, ro = 59.29, 150.0, 0.6, 0.5
    a = np.sqrt(2 * km * vsat)
    ref = 1.0 / ro
    # switching time: (km vsat t)^2 = (a k1)^2 (ref - km vsat t^2 / 2)
    acc = km * vsat
    qa, qb = acc ** 2 + (a * k1) ** 2 * acc / 2, (a * k1) ** 2 * ref
    ts = np.sqrt(qb / qa)
    es = ref - 0.5 * acc * ts ** 2
    e_done = 1e-4 / ro                       # 'arrived': within 1e-4 in
    t_total = ts + 2 * (np.sqrt(es) - np.sqrt(e_done)) / (a * k1)
    h = 1e-6
    n = int(0.1 / h)
    c = cd = 0.0
    t_hit = None
    cs = np.empty(n)
    vel = np.empty(n)
    xd = np.empty(n)
    for i in range(n):
        e = ref - c
        x = np.sign(e) * a * k1 * np.sqrt(abs(e))
        v = min(max(1e4 * (x - cd), -vsat), vsat)
        c += cd * h + 0.5 * km * v * h * h
        cd += km * v * h
        cs[i], vel[i], xd[i] = c, cd, x
        if t_hit is None and ref - c < e_done:
            t_hit = (i + 1) * h
    res.crossval["model alone: simulated vs closed-form arrival time"] = {
        "max_error": abs(t_hit - t_total), "tolerance": 2e-4, "unit": "s"}
    res.metrics = {"switch_time_s": ts, "arrival_time_closed_form_s": t_total, "arrival_time_simulated_s": t_hit,
                   "peak_velocity_in_s": float(vel.max() * ro)}
    res.add(Comparison(f"{SYSTEM}.model_alone.final_position", SOURCE, "Fig. 3.3", "final position of the model", "in",
                       1.0, float(cs[-1] * ro), None, atol=1e-4, note="'good performance of the model'"))
    if ctx.plots:
        from ..plots import COLORS, new_figure, save
        tt = np.arange(1, n + 1) * h
        fig, ax = new_figure(1, 2, title="Second-order model alone, Km = 59.29, 1 in step (App. A)", figsize=(9, 3.6))
        ax[0, 0].plot(cs * ro, vel * ro, color=COLORS["model"], label="ĊX (model)")
        ax[0, 0].plot(cs * ro, xd * ro, color=COLORS["command"], ls="--", label="ẊX (commanded velocity)")
        ax[0, 0].set_xlabel("CX (in)"); ax[0, 0].set_ylabel("velocity (in/s)"); ax[0, 0].legend()
        ax[0, 1].plot(tt * 1e3, cs * ro, color=COLORS["model"], label="CX (model)")
        ax[0, 1].axhline(1.0, color=COLORS["command"], ls="--", label="R")
        ax[0, 1].set_xlabel("time (ms)"); ax[0, 1].set_ylabel("position (in)"); ax[0, 1].legend()
        res.figure(save(fig, _fig_dir(ctx) / "model_alone.png"), "Figs 3.2-3.3: phase plane and step response of the model alone")
    return res


@experiment(SYSTEM, "actuator_loop", title="The dcmotor current step and the integrator choice",
            reproduces="eq. 3.1 (errata E000-R05)", source=SOURCE, quick=True, cost_s=2)
def exp_actuator_loop(ctx: ExperimentContext) -> ExperimentResult:
    """Current response to a 1 V step with the shaft locked vs i(t) = V/R·(1 − exp(−t R/L))."""
    res = ExperimentResult(f"{SYSTEM}.actuator_loop", SYSTEM, "dcmotor current step, integrators", "eq. 3.1")
    p = AS_RUN
    for integ in ("euler", "implicitfast", "rk4"):
        err = current_step_error(p, integrator=integ)
        res.crossval[f"current step, {integ}, h = 10 µs: max |i − i_exact| / i_ss"] = {
            "max_error": err, "tolerance": 1e-9 if integ != "rk4" else None, "unit": "-",
            "note": "exact update" if integ != "rk4" else "RK4: exact update of the stage-averaged derivative, first order (not used)"}
        res.metrics[integ] = err
    return res


def current_step_error(p: ParamSet, *, integrator: str = "euler", timestep: float = 1e-5, volts: float = 1.0,
                       duration: float = 1e-3) -> float:
    """Largest relative error of MuJoCo's dcmotor current vs the analytic first-order lag (rotor locked).

    The rotor is locked by giving the x slide an enormous mass (ω ≈ 0 so no back-EMF): i(t) = V/R·(1 − e^{−tR/L}).
    """
    spec = build_spec(p, timestep=timestep, integrator=integrator)
    spec.body("x_carriage").mass = 1e12
    m = compile_spec(spec)
    d = mujoco.MjData(m)
    s = dcmotor_voltage_scale(p.si("Kt"), p.si("Kv"))
    drive = DCMotorDrive(m, ACTUATORS, s)
    u = np.array([volts, 0.0, 0.0])
    n = int(round(duration / timestep))
    worst = 0.0
    tau = p.si("L") / p.si("R")
    i_ss = volts / p.si("R")
    guard = StateGuard(SYSTEM, m, d)
    for k in range(n):
        drive.apply(d, u)
        mujoco.mj_step(m, d)
        guard((k + 1) * timestep, k * timestep)     # max() would silently skip a NaN error
        exact = i_ss * (1.0 - np.exp(-d.time / tau))
        worst = max(worst, abs(drive.current(d)[0] - exact) / i_ss)
    return float(worst)


@experiment(SYSTEM, "velocity_estimator", title="The text's velocity estimator (eqs. 4.10-4.11) instead of the measured velocity",
            reproduces="ch. IV.C", source=SOURCE, cost_s=2)
def exp_velocity_estimator(ctx: ExperimentContext) -> ExperimentResult:
    """The listings reset Ċ to the integrated motor velocity; the text estimates it from positions."""
    res = ExperimentResult(f"{SYSTEM}.velocity_estimator", SYSTEM, "Velocity estimator variant", "ch. IV.C, eqs. 4.10-4.11")
    mv, ref = run(AS_RUN, velocity="estimator"), reference_run(AS_RUN, velocity="estimator")
    base = metrics(run(AS_RUN))
    res.metrics = {"estimator": metrics(mv), "measured": base, "estimator_dsl_replay": metrics(ref)}
    cv = compare_moves(mv, ref)
    res.crossval["estimator: MuJoCo vs DSL replay max |ΔCR| / stroke"] = {
        "max_error": max(cv["max_position_diff_fraction_of_stroke"]), "tolerance": 0.01, "unit": "-"}
    res.notes.append("No published number: the text describes the estimator but the listings use the measured "
                     "velocity. With it the 2 % settling times are unchanged and the steady-state chatter grows "
                     f"to {max(res.metrics['estimator']['steady_state_error']):.1e} in.")
    if ctx.plots:
        paths = plot_move(mv, _fig_dir(ctx), "velocity_estimator", "velocity estimator (eqs. 4.10-4.11)", ref=ref)
        res.figure(paths[1], "Step response with the velocity estimator of eqs. 4.10-4.11 (no thesis figure)")
    return res
