"""Seed 004: the differential-drive AGV "Agilino" — geared DC-equivalent motors, friction, velocity loop.

Source: seed 004 (OCR of an Italian master's thesis, English text, chs. 6-7: friction model eq 6.9,
simplified planar model eqs 7.1-7.16, motor eqs 7.17-7.19, requirements 7.20-7.28, controllers
7.29-7.30, Tables 7.2-7.3).  The garbled equations are rebuilt in :mod:`mjarm.reference.agv`;
readings we had to choose are in ``docs/errata/agv.md`` (ids E004-NN).

Model (``models/agv/``): one chassis body (the thesis' single block, M and J) on a free joint, two
driven wheels on hinges at +-b1, two frictionless skids (condim 1) as the passive support; each wheel
driven by a native ``<dcmotor>`` through gear n = 25 with armature J_M + J_GB and the viscous part of
eq 6.9 as actuator damping (both motor side, reflected by n^2); the Coulomb part of eq 6.9 is the
wheel joint's ``frictionloss`` = n * 0.207 N m (the same torque seen at the motor shaft).

Equation of motion of one wheel (motor side, straight motion, xm = ym = 0)::

    Jt phi_m'' + beta phi_m' + tau_c sign(phi_m') + tau_d/n = Km Ia,   La Ia' = Va - Ra Ia - Kw phi_m'
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import time
from pathlib import Path

import mujoco
import numpy as np

from .. import plots
from ..actuators import DCMotorDrive
from ..controllers.curve_following import JointEncoders
from ..errors import ParameterError, check_finite_number
from ..models import compile_spec, load_spec
from ..bench import BenchCase
from ..params import P, ParamSet, refuse_overrides
from ..reference import agv as ref
from ..registry import ExperimentContext, System, experiment, register_system
from ..results import Comparison, ExperimentResult
from ..sim import Signal, StateGuard, simulate

SRC = "seed 004"
SYSTEM = "agv"
WHEELS = ("wheel_left", "wheel_right")
MOTORS = ("motor_left", "motor_right")
G = 9.81

# ----------------------------------------------------------------------------------------------------
# Parameters
# ----------------------------------------------------------------------------------------------------
_PARAMS = [
    P("M", 57.9, "kg", 1, "kg", f"{SRC}, §7.1 (single-block model)", lo_open=True),
    P("J", 3.78, "kg m^2", 1, "kg m^2", f"{SRC}, §7.1", "vertical (yaw) inertia about the mass centre (eq 7.1)", lo_open=True),
    P("R", 0.1, "m", 1, "m", f"{SRC}, eq 7.4 text", lo=0, lo_open=True),
    P("n", 25, "-", 1, "-", f"{SRC}, §7.1 after eq 7.14", lo=1),
    P("Jb_printed", 0.3, "kg m^2", 1, "kg m^2", f"{SRC}, eq 7.13 text", "printed rounded; b1 = 0.25 gives 0.29595"),
    P("Jc_printed", -6.45e-3, "kg m^2", 1, "kg m^2", f"{SRC}, eq 7.14 text", "exact for b1 = 0.25 m", lo=None),
    P("Jb0_printed", 4.8e-4, "kg m^2", 1, "kg m^2", f"{SRC}, eq 7.15 text", "= 0.3/25^2"),
    P("JGB", 1.387e-4, "kg m^2", 1, "kg m^2", f"{SRC}, eq 7.16 text", "gearbox inertia, motor side", lo_open=True),
    P("JM", 1.89e-4, "kg m^2", 1, "kg m^2", f"{SRC}, eq 7.16 text", "motor rotor inertia", lo_open=True),
    P("Jt_printed", 8.077e-4, "kg m^2", 1, "kg m^2", f"{SRC}, eq 7.16 text", "= 4.8e-4 + JGB + JM"),
    P("Kw", 0.095, "V s/rad", 1, "V s/rad", f"{SRC}, eq 7.22", "speed constant (back-emf)", lo_open=True),
    P("Km", 0.095, "N m/A", 1, "N m/A", f"{SRC}, §7.4 (Simulink model text)",
      "not printed as a number: 'the total torque is obtained multiplying the motor speed constant for the "
      "current' -> Km = Kw in SI (E004-05)", lo_open=True),
    P("tau_mec", 4.0, "ms", 1e-3, "s", f"{SRC}, eq 7.19 text", lo=0, lo_open=True),
    P("tau_arm", 2.73, "ms", 1e-3, "s", f"{SRC}, eq 7.19 text", lo=0, lo_open=True),
    P("beta_L", 0.0029, "N m s/rad", 1, "N m s/rad", f"{SRC}, eq 6.9 (tau_a1tot)", "left transmission, motor side"),
    P("beta_R", 0.0032, "N m s/rad", 1, "N m s/rad", f"{SRC}, eq 6.9 (tau_a2tot)", "right transmission, motor side"),
    P("tau_c", 0.207, "N m", 1, "N m", f"{SRC}, eq 6.9", "Coulomb part, both sides, motor side"),
    P("Ts", 50, "ms", 1e-3, "s", f"{SRC}, §7.3", lo=0, lo_open=True),
    P("N_samples", 10, "-", 1, "-", f"{SRC}, §7.3", lo=1, integer=True),
    P("Kcw", 23.75, "V/rad", 1, "V/rad", f"{SRC}, eqs 7.22, 7.29", lo_open=True),
    P("R0", 250, "rad/s^2", 1, "rad/s^2", f"{SRC}, §7.3 / eq 7.22", "printed -250 (a braking ramp)"),
    P("ebar", 1.0, "rad/s", 1, "rad/s", f"{SRC}, §7.3", lo=0, lo_open=True),
    P("overshoot", 1.0, "%", 1e-2, "-", f"{SRC}, eq 7.23", lo=0, lo_open=True, hi=100),
    P("tr_req", 0.2, "s", 1, "s", f"{SRC}, eq 7.23", lo=0, lo_open=True),
    P("ts_req", 0.5, "s", 1, "s", f"{SRC}, eq 7.23", lo=0, lo_open=True),
    P("v_lap", 0.3, "m/s", 1, "m/s", f"{SRC}, §6 (lap, Fig 6.4)", lo=0, lo_open=True, hi=2.0),
    P("acc_start", 1.0, "m/s^2", 1, "m/s^2", f"{SRC}, §7.4 (straight start)", lo=0, lo_open=True, hi=5.0),
    P("v_start", 0.5, "m/s", 1, "m/s", f"{SRC}, §7.4 (straight start)", lo=0, lo_open=True, hi=2.0),
    # ours, not the source's: the MuJoCo wheel bodies and the towed trolley
    P("m_wheel", 0.2, "kg", 1, "kg", "mjarm (not in source)", "wheel body mass, subtracted from the chassis", lo_open=True),
    P("I_wheel", 1e-4, "kg m^2", 1, "kg m^2", "mjarm (not in source)",
      "wheel spin inertia, neglected by the thesis (eq 7.4); 1.6e-7 kg m^2 at the motor (0.02 % of Jt)",
      lo=0, lo_open=True),
    P("m_trolley", 40.0, "kg", 1, "kg", "mjarm (beyond the excerpt, §7.1 'pull libraries and tracks')"),
    P("x_trolley", -0.45, "m", 1, "m", "mjarm (beyond the excerpt)", "trolley mass position, body frame", lo=-1.0, hi=1.0),
    P("y_trolley", 0.12, "m", 1, "m", "mjarm (beyond the excerpt)", "lateral offset of the load", lo=-0.5, hi=0.5),
]
PUBLISHED = ParamSet("published", _PARAMS, description="seed 004 as printed (chs. 6-7)")
#: one set: the excerpt has no program listing, so "as-run" = "published" (the readings that differ,
#: e.g. the network numbers of eq 7.30, are options of the functions, not parameter values)
PARAM_SETS = {"published": PUBLISHED}


def derived(ps: ParamSet = PUBLISHED) -> dict:
    """Numbers that follow from the printed ones (SI): b1, Jb, Jc, Jt, Ra, La (eqs 7.13-7.19).

    b1 is solved from Jc (printed to three digits) — Jb is printed rounded to one digit (E004-01).
    Ra and La come from eq 7.19 with the thesis' own Jt (8.077e-4), so that tau_mec = 4 ms is the
    thesis' value; the MuJoCo model then carries the exact inertia (E004-02).
    """
    M, J, R, n = ps.si("M"), ps.si("J"), ps.si("R"), ps.si("n")
    b1 = ref.half_track_from_Jc(ps.si("Jc_printed"), M, J, R)
    b1_from_Jb = ref.half_track_from_Jb(ps.si("Jb_printed"), M, J, R)
    Jb, Jc = ref.Jb_Jc(M, J, R, b1)
    Jmg = ps.si("JGB") + ps.si("JM")
    Jt_exact = Jb / n**2 + Jmg
    Jt_rounded = ps.si("Jb_printed") / n**2 + Jmg
    Ra, La = ref.motor_electrical(ps.si("Jt_printed"), ps.si("Kw"), ps.si("Km"), ps.si("tau_mec"), ps.si("tau_arm"))
    I_w = ps.si("I_wheel")
    # motor-side inertia per wheel for the two symmetric motions of the MuJoCo model
    J_straight = ((Jb + Jc) + I_w) / n**2 + Jmg        # phi_L = phi_R: Mphi row sum
    J_turn = ((Jb - Jc) + I_w) / n**2 + Jmg            # phi_L = -phi_R
    return {"b1": b1, "b1_from_Jb": b1_from_Jb, "Jb": Jb, "Jc": Jc, "Jb0": Jb / n**2, "Jmg": Jmg,
            "Jt_exact": Jt_exact, "Jt_rounded": Jt_rounded, "Ra": Ra, "La": La,
            "J_straight": J_straight, "J_turn": J_turn}


def trolley_inertia(ps: ParamSet = PUBLISHED, *, with_trolley: bool = True) -> dict:
    """Whole-system M, J (about the joint mass centre) and mass-centre offset (xm, ym) (eq 7.1)."""
    M, J = ps.si("M"), ps.si("J")
    if not with_trolley:
        return {"M": M, "J": J, "xm": 0.0, "ym": 0.0}
    mt, xt, yt = ps.si("m_trolley"), ps.si("x_trolley"), ps.si("y_trolley")
    It = _trolley_box_Izz(mt)
    Mtot = M + mt
    xm, ym = mt * xt / Mtot, mt * yt / Mtot
    Jtot = J + M * (xm**2 + ym**2) + It + mt * ((xt - xm) ** 2 + (yt - ym) ** 2)
    return {"M": Mtot, "J": Jtot, "xm": xm, "ym": ym}


def _trolley_box_Izz(mt):
    # the trolley load as a uniform 0.3 m x 0.3 m box: Izz = m (a^2 + b^2) / 12
    return mt * (0.3**2 + 0.3**2) / 12


# ----------------------------------------------------------------------------------------------------
# Model
# ----------------------------------------------------------------------------------------------------


def build_spec(ps: ParamSet = PUBLISHED, *, friction: bool = True, trolley: bool = False,
               timestep: float | None = None) -> mujoco.MjSpec:
    """The scene spec with every physical number set from ``ps`` (MjSpec edits, no templates).

    Args:
        friction: eq 6.9 on (viscous as dcmotor damping, Coulomb as joint frictionloss) or off.
        trolley: add the towed load rigidly at (x_trolley, y_trolley) with its own frictionless skid.
    """
    d = derived(ps)
    spec = load_spec(SYSTEM)
    n = ps.si("n")
    mw, Iw = ps.si("m_wheel"), ps.si("I_wheel")
    ch = spec.body("chassis")
    ch.mass = ps.si("M") - 2 * mw
    # chassis yaw inertia about the logic centre so that the whole (chassis + wheels at +-b1) has J
    izz = ps.si("J") - 2 * (mw * d["b1"] ** 2 + Iw)
    ch.inertia = [2.0, 2.5, izz]
    for side, sgn in (("left", 1.0), ("right", -1.0)):
        wb = spec.body(f"wheel_{side}")
        wb.pos = [0.0, sgn * d["b1"], 0.0]
        wb.mass = mw
        wb.inertia = [Iw, Iw, Iw]
        j = spec.joint(f"wheel_{side}")
        j.frictionloss = n * ps.si("tau_c") if friction else 0.0
        a = spec.actuator(f"motor_{side}")
        K = math.sqrt(ps.si("Km") * ps.si("Kw"))
        a.set_to_dcmotor(motorconst=[K, K], resistance=d["Ra"], inductance=[d["La"], 0.0])
        a.gear[0] = n
        a.armature = d["Jmg"]
        beta = ps.si("beta_L" if side == "left" else "beta_R") if friction else 0.0
        a.damping = [beta, 0.0, 0.0]
    if trolley:
        mt = ps.si("m_trolley")
        tb = ch.add_body(name="trolley", pos=[ps.si("x_trolley"), ps.si("y_trolley"), 0.0])
        tb.mass = mt
        tb.ipos = [0.0, 0.0, 0.0]      # mass centre at the body origin (the default copies pos)
        It = _trolley_box_Izz(mt)
        tb.inertia = [It, It, It]
        tb.explicitinertial = True
        tb.add_geom(name="trolley_skid", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.03, 0, 0],
                    pos=[0, 0, -0.07], condim=1, priority=1, solref=[0.004, 1], density=0, group=3)
        tb.add_geom(name="trolley_visual", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.15, 0.15, 0.1],
                    pos=[0, 0, 0.05], contype=0, conaffinity=0, density=0, group=2, rgba=[0.3, 0.5, 0.8, 1])
    if timestep is not None:
        spec.option.timestep = timestep
    return spec


def build_model(ps: ParamSet = PUBLISHED, **kw) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """Compiled model and data at the ``home`` keyframe (settled on its contacts for 0.3 s)."""
    model = compile_spec(build_spec(ps, **kw))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    # settle vertically on the soft contacts before t = 0 (then restart the clock)
    guard = StateGuard(SYSTEM + " (settling on the contacts)", model, data)
    for _ in range(int(0.3 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    guard(0.3, 0.0)
    data.qvel[:] = 0.0
    data.act[:] = 0.0
    data.time = 0.0
    mujoco.mj_forward(model, data)
    return model, data


def wheel_velocity_map(model, data) -> np.ndarray:
    """G, shape (nv, 2): qvel = G phi' under rolling without slip at the current pose.

    The free joint's velocity is (world linear velocity of the body origin, body-frame angular
    velocity); the chassis origin sits on the logic centre.
    """
    R_ = float(model.geom("wheel_left_collision").size[0])
    b1 = float(model.body("wheel_left").pos[1])
    quat = data.qpos[3:7]
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, quat)
    fwd = mat.reshape(3, 3)[:, 0]
    Gm = np.zeros((model.nv, 2))
    # v = R (pL + pR)/2 along the heading, w = R (pR - pL)/(2 b1) about z
    Gm[0:3, 0] = fwd * R_ / 2
    Gm[0:3, 1] = fwd * R_ / 2
    Gm[5, 0] = -R_ / (2 * b1)
    Gm[5, 1] = R_ / (2 * b1)
    Gm[model.joint("wheel_left").dofadr[0], 0] = 1.0
    Gm[model.joint("wheel_right").dofadr[0], 1] = 1.0
    return Gm


def reduced_mass_matrix(model, data) -> np.ndarray:
    """G^T M G [kg m^2], shape (2, 2): MuJoCo's inertia seen from the two wheel speeds."""
    Mfull = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, Mfull)
    Gm = wheel_velocity_map(model, data)
    return Gm.T @ Mfull @ Gm


# ----------------------------------------------------------------------------------------------------
# Controllers (one per physics step, mjarm.sim signature)
# ----------------------------------------------------------------------------------------------------


class SpeedLoop:
    """Decentralized motor-speed loop: Va = C(z) (r - phi_m'), one identical SISO controller per motor.

    The controller is the cascade of first-order sections of
    :func:`mjarm.reference.agv.controller_sections` (Kcw/s, then the networks), each discretized at
    ``period`` with ``method``.  ``period`` equal to the physics step is the "continuous" loop;
    ``period = Ts`` the sampled one: the speed is sampled at t_k = k Ts and the voltage held until
    t_k+1 (zero-order hold); ``delay=1`` applies u_k one sample later (computation delay).

    Args:
        which: 1 or 2 (eqs 7.29, 7.30).
        reference: ``reference(t) -> (2,)`` motor-speed references [rad/s] (left, right).
    """

    def __init__(self, which: int, *, period: float, method: str = "tustin", delay: int = 0,
                 reference=None, Kcw: float = 23.75, reading: str = "corner"):
        if which not in (1, 2, "1", "2"):
            raise ParameterError("which", which, "1 or 2 (eq 7.29 or 7.30)")
        if method not in ref.DISCRETIZATIONS:
            raise ParameterError("method", method, "one of " + ", ".join(ref.DISCRETIZATIONS))
        if isinstance(delay, bool) or delay not in (0, 1):      # before int(): 0.5 is not 0
            raise ParameterError("delay", delay, "0 or 1 samples")
        secs = ref.controller_sections(which, Kcw=Kcw, reading=reading)
        self.coef = np.array([ref.first_order_coeffs(ref.discretize(c, period, method)) for c in secs])
        self.period, self.delay = period, int(delay)
        self.reference = reference

    def reset(self, model, data):
        self.drive = DCMotorDrive(model, MOTORS)
        enc = JointEncoders(model, MOTORS)
        self.dl, self.dr = (int(k) for k in enc.dadr)
        self.gl, self.gr = (float(g) for g in enc.gear)
        self.cl, self.cr = (int(model.actuator(mo).id) for mo in MOTORS)
        self.every = max(1, int(round(self.period / model.opt.timestep)))
        if abs(self.every * model.opt.timestep - self.period) > 1e-9 * self.period:
            raise ParameterError("period", self.period, f"a multiple of the physics step {model.opt.timestep}")
        self.reset_filter()

    def reset_filter(self) -> None:
        """Zero the controller's state (each section's previous input and output, the held sample)."""
        # one mutable row per section: b0, b1, a1, then the previous input and output of each motor
        # (u_l, u_r, y_l, y_r), updated in place so a sample allocates no containers
        self._rows = [[float(b0), float(b1), float(a1), 0.0, 0.0, 0.0, 0.0] for b0, b1, a1 in self.coef]
        self._pending = [0.0, 0.0]          # the volts held back one sample (delay=1)
        self._u = [0.0, 0.0]                # this sample's volts (left, right)
        self.k = 0

    def _sample(self, err_left: float, err_right: float) -> list:
        """One sample of C(z) into ``self._u``: each section y_k = b0 x_k + b1 x_k-1 − a1 y_k-1 (the
        first-order sections of :func:`mjarm.reference.agv.first_order_coeffs`), both motors at once."""
        xl, xr = err_left, err_right
        for row in self._rows:
            b0, b1, a1 = row[0], row[1], row[2]
            yl = b0 * xl + b1 * row[3] - a1 * row[5]
            yr = b0 * xr + b1 * row[4] - a1 * row[6]
            row[3], row[4], row[5], row[6] = xl, xr, yl, yr
            xl, xr = yl, yr
        u, pend = self._u, self._pending
        if self.delay:
            u[0], u[1], pend[0], pend[1] = pend[0], pend[1], xl, xr
        else:
            u[0], u[1] = xl, xr
        return u

    def update(self, err_left: float, err_right: float) -> tuple[float, float]:
        """One sample of C(z) on the motor-speed errors r - phi_m' [rad/s] -> armature volts (left, right)
        (with ``delay=1`` the volts computed one sample earlier)."""
        u = self._sample(err_left, err_right)
        return u[0], u[1]

    def __call__(self, model, data):
        # plain floats, state updated in place: this runs every physics step in the continuous loop
        if self.k % self.every == 0:
            rl, rr = self.reference(data.time)
            qv = data.qvel
            u = self._sample(rl - self.gl * qv[self.dl], rr - self.gr * qv[self.dr])
            data.ctrl[self.cl] = u[0]
            data.ctrl[self.cr] = u[1]
        self.k += 1


class CentralizedController:
    """Inverse dynamics of the whole planar model (eqs 7.1-7.11 with xm, ym) + PI speed + current loop.

    Motor-torque demand (motor side, per wheel)::

        tau_m* = [ (Mphi + n^2 Jmg I)(phi_ref'' + Kv e + Ki int e) + tau_n(phi') ] / n + tau_f(phi_m')

    with e = phi_ref' - phi' (wheel speeds) and tau_f from eq 6.9; then the current reference
    Ia* = tau_m*/Km is imposed by a proportional current loop on the measured current with back-emf
    and resistive feed-forward: Va = Ra Ia* + Kw phi_m' + Kpi (Ia* - Ia) (the thesis notes that a
    centralized scheme needs the current loop, §7.2).
    """

    def __init__(self, ps: ParamSet, *, reference, inertia: dict, kv: float = 30.0, ki: float = 200.0,
                 w_current: float = 1500.0, friction_ff: bool = True):
        self.ps, self.reference, self.inertia = ps, reference, inertia
        self.kv, self.ki, self.w_current, self.friction_ff = kv, ki, w_current, friction_ff

    def reset(self, model, data):
        d = derived(self.ps)
        ps, I = self.ps, self.inertia
        self.n = n = ps.si("n")
        self.R, self.b1 = ps.si("R"), d["b1"]
        self.M, self.xm, self.ym = I["M"], I["xm"], I["ym"]
        # the inertia matrix in wheel coordinates is constant (eqs 7.6-7.8): precompute it with the
        # motor + gearbox (and wheel) inertias on the diagonal
        Mphi, _ = ref.wheel_dynamics(np.zeros(2), M=I["M"], J=I["J"], R=self.R, b1=self.b1, xm=self.xm, ym=self.ym)
        Mt = Mphi + (n**2 * d["Jmg"] + ps.si("I_wheel")) * np.eye(2)
        self.m00, self.m01, self.m10, self.m11 = (float(x) for x in Mt.ravel())
        enc = JointEncoders(model, MOTORS)
        self.dl, self.dr = (int(k) for k in enc.dadr)
        self.cl, self.cr = (int(model.actuator(mo).id) for mo in MOTORS)
        self.al, self.ar = (int(model.actuator_actadr[model.actuator(mo).id]) for mo in MOTORS)
        self.int_l = self.int_r = 0.0
        self.h = model.opt.timestep
        self.kpi = d["La"] * self.w_current
        self.Ra, self.Kw, self.Km = d["Ra"], ps.si("Kw"), ps.si("Km")
        self.bl, self.br, self.tc = ps.si("beta_L"), ps.si("beta_R"), ps.si("tau_c")
        if abs(ps.si("Km") - ps.si("Kw")) > 0:
            raise ParameterError("Km", ps.v("Km"), "equal to Kw (the dcmotor current is the activation unscaled)")

    def __call__(self, model, data):
        # plain floats: runs every physics step
        n, R, b1 = self.n, self.R, self.b1
        qv = data.qvel
        pl, pr = qv[self.dl], qv[self.dr]                 # wheel speeds
        (rl, rr), (al, ar) = self.reference(data.time)   # motor-side references
        el, er = rl / n - pl, rr / n - pr
        self.int_l += el * self.h
        self.int_r += er * self.h
        ul = al / n + self.kv * el + self.ki * self.int_l
        ur = ar / n + self.kv * er + self.ki * self.int_r
        # velocity-product torques tau_n (eq 7.7 with xm, ym): only the xm terms survive
        v = R * (pr + pl) / 2
        w = R * (pr - pl) / (2 * b1)
        A_b = -self.M * self.xm * w * w
        B_b = self.xm * self.M * w * v
        tnl = R / 2 * (A_b - B_b / b1)
        tnr = R / 2 * (A_b + B_b / b1)
        tml = (self.m00 * ul + self.m01 * ur + tnl) / n
        tmr = (self.m10 * ul + self.m11 * ur + tnr) / n
        wl, wr = n * pl, n * pr
        if self.friction_ff:
            tml += self.bl * wl + self.tc * math.tanh(wl / 0.5)
            tmr += self.br * wr + self.tc * math.tanh(wr / 0.5)
        il, ir = tml / self.Km, tmr / self.Km
        data.ctrl[self.cl] = self.Ra * il + self.Kw * wl + self.kpi * (il - data.act[self.al])
        data.ctrl[self.cr] = self.Ra * ir + self.Kw * wr + self.kpi * (ir - data.act[self.ar])


# ----------------------------------------------------------------------------------------------------
# Analytic side (python-control)
# ----------------------------------------------------------------------------------------------------
TABLE_72 = {"overshoot": 51.7, "tr": 0.009, "ts": 0.122, "Sp": 8.54, "Tp": 6.86, "wc": 181, "GM": 7.8, "PM": 27.5}
TABLE_73 = {"overshoot": 0.02, "tr": 0.511, "ts": 0.237, "Sp": 0.71, "Tp": 0.0018, "wc": 15.6, "GM": 31.9, "PM": 83.9}
UNITS = {"overshoot": "%", "tr": "s", "ts": "s", "Sp": "dB", "Tp": "dB", "wc": "rad/s", "GM": "dB", "PM": "deg"}
# half a unit of the last printed digit: the rounding tolerance of a printed number
HALF_ULP = {"72": {"overshoot": 0.05, "tr": 0.0005, "ts": 0.0005, "Sp": 0.005, "Tp": 0.005, "wc": 0.5, "GM": 0.05, "PM": 0.05},
            "73": {"overshoot": 0.005, "tr": 0.0005, "ts": 0.0005, "Sp": 0.005, "Tp": 0.00005, "wc": 0.05, "GM": 0.05, "PM": 0.05}}


def plant_tf(ps: ParamSet = PUBLISHED, form: str = "printed"):
    """Eq 7.18 with the printed tau_mec, tau_arm (form 'printed' or 'factored')."""
    return ref.plant(ps.si("Kw"), ps.si("tau_mec"), ps.si("tau_arm"), form=form)


def table_row(ps: ParamSet, which: int, *, plant_form_freq="factored", plant_form_time="printed",
              reading="corner", t_end: float | None = None) -> dict:
    """One Table 7.2/7.3 column recomputed: frequency figures on one plant form, step figures on another."""
    C = ref.controller(which, Kcw=ps.si("Kcw"), reading=reading)
    lm = ref.loop_metrics(C * plant_tf(ps, plant_form_freq))
    t_end = t_end or (0.5 if which == 1 else 2.0)     # > 4 settling times of each loop
    # 10 us grid: 1/20 of the last printed digit of tr, ts (1 ms)
    t, y = ref.closed_loop_step(C * plant_tf(ps, plant_form_time), t_end=t_end, n=int(round(t_end / 1e-5)) + 1)
    sm = ref.step_metrics(t, y)
    return {"overshoot": sm.overshoot_pct, "tr": sm.tr_0_100, "ts": sm.ts_2pct, "Sp": lm.sp_db, "Tp": lm.tp_db,
            "wc": lm.wc, "GM": lm.gm_db, "PM": lm.pm_deg, "tr_10_90": sm.tr_10_90, "tr_5_95": sm.tr_5_95,
            "ts_5pct": sm.ts_5pct}


def _fig(ctx: ExperimentContext, res: ExperimentResult, fig, name: str, caption: str):
    if ctx.plots:
        p = plots.save(fig, Path(ctx.out_dir) / f"agv_{name}.png")
        res.figure(p, caption)
    else:
        import matplotlib.pyplot as plt
        plt.close(fig)


def _cmp(res, id_, fig, quantity, unit, sv, v, *, rtol=None, atol=None, errata=None, note="", vt=None):
    return res.add(Comparison(id=f"agv.{id_}", source=SRC, figure_or_table=fig, quantity=quantity, unit=unit,
                              source_value=sv, value=None if v is None else float(v), value_text_params=vt,
                              rtol=rtol, atol=atol, errata=errata if errata else None, note=note))


def _rounding_band(ps: ParamSet, which: int, reading: str = "corner") -> dict:
    """Min/max of each table entry over the rounding box of the printed inputs.

    tau_mec printed '4 ms' read as 4.0 +- 0.05 ms, tau_arm 2.73 +- 0.005 ms, Kw 0.095 +- 0.0005 V s/rad
    (Kcw = 23.75 is printed exactly).  The 8 corners of the box and its centre: every entry is smooth
    and monotone in each input over so small a box (0.1-1 % of each), so the corners bound it.
    """
    lo, hi = {}, {}
    tm, ta, kw = ps.si("tau_mec"), ps.si("tau_arm"), ps.si("Kw")
    pts = [(0.0, 0.0, 0.0)] + [(a, b, c) for a in (-0.05e-3, 0.05e-3) for b in (-0.005e-3, 0.005e-3)
                               for c in (-0.0005, 0.0005)]
    for dtm, dta, dkw in pts:
        if True:
            if True:
                q = ps.replace(tau_mec=(tm + dtm) * 1e3, tau_arm=(ta + dta) * 1e3, Kw=kw + dkw)
                row = table_row(q, which, reading=reading)
                for k, v in row.items():
                    lo[k] = min(lo.get(k, v), v)
                    hi[k] = max(hi.get(k, v), v)
    return {k: (lo[k], hi[k]) for k in lo}


def _nichols_axes(ax, Ls: dict, *, Tp_db: float, Sp_db: float, title: str):
    """Nichols plot of loops ``{label: L}`` with the |T| = Tp and |S| = Sp loci (eq 7.26)."""
    w = np.logspace(-3, 4, 4000)
    for i, (lab, L) in enumerate(Ls.items()):
        Lw = np.squeeze(L(1j * w))
        ph = np.degrees(np.unwrap(np.angle(Lw)))
        ph = ph - 360 * np.round((ph[len(ph) // 2] + 180) / 360) if ph[len(ph) // 2] > 0 else ph
        ax.plot(ph, 20 * np.log10(np.abs(Lw)), label=lab, color=plots.AXIS_COLORS[i])
    P_, G_ = np.meshgrid(np.linspace(-360, 0, 361), np.linspace(-40, 40, 401))
    Lg = 10 ** (G_ / 20) * np.exp(1j * np.radians(P_))
    T = 20 * np.log10(np.abs(Lg / (1 + Lg)))
    Sv = 20 * np.log10(np.abs(1 / (1 + Lg)))
    ax.contour(P_, G_, T, levels=[Tp_db], colors=[plots.COLORS["reference"]], linestyles="--")
    ax.contour(P_, G_, Sv, levels=[Sp_db], colors=[plots.COLORS["command"]], linestyles=":")
    ax.plot([], [], "--", color=plots.COLORS["reference"], label=f"|T| = Tp = {Tp_db:.2f} dB (eq 7.26)")
    ax.plot([], [], ":", color=plots.COLORS["command"], label=f"|S| = Sp = {Sp_db:.2f} dB (eq 7.26)")
    ax.plot([-180], [0], "k+", ms=10)
    ax.set_xlim(-270, -60)
    ax.set_ylim(-40, 40)
    ax.set_xlabel("phase of L(jw) [deg]")
    ax.set_ylabel("|L(jw)| [dB]")
    ax.set_title(title)
    ax.legend(loc="upper left")


@experiment(SYSTEM, "design", title="Requirements, Tables 7.2-7.3 recomputed, which plant and network reading",
            reproduces="eqs 7.13-7.19, 7.22, 7.25-7.28; Tables 7.2, 7.3; Figs 7.4a, 7.5", source=SRC,
            quick=True, cost_s=8.0)
def exp_design(ctx: ExperimentContext) -> ExperimentResult:
    t0 = time.perf_counter()
    ps = PUBLISHED
    res = ExperimentResult(f"{SYSTEM}.design", SYSTEM, "Design numbers of ch. 7 recomputed",
                           "eqs 7.13-7.28, Tables 7.2-7.3, Figs 7.4-7.5")
    d = derived(ps)
    # --- parameters (eqs 7.13-7.16) -----------------------------------------------------------------
    _cmp(res, "Jb", "eq 7.13 text", "main inertia JbL = JbR (b1 = 0.25 m from eq 7.14)", "kg m^2", 0.3, d["Jb"],
         atol=0.05, note="printed to one digit; b1 from Jc gives 0.29595 (E004-01)", errata="E004-01")
    _cmp(res, "Jc", "eq 7.14 text", "coupling inertia JcLR = JcRL", "kg m^2", -6.45e-3, d["Jc"], atol=5e-6,
         note="b1 solved from this value: 0.25 m exactly")
    Jc_from_Jb = ref.Jb_Jc(ps.si("M"), ps.si("J"), ps.si("R"), d["b1_from_Jb"])[1]
    _cmp(res, "Jc_from_Jb", "eqs 7.13-7.14", "JcLR with b1 solved from the printed Jb = 0.3 (b1 = 0.2467 m)",
         "kg m^2", -6.45e-3, Jc_from_Jb, atol=5e-6, errata="E004-01",
         note="inconsistent with the printed Jc: Jb is the rounded value; b1 = 0.25 m (from Jc) gives both")
    res.metrics["b1"] = {"from_Jc": d["b1"], "from_Jb": d["b1_from_Jb"],
                         "from_Jb_rounding_interval": [ref.half_track_from_Jb(0.35, ps.si("M"), ps.si("J"), ps.si("R")),
                                                       ref.half_track_from_Jb(0.25, ps.si("M"), ps.si("J"), ps.si("R"))]}
    _cmp(res, "Jb0", "eq 7.15 text", "motor-side main inertia Jb/n^2", "kg m^2", 4.8e-4, d["Jb0"], atol=5e-6,
         errata="E004-01", note="0.3/625 = 4.8e-4 exactly; the exact Jb gives 4.735e-4")
    _cmp(res, "Jt", "eq 7.16 text", "total motor-side inertia Jt", "kg m^2", 8.077e-4, d["Jt_rounded"], atol=5e-8,
         vt=d["Jt_exact"], note="value: with the printed Jb0; value_text_params: exact b1 = 0.25 (8.012e-4)")
    # eq 7.19 is used backwards (Ra, La from the printed tau_mec, tau_arm, Km = Kw; E004-05): a comparison of
    # tau_mec recomputed from that Ra could not fail, so the derived values are recorded, not compared
    res.metrics["electrical_from_eq_7_19"] = {
        "Ra_ohm": d["Ra"], "La_H": d["La"], "from": "tau_mec 4 ms, tau_arm 2.73 ms, Jt 8.077e-4 kg m^2, Km = Kw",
        "errata": "E004-05"}
    # --- requirements (eqs 7.22, 7.25-7.28) -------------------------------------------------------
    rq = ref.requirements(overshoot=ps.si("overshoot"), tr=ps.si("tr_req"), ts=ps.si("ts_req"),
                          R0=ps.si("R0"), ebar=ps.si("ebar"), Kw=ps.si("Kw"))
    db = lambda x: 20 * math.log10(x)
    for key, sv, v, tol, unit, fig in [
        ("Kcw_min", 23.75, rq["Kcw_min"], 0.005, "V/rad", "eq 7.22"),
        ("zeta", 0.82, rq["zeta"], 0.01, "-", "eq 7.25"),
        ("wnr", 22.56, rq["wnr"], 0.005, "rad/s", "eq 7.25"),
        ("wns", 9.47, rq["wns"], 0.005, "rad/s", "eq 7.25"),
        ("wn", 22.56, rq["wn"], 0.005, "rad/s", "eq 7.25"),
        ("Tp", 1.074, rq["Tp_formula"], 0.0005, "-", "eq 7.26"),
        ("Tp_dB", 0.62, db(rq["Tp_formula"]), 0.005, "dB", "eq 7.26"),
        ("Sp", 1.2117, rq["Sp"], 0.00005, "-", "eq 7.26"),
        ("Sp_dB", 1.668, db(rq["Sp"]), 0.0005, "dB", "eq 7.26"),
        ("wc_min", 12.9, rq["wc"], 0.05, "rad/s", "eq 7.26"),
        ("GMS", 5.72, rq["GMS"], 0.005, "-", "eq 7.27"),
        ("GMS_dB", 15.15, db(rq["GMS"]), 0.005, "dB", "eq 7.27"),
        ("PMS", 48.74, rq["PMS"], 0.005, "deg", "eq 7.27"),
        ("GMT", 1.93, rq["GMT"], 0.005, "-", "eq 7.27"),
        ("GMT_dB", 5.72, db(rq["GMT"]), 0.005, "dB", "eq 7.27"),
        ("PMT", 55.49, rq["PMT"], 0.005, "deg", "eq 7.27"),
        ("GM_req_dB", 15.15, db(rq["GM"]), 0.005, "dB", "eq 7.28"),
        ("PM_req", 55.49, rq["PM"], 0.005, "deg", "eq 7.28"),
        ("ws", 125.7, rq["ws"], 0.05, "rad/s", "§7.3"),
    ]:
        note = "half a unit of the last printed digit"
        err = None
        if key.startswith("Tp"):
            note += ("; the printed formula is the resonance peak only for zeta < 0.707: with zeta = 0.826 "
                     "the prototype has no peak (Tp = 1 = 0 dB) (E004-06)")
            err = "E004-06"
        _cmp(res, f"req.{key}", fig, f"requirement {key}", unit, sv, v, atol=tol, note=note, errata=err)
    res.metrics["requirements"] = rq
    res.metrics["Sp_prototype_numeric"] = ref.sp_of_prototype(rq["zeta"])
    # --- Tables 7.2-7.3 ---------------------------------------------------------------------------
    variants = {}
    for which in (1, 2):
        for pf in ("printed", "factored"):
            for rd in (("printed", "inverted", "corner") if which == 2 else ("corner",)):
                variants[f"C{which}/{pf}/{rd}"] = table_row(ps, which, plant_form_freq=pf, plant_form_time=pf,
                                                            reading=rd)
    res.metrics["table_variants"] = variants
    bands = {1: _rounding_band(ps, 1), 2: _rounding_band(ps, 2)} if not ctx.quick else {}
    for which, table, tab in ((1, TABLE_72, "72"), (2, TABLE_73, "73")):
        row = table_row(ps, which)
        for k, sv in table.items():
            band = bands.get(which, {}).get(k)
            note = ("frequency figures: factored plant (1+tau_mec s)(1+tau_arm s); step figures: printed plant "
                    "eq 7.18; tr = 0->100 % (first reach of the final value), ts = last exit from the 2 % band; "
                    "controller 2 networks read as corner frequencies (E004-03, E004-04)")
            if band:
                note += f"; input-rounding band [{band[0]:.4g}, {band[1]:.4g}]"
                note += " contains the printed value" if band[0] <= sv <= band[1] else " does NOT contain it"
            _cmp(res, f"table7{tab[1]}.{k}", f"Table 7.{tab[1]}", f"controller {which}: {k}", UNITS[k], sv, row[k],
                 atol=HALF_ULP[tab][k], vt=variants[f"C{which}/printed/corner"][k], note=note, errata="E004-04")
    res.metrics["rounding_bands"] = bands
    # --- eq 7.22: ramp error of the type-1 loop (linear) -----------------------------------------
    Kv = ps.si("Kcw") / ps.si("Kw")
    _cmp(res, "ramp_error_linear", "eq 7.22", "steady ramp error R0/(Kpw Kcw), both controllers", "rad/s", 1.0,
         ps.si("R0") / Kv, atol=1e-9, note="lag networks have unit DC gain, so both loops sit exactly on the bound")
    # --- figures ------------------------------------------------------------------------------------
    rqTp, rqSp = db(rq["Tp_formula"]), db(rq["Sp"])
    C1, C2 = ref.controller(1), ref.controller(2)
    Pf = plant_tf(ps, "factored")
    fig, ax = plots.new_figure(1, 2, figsize=(10, 4.2))
    _nichols_axes(ax[0, 0], {"L1 = Gcw1 Gw (factored plant)": C1 * Pf}, Tp_db=rqTp, Sp_db=rqSp,
                  title="controller 1 (cf. Fig 7.4a)")
    _nichols_axes(ax[0, 1], {"L2 = Gcw2 Gw, corner-frequency reading": C2 * Pf,
                             "L2, networks as printed (lead)": ref.controller(2, reading="printed") * Pf},
                  Tp_db=rqTp, Sp_db=rqSp, title="controller 2 (cf. Fig 7.5a)")
    _fig(ctx, res, fig, "nichols", "Nichols plots of the loop functions with the Tp/Sp loci of eq 7.26 "
         "(cf. seed 004 Figs 7.4a, 7.5a)")
    w = np.logspace(-4, 4, 3000)
    fig, ax = plots.new_figure(2, 1, figsize=(7, 6), sharex=True)
    for i, (lab, L) in enumerate({"L1": C1 * Pf, "L2 (corner reading)": C2 * Pf}.items()):
        Lw = np.squeeze(L(1j * w))
        ax[0, 0].semilogx(w, 20 * np.log10(np.abs(Lw)), label=lab, color=plots.AXIS_COLORS[i])
        ax[1, 0].semilogx(w, np.degrees(np.unwrap(np.angle(Lw))), color=plots.AXIS_COLORS[i])
    ax[0, 0].axhline(0, color="k", lw=0.6)
    ax[0, 0].axvline(rq["wc"], color=plots.COLORS["reference"], ls="--", label="wc,min = 12.9 rad/s (eq 7.26)")
    ax[1, 0].axhline(-180, color="k", lw=0.6)
    ax[0, 0].set_ylabel("|L| [dB]")
    ax[1, 0].set_ylabel("phase [deg]")
    ax[1, 0].set_xlabel("w [rad/s]")
    ax[0, 0].legend()
    _fig(ctx, res, fig, "bode", "Bode plots of L1 and L2 (cf. seed 004 Fig 7.5b)")
    fig, ax = plots.new_figure(1, 2, figsize=(10, 4))
    for j, (which, tend) in enumerate(((1, 0.25), (2, 1.5))):
        for i, pf in enumerate(("printed", "factored")):
            t, y = ref.closed_loop_step(ref.controller(which) * plant_tf(ps, pf), t_end=tend, n=20001)
            ax[0, j].plot(t, y, label=f"plant eq 7.18 {pf}", color=plots.AXIS_COLORS[i])
        ax[0, j].axhline(1, color=plots.COLORS["command"], lw=0.8, label="reference")
        ax[0, j].set_xlabel("t [s]")
        ax[0, j].set_ylabel("motor speed / reference [-]")
        ax[0, j].set_title(f"controller {which} unit step (cf. Fig {'7.4b' if which == 1 else '7.6a'})")
        ax[0, j].legend()
    _fig(ctx, res, fig, "steps_linear", "Unit-step responses of the linear loops (cf. seed 004 Figs 7.4b, 7.6a)")
    res.runtime_s = time.perf_counter() - t0
    return res


# ----------------------------------------------------------------------------------------------------
# References, runs and the torque split
# ----------------------------------------------------------------------------------------------------


class MotorReference:
    """Motor-speed references from a body-velocity profile with ``profile.scalar(t) -> (v, w, v', w')``.

    ``__call__(t)`` returns the motor speeds (left, right) [rad/s]; ``full(t)`` speeds and accelerations
    (inverse differential-drive kinematics times n).
    """

    def __init__(self, profile, *, R: float, b1: float, n: float):
        self.profile, self.R, self.b1, self.n = profile, R, b1, n
        self.k = n / R

    def full(self, t):
        v, w, dv, dw = self.profile.scalar(t)
        b1, k = self.b1, self.k
        return (np.array([k * (v - b1 * w), k * (v + b1 * w)]), np.array([k * (dv - b1 * dw), k * (dv + b1 * dw)]))

    def __call__(self, t):
        v, w, _, _ = self.profile.scalar(t)
        return (self.k * (v - self.b1 * w), self.k * (v + self.b1 * w))


class StepReference:
    """Constant motor-speed step ``amplitude`` [rad/s] on both motors from t = 0 (straight motion)."""

    def __init__(self, amplitude: float):
        self.a = np.array([amplitude, amplitude], float)
        self.pair = (float(amplitude), float(amplitude))

    def __call__(self, t):
        return self.pair

    def full(self, t):
        return self.a, np.zeros(2)


def _friction_dof_force(model, data, dofs) -> np.ndarray:
    """Generalized force of the dof-friction (frictionloss) constraint rows at ``dofs``."""
    out = np.zeros(len(dofs))
    sel = np.flatnonzero(data.efc_type[: data.nefc] == mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF)
    for i in sel:
        j = int(data.efc_id[i])
        if j in dofs:
            out[dofs.index(j)] += data.efc_force[i]
    return out


def torque_split(model, data, n: float) -> np.ndarray:
    """Motor-side torque split per motor [N m], shape (5, 2): rows (total Km Ia, friction, inertial,
    traction, traction from the contact forces).

    Recomputes ``mj_forward`` at the current state; friction = viscous (passive) + Coulomb
    (frictionloss constraint) reflected to the motor; inertial = (n^2 (J_M + J_GB) + I_wheel) phi''/n;
    traction = the remainder, cross-checked by the contact rows' generalized force at the wheel dofs.
    """
    mujoco.mj_forward(model, data)
    dofs = [int(model.joint(w).dofadr[0]) for w in WHEELS]
    aids = [model.actuator(mo).id for mo in MOTORS]
    tau_m = data.actuator_force[aids]                               # K i (motor side)
    fr = -(data.qfrc_passive[dofs] + _friction_dof_force(model, data, dofs)) / n
    inertia_w = np.array([model.dof_armature[k] + 0.0 for k in dofs])  # dof armature (0) + actuator armature
    arm = model.actuator_armature[aids] * n**2
    Iw = np.array([model.body_inertia[model.jnt_bodyid[model.joint(w).id]][1] for w in WHEELS])
    inertial = (arm + inertia_w + Iw) * data.qacc[dofs] / n
    traction = tau_m - fr - inertial
    contact = data.qfrc_constraint[dofs] - _friction_dof_force(model, data, dofs)
    return np.vstack([tau_m, fr, inertial, traction, -contact / n])


def body_signals(model, data) -> np.ndarray:
    """(x, y, heading, v, w) of the logic centre: pose and body-frame velocities."""
    quat = data.qpos[3:7]
    yaw = math.atan2(2 * (quat[0] * quat[3] + quat[1] * quat[2]), 1 - 2 * (quat[2] ** 2 + quat[3] ** 2))
    v = data.qvel[0] * math.cos(yaw) + data.qvel[1] * math.sin(yaw)
    return np.array([data.qpos[0], data.qpos[1], yaw, v, data.qvel[5]])


def run_loop(ps: ParamSet = PUBLISHED, *, controller: str = "2", sampled: bool = False, method: str = "tustin",
             delay: int = 0, reference=None, duration: float = 1.0, friction: bool = True, trolley: bool = False,
             timestep: float | None = None, record_every: int = 10, split: bool = False, inertia=None):
    """Run the MuJoCo model under one controller; returns (model, Trace).

    Signals: ``motor_speed`` (2,) [rad/s], ``reference`` (2,) [rad/s], ``current`` (2,) [A],
    ``voltage`` (2,) [V], ``body`` (x, y, heading, v, w), and with ``split`` the torque split (5, 2) [N m].
    """
    if reference is None:
        raise ParameterError("reference", None, "a motor-speed reference, e.g. StepReference(1.0) or "
                             "MotorReference(profile, ...)")
    if controller in ("1", "2", 1, 2):          # SpeedLoop checks method and delay
        if inertia is not None:
            raise ParameterError("inertia", "given", "only with a centralized controller (the speed loops have "
                                 "no model)")
    elif sampled or method != "tustin" or delay != 0:
        raise ParameterError("sampled/method/delay", (sampled, method, delay), "the defaults with a centralized "
                             "controller (it runs every physics step, continuous)")
    model, data = build_model(ps, friction=friction, trolley=trolley, timestep=timestep)
    n = ps.si("n")
    if controller in ("1", "2", 1, 2):
        period = ps.si("Ts") if sampled else model.opt.timestep
        ctl = SpeedLoop(int(controller), period=period, method=method, delay=delay, reference=reference,
                        Kcw=ps.si("Kcw"))
    elif controller == "centralized":
        ctl = CentralizedController(ps, reference=reference.full,
                                    inertia=inertia or trolley_inertia(ps, with_trolley=trolley))
    elif controller == "centralized-nominal":       # the model ignores the load (xm = ym = 0, robot alone)
        ctl = CentralizedController(ps, reference=reference.full, inertia=trolley_inertia(ps, with_trolley=False))
    else:
        raise ParameterError("controller", controller, "1, 2, centralized or centralized-nominal")
    enc = JointEncoders(model, MOTORS)
    drive = DCMotorDrive(model, MOTORS)
    sig = {"motor_speed": Signal(lambda m, d: enc.rate(d), "rad/s"),
           "reference": Signal(lambda m, d: np.asarray(reference(d.time), float), "rad/s"),
           "current": Signal(lambda m, d: drive.current(d), "A"),
           "voltage": Signal(lambda m, d: d.ctrl[:2].copy(), "V"),
           "body": Signal(body_signals, "m, m, rad, m/s, rad/s"),
           "qpos": Signal(lambda m, d: d.qpos.copy(), "MuJoCo qpos")}
    if split:
        sig["split"] = Signal(lambda m, d: torque_split(m, d, n), "N m (motor side)")
    tr = simulate(model, data, ctl, duration=duration, signals=sig, record_every=record_every, system=SYSTEM,
                  meta={"params": ps.name, "controller": controller, "sampled": sampled, "method": method,
                        "delay": delay, "friction": friction, "trolley": trolley})
    return model, tr


def linear_prediction(ps: ParamSet, which: int, t, *, inertia: str = "straight"):
    """Continuous closed-loop unit step of C(s) * motor(s) with the inertia of the MuJoCo motion
    (``straight``: (Jb + Jc + I_wheel)/n^2 + J_M + J_GB) or the thesis' plant (``thesis``)."""
    d = derived(ps)
    if inertia == "thesis":
        P_ = plant_tf(ps, "printed")
    else:
        P_ = ref.motor_plant(Jt=d["J_straight"], Ra=d["Ra"], La=d["La"], Kw=ps.si("Kw"), Km=ps.si("Km"))
    tt, y = ref.closed_loop_step(ref.controller(which, Kcw=ps.si("Kcw")) * P_, t_end=float(t[-1]),
                                 n=max(20001, len(t)))
    return np.interp(t, tt, y)


# ----------------------------------------------------------------------------------------------------
# Experiments
# ----------------------------------------------------------------------------------------------------


@experiment(SYSTEM, "sampled", title="The 50 ms sampled loop: discretizations, sample delay, real margins",
            reproduces="§7.3 (ws > 2 wc argument), eqs 7.29-7.30 sampled at Ts = 50 ms", source=SRC,
            quick=True, cost_s=3.0)
def exp_sampled(ctx: ExperimentContext) -> ExperimentResult:
    t0 = time.perf_counter()
    ps = PUBLISHED
    res = ExperimentResult(f"{SYSTEM}.sampled", SYSTEM, "Sampled velocity loop at Ts = 50 ms",
                           "§7.3 sampling argument; controllers 7.29-7.30")
    Ts = ps.si("Ts")
    P_ = plant_tf(ps, "printed")
    table = {}
    for which in (1, 2):
        C = ref.controller(which, Kcw=ps.si("Kcw"))
        cont = ref.margins(C * plant_tf(ps, "factored"))
        table[f"C{which}/continuous"] = {k: v for k, v in cont.items() if k != "w180"}
        for method in ref.DISCRETIZATIONS:
            for delay in (0, 1):
                L = ref.sampled_loop(P_, C, Ts, method=method, delay=delay)
                mg = {k: v for k, v in ref.margins(L).items() if k != "w180"}
                if mg["stable"]:
                    t, y = ref.closed_loop_step(L, t_end=4.0)
                    sm = ref.step_metrics(t, y)
                    mg.update(overshoot_pct=sm.overshoot_pct, ts_2pct=sm.ts_2pct, tr_0_100=sm.tr_0_100)
                table[f"C{which}/{method}/delay{delay}"] = mg
    res.metrics["loops"] = table
    rq = ref.requirements()
    res.metrics["ws_over_wc"] = {"required_wc": rq["ws"] / rq["wc"], "controller2_wc": rq["ws"] / 15.6}
    res.notes.append("Plant sampled exactly behind a zero-order hold; at Ts = 50 ms its poles (-250, -366 rad/s) "
                     "map to |z| < 1e-5, so P(z) ~ (1/Kw)/z: the hold itself adds one sample of lag before any "
                     "computation delay (E004-07).")
    c2 = table["C2/tustin/delay0"]
    _cmp(res, "sampled.pm_tustin", "Table 7.3 (PM) vs the 50 ms loop", "PM of loop 2, Tustin, no computation delay",
         "deg", 83.9, c2["pm_deg"], atol=0.05, errata="E004-07",
         note="the thesis' PM is the continuous loop's; sampled at Ts the margin collapses (E004-07)")
    c2d = table["C2/tustin/delay1"]
    _cmp(res, "sampled.pm_tustin_delay", "Table 7.3 (PM) vs the 50 ms loop", "PM of loop 2, Tustin, one-sample delay",
         "deg", 83.9, c2d["pm_deg"], atol=0.05, errata="E004-07")
    _cmp(res, "sampled.overshoot_tustin", "Table 7.3 (overshoot) vs the 50 ms loop", "overshoot of loop 2, Tustin",
         "%", 0.02, c2.get("overshoot_pct"), atol=0.005, errata="E004-07")
    res.add(Comparison(id="agv.sampled.loop1_stable", source=SRC, figure_or_table="§7.4 step 1 vs the 50 ms loop",
                       quantity="loop 1 sampled: largest |closed-loop pole| (stable: < 1)", unit="-", source_value=1.0,
                       value=float(table["C1/tustin/delay0"]["max_abs_pole"]), kind="at_most", errata="E004-07",
                       note="the text calls 50 ms sampling adequate, i.e. every pole inside the unit circle; loop 1 "
                            "(wc = 181 rad/s > ws/2 = 62.8) is unstable sampled"))
    if ctx.plots:
        fig, ax = plots.new_figure(1, 2, figsize=(10, 4))
        t, y = ref.closed_loop_step(ref.controller(2) * plant_tf(ps, "printed"), t_end=3.0, n=30001)
        ax[0, 0].plot(t, y, color="k", label="continuous")
        for i, (method, delay) in enumerate((("tustin", 0), ("tustin", 1), ("backward_diff", 0), ("zoh", 0),
                                             ("backward_diff", 1))):
            L = ref.sampled_loop(P_, ref.controller(2), Ts, method=method, delay=delay)
            tt, yy = ref.closed_loop_step(L, t_end=3.0)
            ax[0, 0].step(tt, yy, where="post", color=plots.AXIS_COLORS[i], label=f"{method}, delay {delay}")
        ax[0, 0].set_xlabel("t [s]")
        ax[0, 0].set_ylabel("motor speed / reference [-]")
        ax[0, 0].set_title("controller 2 sampled at 50 ms (cf. Fig 7.6a)")
        ax[0, 0].legend()
        w = np.logspace(-1, math.log10(math.pi / Ts * 0.999), 2000)
        for i, (method, delay) in enumerate((("tustin", 0), ("tustin", 1), ("backward_diff", 0))):
            L = ref.sampled_loop(P_, ref.controller(2), Ts, method=method, delay=delay)
            Lw = ref.freq_response(L, w)
            ax[0, 1].plot(np.degrees(np.unwrap(np.angle(Lw))) - 360 * (np.degrees(np.angle(Lw[0])) > 0),
                          20 * np.log10(np.abs(Lw)), color=plots.AXIS_COLORS[i], label=f"{method}, delay {delay}")
        Lc = np.squeeze((ref.controller(2) * plant_tf(ps, "factored"))(1j * w))
        ax[0, 1].plot(np.degrees(np.unwrap(np.angle(Lc))), 20 * np.log10(np.abs(Lc)), "k", label="continuous")
        ax[0, 1].plot([-180], [0], "k+", ms=10)
        ax[0, 1].set_xlim(-300, -60)
        ax[0, 1].set_ylim(-30, 30)
        ax[0, 1].set_xlabel("phase [deg]")
        ax[0, 1].set_ylabel("|L| [dB]")
        ax[0, 1].set_title("Nichols, up to the Nyquist frequency 62.8 rad/s")
        ax[0, 1].legend()
        _fig(ctx, res, fig, "sampled", "Controller 2 sampled at Ts = 50 ms: step responses and Nichols plots for "
             "several discretizations with and without a one-sample delay (the thesis shows only the continuous loop)")
    res.runtime_s = time.perf_counter() - t0
    return res


def _step_case(ps, which, *, sampled, friction, amplitude, duration, method="tustin", delay=0, timestep=None):
    model, tr = run_loop(ps, controller=str(which), sampled=sampled, method=method, delay=delay,
                         reference=StepReference(amplitude), duration=duration, friction=friction,
                         timestep=timestep, record_every=2 if which == 1 else (50 if sampled else 10))
    return model, tr


@experiment(SYSTEM, "steps", title="MuJoCo motor-speed steps, controllers 1 and 2, continuous and sampled, vs linear",
            reproduces="Figs 7.4b, 7.6a; Tables 7.2-7.3 time-domain entries", source=SRC, quick=False, cost_s=12.0)
def exp_steps(ctx: ExperimentContext) -> ExperimentResult:
    t0 = time.perf_counter()
    ps = PUBLISHED
    res = ExperimentResult(f"{SYSTEM}.steps", SYSTEM, "Motor-speed step responses on the MuJoCo AGV",
                           "Figs 7.4b, 7.6a")
    Ts = ps.si("Ts")
    out = {}
    fig, ax = plots.new_figure(2, 2, figsize=(10, 7))
    for j, which in enumerate((1, 2)):
        dur = 0.4 if which == 1 else 1.5
        for friction in (False, True):
            model, tr = _step_case(ps, which, sampled=False, friction=friction, amplitude=1.0, duration=dur)
            y = tr["motor_speed"][:, 0]
            yl = linear_prediction(ps, which, tr.t)
            ylt = linear_prediction(ps, which, tr.t, inertia="thesis")
            sm = ref.step_metrics(tr.t, y)
            key = f"C{which}/continuous/{'friction' if friction else 'frictionless'}"
            out[key] = {"max_diff_vs_linear": float(np.abs(y - yl).max()),
                        "max_diff_vs_thesis_plant": float(np.abs(y - ylt).max()),
                        "left_right_max_diff": float(np.abs(tr["motor_speed"][:, 0] - tr["motor_speed"][:, 1]).max()),
                        "overshoot_pct": sm.overshoot_pct, "tr_0_100": sm.tr_0_100, "ts_2pct": sm.ts_2pct}
            ax[0, j].plot(tr.t, y, color=plots.AXIS_COLORS[2 * friction], label=f"MuJoCo, {'with' if friction else 'no'} friction")
            if not friction:
                ax[0, j].plot(tr.t, yl, "--", color="k", label="linear (eq 7.18, MuJoCo inertia)")
                table = TABLE_72 if which == 1 else TABLE_73
                for k in ("overshoot", "tr", "ts"):
                    mine = {"overshoot": sm.overshoot_pct, "tr": sm.tr_0_100, "ts": sm.ts_2pct}[k]
                    _cmp(res, f"steps.C{which}.{k}", f"Table 7.{1 + which}", f"MuJoCo controller {which}: {k}",
                         UNITS[k], table[k], mine, rtol=0.05, atol=HALF_ULP["72" if which == 1 else "73"][k],
                         errata="E004-08",
                         note="MuJoCo's chassis inertia in straight motion is (Jb+Jc)/n^2, 2 % below Jt; tolerance "
                              "5 %: the first-order dcmotor integration at h = 0.1 ms (~0.7 % of the step) plus "
                              "that inertia difference")
        ax[0, j].axhline(1.0, color=plots.COLORS["command"], lw=0.8)
        ax[0, j].set_title(f"controller {which}, continuous (unit step, cf. Fig {'7.4b' if which == 1 else '7.6a'})")
        ax[0, j].set_xlabel("t [s]")
        ax[0, j].set_ylabel("motor speed [rad/s]")
        ax[0, j].legend()
    # with friction at the lap's motor speed (0.3 m/s -> 75 rad/s), where eq 6.9 is not dominant
    model, tr = _step_case(ps, 2, sampled=False, friction=True, amplitude=75.0, duration=1.5)
    y = tr["motor_speed"][:, 0] / 75.0
    yl = linear_prediction(ps, 2, tr.t)
    sm = ref.step_metrics(tr.t, y)
    out["C2/continuous/friction/75rad_s"] = {"max_diff_vs_linear": float(np.abs(y - yl).max()),
                                            "overshoot_pct": sm.overshoot_pct, "tr_0_100": sm.tr_0_100,
                                            "ts_2pct": sm.ts_2pct}
    ax[0, 1].plot(tr.t, y, color=plots.AXIS_COLORS[3], label="MuJoCo, friction, 75 rad/s step (normalized)")
    ax[0, 1].legend()
    # sampled at 50 ms: loop 2 (three discretizations) against the discrete linear prediction
    P_case = ref.motor_plant(Jt=derived(ps)["J_straight"], Ra=derived(ps)["Ra"], La=derived(ps)["La"],
                             Kw=ps.si("Kw"), Km=ps.si("Km"))
    for i, (method, delay) in enumerate((("tustin", 0), ("backward_diff", 0), ("backward_diff", 1))):
        model, tr = _step_case(ps, 2, sampled=True, friction=False, amplitude=1.0, duration=2.0, method=method,
                               delay=delay)
        L = ref.sampled_loop(P_case, ref.controller(2), Ts, method=method, delay=delay)
        tk, yk = ref.closed_loop_step(L, t_end=2.0)
        ym = np.interp(tk, tr.t, tr["motor_speed"][:, 0])
        out[f"C2/sampled/{method}/delay{delay}"] = {"max_diff_vs_discrete_linear_at_samples": float(np.abs(ym - yk).max()),
                                                    "overshoot_pct": ref.step_metrics(tr.t, tr["motor_speed"][:, 0]).overshoot_pct}
        ax[1, 0].plot(tr.t, tr["motor_speed"][:, 0], color=plots.AXIS_COLORS[i], label=f"MuJoCo, {method}, delay {delay}")
        ax[1, 0].plot(tk, yk, "o", ms=3, color=plots.AXIS_COLORS[i])
    ax[1, 0].set_title("controller 2 sampled at 50 ms (dots: discrete linear prediction)")
    ax[1, 0].set_xlabel("t [s]")
    ax[1, 0].set_ylabel("motor speed [rad/s]")
    ax[1, 0].legend()
    # loop 1 sampled: unstable; measure the growth per sample against the largest closed-loop pole
    model, tr = _step_case(ps, 1, sampled=True, friction=False, amplitude=1e-3, duration=0.4)
    L1 = ref.sampled_loop(P_case, ref.controller(1), Ts, method="tustin")
    pole = ref.margins(L1)["max_abs_pole"]
    ks = np.arange(0, 9) * Ts
    ysamp = np.interp(ks, tr.t, tr["motor_speed"][:, 0]) - 1e-3
    growth = float(abs(ysamp[-1] / ysamp[-3]) ** 0.5)
    out["C1/sampled/tustin"] = {"growth_per_sample": growth, "predicted_max_abs_pole": pole}
    res.crossval["C1_sampled_growth_vs_pole"] = {"max_error": abs(growth - pole) / pole, "tolerance": 0.02, "unit": "-"}
    ax[1, 1].semilogy(tr.t, np.abs(tr["motor_speed"][:, 0] - 1e-3) / 1e-3, color=plots.AXIS_COLORS[0],
                      label="MuJoCo |error| / step, loop 1, Tustin at 50 ms")
    ax[1, 1].semilogy(ks, np.abs(ysamp[2]) / 1e-3 * pole ** ((ks - ks[2]) / Ts), "k--", label=f"|z|max^k = {pole:.2f}^k")
    ax[1, 1].set_xlabel("t [s]")
    ax[1, 1].legend()
    ax[1, 1].set_title("controller 1 sampled at 50 ms: unstable")
    _fig(ctx, res, fig, "steps_mujoco", "MuJoCo motor-speed step responses (cf. seed 004 Figs 7.4b, 7.6a), "
         "continuous and sampled, with the linear predictions")
    for k in ("C1", "C2"):
        e = out[f"{k}/continuous/frictionless"]["max_diff_vs_linear"]
        res.crossval[f"{k}_continuous_frictionless_vs_linear"] = {"max_error": e, "tolerance": 0.03 if k == "C1" else 0.005,
                                                                  "unit": "fraction of the step"}
    res.metrics.update(out)
    res.runtime_s = time.perf_counter() - t0
    return res


def _motor_ref(ps, profile):
    return MotorReference(profile, R=ps.si("R"), b1=derived(ps)["b1"], n=ps.si("n"))


@experiment(SYSTEM, "ramp", title="The ramp requirement (250 rad/s^2, error <= 1 rad/s) measured; the straight start",
            reproduces="§7.3 ramp requirement, eq 7.22, Fig 7.7; §7.4 straight start (Fig 7.8)", source=SRC,
            quick=False, cost_s=10.0)
def exp_ramp(ctx: ExperimentContext) -> ExperimentResult:
    t0 = time.perf_counter()
    ps = PUBLISHED
    d = derived(ps)
    res = ExperimentResult(f"{SYSTEM}.ramp", SYSTEM, "Ramp requirement and straight start", "§7.3, Fig 7.7, Fig 7.8")
    prof = ref.Trapezoid(v=ps.si("v_start"), acc=ps.si("acc_start"), hold=1.0, rest=0.5)
    R0 = ps.si("n") * ps.si("acc_start") / ps.si("R")          # eq 7.20: 250 rad/s^2
    ta = prof.t_ramp
    # window where the ramp error of loop 1 has settled (its transient ~ 0.1 s); loop 2's never does
    win_up = (ta - 0.2, ta)
    win_dn = (2 * ta + prof.hold - 0.2, 2 * ta + prof.hold)
    out = {}
    fig, ax = plots.new_figure(2, 1, figsize=(8, 6.5), sharex=True)
    cases = [("1", False, "tustin", 0, True), ("2", False, "tustin", 0, False), ("2", False, "tustin", 0, True),
             ("2", True, "backward_diff", 0, True), ("2", True, "tustin", 0, True)]
    for i, (c, sampled, method, delay, friction) in enumerate(cases):
        model, tr = run_loop(ps, controller=c, sampled=sampled, method=method, delay=delay,
                             reference=_motor_ref(ps, prof), duration=prof.duration, friction=friction, record_every=10)
        e = tr["reference"][:, 0] - tr["motor_speed"][:, 0]
        key = f"C{c}/{'sampled ' + method if sampled else 'continuous'}/{'friction' if friction else 'frictionless'}"
        mu = (tr.t >= win_up[0]) & (tr.t < win_up[1])
        md = (tr.t >= win_dn[0]) & (tr.t < win_dn[1])
        out[key] = {"error_end_of_up_ramp": float(e[mu][-1]), "error_end_of_brake": float(e[md][-1]),
                    "max_abs_error_in_brake": float(np.abs(e[md]).max()),
                    "v_final_start": float(tr["body"][np.searchsorted(tr.t, ta + prof.hold - 1e-9), 3])}
        ax[0, 0].plot(tr.t, tr["motor_speed"][:, 0], color=plots.AXIS_COLORS[i], label=key)
        ax[1, 0].plot(tr.t, e, color=plots.AXIS_COLORS[i])
    ax[0, 0].plot(tr.t, tr["reference"][:, 0], "k--", label="reference (+-250 rad/s^2)")
    ax[0, 0].set_ylabel("left motor speed [rad/s]")
    ax[0, 0].legend(fontsize=7)
    ax[1, 0].axhline(1, color=plots.COLORS["reference"], ls=":")
    ax[1, 0].axhline(-1, color=plots.COLORS["reference"], ls=":", label="requirement |e| <= 1 rad/s")
    ax[1, 0].set_ylabel("error r - phi_m' [rad/s]")
    ax[1, 0].set_xlabel("t [s]")
    ax[1, 0].legend()
    _fig(ctx, res, fig, "ramp", "Trapezoidal straight run: +-250 rad/s^2 motor ramps (v' = +-1 m/s^2 to 0.5 m/s), "
         "cf. seed 004 Fig 7.7 (ramp) and §7.4 (straight start)")
    # linear predictions of the steady ramp error
    e_lin = ref.steady_ramp_error(R0=R0, Kcw=ps.si("Kcw"), Kw=ps.si("Kw"), Km=ps.si("Km"), Ra=d["Ra"])
    e_fric = ref.steady_ramp_error(R0=R0, Kcw=ps.si("Kcw"), Kw=ps.si("Kw"), Km=ps.si("Km"), Ra=d["Ra"],
                                   beta=ps.si("beta_L"))
    tt = np.linspace(0, ta, 5001)
    e2 = ref.ramp_error_linear(ref.controller(2) * plant_tf(ps, "printed"), R0, tt)[-1]
    res.metrics.update(cases=out, steady_error_linear=e_lin, steady_error_with_viscous=e_fric,
                       C2_linear_error_after_ramp=float(e2))
    _cmp(res, "ramp.C1", "§7.3, eq 7.22", "ramp error, controller 1, MuJoCo with friction (end of 0.5 s ramp)",
         "rad/s", 1.0, out["C1/continuous/friction"]["error_end_of_up_ramp"], atol=0.005, errata="E004-09",
         note=f"bound of eq 7.22 (met with equality without friction); with the viscous friction of eq 6.9 the "
              f"linear prediction is {e_fric:.4f} rad/s")
    res.crossval["ramp_C1_vs_linear_with_viscous"] = {
        "max_error": abs(out["C1/continuous/friction"]["error_end_of_up_ramp"] - e_fric), "tolerance": 0.01,
        "unit": "rad/s"}
    res.crossval["ramp_C2_frictionless_vs_linear"] = {
        "max_error": abs(out["C2/continuous/frictionless"]["error_end_of_up_ramp"] - e2), "tolerance": 0.05,
        "unit": "rad/s"}
    _cmp(res, "ramp.C2", "§7.3, eq 7.22", "ramp error, controller 2, MuJoCo with friction (end of 0.5 s ramp)",
         "rad/s", 1.0, out["C2/continuous/friction"]["error_end_of_up_ramp"], rtol=0.05, errata="E004-09",
         note=f"the lag networks cut the in-band gain 16x: linear prediction after 0.5 s {e2:.2f} rad/s")
    _cmp(res, "start.v", "§7.4 straight start", "speed reached after the 1 m/s^2 start, controller 2, friction",
         "m/s", ps.si("v_start"), out["C2/continuous/friction"]["v_final_start"], rtol=0.02,
         note="1 s after the end of the ramp")
    res.runtime_s = time.perf_counter() - t0
    return res


def _lap_run(ps, controller, *, trolley=False, friction=True, lap=None, split=False, inertia=None, timestep=None):
    lap = lap or ref.Lap(v=ps.si("v_lap"), acc=ps.si("acc_start"))
    rec = 20 if timestep is None else max(1, int(round(20 * 1e-4 / timestep)))
    model, tr = run_loop(ps, controller=controller, reference=_motor_ref(ps, lap), duration=lap.duration,
                         friction=friction, trolley=trolley, record_every=rec, split=split, inertia=inertia,
                         timestep=timestep)
    return lap, model, tr


def _lap_errors(ps, lap, tr) -> dict:
    e = tr["reference"] - tr["motor_speed"]
    v, w, _, _ = lap(tr.t)
    b = tr["body"]
    x, y, th = ref.integrate_pose(tr.t, v, w)
    # rolling without slip? (v, w) from the wheel speeds vs the chassis (differential-drive kinematics)
    ms = tr["motor_speed"] / ps.si("n")
    vk, wk = ref.body_velocity(ms[:, 0], ms[:, 1], R=ps.si("R"), b1=derived(ps)["b1"])
    slip = {"max_slip_v": float(np.abs(vk - b[:, 3]).max()), "max_slip_w": float(np.abs(wk - b[:, 4]).max())}
    # after the start: from the first straight's second half on (the start's ramp error has decayed)
    late = tr.t >= lap.v / lap.acc + 0.5 * lap.straight / lap.v
    return {"max_abs_speed_error": float(np.abs(e).max()), "rms_speed_error": float(np.sqrt(np.mean(e**2))),
            "max_abs_speed_error_after_start": float(np.abs(e[late]).max()),
            "rms_speed_error_after_start": float(np.sqrt(np.mean(e[late] ** 2))),
            "max_abs_w_error_after_start": float(np.abs(b[late, 4] - w[late]).max()),
            "max_abs_v_error": float(np.abs(b[:, 3] - v).max()), "max_abs_w_error": float(np.abs(b[:, 4] - w).max()),
            "final_position_error": float(math.hypot(b[-1, 0] - x[-1], b[-1, 1] - y[-1])),
            "max_position_error": float(np.hypot(b[:, 0] - x, b[:, 1] - y).max()), **slip}


@experiment(SYSTEM, "lap", title="A lap at 0.3 m/s on two straights: kinematics, torque split, transmission efficiency",
            reproduces="§6 Figs 6.4-6.7 (lap, torques, friction torques, motor speeds); §7 eq 7.20", source=SRC,
            quick=False, cost_s=12.0)
def exp_lap(ctx: ExperimentContext) -> ExperimentResult:
    t0 = time.perf_counter()
    ps = PUBLISHED
    d = derived(ps)
    res = ExperimentResult(f"{SYSTEM}.lap", SYSTEM, "Lap at 0.3 m/s with the torque split", "Figs 6.4-6.7")
    # 0.2 ms step: the lap's references are smooth (no steps), loop 2's bandwidth is 15.6 rad/s
    lap, model, tr = _lap_run(ps, "2", split=True, timestep=2e-4)
    res.notes.append(f"Physics step 0.2 ms.  Path (Fig 6.1 is missing from the excerpt): start from rest at 1 m/s^2, two {lap.straight} m "
                     f"straights joined by two half circles of radius {lap.radius} m at v = {lap.v} m/s, yaw-rate "
                     f"ramps of {lap.t_ramp} s at each turn entry/exit; lap time {lap.duration:.2f} s.")
    sp = tr["split"]            # (k, 5, 2): total, friction, inertial, traction, traction from contacts
    ms = tr["motor_speed"]
    b = tr["body"]
    # differential-drive kinematics check: (v, w) from the wheel speeds vs the chassis velocities
    vk, wk = ref.body_velocity(ms[:, 0] / ps.si("n"), ms[:, 1] / ps.si("n"), R=ps.si("R"), b1=d["b1"])
    kin_v = float(np.abs(vk - b[:, 3]).max())
    kin_w = float(np.abs(wk - b[:, 4]).max())
    res.crossval["kinematics_v"] = {"max_error": kin_v, "tolerance": 0.003, "unit": "m/s"}
    res.crossval["kinematics_w"] = {"max_error": kin_w, "tolerance": 0.01, "unit": "rad/s"}
    res.crossval["traction_remainder_vs_contact"] = {"max_error": float(np.abs(sp[:, 3] - sp[:, 4]).max()),
                                                     "tolerance": 1e-3, "unit": "N m"}
    # friction torque vs eq 6.9 at the measured speed (the frictionloss constraint is soft near 0)
    beta = np.array([ps.si("beta_L"), ps.si("beta_R")])
    moving = np.abs(ms) > 5.0
    f69 = ref.friction_torque(ms, viscous=beta, coulomb=ps.si("tau_c"))
    res.crossval["friction_vs_eq_6_9_when_moving"] = {"max_error": float(np.abs(sp[:, 1] - f69)[moving].max()),
                                                      "tolerance": 1e-3, "unit": "N m"}
    # efficiency: traction share of the motor work, over the lap and on the cruise parts
    P_tot = np.sum(sp[:, 0] * ms, axis=1)
    P_tr = np.sum(sp[:, 3] * ms, axis=1)
    dt = np.diff(tr.t, prepend=tr.t[0])
    eta_lap = float(np.sum(P_tr * dt) / np.sum(P_tot * dt))
    acc = tr.t < lap.v / lap.acc
    eta_acc = float(np.sum((P_tr * dt)[acc]) / np.sum((P_tot * dt)[acc]))
    share = {k: float(np.mean(np.abs(sp[:, i, :]))) for i, k in enumerate(("total", "friction", "inertial", "traction"))}
    errs = _lap_errors(ps, lap, tr)
    res.metrics.update(lap=dataclasses.asdict(lap), lap_duration=lap.duration, efficiency_lap=eta_lap,
                       efficiency_first_acceleration=eta_acc, mean_abs_torque_share=share,
                       peak_motor_torque=float(np.abs(sp[:, 0]).max()), peak_current=float(np.abs(tr["current"]).max()),
                       peak_voltage=float(np.abs(tr["voltage"]).max()), tracking=errs)
    _cmp(res, "lap.v_cruise", "Fig 6.4a", "cruise speed on the straights (mean)", "m/s", 0.3,
         float(np.mean(b[(tr.t > 2.0) & (tr.t < 4.0), 3])), rtol=0.01)
    w_turn = lap.v / lap.radius
    t_turn = (lap.straight / lap.v) + lap.t_ramp + 0.5 * (math.pi - w_turn * lap.t_ramp) / w_turn
    _cmp(res, "lap.w_turn", "Fig 6.4b", "yaw rate mid-turn", "rad/s", w_turn,
         float(np.interp(t_turn, tr.t, b[:, 4])), rtol=0.02, note="our path: v/radius (Fig 6.1 missing)")
    if ctx.plots:
        fig, ax = plots.new_figure(2, 2, figsize=(11, 7))
        v, w, _, _ = lap(tr.t)
        x, y, _ = ref.integrate_pose(tr.t, v, w)
        ax[0, 0].plot(x, y, "k--", label="reference path (ours; Fig 6.1 missing)")
        ax[0, 0].plot(b[:, 0], b[:, 1], color=plots.COLORS["motor"], label="MuJoCo, controller 2")
        ax[0, 0].set_aspect("equal")
        ax[0, 0].set_xlabel("x [m]")
        ax[0, 0].set_ylabel("y [m]")
        ax[0, 0].legend()
        ax[0, 1].plot(tr.t, b[:, 3], label="v [m/s] (cf. Fig 6.4a)")
        ax[0, 1].plot(tr.t, b[:, 4], label="w [rad/s] (cf. Fig 6.4b)")
        ax[0, 1].plot(tr.t, ms[:, 0] / 100, label="left motor speed / 100 [rad/s] (cf. Fig 6.7)")
        ax[0, 1].plot(tr.t, ms[:, 1] / 100, label="right motor speed / 100 [rad/s]")
        ax[0, 1].set_xlabel("t [s]")
        ax[0, 1].legend(fontsize=7)
        for j, side in enumerate(("left", "right")):
            a = ax[1, j]
            a.plot(tr.t, sp[:, 0, j], "k", label="total Km Ia")
            a.plot(tr.t, sp[:, 1, j], color=plots.AXIS_COLORS[1], label="friction (eq 6.9, cf. Fig 6.6)")
            a.plot(tr.t, sp[:, 2, j], color=plots.AXIS_COLORS[2], label="inertial (J_M + J_GB) phi_m''")
            a.plot(tr.t, sp[:, 3, j], color=plots.AXIS_COLORS[0], label="traction (to the chassis)")
            a.set_title(f"{side} motor torque split (cf. Fig 6.5{'ab'[j]}), motor side")
            a.set_xlabel("t [s]")
            a.set_ylabel("N m")
            a.legend(fontsize=7)
        _fig(ctx, res, fig, "lap", f"Lap at 0.3 m/s: path, velocities, and the motor torque split into friction, "
             f"inertial and traction parts (cf. seed 004 Figs 6.4-6.7); efficiency over the lap {eta_lap:.1%}")
    if ctx.video:
        from ..render import render_states
        qpos = _replay_qpos(model, tr)
        v = render_states(model, tr.t, qpos, Path(ctx.out_dir) / "agv_lap.mp4", camera="overview", time_scale=0.5,
                          label="Agilino lap, controller 2")
        res.videos.append({"path": v["path"], "poster": v.get("poster"), "caption": "lap at 0.3 m/s (2x fast)"})
    res.runtime_s = time.perf_counter() - t0
    return res


def _replay_qpos(model, tr) -> np.ndarray:
    """Recorded qpos for renders (or, for traces without it, the planar pose with wheel angles 0)."""
    if "qpos" in tr.signals:
        return tr["qpos"]
    b = tr["body"]
    q = np.zeros((len(tr.t), model.nq))
    q[:, 0], q[:, 1], q[:, 2] = b[:, 0], b[:, 1], 0.1
    q[:, 3], q[:, 6] = np.cos(b[:, 2] / 2), np.sin(b[:, 2] / 2)
    return q


@experiment(SYSTEM, "trolley", title="Off-centre mass (towed trolley): decentralized loop degrades, centralized fixes it",
            reproduces="§7.1-7.2 (eqs 7.7-7.10, the named but unanalysed case xm, ym != 0)", source=SRC,
            quick=False, cost_s=30.0)
def exp_trolley(ctx: ExperimentContext) -> ExperimentResult:
    t0 = time.perf_counter()
    ps = PUBLISHED
    res = ExperimentResult(f"{SYSTEM}.trolley", SYSTEM, "Towing an off-centre load", "§7.1-7.2 (beyond the excerpt)")
    # a shorter lap than exp_lap and a 0.2 ms step (both controllers' bandwidths are <= 1500 rad/s):
    # the five runs compare controllers with each other on the same model and step
    lap = ref.Lap(v=ps.si("v_lap"), acc=ps.si("acc_start"), straight=0.6, radius=0.4)
    h = 2e-4
    ti = trolley_inertia(ps)
    res.notes.append(f"Load {ps.v('m_trolley')} kg rigidly at ({ps.v('x_trolley')}, {ps.v('y_trolley')}) m on a "
                     f"frictionless skid: whole system M = {ti['M']:.1f} kg, J = {ti['J']:.2f} kg m^2, "
                     f"xm = {ti['xm']:.3f} m, ym = {ti['ym']:.3f} m.  Lap: {lap}; physics step {h * 1e3} ms.")
    runs = {}
    traces = {}
    cases = (("alone/controller 2", "2", False), ("trolley/controller 2", "2", True),
             ("trolley/centralized", "centralized", True), ("trolley/centralized, load not modelled",
                                                            "centralized-nominal", True),
             ("alone/centralized", "centralized", False))
    for label, c, trolley in cases:
        if ctx.quick and label.startswith("alone/centralized"):
            continue
        _, _, tr = _lap_run(ps, c, trolley=trolley, lap=lap, timestep=h)
        runs[label] = _lap_errors(ps, lap, tr)
        traces[label] = tr
    # how the decentralized loop's error grows with the load (controller 2 only)
    sweep = {}
    if not ctx.quick:
        for mt in (150.0, 400.0):
            q = ps.replace(m_trolley=mt)
            _, _, tr = _lap_run(q, "2", trolley=True, lap=lap, timestep=h)
            sweep[mt] = {**_lap_errors(q, lap, tr), **{f"whole_{k}": v for k, v in trolley_inertia(q).items()}}
    res.metrics["runs"] = runs
    res.metrics["controller2_load_sweep"] = sweep
    res.metrics["trolley_inertia"] = ti
    a, t_, c = runs["alone/controller 2"], runs["trolley/controller 2"], runs["trolley/centralized"]
    k = "rms_speed_error_after_start"
    res.metrics["degradation_factor_after_start"] = t_[k] / a[k]
    res.metrics["centralized_over_decentralized_trolley"] = c[k] / t_[k]
    res.crossval["centralized_trolley_vs_alone"] = {
        "max_error": abs(c[k] - runs.get("alone/centralized", c)[k]), "tolerance": 0.1, "unit": "rad/s (rms)"}
    if ctx.plots:
        fig, ax = plots.new_figure(1, 2, figsize=(11, 4.2))
        v, w, _, _ = lap(next(iter(traces.values())).t)
        x, y, _ = ref.integrate_pose(next(iter(traces.values())).t, v, w)
        ax[0, 0].plot(x, y, "k--", label="reference path")
        for i, (lab, tr) in enumerate(traces.items()):
            ax[0, 0].plot(tr["body"][:, 0], tr["body"][:, 1], color=plots.AXIS_COLORS[i], label=lab)
            e = tr["reference"][:, 1] - tr["motor_speed"][:, 1]
            ax[0, 1].plot(tr.t, e, color=plots.AXIS_COLORS[i], label=lab)
        ax[0, 0].set_aspect("equal")
        ax[0, 0].legend(fontsize=7)
        ax[0, 0].set_xlabel("x [m]")
        ax[0, 0].set_ylabel("y [m]")
        ax[0, 1].set_xlabel("t [s]")
        ax[0, 1].set_ylabel("right motor speed error [rad/s]")
        ax[0, 1].legend(fontsize=7)
        _fig(ctx, res, fig, "trolley", "Lap with a towed off-centre load: decentralized controller 2 vs the "
             "centralized inverse-dynamics controller (beyond the excerpt; cf. §7.1-7.2)")
    res.runtime_s = time.perf_counter() - t0
    return res


# ----------------------------------------------------------------------------------------------------
# CLI: mjarm run agv [--controller 1|2|centralized] [--sampled] [--scenario step|ramp|start|lap] ...
# ----------------------------------------------------------------------------------------------------
CONTROLLERS = ("1", "2", "centralized")
SCENARIOS = ("step", "ramp", "start", "lap")


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--controller", default="2", help="1 (eq 7.29) | 2 (eq 7.30) | centralized (inverse dynamics)")
    p.add_argument("--sampled", action="store_true", help="run the speed loop at Ts = 50 ms (§7.3) instead of every step")
    p.add_argument("--method", default=None, help="discretization of the sampled loop (with --sampled; default tustin): "
                   + ", ".join(ref.DISCRETIZATIONS))
    p.add_argument("--delay", default=None, help="computation delay of the sampled loop in samples (with --sampled): 0 | 1")
    p.add_argument("--scenario", default="step", help="step | ramp | start | lap")
    p.add_argument("--amplitude", default=None, help="motor-speed step [rad/s] (scenario step only; default 1.0)")
    p.add_argument("--duration", default=None, help="simulated time [s] (default: scenario's)")
    p.add_argument("--no-friction", action="store_true", help="switch eq 6.9 off")
    p.add_argument("--trolley", action="store_true", help="tow the off-centre load (beyond the excerpt)")
    p.add_argument("--set", action="append", default=None, metavar="NAME=VALUE", help="override a parameter (source units)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plots", default=None, metavar="DIR", help="write the time-history plot here")
    p.add_argument("--video", default=None, metavar="FILE", help="render the run to an mp4 (OSMesa)")


def _choice(name, value, allowed):
    v = str(value)
    if v not in allowed:
        raise ParameterError(name, value, "one of " + ", ".join(allowed))
    return v


def run(args: argparse.Namespace) -> dict:
    """Handler of ``mjarm run agv``: one scenario under one controller; returns the JSON object."""
    from ..params import apply_set_arguments
    controller = _choice("--controller", getattr(args, "controller", "2"), CONTROLLERS)
    scenario = _choice("--scenario", getattr(args, "scenario", "step"), SCENARIOS)
    sampled = bool(getattr(args, "sampled", False))
    for opt, val in (("--method", getattr(args, "method", None)), ("--delay", getattr(args, "delay", None))):
        if val is not None and not sampled:
            raise ParameterError(opt, val, "only with --sampled (the continuous loop has no discretization)")
    method = _choice("--method", getattr(args, "method", None) or "tustin", ref.DISCRETIZATIONS)
    delay = int(_choice("--delay", getattr(args, "delay", None) or "0", ("0", "1")))
    if sampled and controller == "centralized":
        raise ParameterError("--sampled", True, "only with --controller 1 or 2 (the centralized loop runs every step)")
    (ps,) = apply_set_arguments(getattr(args, "set", None), PUBLISHED)
    amp_given = getattr(args, "amplitude", None)
    if amp_given is not None and scenario != "step":
        raise ParameterError("--amplitude", amp_given, f"only with --scenario step (scenario {scenario} has its own profile)")
    amplitude = check_finite_number("--amplitude", 1.0 if amp_given is None else amp_given, lo=-400.0, hi=400.0)
    dur_arg = getattr(args, "duration", None)
    friction = not getattr(args, "no_friction", False)
    trolley = bool(getattr(args, "trolley", False))
    if not trolley:
        refuse_overrides(ps, PUBLISHED, ("m_trolley", "x_trolley", "y_trolley"), "the trolley's: add --trolley")
    if not friction:
        refuse_overrides(ps, PUBLISHED, ("beta_L", "beta_R", "tau_c"), "the friction model's, which --no-friction removes")
    if not sampled:
        refuse_overrides(ps, PUBLISHED, ("Ts",), "the sample time of the --sampled loop")
    if scenario == "step":
        reference, default_dur = StepReference(amplitude), (0.4 if controller == "1" else 1.5)
        if sampled:
            default_dur = 2.0
    elif scenario in ("ramp", "start"):
        prof = (ref.Trapezoid(v=ps.si("v_start"), acc=ps.si("acc_start")) if scenario == "ramp"
                else ref.StraightStart(v=ps.si("v_start"), acc=ps.si("acc_start")))
        reference, default_dur = _motor_ref(ps, prof), prof.duration
    else:
        prof = ref.Lap(v=ps.si("v_lap"), acc=ps.si("acc_start"))
        reference, default_dur = _motor_ref(ps, prof), prof.duration
    duration = default_dur if dur_arg is None else check_finite_number("--duration", dur_arg, lo=0.0, hi=120.0, lo_open=True)
    t0 = time.perf_counter()
    model, tr = run_loop(ps, controller=controller, sampled=sampled, method=method, delay=delay, reference=reference,
                         duration=duration, friction=friction, trolley=trolley, record_every=10,
                         split=(scenario == "lap"))
    wall = time.perf_counter() - t0
    e = tr["reference"] - tr["motor_speed"]
    b = tr["body"]
    metrics = {"max_abs_speed_error": float(np.abs(e).max()), "final_speed_error": e[-1].tolist(),
               "final_motor_speed": tr["motor_speed"][-1].tolist(), "peak_current": float(np.abs(tr["current"]).max()),
               "peak_voltage": float(np.abs(tr["voltage"]).max()), "final_pose": b[-1, :3].tolist(),
               "final_v": float(b[-1, 3]), "final_w": float(b[-1, 4]), "duration": duration, "wall_time": wall}
    if scenario == "step" and amplitude != 0:
        sm = ref.step_metrics(tr.t, tr["motor_speed"][:, 0], yfinal=amplitude)
        metrics.update(overshoot_pct=sm.overshoot_pct, tr_0_100=sm.tr_0_100, ts_2pct=sm.ts_2pct)
        if controller in ("1", "2") and not sampled:
            metrics["max_diff_vs_linear"] = float(np.abs(tr["motor_speed"][:, 0] / amplitude
                                                         - linear_prediction(ps, int(controller), tr.t)).max())
    if scenario == "lap":
        sp = tr["split"]
        ms = tr["motor_speed"]
        dt = np.diff(tr.t, prepend=tr.t[0])
        metrics["efficiency"] = float(np.sum(np.sum(sp[:, 3] * ms, 1) * dt) / np.sum(np.sum(sp[:, 0] * ms, 1) * dt))
        metrics["mean_abs_torque_share"] = {k: float(np.mean(np.abs(sp[:, i]))) for i, k in
                                            enumerate(("total", "friction", "inertial", "traction"))}
    out = {"system": SYSTEM, "params": ps.as_dict(),
           "options": {"controller": controller, "sampled": sampled, "method": method, "delay": delay,
                       "scenario": scenario, "friction": friction, "trolley": trolley},
           "metrics": metrics,
           "units": {"max_abs_speed_error": "rad/s", "final_speed_error": "rad/s", "final_motor_speed": "rad/s",
                     "peak_current": "A", "peak_voltage": "V", "final_pose": "m, m, rad", "final_v": "m/s",
                     "final_w": "rad/s", "duration": "s", "wall_time": "s", "overshoot_pct": "%", "tr_0_100": "s",
                     "ts_2pct": "s", "max_diff_vs_linear": "fraction of the step", "efficiency": "-",
                     "mean_abs_torque_share": "N m (motor side)"}}
    plots_dir = getattr(args, "plots", None)
    if plots_dir:
        fig, ax = plots.new_figure(2, 1, figsize=(7, 6), sharex=True)
        for j, side in enumerate(("left", "right")):
            ax[0, 0].plot(tr.t, tr["motor_speed"][:, j], color=plots.AXIS_COLORS[j], label=f"{side} motor")
            ax[0, 0].plot(tr.t, tr["reference"][:, j], "--", color=plots.AXIS_COLORS[j], lw=0.8, label=f"{side} reference")
            ax[1, 0].plot(tr.t, tr["current"][:, j], color=plots.AXIS_COLORS[j], label=f"{side} current")
        ax[0, 0].set_ylabel("motor speed [rad/s]")
        ax[1, 0].set_ylabel("armature current [A]")
        ax[1, 0].set_xlabel("t [s]")
        ax[0, 0].legend(fontsize=7)
        ax[1, 0].legend(fontsize=7)
        ax[0, 0].set_title(f"agv: controller {controller}{' sampled' if sampled else ''}, {scenario}")
        out["plots"] = [str(plots.save(fig, Path(plots_dir) / f"agv_run_{scenario}_{controller}.png"))]
    video = getattr(args, "video", None)
    if video:
        from ..render import render_states
        out["video"] = render_states(model, tr.t, _replay_qpos(model, tr), video, camera="overview",
                                     time_scale=1.0, label=f"Agilino, {scenario}")
    return out


def summarize(out: dict) -> str:
    m, o = out["metrics"], out["options"]
    lines = [f"agv (seed 004): controller {o['controller']}{' sampled (' + o['method'] + ', delay ' + str(o['delay']) + ')' if o['sampled'] else ''}, "
             f"scenario {o['scenario']}, friction {'on' if o['friction'] else 'off'}{', trolley' if o['trolley'] else ''}",
             f"  max |speed error|   {m['max_abs_speed_error']:.4g} rad/s",
             f"  final motor speeds  {m['final_motor_speed'][0]:.4g}, {m['final_motor_speed'][1]:.4g} rad/s",
             f"  peak current        {m['peak_current']:.4g} A   peak voltage {m['peak_voltage']:.4g} V"]
    if "overshoot_pct" in m:
        lines.append(f"  overshoot {m['overshoot_pct']:.3g} %  tr(0-100%) {m['tr_0_100']:.4g} s  ts(2%) {m['ts_2pct']:.4g} s")
    if "max_diff_vs_linear" in m:
        lines.append(f"  max |MuJoCo - linear| {m['max_diff_vs_linear']:.3g} of the step")
    if "efficiency" in m:
        lines.append(f"  transmission efficiency over the lap {m['efficiency']:.2%}")
    return "\n".join(lines)


def bench_cases():
    """``mjarm bench``: controller 2's motor-speed step without friction (MuJoCo, wheels on the floor) vs the
    linear closed loop (python-control), the pair the ``steps`` experiment cross-validates."""
    ps = PUBLISHED
    model = lambda: build_model(ps, friction=False)[0]      # noqa: E731
    h = build_spec(ps, friction=False).option.timestep     # the step the run takes (no compile, no settling)
    d = derived(ps)
    loop = ref.controller(2, Kcw=ps.si("Kcw")) * ref.motor_plant(Jt=d["J_straight"], Ra=d["Ra"], La=d["La"],
                                                                 Kw=ps.si("Kw"), Km=ps.si("Km"))
    return [BenchCase(
        system=SYSTEM, name="speed step, controller 2", duration_s=0.5, model=model,
        run_what="continuous controller 2, dcmotor, contacts (run_loop)",
        run=lambda T: run_loop(ps, controller="2", reference=StepReference(1.0), duration=T, friction=False),
        reference_what="linear closed loop C2·P evaluated in closed (modal) form at every MuJoCo step "
                       "(reference.agv.closed_loop_step, as linear_prediction)",
        reference=lambda T: ref.closed_loop_step(loop, t_end=T, n=int(round(T / h)) + 1),
        reference_closed_form=True)]


register_system(System(name=SYSTEM, title="Differential-drive AGV 'Agilino': geared motors, friction, velocity loop",
                       source=SRC, add_run_arguments=add_run_arguments, run=run, summarize=summarize,
                       bench=bench_cases))
