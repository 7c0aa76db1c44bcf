"""Bad input to the infrastructure modules (params, units, results, registry, plots, render, report,
bench, the CLI's --video / --set / reproduce / bench options) is a ParameterError naming the parameter,
never a raw numpy / matplotlib / ffmpeg error or a silently wrong result."""
from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest

from mjarm.cli import main
from mjarm.errors import ParameterError, UnknownParameterError
from mjarm.params import P, ParamSet, assign_to_sets, parse_assignments


def _named(name: str) -> str:
    """The match of a ParameterError whose parameter part (before '=') names ``name`` (a plain name, or a
    regex when it holds a backslash), not any message that mentions the word elsewhere."""
    pat = name if "\\" in name else re.escape(name)
    return rf"parameter [^=]*(?<!\w){pat}(?!\w)[^=]*="



@pytest.fixture(scope="module", autouse=True)
def _systems_loaded():
    """Import the systems once (the CLI and the report load them all), outside the timed tests."""
    from mjarm import registry
    registry.load_all()


def _err(capsys) -> str:
    return capsys.readouterr().err


@pytest.fixture(scope="module")
def ps():
    return ParamSet("t", [P("Kt", 2.0, "oz-in/A", 1.0, "N·m/A", "test"),
                          P("on", 1, "flag", 1.0, "-", "test")])


# ---------------------------------------------------------------------------------------------- params

@pytest.mark.parametrize("factor", ["x", None, [1.0], True, float("nan"), float("inf")])
def test_scaled_refuses_a_factor_that_is_not_a_finite_number(ps, factor):
    with pytest.raises(ParameterError, match=r"Kt \(scale factor\)"):
        ps.scaled(Kt=factor)


def test_scaled_still_scales(ps):
    assert ps.scaled(Kt=1.1).v("Kt") == 2.0 * 1.1


def test_replace_refuses_a_numpy_boolean_for_a_number(ps):
    with pytest.raises(ParameterError, match="Kt"):
        ps.replace(Kt=np.True_)
    assert ps.replace(on=np.False_).v("on") == 0.0          # a flag takes it


@pytest.mark.parametrize("label", ["", "  ", 5])
def test_replace_label_is_none_or_a_non_empty_string(ps, label):
    with pytest.raises(ParameterError, match="label"):
        ps.replace(label=label, Kt=1.0)


@pytest.mark.parametrize("kw, name", [
    (dict(value=float("nan")), "x"), (dict(value=-1.0), "x"), (dict(value="a"), "x"),
    (dict(to_si=float("nan")), r"x \(to_si\)"), (dict(to_si=0.0), r"x \(to_si\)"), (dict(to_si="a"), r"x \(to_si\)"),
    (dict(lo=5.0, hi=2.0), r"x \(lo, hi\)"),
])
def test_a_table_entry_is_checked_like_a_set_value(kw, name):
    args = dict(name="x", value=1.0, unit="m", to_si=1.0, si_unit="m", source="s")
    lo_hi = {k: kw.pop(k) for k in ("lo", "hi") if k in kw}
    args.update(kw)
    with pytest.raises(ParameterError, match=_named(name)):
        P(**args, **lo_hi)


def test_paramset_refuses_duplicate_names_and_non_params():
    with pytest.raises(ParameterError, match="params"):
        ParamSet("d", [P("x", 1, "m", 1, "m", "s"), P("x", 2, "m", 1, "m", "s")])
    with pytest.raises(ParameterError, match="params"):
        ParamSet("d", [1, 2])
    with pytest.raises(ParameterError, match="params"):
        ParamSet("d", {"y": P("x", 1, "m", 1, "m", "s")})


def test_an_unhashable_name_is_an_unknown_parameter(ps):
    with pytest.raises(UnknownParameterError, match="Kt"):
        ps.v([])
    assert [] not in ps


def test_differences_needs_a_paramset(ps):
    with pytest.raises(ParameterError, match="other"):
        ps.differences({})


@pytest.mark.parametrize("items", [["=1"], [" =1"], [1], ["Kt=1", "Kt=2"]])
def test_parse_assignments_refuses_no_name_non_strings_and_repeats(items):
    with pytest.raises(ParameterError, match="--set"):
        parse_assignments(items)


def test_a_number_written_with_an_underscore_is_refused(capsys):
    """float('1_0') is 10.0: '--set Kt=1_0' or '--load 0_5' set a value the user did not type."""
    from mjarm.errors import check_finite_number
    with pytest.raises(ParameterError, match="parameter Kt="):
        parse_assignments(["Kt=1_0"])
    with pytest.raises(ParameterError, match="parameter load="):
        check_finite_number("load", "0_5", lo=0.0)
    assert check_finite_number("load", " 0.5 ", lo=0.0) == 0.5
    assert main(["run", "rectangular", "--load", "0_5"]) == 2
    assert "--load" in _err(capsys)
    for argv, option in ((["run", "revolute", "--step", "1_0,1,1"], "--step"),          # parse_vector
                         (["run", "flexible", "--gains", "8_0,16"], "--gains"),          # its own parser
                         (["critical-load", "rectangular", "--probes", "1_6"], "--probes"),   # argparse type
                         (["reproduce", "--jobs", "1_6"], "--jobs")):
        try:
            code = main(argv)
        except SystemExit as exc:           # argparse's own type errors exit from the parser
            code = exc.code
        assert code == 2 and f"parameter {option}=" in _err(capsys), argv


def test_parse_assignments_takes_one_string_as_one_item():
    assert parse_assignments("Kt=3") == {"Kt": 3.0}


def test_assign_to_sets_refuses_no_sets_and_wrong_types(ps):
    with pytest.raises(ParameterError, match="sets"):
        assign_to_sets({"Kt": 1.0})
    with pytest.raises(ParameterError, match="sets"):
        assign_to_sets({"Kt": 1.0}, {"Kt": 1.0})
    with pytest.raises(ParameterError, match="values"):
        assign_to_sets(["Kt"], ps)


def test_cli_refuses_a_repeated_set_name(capsys):
    assert main(["run", "rectangular", "--set", "Kt=14", "--set", "Kt=15"]) == 2
    err = _err(capsys)
    assert "--set" in err and "Kt" in err


# ---------------------------------------------------------------------------------------------- results

def _cmp(**kw):
    from mjarm.results import Comparison
    args = dict(id="a.b", source="s", figure_or_table="f", quantity="q", unit="u", source_value=1.0, value=1.05)
    args.update(kw)
    return Comparison(**args)


@pytest.mark.parametrize("name, bad", [("rtol", -0.1), ("rtol", float("nan")), ("rtol", float("inf")),
                                       ("rtol", "0.1"), ("rtol", True), ("atol", -1.0), ("atol", float("nan"))])
def test_a_tolerance_is_none_or_a_finite_number_at_least_zero(name, bad):
    with pytest.raises(ParameterError, match=_named(name)):
        _cmp(**{name: bad})


@pytest.mark.parametrize("sv", [(2.0, 1.0), (1.0, 2.0, 3.0), (float("nan"), 2.0), ("a", "b"), float("nan"),
                                None, True])
def test_a_source_value_is_a_finite_number_an_ordered_band_or_a_text(sv):
    with pytest.raises(ParameterError, match="source_value"):
        _cmp(source_value=sv)


@pytest.mark.parametrize("name, v", [("value", "1.0"), ("value", True), ("value", np.array([1.0])), ("value", [1.0]),
                                     ("value_text_params", "x")])
def test_a_value_compared_with_a_number_is_a_number(name, v):
    with pytest.raises(ParameterError, match=_named(name)):
        _cmp(**{name: v})


def test_text_comparisons_are_judged_by_the_same_text():
    assert _cmp(source_value="y z x", value="y z x").status == "match"
    assert _cmp(source_value="y z x", value="y x z").status == "mismatch"
    assert _cmp(source_value="yes", value="no", errata="E000-R09").status == "explained"
    assert _cmp(source_value="yes", value=None).status == "mismatch"


@pytest.mark.parametrize("kw, status", [(dict(value=1.05), "match"),             # 5 % off, no tolerance
                                        (dict(value=1.0, rtol=0.01), "mismatch"),
                                        (dict(value=1.05), "explained"),          # no errata id
                                        (dict(source_value="yes", value="no"), "match"),
                                        (dict(value=1.0), "passed")])
def test_a_status_cannot_be_set_against_the_judgement(kw, status):
    """A status passed in was taken as given: Comparison(value=far off, status="match") was a hard-coded result."""
    with pytest.raises(ParameterError, match="parameter status="):
        _cmp(status=status, **kw)


def test_a_status_passed_in_is_kept_when_it_is_the_judged_one():
    c = _cmp(value=1.0, rtol=0.01)
    assert _cmp(value=1.0, rtol=0.01, status="match").status == c.status == "match"
    assert dataclasses.replace(c, value=2.0, status="").status == "mismatch"   # replace re-judges


def test_numpy_source_values_are_judged_not_silently_mismatched():
    assert _cmp(source_value=np.float32(1.0), value=1.0).status == "match"        # was "mismatch"
    assert _cmp(source_value=np.int64(1), value=1.0, kind="at_most").status == "match"  # was a ParameterError
    band = _cmp(source_value=np.array([1.0, 2.0]), value=1.5)                    # a band as an array
    assert band.status == "match" and band.source_value == (1.0, 2.0)


def test_experiment_result_refuses_what_it_cannot_write():
    from mjarm.results import ExperimentResult
    r = ExperimentResult("a.b", "a", "t", "r")
    with pytest.raises(ParameterError, match=r"parameter c="):
        r.add({"id": 1})
    with pytest.raises(ParameterError, match=r"parameter path="):
        r.figure(None, "caption")
    with pytest.raises(ParameterError, match=r"parameter caption="):
        r.figure("x.png", None)


def test_jsonable_writes_numpy_booleans_sets_and_paths():
    from mjarm.results import jsonable
    out = json.dumps(jsonable({"b": np.True_, "s": {2, 1}, "p": Path("/x/y.png")}), allow_nan=False)
    assert json.loads(out) == {"b": True, "s": [1, 2], "p": "/x/y.png"}


# ---------------------------------------------------------------------------------------------- registry

def _f(ctx):
    return None


@pytest.mark.parametrize("kw, name", [
    (dict(name=""), "name"), (dict(name="a.b"), "name"), (dict(name="a,b"), "name"), (dict(name="a*"), "name"),
    (dict(name=5), "name"), (dict(system=""), "system"), (dict(system="x.y"), "system"),
    (dict(quick="no"), "quick"), (dict(cost_s=float("nan")), "cost_s"), (dict(cost_s=-1.0), "cost_s"),
    (dict(cost_s="x"), "cost_s"), (dict(cost_s=True), "cost_s"),
])
def test_experiment_registration_refuses_bad_names_and_settings(kw, name):
    from mjarm import registry
    args = dict(system="zz_infra", name="e", title="t", reproduces="r", source="s")
    args.update(kw)
    before = dict(registry.EXPERIMENTS)
    with pytest.raises(ParameterError, match=rf"parameter {name}="):
        registry.experiment(**args)(_f)
    assert registry.EXPERIMENTS == before


def test_experiment_registration_refuses_a_non_function_and_a_second_function():
    from mjarm import registry
    deco = registry.experiment("zz_infra", "dup", title="t", reproduces="r", source="s")
    with pytest.raises(ParameterError, match="zz_infra.dup"):
        deco(5)
    try:
        deco(_f)
        deco(_f)                                # the same function again: fine
        with pytest.raises(ParameterError, match="experiment"):
            deco(lambda ctx: None)
    finally:
        registry.EXPERIMENTS.pop("zz_infra.dup", None)


def test_register_system_refuses_a_non_system_and_a_second_system_of_one_name():
    from mjarm import registry
    with pytest.raises(ParameterError, match="system"):
        registry.register_system("x")
    s = registry.System("zz_infra", "t", "s", lambda p: None, lambda a: {})
    try:
        assert registry.register_system(s) is s
        assert registry.register_system(s) is s
        with pytest.raises(ParameterError, match="system.name"):
            registry.register_system(registry.System("zz_infra", "other", "s", lambda p: None, lambda a: {}))
        assert registry.SYSTEMS["zz_infra"] is s
    finally:
        registry.SYSTEMS.pop("zz_infra", None)


def test_experiment_context_checks_its_fields(tmp_path):
    from mjarm.registry import ExperimentContext
    assert ExperimentContext(out_dir=str(tmp_path)).out_dir == tmp_path       # a str becomes a Path
    with pytest.raises(ParameterError, match="out_dir"):
        ExperimentContext(out_dir=None)
    with pytest.raises(ParameterError, match="video"):
        ExperimentContext(out_dir=tmp_path, video="yes")


# ---------------------------------------------------------------------------------------------- plots

@pytest.mark.parametrize("kw, name", [
    (dict(nrows=0), "nrows"), (dict(nrows=-1), "nrows"), (dict(nrows=1.5), "nrows"), (dict(nrows=True), "nrows"),
    (dict(ncols=0), "ncols"), (dict(figsize=(0, 0)), "figsize"), (dict(figsize=(float("nan"), 3)), "figsize"),
    (dict(figsize=(7,)), "figsize"), (dict(figsize=7), "figsize"), (dict(figsize="ab"), "figsize"),
])
def test_new_figure_refuses_bad_sizes(kw, name):
    from mjarm import plots
    with pytest.raises(ParameterError, match=_named(name)):
        plots.new_figure(**kw)


@pytest.mark.parametrize("figsize", [(0, 0), (float("nan"), 3), (7,), 7, "ab", (True, 3), (1e3, 3)])
def test_new_figure_3d_refuses_bad_sizes(figsize):
    from mjarm import plots
    with pytest.raises(ParameterError, match="parameter figsize="):
        plots.new_figure_3d(figsize=figsize)


@pytest.mark.parametrize("rel", ["a.pdf", "b.jpg", "noext", "a.txt", "afile/x.png", ".", ""])
def test_save_writes_png_files_only(tmp_path, rel):
    import matplotlib.pyplot as plt

    from mjarm import plots
    (tmp_path / "afile").write_text("")
    fig, _ = plots.new_figure()
    with pytest.raises(ParameterError, match=r"parameter path="):
        plots.save(fig, tmp_path / rel if rel else "")
    assert not plt.fignum_exists(fig.number)                 # closed anyway
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_save_refuses_a_non_figure_and_still_saves_a_png(tmp_path):
    from mjarm import plots
    with pytest.raises(ParameterError, match="fig"):
        plots.save(None, tmp_path / "n.png")
    fig, _ = plots.new_figure()
    assert plots.save(fig, tmp_path / "sub" / "ok.png").is_file()


# ---------------------------------------------------------------------------------------------- render

ROD = """
<mujoco model="rod">
  <worldbody>
    <light name="top" pos="0 0 2"/>
    <camera name="side" pos="0 -1.2 0.5" xyaxes="1 0 0 0 0.3 1"/>
    <body name="link" pos="0 0 0.6">
      <joint name="hinge" axis="0 1 0"/>
      <geom name="rod" type="capsule" fromto="0 0 0 0 0 -0.4" size="0.03"/>
    </body>
  </worldbody>
</mujoco>
"""

_T = np.linspace(0.0, 0.02, 21)


@pytest.mark.parametrize("kw, name", [
    (dict(width=0), "width"), (dict(width=-5), "width"), (dict(width=2.5), "width"), (dict(width=100000), "width"),
    (dict(height=0), "height"), (dict(height=10**6), "height"),
    (dict(fps=0), "fps"), (dict(fps=-30), "fps"), (dict(fps=float("nan")), "fps"), (dict(fps=True), "fps"),
    (dict(fps=10**7), "fps"),
    (dict(time_scale=0), "time_scale"), (dict(time_scale=-1), "time_scale"),
    (dict(time_scale=float("inf")), "time_scale"), (dict(time_scale=1e7), "time_scale"),   # 6e6 frames: a hang
    (dict(time_scale=1e7, path="sub/deeper/v.mp4"), "time_scale"),       # refused before its folder is made
    (dict(camera="nope"), "camera"), (dict(camera=None), "camera"),
    (dict(times=np.array([])), "times"), (dict(times=_T[::-1].copy()), "times"),
    (dict(times=np.where(_T > 0.01, np.nan, _T)), "times"),
    (dict(times=_T[:10]), "qpos"), (dict(qpos=np.zeros((21, 3))), "qpos"),
    (dict(qpos=np.full((21, 1), np.nan)), "qpos"),          # e.g. a NaN bending exaggeration
    (dict(path="v.avi"), "path"), (dict(path="v.gif"), "path"), (dict(path="vnoext"), "path"),
    (dict(path="afile/v.mp4"), "path"), (dict(path="."), "path"), (dict(path=""), "path"),
    (dict(label=None), "label"), (dict(poster="no"), "poster"), (dict(before_render=5), "before_render"),
])
def test_render_states_refuses_bad_arguments_before_rendering(tmp_path, monkeypatch, kw, name):
    import mujoco

    from mjarm import render
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("")
    m = mujoco.MjModel.from_xml_string(ROD)
    args = dict(times=_T, qpos=np.sin(100 * _T)[:, None], path="v.mp4", camera="side", width=64, height=48)
    args.update(kw)
    with pytest.raises(ParameterError, match=_named(name)):
        render.render_states(m, args.pop("times"), args.pop("qpos"), args.pop("path"), **args)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]          # nothing written


def test_cli_refuses_a_video_that_is_not_mp4_before_running(tmp_path, capsys):
    assert main(["run", "pogo", "--video", str(tmp_path / "x.gif")]) == 2
    err = _err(capsys)
    assert "--video" in err and ".mp4" in err


# ---------------------------------------------------------------------------------------------- report

@pytest.mark.parametrize("kw, name", [
    (dict(jobs=1.5), "jobs"), (dict(jobs="x"), "jobs"), (dict(jobs=True), "jobs"), (dict(jobs=0), "jobs"),
    (dict(quick="no"), "quick"), (dict(video="no"), "video"), (dict(progress=1), "progress"),
    (dict(browser="yes"), "browser"), (dict(out_dir=""), "out_dir"), (dict(only=5), "only"),
    (dict(only=["flexible.*"]), "only"),
])
def test_reproduce_refuses_bad_options_before_running(tmp_path, kw, name):
    from mjarm import report
    args = dict(out_dir=tmp_path / "r", only="flexible.hydraulic_step", jobs=1, video=False, progress=False,
                browser=False)
    args.update(kw)
    with pytest.raises(ParameterError, match=_named(name)):
        report.reproduce(args.pop("out_dir"), **args)
    assert not (tmp_path / "r").exists()


def test_reproduce_refuses_an_out_dir_that_is_a_file(tmp_path):
    from mjarm import report
    f = tmp_path / "afile"
    f.write_text("keep")
    with pytest.raises(ParameterError, match="out_dir"):
        report.reproduce(f, only="flexible.hydraulic_step", jobs=1, video=False, progress=False, browser=False)
    assert f.read_text() == "keep"


def test_reproduce_refuses_a_pattern_that_matches_nothing(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["reproduce", "--no-video", "--jobs", "1", "--only", "flexible.hydraulic_step,nosuch",
                 "--out", str(out)]) == 2
    err = _err(capsys)
    assert "--only" in err and "nosuch" in err
    assert not (out / "results.json").exists()


def test_reproduce_names_the_cli_option(tmp_path, capsys):
    assert main(["reproduce", "--no-video", "--jobs", "0", "--only", "flexible.hydraulic_step",
                 "--out", str(tmp_path / "r")]) == 2
    assert "--jobs" in _err(capsys)


def test_select_refuses_a_non_bool_quick():
    from mjarm import registry, report
    with pytest.raises(ParameterError, match="quick"):
        report.select(registry.EXPERIMENTS.values(), quick="no")


# ---------------------------------------------------------------------------------------------- bench

def _case(**kw):
    import mujoco

    from mjarm import bench
    xml = "<mujoco><option timestep='0.01'/><worldbody><body><joint/><geom size='.1'/></body></worldbody></mujoco>"
    args = dict(system="zz", name="c", run_what="r", model=lambda: mujoco.MjModel.from_xml_string(xml),
                run=lambda T: None, duration_s=1.0, reference_what="-")
    args.update(kw)
    return bench.BenchCase(**args)


@pytest.mark.parametrize("kw, repeats, name", [
    (dict(), 0, "repeats"), (dict(duration_s=0.0), 1, "duration_s"), (dict(duration_s=-1.0), 1, "duration_s"),
    (dict(duration_s=float("nan")), 1, "duration_s"), (dict(duration_s=0.001), 1, "duration_s"),
])
def test_measure_case_refuses_nothing_to_time(kw, repeats, name):
    from mjarm import bench
    with pytest.raises(ParameterError, match=_named(name)):
        bench.measure_case(_case(**kw), repeats=repeats)


@pytest.mark.parametrize("steps", [0, -1, 99, 1.5, True])
def test_measure_refuses_a_bad_step_count(steps):
    from mjarm import bench
    with pytest.raises(ParameterError, match="steps"):
        bench.measure(steps)


def test_system_cases_takes_one_name_and_refuses_an_empty_selection():
    from mjarm import bench
    assert {c.system for c in bench.system_cases("agv")} == {"agv"}
    with pytest.raises(ParameterError, match="system"):
        bench.system_cases([])


def test_cli_bench_names_the_system_option(capsys):
    assert main(["bench", "--system", "nosuch"]) == 2
    err = _err(capsys)
    assert "--system" in err and "one of" in err


def test_reproduce_does_not_delete_a_report_md_that_is_not_an_earlier_report(tmp_path, capsys):
    """``--out .`` in a project with its own report.md used to delete it; a folder holding an earlier
    mjarm report (its results.json schema) is still replaced."""
    from mjarm import report
    (tmp_path / "report.md").write_text("my notes")
    assert main(["reproduce", "--only", "flexible.hydraulic_step", "--no-video", "--out", str(tmp_path)]) == 2
    err = _err(capsys)
    assert "--out" in err and "report.md" in err and "earlier mjarm report" in err
    assert (tmp_path / "report.md").read_text() == "my notes"
    (tmp_path / "results.json").write_text('{"schema": "mjarm-results/1"}')
    report._check_report_folder(tmp_path)            # an earlier report: accepted
    (tmp_path / "results.json").write_text('{"schema": "other"}')
    with pytest.raises(ParameterError, match="out_dir"):
        report._check_report_folder(tmp_path)
    report._check_report_folder(tmp_path / "new")     # a folder that does not exist yet


def test_sweep_option_errors_name_the_option(capsys):
    """The sweep's --option goes through parse_assignments too; its errors used to say --set."""
    base = ["sweep", "rectangular", "--grid", "Kt=12:15:2", "--metric", "move_time_s"]
    for extra, shown in ((["--option", "duration"], "'duration'"),
                         (["--option", "duration=0.1", "--option", "duration=0.2"], "'duration=0.2'")):
        assert main(base + extra) == 2
        assert f"invalid parameter --option={shown}" in _err(capsys)
