"""Pieces every mjarm suite domain shares: the Physics base, the task base, specs and rewards.

A domain module (``mjarm.suite.<domain>``) builds its model with the *system's own* spec builder and
parameter sets (:mod:`mjarm.systems.<system>`), wraps the compiled ``mujoco.MjModel`` in a
:class:`Physics` subclass with named accessors in the source's terms, and registers its task
factories in a ``SUITE`` (:class:`dm_control.utils.containers.TaggedTasks`), as
``dm_control.suite`` does.
"""
from __future__ import annotations

import mujoco
import numpy as np
from dm_control.mujoco import engine, wrapper
from dm_control.rl import control
from dm_control.suite import base
from dm_control.utils import rewards
from dm_env import specs

from ..errors import ParameterError
from ..params import ParamSet

# control.Environment's keyword arguments a caller may pass through ``environment_kwargs``.
ENVIRONMENT_KWARGS = ("time_limit", "control_timestep", "n_sub_steps", "flat_observation", "legacy_step")


class Physics(engine.Physics):
    """A dm_control ``Physics`` around an ``MjModel`` compiled by an mjarm system builder.

    Subclasses add named accessors.  Objects the accessors need (drives, encoders, parameters) are
    attached with :meth:`from_mj_model` and carried over by :meth:`copy`.
    """

    _attached: dict | None = None      # set per instance by _attach

    @classmethod
    def from_mj_model(cls, model: mujoco.MjModel, **attached) -> "Physics":
        """Wrap ``model`` (the very object the system builder compiled; no copy, no second model)."""
        phys = cls.from_model(wrapper.MjModel(model))
        phys._attach(attached)
        return phys

    def _attach(self, attached: dict) -> None:
        self._attached = dict(attached)
        for k, v in attached.items():
            setattr(self, k, v)

    def copy(self, share_model: bool = False) -> "Physics":
        new = super().copy(share_model=share_model)
        new._attach(self._attached)
        return new

    @property
    def mj_model(self) -> mujoco.MjModel:
        """The underlying ``mujoco.MjModel`` (what mjarm's drives and controllers take)."""
        return self.model.ptr

    @property
    def mj_data(self) -> mujoco.MjData:
        """The underlying ``mujoco.MjData``."""
        return self.data.ptr

    def reset_to_home(self) -> None:
        """``mj_resetDataKeyframe`` to the model's ``home`` keyframe (every mjarm model has one)."""
        m = self.mj_model
        mujoco.mj_resetDataKeyframe(m, self.mj_data, m.key("home").id)


class Task(base.Task):
    """Task base.  Observation specs are inferred by ``control.Environment`` from the observation (named,
    float64 arrays), as in dm_control's suite, so ``flat_observation=True`` keeps working."""

    @staticmethod
    def checked_action(action, n: int) -> np.ndarray:
        """``action`` as a float array of shape (n,), or :class:`ParameterError`: n finite numbers.

        A bounded action beyond its spec is not an error (the amplifier or valve saturates, as the
        hardware does); a wrong length, a non-number or a NaN / inf is.
        """
        a = np.asarray(action)
        if a.dtype.kind in "iuf":                    # real numbers only: not "1.5", True or 1j
            a = a.astype(float, copy=False)
            if a.size == n and a.ndim <= 1 and np.all(np.isfinite(a)):
                return a.reshape(n)
        # (the message is built on the error path only: this runs at every control step)
        raise ParameterError("action", action, f"{n} finite number{'s' if n > 1 else ''} (the action spec's "
                                               f"shape ({n},))")


def bounded_action_spec(names, lo, hi) -> specs.BoundedArray:
    """Action spec of the physical inputs: one entry per actuator, named like dm_control's (tab-joined)."""
    n = len(names)
    return specs.BoundedArray((n,), np.float64, np.broadcast_to(np.asarray(lo, float), (n,)).copy(),
                              np.broadcast_to(np.asarray(hi, float), (n,)).copy(), name="\t".join(names))


def tolerance_reward(err, *, band: float, margin: float, sigmoid: str = "gaussian",
                     value_at_margin: float = 0.1) -> float:
    """Mean over components of ``rewards.tolerance(|err|, bounds=(0, band), margin, sigmoid)``; in [0, 1].

    1 for a component inside its band; ``value_at_margin`` at ``margin`` beyond the band.
    """
    r = rewards.tolerance(np.abs(np.asarray(err, float)), bounds=(0.0, band), margin=margin,
                          sigmoid=sigmoid, value_at_margin=value_at_margin)
    return float(np.mean(r))


def resolve_params(params, sets: dict, default: ParamSet) -> ParamSet:
    """``None`` -> ``default``; a name -> ``sets[name]``; a :class:`ParamSet` as is; anything else an error."""
    if params is None:
        return default
    if isinstance(params, ParamSet):
        return params
    if isinstance(params, str):
        try:
            return sets[params]
        except KeyError:
            raise ParameterError("params", params, "one of " + ", ".join(sets) + " or a ParamSet") from None
    raise ParameterError("params", params, "None, a parameter-set name or a ParamSet")


def make_environment(physics, task, *, defaults: dict, environment_kwargs: dict | None) -> control.Environment:
    """``control.Environment(physics, task, **defaults)`` with the caller's overrides.

    An ``n_sub_steps`` override replaces the default ``control_timestep``; unknown keys are errors.
    """
    kw = dict(defaults)
    extra = dict(environment_kwargs or {})
    unknown = sorted(set(extra) - set(ENVIRONMENT_KWARGS))
    if unknown:
        raise ParameterError("environment_kwargs", unknown, "keys among " + ", ".join(ENVIRONMENT_KWARGS))
    if "n_sub_steps" in extra:
        kw.pop("control_timestep", None)
    kw.update(extra)
    return control.Environment(physics, task, **kw)


def check_task_kwargs(task_kwargs: dict | None, allowed) -> dict:
    """Return ``task_kwargs`` as a dict; an unknown key is an error naming the allowed ones."""
    kw = dict(task_kwargs or {})
    unknown = sorted(set(kw) - set(allowed))
    if unknown:
        raise ParameterError("task_kwargs", unknown, "keys among " + (", ".join(allowed) or "(none)"))
    return kw
