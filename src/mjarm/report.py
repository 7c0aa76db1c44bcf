"""``mjarm reproduce``: run every registered experiment and write the reproduction report.

One command re-runs every study mjarm knows (every ``@experiment`` of every module in
:mod:`mjarm.systems`, discovered by :func:`mjarm.registry.load_all`) and writes into ``out_dir``:

* ``results.json`` -- one entry per compared quantity (the :meth:`mjarm.results.Comparison.as_json`
  schema: ``id, source, figure_or_table, quantity, unit, source_value, value, value_text_params,
  tolerance, status, note, errata``), a ``summary`` (counts per status, run time per experiment,
  crashes, versions of mujoco / numpy / mjarm) and the full per-experiment results;
* ``report.md`` and ``index.html`` -- per source document and study: the figures (captioned with the
  source figure they reproduce), the videos (poster + ``<video>``), the comparison table
  *quantity | source value | mjarm (as-run params) | mjarm (text params) | tolerance | status | note*,
  for each mismatch what was compared and by how much it missed, the errata (``docs/errata/*.md``),
  the cross-validation maxima per system, run times and versions.  The page is self-contained (inline
  CSS and a few lines of JS that mark images which fail to load); figures sit beside it under
  ``out_dir/<system>/`` and are linked relatively;
* ``screenshot.png`` -- the page as headless Chromium draws it (when Chromium is installed).

Each experiment runs in its own fresh worker process (a ``forkserver`` pool with
``max_tasks_per_child=1``; ``MUJOCO_GL=osmesa`` is set before MuJoCo is imported), with the global
``random`` and ``numpy.random`` generators reseeded to 0 first, so results do not depend on
``--jobs`` or on which experiments shared a worker.  Entries are ordered by experiment id, never by
completion order.

Exit status of :func:`main`: 0 when the run finished (mismatches are results, not failures); 1 when an
experiment crashed or a system module failed to import (each one is named on stderr); 2 for a bad
option (e.g. ``--only`` matching nothing).
"""
from __future__ import annotations

import argparse
import contextlib
import dataclasses
import datetime as _dt
import fnmatch
import html
import io
import itertools
import json
import math
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
import traceback
from collections import defaultdict
from pathlib import Path

if "MUJOCO_GL" not in os.environ:          # before anything imports mujoco (here or in a worker)
    os.environ["MUJOCO_GL"] = "osmesa"
if os.environ["MUJOCO_GL"] == "osmesa":
    os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

from . import registry  # noqa: E402
from .errors import ParameterError, check_writable_dir, whole_number  # noqa: E402

STATUSES = ("match", "explained", "mismatch")
#: what the system modules import at first use, not with themselves (so that ``mjarm --help`` and a run
#: stay fast); the report's fork server imports them once for all its workers
LAZY_IMPORTS = ("control", "sympy", "scipy.integrate", "scipy.linalg", "scipy.optimize", "scipy.signal")
ENTRY_KEYS = ("id", "source", "figure_or_table", "quantity", "unit", "source_value", "value",
              "value_text_params", "tolerance", "status", "note", "errata")
SCHEMA = "mjarm-results/1"
_SYSTEMS_PACKAGE = "mjarm.systems"


# --------------------------------------------------------------------------------------------------
# selection and execution
# --------------------------------------------------------------------------------------------------

def load_systems() -> dict[str, str]:
    """Import every module of :mod:`mjarm.systems` (:func:`registry.load_all`), keeping going past failures.

    Returns:
        ``{module name: traceback}`` of the modules that failed to import (empty when all loaded), so
        one broken system is reported as a crash instead of taking the whole report down.
    """
    import importlib
    import pkgutil
    import warnings

    from . import systems
    names = [i.name for i in pkgutil.iter_modules(systems.__path__) if not i.name.startswith("_")]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)     # reported as crashes instead
            registry.load_all()
    except Exception:  # noqa: BLE001 -- a load_all that raises: find out which module(s), below
        pass
    failed = {}
    recorded = getattr(registry, "LOAD_ERRORS", None)
    for name in names:
        full = f"{systems.__name__}.{name}"
        if recorded is not None and name in recorded:
            failed[full] = recorded[name]
        elif full not in sys.modules:
            try:
                importlib.import_module(full)
            except Exception:  # noqa: BLE001
                failed[full] = traceback.format_exc()
    return failed


def select(experiments, *, quick: bool = False, only: str | None = None) -> list:
    """The experiments to run, sorted by id.

    Args:
        experiments: iterable of :class:`mjarm.registry.Experiment`.
        quick: keep only those registered with ``quick=True``.
        only: comma-separated :func:`fnmatch.fnmatch` patterns on experiment ids
            (``"rectangular.*,*.crossval"``); None keeps all.
    """
    if not isinstance(quick, bool):
        raise ParameterError("quick", quick, "True or False")
    exps = sorted(experiments, key=lambda e: e.id)
    if quick:
        exps = [e for e in exps if e.quick]
    if only is not None:
        pats = _patterns(only)
        exps = [e for e in exps if any(fnmatch.fnmatchcase(e.id, p) for p in pats)]
    return exps


def _patterns(only) -> list[str]:
    """The non-empty comma-separated patterns of ``only`` (a string), else ParameterError."""
    if not isinstance(only, str):
        raise ParameterError("only", only,
                             "a string of comma-separated patterns of experiment ids, e.g. 'revolute.*'")
    pats = [p.strip() for p in only.split(",") if p.strip()]
    if not pats:            # an empty selection is a mistake, not "everything"
        raise ParameterError("only", only, "comma-separated patterns of experiment ids, e.g. 'revolute.*'")
    return pats


def _ensure_ffmpeg() -> None:
    """Point mediapy at imageio-ffmpeg's binary when no ``ffmpeg`` is on PATH (a declared dependency)."""
    if shutil.which("ffmpeg"):
        return
    try:
        import imageio_ffmpeg
        import mediapy
        mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    except Exception:  # noqa: BLE001 -- then a video-writing experiment says so itself
        pass


def _run_one(exp, out_dir: str, quick: bool, video: bool) -> dict:
    """Worker: run one experiment; never raises (a crash comes back as ``{"ok": False, ...}``)."""
    import random

    import numpy as np

    from .results import ExperimentResult, jsonable

    _ensure_ffmpeg()
    random.seed(0)
    np.random.seed(0)
    ctx_dir = Path(out_dir) / exp.system
    ctx_dir.mkdir(parents=True, exist_ok=True)
    ctx = registry.ExperimentContext(out_dir=ctx_dir, quick=quick, plots=True, video=video)
    log = io.StringIO()
    t0 = time.perf_counter()
    try:
        with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
            res = exp.func(ctx)
        if not isinstance(res, ExperimentResult):
            raise TypeError(f"experiment {exp.id} returned {type(res).__name__}, not ExperimentResult")
        elapsed = time.perf_counter() - t0
        res.runtime_s = elapsed
        misses = {}
        for c in res.comparisons:
            if c.status != "match":
                misses[c.id] = {"value": c.miss(),
                                "value_text_params": None if c.value_text_params is None else
                                dataclasses.replace(c, value=c.value_text_params, status="").miss()}
        return {"id": exp.id, "ok": True, "result": jsonable(res.as_json()), "miss": misses,
                "runtime_s": elapsed, "log": log.getvalue()}
    except BaseException as exc:  # noqa: BLE001 -- SystemExit from an experiment is a crash too
        return {"id": exp.id, "ok": False, "error": f"{type(exc).__name__}: {exc}",
                "traceback": traceback.format_exc(), "runtime_s": time.perf_counter() - t0,
                "log": log.getvalue()}


_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def _context(modules=()):
    """The ``forkserver`` context, preloading the heavy imports and the system ``modules``.

    The fork server imports them once; every worker is a fork of it, so an experiment does not pay
    for importing mujoco / scipy / its system module.  (Preloading only takes effect when the fork
    server starts, i.e. on the first pool of the process.)
    """
    import multiprocessing as mp
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(["numpy", "mujoco", "mjarm.report", "mjarm.results", "mjarm.plots",
                                "matplotlib.pyplot", *modules, *LAZY_IMPORTS])
    return ctx


@contextlib.contextmanager
def _one_blas_thread():
    """One BLAS/OpenMP thread per worker (unless the user set it): N workers on N cores, and the
    same thread count -- hence the same floating-point reductions -- whatever ``--jobs`` is."""
    saved = {k: os.environ.get(k) for k in _THREAD_VARS}
    for k in _THREAD_VARS:
        os.environ.setdefault(k, "1")
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _run_pool(exps, out_dir: Path, *, quick: bool, video: bool, jobs: int, progress: bool) -> dict:
    """Run ``exps`` in fresh worker processes; returns ``{id: worker payload}``."""
    with _one_blas_thread():
        return _run_pool_inner(exps, out_dir, quick=quick, video=video, jobs=jobs, progress=progress)


def _run_pool_inner(exps, out_dir: Path, *, quick: bool, video: bool, jobs: int, progress: bool) -> dict:
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    from tqdm import tqdm

    out: dict[str, dict] = {}
    modules = sorted({e.func.__module__ for e in exps if e.func.__module__.startswith(_SYSTEMS_PACKAGE + ".")
                      and e.func.__module__ in sys.modules})
    order = sorted(exps, key=lambda e: (-e.cost_s, e.id))    # longest first: shorter wall time
    broken = []
    bar = tqdm(total=len(exps), desc="reproduce", unit="exp", file=sys.stderr, disable=not progress,
               dynamic_ncols=True)
    with bar:
        with ProcessPoolExecutor(max_workers=max(1, min(jobs, len(exps))), mp_context=_context(modules),
                                 max_tasks_per_child=1) as pool:
            futs = {pool.submit(_run_one, e, str(out_dir), quick, video): e for e in order}
            for fut in as_completed(futs):
                e = futs[fut]
                try:
                    out[e.id] = fut.result()
                except BrokenProcessPool:
                    broken.append(e)
                    continue
                except Exception as exc:  # noqa: BLE001 -- e.g. the experiment function cannot be pickled
                    out[e.id] = {"id": e.id, "ok": False, "runtime_s": 0.0, "log": "",
                                 "error": f"could not be sent to a worker process: {type(exc).__name__}: {exc}",
                                 "traceback": "".join(traceback.format_exception(exc))}
                bar.set_postfix_str(e.id, refresh=False)
                bar.update(1)
                if not out[e.id]["ok"]:
                    bar.write(f"crashed: {e.id}: {out[e.id]['error']}")
        # A worker died without a Python exception (segfault, os._exit): the pool is broken and every
        # unfinished experiment failed with it.  Re-run each alone to find the one(s) at fault.
        for e in sorted(broken, key=lambda e: e.id):
            try:
                with ProcessPoolExecutor(max_workers=1, mp_context=_context(modules)) as pool:
                    out[e.id] = pool.submit(_run_one, e, str(out_dir), quick, video).result()
            except BrokenProcessPool as exc:
                out[e.id] = {"id": e.id, "ok": False, "runtime_s": float("nan"), "log": "",
                             "error": f"worker process died ({exc})", "traceback": ""}
            bar.update(1)
            if not out[e.id]["ok"]:
                bar.write(f"crashed: {e.id}: {out[e.id]['error']}")
    return out


# --------------------------------------------------------------------------------------------------
# the results document
# --------------------------------------------------------------------------------------------------

def versions() -> dict:
    """Versions of what produced the numbers: mujoco, numpy, mjarm (+ git commit), python."""
    import importlib.metadata as md

    import mujoco
    import numpy
    v = {"mujoco": mujoco.__version__, "numpy": numpy.__version__}
    try:
        v["mjarm"] = md.version("mjarm")
    except md.PackageNotFoundError:
        v["mjarm"] = "unknown (not installed)"
    root = repo_root()
    if root is not None:
        try:
            sha = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True,
                                 text=True, timeout=10).stdout.strip()
            dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                                   capture_output=True, text=True, timeout=10).stdout.strip()
            if sha:
                v["mjarm_git"] = sha + ("+dirty" if dirty else "")
        except (OSError, subprocess.SubprocessError):
            pass
    for name in ("scipy", "matplotlib"):
        try:
            v[name] = md.version(name)
        except md.PackageNotFoundError:
            pass
    v["python"] = platform.python_version()
    v["platform"] = platform.platform()
    return v


def repo_root() -> Path | None:
    """The source checkout holding this module (``<root>/src/mjarm/report.py``), if there is one."""
    root = Path(__file__).resolve().parents[2]
    return root if (root / "pyproject.toml").is_file() else None


def errata_dir() -> Path | None:
    """``docs/errata`` of the checkout (``$MJARM_ERRATA`` overrides: an existing folder; an empty one, no errata)."""
    env = os.environ.get("MJARM_ERRATA")
    if env:         # a mistyped folder gave a report with no errata and every 'explained' dangling
        path = Path(env)
        if not path.is_dir():
            raise ParameterError("MJARM_ERRATA", env, "an existing folder holding the errata files (*.md; "
                                 "an empty folder for none), or unset for docs/errata of the checkout")
        return path
    root = repo_root()
    return root / "docs" / "errata" if root is not None else None


_ERRATA_HEADING = re.compile(r"^##\s+([A-Za-z0-9][A-Za-z0-9_.\-]*)\s*:\s*(.*?)\s*$")


def load_errata(directory: Path | None = None) -> list[dict]:
    """Every ``*.md`` under ``directory`` as ``{"file", "text", "ids": {id: title}}``, sorted by name.

    An entry is a heading ``## <ID>: title``; a Comparison with status ``explained`` cites the ID.
    """
    directory = errata_dir() if directory is None else Path(directory)
    if directory is None or not directory.is_dir():
        return []
    out = []
    for p in sorted(directory.glob("*.md")):
        text = p.read_text(encoding="utf-8")
        ids = {}
        for line in text.splitlines():
            m = _ERRATA_HEADING.match(line)
            if m:
                ids[m.group(1)] = m.group(2)
        out.append({"file": p.name, "text": text, "ids": ids})
    return out


def errata_sections(errata: list[dict]) -> dict[str, str]:
    """``{id: text of its section}`` (from its ``## <ID>: title`` heading to the next ``## ``)."""
    out = {}
    for doc in errata:
        cur, lines = None, []
        for line in doc["text"].splitlines() + ["## "]:
            if line.startswith("## "):
                if cur is not None:
                    out[cur] = "\n".join(lines)
                m = _ERRATA_HEADING.match(line)
                cur, lines = (m.group(1) if m else None), [line]
            elif cur is not None:
                lines.append(line)
    return out


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _significant_digits(rendering: str) -> int:
    """Significant digits of a printed number ("0.0120" -> 3, "5.1e-6" -> 2, "0.01" -> 1)."""
    mant = re.split(r"[eE]|·10|×", rendering)[0].lstrip("-−")
    return len(mant.replace(".", "").lstrip("0"))


def _renderings(value: float) -> set[str]:
    """How an erratum may print ``value``: 2-8 significant digits (whole numbers: any), fixed or
    exponent form (e-6, e-06, ·10⁻⁶, × 10⁻⁶), as is or ×1e3 / ×1e-3 / ×100 / ×1e6 (ms, mm, %, µ), with
    an ASCII or a typographic minus; ties rounded either way (311.25 as 311.2 or 311.3)."""
    out = set()
    for scale, tie in itertools.product((1.0, 1e3, 1e-3, 100.0, 1e6), (1.0, 1.0 + 1e-12, 1.0 - 1e-12)):
        x = value * scale * tie
        here = set()
        for d in range(2, 9):
            mant, _, exp = f"{x:.{d - 1}e}".partition("e")
            n = int(exp)
            sup = str(n).translate(_SUPERSCRIPT)
            here |= {f"{x:.{d}g}", f"{mant}e{n}", f"{mant}e{n:+03d}".replace("+", ""), f"{mant}E{n}",
                     f"{mant}·10{sup}", f"{mant} × 10{sup}", f"{mant}×10{sup}"}
        for d in range(1, 9):
            here |= {f"{x:.{d}f}", f"{x:.{d}f}".rstrip("0").rstrip(".")}
        if len(f"{abs(x):.0f}") == len(str(int(abs(x)))):      # "97" for 97.2, not "10" for 9.7
            here.add(f"{x:.0f}")
        # "3 A" states 3 (a whole number as is); otherwise two significant digits at least:
        # "0.01" does not state 0.0097, nor "0.01" 12 ms
        exact1 = math.isclose(float(f"{x:.1g}"), x, rel_tol=1e-9)        # 0.03 is one digit
        need = 1 if (scale == 1.0 and float(value).is_integer()) or exact1 else 2
        out |= {r for r in here if _significant_digits(r) >= need}
    return out | {r.replace("-", "−") for r in out}


#: how an erratum says in words that a quantity has no finite value ("never settles", "not within
#: 0.01 rad after 30 s", "does not converge", "neither converges")
_NO_VALUE_WORDS = re.compile(r"\bnever\b|\bNaN\b|\bnot within\b|\bnot reachable\b|\bundefined\b"
                             r"|\b(?:does not|neither) (?:settles?|completes?|reach(?:es)?|converges?|finish(?:es)?)\b",
                             re.IGNORECASE)


def erratum_states_value(section: str, value) -> bool:
    """Whether the erratum's text prints mjarm's ``value`` (:func:`_renderings`; a whole number of the
    text, and a positive value not preceded by a minus).  A non-finite value is "never happens" (a joint
    that never settles, E000-V01), which the erratum must say in words (:data:`_NO_VALUE_WORDS`); flags
    (0, 1) and non-numbers (None, lists) are not checked."""
    if not isinstance(value, (int, float)) or isinstance(value, bool) or value in (0.0, 1.0):
        return True
    if not math.isfinite(value):
        return _NO_VALUE_WORDS.search(section) is not None
    text = section.replace("\u2009", "").replace("\u202f", "")
    alternatives = "|".join(re.escape(r) for r in sorted(_renderings(float(value)), key=len, reverse=True))
    before = r"(?<![\d.])" if value < 0 else r"(?<![\d.\-−])"
    # whole numbers of the text: "0.215" does not state 0.21, nor "13" 3, nor "3.5" 3
    return re.search(rf"{before}(?:{alternatives})(?![\d]|\.\d)", text) is not None


def _relocate(path: str, out_dir: Path, system: str, t_start: float, problems: list, what: str) -> str:
    """Path of a produced file relative to ``out_dir`` (copying it in when it was written elsewhere)."""
    p = Path(path)
    if not p.is_absolute():
        p = Path.cwd() / p
    p = p.resolve()
    if not p.is_file():
        problems.append(f"{what}: file {path} does not exist")
        try:
            return p.relative_to(out_dir).as_posix()
        except ValueError:
            return path
    if p.stat().st_mtime < t_start - 2.0:
        problems.append(f"{what}: file {path} was not written by this run (older than the run)")
    try:
        return p.relative_to(out_dir).as_posix()
    except ValueError:
        dest = out_dir / system / "external" / p.name
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(p, dest)
        return dest.relative_to(out_dir).as_posix()


def _to_videos(rel: str, out_dir: Path, system: str) -> str:
    """Move a relocated render (mp4 or its poster) into ``out_dir/videos/`` as ``<system>_<name>``."""
    src = out_dir / rel
    if not src.is_file() or Path(rel).parts[:1] == ("videos",):
        return rel
    name = src.name.replace(".poster.png", ".png")          # videos/<system>_<name>.{mp4,png}
    name = name if name.startswith(f"{system}_") else f"{system}_{name}"
    dest = out_dir / "videos" / name
    dest.parent.mkdir(parents=True, exist_ok=True)
    shutil.move(str(src), dest)
    return dest.relative_to(out_dir).as_posix()


def build_document(exps, runs: dict, out_dir: Path, *, t_start: float, total_s: float, quick: bool,
                   jobs: int, only: str | None, video: bool, import_errors: dict, errata: list) -> dict:
    """Assemble the ``results.json`` document from the worker payloads (deterministic order)."""
    errata_ids = {eid for doc in errata for eid in doc["ids"]}
    sections = errata_sections(errata)
    unstated: list[str] = []
    entries, experiments, crashed, problems = [], [], [], []
    counts = {s: 0 for s in STATUSES}
    seen = {}
    dangling: dict[str, list] = defaultdict(list)
    for e in sorted(exps, key=lambda e: e.id):
        run = runs[e.id]
        rec = {"experiment": e.id, "system": e.system, "title": e.title, "reproduces": e.reproduces,
               "source": e.source, "quick": e.quick, "ok": run["ok"], "runtime_s": run["runtime_s"]}
        if not run["ok"]:
            rec.update(error=run["error"], traceback=run["traceback"], log=run["log"])
            crashed.append({"experiment": e.id, "error": run["error"]})
            experiments.append(rec)
            continue
        res = run["result"]
        for c in res["comparisons"]:
            entry = {k: c.get(k) for k in ENTRY_KEYS}
            entries.append(entry)
            st = entry["status"]
            counts[st] = counts.get(st, 0) + 1
            if st not in STATUSES:
                problems.append(f"{entry['id']}: unknown status {st!r} (allowed: {', '.join(STATUSES)})")
            if st == "explained" and entry["errata"] not in errata_ids:
                dangling[entry["errata"]].append(entry["id"])
            elif st == "explained" and not erratum_states_value(sections.get(entry["errata"], ""), entry["value"]):
                unstated.append(f"{entry['errata']} explains {entry['id']} but does not state mjarm's value "
                                f"{entry['value']:.4g} {entry['unit'] or ''}: the erratum is stale or incomplete")
            if entry["id"] in seen:
                problems.append(f"comparison id {entry['id']} produced by both {seen[entry['id']]} and {e.id}")
            seen[entry["id"]] = e.id
        figures = [{"path": _relocate(f["path"], out_dir, e.system, t_start, problems, f"{e.id} figure"),
                    "caption": f.get("caption", "")} for f in res["figures"]]
        videos = []
        for v in res["videos"]:
            vv = dict(v)
            vv["path"] = _to_videos(_relocate(v["path"], out_dir, e.system, t_start, problems, f"{e.id} video"),
                                    out_dir, e.system)
            if v.get("poster"):
                vv["poster"] = _to_videos(_relocate(v["poster"], out_dir, e.system, t_start, problems,
                                                    f"{e.id} poster"), out_dir, e.system)
            else:
                problems.append(f"{e.id} video {v['path']}: no poster PNG")
            videos.append(vv)
        rec.update(comparisons=[c["id"] for c in res["comparisons"]], figures=figures, videos=videos,
                   crossval=res["crossval"], metrics=res["metrics"], notes=res["notes"], miss=run["miss"],
                   log=run["log"])
        experiments.append(rec)
    problems.extend(unstated)
    for eid, cids in sorted(dangling.items(), key=lambda kv: str(kv[0])):
        problems.append(f"errata {eid!r}, cited as the explanation of {len(cids)} quantit"
                        f"{'y' if len(cids) == 1 else 'ies'} ({', '.join(cids)}), is defined by no "
                        "'## <ID>: title' heading in docs/errata/*.md")
    for mod, tb in sorted(import_errors.items()):
        crashed.append({"experiment": mod, "error": "system module failed to import: "
                        + tb.strip().splitlines()[-1]})
    if quick and not only:
        have = {e.system for e in exps}
        for sysname in sorted({e.system for e in registry.EXPERIMENTS.values()} - have):
            problems.append(f"system {sysname} has no quick experiment: --quick does not cover it")
    crossval = crossval_summary(experiments)
    for sysname, checks in crossval.items():
        for name, cv in checks.items():
            if cv.get("non_finite"):
                problems.append(f"cross-validation {sysname}/{name} ({cv['experiment']}): the error is not finite")
            elif cv["within"] is False:
                problems.append(f"cross-validation {sysname}/{name} ({cv['experiment']}): error {cv['max_error']:.3g} "
                                f"above its tolerance {cv['tolerance']:.3g} {cv['unit']}")
    summary = {
        "counts": counts, "total": len(entries), "experiments_run": len(exps), "crashed": crashed,
        "runtime_s": {e.id: runs[e.id]["runtime_s"] for e in sorted(exps, key=lambda e: e.id)},
        "total_time_s": total_s, "quick": quick, "jobs": jobs, "only": only, "video": video,
        "date": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "versions": versions(), "problems": problems,
        "errata_files": [doc["file"] for doc in errata],
    }
    return {"schema": SCHEMA, "summary": summary, "results": entries, "experiments": experiments,
            "import_errors": import_errors, "crossval": crossval}


def crossval_summary(experiments: list[dict]) -> dict:
    """Largest MuJoCo-vs-analytic error per system and check: ``{system: {name: {...}}}``.

    A check whose error is not a finite number (NaN/inf in the experiment, ``None`` once written as
    JSON) is the worst possible result: it is kept over every finite one and marked ``within: False``
    with ``non_finite: True``, so a cross-validation that turned non-finite cannot hide behind a
    finite run of the same check."""
    out: dict[str, dict] = defaultdict(dict)

    def finite(x) -> bool:
        return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)

    for rec in experiments:
        for name, cv in (rec.get("crossval") or {}).items():
            cv = cv if isinstance(cv, dict) else {"max_error": cv}
            err = cv.get("max_error")
            cur = out[rec["system"]].get(name)
            worse = (cur is None or (not finite(err) and not cur.get("non_finite"))
                     or (finite(err) and finite(cur["max_error"]) and err > cur["max_error"]))
            if worse:
                tol = cv.get("tolerance")
                entry = {"max_error": None, "tolerance": tol, "unit": cv.get("unit", ""), "within": False,
                         "experiment": rec["experiment"], "non_finite": True}
                if finite(err):
                    entry.update(max_error=err, within=(err <= tol) if finite(tol) else None)
                    del entry["non_finite"]
                out[rec["system"]][name] = entry
    return {k: dict(sorted(v.items())) for k, v in sorted(out.items())}


# --------------------------------------------------------------------------------------------------
# rendering: a small markdown -> HTML converter (the ``markdown`` package is not a dependency)
# --------------------------------------------------------------------------------------------------

def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "section"


def _inline(text: str) -> str:
    """Inline markdown: `code`, **bold**, *italic* / _italic_, [text](url), <autolinks>."""
    parts = re.split(r"(`[^`]+`)", text)
    out = []
    for part in parts:
        if part.startswith("`") and part.endswith("`") and len(part) > 1:
            out.append(f"<code>{html.escape(part[1:-1])}</code>")
            continue
        s = html.escape(part, quote=False)
        s = re.sub(r"\[([^\]]+)\]\(([^)\s]+)\)",
                   lambda m: f'<a href="{html.escape(m.group(2))}">{m.group(1)}</a>', s)
        s = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", s)
        s = re.sub(r"(?<![\w*])\*(?!\s)(.+?)(?<!\s)\*(?![\w*])", r"<em>\1</em>", s)
        s = re.sub(r"(?<![\w])_(?!\s)(.+?)(?<!\s)_(?![\w])", r"<em>\1</em>", s)
        out.append(s)
    return "".join(out)


def md_to_html(text: str, *, heading_shift: int = 0, anchor=None, id_prefix: str = "") -> str:
    """Convert the markdown the errata files use to HTML.

    Handles ATX headings, paragraphs, ``-``/``*``/``1.`` lists (one level of nesting by indent),
    fenced code blocks, block quotes, pipe tables and inline code / emphasis / links.  Text is escaped.

    Args:
        heading_shift: added to every heading level (capped at 6).
        anchor: ``fn(heading text) -> id or None``; None falls back to ``id_prefix + slug``.
    """
    lines = text.splitlines()
    out: list[str] = []
    para: list[str] = []
    i = 0

    def flush():
        if para:
            out.append("<p>" + _inline(" ".join(s.strip() for s in para)) + "</p>")
            para.clear()

    while i < len(lines):
        line = lines[i]
        stripped = line.strip()
        if stripped.startswith("```"):
            flush()
            lang = stripped[3:].strip()
            body = []
            i += 1
            while i < len(lines) and not lines[i].strip().startswith("```"):
                body.append(lines[i])
                i += 1
            cls = f' class="language-{html.escape(lang)}"' if lang else ""
            out.append(f"<pre><code{cls}>" + html.escape("\n".join(body)) + "</code></pre>")
            i += 1
            continue
        m = re.match(r"^(#{1,6})\s+(.*?)\s*#*\s*$", line)
        if m:
            flush()
            level = min(6, len(m.group(1)) + heading_shift)
            title = m.group(2)
            hid = (anchor(title) if anchor else None) or (id_prefix + _slug(title))
            out.append(f'<h{level} id="{html.escape(hid)}">{_inline(title)}</h{level}>')
            i += 1
            continue
        if not stripped:
            flush()
            i += 1
            continue
        if stripped.startswith(">"):
            flush()
            body = []
            while i < len(lines) and lines[i].strip().startswith(">"):
                body.append(lines[i].strip()[1:].lstrip())
                i += 1
            out.append("<blockquote>" + md_to_html("\n".join(body), heading_shift=heading_shift,
                                                   id_prefix=id_prefix) + "</blockquote>")
            continue
        if stripped.startswith("|") and i + 1 < len(lines) and re.match(r"^\s*\|?[\s:|-]+\|[\s:|-]*$", lines[i + 1]):
            flush()

            def cells(row):
                row = row.strip().strip("|")
                return [c.strip() for c in row.split("|")]
            head = cells(line)
            i += 2
            rows = []
            while i < len(lines) and lines[i].strip().startswith("|"):
                rows.append(cells(lines[i]))
                i += 1
            t = ["<table><thead><tr>" + "".join(f"<th>{_inline(c)}</th>" for c in head) + "</tr></thead><tbody>"]
            for r in rows:
                t.append("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>")
            out.append("".join(t) + "</tbody></table>")
            continue
        lm = re.match(r"^(\s*)([-*+]|\d+[.)])\s+(.*)$", line)
        if lm:
            flush()
            ordered = lm.group(2)[0].isdigit()
            base = len(lm.group(1))
            items: list[list[str]] = []
            while i < len(lines):
                cur = lines[i]
                cm = re.match(r"^(\s*)([-*+]|\d+[.)])\s+(.*)$", cur)
                if cm and len(cm.group(1)) <= base + 1:
                    items.append([cm.group(3)])
                elif cur.strip() and (cur.startswith(" ") or cur.startswith("\t")) and items:
                    items[-1].append(cur[base + 2:] if len(cur) > base + 2 else cur.strip())
                else:
                    break
                i += 1
            tag = "ol" if ordered else "ul"
            lis = []
            for it in items:
                first, rest = it[0], it[1:]
                sub = ""
                if rest and re.match(r"^\s*([-*+]|\d+[.)])\s+", rest[0]):
                    sub = md_to_html("\n".join(rest), heading_shift=heading_shift, id_prefix=id_prefix)
                elif rest:
                    first = first + " " + " ".join(r.strip() for r in rest)
                lis.append(f"<li>{_inline(first)}{sub}</li>")
            out.append(f"<{tag}>" + "".join(lis) + f"</{tag}>")
            continue
        para.append(line)
        i += 1
    flush()
    return "\n".join(out)


def _errata_anchor(title: str) -> str | None:
    m = re.match(r"^([A-Za-z0-9][A-Za-z0-9_.\-]*)\s*:", title)
    return m.group(1) if m else None


def fmt_value(c: dict, key: str) -> str:
    """A comparison's value for the tables: its ``<key>_flag`` ("inf": never reached) if not finite."""
    flag = c.get(f"{key}_flag")
    if flag is not None:
        return {"inf": "never (∞)", "-inf": "−∞", "nan": "undefined (nan)"}.get(flag, flag)
    return fmt(c.get(key))


def fmt(v) -> str:
    """A value for the tables: 4 significant digits, bands as [lo, hi], None as an em dash."""
    if v is None:
        return "—"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(fmt(x) for x in v) + "]"
    return str(v)


def _source_key(source: str) -> str:
    """The document a source string names: ``"seed 004 (X 1990)"`` and ``"seed 004"`` are one document."""
    m = re.match(r"\s*(seed\s+\d+)", source, re.IGNORECASE)
    return m.group(1).lower().replace("  ", " ") if m else source.strip()


def _groups(doc: dict):
    """Experiments grouped by source document, then by study (system), in a stable order.

    Returns ``[(source heading, [(system, [experiment records])])]``; the heading is the longest of the
    source strings the document's experiments give (the most complete citation).
    """
    by_source: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    names: dict[str, set] = defaultdict(set)
    for rec in doc["experiments"]:
        key = _source_key(rec["source"])
        by_source[key][rec["system"]].append(rec)
        names[key].add(rec["source"])
    heading = {k: max(sorted(v), key=len) for k, v in names.items()}
    return [(heading[k], [(s, by_source[k][s]) for s in sorted(by_source[k])]) for k in sorted(by_source)]


def _entries_by_id(doc: dict) -> dict:
    return {e["id"]: e for e in doc["results"]}


def _system_title(name: str) -> str:
    s = registry.SYSTEMS.get(name)
    return f"{s.title} ({name})" if s else name


def _miss_lines(rec: dict, entries: dict) -> list[tuple[dict, dict]]:
    return [(entries[cid], rec["miss"].get(cid, {})) for cid in rec.get("comparisons", [])
            if entries[cid]["status"] != "match"]


# --------------------------------------------------------------------------------------------------
# report.md
# --------------------------------------------------------------------------------------------------

def _md_cell(s: str) -> str:
    return str(s).replace("|", "\\|").replace("\n", " ")


def write_markdown(doc: dict, out_dir: Path, errata: list) -> Path:
    """Write ``out_dir/report.md`` (images linked relatively)."""
    s = doc["summary"]
    entries = _entries_by_id(doc)
    L = ["# mjarm reproduction report", ""]
    L.append(f"{s['date']} · {'quick' if s['quick'] else 'full'} run · {s['experiments_run']} experiments · "
             f"{s['total']} compared quantities · total time {s['total_time_s']:.1f} s · jobs {s['jobs']}"
             + (f" · only `{s['only']}`" if s["only"] else ""))
    L.append("")
    L.append("**" + " · ".join(f"{k}: {v}" for k, v in s["counts"].items()) + f" · crashed: {len(s['crashed'])}**")
    L.append("")
    if s["crashed"]:
        L += ["## Crashed", ""] + [f"- `{c['experiment']}`: {c['error']}" for c in s["crashed"]] + [""]
    if s["problems"]:
        L += ["## Problems found while assembling the report", ""] + [f"- {p}" for p in s["problems"]] + [""]
    for src, studies in _groups(doc):
        L += [f"## {src}", ""]
        for sysname, recs in studies:
            L += [f"### {_system_title(sysname)}", ""]
            for rec in recs:
                L += [f"#### {rec['title']} (`{rec['experiment']}`)", "",
                      f"Reproduces: {rec['reproduces']} · run time {fmt(rec['runtime_s'])} s", ""]
                if not rec["ok"]:
                    L += [f"**Crashed**: {rec['error']}", "", "```", rec["traceback"].rstrip(), "```", ""]
                    continue
                for f in rec["figures"]:
                    L += [f"![{_md_cell(f['caption'])}]({f['path']})", "", f"*{f['caption']}*", ""]
                for v in rec["videos"]:
                    poster = f"[![{_md_cell(v.get('caption', ''))}]({v['poster']})]({v['path']})" if v.get("poster") \
                        else f"[video]({v['path']})"
                    L += [poster, "", f"*Video: {v.get('caption', '')}* ([mp4]({v['path']}))", ""]
                if rec["comparisons"]:
                    L += ["| quantity | source value | mjarm (as-run params) | mjarm (text params) | tolerance "
                          "| status | note |", "|---|---|---|---|---|---|---|"]
                    for cid in rec["comparisons"]:
                        c = entries[cid]
                        st = c["status"] + (f" ([{c['errata']}](#{c['errata']}))" if c["errata"] else "")
                        L.append("| " + " | ".join(_md_cell(x) for x in (
                            f"{c['quantity']} [{c['unit']}] — {c['figure_or_table']} (`{c['id']}`)",
                            fmt(c["source_value"]), fmt_value(c, "value"), fmt_value(c, "value_text_params"),
                            c["tolerance"], st, c["note"])) + " |")
                    L.append("")
                misses = _miss_lines(rec, entries)
                if misses:
                    L += ["Out of tolerance:", ""]
                    for c, m in misses:
                        L.append(f"- **{c['status']}** `{c['id']}`: {c['quantity']} ({c['figure_or_table']}): "
                                 f"source {fmt(c['source_value'])} {c['unit']} vs mjarm {fmt(c['value'])} "
                                 f"(as-run params), missed by {m.get('value', '?')}"
                                 + (f"; text params {fmt(c['value_text_params'])}, missed by "
                                    f"{m['value_text_params']}" if m.get("value_text_params") else "")
                                 + f"; tolerance {c['tolerance']}"
                                 + (f"; see errata [{c['errata']}](#{c['errata']})" if c["errata"] else ""))
                    L.append("")
                for n in rec.get("notes", []):
                    L += [f"> {n}", ""]
    L += ["## Cross-validation (largest MuJoCo-vs-analytic error per system)", ""]
    if doc["crossval"]:
        L += ["| system | check | max error | tolerance | unit | within | experiment |",
              "|---|---|---|---|---|---|---|"]
        for sysname, checks in doc["crossval"].items():
            for name, cv in checks.items():
                L.append(f"| {sysname} | {name} | {'non-finite' if cv.get('non_finite') else fmt(cv['max_error'])} | {fmt(cv['tolerance'])} | {cv['unit']} "
                         f"| {fmt(cv['within'])} | `{cv['experiment']}` |")
    else:
        L.append("No experiment reported a cross-validation.")
    L += ["", "## Errata", ""]
    if errata:
        for d in errata:
            L += [f"### {d['file']}", ""]
            for line in d["text"].splitlines():
                m = _ERRATA_HEADING.match(line)
                if m:
                    L.append(f'<a id="{m.group(1)}"></a>')
                L.append(("##" + line) if line.startswith("#") else line)
            L.append("")
    else:
        L.append("No errata files (docs/errata/*.md) found.")
    L += ["", "## Run time per experiment", "", "| experiment | quick | status | run time [s] |", "|---|---|---|---|"]
    for rec in doc["experiments"]:
        L.append(f"| `{rec['experiment']}` | {'yes' if rec['quick'] else 'no'} | {'ok' if rec['ok'] else 'CRASHED'} "
                 f"| {fmt(rec['runtime_s'])} |")
    L += ["", f"Total wall time: {s['total_time_s']:.1f} s with {s['jobs']} worker(s).", "", "## Versions", ""]
    L += [f"- {k}: {v}" for k, v in s["versions"].items()]
    L.append("")
    path = out_dir / "report.md"
    path.write_text("\n".join(L), encoding="utf-8")
    return path


# --------------------------------------------------------------------------------------------------
# index.html
# --------------------------------------------------------------------------------------------------

_CSS = """
body{font:14px/1.45 system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0;color:#222;background:#fff}
main{max-width:1180px;margin:0 auto;padding:1em 2em 4em}
h1{font-size:1.7em;margin-bottom:.2em} h2{border-bottom:2px solid #ddd;padding-bottom:.2em;margin-top:2em}
h3{margin-top:1.6em} h4{margin:1.4em 0 .3em}
table{border-collapse:collapse;margin:.6em 0;font-size:13px;width:100%}
th,td{border:1px solid #ddd;padding:3px 6px;text-align:left;vertical-align:top}
th{background:#f4f4f4} td.num{font-variant-numeric:tabular-nums;white-space:nowrap}
.st{font-weight:600;white-space:nowrap;padding:1px 6px;border-radius:3px}
.st-match{background:#dff3df;color:#185c18} .st-explained{background:#fff1cc;color:#6b4e00}
.st-mismatch{background:#fbdcdc;color:#8a1414} .st-crashed{background:#8a1414;color:#fff}
.st-none{background:#eee;color:#444}
.badges span{margin-right:.6em} .muted{color:#666;font-size:12px}
figure{margin:.8em 0;display:inline-block;max-width:100%;vertical-align:top}
figure img{max-width:100%;border:1px solid #eee} figcaption{font-size:12.5px;color:#444;max-width:760px}
.figs{display:flex;flex-wrap:wrap;gap:1em} .figs figure{flex:1 1 460px;max-width:900px}
video{max-width:100%;border:1px solid #ccc;background:#000}
pre{background:#f7f7f7;padding:.6em;overflow:auto;font-size:12px}
code{background:#f3f3f3;padding:0 3px;border-radius:3px}
.errata{border-left:4px solid #e0c060;padding-left:1em}
nav ul{columns:2} .miss li{margin:.2em 0}
[data-broken]{outline:4px solid red}
"""

_JS = """
(function(){
  function check(){
    var imgs=document.querySelectorAll('img'), broken=0, vids=document.querySelectorAll('video');
    imgs.forEach(function(i){ if(!i.complete||i.naturalWidth===0){ i.setAttribute('data-broken','1'); }
                              if(i.hasAttribute('data-broken')) broken++; });
    var pc=document.getElementById('page-check');
    pc.setAttribute('data-images', imgs.length); pc.setAttribute('data-broken-images', broken);
    pc.setAttribute('data-videos', vids.length); pc.setAttribute('data-state', 'loaded');
  }
  window.addEventListener('load', check);
})();
"""

_ONERR = "this.setAttribute('data-broken','1')"


def _h(s) -> str:
    return html.escape(str(s))


def _status_html(c: dict) -> str:
    st = c["status"]
    inner = f'<span class="st st-{_h(st)}">{_h(st)}</span>'
    if c.get("errata"):
        inner += f' <a href="#{_h(c["errata"])}">{_h(c["errata"])}</a>'
    return inner


def write_html(doc: dict, out_dir: Path, errata: list) -> Path:
    """Write ``out_dir/index.html``: self-contained (inline CSS/JS), images linked relatively."""
    s = doc["summary"]
    entries = _entries_by_id(doc)
    H = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
         '<meta name="viewport" content="width=device-width, initial-scale=1">',
         "<title>mjarm reproduction report</title>", f"<style>{_CSS}</style></head><body><main>",
         "<h1>mjarm reproduction report</h1>",
         f'<p class="muted">{_h(s["date"])} · {"quick" if s["quick"] else "full"} run · '
         f'{s["experiments_run"]} experiments · {s["total"]} compared quantities · total time '
         f'{s["total_time_s"]:.1f} s with {s["jobs"]} worker(s)'
         + (f' · only <code>{_h(s["only"])}</code>' if s["only"] else "") + "</p>"]
    H.append('<p class="badges" id="counts">' + "".join(
        f'<span class="st st-{k}" data-status="{k}" data-count="{v}">{k}: {v}</span>' for k, v in s["counts"].items())
        + f'<span class="st st-crashed" data-status="crashed" data-count="{len(s["crashed"])}">crashed: '
          f'{len(s["crashed"])}</span></p>')
    if s["crashed"]:
        H.append('<h2 id="crashed">Crashed</h2><ul>' + "".join(
            f'<li><code>{_h(c["experiment"])}</code>: {_h(c["error"])}</li>' for c in s["crashed"]) + "</ul>")
    if s["problems"]:
        H.append('<h2 id="problems">Problems found while assembling the report</h2><ul>'
                 + "".join(f"<li>{_h(p)}</li>" for p in s["problems"]) + "</ul>")
    groups = _groups(doc)
    H.append("<nav><h2>Contents</h2><ul>")
    for src, studies in groups:
        for sysname, recs in studies:
            for rec in recs:
                H.append(f'<li><a href="#exp-{_h(rec["experiment"])}">{_h(rec["title"])}</a> '
                         f'<span class="muted">{_h(src)}</span></li>')
    H.append('<li><a href="#crossval">Cross-validation</a></li><li><a href="#errata">Errata</a></li>'
             '<li><a href="#runtimes">Run times</a></li><li><a href="#versions">Versions</a></li></ul></nav>')
    for src, studies in groups:
        H.append(f'<h2 id="src-{_slug(src)}">{_h(src)}</h2>')
        for sysname, recs in studies:
            H.append(f'<h3 id="sys-{_h(sysname)}">{_h(_system_title(sysname))}</h3>')
            for rec in recs:
                H.append(f'<section class="experiment" id="exp-{_h(rec["experiment"])}">'
                         f'<h4>{_h(rec["title"])} <code>{_h(rec["experiment"])}</code></h4>'
                         f'<p class="muted">Reproduces: {_h(rec["reproduces"])} · run time '
                         f'{fmt(rec["runtime_s"])} s</p>')
                if not rec["ok"]:
                    H.append(f'<p><span class="st st-crashed">crashed</span> {_h(rec["error"])}</p>'
                             f'<pre>{_h(rec["traceback"])}</pre></section>')
                    continue
                if rec["figures"]:
                    H.append('<div class="figs">')
                    for f in rec["figures"]:
                        H.append(f'<figure><a href="{_h(f["path"])}"><img src="{_h(f["path"])}" '
                                 f'alt="{_h(f["caption"])}" loading="eager" onerror="{_ONERR}"></a>'
                                 f'<figcaption>{_h(f["caption"])}</figcaption></figure>')
                    H.append("</div>")
                for v in rec["videos"]:
                    poster = v.get("poster")
                    H.append('<div class="figs">')
                    if poster:
                        H.append(f'<figure><img src="{_h(poster)}" alt="poster: {_h(v.get("caption", ""))}" '
                                 f'onerror="{_ONERR}"><figcaption>Poster frame. {_h(v.get("caption", ""))}'
                                 "</figcaption></figure>")
                    H.append('<figure><video controls preload="metadata" width="640"'
                             + (f' poster="{_h(poster)}"' if poster else "")
                             + ' onloadedmetadata="this.setAttribute(\'data-loaded\', this.videoWidth+\'x\'+'
                               'this.videoHeight)">'
                             f'<source src="{_h(v["path"])}" type="video/mp4" '
                             "onerror=\"this.parentNode.setAttribute('data-broken','1')\"></video>"
                             f'<figcaption>{_h(v.get("caption", ""))} (<a href="{_h(v["path"])}">mp4</a>)'
                             "</figcaption></figure></div>")
                if rec["comparisons"]:
                    H.append("<table class=\"cmp\"><thead><tr><th>quantity</th><th>source value</th>"
                             "<th>mjarm (as-run params)</th><th>mjarm (text params)</th><th>tolerance</th>"
                             "<th>status</th><th>note</th></tr></thead><tbody>")
                    for cid in rec["comparisons"]:
                        c = entries[cid]
                        H.append(f'<tr id="q-{_h(cid)}" data-status="{_h(c["status"])}">'
                                 f'<td>{_h(c["quantity"])} [{_h(c["unit"])}]<br><span class="muted">'
                                 f'{_h(c["figure_or_table"])} · <code>{_h(cid)}</code></span></td>'
                                 f'<td class="num">{_h(fmt(c["source_value"]))}</td>'
                                 f'<td class="num">{_h(fmt_value(c, "value"))}</td>'
                                 f'<td class="num">{_h(fmt_value(c, "value_text_params"))}</td>'
                                 f'<td>{_h(c["tolerance"])}</td><td>{_status_html(c)}</td>'
                                 f'<td>{_h(c["note"])}</td></tr>')
                    H.append("</tbody></table>")
                misses = _miss_lines(rec, entries)
                if misses:
                    H.append('<p><strong>Out of tolerance</strong>:</p><ul class="miss">')
                    for c, m in misses:
                        txt = (f'{_h(c["quantity"])} ({_h(c["figure_or_table"])}): source '
                               f'{_h(fmt(c["source_value"]))} {_h(c["unit"])} vs mjarm {_h(fmt_value(c, "value"))} '
                               f'(as-run params), missed by <strong>{_h(m.get("value", "?"))}</strong>')
                        if m.get("value_text_params"):
                            txt += (f'; text params {_h(fmt_value(c, "value_text_params"))}, missed by '
                                    f'{_h(m["value_text_params"])}')
                        txt += f'; tolerance {_h(c["tolerance"])}'
                        if c.get("errata"):
                            txt += f'; see errata <a href="#{_h(c["errata"])}">{_h(c["errata"])}</a>'
                        H.append(f'<li data-miss="{_h(c["id"])}">{_status_html(c)} <code>{_h(c["id"])}</code>: '
                                 f"{txt}</li>")
                    H.append("</ul>")
                for n in rec.get("notes", []):
                    H.append(f'<p class="muted">{_h(n)}</p>')
                H.append("</section>")
    H.append('<h2 id="crossval">Cross-validation (largest MuJoCo-vs-analytic error per system)</h2>')
    if doc["crossval"]:
        H.append("<table><thead><tr><th>system</th><th>check</th><th>max error</th><th>tolerance</th><th>unit</th>"
                 "<th>within</th><th>experiment</th></tr></thead><tbody>")
        for sysname, checks in doc["crossval"].items():
            for name, cv in checks.items():
                st = {True: "match", False: "mismatch", None: "none"}[cv["within"]]
                H.append(f"<tr><td>{_h(sysname)}</td><td>{_h(name)}</td><td class=\"num\">{_h('non-finite' if cv.get('non_finite') else fmt(cv['max_error']))}"
                         f"</td><td class=\"num\">{_h(fmt(cv['tolerance']))}</td><td>{_h(cv['unit'])}</td>"
                         f'<td><span class="st st-{st}">{_h(fmt(cv["within"]))}</span></td>'
                         f"<td><code>{_h(cv['experiment'])}</code></td></tr>")
        H.append("</tbody></table>")
    else:
        H.append("<p>No experiment reported a cross-validation.</p>")
    H.append('<h2 id="errata">Errata</h2>')
    if errata:
        for d in errata:
            H.append(f'<div class="errata"><p class="muted">docs/errata/{_h(d["file"])}</p>'
                     + md_to_html(d["text"], heading_shift=2, anchor=_errata_anchor,
                                  id_prefix=f"errata-{_slug(d['file'])}-") + "</div>")
    else:
        H.append("<p>No errata files (docs/errata/*.md) found.</p>")
    H.append('<h2 id="runtimes">Run time per experiment</h2><table><thead><tr><th>experiment</th><th>quick</th>'
             "<th>status</th><th>run time [s]</th></tr></thead><tbody>")
    for rec in doc["experiments"]:
        ok = '<span class="st st-match">ok</span>' if rec["ok"] else '<span class="st st-crashed">crashed</span>'
        H.append(f'<tr><td><a href="#exp-{_h(rec["experiment"])}"><code>{_h(rec["experiment"])}</code></a></td>'
                 f'<td>{"yes" if rec["quick"] else "no"}</td><td>{ok}</td>'
                 f'<td class="num">{_h(fmt(rec["runtime_s"]))}</td></tr>')
    H.append(f"</tbody></table><p>Total wall time: {s['total_time_s']:.1f} s with {s['jobs']} worker(s).</p>")
    H.append('<h2 id="versions">Versions</h2><table><tbody>' + "".join(
        f"<tr><th>{_h(k)}</th><td>{_h(v)}</td></tr>" for k, v in s["versions"].items()) + "</tbody></table>")
    H.append('<div id="page-check" data-state="pending" hidden></div>')
    H.append(f"<script>{_JS}</script></main></body></html>")
    path = out_dir / "index.html"
    path.write_text("\n".join(H), encoding="utf-8")
    return path


# --------------------------------------------------------------------------------------------------
# the page in a real browser
# --------------------------------------------------------------------------------------------------

@dataclasses.dataclass
class PageCheck:
    """What headless Chromium saw on a report page."""

    ok: bool
    images: int = 0
    broken: list = dataclasses.field(default_factory=list)       # img/video sources that failed to load
    missing: list = dataclasses.field(default_factory=list)      # local src/href/poster with no file
    dangling: list = dataclasses.field(default_factory=list)     # in-page links (#id) to no element
    videos: int = 0
    videos_loaded: int = 0
    state: str = ""                                               # "loaded" once the page's JS ran
    screenshot: str | None = None
    dom: str = ""
    error: str | None = None

    def as_json(self) -> dict:
        d = dataclasses.asdict(self)
        d.pop("dom")
        return d


def find_chromium() -> str | None:
    """Path of a Chromium binary (``$MJARM_CHROMIUM`` overrides)."""
    env = os.environ.get("MJARM_CHROMIUM")
    if env:
        return env
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        p = shutil.which(name)
        if p:
            return p
    return None


CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--hide-scrollbars", "--mute-audio")


def _collect(dom: str):
    from html.parser import HTMLParser

    class P(HTMLParser):
        def __init__(self):
            super().__init__()
            self.refs, self.broken, self.check, self.videos = [], [], {}, []
            self.images, self.ids = 0, set()

        def handle_starttag(self, tag, attrs):
            a = dict(attrs)
            if a.get("id"):
                self.ids.add(a["id"])
            for k in ("src", "href", "poster"):
                if a.get(k):
                    self.refs.append(a[k])
            if tag == "img":
                self.images += 1
            if "data-broken" in a:
                self.broken.append(a.get("src") or tag + ":" + (a.get("poster") or ""))
            if tag == "video":
                self.videos.append(a)
            if a.get("id") == "page-check":
                self.check = a

    p = P()
    p.feed(dom)
    return p


def check_page(index_html: str | Path, *, screenshot: str | Path | None = None, chromium: str | None = None,
               timeout_s: float = 90.0, window: tuple[int, int] = (1280, 2400)) -> PageCheck:
    """Open ``index_html`` in headless Chromium; report broken images/videos and missing local files.

    The page's own JS marks every ``<img>`` that failed to load (``onerror``, or not decoded at the
    ``load`` event) and every ``<video>`` whose source failed with ``data-broken``; this function dumps
    the DOM after the page settled (``--virtual-time-budget``), parses it, and also checks that every
    relative ``src``/``href``/``poster`` names an existing file.  ``screenshot`` saves a PNG of the page.
    """
    index_html = Path(index_html).resolve()
    exe = chromium or find_chromium()
    if exe is None:
        return PageCheck(ok=False, error="no Chromium found (install Debian's `chromium` or set MJARM_CHROMIUM)")
    url = index_html.as_uri()
    with tempfile.TemporaryDirectory(prefix="mjarm-chromium-") as prof:
        base = [exe, *CHROMIUM_FLAGS, f"--user-data-dir={prof}", "--virtual-time-budget=10000"]
        try:
            r = subprocess.run([*base, "--dump-dom", url], capture_output=True, text=True, timeout=timeout_s)
        except (OSError, subprocess.TimeoutExpired) as exc:
            return PageCheck(ok=False, error=f"chromium --dump-dom failed: {exc}")
        dom = r.stdout
        shot = None
        if screenshot is not None:
            shot = Path(screenshot).resolve()
            shot.parent.mkdir(parents=True, exist_ok=True)
            try:
                subprocess.run([*base, f"--window-size={window[0]},{window[1]}", f"--screenshot={shot}", url],
                               capture_output=True, text=True, timeout=timeout_s)
            except (OSError, subprocess.TimeoutExpired):
                pass
            shot = str(shot) if shot.is_file() else None
    if r.returncode != 0 or "<html" not in dom.lower():
        return PageCheck(ok=False, dom=dom, error=f"chromium exit {r.returncode}: {r.stderr.strip()[-500:]}")
    p = _collect(dom)
    missing = []
    dangling = sorted({ref[1:] for ref in p.refs if ref.startswith("#") and ref[1:] not in p.ids})
    for ref in p.refs:
        if re.match(r"^[a-zA-Z][a-zA-Z0-9+.-]*:", ref) or ref.startswith("#"):
            continue
        target = index_html.parent / ref.split("#")[0].split("?")[0]
        if not target.is_file():
            missing.append(ref)
    loaded = sum(1 for v in p.videos if v.get("data-loaded"))
    state = p.check.get("data-state", "")
    ok = not p.broken and not missing and not dangling and state == "loaded" and loaded == len(p.videos)
    err = None
    if state != "loaded":
        err = "the page's check script did not run (no #page-check[data-state=loaded])"
    elif loaded != len(p.videos):
        err = f"{len(p.videos) - loaded} of {len(p.videos)} videos did not load their metadata"
    return PageCheck(ok=ok, images=p.images, broken=p.broken, missing=sorted(set(missing)), dangling=dangling,
                     videos=len(p.videos),
                     videos_loaded=loaded, state=state, screenshot=shot, dom=dom, error=err)


# --------------------------------------------------------------------------------------------------
# the API and the CLI
# --------------------------------------------------------------------------------------------------

#: the report's own top-level files, replaced by every run (the experiments write into per-system folders)
REPORT_FILES = ("results.json", "report.md", "index.html", "screenshot.png")


def _check_report_folder(out_dir: Path) -> None:
    """Refuse a folder whose report-named files are not an earlier report's: ``--out .`` in a project
    with its own ``report.md`` would otherwise delete it.  An earlier report is recognised by its
    ``results.json`` (schema ``mjarm-results/...``)."""
    present = [n for n in REPORT_FILES if (out_dir / n).exists()]
    if not present:
        return
    try:
        schema = json.loads((out_dir / "results.json").read_text()).get("schema", "")
    except (OSError, ValueError, AttributeError):
        schema = ""
    if not str(schema).startswith("mjarm-results/"):
        raise ParameterError("out_dir", str(out_dir), f"a new folder, or one holding an earlier mjarm report (this one "
                             f"holds {', '.join(present)} without an mjarm results.json; the report would replace them)")


def reproduce(out_dir: str | Path = "report", *, quick: bool = False, only: str | None = None,
              jobs: int | None = None, video: bool = True, progress: bool = True,
              browser: bool | None = None) -> dict:
    """Run the selected experiments and write the report into ``out_dir``.

    Args:
        out_dir: report directory (created); figures go to ``out_dir/<system>/``.
        quick: only experiments registered with ``quick=True``.
        only: comma-separated fnmatch patterns on experiment ids.
        jobs: worker processes (default ``os.cpu_count()``); results do not depend on it.
        video: passed to each experiment as ``ExperimentContext(video=...)``.
        progress: show the tqdm bar on stderr.
        browser: check the page in headless Chromium and save ``out_dir/screenshot.png``; None (default)
            does so when Chromium is installed and ``MJARM_NO_BROWSER`` is not ``1``.
    Returns:
        The ``results.json`` document (``doc["summary"]["crashed"]`` lists crashed experiments).
    Raises:
        ParameterError: ``jobs`` not a whole number >= 1; ``quick`` / ``video`` / ``progress`` not a bool;
            the selection is empty, or one of the ``only`` patterns matches no experiment; ``out_dir``
            empty, a file, or not writable; ``$MJARM_ERRATA`` set to a path that is no folder.
    """
    from .errors import check_count
    t0 = time.perf_counter()
    t_start = time.time()
    jobs = (os.cpu_count() or 1) if jobs is None else check_count("jobs", jobs, lo=1, what="worker processes")
    for name, flag in (("quick", quick), ("video", video), ("progress", progress)):
        if not isinstance(flag, bool):
            raise ParameterError(name, flag, "True or False")
    if browser is not None and not isinstance(browser, bool):
        raise ParameterError("browser", browser, "None (when Chromium is installed), True or False")
    if not isinstance(out_dir, (str, os.PathLike)) or not str(out_dir).strip():
        raise ParameterError("out_dir", out_dir, "a non-empty directory path (an empty one is the current directory)")
    pats = None if only is None else _patterns(only)
    errata = load_errata()      # first: a bad $MJARM_ERRATA is refused before anything is run or deleted
    import_errors = load_systems()
    exps = select(registry.EXPERIMENTS.values(), quick=quick, only=only)
    if not import_errors:       # (a pattern for a system that failed to import: that crash is reported)
        pool = select(registry.EXPERIMENTS.values(), quick=quick)
        have = ", ".join(sorted(e.id for e in pool)) or "none registered"
        allowed = (f"a selection matching at least one {'quick ' if quick else ''}experiment id "
                   f"({'quick' if quick else 'registered'}: {have})")
        if not exps:
            raise ParameterError("only" if only else "quick", only if only else quick, allowed)
        for pat in pats or ():  # one pattern matching nothing is a typo, not silently nothing
            if not any(fnmatch.fnmatchcase(e.id, pat) for e in pool):
                raise ParameterError("only", pat, "patterns each matching at least one "
                                     + allowed.removeprefix("a selection matching at least one "))
    check_writable_dir("out_dir", str(out_dir), "the report")
    out_dir = Path(out_dir).resolve()
    _check_report_folder(out_dir)
    for name in REPORT_FILES:
        with contextlib.suppress(FileNotFoundError):
            (out_dir / name).unlink()
    runs = _run_pool(exps, out_dir, quick=quick, video=video, jobs=jobs, progress=progress) if exps else {}
    total = time.perf_counter() - t0
    doc = build_document(exps, runs, out_dir, t_start=t_start, total_s=total, quick=quick, jobs=jobs,
                         only=only, video=video, import_errors=import_errors, errata=errata)
    write_markdown(doc, out_dir, errata)
    write_html(doc, out_dir, errata)
    _write_json(doc, out_dir)
    if browser is None:
        browser = os.environ.get("MJARM_NO_BROWSER") != "1" and find_chromium() is not None
    if browser:
        pc = check_page(out_dir / "index.html", screenshot=out_dir / "screenshot.png")
        doc["summary"]["page_check"] = pc.as_json()
        _write_json(doc, out_dir)
    return doc


def _write_json(doc: dict, out_dir: Path) -> Path:
    from .results import jsonable
    path = out_dir / "results.json"
    path.write_text(json.dumps(jsonable(doc), indent=1, allow_nan=False) + "\n", encoding="utf-8")
    return path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``mjarm reproduce``."""
    parser.add_argument("--out", default="report", metavar="DIR", help="report directory (default: report/)")
    parser.add_argument("--quick", action="store_true",
                        help="only the experiments registered quick=True: a representative subset, one to three per "
                             "system (mjarm reproduce --quick lists none of the long studies)")
    parser.add_argument("--only", default=None, metavar="PATTERN",
                        help="comma-separated fnmatch patterns on experiment ids, e.g. 'rectangular.*'")
    parser.add_argument("--jobs", type=whole_number, default=os.cpu_count() or 1, metavar="N",
                        help="parallel worker processes (default: number of cores); results do not depend on it")
    parser.add_argument("--no-video", dest="video", action="store_false", help="skip the video renders")


def main(args: argparse.Namespace) -> int:
    """Run ``mjarm reproduce``; 0 when it ran (mismatches included), 1 when an experiment crashed or
    the page check found a broken image, a missing file or a link to no anchor (a missing Chromium is
    only reported)."""
    t0 = time.perf_counter()
    try:
        doc = reproduce(args.out, quick=args.quick, only=args.only, jobs=args.jobs, video=args.video)
    except ParameterError as exc:
        option = {"only": "--only", "jobs": "--jobs", "quick": "--quick", "out_dir": "--out"}.get(exc.name)
        if option is not None:          # the option's name, as the user typed it
            exc = ParameterError(option, exc.value, exc.allowed)
        print(f"mjarm reproduce: {exc}", file=sys.stderr)
        return 2
    s = doc["summary"]
    out = Path(args.out)
    counts = ", ".join(f"{v} {k}" for k, v in s["counts"].items())
    print(f"{s['experiments_run']} experiments, {s['total']} quantities: {counts}; "
          f"report in {out / 'index.html'} and {out / 'report.md'}, data in {out / 'results.json'}")
    pc = s.get("page_check")
    if pc is not None:
        print("page check (headless Chromium): " + ("ok" if pc["ok"] else
              f"PROBLEMS: broken {pc['broken']}, missing {pc['missing']}, links to no anchor "
              f"{pc['dangling']} {pc['error'] or ''}")
              + (f"; screenshot {pc['screenshot']}" if pc["screenshot"] else ""))
    for p in s["problems"]:
        print(f"warning: {p}", file=sys.stderr)
    print(f"total time {time.perf_counter() - t0:.1f} s")
    if s["crashed"]:
        for c in s["crashed"]:
            print(f"crashed: {c['experiment']}: {c['error']}", file=sys.stderr)
        return 1
    if pc is not None and (pc["broken"] or pc["missing"] or pc["dangling"]):
        print("mjarm reproduce: the report page is broken (see the page check above)", file=sys.stderr)
        return 1
    return 0
