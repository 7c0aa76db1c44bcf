"""Domain ``flexible``: the single flexible link on an electrohydraulic rotary actuator (seed 002).

The plant is exactly the experiments' physical arm: :func:`mjarm.systems.flexible.physical_model`
(``models/flexible_link`` scene: the 1 m double steel bar as a Hencky bar chain of 16 cells, the tip
payload, implicitfast at 0.2 ms = :data:`mjarm.systems.flexible.TIMESTEP`), the hub driven through
:class:`mjarm.systems.flexible_hydraulics.HydraulicServoDrive` (servovalve + rotary motor, eqs
2.9-2.11).  MuJoCo has no hydraulic actuator, so the load pressure P_L is the drive's own state: the
Physics advances it before every physics step (``Physics.step``) at the held valve current, and
``initialize_episode`` resets it; ``physics.get_state()`` appends it to MuJoCo's state and
``physics.copy()`` carries it.

``params``: the program's constants (:data:`mjarm.systems.flexible.PROGRAM`, "as-run") set the
hydraulics (:func:`mjarm.systems.flexible.hydraulic_params`); the beam comes from the model folder and
Table 1, as in ``run_physical``.

Action
    The servovalve current [mA], shape (1,), bounded by the valve saturation ±15 mA (seed 002
    ch. IV.F); values outside are clipped, as the valve saturates.
Control timestep
    0.2 ms, the physics step: the thesis' computed-torque law and inverse hydraulics (3.11, 3.13)
    are continuous (evaluated in the program's derivative section; DELT = 6 ms is its Adams
    integration step, not a sampling period), and mjarm's hub servo runs every step too.
Observations (each float64, shape (1,))
    ``hub_angle`` θ [rad] (positive up), ``hub_rate`` θ̇ [rad/s], ``tip_deflection`` V [m] (normal
    to the hub line, strain-gauge/camera measurable), ``tip_deflection_rate`` V̇ [m/s],
    ``tip_angle`` Φ = θ + V/L [rad] (eq. 2.6), ``load_pressure`` P_L [Pa].  With the default
    ``legacy_step=True`` they are computed from up-to-date kinematics; with ``legacy_step=False``
    the tip quantities are one physics step old, exactly what the controllers of
    :func:`mjarm.systems.flexible.run_physical` see (its loop reads them after ``mj_step``).
Reward
    ``rewards.tolerance(|Φ − Φ_d|, bounds=(0, 2 % of the move), margin=the move, gaussian,
    value_at_margin=0.1)``; the 2 % band is :func:`mjarm.systems.flexible.motion_metrics`'.  In [0, 1].
Termination
    Time limit 5 s (the program's FINTIM, App. B), discount 1; early, discount 0, when the arm has
    diverged by ``run_physical``'s test: a non-finite state, |θ| ≥ 20 rad or |V| ≥ 2 L.

Tasks
    ``move``          the tip from rest (static sag at θ = 0, P_L holding the arm) to Φ_d = 1 rad,
                      no payload (ch. IV).
    ``payload_move``  the same with the heaviest payload, 4.233 kg (Tables 5-6).
"""
from __future__ import annotations

import collections
import copy
import math
import types

import mujoco
import numpy as np
from dm_control.utils import containers

from ..errors import check_finite_number
from ..systems import flexible as flx
from ..systems.flexible_hydraulics import HydraulicServoDrive
from . import _common

DOMAIN = "flexible"
SUITE = containers.TaggedTasks()

PHYSICS_TIMESTEP = flx.TIMESTEP                   # 0.2 ms
CONTROL_TIMESTEP = PHYSICS_TIMESTEP
TIME_LIMIT = 5.0                                 # s, FINTIM (App. B CONTROL)
TARGET = 1.0                                     # rad, the thesis' 1 rad move
PAYLOAD = flx.LOADS[-1]                          # 4.233 kg
BAND_FRACTION = 0.02                             # motion_metrics' settling band
PARAM_SETS = {"as-run": flx.PROGRAM}


class Physics(_common.Physics):
    """The flexible link (attached: ``params``, ``load_kg``, ``drive``, the rest state).

    The hydraulic drive's pressure is advanced before every physics step at the held valve current.
    """

    @classmethod
    def from_load(cls, load_kg: float = 0.0, p=flx.PROGRAM, *, timestep: float = PHYSICS_TIMESTEP) -> "Physics":
        model = flx.physical_model(load_kg, timestep=timestep)
        d0 = flx.static_equilibrium(model, 0.0)
        hub_dof = int(model.jnt_dofadr[model.joint("hub").id])
        hold = float(d0.qfrc_bias[hub_dof])
        drive = HydraulicServoDrive(model, params=flx.hydraulic_params(p), saturate=True)
        return cls.from_mj_model(model, params=p, load_kg=float(load_kg), drive=drive,
                                 rest_qpos=d0.qpos.copy(), hold_torque=hold, held_current=np.zeros(1))

    def copy(self, share_model: bool = False) -> "Physics":
        new = super().copy(share_model=share_model)
        new.drive = copy.copy(self.drive)              # the pressure is the drive's state
        new.held_current = self.held_current.copy()
        new._attached = dict(new._attached, drive=new.drive, held_current=new.held_current)
        return new

    def get_state(self, sig=None) -> np.ndarray:
        """dm_control's physics state with the load pressure P_L [Pa] appended (``sig=None``); with a
        ``sig``, MuJoCo's ``mj_getState`` only."""
        s = super().get_state(sig)
        return s if sig is not None else np.append(s, self.drive.state(self.mj_data))

    def set_state(self, physics_state, sig=None) -> None:
        """Inverse of :meth:`get_state` (the last entry is P_L when ``sig`` is None)."""
        if sig is not None:
            return super().set_state(physics_state, sig)
        physics_state = np.asarray(physics_state, float)
        n = self.drive.nstate
        super().set_state(physics_state[:-n])
        self.drive.set_state(self.mj_data, physics_state[-n:])

    # -- the hydraulic actuator inside the step -----------------------------------------------
    def step(self, nstep: int = 1) -> None:
        m, d = self.mj_model, self.mj_data
        with self.check_invalid_state():
            for _ in range(nstep):
                self.drive.apply(d, self.held_current)
                mujoco.mj_step(m, d)
            if self.legacy_step:
                mujoco.mj_step1(m, d)                  # up-to-date kinematics for the observations

    def reset_to_rest(self) -> None:
        """The static sag at θ = 0 with the load pressure holding the arm (as ``run_physical`` starts)."""
        self.reset_to_home()
        self.mj_data.qpos[:] = self.rest_qpos
        self.held_current[:] = 0.0
        self.drive.reset(self.mj_data, self.drive.p.pressure_for_torque(self.hold_torque))

    @property
    def current_limit_mA(self) -> float:
        return self.drive.p.I_max

    def set_valve_current(self, current_mA) -> np.ndarray:
        """Hold ``current_mA`` [mA], clipped to ±15 mA (valve saturation), over the next step(s)."""
        i = np.minimum(np.maximum(np.asarray(current_mA, float).reshape(1), -self.current_limit_mA),
                       self.current_limit_mA)
        self.held_current[:] = i
        return i

    def valve_current(self) -> np.ndarray:
        """The valve current now held [mA], shape (1,)."""
        return self.held_current.copy()

    def load_pressure(self) -> np.ndarray:
        """P_L [Pa], shape (1,)."""
        return self.drive.state(self.mj_data)

    def tip_coordinates(self):
        """(θ, θ̇, V, V̇, Φ) from :class:`mjarm.systems.flexible.TipCoordinates` (one per model)."""
        model = self.mj_model
        tc = getattr(self, "_tip", None)
        if tc is None or tc.model is not model:         # a reloaded physics has a new model
            tc = self._tip = flx.TipCoordinates(model)
        return tc(self.mj_data)

    def tip_angle(self) -> float:
        """Φ = θ + V/L [rad]."""
        return self.tip_coordinates()[4]


class Move(_common.Task):
    """Move the tip angle Φ from rest to ``target`` [rad] and hold it."""

    def __init__(self, *, target: float = TARGET, random=None):
        self.target = check_finite_number("target", target, lo=-3.0, hi=3.0)
        self._phi0 = 0.0
        self._coords = (0.0,) * 5
        super().__init__(random=random)

    def initialize_episode(self, physics: Physics):
        physics.reset_to_rest()
        mujoco.mj_forward(physics.mj_model, physics.mj_data)
        self._phi0 = physics.tip_angle()
        super().initialize_episode(physics)

    def action_spec(self, physics: Physics):
        lim = physics.current_limit_mA
        return _common.bounded_action_spec(["hub_valve"], -lim, lim)

    def before_step(self, action, physics: Physics):
        physics.set_valve_current(self.checked_action(action, 1))

    def after_step(self, physics: Physics):
        self._coords = physics.tip_coordinates()
        super().after_step(physics)

    def get_observation(self, physics: Physics):
        th, thd, V, Vd, phi = self._coords
        obs = collections.OrderedDict()
        obs["hub_angle"] = np.array([th])
        obs["hub_rate"] = np.array([thd])
        obs["tip_deflection"] = np.array([V])
        obs["tip_deflection_rate"] = np.array([Vd])
        obs["tip_angle"] = np.array([phi])
        obs["load_pressure"] = physics.load_pressure()
        return obs

    def get_reward(self, physics: Physics) -> float:
        move = max(abs(self.target - self._phi0), 1e-6)
        return _common.tolerance_reward(self._coords[4] - self.target, band=BAND_FRACTION * move, margin=move)

    def get_termination(self, physics: Physics):
        th, _, V, _, _ = self._coords
        if not (math.isfinite(th) and math.isfinite(V) and abs(th) < 20 and abs(V) < 2 * flx.TABLE1.si("L")):
            return 0.0
        return None


def _make(params, load, target, random, environment_kwargs):
    p = _common.resolve_params(params, PARAM_SETS, flx.PROGRAM)
    physics = Physics.from_load(check_finite_number("load", load, lo=0.0, hi=flx.LOAD_MAX_KG), p)
    return _common.make_environment(physics, Move(target=target, random=random),
                                    defaults={"time_limit": TIME_LIMIT, "control_timestep": CONTROL_TIMESTEP},
                                    environment_kwargs=environment_kwargs)


@SUITE.add("thesis")
def move(params=None, *, random=None, environment_kwargs=None, target=TARGET, load=0.0):
    """The 1 rad tip move, no payload (seed 002 ch. IV); 5 s.  Options: ``target`` [rad], ``load`` [kg]."""
    return _make(params, load, target, random, environment_kwargs)


@SUITE.add("thesis")
def payload_move(params=None, *, random=None, environment_kwargs=None, target=TARGET, load=PAYLOAD):
    """The 1 rad tip move with the 4.233 kg payload (seed 002 Tables 5-6); 5 s."""
    return _make(params, load, target, random, environment_kwargs)


# ----------------------------------------------------------------------------------------------
# Policies: the thesis' computed torque + inverse hydraulics, and mjarm's shaped hub servo
# ----------------------------------------------------------------------------------------------
class ThesisPolicy:
    """The thesis controller (3.11) + inverse hydraulics (3.13) on the observation, as
    :class:`mjarm.systems.flexible.ThesisControllerPhysical` computes it (the program's ERLS model
    for the same payload; Kv, Kp of Table 3's third row by default).  It destabilises the physical
    arm (a right-half-plane zero of τ → Φ, errata E002-11): expect the divergence termination."""

    def __init__(self, env, *, kv: float = 8.0, kp: float = 16.0):
        from ..reference import flexible_erls as erls
        self.m = erls.ErlsModel(env.physics.load_kg, load_coriolis="physical")   # as ThesisControllerPhysical
        self.target, self.kv, self.kp = env.task.target, kv, kp

    def __call__(self, time_step) -> np.ndarray:
        o = time_step.observation
        th, thd = float(o["hub_angle"][0]), float(o["hub_rate"][0])
        T = self.m.required_torque(th, thd, float(o["tip_deflection"][0]), float(o["tip_deflection_rate"][0]),
                                   self.target, self.kv, self.kp)[0]
        return np.array([self.m.required_current(T, float(o["load_pressure"][0]), thd)])


class _ObservedDrive:
    """Duck-typed drive for :class:`~mjarm.systems.flexible.ShapedHubServo`: its ``p`` and the observed
    ``PL``; ``apply`` keeps the current so the policy can return it."""

    def __init__(self, p):
        self.p, self.PL, self.out = p, 0.0, np.zeros(1)

    def apply(self, view, current_mA):
        self.out[0] = current_mA


class ShapedServoPolicy:
    """mjarm's collocated hub servo with a ZV-shaped quintic reference
    (:class:`mjarm.systems.flexible.ShapedHubServo`, the controller of ``run_physical(controller="shaped")``),
    unchanged, fed from the observation.  Its design (hub target for the tip target, clamped first
    frequency, holding torque) is computed from the plant model once, as ``run_physical`` does."""

    def __init__(self, env, *, move_time: float = 2.0, shaping: bool = True):
        phys: Physics = env.physics
        model = phys.mj_model
        th_star = flx.hub_angle_for_tip(model, env.task.target)
        w1 = flx.clamped_frequency_at(model, th_star)
        self.drive = _ObservedDrive(phys.drive.p)
        self.servo = flx.ShapedHubServo(self.drive, theta0=0.0, theta_star=th_star, omega1=w1, move_time=move_time,
                                        shaping=shaping, hold_torque=phys.hold_torque)
        self.servo.qadr = 0
        self.dt = env.control_timestep()
        self._view = types.SimpleNamespace(time=0.0, qpos=None)

    def __call__(self, time_step) -> np.ndarray:
        o = time_step.observation
        v = self._view
        v.time = 0.0 if time_step.first() else v.time + self.dt
        v.qpos = o["hub_angle"]
        self.drive.PL = float(o["load_pressure"][0])
        self.servo(None, v)
        return self.drive.out.copy()


def thesis_policy(env, **kw) -> ThesisPolicy:
    return ThesisPolicy(env, **kw)


def shaped_policy(env, **kw) -> ShapedServoPolicy:
    return ShapedServoPolicy(env, **kw)


def run_episode(env, policy, *, record_every: int = 25) -> flx.PhysicalRun:
    """One episode as a :class:`mjarm.systems.flexible.PhysicalRun` (``run_physical``'s record: every
    ``record_every`` steps and t = 0; ``current`` the valve current held over the step before, 0 first)."""
    phys: Physics = env.physics
    rows = {k: [] for k in ("t", "theta", "V", "phi", "current", "torque", "PL", "qpos")}
    held = 0.0

    def record(ts):
        o = ts.observation
        rows["t"].append(phys.data.time)
        rows["theta"].append(o["hub_angle"][0])
        rows["V"].append(o["tip_deflection"][0])
        rows["phi"].append(o["tip_angle"][0])
        rows["current"].append(held)
        rows["torque"].append(phys.mj_data.ctrl[0])
        rows["PL"].append(o["load_pressure"][0])
        rows["qpos"].append(phys.mj_data.qpos.copy())

    ts = env.reset()
    record(ts)
    k = 0
    while not ts.last():
        action = policy(ts)
        ts = env.step(action)
        held = float(phys.valve_current()[0])
        k += 1
        if k % record_every == 0 or ts.last():
            record(ts)
    a = {k_: np.array(v) for k_, v in rows.items()}
    return flx.PhysicalRun(t=a["t"], theta=a["theta"], V=a["V"], phi=a["phi"], current=a["current"],
                           torque=a["torque"], PL=a["PL"], qpos=a["qpos"],
                           diverged_at=float(phys.data.time) if ts.discount == 0.0 else None,
                           meta={"load_kg": phys.load_kg, "engine": "mjarm.suite", "discount": ts.discount})
