"""Domain ``rectangular``: the three-axis rack-and-pinion arm of seed 000 (Kalogiros 1987, ch. III-VI).

The plant is exactly the experiments' one: :func:`mjarm.systems.rectangular.build` (``models/
rectangular_arm``, the as-run or published :class:`~mjarm.params.ParamSet`, Euler at 10 µs =
:data:`mjarm.systems.rectangular.MUJOCO_TIMESTEP`), three native ``<dcmotor>`` driven through
:class:`~mjarm.actuators.DCMotorDrive`.

Action
    The amplifier output voltages at the three motors' terminals [V], axis order x, y, z, bounded by
    the amplifier's saturation ±Vsat (±150 V, seed 000 ch. III.B).  Values outside are clipped, as
    the saturating amplifier does (App. C: ``LIMIT(-VSAT, VSAT, ...)``); the voltage → current →
    torque loop (L di/dt = V − R i − Kv ω, τ = Kt i, eq. 3.1) stays inside the environment.
Control timestep
    10 µs, the physics step.  The thesis' controller evaluates its amplifier law
    V = LIMIT(K2·(Ẋ − K·Ċ)) at every integration step (App. C, DERIVATIVE section) and only its
    model reset and Km adaptation run at the sampling period T = 250 µs; with K2 = 1e4 the amplifier is
    bang-bang near the curve, so holding V for T would be a different (and much worse: chattering)
    controller.  The thesis controller as a policy therefore needs the integration rate, and at 10 µs
    it reproduces :func:`mjarm.systems.rectangular.run` bit for bit.  A learner that wants the
    sampling period passes ``environment_kwargs={"control_timestep": 2.5e-4}`` (25 physics steps per
    action).
Observations (``OrderedDict``; what the thesis' controller measures)
    ``position``  motor angles CR/r [rad] (encoders: θ = x / r), shape (3,);
    ``velocity``  motor rates [rad/s], shape (3,);
    ``current``   armature currents [A], shape (3,);
    ``command``   the commanded motor angles R/r [rad], shape (3,).
Reward
    Mean over the axes of ``rewards.tolerance(|R − CR|, bounds=(0, 1e-4 in), margin=1 in, gaussian,
    value_at_margin=0.1)``: 1 on an axis once its error is inside the thesis' move band (1e-4 in,
    :data:`mjarm.systems.rectangular.MOVE_BAND_IN`), 0.1 one stroke (1 in) away.  In [0, 1].
Termination
    Time limit (80 ms for the unit step, ``run()``'s default duration; 120 ms for the payload step, as
    the loads experiments) ends the episode with discount 1.  It terminates early with discount 0 if
    any axis is more than :data:`RUNAWAY_IN` (3 in, three strokes) from its command: the arm ran away.
    A non-finite state raises dm_control's ``PhysicsError``.

Tasks
    ``unit_step``     the unit step on all three axes, unloaded, no gravity (Figs 6.1-6.3).
    ``payload_step``  the same step carrying the critical payload 0.83 oz·s²/in (Figs 6.4-6.6).
"""
from __future__ import annotations

import numpy as np
from dm_control.utils import containers

from ..errors import check_finite_number
from ..systems import rectangular as rect
from . import _arm, _common

DOMAIN = "rectangular"
SUITE = containers.TaggedTasks()

PHYSICS_TIMESTEP = rect.MUJOCO_TIMESTEP          # 10 µs (the experiments' step, errata E000-R05)
CONTROL_TIMESTEP = PHYSICS_TIMESTEP              # see the module docstring
UNIT_STEP_TIME_LIMIT = 0.08                      # s, run()'s default duration
PAYLOAD = 0.83                                   # oz·s²/in: the thesis' critical load (ch. VI.B.1.a, Figs 6.4-6.6)
PAYLOAD_TIME_LIMIT = 0.12                        # s, the loads experiments' duration
REWARD_BAND_IN = rect.MOVE_BAND_IN               # 1e-4 in
REWARD_MARGIN_IN = rect.STROKE_IN                # 1 in
RUNAWAY_IN = 3.0 * rect.STROKE_IN                # early termination (discount 0)


class Physics(_arm.ArmPhysics):
    """The rectangular arm (axis order x, y, z); see :class:`mjarm.suite._arm.ArmPhysics` for the accessors."""

    @classmethod
    def from_params(cls, p, *, load: float = 0.0, gravity: bool = False,
                    timestep: float = PHYSICS_TIMESTEP) -> "Physics":
        arm = rect.build(p, load=load, gravity=gravity, timestep=timestep)
        return cls.from_mj_model(arm.model, arm=arm)

    @property
    def pinion_radius_in(self) -> float:
        """Pinion radius r [in] (motor angle θ = x / r)."""
        return self.arm.params.v("r")

    def position_in(self) -> np.ndarray:
        """Axis positions CR [in], shape (3,)."""
        return self.motor_angle() * self.pinion_radius_in


def _step_task(targets_in, random):
    if targets_in is not None:
        targets_in = np.array(targets_in, float).reshape(3)

    def command_rad(p):
        t_in = np.array([p.v("RX"), p.v("RY"), p.v("RZ")]) if targets_in is None else targets_in
        return t_in / p.v("r")                   # motor rad, the same expression as rectangular.run()

    return _arm.StepTask(command_rad=command_rad, length_per_rad=lambda p: p.v("r"), band=REWARD_BAND_IN,
                         margin=REWARD_MARGIN_IN, runaway=RUNAWAY_IN, actuators=rect.ACTUATORS, random=random)


def _make(params, *, load, gravity, targets_in, time_limit, random, environment_kwargs):
    p = _common.resolve_params(params, rect.PARAM_SETS, rect.AS_RUN)
    load = check_finite_number("load", load, lo=0.0)
    physics = Physics.from_params(p, load=load, gravity=bool(gravity))
    return _common.make_environment(
        physics, _step_task(targets_in, random),
        defaults={"time_limit": time_limit, "control_timestep": CONTROL_TIMESTEP},
        environment_kwargs=environment_kwargs)


@SUITE.add("thesis")
def unit_step(params=None, *, random=None, environment_kwargs=None, gravity=False, targets_in=None, load=0.0):
    """Unit step on x, y, z, unloaded, no gravity (seed 000, Figs 6.1-6.3); 80 ms.

    Task options: ``gravity`` (App. E), ``targets_in`` (RX, RY, RZ [in]), ``load`` [oz·s²/in].
    """
    return _make(params, load=load, gravity=gravity, targets_in=targets_in, time_limit=UNIT_STEP_TIME_LIMIT,
                 random=random, environment_kwargs=environment_kwargs)


@SUITE.add("thesis")
def payload_step(params=None, *, random=None, environment_kwargs=None, gravity=False, targets_in=None,
                 load=PAYLOAD):
    """Unit step carrying the critical payload 0.83 oz·s²/in (seed 000, Figs 6.4-6.6); 120 ms."""
    return _make(params, load=load, gravity=gravity, targets_in=targets_in, time_limit=PAYLOAD_TIME_LIMIT,
                 random=random, environment_kwargs=environment_kwargs)


def thesis_policy(env, *, params=None, velocity: str = "measured") -> _arm.ThesisPolicy:
    """The thesis' curve follower as a policy for ``env`` (parameters: as-run unless given)."""
    return _arm.ThesisPolicy(env, _common.resolve_params(params, rect.PARAM_SETS, env.physics.params),
                             velocity=velocity)


def run_episode(env, policy, *, record_every: int | None = None) -> rect.Move:
    """One episode as a :class:`mjarm.systems.rectangular.Move` (inches), comparable with ``run()``.

    Default ``record_every``: every 50 µs, as :func:`mjarm.systems.rectangular.run`.
    """
    if record_every is None:
        record_every = max(1, int(round(5e-5 / env.control_timestep())))
    return _arm.run_episode(env, policy, move_cls=rect.Move, length_per_rad=env.physics.pinion_radius_in,
                            record_every=record_every)
