"""mjarm.suite: dm_env conformance and the suite's invariants, over every (domain, task) in ALL_TASKS.

* Conformance: one ``dm_env.test_utils.EnvironmentTestMixin`` test case per task (generated below),
  with a short time limit so the random action sequence crosses at least two episode ends (the mixin
  checks the FIRST/MID/LAST contract only when an episode ends; :meth:`test_episode_end_reached`
  makes sure it did).
* Invariants (as dm_control's suite_test): every element named, a named camera, OSMesa renders a
  non-blank small image, identical trajectories for a seed (and different initial states for
  different seeds where the task randomizes), rewards in [0, 1], discounts in {0, 1}, observation
  arrays not sharing memory, ``environment_kwargs`` passed through, unknown options are errors.
* Physical inputs: the action bounds are the sources' saturation limits (cited), an action beyond
  them acts as the bound (saturating amplifier / valve), and the voltage action really is the
  terminal voltage (the armature current after one step from rest matches L di/dt = V − R i).
"""
from __future__ import annotations

import math
import os

os.environ.setdefault("MUJOCO_GL", "osmesa")
os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

import dm_env  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from absl.testing import absltest  # noqa: E402
from dm_env import test_utils  # noqa: E402

from mjarm import suite  # noqa: E402
from mjarm.errors import ParameterError  # noqa: E402

TASKS = list(suite.ALL_TASKS)
SHORT_STEPS = 12          # control steps per episode in the conformance runs (time_limit = 12 control steps)


def short_env(domain, task, **kw):
    env = suite.load(domain, task, **kw)
    dt = env.control_timestep()
    return suite.load(domain, task, environment_kwargs={"time_limit": SHORT_STEPS * dt}, **kw)


def uniform_actions(spec, n, seed, scale=None):
    """Uniform in the bounds; an unbounded input (pickplace's torques) within ±``scale``."""
    rng = np.random.RandomState(seed)
    lo, hi = getattr(spec, "minimum", -np.inf), getattr(spec, "maximum", np.inf)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        lo, hi = np.maximum(lo, -scale) * np.ones(spec.shape), np.minimum(hi, scale) * np.ones(spec.shape)
    return [rng.uniform(lo, hi) for _ in range(n)]


def scale_of(domain):
    return getattr(suite.domain(domain), "RANDOM_ACTION_SCALE", None)


# ----------------------------------------------------------------------------------------------
# dm_env conformance, one generated TestCase per task
# ----------------------------------------------------------------------------------------------
def _conformance_case(domain, task):
    class Case(test_utils.EnvironmentTestMixin, absltest.TestCase):
        def make_object_under_test(self):
            return short_env(domain, task, random=0)

        def make_action_sequence(self):
            yield from uniform_actions(self.environment.action_spec(), 2 * SHORT_STEPS + 5, seed=1,
                                       scale=scale_of(domain))

        def test_episode_end_reached(self):
            ts = self.environment.reset()
            lasts = 0
            for a in self.make_action_sequence():
                ts = self.environment.step(a)
                lasts += ts.last()
            self.assertGreaterEqual(lasts, 2, "the action sequence must cross two episode ends")

    Case.__name__ = Case.__qualname__ = f"TestConformance_{domain}_{task}"
    return Case


for _d, _t in TASKS:
    _c = _conformance_case(_d, _t)
    globals()[_c.__name__] = _c
del _d, _t, _c


def test_all_tasks_lists_every_landed_domain():
    """ALL_TASKS holds the seed-000 arms and the pogo (their system modules have landed)."""
    domains = {d for d, _ in TASKS}
    assert {"rectangular", "revolute", "pogo", "flexible", "pickplace", "agv"} <= domains
    assert ("rectangular", "unit_step") in TASKS and ("rectangular", "payload_step") in TASKS
    assert set(suite.TASKS_BY_DOMAIN) == domains
    assert len(set(TASKS)) == len(TASKS)


def test_every_registered_system_has_a_domain():
    """A system that lands in mjarm.systems (registry) without a suite domain fails here, so CI's conformance
    and consistency coverage cannot silently miss it."""
    from mjarm import registry
    registry.load_all()
    assert set(registry.SYSTEMS) <= set(suite.DOMAINS)
    for d in suite.DOMAINS:
        mod = suite.domain(d)
        assert callable(mod.thesis_policy) and callable(mod.run_episode) and mod.Physics.__doc__


# ----------------------------------------------------------------------------------------------
# Invariants
# ----------------------------------------------------------------------------------------------
_O = mujoco.mjtObj
_OBJ = [(_O.mjOBJ_BODY, "nbody"), (_O.mjOBJ_JOINT, "njnt"), (_O.mjOBJ_GEOM, "ngeom"), (_O.mjOBJ_SITE, "nsite"),
        (_O.mjOBJ_CAMERA, "ncam"), (_O.mjOBJ_LIGHT, "nlight"), (_O.mjOBJ_MESH, "nmesh"), (_O.mjOBJ_TEXTURE, "ntex"),
        (_O.mjOBJ_MATERIAL, "nmat"), (_O.mjOBJ_EQUALITY, "neq"), (_O.mjOBJ_TENDON, "ntendon"),
        (_O.mjOBJ_ACTUATOR, "nu"), (_O.mjOBJ_SENSOR, "nsensor")]


@pytest.mark.parametrize("domain,task", TASKS)
def test_every_element_named_and_a_camera(domain, task):
    m = suite.load(domain, task).physics.mj_model
    unnamed = [(t.name, i) for t, n in _OBJ for i in range(getattr(m, n)) if not mujoco.mj_id2name(m, t, i)]
    assert unnamed == []
    assert m.ncam >= 1


@pytest.mark.parametrize("domain", sorted(suite.TASKS_BY_DOMAIN))
def test_render_osmesa_small_image(domain):
    """physics.render() under OSMesa: a 64x48 frame from the first named camera, not blank."""
    task = suite.TASKS_BY_DOMAIN[domain][0]
    env = suite.load(domain, task)
    env.reset()
    cam = mujoco.mj_id2name(env.physics.mj_model, mujoco.mjtObj.mjOBJ_CAMERA, 0)
    img = env.physics.render(height=48, width=64, camera_id=cam)
    try:
        assert img.shape == (48, 64, 3) and img.dtype == np.uint8
        med = np.median(img.reshape(-1, 3), axis=0)
        off = (np.abs(img.astype(int) - med).max(axis=-1) > 8).mean()
        assert off > 0.005, "blank frame"          # the blank predicate of tests/test_render.py
    finally:
        env.physics.free()


def _trajectory(domain, task, seed, n):
    env = short_env(domain, task, random=seed)
    acts = uniform_actions(env.action_spec(), n, seed=seed + 100, scale=scale_of(domain))
    out = [env.reset()]
    for a in acts:
        out.append(env.step(a))
    return out


@pytest.mark.parametrize("domain,task", TASKS)
def test_deterministic_for_a_seed(domain, task):
    a, b = _trajectory(domain, task, 3, 2 * SHORT_STEPS + 3), _trajectory(domain, task, 3, 2 * SHORT_STEPS + 3)
    for x, y in zip(a, b):
        assert x.step_type == y.step_type and x.reward == y.reward and x.discount == y.discount
        for k in x.observation:
            np.testing.assert_array_equal(x.observation[k], y.observation[k])


RANDOMIZED = [(d, t) for d, t in TASKS if t in getattr(suite.domain(d), "RANDOMIZED_TASKS", ())]


def test_some_task_is_randomized():
    assert ("pogo", "balance") in RANDOMIZED           # so the next test is not vacuous


@pytest.mark.parametrize("domain,task", RANDOMIZED)
def test_randomized_tasks_use_their_random(domain, task):
    """A task documented as randomized starts differently for different seeds, identically for one."""
    o = [suite.load(domain, task, random=s).reset().observation for s in (1, 2, 1)]
    assert any(not np.array_equal(o[0][k], o[1][k]) for k in o[0])
    assert all(np.array_equal(o[0][k], o[2][k]) for k in o[0])


@pytest.mark.parametrize("domain,task", TASKS)
def test_rewards_in_unit_interval_and_discounts(domain, task):
    for ts in _trajectory(domain, task, 5, 2 * SHORT_STEPS + 3)[1:]:
        if ts.first():
            assert ts.reward is None
            continue
        assert 0.0 <= ts.reward <= 1.0
        assert ts.discount in (0.0, 1.0)


@pytest.mark.parametrize("domain,task", TASKS)
def test_observations_named_specs_and_no_shared_memory(domain, task):
    env = suite.load(domain, task)
    spec = env.observation_spec()
    t0 = env.reset()
    t1 = env.step(np.zeros(env.action_spec().shape))
    assert list(spec) == list(t0.observation)
    for k, s in spec.items():
        assert s.name == k and s.dtype == np.float64
        s.validate(t1.observation[k])
        assert not np.may_share_memory(t0.observation[k], t1.observation[k]), k


@pytest.mark.parametrize("domain,task", TASKS)
def test_environment_kwargs_pass_through(domain, task):
    env = suite.load(domain, task, environment_kwargs={"flat_observation": True})
    assert set(env.observation_spec()) == {"observations"}
    base = suite.load(domain, task)
    env2 = suite.load(domain, task, environment_kwargs={"n_sub_steps": 3})
    assert env2.control_timestep() == pytest.approx(3 * base.physics.timestep(), rel=1e-12)


def test_unknown_options_are_errors():
    with pytest.raises(ParameterError, match="domain"):
        suite.load("nonesuch", "unit_step")
    with pytest.raises(ParameterError, match="task"):
        suite.load("rectangular", "nonesuch")
    with pytest.raises(ParameterError, match="task_kwargs"):
        suite.load("rectangular", "unit_step", task_kwargs={"lod": 1.0})
    with pytest.raises(ParameterError, match="environment_kwargs"):
        suite.load("rectangular", "unit_step", environment_kwargs={"time_limt": 1.0})
    with pytest.raises(ParameterError, match="params"):
        suite.load("rectangular", "unit_step", params="as-printed")


# ----------------------------------------------------------------------------------------------
# Physical inputs
# ----------------------------------------------------------------------------------------------
# The sources' saturation limits: seed 000 ch. III.B (±150 V amplifier, both arms); seed 003 sec. 2.1 /
# appendix A2 'Vmax = 24' (pogo wheel motor); seed 002 ch. IV.F (valve saturation at 15 mA); seed 001
# section 8 (joint torques, no limit stated: unbounded); seed 004 (motor voltages, no supply limit in the
# excerpt: unbounded).
ACTION_LIMITS = {"rectangular": 150.0, "revolute": 150.0, "pogo": 24.0, "flexible": 15.0, "pickplace": np.inf,
                 "agv": np.inf}


@pytest.mark.parametrize("domain,task", [(d, t) for d, t in TASKS if d in ACTION_LIMITS])
def test_action_bounds_are_the_source_saturation(domain, task):
    spec = suite.load(domain, task).action_spec()
    if not np.isfinite(ACTION_LIMITS[domain]):
        assert not hasattr(spec, "minimum")                           # a plain, unbounded Array
        return
    np.testing.assert_array_equal(spec.maximum, ACTION_LIMITS[domain])
    np.testing.assert_array_equal(spec.minimum, -ACTION_LIMITS[domain])


def test_every_domain_has_its_source_limit_listed():
    assert set(suite.TASKS_BY_DOMAIN) <= set(ACTION_LIMITS)


@pytest.mark.parametrize("domain,task", [(d, t) for d, t in TASKS if np.isfinite(ACTION_LIMITS.get(d, np.inf))])
def test_action_beyond_bounds_acts_as_the_bound(domain, task):
    """The input saturates: 10x the bound gives exactly the trajectory of the bound."""
    spec = suite.load(domain, task).action_spec()
    out = []
    for scale in (1.0, 10.0):
        env = suite.load(domain, task, random=0)
        ts = env.reset()
        for _ in range(3):
            ts = env.step(spec.maximum * scale)
        out.append(ts.observation)
    for k in out[0]:
        np.testing.assert_array_equal(out[0][k], out[1][k])


@pytest.mark.parametrize("domain", ["rectangular", "revolute"])
def test_voltage_action_is_the_terminal_voltage(domain):
    """From rest, one physics step at V: i(h) = V/R·(1 − exp(−h·R/L)) (eq. 3.1 with ω(0) = 0).

    MuJoCo's Euler step integrates the dcmotor current exactly with the back-EMF of the state at
    the start of the step (zero here), so the match is to rounding (rtol 1e-9).  Passing V straight
    to ``ctrl`` would be off by the voltage scale sqrt(Kt/Ke) − 1 = 2.4e-3 (Kt ≠ Kv in SI).
    """
    env = suite.load(domain, "unit_step", environment_kwargs={"n_sub_steps": 1})
    p = env.physics.params
    env.reset()
    v = np.array([100.0, -50.0, 25.0])
    ts = env.step(v)
    h, R, L = env.physics.timestep(), p.si("R"), p.si("L")
    np.testing.assert_allclose(ts.observation["current"], v / R * (1 - math.exp(-h * R / L)), rtol=1e-9)
    np.testing.assert_allclose(env.physics.terminal_voltage(), v, rtol=1e-12)


def test_physics_copy_keeps_accessors():
    env = suite.load("rectangular", "unit_step")
    env.reset()
    env.step(np.full(3, 150.0))
    c = env.physics.copy()
    np.testing.assert_array_equal(c.armature_current(), env.physics.armature_current())
    np.testing.assert_array_equal(c.motor_angle(), env.physics.motor_angle())


def test_flexible_copy_carries_the_pressure():
    """The load pressure lives in the hydraulic drive, not in MjData: Physics.copy must copy it, unshared."""
    env = suite.load("flexible", "move")
    env.reset()
    for _ in range(5):
        env.step(np.array([15.0]))
    c = env.physics.copy()
    np.testing.assert_array_equal(c.load_pressure(), env.physics.load_pressure())
    c.set_valve_current([-15.0])
    c.step(3)
    assert c.load_pressure()[0] != env.physics.load_pressure()[0]


def test_flexible_state_includes_the_pressure():
    """get_state / set_state round trip: replaying from a saved state gives the same future only because the
    pressure is in it (without it the hub torque would restart from the later pressure)."""
    env = suite.load("flexible", "move")
    env.reset()
    for _ in range(5):
        env.step(np.array([10.0]))
    saved = env.physics.get_state()
    assert saved[-1] == env.physics.load_pressure()[0]
    first = [env.step(np.array([-15.0])).observation for _ in range(5)]
    env.physics.set_state(saved)
    again = [env.step(np.array([-15.0])).observation for _ in range(5)]
    for a, b in zip(first, again):
        for k in a:
            np.testing.assert_array_equal(a[k], b[k])


def test_runaway_terminates_with_discount_zero():
    """The documented early termination: an axis 3 in from its command ends the episode, discount 0."""
    env = suite.load("rectangular", "unit_step", task_kwargs={"targets_in": [1.0, 1.0, -3.5]})
    ts = env.reset()
    assert ts.first()
    ts = env.step(np.zeros(3))              # |R − CR| = 3.5 in > 3 in on z
    assert ts.last() and ts.discount == 0.0


def test_reward_is_one_inside_the_band_and_tenth_a_stroke_away():
    """rectangular: tolerance(|R − CR|, (0, 1e-4 in), margin 1 in, gaussian, 0.1) averaged over axes."""
    env = suite.load("rectangular", "unit_step", task_kwargs={"targets_in": [0.0, 0.0, 0.0]})
    env.reset()
    assert env.step(np.zeros(3)).reward == 1.0
    env = suite.load("rectangular", "unit_step", task_kwargs={"targets_in": [1.0 + 1e-4, 0.0, 0.0]})
    env.reset()
    assert env.step(np.zeros(3)).reward == pytest.approx((0.1 + 1.0 + 1.0) / 3, rel=1e-6)


def test_first_time_step_has_no_reward():
    ts = suite.load("rectangular", "unit_step").reset()
    assert ts.step_type == dm_env.StepType.FIRST and ts.reward is None and ts.discount is None
