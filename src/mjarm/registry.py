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
from collections.abc import Callable
from pathlib import Path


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


def register_system(system: System) -> System:
    SYSTEMS[system.name] = system
    return system


def experiment(system: str, name: str, *, title: str, reproduces: str, source: str,
               quick: bool = False, cost_s: float = 1.0):
    """Decorator registering ``func(ctx) -> ExperimentResult`` as experiment ``system.name``."""

    def deco(func):
        eid = f"{system}.{name}"
        if eid in EXPERIMENTS and EXPERIMENTS[eid].func is not func:
            raise ValueError(f"experiment {eid} registered twice")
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
