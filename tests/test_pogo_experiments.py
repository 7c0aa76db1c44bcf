"""Pogo experiments, balancing controller and CLI handler.

Closed-loop predictions are checked with stated bands: recovery means |α1| < 2° from the settling
time to the end; the wheel must stay below the motor's no-load speed 8790 rpm (appendix A2, the
speed at which the back-EMF equals the 24 V supply, so the amplifier cannot drive it faster).
"""
from __future__ import annotations

import argparse
import math

import numpy as np
import pytest

from mjarm.errors import ParameterError
from mjarm.registry import EXPERIMENTS, SYSTEMS, ExperimentContext
from mjarm.systems import pogo as P

NO_LOAD_RPM = 8790.0
HOLD_BAND_DEG = P.HOLD_BAND_DEG   # 2°: the lean needed to brake the wheel, see mjarm.systems.pogo


def _args(**kw):
    parser = argparse.ArgumentParser()
    P.add_run_arguments(parser)
    argv = []
    for k, v in kw.items():
        argv += [f"--{k.replace('_', '-')}", str(v)]
    return parser.parse_args(argv)


def test_registered():
    assert "pogo" in SYSTEMS
    for name in ("free_swing", "feasibility", "balance"):
        assert f"pogo.{name}" in EXPERIMENTS
    assert EXPERIMENTS["pogo.free_swing"].quick


@pytest.mark.parametrize("kw", [dict(gear=-2), dict(wheel_mass=0), dict(angle=400), dict(voltage=-5),
                                dict(controller="pid"), dict(params="text"), dict(set="nope=1"), dict(set="Rm=-1"),
                                dict(set="Rm")])
def test_bad_cli_values_raise_parameter_error(kw):
    with pytest.raises(ParameterError):
        P.run_cli(_args(**kw))


def test_cli_open_loop_full_voltage_reaches_upright_from_5_degrees():
    out = P.run_cli(_args(angle=5))
    assert set(out) >= {"system", "params", "metrics", "units"}
    assert out["system"] == "pogo"
    # full voltage held past upright tips the rod over the other side: only the crossing counts
    assert out["metrics"]["reached_upright"] and out["metrics"]["time_to_upright_s"] < 2.0
    assert set(out["units"]) <= set(out["metrics"])
    assert "pogo" in P.summarize(out)


def test_cli_set_overrides_a_parameter_like_its_dedicated_option():
    """--set mw=0.3 is the same run as --wheel-mass 0.3 (both reach build and constants); --set on the motor
    resistance changes the stall current the way Ohm's law says: peak current ∝ 1/Rm at full voltage
    before the motor turns (first sample), rtol 2 %."""
    a = P.run_cli(_args(controller="lqr", wheel_mass=0.3))
    b = P.run_cli(_args(controller="lqr", set="mw=0.3"))
    assert b["params"]["set"] == "as-run+set" and b["params"]["mw_kg"] == 0.3
    assert a["metrics"] == b["metrics"]
    rm = P.AS_RUN.v("Rm")
    lo = P.run_cli(_args(angle=5, duration=0.002))
    hi = P.run_cli(_args(angle=5, duration=0.002, set=f"Rm={2 * rm}"))
    assert hi["metrics"]["peak_current_A"] == pytest.approx(lo["metrics"]["peak_current_A"] / 2, rel=0.02)


def test_cli_open_loop_beyond_the_feasibility_angle_falls():
    out = P.run_cli(_args(angle=12))
    assert not out["metrics"]["reached_upright"] and out["metrics"]["fell"]


def test_sensor_model_resolutions():
    s = P.SensorModel.from_params(P.AS_RUN, kappa=8.0)
    assert s.adc_lsb == 5.0 / 256
    # gyro LSB: (5/256 V) / (0.05 V/(deg/s)) = 0.390625 deg/s
    assert math.degrees(s.gyro(math.radians(0.39062))) == pytest.approx(0.390625, rel=1e-12)
    assert math.degrees(s.gyro(math.radians(1000.0))) == pytest.approx(50.0 - 0.390625, rel=1e-12)  # saturates
    # encoder: one count = 2π/512 of the motor = 2π/(512·κ) of the wheel
    assert s.encoder_counts(2 * math.pi / (512 * 8) * 1.0001) == 1.0
    assert s.tilt(0.0) == 0.0


def test_sensor_functions_write_in_place_with_the_same_floats():
    """The sampled law's path (``out=`` buffers) and the plain one are the same operations in the same
    order: bit-identical on random inputs, including the ADC's saturation and the asin clip."""
    s = P.SensorModel.from_params(P.AS_RUN, kappa=8.0)
    x = np.random.default_rng(3).uniform(-40.0, 40.0, 4096)
    for fn in (s.adc, s.encoder_counts, s.gyro, s.tilt):
        out = np.empty_like(x)
        assert fn(x, out=out) is out
        np.testing.assert_array_equal(out, fn(x))
    # and the appendix-A2 chain as written before the in-place rewrite (np.clip / np.round)
    def adc(v):
        return np.round(np.clip(v, -2.5, 2.5 - s.adc_lsb) / s.adc_lsb) * s.adc_lsb
    g = s.gyro_v_per_rad_s
    np.testing.assert_array_equal(s.adc(x), adc(x))
    np.testing.assert_array_equal(s.gyro(x), adc(g * x) / g)
    np.testing.assert_array_equal(s.encoder_counts(x), np.floor(s.kappa * x * s.counts / (2 * math.pi)))
    np.testing.assert_array_equal(s.tilt(x), np.arcsin(np.clip(-(adc(x * 2.5 / 20.0) * 20.0 / 2.5) / s.g, -1, 1)))
    assert np.all(np.abs(s.tilt(x)) <= math.pi / 2)


def test_the_sampled_law_allocates_nothing_that_grows_with_the_batch():
    """A sample of :class:`BalanceLaw` writes into buffers made at ``reset``: over 1000 samples of a
    batch of 4096 pendulums nothing is left behind and the traced peak stays below 2 kB (a temporary of
    the batch is 32 kB; measured 264 B, and 231 kB with the temporaries the law made before)."""
    from _alloc import best_traced_window
    n = 4096
    rng = np.random.default_rng(0)
    meas = [rng.uniform(-0.2, 0.2, n) for _ in range(5)]
    for ideal in (False, True):
        law = P.make_law(P.AS_RUN, mode="bangbang", ideal=ideal)
        law.reset(meas[2], meas[4])
        for _ in range(10):
            law(*meas)
        left, peak, windows = best_traced_window(lambda: law(*meas), calls=1000)
        assert left <= 64 and peak < 2048, (ideal, windows)


def test_recovery_metrics_reach_upright_from_either_side():
    """Upright is reached when α1 gets to 0 from the side it started on: a start at −5° used to count as
    upright at t = 0 (the test was α1 ≤ 0)."""
    from mjarm.sim import Trace
    t = np.linspace(0.0, 1.0, 101)
    for a0, a_end, reached in ((-5.0, -3.0, False), (-5.0, 1.0, True), (5.0, 3.0, False), (5.0, -1.0, True)):
        a1 = np.radians(np.linspace(a0, a_end, t.size))
        x = np.zeros((t.size, 5))
        x[:, 0] = a1
        m = P.recovery_metrics(Trace(t=t, signals={"x": x, "V": np.zeros(t.size)}, units={}), 8.0)
        assert m["reached_upright"] is reached, (a0, a_end)
        if reached:                                  # the first sample at or past 0
            crossing = t[np.flatnonzero(np.sign(a0) * a1 <= 0.0)[0]]
            assert m["time_to_upright_s"] == crossing and 0.0 < crossing < 1.0


def test_a_law_reset_with_one_measurement_serves_every_pendulum():
    """``reset`` with a scalar (or (1,)) accelerometer reading for n pendulums gives each the same
    estimator start (the in-place estimator needs (n,) buffers; a review found a () theta failing)."""
    law = P.make_law(P.AS_RUN, mode="bangbang")
    law.reset(np.array([0.1, 0.2, 0.3]), 0.5)
    v = law(*[np.full(3, x) for x in (0.05, 0.1, 0.1, 0.2)], np.full(3, 0.5))
    assert v.shape == (3,) and np.all(np.isfinite(v)) and np.all(v == v[0])


def test_lqr_closed_loop_is_stable_and_discrete():
    law = P.make_law(P.AS_RUN, mode="lqr")
    assert np.all(np.abs(law.closed_loop_poles) < 1.0)
    assert law.s.Ts == 0.01


@pytest.mark.parametrize("ideal", [True, False])
def test_recovers_from_the_feasibility_angle_and_holds(ideal):
    a_feas = P.design_feasibility_angle(P.AS_RUN, fine_deg=0.05)
    tr, law, m = P.run_recovery(P.AS_RUN, a0_deg=a_feas, ideal=ideal, duration=3.0)
    met = P.recovery_metrics(tr, 8.0, band_deg=HOLD_BAND_DEG)
    assert met["reached_upright"] and not met["fell"]
    assert math.isfinite(met["settle_time_s"]) and met["settle_time_s"] < 2.5
    assert met["peak_motor_speed_rpm"] < NO_LOAD_RPM
    assert met["peak_voltage_V"] <= 24.0


@pytest.mark.slow
def test_free_swing_experiment_runs_quick():
    import tempfile
    from pathlib import Path
    with tempfile.TemporaryDirectory() as d:
        res = P.exp_free_swing(ExperimentContext(out_dir=Path(d), quick=True))
        assert all(Path(f["path"]).is_file() for f in res.figures)
    ids = {c.id: c for c in res.comparisons}
    assert ids["pogo.free_swing.f_dft_simulink"].errata == "E003-02"
    assert res.crossval["swing_alpha1_mujoco_vs_reference"]["max_error"] < 2e-3


def test_sweep_adapter_rows_equal_the_feasibility_map():
    """The `mjarm sweep pogo` adapter and feasibility_map run the same bisection: equal results."""
    from mjarm.sweep import ChunkSpec
    spec = ChunkSpec(system="pogo", params="as-run", sets=(), gravity=False, factors=("kappa", "mw"),
                     run_ids=(0, 1), values=((5.0, 0.2), (9.0, 0.3)), metrics=("max_angle_deg", "fine_angle_deg"),
                     options=(("volts", 24.0),), method="batch", nthread=2)
    rows = P.SweepAdapter().run_chunk(spec)
    for row, (k, m) in zip(rows, spec.values):
        fm = P.feasibility_map(P.AS_RUN, volts=24.0, kappas=[k], mws=[m], fine_deg=0.05)
        assert row["status"] == "ok"
        assert row["max_angle_deg"] == fm["max_angle_deg"][0, 0]
        assert row["fine_angle_deg"] == fm["fine_angle_deg"][0, 0]
    bad = ChunkSpec(system="pogo", params="as-run", sets=(), gravity=False, factors=("mw",), run_ids=(0,),
                    values=((-1.0,),), metrics=("max_angle_deg",), options=(), method="batch")
    assert P.SweepAdapter().run_chunk(bad)[0]["status"] == "failed"


def test_feasibility_figures_are_written(tmp_path):
    """Figs 7-8 from a small map (the plot only; the map's physics is tested above): the 3-D surface
    and the side views are PNG files.  The full experiment is in the report, not the fast suite: a
    missing plot helper (pyplot made lazy) crashed it there first."""
    ratio, kappa = np.linspace(0.5, 2.0, 5), np.array([4.0, 8.0, 16.0])
    fm = {"ratio": ratio, "kappa": kappa, "mw": np.linspace(0.1, 0.5, 5), "volts": 24.0, "engine": "test",
          "max_angle_deg": np.outer(kappa, ratio)}
    paths = P.plot_feasibility(fm, tmp_path, "feas")
    assert len(paths) == 2 and all(p.is_file() and p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in paths)
