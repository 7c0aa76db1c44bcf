"""The CLI's contract for bad input, across systems: exit 2 naming the option, its value and what is
allowed, before any simulation; exit 3 when a run turns non-finite; strict JSON on stdout."""
import json
import math

import pytest

from mjarm.cli import main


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
    (["sweep", "rectangular", "--no-progress", "--no-plots", "--grid", "Kt=-5:-1:2"], "Kt"),
])
def test_sweep_refuses_bad_designs_before_running(argv, option, tmp_path, capsys):
    assert main(argv + ["--out", str(tmp_path / "sw")]) == 2
    err = _err(capsys)
    assert f"invalid parameter {option}=" in err and "Traceback" not in err
    assert not (tmp_path / "sw" / "results.parquet").exists()
