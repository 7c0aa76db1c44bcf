"""Domain ``pickplace``: the 3-DOF pick-and-place arm of seed 001.

The plant is exactly the experiments' one: :func:`mjarm.systems.pickplace.build` (``models/
pickplace_arm`` scene, the source's ParamSet ``PHYSICAL``, RK4 at 1 ms), three joint-torque
``<motor>`` actuators (θ, α, β) driven through :class:`~mjarm.actuators.TorqueDrive`.

Action
    The joint torques τ [N·m], shape (3,): the source's input (eq. 56, section 8: every controller
    outputs τ; there is no motor model and no torque limit in the source).  The action spec is
    therefore an unbounded ``dm_env.specs.Array``; :data:`RANDOM_ACTION_SCALE` is only the scale
    random exploration uses.
Control timestep
    1 ms, the physics step: the source's controllers are continuous laws evaluated at the
    integration step (section 8, the MATLAB runs); ``run()`` calls them once per step.
Observations (each float64, shape (3,))
    ``position`` q, ``velocity`` q̇ (joint encoders) [rad, rad/s]; ``desired_position``,
    ``desired_velocity``, ``desired_acceleration`` of the 5 s pick-and-place cycle (eqs. 61-63,
    :class:`mjarm.reference.pickplace.Trajectory`) at the current time.
Reward
    Mean over the joints of ``rewards.tolerance(|q − q_d|, bounds=(0, 0.01 rad), margin=1 rad,
    gaussian, value_at_margin=0.1)``: the band is the module's convergence band
    (:data:`mjarm.systems.pickplace.BAND_POS`), the margin the largest initial error (1 rad).
Termination
    Time limit: one 5 s cycle (``track``), discount 1.  No early termination (a non-finite state
    raises dm_control's ``PhysicsError``).

Tasks
    ``track``  follow the pick-and-place cycle from the initial error of section 8.2.1
               (q̃(0) = (0, 0.1, 1) rad, q̃̇(0) = 0.2 rad/s each), 30 kg carton.
"""
from __future__ import annotations

import collections
import types

import numpy as np
from dm_control.utils import containers
from dm_env import specs

from ..actuators import TorqueDrive
from ..errors import ParameterError, check_finite_number
from ..reference import pickplace as ref
from ..systems import pickplace as pp
from . import _common

DOMAIN = "pickplace"
SUITE = containers.TaggedTasks()

PHYSICS_TIMESTEP = 1e-3                          # s, run()'s default
CONTROL_TIMESTEP = PHYSICS_TIMESTEP
CYCLE = 5.0                                      # s, one pick-and-place cycle (section 7)
RANDOM_ACTION_SCALE = 500.0                      # N·m, for random exploration only (gravity torques are O(1e3))
BAND = pp.BAND_POS                               # 0.01 rad
MARGIN = 1.0                                     # rad
PARAM_SETS = {"source": pp.PHYSICAL}


class Physics(_common.Physics):
    """The pick-and-place arm (attached: ``params``, ``drive``, ``trajectory``)."""

    @classmethod
    def from_params(cls, p, *, timestep: float = PHYSICS_TIMESTEP) -> "Physics":
        model = pp.build(p, timestep=timestep)
        return cls.from_mj_model(model, params=p, drive=TorqueDrive(model, pp.ACTUATORS), trajectory=ref.Trajectory())

    def joint_angle(self) -> np.ndarray:
        """q = (θ, α, β) [rad]."""
        return self.mj_data.qpos[:3].copy()

    def joint_velocity(self) -> np.ndarray:
        """q̇ [rad/s]."""
        return self.mj_data.qvel[:3].copy()

    def joint_torque(self) -> np.ndarray:
        """The torques now held [N·m]."""
        return self.drive.state(self.mj_data)

    def set_joint_torque(self, tau) -> np.ndarray:
        tau = np.asarray(tau, float).reshape(3)
        self.drive.apply(self.mj_data, tau)
        return tau

    def desired(self):
        """(q_d, q̇_d, q̈_d) of the cycle at the current time."""
        return self.trajectory(self.mj_data.time)

    def gripper_position(self) -> np.ndarray:
        """Gripper site position in the world [m]."""
        return self.mj_data.site_xpos[self.mj_model.site("gripper").id].copy()


class Track(_common.Task):
    """Follow the cycle from q_d(0) + q̃0 with velocity q̇_d(0) + q̃̇0."""

    def __init__(self, *, e0, ed0, random=None):
        self.e0, self.ed0 = np.asarray(e0, float), np.asarray(ed0, float)
        self._err = np.zeros(3)
        super().__init__(random=random)

    def initialize_episode(self, physics: Physics):
        physics.reset_to_home()
        q_d0, qd_d0, _ = physics.trajectory(0.0)
        physics.mj_data.qpos[:3] = q_d0 + self.e0            # as pickplace.run()
        physics.mj_data.qvel[:3] = qd_d0 + self.ed0
        super().initialize_episode(physics)

    def action_spec(self, physics: Physics):
        return specs.Array((3,), np.float64, name="\t".join(pp.ACTUATORS))     # unbounded: no limit in the source

    def before_step(self, action, physics: Physics):
        physics.set_joint_torque(self.checked_action(action, len(pp.ACTUATORS)))

    def get_observation(self, physics: Physics):
        q_d, qd_d, qdd_d = physics.desired()
        obs = collections.OrderedDict()
        obs["position"] = physics.joint_angle()
        obs["velocity"] = physics.joint_velocity()
        obs["desired_position"] = np.array(q_d, float)
        obs["desired_velocity"] = np.array(qd_d, float)
        obs["desired_acceleration"] = np.array(qdd_d, float)
        return obs

    def get_reward(self, physics: Physics) -> float:
        return _common.tolerance_reward(physics.joint_angle() - physics.desired()[0], band=BAND, margin=MARGIN)


@SUITE.add("source")
def track(params=None, *, random=None, environment_kwargs=None, payload=None):
    """One 5 s pick-and-place cycle from the section-8.2.1 initial error.  ``payload`` [kg]: the plant's carton."""
    p = _common.resolve_params(params, PARAM_SETS, pp.PHYSICAL)
    if payload is not None:
        p = p.replace(payload=check_finite_number("payload", payload, lo=0.0, hi=500.0))
    e0, ed0 = pp.E0_CT
    return _common.make_environment(Physics.from_params(p), Track(e0=e0, ed0=ed0, random=random),
                                    defaults={"time_limit": CYCLE, "control_timestep": CONTROL_TIMESTEP},
                                    environment_kwargs=environment_kwargs)


class _HeldTorque:
    """A drive (``apply(data, τ)``) that only keeps τ: the policy returns it as the action."""

    def __init__(self):
        self.tau = np.zeros(3)

    def apply(self, view, tau):
        self.tau[...] = tau


class ControllerPolicy:
    """One of the source's controllers (:func:`mjarm.systems.pickplace.make_controller`: ``"ct"``, ``"mct"``,
    ``"adaptive"`` ...; ``law`` "printed" or "textbook"), unchanged, fed from the observation, with the
    nominal model of ``params`` (default: the source's), its own clock (t += control timestep)."""

    def __init__(self, env, name: str = "mct", *, law: str = "printed", params=None):
        if name in ("pd", "robust"):
            raise ParameterError("controller", name, "a tracking controller from the section-8.2.1 initial error "
                                 "('ct', 'mct', 'adaptive'); 'pd' regulates and 'robust' starts elsewhere")
        self.name, self.law = name, law
        self.p = _common.resolve_params(params, PARAM_SETS, pp.PHYSICAL)
        self._mj_model = env.physics.mj_model           # the controller's constructor signature; unused with a drive
        self.dt = env.control_timestep()
        self._held = _HeldTorque()                       # the controller's drive: holds τ for the environment
        self._model = types.SimpleNamespace(opt=types.SimpleNamespace(timestep=self.dt))
        self._view = types.SimpleNamespace(time=0.0, qpos=None, qvel=None)
        self.controller = None

    def __call__(self, time_step) -> np.ndarray:
        o = time_step.observation
        v = self._view
        v.qpos, v.qvel = o["position"], o["velocity"]
        if time_step.first():
            self.controller, _ = pp.make_controller(self.name, self.law, self._mj_model, p=self.p, drive=self._held)
            v.time = 0.0
            self.controller.reset(self._model, v)
        else:
            v.time += self.dt
        self.controller(self._model, v)
        return self._held.tau.copy()


def thesis_policy(env, name: str = "mct", **kw) -> ControllerPolicy:
    """The source's modified computed torque (Slotine-Li, section 8.2.2) unless ``name`` says otherwise."""
    return ControllerPolicy(env, name, **kw)


def run_episode(env, policy, *, record_every: int = 10, controller: str = "", law: str = "") -> pp.Run:
    """One episode as a :class:`mjarm.systems.pickplace.Run` (``run()``'s record: every 10 steps and t = 0;
    ``tau`` at row k the torque held over the step before, row 0 = row 1, as ``run()`` reports it)."""
    phys: Physics = env.physics
    rows = {k: [] for k in ("t", "q", "qd", "q_des", "qd_des", "tau")}
    held = np.zeros(3)

    def record(ts):
        o = ts.observation
        rows["t"].append(phys.data.time)
        rows["q"].append(o["position"])
        rows["qd"].append(o["velocity"])
        rows["q_des"].append(o["desired_position"])
        rows["qd_des"].append(o["desired_velocity"])
        rows["tau"].append(held.copy())

    ts = env.reset()
    record(ts)
    k = 0
    while not ts.last():
        action = policy(ts)
        ts = env.step(action)
        held = np.asarray(action, float).reshape(3)
        k += 1
        if k % record_every == 0 or ts.last():
            record(ts)
    a = {k_: np.array(v) for k_, v in rows.items()}
    if len(a["tau"]) > 1:
        a["tau"][0] = a["tau"][1]
    return pp.Run(controller or getattr(policy, "name", ""), law or getattr(policy, "law", ""), a["t"], a["q"],
                  a["qd"], a["q_des"], a["qd_des"], a["tau"], None,
                  {"engine": "mjarm.suite", "payload_plant": phys.params.si("payload"), "discount": ts.discount})
