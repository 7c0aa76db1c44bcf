"""mjarm's systems as standard control environments, in the style of ``dm_control.suite``.

    >>> from mjarm import suite
    >>> env = suite.load("rectangular", "unit_step")          # a dm_control.rl.control.Environment
    >>> ts = env.reset()
    >>> ts = env.step(np.zeros(env.action_spec().shape))       # terminal voltages [V]

Each domain is one module of this package built from the system's own spec builder and parameter
sets (no second copy of any model); :data:`ALL_TASKS` lists ``(domain, task)`` pairs, like
``dm_control.suite.ALL_TASKS``.  See ``docs/suite.md``.
"""
from __future__ import annotations

import importlib.util
import inspect

from ..errors import ParameterError
from . import rectangular

_DOMAINS = {m.DOMAIN: m for m in (rectangular,)}


def _optional(name: str, system: str):
    """Import ``mjarm.suite.<name>`` if the system module ``mjarm.systems.<system>`` exists.

    Only a *missing* system module leaves a domain out; any error inside an existing one propagates.
    """
    import importlib
    import importlib.util
    if importlib.util.find_spec(f"mjarm.systems.{system}") is None:
        return None
    mod = importlib.import_module(f"{__name__}.{name}")
    _DOMAINS[mod.DOMAIN] = mod
    return mod


for _name, _system in (("revolute", "revolute"), ("pogo", "pogo"), ("flexible", "flexible"),
                       ("pickplace", "pickplace"), ("agv", "agv")):
    if importlib.util.find_spec(f"{__name__}.{_name}") is not None:
        _optional(_name, _system)

ALL_TASKS = tuple((d, t) for d in sorted(_DOMAINS) for t in _DOMAINS[d].SUITE)
TASKS_BY_DOMAIN = {d: tuple(_DOMAINS[d].SUITE) for d in sorted(_DOMAINS)}
DOMAINS = tuple(sorted(_DOMAINS))


def domain(name: str):
    """The module of domain ``name``."""
    try:
        return _DOMAINS[name]
    except KeyError:
        raise ParameterError("domain", name, "one of " + ", ".join(DOMAINS)) from None


def load(domain_name: str, task_name: str, *, params=None, random=None, environment_kwargs=None,
         task_kwargs=None):
    """Return the ``dm_control.rl.control.Environment`` of ``domain_name``/``task_name``.

    Args:
        params: the system's parameter set: ``None`` (the domain's default, the set the source's
            figures came from), a set name (e.g. ``"as-run"``, ``"published"``) or a
            :class:`~mjarm.params.ParamSet` (e.g. ``AS_RUN.scaled(Kt=1.1)``).
        random: seed or ``numpy.random.RandomState`` for the task's randomness (initial states).
        environment_kwargs: passed to ``control.Environment`` (``time_limit``, ``control_timestep``,
            ``n_sub_steps``, ``flat_observation``, ``legacy_step``); unknown keys are errors.
        task_kwargs: the task's own options (documented per task); unknown keys are errors.
    """
    mod = domain(domain_name)
    if task_name not in mod.SUITE:
        raise ParameterError("task", task_name, f"one of {', '.join(mod.SUITE)} for domain {domain_name}")
    factory = mod.SUITE[task_name]
    kw = dict(task_kwargs or {})
    allowed = [n for n, prm in inspect.signature(factory).parameters.items()
               if prm.kind == prm.KEYWORD_ONLY and n not in ("random", "environment_kwargs")]
    unknown = sorted(set(kw) - set(allowed))
    if unknown:
        raise ParameterError("task_kwargs", unknown, "keys among " + (", ".join(allowed) or "(none)"))
    return factory(params, random=random, environment_kwargs=environment_kwargs, **kw)


__all__ = ["ALL_TASKS", "TASKS_BY_DOMAIN", "DOMAINS", "domain", "load"]
