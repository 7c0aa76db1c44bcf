"""Domain ``agv``: the differential-drive AGV "Agilino" of seed 004 (two geared DC motors, friction).

The plant is exactly the experiments' one: :func:`mjarm.systems.agv.build_model` (``models/agv`` scene,
the ``published`` ParamSet, implicitfast at 0.1 ms, settled on its contacts before t = 0), two native
``<dcmotor>`` (left, right) through gear n = 25, driven through :class:`~mjarm.actuators.DCMotorDrive`.

Action
    The two motors' terminal voltages [V], shape (2,) (left, right).  The excerpt states no supply
    or amplifier limit, so the spec is an unbounded ``dm_env.specs.Array`` (the model's ``ctrlrange``
    is not limited either); :data:`RANDOM_ACTION_SCALE` is only the scale random exploration uses.
Control timestep
    Ts = 50 ms, the digital speed loop's sampling period (seed 004 §7.3): 500 physics steps per
    action, the voltage held (ZOH) in between, as ``run_loop(sampled=True)``.  The continuous design
    is ``environment_kwargs={"n_sub_steps": 1}``.
Observations (``OrderedDict``)
    ``motor_speed`` the motor-shaft speeds n·φ̇ [rad/s] (encoders), (2,); ``current`` armature currents
    [A], (2,); ``reference`` the motor-speed references [rad/s], (2,); ``body`` (x, y, heading, v, w)
    of the logic centre [m, m, rad, m/s, rad/s], (5,) (:func:`mjarm.systems.agv.body_signals`).
Reward
    Mean over the motors of ``rewards.tolerance(|r − ω|, bounds=(0, 2 % of the step), margin=the step,
    gaussian, value_at_margin=0.1)``; the 2 % band is the settling band of Tables 7.2-7.3.  In [0, 1].
Termination
    Time limit 1.5 s (the step experiment's duration for controller 2), discount 1.  Early, discount
    0, if the chassis tips over (its z axis more than 45° from vertical).

Tasks
    ``speed_step``  a 1 rad/s motor-speed step on both motors from rest, straight (Figs 7.4b, 7.6a).
"""
from __future__ import annotations

import collections
import math

import mujoco
import numpy as np
from dm_control.utils import containers
from dm_env import specs

from ..actuators import DCMotorDrive
from ..controllers.curve_following import JointEncoders
from ..errors import check_finite_number
from ..sim import Trace
from ..systems import agv
from . import _common

DOMAIN = "agv"
SUITE = containers.TaggedTasks()

TIME_LIMIT = 1.5                    # s
STEP = 1.0                          # rad/s, exp_steps' amplitude
BAND_FRACTION = 0.02                # ts_2pct
RANDOM_ACTION_SCALE = 12.0          # V, for random exploration only
TIPPED_COS = math.cos(math.radians(45.0))


class Physics(_common.Physics):
    """The AGV (attached: ``params``, ``drive``, ``encoders``, the settled initial state)."""

    @classmethod
    def from_params(cls, p, *, friction: bool = True, trolley: bool = False) -> "Physics":
        model, data = agv.build_model(p, friction=friction, trolley=trolley)
        sig = mujoco.mjtState.mjSTATE_INTEGRATION
        state = np.empty(mujoco.mj_stateSize(model, sig))
        mujoco.mj_getState(model, data, state, sig)          # settled pose, warm start, t = 0
        return cls.from_mj_model(model, params=p, drive=DCMotorDrive(model, agv.MOTORS),
                                 encoders=JointEncoders(model, agv.MOTORS), settled_state=state)

    def reset_to_settled(self) -> None:
        """The state ``build_model`` returns: settled on the contacts for 0.3 s, at rest, t = 0."""
        mujoco.mj_setState(self.mj_model, self.mj_data, self.settled_state, mujoco.mjtState.mjSTATE_INTEGRATION)

    def motor_speed(self) -> np.ndarray:
        """Motor-shaft speeds [rad/s], (2,)."""
        return self.encoders.rate(self.mj_data)

    def armature_current(self) -> np.ndarray:
        """Armature currents [A], (2,)."""
        return self.drive.current(self.mj_data)

    def terminal_voltage(self) -> np.ndarray:
        """The voltages now held [V], (2,)."""
        return self.mj_data.ctrl[self.drive.ids] * self.drive.inv_scale

    def set_terminal_voltage(self, volts) -> np.ndarray:
        v = np.asarray(volts, float).reshape(2)
        self.drive.apply(self.mj_data, v)
        return v

    def body(self) -> np.ndarray:
        """(x, y, heading, v, w) of the logic centre."""
        return agv.body_signals(self.mj_model, self.mj_data)

    def upright_cos(self) -> float:
        """cos of the chassis z axis' angle from vertical."""
        return float(self.mj_data.xmat[self.mj_model.body("chassis").id][8])


class SpeedStep(_common.Task):
    """Both motors to the speed ``amplitude`` [rad/s] from rest."""

    def __init__(self, *, amplitude: float = STEP, random=None):
        self.reference = agv.StepReference(check_finite_number("amplitude", amplitude, lo=-500.0, hi=500.0))
        self.amplitude = float(amplitude)
        super().__init__(random=random)

    def initialize_episode(self, physics: Physics):
        physics.reset_to_settled()
        super().initialize_episode(physics)

    def action_spec(self, physics: Physics):
        return specs.Array((2,), np.float64, name="\t".join(agv.MOTORS))     # no voltage limit in the source

    def before_step(self, action, physics: Physics):
        physics.set_terminal_voltage(self.checked_action(action, len(agv.MOTORS)))

    def get_observation(self, physics: Physics):
        obs = collections.OrderedDict()
        obs["motor_speed"] = physics.motor_speed()
        obs["current"] = physics.armature_current()
        obs["reference"] = np.asarray(self.reference(physics.mj_data.time), float)
        obs["body"] = physics.body()
        return obs

    def get_reward(self, physics: Physics) -> float:
        err = np.asarray(self.reference(physics.mj_data.time), float) - physics.motor_speed()
        step = max(abs(self.amplitude), 1e-9)
        return _common.tolerance_reward(err, band=BAND_FRACTION * step, margin=step)

    def get_termination(self, physics: Physics):
        if physics.upright_cos() < TIPPED_COS:
            return 0.0
        return None


@SUITE.add("source")
def speed_step(params=None, *, random=None, environment_kwargs=None, amplitude=STEP, friction=True):
    """A 1 rad/s motor-speed step on both motors (seed 004 §7.3-7.4, Figs 7.4b, 7.6a); 1.5 s.

    Options: ``amplitude`` [rad/s], ``friction`` (eq 6.9 on/off).
    """
    p = _common.resolve_params(params, agv.PARAM_SETS, agv.PUBLISHED)
    physics = Physics.from_params(p, friction=bool(friction))
    return _common.make_environment(physics, SpeedStep(amplitude=amplitude, random=random),
                                    defaults={"time_limit": TIME_LIMIT, "control_timestep": p.si("Ts")},
                                    environment_kwargs=environment_kwargs)


class SpeedLoopPolicy:
    """The thesis' decentralized speed loop (:class:`mjarm.systems.agv.SpeedLoop`, controller 1 or 2,
    eqs 7.29-7.30) unchanged, fed from the observation, sampled once per control step (the sampled
    design at Ts by default; the continuous one with ``n_sub_steps=1``)."""

    def __init__(self, env, which: int = 2, *, method: str = "tustin", delay: int = 0):
        p = env.physics.params
        self.dt = env.control_timestep()
        self.loop = agv.SpeedLoop(which, period=self.dt, method=method, delay=delay, reference=None, Kcw=p.si("Kcw"))

    def __call__(self, time_step) -> np.ndarray:
        # the loop's own filter, fed from the observation (speeds already motor-side); action = its volts
        if time_step.first():
            self.loop.reset_filter()
        o = time_step.observation
        ref, speed = o["reference"], o["motor_speed"]
        u = self.loop.update(float(ref[0]) - float(speed[0]), float(ref[1]) - float(speed[1]))
        return np.array([u[0], u[1]], float)


def thesis_policy(env, which: int = 2, **kw) -> SpeedLoopPolicy:
    return SpeedLoopPolicy(env, which, **kw)


def run_episode(env, policy) -> Trace:
    """One episode as a :class:`mjarm.sim.Trace` with ``run_loop``'s signals, one row per control step
    (``voltage`` the voltage held over the step before, 0 in the first row)."""
    phys: Physics = env.physics
    rows = {k: [] for k in ("t", "motor_speed", "reference", "current", "voltage", "body")}
    held = np.zeros(2)

    def record(ts):
        o = ts.observation
        rows["t"].append(phys.data.time)
        for k in ("motor_speed", "reference", "current", "body"):
            rows[k].append(o[k])
        rows["voltage"].append(held.copy())

    ts = env.reset()
    record(ts)
    while not ts.last():
        a = policy(ts)
        ts = env.step(a)
        held = np.asarray(a, float).reshape(2)
        record(ts)
    arr = {k: np.array(v) for k, v in rows.items()}
    return Trace(t=arr.pop("t"), signals=arr, units={"motor_speed": "rad/s", "reference": "rad/s", "current": "A",
                                                       "voltage": "V", "body": "m, m, rad, m/s, rad/s"},
                 meta={"engine": "mjarm.suite", "discount": ts.discount, "control_timestep": env.control_timestep()})
