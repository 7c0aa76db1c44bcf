"""mjarm.suite consistency: the sources' controllers as policies reproduce the systems' own runs.

Tolerance: **exact equality** (``np.array_equal``, not allclose).  The loop is the same computation
in the same order: the environment's plant is the system's ``build()`` model, the policy is the
unchanged controller class fed from the observation, the action goes through the same drive, and
the control timestep is the loop's own (the physics step for the seed-000 curve follower, which
evaluates its amplifier every integration step; Ts = 10 ms for the pogo's sampled law).  So every
recorded signal — and therefore every metric computed from them — must be bit-identical; any
reordering of floating-point operations (e.g. an extra voltage scaling, a different clock) fails.
"""
from __future__ import annotations

import math
import os

os.environ.setdefault("MUJOCO_GL", "osmesa")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from mjarm import suite  # noqa: E402
from mjarm.suite import agv as sagv  # noqa: E402
from mjarm.suite import flexible as sflex  # noqa: E402
from mjarm.suite import pickplace as spick  # noqa: E402
from mjarm.suite import pogo as spogo  # noqa: E402
from mjarm.suite import rectangular as srect  # noqa: E402
from mjarm.suite import revolute as srev  # noqa: E402
from mjarm.systems import agv, flexible, pickplace, pogo, rectangular, revolute  # noqa: E402

MOVE_SIGNALS = ("t", "cr", "crdot", "r", "v", "current")
CONTROLLER_SIGNALS = ("c", "cdot", "xdot", "km")      # the controller's own state; row 0 is before its first call


def mjarm_run_metrics(system: str) -> dict:
    """``mjarm run <system> --json`` with default options, through the CLI's own parser and handler."""
    from mjarm import cli
    args = cli.build_parser().parse_args(["run", system, "--json"])
    return args._handler(args)["metrics"]


def assert_moves_identical(env_move, run_move):
    assert env_move.t.shape == run_move.t.shape
    for k in MOVE_SIGNALS:
        assert np.array_equal(getattr(env_move, k), getattr(run_move, k)), k
    for k in CONTROLLER_SIGNALS:
        assert np.array_equal(getattr(env_move, k)[1:], getattr(run_move, k)[1:]), k
        assert np.all(np.isnan(getattr(env_move, k)[0]))


# The payload variants are the same loop with a heavier plant; they run with ``-m slow`` (CI keeps one
# consistency case per system under the fast-suite budget).
@pytest.mark.parametrize("task,kw,limit", [
    ("unit_step", {}, srect.UNIT_STEP_TIME_LIMIT),
    pytest.param("payload_step", {"load": srect.PAYLOAD, "duration": 0.12}, srect.PAYLOAD_TIME_LIMIT,
                 marks=pytest.mark.slow)])
def test_rectangular_thesis_policy_reproduces_run(task, kw, limit):
    env = suite.load("rectangular", task)
    mv = srect.run_episode(env, srect.thesis_policy(env))
    ref = rectangular.run(rectangular.AS_RUN, **kw)
    assert mv.t[-1] == pytest.approx(limit, abs=1e-12)      # the documented episode length
    assert mv.meta["discount"] == 1.0                       # ended by the time limit, not terminated
    assert_moves_identical(mv, ref)
    assert rectangular.metrics(mv) == rectangular.metrics(ref)
    # and the move is the thesis' one (Fig. 6.2: "42 msec", y before z before x), not just equal
    if task == "unit_step":
        m = rectangular.metrics(mv)
        assert m == mjarm_run_metrics("rectangular")            # the user's path: `mjarm run rectangular`
        assert m["axis_order"] == ["y", "z", "x"]
        assert abs(m["move_time_s"] - 0.042) <= 1e-3


@pytest.mark.parametrize("task,load", [("unit_step", 0.0),
                                       pytest.param("payload_step", srev.PAYLOAD, marks=pytest.mark.slow)])
def test_revolute_thesis_policy_reproduces_run(task, load):
    env = suite.load("revolute", task)
    mv = srev.run_episode(env, srev.thesis_policy(env))
    ref = revolute.run(revolute.PUBLISHED, load=load)
    assert mv.t[-1] == pytest.approx(srev.TIME_LIMIT, abs=1e-12)
    assert_moves_identical(mv, ref)
    assert revolute.metrics(mv) == revolute.metrics(ref)
    if task == "unit_step":
        assert revolute.metrics(mv) == mjarm_run_metrics("revolute")


def test_pogo_balance_law_reproduces_run_recovery():
    """States at every control instant (every Ts = 20 physics steps) are identical to run_recovery's.

    ``recovery_metrics`` on the environment's trace (sampled at Ts) then equals the metrics of
    run_recovery's trace subsampled at Ts exactly; against run_recovery's full-rate trace the event
    times differ by less than one sample Ts (the environment only sees the control instants).
    """
    env = suite.load("pogo", "recover")
    tr = spogo.run_episode(env, spogo.thesis_policy(env))
    a0_deg = math.degrees(spogo.feasibility_angle(pogo.AS_RUN))
    ref, _, _ = pogo.run_recovery(pogo.AS_RUN, a0_deg=a0_deg, duration=spogo.TIME_LIMIT)
    every = int(round(pogo.AS_RUN.si("Ts") / spogo.PHYSICS_TIMESTEP))
    assert every == 20
    assert np.array_equal(tr.t, ref.t[::every])
    assert np.array_equal(tr["x"], ref["x"][::every])
    assert np.array_equal(tr["V"], ref["V"][::every])
    sub = type(ref)(t=ref.t[::every], signals={k: v[::every] for k, v in ref.signals.items()}, units=ref.units)
    kappa = pogo.AS_RUN.si("kappa")
    m_env, m_full = pogo.recovery_metrics(tr, kappa), pogo.recovery_metrics(ref, kappa)
    assert m_env == pogo.recovery_metrics(sub, kappa)
    assert m_env["reached_upright"] and not m_env["fell"]
    ts = pogo.AS_RUN.si("Ts")
    for k in ("time_to_upright_s", "settle_time_1deg_s"):
        assert abs(m_env[k] - m_full[k]) < ts, k


FLEX_PREFIX_S = 0.5       # 2500 physics steps: exact equality on a prefix implies it for any metric of that prefix


@pytest.mark.parametrize("policy", ["shaped", "thesis"])
def test_flexible_policies_reproduce_run_physical(policy):
    """``legacy_step=False`` gives run_physical's timing (its controllers read the tip kinematics one step
    old); then every recorded signal of the first 0.5 s is identical, for mjarm's shaped servo and for the
    thesis' computed torque + inverse hydraulics."""
    env = suite.load("flexible", "move", environment_kwargs={"time_limit": FLEX_PREFIX_S, "legacy_step": False})
    pol = sflex.shaped_policy(env) if policy == "shaped" else sflex.thesis_policy(env)
    run = sflex.run_episode(env, pol)
    ref = flexible.run_physical(0.0, controller=policy, duration=FLEX_PREFIX_S)
    for k in ("t", "theta", "V", "phi", "current", "torque", "PL", "qpos"):
        assert np.array_equal(getattr(run, k), getattr(ref, k)), k


@pytest.mark.slow
def test_flexible_shaped_full_move_metrics():
    """The whole 5 s episode (FINTIM) under the shaped servo: motion_metrics equal run_physical's exactly."""
    env = suite.load("flexible", "move", environment_kwargs={"legacy_step": False})
    run = sflex.run_episode(env, sflex.shaped_policy(env))
    ref = flexible.run_physical(0.0, controller="shaped", duration=sflex.TIME_LIMIT)
    assert abs(run.t[-1] - sflex.TIME_LIMIT) < 1e-9
    end = ref.meta["move_end"]
    mm = flexible.motion_metrics
    assert mm(run.t, run.phi, 1.0, after=end) == mm(ref.t, ref.phi, 1.0, after=end)


PICK_PREFIX_S = 0.3       # 300 RK4 steps of the 5 s cycle (the controllers' model costs ~3 ms per call)


@pytest.mark.parametrize("name", ["ct", "mct", "adaptive"])
def test_pickplace_controllers_reproduce_run(name):
    """The source's tracking controllers as policies: every recorded signal of the first 0.3 s identical
    to ``pickplace.run()`` (same RK4 plant, same torque hold, the controller object unchanged)."""
    env = suite.load("pickplace", "track", environment_kwargs={"time_limit": PICK_PREFIX_S})
    r = spick.run_episode(env, spick.thesis_policy(env, name))
    ref = pickplace.run(name, cycles=PICK_PREFIX_S / spick.CYCLE)
    for k in ("t", "q", "qd", "q_des", "qd_des", "tau"):
        assert np.array_equal(getattr(r, k), getattr(ref, k)), k


@pytest.mark.slow
def test_pickplace_mct_cycle_metrics():
    env = suite.load("pickplace", "track")
    r = spick.run_episode(env, spick.thesis_policy(env, "mct"))
    ref = pickplace.run("mct", cycles=1)
    assert abs(r.t[-1] - spick.CYCLE) < 1e-9
    assert pickplace.metrics(r) == pickplace.metrics(ref)


@pytest.mark.parametrize("sampled,duration", [(True, sagv.TIME_LIMIT), (False, 0.2)])
def test_agv_speed_loop_reproduces_run_loop(sampled, duration):
    """Controller 2 (eq 7.30) as a policy: sampled at Ts (the default control timestep, whole 1.5 s
    episode) and continuous (``n_sub_steps=1``, a 0.2 s prefix); every signal at every control instant
    identical to ``agv.run_loop``'s, and so its step metrics."""
    kw = {} if sampled else {"n_sub_steps": 1, "time_limit": duration}
    env = suite.load("agv", "speed_step", environment_kwargs=kw)
    tr = sagv.run_episode(env, sagv.thesis_policy(env))
    every = int(round(env.control_timestep() / env.physics.timestep()))
    _, ref = agv.run_loop(controller="2", sampled=sampled, reference=agv.StepReference(sagv.STEP), duration=duration,
                          record_every=every)
    assert np.array_equal(tr.t, ref.t)
    for k in ("motor_speed", "reference", "current", "voltage", "body"):
        assert np.array_equal(tr[k], ref[k]), k
    if sampled:
        sm = agv.ref.step_metrics
        assert sm(tr.t, tr["motor_speed"][:, 0]) == sm(ref.t, ref["motor_speed"][:, 0])


def test_rectangular_control_timestep_choice():
    """Why the rectangular control timestep is the 10 µs physics step, not the sampling period T: holding the
    thesis' amplifier output for T = 250 µs (``control_timestep=T``) makes the bang-bang amplifier chatter
    beyond the 1e-4 in move band on every axis (measured ~1e-3 in), so the move never completes; at 10 µs
    the steady-state error stays below it (ch. VI.B.1.a: 'of the order of 1e-5 inches')."""
    env = suite.load("rectangular", "unit_step", environment_kwargs={"control_timestep": rectangular.AS_RUN.v("T")})
    assert env.control_timestep() == pytest.approx(2.5e-4, rel=1e-12)
    m = rectangular.metrics(srect.run_episode(env, srect.thesis_policy(env), record_every=1))
    assert min(m["steady_state_error"]) > rectangular.MOVE_BAND_IN
    assert math.isnan(m["move_time_s"])

