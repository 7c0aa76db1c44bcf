"""mjarm.sweep: designs, resume, engine equivalence, failure recording, the CLI's bad input.

The sweeps here are small (a few runs of a 10-20 ms move, a coarse critical-load bisection) so that
the engines' bookkeeping, not the physics, is what is tested; the physics of a batched run is
tested for exact equality with the plain loop in test_sweep_batch.py.
"""
from __future__ import annotations

import argparse
import json
import os

import numpy as np
import pandas as pd
import pytest

from mjarm import sweep as S
from mjarm.errors import ParameterError

FAST = {"duration": 0.05, "cl_duration": 0.05, "cl_tol": 0.5}


def _mc(n=6, seed=3):
    return S.Design("monte_carlo", (S.Factor("Kt", 12.96, 15.84), S.Factor("R", 0.819, 1.001)), n=n, seed=seed)


def _assert_tables_identical(a: pd.DataFrame, b: pd.DataFrame) -> None:
    assert list(a.columns) == list(b.columns)
    assert len(a) == len(b)
    for c in a.columns:
        x, y = a[c].to_numpy(), b[c].to_numpy()
        if x.dtype.kind == "f":
            # bit for bit: compare the IEEE-754 bit patterns (NaN == NaN at the same place)
            assert np.array_equal(x.view(np.int64), y.view(np.int64)), c
        else:
            assert (x == y).all(), c


def test_monte_carlo_design_deterministic_and_within_range():
    a, b = _mc(50).table(), _mc(50).table()
    _assert_tables_identical(a, b)
    assert not a.equals(_mc(50, seed=4).table())
    assert a["Kt"].between(12.96, 15.84).all() and a["R"].between(0.819, 1.001).all()
    # the first rows do not depend on N (one draw of shape (N, k), row-major)
    _assert_tables_identical(_mc(10).table(), a.iloc[:10].reset_index(drop=True))
    g = S.Design("grid", tuple(S.parse_grid(["Kt=1:3:3", "R=0.5:1:2"]))).table()
    assert g[["Kt", "R"]].to_numpy().tolist() == [[1, 0.5], [1, 1], [2, 0.5], [2, 1], [3, 0.5], [3, 1]]


def test_spread_parsing():
    f = S.parse_spread(["Kt=±10%", "L=0.5:2"], lambda n: 14.4)
    assert (f[0].lo, f[0].hi, f[0].relative) == (14.4 * 0.9, 14.4 * 1.1, 0.1)
    assert (f[1].lo, f[1].hi) == (0.5, 2.0)
    for bad in ("Kt=10%", "Kt=±150%", "Kt=2:1", "Kt"):
        with pytest.raises(ParameterError):
            S.parse_spread([bad], lambda n: 1.0)
    for bad in ("Kt=1:2", "Kt=2:1:3", "Kt=1:2:0", "Kt=a:b:3"):
        with pytest.raises(ParameterError):
            S.parse_grid([bad])


def test_a_factor_range_outside_its_parameter_range_is_refused_before_any_run(tmp_path):
    """R from −1: the design is refused up front, naming the parameter and its allowed range (no rows)."""
    d = S.Design("grid", (S.Factor("Kt", 14.4, 15.0, 2), S.Factor("R", -1.0, 0.91, 2)))
    with pytest.raises(ParameterError, match=r"R=-1\.0: allowed a finite number in \(0\.0, inf\)"):
        S.run_sweep("rectangular", d, out_dir=tmp_path, metrics=["move_time_s"], options=FAST, progress=False,
                    plots=False)
    assert not (tmp_path / "results.parquet").exists()


def test_failures_recorded_and_sweep_goes_on(tmp_path):
    """A run that goes non-finite (Kt = 1e30) is a row with its error; the others run on."""
    d = S.Design("grid", (S.Factor("Kt", 14.4, 1e30, 2), S.Factor("R", 0.819, 0.91, 2)))
    res = S.run_sweep("rectangular", d, out_dir=tmp_path, metrics=["move_time_s", "overshoot_x_in"],
                      options=FAST, progress=False, plots=False)
    t = res.table
    assert t["status"].tolist() == ["ok", "ok", "failed", "failed"]
    for k in (2, 3):
        assert "state became non-finite" in t.loc[k, "error"] and "mjWARN_BADCTRL" in t.loc[k, "error"]
        assert np.isnan(t.loc[k, ["move_time_s", "overshoot_x_in"]].to_numpy(float)).all()
    assert np.isfinite(t.loc[[0, 1], ["move_time_s", "overshoot_x_in"]].to_numpy(float)).all()
    assert res.summary["failed"] == 2 and res.complete
    stored = pd.read_parquet(tmp_path / "results.parquet")
    _assert_tables_identical(stored, t)


def test_resume_after_interrupt_recomputes_nothing(tmp_path):
    design = _mc(6)
    kw = dict(metrics=["move_time_s", "overshoot_y_in", "critical_load"], options=FAST, chunk_size=2,
              progress=False, plots=False)
    full = S.run_sweep("rectangular", design, out_dir=tmp_path / "full", **kw)
    assert full.complete and full.computed == [0, 1, 2]

    def interrupt(index, frame):
        if index == 0:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        S.run_sweep("rectangular", design, out_dir=tmp_path / "cut", on_chunk=interrupt, **kw)
    meta = json.loads((tmp_path / "cut" / "sweep.json").read_text())
    assert meta["status"] == "interrupted"
    c0 = tmp_path / "cut" / "chunks" / "chunk-00000.parquet"
    stamp = os.stat(c0).st_mtime_ns
    assert not (tmp_path / "cut" / "chunks" / "chunk-00001.parquet").exists()
    # a run budget: one more chunk, then stop
    part = S.run_sweep("rectangular", design, out_dir=tmp_path / "cut", max_chunks=1, **kw)
    assert not part.complete and part.computed == [1] and part.skipped == [0]
    done = S.run_sweep("rectangular", design, out_dir=tmp_path / "cut", **kw)
    assert done.complete and done.computed == [2] and done.skipped == [0, 1]
    assert os.stat(c0).st_mtime_ns == stamp
    _assert_tables_identical(done.table, full.table)
    _assert_tables_identical(pd.read_parquet(tmp_path / "cut" / "results.parquet"), full.table)
    again = S.run_sweep("rectangular", design, out_dir=tmp_path / "cut", **kw)
    assert again.computed == [] and again.skipped == [0, 1, 2]


def test_resume_refuses_a_different_sweep(tmp_path):
    kw = dict(metrics=["move_time_s"], options=FAST, chunk_size=3, progress=False, plots=False)
    S.run_sweep("rectangular", _mc(3), out_dir=tmp_path, **kw)
    with pytest.raises(ParameterError, match="--out"):
        S.run_sweep("rectangular", _mc(3, seed=9), out_dir=tmp_path, **kw)


def test_engines_give_identical_tables(tmp_path):
    """In-process batch, 2 worker processes and a 2-worker dask LocalCluster on loopback: same bits."""
    design = _mc(6)
    kw = dict(metrics=["move_time_s", "settle_time_z_s", "critical_load"], options=FAST, chunk_size=2,
              progress=False, plots=False)
    ref = S.run_sweep("rectangular", design, out_dir=tmp_path / "batch", engine="batch", **kw)
    proc = S.run_sweep("rectangular", design, out_dir=tmp_path / "proc", engine="processes", workers=2, **kw)
    dask = S.run_sweep("rectangular", design, out_dir=tmp_path / "dask", engine="dask", workers=2, **kw)
    assert ref.summary["failed"] == 0
    assert ref.table["critical_load"].notna().all()
    _assert_tables_identical(proc.table, ref.table)
    _assert_tables_identical(dask.table, ref.table)
    hosts = {json.loads(p.read_text())["pid"] for p in (tmp_path / "proc" / "chunks").glob("*.json")}
    assert os.getpid() not in hosts


def test_serial_method_equals_batch_method(tmp_path):
    """The plain per-run loop of the system module (the fallback for non-batchable factors) gives the
    batch's table (metrics, status, errors; 'steps' differs: the batch stops an overshooting probe)."""
    design = S.Design("grid", (S.Factor("Kt", 13.0, 15.8, 2), S.Factor("L", 1e-4, 1.2e-4, 2)))
    kw = dict(metrics=["move_time_s", "overshoot_z_in", "critical_load"], options=FAST, progress=False, plots=False)
    a = S.run_sweep("rectangular", design, out_dir=tmp_path / "a", method="batch", **kw).table
    b = S.run_sweep("rectangular", design, out_dir=tmp_path / "b", method="serial", **kw).table
    _assert_tables_identical(a.drop(columns="steps"), b.drop(columns="steps"))


def test_csv_format_round_trips(tmp_path):
    kw = dict(metrics=["move_time_s"], options=FAST, chunk_size=2, progress=False, plots=True, fmt="csv")
    a = S.run_sweep("rectangular", _mc(4), out_dir=tmp_path, **kw)
    b = S.run_sweep("rectangular", _mc(4), out_dir=tmp_path, **kw)
    assert b.computed == []
    _assert_tables_identical(a.table, b.table)
    assert {p.name for p in a.figures} == {"hist_move_time_s.png", "sensitivity.png"}


def _args(argv):
    p = argparse.ArgumentParser()
    S.add_arguments(p)
    return p.parse_args(argv)


@pytest.mark.parametrize("argv, name", [
    (["nosuch", "--grid", "Kt=1:2:2"], "SYSTEM"),
    (["rectangular", "--grid", "Nope=1:2:2"], "factor"),
    (["rectangular", "--grid", "Kt=1:2"], "--grid"),
    (["rectangular", "--grid", "Kt=1:2:2", "--monte-carlo", "3", "--spread", "R=±5%"], "--grid"),
    (["rectangular", "--monte-carlo", "3"], "--spread"),
    (["rectangular", "--monte-carlo", "0", "--spread", "R=±5%"], "--monte-carlo"),
    (["rectangular", "--grid", "Kt=1:2:2", "--metric", "nope"], "--metric"),
    (["rectangular", "--grid", "load=0:1:2", "--metric", "critical_load"], "--metric"),
    (["rectangular", "--grid", "Kt=1:2:2", "--workers", "0"], "--workers"),
    (["rectangular", "--grid", "Kt=1:2:2", "--engine", "spark"], "--engine"),
    (["rectangular", "--grid", "Kt=1:2:2", "--option", "nope=1"], "--option"),
    (["rectangular", "--grid", "Kt=1:2:2", "--set", "Kt=-3"], "Kt"),
])
def test_cli_bad_input_is_a_parameter_error(argv, name, tmp_path):
    with pytest.raises(ParameterError) as exc:
        S.main(_args(argv + ["--out", str(tmp_path / "o"), "--no-progress"]))
    assert exc.value.name.startswith(name)


def test_cli_runs_a_grid(tmp_path, capsys):
    rc = S.main(_args(["rectangular", "--grid", "Kt=13:15:2", "--metric", "move_time_s", "--option",
                       "duration=0.015", "--out", str(tmp_path), "--no-progress", "--json"]))
    assert rc == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["runs"] == 2 and out["ok"] == 2 and out["status"] == "complete"
    assert (tmp_path / "plots" / "map_move_time_s.png").exists()


def test_a_crashing_chunk_is_retried_on_rerun(tmp_path, monkeypatch):
    """A chunk whose task raises (a lost worker, a bug) is not written; the others are; rerun retries it."""
    kw = dict(metrics=["overshoot_x_in"], options={"duration": 0.01}, chunk_size=2, progress=False, plots=False)
    real = S.RectangularAdapter.run_chunk

    def flaky(self, spec):
        if spec.index == 1:
            raise RuntimeError("worker lost")
        return real(self, spec)

    monkeypatch.setattr(S.RectangularAdapter, "run_chunk", flaky)
    first = S.run_sweep("rectangular", _mc(6), out_dir=tmp_path, **kw)
    assert not first.complete and first.computed == [0, 2] and first.summary["chunks_crashed"] == 1
    assert "worker lost" in first.summary["crash"]
    monkeypatch.setattr(S.RectangularAdapter, "run_chunk", real)
    second = S.run_sweep("rectangular", _mc(6), out_dir=tmp_path, **kw)
    assert second.complete and second.computed == [1] and second.skipped == [0, 2]
    assert second.table["run_id"].tolist() == list(range(6))


def test_a_cases_design_is_checked_by_its_values_not_its_placeholder_bounds(tmp_path):
    """A "cases" design (explicit rows, as the Monte Carlo experiments build it) carries placeholder factor
    bounds (0, 0); the up-front range check reads its rows: valid rows run, an invalid one is refused."""
    ok = S.Design("cases", (S.Factor("Kt", 0.0, 0.0), S.Factor("R", 0.0, 0.0)), cases=((14.4, 0.91), (15.0, 0.85)))
    res = S.run_sweep("rectangular", ok, out_dir=tmp_path / "ok", metrics=["move_time_s"], options=FAST,
                      progress=False, plots=False)
    assert res.table["status"].tolist() == ["ok", "ok"]
    bad = S.Design("cases", (S.Factor("Kt", 0.0, 0.0),), cases=((14.4,), (-1.0,)))
    with pytest.raises(ParameterError, match=r"case Kt=-1\.0"):
        S.run_sweep("rectangular", bad, out_dir=tmp_path / "bad", metrics=["move_time_s"], options=FAST,
                    progress=False, plots=False)


def test_a_directory_holding_another_sweep_is_refused_or_replaced_as_asked(tmp_path):
    """A user's directory holding a different sweep is refused (never deleted); a caller that owns its
    directory (the report's experiments, after an mjarm update changed the code version) replaces it."""
    a = S.Design("grid", (S.Factor("Kt", 14.4, 15.0, 2),))
    b = S.Design("grid", (S.Factor("Kt", 14.4, 15.0, 3),))
    kw = dict(metrics=["move_time_s"], options=FAST, progress=False, plots=False)
    S.run_sweep("rectangular", a, out_dir=tmp_path, **kw)
    with pytest.raises(ParameterError, match="one holding this same sweep"):
        S.run_sweep("rectangular", b, out_dir=tmp_path, **kw)
    res = S.run_sweep("rectangular", b, out_dir=tmp_path, replace_stale=True, **kw)
    assert len(res.table) == 3 and res.computed == [0] and res.table["status"].eq("ok").all()


def test_the_critical_load_bracket_options_end_at_the_systems_load_limit():
    """The sweep's option ranges are the systems' own: cl_lo / cl_hi end at LOAD_MAX, and the durations
    span DURATION_RANGE_S (revolute's cl_duration starts at 0: "critical_load's own")."""
    from mjarm.systems import rectangular as R
    from mjarm.systems import revolute as V
    for ad, mod in ((S.RectangularAdapter(), R), (S.RevoluteAdapter(), V)):
        assert ad.OPTION_RANGES["cl_lo"][1] == ad.OPTION_RANGES["cl_hi"][1] == mod.LOAD_MAX
        assert ad.OPTION_RANGES["duration"][:2] == mod.DURATION_RANGE_S
        assert ad.OPTION_RANGES["cl_duration"][1] == mod.DURATION_RANGE_S[1]
    assert S.RectangularAdapter().OPTION_RANGES["cl_duration"][:2] == R.DURATION_RANGE_S
