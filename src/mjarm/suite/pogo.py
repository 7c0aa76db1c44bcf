"""Domain ``pogo``: RoboPogo, the reaction-wheel inverted pendulum of seed 003.

The plant is exactly the experiments' one: :func:`mjarm.systems.pogo.build_spec` (``models/pogo``
with its scene, the as-run or published :class:`~mjarm.params.ParamSet`, Euler at 0.5 ms), hinges
``foot`` (α1, rod angle, 0 = upright) and ``wheel_spin`` (α2, wheel relative to the rod), one native
``<dcmotor>`` through the gearbox κ, driven through :class:`~mjarm.actuators.DCMotorDrive`.

Action
    The wheel motor's terminal voltage [V], shape (1,), bounded by the supply ±Vmax = ±24 V
    (seed 003 sec. 2.1, appendix A2 'Vmax = 24'); values outside are clipped (the amplifier
    saturates at the supply).
Control timestep
    Ts = 10 ms, the report's discrete-time control sample time (appendix A2 'Ts = 1/100'): 20
    physics steps per action, the voltage held (ZOH) in between, as
    :class:`mjarm.systems.pogo.SampledController` does.
Observations (``OrderedDict``, each float64 of shape (1,) unless stated)
    ``rod_angle`` α1 [rad] (the true tilt; the report's sensors estimate it from the accelerometer);
    ``rod_rate`` α̇1 [rad/s] (what the gyro measures); ``wheel_angle`` α2 [rad] and ``wheel_rate``
    α̇2 [rad/s] (the wheel-shaft encoder, motor angle / κ); ``current`` the armature current [A];
    ``accelerometer`` the IMU's specific force in the rod frame [m/s²], shape (3,) (x: the
    tangential channel the report's tilt estimate uses; as MuJoCo computes it in the last step).
Reward
    ``rewards.tolerance(|α1|, bounds=(0, 1°), margin=α_feas, gaussian, value_at_margin=0.1)``:
    1 within the 1° band :func:`mjarm.systems.pogo.recovery_metrics` uses, 0.1 at the feasibility
    angle α_feas beyond it.  In [0, 1].
Termination
    Time limit 4 s (``run_recovery``'s duration), discount 1; early, discount 0, when the pendulum
    has fallen: |α1| > 90° (``recovery_metrics``' "fell").

Tasks
    ``recover``  start at rest at the feasibility angle α_feas (the largest angle full voltage can
                 bring upright, :func:`mjarm.systems.pogo.design_feasibility_angle`, ≈ 9.44° as-run)
                 and balance (the report's design question, secs. 2.4 and 5).
    ``balance``  start at rest at an angle drawn uniformly from ±α_feas by the task's ``random``.
"""
from __future__ import annotations

import collections
import math

import numpy as np
from dm_control.utils import containers

from ..actuators import DCMotorDrive
from ..models import compile_spec
from ..sim import Trace
from ..systems import pogo
from . import _common

DOMAIN = "pogo"
SUITE = containers.TaggedTasks()
RANDOMIZED_TASKS = ("balance",)     # initial state drawn from the task's random

PHYSICS_TIMESTEP = 5e-4                          # s, the module's Euler step (run_recovery, mj_run)
TIME_LIMIT = 4.0                                 # s, run_recovery's duration
BAND_RAD = math.radians(1.0)                     # recovery_metrics' band
FALLEN_RAD = math.pi / 2                         # recovery_metrics' "fell"


_FEAS_CACHE: dict = {}


def feasibility_angle(p) -> float:
    """α_feas [rad] of parameter set ``p`` at full voltage (cached by the set's values; ~0.1 s the first time)."""
    key = tuple(sorted(p.as_dict().items()))
    if key not in _FEAS_CACHE:
        _FEAS_CACHE[key] = math.radians(pogo.design_feasibility_angle(p))
    return _FEAS_CACHE[key]


class Physics(_common.Physics):
    """The pogo (attached: ``params``, ``drive``)."""

    @classmethod
    def from_params(cls, p, *, timestep: float = PHYSICS_TIMESTEP) -> "Physics":
        model = compile_spec(pogo.build_spec(p, timestep=timestep, scene=True))
        return cls.from_mj_model(model, params=p, drive=DCMotorDrive(model, ["motor"]))

    @property
    def vmax(self) -> float:
        """Supply / amplifier saturation Vmax [V]."""
        return self.params.si("Vmax")

    @property
    def kappa(self) -> float:
        """Gear ratio κ of the compiled model."""
        return float(self.mj_model.actuator("motor").gear[0])

    def _adr(self):
        m = self.mj_model
        return (int(m.joint("foot").qposadr[0]), int(m.joint("wheel_spin").qposadr[0]),
                int(m.joint("foot").dofadr[0]), int(m.joint("wheel_spin").dofadr[0]))

    def rod_angle(self) -> np.ndarray:
        """α1 [rad], shape (1,)."""
        qa = self._adr()[0]
        return self.mj_data.qpos[qa:qa + 1].copy()

    def rod_rate(self) -> np.ndarray:
        """α̇1 [rad/s], shape (1,)."""
        da = self._adr()[2]
        return self.mj_data.qvel[da:da + 1].copy()

    def wheel_angle(self) -> np.ndarray:
        """α2 [rad] (wheel relative to the rod), shape (1,)."""
        qw = self._adr()[1]
        return self.mj_data.qpos[qw:qw + 1].copy()

    def wheel_rate(self) -> np.ndarray:
        """α̇2 [rad/s], shape (1,)."""
        dw = self._adr()[3]
        return self.mj_data.qvel[dw:dw + 1].copy()

    def armature_current(self) -> np.ndarray:
        """Motor armature current [A], shape (1,)."""
        return self.drive.current(self.mj_data)

    def accelerometer(self) -> np.ndarray:
        """IMU specific force in the rod frame [m/s²], shape (3,) (MuJoCo sensor ``accel``)."""
        s = self.mj_model.sensor("accel")
        a = int(s.adr[0])
        return self.mj_data.sensordata[a:a + 3].copy()

    def terminal_voltage(self) -> np.ndarray:
        """The terminal voltage now held [V], shape (1,)."""
        return self.mj_data.ctrl[self.drive.ids].copy()

    def set_terminal_voltage(self, volts) -> np.ndarray:
        """Hold ``volts`` [V], clipped to ±Vmax, at the terminals; returns it."""
        v = np.minimum(np.maximum(np.asarray(volts, float).reshape(1), -self.vmax), self.vmax)
        self.drive.apply(self.mj_data, v)
        return v

    def set_rest_angle(self, a1: float) -> None:
        """Home, then the rod at rest at α1 = ``a1`` [rad] (as :func:`mjarm.systems.pogo.set_state`)."""
        self.reset_to_home()
        self.mj_data.qpos[self._adr()[0]] = a1


class Balance(_common.Task):
    """Bring the rod upright and hold it; ``initial_angle(random, a_feas) -> α1(0)`` [rad]."""

    def __init__(self, *, initial_angle, random=None):
        self._initial = initial_angle
        self._a_feas = None
        super().__init__(random=random)

    def initialize_episode(self, physics: Physics):
        self._a_feas = feasibility_angle(physics.params)
        physics.set_rest_angle(float(self._initial(self.random, self._a_feas)))
        super().initialize_episode(physics)

    def action_spec(self, physics: Physics):
        return _common.bounded_action_spec(["motor"], -physics.vmax, physics.vmax)

    def before_step(self, action, physics: Physics):
        physics.set_terminal_voltage(self.checked_action(action, 1))

    def get_observation(self, physics: Physics):
        obs = collections.OrderedDict()
        obs["rod_angle"] = physics.rod_angle()
        obs["rod_rate"] = physics.rod_rate()
        obs["wheel_angle"] = physics.wheel_angle()
        obs["wheel_rate"] = physics.wheel_rate()
        obs["current"] = physics.armature_current()
        obs["accelerometer"] = physics.accelerometer()
        return obs

    def get_reward(self, physics: Physics) -> float:
        a_feas = self._a_feas if self._a_feas is not None else feasibility_angle(physics.params)
        return _common.tolerance_reward(physics.rod_angle(), band=BAND_RAD, margin=a_feas)

    def get_termination(self, physics: Physics):
        if abs(float(physics.rod_angle()[0])) > FALLEN_RAD:
            return 0.0
        return None


def _make(params, initial_angle, random, environment_kwargs):
    p = _common.resolve_params(params, pogo.PARAM_SETS, pogo.AS_RUN)
    physics = Physics.from_params(p)
    return _common.make_environment(
        physics, Balance(initial_angle=initial_angle, random=random),
        defaults={"time_limit": TIME_LIMIT, "control_timestep": p.si("Ts")}, environment_kwargs=environment_kwargs)


@SUITE.add("beyond-source")
def recover(params=None, *, random=None, environment_kwargs=None):
    """From rest at the feasibility angle to upright, and hold (seed 003 secs. 2.4, 5); 4 s."""
    return _make(params, lambda rng, a_feas: a_feas, random, environment_kwargs)


@SUITE.add("beyond-source")
def balance(params=None, *, random=None, environment_kwargs=None):
    """From rest at a random angle in ±α_feas (the task's ``random``) to upright, and hold; 4 s."""
    return _make(params, lambda rng, a_feas: rng.uniform(-a_feas, a_feas), random, environment_kwargs)


class BalancePolicy:
    """The module's own balancing law (:class:`mjarm.systems.pogo.BalanceLaw`: bang-bang recovery on a
    switching curve, then discrete LQR; sensor models of appendix A2) as a policy.

    The source has no controller (its sec. 5 names one as the next step); this is mjarm's, the one
    :func:`mjarm.systems.pogo.run_recovery` runs.  Reset at every FIRST time step.
    """

    def __init__(self, env, *, params=None, mode: str = "bangbang", ideal: bool = False):
        self.p = _common.resolve_params(params, pogo.PARAM_SETS, env.physics.params)
        self.mode, self.ideal = mode, ideal
        self.law = None

    def __call__(self, time_step) -> np.ndarray:
        o = time_step.observation
        ax = o["accelerometer"][0:1]
        if time_step.first():
            self.law = pogo.make_law(self.p, mode=self.mode, ideal=self.ideal)
            self.law.reset(o["wheel_angle"], ax)
        return np.array(self.law(o["rod_angle"], o["rod_rate"], o["wheel_angle"], o["wheel_rate"], ax), float)


def thesis_policy(env, **kw) -> BalancePolicy:
    """The policy of :func:`mjarm.systems.pogo.run_recovery` (see :class:`BalancePolicy`)."""
    return BalancePolicy(env, **kw)


def run_episode(env, policy) -> Trace:
    """One episode as a :class:`mjarm.sim.Trace` like :func:`mjarm.systems.pogo.mj_run`'s, sampled every
    control step: ``x`` (k, 5) = (α1, α2, α̇1, α̇2, i), ``V`` (k,) the voltage held over the step before
    (0 in the first row).  :func:`mjarm.systems.pogo.recovery_metrics` reads it."""
    phys: Physics = env.physics
    t, x, v = [], [], []
    held = 0.0

    def record(ts):
        o = ts.observation
        t.append(phys.data.time)
        x.append([o["rod_angle"][0], o["wheel_angle"][0], o["rod_rate"][0], o["wheel_rate"][0], o["current"][0]])
        v.append(held)

    ts = env.reset()
    record(ts)
    while not ts.last():
        action = policy(ts)
        ts = env.step(action)
        held = float(np.clip(np.asarray(action, float).reshape(1), -phys.vmax, phys.vmax)[0])
        record(ts)
    return Trace(t=np.array(t), signals={"x": np.array(x), "V": np.array(v)},
                 units={"x": "rad, rad, rad/s, rad/s, A", "V": "V"},
                 meta={"params": phys.params.name, "engine": "mjarm.suite", "discount": ts.discount,
                       "control_timestep": env.control_timestep()})
