"""The 3-DOF pick-and-place arm of seed 001 ("Modelling, Analysis and Control of a Robotic Manipulator").

One module owns the system: its parameters (with provenance), the MjSpec builder of
``models/pickplace_arm``, the five controllers of section 8 (and the textbook laws where the printed
law is not the law its name says), the metrics, the experiments and the CLI handler.

Equation of motion (section 6.5, eq. 56, with the corrections of docs/errata/pickplace.md)::

    M(q) q̈ + C(q, q̇) q̇ + G(q) = τ,   q = (θ, α, β) [rad], τ [N·m]

The plant is MuJoCo (``models/pickplace_arm``, driven by :class:`mjarm.actuators.TorqueDrive`, or with
``drive="motor"`` by the seed-000 Table 1 motor per joint through a gearbox (ratios :data:`MOTOR`, mjarm's design),
an inner current loop and the ±150 V amplifier, :class:`mjarm.actuators.TorqueCommandMotorDrive`, errata
E001-14; the controllers are the same objects and write joint torques to either drive); the
controllers' internal model is the independent sympy derivation
:class:`mjarm.reference.pickplace_dynamics.ArmDynamics` (equal to MuJoCo to ~1e-14, tested).
"""
from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import mujoco
import numpy as np

from ..actuators import TorqueCommandMotorDrive, TorqueDrive
from ..errors import ParameterError, check_finite_number
from ..models import compile_spec, integrator_by_name, load_spec
from ..bench import BenchCase
from ..params import P, ParamSet, assign_to_sets, parse_assignments, refuse_overrides
from ..reference import pickplace as ref
from ..reference import pickplace_motor as refm
from ..reference.pickplace_dynamics import ADAPTIVE, ArmDynamics, composite_link3
from ..registry import ExperimentContext, System, experiment, register_system
from ..results import Comparison, ExperimentResult
from ..sim import Signal, StateGuard, simulate
from . import rectangular as _seed000

SYSTEM = "pickplace"
SOURCE = "seed 001 (Modelling, Analysis and Control of a Robotic Manipulator, 3-DOF pick-and-place)"
MODEL = "pickplace_arm"
JOINTS = ("theta", "alpha", "beta")
ACTUATORS = ("tau_theta", "tau_alpha", "tau_beta")
MOTOR_ACTUATORS = ("motor_theta", "motor_alpha", "motor_beta")
DRIVES = ("torque", "motor")
ERRATA = "docs/errata/pickplace.md"

# ----------------------------------------------------------------------------------------------
# Parameters (SI as printed; the source is in SI)
# ----------------------------------------------------------------------------------------------
_S3 = "seed 001, section 3"
PHYSICAL = ParamSet("source", [
    P("d1", 1.0, "m", 1.0, "m", "seed 001, Table 1 (symbol only); value from Table 6 z column",
      "not printed; d1 = 1 m is the only value that makes Table 6's z equal the FK of Table 4's angles "
      "(least squares 0.99998 m from the 4-decimal table), and section 3 gives every link 1 m", lo_open=True),
    P("a2", 1.0, "m", 1.0, "m", _S3 + " (links of length 1 m)", lo_open=True),
    P("a3", 1.0, "m", 1.0, "m", _S3 + " (links of length 1 m)", lo_open=True),
    P("m1", 110.0, "kg", 1.0, "kg", _S3, lo_open=True),
    P("m2", 100.0, "kg", 1.0, "kg", _S3, lo_open=True),
    P("m3", 125.0, "kg", 1.0, "kg", _S3, "link 3 alone; the carton is the separate payload below", lo_open=True),
    P("payload", 30.0, "kg", 1.0, "kg", _S3 + " (30 ± 0.01 kg); section 7 (carton 1 × 0.5 × 1 m, 30 kg)",
      "lumped at the gripper point (origin of F3), the source's 'payload part of link 3' (section 8.3)",
      hi=500.0),
    P("b", 0.5, "m", 1.0, "m", _S3 + " (COM at mid-link: 0.5 m)", "COM distance of link 2 ('b', section 6)"),
    P("lc3", 0.5, "m", 1.0, "m", _S3 + " (COM at mid-link)", "COM distance of link 3 alone (the source's 'g')"),
    P("r_link", 0.1, "m", 1.0, "m", "mjarm choice (the source gives no link inertias)",
      "links as uniform solid cylinders of radius 0.1 m: uniform ('weight evenly distributed', section 3); "
      "110/100/125 kg in π·0.1²·1 m is 3500/3180/3980 kg/m³, between aluminium and steel", lo_open=True),
    P("carton_x", 1.0, "m", 1.0, "m", "seed 001, section 7 (1 m)", "along the arm plane, horizontal at pick"),
    P("carton_y", 1.0, "m", 1.0, "m", "seed 001, section 7.1 (height 1 m)", "vertical at the pick pose"),
    P("carton_z", 0.5, "m", 1.0, "m", "seed 001, section 7 (0.5 m)", "along the joint axes"),
    P("g0", 9.81, "m/s²", 1.0, "m/s²", "seed 001, eqs. 47-50 (9.81)"),
], description="physical parameters, seed 001 sections 3 and 7")

WRONG_MODEL = ParamSet("wrong-model", [
    P("m3", 180.0, "kg", 1.0, "kg", "seed 001, section 8.2.3 (m3 = 180 kg)",
      "taken as the mass of link 3 with payload (nominal 155 kg: +16 %; the text says 'about 25 %')"),
    P("Ixx3", 40.0, "kg m²", 1.0, "kg·m²", "seed 001, section 8.2.3"),
    P("Iyy3", 60.0, "kg m²", 1.0, "kg·m²", "seed 001, section 8.2.3"),
    P("Izz3", 70.0, "kg m²", 1.0, "kg·m²", "seed 001, section 8.2.3"),
], description="the controller's wrong model of link 3 (robustness case); COM distance kept")

GAINS = ParamSet("gains", [
    P("Kp_pd", 40.0, "N·m/rad", 1.0, "N·m/rad", "seed 001, section 8.1 (Kp = 40)"),
    P("Kd_pd", 30.0, "N·m·s/rad", 1.0, "N·m·s/rad", "seed 001, section 8.1 (Kd = 30)"),
    P("Kp_ct", 50.0, "N·m/rad", 1.0, "N·m/rad", "seed 001, section 8.2.1 (Kp = 50)",
      "as printed (eq. 71) a torque gain; in the textbook law a gain on the error dynamics [1/s²]"),
    P("Kd_ct", 40.0, "N·m·s/rad", 1.0, "N·m·s/rad", "seed 001, section 8.2.1 (Kd = 40)"),
    P("lambda_mct", 30.0, "1/s", 1.0, "1/s", "seed 001, section 8.2.2 (λ = 30)"),
    P("Kd_mct", 20.0, "N·m·s/rad", 1.0, "N·m·s/rad", "seed 001, section 8.2.2 (Kd = 20); 8.2.3 same"),
    P("gamma1", 50.0, "-", 1.0, "-", "seed 001, section 8.3 (γ1 = 50)", "divides the update (eq. 81)", lo_open=True),
    P("gamma2", 30.0, "-", 1.0, "-", "seed 001, section 8.3 (γ2 = 30)", lo_open=True),
    P("gamma3", 20.0, "-", 1.0, "-", "seed 001, section 8.3 (γ3 = 20)", lo_open=True),
    P("gamma4", 50.0, "-", 1.0, "-", "seed 001, section 8.3 (γ4 = 50)", lo_open=True),
    P("Kd_ad", 20.0, "N·m·s/rad", 1.0, "N·m·s/rad", "seed 001, section 8.3 (Kd = 20)"),
    P("lambda_ad", 30.0, "1/s", 1.0, "1/s", "seed 001, section 8.2.2 (λ = 30)",
      "section 8.3 gives no λ; the MCT value is used (same S, eq. 74)"),
], description="controller gains of section 8")

_GEAR_SRC = ("mjarm design, derived from the nominal cycle's inverse dynamics (eqs. 56, 61-63, our closure E001-08) "
             "and the seed-000 Table 1 motor at ±Vsat: the ratio of least peak amplifier voltage "
             "(reference.pickplace_motor.ratio_design); docs/errata/pickplace.md E001-14")
#: the seed-000 Table 1 DC servo motor and its ±150 V amplifier (the same Param objects, with their
#: provenance, as the rectangular arm's), one per joint through a gearbox of ratio n (mjarm's design)
MOTOR = ParamSet("motor-seed000", [_seed000.AS_RUN[k] for k in ("Kt", "Kv", "R", "L", "Jm", "Bm", "Vsat")] + [
    P("n_theta", 210.0, "-", 1.0, "-", _GEAR_SRC,
      "θ: peak |τ| 1087 N·m, peak |q̇| 1.64 rad/s; feasible 66-867; peak |V| 48.3 V at n = 210", lo_open=True, hi=1e4),
    P("n_alpha", 671.0, "-", 1.0, "-", _GEAR_SRC,
      "α: peak |τ| 5259 N·m, peak |q̇| 0.76 rad/s; feasible 325-1719; peak |V| 92.5 V at n = 671", lo_open=True, hi=1e4),
    P("n_beta", 425.0, "-", 1.0, "-", _GEAR_SRC,
      "β: peak |τ| 2096 N·m, peak |q̇| 0.76 rad/s; feasible 127-1828; peak |V| 56.6 V at n = 425", lo_open=True, hi=1e4),
], description="seed-000 Table 1 motor + amplifier (ch. III.B) per joint, gear ratios of mjarm's design (E001-14)")
GEAR_NAMES = ("n_theta", "n_alpha", "n_beta")
#: every parameter set, for ``mjarm params pickplace`` (the plant, the robustness case's wrong model, the
#: gains, the optional motor drive)
PARAM_SETS = {"source": PHYSICAL, "wrong-model": WRONG_MODEL, "gains": GAINS, "motor-seed000": MOTOR}
#: integrator and step of the motor-driven runs: implicitfast integrates the dcmotor current exactly for the
#: voltage and speed held over the step (L/R = 0.11 ms < h); RK4 would be unstable on it at h = 1 ms
MOTOR_INTEGRATOR = "implicitfast"


def motor_constants(motor: ParamSet = MOTOR) -> list[refm.GearedMotor]:
    """The reference's per-joint :class:`~mjarm.reference.pickplace_motor.GearedMotor` from ``motor``."""
    return [refm.GearedMotor(Kt=motor.si("Kt"), Ke=motor.si("Kv"), R=motor.si("R"), L=motor.si("L"), Jm=motor.si("Jm"),
                             Bm=motor.si("Bm"), Vsat=motor.si("Vsat"), n=motor.si(g)) for g in GEAR_NAMES]


def motor_with_gears(gear, motor: ParamSet = MOTOR) -> ParamSet:
    """``motor`` with the gear ratios replaced: one number (all joints) or three; validated (> 0)."""
    if gear is None:
        return motor
    g = np.atleast_1d(np.asarray(gear, dtype=object))
    if g.size not in (1, 3):
        raise ParameterError("gear", gear, "one ratio or three (θ, α, β), each in (0, 1e4]")
    vals = [check_finite_number(n, x, lo=0.0, hi=1e4, lo_open=True) for n, x in zip(GEAR_NAMES, np.resize(g, 3))]
    return motor.replace(label=motor.name, **dict(zip(GEAR_NAMES, vals)))


def check_drive(drive, name: str = "drive") -> str:
    if drive not in DRIVES:
        raise ParameterError(name, drive, "one of " + ", ".join(DRIVES))
    return drive


#: initial errors q̃(0) [rad], q̃̇(0) [rad/s] (section 8.2.1 observations; 8.2.3 for the robust case)
E0_CT = (np.array([0.0, 0.1, 1.0]), np.array([0.2, 0.2, 0.2]))
E0_ROBUST = (np.array([1.0, 1.1, 2.0]), np.array([0.4, 0.4, 0.5]))
#: the section-8.1 regulation target: minimum potential energy (G(q*) = 0, both links hanging down)
Q_STAR = np.array([0.0, -math.pi / 2, 0.0])

CONTROLLERS = ("pd", "ct", "mct", "robust", "adaptive")
#: which GAINS each controller's law reads, by the law's argument (section 8); the one table behind
#: make_controller, reference_run and the CLI's refusal of another controller's gain
CONTROLLER_GAINS = {"pd": {"kp": "Kp_pd", "kd": "Kd_pd"}, "ct": {"kp": "Kp_ct", "kd": "Kd_ct"},
                    "mct": {"lam": "lambda_mct", "kd": "Kd_mct"}, "robust": {"lam": "lambda_mct", "kd": "Kd_mct"},
                    "adaptive": {"lam": "lambda_ad", "kd": "Kd_ad",
                                 "gammas": ("gamma1", "gamma2", "gamma3", "gamma4")}}


def controller_gains(name: str, gains: ParamSet) -> dict:
    """The law's keyword gains (SI) of controller ``name`` from ``gains`` (:data:`CONTROLLER_GAINS`)."""
    return {arg: [gains.si(n) for n in key] if isinstance(key, tuple) else gains.si(key)
            for arg, key in CONTROLLER_GAINS[name].items()}


def gains_used(name: str) -> tuple[str, ...]:
    """The GAINS names controller ``name`` reads."""
    return tuple(n for key in CONTROLLER_GAINS[name].values() for n in (key if isinstance(key, tuple) else (key,)))
LAWS = ("printed", "textbook")
DEFAULT_CYCLES = {"pd": 4, "ct": 6, "mct": 6, "robust": 6, "adaptive": 8}
#: convergence bands (definition of convergence time, see :func:`convergence_time`)
BAND_POS = 0.01    # rad
BAND_VEL = 0.01    # rad/s


def link_inertias(p: ParamSet = PHYSICAL) -> dict:
    """Principal inertias about each COM in the link frame (x along the link) [kg·m²].

    Uniform solid cylinder of radius r, length L: I_axial = m r²/2, I_transverse = m (3r² + L²)/12;
    carton: box m/12 (y²+z², x²+z², x²+y²).
    """
    r = p.si("r_link")

    def cyl(m, L):
        return (0.5 * m * r * r, m * (3 * r * r + L * L) / 12, m * (3 * r * r + L * L) / 12)
    x, y, z = p.si("carton_x"), p.si("carton_y"), p.si("carton_z")
    mp = p.si("payload")
    return {"link1": cyl(p.si("m1"), p.si("d1")), "link2": cyl(p.si("m2"), p.si("a2")),
            "link3": cyl(p.si("m3"), p.si("a3")),
            "carton": (mp * (y * y + z * z) / 12, mp * (x * x + z * z) / 12, mp * (x * x + y * y) / 12)}


def dynamics_params(p: ParamSet = PHYSICAL) -> dict:
    """The SI parameter dict of :class:`ArmDynamics` (link 3 + carton as one body)."""
    I = link_inertias(p)
    comp = composite_link3(m_link=p.si("m3"), l_com=p.si("lc3"), I_link=I["link3"], m_pay=p.si("payload"),
                           l_pay=p.si("a3"), I_pay=I["carton"])
    return {"d1": p.si("d1"), "a2": p.si("a2"), "m2": p.si("m2"), "b": p.si("b"), "Iyy1": I["link1"][0],
            "Ixx2": I["link2"][0], "Iyy2": I["link2"][1], "Izz2": I["link2"][2], "g0": p.si("g0"), **comp}


def wrong_params(p: ParamSet = PHYSICAL, w: ParamSet = WRONG_MODEL) -> dict:
    """The robustness case's model (section 8.2.3): link 3 + payload with m3, Ixx3, Iyy3, Izz3 replaced."""
    return {**dynamics_params(p), **{n: w.si(n) for n in ADAPTIVE}}


def build_spec(p: ParamSet = PHYSICAL, *, scene: bool = True, drive: str = "torque",
               motor: ParamSet = MOTOR) -> mujoco.MjSpec:
    """MjSpec of the arm with masses, inertias and lengths set from ``p`` (all variations go here).

    ``drive="motor"``: each joint's ``<motor>`` becomes a native ``<dcmotor>`` (renamed ``motor_*``) with the
    seed-000 constants of ``motor`` (motorconst (Kt, Kv), R, L, rotor armature Jm and damping Bm reflected by
    MuJoCo through gear²), gear n, and ctrlrange ±s·Vsat (the amplifier; s = sqrt(Kt/Kv), see actuators.py).
    """
    check_drive(drive)
    spec = load_spec(MODEL, "scene.xml" if scene else f"{MODEL}.xml")
    I = link_inertias(p)
    spec.body("link1").mass = p.si("m1")
    spec.body("link1").ipos = [0, 0, p.si("d1") / 2]
    spec.body("link1").inertia = [I["link1"][1], I["link1"][2], I["link1"][0]]   # body z = column axis
    spec.body("link2").pos = [0, 0, p.si("d1")]
    spec.body("link2").mass = p.si("m2")
    spec.body("link2").ipos = [p.si("b"), 0, 0]
    spec.body("link2").inertia = list(I["link2"])
    spec.body("link3").pos = [p.si("a2"), 0, 0]
    spec.body("link3").mass = p.si("m3")
    spec.body("link3").ipos = [p.si("lc3"), 0, 0]
    spec.body("link3").inertia = list(I["link3"])
    spec.body("carton").pos = [p.si("a3"), 0, 0]
    spec.body("carton").mass = p.si("payload")
    spec.body("carton").inertia = list(I["carton"])
    spec.geom("carton_geom").size = [p.si("carton_x") / 2, p.si("carton_y") / 2, p.si("carton_z") / 2]
    spec.site("gripper").pos = [p.si("a3"), 0, 0]
    spec.option.gravity = [0, 0, -p.si("g0")]
    if drive == "motor":
        kt, kv = motor.si("Kt"), motor.si("Kv")
        vmax = motor.si("Vsat") * math.sqrt(kt / kv)
        for old, new, g in zip(ACTUATORS, MOTOR_ACTUATORS, GEAR_NAMES):
            a = spec.actuator(old)
            a.name = new
            a.gear[0] = motor.si(g)
            a.set_to_dcmotor(motorconst=[kt, kv], resistance=motor.si("R"), inductance=[motor.si("L"), 0.0])
            a.armature = motor.si("Jm")
            a.damping = [motor.si("Bm"), 0.0, 0.0]
            a.ctrllimited = 1
            a.ctrlrange = [-vmax, vmax]
    return spec


def build(p: ParamSet = PHYSICAL, *, timestep: float = 1e-3, scene: bool = True, drive: str = "torque",
          motor: ParamSet = MOTOR, integrator: str | None = None) -> mujoco.MjModel:
    """Compiled model; integrator RK4 (the XML's) for the torque drive, :data:`MOTOR_INTEGRATOR` for the motor
    unless ``integrator`` says otherwise."""
    spec = build_spec(p, scene=scene, drive=drive, motor=motor)
    spec.option.timestep = timestep
    integrator = integrator or (MOTOR_INTEGRATOR if drive == "motor" else None)
    if integrator is not None:
        spec.option.integrator = integrator_by_name(integrator)
    return compile_spec(spec)


def make_drive(model, drive: str = "torque", motor: ParamSet = MOTOR):
    """The actuator drive of ``model``: :class:`TorqueDrive` or the geared motor with its inner current loop
    (:class:`mjarm.actuators.TorqueCommandMotorDrive`); both take joint torques [N·m]."""
    if check_drive(drive) == "torque":
        return TorqueDrive(model, ACTUATORS)
    return TorqueCommandMotorDrive(model, MOTOR_ACTUATORS, kt=motor.si("Kt"), ke=motor.si("Kv"),
                                   resistance=motor.si("R"), inductance=motor.si("L"), bm=motor.si("Bm"),
                                   vsat=motor.si("Vsat"))


# ----------------------------------------------------------------------------------------------
# Controllers (one signature: reset(model, data), __call__(model, data) once per step)
# ----------------------------------------------------------------------------------------------
class _Base:
    """Common state: the drive, the desired trajectory, the torque, the per-step buffers.

    ``drive``: any object with ``apply(data, tau)`` taking joint torques [N·m] (default: the model's ideal
    :class:`TorqueDrive`; :func:`make_drive` gives the geared motor).  Every law below reads only
    ``data.time``, ``qpos[:3]``, ``qvel[:3]`` (the joint encoders) and writes only through the drive.
    The per-step path writes into buffers made here (``tau`` is overwritten by every call: copy it to keep
    it); what still allocates is the lambdified model's own return value (:meth:`ArmDynamics.mcg`).
    """

    def __init__(self, model, traj: ref.Trajectory | None, drive=None):
        self.drive = TorqueDrive(model, ACTUATORS) if drive is None else drive
        self.traj = traj
        self.tau = np.zeros(3)
        self._q_d, self._qd_d, self._qdd_d = np.zeros(3), np.zeros(3), np.zeros(3)
        self._e, self._ed, self._a, self._b, self._s = (np.zeros(3) for _ in range(5))

    def reset(self, model, data):
        self.tau[:] = 0.0

    def desired(self, t):
        return self.traj(t)

    def _desired_into(self, t):
        """q_d, q̇_d, q̈_d at t into the buffers (the per-step form of :meth:`desired`)."""
        self.traj.into(t, self._q_d, self._qd_d, self._qdd_d)
        return self._q_d, self._qd_d, self._qdd_d

    def _errors(self, q, qd, q_d, qd_d):
        """q̃ = q − q_d, q̃̇ = q̇ − q̇_d into the buffers."""
        return np.subtract(q, q_d, out=self._e), np.subtract(qd, qd_d, out=self._ed)

    def _apply(self, data):
        self.drive.apply(data, self.tau)


def _gain(k) -> np.ndarray | float:
    """A gain as used per step: a float, or a float array for per-joint lists (no list → array per call)."""
    return float(k) if np.ndim(k) == 0 else np.asarray(k, float)


class PDRegulator(_Base):
    """Regulation to a fixed q* (section 8.1).

    printed (eq. 66):  τ = −Kd q̇ − Kp (q − q*), q* the minimum of V (G(q*) = 0);
    textbook:          τ = G(q) − Kd q̇ − Kp (q − q*) (PD + gravity compensation, any q*).
    """

    def __init__(self, model, dyn: ArmDynamics, q_star, *, kp, kd, gravity_comp: bool, drive=None):
        super().__init__(model, None, drive)
        self.dyn, self.q_star, self.kp, self.kd, self.gc = dyn, np.asarray(q_star, float), _gain(kp), _gain(kd), gravity_comp
        self._neg_kd = -self.kd

    def desired(self, t):
        return self.q_star, np.zeros(3), np.zeros(3)

    def __call__(self, model, data):
        q, qd = data.qpos[:3], data.qvel[:3]
        tau, e = self.tau, self._e
        np.multiply(qd, self._neg_kd, out=tau)                      # −Kd q̇
        np.subtract(q, self.q_star, out=e)
        np.multiply(e, self.kp, out=e)
        np.subtract(tau, e, out=tau)                                # − Kp (q − q*)
        if self.gc:
            tau += self.dyn.G(q)
        self._apply(data)


class PDPlus(_Base):
    """Eq. 71 as printed: τ = M(q) q̈_d + C(q, q̇) q̇_d + G(q) − Kp q̃ − Kd q̃̇.

    This is the "PD+" law (Paden & Panja 1988), not computed torque: the closed loop is
    M q̃̈ + (C + Kd) q̃̇ + Kp q̃ = 0, still coupled through M(q); stable by the skew symmetry of Ṁ − 2C.
    """

    def __init__(self, model, dyn, traj, *, kp, kd, drive=None):
        super().__init__(model, traj, drive)
        self.dyn, self.kp, self.kd = dyn, _gain(kp), _gain(kd)

    def __call__(self, model, data):
        q, qd = data.qpos[:3], data.qvel[:3]
        q_d, qd_d, qdd_d = self._desired_into(data.time)
        M, C, G = self.dyn.mcg(q, qd)
        e, ed = self._errors(q, qd, q_d, qd_d)
        tau, a = self.tau, self._a
        np.matmul(M, qdd_d, out=tau)
        np.matmul(C, qd_d, out=a)
        tau += a
        tau += G
        np.multiply(e, self.kp, out=a)
        tau -= a
        np.multiply(ed, self.kd, out=a)
        tau -= a
        self._apply(data)


class ComputedTorque(_Base):
    """Textbook computed torque: τ = M(q)(q̈_d − Kd q̃̇ − Kp q̃) + C(q, q̇) q̇ + G(q).

    With an exact model the closed loop is q̃̈ + Kd q̃̇ + Kp q̃ = 0 per joint (Kp [1/s²], Kd [1/s]).
    """

    def __init__(self, model, dyn, traj, *, kp, kd, drive=None):
        super().__init__(model, traj, drive)
        self.dyn, self.kp, self.kd = dyn, _gain(kp), _gain(kd)

    def __call__(self, model, data):
        q, qd = data.qpos[:3], data.qvel[:3]
        q_d, qd_d, qdd_d = self._desired_into(data.time)
        M, C, G = self.dyn.mcg(q, qd)
        e, ed = self._errors(q, qd, q_d, qd_d)
        v, b, tau = self._a, self._b, self.tau
        np.multiply(ed, self.kd, out=b)
        np.subtract(qdd_d, b, out=v)                                # v = q̈_d − Kd q̃̇ − Kp q̃
        np.multiply(e, self.kp, out=b)
        v -= b
        np.matmul(M, v, out=tau)
        np.matmul(C, qd, out=b)
        tau += b
        tau += G
        self._apply(data)


class SlotineLi(_Base):
    """Modified computed torque, eqs. 74-76 (Slotine & Li 1987):

        S = q̃̇ + λ q̃,  q̇_r = q̇_d − λ q̃,  q̈_r = q̈_d − λ q̃̇,
        τ = M̂(q) q̈_r + Ĉ(q, q̇) q̇_r + Ĝ(q) − Kd S,

    with the model ``dyn`` (exact, or the wrong model of section 8.2.3).  The printed eq. 75-76 lost the
    dots (q̇_r = q_des − λq̃, M q̇_r); the law is read as above (errata E001-10).
    """

    def __init__(self, model, dyn, traj, *, lam, kd, drive=None):
        super().__init__(model, traj, drive)
        self.dyn, self.lam, self.kd = dyn, _gain(lam), _gain(kd)

    def _reference_velocities(self, e, ed, qd_d, qdd_d):
        """q̇_r = q̇_d − λ q̃, q̈_r = q̈_d − λ q̃̇ and S = q̃̇ + λ q̃ into the buffers (eqs. 74-76)."""
        qrd, qrdd, S = self._b, self._a, self._s
        np.multiply(e, self.lam, out=S)
        np.subtract(qd_d, S, out=qrd)
        np.add(ed, S, out=S)
        np.multiply(ed, self.lam, out=qrdd)
        np.subtract(qdd_d, qrdd, out=qrdd)
        return qrd, qrdd, S

    def __call__(self, model, data):
        q, qd = data.qpos[:3], data.qvel[:3]
        q_d, qd_d, qdd_d = self._desired_into(data.time)
        e, ed = self._errors(q, qd, q_d, qd_d)
        qrd, qrdd, S = self._reference_velocities(e, ed, qd_d, qdd_d)
        M, C, G = self.dyn.mcg(q, qd)
        tau = self.tau
        np.matmul(M, qrdd, out=tau)
        np.matmul(C, qrd, out=e)                                    # q̃ is not needed any more: scratch
        tau += e
        tau += G
        np.multiply(S, self.kd, out=e)
        tau -= e
        self._apply(data)


class AdaptiveSlotineLi(SlotineLi):
    """Adaptive controller of section 8.3 (eq. 80) with the integral adaptation law:

        τ = Y0 + Y â − Kd S,    dâ_k/dt = −(Y_kᵀ S) / γ_k,    â = (m̂3, Î_xx3, Î_yy3, Î_zz3)

    The source prints the law algebraically, â_k = −(Sᵀ Y_k)/γ_k (eqs. 81-84), which is not an
    adaptation law (â would jump with S and vanish with it); the integral form is Slotine & Li's
    (1987) and is what makes V = ½SᵀMS + ½ãᵀΓã non-increasing.  Integrated with explicit Euler
    once per physics step (zero-order hold, like the torque).
    """

    def __init__(self, model, dyn, traj, *, lam, kd, gammas, a0, drive=None):
        super().__init__(model, dyn, traj, lam=lam, kd=kd, drive=drive)
        self.inv_gamma = 1.0 / np.asarray(gammas, float)
        self._h_inv_gamma = np.zeros_like(self.inv_gamma)
        self.a0 = np.asarray(a0, float)
        self.a_hat = self.a0.copy()
        self._da = np.zeros_like(self.a0)

    def reset(self, model, data):
        super().reset(model, data)
        self.a_hat[:] = self.a0

    def __call__(self, model, data):
        q, qd = data.qpos[:3], data.qvel[:3]
        q_d, qd_d, qdd_d = self._desired_into(data.time)
        e, ed = self._errors(q, qd, q_d, qd_d)
        qrd, qrdd, S = self._reference_velocities(e, ed, qd_d, qdd_d)
        y0, Y = self.dyn.regressor_fast(q, qd, qrd, qrdd)
        tau = self.tau
        np.matmul(Y, self.a_hat, out=tau)
        np.add(y0, tau, out=tau)
        np.multiply(S, self.kd, out=e)
        tau -= e
        self._apply(data)
        np.matmul(Y.T, S, out=self._da)                             # â ← â − h Γ⁻¹ Yᵀ S, h of the caller's
        np.multiply(self.inv_gamma, model.opt.timestep, out=self._h_inv_gamma)    # model (the suite's clock)
        self._da *= self._h_inv_gamma
        self.a_hat -= self._da


# ----------------------------------------------------------------------------------------------
# Runs and metrics
# ----------------------------------------------------------------------------------------------
@dataclasses.dataclass
class Run:
    """One closed-loop run: times [s], q, q̇ [rad, rad/s], desired q_d, q̇_d, torque τ [N·m] (k, 3),
    parameter estimates â (k, 4) for the adaptive case, and the case description."""

    controller: str
    law: str
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_des: np.ndarray
    qd_des: np.ndarray
    tau: np.ndarray
    a_hat: np.ndarray | None
    meta: dict
    #: motor-drive signals (drive="motor"): i [A] (state at t_k), V [V] and saturated [0/1] (held over the
    #: step that ended at t_k), tau_joint = n Kt i [N·m] (the motor torque at the joint, after the gearbox)
    drive_signals: dict = dataclasses.field(default_factory=dict)

    @property
    def e(self):
        return self.q - self.q_des

    @property
    def ed(self):
        return self.qd - self.qd_des


def convergence_time(t: np.ndarray, err: np.ndarray, band: float) -> float:
    """First time after which every |err_j| stays ≤ ``band`` until the end of the run [s].

    ``err`` shape (k, n).  Returns 0 if always inside, ``inf`` if outside at the end.
    """
    out = np.any(np.abs(err) > band, axis=1)
    if out[-1]:
        return math.inf
    idx = np.flatnonzero(out)
    return 0.0 if idx.size == 0 else float(t[idx[-1] + 1])


class RotorAwareModel:
    """A controller model with the reflected rotor inertias added: M(q) + diag(n² Jm); C, G unchanged.

    The rotor's viscous loss n² Bm q̇ is fed forward by the drive itself
    (:class:`mjarm.actuators.TorqueCommandMotorDrive`), so with this model computed torque again linearises
    the geared arm exactly (as long as the amplifier does not saturate).
    """

    def __init__(self, dyn: ArmDynamics, rotor_inertia):
        self.dyn = dyn
        self.rotor = np.diag(np.asarray(rotor_inertia, float))

    def mcg(self, q, qd):
        M, C, G = self.dyn.mcg(q, qd)
        return M + self.rotor, C, G

    def M(self, q):
        return self.dyn.M(q) + self.rotor

    def G(self, q):
        return self.dyn.G(q)


def reflected_rotor_inertia(motor: ParamSet = MOTOR) -> np.ndarray:
    """n² Jm per joint [kg·m²]."""
    return np.array([motor.si(g) ** 2 * motor.si("Jm") for g in GEAR_NAMES])


def make_controller(name: str, law: str, model, *, p: ParamSet = PHYSICAL, gains: ParamSet = GAINS,
                    traj: ref.Trajectory | None = None, drive=None, rotor_inertia=None):
    """The controller object and its initial errors (q̃0, q̃̇0) for case ``name`` / ``law``.

    ``drive``: where the torques go (default the ideal :class:`TorqueDrive` of ``model``).
    ``rotor_inertia``: (3,) reflected rotor inertias n² Jm [kg·m²] the model-based laws add to M
    (:class:`RotorAwareModel`); None: the link model alone (the source's)."""
    if name not in CONTROLLERS:
        raise ParameterError("--controller", name, "one of " + ", ".join(CONTROLLERS))
    if law not in LAWS:
        raise ParameterError("--law", law, "one of " + ", ".join(LAWS))
    if (name, law) not in _REF_LAW:         # the one table of the (controller, law) pairs that exist
        raise ParameterError("--law", law, f"'printed' with --controller {name} (only pd and ct have a textbook "
                             "variant; the others would run the printed law under the textbook label)")
    traj = traj or ref.Trajectory()
    dyn = ArmDynamics(dynamics_params(p))       # nominal model (nominal 30 kg payload unless p says otherwise)
    if rotor_inertia is not None:
        if name in ("adaptive", "robust"):
            raise ParameterError("rotor_inertia", "given", "None for the robust and adaptive cases (their models are "
                                 "the source's wrong model / the regressor)")
        dyn = RotorAwareModel(dyn, rotor_inertia)
    k = controller_gains(name, gains)
    if name == "pd":
        target = Q_STAR if law == "printed" else ref.Q_START
        return PDRegulator(model, dyn, target, **k, gravity_comp=(law == "textbook"), drive=drive), E0_CT
    if name == "ct":
        cls = PDPlus if law == "printed" else ComputedTorque
        return cls(model, dyn, traj, **k, drive=drive), E0_CT
    if name == "mct":
        return SlotineLi(model, dyn, traj, **k, drive=drive), E0_CT
    if name == "robust":
        return SlotineLi(model, ArmDynamics(wrong_params(p)), traj, **k, drive=drive), E0_ROBUST
    a0 = [WRONG_MODEL.si(n) for n in ADAPTIVE]      # start from the section-8.2.3 wrong model
    return AdaptiveSlotineLi(model, dyn, traj, **k, a0=a0, drive=drive), E0_CT


def run(controller: str = "mct", *, law: str = "printed", payload: float | None = None, cycles: int | None = None,
        p: ParamSet = PHYSICAL, timestep: float = 1e-3, record_every: int = 10, drive: str = "torque",
        motor: ParamSet = MOTOR, gear=None, integrator: str | None = None, rotor_model: bool = False,
        gains: ParamSet = GAINS) -> Run:
    """Simulate one case on the MuJoCo model.

    ``payload`` [kg] changes the *plant's* carton mass only; the controllers keep the nominal model of
    ``p`` (the adaptive one estimates it).  ``cycles`` 5-s cycles (default per controller).
    ``drive``: "torque" (ideal torque source, RK4) or "motor" (the seed-000 motor per joint through gear
    ``gear`` (default :data:`MOTOR`'s ratios), inner current loop, ±Vsat amplifier; implicitfast).  The
    controllers are the same objects in both cases; only the drive they write to differs.
    ``rotor_model``: the model-based laws add the reflected rotor inertias n² Jm to M (:class:`RotorAwareModel`).
    ``gains``: the controller gains (default section 8's, :data:`GAINS`).
    """
    check_drive(drive)
    if drive != "motor":            # the motor drive's settings would be dropped silently
        for name, given in (("gear", gear is not None), ("motor", motor is not MOTOR), ("rotor_model", rotor_model)):
            if given:
                raise ParameterError(name, "given", "only with drive='motor' (the torque drive has no motor)")
    motor = motor_with_gears(gear, motor)
    cycles = (DEFAULT_CYCLES.get(controller, 6) if cycles is None      # a fraction runs part of a cycle
              else check_finite_number("cycles", cycles, lo=0.0, lo_open=True, hi=40.0))
    plant_p = p if payload is None else p.replace(payload=payload)
    model = build(plant_p, timestep=timestep, drive=drive, motor=motor, integrator=integrator)
    data = mujoco.MjData(model)
    drv = make_drive(model, drive, motor)
    ctrl, (e0, ed0) = make_controller(controller, law, model, p=p, gains=gains, drive=drv,
                                      rotor_inertia=reflected_rotor_inertia(motor) if rotor_model else None)
    q_d0, qd_d0, _ = ctrl.desired(0.0)
    data.qpos[:3] = q_d0 + e0
    data.qvel[:3] = qd_d0 + ed0
    mujoco.mj_forward(model, data)
    des = {"q_des": Signal(lambda m, d: ctrl.desired(d.time)[0], "rad"),
           "qd_des": Signal(lambda m, d: ctrl.desired(d.time)[1], "rad/s")}
    sig = {"q": Signal(lambda m, d: d.qpos[:3].copy(), "rad"), "qd": Signal(lambda m, d: d.qvel[:3].copy(), "rad/s"),
           "tau": Signal(lambda m, d: np.array(ctrl.tau, float), "N·m"), **des}      # commanded, held over the last step
    if drive == "motor":
        n_kt = np.array([motor.si(g) for g in GEAR_NAMES]) * motor.si("Kt")
        sig["i"] = Signal(lambda m, d: drv.current(d), "A")
        sig["V"] = Signal(lambda m, d: drv.volts.copy(), "V")
        sig["saturated"] = Signal(lambda m, d: drv.saturated.astype(float), "-")
        sig["tau_joint"] = Signal(lambda m, d: drv.current(d) * n_kt, "N·m")
    if isinstance(ctrl, AdaptiveSlotineLi):
        sig["a_hat"] = Signal(lambda m, d: ctrl.a_hat.copy(), "kg, kg·m²")
    tr = simulate(model, data, ctrl, duration=5.0 * cycles, signals=sig, record_every=record_every, system=SYSTEM,
                  meta={"controller": controller, "law": law})
    tau = tr["tau"].copy()
    if len(tau) > 1:            # ctrl recorded at step k is the torque applied over the previous step
        tau[0] = tau[1]
    dsig = {k: tr[k] for k in ("i", "V", "saturated", "tau_joint") if k in tr.signals}
    if "V" in dsig and len(tau) > 1:
        dsig["V"][0], dsig["saturated"][0] = dsig["V"][1], dsig["saturated"][1]
    meta = {"payload_plant": plant_p.si("payload"), "payload_model": p.si("payload"), "cycles": cycles,
            "timestep": timestep, "e0": e0.tolist(), "ed0": ed0.tolist(), "drive": drive,
            "integrator": mujoco.mjtIntegrator(model.opt.integrator).name}
    if drive == "motor":
        meta["gear"] = [motor.si(g) for g in GEAR_NAMES]
        meta["rotor_model"] = bool(rotor_model)
    return Run(controller, law, tr.t, tr["q"], tr["qd"], tr["q_des"], tr["qd_des"], tau,
               tr.signals.get("a_hat"), meta, dsig)


_REF_LAW = {("pd", "printed"): "pd", ("pd", "textbook"): "pd_gc", ("ct", "printed"): "pdplus",
            ("ct", "textbook"): "ct", ("mct", "printed"): "slotine_li", ("robust", "printed"): "slotine_li",
            ("adaptive", "printed"): "adaptive"}


def reference_run(controller: str, law: str = "printed", *, plant: str = "derived", cycles: float | None = None,
                  timestep: float = 1e-3, record_every: int = 10, p: ParamSet = PHYSICAL) -> Run:
    """The same case integrated without MuJoCo (:func:`mjarm.reference.pickplace_control.integrate`).

    ``plant="derived"``: the sympy model (must equal the MuJoCo run to round-off: same RK4, same hold);
    ``plant="printed"``: the source's eqs. 57-60 as plant *and* as the controller's model (the wrong model
    of the robustness case substituted into them), i.e. the source's own equations.  The adaptive case
    has no printed-model variant (its printed regressor, eqs. 85-96, is incomplete: "similarly Y2, Y3, Y4").
    """
    from ..reference.pickplace_control import integrate
    from ..reference.pickplace_source import printed_mcg
    cycles = DEFAULT_CYCLES.get(controller, 6) if cycles is None else cycles
    if (controller, law) not in _REF_LAW:
        raise ParameterError("controller/law", f"{controller}/{law}", "a combination with a reference law")
    rlaw = _REF_LAW[(controller, law)]
    if plant == "derived":
        true = ArmDynamics(dynamics_params(p))
        plant_fn = true.mcg
        model_fn = ArmDynamics(wrong_params(p)).mcg if controller == "robust" else plant_fn
    elif plant == "printed":
        if controller == "adaptive":
            raise ParameterError("plant", plant, "'derived' for the adaptive case")
        plant_fn = printed_mcg({**dynamics_params(p), "a3": p.si("a3")})
        model_fn = printed_mcg({**wrong_params(p), "a3": p.si("a3")}) if controller == "robust" else plant_fn
    else:
        raise ParameterError("plant", plant, "'derived' or 'printed'")
    traj = ref.Trajectory()
    e0, ed0 = E0_ROBUST if controller == "robust" else E0_CT
    gains = controller_gains(controller, GAINS)
    if controller == "pd":
        q_star = Q_STAR if law == "printed" else ref.Q_START
        q0, qd0 = q_star + e0, ed0
        des = lambda t: (q_star, np.zeros(3), np.zeros(3))  # noqa: E731
    else:
        q_star = None
        d0 = traj(0.0)
        q0, qd0 = d0[0] + e0, d0[1] + ed0
        des = traj
    kw = {}
    if controller == "adaptive":
        kw = dict(regressor=ArmDynamics(dynamics_params(p)).regressor_fast, a0=[WRONG_MODEL.si(n) for n in ADAPTIVE])
    r = integrate(plant_fn, rlaw, traj=traj, q0=q0, qd0=qd0, duration=5.0 * cycles, h=timestep, gains=gains,
                  model=model_fn, q_star=q_star, record_every=record_every, **kw)
    dd = [des(t) for t in r["t"]]
    return Run(controller, law, r["t"], r["q"], r["qd"], np.array([d[0] for d in dd]), np.array([d[1] for d in dd]),
               r["tau"], r["a_hat"], {"payload_plant": p.si("payload"), "payload_model": p.si("payload"),
                                      "cycles": cycles, "timestep": timestep, "plant": plant,
                                      "e0": list(e0), "ed0": list(ed0)})


def metrics(rn: Run) -> dict:
    """Convergence times (bands :data:`BAND_POS`, :data:`BAND_VEL`), peak torques, last-cycle RMS errors.

    The "last cycle" is the last 5 s (all of a shorter run); the peak after 1 s is NaN for a run < 1 s.
    """
    last = rn.t >= rn.t[-1] - 5.0
    out = {"t_conv_pos_s": convergence_time(rn.t, rn.e, BAND_POS),
           "t_conv_vel_s": convergence_time(rn.t, rn.ed, BAND_VEL),
           "t_conv_pos_5cm_s": convergence_time(rn.t, rn.e, 0.05),
           "peak_torque_Nm": np.max(np.abs(rn.tau), axis=0).tolist(),
           "peak_torque_after_1s_Nm": (np.max(np.abs(rn.tau[rn.t >= 1.0]), axis=0) if rn.t[-1] >= 1.0 else
                                       np.full(rn.tau.shape[1], np.nan)).tolist(),   # NaN: the run is < 1 s
           "rms_pos_err_last_cycle_rad": np.sqrt(np.mean(rn.e[last] ** 2, axis=0)).tolist(),
           "max_pos_err_last_cycle_rad": np.max(np.abs(rn.e[last]), axis=0).tolist()}
    if rn.a_hat is not None:
        true = dynamics_params(PHYSICAL.replace(payload=rn.meta["payload_plant"]))   # the plant's link 3 + carton
        out["a_true"] = [true[n] for n in ADAPTIVE]
        out["a_final"] = rn.a_hat[-1].tolist()
        out["a_names"] = list(ADAPTIVE)
        out["a_conv_s"] = [convergence_time(rn.t, (rn.a_hat[:, k] - true[n])[:, None], 0.05 * abs(true[n]))
                           for k, n in enumerate(ADAPTIVE)]
    return out


UNITS = {"peak_current_A": "A", "peak_voltage_V": "V", "peak_voltage_last_cycle_V": "V",
         "rms_current_last_cycle_A": "A", "time_in_saturation_s": "s", "t_conv_pos_s": "s", "t_conv_vel_s": "s", "t_conv_pos_5cm_s": "s", "peak_torque_Nm": "N·m",
         "peak_torque_after_1s_Nm": "N·m", "rms_pos_err_last_cycle_rad": "rad", "max_pos_err_last_cycle_rad": "rad",
         "a_true": "kg, kg·m²", "a_final": "kg, kg·m²", "a_conv_s": "s"}


def excitation_gramian(rn: Run, p: ParamSet = PHYSICAL, *, lam: float | None = None) -> np.ndarray:
    """∫ YᵀY dt over the last cycle of an adaptive run (4×4): its small eigenvalues are the directions
    of â that the trajectory does not excite (persistence of excitation)."""
    lam = GAINS.si("lambda_ad") if lam is None else lam
    dyn = ArmDynamics(dynamics_params(p))
    traj = ref.Trajectory()
    sel = np.flatnonzero(rn.t >= rn.t[-1] - 5.0)
    W = np.zeros((4, 4))
    dt = rn.t[1] - rn.t[0]
    for i in sel:
        q_d, qd_d, qdd_d = traj(rn.t[i])
        e, ed = rn.q[i] - q_d, rn.qd[i] - qd_d
        _, Y = dyn.regressor_fast(rn.q[i], rn.qd[i], qd_d - lam * e, qdd_d - lam * ed)
        W += Y.T @ Y * dt
    return W


# ----------------------------------------------------------------------------------------------
# Plots and render
# ----------------------------------------------------------------------------------------------
def plot_run(rn: Run, out_dir: Path, stem: str, title: str) -> list[Path]:
    from ..plots import AXIS_COLORS, new_figure, save
    paths = []
    fig, axes = new_figure(2, 1, title=title, figsize=(7, 5.5), sharex=True)
    for j, n in enumerate(("θ", "α", "β")):
        axes[0, 0].plot(rn.t, rn.q[:, j], color=AXIS_COLORS[j], label=f"{n}")
        axes[0, 0].plot(rn.t, rn.q_des[:, j], "--", color=AXIS_COLORS[j], lw=0.9, label=f"{n}_des")
        axes[1, 0].plot(rn.t, rn.qd[:, j], color=AXIS_COLORS[j], label=f"{n}̇")
        axes[1, 0].plot(rn.t, rn.qd_des[:, j], "--", color=AXIS_COLORS[j], lw=0.9)
    axes[0, 0].set_ylabel("joint angle [rad]")
    axes[1, 0].set_ylabel("joint velocity [rad/s]")
    axes[1, 0].set_xlabel("t [s]")
    axes[0, 0].legend(ncol=3)
    paths.append(save(fig, out_dir / f"{stem}.png"))
    if rn.a_hat is not None:
        true = dynamics_params(PHYSICAL)
        fig, axes = new_figure(2, 2, title=title + ": parameter estimates", figsize=(7, 5))
        for k, n in enumerate(ADAPTIVE):
            ax = axes[k // 2, k % 2]
            ax.plot(rn.t, rn.a_hat[:, k], color=AXIS_COLORS[k], label=f"{n} estimate")
            ax.axhline(true[n], color="k", ls="--", lw=0.9, label="true")
            ax.set_xlabel("t [s]")
            ax.set_ylabel(n + (" [kg]" if n == "m3" else " [kg·m²]"))
            ax.legend()
        paths.append(save(fig, out_dir / f"{stem}_estimates.png"))
    return paths


def plot_trajectory(out_dir: Path, p: ParamSet = PHYSICAL) -> tuple[list[Path], dict]:
    """Joint trajectories (Fig.-less in the source: eqs. 61-63) and end-effector path with the obstacle."""
    from ..plots import AXIS_COLORS, new_figure, save
    traj = ref.Trajectory()
    t = np.linspace(0.0, ref.PERIOD, 2001)
    q, qd, _ = traj.sample(t)
    d1, a2, a3 = p.si("d1"), p.si("a2"), p.si("a3")
    xyz = ref.fk(q, d1, a2, a3)
    obst = _obstacle_centre()
    fig, axes = new_figure(1, 2, title="seed 001 section 7.2: 9th-degree trajectory (our 10-condition closure)",
                           figsize=(9, 3.8))
    for j, n in enumerate(("θ", "α", "β")):
        axes[0, 0].plot(t, q[:, j], color=AXIS_COLORS[j], label=n)
        axes[0, 0].plot(ref.TABLE4_T, ref.TABLE4_Q[:, j], "o", color=AXIS_COLORS[j], ms=4)
    axes[0, 0].set_xlabel("t [s]")
    axes[0, 0].set_ylabel("joint angle [rad] (dots: Tables 2-4)")
    axes[0, 0].legend()
    ax = axes[0, 1]
    ax.plot(xyz[:, 0], xyz[:, 1], color=AXIS_COLORS[0], label="gripper path (DH frame)")
    ax.plot(-ref.TABLE6_P[:, 0], -ref.TABLE6_P[:, 1], "o", color="k", ms=4, label="Table 6 turned by π")
    h = ref.OBSTACLE_SIZE / 2
    ax.fill([obst[0] - h, obst[0] + h, obst[0] + h, obst[0] - h], [obst[1] - h, obst[1] - h, obst[1] + h, obst[1] + h],
            color="#d62728", alpha=0.7, label="obstacle (0.2 m cube)")
    ax.set_aspect("equal")
    ax.set_xlabel("x0 [m]")
    ax.set_ylabel("y0 [m]")
    ax.legend(loc="upper right")
    p1 = save(fig, out_dir / "pickplace_trajectory.png")
    fig, axes = new_figure(1, 1, title="gripper height along the path and clearance over the obstacle", figsize=(7, 3.5))
    clear = ref.point_box_distance(xyz, obst, np.full(3, h))
    axes[0, 0].plot(t, xyz[:, 2], label="gripper z [m]")
    axes[0, 0].plot(t, clear, label="gripper-obstacle distance [m]")
    axes[0, 0].set_xlabel("t [s]")
    axes[0, 0].legend()
    p2 = save(fig, out_dir / "pickplace_height.png")
    return [p1, p2], {"min_gripper_obstacle_distance_m": float(clear.min())}


def _obstacle_centre() -> np.ndarray:
    """Obstacle centre in the DH frame: section 7.1's position turned by π about z0, resting on the floor."""
    c = ref.OBSTACLE_TABLE6_FRAME.copy()
    return np.array([-c[0], -c[1], c[2] + ref.OBSTACLE_SIZE / 2])


def carton_obstacle_clearance(p: ParamSet = PHYSICAL, n: int = 501) -> float:
    """Minimum distance [m] between the carton geom and the obstacle geom along one cycle (mj_geomDistance)."""
    model = build(p)
    data = mujoco.MjData(model)
    g1, g2 = model.geom("carton_geom").id, model.geom("obstacle").id
    traj = ref.Trajectory()
    best = math.inf
    for t in np.linspace(0, ref.PERIOD, n):
        data.qpos[:3] = traj(t)[0]
        mujoco.mj_kinematics(model, data)
        best = min(best, mujoco.mj_geomDistance(model, data, g1, g2, 10.0, None))
    return float(best)


def render_cycle(path, *, p: ParamSet = PHYSICAL, rn: Run | None = None, time_scale: float = 1.0) -> dict:
    """Render one pick-and-place cycle between the conveyors (desired trajectory unless a run is given)."""
    from ..render import render_states
    model = build(p)
    if rn is None:
        t = np.linspace(0, ref.PERIOD, 501)
        qpos = ref.Trajectory().sample(t)[0]
        label = "pick-and-place cycle (desired)"
    else:
        t, qpos, label = rn.t, rn.q, f"{rn.controller} ({rn.law})"
    return render_states(model, t, qpos, path, camera="overview", time_scale=time_scale, label=label)


# ----------------------------------------------------------------------------------------------
# Experiments
# ----------------------------------------------------------------------------------------------
def _res(name, title, reproduces):
    return ExperimentResult(experiment=f"{SYSTEM}.{name}", system=SYSTEM, title=title, reproduces=reproduces)


@experiment(SYSTEM, "kinematics", title="Forward/inverse kinematics and the 9th-degree trajectory",
            reproduces="Tables 1, 4, 5, 6; sections 4, 5, 7", source=SOURCE, quick=True, cost_s=4.0)
def exp_kinematics(ctx: ExperimentContext) -> ExperimentResult:
    t0 = time.time()
    res = _res("kinematics", "Forward/inverse kinematics and the 9th-degree trajectory", "Tables 4-6, sections 4-7")
    p = PHYSICAL
    d1, a2, a3 = p.si("d1"), p.si("a2"), p.si("a3")
    fit = ref.d1_from_table6(a2=a2, a3=a3)
    res.metrics["d1_least_squares_m"] = fit["d1"]
    fkq = ref.fk(ref.TABLE4_Q, d1, a2, a3)
    for i, t in enumerate(ref.TABLE4_T):
        for k, ax in enumerate("xyz"):
            sv = float(ref.TABLE6_P[i, k])
            res.add(Comparison(id=f"pickplace.fk.t{int(t)}.{ax}", source=SOURCE, figure_or_table="Table 6 (Table 4 angles)",
                               quantity=f"end-effector {ax} at t = {t:g} s", unit="m", source_value=sv,
                               value=float(fkq[i, k]), atol=5e-4,
                               errata="E001-01" if ax != "z" else None,
                               note="atol 5e-4 m: Table 6 prints 4 decimals (1.866: 3); x, y differ by the sign of "
                                    "the reach (Table 6 is the FK turned by π about z0)"))
    # IK: the chosen solution for the Table-6 point vs Table 4
    sol = ref.ik(ref.TABLE6_P[1], d1, a2, a3)
    res.metrics["ik_table6_t2_chosen_rad"] = sol.tolist()
    res.metrics["ik_table6_t2_all_rad"] = ref.ik_all(ref.TABLE6_P[1], d1, a2, a3).tolist()
    res.add(Comparison(id="pickplace.ik.t2.theta", source=SOURCE, figure_or_table="Table 4 vs IK of Table 6",
                       quantity="θ from IK of the Table-6 point at t = 2 s", unit="rad", source_value=math.pi / 2,
                       value=float(sol[0]), atol=1e-3, errata="E001-01",
                       note="chosen rule (gripper down, β ≥ 0) gives α, β of Table 4 and θ − π"))
    # trajectory conditions
    printed = ref.solve_conditions(ref.printed_conditions(boundary=False))
    full = ref.solve_conditions(ref.printed_conditions())
    swapped = ref.solve_conditions(ref.printed_conditions(swap_rows=True))
    ours = ref.solve_conditions(ref.closure_conditions())
    res.metrics["conditions"] = {
        "coefficients_per_joint": ours["n_coefficients"],
        "text_8_constraints": {"n": printed["n_conditions"], "rank": printed["rank"]},
        "with_start_end": {"n": full["n_conditions"], "rank": full["rank"], "lsq_residual_max": full["max_residual"]},
        "with_start_end_table5_rows_swapped": {"n": swapped["n_conditions"], "lsq_residual_max": swapped["max_residual"]},
        "ours": {"n": ours["n_conditions"], "rank": ours["rank"], "residual_max": ours["max_residual"]}}
    res.add(Comparison(id="pickplace.traj.n_conditions", source=SOURCE, figure_or_table="section 7.2",
                       quantity="constraints per joint for a 9th-degree polynomial", unit="-", source_value=8,
                       value=ours["n_coefficients"], atol=0, errata="E001-08",
                       note="a 9th-degree polynomial has 10 coefficients; the text's 8 leave 2 free, all 12 stated "
                            "conditions over-determine it"))
    traj = ref.Trajectory()
    ts = np.linspace(2, 3, 201)
    dev = np.max(np.abs(traj.sample(ts)[0] - ref.TABLE4_Q[1]), axis=0)
    res.metrics["stay_max_deviation_rad"] = dev.tolist()
    res.metrics["qd_at_t1_rad_s"] = traj(1.0)[1].tolist()
    res.add(Comparison(id="pickplace.traj.stay_velocity_t2", source=SOURCE, figure_or_table="Table 5 (t = 2 s)",
                       quantity="θ̇ at t = 2 s (the start of the 1-s stay)", unit="rad/s", source_value=1.0,
                       value=float(traj(2.0)[1][0]), atol=1e-6, errata="E001-07",
                       note="a stay needs zero velocity; Table 5's t = 1 and t = 2 rows look swapped"))
    clear = carton_obstacle_clearance(p)
    res.metrics["carton_obstacle_min_distance_m"] = clear
    if ctx.plots:
        paths, m = plot_trajectory(Path(ctx.out_dir))
        res.metrics.update(m)
        res.figure(paths[0], "Joint trajectories q_d(t) (eqs. 61-63, our closure) and the gripper path, top view, "
                             "with Table 6's points turned by π and the obstacle of section 7.1 (cf. Fig. 4)")
        res.figure(paths[1], "Gripper height and its distance to the obstacle over one cycle")
    if ctx.video:
        v = render_cycle(Path(ctx.out_dir) / "pickplace_cycle.mp4")
        res.videos.append({"path": v["path"], "poster": v.get("poster"), "caption": "one pick-and-place cycle (Fig. 1, 4)"})
    res.runtime_s = time.time() - t0
    return res


@experiment(SYSTEM, "dynamics", title="Lagrangian dynamics: sympy vs MuJoCo vs the printed M, C, G",
            reproduces="eqs. 53-60", source=SOURCE, cost_s=8.0)
def exp_dynamics(ctx: ExperimentContext) -> ExperimentResult:
    from ..reference.pickplace_source import printed_numeric
    t0 = time.time()
    res = _res("dynamics", "Lagrangian dynamics vs MuJoCo and vs eqs. 57-60", "eqs. 53-60")
    pars = dynamics_params()
    dyn = ArmDynamics(pars)
    model = build()
    data = mujoco.MjData(model)
    rng = np.random.default_rng(1)
    Mm = np.zeros((3, 3))
    eM = eb = 0.0
    for _ in range(1000):
        data.qpos[:3] = rng.uniform(-math.pi, math.pi, 3)
        data.qvel[:3] = rng.uniform(-3, 3, 3)
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, Mm)
        Mr = dyn.M(data.qpos)
        br = dyn.bias(data.qpos, data.qvel)
        eM = max(eM, float(np.max(np.abs(Mm - Mr)) / np.max(np.abs(Mr))))
        eb = max(eb, float(np.max(np.abs(data.qfrc_bias - br)) / max(1.0, np.max(np.abs(br)))))
    res.crossval["mj_fullM_vs_sympy"] = {"max_error": eM, "tolerance": 1e-9, "unit": "relative"}
    res.crossval["qfrc_bias_vs_sympy"] = {"max_error": eb, "tolerance": 1e-9, "unit": "relative (of max(1, |b|))"}
    # the printed matrices at the home pose, nominal parameters (source's own symbol values: a3 = 1)
    Mp, Cp, Gp = printed_numeric({**pars, "a3": PHYSICAL.si("a3")})
    q = ref.Q_START
    res.metrics["M_home_ours"] = dyn.M(q).tolist()
    res.metrics["M_home_printed"] = Mp(q).tolist()
    res.metrics["G_home_ours"] = dyn.G(q).tolist()
    res.metrics["G_home_printed"] = Gp(q).tolist()
    res.add(Comparison(id="pickplace.dyn.G2_home", source=SOURCE, figure_or_table="eq. 60",
                       quantity="G2 (shoulder gravity torque) at the pick pose", unit="N·m",
                       source_value=float(Gp(q)[1]), value=float(dyn.G(q)[1]), rtol=1e-9, errata="E001-05",
                       note="eq. 60 uses a2, a3 where the COM distances b, g belong"))
    res.add(Comparison(id="pickplace.dyn.M11_home", source=SOURCE, figure_or_table="eq. 57",
                       quantity="M11 at the pick pose", unit="kg·m²", source_value=float(Mp(q)[0, 0]),
                       value=float(dyn.M(q)[0, 0]), rtol=1e-9, errata="E001-03",
                       note="eq. 57 has (a2cα − g cαβ)²; the reach is a2cα + g cαβ"))
    res.add(Comparison(id="pickplace.dyn.M23", source=SOURCE, figure_or_table="eq. 57",
                       quantity="M23 at the pick pose", unit="kg·m²", source_value=float(Mp(q)[1, 2]),
                       value=float(dyn.M(q)[1, 2]), rtol=1e-9, errata="E001-04", note="eq. 57 omits Izz3"))
    res.runtime_s = time.time() - t0
    return res


_SOURCE_CONV = {"pd": ("Figs 6-7, section 8.1", 5.0, 5.0), "ct": ("Figs 8-9, section 8.2.1", 15.0, 5.0),
                "mct": ("Figs 10-11, section 8.2.2", 10.0, 5.0), "robust": ("Figs 12-13, section 8.2.3", 15.0, 15.0),
                "adaptive": ("Figs 14-16, section 8.3", 5.0, 5.0)}
_ERRATA_LAW = {"pd": "E001-09", "ct": "E001-10", "mct": "E001-11", "robust": "E001-11", "adaptive": "E001-12"}


def _controller_experiment(ctx, name: str, laws) -> ExperimentResult:
    t0 = time.time()
    fig, conv_pos, conv_vel = _SOURCE_CONV[name]
    res = _res(name, f"{name} controller on the MuJoCo model", fig)
    cycles = 3 if ctx.quick else None
    for law in laws:
        rn = run(name, law=law, cycles=cycles)
        m = metrics(rn)
        res.metrics[law] = m
        # cross-check: the same loop integrated without MuJoCo (first 2 s, same RK4 and hold)
        rr = reference_run(name, law, plant="derived", cycles=0.4, record_every=10)
        k = len(rr.t)
        res.crossval[f"{law}_mujoco_vs_reference_q"] = {
            "max_error": float(np.max(np.abs(rn.q[:k] - rr.q))), "tolerance": 1e-9, "unit": "rad"}
        mp = None
        if name != "adaptive" and not ctx.quick:
            # the source's own equations (eqs. 57-60) as plant and model; 4 ms steps (h·38.7 1/s = 0.15 for the
            # fastest closed-loop pole).  A last-exit time of a slowly decaying oscillation is sensitive to small
            # amplitude changes: mct gave 20.1 s with 2 ms steps, 18.7 s with 4 ms (a half-period shift)
            mp = metrics(reference_run(name, law, plant="printed", cycles=rn.meta["cycles"], timestep=4e-3,
                                       record_every=1))
            res.metrics[law]["printed_model"] = {k2: mp[k2] for k2 in ("t_conv_pos_s", "t_conv_vel_s", "t_conv_pos_5cm_s")}
        for key, sv, what in (("t_conv_pos_s", conv_pos, "position"), ("t_conv_vel_s", conv_vel, "velocity")):
            res.add(Comparison(id=f"pickplace.{name}.{law}.{key}", source=SOURCE, figure_or_table=fig,
                               quantity=f"convergence time of {what} ({law} law; band {BAND_POS:g} rad or rad/s)",
                               unit="s", source_value=sv, value=m[key], rtol=0.3, errata=_ERRATA_LAW[name],
                               value_text_params=None if mp is None else mp[key],
                               note="rtol 0.3: the source says 'about' and reads its figures by eye; "
                                    "value_text_params: the same law on the source's printed M, C, G (eqs. 57-60)"))
        if ctx.plots:
            for pth in plot_run(rn, Path(ctx.out_dir), f"pickplace_{name}_{law}", f"seed 001 {fig}: {name}, {law} law"):
                res.figure(pth, f"{name} ({law} law) on the MuJoCo model; cf. seed 001 {fig}")
        if name == "adaptive":
            W = excitation_gramian(rn)
            ev, vec = np.linalg.eigh(W)
            res.metrics[law]["excitation_eigenvalues"] = ev.tolist()
            res.metrics[law]["least_excited_direction"] = dict(zip(ADAPTIVE, vec[:, 0].tolist()))
            true = dynamics_params()
            for k, n in enumerate(ADAPTIVE):
                res.add(Comparison(id=f"pickplace.adaptive.{n}_final", source=SOURCE, figure_or_table="Fig. 16",
                                   quantity=f"final estimate of {n}", unit="kg" if n == "m3" else "kg·m²",
                                   source_value=true[n], value=m["a_final"][k], rtol=0.05, errata="E001-12",
                                   note="source: m3, Iyy3, Izz3 converge, Ixx3 does not; rtol 0.05 = 'converged'"))
        # the report renders the system's key move once (pickplace.kinematics: one pick-and-place cycle);
        # each controller's run can be rendered with `mjarm run pickplace --controller NAME --video FILE`
    res.runtime_s = time.time() - t0
    return res


@experiment(SYSTEM, "regulation", title="PD regulation (Kp 40, Kd 30)", reproduces="Figs 6-7", source=SOURCE, cost_s=4)
def exp_pd(ctx):
    return _controller_experiment(ctx, "pd", ("printed", "textbook"))


@experiment(SYSTEM, "computed_torque", title="Computed torque (Kp 50, Kd 40): eq. 71 as printed and textbook",
            reproduces="Figs 8-9", source=SOURCE, cost_s=8)
def exp_ct(ctx):
    return _controller_experiment(ctx, "ct", ("printed", "textbook"))


@experiment(SYSTEM, "modified_computed_torque", title="Modified computed torque (λ 30, Kd 20)",
            reproduces="Figs 10-11", source=SOURCE, cost_s=4)
def exp_mct(ctx):
    return _controller_experiment(ctx, "mct", ("printed",))


@experiment(SYSTEM, "robustness", title="Modified computed torque with the wrong model (m3 180 kg)",
            reproduces="Figs 12-13", source=SOURCE, cost_s=4)
def exp_robust(ctx):
    return _controller_experiment(ctx, "robust", ("printed",))


@experiment(SYSTEM, "adaptive", title="Adaptive control (Slotine-Li integral law)", reproduces="Figs 14-16",
            source=SOURCE, cost_s=8)
def exp_adaptive(ctx):
    return _controller_experiment(ctx, "adaptive", ("printed",))


# ----------------------------------------------------------------------------------------------
# The seed-000 motor as the drive (issue 7's option): gear design, motor vs ideal torque source
# ----------------------------------------------------------------------------------------------
def nominal_cycle_demand(p: ParamSet = PHYSICAL, n_samples: int = 5001):
    """(t, τ, q̇, q̈) along the desired cycle: τ = M q̈_d + C q̇_d + G of the link model (eq. 56, corrected)."""
    dyn = ArmDynamics(dynamics_params(p))
    t = np.linspace(0.0, ref.PERIOD, n_samples)
    q, qd, qdd = ref.Trajectory().sample(t)
    tau = np.array([dyn.M(a) @ c + dyn.bias(a, b) for a, b, c in zip(q, qd, qdd)])
    return t, tau, qd, qdd


def gear_design(p: ParamSet = PHYSICAL, motor: ParamSet = MOTOR, ns=None) -> dict:
    """The gear-ratio derivation of E001-14: per joint the simple bounds (stall torque, no-load speed), the
    exact feasible interval (peak |V| ≤ Vsat along the cycle, rotor inertia and loss included), the ratio of
    least peak voltage; and the interval one common ratio would have to lie in."""
    ns = np.arange(20.0, 3001.0, 1.0) if ns is None else np.asarray(ns, float)
    _, tau, qd, qdd = nominal_cycle_demand(p)
    out = {"stall_torque_motor_Nm": None, "no_load_speed_motor_rad_s": None, "joints": {}}
    feas = []
    for j, (name, m) in enumerate(zip(JOINTS, motor_constants(motor))):
        d = refm.ratio_design(m, tau[:, j], qd[:, j], qdd[:, j], ns)
        out["stall_torque_motor_Nm"], out["no_load_speed_motor_rad_s"] = m.stall_torque, m.no_load_speed
        vp = d.pop("v_peak")
        feas.append(vp <= m.Vsat)
        out["joints"][name] = {**d, "peak_torque_Nm": float(np.max(np.abs(tau[:, j]))),
                               "peak_speed_rad_s": float(np.max(np.abs(qd[:, j]))),
                               "peak_accel_rad_s2": float(np.max(np.abs(qdd[:, j]))),
                               "n_chosen": m.n, "v_peak_chosen": float(np.max(np.abs(
                                   refm.required_voltage(m, tau[:, j], qd[:, j], qdd[:, j]))))}
    common = ns[np.all(feas, axis=0)]
    out["common_ratio_feasible"] = (float(common.min()), float(common.max())) if common.size else None
    return out


def saturation_time(rn: Run) -> list[float]:
    """Time [s] each amplifier spent at ±Vsat (samples × record interval; recorded every step if record_every=1)."""
    dt = float(rn.t[1] - rn.t[0])
    return (np.sum(rn.drive_signals["saturated"][1:] > 0.5, axis=0) * dt).tolist()


def motor_metrics(rn: Run) -> dict:
    m = metrics(rn)
    ds = rn.drive_signals
    last = rn.t >= rn.t[-1] - 5.0
    m.update({"peak_current_A": np.max(np.abs(ds["i"]), axis=0).tolist(),
              "peak_voltage_V": np.max(np.abs(ds["V"]), axis=0).tolist(),
              "peak_voltage_last_cycle_V": np.max(np.abs(ds["V"][last]), axis=0).tolist(),
              "rms_current_last_cycle_A": np.sqrt(np.mean(ds["i"][last] ** 2, axis=0)).tolist(),
              "time_in_saturation_s": saturation_time(rn)})
    return m


def plot_motor(runs: dict, out_dir: Path, motor: ParamSet = MOTOR) -> list[Path]:
    from ..plots import AXIS_COLORS, new_figure, save
    fig, axes = new_figure(3, 1, title="computed torque (textbook, Kp 50, Kd 40) through the seed-000 motor vs an "
                                       "ideal torque source", figsize=(7.5, 8), sharex=True)
    styles = {"torque": "-", "motor": "--", "motor_rotor_model": ":"}
    for key, rn in runs.items():
        for j, n in enumerate(("θ", "α", "β")):
            axes[0, 0].semilogy(rn.t, np.abs(rn.e[:, j]) + 1e-9, styles[key], color=AXIS_COLORS[j], lw=0.9,
                                label=f"{n} {key}")
    axes[0, 0].set_ylabel("|q − q_d| [rad]")
    axes[0, 0].legend(ncol=3, fontsize=7)
    rn = runs["motor"]
    vs = motor.si("Vsat")
    for j, n in enumerate(("θ", "α", "β")):
        axes[1, 0].plot(rn.t, rn.drive_signals["i"][:, j], color=AXIS_COLORS[j], lw=0.9, label=f"i {n}")
        axes[2, 0].plot(rn.t, rn.drive_signals["V"][:, j], color=AXIS_COLORS[j], lw=0.9, label=f"V {n}")
    for sgn in (-1, 1):
        axes[2, 0].axhline(sgn * vs, color="k", ls="--", lw=0.8)
    axes[1, 0].set_ylabel("armature current [A]")
    axes[2, 0].set_ylabel("terminal voltage [V] (±Vsat dashed)")
    axes[2, 0].set_xlabel("t [s]")
    axes[1, 0].legend(ncol=3)
    return [save(fig, out_dir / "pickplace_motor_drive.png")]


_MOTOR_CASES = (("ct", "textbook"), ("ct", "printed"), ("mct", "printed"))


@experiment(SYSTEM, "motor_drive", title="The seed-000 motor + gearbox + ±150 V amplifier as the drive, vs an ideal "
            "torque source", reproduces="issue 7 drive option (no source figure)", source=SOURCE, cost_s=30)
def exp_motor_drive(ctx: ExperimentContext) -> ExperimentResult:
    """Gear design (E001-14) and the pick-and-place cycle under computed torque (both laws) and Slotine-Li through
    the geared motor, compared with the ideal torque source on the same integrator and step."""
    t0 = time.time()
    res = _res("motor_drive", "seed-000 motor drive vs ideal torque source", "issue 7 (drive option)")
    design = gear_design()
    res.metrics["gear_design"] = design
    rot = reflected_rotor_inertia()
    dyn = ArmDynamics(dynamics_params())
    Ms = np.array([np.diag(dyn.M(q)) for q in ref.Trajectory().sample(np.linspace(0, ref.PERIOD, 501))[0]])
    res.metrics["reflected_rotor_inertia_kgm2"] = dict(zip(JOINTS, rot.tolist()))
    res.metrics["link_inertia_diag_pick_pose_kgm2"] = dict(zip(JOINTS, np.diag(dyn.M(ref.Q_START)).tolist()))
    res.metrics["link_inertia_diag_range_cycle_kgm2"] = {n: [float(Ms[:, j].min()), float(Ms[:, j].max())]
                                                         for j, n in enumerate(JOINTS)}
    res.metrics["rotor_to_link_inertia_pick_pose"] = dict(zip(JOINTS, (rot / np.diag(dyn.M(ref.Q_START))).tolist()))
    cycles = 2 if ctx.quick else 4
    integ, h = MOTOR_INTEGRATOR, 1e-3
    note_src = ("source_value here is mjarm's ideal torque source (the source's drive) on the same integrator "
                f"({integ}, h = 1 ms), not a published number; the source has no motor")
    runs_ct = {}
    for ctrl, law in _MOTOR_CASES:
        key = f"{ctrl}_{law}"
        rt = run(ctrl, law=law, cycles=cycles, integrator=integ, timestep=h, record_every=1)
        rm = run(ctrl, law=law, cycles=cycles, drive="motor", timestep=h, record_every=1)
        mt, mm = metrics(rt), motor_metrics(rm)
        res.metrics[key] = {"torque": mt, "motor": mm}
        if (ctrl, law) == ("ct", "textbook"):
            rr = run(ctrl, law=law, cycles=cycles, drive="motor", timestep=h, record_every=1, rotor_model=True)
            mr = motor_metrics(rr)
            res.metrics[key]["motor_rotor_model"] = mr
            runs_ct = {"torque": rt, "motor": rm, "motor_rotor_model": rr}
            # with n² Jm in the model, computed torque linearises the geared arm again: the last-cycle error is
            # the torque source's (same integrator) to within the integrator's own error, O(h)
            for j, n in enumerate(JOINTS):
                res.add(Comparison(id=f"pickplace.motor.ct_textbook_rotor_model.{n}.max_err_last_cycle", source=SOURCE,
                                   figure_or_table="issue 7 drive option", unit="rad",
                                   quantity=f"last-cycle max |q̃| of {n}, motor drive, model with n² Jm",
                                   source_value=mt["max_pos_err_last_cycle_rad"][j],
                                   value=mr["max_pos_err_last_cycle_rad"][j], atol=1e-3,
                                   note=note_src + "; atol 1e-3 rad: the first-order integrator error of either run "
                                                   "(torque source, implicitfast 1 ms: 7e-4 rad)"))
            # the design equation (required_voltage along the nominal cycle) against the measured last-cycle peak
            for j, n in enumerate(JOINTS):
                res.add(Comparison(id=f"pickplace.motor.{n}.peak_voltage_last_cycle", source=SOURCE,
                                   figure_or_table="E001-14 design equation", unit="V",
                                   quantity=f"peak |V| of the {n} amplifier over the last cycle (CT with n² Jm)",
                                   source_value=design["joints"][n]["v_peak_chosen"],
                                   value=mr["peak_voltage_last_cycle_V"][j], rtol=0.02,
                                   note="source_value: the design prediction V = R/Kt (τ/n + n Jm q̈ + n Bm q̇) + Ke n q̇ "
                                        "on the desired cycle; rtol 0.02: residual tracking error and L di/dt"))
        for j, n in enumerate(JOINTS):
            res.add(Comparison(id=f"pickplace.motor.{key}.{n}.max_err_last_cycle", source=SOURCE,
                               figure_or_table="issue 7 drive option", unit="rad",
                               quantity=f"last-cycle max |q̃| of {n}, motor drive ({ctrl}, {law} law, link model only)",
                               source_value=mt["max_pos_err_last_cycle_rad"][j], value=mm["max_pos_err_last_cycle_rad"][j],
                               atol=1e-3, errata="E001-14",
                               note=note_src + "; the controller does not know the reflected rotor inertia n² Jm"))
        res.add(Comparison(id=f"pickplace.motor.{key}.time_in_saturation", source=SOURCE,
                           figure_or_table="issue 7 drive option", unit="s", kind="at_most",
                           quantity=f"longest time any amplifier spends at ±Vsat ({ctrl}, {law} law)", source_value=0.0,
                           value=float(max(mm["time_in_saturation_s"])), atol=0.0, errata="E001-14",
                           note="the gear design keeps the nominal cycle below Vsat; the initial-error transient may not"))
    # cross-checks: the h/2 run (first order), and one joint free against the exact ZOH reference
    rh = run("ct", law="textbook", cycles=1, drive="motor", timestep=h / 2, record_every=2)
    r1 = runs_ct["motor"]
    k = min(len(rh.t), int(round(5.0 / h)) + 1)
    res.crossval["motor_ct_textbook_h_vs_h/2_q"] = {"max_error": float(np.max(np.abs(r1.q[:k] - rh.q[:k]))),
                                                    "tolerance": 5e-3, "unit": "rad (first 5 s; first order in h)"}
    sj = single_joint_check(1e-3)
    res.crossval["single_joint_mujoco_vs_exact_zoh_q"] = {"max_error": sj["err_q"], "tolerance": 2e-3, "unit": "rad"}
    res.crossval["single_joint_mujoco_vs_exact_zoh_i"] = {"max_error": sj["err_i_rel"], "tolerance": 5e-3,
                                                          "unit": "of peak current"}
    res.notes.append(
        "Inner loop: i* = (τ/n + Bm n q̇)/Kt, V = clip(R (i* − a i)/(1 − a) + Ke n q̇, ±Vsat), a = exp(−hR/L) "
        "(deadbeat for the exact step solution of seed 000 eq. 3.1 with V, ω held); the rotor inertia n² Jm is not "
        "compensated unless the controller's model includes it (run(..., rotor_model=True)).")
    if ctx.plots:
        for pth in plot_motor(runs_ct, Path(ctx.out_dir)):
            res.figure(pth, "Computed torque (textbook) on the pick-and-place cycle: tracking error with the ideal torque "
                            "source, the geared seed-000 motor, and the motor with n² Jm in the controller's model; "
                            "motor currents and amplifier voltages (no source figure: the source has no motor)")
    res.runtime_s = time.time() - t0
    return res


def single_joint_check(h: float = 1e-3, *, duration: float = 1.0, q23=(2.0, 1.0), kp: float = 5000.0,
                       kd: float = 1500.0, target: float = 1.0, q0: float = 0.0, qd0: float = 0.0, i0: float = 0.0,
                       motor: ParamSet = MOTOR) -> dict:
    """θ free, α and β locked (armature 1e12 kg·m², gravity off), a PD step through the motor drive: MuJoCo
    against :func:`mjarm.reference.pickplace_motor.simulate_single_joint` (exact zero-order hold) with the link
    inertia M11 of the independent sympy model.  Kp 5000 N·m/rad saturates the amplifier at the start."""
    spec = build_spec(PHYSICAL, scene=False, drive="motor", motor=motor)
    spec.option.gravity = [0.0, 0.0, 0.0]
    spec.option.timestep = h
    spec.option.integrator = integrator_by_name(MOTOR_INTEGRATOR)
    for j in ("alpha", "beta"):
        spec.joint(j).armature = 1e12
    model = compile_spec(spec)
    data = mujoco.MjData(model)
    drv = make_drive(model, "motor", motor)
    data.qpos[:3] = [q0, *q23]
    data.qvel[0] = qd0
    data.act[drv.act_adr[0]] = i0 * drv.motor.scale[0]
    mujoco.mj_forward(model, data)
    steps = int(round(duration / h))
    got = np.empty((steps + 1, 3))
    tau = np.zeros(3)
    guard = StateGuard(SYSTEM, model, data)
    for k in range(steps + 1):
        guard(k * h, max(k - 1, 0) * h)
        got[k] = data.qpos[0], data.qvel[0], data.act[drv.act_adr[0]] * drv.motor.inv_scale[0]
        if k == steps:
            break
        tau[0] = kp * (target - data.qpos[0]) - kd * data.qvel[0]
        drv.apply(data, tau)
        mujoco.mj_step(model, data)
    J = ArmDynamics(dynamics_params()).M(np.array([q0, *q23]))[0, 0]
    r = refm.simulate_single_joint(motor_constants(motor)[0], J, h=h, steps=steps, q0=q0, qd0=qd0, i0=i0,
                                   controller=lambda t, q, qd: kp * (target - q) - kd * qd)
    return {"t": r["t"], "mujoco": got, "reference": r, "err_q": float(np.max(np.abs(got[:, 0] - r["q"]))),
            "err_i_rel": float(np.max(np.abs(got[:, 2] - r["i"])) / np.max(np.abs(r["i"]))),
            "err_i_stall": float(np.max(np.abs(got[:, 2] - r["i"])) / (motor.si("Vsat") / motor.si("R"))),
            "t_saturated_s": float(np.sum(np.abs(r["V"][:-1]) >= motor.si("Vsat")) * h),
            "locked_drift_rad": float(np.max(np.abs(data.qpos[1:3] - np.asarray(q23))))}


# ----------------------------------------------------------------------------------------------
# CLI
# ----------------------------------------------------------------------------------------------
def add_run_arguments(parser) -> None:
    parser.add_argument("--controller", default="mct", help="pd | ct | mct | robust | adaptive (section 8; default mct)")
    parser.add_argument("--law", default="printed",
                        help="printed (the law as the source prints it) | textbook (pd: + gravity compensation at the "
                             "pick pose; ct: computed torque); mct/robust/adaptive have one law")
    parser.add_argument("--payload", default=None, help="carton mass of the plant [kg] (default 30, section 3)")
    parser.add_argument("--cycles", default=None, help="number of 5-s pick-and-place cycles (1-40)")
    parser.add_argument("--drive", default="torque",
                        help="torque (ideal torque source, the source's) | motor (seed-000 Table 1 motor per joint through "
                             "a gearbox, inner current loop, ±150 V amplifier; E001-14)")
    parser.add_argument("--gear", default=None, metavar="N[,N,N]",
                        help="gear ratio(s) for --drive motor: one for all joints or θ,α,β (default 210,671,425, E001-14)")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="override a parameter of the plant and the controllers' model, a gain or a motor constant "
                             "(source units; see mjarm params pickplace), e.g. --set Kp_pd=60; repeatable, each NAME once")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--plots", default=None, metavar="DIR", help="write position/velocity (and estimate) plots")
    parser.add_argument("--video", default=None, metavar="FILE", help="render the run to an mp4 (OSMesa)")


def run_cli(args) -> dict:
    ctrl = str(args.controller)
    if ctrl not in CONTROLLERS:
        raise ParameterError("--controller", ctrl, "one of " + ", ".join(CONTROLLERS))
    law = str(getattr(args, "law", "printed"))
    if law not in LAWS:
        raise ParameterError("--law", law, "one of " + ", ".join(LAWS))
    payload = None if args.payload is None else check_finite_number("--payload", args.payload, lo=0.0, hi=500.0)
    cycles = None
    if args.cycles is not None:
        c = check_finite_number("--cycles", args.cycles, lo=1, hi=40)
        if c != int(c):
            raise ParameterError("--cycles", args.cycles, "an integer in [1, 40]")
        cycles = int(c)
    drive = check_drive(str(getattr(args, "drive", "torque")), "--drive")
    gear = getattr(args, "gear", None)
    if gear is not None:
        if drive != "motor":
            raise ParameterError("--gear", gear, "only with --drive motor")
        gear = [x.strip() for x in str(gear).split(",")]
        if len(gear) not in (1, 3):
            raise ParameterError("--gear", args.gear, "one ratio or three comma-separated (θ,α,β), each in (0, 1e4]")
        gear = [check_finite_number(f"--gear {n}", x, lo=0.0, hi=1e4, lo_open=True) for n, x in zip(GEAR_NAMES, gear)]
    sets = parse_assignments(getattr(args, "set", None))
    for name, value in sets.items():
        if name in GAINS and name not in gains_used(ctrl):
            users = [c for c in CONTROLLERS if name in gains_used(c)]
            raise ParameterError(name, value, f"one of {', '.join(gains_used(ctrl))} with --controller {ctrl} "
                                 f"({name} is a gain of {', '.join(users)})")
    p, gains, motor = assign_to_sets(sets, PHYSICAL, GAINS, MOTOR)
    if drive != "motor":
        refuse_overrides(motor, MOTOR, tuple(MOTOR), "the motor drive's constants: add --drive motor")
    rn = run(ctrl, law=law, payload=payload, cycles=cycles, drive=drive, gear=gear, p=p, gains=gains, motor=motor)
    mot = motor_with_gears(gear, motor)
    out = {"system": SYSTEM,
           "params": {"controller": ctrl, "law": law, "drive": drive, "integrator": rn.meta["integrator"],
                      "payload_plant_kg": rn.meta["payload_plant"],
                      "payload_model_kg": rn.meta["payload_model"], "cycles": rn.meta["cycles"],
                      "timestep_s": rn.meta["timestep"], "initial_error_rad": rn.meta["e0"],
                      "initial_velocity_error_rad_s": rn.meta["ed0"], **p.as_dict(), **gains.as_dict(),
                      **({"motor": mot.as_dict()} if drive == "motor" else {})},
           "metrics": motor_metrics(rn) if drive == "motor" else metrics(rn), "units": UNITS}
    if args.plots:
        out["plots"] = [str(x) for x in plot_run(rn, Path(args.plots), f"pickplace_{ctrl}_{law}", f"{ctrl} ({law})")]
    if args.video:
        out["video"] = render_cycle(args.video, rn=rn)
    return out


def _t(x) -> str:
    return "not reached" if x is None or not math.isfinite(x) else f"{x:.2f} s"


def summarize(out: dict) -> str:
    m, p = out["metrics"], out["params"]
    f = lambda xs: ", ".join(f"{x:.1f}" for x in xs)  # noqa: E731
    s = (f"pick-and-place arm (seed 001), controller {p['controller']} ({p['law']} law), drive {p.get('drive', 'torque')}, "
         f"payload {p['payload_plant_kg']:g} kg "
         f"(model {p['payload_model_kg']:g} kg), {p['cycles']} cycles\n"
         f"  convergence time (|error| <= {BAND_POS:g} rad / {BAND_VEL:g} rad/s from then on): position "
         f"{_t(m['t_conv_pos_s'])}, velocity {_t(m['t_conv_vel_s'])}\n"
         f"  peak torque [N·m]: {f(m['peak_torque_Nm'])}; last-cycle max error [rad]: "
         f"{', '.join(f'{x:.2e}' for x in m['max_pos_err_last_cycle_rad'])}")
    if "peak_current_A" in m:
        s += (f"\n  motor: gear {', '.join(f'{x:g}' for x in (p['motor'][g] for g in GEAR_NAMES))}; peak current [A] "
              f"{f(m['peak_current_A'])}; peak voltage [V] {f(m['peak_voltage_V'])}; time at ±Vsat [s] "
              f"{', '.join(f'{x:.3f}' for x in m['time_in_saturation_s'])}")
    if "a_final" in m:
        s += "\n  estimates (final / true): " + ", ".join(
            f"{n} {a:.2f}/{t:.2f}" for n, a, t in zip(m["a_names"], m["a_final"], m["a_true"]))
    return s


def bench_cases():
    """``mjarm bench``: the modified computed torque and the adaptive law (torque drive) in MuJoCo vs the
    numpy RK4 of the same law on the sympy model (``reference_run``), part of a 5-s cycle."""
    cases = []
    for controller, what in (("mct", "modified computed torque (Slotine-Li)"), ("adaptive", "adaptive Slotine-Li")):
        cases.append(BenchCase(
            system=SYSTEM, name=controller, duration_s=1.0, model=lambda: build(PHYSICAL, timestep=1e-3),
            run_what=f"{what}, ideal torque drive, RK4 at 1 ms (run)",
            run=lambda T, c=controller: run(c, cycles=T / 5.0),
            reference_what="the same law on the sympy model, numpy RK4 at 1 ms (reference_run)",
            reference=lambda T, c=controller: reference_run(c, cycles=T / 5.0)))
    return cases


register_system(System(name=SYSTEM, title="3-DOF pick-and-place arm (seed 001)", source=SOURCE,
                       add_run_arguments=add_run_arguments, run=run_cli, summarize=summarize, bench=bench_cases))
