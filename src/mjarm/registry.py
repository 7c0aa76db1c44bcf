"""Registration of systems and experiments.

A system module in :mod:`mjarm.systems` registers itself with :func:`register_system` (its CLI
``run`` options and handler) and its experiments with the :func:`experiment` decorator.  The CLI and
the report discover every module in :mod:`mjarm.systems` (:func:`load_all`), so adding a system is
one new module (plus its MJCF folder) and nothing else.
"""
from __future__ import annotations

import dataclasses
import importlib
import pkgutil
import re
from collections.abc import Callable
from pathlib import Path

from .errors import ParameterError, check_finite_number


@dataclasses.dataclass(frozen=True)
class ExperimentContext:
    """What an experiment gets: where to write figures, and whether to run the quick variant.

    ``out_dir`` is the system's own directory (the report passes ``report/<system>/``): write
    figures and videos directly into it.
    """

    out_dir: Path
    quick: bool = False
    plots: bool = True
    video: bool = False

    def __post_init__(self):
        import os
        if not isinstance(self.out_dir, (str, os.PathLike)) or not str(self.out_dir).strip():
            raise ParameterError("out_dir", self.out_dir, "a directory path (a non-empty str or Path)")
        object.__setattr__(self, "out_dir", Path(self.out_dir))     # experiments write ctx.out_dir / "name"
        for flag in ("quick", "plots", "video"):
            if not isinstance(getattr(self, flag), bool):
                raise ParameterError(flag, getattr(self, flag), "True or False")


@dataclasses.dataclass(frozen=True)
class Experiment:
    id: str                 # globally unique, "<system>.<name>"
    system: str
    title: str
    reproduces: str         # the source figure(s) / table(s)
    source: str             # seed document
    func: Callable          # func(ctx: ExperimentContext) -> ExperimentResult
    quick: bool = False     # part of ``reproduce --quick``
    cost_s: float = 1.0     # rough run time on the 2-core machine (for scheduling)


@dataclasses.dataclass(frozen=True)
class System:
    name: str
    title: str
    source: str
    add_run_arguments: Callable     # (argparse.ArgumentParser) -> None
    run: Callable                   # (argparse.Namespace) -> dict (the JSON object of ``mjarm run``)
    summarize: Callable | None = None       # (dict) -> str, the human summary
    add_critical_load_arguments: Callable | None = None
    critical_load: Callable | None = None   # (argparse.Namespace) -> dict
    bench: Callable | None = None           # () -> list[mjarm.bench.BenchCase] (``mjarm bench``)


EXPERIMENTS: dict[str, Experiment] = {}
SYSTEMS: dict[str, System] = {}


#: a system or experiment name: it becomes part of ids, ``--only`` patterns, CLI choices and file names
_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_-]*")
_NAME_ALLOWED = "a non-empty name of letters, digits, '_' and '-' (no '.', ',', '*', '?', '[' or spaces)"


def _check_name(what: str, value) -> str:
    if not isinstance(value, str) or not _NAME.fullmatch(value):
        raise ParameterError(what, value, _NAME_ALLOWED)
    return value


def register_system(system: System) -> System:
    """Register ``system`` under ``system.name`` (once: a second, different system of that name is refused)."""
    if not isinstance(system, System):
        raise ParameterError("system", system, "a mjarm.registry.System")
    _check_name("system.name", system.name)
    old = SYSTEMS.get(system.name)
    if old is not None and old != system:
        raise ParameterError("system.name", system.name, "a name no other system has (already registered: "
                             f"{old.title!r})")
    SYSTEMS[system.name] = system
    return system


def experiment(system: str, name: str, *, title: str, reproduces: str, source: str,
               quick: bool = False, cost_s: float = 1.0):
    """Decorator registering ``func(ctx) -> ExperimentResult`` as experiment ``system.name``."""
    _check_name("system", system)
    _check_name("name", name)
    if not isinstance(quick, bool):
        raise ParameterError("quick", quick, "True or False")
    cost_s = check_finite_number("cost_s", cost_s, lo=0.0)      # the report schedules by it

    def deco(func):
        eid = f"{system}.{name}"
        if not callable(func):
            raise ParameterError(eid, func, "a function ctx -> ExperimentResult")
        if eid in EXPERIMENTS and EXPERIMENTS[eid].func is not func:
            old = EXPERIMENTS[eid].func
            raise ParameterError("experiment", eid, "an id registered once (already registered by "
                                 f"{getattr(old, '__module__', '?')}.{getattr(old, '__qualname__', old)!s})")
        EXPERIMENTS[eid] = Experiment(eid, system, title, reproduces, source, func, quick, cost_s)
        return func

    return deco


LOAD_ERRORS: dict[str, str] = {}


def load_all(*, strict: bool = False) -> None:
    """Import every module of :mod:`mjarm.systems` (each registers itself).

    A module that fails to import does not take the others down: its traceback is kept in
    :data:`LOAD_ERRORS` and a warning is printed (the report lists it as a crashed system);
    ``strict=True`` re-raises instead (the tests use it).
    """
    import traceback
    import warnings
    from . import systems
    names = [f"{systems.__name__}.{info.name}" for info in pkgutil.iter_modules(systems.__path__)
             if not info.name.startswith("_")]
    names.append("mjarm.sweep")          # the sweep studies (Monte Carlo, maps) register experiments too
    for name in names:
        info_name = name.rsplit(".", 1)[1]
        try:
            importlib.import_module(name)
            LOAD_ERRORS.pop(info_name, None)
        except Exception as exc:
            if strict:
                raise
            LOAD_ERRORS[info_name] = traceback.format_exc()
            warnings.warn(f"mjarm: system module {name} failed to import: {exc!r}", RuntimeWarning, stacklevel=2)
