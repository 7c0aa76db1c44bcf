"""The point-mass three-link revolute arm of seed 000 (Kalogiros 1987, ch. VII-IX, App. G-K).

One module owns the system: its parameters (with provenance), the MjSpec builder of
``models/revolute_arm``, the closed-loop run (the unchanged :class:`CurveFollower` on three native
dcmotors, direct drive), the cross-check against the independent replay
(:mod:`mjarm.reference.revolute_dsl`), metrics, critical-load bisection, the JOINT3-delay
algorithm (ch. X), the experiments of ch. IX and the CLI handlers.

Equations of motion (ch. VII, eqs. 7.3-7.5; App. G), joint order waist (θ1), shoulder (θ2),
elbow (θ3), thesis units oz·in·s, angles in rad:

    T = M(θ) θ̈ + b(θ, θ̇),  M = [[D11+Jm, 0, 0], [0, D22+Jm, D23], [0, D32, D33+Jm]],
    b = [−D112 θ̇1θ̇2 − D113 θ̇1θ̇3,  D211 θ̇1² − D233 θ̇3² − D223 θ̇2θ̇3 + G2,  D311 θ̇1² + D322 θ̇2² + G3]

and Ti = Kt·ii − Bm·θ̇i, L dii/dt = Vi − R ii − Kv θ̇i (eq. 3.1, Table 1 motor, gear 1).
Units at the interface are the thesis': rad, rad/s, oz·s²/in for loads, seconds.
"""
from __future__ import annotations

import dataclasses
import math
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
from ..sim import Signal, simulate

SYSTEM = "revolute"
SOURCE = "seed 000 (Kalogiros 1987, NPS thesis)"
JOINTS = ("waist", "shoulder", "elbow")
ACTUATORS = tuple(f"{j}_motor" for j in JOINTS)
MASS = U.OZS2_PER_IN_KG
CRITICAL_LOAD_HI = 0.4   # oz·s²/in: the search's upper end (2.5× the thesis' 0.157; every published limit ≤ 0.215)
LOAD_MAX = 10.0  # oz·s²/in: the largest payload any entry point accepts (0.157 is the critical load)
DURATION_RANGE_S = (1e-3, 20.0)  # simulated time any entry point accepts: 20 DELT steps to ~55× a move (335-382 ms)
INERTIA = U.OZINS2_KGM2
POINT_INERTIA_SI = 1.0e-10   # kg·m², isotropic inertia given to every point mass (MuJoCo needs > 0)

# ----------------------------------------------------------------------------------------------
# Parameters (thesis units as printed; SI by the factor)
# ----------------------------------------------------------------------------------------------
_COMMON = [
    P("Jm", 0.033, "oz-in-sec²", INERTIA, "kg·m²", "seed 000, Table 1; ch. VII (Jm1 = Jm2 = Jm3 = 0.033); App. H J1-J3"),
    P("Kt", 14.4, "oz-in/amp", U.OZIN_PER_A_NM_PER_A, "N·m/A", "seed 000, Table 1; App. H KT1-KT3", lo_open=True),
    P("Kv", 0.1012, "volts-sec/rad", 1.0, "V·s/rad", "seed 000, Table 1; App. H KV1-KV3", lo_open=True),
    P("Bm", 0.04297, "oz-in-sec/rad", U.OZINS_NMS, "N·m·s/rad", "seed 000, Table 1; App. H BM1-BM3"),
    P("R", 0.91, "ohms", 1.0, "Ω", "seed 000, Table 1; App. H R1-R3", lo_open=True),
    P("L", 1.0e-4, "H", 1.0, "H", "seed 000, Table 1 (100.0 μH); App. H L1-L3 = .0001", lo_open=True),
    P("m1", 0.268, "oz/in/sec² (oz·s²/in)", MASS, "kg", "seed 000, ch. VII.C list; App. H M1", lo_open=True),
    P("m2", 0.227, "oz/in/sec² (oz·s²/in)", MASS, "kg", "seed 000, ch. VII.C list; App. H M2", lo_open=True),
    P("m3", 0.041, "oz/in/sec² (oz·s²/in)", MASS, "kg", "seed 000, ch. VII.C list; App. H M3", lo_open=True),
    P("d1", 15.0, "in", U.IN_M, "m", "seed 000, ch. VII.C list; App. H D1", lo_open=True, hi=1000.0),
    P("d2", 10.0, "in", U.IN_M, "m", "seed 000, ch. VII.C list; App. H D2", lo_open=True, hi=1000.0),
    P("d3", 10.0, "in", U.IN_M, "m", "seed 000, ch. VII.C list; App. H D3", lo_open=True, hi=1000.0),
    P("g", 386.4, "in/sec²", U.IN_M, "m/s²", "seed 000, ch. VII.C list; App. H/J G = 386.4"),
    P("Km1", 0.4225, "rad/volt (rad/(V·s²))", 1.0, "rad/(V·s²)", "seed 000, ch. VIII.C (0.65²); App. H KM1", lo_open=True),
    P("Km2", 0.4225, "rad/volt (rad/(V·s²))", 1.0, "rad/(V·s²)", "seed 000, ch. VIII.C (0.65²); App. H KM2", lo_open=True),
    P("Km3", 4.0, "rad/volt (rad/(V·s²))", 1.0, "rad/(V·s²)", "seed 000, ch. VIII.C (2²); App. H KM3", lo_open=True),
    P("K1", 0.6, "-", 1.0, "-", "seed 000, ch. III.B; App. H K1", lo_open=True),
    P("K2", 10000.0, "-", 1.0, "-", "seed 000, ch. III.B; App. H K2", lo_open=True),
    P("K", 1.0, "-", 1.0, "-", "seed 000, ch. III.B; App. H K", lo_open=True),
    P("Vsat", 150.0, "volts", 1.0, "V", "seed 000, ch. III.B; App. H VSAT", lo_open=True),
    P("T", 0.00025, "sec", 1.0, "s", "seed 000, App. H T = DELS = 0.00025", lo_open=True, hi=0.01),
    P("DELT", 0.00005, "sec", 1.0, "s", "seed 000, App. H CONTRL DELT = 0.00005 (RKSFX)", lo_open=True, hi=0.001),
    P("REF1", 1.0, "rad", 1.0, "rad", "seed 000, App. H REF1 (unit step, ch. IX.A)", lo=-3.0, hi=3.0),
    P("REF2", 1.0, "rad", 1.0, "rad", "seed 000, App. H REF2", lo=-3.0, hi=3.0),
    P("REF3", 1.0, "rad", 1.0, "rad", "seed 000, App. H REF3", lo=-3.0, hi=3.0),
    P("load_gravity", 1.0, "flag", 1.0, "-", "mjarm assumption, seed 000 App. H-K (PARAM LOAD declared, never used legibly); docs/errata/revolute.md E000-V01",
      "1: the payload's weight acts (LOAD added to m3 in D and G terms); 0: payload gravity omitted "
      "(as the rectangular listing's TL3 omits it, App. E); errata E000-V01", lo=0.0, hi=1.0),
]

PUBLISHED = ParamSet("published", _COMMON + [
    P("d23_sin", 0.0, "flag", 1.0, "-", "seed 000, ch. VII.C: D22, D23 with cos θ3 (App. G, G.28)",
      "the figures of ch. IX came from this form (errata E000-V02)", lo=0.0, hi=1.0),
    P("coupling_previous", 0.0, "flag", 1.0, "-", "seed 000, eqs. 7.4-7.5 (simultaneous coupling)", lo=0.0, hi=1.0),
], description="the equations the text states (ch. VII); the published figures of ch. IX came from them")

AS_RUN = ParamSet("as-run", _COMMON + [
    P("d23_sin", 1.0, "flag", 1.0, "-", "seed 000, App. H-K: D22, D23 written with SIN(CR3)",
      "not a mechanical system (D23 ≠ D32); replayed by the reference only (errata E000-V02)", lo=0.0, hi=1.0),
    P("coupling_previous", 1.0, "flag", 1.0, "-", "seed 000, App. H-K: TL2 = D23*CR3DDT + ... (previous evaluation)",
      "errata E000-V03", lo=0.0, hi=1.0),
], description="the DSL listings as printed (Appendices H-K); the reference replays them")

PARAM_SETS = {"published": PUBLISHED, "as-run": AS_RUN}
DEFAULT_SET = "published"

SETTLE_FRACTION = 0.02          # move/settling band: 2 % of the 1 rad step (see metrics())
ARRIVE_BAND_RAD = 1.0e-3        # "arrival": error stays below 1e-3 rad
OVERSHOOT_CRITERION_RAD = 1.0e-3   # critical load: overshoot > 1e-3 rad (0.1 % of the step) on any joint
MUJOCO_TIMESTEP = 5.0e-5        # = DELT; convergence checked in tests (E000-V05)
DURATION = 0.6


def param_set(name: str) -> ParamSet:
    try:
        return PARAM_SETS[name]
    except KeyError:
        raise ParameterError("--params", name, "one of " + ", ".join(PARAM_SETS)) from None


def reference_constants(p: ParamSet, *, load: float = 0.0, gravity: bool = False):
    """The reference's :class:`RevoluteConstants` from a ParamSet (thesis units)."""
    from ..reference.revolute_dsl import RevoluteConstants
    three = lambda k: (p.v(k),) * 3  # noqa: E731
    return RevoluteConstants(m1=p.v("m1"), m2=p.v("m2"), m3=p.v("m3"), load=load,
                             load_gravity=1.0 if p.v("load_gravity") > 0.5 else 0.0, d1=p.v("d1"), d2=p.v("d2"),
                             d3=p.v("d3"), g=p.v("g") if gravity else 0.0, jm=three("Jm"), kt=three("Kt"),
                             kv=three("Kv"), r=three("R"), l=three("L"), bm=three("Bm"),
                             km0=(p.v("Km1"), p.v("Km2"), p.v("Km3")))


# ----------------------------------------------------------------------------------------------
# Model
# ----------------------------------------------------------------------------------------------
@dataclasses.dataclass
class Arm:
    model: mujoco.MjModel
    params: ParamSet
    load: float
    gravity: bool
    drive: DCMotorDrive
    encoders: JointEncoders


def build_spec(p: ParamSet = PUBLISHED, *, load: float = 0.0, gravity: bool = False,
               timestep: float = MUJOCO_TIMESTEP, integrator: str = "euler") -> mujoco.MjSpec:
    """The arm as an ``MjSpec``: masses m1-m3 and the payload ``load`` [oz·s²/in] as point masses at
    the link ends, link lengths d1-d3, the Table 1 dcmotor (gear 1, armature Jm, damping Bm) on every
    joint, gravity −g along z when ``gravity``.  The listing's SIN(CR3) form (``d23_sin = 1``) is not
    a mechanical system and cannot be built: ParameterError.
    """
    load = check_finite_number("load", load, lo=0.0, hi=LOAD_MAX)
    timestep = check_finite_number("timestep", timestep, lo=1e-7, hi=1e-3)
    if replay_only(p):
        raise ParameterError("params", p.name, "a mechanical parameter set (d23_sin = 0, coupling_previous = 0); "
                             "the listing's SIN(CR3)/lagged coupling runs in the reference only")
    spec = load_spec("revolute_arm", "scene.xml")
    spec.option.timestep = timestep
    spec.option.integrator = integrator_by_name(integrator)
    spec.option.gravity = [0.0, 0.0, -p.si("g") if gravity else 0.0]
    d1, d2, d3 = p.si("d1"), p.si("d2"), p.si("d3")
    l1, l2, l3 = spec.body("link1"), spec.body("link2"), spec.body("link3")
    l1.mass, l1.ipos = p.si("m1"), [0.0, 0.0, d1]
    l2.pos, l2.mass, l2.ipos = [0.0, 0.0, d1], p.si("m2"), [d2, 0.0, 0.0]
    l3.pos, l3.mass, l3.ipos = [d2, 0.0, 0.0], p.si("m3"), [d3, 0.0, 0.0]
    for b in (l1, l2, l3):
        b.inertia = [POINT_INERTIA_SI] * 3
    spec.geom("link1_rod").fromto = [0, 0, 0, 0, 0, d1]
    spec.geom("link2_rod").fromto = [0, 0, 0, d2, 0, 0]
    spec.geom("link3_rod").fromto = [0, 0, 0, d3, 0, 0]
    spec.geom("m1_ball").pos = [0, 0, d1]
    spec.geom("m2_ball").pos = [d2, 0, 0]
    spec.geom("m3_ball").pos = [d3, 0, 0]
    spec.site("gripper").pos = [d3, 0, 0]
    pay = spec.body("payload")
    pay.pos = [d3, 0.0, 0.0]
    pay.mass = load * MASS
    pay.inertia = [0.0, 0.0, 0.0]
    pay.gravcomp = 0.0 if p.v("load_gravity") > 0.5 else 1.0
    s = dcmotor_voltage_scale(p.si("Kt"), p.si("Kv"))
    vmax = p.v("Vsat") * s
    for name in ACTUATORS:
        a = spec.actuator(name)
        a.gear[0] = 1.0
        a.set_to_dcmotor(motorconst=[p.si("Kt"), p.si("Kv")], resistance=p.si("R"), inductance=[p.si("L"), 0.0])
        a.armature = p.si("Jm")
        a.damping = [p.si("Bm"), 0.0, 0.0]
        a.ctrllimited = 1
        a.ctrlrange = [-vmax, vmax]
    return spec


def build(p: ParamSet = PUBLISHED, *, load: float = 0.0, gravity: bool = False,
          timestep: float = MUJOCO_TIMESTEP, integrator: str = "euler") -> Arm:
    model = compile_spec(build_spec(p, load=load, gravity=gravity, timestep=timestep, integrator=integrator))
    s = dcmotor_voltage_scale(p.si("Kt"), p.si("Kv"))
    return Arm(model, p, load, gravity, DCMotorDrive(model, ACTUATORS, s), JointEncoders(model, ACTUATORS))


# ----------------------------------------------------------------------------------------------
# Closed-loop runs
# ----------------------------------------------------------------------------------------------
def command_fn(targets: np.ndarray, *, delay3: float = 0.0, disturbance: dict | None = None):
    """RR(t) [rad]: steps at t = 0 (JOINT3's at ``delay3``), plus App. I's pulse
    ``50*(STEP(t0) − STEP(t0 + 0.01))`` on every joint when ``disturbance = {"t0": s}``."""
    targets = np.asarray(targets, float)
    pre = targets.copy()
    pre[2] = 0.0
    t0 = dur = amp = None
    if disturbance:
        t0, dur, amp = disturbance["t0"], disturbance.get("duration", 0.010), disturbance.get("amplitude_rad", 50.0)

    def cmd(t):
        base = pre if t < delay3 - 1e-12 else targets
        if t0 is not None and (t0 - 1e-12) <= t < (t0 + dur - 1e-12):
            return base + amp
        return base
    return cmd


def replay_only(p: ParamSet) -> bool:
    """The listing's SIN(CR3) D22/D23 or its lagged coupling: not a mechanical arm, the DSL replay runs it
    (errata E000-V02, V03)."""
    return p.v("d23_sin") > 0.5 or p.v("coupling_previous") > 0.5


def step_targets(p: ParamSet, targets) -> np.ndarray:
    """The joint step commands [rad]: ``targets`` or the listing's REF1-REF3 (App. H-K PARAM)."""
    return np.array([p.v("REF1"), p.v("REF2"), p.v("REF3")] if targets is None else targets, float)


def gravity_force(model: mujoco.MjModel, data: mujoco.MjData, g_si: float, *, out: np.ndarray | None = None,
                  jacp: np.ndarray | None = None) -> np.ndarray:
    """The generalized force of the bodies' weights at ``data.qpos`` [N·m] (nv,): Σ_b m_b (1 − gravcomp_b) J_bᵀ g,
    g = (0, 0, −g_si), J_b the Jacobian of body b's centre of mass (refreshes the kinematics of ``data``).
    With the model's own gravity this is −qfrc_bias at rest (test ``test_mujoco_gravity_force_is_g2_g3_at_the_start_pose``).
    ``out`` (nv,) and ``jacp`` (3, nv): buffers for the per-step caller."""
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    out = np.zeros(model.nv) if out is None else out
    out[:] = 0.0
    jacp = np.zeros((3, model.nv)) if jacp is None else jacp
    for b in range(1, model.nbody):
        w = model.body_mass[b] * (1.0 - model.body_gravcomp[b])
        if w > 0.0:
            mujoco.mj_jacBodyCom(model, data, jacp, None, b)
            out -= w * g_si * jacp[2]
    return out


GRAVITY_TORQUES = ("pose", "start")


def _gravity_hypothesis(arm: Arm, data: mujoco.MjData, p: ParamSet, gravity_torque: str, gravity_sign):
    """Errata E000-V05 rows 8-9 on MuJoCo, through ``qfrc_applied``.  ``gravity_torque="start"``: the arm is built
    without gravity and the weights' generalized force at the start pose is applied, constant; ``gravity_sign``
    (per joint, ±1): −1 flips that joint's gravity torque (qfrc_applied = −2·its weights' force at the current pose,
    updated after every step).  Returns the ``events`` hook for :func:`mjarm.sim.simulate` (None if constant)."""
    m, g_si = arm.model, p.si("g")
    if gravity_torque == "start":
        data.qfrc_applied[:] = gravity_force(m, data, g_si)
    flip = np.flatnonzero(np.asarray(gravity_sign, float) < 0.0)
    if flip.size == 0:
        return None
    dof = [int(m.jnt_dofadr[m.actuator_trnid[m.actuator(a).id, 0]]) for a in ACTUATORS]
    idx = np.array([dof[j] for j in flip])
    scratch = mujoco.MjData(m)
    force, jacp, flipped = np.zeros(m.nv), np.zeros((3, m.nv)), np.zeros(idx.size)

    def update(m_, d_):
        scratch.qpos[:] = d_.qpos
        gravity_force(m_, scratch, g_si, out=force, jacp=jacp)
        np.take(force, idx, out=flipped)
        np.multiply(flipped, -2.0, out=flipped)
        d_.qfrc_applied[idx] = flipped
    update(m, data)
    return update


MODEL_RESETS = ("always", "after_switch")


def run(p: ParamSet = PUBLISHED, *, load: float = 0.0, gravity: bool = False, duration: float = DURATION,
        targets=None, delay3: float = 0.0, disturbance: dict | None = None, velocity: str = "measured",
        timestep: float = MUJOCO_TIMESTEP, integrator: str = "euler", record_every: int | None = None,
        gravity_torque: str = "pose", gravity_sign=(1.0, 1.0, 1.0), model_reset: str = "always") -> Move:
    """One move of the MuJoCo arm under the (unchanged) curve follower.

    A change of the command (JOINT3's delayed step, App. I's pulse) does not restart the adaptive
    algorithm (``new_move_on_command_change=False``): the listings' N, FLAG and KM run on from t = 0.

    Hypotheses of errata E000-V05 (with ``gravity`` only; defaults: MuJoCo's gravity field):
    ``gravity_torque="start"`` holds the weights' joint torques at their start-pose value;
    ``gravity_sign=(1, -1, 1)`` (or (1, 1, -1)) flips JOINT2's (JOINT3's) gravity torque.  Row 10:
    ``model_reset="after_switch"`` skips the model reset until each joint has switched (``CurveFollower(model_reset=...)``).
    """
    if model_reset not in MODEL_RESETS:
        raise ParameterError("model_reset", model_reset, " or ".join(MODEL_RESETS))
    if gravity_torque not in GRAVITY_TORQUES:
        raise ParameterError("gravity_torque", gravity_torque, " or ".join(GRAVITY_TORQUES))
    gravity_sign = tuple(float(x) for x in gravity_sign)
    if len(gravity_sign) != 3 or any(x not in (1.0, -1.0) for x in gravity_sign):
        raise ParameterError("gravity_sign", gravity_sign, "three of +1 / -1")
    if gravity_torque != "pose" and gravity_sign != (1.0, 1.0, 1.0):
        raise ParameterError("gravity_sign", gravity_sign, "(1, 1, 1) with gravity_torque='start' (one hypothesis at a time)")
    hyp = gravity_torque != "pose" or gravity_sign != (1.0, 1.0, 1.0)
    if hyp and not gravity:
        raise ParameterError("gravity_torque/gravity_sign", (gravity_torque, gravity_sign),
                             "the defaults ('pose', (1, 1, 1)) without gravity (they are gravity hypotheses)")
    duration = check_finite_number("duration", duration, lo=DURATION_RANGE_S[0], hi=DURATION_RANGE_S[1])
    delay3 = check_finite_number("delay3", delay3, lo=0.0, hi=5.0)
    h = check_finite_number("timestep", timestep, lo=1e-7, hi=p.v("T"))
    ratio = p.v("T") / h
    if abs(ratio - round(ratio)) > 1e-6:
        raise ParameterError("timestep", timestep, f"a divisor of the sampling interval T = {p.v('T')} s")
    if record_every is None:
        record_every = max(1, int(round(2.5e-4 / h)))
    arm = build(p, load=load, gravity=gravity and gravity_torque == "pose", timestep=h, integrator=integrator)
    m = arm.model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    events = _gravity_hypothesis(arm, d, p, gravity_torque, gravity_sign) if hyp else None
    targets = step_targets(p, targets)
    command = command_fn(targets, delay3=delay3, disturbance=disturbance)
    ctl = CurveFollower(arm.drive, arm.encoders, km0=[p.v("Km1"), p.v("Km2"), p.v("Km3")], command=command,
                        vsat=p.v("Vsat"), k1=p.v("K1"), k2=p.v("K2"), k=p.v("K"), t_sample=p.v("T"),
                        velocity=velocity, new_move_on_command_change=False, model_reset=model_reset)
    enc = arm.encoders
    sig = {
        "c": Signal(lambda m_, d_: ctl.c, "rad"),
        "cdot": Signal(lambda m_, d_: ctl.cdot, "rad/s"),
        "xdot": Signal(lambda m_, d_: ctl.xdot, "rad/s"),
        "cr": Signal(lambda m_, d_: enc.angle(d_), "rad"),
        "crdot": Signal(lambda m_, d_: enc.rate(d_), "rad/s"),
        "r": Signal(lambda m_, d_: ctl.rth, "rad"),
        "v": Signal(lambda m_, d_: ctl.v, "V"),
        "current": Signal(lambda m_, d_: arm.drive.current(d_), "A"),
        "km": Signal(lambda m_, d_: ctl.km, "rad/(V·s²)"),
    }
    tr = simulate(m, d, ctl, duration=duration, signals=sig, record_every=record_every, system=SYSTEM, events=events)
    meta = {"engine": "mujoco", "params": p.name, "load": load, "gravity": gravity, "timestep": h,
            "integrator": integrator, "velocity": velocity, "delay3": delay3, "disturbance": disturbance,
            "targets": targets.tolist()}
    if hyp:
        meta.update(gravity_torque=gravity_torque, gravity_sign=list(gravity_sign))
    if model_reset != "always":
        meta["model_reset"] = model_reset
    return Move(tr.t, *(tr[k] for k in ("c", "cdot", "xdot", "cr", "crdot", "r", "v", "current", "km")), meta=meta)


def listing_for(p: ParamSet, **overrides):
    """The reference :class:`Listing` for a parameter set (trig / coupling from its flags)."""
    from ..reference.revolute_dsl import Listing
    kw = dict(trig="sin" if p.v("d23_sin") > 0.5 else "cos",
              coupling="previous" if p.v("coupling_previous") > 0.5 else "simultaneous",
              k=p.v("K"), k1=p.v("K1"), k2=p.v("K2"), vsat=p.v("Vsat"), t_sample=p.v("T"), delt=p.v("DELT"))
    kw.update(overrides)
    return Listing(**kw)


def reference_run(p: ParamSet = PUBLISHED, *, load: float = 0.0, gravity: bool = False, duration: float = DURATION,
                  targets=None, delay3: float = 0.0, disturbance: dict | None = None, record_every: int = 5,
                  **listing) -> Move:
    """The same move by the independent replay of App. H-K (RK4 at DELT, SAMPLE at T).

    ``listing`` overrides :class:`~mjarm.reference.revolute_dsl.Listing` fields (velocity, switch,
    km_rule, trig, coupling); defaults: the parameter set's trig/coupling and the reconstructed
    SAMPLE section (estimator, FLAG, eq. 4.9).
    """
    from ..reference.revolute_dsl import simulate as ref_simulate
    load = check_finite_number("load", load, lo=0.0, hi=LOAD_MAX)
    duration = check_finite_number("duration", duration, lo=DURATION_RANGE_S[0], hi=DURATION_RANGE_S[1])
    targets = step_targets(p, targets)
    cst = reference_constants(p, load=load, gravity=gravity)
    lst = listing_for(p, **listing)
    tr = ref_simulate(cst, lst, duration, command=command_fn(targets, delay3=delay3, disturbance=disturbance),
                      record_every=record_every)
    meta = {"engine": "reference", "params": p.name, "load": load, "gravity": gravity, "delay3": delay3,
            "disturbance": disturbance, "targets": targets.tolist(), "listing": dataclasses.asdict(lst)}
    return Move(tr.t, tr.c, tr.cdot, tr.xdot, tr.cr, tr.crdot, tr.rr, tr.v, tr.current, tr.km, meta=meta)


# ----------------------------------------------------------------------------------------------
# Metrics
# ----------------------------------------------------------------------------------------------
def metrics(mv: Move) -> dict:
    """Per-joint metrics in thesis units (rad, s), joint order waist, shoulder, elbow.

    * ``settle_time_s``: time after which |R − CR| stays ≤ 2 % of the step.
    * ``move_time_s``: the slowest joint's 2 % settling time.  The thesis reads the move time off the
      step-response plot (0.4 rad per division, Fig. 9.2), where 2 % of the step is about the line
      width; ``arrive_time_s`` (error ≤ 1e-3 rad) is reported beside it.
    * ``overshoot``: per joint, the largest excursion beyond the final command in the direction of
      the move [rad] (≤ 0: none); ``steady_state_error``: max |error| over the last 20 ms [rad].
    * ``joint2_min_velocity``: JOINT2's minimum velocity (its reverse motion, ch. IX) [rad/s], and
      ``joint2_reverse_s``: how long JOINT2 moves against its command (velocity sign) [s];
      ``joint2_reverse_position_s``: until CR2 is back at its start.
    """
    t, cr, r = mv.t, mv.cr, mv.r
    r_final = r[-1]
    step = r_final - cr[0]
    direction = np.where(step >= 0, 1.0, -1.0)
    err = r_final - cr
    settle = [_last_exit(t, err[:, i], SETTLE_FRACTION * max(abs(step[i]), 1e-12)) for i in range(3)]
    arrive = [_last_exit(t, err[:, i], ARRIVE_BAND_RAD) for i in range(3)]
    overshoot = _overshoot(cr, r_final)
    tail = t >= t[-1] - 0.020
    sse = np.abs(err[tail]).max(axis=0)
    v2 = mv.crdot[:, 1] * direction[1]
    imin = int(np.argmin(v2))
    rev = 0.0
    if v2[imin] < 0:
        back = np.flatnonzero(v2[imin:] >= 0)
        rev = float(t[imin + back[0]]) if len(back) else float("nan")
    x2 = (cr[:, 1] - cr[0, 1]) * direction[1]
    rev_pos = 0.0
    if x2.min() < 0:
        ineg = int(np.argmin(x2))
        back = np.flatnonzero(x2[ineg:] >= 0)
        rev_pos = float(t[ineg + back[0]]) if len(back) else float("nan")
    order = [JOINTS[i] for i in np.argsort(settle)]
    return {"move_time_s": float(np.max(settle)), "arrive_time_s": arrive, "settle_time_s": settle,
            "overshoot": overshoot.tolist(), "steady_state_error": sse.tolist(), "joint_order": order,
            "joint2_min_velocity": float(v2[imin] * direction[1]), "joint2_reverse_s": rev,
            "joint2_reverse_position_s": rev_pos, "joint2_min_position": float(x2.min() * direction[1])}


def compare_moves(a: Move, b: Move) -> dict:
    """MuJoCo vs reference: largest |ΔCR| as a fraction of the stroke, and settling-time differences."""
    return _compare_moves(a, b, metrics)


# ----------------------------------------------------------------------------------------------
# Critical load (bisection, probes in parallel processes)
# ----------------------------------------------------------------------------------------------
CRITERION = (f"critical load = the largest payload for which no joint overshoots its command by more than "
             f"{OVERSHOOT_CRITERION_RAD:g} rad (0.1 % of the 1 rad step; unloaded overshoot ≤ 1e-4 rad) — the "
             f"thesis' onset of overshoot ('JOINT1 catches the commanded curve just at the commanded position', "
             f"ch. IX.B.1.a), bisection to ±0.001 oz·s²/in")
CRITERION_CARRY = (f"maximum load = the largest payload for which every joint settles (2 % band) within the run and "
                   f"none overshoots by more than {OVERSHOOT_CRITERION_RAD:g} rad ('all joints capable to follow the "
                   f"commanded curve immediately after they catch it', ch. IX.B.2.a), bisection to ±0.001 oz·s²/in")


def _fails(args) -> bool:
    p, load, gravity, targets, duration, engine, kind, listing, delay3, joints = args
    if engine == "mujoco":
        mv = run(p, load=load, gravity=gravity, targets=targets, duration=duration, delay3=delay3)
    else:
        mv = reference_run(p, load=load, gravity=gravity, targets=targets, duration=duration, record_every=5,
                           delay3=delay3, **(listing or {}))
    m = metrics(mv)
    over = max(m["overshoot"][j] for j in joints) > OVERSHOOT_CRITERION_RAD
    if kind == "carry":
        return over or not np.all(np.isfinite(m["settle_time_s"])) or max(m["settle_time_s"]) > duration - 0.02
    return over


def critical_load(p: ParamSet = PUBLISHED, *, gravity: bool = False, targets=None, lo: float = 0.0,
                  hi: float = CRITICAL_LOAD_HI, tol: float = 0.002, probes: int = 2, engine: str = "mujoco",
                  kind: str = "overshoot", duration: float | None = None, listing: dict | None = None,
                  delay3: float = 0.0, joints=(0, 1, 2), pool=None) -> dict:
    """k-section for the load where the run first fails the criterion (``kind``: "overshoot" or "carry").

    ``probes`` loads are tried per round, in parallel processes; ``delay3`` delays JOINT3's step
    command in every probe (ch. IX, Figs 9.49-9.50).  ``joints``: whose overshoot counts (0-based; the
    default any joint; ``(0,)`` is the text's own criterion, JOINT1 "catches the commanded curve just
    at the commanded position", errata E000-V12).  Returns ``{"critical_load", "bracket", "criterion",
    "evaluations", "wall_time_s"}``.
    """
    if kind not in ("overshoot", "carry"):
        raise ParameterError("kind", kind, "'overshoot' or 'carry'")
    if engine not in ("mujoco", "reference"):
        raise ParameterError("engine", engine, "'mujoco' or 'reference'")
    duration = (1.0 if gravity else DURATION) if duration is None else \
        check_finite_number("duration", duration, lo=DURATION_RANGE_S[0], hi=DURATION_RANGE_S[1])
    t0 = time.perf_counter()
    delay3 = check_finite_number("delay3", delay3, lo=0.0, hi=5.0)
    joints = tuple(sorted(set(int(j) for j in joints)))
    if not joints or any(j not in (0, 1, 2) for j in joints):
        raise ParameterError("joints", joints, "a non-empty subset of (0, 1, 2) (waist, shoulder, elbow)")
    check_count("probes", probes, what="probes per round")
    own = pool is None and probes > 1
    if own:
        pool = ProcessPoolExecutor(probes)
    mk = lambda x: (p, float(x), gravity, targets, duration, engine, kind, listing, delay3, joints)  # noqa: E731
    try:
        res = threshold_search(_fails, mk, lo=lo, hi=hi, tol=tol, probes=probes, pool=pool if probes > 1 else None)
    finally:
        if own:
            pool.shutdown()
    crit = CRITERION if kind == "overshoot" else CRITERION_CARRY
    if joints != (0, 1, 2):
        crit += f" — overshoot counted on {', '.join(JOINTS[j] for j in joints)} only"
    if not res["failed_at_hi"]:
        return {"critical_load": None, "criterion": crit, "evaluations": res["evaluations"],
                "wall_time_s": time.perf_counter() - t0, "note": f"no failure up to {hi} (the search's upper end; CLI --max-load)"}
    return {"critical_load": round(0.5 * (res["lo"] + res["hi"]), 4), "bracket": [res["lo"], res["hi"]],
            "criterion": crit, "evaluations": res["evaluations"],
            "wall_time_s": time.perf_counter() - t0, "engine": engine, "params": p.name, "gravity": gravity}


def holding_limit_load(p: ParamSet) -> float:
    """Largest payload the shoulder can hold at θ2 = θ3 = 0 with full voltage at stall:
    Kt·Vsat/R = G2 = (m2 + m3 + L)·g·d2 + (m3 + L)·g·d3  →  L [oz·s²/in] (ch. VII G2 with LOAD in m3)."""
    stall = p.v("Kt") * p.v("Vsat") / p.v("R")
    g, d2, d3 = p.v("g"), p.v("d2"), p.v("d3")
    g2_0 = (p.v("m2") + p.v("m3")) * g * d2 + p.v("m3") * g * d3
    return (stall - g2_0) / (g * (d2 + d3))


# ----------------------------------------------------------------------------------------------
# Beyond the thesis (ch. X): the JOINT3 delay that removes JOINT2's reverse motion
# ----------------------------------------------------------------------------------------------
def _curve_reach(a: float, ak1: float, e0: float) -> tuple[float, float, float]:
    """Full acceleration ``a`` from rest into the curve v = AK1·sqrt(E): (t*, v*, move time)."""
    v2 = ak1 ** 2 * e0 / (1.0 + ak1 ** 2 / (2.0 * a))
    v = math.sqrt(v2)
    t_star = v / a
    e_star = e0 - v2 / (2.0 * a)
    return t_star, v, t_star + 2.0 * math.sqrt(max(e_star, 0.0)) / ak1


def choose_delay3(p: ParamSet = PUBLISHED, *, load: float = 0.0, gravity: bool = False, targets=None,
                  q0=(0.0, 0.0, 0.0), margin: float = 1.25, refine: bool = True,
                  candidates: int = 3) -> dict:
    """The JOINT3 step delay that removes JOINT2's reverse motion without lengthening the move.

    From the initial orientation q0 and the commanded steps (signs s2, s3), with the stall torque
    τs = Kt·Vsat/R and the coupled equations 7.4-7.5 at q0 (velocities ≈ 0 at the start):

    * JOINT2 alone (JOINT3 waiting): a2 = (s2·τs − G2)/J2,  J2 = D22 + Jm;
    * during JOINT3's full-acceleration burst both saturate: [J2 D23; D32 J3]·[θ̈2 θ̈3] = [s2τs − G2, s3τs − G3];
      the burst lasts t3* (JOINT3 reaching its curve, :func:`_curve_reach` with the coupled θ̈3);
    * if s2·θ̈2 < 0 the burst costs JOINT2 the velocity Δv = |θ̈2|·t3*; JOINT2 must already have it:
      d_min = margin·Δv/|a2| (margin 1.25 for back-emf, the armature lag and the posture change);
    * JOINT3 must still finish before JOINT2 (the move is not lengthened): d_max = T2 − T3 (ideal move
      times of the curve follower: full acceleration into the curve, then the curve);
    * infeasible if d_min > d_max.  Without ``refine`` the delay is d_min.  With ``refine`` (default)
      ``candidates`` delays evenly spread over [d_min, d_max] are tried on the independent replay of
      the equations (:mod:`mjarm.reference.revolute_dsl`, the planner's model) and the one with the
      shortest predicted move, no reverse motion (≤ 1e-3 rad) and no overshoot (≤ 1e-3 rad) is chosen:
      where JOINT3's deceleration reaction helps JOINT2 (moving against gravity) a later delay
      shortens the move, where JOINT2 moves with gravity it makes JOINT2 overshoot.

    Returns ``{"delay3_s", "feasible", "reason", ...}`` (delay 0 when no reverse motion is predicted).
    """
    targets = step_targets(p, targets)
    load = check_finite_number("load", load, lo=0.0, hi=LOAD_MAX)
    margin = check_finite_number("margin", margin, lo=0.0, lo_open=True)
    candidates = check_count("candidates", candidates, lo=1, what="candidate delays")
    try:
        q0 = np.asarray(q0, float).reshape(3)
    except (TypeError, ValueError):
        raise ParameterError("q0", q0, "three finite joint angles [rad]") from None
    if not np.all(np.isfinite(q0)):
        raise ParameterError("q0", q0, "three finite joint angles [rad]")
    cst = reference_constants(p, load=load, gravity=gravity)
    from ..reference.revolute_dsl import coefficients
    c = coefficients(np.asarray(q0, float), cst, "cos")
    jm = p.v("Jm")
    taus = p.v("Kt") * p.v("Vsat") / p.v("R")
    s = np.sign(targets - np.asarray(q0))
    s[s == 0] = 1.0
    J2, J3, D23, D32 = float(c["D22"]) + jm, float(c["D33"]) + jm, float(c["D23"]), float(c["D32"])
    G2, G3 = float(c["G2"]), float(c["G3"])
    a2 = (s[1] * taus - G2) / J2
    det = J2 * J3 - D23 * D32
    r2, r3 = s[1] * taus - G2, s[2] * taus - G3
    acc2 = (r2 * J3 - D23 * r3) / det
    acc3 = (J2 * r3 - D32 * r2) / det
    km = [p.v("Km1"), p.v("Km2"), p.v("Km3")]
    ak1 = [math.sqrt(2 * k * p.v("Vsat")) * p.v("K1") for k in km]
    e = np.abs(targets - np.asarray(q0))
    t3s, v3s, T3 = _curve_reach(abs(acc3), ak1[2], e[2])
    out = {"a2_alone": a2, "acc2_burst": acc2, "acc3_burst": acc3, "t3_burst_s": t3s, "q0": q0.tolist()}
    if s[1] * a2 <= 0:
        return {**out, "delay3_s": 0.0, "feasible": False,
                "reason": "JOINT2 cannot accelerate against gravity even alone (G2 ≥ stall torque): no delay helps"}
    _, _, T2 = _curve_reach(abs(a2), ak1[1], e[1])
    if s[1] * acc2 >= 0:
        return {**out, "delay3_s": 0.0, "feasible": True, "reason": "no reverse motion predicted", "T2_s": T2, "T3_s": T3}
    dv = abs(acc2) * t3s
    d_min = margin * dv / abs(a2)
    d_max = T2 - T3
    feasible = d_min <= d_max
    delay = d_min
    tried = []
    if feasible and refine:
        best = (math.inf, d_min)
        for d in np.linspace(d_min, d_max, candidates):
            m = metrics(reference_run(p, load=load, gravity=gravity, targets=targets, delay3=float(d),
                                      duration=max(T2 + 0.25, 0.6), record_every=10, velocity="measured",
                                      switch="cdot"))
            ok = abs(m["joint2_min_position"]) <= 1e-3 and max(m["overshoot"]) <= OVERSHOOT_CRITERION_RAD
            score = m["move_time_s"] if ok and math.isfinite(m["move_time_s"]) else math.inf
            tried.append({"delay3_s": float(d), "predicted_move_time_s": m["move_time_s"], "ok": bool(ok)})
            if score < best[0]:
                best = (score, float(d))
        delay = best[1]
    return {**out, "delay3_s": float(delay), "feasible": bool(feasible), "T2_s": T2, "T3_s": T3,
            "d_min_s": float(d_min), "d_max_s": float(d_max), "candidates": tried,
            "reason": "delay + T3 ≤ T2: the move is not lengthened" if feasible else
            "delay + T3 > T2: removing the reverse motion would lengthen the move"}


# ----------------------------------------------------------------------------------------------
# Plots: the thesis' three per experiment (phase plane, step response, error vs time), rad and rad/s
# ----------------------------------------------------------------------------------------------
def plot_move(mv: Move, out_dir: Path, stem: str, title: str, *, ref: Move | None = None) -> list[Path]:
    from ..plots import AXIS_COLORS, COLORS, new_figure, save
    out_dir = Path(out_dir)
    paths = []
    eng = "MuJoCo" if mv.meta.get("engine") == "mujoco" else "DSL replay"
    fig, ax = new_figure(3, 1, title=f"Phase plane (Ċ, ĊR, Ẋ vs CR) — {title}", figsize=(6.5, 7.5))
    for i, j in enumerate(JOINTS):
        x = ax[i, 0]
        x.plot(mv.cr[:, i], mv.cdot[:, i], color=COLORS["model"], lw=0.8, zorder=3, label=f"C{i + 1}DT (model)")
        x.plot(mv.cr[:, i], mv.crdot[:, i], color=COLORS["motor"], label=f"CR{i + 1}DT (arm, {eng})")
        x.plot(mv.cr[:, i], mv.xdot[:, i], color=COLORS["command"], ls="--", label=f"X{i + 1}DOT (commanded)")
        if ref is not None:
            x.plot(ref.cr[:, i], ref.crdot[:, i], color=COLORS["reference"], ls=":", label="CRDT (DSL replay)")
        x.set_xlabel(f"CR{i + 1} (rad)")
        x.set_ylabel(f"JOINT{i + 1} ({j}) (rad/s)")
        x.legend(loc="upper right")
    paths.append(save(fig, out_dir / f"{stem}_phase.png"))
    fig, ax = new_figure(3, 1, title=f"Step response (C, CR, RR vs time) — {title}", figsize=(6.5, 7.5), sharex=True)
    for i, j in enumerate(JOINTS):
        x = ax[i, 0]
        x.plot(mv.t, mv.c[:, i], color=COLORS["model"], lw=0.8, zorder=3, label=f"C{i + 1} (model)")
        x.plot(mv.t, mv.cr[:, i], color=COLORS["motor"], label=f"CR{i + 1} (arm, {eng})")
        x.plot(mv.t, mv.r[:, i], color=COLORS["command"], ls="--", label=f"RR{i + 1} (command)")
        if ref is not None:
            x.plot(ref.t, ref.cr[:, i], color=COLORS["reference"], ls=":", label="CR (DSL replay)")
        x.set_ylabel(f"JOINT{i + 1} (rad)")
        x.legend(loc="lower right")
    ax[2, 0].set_xlabel("time (s)")
    paths.append(save(fig, out_dir / f"{stem}_step.png"))
    fig, ax = new_figure(1, 1, title=f"Error vs time — {title}")
    for i in range(3):
        ax[0, 0].plot(mv.t, mv.error[:, i], color=AXIS_COLORS[i], label=f"E{i + 1} = RR{i + 1} − CR{i + 1}")
    ax[0, 0].set_xlabel("time (s)")
    ax[0, 0].set_ylabel("error (rad)")
    ax[0, 0].legend()
    paths.append(save(fig, out_dir / f"{stem}_error.png"))
    return paths


def render_move(mv: Move, path, p: ParamSet = PUBLISHED, *, load: float = 0.0, gravity: bool = False,
                time_scale: float = 5.0) -> dict:
    from ..render import render_states
    arm = build(p, load=load, gravity=gravity)
    return render_states(arm.model, mv.t, mv.cr, path, camera="overview", time_scale=time_scale,
                         label=f"revolute arm, load {load:g}")


# ----------------------------------------------------------------------------------------------
# Experiments (ch. IX)
# ----------------------------------------------------------------------------------------------
ERRATA = "docs/errata/revolute.md"


def _cmp(res: ExperimentResult, cid: str, fig: str, quantity: str, unit: str, source_value, value, *,
         rtol=None, atol=None, errata=None, note="", value_text_params=None) -> Comparison:
    c = Comparison(id=f"{SYSTEM}.{cid}", source=SOURCE, figure_or_table=fig, quantity=quantity, unit=unit,
                   source_value=source_value, value=None if value is None else float(value),
                   value_text_params=value_text_params, rtol=rtol, atol=atol, errata=None, note=note)
    if c.status != "match" and errata:
        c.errata = errata
        c.status = c.judge()
    return res.add(c)


def _result(name: str, title: str, reproduces: str) -> ExperimentResult:
    return ExperimentResult(experiment=f"{SYSTEM}.{name}", system=SYSTEM, title=title, reproduces=reproduces)


def _case(ctx: ExperimentContext, res: ExperimentResult, stem: str, title: str, figs: str, *,
          p: ParamSet = PUBLISHED, reference: bool = True, **kw) -> tuple[Move, dict]:
    """Run one case on MuJoCo (and the reference with the same controller semantics), plot, cross-check."""
    mv = run(p, **kw)
    m = metrics(mv)
    ref = None
    if reference:
        ref = reference_run(p, velocity="measured", switch="cdot", **kw)
        cmpm = compare_moves(mv, ref)
        res.crossval[f"{stem}.position"] = {"max_error": max(cmpm["max_position_diff_fraction_of_stroke"]),
                                            "tolerance": 0.01, "unit": "fraction of the stroke"}
        # times are sampled every 0.25 ms: round away the float noise of the sample times
        res.crossval[f"{stem}.settle_time"] = {"max_error": round(float(np.nanmax(np.abs(cmpm["settle_time_diff_s"]))), 9),
                                               "tolerance": 0.001, "unit": "s"}
    if ctx.plots:
        for path, kind in zip(plot_move(mv, ctx.out_dir, f"{SYSTEM}_{stem}", title, ref=ref),
                              ("Phase plane", "Step response", "Error curves")):
            res.figure(path, f"{kind}: {title} (thesis {figs})")
    res.metrics[stem] = m
    return mv, m


def _listing_move_time(gravity: bool, **listing) -> dict:
    ref = reference_run(AS_RUN if listing.pop("as_run", False) else PUBLISHED, gravity=gravity, **listing)
    return metrics(ref)


@experiment(SYSTEM, "unloaded", title="Unloaded arm, no gravity: move time, joint order, JOINT2 reverse motion",
            reproduces="Figs 9.1-9.3", source=SOURCE, quick=True, cost_s=6.0)
def exp_unloaded(ctx: ExperimentContext) -> ExperimentResult:
    t0 = time.perf_counter()
    res = _result("unloaded", "Unloaded arm, no gravity", "Figs 9.1-9.3, ch. IX.B.1.a")
    _, m = _case(ctx, res, "unloaded", "unloaded arm (no gravity)", "Figs 9.1-9.3")
    sin = _listing_move_time(False, as_run=True)
    fig = "Fig. 9.2, ch. IX.B.1.a"
    _cmp(res, "unloaded.move_time", fig, "move time (JOINT2's 2 % settling)", "s", 0.335, m["move_time_s"], rtol=0.05,
         note=f"listing as printed (SIN(CR3), lagged coupling; reference): {sin['move_time_s']:.4f} s (E000-V02)")
    _cmp(res, "unloaded.joint1_before_joint2", fig, "JOINT2 settling − JOINT1 settling ('JOINT1 a little earlier')",
         "s", [0.0, 0.06], m["settle_time_s"][1] - m["settle_time_s"][0])
    _cmp(res, "unloaded.joint2_reverse", "Figs 9.1-9.2, ch. IX.B.1.a",
         "time for JOINT2 to overcome LINK3's reaction torque (its velocity back to ≥ 0)", "s", [0.030, 0.050],
         m["joint2_reverse_s"],
         note=f"CR2 back at its start at {m['joint2_reverse_position_s'] * 1e3:.1f} ms; min ĊR2 "
              f"{m['joint2_min_velocity']:.2f} rad/s; listing as printed: reverse {sin['joint2_reverse_s'] * 1e3:.1f} ms, "
              f"min ĊR2 {sin['joint2_min_velocity']:.2f} rad/s")
    _cmp(res, "unloaded.steady_state", "Fig. 9.3, ch. IX.B.1.a", "steady-state error band (max over joints)", "rad",
         [0.0, 1e-4], max(m["steady_state_error"]), note="thesis: 'of the order of 1e-5'")
    res.runtime_s = time.perf_counter() - t0
    return res


@experiment(SYSTEM, "loads", title="Loaded arm, no gravity: 0.04, 0.1, 0.157, 0.2",
            reproduces="Figs 9.4-9.15", source=SOURCE, cost_s=8.0)
def exp_loads(ctx: ExperimentContext) -> ExperimentResult:
    t0 = time.perf_counter()
    res = _result("loads", "Loaded arm, no gravity", "Figs 9.4-9.15, ch. IX.B.1.a")
    figs = {0.04: "Figs 9.4-9.6", 0.1: "Figs 9.7-9.9", 0.157: "Figs 9.10-9.12", 0.2: "Figs 9.13-9.15"}
    ms = {}
    for load, f in figs.items():
        _, ms[load] = _case(ctx, res, f"load_{load:g}", f"load {load:g} (no gravity)", f, load=load)
    v2 = [ms[x]["joint2_min_velocity"] for x in figs]
    _cmp(res, "loads.joint2_negative_velocity_grows", "Figs 9.4, 9.7, ch. IX.B.1.a",
         "JOINT2's initial negative velocity grows with the load (1 = monotone over 0.04, 0.1, 0.157, 0.2)", "-",
         1.0, float(all(a > b for a, b in zip(v2, v2[1:]))), atol=0.0, note=f"min ĊR2 = {np.round(v2, 3).tolist()} rad/s")
    _cmp(res, "loads.joint1_overshoot_at_0.2", "Figs 9.13-9.14", "JOINT1 overshoot at load 0.2", "rad",
         [OVERSHOOT_CRITERION_RAD, 1.0], ms[0.2]["overshoot"][0])
    _cmp(res, "loads.no_overshoot_at_0.157", "Figs 9.10-9.11", "largest overshoot at the critical load 0.157", "rad",
         [-1.0, OVERSHOOT_CRITERION_RAD], max(ms[0.157]["overshoot"]))
    _cmp(res, "loads.joint2_overshoot_at_0.2", "Figs 9.13-9.15", "JOINT2 overshoot at load 0.2 ('JOINT2 starts overshooting too')",
         "rad", [OVERSHOOT_CRITERION_RAD, 1.0], ms[0.2]["overshoot"][1],
         errata="E000-V12",
         note="text form: ours exceeds 1e-3 rad from 0.225 = JOINT2's end-pose deceleration limit 0.223 (closed form, "
              "E000-V06); the listing as printed gives it (E000-V11, V12)")
    sin02 = metrics(reference_run(AS_RUN, load=0.2))
    res.metrics["listing_as_printed.load_0.2"] = {k: sin02[k] for k in ("overshoot", "settle_time_s", "move_time_s")}
    _cmp(res, "loads.listing_as_printed.joint2_overshoot_at_0.2", "Figs 9.13-9.15",
         "JOINT2 overshoot at load 0.2, listing as printed (SIN(CR3))", "rad", [OVERSHOOT_CRITERION_RAD, 1.0],
         sin02["overshoot"][1], note=f"{_PRINTED_NOTE}; JOINT1 {sin02['overshoot'][0]:.2e} rad")
    res.runtime_s = time.perf_counter() - t0
    return res


_PRINTED_NOTE = "reference replay (the printed listing is not a mechanical arm); the thesis' overshoot and load-limit " \
                "statements are this program's (E000-V12)"


def _crit_cmp(res, cid, fig, label, source_value, p, *, gravity=False, kind="overshoot", targets=None, pool=None,
              errata=None, note="", engine="mujoco", joints=(0, 1, 2)):
    cr = critical_load(p, gravity=gravity, kind=kind, targets=targets, pool=pool, engine=engine, joints=joints)
    res.metrics[f"critical_load.{cid}"] = cr
    return _cmp(res, f"critical_load.{cid}", fig, label, "oz·s²/in", source_value, cr["critical_load"], rtol=0.05,
                errata=errata, note=(note + " " + cr["criterion"]).strip())


@experiment(SYSTEM, "critical_loads", title="Critical loads: nominal and robustness cases (no gravity)",
            reproduces="Figs 9.10-9.12, 9.22-9.39", source=SOURCE, cost_s=25.0)
def exp_critical_loads(ctx: ExperimentContext) -> ExperimentResult:
    t0 = time.perf_counter()
    res = _result("critical_loads", "Critical loads (no gravity)", "ch. IX.B.1.a and IX.B.1.c")
    robust = [("nominal", "Fig. 9.10", 0.157, None, {}),
              ("R-10_L+10", "Figs 9.28-9.31", 0.185, "R-10%,L+10%", dict(R=0.9, L=1.1)),
              ("R-10_L+10_KtKv+10", "Figs 9.32-9.35", 0.215, "R-10%,L+10%,Kt,Kv+10%", dict(R=0.9, L=1.1, Kt=1.1, Kv=1.1)),
              ("R-10_L+10_KtKv-10", "Figs 9.36-9.39", 0.160, "R-10%,L+10%,Kt,Kv-10%", dict(R=0.9, L=1.1, Kt=0.9, Kv=0.9))]
    cases = [(cid, fig, sv, PUBLISHED.scaled(label=lab, **f) if f else PUBLISHED) for cid, fig, sv, lab, f in robust]
    with ProcessPoolExecutor(2) as pool:
        for cid, fig, sv, p in cases:
            _crit_cmp(res, cid, fig, f"critical load ({p.name})", sv, p, pool=pool, errata="E000-V04")
        # which listing form reproduces 0.157: the printed listing (SIN, lagged), by the reference
        sin = critical_load(AS_RUN, engine="reference", pool=pool)
        # ... and with the text's own criterion, JOINT1's onset of overshoot (E000-V12)
        for cid, fig, sv, lab, f in robust:
            pa = AS_RUN.scaled(label=f"as-run, {lab}", **f) if f else AS_RUN
            _crit_cmp(res, f"listing_as_printed.joint1.{cid}", fig,
                      f"critical load, listing as printed (SIN(CR3)), JOINT1's overshoot ({pa.name})", sv, pa,
                      pool=pool, engine="reference", joints=(0,),
                      note="reference replay (the printed listing is not a mechanical arm); E000-V12.")
    res.metrics["critical_load.listing_as_printed"] = sin
    res.notes.append(f"listing as printed (SIN(CR3), lagged coupling; reference replay): critical load "
                     f"{sin['critical_load']} by any joint's overshoot (JOINT2's; thesis 0.157; E000-V02, V12)")
    if ctx.plots:
        for cid, fig, sv, p in cases[1:]:
            for ld in (round(sv - 0.005, 3), round(sv + 0.005, 3)):
                _case(ctx, res, f"robust_{cid}_load_{ld:g}", f"{p.name}, load {ld:g} (no gravity)", fig, p=p,
                      load=ld, reference=False)
    res.runtime_s = time.perf_counter() - t0
    return res


@experiment(SYSTEM, "robustness_unloaded", title="Robustness, unloaded: Kt, Kv ±10 %; R −10 %, L +10 %",
            reproduces="Figs 9.22-9.27", source=SOURCE, cost_s=4.0)
def exp_robust_unloaded(ctx: ExperimentContext) -> ExperimentResult:
    t0 = time.perf_counter()
    res = _result("robustness_unloaded", "Robustness, unloaded (no gravity)", "Figs 9.22-9.27, ch. IX.B.1.c")
    _, m0 = _case(ctx, res, "nominal_ref", "unloaded nominal", "Figs 9.1-9.2", reference=False)
    _, mp = _case(ctx, res, "KtKv+10", "Kt, Kv +10 % (no gravity)", "Figs 9.22-9.23",
                  p=PUBLISHED.scaled(label="Kt,Kv+10%", Kt=1.1, Kv=1.1), reference=False)
    _, mn = _case(ctx, res, "KtKv-10", "Kt, Kv −10 % (no gravity)", "Figs 9.24-9.25",
                  p=PUBLISHED.scaled(label="Kt,Kv-10%", Kt=0.9, Kv=0.9), reference=False)
    _, mrl = _case(ctx, res, "R-10_L+10", "R −10 %, L +10 % (no gravity)", "Figs 9.26-9.27",
                   p=PUBLISHED.scaled(label="R-10%,L+10%", R=0.9, L=1.1), reference=False)
    dp, dn = mp["move_time_s"] - m0["move_time_s"], mn["move_time_s"] - m0["move_time_s"]
    _cmp(res, "robust.settling_sign", "Figs 9.22-9.25, ch. IX.B.1.c",
         "'a small variation in the settling time which has the same sign with the variation' (1 = yes)", "-",
         1.0, float(dp > 0 and dn < 0), atol=0.0, errata="E000-V07",
         note=f"move time change: Kt,Kv +10 %: {dp * 1e3:+.1f} ms; −10 %: {dn * 1e3:+.1f} ms")
    _cmp(res, "robust.R-10_L+10_unloaded", "Figs 9.26-9.27", "move time change with R −10 %, L +10 % ('does not affect at all')",
         "s", [-0.01, 0.01], mrl["move_time_s"] - m0["move_time_s"])
    res.runtime_s = time.perf_counter() - t0
    return res


@experiment(SYSTEM, "disturbance", title="Disturbance of Appendix I (50 rad for 10 ms) at 90, 270, 370 ms",
            reproduces="Figs 9.16-9.21, 9.59-9.60", source=SOURCE, cost_s=8.0)
def exp_disturbance(ctx: ExperimentContext) -> ExperimentResult:
    t0 = time.perf_counter()
    res = _result("disturbance", "Disturbance rejection", "Figs 9.16-9.21 (no gravity), 9.59-9.60 (gravity)")
    figs = {0.090: "Figs 9.16-9.17", 0.270: "Figs 9.18-9.19", 0.370: "Figs 9.20-9.21"}
    for t_d, f in figs.items():
        _, m = _case(ctx, res, f"disturbance_{t_d * 1e3:.0f}ms", f"disturbance at {t_d * 1e3:.0f} ms (no gravity)", f,
                     disturbance={"t0": t_d}, duration=0.8)
        _cmp(res, f"disturbance.{t_d * 1e3:.0f}ms.rejected", f, "final error after the disturbance (max over joints)",
             "rad", [0.0, 1e-3], max(m["steady_state_error"]), note=f"overshoot per joint: {np.round(m['overshoot'], 4).tolist()}")
    os90 = res.metrics["disturbance_90ms"]["overshoot"]
    _cmp(res, "disturbance.90ms.joint3_overshoots", "Figs 9.16-9.17", "JOINT3 overshoot after the 90 ms disturbance",
         "rad", [OVERSHOOT_CRITERION_RAD, 10.0], os90[2])
    os270 = res.metrics["disturbance_270ms"]["overshoot"]
    _cmp(res, "disturbance.270ms.joint1_overshoots", "Figs 9.18-9.19", "JOINT1 overshoot after the 270 ms disturbance",
         "rad", [OVERSHOOT_CRITERION_RAD, 10.0], os270[0])
    _cmp(res, "disturbance.270ms.joint2_overshoots", "Figs 9.18-9.19", "JOINT2 overshoot after the 270 ms disturbance",
         "rad", [OVERSHOOT_CRITERION_RAD, 10.0], os270[1], errata="E000-V12",
         note="text form (E000-V08); the listing as printed overshoots here (E000-V11, V12)")
    sin270 = metrics(reference_run(AS_RUN, disturbance={"t0": 0.270}, duration=0.8))
    _cmp(res, "disturbance.270ms.listing_as_printed.joint2_overshoots", "Figs 9.18-9.19",
         "JOINT2 overshoot after the 270 ms disturbance, listing as printed (SIN(CR3))", "rad",
         [OVERSHOOT_CRITERION_RAD, 10.0], sin270["overshoot"][1],
         note=f"{_PRINTED_NOTE}; JOINT1 {sin270['overshoot'][0]:.2e} rad")
    os370 = res.metrics["disturbance_370ms"]["overshoot"]
    _cmp(res, "disturbance.370ms.all_overshoot", "Figs 9.20-9.21", "smallest overshoot over joints, 370 ms disturbance",
         "rad", [OVERSHOOT_CRITERION_RAD, 10.0], min(os370))
    _, mg = _case(ctx, res, "disturbance_90ms_gravity", "disturbance at 90 ms (gravity)", "Figs 9.59-9.60",
                  disturbance={"t0": 0.090}, gravity=True, duration=0.8)
    _cmp(res, "disturbance.90ms_gravity.rejected", "Figs 9.59-9.60", "final error (gravity)", "rad", [0.0, 1e-3],
         max(mg["steady_state_error"]))
    res.runtime_s = time.perf_counter() - t0
    return res


@experiment(SYSTEM, "gravity", title="With gravity: unloaded, loads 0.04 and 0.195, maximum load",
            reproduces="Figs 9.40-9.48", source=SOURCE, cost_s=25.0)
def exp_gravity(ctx: ExperimentContext) -> ExperimentResult:
    t0 = time.perf_counter()
    res = _result("gravity", "Gravity (Appendix J)", "Figs 9.40-9.48, ch. IX.B.2.a")
    _, m0 = _case(ctx, res, "gravity_unloaded", "unloaded arm (gravity)", "Figs 9.40-9.42", gravity=True, duration=0.8)
    sin = _listing_move_time(True, as_run=True, duration=0.8)
    _cmp(res, "gravity.move_time", "Fig. 9.41", "move time with gravity (JOINT2's 2 % settling)", "s", 0.420,
         m0["move_time_s"], rtol=0.05,
         note=f"arrival (error ≤ 1e-3 rad) {max(m0['arrive_time_s']):.4f} s; listing as printed (reference): "
              f"{sin['move_time_s']:.4f} s; open deviation, 10 hypotheses ruled out in E000-V05")
    _cmp(res, "gravity.joint2_reverse", "Fig. 9.41", "time for JOINT2 to overcome the reaction torque (velocity ≥ 0)", "s",
         [0.080, 0.120], m0["joint2_reverse_s"],
         note=f"CR2 back at its start at {m0['joint2_reverse_position_s'] * 1e3:.1f} ms; see E000-V05")
    _cmp(res, "gravity.joint2_reverse_position", "Fig. 9.41", "time for CR2 to return to its start", "s",
         [0.080, 0.120], m0["joint2_reverse_position_s"])
    _cmp(res, "gravity.steady_state", "ch. IX.B.2.a", "steady-state error band with gravity", "rad", [0.0, 1e-4],
         max(m0["steady_state_error"]))
    p0 = PUBLISHED.replace(label="published, payload weight omitted", load_gravity=0)
    for load, f in ((0.04, "Figs 9.43-9.45"), (0.195, "Figs 9.46-9.48")):
        _case(ctx, res, f"gravity_load_{load:g}", f"load {load:g} (gravity, payload weight acting)", f, gravity=True,
              load=load, duration=1.0, reference=load < 0.15)
        _case(ctx, res, f"gravity_load_{load:g}_noweight", f"load {load:g} (gravity, payload weight omitted)", f,
              p=p0, gravity=True, load=load, duration=1.0, reference=False)
    with ProcessPoolExecutor(2) as pool:
        _crit_cmp(res, "gravity_max", "Figs 9.46-9.48", "maximum load with gravity (payload weight acting)", 0.195,
                  PUBLISHED, gravity=True, kind="carry", pool=pool, errata="E000-V01",
                  note=f"static holding limit at θ = 0: {holding_limit_load(PUBLISHED):.4f}.")
        _crit_cmp(res, "gravity_max_noweight", "Figs 9.46-9.48", "maximum load with gravity (payload weight omitted)",
                  0.195, p0, gravity=True, kind="carry", pool=pool, errata="E000-V12",
                  note="E000-V01: the weight omitted as the listings' G2, G3 use M3, not M3 + LOAD; the text's cos θ3 "
                       "form misses 0.195, the listing as printed gives it (E000-V12).")
        _crit_cmp(res, "gravity_max_listing_as_printed", "Figs 9.46-9.48",
                  "maximum load with gravity, listing as printed (SIN(CR3); weight omitted; JOINT1's overshoot)", 0.195,
                  AS_RUN.replace(label="as-run, payload weight omitted", load_gravity=0), gravity=True, kind="carry",
                  pool=pool, engine="reference", joints=(0,),
                  note="reference replay (the printed listing is not a mechanical arm); E000-V12.")
    res.runtime_s = time.perf_counter() - t0
    return res


@experiment(SYSTEM, "moves_2_3", title="Moves #2 (LINK2, LINK3 with gravity) and #3 (LINK2 with, LINK3 against)",
            reproduces="Figs 9.51-9.58", source=SOURCE, cost_s=15.0)
def exp_moves23(ctx: ExperimentContext) -> ExperimentResult:
    t0 = time.perf_counter()
    res = _result("moves_2_3", "Moves #2 and #3 with gravity", "Figs 9.51-9.58, ch. IX.B.2.a")
    moves = {"move2": ([1.0, -1.0, -1.0], (0.055, 0.065), "Figs 9.51-9.54", 2),
             "move3": ([1.0, -1.0, 1.0], (0.06, 0.07), "Figs 9.55-9.58", 1)}
    # the listing as printed, the payload's weight omitted as its G2, G3 write them (E000-V12)
    pa = AS_RUN.replace(label="as-run, payload weight omitted", load_gravity=0)

    def first_over(p, cr, engine, tg, loads):
        ld = round(cr["bracket"][1] + 0.005, 4) if cr["critical_load"] is not None else loads[1]
        runner = run if engine == "mujoco" else reference_run
        return ld, metrics(runner(p, gravity=True, load=ld, targets=tg, duration=0.8))["overshoot"]

    with ProcessPoolExecutor(2) as pool:
        for name, (tg, loads, f, joint) in moves.items():
            for ld in loads:
                _case(ctx, res, f"{name}_load_{ld:g}", f"{name}, load {ld:g} (gravity)", f, gravity=True, load=ld,
                      targets=tg, duration=0.8, reference=False)
            cr = critical_load(PUBLISHED, gravity=True, targets=tg, pool=pool, duration=0.8)
            cs = critical_load(pa, gravity=True, targets=tg, pool=pool, duration=0.8, engine="reference")
            res.metrics[f"critical_load.{name}"] = cr
            res.metrics[f"critical_load.{name}.listing_as_printed"] = cs
            ld_over, os_ = first_over(PUBLISHED, cr, "mujoco", tg, loads)
            ls_over, os_s = first_over(pa, cs, "reference", tg, loads)
            # the text form's deviation is explained where the printed listing reproduces the statement
            printed_load_ok = cs["critical_load"] is not None and loads[0] <= cs["critical_load"] <= loads[1]
            printed_joint_ok = int(np.argmax(os_s)) == joint
            _cmp(res, f"{name}.critical_load", f, f"load at which {name} starts overshooting", "oz·s²/in",
                 list(loads), cr["critical_load"], errata="E000-V12" if printed_load_ok else None,
                 note="text form; see E000-V09. " + cr["criterion"])
            _cmp(res, f"{name}.overshooting_joint", f, f"the joint that overshoots first (ours at load {ld_over}) "
                 f"(thesis: JOINT{joint + 1})", "joint index", joint + 1, int(np.argmax(os_)) + 1, atol=0,
                 errata="E000-V12" if printed_joint_ok else None,
                 note=f"text form; overshoot per joint {np.round(os_, 4).tolist()} rad; JOINT2 and JOINT3 reach their "
                      f"uncoupled deceleration limits at ~0.06 (closed form); see E000-V09, V11")
            _cmp(res, f"{name}.listing_as_printed.critical_load", f,
                 f"load at which {name} starts overshooting, listing as printed (SIN(CR3), weight omitted)",
                 "oz·s²/in", list(loads), cs["critical_load"], note=f"{_PRINTED_NOTE}. " + cs["criterion"])
            _cmp(res, f"{name}.listing_as_printed.overshooting_joint", f,
                 f"the joint that overshoots first, listing as printed (at load {ls_over}) (thesis: JOINT{joint + 1})",
                 "joint index", joint + 1, int(np.argmax(os_s)) + 1, atol=0,
                 note=f"{_PRINTED_NOTE}; overshoot per joint {np.round(os_s, 4).tolist()} rad")
    res.runtime_s = time.perf_counter() - t0
    return res


@experiment(SYSTEM, "robustness_gravity", title="Robustness with gravity: Kt, Kv, R −10 %, L +10 %, load 0.155",
            reproduces="Figs 9.61-9.62", source=SOURCE, cost_s=3.0)
def exp_robust_gravity(ctx: ExperimentContext) -> ExperimentResult:
    t0 = time.perf_counter()
    res = _result("robustness_gravity", "Robustness with gravity", "Figs 9.61-9.62, ch. IX.B.2.c")
    p = PUBLISHED.scaled(label="Kt,Kv,R-10%,L+10%", Kt=0.9, Kv=0.9, R=0.9, L=1.1)
    for lg, pp in ((1, p), (0, p.replace(load_gravity=0))):
        _, m = _case(ctx, res, f"robust_gravity_0.155_w{lg}", f"{p.name}, load 0.155, gravity "
                     f"(payload weight {'acting' if lg else 'omitted'})", "Figs 9.61-9.62", p=pp, gravity=True,
                     load=0.155, duration=1.0, reference=False)
        _cmp(res, f"robust_gravity.w{lg}.completes", "Figs 9.61-9.62",
             f"JOINT2 settling time (payload weight {'acting' if lg else 'omitted'}; thesis: behaviour as without gravity)",
             "s", [0.0, 0.7], m["settle_time_s"][1], errata="E000-V01")
    res.runtime_s = time.perf_counter() - t0
    return res


@experiment(SYSTEM, "delay3", title="JOINT3 step delayed: the thesis' 150 ms and the ch. X delay algorithm",
            reproduces="Figs 9.49-9.50; ch. X", source=SOURCE, cost_s=10.0)
def exp_delay3(ctx: ExperimentContext) -> ExperimentResult:
    t0 = time.perf_counter()
    res = _result("delay3", "JOINT3 delay", "Figs 9.49-9.50, ch. IX.B.2.a; ch. X")
    p0 = PUBLISHED.replace(label="published, payload weight omitted", load_gravity=0)
    cases = [("unloaded", PUBLISHED, dict()), ("unloaded_gravity", PUBLISHED, dict(gravity=True)),
             ("0.195_gravity", PUBLISHED, dict(gravity=True, load=0.195)),
             ("0.195_gravity_noweight", p0, dict(gravity=True, load=0.195)),
             ("move2", PUBLISHED, dict(gravity=True, targets=[1.0, -1.0, -1.0])),
             ("move3", PUBLISHED, dict(gravity=True, targets=[1.0, -1.0, 1.0]))]
    for name, p, kw in cases:
        ch = choose_delay3(p, **kw)
        res.metrics[f"{name}.choice"] = ch
        dur = 1.0 if kw.get("load") else 0.8
        m_none = metrics(run(p, duration=dur, **kw))
        _, m_alg = _case(ctx, res, f"delay3_{name}_alg", f"{name}, JOINT3 delayed {ch['delay3_s'] * 1e3:.0f} ms (algorithm)",
                         "Figs 9.49-9.50", p=p, delay3=ch["delay3_s"], duration=dur, reference=False, **kw)
        if name.startswith("0.195"):
            _, m150 = _case(ctx, res, f"delay3_{name}_150ms", f"{name}, JOINT3 delayed 150 ms (thesis)", "Figs 9.49-9.50",
                            p=p, delay3=0.150, duration=1.0, reference=False, **kw)
            _cmp(res, f"delay3.{name}.150ms_reverse", "Figs 9.49-9.50",
                 "JOINT2's reverse excursion with the thesis' 150 ms delay (thesis: eliminated)", "rad",
                 [-1e-3, 1e-3], abs(m150["joint2_min_position"]), errata="E000-V10",
                 note=f"without delay {abs(m_none['joint2_min_position']):.4f} rad")
        rev_ok = abs(m_alg["joint2_min_position"]) <= 1e-3
        longer = m_alg["move_time_s"] - m_none["move_time_s"]
        if not ch["feasible"]:
            res.notes.append(f"{name}: the algorithm declares the case infeasible ({ch['reason']}); "
                             f"delay {ch['delay3_s'] * 1e3:.0f} ms gives reverse excursion "
                             f"{abs(m_alg['joint2_min_position']):.4f} rad, move time {m_alg['move_time_s']:.3f} s (E000-V10)")
            continue
        _cmp(res, f"delay3.{name}.algorithm_removes_reverse", "ch. X", "JOINT2's reverse excursion with the algorithm's delay",
             "rad", [-1e-3, 1e-3], abs(m_alg["joint2_min_position"]),
             note=f"delay {ch['delay3_s'] * 1e3:.1f} ms ({ch['reason']}); without delay "
                  f"{abs(m_none['joint2_min_position']):.4f} rad; move time change {longer * 1e3:+.1f} ms")
        if rev_ok:
            _cmp(res, f"delay3.{name}.move_not_lengthened", "ch. X", "move time change caused by the delay", "s",
                 [-1.0, 0.01 * m_none["move_time_s"]], longer)
    res.runtime_s = time.perf_counter() - t0
    return res


@experiment(SYSTEM, "listing_variants", title="Which program made the figures: SIN(CR3) vs cos θ3, lagged vs simultaneous coupling; "
            "sensitivity to the reconstructed SAMPLE section", reproduces="Figs 9.1-9.3, 9.40-9.42", source=SOURCE, cost_s=12.0)
def exp_listing_variants(ctx: ExperimentContext) -> ExperimentResult:
    t0 = time.perf_counter()
    res = _result("listing_variants", "Listing variants and SAMPLE reconstruction", "Figs 9.1-9.3, 9.40-9.42")
    table = []
    for gravity in (False, True):
        for trig in ("cos", "sin"):
            for coupling in ("simultaneous", "previous"):
                for vel in ("estimator", "measured"):
                    for sw in ("flag", "cdot"):
                        for kr in ("vsat", "v"):
                            default = (vel, sw, kr) == ("estimator", "flag", "vsat")
                            if (coupling == "previous" or trig == "sin") and not default:
                                continue     # the SAMPLE sensitivity is shown on the form the figures came from
                            mv = reference_run(PUBLISHED, gravity=gravity, duration=0.8 if gravity else DURATION,
                                               trig=trig, coupling=coupling, velocity=vel, switch=sw, km_rule=kr)
                            m = metrics(mv)
                            table.append({"gravity": gravity, "trig": trig, "coupling": coupling, "velocity": vel,
                                          "switch": sw, "km_rule": kr, "move_time_s": m["move_time_s"],
                                          "settle_time_s": m["settle_time_s"], "joint2_reverse_s": m["joint2_reverse_s"],
                                          "joint2_min_velocity": m["joint2_min_velocity"]})
    res.metrics["variants"] = table

    def pick(gravity, trig, coupling="simultaneous"):
        return [r for r in table if r["gravity"] == gravity and r["trig"] == trig and r["coupling"] == coupling]

    for gravity, sv, fig in ((False, 0.335, "Fig. 9.2"), (True, 0.420, "Fig. 9.41")):
        for trig in ("cos", "sin"):
            rows = pick(gravity, trig)
            mt = [r["move_time_s"] for r in rows]
            res.crossval[f"sample_reconstruction_spread.{trig}.{'gravity' if gravity else 'no_gravity'}"] = {
                "max_error": max(mt) - min(mt), "tolerance": 0.005, "unit": "s"}
            base = rows[0]
            _cmp(res, f"variants.{trig}.{'gravity' if gravity else 'no_gravity'}.move_time", fig,
                 f"move time, {trig} form ({'gravity' if gravity else 'no gravity'})", "s", sv, base["move_time_s"],
                 rtol=0.05, errata="E000-V02" if trig == "sin" else None,
                 note=f"spread over the {len(mt)} SAMPLE reconstruction(s): {min(mt):.4f}-{max(mt):.4f} s; "
                      f"JOINT2 reverse {base['joint2_reverse_s'] * 1e3:.1f} ms, min ĊR2 {base['joint2_min_velocity']:.2f} rad/s")
        lag = pick(gravity, "sin", "previous")[0]
        sim = pick(gravity, "sin", "simultaneous")[0]
        res.crossval[f"coupling_previous_vs_simultaneous.{'gravity' if gravity else 'no_gravity'}"] = {
            "max_error": abs(lag["move_time_s"] - sim["move_time_s"]), "tolerance": 0.001, "unit": "s"}
    if ctx.plots:
        for trig in ("cos", "sin"):
            mv = reference_run(PUBLISHED, trig=trig)
            for path, kind in zip(plot_move(mv, ctx.out_dir, f"{SYSTEM}_listing_{trig}", f"reference replay, {trig} form"),
                                  ("Phase plane", "Step response", "Error curves")):
                res.figure(path, f"{kind}: reference replay with the {trig} form of D22/D23 (thesis Figs 9.1-9.3)")
    res.runtime_s = time.perf_counter() - t0
    return res


BANDS_RAD = (0.02, 0.01, 0.005, 0.001, 1e-4)


def band_times(mv: Move, joint: int = 1, bands=BANDS_RAD) -> dict:
    """Time after which joint ``joint``'s error stays within each band [rad] (one reading of a plot each)."""
    err = mv.r[-1] - mv.cr
    return {f"{b:g}": _last_exit(mv.t, err[:, joint], b) for b in bands}


def joint2_onset_scan(p: ParamSet = PUBLISHED, loads=None, *, criterion: float = OVERSHOOT_CRITERION_RAD) -> dict:
    """MuJoCo, no gravity, unit steps: JOINT2's overshoot over a load grid and the first load above ``criterion``."""
    loads = np.round(np.arange(0.200, 0.2451, 0.005), 4) if loads is None else np.asarray(loads, float)
    os2 = [metrics(run(p, load=float(x), duration=0.7))["overshoot"][1] for x in loads]
    above = [float(x) for x, o in zip(loads, os2) if o > criterion]
    return {"loads": loads.tolist(), "joint2_overshoot": os2, "onset": above[0] if above else None}


def closed_form_limits(p: ParamSet = PUBLISHED) -> dict:
    """The uncoupled deceleration limits (:func:`~mjarm.reference.revolute_dsl.deceleration_limit_load`) behind
    E000-V06 and V09: the payload at which a joint's stall-torque deceleration at a pose equals its curve's."""
    from ..reference.revolute_dsl import deceleration_limit_load as lim
    c0, cg = reference_constants(p), reference_constants(p, gravity=True)
    return {
        "joint2_end_pose_no_gravity_cos": lim(1, (1, 1, 1), c0, direction=1.0),
        "joint2_end_pose_no_gravity_sin_listing": lim(1, (1, 1, 1), c0, direction=1.0, trig="sin"),
        "move2_joint3_start_pose": lim(2, (0, 0, 0), cg, direction=-1.0),
        "move2_joint3_at_its_arrival_pose": lim(2, (0, -0.1, -1.0), cg, direction=-1.0),
        "move2_joint2_mid_pose": lim(1, (0, -0.5, -1.0), cg, direction=-1.0),
        "move2_joint2_end_pose": lim(1, (0, -1.0, -1.0), cg, direction=-1.0),
        "move3_joint2_end_pose": lim(1, (0, -1.0, 1.0), cg, direction=-1.0),
        "move3_joint3_arrival_pose": lim(2, (0, -0.1, 1.0), cg, direction=1.0),
    }


def d22_sin_indefinite_load(p: ParamSet = PUBLISHED, theta3=None) -> float:
    """The payload [oz·s²/in] from which the mass matrix with SIN(CR3) in D22 only (D23 = D32 with cos θ3; errata
    E000-V05 row 2) stops being positive definite somewhere on θ3 ∈ [−1, 0] (move #2's elbow range):
    (D22 + Jm)(D33 + Jm) − D23·D32 = 0.  Bisection on a 0.001 rad grid of θ3."""
    from ..reference.revolute_dsl import mass_matrix
    th = np.linspace(-1.0, 0.0, 1001) if theta3 is None else np.asarray(theta3, float)
    q = np.stack([np.zeros_like(th), np.zeros_like(th), th], axis=-1)

    def det_min(load):
        M = mass_matrix(q, reference_constants(p, load=load), d22="sin")
        return float(np.min(M[:, 1, 1] * M[:, 2, 2] - M[:, 1, 2] * M[:, 2, 1]))
    lo, hi = 0.0, 1.0
    if det_min(lo) <= 0.0:
        return 0.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if det_min(mid) > 0.0 else (lo, mid)
    return 0.5 * (lo + hi)


@experiment(SYSTEM, "open_mismatches", title="Hypotheses for the open mismatches: the gravity move time (E000-V05) and "
            "which joint overshoots (E000-V06, V08, V09)",
            reproduces="Figs 9.13-9.15, 9.18-9.19, 9.40-9.42, 9.51-9.58", source=SOURCE, cost_s=60.0)
def exp_open_mismatches(ctx: ExperimentContext) -> ExperimentResult:
    """Every hypothesis of errata E000-V05/V06/V08/V09 run on both engines where it is mechanical (the listing's
    SIN(CR3) and the SAMPLE-side choices run on the reference only).  Diagnostics: metrics and notes, no new
    Comparisons (the thesis' numbers are compared in the experiments that reproduce them)."""
    t0 = time.perf_counter()
    res = _result("open_mismatches", "Hypotheses for the open revolute mismatches", "errata E000-V05, V06, V08, V09")
    ref_kw = dict(velocity="measured", switch="cdot")
    rows = []

    def row(hyp, engine, case, mv, **extra):
        m = metrics(mv)
        r = {"hypothesis": hyp, "engine": engine, "case": case, "move_time_s": m["move_time_s"],
             "settle_time_s": m["settle_time_s"], "joint2_reverse_s": m["joint2_reverse_s"], "joint2_reverse_position_s": m["joint2_reverse_position_s"],
             "overshoot": m["overshoot"], "km_final": mv.km[-1].tolist(), **extra}
        rows.append(r)
        return m

    # V05 (a): the move-time reading — JOINT2's band times with and without gravity, both engines
    bands = {}
    for g in (False, True):
        for eng, mv in (("mujoco", run(PUBLISHED, gravity=g, duration=0.8)),
                        ("reference", reference_run(PUBLISHED, gravity=g, duration=0.8, **ref_kw))):
            bands[f"{eng}.{'gravity' if g else 'no_gravity'}"] = band_times(mv)
    res.metrics["joint2_band_times_s"] = bands
    for eng in ("mujoco", "reference"):
        d = {b: bands[f"{eng}.gravity"][b] - bands[f"{eng}.no_gravity"][b] for b in bands[f"{eng}.gravity"]}
        res.metrics[f"gravity_delay_by_band_s.{eng}"] = d
        res.notes.append(f"V05 reading ({eng}): gravity adds {min(d.values()) * 1e3:.1f}-{max(d.values()) * 1e3:.1f} ms "
                         f"at every band 2 %...1e-4 rad (thesis: +85 ms); no band turns one into the other")
    # V05 (b): diagnostic gravity-torque scale (not a parameter choice: which reverse phase a 420 ms move implies)
    for f in (1.25, 1.5):
        pg = PUBLISHED.replace(label=f"g x{f}", g=PUBLISHED.v("g") * f)
        row(f"gravity torque x{f} (diagnostic)", "mujoco", "unloaded, gravity", run(pg, gravity=True, duration=0.8))
        row(f"gravity torque x{f} (diagnostic)", "reference", "unloaded, gravity",
            reference_run(pg, gravity=True, duration=0.8, **ref_kw))
    # V05 (c): listing-side choices on the reference
    for hyp, kw in (("printed FLAG test V.LT.VSAT", dict(flag="signed")),
                    ("curve A recomputed from the adapted KM", dict(curve="adapted")),
                    ("listing as printed (SIN(CR3), lagged coupling)", dict(as_run=True))):
        for g in (False, True):
            pp = AS_RUN if kw.get("as_run") else PUBLISHED
            kk = {k: v for k, v in kw.items() if k != "as_run"}
            row(hyp, "reference", "unloaded, " + ("gravity" if g else "no gravity"),
                reference_run(pp, gravity=g, duration=0.8, **kk))
    # V05 (d): rows 2 and 10 — options of the replay (not mechanical / controller-side), both gravity cases
    for hyp, kw in (("SIN(CR3) in D22 only, lagged coupling", dict(d22="sin", coupling="previous")),
                    ("SIN(CR3) in D22 only, simultaneous coupling", dict(d22="sin")),
                    ("SIN(CR3) in D23 only, lagged coupling", dict(d23="sin", coupling="previous")),
                    ("SIN(CR3) in D23 only, simultaneous coupling", dict(d23="sin")),
                    ("no model reset before the switch", dict(model_reset="after_switch"))):
        for g in (False, True):
            row(hyp, "reference", "unloaded, " + ("gravity" if g else "no gravity"),
                reference_run(PUBLISHED, gravity=g, duration=0.8, **kw), option=kw, sample="estimator, flag (default)")
    for g in (False, True):       # row 10 on MuJoCo (controller variant) against the replay with its reconstruction
        case = "unloaded, " + ("gravity" if g else "no gravity")
        mj = row("no model reset before the switch", "mujoco", case,
                 run(PUBLISHED, gravity=g, duration=0.8, model_reset="after_switch"), option={"model_reset": "after_switch"})
        rm = row("no model reset before the switch", "reference", case,
                 reference_run(PUBLISHED, gravity=g, duration=0.8, model_reset="after_switch", **ref_kw),
                 option={"model_reset": "after_switch"}, sample="measured, cdot (as MuJoCo's controller)")
        res.crossval[f"hypothesis.no_reset_before_switch.{'gravity' if g else 'no_gravity'}.move_time.mujoco_vs_reference"] = {
            "max_error": abs(mj["move_time_s"] - rm["move_time_s"]), "tolerance": 0.001, "unit": "s"}
    d22_move2 = {"indefinite_from_load": d22_sin_indefinite_load()}
    for coupling in ("previous", "simultaneous"):
        try:
            reference_run(PUBLISHED, gravity=True, load=0.055, targets=[1.0, -1.0, -1.0], duration=0.8, d22="sin",
                          coupling=coupling)
            d22_move2[coupling] = "finite"
        except FloatingPointError as e:
            d22_move2[coupling] = str(e)
    res.metrics["d22_sin_move2_load_0.055"] = d22_move2
    res.notes.append(f"V05 row 2: with SIN(CR3) in D22 only, D22·D33 − D23·D32 < 0 (mass matrix indefinite) at θ3 < 0 from "
                     f"load {d22_move2['indefinite_from_load']:.4f}: move #2 at 0.055 diverges with the lagged coupling "
                     f"({d22_move2['previous']}) and the simultaneous one ({d22_move2['simultaneous']})")
    # V05 (e): rows 8 and 9 — gravity-torque hypotheses on both engines (MuJoCo through qfrc_applied)
    for key, hyp, lk, mk in (("gravity_frozen", "gravity torque frozen at the start pose",
                              dict(gravity_torque="start"), dict(gravity_torque="start")),
                             ("g2_flipped", "G2 sign flipped", dict(g2_sign=-1.0), dict(gravity_sign=(1.0, -1.0, 1.0))),
                             ("g3_flipped", "G3 sign flipped", dict(g3_sign=-1.0), dict(gravity_sign=(1.0, 1.0, -1.0)))):
        mj = row(hyp, "mujoco", "unloaded, gravity", run(PUBLISHED, gravity=True, duration=0.8, **mk), option=mk)
        row(hyp, "reference", "unloaded, gravity", reference_run(PUBLISHED, gravity=True, duration=0.8, **lk), option=lk,
            sample="estimator, flag (default)")
        rm = row(hyp, "reference", "unloaded, gravity", reference_run(PUBLISHED, gravity=True, duration=0.8, **ref_kw, **lk),
                 option=lk, sample="measured, cdot (as MuJoCo's controller)")
        res.crossval[f"hypothesis.{key}.move_time.mujoco_vs_reference"] = {
            "max_error": abs(mj["move_time_s"] - rm["move_time_s"]), "tolerance": 0.001, "unit": "s"}
    # V06, V08, V09: which joint overshoots — text form (both engines) vs the printed listing (reference)
    cases = [("load 0.2, no gravity", dict(load=0.2, duration=0.7)),
             ("disturbance at 270 ms", dict(disturbance={"t0": 0.270}, duration=0.8)),
             ("move #2, load 0.055", dict(gravity=True, load=0.055, targets=[1.0, -1.0, -1.0], duration=0.8)),
             ("move #2, load 0.065", dict(gravity=True, load=0.065, targets=[1.0, -1.0, -1.0], duration=0.8)),
             ("move #3, load 0.06", dict(gravity=True, load=0.06, targets=[1.0, -1.0, 1.0], duration=0.8)),
             ("move #3, load 0.07", dict(gravity=True, load=0.07, targets=[1.0, -1.0, 1.0], duration=0.8))]
    shown = {}
    for case, kw in cases:
        mv_text, mv_sin = run(PUBLISHED, **kw), reference_run(AS_RUN, **kw)
        row("text form (cos θ3)", "mujoco", case, mv_text)
        row("listing as printed (SIN(CR3), lagged coupling)", "reference", case, mv_sin)
        if case == "move #2, load 0.065":
            shown = {"text": mv_text, "sin": mv_sin}
        if case.startswith("move"):
            row("printed FLAG test V.LT.VSAT", "reference", case, reference_run(PUBLISHED, flag="signed", **kw))
    res.metrics["hypotheses"] = rows
    # V06, V09: the closed-form deceleration limits, and JOINT2's simulated onset against its closed form
    lims = closed_form_limits()
    res.metrics["closed_form_limits"] = lims
    scan = joint2_onset_scan()
    res.metrics["joint2_onset_scan"] = scan
    if scan["onset"] is not None:
        res.crossval["joint2_overshoot_onset.closed_form_vs_mujoco"] = {
            "max_error": abs(scan["onset"] - lims["joint2_end_pose_no_gravity_cos"]), "tolerance": 0.01,
            "unit": "oz·s²/in"}
    res.notes.append(f"V06: JOINT2's overshoot onset {scan['onset']} (MuJoCo, > 1e-3 rad, 0.005 grid) = its "
                     f"end-pose deceleration limit {lims['joint2_end_pose_no_gravity_cos']:.4f} (closed form); the "
                     f"printed SIN(CR3) gives {lims['joint2_end_pose_no_gravity_sin_listing']:.4f}; thesis: onset ≤ 0.2")
    res.notes.append(f"V09: move #2 uncoupled limits JOINT3 {lims['move2_joint3_start_pose']:.4f}-"
                     f"{lims['move2_joint3_at_its_arrival_pose']:.4f}, JOINT2 (mid pose) {lims['move2_joint2_mid_pose']:.4f}"
                     f": a near-tie at the thesis' 0.055-0.065; move #3 JOINT2 (end pose) "
                     f"{lims['move3_joint2_end_pose']:.4f} (thesis 0.06-0.07)")
    if ctx.plots and shown:
        for key, title in (("text", "move #2, load 0.065 (gravity), text form cos θ3, MuJoCo"),
                           ("sin", "move #2, load 0.065 (gravity), listing as printed SIN(CR3), reference")):
            for path, kind in zip(plot_move(shown[key], ctx.out_dir, f"{SYSTEM}_hypothesis_move2_0.065_{key}", title),
                                  ("Phase plane", "Step response", "Error curves")):
                res.figure(path, f"{kind}: {title} (thesis Figs 9.53-9.54: JOINT3 overshoots; errata E000-V09)")
    res.runtime_s = time.perf_counter() - t0
    return res


# ----------------------------------------------------------------------------------------------
# CLI
# ----------------------------------------------------------------------------------------------
UNITS = {"move_time_s": "s", "settle_time_s": "s", "arrive_time_s": "s", "overshoot": "rad",
         "steady_state_error": "rad", "joint2_min_velocity": "rad/s", "joint2_reverse_s": "s",
         "joint2_reverse_position_s": "s", "joint2_min_position": "rad", "load": "oz·s²/in", "delay3": "s"}


def _add_common(parser, *, with_load: bool = True) -> None:
    if with_load:  # critical-load searches the load: no --load there
        parser.add_argument("--load", default=0.0, help="payload at the end of link 3 [oz·s²/in] (LOAD)")
    parser.add_argument("--gravity", action="store_true", help="include gravity (App. J-K)")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="override a parameter in thesis units (e.g. --set Kt=15.84); repeatable, each NAME once")
    parser.add_argument("--params", default=DEFAULT_SET, help="published (text, default: the figures came from it) | as-run (listing as printed; reference only)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--step", default=None, help="signed step commands r1,r2,r3 in rad (default 1,1,1)")
    parser.add_argument("--delay3", default=0.0, metavar="SECONDS", help="delay of JOINT3's step [s]")


def add_run_arguments(parser) -> None:
    _add_common(parser)
    parser.add_argument("--duration", default=None, help="simulated time [s] (default 0.6, 1.0 with gravity)")
    parser.add_argument("--plots", default=None, metavar="DIR", help="write the thesis' three plots here")
    parser.add_argument("--video", default=None, metavar="FILE", help="render the move to an mp4 (OSMesa)")


def unread_parameters(p: ParamSet, *, gravity: bool, step_given: bool = False) -> dict[str, str]:
    """The parameters a run of ``p`` with these options does not read, each with where it acts instead
    (``mjarm run`` and ``mjarm sweep`` refuse an override of any of them)."""
    out = {}
    if not replay_only(p):
        out["DELT"] = ("the DSL replay's RK4 step, which a MuJoCo run does not use (the listing's SIN(CR3) or "
                       "lagged-coupling forms run in the replay)")
    if not gravity:
        out.update(dict.fromkeys(("g", "load_gravity"), "the gravity runs' constants: add --gravity"))
    if step_given:
        out.update(dict.fromkeys(("REF1", "REF2", "REF3"), "the default step; --step gives the commanded move"))
    return out


def _resolve(args):
    base = param_set(args.params)
    (p,) = apply_set_arguments(args.set, base)
    load = check_finite_number("--load", getattr(args, "load", 0.0), lo=0.0, hi=LOAD_MAX)
    delay3 = check_finite_number("--delay3", args.delay3, lo=0.0, hi=5.0)
    targets = parse_vector("--step", args.step, 3, lo=-3.0, hi=3.0, unit="rad")
    for name, why in unread_parameters(p, gravity=getattr(args, "gravity", False),
                                       step_given=targets is not None).items():
        refuse_override(p, base, name, why)
    return p, load, delay3, targets


def run_cli(args) -> dict:
    p, load, delay3, targets = _resolve(args)
    duration = args.duration if args.duration is not None else (1.0 if args.gravity else DURATION)
    duration = check_finite_number("--duration", duration, lo=DURATION_RANGE_S[0], hi=DURATION_RANGE_S[1])
    if replay_only(p):
        mv = reference_run(p, load=load, gravity=args.gravity, duration=duration, targets=targets, delay3=delay3)
    else:
        mv = run(p, load=load, gravity=args.gravity, duration=duration, targets=targets, delay3=delay3)
    out = {"system": SYSTEM, "engine": mv.meta["engine"],
           "params": {"set": p.name, "load": load, "gravity": args.gravity, "delay3": delay3,
                      "step": list(step_targets(p, targets)), **p.as_dict()},
           "metrics": metrics(mv), "units": UNITS}
    if args.plots:
        title = f"load {load:g}, {'gravity' if args.gravity else 'no gravity'}, {p.name} parameters"
        out["plots"] = [str(x) for x in plot_move(mv, Path(args.plots), SYSTEM, title)]
    if args.video:
        out["video"] = render_move(mv, args.video, p, load=load, gravity=args.gravity)
    return out


def summarize(out: dict) -> str:
    m = out["metrics"]
    f = lambda xs, k=1e3, fmt=".1f": ", ".join(f"{j}={x * k:{fmt}}" for j, x in zip(JOINTS, xs))  # noqa: E731
    return (f"revolute arm ({out['engine']}), params {out['params']['set']}, load {out['params']['load']:g} oz·s²/in, "
            f"gravity {'on' if out['params']['gravity'] else 'off'}, JOINT3 delay {out['params']['delay3'] * 1e3:g} ms\n"
            f"  move time {m['move_time_s'] * 1e3:.1f} ms (settling order {' '.join(m['joint_order'])})\n"
            f"  2% settling [ms]: {f(m['settle_time_s'])}\n"
            f"  overshoot [rad]: {f(m['overshoot'], 1, '.2e')}\n"
            f"  steady-state error band [rad]: {f(m['steady_state_error'], 1, '.1e')}\n"
            f"  JOINT2 reverse motion: min velocity {m['joint2_min_velocity']:.3f} rad/s, "
            f"{m['joint2_reverse_s'] * 1e3:.1f} ms")


def add_critical_load_arguments(parser) -> None:
    _add_common(parser, with_load=False)
    parser.add_argument("--probes", type=whole_number, default=2, help="parallel probes per k-section round (processes)")
    parser.add_argument("--criterion", default=None, help="overshoot (default) | carry (default with --gravity)")
    parser.add_argument("--joints", default="1,2,3", metavar="J[,J...]",
                        help="joints whose overshoot counts, JOINT1-3 (default 1,2,3; the text's criterion is 1)")
    parser.add_argument("--max-load", default=CRITICAL_LOAD_HI,
                        help=f"upper end of the search [oz·s²/in] (default {CRITICAL_LOAD_HI:g})")


def critical_load_cli(args) -> dict:
    p, _, delay3, targets = _resolve(args)
    if args.probes < 1 or args.probes > 64:
        raise ParameterError("--probes", args.probes, "an integer in [1, 64]")
    kind = args.criterion or ("carry" if args.gravity else "overshoot")
    if kind not in ("overshoot", "carry"):
        raise ParameterError("--criterion", kind, "overshoot or carry")
    try:
        joints = tuple(sorted({int(x) - 1 for x in str(args.joints).split(",")}))
    except ValueError:
        raise ParameterError("--joints", args.joints, "comma-separated joint numbers 1, 2, 3") from None
    if not joints or any(j not in (0, 1, 2) for j in joints):
        raise ParameterError("--joints", args.joints, "comma-separated joint numbers 1, 2, 3")
    engine = "reference" if replay_only(p) else "mujoco"
    hi = check_finite_number("--max-load", getattr(args, "max_load", CRITICAL_LOAD_HI), lo=0.0, hi=LOAD_MAX,
                             lo_open=True)
    res = critical_load(p, gravity=args.gravity, targets=targets, probes=args.probes, kind=kind, engine=engine,
                        delay3=delay3, joints=joints, hi=hi)
    res.update(params=p.name, delay3=delay3, joints=[j + 1 for j in joints])
    return res


def bench_cases():
    """``mjarm bench``: the unloaded gravity move (App. J) in MuJoCo vs the listing's numpy replay."""
    return [BenchCase(system=SYSTEM, name="unloaded move, gravity", duration_s=0.2,
                      model=lambda: build(PUBLISHED, gravity=True).model,
                      run_what="curve follower, dcmotor, Euler at 50 µs (run)",
                      run=lambda T: run(PUBLISHED, gravity=True, duration=T),
                      reference_what="replay of App. J, RK4 at DELT = 50 µs (reference_run)",
                      reference=lambda T: reference_run(PUBLISHED, gravity=True, duration=T))]


register_system(System(name=SYSTEM, title="Point-mass three-link revolute arm (seed 000, ch. VII-IX)", source=SOURCE,
                       add_run_arguments=add_run_arguments, run=run_cli, summarize=summarize,
                       add_critical_load_arguments=add_critical_load_arguments, critical_load=critical_load_cli,
                       bench=bench_cases))
