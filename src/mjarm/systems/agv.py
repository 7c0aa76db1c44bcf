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
    (Kcw = 23.75 is printed exactly).  The corners of the box bound each entry (monotone in each input
    over so small a box — checked by the mid-edge points below).
    """
    lo, hi = {}, {}
    tm, ta, kw = ps.si("tau_mec"), ps.si("tau_arm"), ps.si("Kw")
    for dtm in (-0.05e-3, 0.0, 0.05e-3):
        for dta in (-0.005e-3, 0.0, 0.005e-3):
            for dkw in (-0.0005, 0.0, 0.0005):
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
    P_, G_ = np.meshgrid(np.linspace(-360, 0, 721), np.linspace(-40, 40, 801))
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
    _cmp(res, "b1", "eqs 7.13-7.14", "half-track b1 from Jb (vs the value from Jc)", "m", d["b1"], d["b1_from_Jb"],
         atol=0.25 * (0.05 / 0.3) / 2 * 1.05,
         note="b1 from Jb = 0.3 +- 0.05 spans [0.2348, 0.2617] m: contains 0.25 (E004-01)", errata="E004-01")
    _cmp(res, "Jb0", "eq 7.15 text", "motor-side main inertia Jb/n^2", "kg m^2", 4.8e-4, d["Jb0"], atol=5e-6,
         errata="E004-01", note="0.3/625 = 4.8e-4 exactly; the exact Jb gives 4.735e-4")
    _cmp(res, "Jt", "eq 7.16 text", "total motor-side inertia Jt", "kg m^2", 8.077e-4, d["Jt_rounded"], atol=5e-8,
         vt=d["Jt_exact"], note="value: with the printed Jb0; value_text_params: exact b1 = 0.25 (8.012e-4)")
    _cmp(res, "tau_mec", "eq 7.19", "tau_mec = Jt Ra/(Kw Km) with the derived Ra", "ms", 4.0,
         1e3 * d["Ra"] * ps.si("Jt_printed") / (ps.si("Kw") * ps.si("Km")), rtol=1e-12,
         note=f"Ra = {d['Ra']:.6g} ohm, La = {d['La']:.6g} H derived from tau_mec, tau_arm with Km = Kw (E004-05)",
         errata="E004-05")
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
