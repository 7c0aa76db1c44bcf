"""Sweeps at scale: thousands of independent closed-loop runs, one tidy table.

    mjarm sweep SYSTEM [--grid NAME=LO:HI:N ...] [--monte-carlo N --spread NAME=±10% ...]
                       [--metric NAME ...] [--seed S] [--out DIR] [--workers N] [--scheduler ADDRESS]

A sweep is a *design* (a full-factorial grid, or N Monte Carlo samples drawn uniformly from
per-factor ranges with a seed), a system adapter that turns one row of the design into a
parameter set and computes the requested metrics, and an *engine* that runs the rows in chunks:

* ``batch``: in this process, each chunk one :class:`mujoco.batch.Batch` with the controller
  vectorised in numpy (:mod:`mjarm.batch`), ``--workers`` MuJoCo threads;
* ``processes``: a pool of ``--workers`` worker processes, each running whole chunks (batched);
* ``dask``: a ``dask.distributed`` cluster, a ``LocalCluster`` of ``--workers`` single-threaded
  worker processes on loopback by default, ``--scheduler ADDRESS`` to join a running one.

A row's result depends on its own inputs only (the simulations of a batch are independent and
bit-identical to a loop over one ``MjData`` each), so the table is identical, bit for bit, whichever
engine and worker count ran it.  Factors a batch cannot vary per simulation (the controller's
scalars K1, K2, K, Vsat, T, the pinion radius ...) fall back to the plain per-run loop of the system
module (``method="serial"``), in the same chunks and engines.

Output (``--out DIR``)::

    DIR/sweep.json              the sweep's definition, fingerprint, status, summary
    DIR/chunks/chunk-00000.parquet  one file per finished chunk (written atomically)
    DIR/chunks/chunk-00000.json     its wall time, engine and host (not part of the table)
    DIR/results.parquet         the whole table when complete (or .csv with --format csv)
    DIR/plots/*.png             maps (grids), histograms and sensitivity ranking (Monte Carlo)

Table: one row per run: ``run_id``, the factors (source units, as the ParamSet prints them),
the metrics, ``status`` ("ok" | "failed"), ``error`` (the message: a bad parameter, a non-finite
state saying when and where, a MuJoCo error) and ``steps`` (physics steps simulated).  A failed run
is a result: it is recorded and the sweep goes on.  Rerunning with the same arguments and ``--out``
resumes: the finished chunks are kept and not recomputed; a different sweep in the same directory
is refused (ParameterError).
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import platform
import re
import shutil
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .errors import MjarmError, ParameterError, check_count, check_finite_number, whole_number
from .params import ParamSet, parse_assignments, refuse_override

SCHEMA = "mjarm-sweep/1"
ENGINES = ("auto", "batch", "processes", "dask")
FORMATS = ("parquet", "csv")
DEFAULT_CHUNK = 256


# ==================================================================================================
# Designs
# ==================================================================================================
@dataclasses.dataclass(frozen=True)
class Factor:
    """One swept input: a grid axis (``n`` levels from ``lo`` to ``hi``) or a uniform range."""

    name: str
    lo: float
    hi: float
    n: int = 0                 # grid levels (0 for a Monte Carlo range)
    relative: float | None = None   # the ±fraction it came from (Monte Carlo), for the record

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True)
class Design:
    """A grid (the full product of the factors' levels, the first factor slowest) or Monte Carlo
    (``n`` samples, each factor uniform on [lo, hi], from ``numpy.random.default_rng(seed)``:
    one ``rng.random((n, k))`` draw, so sample i does not depend on the chunking)."""

    kind: str                  # "grid" | "monte_carlo" | "cases"
    factors: tuple[Factor, ...]
    n: int = 0
    seed: int = 0
    cases: tuple[tuple[float, ...], ...] = ()

    def __post_init__(self):
        """Refuse a design that would fail inside numpy or silently ignore a field."""
        if self.kind not in ("grid", "monte_carlo", "cases"):
            raise ParameterError("design", self.kind, "grid, monte_carlo or cases")
        for f in self.factors:
            if not (math.isfinite(f.lo) and math.isfinite(f.hi) and f.lo <= f.hi):
                raise ParameterError(f"factor {f.name}", (f.lo, f.hi), "finite ends with lo <= hi")
        if self.kind == "grid":
            for f in self.factors:
                check_count(f"factor {f.name} levels", f.n)
            if self.n or self.seed or self.cases:
                raise ParameterError("design", "grid", "no n, seed or cases (a grid's levels are its factors' n)")
        elif self.kind == "monte_carlo":
            check_count("n", self.n, what="samples")
            check_count("seed", self.seed, lo=0)
            if self.cases or any(f.n for f in self.factors):
                raise ParameterError("design", "monte_carlo", "no cases and no factor levels (samples are uniform)")
        else:
            check_count("cases", len(self.cases), what="cases")
            if self.n or self.seed or any(f.n for f in self.factors):
                raise ParameterError("design", "cases", "no n, seed or factor levels (the runs are the cases given)")
            for c in self.cases:
                if len(c) != len(self.factors) or not all(math.isfinite(float(x)) for x in c):
                    raise ParameterError("case", c, f"{len(self.factors)} finite values, one per factor")

    def table(self):
        """The inputs, a pandas DataFrame with ``run_id`` and one float column per factor."""
        import pandas as pd
        names = [f.name for f in self.factors]
        if self.kind == "grid":
            levels = [np.linspace(f.lo, f.hi, f.n) for f in self.factors]
            mesh = np.meshgrid(*levels, indexing="ij")
            vals = np.stack([m.ravel() for m in mesh], axis=1) if levels else np.zeros((1, 0))
        elif self.kind == "monte_carlo":
            u = np.random.default_rng(self.seed).random((self.n, len(self.factors)))
            lo = np.array([f.lo for f in self.factors])
            hi = np.array([f.hi for f in self.factors])
            vals = lo + u * (hi - lo)
        elif self.kind == "cases":
            vals = np.array(self.cases, float).reshape(len(self.cases), len(names))
        else:
            raise ParameterError("design", self.kind, "grid, monte_carlo or cases")
        df = pd.DataFrame(vals, columns=names)
        df.insert(0, "run_id", np.arange(len(df), dtype=np.int64))
        return df

    def as_dict(self) -> dict:
        return {"kind": self.kind, "factors": [f.as_dict() for f in self.factors], "n": self.n,
                "seed": self.seed, "cases": [list(c) for c in self.cases]}


_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


def parse_grid(items: list[str]) -> list[Factor]:
    """``["NAME=LO:HI:N", ...]`` -> grid factors (N ≥ 1 levels, LO ≤ HI, finite)."""
    out = []
    for item in items or []:
        m = re.fullmatch(rf"\s*(\w+)\s*=\s*({_NUM})\s*:\s*({_NUM})\s*:\s*(\d+)\s*", item)
        if not m:
            raise ParameterError("--grid", item, "NAME=LO:HI:N (e.g. Kt=12.96:15.84:7)")
        name, lo, hi, n = m.group(1), float(m.group(2)), float(m.group(3)), int(m.group(4))
        check_finite_number(f"--grid {name} LO", lo)
        check_finite_number(f"--grid {name} HI", hi)
        if hi < lo:
            raise ParameterError(f"--grid {name}", item, "LO <= HI")
        if not 1 <= n <= 100000:
            raise ParameterError(f"--grid {name} N", n, "an integer in [1, 100000]")
        out.append(Factor(name, lo, hi, n))
    return out


def parse_spread(items: list[str], nominal: Callable[[str], float]) -> list[Factor]:
    """``["NAME=±10%", "NAME=LO:HI"]`` -> Monte Carlo factors (uniform on the range).

    ``±X%`` is relative to the base parameter set's value (``nominal(name)``), 0 < X < 100.
    """
    out = []
    for item in items or []:
        m = re.fullmatch(rf"\s*(\w+)\s*=\s*(?:±|\+-|\+/-)\s*({_NUM})\s*%\s*", item)
        if m:
            name, pct = m.group(1), float(m.group(2))
            if not 0.0 < pct < 100.0:
                raise ParameterError(f"--spread {name}", item, "±X% with 0 < X < 100")
            v = nominal(name)
            f = pct / 100.0
            lo, hi = sorted((v * (1.0 - f), v * (1.0 + f)))
            out.append(Factor(name, lo, hi, 0, f))
            continue
        m = re.fullmatch(rf"\s*(\w+)\s*=\s*({_NUM})\s*:\s*({_NUM})\s*", item)
        if not m:
            raise ParameterError("--spread", item, "NAME=±X% or NAME=LO:HI")
        name, lo, hi = m.group(1), float(m.group(2)), float(m.group(3))
        if hi < lo:
            raise ParameterError(f"--spread {name}", item, "LO <= HI")
        out.append(Factor(name, lo, hi))
    return out


# ==================================================================================================
# System adapters
# ==================================================================================================
@dataclasses.dataclass(frozen=True)
class ChunkSpec:
    """Everything a worker needs to compute one chunk (picklable)."""

    system: str
    params: str                    # base parameter set name
    sets: tuple[tuple[str, float], ...]   # fixed overrides (--set)
    gravity: bool
    factors: tuple[str, ...]
    run_ids: tuple[int, ...]
    values: tuple[tuple[float, ...], ...]
    metrics: tuple[str, ...]
    options: tuple[tuple[str, float], ...]
    method: str                    # "batch" | "serial"
    nthread: int = 1
    index: int = 0


class RectangularAdapter:
    """The rectangular arm (seed 000): factors, metrics and the two ways to compute a chunk."""

    name = "rectangular"
    HAS_GRAVITY_SWITCH = True           # --gravity: the z axis lifts the load (ch. VI.C)
    AXES = ("x", "y", "z")
    MOVE_METRICS = ("move_time_s",) + tuple(f"settle_time_{a}_s" for a in "xyz") + \
        tuple(f"overshoot_{a}_in" for a in "xyz") + tuple(f"steady_state_error_{a}_in" for a in "xyz")
    METRICS = MOVE_METRICS + ("critical_load",)
    DEFAULT_METRICS = ("move_time_s", "critical_load")
    UNITS = {"move_time_s": "s", "critical_load": "oz·s²/in", **{f"settle_time_{a}_s": "s" for a in "xyz"},
             **{f"overshoot_{a}_in": "in" for a in "xyz"}, **{f"steady_state_error_{a}_in": "in" for a in "xyz"}}
    # cl_predicted = 1: the bisection's grid searched from a predicted critical load (same values if
    # overshooting is monotone in the payload, mjarm.batch.grid_search); cl_settle_stop = 1: a probe also
    # stops once the arm has settled (RectangularBatch.settled_speeds); 0, 0: the plain bisection
    OPTIONS = {"duration": 0.08, "cl_duration": 0.12, "cl_lo": 0.0, "cl_hi": 2.0, "cl_tol": 0.005,
               "cl_predicted": 1.0, "cl_settle_stop": 1.0}
    FACTOR_UNITS = {"load": "oz·s²/in"}
    DEFAULT_PARAMS = "as-run"

    def __init__(self):
        from .systems import rectangular as R
        self.R = R
        # (lo, hi, kind): "closed" [lo, hi], "open" (lo, hi], "flag" 0 or 1; rectangular.run's own limits
        d, load = R.DURATION_RANGE_S, R.LOAD_MAX
        self.OPTION_RANGES = {"duration": (*d, "closed"), "cl_duration": (*d, "closed"),
                              "cl_lo": (0.0, load, "closed"), "cl_hi": (0.0, load, "open"),
                              "cl_tol": (0.0, 1.0, "open"), "cl_predicted": (0, 1, "flag"),
                              "cl_settle_stop": (0, 1, "flag")}

    def base(self, params: str, sets: dict) -> ParamSet:
        p = self.R.param_set(params)
        return p.replace(label=p.name + "+set", **sets) if sets else p

    def factor_names(self) -> tuple[str, ...]:
        return tuple(self.R.AS_RUN) + ("load",)

    def unread_parameters(self, p: ParamSet, gravity: bool) -> dict[str, str]:
        """Parameters a run with ``gravity`` does not read (``rectangular.unread_parameters``)."""
        return self.R.unread_parameters(gravity=gravity)

    def nominal(self, p: ParamSet, name: str) -> float:
        return 0.0 if name == "load" else p.v(name)

    def validate(self, factors: list[str], metrics: list[str]) -> None:
        if "load" in factors and "critical_load" in metrics:
            raise ParameterError("--metric", "critical_load",
                                 "move metrics only when 'load' is a factor (the critical load bisects the load)")

    def method_for(self, factors) -> str:
        from .batch import RECT_BATCHABLE
        return "batch" if all(f in RECT_BATCHABLE or f == "load" for f in factors) else "serial"

    # -- a chunk --------------------------------------------------------------------------------
    def run_chunk(self, spec: ChunkSpec) -> list[dict]:
        base = self.base(spec.params, dict(spec.sets))
        opts = {**self.OPTIONS, **dict(spec.options)}
        rows, ps, popped = chunk_rows(spec, base, load_hi=self.R.LOAD_MAX)
        loads = popped["load"]
        live = [i for i, p in enumerate(ps) if p is not None]
        if not live:
            return rows
        if spec.method == "batch":
            self._batch(spec, opts, rows, ps, loads, live)
        else:
            self._serial(spec, opts, rows, ps, loads, live)
        return rows

    def _fill_move(self, row: dict, metrics, move_time, settle, over, sse) -> None:
        vals = {"move_time_s": move_time}
        for j, a in enumerate(self.AXES):
            vals[f"settle_time_{a}_s"] = settle[j]
            vals[f"overshoot_{a}_in"] = over[j]
            vals[f"steady_state_error_{a}_in"] = sse[j]
        for k in metrics:
            if k in vals:
                row[k] = float(vals[k])

    def _batch(self, spec, opts, rows, ps, loads, live) -> None:
        from .batch import RectangularBatch
        rb = RectangularBatch([ps[i] for i in live], gravity=spec.gravity, nthread=spec.nthread)
        failed: dict[int, str] = {}
        steps = np.zeros(len(live), np.int64)
        if any(m in self.MOVE_METRICS for m in spec.metrics):
            rb.set_loads([loads[i] for i in live])
            mv = rb.run_moves(duration=opts["duration"])
            failed.update(mv.failed)
            for j, i in enumerate(live):
                if j not in mv.failed:
                    self._fill_move(rows[i], spec.metrics, mv.move_time_s[j], mv.settle_time_s[j],
                                    mv.overshoot[j], mv.steady_state_error[j])
        if "critical_load" in spec.metrics:
            ok = [j for j in range(len(live)) if j not in failed]
            if ok:
                sub = rb if len(ok) == len(live) else RectangularBatch(
                    [ps[live[j]] for j in ok], gravity=spec.gravity, nthread=spec.nthread)
                cl = sub.critical_load(lo=opts["cl_lo"], hi=opts["cl_hi"], tol=opts["cl_tol"],
                                       duration=opts["cl_duration"],
                                       search="predicted" if opts["cl_predicted"] else "bisection",
                                       settle_stop=bool(opts["cl_settle_stop"]))
                for jj, j in enumerate(ok):
                    if jj in cl["failed"]:
                        failed[j] = cl["failed"][jj]
                    else:
                        rows[live[j]]["critical_load"] = float(cl["critical_load"][jj])
                if sub is not rb:
                    steps[ok] += sub.sim_steps
        steps += rb.sim_steps
        for j, i in enumerate(live):
            rows[i]["steps"] = int(steps[j])
            if j in failed:
                rows[i].update(status="failed", error=failed[j], **{m: math.nan for m in spec.metrics})

    def _serial(self, spec, opts, rows, ps, loads, live) -> None:
        R = self.R
        for i in live:
            p, row = ps[i], rows[i]
            try:
                steps = 0
                if any(m in self.MOVE_METRICS for m in spec.metrics):
                    h = R.MUJOCO_TIMESTEP
                    mv = R.run(p, load=loads[i], gravity=spec.gravity, duration=opts["duration"])
                    ms = R.metrics(mv)
                    steps += int(round(opts["duration"] / h))
                    self._fill_move(row, spec.metrics, ms["move_time_s"], ms["settle_time_s"], ms["overshoot"],
                                    ms["steady_state_error"])
                if "critical_load" in spec.metrics:
                    cl = R.critical_load(p, gravity=spec.gravity, lo=opts["cl_lo"], hi=opts["cl_hi"],
                                         tol=opts["cl_tol"], duration=opts["cl_duration"])
                    steps += (cl["evaluations"] + 1) * int(round(opts["cl_duration"] / R.MUJOCO_TIMESTEP))
                    row["critical_load"] = math.nan if cl["critical_load"] is None else float(cl["critical_load"])
                row["steps"] = steps
            except MjarmError as exc:
                row.update(status="failed", error=str(exc), **{m: math.nan for m in spec.metrics})


class _InlinePool:
    """``map`` in this process: lets :func:`mjarm.systems.revolute.critical_load` run its k-section
    without spawning a pool inside a sweep worker."""

    map = staticmethod(lambda fn, args: [fn(a) for a in args])


class RevoluteAdapter:
    """The revolute arm (seed 000, ch. VII-X): batched (:class:`mjarm.batch.RevoluteBatch`) when the
    factors are motor constants, masses, Km or the command and the payload; the plain per-run loop of
    :mod:`mjarm.systems.revolute` otherwise (``delay3``: the JOINT3-delay map).  Factors ``delay3`` [s]
    and ``load`` [oz·s²/in] besides its parameters; metrics from ``revolute.metrics`` and
    ``critical_load`` (``revolute.critical_load``, kind overshoot: its k-section, 2 probes a round,
    [0, 0.4] to 0.002 oz·s²/in)."""

    name = "revolute"
    HAS_GRAVITY_SWITCH = True           # --gravity: Appendices J-K
    METRICS = ("move_time_s", "joint2_min_position_rad", "joint2_reverse_s", "joint2_min_velocity_rad_s",
               "max_overshoot_rad", "critical_load")
    DEFAULT_METRICS = ("move_time_s", "joint2_min_position_rad", "joint2_reverse_s")
    UNITS = {"move_time_s": "s", "joint2_min_position_rad": "rad", "joint2_reverse_s": "s",
             "joint2_min_velocity_rad_s": "rad/s", "max_overshoot_rad": "rad", "critical_load": "oz·s²/in"}
    # cl_duration 0: revolute.critical_load's own (1 s with gravity, 0.6 s without); cl_predicted as rectangular
    OPTIONS = {"duration": 1.0, "cl_duration": 0.0, "cl_lo": 0.0, "cl_hi": 0.4, "cl_tol": 0.002, "cl_probes": 2.0,
               "cl_predicted": 1.0}
    FACTOR_UNITS = {"load": "oz·s²/in", "delay3": "s"}
    DEFAULT_PARAMS = "published"
    _KEYS = {"move_time_s": "move_time_s", "joint2_min_position_rad": "joint2_min_position",
             "joint2_reverse_s": "joint2_reverse_s", "joint2_min_velocity_rad_s": "joint2_min_velocity"}
    _MOVE = ("move_time_s", "joint2_min_position_rad", "joint2_reverse_s", "joint2_min_velocity_rad_s",
             "max_overshoot_rad")

    def __init__(self):
        from .systems import revolute as V
        self.V = V
        # (lo, hi, kind) as RectangularAdapter's; "count" a whole number; cl_duration 0 = critical_load's own
        d, load = V.DURATION_RANGE_S, V.LOAD_MAX
        self.OPTION_RANGES = {"duration": (*d, "closed"), "cl_duration": (0.0, d[1], "closed"),
                              "cl_lo": (0.0, load, "closed"), "cl_hi": (0.0, load, "open"),
                              "cl_tol": (0.0, 1.0, "open"), "cl_probes": (1, 64, "count"),
                              "cl_predicted": (0, 1, "flag")}

    def base(self, params: str, sets: dict) -> ParamSet:
        p = self.V.param_set(params)
        return p.replace(label=p.name + "+set", **sets) if sets else p

    def factor_names(self) -> tuple[str, ...]:
        return tuple(self.V.PUBLISHED) + ("load", "delay3")

    def unread_parameters(self, p: ParamSet, gravity: bool) -> dict[str, str]:
        """Parameters a run of ``p`` with ``gravity`` does not read (``revolute.unread_parameters``)."""
        return self.V.unread_parameters(p, gravity=gravity)

    def nominal(self, p: ParamSet, name: str) -> float:
        return 0.0 if name in ("load", "delay3") else p.v(name)

    def validate(self, factors, metrics) -> None:
        if "load" in factors and "critical_load" in metrics:
            raise ParameterError("--metric", "critical_load",
                                 "move metrics only when 'load' is a factor (the critical load bisects the load)")

    def method_for(self, factors) -> str:
        from .batch import REV_BATCHABLE
        return "batch" if all(f in REV_BATCHABLE or f == "load" for f in factors) else "serial"

    def _move_values(self, ms: dict) -> dict:
        vals = {k: ms[v] for k, v in self._KEYS.items()}
        vals["max_overshoot_rad"] = max(ms["overshoot"])
        return vals

    def run_chunk(self, spec: ChunkSpec) -> list[dict]:
        V = self.V
        base = self.base(spec.params, dict(spec.sets))
        opts = {**self.OPTIONS, **dict(spec.options)}
        cl_kw = dict(lo=opts["cl_lo"], hi=opts["cl_hi"], tol=opts["cl_tol"], probes=int(opts["cl_probes"]),
                     duration=opts["cl_duration"] or None)
        want_move = any(m in self._MOVE for m in spec.metrics)
        rows, ps, popped = chunk_rows(spec, base, load_hi=V.LOAD_MAX, extra=("delay3",))
        loads, delays = popped["load"], popped["delay3"]
        live = [i for i, p in enumerate(ps) if p is not None]
        if not live:
            return rows
        if spec.method == "batch":
            from .batch import RevoluteBatch
            failed: dict[int, str] = {}
            try:
                rb = RevoluteBatch([ps[i] for i in live], gravity=spec.gravity, nthread=spec.nthread)
            except MjarmError as exc:        # e.g. the as-run (listing) set, which cannot be built
                for i in live:
                    rows[i].update(status="failed", error=str(exc), **{m: math.nan for m in spec.metrics})
                return rows
            if want_move:
                rb.set_loads([loads[i] for i in live])
                mv = rb.run_moves(duration=opts["duration"])
                failed.update(mv.failed)
                for j, i in enumerate(live):
                    if j not in mv.failed:
                        vals_ = self._move_values(mv.metrics[j])
                        for m in spec.metrics:
                            if m in vals_:
                                rows[i][m] = float(vals_[m])
            if "critical_load" in spec.metrics:
                ok = [j for j in range(len(live)) if j not in failed]
                sub = rb if len(ok) == len(live) else RevoluteBatch([ps[live[j]] for j in ok], gravity=spec.gravity,
                                                                   nthread=spec.nthread)
                cl = sub.critical_load(search="predicted" if opts["cl_predicted"] else "ksection", **cl_kw)
                for jj, j in enumerate(ok):
                    if jj in cl["failed"]:
                        failed[j] = cl["failed"][jj]
                    else:
                        rows[live[j]]["critical_load"] = float(cl["critical_load"][jj])
                steps = rb.sim_steps.copy()
                if sub is not rb:
                    steps[ok] += sub.sim_steps
            else:
                steps = rb.sim_steps
            for j, i in enumerate(live):
                rows[i]["steps"] = int(steps[j])
                if j in failed:
                    rows[i].update(status="failed", error=failed[j], **{m: math.nan for m in spec.metrics})
            return rows
        for i in live:
            p, row = ps[i], rows[i]
            try:
                steps = 0
                if want_move:
                    ms = V.metrics(V.run(p, load=loads[i], gravity=spec.gravity, delay3=delays[i],
                                         duration=opts["duration"]))
                    vals_ = self._move_values(ms)
                    for m in spec.metrics:
                        if m in vals_:
                            row[m] = float(vals_[m])
                    steps += int(round(opts["duration"] / V.MUJOCO_TIMESTEP))
                if "critical_load" in spec.metrics:
                    if delays[i]:
                        raise ParameterError("delay3", delays[i], "0 with the critical_load metric")
                    cl = V.critical_load(p, gravity=spec.gravity, pool=_InlinePool(), **cl_kw)
                    dur = cl_kw["duration"] or (1.0 if spec.gravity else V.DURATION)
                    steps += cl["evaluations"] * int(round(dur / V.MUJOCO_TIMESTEP))
                    row["critical_load"] = math.nan if cl["critical_load"] is None else float(cl["critical_load"])
                row["steps"] = steps
            except MjarmError as exc:
                row.update(status="failed", error=str(exc), **{m: math.nan for m in spec.metrics})
        return rows


ADAPTERS: dict[str, Callable[[], object]] = {"rectangular": RectangularAdapter, "revolute": RevoluteAdapter}


def available_systems() -> list[str]:
    """Systems with a sweep adapter: ours (:data:`ADAPTERS`) and any system module exposing a
    ``SweepAdapter`` class (same protocol: base, factor_names, nominal, validate, method_for,
    run_chunk(ChunkSpec) -> rows, METRICS, DEFAULT_METRICS, UNITS, OPTIONS)."""
    import importlib
    import pkgutil

    from . import systems
    out = set(ADAPTERS)
    for info in pkgutil.iter_modules(systems.__path__):
        if info.name.startswith("_") or info.name in out:
            continue
        try:
            if hasattr(importlib.import_module(f"{systems.__name__}.{info.name}"), "SweepAdapter"):
                out.add(info.name)
        except Exception:  # noqa: BLE001 -- a broken system module is not sweepable
            pass
    return sorted(out)


def adapter(system: str):
    """The sweep adapter of ``system`` (ParameterError naming the sweepable systems otherwise)."""
    import importlib
    if system in ADAPTERS:
        return ADAPTERS[system]()
    if re.fullmatch(r"[a-z_][a-z0-9_]*", str(system)):
        try:
            mod = importlib.import_module(f"mjarm.systems.{system}")
        except ImportError:
            mod = None
        if mod is not None and hasattr(mod, "SweepAdapter"):
            return mod.SweepAdapter()
    raise ParameterError("SYSTEM", system, "one of " + ", ".join(available_systems()))


def chunk_rows(spec: ChunkSpec, base: ParamSet, *, load_hi: float, extra=()):
    """A chunk's result rows (metrics nan, status ok) and each run's ParamSet (None where its values are
    rejected: the row is then failed with the error).  The factors ``load`` [oz·s²/in, in [0, load_hi]]
    and ``extra`` are run inputs, not parameters: returned per run in ``popped`` (default 0)."""
    rows, ps = [], []
    popped = {k: [] for k in ("load", *extra)}
    for rid, vals in zip(spec.run_ids, spec.values):
        row = {"run_id": rid, **{m: math.nan for m in spec.metrics}, "status": "ok", "error": "", "steps": 0}
        kv = dict(zip(spec.factors, vals))
        for k in popped:
            popped[k].append(kv.pop(k, 0.0))
        try:
            check_finite_number("load", popped["load"][-1], lo=0.0, hi=load_hi)
            p = base.replace(**kv) if kv else base
        except ParameterError as exc:
            row.update(status="failed", error=str(exc))
            p = None
        rows.append(row)
        ps.append(p)
    return rows, ps, popped


def run_chunk(spec: ChunkSpec) -> dict:
    """Worker entry point (any engine): compute one chunk; returns its rows and timing."""
    t0 = time.perf_counter()
    rows = adapter(spec.system).run_chunk(spec)
    return {"index": spec.index, "rows": rows, "wall_s": time.perf_counter() - t0,
            "host": platform.node(), "pid": os.getpid()}


# ==================================================================================================
# The engine: chunks, storage, resume
# ==================================================================================================
@dataclasses.dataclass
class SweepResult:
    """A finished (or stopped) sweep.

    Attributes:
        table: pandas DataFrame, one row per finished run, sorted by run_id.
        meta: the contents of ``sweep.json``.
        out_dir: where it was written.
        summary: runs, failures, wall time, sim-steps/s, per-metric statistics.
        computed, skipped: chunk indices computed by this call / found finished on disk.
        complete: every chunk is finished.
    """

    table: object
    meta: dict
    out_dir: Path
    summary: dict
    computed: list
    skipped: list
    complete: bool
    figures: list = dataclasses.field(default_factory=list)


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _write_table(df, path: Path, fmt: str) -> None:
    import io
    if fmt == "parquet":
        buf = io.BytesIO()
        df.to_parquet(buf, engine="pyarrow", index=False)
        _atomic_write_bytes(path, buf.getvalue())
    else:
        _atomic_write_bytes(path, df.to_csv(index=False, float_format=None).encode())


def _read_table(path: Path, fmt: str):
    import pandas as pd
    if fmt == "parquet":
        return pd.read_parquet(path, engine="pyarrow")
    return pd.read_csv(path)        # pandas >= 3 parses floats round-trip exactly (tested)


def _rows_frame(rows: list[dict], design_part, metrics):
    import pandas as pd
    res = pd.DataFrame(rows)
    df = design_part.reset_index(drop=True).merge(res, on="run_id", how="left", sort=False)
    cols = list(design_part.columns) + list(metrics) + ["status", "error", "steps"]
    df = df[cols]
    for m in metrics:
        df[m] = df[m].astype(np.float64)
    df["steps"] = df["steps"].astype(np.int64)
    df["status"] = df["status"].astype(str)
    df["error"] = df["error"].astype(str)
    return df


def _normalise(df, factors, metrics):
    """Column dtypes as written (CSV reads back ints/strings loosely)."""
    df = df.copy()
    df["run_id"] = df["run_id"].astype(np.int64)
    for c in list(factors) + list(metrics):
        df[c] = df[c].astype(np.float64)
    df["steps"] = df["steps"].astype(np.int64)
    df["status"] = df["status"].astype(str)
    err = df["error"].astype(object)
    df["error"] = err.where(err.notna(), "").astype(str)
    return df


def code_version(system: str) -> str:
    """Hash of the sources a sweep's numbers depend on, and MuJoCo's version: a resumed sweep must
    come from the same code (else its directory is refused, not silently mixed)."""
    import mujoco
    here = Path(__file__).resolve().parent
    files = ["sweep.py", "batch.py", "actuators.py", "controllers/curve_following.py", "sim.py", "params.py",
             f"systems/{system}.py"]
    h = hashlib.sha256(mujoco.__version__.encode())
    for f in files:
        p = here / f
        h.update(p.read_bytes() if p.exists() else b"-")
    model_dir = {"rectangular": "rectangular_arm", "revolute": "revolute_arm", "pogo": "pogo"}.get(system)
    if model_dir:
        from .models import models_dir
        for p in sorted((models_dir() / model_dir).glob("*.xml")):
            h.update(p.read_bytes())
    return h.hexdigest()[:16]


def _fingerprint(defn: dict) -> str:
    return hashlib.sha256(json.dumps(defn, sort_keys=True).encode()).hexdigest()


class _Engine:
    """Submit chunk specs, yield results as they finish; ``close()`` always."""

    def __init__(self, kind: str, workers: int, scheduler: str | None):
        self.kind, self.workers = kind, workers
        self.pool = self.client = self.cluster = None
        if kind == "processes":
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor
            self.pool = ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn"))
        elif kind == "dask":
            from distributed import Client, LocalCluster
            if scheduler:
                self.client = Client(scheduler, timeout="30s")
            else:
                self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                            host="127.0.0.1", dashboard_address=None, silence_logs=40)
                self.client = Client(self.cluster)

    def run(self, specs):
        """Yield each chunk's result dict, or ``{"index", "crash"}`` when its task raised (a chunk that
        crashed as a whole, e.g. a killed worker process, is retried by the next call)."""
        import traceback
        if self.kind == "batch":
            for s in specs:
                try:
                    yield run_chunk(s)
                except Exception:  # noqa: BLE001
                    yield {"index": s.index, "crash": traceback.format_exc(limit=3)}
        elif self.kind == "processes":
            from concurrent.futures import FIRST_COMPLETED, wait
            pending = {}
            it = iter(specs)
            for s in it:
                pending[self.pool.submit(run_chunk, s)] = s
                if len(pending) >= 2 * self.workers:
                    break
            while pending:
                done, _ = wait(list(pending), return_when=FIRST_COMPLETED)
                for f in done:
                    s = pending.pop(f)
                    try:
                        out = f.result()
                    except Exception as exc:  # noqa: BLE001
                        out = {"index": s.index, "crash": f"{type(exc).__name__}: {exc}"}
                    nxt = next(it, None)
                    if nxt is not None:
                        try:
                            pending[self.pool.submit(run_chunk, nxt)] = nxt
                        except Exception as exc:  # noqa: BLE001 -- a broken pool: the rest crash too
                            yield {"index": nxt.index, "crash": f"{type(exc).__name__}: {exc}"}
                            for rest in it:
                                yield {"index": rest.index, "crash": f"{type(exc).__name__}: {exc}"}
                    yield out
        else:
            from distributed import as_completed
            futs = {self.client.submit(run_chunk, s, pure=False, key=f"mjarm-sweep-{s.index}-{id(self)}"): s
                    for s in specs}
            for f in as_completed(list(futs)):
                try:
                    yield f.result()
                except Exception as exc:  # noqa: BLE001
                    yield {"index": futs[f].index, "crash": f"{type(exc).__name__}: {exc}"}

    def close(self, *, wait: bool = True) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=wait, cancel_futures=True)
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def run_sweep(system: str, design: Design, *, out_dir, metrics=None, params: str | None = None, sets=None,
              gravity: bool = False, options=None, engine: str = "auto", workers: int = 1,
              scheduler: str | None = None, chunk_size: int = DEFAULT_CHUNK, fmt: str = "parquet",
              method: str = "auto", progress: bool = True, plots: bool = True, max_chunks: int | None = None,
              replace_stale: bool = False,
              on_chunk: Callable | None = None, references: dict | None = None) -> SweepResult:
    """Run (or resume) a sweep and write its table, metadata and plots into ``out_dir``.

    Args:
        system: an adapter name (:data:`ADAPTERS`).
        design: the :class:`Design`.
        metrics: names among the adapter's ``METRICS`` (default ``DEFAULT_METRICS``).
        params, sets, gravity: the base parameter set, fixed overrides (source units), gravity.
        options: adapter options (e.g. ``{"cl_tol": 0.01}``); unknown names raise ParameterError.
        engine: "auto" (dask with a scheduler, processes with workers > 1, else batch), "batch",
            "processes", "dask".
        workers: MuJoCo threads (batch), processes, or LocalCluster workers (dask).
        chunk_size: runs per chunk (one batch; the unit of resume).
        method: "auto" (batch when the factors allow it), "batch", "serial".
        max_chunks: compute at most this many chunks in this call (a run budget), then stop.
        replace_stale: an ``out_dir`` holding a *different* sweep (other inputs or another code version) is
            emptied and recomputed instead of refused (for directories the caller owns, such as the
            report's; the CLI refuses, so a user's results are never deleted).
        on_chunk: ``on_chunk(index, frame)`` after each chunk is written (may raise to stop).
        references: ``{metric: [(label, value), ...]}`` drawn on the Monte Carlo histograms.
    Returns:
        :class:`SweepResult`.
    """
    import pandas as pd
    ad = adapter(system)
    if gravity and not getattr(ad, "HAS_GRAVITY_SWITCH", False):
        raise ParameterError("--gravity", gravity, f"off for {system} (a gravity switch exists for: "
                             + ", ".join(n for n in available_systems() if getattr(adapter(n), "HAS_GRAVITY_SWITCH", False))
                             + ")")
    sets = dict(sets or {})
    if params is None:                  # the system's own default set (revolute: published; as-run otherwise)
        params = getattr(ad, "DEFAULT_PARAMS", "as-run")
    base = ad.base(params, sets)
    metrics = list(metrics or ad.DEFAULT_METRICS)
    for m in metrics:
        if m not in ad.METRICS:
            raise ParameterError("--metric", m, "one of " + ", ".join(ad.METRICS))
    if len(set(metrics)) != len(metrics):
        raise ParameterError("--metric", metrics, "each metric once")
    names = [f.name for f in design.factors]
    known = ad.factor_names()
    for n in names:
        if n not in known:
            raise ParameterError("factor", n, "one of " + ", ".join(known))
    if len(set(names)) != len(names):
        raise ParameterError("factor", names, "each factor once")
    ad.validate(names, metrics)
    # both ends of every factor inside its parameter's allowed range (a "cases" design: its values' extremes)
    option = {"grid": "--grid", "monte_carlo": "--spread"}.get(design.kind, "case")
    unread = getattr(ad, "unread_parameters", None)
    if unread is not None:              # as `mjarm run`: an override or a factor the runs never read is refused
        plain = ad.base(params, {})
        for name, why in unread(base, bool(gravity)).items():
            refuse_override(base, plain, name, why)
            if name in names:
                raise ParameterError(option, name, f"a factor the runs read: {name} is not read here ({why})")
    if design.kind == "cases":
        vals = np.array(design.cases, float).reshape(len(design.cases), len(names))
        ends = [(n, (float(vals[:, i].min()), float(vals[:, i].max()))) for i, n in enumerate(names)] if len(vals) else []
    else:
        ends = [(f.name, (f.lo, f.hi)) for f in design.factors]
    for name, lohi in ends:
        if name in base:
            for end in lohi:
                try:
                    base.replace(**{name: end})
                except ParameterError as exc:
                    raise ParameterError(f"{option} {name}", end, exc.allowed) from None
    options = dict(options or {})
    ranges = getattr(ad, "OPTION_RANGES", {})
    for k, v in options.items():
        if k not in ad.OPTIONS:
            raise ParameterError("--option", k, "one of " + ", ".join(ad.OPTIONS))
        lo, hi, kind = ranges.get(k, (0.0, None, "closed"))
        if kind in ("flag", "count"):
            check_finite_number(f"--option {k}", v, lo=lo, hi=hi, allow_bool=kind == "flag")
            if float(v) != int(v):
                raise ParameterError(f"--option {k}", v, "0 or 1" if kind == "flag" else f"a whole number in [{lo}, {hi}]")
        else:
            check_finite_number(f"--option {k}", v, lo=lo, hi=hi, lo_open=kind == "open")
    merged = {**ad.OPTIONS, **options}
    if "cl_lo" in merged and "cl_hi" in merged and not merged["cl_lo"] < merged["cl_hi"]:
        raise ParameterError("--option cl_lo", merged["cl_lo"], f"below cl_hi = {merged['cl_hi']:g} (the bracket)")
    overlap = sorted(set(sets) & set(names))
    if overlap:
        raise ParameterError(f"--set {overlap[0]}", sets[overlap[0]], "unset: it is a factor of the design "
                             "(--grid/--spread set its values)")
    if max_chunks is not None and not (isinstance(max_chunks, int) and max_chunks >= 1):
        raise ParameterError("--max-chunks", max_chunks, "an integer >= 1 (omit it to compute every chunk)")
    if engine not in ENGINES:
        raise ParameterError("--engine", engine, "one of " + ", ".join(ENGINES))
    if fmt not in FORMATS:
        raise ParameterError("--format", fmt, "one of " + ", ".join(FORMATS))
    if not (isinstance(workers, int) and 1 <= workers <= 256):
        raise ParameterError("--workers", workers, "an integer in [1, 256]")
    if not (isinstance(chunk_size, int) and 1 <= chunk_size <= 100000):
        raise ParameterError("--chunk-size", chunk_size, "an integer in [1, 100000]")
    if method == "auto":
        method = ad.method_for(names)
    elif method not in ("batch", "serial"):
        raise ParameterError("method", method, "auto, batch or serial")
    elif method == "batch" and ad.method_for(names) != "batch":
        raise ParameterError("method", method, f"'serial' for the factors {names}")
    if engine == "auto":
        engine = "dask" if scheduler else ("processes" if workers > 1 else "batch")
    if scheduler and engine != "dask":
        raise ParameterError("--scheduler", scheduler, "only with the dask engine")

    table = design.table()
    nrun = len(table)
    if nrun == 0:
        raise ParameterError("design", nrun, "at least one run")
    defn = {"schema": SCHEMA, "code": code_version(system), "system": system, "params": params, "sets": sets, "gravity": bool(gravity),
            "design": design.as_dict(), "metrics": metrics, "options": {**ad.OPTIONS, **options},
            "chunk_size": chunk_size, "format": fmt, "method": method}
    fp = _fingerprint(defn)
    out = Path(out_dir)
    meta_path = out / "sweep.json"
    if meta_path.exists():
        old = json.loads(meta_path.read_text())
        if old.get("fingerprint") != fp:
            if not replace_stale:
                raise ParameterError("--out", str(out), f"an empty directory, or one holding this same sweep "
                                     f"(it holds sweep {old.get('fingerprint', '?')[:12]}, this is {fp[:12]})")
            shutil.rmtree(out)              # the caller's own scratch (a report experiment): start afresh
    chunks_dir = out / "chunks"
    chunks_dir.mkdir(parents=True, exist_ok=True)
    nchunk = (nrun + chunk_size - 1) // chunk_size
    ext = "parquet" if fmt == "parquet" else "csv"
    cpath = lambda i: chunks_dir / f"chunk-{i:05d}.{ext}"  # noqa: E731
    meta = {"fingerprint": fp, **defn, "runs": nrun, "chunks": nchunk, "units": {m: ad.UNITS.get(m, "") for m in metrics},
            "factor_units": {n: (getattr(ad, "FACTOR_UNITS", {}).get(n) or (base[n].unit if n in base else ""))
                             for n in names},
            "base_values": {n: ad.nominal(base, n) for n in names}, "status": "running",
            "mjarm_sweep_python": sys.version.split()[0]}
    done, skipped = {}, []
    for i in range(nchunk):
        p = cpath(i)
        if p.exists():
            try:
                df = _normalise(_read_table(p, fmt), names, metrics)
                want = table["run_id"].iloc[i * chunk_size:(i + 1) * chunk_size].to_numpy()
                if np.array_equal(df["run_id"].to_numpy(), want):
                    done[i] = df
                    skipped.append(i)
            except Exception:  # noqa: BLE001 -- a torn or foreign file: recompute the chunk
                pass
    _atomic_write_bytes(meta_path, json.dumps(meta, indent=2).encode())
    todo = [i for i in range(nchunk) if i not in done]
    if max_chunks is not None:
        todo = todo[:max(0, int(max_chunks))]
    fixed = tuple(sorted(sets.items()))
    opts = tuple(sorted(options.items()))
    nthread = workers if engine == "batch" else 1
    specs = []
    for i in todo:
        part = table.iloc[i * chunk_size:(i + 1) * chunk_size]
        specs.append(ChunkSpec(system, params, fixed, bool(gravity), tuple(names),
                               tuple(int(x) for x in part["run_id"]),
                               tuple(tuple(float(v) for v in r) for r in part[names].to_numpy()),
                               tuple(metrics), opts, method, nthread, i))
    from tqdm.auto import tqdm
    bar = tqdm(total=nrun, initial=sum(len(d) for d in done.values()), unit="run", desc=f"sweep {system}",
               disable=not progress, dynamic_ncols=True, smoothing=0.1)
    computed, chunk_wall, nfail = [], 0.0, sum(int((d["status"] != "ok").sum()) for d in done.values())
    steps_new = 0
    crashed: dict[int, str] = {}
    t0 = time.perf_counter()
    eng = _Engine(engine, workers, scheduler) if specs else None
    status = "running"
    try:
        if eng is not None:
            for res in eng.run(specs):
                i = res["index"]
                if "crash" in res:
                    crashed[i] = res["crash"]
                    bar.set_postfix(failed=nfail, crashed=len(crashed), refresh=False)
                    continue
                part = table.iloc[i * chunk_size:(i + 1) * chunk_size]
                df = _rows_frame(res["rows"], part, metrics)
                _write_table(df, cpath(i), fmt)
                _atomic_write_bytes(cpath(i).with_suffix(".json"), json.dumps(
                    {"index": i, "runs": len(df), "wall_s": res["wall_s"], "host": res["host"], "pid": res["pid"],
                     "engine": engine, "workers": workers, "steps": int(df["steps"].sum())}).encode())
                done[i] = df
                computed.append(i)
                chunk_wall += res["wall_s"]
                steps_new += int(df["steps"].sum())
                nfail += int((df["status"] != "ok").sum())
                bar.update(len(df))
                bar.set_postfix(failed=nfail, refresh=False)
                if on_chunk is not None:
                    on_chunk(i, df)
        status = "complete" if len(done) == nchunk else "incomplete"
    except KeyboardInterrupt:
        status = "interrupted"
        raise
    finally:
        bar.close()
        if eng is not None:
            eng.close(wait=status != "interrupted")
        wall = time.perf_counter() - t0
        meta["status"] = status
        meta["last_call"] = {"engine": engine, "workers": workers, "scheduler": scheduler,
                             "chunks_computed": len(computed), "chunks_skipped": len(skipped), "wall_s": wall,
                             "chunks_crashed": {str(k): v for k, v in crashed.items()},
                             "sim_steps": steps_new, "sim_steps_per_s": steps_new / wall if wall > 0 else None}
        _atomic_write_bytes(meta_path, json.dumps(meta, indent=2).encode())
    full = (pd.concat([done[i] for i in sorted(done)], ignore_index=True) if done
            else _rows_frame([], table.iloc[:0], metrics))
    summary = summarize(full, metrics, wall_s=wall, sim_steps=steps_new, computed=len(computed),
                        skipped=len(skipped), nrun=nrun, engine=engine, workers=workers)
    summary["chunks_crashed"] = len(crashed)
    if crashed:
        summary["crash"] = next(iter(crashed.values()))[-400:]
    meta["summary"] = summary
    figures = []
    if status == "complete":
        _write_table(full, out / f"results.{ext}", fmt)
        if plots:
            figures = make_plots(full, design, metrics, out / "plots", units=meta["units"],
                                 factor_units=meta["factor_units"], references=references, system=system)
        meta["figures"] = [str(f) for f in figures]
    _atomic_write_bytes(meta_path, json.dumps(_json_safe(meta), indent=2).encode())
    return SweepResult(full, meta, out, summary, computed, skipped, status == "complete", figures)


def _json_safe(x):
    from .results import jsonable
    return jsonable(x)


# ==================================================================================================
# Summary and plots
# ==================================================================================================
def summarize(df, metrics, *, wall_s: float, sim_steps: int, computed: int, skipped: int, nrun: int,
              engine: str, workers: int) -> dict:
    ok = df[df["status"] == "ok"] if len(df) else df
    stats = {}
    for m in metrics:
        v = ok[m].to_numpy(float) if len(ok) else np.zeros(0)
        v = v[np.isfinite(v)]
        if v.size:
            q = np.percentile(v, [5, 50, 95])
            stats[m] = {"n": int(v.size), "mean": float(v.mean()), "std": float(v.std(ddof=1)) if v.size > 1 else 0.0,
                        "min": float(v.min()), "p5": float(q[0]), "median": float(q[1]), "p95": float(q[2]),
                        "max": float(v.max())}
        else:
            stats[m] = {"n": 0}
    errors = {}
    if len(df):
        for e in df.loc[df["status"] != "ok", "error"]:
            key = re.sub(r"t = [0-9.e+-]+ s", "t = … s", e)[:160]
            errors[key] = errors.get(key, 0) + 1
    return {"runs": nrun, "finished": int(len(df)), "ok": int((df["status"] == "ok").sum()) if len(df) else 0,
            "failed": int((df["status"] != "ok").sum()) if len(df) else 0, "chunks_computed": computed,
            "chunks_skipped": skipped, "wall_s": wall_s, "sim_steps": int(sim_steps),
            "sim_steps_per_s": sim_steps / wall_s if wall_s > 0 else None, "engine": engine, "workers": workers,
            "metrics": stats, "errors": errors}


def format_summary(summary: dict, units: dict | None = None) -> str:
    units = units or {}
    rate = summary.get("sim_steps_per_s")
    lines = [f"{summary['finished']}/{summary['runs']} runs ({summary['failed']} failed); "
             f"{summary['chunks_computed']} chunks computed, {summary['chunks_skipped']} resumed from disk; "
             f"wall {summary['wall_s']:.1f} s; {summary['sim_steps']:.3g} sim-steps"
             + (f" ({rate:.3g} sim-steps/s)" if rate else "") + f"; engine {summary['engine']} × {summary['workers']}"]
    for m, s in summary["metrics"].items():
        if s.get("n"):
            lines.append(f"  {m} [{units.get(m, '')}]: n={s['n']} mean={s['mean']:.4g} std={s['std']:.3g} "
                         f"min={s['min']:.4g} p5={s['p5']:.4g} median={s['median']:.4g} p95={s['p95']:.4g} max={s['max']:.4g}")
        else:
            lines.append(f"  {m}: no finite value")
    for e, n in summary.get("errors", {}).items():
        lines.append(f"  failed ×{n}: {e}")
    if summary.get("chunks_crashed"):
        lines.append(f"  {summary['chunks_crashed']} chunk(s) crashed as a whole (rerun to retry them); first: "
                     + summary.get("crash", "").strip().splitlines()[-1])
    return "\n".join(lines)


def sensitivity(df, factors, metric) -> dict:
    """Spearman rank correlation of each factor with ``metric`` over the ok runs (finite values)."""
    from scipy.stats import spearmanr
    ok = df[(df["status"] == "ok") & np.isfinite(df[metric].to_numpy(float))]
    out = {}
    for f in factors:
        x, y = ok[f].to_numpy(float), ok[metric].to_numpy(float)
        if len(x) < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
            out[f] = math.nan
        else:
            out[f] = float(spearmanr(x, y).statistic)
    return dict(sorted(out.items(), key=lambda kv: -abs(kv[1]) if np.isfinite(kv[1]) else 0.0))


def make_plots(df, design: Design, metrics, out_dir: Path, *, units=None, factor_units=None, references=None,
               system: str = "", prefix: str = "") -> list[Path]:
    """Maps (grid: 1 factor a line, 2+ factors a map over the first two, mean over the rest);
    histograms and a sensitivity ranking (Monte Carlo)."""
    from .plots import AXIS_COLORS, COLORS, new_figure, save
    units, factor_units, references = units or {}, factor_units or {}, references or {}
    out_dir = Path(out_dir)
    names = [f.name for f in design.factors]
    paths = []
    ok = df.copy()
    for m in metrics:
        ok.loc[ok["status"] != "ok", m] = np.nan
    lab = lambda n, u: f"{n} [{u}]" if u else n  # noqa: E731
    if design.kind == "grid" and names:
        for m in metrics:
            if len(names) == 1:
                fig, ax = new_figure(1, 1, title=f"{system}: {m} over {names[0]} ({len(df)} runs)")
                ax[0, 0].plot(ok[names[0]], ok[m], "o-", color=COLORS["motor"], ms=3)
                ax[0, 0].set_xlabel(lab(names[0], factor_units.get(names[0], "")))
                ax[0, 0].set_ylabel(lab(m, units.get(m, "")))
            else:
                a, b = names[0], names[1]
                piv = ok.groupby([a, b])[m].mean().unstack(b)
                fig, ax = new_figure(1, 1, title=f"{system}: {m} over {a} × {b}"
                                     + (f" (mean over {', '.join(names[2:])})" if len(names) > 2 else ""))
                xs, ys = piv.index.to_numpy(float), piv.columns.to_numpy(float)
                z = np.ma.masked_invalid(piv.to_numpy(float).T)
                mesh = ax[0, 0].pcolormesh(xs, ys, z, shading="nearest", cmap="viridis")
                fig.colorbar(mesh, ax=ax[0, 0], label=lab(m, units.get(m, "")))
                bad = ok.groupby([a, b])["status"].apply(lambda s: (s != "ok").any()).unstack(b)
                bx, by = np.nonzero(bad.to_numpy(bool))
                if bx.size:
                    ax[0, 0].plot(xs[bx], ys[by], "x", color="red", ms=5, label="failed run")
                    ax[0, 0].legend(loc="upper right")
                ax[0, 0].set_xlabel(lab(a, factor_units.get(a, "")))
                ax[0, 0].set_ylabel(lab(b, factor_units.get(b, "")))
            paths.append(save(fig, out_dir / f"{prefix}map_{m}.png"))
    elif design.kind == "monte_carlo":
        for m in metrics:
            v = ok[m].to_numpy(float)
            v = v[np.isfinite(v)]
            fig, ax = new_figure(1, 1, title=f"{system}: distribution of {m} ({v.size} of {len(df)} runs, seed {design.seed})")
            if v.size:
                ax[0, 0].hist(v, bins=min(60, max(10, int(np.sqrt(v.size)))), color=COLORS["model"], alpha=0.8)
            for k, (label, val) in enumerate(references.get(m, [])):
                if val is not None and np.isfinite(val):
                    ax[0, 0].axvline(val, color=AXIS_COLORS[(k + 1) % len(AXIS_COLORS)], ls="--", label=label)
            if references.get(m):
                ax[0, 0].legend(loc="upper right")
            ax[0, 0].set_xlabel(lab(m, units.get(m, "")))
            ax[0, 0].set_ylabel("runs")
            paths.append(save(fig, out_dir / f"{prefix}hist_{m}.png"))
        if names:
            fig, ax = new_figure(1, len(metrics), title=f"{system}: sensitivity ranking (Spearman ρ, input vs metric)",
                                 figsize=(3.6 * len(metrics) + 1.0, 3.4))
            for j, m in enumerate(metrics):
                s = sensitivity(df, names, m)
                keys = list(s)[::-1]
                vals = [s[k] for k in keys]
                ax[0, j].barh(keys, vals, color=[COLORS["motor"] if x > 0 else COLORS["model"] for x in vals])
                ax[0, j].axvline(0, color="k", lw=0.6)
                ax[0, j].set_xlim(-1, 1)
                ax[0, j].set_xlabel(f"ρ with {m}")
            paths.append(save(fig, out_dir / f"{prefix}sensitivity.png"))
    return paths


# ==================================================================================================
# CLI
# ==================================================================================================
def add_arguments(parser) -> None:
    """Options of ``mjarm sweep SYSTEM ...`` (the CLI calls :func:`main` with the parsed namespace)."""
    parser.add_argument("system", help="system to sweep: rectangular, revolute (batched), pogo, or any system "
                        "module with a SweepAdapter")
    parser.add_argument("--grid", action="append", default=[], metavar="NAME=LO:HI:N",
                        help="grid factor, N levels from LO to HI (source units); repeatable: full product")
    parser.add_argument("--monte-carlo", type=whole_number, default=None, metavar="N", help="N Monte Carlo samples")
    parser.add_argument("--spread", action="append", default=[], metavar="NAME=±X%|NAME=LO:HI",
                        help="Monte Carlo factor, uniform within ±X%% of the base value or on [LO, HI]; repeatable")
    parser.add_argument("--metric", action="append", default=[], metavar="NAME",
                        help="metric to compute (repeatable; default: the system's, e.g. move_time_s, critical_load)")
    parser.add_argument("--seed", type=whole_number, default=0, help="Monte Carlo seed (default 0)")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="output directory (default sweeps/<system>-<fingerprint>); rerun to resume")
    parser.add_argument("--workers", type=whole_number, default=1, help="MuJoCo threads / processes / dask workers")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS", help="join a running dask scheduler")
    parser.add_argument("--engine", default="auto", help="auto | batch | processes | dask")
    parser.add_argument("--chunk-size", type=whole_number, default=DEFAULT_CHUNK, help="runs per chunk (unit of resume)")
    parser.add_argument("--format", default="parquet", help="parquet | csv")
    parser.add_argument("--params", default=None, help="base parameter set (default: the system's: as-run, "
                        "revolute published)")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="fixed override (source units)")
    parser.add_argument("--option", action="append", default=[], metavar="NAME=VALUE",
                        help="adapter option, e.g. cl_tol=0.005, duration=0.08")
    parser.add_argument("--gravity", action="store_true", help="gravity on (systems that have it)")
    parser.add_argument("--max-chunks", type=whole_number, default=None, help="compute at most this many chunks, then stop")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--no-plots", action="store_true", help="no plots")
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")


def design_from_args(args, ad, base: ParamSet) -> Design:
    if args.grid and (args.monte_carlo is not None or args.spread):
        raise ParameterError("--grid", args.grid, "either --grid or --monte-carlo/--spread, not both")
    if args.seed != 0 and args.monte_carlo is None:
        raise ParameterError("--seed", args.seed, "only with --monte-carlo (a grid design draws no random numbers)")
    if args.monte_carlo is not None:
        if not 1 <= args.monte_carlo <= 10_000_000:
            raise ParameterError("--monte-carlo", args.monte_carlo, "an integer in [1, 10000000]")
        if not 0 <= args.seed < 2 ** 63:
            raise ParameterError("--seed", args.seed, "an integer in [0, 2**63)")
        if not args.spread:
            raise ParameterError("--spread", None, "at least one NAME=±X% with --monte-carlo")

        def nominal(name):
            if name not in ad.factor_names():
                raise ParameterError("--spread", name, "one of " + ", ".join(ad.factor_names()))
            return ad.nominal(base, name)
        return Design("monte_carlo", tuple(parse_spread(args.spread, nominal)), n=args.monte_carlo, seed=args.seed)
    if args.spread:
        raise ParameterError("--spread", args.spread, "with --monte-carlo N")
    if not args.grid:
        default = getattr(ad, "DEFAULT_GRID", None)      # a system's own study, e.g. the pogo's appendix-A2 grid
        if not default:
            raise ParameterError("design", None, "--grid NAME=LO:HI:N ... or --monte-carlo N --spread NAME=±X% ...")
        return Design("grid", tuple(parse_grid(list(default))))
    return Design("grid", tuple(parse_grid(args.grid)))


def main(args) -> int:
    """``mjarm sweep``: run or resume; prints the summary.  Bad input raises ParameterError (exit 2)."""
    ad = adapter(args.system)
    sets = parse_assignments(args.set)
    if args.params is None:
        args.params = getattr(ad, "DEFAULT_PARAMS", "as-run")
    base = ad.base(args.params, sets)
    design = design_from_args(args, ad, base)
    options = parse_assignments(args.option, option="--option")
    metrics = args.metric or None
    for k, v in options.items():        # the CLI's own rule: an option the chosen metrics never read is refused
        if k.startswith("cl_") and "critical_load" not in (metrics or getattr(ad, "DEFAULT_METRICS", ())):
            raise ParameterError(f"--option {k}", v, "only with --metric critical_load (a setting of its bisection)")
    out = args.out
    if out is None:
        tag = hashlib.sha256(json.dumps([args.system, args.params, sets, design.as_dict(), metrics, options,
                                         args.gravity], sort_keys=True).encode()).hexdigest()[:10]
        out = Path("sweeps") / f"{args.system}-{tag}"
    try:
        res = run_sweep(args.system, design, out_dir=out, metrics=metrics, params=args.params, sets=sets,
                        gravity=args.gravity, options=options, engine=args.engine, workers=args.workers,
                        scheduler=args.scheduler, chunk_size=args.chunk_size, fmt=args.format,
                        progress=not args.no_progress, plots=not args.no_plots, max_chunks=args.max_chunks)
    except KeyboardInterrupt:
        print(f"mjarm: sweep interrupted; the finished chunks are in {out}: rerun the same command to resume",
              file=sys.stderr)
        return 130
    if args.json:
        print(json.dumps(_json_safe({"out": str(res.out_dir), "status": res.meta["status"], **res.summary})))
    else:
        print(f"sweep {args.system} -> {res.out_dir} ({res.meta['status']})")
        print(format_summary(res.summary, res.meta["units"]))
        for f in res.figures:
            print(f"  plot: {f}")
    return 0 if res.complete else 1


def _standalone(argv=None) -> int:
    """``python -m mjarm.sweep SYSTEM ...`` (until the lead wires ``mjarm sweep``)."""
    import argparse
    from .cli import _Parser
    parser = _Parser(prog="mjarm sweep", description="Sweeps at scale (grid / Monte Carlo).")
    add_arguments(parser)
    try:
        return main(parser.parse_args(argv))
    except ParameterError as exc:
        print(f"mjarm: error: {exc}", file=sys.stderr)
        return 2
    del argparse


if __name__ == "__main__":
    raise SystemExit(_standalone())


# ==================================================================================================
# Measurements: controlled batched sweep vs raw mujoco.batch stepping; 1 -> 2 workers
# ==================================================================================================
def benchmark(*, nsim: int = 256, duration: float = 0.02, repeats: int = 3, nthread: int = 1) -> dict:
    """Throughput of the controlled batched move vs raw ``mujoco.batch`` stepping, side by side.

    Same model (the batch's, as :class:`~mjarm.batch.RectangularBatch` compiles it), same nsim, same
    number of steps; best of ``repeats`` interleaved trials each:

    * ``raw_loop``: ``Batch.step()`` once per step from Python, no controller;
    * ``raw_nstep``: one ``Batch.step(nstep=K)`` call (no Python in the loop at all);
    * ``controlled``: :meth:`RectangularBatch.run_moves` (controller + drive + metric tracking).

    Returns sim-steps/s of each (wall clock, and per CPU second of this process: on a shared
    machine the latter is the steadier ratio when ``nthread`` = 1) and the ratios controlled / raw.
    """
    import mujoco
    from mujoco.batch import Batch

    from .batch import RectangularBatch
    from .systems import rectangular as R
    rb = RectangularBatch([R.AS_RUN] * nsim, nthread=nthread)
    nsteps = int(round(duration / rb.h))
    raw = Batch(rb.model, nsim, nthread)
    best = {"raw_loop": math.inf, "raw_nstep": math.inf, "controlled": math.inf}
    cpu = dict(best)

    def timed(key, fn):
        c, t = time.process_time(), time.perf_counter()
        fn()
        best[key] = min(best[key], time.perf_counter() - t)
        cpu[key] = min(cpu[key], time.process_time() - c)

    def raw_loop():
        for _k in range(nsteps):
            raw.step()

    for _ in range(repeats):
        raw.reset(keyframe=rb._home)
        timed("raw_loop", raw_loop)
        raw.reset(keyframe=rb._home)
        timed("raw_nstep", lambda: raw.step(nstep=nsteps))
        timed("controlled", lambda: rb.run_moves(duration=duration))
    rate = {k: nsim * nsteps / v for k, v in best.items()}
    rate_cpu = {k: nsim * nsteps / v for k, v in cpu.items()}
    return {"nsim": nsim, "steps": nsteps, "nthread": nthread, "sim_steps_per_s": rate,
            "controlled_over_raw_loop": rate["controlled"] / rate["raw_loop"],
            "controlled_over_raw_nstep": rate["controlled"] / rate["raw_nstep"],
            "cpu_sim_steps_per_s": rate_cpu,
            "cpu_controlled_over_raw_nstep": rate_cpu["controlled"] / rate_cpu["raw_nstep"],
            "mujoco": mujoco.__version__, "load_average": os.getloadavg(), "cpus": os.cpu_count()}


# ==================================================================================================
# Registered studies
# ==================================================================================================
from .registry import ExperimentContext, experiment  # noqa: E402
from .results import Comparison, ExperimentResult  # noqa: E402

REPORT_N = 64          # Monte Carlo samples in the report (≤ ~60 s on the 2-core machine); the study: 10 000
QUICK_N = 12
_RECT_SOURCE = "seed 000 (Kalogiros 1987, NPS thesis)"


def rectangular_monte_carlo(n: int, *, seed: int = 0, out_dir, engine: str = "batch", workers: int = 1,
                            replace_stale: bool = False,
                            chunk_size: int | None = None, progress: bool = False) -> dict:
    """The Monte Carlo tolerance study of the rectangular arm plus the thesis' four corner cases.

    Kt, Kv, R, L each uniform within ±10 % of the as-run values (seed ``seed``), ``n`` samples; the
    corner cases of ch. VI.C (nominal; R −10 %, L +10 %; and with Kt, Kv ±10 %) are rows 0-3 of the
    same sweep, so they come from the same batched code.  Metrics: the unloaded move time and the
    critical load (bisection of :func:`mjarm.systems.rectangular.critical_load`, vectorised).
    """
    from .systems import rectangular as R
    names = ("Kt", "Kv", "R", "L")
    mc = Design("monte_carlo", tuple(parse_spread([f"{k}=±10%" for k in names], lambda k: R.AS_RUN.v(k))),
                n=n, seed=seed)
    samples = mc.table()[list(names)].to_numpy()
    corners = [(name, [R.AS_RUN.v(k) * f.get(k, 1.0) for k in names], thesis)
               for name, (f, thesis, _fig) in R.ROBUSTNESS_CASES.items()]
    cases = Design("cases", tuple(Factor(k, 0.0, 0.0) for k in names),
                   cases=tuple(tuple(c[1]) for c in corners) + tuple(tuple(r) for r in samples))
    res = run_sweep("rectangular", cases, out_dir=out_dir, replace_stale=replace_stale,
                    metrics=["move_time_s", "critical_load"],
                    engine=engine, workers=workers, chunk_size=chunk_size or len(cases.cases),
                    plots=False, progress=progress)
    df = res.table
    return {"result": res, "corners": corners, "corner_rows": df.iloc[:len(corners)],
            "samples": df.iloc[len(corners):].assign(run_id=lambda d: d["run_id"] - len(corners)),
            "design": mc, "names": names}


@experiment("rectangular", "monte_carlo", title="Monte Carlo tolerance study: Kt, Kv, R, L uniform within ±10 %",
            reproduces="ch. VI.C robustness corner cases (Figs 6.22-6.39) as distributions", source=_RECT_SOURCE,
            cost_s=60)
def exp_rectangular_monte_carlo(ctx: ExperimentContext) -> ExperimentResult:
    """Distributions of the critical load and the move time against the thesis' corner cases."""
    n = QUICK_N if ctx.quick else REPORT_N
    eid = "rectangular.monte_carlo"
    res = ExperimentResult(eid, "rectangular", "Monte Carlo tolerance study (Kt, Kv, R, L ±10 %)",
                           "ch. VI.C, Figs 6.22-6.39")
    t0 = time.perf_counter()
    out = Path(ctx.out_dir) / "sweep_monte_carlo"      # ctx.out_dir: the system's directory
    st = rectangular_monte_carlo(n, out_dir=out, replace_stale=True)     # the report's own directory
    sw, smp, cr = st["result"], st["samples"], st["corner_rows"]
    for (name, _vals, thesis), (_, row) in zip(st["corners"], cr.iterrows()):
        res.add(Comparison(f"{eid}.corner.{name}", _RECT_SOURCE, "ch. VI.C, Figs 6.26-6.39" if name != "nominal"
                           else "Figs 6.4-6.12", f"critical load, {name} (batched bisection)", "oz/in/sec²",
                           thesis, None if not np.isfinite(row["critical_load"]) else float(row["critical_load"]),
                           None, rtol=0.05,
                           note="one row of the Monte Carlo sweep (mujoco.batch, controller vectorised); the same "
                                "bisection as `mjarm critical-load`, bit-identical to it (tests/test_sweep_batch.py)"))
    cl = smp.loc[smp["status"] == "ok", "critical_load"].to_numpy(float)
    mt = smp.loc[smp["status"] == "ok", "move_time_s"].to_numpy(float)
    lo_c, hi_c = 0.80, 1.08
    q = lambda v: {k: float(x) for k, x in zip(("p5", "p50", "p95"), np.percentile(v, [5, 50, 95]))} if v.size else {}  # noqa: E731
    res.metrics = {
        "samples": n, "seed": 0, "failed": int((smp["status"] != "ok").sum()),
        "critical_load": {"mean": float(cl.mean()), "std": float(cl.std(ddof=1)), "min": float(cl.min()),
                          "max": float(cl.max()), **q(cl)},
        "move_time_s": {"mean": float(mt.mean()), "std": float(mt.std(ddof=1)), "min": float(mt.min()),
                        "max": float(mt.max()), **q(mt)},
        "fraction_below_0.80": float(np.mean(cl < lo_c)), "fraction_above_1.08": float(np.mean(cl > hi_c)),
        "sensitivity_spearman": {m: sensitivity(smp, st["names"], m) for m in ("critical_load", "move_time_s")},
        "corner_cases": {c[0]: {"critical_load": float(r["critical_load"]), "move_time_s": float(r["move_time_s"]),
                                "thesis": c[2]} for c, (_, r) in zip(st["corners"], cr.iterrows())},
        "sweep": {k: sw.summary[k] for k in ("wall_s", "sim_steps", "sim_steps_per_s", "chunks_computed",
                                              "chunks_skipped")},
    }
    res.notes.append(f"{n} samples in the report (the study as specified is 10 000: `mjarm sweep rectangular "
                     "--monte-carlo 10000 --spread Kt=±10% --spread Kv=±10% --spread R=±10% --spread L=±10%`); "
                     f"seed 0. {100 * res.metrics['fraction_below_0.80']:.0f} % of the samples fall below the "
                     f"thesis' lowest corner (0.80) and {100 * res.metrics['fraction_above_1.08']:.0f} % above its "
                     "highest (1.08): the corners of ch. VI.C are not the extremes of the ±10 % box (R +10 % with "
                     "Kt −10 % is not among them).")
    if ctx.plots:
        refs = {"critical_load": [(f"{c[0]} (thesis {c[2]})", float(r["critical_load"]))
                                  for c, (_, r) in zip(st["corners"], cr.iterrows())],
                "move_time_s": [("thesis: 42 ms (Fig. 6.2)", 0.042)]}
        figs = make_plots(smp, st["design"], ["critical_load", "move_time_s"], Path(ctx.out_dir),
                          units={"critical_load": "oz·s²/in", "move_time_s": "s"}, references=refs,
                          system="rectangular arm", prefix="monte_carlo_")
        caps = {"hist_critical_load": "Critical load over the ±10 % Kt, Kv, R, L box (dashed: the four corner cases "
                                      "of ch. VI.C computed by the same batch)",
                "hist_move_time_s": "Unloaded move time (slowest axis within 1e-4 in) over the ±10 % box; dashed: "
                                    "the thesis' 42 ms read off Fig. 6.2",
                "sensitivity": "Sensitivity ranking: Spearman rank correlation of each motor constant with each metric"}
        for f in figs:
            res.figure(f, caps.get(Path(f).stem.removeprefix("monte_carlo_"), Path(f).stem))
    res.runtime_s = time.perf_counter() - t0
    return res


POGO_REPORT_GRID = ("kappa=4:10:13", "mw=0.14:0.34:21")     # κ step 0.5, mw step 0.01 kg (report)
POGO_CLI_GRID = ("kappa=4:10:25", "mw=0.14:0.34:41")        # κ step 0.25, mw step 0.005 kg (the finer study)


@experiment("pogo", "feasibility_fine_map", title="Feasibility map at 0.01° over a finer gear-ratio × wheel-mass grid",
            reproduces="seed 003 figs 7-8, appendix A2 (finer than its 1 × 0.01 kg grid)",
            source="seed 003 (RoboPogo report)", cost_s=60)
def exp_pogo_fine_map(ctx: ExperimentContext) -> ExperimentResult:
    """The appendix-A2 bisection continued to 0.01°, at 24 V, on a grid twice as fine in κ, through the
    sweep engine and the pogo module's own ``SweepAdapter`` (batched rollouts)."""
    from .systems import pogo
    eid = "pogo.feasibility_fine_map"
    res = ExperimentResult(eid, "pogo", "Feasibility map, finer grid, 0.01° bisection", "seed 003 figs 7-8")
    t0 = time.perf_counter()
    grid = POGO_REPORT_GRID if not ctx.quick else ("kappa=4:10:4", "mw=0.14:0.34:5")
    design = Design("grid", tuple(parse_grid(list(grid))))
    volts = pogo.PUBLISHED.si("V_feas")
    out = Path(ctx.out_dir) / "sweep_fine_map"
    sw = run_sweep("pogo", design, out_dir=out, replace_stale=True,
                   metrics=["max_angle_deg", "fine_angle_deg", "inertia_ratio"],
                   options={"fine": 0.01, "volts": volts}, plots=ctx.plots, progress=False)
    t = sw.table[sw.table["status"] == "ok"]
    best = t.loc[t["fine_angle_deg"].idxmax()]
    res.metrics = {"grid": list(grid), "runs": len(sw.table), "failed": sw.summary["failed"], "volts": volts,
                   "best": {"fine_angle_deg": float(best["fine_angle_deg"]), "kappa": float(best["kappa"]),
                            "mw": float(best["mw"]), "inertia_ratio": float(best["inertia_ratio"])},
                   "sweep": {k: sw.summary[k] for k in ("wall_s", "sim_steps", "sim_steps_per_s")}}
    res.add(Comparison(f"{eid}.max_angle", "seed 003 (RoboPogo report)", "seed 003, sec. 2.1 and figs 7-8",
                       "largest recoverable initial angle on the finer grid (0.01° bisection, 24 V)", "deg", 8.0,
                       float(best["fine_angle_deg"]), None, atol=0.5, errata="E003-04",
                       note="as pogo.feasibility (24 V = the text's voltage); a finer grid can only raise the maximum"))
    res.add(Comparison(f"{eid}.best_gear", "seed 003 (RoboPogo report)", "seed 003, sec. 2.4 / fig. 8",
                       "gear ratio at the maximum (finer grid)", "-", [7.0, 10.0], float(best["kappa"]), None,
                       note="source value is the band 'between 7 and 10'; the surface is flat near its top"))
    res.notes.append(f"Report grid {' × '.join(grid)} ({len(sw.table)} runs); the finer study: `mjarm sweep pogo "
                     f"--grid {POGO_CLI_GRID[0]} --grid {POGO_CLI_GRID[1]} --metric fine_angle_deg --option fine=0.01 "
                     f"--option volts={volts:g}`.")
    for f in sw.figures:
        res.figure(f, {"map_fine_angle_deg": "Largest recoverable angle (0.01° bisection) over κ × mw, 24 V "
                                             "(cf. seed 003 fig. 7, on a finer grid)",
                       "map_max_angle_deg": "The appendix's 0.5° bisection on the same grid",
                       "map_inertia_ratio": "Inertia ratio Imc/Ipa over the grid"}.get(Path(f).stem, Path(f).stem))
    res.runtime_s = time.perf_counter() - t0
    return res


REVOLUTE_REPORT_GRID = ("delay3=0:0.3:7", "load=0:0.195:3")       # 0, 50, ..., 300 ms × {0, 0.0975, 0.195}
REVOLUTE_CLI_GRID = ("delay3=0:0.3:31", "load=0:0.2:11")          # 10 ms × 0.02 oz·s²/in


@experiment("revolute", "delay3_map", title="JOINT3-delay map: delay × payload → JOINT2 reverse motion and move time",
            reproduces="ch. IX.B.2.a (Figs 9.49-9.50) and ch. X, as a map", source="seed 000 (Kalogiros 1987, NPS thesis)",
            cost_s=60)
def exp_revolute_delay_map(ctx: ExperimentContext) -> ExperimentResult:
    """The thesis delays JOINT3's step by 150 ms to remove JOINT2's reverse motion (load 0.195, gravity);
    the map shows the reverse excursion and the move time over the delay and the payload."""
    eid = "revolute.delay3_map"
    res = ExperimentResult(eid, "revolute", "JOINT3-delay map (gravity, published parameters)", "ch. IX.B.2.a, ch. X")
    t0 = time.perf_counter()
    grid = REVOLUTE_REPORT_GRID if not ctx.quick else ("delay3=0:0.15:2", "load=0:0.195:2")
    design = Design("grid", tuple(parse_grid(list(grid))))
    out = Path(ctx.out_dir) / "sweep_delay3_map"
    sw = run_sweep("revolute", design, out_dir=out, replace_stale=True, params="published", gravity=True,
                   metrics=["move_time_s", "joint2_min_position_rad", "joint2_reverse_s"], plots=ctx.plots,
                   progress=False)
    t = sw.table
    res.metrics = {"grid": list(grid), "runs": len(t), "failed": sw.summary["failed"],
                   "table": t[["delay3", "load", "move_time_s", "joint2_min_position_rad", "joint2_reverse_s",
                               "status"]].to_dict(orient="records"),
                   "sweep": {k: sw.summary[k] for k in ("wall_s", "sim_steps", "sim_steps_per_s")}}
    at = t[(np.isclose(t["load"], 0.195)) & (t["status"] == "ok")]
    if len(at):
        res.notes.append("Load 0.195 with gravity, JOINT2's largest reverse excursion [rad] by JOINT3 delay: " + ", ".join(
            f"{d * 1e3:.0f} ms: {abs(x):.4f}" for d, x in zip(at["delay3"], at["joint2_min_position_rad"]))
            + " (the thesis: 150 ms eliminates it; see revolute.delay3 and errata E000-V10).")
    res.notes.append(f"Report grid {' × '.join(grid)}; the finer map: `mjarm sweep revolute --params published --gravity "
                     f"--grid {REVOLUTE_CLI_GRID[0]} --grid {REVOLUTE_CLI_GRID[1]} --workers 2` (the revolute arm has no "
                     "batch adapter yet: the plain per-run loop in worker processes).")
    for f in sw.figures:
        res.figure(f, {"map_joint2_min_position_rad": "JOINT2's reverse excursion (min of CR2 − CR2(0) along its move) "
                                                      "over JOINT3's delay × payload, gravity on (cf. Figs 9.49-9.50)",
                       "map_move_time_s": "Move time (slowest joint's 2 % settling) over delay × payload; blank: "
                                          "not settled within 1 s",
                       "map_joint2_reverse_s": "How long JOINT2 moves against its command [s]"}.get(Path(f).stem, Path(f).stem))
    res.runtime_s = time.perf_counter() - t0
    return res


# --------------------------------------------------------------------------------------------------
# The revolute arm's Monte Carlo tolerance study
# --------------------------------------------------------------------------------------------------
REVOLUTE_REPORT_N = 24     # report samples (the study as specified: 10 000, the CLI command below)
REVOLUTE_QUICK_N = 6
#: the thesis' corner cases (ch. IX.B.1.a/c, no gravity): name -> (factors, thesis critical load, figures)
REVOLUTE_CORNERS = {
    "nominal": ({}, 0.157, "Fig. 9.10"),
    "R-10%, L+10%": ({"R": 0.9, "L": 1.1}, 0.185, "Figs 9.28-9.31"),
    "R-10%, L+10%, Kt,Kv+10%": ({"R": 0.9, "L": 1.1, "Kt": 1.1, "Kv": 1.1}, 0.215, "Figs 9.32-9.35"),
    "R-10%, L+10%, Kt,Kv-10%": ({"R": 0.9, "L": 1.1, "Kt": 0.9, "Kv": 0.9}, 0.160, "Figs 9.36-9.39"),
}
REVOLUTE_MC_CLI = ("mjarm sweep revolute --monte-carlo 10000 --spread Kt=±10% --spread Kv=±10% --spread R=±10% "
                   "--spread L=±10% --metric move_time_s --metric critical_load --option duration=0.6 "
                   "--chunk-size 500 --workers 2")


def revolute_monte_carlo(n: int, *, seed: int = 0, out_dir, engine: str = "batch", workers: int = 1,
                         replace_stale: bool = False,
                         chunk_size: int | None = None, progress: bool = False) -> dict:
    """The Monte Carlo tolerance study of the revolute arm plus the thesis' four corner cases.

    Kt, Kv, R, L each uniform within ±10 % of the published values (seed ``seed``), ``n`` samples, no
    gravity; the corner cases of ch. IX.B.1.c are rows 0-3 of the same sweep.  Metrics: the unloaded
    move time (slowest joint's 2 % settling, the 0.6 s run of ``mjarm run revolute``) and the critical load
    (:func:`mjarm.systems.revolute.critical_load`'s k-section, batched, :class:`mjarm.batch.RevoluteBatch`).
    """
    from .systems import revolute as V
    names = ("Kt", "Kv", "R", "L")
    base = V.PUBLISHED
    mc = Design("monte_carlo", tuple(parse_spread([f"{k}=±10%" for k in names], lambda k: base.v(k))), n=n, seed=seed)
    samples = mc.table()[list(names)].to_numpy()
    corners = [(name, [base.v(k) * f.get(k, 1.0) for k in names], thesis)
               for name, (f, thesis, _fig) in REVOLUTE_CORNERS.items()]
    cases = Design("cases", tuple(Factor(k, 0.0, 0.0) for k in names),
                   cases=tuple(tuple(c[1]) for c in corners) + tuple(tuple(r) for r in samples))
    res = run_sweep("revolute", cases, out_dir=out_dir, replace_stale=replace_stale, params="published",
                    metrics=["move_time_s", "critical_load"],
                    options={"duration": V.DURATION}, engine=engine, workers=workers, chunk_size=chunk_size or len(cases.cases), plots=False,
                    progress=progress)
    df = res.table
    return {"result": res, "corners": corners, "corner_rows": df.iloc[:len(corners)],
            "samples": df.iloc[len(corners):].assign(run_id=lambda d: d["run_id"] - len(corners)),
            "design": mc, "names": names}


@experiment("revolute", "monte_carlo", title="Monte Carlo tolerance study: Kt, Kv, R, L uniform within ±10 % (no gravity)",
            reproduces="ch. IX.B.1.c robustness corner cases (Figs 9.22-9.39) as distributions",
            source="seed 000 (Kalogiros 1987, NPS thesis)", cost_s=60)
def exp_revolute_monte_carlo(ctx: ExperimentContext) -> ExperimentResult:
    """Distributions of the revolute arm's critical load and unloaded move time against the corner cases."""
    n = REVOLUTE_QUICK_N if ctx.quick else REVOLUTE_REPORT_N
    eid = "revolute.monte_carlo"
    src = "seed 000 (Kalogiros 1987, NPS thesis)"
    res = ExperimentResult(eid, "revolute", "Monte Carlo tolerance study (Kt, Kv, R, L ±10 %, no gravity)",
                           "ch. IX.B.1.c, Figs 9.22-9.39")
    t0 = time.perf_counter()
    st = revolute_monte_carlo(n, out_dir=Path(ctx.out_dir) / "sweep_monte_carlo", replace_stale=True)
    sw, smp, cr = st["result"], st["samples"], st["corner_rows"]
    for (name, _vals, thesis), (_, row) in zip(st["corners"], cr.iterrows()):
        res.add(Comparison(f"{eid}.corner.{name}", src, REVOLUTE_CORNERS[name][2],
                           f"critical load, {name} (batched k-section, no gravity)", "oz/in/sec²", thesis,
                           None if not np.isfinite(row["critical_load"]) else float(row["critical_load"]), None,
                           rtol=0.05, errata="E000-V04",
                           note="one row of the Monte Carlo sweep (mujoco.batch, controller vectorised); the same "
                                "k-section as `mjarm critical-load revolute`, bit-identical to it "
                                "(tests/test_sweep_revolute.py)"))
    ok = smp["status"] == "ok"
    cl = smp.loc[ok, "critical_load"].to_numpy(float)
    mt = smp.loc[ok, "move_time_s"].to_numpy(float)
    q = lambda v: {k: float(x) for k, x in zip(("p5", "p50", "p95"), np.percentile(v, [5, 50, 95]))} if v.size else {}  # noqa: E731
    stats = lambda v: {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if v.size > 1 else 0.0,  # noqa: E731
                       "min": float(v.min()), "max": float(v.max()), **q(v)} if v.size else {}
    lo_c, hi_c = 0.157, 0.215
    res.metrics = {
        "samples": n, "seed": 0, "failed": int((~ok).sum()), "critical_load": stats(cl), "move_time_s": stats(mt),
        f"fraction_below_{lo_c}": float(np.mean(cl < lo_c)) if cl.size else None,
        f"fraction_above_{hi_c}": float(np.mean(cl > hi_c)) if cl.size else None,
        "sensitivity_spearman": {m: sensitivity(smp, st["names"], m) for m in ("critical_load", "move_time_s")},
        "corner_cases": {c[0]: {"critical_load": float(r["critical_load"]), "move_time_s": float(r["move_time_s"]),
                                "thesis": c[2]} for c, (_, r) in zip(st["corners"], cr.iterrows())},
        "sweep": {k: sw.summary[k] for k in ("wall_s", "sim_steps", "sim_steps_per_s", "chunks_computed",
                                              "chunks_skipped")},
    }
    res.notes.append(f"{n} samples in the report (the study as specified is 10 000: `{REVOLUTE_MC_CLI}`); seed 0, "
                     "published parameters, no gravity.")
    if ctx.plots:
        refs = {"critical_load": [(f"{c[0]} (thesis {c[2]})", float(r["critical_load"]))
                                  for c, (_, r) in zip(st["corners"], cr.iterrows())]}
        figs = make_plots(smp, st["design"], ["critical_load", "move_time_s"], Path(ctx.out_dir),
                          units={"critical_load": "oz·s²/in", "move_time_s": "s"}, references=refs,
                          system="revolute arm", prefix="monte_carlo_")
        caps = {"hist_critical_load": "Critical load (no gravity) over the ±10 % Kt, Kv, R, L box (dashed: the four "
                                      "corner cases of ch. IX.B.1.c computed by the same batch)",
                "hist_move_time_s": "Unloaded move time (slowest joint's 2 % settling) over the ±10 % box",
                "sensitivity": "Sensitivity ranking: Spearman rank correlation of each motor constant with each metric"}
        for f in figs:
            res.figure(f, caps.get(Path(f).stem.removeprefix("monte_carlo_"), Path(f).stem))
    res.runtime_s = time.perf_counter() - t0
    return res
