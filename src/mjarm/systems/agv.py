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
from ..params import P, ParamSet
from ..reference import agv as ref
from ..registry import ExperimentContext, System, experiment, register_system
from ..results import Comparison, ExperimentResult
from ..sim import Signal, simulate

SRC = "seed 004"
SYSTEM = "agv"
WHEELS = ("wheel_left", "wheel_right")
MOTORS = ("motor_left", "motor_right")
G = 9.81

# ----------------------------------------------------------------------------------------------------
# Parameters
# ----------------------------------------------------------------------------------------------------
_PARAMS = [
    P("M", 57.9, "kg", 1, "kg", f"{SRC}, §7.1 (single-block model)"),
    P("J", 3.78, "kg m^2", 1, "kg m^2", f"{SRC}, §7.1", "vertical (yaw) inertia about the mass centre (eq 7.1)"),
    P("R", 0.1, "m", 1, "m", f"{SRC}, eq 7.4 text", lo=0, lo_open=True),
    P("n", 25, "-", 1, "-", f"{SRC}, §7.1 after eq 7.14", lo=1),
    P("Jb_printed", 0.3, "kg m^2", 1, "kg m^2", f"{SRC}, eq 7.13 text", "printed rounded; b1 = 0.25 gives 0.29595"),
    P("Jc_printed", -6.45e-3, "kg m^2", 1, "kg m^2", f"{SRC}, eq 7.14 text", "exact for b1 = 0.25 m", lo=None),
    P("Jb0_printed", 4.8e-4, "kg m^2", 1, "kg m^2", f"{SRC}, eq 7.15 text", "= 0.3/25^2"),
    P("JGB", 1.387e-4, "kg m^2", 1, "kg m^2", f"{SRC}, eq 7.16 text", "gearbox inertia, motor side"),
    P("JM", 1.89e-4, "kg m^2", 1, "kg m^2", f"{SRC}, eq 7.16 text", "motor rotor inertia"),
    P("Jt_printed", 8.077e-4, "kg m^2", 1, "kg m^2", f"{SRC}, eq 7.16 text", "= 4.8e-4 + JGB + JM"),
    P("Kw", 0.095, "V s/rad", 1, "V s/rad", f"{SRC}, eq 7.22", "speed constant (back-emf)"),
    P("Km", 0.095, "N m/A", 1, "N m/A", f"{SRC}, §7.4 (Simulink model text)",
      "not printed as a number: 'the total torque is obtained multiplying the motor speed constant for the "
      "current' -> Km = Kw in SI (E004-05)"),
    P("tau_mec", 4.0, "ms", 1e-3, "s", f"{SRC}, eq 7.19 text", lo=0, lo_open=True),
    P("tau_arm", 2.73, "ms", 1e-3, "s", f"{SRC}, eq 7.19 text", lo=0, lo_open=True),
    P("beta_L", 0.0029, "N m s/rad", 1, "N m s/rad", f"{SRC}, eq 6.9 (tau_a1tot)", "left transmission, motor side"),
    P("beta_R", 0.0032, "N m s/rad", 1, "N m s/rad", f"{SRC}, eq 6.9 (tau_a2tot)", "right transmission, motor side"),
    P("tau_c", 0.207, "N m", 1, "N m", f"{SRC}, eq 6.9", "Coulomb part, both sides, motor side"),
    P("Ts", 50, "ms", 1e-3, "s", f"{SRC}, §7.3", lo=0, lo_open=True),
    P("N_samples", 10, "-", 1, "-", f"{SRC}, §7.3"),
    P("Kcw", 23.75, "V/rad", 1, "V/rad", f"{SRC}, eqs 7.22, 7.29"),
    P("R0", 250, "rad/s^2", 1, "rad/s^2", f"{SRC}, §7.3 / eq 7.22", "printed -250 (a braking ramp)"),
    P("ebar", 1.0, "rad/s", 1, "rad/s", f"{SRC}, §7.3", lo=0, lo_open=True),
    P("overshoot", 1.0, "%", 1e-2, "-", f"{SRC}, eq 7.23", lo=0, lo_open=True, hi=100),
    P("tr_req", 0.2, "s", 1, "s", f"{SRC}, eq 7.23", lo=0, lo_open=True),
    P("ts_req", 0.5, "s", 1, "s", f"{SRC}, eq 7.23", lo=0, lo_open=True),
    P("v_lap", 0.3, "m/s", 1, "m/s", f"{SRC}, §6 (lap, Fig 6.4)", lo=0, lo_open=True, hi=2.0),
    P("acc_start", 1.0, "m/s^2", 1, "m/s^2", f"{SRC}, §7.4 (straight start)", lo=0, lo_open=True, hi=5.0),
    P("v_start", 0.5, "m/s", 1, "m/s", f"{SRC}, §7.4 (straight start)", lo=0, lo_open=True, hi=2.0),
    # ours, not the source's: the MuJoCo wheel bodies and the towed trolley
    P("m_wheel", 0.2, "kg", 1, "kg", "mjarm (not in source)", "wheel body mass, subtracted from the chassis"),
    P("I_wheel", 1e-4, "kg m^2", 1, "kg m^2", "mjarm (not in source)",
      "wheel spin inertia, neglected by the thesis (eq 7.4); 1.6e-7 kg m^2 at the motor (0.02 % of Jt)",
      lo=0, lo_open=True),
    P("m_trolley", 40.0, "kg", 1, "kg", "mjarm (beyond the excerpt, §7.1 'pull libraries and tracks')"),
    P("x_trolley", -0.45, "m", 1, "m", "mjarm (beyond the excerpt)", "trolley mass position, body frame", lo=-1.0, hi=1.0),
    P("y_trolley", 0.12, "m", 1, "m", "mjarm (beyond the excerpt)", "lateral offset of the load", lo=-0.5, hi=0.5),
]
PUBLISHED = ParamSet("published", _PARAMS, description="seed 004 as printed (chs. 6-7)")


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
    for _ in range(int(0.3 / model.opt.timestep)):
        mujoco.mj_step(model, data)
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

    The controller C(s) is discretized at ``period`` with ``method``.  ``period`` equal to the physics
    step is the "continuous" loop; ``period = Ts`` the sampled one: the speed is sampled at t_k = k Ts
    and the voltage held until t_k+1 (zero-order hold); ``delay=1`` applies u_k one sample later
    (computation delay).

    Args:
        reference: ``reference(t) -> (2,)`` motor-speed references [rad/s] (left, right).
    """

    def __init__(self, C, *, period: float, method: str = "tustin", delay: int = 0, reference=None,
                 drive_scale: float = 1.0):
        Cz = ref.discretize(C, period, method)
        self.A, self.B, self.C, self.D = ref.ss_arrays(Cz)
        self.period, self.delay = period, int(delay)
        self.reference = reference
        self.scale = drive_scale

    def reset(self, model, data):
        self.drive = DCMotorDrive(model, MOTORS, voltage_scale=self.scale)
        self.enc = JointEncoders(model, MOTORS)
        self.x = np.zeros((self.A.shape[0], 2))
        self.every = max(1, int(round(self.period / model.opt.timestep)))
        self.k = 0
        self.u = np.zeros(2)
        self.pending = np.zeros(2)

    def __call__(self, model, data):
        if self.k % self.every == 0:
            e = self.reference(data.time) - self.enc.rate(data)
            y = (self.C @ self.x)[0] + self.D[0, 0] * e
            self.x = self.A @ self.x + self.B @ e[None, :]
            if self.delay:
                self.u, self.pending = self.pending, y
            else:
                self.u = y
            self.drive.apply(data, self.u)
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
        self.d = d
        self.drive = DCMotorDrive(model, MOTORS)
        self.enc = JointEncoders(model, MOTORS)
        self.n = self.ps.si("n")
        self.int_e = np.zeros(2)
        self.h = model.opt.timestep
        self.kpi = d["La"] * self.w_current
        self.beta = np.array([self.ps.si("beta_L"), self.ps.si("beta_R")])

    def __call__(self, model, data):
        n, d, ps = self.n, self.d, self.ps
        phim = self.enc.rate(data)
        phi = phim / n
        rm, am = self.reference(data.time)          # motor-side speed and acceleration references
        e = rm / n - phi
        self.int_e += e * self.h
        Mphi, tau_n = ref.wheel_dynamics(phi, M=self.inertia["M"], J=self.inertia["J"], R=ps.si("R"),
                                         b1=d["b1"], xm=self.inertia["xm"], ym=self.inertia["ym"])
        Mt = Mphi + (n**2 * d["Jmg"] + ps.si("I_wheel")) * np.eye(2)
        tau_w = Mt @ (am / n + self.kv * e + self.ki * self.int_e) + tau_n
        tau_m = tau_w / n
        if self.friction_ff:
            tau_m = tau_m + ref.friction_torque(phim, viscous=self.beta, coulomb=ps.si("tau_c"), smooth=0.5)
        ia_ref = tau_m / ps.si("Km")
        ia = self.drive.current(data)
        va = d["Ra"] * ia_ref + ps.si("Kw") * phim + self.kpi * (ia_ref - ia)
        self.drive.apply(data, va)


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
              reading="corner", t_end=3.0) -> dict:
    """One Table 7.2/7.3 column recomputed: frequency figures on one plant form, step figures on another."""
    C = ref.controller(which, Kcw=ps.si("Kcw"), reading=reading)
    lm = ref.loop_metrics(C * plant_tf(ps, plant_form_freq))
    t, y = ref.closed_loop_step(C * plant_tf(ps, plant_form_time), t_end=t_end)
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
