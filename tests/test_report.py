"""The reproduction report (``mjarm reproduce``) on small fake experiments.

The fakes are module-level functions (so the worker processes can unpickle them by name) registered
under the test-only system ``zz_fake_report`` by a fixture that removes them again; the real systems
are loaded too (``reproduce`` always loads them) but filtered out with ``only``.
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np
import pytest

from mjarm import registry, report
from mjarm.errors import ParameterError
from mjarm.results import Comparison, ExperimentResult

SYS = "zz_fake_report"
_real_load_systems = report.load_systems
ERRATUM = "E-FAKE-01"
_CALLS = {"n": 0}   # per-process state: leaks into the result if a worker process were reused


def _figure(ctx, name):
    from mjarm import plots
    fig, ax = plots.new_figure()
    ax[0, 0].plot([0, 1], [0, 1], label="C")
    ax[0, 0].set_xlabel("time [s]")
    ax[0, 0].set_ylabel("angle [rad]")
    return plots.save(fig, ctx.out_dir / f"{name}.png")


def fake_ok(ctx):
    """Two matches (point and band), one explained, one mismatch; a figure."""
    _CALLS["n"] += 1
    r = ExperimentResult(f"{SYS}.ok", SYS, "Fake study", "Fig. 9.9")
    noise = float(np.random.rand())            # unseeded on purpose: the runner reseeds every experiment
    r.add(Comparison(f"{SYS}.ok.point", "seed 999 (Fake 2000)", "Table 1", "settling time", "s",
                     1.0, 1.0 + 1e-3 * noise, value_text_params=1.01, rtol=0.01))
    r.add(Comparison(f"{SYS}.ok.band", "seed 999 (Fake 2000)", "Fig. 2", "overshoot", "%", [4.0, 6.0], 5.0))
    r.add(Comparison(f"{SYS}.ok.explained", "seed 999 (Fake 2000)", "Table 2", "peak current", "A",
                     2.0, 3.0, rtol=0.05, errata=ERRATUM, note="see erratum"))
    r.add(Comparison(f"{SYS}.ok.mismatch", "seed 999 (Fake 2000)", "Table 3", "force", "N",
                     10.0, 12.0 + 0 * _CALLS["n"], value_text_params=11.0, rtol=0.02))
    r.figure(_figure(ctx, "ok"), "Reproduces Fig. 9.9 of seed 999: a straight line")
    r.crossval["inertia"] = {"max_error": 1e-12 * (1 + noise), "tolerance": 1e-9, "unit": "kg m^2"}
    r.metrics["calls_in_this_process"] = _CALLS["n"]
    return r


def fake_quick(ctx):
    _CALLS["n"] += 1
    r = ExperimentResult(f"{SYS}.quick", SYS, "Fake quick study", "Fig. 9.10")
    r.add(Comparison(f"{SYS}.quick.gain", "seed 999 (Fake 2000)", "eq. 3", "gain", "V/rad", 2.0, 2.0, atol=1e-9))
    r.crossval["inertia"] = {"max_error": 5e-12, "tolerance": 1e-9, "unit": "kg m^2"}
    r.metrics["calls_in_this_process"] = _CALLS["n"]
    r.metrics["random"] = float(np.random.rand())
    return r


def fake_crash(ctx):
    raise RuntimeError("boom from the fake experiment")


def fake_dies(ctx):
    os._exit(3)          # the worker process dies without a Python exception


FAKES = {"ok": (fake_ok, False), "quick": (fake_quick, True), "crash": (fake_crash, False),
         "dies": (fake_dies, False)}


def _register():
    for name, (func, quick) in FAKES.items():
        registry.experiment(SYS, name, title=f"fake {name}", reproduces=f"Fig. 9.{len(name)}",
                            source="seed 999 (Fake 2000)", quick=quick, cost_s=0.1)(func)


def _unregister():
    for name in FAKES:
        registry.EXPERIMENTS.pop(f"{SYS}.{name}", None)


def _errata_dir(root: Path) -> Path:
    errata = root / "errata"
    errata.mkdir()
    (errata / "zz_fake.md").write_text(f"# Fake errata\n\n## {ERRATUM}: the peak current\n\nThe source "
                                       "prints **2 A**; the listing gives `3 A`.\n\n- one\n- two\n")
    return errata


@pytest.fixture
def fakes(tmp_path, monkeypatch):
    """Register the fake experiments (and a fake errata dir); unregister afterwards."""
    monkeypatch.setenv("MJARM_ERRATA", str(_errata_dir(tmp_path)))
    monkeypatch.setenv("MJARM_NO_BROWSER", "1")          # the page itself is tested in test_browser.py
    monkeypatch.setattr(report, "load_systems", dict)     # the fakes only: no real system is imported
    _register()
    yield
    _unregister()


def _run(out, **kw):
    kw.setdefault("jobs", 1)
    return report.reproduce(out, progress=False, browser=False, **kw)


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """The same two fake experiments reproduced with one worker and with two (run once per module)."""
    root = tmp_path_factory.mktemp("report")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MJARM_ERRATA", str(_errata_dir(root)))
        mp.setattr(report, "load_systems", dict)
        _register()
        try:
            sel = f"{SYS}.ok,{SYS}.quick"
            one = _run(root / "one", only=sel, jobs=1)
            two = _run(root / "two", only=sel, jobs=2)
        finally:
            _unregister()
    return root, one, two


def test_results_json_schema_and_counts(two_runs):
    root, doc, _ = two_runs
    out = root / "one"
    on_disk = json.loads((out / "results.json").read_text())
    assert on_disk == json.loads(json.dumps(doc))                  # the file is what was returned
    assert on_disk["schema"] == report.SCHEMA
    ids = [e["id"] for e in on_disk["results"]]
    assert ids == [f"{SYS}.ok.point", f"{SYS}.ok.band", f"{SYS}.ok.explained", f"{SYS}.ok.mismatch",
                   f"{SYS}.quick.gain"]
    for e in on_disk["results"]:
        assert tuple(e) == report.ENTRY_KEYS
        assert e["status"] in report.STATUSES
    s = on_disk["summary"]
    assert s["counts"] == {"match": 3, "explained": 1, "mismatch": 1}
    assert s["total"] == 5 and s["crashed"] == []
    assert set(s["runtime_s"]) == {f"{SYS}.ok", f"{SYS}.quick"}
    assert all(t > 0 for t in s["runtime_s"].values())
    import mujoco
    assert s["versions"]["mujoco"] == mujoco.__version__ and s["versions"]["numpy"] == np.__version__
    assert s["versions"]["mjarm"]
    assert s["problems"] == []                                      # the erratum was found, files exist
    by_id = {e["id"]: e for e in on_disk["results"]}
    assert by_id[f"{SYS}.ok.explained"]["errata"] == ERRATUM
    assert by_id[f"{SYS}.ok.band"]["source_value"] == [4.0, 6.0]
    assert by_id[f"{SYS}.ok.mismatch"]["tolerance"] == "rtol 0.02"
    # figures: relative to the report, under <out>/<system>/, existing
    rec = next(r for r in on_disk["experiments"] if r["experiment"] == f"{SYS}.ok")
    assert rec["figures"][0]["path"] == f"{SYS}/ok.png" and (out / SYS / "ok.png").is_file()
    assert on_disk["crossval"][SYS]["inertia"]["experiment"] == f"{SYS}.quick"     # the larger of the two
    assert on_disk["crossval"][SYS]["inertia"]["within"] is True
    # the pages: table columns, the miss of the mismatch, the erratum anchor and the link to it
    md = (out / "report.md").read_text()
    page = (out / "index.html").read_text()
    assert "+2 N (+20.00%)" in md and "+2 N (+20.00%)" in page                 # Comparison.miss()
    assert "+1 N (+10.00%)" in md                                              # ... with the text params
    assert f'id="{ERRATUM}"' in page and f'href="#{ERRATUM}"' in page
    assert f'<a id="{ERRATUM}"></a>' in md
    assert "<th>mjarm (as-run params)</th><th>mjarm (text params)</th>" in page
    assert 'src="zz_fake_report/ok.png"' in page
    assert "Reproduces Fig. 9.9 of seed 999" in page
    assert "<strong>2 A</strong>" in page                                      # errata markdown rendered


def test_crash_gives_nonzero_exit_naming_the_experiment(fakes, tmp_path, capsys):
    parser = argparse.ArgumentParser()
    report.add_arguments(parser)
    args = parser.parse_args(["--out", str(tmp_path / "rep"), "--only", f"{SYS}.crash,{SYS}.dies,{SYS}.quick,"
                              f"{SYS}.lambda", "--jobs", "2", "--no-video"])
    assert args.video is False and args.jobs == 2
    # a function a worker cannot import (a lambda) is a crash of that experiment, not of the run
    registry.experiment(SYS, "lambda", title="fake lambda", reproduces="-", source="seed 999")(lambda ctx: None)
    try:
        assert report.main(args) == 1
    finally:
        registry.EXPERIMENTS.pop(f"{SYS}.lambda", None)
    err = capsys.readouterr().err
    assert f"crashed: {SYS}.lambda: could not be sent to a worker process" in err
    assert f"crashed: {SYS}.crash: RuntimeError: boom from the fake experiment" in err
    assert f"crashed: {SYS}.dies: worker process died" in err
    doc = json.loads((tmp_path / "rep" / "results.json").read_text())
    assert {c["experiment"] for c in doc["summary"]["crashed"]} == {f"{SYS}.crash", f"{SYS}.dies", f"{SYS}.lambda"}
    # the other one still ran and is reported
    assert doc["summary"]["counts"] == {"match": 1, "explained": 0, "mismatch": 0}
    assert [e["id"] for e in doc["results"]] == [f"{SYS}.quick.gain"]
    assert "boom from the fake experiment" in (tmp_path / "rep" / "index.html").read_text()


def test_mismatches_alone_exit_zero(fakes, tmp_path, capsys):
    parser = argparse.ArgumentParser()
    report.add_arguments(parser)
    args = parser.parse_args(["--out", str(tmp_path / "rep"), "--only", f"{SYS}.ok"])
    assert report.main(args) == 0
    out = capsys.readouterr().out
    assert "1 mismatch" in out and "total time" in out


def test_deterministic_regardless_of_jobs(two_runs):
    _, a, b = two_runs

    def strip(doc):
        exps = [{k: v for k, v in r.items() if k not in ("runtime_s", "log")} for r in doc["experiments"]]
        return doc["results"], exps, doc["crossval"], doc["summary"]["counts"]

    assert a["summary"]["jobs"] == 1 and b["summary"]["jobs"] == 2
    assert strip(a) == strip(b)
    # every experiment ran in a fresh process, with the global RNG reseeded
    for r in a["experiments"] + b["experiments"]:
        assert r["metrics"]["calls_in_this_process"] == 1
    assert a["experiments"][1]["metrics"]["random"] == np.random.RandomState(0).rand()


def test_system_module_failing_to_import_is_a_crash(fakes, tmp_path, monkeypatch, capsys):
    """One broken system module: the others still load and run, the run exits 1 naming the module."""
    import mjarm.systems
    pkg = tmp_path / "systems"
    pkg.mkdir()
    (pkg / "zz_broken_system.py").write_text("raise ImportError('zz_broken_system needs a missing thing')\n")
    (pkg / "zz_fine_system.py").write_text("LOADED = True\n")
    monkeypatch.setattr(mjarm.systems, "__path__", [str(pkg)])
    monkeypatch.setattr(report, "load_systems", _real_load_systems)     # undo the fixture's stub
    import sys
    try:
        failed = report.load_systems()
        assert list(failed) == ["mjarm.systems.zz_broken_system"]
        assert "missing thing" in failed["mjarm.systems.zz_broken_system"]
        assert sys.modules["mjarm.systems.zz_fine_system"].LOADED
        parser = argparse.ArgumentParser()
        report.add_arguments(parser)
        assert report.main(parser.parse_args(["--out", str(tmp_path / "rep"), "--only", f"{SYS}.quick"])) == 1
        err = capsys.readouterr().err
        assert "crashed: mjarm.systems.zz_broken_system: system module failed to import" in err
        assert "missing thing" in err
    finally:
        for name in ("zz_fine_system", "zz_broken_system"):
            sys.modules.pop(f"mjarm.systems.{name}", None)
            getattr(registry, "LOAD_ERRORS", {}).pop(name, None)


def test_only_and_quick_select(fakes, tmp_path):
    exps = list(registry.EXPERIMENTS.values())
    assert [e.id for e in report.select(exps, only=f"{SYS}.ok")] == [f"{SYS}.ok"]
    assert [e.id for e in report.select(exps, only=f"{SYS}.c*,{SYS}.d*")] == [f"{SYS}.crash", f"{SYS}.dies"]
    assert [e.id for e in report.select(exps, quick=True, only=f"{SYS}.*")] == [f"{SYS}.quick"]
    with pytest.raises(ParameterError, match="only"):
        _run(tmp_path / "none", only="no_such_system.*")


def test_only_matching_nothing_is_exit_2(fakes, tmp_path, capsys):
    parser = argparse.ArgumentParser()
    report.add_arguments(parser)
    assert report.main(parser.parse_args(["--out", str(tmp_path), "--only", "nothing.here"])) == 2
    assert "nothing.here" in capsys.readouterr().err


def test_dangling_errata_reference_is_reported(fakes, tmp_path, monkeypatch):
    empty = tmp_path / "no_errata"
    empty.mkdir()
    monkeypatch.setenv("MJARM_ERRATA", str(empty))
    doc = _run(tmp_path / "rep", only=f"{SYS}.ok")
    assert doc["summary"]["problems"] == [f"errata {ERRATUM!r}, cited as the explanation of 1 quantity "
                                          f"({SYS}.ok.explained), is defined by no '## <ID>: title' heading "
                                          "in docs/errata/*.md"]


def test_a_bad_option_creates_no_report_folder(fakes, tmp_path):
    """`mjarm reproduce --only nosuch --out new/dir` exits 2 and leaves no folder behind (the CLI's own
    --out check created it before reproduce's option checks ran)."""
    from mjarm.cli import main
    assert main(["reproduce", "--no-video", "--jobs", "1", "--only", "nosuch", "--out", str(tmp_path / "new" / "a")]) == 2
    assert not (tmp_path / "new").exists()


def test_a_missing_errata_folder_is_refused_before_the_run(fakes, tmp_path, monkeypatch, capsys):
    """$MJARM_ERRATA naming no folder gave a report without errata, every 'explained' quantity dangling.
    It is refused before anything runs and before the earlier report in --out is deleted."""
    _run(tmp_path / "rep", only=f"{SYS}.ok")                   # an earlier report (the fakes' errata)
    monkeypatch.setenv("MJARM_ERRATA", str(tmp_path / "mistyped"))
    with pytest.raises(ParameterError, match="parameter MJARM_ERRATA="):
        report.errata_dir()
    before = {p.name: p.read_bytes() for p in (tmp_path / "rep").iterdir() if p.is_file()}
    assert "results.json" in before

    def never(*a, **k):
        raise AssertionError("the experiments ran")
    monkeypatch.setattr(report, "_run_pool", never)
    parser = argparse.ArgumentParser()
    report.add_arguments(parser)
    assert report.main(parser.parse_args(["--out", str(tmp_path / "rep"), "--only", f"{SYS}.ok"])) == 2
    assert "MJARM_ERRATA" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in (tmp_path / "rep").iterdir() if p.is_file()} == before


def test_markdown_converter():
    text = ("# Title\n\n## E000-R03: a wrong gain\n\nText with `a<b` and **bold** and [link](x.html).\n\n"
            "| a | b |\n|---|---|\n| 1 | 2 |\n\n1. first\n2. second\n\n```\ncode <x>\n```\n")
    h = report.md_to_html(text, heading_shift=2, anchor=report._errata_anchor, id_prefix="p-")
    assert '<h3 id="p-title">Title</h3>' in h
    assert '<h4 id="E000-R03">E000-R03: a wrong gain</h4>' in h
    assert "<code>a&lt;b</code>" in h and "<strong>bold</strong>" in h and '<a href="x.html">link</a>' in h
    assert "<table><thead><tr><th>a</th><th>b</th></tr></thead><tbody><tr><td>1</td><td>2</td></tr>" in h
    assert "<ol><li>first</li><li>second</li></ol>" in h
    assert "<pre><code>code &lt;x&gt;</code></pre>" in h


def test_load_errata_ids(tmp_path):
    (tmp_path / "a.md").write_text("# A\n\n## E001-R01: first\n\n## Not an id heading\n\n## E001-R02: second\n")
    docs = report.load_errata(tmp_path)
    assert docs[0]["ids"] == {"E001-R01": "first", "E001-R02": "second"}


def test_real_errata_files_parse():
    """Every docs/errata/*.md in the checkout has at least one ``## <ID>: title`` entry."""
    d = report.errata_dir()
    files = sorted(Path(d).glob("*.md")) if d is not None and Path(d).is_dir() else []
    for doc in report.load_errata(d):
        assert doc["ids"], f"docs/errata/{doc['file']} has no '## <ID>: title' heading"
    assert len(report.load_errata(d)) == len(files)


def test_grouping_by_source_document():
    """Experiments citing one seed with and without the author are one section, headed by the fuller one."""
    recs = [{"experiment": "b.x", "system": "b", "source": "seed 007"},
            {"experiment": "a.y", "system": "a", "source": "seed 007 (Author 1999)"},
            {"experiment": "c.z", "system": "c", "source": "seed 010"}]
    groups = report._groups({"experiments": recs})
    assert [(h, [s for s, _ in st]) for h, st in groups] == [("seed 007 (Author 1999)", ["a", "b"]),
                                                            ("seed 010", ["c"])]


@pytest.mark.slow
def test_quick_reproduction_of_the_real_systems(tmp_path):
    """Acceptance (issue 4): ``reproduce --quick`` over every registered system: no crash, every system
    covered, the schema, every ``explained`` backed by an errata entry, the page loads, <= 90 s."""
    doc = report.reproduce(tmp_path / "report", quick=True, progress=False)
    s = doc["summary"]
    assert s["crashed"] == [], s["crashed"]
    real = {e.system for e in registry.EXPERIMENTS.values() if not e.system.startswith("zz_")}
    assert real, "no system registers an experiment"
    assert {r["system"] for r in doc["experiments"]} == real          # one quick experiment per system at least
    for e in doc["results"]:
        assert tuple(e) == report.ENTRY_KEYS and e["status"] in report.STATUSES
    assert sum(s["counts"].values()) == len(doc["results"]) > 0
    assert s["problems"] == [], "\n".join(s["problems"])
    if os.environ.get("MJARM_NO_BROWSER") != "1":       # the page check runs unless explicitly turned off
        assert "page_check" in s, "no page check in the summary (is Chromium installed? scripts/bootstrap.sh)"
        assert s["page_check"]["ok"], s["page_check"]
    assert s["total_time_s"] <= 90.0, f"--quick took {s['total_time_s']:.0f} s (budget 90 s): {s['runtime_s']}"


def test_broken_report_page_is_nonzero_exit(monkeypatch, tmp_path, capsys):
    """A figure the page cannot show (e.g. overwritten or moved) fails the run; a missing Chromium does not."""
    parser = argparse.ArgumentParser()
    report.add_arguments(parser)
    args = parser.parse_args(["--out", str(tmp_path)])

    def fake(page_check):
        return lambda *a, **k: {"summary": {"counts": {"match": 1}, "experiments_run": 1, "total": 1,
                                            "page_check": page_check, "problems": [], "crashed": []}}

    broken = {"ok": False, "broken": ["agv/agv_lap.png"], "missing": ["agv/agv_lap.png"], "dangling": [],
              "error": None, "screenshot": None}
    monkeypatch.setattr(report, "reproduce", fake(broken))
    assert report.main(args) == 1
    assert "the report page is broken" in capsys.readouterr().err
    no_browser = {"ok": False, "broken": [], "missing": [], "dangling": [], "error": "chromium not found",
                  "screenshot": None}
    monkeypatch.setattr(report, "reproduce", fake(no_browser))
    assert report.main(args) == 0


def test_non_finite_cross_validation_is_a_failure_and_wins_over_finite_runs():
    """A cross-validation error that turned non-finite (None once in JSON) is reported as not within
    its tolerance, and is kept even when another experiment ran the same check with a finite error."""
    from mjarm.report import crossval_summary
    exps = [{"system": "s", "experiment": "s.a", "crossval": {"chk": {"max_error": 1e-9, "tolerance": 1e-6}}},
            {"system": "s", "experiment": "s.b", "crossval": {"chk": {"max_error": None, "tolerance": 1e-6}}},
            {"system": "s", "experiment": "s.c", "crossval": {"chk": {"max_error": 2e-9, "tolerance": 1e-6},
                                                              "big": {"max_error": 3e-6, "tolerance": 1e-6}}}]
    out = crossval_summary(exps)["s"]
    assert out["chk"]["within"] is False and out["chk"]["non_finite"] and out["chk"]["experiment"] == "s.b"
    assert out["big"]["within"] is False and out["big"]["max_error"] == 3e-6
    ok = crossval_summary([exps[0], exps[2]])["s"]["chk"]
    assert ok["within"] is True and ok["max_error"] == 2e-9 and "non_finite" not in ok


def test_an_explained_value_must_be_stated_in_its_erratum():
    """An ``explained`` comparison's value has to appear in its erratum's section (2-5 significant
    digits, ms/%/exponent forms, either minus sign), so an erratum that no longer matches the code is
    listed as a problem; a non-finite value must be said in words ("never settles", "not within");
    flags 0/1 and non-numbers are not checked."""
    import math

    from mjarm.report import errata_sections, erratum_states_value
    doc = {"file": "x.md", "ids": {}, "text": "# t\n\n## X-01: a\nours 381.5 ms, a gain of −2.51e-3 and 4.735·10⁻⁴.\n\n"
                                                  "## X-02: b\nnothing numeric here\n\n"
                                                  "## X-03: c\nJOINT1 never settles with these gains.\n\n"
                                                  "## X-04: d\nposition not within 0.01 rad after 30 s\n"}
    sec = errata_sections([doc])
    assert set(sec) == {"X-01", "X-02", "X-03", "X-04"} and "381.5" in sec["X-01"] and "381.5" not in sec["X-02"]
    assert erratum_states_value(sec["X-01"], 0.38149999)          # printed in ms
    assert erratum_states_value(sec["X-01"], -0.0025100)          # exponent form, typographic minus
    assert erratum_states_value(sec["X-01"], 4.7352e-4)           # ·10⁻⁴
    assert not erratum_states_value(sec["X-01"], 0.4215)          # a value the erratum does not state
    assert not erratum_states_value(sec["X-02"], 381.5)
    assert erratum_states_value(sec["X-02"], 1.0) and erratum_states_value(sec["X-02"], None)
    # a non-finite value ("never settles") must be said in words: X-02 does not, X-03 does
    assert not erratum_states_value(sec["X-02"], float("nan")) and not erratum_states_value(sec["X-02"], math.inf)
    assert erratum_states_value(sec["X-03"], float("nan")) and erratum_states_value(sec["X-04"], float("nan"))
    # no chance matches: a one-digit rendering, another number's digits, a sign, a rounding carry
    assert not erratum_states_value("a grid step of 0.01 deg", 9.7174)
    assert not erratum_states_value("ratio 0.01", 12.0) and erratum_states_value("3 A", 3.0)
    assert not erratum_states_value("13 A, 3.5 A", 3.0) and not erratum_states_value("0.215 rad", 0.21)
    assert not erratum_states_value("at κ = 10", 9.7174) and not erratum_states_value("−2.5", 2.5)
    assert erratum_states_value("λ1 = 1.8751041", 1.8751041) and erratum_states_value("4.7 × 10⁻⁴", 4.7e-4)
    assert erratum_states_value("apart by 0.03 N·m", 0.030000000000001137)
