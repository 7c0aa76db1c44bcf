"""The CLI's contract for bad input, across systems: exit 2 naming the option, its value and what is
allowed, before any simulation; exit 3 when a run turns non-finite; strict JSON on stdout."""
import json
import math

import pytest

from mjarm.cli import main
from mjarm.errors import ParameterError


def _err(capsys):
    return capsys.readouterr().err


@pytest.mark.parametrize("argv, option", [
    (["run", "rectangular", "--duration", "0.01", "--plots", "/proc/mjarm_x"], "--plots"),
    (["run", "pogo", "--duration", "0.1", "--video", "/proc/mjarm_x.mp4"], "--video"),
    (["run", "agv", "--duration", "0.1", "--plots", ""], "--plots"),
    (["run", "rectangular", "--duration", "0.01", "--video", ""], "--video"),
    (["reproduce", "--quick", "--out", "/proc/mjarm_r"], "--out"),
])
def test_unwritable_or_empty_output_paths_are_refused_up_front(argv, option, capsys):
    assert main(argv) == 2
    err = _err(capsys)
    assert f"invalid parameter {option}=" in err and "allowed" in err and "Traceback" not in err


def test_a_plots_path_that_is_a_file_is_refused(tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("x")
    assert main(["run", "rectangular", "--duration", "0.01", "--plots", str(f)]) == 2
    assert "--plots" in _err(capsys)


def test_json_output_is_strict_json_with_null_for_undefined_values(capsys):
    """A 10 ms run does not complete the move: its move time is undefined, printed as null (not NaN)."""
    assert main(["run", "rectangular", "--duration", "0.01", "--json"]) == 0

    def refuse(name):
        raise ValueError(f"non-standard JSON constant {name}")
    out = json.loads(capsys.readouterr().out, parse_constant=refuse)
    assert out["metrics"]["move_time_s"] is None


def test_params_with_an_empty_set_name_is_refused(capsys):
    assert main(["params", "pogo", "--params", ""]) == 2
    assert "--params" in _err(capsys)


@pytest.mark.parametrize("argv", [
    ["run", "flexible", "--gains", "1000,10000", "--duration", "1"],            # the thesis model blows up
    ["run", "flexible", "--model", "physical", "--set", "BE=1e15", "--duration", "0.3"],   # stiff oil: MuJoCo
])
def test_a_flexible_run_that_turns_non_finite_exits_3_saying_when(argv, capsys):
    assert main(argv) == 3
    err = _err(capsys)
    assert "state became non-finite at t =" in err
    t = float(err.split("at t = ")[1].split(" s")[0])
    assert math.isfinite(t) and 0.0 <= t <= 1.0


@pytest.mark.parametrize("argv, option", [
    (["sweep", "rectangular", "--no-progress", "--no-plots", "--monte-carlo", "2", "--spread", "Kt=±10%",
      "--seed", "-1"], "--seed"),
    (["sweep", "rectangular", "--no-progress", "--no-plots", "--grid", "Kt=12:15:2", "--seed", "5"], "--seed"),
    (["sweep", "rectangular", "--no-progress", "--no-plots", "--grid", "Kt=-5:-1:2"], "--grid Kt"),
])
def test_sweep_refuses_bad_designs_before_running(argv, option, tmp_path, capsys):
    assert main(argv + ["--out", str(tmp_path / "sw")]) == 2
    err = _err(capsys)
    assert f"invalid parameter {option}=" in err and "Traceback" not in err
    assert not (tmp_path / "sw" / "results.parquet").exists()


@pytest.mark.parametrize("argv, name, allowed", [
    (["run", "rectangular", "--set", "gravity_load_in_TL3=0.5", "--duration", "0.01"], "gravity_load_in_TL3",
     "0 or 1 (a flag)"),
    (["run", "revolute", "--set", "d23_sin=0.5", "--duration", "0.05"], "d23_sin", "0 or 1 (a flag)"),
    (["run", "pogo", "--set", "nbits=8.5", "--duration", "0.2"], "nbits", "a whole number in [1, 24]"),
    (["run", "agv", "--set", "N_samples=2.5", "--duration", "0.1"], "N_samples", "a whole number in [1, inf)"),
])
def test_flags_and_counts_take_whole_values_only(argv, name, allowed, capsys):
    assert main(argv) == 2
    err = _err(capsys)
    assert f"invalid parameter {name}=" in err and allowed in err


def test_every_flag_parameter_is_a_0_or_1_whole_value():
    from mjarm import registry
    import importlib
    registry.load_all(strict=True)
    n = 0
    for name in registry.SYSTEMS:
        for ps in getattr(importlib.import_module(f"mjarm.systems.{name}"), "PARAM_SETS", {}).values():
            for p in ps.values():
                if p.unit == "flag":          # by behaviour: 0 and 1 are taken, 0.5 and 2 refused
                    n += 1
                    assert p.value in (0.0, 1.0), (name, p.name)
                    assert p.with_value(1.0 - p.value).value == 1.0 - p.value
                    for bad in (0.5, 2.0):
                        with pytest.raises(ParameterError, match=p.name):
                            p.with_value(bad)
    assert n >= 6


@pytest.mark.parametrize("argv, name", [
    (["run", "rectangular", "--set", "g=100", "--duration", "0.01"], "g"),                  # no --gravity
    (["run", "rectangular", "--step", "1,1,1", "--set", "RX=2", "--duration", "0.01"], "RX"),
    (["run", "revolute", "--set", "g=100", "--duration", "0.05"], "g"),
    (["run", "revolute", "--step", "1,1,1", "--set", "REF1=2", "--duration", "0.05"], "REF1"),
    (["run", "agv", "--set", "m_trolley=10", "--duration", "0.1"], "m_trolley"),           # no --trolley
    (["run", "agv", "--no-friction", "--set", "tau_c=0.5", "--duration", "0.1"], "tau_c"),
    (["run", "agv", "--set", "Ts=100", "--duration", "0.1"], "Ts"),                         # no --sampled
    (["run", "pogo", "--set", "Ts=0.02", "--duration", "0.2"], "Ts"),                       # open loop: no sensors
    (["run", "pogo", "--ideal-sensors", "--duration", "0.2"], "--ideal-sensors"),
    (["run", "pogo", "--set", "accuracy=0.1", "--duration", "0.2"], "accuracy"),           # feasibility study's
    (["run", "pogo", "--gear", "6", "--set", "kappa=9", "--duration", "0.2"], "kappa"),
    (["run", "pogo", "--wheel-mass", "0.3", "--set", "mw=0.2", "--duration", "0.2"], "mw"),
    (["run", "pickplace", "--cycles", "1", "--set", "Kt=10"], "Kt"),                        # torque drive
    (["run", "pickplace", "--cycles", "1", "--law", "textbook"], "--law"),                  # mct has one law
    (["run", "flexible", "--set", "FINTIM=1"], "FINTIM"),
    (["run", "rectangular", "--step", "", "--duration", "0.01"], "--step"),
    (["bench", "--system", "pogo", "--steps", "500"], "--steps"),
])
def test_an_option_the_case_would_ignore_is_refused(argv, name, capsys):
    assert main(argv) == 2
    err = _err(capsys)
    assert f"invalid parameter {name}=" in err and "allowed" in err, err


@pytest.mark.parametrize("argv", [
    ["run", "rectangular", "--gravity", "--set", "g=100", "--duration", "0.01", "--json"],
    ["run", "pogo", "--controller", "lqr", "--set", "Ts=0.02", "--duration", "0.2", "--json"],
    ["run", "agv", "--trolley", "--set", "m_trolley=10", "--duration", "0.1", "--json"],
])
def test_the_same_options_are_taken_where_they_act(argv, capsys):
    assert main(argv) == 0
    assert json.loads(capsys.readouterr().out)["system"] == argv[1]


def test_gain_and_gear_errors_name_the_option(capsys):
    assert main(["run", "flexible", "--gains", "0,16"]) == 2
    assert "--gains KV=" in _err(capsys)
    assert main(["run", "pickplace", "--drive", "motor", "--gear", "0"]) == 2
    assert "--gear n_theta=" in _err(capsys)


def _exit_code(argv) -> int:
    """``main(argv)``'s exit code, whether it returns it or argparse raises SystemExit."""
    try:
        return main(argv)
    except SystemExit as e:
        return e.code


@pytest.mark.parametrize("argv, option, kind", [
    (["bench", "--steps", "1e3"], "--steps", "a whole number"),
    (["sweep", "rectangular", "--monte-carlo", "abc"], "--monte-carlo", "a whole number"),
])
def test_a_value_that_is_not_a_number_is_named_in_the_packages_form(argv, option, kind, capsys):
    assert _exit_code(argv) == 2
    err = _err(capsys)
    assert f"invalid parameter {option}=" in err and f"allowed {kind}" in err


@pytest.mark.parametrize("argv, option, allowed", [
    (["run", "rectangular", "--load", "abc"], "--load", "[0.0, 100.0]"),
    (["run", "rectangular", "--duration", "x"], "--duration", "[0.0001, 10.0]"),
    (["critical-load", "rectangular", "--max-load", "q"], "--max-load", "(0.0, 100.0]"),
    (["run", "revolute", "--load", "abc"], "--load", "[0.0, 10.0]"),
    (["run", "revolute", "--delay3", "q"], "--delay3", "[0.0, 5.0]"),
    (["run", "revolute", "--duration", "x"], "--duration", "[0.001, 20.0]"),
    (["critical-load", "revolute", "--max-load", "q"], "--max-load", "(0.0, 10.0]"),
    (["run", "flexible", "--load", "x"], "--load", "[0.0, 20.0]"),
    (["run", "flexible", "--target", "x"], "--target", "[-3.0, 3.0]"),
    (["run", "flexible", "--damping", "x"], "--damping", "[0.0, 5.0]"),
    (["run", "flexible", "--duration", "x"], "--duration", "[0.006, 60.0]"),      # one DELT of the program
    (["run", "flexible", "--model", "physical", "--duration", "1e-6"], "--duration", "[0.0002, 60.0]"),
    (["run", "pogo", "--angle", "x"], "--angle", "[-180.0, 180.0]"),
    (["run", "pogo", "--gear", "g"], "--gear", "(0.0, 100.0]"),
    (["run", "pogo", "--wheel-mass", "w"], "--wheel-mass", "(0.0, 5.0]"),
    (["run", "pogo", "--voltage", "v"], "--voltage", "[0.0, 48.0]"),
    (["run", "pogo", "--duration", "d"], "--duration", "[0.0005, 120.0]"),
    (["run", "pogo", "--duration", "1e-4"], "--duration", "[0.0005, 120.0]"),        # shorter than a step
])
def test_a_non_number_gets_the_options_range(argv, option, allowed, capsys):
    """A value that is not a number is refused with the option's allowed range (the same check as a
    number out of range), not only "a number"; a duration must be at least one step of the model run."""
    assert _exit_code(argv) == 2
    err = _err(capsys)
    assert f"invalid parameter {option}=" in err and f"allowed a finite number in {allowed}" in err


@pytest.mark.parametrize("argv, option, shown", [
    (["run", "pogo", "--angle", "-5", "--duration", "0.01", "--json"], None, None),
    (["run", "flexible", "--target", "-1e-1", "--duration", "0.03", "--json"], None, None),
    (["run", "rectangular", "--load", "-1e-2"], "--load", "'-1e-2'"),
])
def test_negative_values_of_the_number_options_still_parse(argv, option, shown, capsys):
    """Without argparse's type=float a negative number must still reach the handler as a value."""
    code = _exit_code(argv)
    err = _err(capsys)
    if option is None:
        assert code == 0, err
    else:
        assert code == 2 and f"invalid parameter {option}={shown}" in err and "expected one argument" not in err


def test_reproduce_through_the_cli_runs_one_experiment(tmp_path, capsys):
    """The main job's entry point (``mjarm reproduce``) with its own flags (``--no-video`` is a boolean
    ``video``, not a path) on one quick experiment: exit 0 and a results file."""
    out = tmp_path / "rep"
    assert main(["reproduce", "--no-video", "--only", "flexible.hydraulic_step", "--jobs", "1",
                 "--out", str(out)]) == 0
    doc = json.loads((out / "results.json").read_text())
    assert doc["summary"]["experiments_run"] == 1 and doc["summary"]["problems"] == []


@pytest.mark.parametrize("argv, option", [
    (["sweep", "rectangular", "--grid", "Kt=12:15:2", "--metric", "move_time_s", "--max-chunks", "0"], "--max-chunks"),
    (["sweep", "rectangular", "--grid", "Kt=12:15:2", "--metric", "critical_load", "--option", "cl_tol=0"],
     "--option cl_tol"),
    (["sweep", "rectangular", "--grid", "Kt=12:15:2", "--set", "Kt=13"], "--set Kt"),        # a factor, not a set
    (["sweep", "rectangular", "--grid", "Kt=12:15:2", "--metric", "move_time_s", "--option", "cl_tol=0.01"],
     "--option cl_tol"),                                                                   # no bisection to tune
    (["sweep", "rectangular", "--grid", "Kt=12:15:2", "--metric", "move_time_s", "--set", "g=400"], "g"),  # no --gravity
    (["sweep", "rectangular", "--grid", "g=300:400:2", "--metric", "move_time_s"], "--grid"),             # as a factor
    (["sweep", "revolute", "--grid", "Kt=12:15:2", "--set", "DELT=1e-5"], "DELT"),        # the DSL replay's step
    (["sweep", "revolute", "--monte-carlo", "4", "--spread", "load_gravity=0:1"], "--spread"),
    (["sweep", "rectangular", "--grid", "Kt=12:15:2", "--option", "duration=1e6"], "--option duration"),
    (["sweep", "rectangular", "--grid", "Kt=12:15:2", "--option", "cl_settle_stop=0.5"], "--option cl_settle_stop"),
    (["sweep", "rectangular", "--grid", "Kt=12:15:2", "--option", "cl_lo=1.5", "--option", "cl_hi=1"],
     "--option cl_lo"),                                                                    # an empty bracket
    (["sweep", "revolute", "--grid", "Kt=12:15:2", "--metric", "critical_load", "--option", "cl_probes=1.5"],
     "--option cl_probes"),
    (["sweep", "pogo", "--grid", "kappa=4:5:2", "--option", "fine=0"], "--option fine"),  # a bisection to width 0
])
def test_sweep_refuses_contradictory_or_unread_settings(argv, option, tmp_path, capsys):
    assert main(argv + ["--no-progress", "--no-plots", "--out", str(tmp_path / "sw")]) == 2
    err = _err(capsys)
    assert f"invalid parameter {option}=" in err and "Traceback" not in err


def test_reproduce_refuses_an_empty_selection(tmp_path, capsys):
    assert main(["reproduce", "--no-video", "--only", "", "--out", str(tmp_path / "r")]) == 2
    assert "--only" in _err(capsys)


@pytest.mark.parametrize("argv, option", [
    (["run", "rectangular", "--load", "-inf"], "--load"),
    (["run", "flexible", "--gains", "-1,16"], "--gains KV"),
])
def test_negative_values_and_lists_reach_the_range_check(argv, option, capsys):
    """"-inf" and "-1,16" are values, not options: the range check names them (argparse took them for
    options and said only 'expected one argument')."""
    assert main(argv) == 2
    assert f"invalid parameter {option}=" in _err(capsys)


def test_the_command_line_starts_without_the_heavy_packages():
    """Building the parser imports every system module; those import python-control, sympy, scipy and
    pyplot at first use, not at import (``mjarm --help`` took 6.3 s on this machine, 1.5 s now).  The
    report's fork server preloads them (``report.LAZY_IMPORTS``) for its workers."""
    import subprocess
    import sys

    from mjarm import report
    heavy = sorted({"matplotlib", *(m.split(".")[0] for m in report.LAZY_IMPORTS)})   # any of their modules
    code = ("import sys; from mjarm.cli import build_parser; build_parser(); "
            f"print(','.join(sorted(m for m in sys.modules if m.split('.')[0] in {heavy!r})))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.strip() == "", f"imported at start-up: {out.stdout.strip()}"
