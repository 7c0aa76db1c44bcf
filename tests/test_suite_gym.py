"""The Gymnasium wrapper: Gymnasium's own checker on every task, and the dm_env -> Gymnasium episode-end mapping."""
from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "osmesa")

import gymnasium  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

from mjarm import suite  # noqa: E402
from mjarm.suite.gym import GymEnv, make, register_all  # noqa: E402

# Gymnasium's checker recommends [-1, 1] action boxes and finite observation bounds; the suite's spaces are
# physical (volts, mA, N·m) and unbounded where the quantity is, deliberately (docs/suite.md, Gymnasium).
pytestmark = pytest.mark.filterwarnings(
    "ignore:.*(symmetric and normalized|space minimum value is -infinity|space maximum value is infinity).*")


@pytest.mark.parametrize("domain,task", list(suite.ALL_TASKS))
def test_gymnasium_check_env(domain, task):
    env = make(domain, task)
    check_env(env, skip_render_check=True)
    assert env.action_space.shape == env.env.action_spec().shape
    env.close()


def test_time_limit_is_truncation_and_runaway_is_termination():
    env = make("rectangular", "unit_step", environment_kwargs={"time_limit": 3e-5})
    env.reset(seed=0)
    out = [env.step(np.zeros(3)) for _ in range(3)]
    assert [o[3] for o in out] == [False, False, True] and not any(o[2] for o in out)
    env = make("rectangular", "unit_step", task_kwargs={"targets_in": [0.0, 0.0, 5.0]})
    env.reset()
    _, _, terminated, truncated, info = env.step(np.zeros(3))
    assert terminated and not truncated and info["discount"] == 0.0


def test_seed_reseeds_the_task():
    env = make("pogo", "balance")
    a = env.reset(seed=7)[0]["rod_angle"]
    b = env.reset(seed=8)[0]["rod_angle"]
    c = env.reset(seed=7)[0]["rod_angle"]
    assert a[0] != b[0] and a[0] == c[0]


def test_render_rgb_array_and_registry():
    env = make("rectangular", "unit_step", render_mode="rgb_array", width=64, height=48)
    env.reset()
    img = env.render()
    assert img.shape == (48, 64, 3) and img.std() > 0
    env.close()
    ids = register_all()
    assert "mjarm/rectangular-unit_step-v0" in ids and len(ids) == len(suite.ALL_TASKS)
    g = gymnasium.make("mjarm/rectangular-unit_step-v0")
    assert isinstance(g.unwrapped, GymEnv)
    g.close()
