"""Revolute arm (seed 000, ch. IX): closed loop, MuJoCo vs the independent replay, and the thesis' numbers.

Tolerances:
* 1 % of the 1 rad stroke at all times, settling times within 1 ms: MuJoCo (Euler, 50 µs, amplifier
  held over each step) vs the replay (RK4 at DELT = 50 µs, amplifier evaluated at every RK stage),
  both with the same controller semantics (measured velocity, |Ċ| > |Ẋ| switch test) — the issue's target;
* 0.5 ms / 1e-3 rad: the replay against itself at DELT/2 (RK4 convergence of the program);
* ±5 % on the thesis' move time 335 ms (read off Fig. 9.2): the acceptance band;
* a 2-sample band (0.5 ms) on the SIN-vs-cos discrimination is not needed: the two forms differ by 24 ms.
"""
import argparse

import numpy as np
import pytest

from mjarm.errors import ParameterError
from mjarm.reference import revolute_dsl as RD
from mjarm.systems import revolute as R

STROKE_TOL = 0.01
TIME_TOL = 0.001


@pytest.mark.parametrize("case", [dict(), dict(gravity=True, duration=0.8), dict(load=0.1),
                                  dict(gravity=True, load=0.04, duration=0.8, targets=[-1.0, 1.0, -1.0])],
                         ids=["unloaded", "gravity", "load0.1", "gravity-load0.04-signed"])
def test_mujoco_matches_reference_replay(case):
    mv = R.run(R.PUBLISHED, **case)
    ref = R.reference_run(R.PUBLISHED, velocity="measured", switch="cdot", **case)
    c = R.compare_moves(mv, ref)
    assert max(c["max_position_diff_fraction_of_stroke"]) < STROKE_TOL
    dt = np.abs(c["settle_time_diff_s"])
    assert np.all(np.isfinite(dt)), f"a joint settles in one engine only: {c['settle_time_diff_s']}"
    assert dt.max() <= TIME_TOL + 1e-12


def test_reference_rk4_converges_when_delt_is_halved():
    cst = R.reference_constants(R.PUBLISHED)
    a = RD.simulate(cst, R.listing_for(R.PUBLISHED), 0.5, record_every=5)
    b = RD.simulate(cst, R.listing_for(R.PUBLISHED, delt=2.5e-5), 0.5, record_every=10)
    assert a.t.shape == b.t.shape and np.allclose(a.t, b.t)
    assert np.abs(a.cr - b.cr).max() < 1e-3
    ma = R.metrics(R.Move(a.t, a.c, a.cdot, a.xdot, a.cr, a.crdot, a.rr, a.v, a.current, a.km, {}))
    mb = R.metrics(R.Move(b.t, b.c, b.cdot, b.xdot, b.cr, b.crdot, b.rr, b.v, b.current, b.km, {}))
    assert abs(ma["move_time_s"] - mb["move_time_s"]) <= 5e-4 + 1e-12


def test_mujoco_timestep_convergence():
    """Halving the MuJoCo step (50 → 25 µs) moves the positions by < 0.5 % of the stroke, settling by ≤ 1 ms."""
    a = R.run(R.PUBLISHED, duration=0.45)
    b = R.run(R.PUBLISHED, duration=0.45, timestep=2.5e-5)
    c = R.compare_moves(a, b)
    assert max(c["max_position_diff_fraction_of_stroke"]) < 0.005
    dt = np.abs(c["settle_time_diff_s"])
    assert np.all(np.isfinite(dt)), f"a joint settles at one timestep only: {c['settle_time_diff_s']}"
    assert dt.max() <= TIME_TOL + 1e-12


def test_lagged_coupling_is_a_small_perturbation_of_the_exact_one():
    """App. H's TL2 = D23*CR3DDT (previous evaluation) vs solving eqs. 7.4-7.5 together: same move to 1e-3 rad."""
    cst = R.reference_constants(R.PUBLISHED)
    a = RD.simulate(cst, R.listing_for(R.PUBLISHED, coupling="previous"), 0.45, record_every=5)
    b = RD.simulate(cst, R.listing_for(R.PUBLISHED, coupling="simultaneous"), 0.45, record_every=5)
    assert np.abs(a.cr - b.cr).max() < 1e-3


def test_text_form_reproduces_the_335_ms_move_and_the_listing_form_does_not():
    """Fig. 9.2: 335 ms within 5 % (JOINT2 slowest), JOINT1 slightly earlier; the listing's SIN(CR3) misses
    335 ms by more than the 5 % band (it gives 311.5 ms, E000-V02) and hardly reverses JOINT2."""
    m = R.metrics(R.run(R.PUBLISHED))
    assert m["move_time_s"] == pytest.approx(0.335, rel=0.05)
    assert m["joint_order"] == ["elbow", "waist", "shoulder"]
    assert 0.0 < m["settle_time_s"][1] - m["settle_time_s"][0] < 0.06
    assert m["joint2_min_velocity"] < -1.0                                     # visible reverse motion, Fig. 9.1
    ms = R.metrics(R.reference_run(R.AS_RUN))
    assert abs(ms["move_time_s"] - 0.335) > 0.05 * 0.335
    assert ms["joint2_min_velocity"] > -0.5                                    # the SIN form hardly reverses


def test_sample_reconstruction_choices_change_the_move_time_by_less_than_3_ms():
    """The illegible SAMPLE section (E000-V03): estimator vs measured velocity, FLAG vs Ċ>Ẋ, eq. 4.9 vs App. C's KS."""
    times = []
    for vel in ("estimator", "measured"):
        for sw in ("flag", "cdot"):
            for kr in ("vsat", "v"):
                times.append(R.metrics(R.reference_run(R.PUBLISHED, velocity=vel, switch=sw, km_rule=kr))["move_time_s"])
    assert max(times) - min(times) < 0.003


def test_payload_weight_at_0_195_exceeds_the_shoulder_holding_torque():
    """Kt·Vsat/R = 2373.6 oz·in < G2(0) with LOAD = 0.195 in m3 (2701 oz·in): limit 0.1526 (E000-V01)."""
    assert R.holding_limit_load(R.PUBLISHED) == pytest.approx(
        (14.4 * 150 / 0.91 - (0.268 * 10 + 0.041 * 10) * 386.4) / (386.4 * 20), rel=1e-12)
    assert R.holding_limit_load(R.PUBLISHED) < 0.195


def test_delay_algorithm_removes_reverse_motion_unloaded():
    ch = R.choose_delay3(R.PUBLISHED)
    assert ch["feasible"] and 0.0 < ch["delay3_s"] < 0.2
    m0 = R.metrics(R.run(R.PUBLISHED))
    m1 = R.metrics(R.run(R.PUBLISHED, delay3=ch["delay3_s"]))
    assert m0["joint2_min_position"] < -0.01
    assert abs(m1["joint2_min_position"]) <= 1e-3
    assert m1["move_time_s"] <= m0["move_time_s"] + 1e-3


def test_delay_algorithm_predicts_no_delay_for_move_3():
    """Move #3 (LINK3 against gravity while LINK2 goes down): JOINT3's reaction helps JOINT2."""
    ch = R.choose_delay3(R.PUBLISHED, gravity=True, targets=[1.0, -1.0, 1.0])
    assert ch["delay3_s"] == 0.0 and ch["feasible"]


def _args(**kw):
    base = dict(load=0.0, gravity=False, set=[], params="published", json=True, step=None, delay3=0.0,
                duration=0.45, plots=None, video=None)
    base.update(kw)
    return argparse.Namespace(**base)


def test_cli_run_schema_and_bad_values():
    out = R.run_cli(_args(step="1,-1,0.5"))
    assert out["system"] == "revolute"
    for k in ("move_time_s", "settle_time_s", "overshoot", "steady_state_error"):
        assert k in out["metrics"]
    assert len(out["metrics"]["settle_time_s"]) == 3
    assert out["params"]["step"] == [1.0, -1.0, 0.5]
    for bad in (dict(load=-0.1), dict(load=float("nan")), dict(step="1,2"), dict(step="a,b,c"), dict(delay3=-1.0),
                dict(set=["Nope=1"]), dict(set=["Kt=-3"]), dict(params="other")):
        with pytest.raises(ParameterError):
            R.run_cli(_args(**bad))


def test_critical_load_cli_passes_delay3_to_every_probe_and_has_no_load_option(monkeypatch):
    """`critical-load revolute --delay3 S` searches with JOINT3's step delayed in every probe (it used
    to be parsed and dropped); `--load` is what the search finds, so the command does not take it."""
    from mjarm import cli

    seen = []
    real_run = R.run

    def spy(p, **kw):
        seen.append(kw.get("delay3"))
        return real_run(p, **kw)

    monkeypatch.setattr(R, "run", spy)
    ns = argparse.Namespace(gravity=False, set=[], params="published", json=True, step=None, delay3=0.15,
                            probes=1, criterion=None, joints="1,2,3")
    out = R.critical_load_cli(ns)
    assert out["delay3"] == 0.15 and seen and set(seen) == {0.15}
    assert out["evaluations"] == len(seen)
    with pytest.raises(ParameterError, match="--criterion"):
        R.critical_load_cli(argparse.Namespace(**{**vars(ns), "criterion": "settle"}))
    for bad in ("0", "4", "1,x", ""):
        with pytest.raises(ParameterError, match="--joints"):
            R.critical_load_cli(argparse.Namespace(**{**vars(ns), "joints": bad}))
    with pytest.raises(SystemExit) as ex:
        cli.main(["critical-load", "revolute", "--load", "0.1"])
    assert ex.value.code == 2
