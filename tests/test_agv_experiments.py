"""Seed 004 (AGV): the registered experiments — every Comparison judged, every errata id documented,
and the closed-loop physics of the long runs (slow) against their analytic predictions."""
from pathlib import Path

import numpy as np
import pytest

from _judged import assert_judged
from mjarm.registry import EXPERIMENTS, ExperimentContext
from mjarm.systems import agv  # noqa: F401  (registers the experiments)

ERRATA = Path(__file__).resolve().parents[1] / "docs" / "errata" / "agv.md"


def _run(name, tmp_path, quick):
    return EXPERIMENTS[f"agv.{name}"].func(ExperimentContext(out_dir=tmp_path, quick=quick, plots=False))


def _check(res):
    """Every comparison matches or is explained by an E004 entry that states its value; crossvals within."""
    assert_judged(res, ERRATA.name)


def test_quick_experiments_registered_and_declared_cheap():
    """The two quick experiments, and their declared cost (the report's scheduling estimate) ≤ 15 s."""
    quick = [e for e in EXPERIMENTS.values() if e.system == "agv" and e.quick]
    assert {e.id for e in quick} == {"agv.design", "agv.sampled"}
    assert sum(e.cost_s for e in quick) <= 15


def test_design_quick(tmp_path):
    res = _run("design", tmp_path, True)
    _check(res)
    by = {c.id: c for c in res.comparisons}
    # Table 7.3's frequency entries match outright under the corner-frequency / factored reading
    for k in ("wc", "GM", "Sp", "Tp", "overshoot", "tr"):
        assert by[f"agv.table73.{k}"].status == "match", k


def test_sampled_quick(tmp_path):
    res = _run("sampled", tmp_path, True)
    _check(res)
    loops = res.metrics["loops"]
    assert all(not v["stable"] for k, v in loops.items() if k.startswith("C1/") and k != "C1/continuous")
    assert loops["C2/backward_diff/delay0"]["pm_deg"] > loops["C2/tustin/delay0"]["pm_deg"] > \
        loops["C2/tustin/delay1"]["pm_deg"]


@pytest.mark.slow
def test_design_full_rounding_bands(tmp_path):
    res = _run("design", tmp_path, False)
    _check(res)
    bands = res.metrics["rounding_bands"]
    # E004-04: every printed Table 7.2 entry is the rounding (half a unit of its last digit) of some
    # value inside the band spanned by the rounding of the printed inputs
    for k, sv in agv.TABLE_72.items():
        lo, hi = bands[1][k]
        h = agv.HALF_ULP["72"][k]
        assert lo - h <= sv <= hi + h, (k, sv, lo, hi)


@pytest.mark.slow
def test_steps_experiment(tmp_path):
    res = _run("steps", tmp_path, False)
    _check(res)
    m = res.metrics
    assert m["C2/continuous/frictionless"]["max_diff_vs_linear"] < 0.005
    assert m["C1/continuous/frictionless"]["max_diff_vs_linear"] < 0.03
    for k in ("C2/sampled/tustin/delay0", "C2/sampled/backward_diff/delay0", "C2/sampled/backward_diff/delay1"):
        assert m[k]["max_diff_vs_discrete_linear_at_samples"] < 1e-3, k


@pytest.mark.slow
def test_ramp_experiment(tmp_path):
    res = _run("ramp", tmp_path, False)
    _check(res)
    c = res.metrics["cases"]
    # loop 1 with viscous friction: R0 (Ra beta + Km Kw)/(Kcw Km) (E004-09), 1 % (transient residue)
    assert c["C1/continuous/friction"]["error_end_of_up_ramp"] == pytest.approx(
        res.metrics["steady_error_with_viscous"], rel=0.01)
    # loop 2: the in-band gain 1/16 -> 16x the bound, as the linear model says (1 %)
    assert c["C2/continuous/frictionless"]["error_end_of_up_ramp"] == pytest.approx(
        res.metrics["C2_linear_error_after_ramp"], rel=0.01)


@pytest.mark.slow
def test_lap_experiment(tmp_path):
    res = _run("lap", tmp_path, False)
    _check(res)
    assert res.metrics["tracking"]["final_position_error"] < 0.05      # 2 cm measured; loop 2 lags on turns
    assert 0 < res.metrics["efficiency_lap"] < res.metrics["efficiency_first_acceleration"] < 1


@pytest.mark.slow
def test_trolley_experiment(tmp_path):
    res = _run("trolley", tmp_path, False)
    _check(res)
    r = res.metrics["runs"]
    k = "rms_speed_error_after_start"
    assert r["trolley/centralized"][k] < 0.05 * r["trolley/controller 2"][k]
    assert r["trolley/centralized"][k] < r["trolley/centralized, load not modelled"][k]
    assert np.isfinite(res.metrics["degradation_factor_after_start"])
    # at 40 kg the wheels roll without slip (soft-contact creep < 1e-3)
    assert r["trolley/controller 2"]["max_slip_w"] < 1e-3
