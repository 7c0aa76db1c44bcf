"""The two arms of seed 000 (rectangular, revolute) as environments: what they share.

Both are three native ``<dcmotor>`` driven at their terminals through
:class:`~mjarm.actuators.DCMotorDrive`, measured by :class:`~mjarm.controllers.JointEncoders`, and
controlled in the thesis by the same adaptive curve follower (:class:`~mjarm.controllers.CurveFollower`).
A domain module supplies the system module (``build``, ``Move``, parameter sets) and the unit in
which its positions are reported (``length_per_rad``: inches per motor rad for the rack and
pinion, 1 for the direct-drive revolute joints).
"""
from __future__ import annotations

import collections
import types

import numpy as np

from ..controllers.curve_following import CurveFollower
from . import _common


class ArmPhysics(_common.Physics):
    """A seed-000 arm (attached ``arm``: model, params, load, gravity, drive, encoders).

    Accessors in the thesis' terms; every array has shape (3,) in actuator order.
    """

    arm = None

    @property
    def params(self):
        return self.arm.params

    @property
    def vsat(self) -> float:
        """Amplifier saturation Vsat [V] (seed 000 ch. III.B: ±150 V)."""
        return self.arm.params.v("Vsat")

    def motor_angle(self) -> np.ndarray:
        """Motor-shaft angles θ = gear·q [rad] (the encoders; the thesis' CR in motor rad)."""
        return self.arm.encoders.angle(self.mj_data)

    def motor_velocity(self) -> np.ndarray:
        """Motor-shaft rates [rad/s]."""
        return self.arm.encoders.rate(self.mj_data)

    def armature_current(self) -> np.ndarray:
        """Armature currents i [A] (the dcmotor activations, unscaled: L di/dt = V − R i − Kv ω)."""
        return self.arm.drive.current(self.mj_data)

    def terminal_voltage(self) -> np.ndarray:
        """The terminal voltages now held [V]."""
        return self.mj_data.ctrl[self.arm.drive.ids] * self.arm.drive.inv_scale

    def set_terminal_voltage(self, volts) -> np.ndarray:
        """Hold ``volts`` [V], clipped to ±Vsat (the saturating amplifier), at the terminals; returns them."""
        vsat = self.vsat
        v = np.minimum(np.maximum(np.asarray(volts, float), -vsat), vsat)
        self.arm.drive.apply(self.mj_data, v)
        return v

    def payload(self) -> float:
        """Payload [oz·s²/in]."""
        return self.arm.load


class StepTask(_common.Task):
    """Move every joint from rest at ``home`` to a commanded motor angle, held for the episode.

    Args:
        command_rad: function ``params -> commanded motor angles [rad]`` (shape (3,)).
        length_per_rad: reported unit per motor rad (errors, reward band and margin are in it).
        band, margin: reward ``tolerance`` bounds (0, band) and margin, in the reported unit.
        runaway: terminate (discount 0) when any joint is farther than this from its command.
    """

    def __init__(self, *, command_rad, length_per_rad, band, margin, runaway, actuators, random=None):
        self._command_fn = command_rad
        self._scale_fn = length_per_rad
        self.band, self.margin, self.runaway = float(band), float(margin), float(runaway)
        self._actuators = tuple(actuators)
        self._command = np.zeros(len(self._actuators))
        self._scale = 1.0
        self._err = np.zeros(len(self._actuators))
        super().__init__(random=random)

    @property
    def command(self) -> np.ndarray:
        """The commanded motor angles of this episode [rad]."""
        return self._command.copy()

    def initialize_episode(self, physics: ArmPhysics):
        self._command = np.asarray(self._command_fn(physics.params), float).reshape(len(self._actuators))
        self._scale = float(self._scale_fn(physics.params))
        physics.reset_to_home()
        super().initialize_episode(physics)

    def action_spec(self, physics: ArmPhysics):
        return _common.bounded_action_spec(self._actuators, -physics.vsat, physics.vsat)

    def before_step(self, action, physics: ArmPhysics):
        physics.set_terminal_voltage(self.checked_action(action, len(self._actuators)))

    def after_step(self, physics: ArmPhysics):
        self._err = self.error(physics)            # shared by the reward and the termination
        super().after_step(physics)

    def get_observation(self, physics: ArmPhysics):
        obs = collections.OrderedDict()
        obs["position"] = physics.motor_angle()
        obs["velocity"] = physics.motor_velocity()
        obs["current"] = physics.armature_current()
        obs["command"] = self._command.copy()
        return obs

    def error(self, physics: ArmPhysics) -> np.ndarray:
        """Command − position in the reported unit."""
        return (self._command - physics.motor_angle()) * self._scale

    def get_reward(self, physics: ArmPhysics) -> float:
        return _common.tolerance_reward(self._err, band=self.band, margin=self.margin)

    def get_termination(self, physics: ArmPhysics):
        if np.max(np.abs(self._err)) > self.runaway:
            return 0.0
        return None


class _ObservedEncoders:
    """Duck-typed :class:`~mjarm.controllers.JointEncoders` reading the observation instead of MjData."""

    def angle(self, view, out=None):
        return _into(view.position, out)

    def rate(self, view, out=None):
        return _into(view.velocity, out)


def _into(value, out):
    """``value``, copied into ``out`` when given (the encoders' ``out=`` protocol)."""
    if out is None:
        return value
    out[...] = value
    return out


class _HeldVoltage:
    """Duck-typed drive: keeps the voltage the controller 'applies' so the policy can return it."""

    def __init__(self, n):
        self.volts = np.zeros(n)

    def apply(self, view, volts):
        self.volts[...] = volts


class ThesisPolicy:
    """The thesis' adaptive curve follower (:class:`~mjarm.controllers.CurveFollower`) as a policy.

    ``policy(time_step) -> volts``: the unchanged controller, fed from the observation (``position``,
    ``velocity``, ``command``) instead of MuJoCo's state.  It keeps its own clock (t += control
    timestep per call: the same float additions MuJoCo makes when the control timestep is the
    physics step) and starts a new move at every FIRST time step.

    Args:
        env: the environment (its control timestep is the controller's integration step).
        params: the controller's parameter set (Km1-3, Vsat, K1, K2, K, T).
        velocity: "measured" (the listings) or "estimator" (eqs. 4.10-4.11).
    """

    def __init__(self, env, params, *, velocity: str = "measured"):
        self.p = params
        self.dt = env.control_timestep()
        self.velocity = velocity
        self.n = env.action_spec().shape[0]
        self._model = types.SimpleNamespace(opt=types.SimpleNamespace(timestep=self.dt))
        self._view = types.SimpleNamespace(time=0.0, position=None, velocity=None)
        self._drive = _HeldVoltage(self.n)
        self.controller: CurveFollower | None = None

    def __call__(self, time_step) -> np.ndarray:
        obs = time_step.observation
        view = self._view
        view.position, view.velocity = obs["position"], obs["velocity"]
        if time_step.first():
            p = self.p
            view.time = 0.0
            self.controller = CurveFollower(
                self._drive, _ObservedEncoders(), km0=[p.v("Km1"), p.v("Km2"), p.v("Km3")],
                command=np.array(obs["command"], float), vsat=p.v("Vsat"), k1=p.v("K1"), k2=p.v("K2"),
                k=p.v("K"), t_sample=p.v("T"), velocity=self.velocity)
            self.controller.reset(self._model, view)
        else:
            view.time += self.dt
        self.controller(self._model, view)
        return self._drive.volts.copy()


def run_episode(env, policy, *, move_cls, length_per_rad: float, record_every: int) -> object:
    """One episode of ``env`` under ``policy`` as the system's ``Move`` (its units).

    Recorded every ``record_every`` control steps and at t = 0, with the system ``run()``'s timing:
    the row at t_k holds the state at t_k and the voltage held over the step before (zero in the
    first row).  ``c``, ``cdot``, ``xdot``, ``km`` are the controller's own signals when the policy
    is a :class:`ThesisPolicy` (NaN in the first row, before the policy has run, and for any other
    policy).
    """
    phys: ArmPhysics = env.physics
    n = env.action_spec().shape[0]
    s = length_per_rad
    names = ("t", "c", "cdot", "xdot", "cr", "crdot", "r", "v", "current", "km")
    rows = {k: [] for k in names}
    nan = np.full(n, np.nan)
    held = np.zeros(n)

    def record(ts, ctl):
        o = ts.observation
        rows["t"].append(phys.data.time)
        rows["cr"].append(o["position"] * s)
        rows["crdot"].append(o["velocity"] * s)
        rows["r"].append(o["command"] * s)
        rows["current"].append(o["current"])
        rows["v"].append(held.copy())
        if ctl is None:
            for k in ("c", "cdot", "xdot", "km"):
                rows[k].append(nan)
        else:
            rows["c"].append(ctl.c * s)
            rows["cdot"].append(ctl.cdot * s)
            rows["xdot"].append(ctl.xdot * s)
            rows["km"].append(ctl.km.copy())

    ts = env.reset()
    record(ts, None)
    k = 0
    vsat = phys.vsat
    while not ts.last():
        action = policy(ts)
        ts = env.step(action)
        held = np.minimum(np.maximum(np.asarray(action, float), -vsat), vsat)   # what the amplifier held
        k += 1
        if k % record_every == 0 or ts.last():
            record(ts, getattr(policy, "controller", None))
    arr = {k_: np.array(v) for k_, v in rows.items()}
    meta = {"params": phys.params.name, "load": phys.payload(), "gravity": phys.arm.gravity,
            "timestep": phys.timestep(), "control_timestep": env.control_timestep(), "engine": "mjarm.suite",
            "discount": ts.discount}
    return move_cls(*(arr[k_] for k_ in names), meta=meta)
