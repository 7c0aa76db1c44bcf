"""A Gymnasium view of any :mod:`mjarm.suite` environment.

    >>> from mjarm.suite.gym import make
    >>> env = make("rectangular", "unit_step")          # a gymnasium.Env
    >>> obs, info = env.reset(seed=0)
    >>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

The mapping of dm_env's episode end: a LAST time step with discount 0 is ``terminated`` (the task's
documented failure: the arm ran away, the pendulum fell, ...), with discount 1 ``truncated`` (the time
limit).  Observations are a ``spaces.Dict`` of the suite's named arrays (float64); the action space
is the suite's action spec (a ``Box`` with the physical bounds, ±inf where the source has none).
``reset(seed=...)`` reseeds the task's ``random``.  ``render()`` (``render_mode="rgb_array"``) is
``physics.render`` from the model's first named camera unless ``camera`` is given.
"""
from __future__ import annotations

import gymnasium
import mujoco
import numpy as np
from gymnasium import spaces

from ..errors import ParameterError


def _box(spec) -> spaces.Box:
    lo = np.broadcast_to(getattr(spec, "minimum", -np.inf), spec.shape).astype(np.float64)
    hi = np.broadcast_to(getattr(spec, "maximum", np.inf), spec.shape).astype(np.float64)
    return spaces.Box(lo, hi, shape=spec.shape, dtype=np.float64)


class GymEnv(gymnasium.Env):
    """``gymnasium.Env`` around a ``dm_control.rl.control.Environment`` of the suite.

    Args:
        env: the dm_control environment (``mjarm.suite.load(...)``).
        render_mode: ``None`` or ``"rgb_array"``.
        camera: camera name for ``render`` (default: the model's first camera).
        width, height: render size [px].
    """

    metadata = {"render_modes": ["rgb_array"]}

    def __init__(self, env, *, render_mode: str | None = None, camera: str | None = None,
                 width: int = 320, height: int = 240):
        if render_mode not in (None, "rgb_array"):
            raise ParameterError("render_mode", render_mode, "None or 'rgb_array'")
        self.env = env
        self.render_mode = render_mode
        m = env.physics.model.ptr
        self.camera = camera if camera is not None else mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_CAMERA, 0)
        self.width, self.height = int(width), int(height)
        self.observation_space = spaces.Dict({k: _box(s) for k, s in env.observation_spec().items()})
        self.action_space = _box(env.action_spec())
        self.metadata = dict(self.metadata, render_fps=max(1, int(round(1.0 / env.control_timestep()))))

    def _obs(self, ts):
        return {k: np.asarray(v, np.float64) for k, v in ts.observation.items()}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self.env.task.random.seed(seed)
        ts = self.env.reset()
        return self._obs(ts), {"time": float(self.env.physics.data.time)}

    def step(self, action):
        ts = self.env.step(action)          # the task checks it (suite._common.Task.checked_action)
        last = ts.last()
        terminated = bool(last and ts.discount == 0.0)
        truncated = bool(last and not terminated)
        return (self._obs(ts), float(ts.reward), terminated, truncated,
                {"time": float(self.env.physics.data.time), "discount": float(ts.discount)})

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return self.env.physics.render(height=self.height, width=self.width, camera_id=self.camera)

    def close(self):
        self.env.physics.free()


def make(domain: str, task: str, *, render_mode: str | None = None, camera: str | None = None, width: int = 320,
         height: int = 240, **load_kwargs) -> GymEnv:
    """``GymEnv(mjarm.suite.load(domain, task, **load_kwargs), ...)``."""
    from . import load
    return GymEnv(load(domain, task, **load_kwargs), render_mode=render_mode, camera=camera, width=width,
                  height=height)


def register_all(prefix: str = "mjarm") -> list[str]:
    """Register every suite task with Gymnasium as ``"<prefix>/<domain>-<task>-v0"``; returns the ids."""
    from . import ALL_TASKS
    ids = []
    for d, t in ALL_TASKS:
        gid = f"{prefix}/{d}-{t}-v0"
        if gid not in gymnasium.registry:
            gymnasium.register(id=gid, entry_point="mjarm.suite.gym:make", kwargs={"domain": d, "task": t})
        ids.append(gid)
    return ids
