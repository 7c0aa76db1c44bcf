"""Revolute arm: the ch. IX experiments against the thesis (long runs are @pytest.mark.slow).

Tolerances: ±5 % on the thesis' critical loads (the issue's acceptance band; the thesis brackets
them with figure pairs 0.01 apart, e.g. 0.18/0.19, so its own resolution is ±3 %); 0.003 oz·s²/in on
the holding-limit check (the k-section's bracket is ±0.001 and the limit is a static estimate);
15 s for the quick experiment (the issue's budget).
"""
import time
from pathlib import Path

import numpy as np
import pytest

from _judged import assert_judged
from mjarm import registry
from mjarm.registry import ExperimentContext
from mjarm.systems import revolute as R

# The revolute comparisons that are open (issue 3), each with its erratum; any other mismatch fails.
OPEN_MISMATCHES = {
    "revolute.gravity.move_time": "E000-V05",
    "revolute.gravity.joint2_reverse": "E000-V05",
    "revolute.variants.cos.gravity.move_time": "E000-V05",
    "revolute.move3.critical_load": "E000-V09",
    "revolute.move3.listing_as_printed.critical_load": "E000-V09",
}


def test_quick_experiment_runs_fast_and_writes_its_three_plots(tmp_path):
    registry.load_all()
    e = registry.EXPERIMENTS["revolute.unloaded"]
    assert e.quick
    t0 = time.perf_counter()
    res = e.func(ExperimentContext(out_dir=tmp_path, quick=True, plots=True))
    assert time.perf_counter() - t0 < 15.0
    assert len(res.figures) == 3 and all(Path(f["path"]).is_file() for f in res.figures)
    assert {c.id: c.status for c in res.comparisons}["revolute.unloaded.move_time"] == "match"
    for name, cv in res.crossval.items():
        assert cv["max_error"] <= cv["tolerance"], name


@pytest.mark.slow
@pytest.mark.parametrize("label,scale,thesis", [
    ("nominal", {}, 0.157),
    ("R-10,L+10", dict(R=0.9, L=1.1), 0.185),
    ("R-10,L+10,Kt,Kv+10", dict(R=0.9, L=1.1, Kt=1.1, Kv=1.1), 0.215),
    ("R-10,L+10,Kt,Kv-10", dict(R=0.9, L=1.1, Kt=0.9, Kv=0.9), 0.160)])
def test_critical_loads_within_5_percent(label, scale, thesis):
    """Ch. IX.B.1.a/c: 0.157, 0.185, 0.215, 0.160 oz·s²/in (Figs 9.10, 9.28-9.39)."""
    p = R.PUBLISHED.scaled(**scale) if scale else R.PUBLISHED
    cr = R.critical_load(p, probes=2)
    assert cr["critical_load"] == pytest.approx(thesis, rel=0.05)
    # the joint that overshoots just above it is JOINT1 (the thesis' explanation, Fig. 9.13)
    m = R.metrics(R.run(p, load=cr["bracket"][1] + 0.01))
    assert int(np.argmax(m["overshoot"])) == 0


@pytest.mark.parametrize("label,scale,gravity,thesis", [
    ("nominal", {}, False, 0.157),
    ("R-10,L+10", dict(R=0.9, L=1.1), False, 0.185),
    ("R-10,L+10,Kt,Kv+10", dict(R=0.9, L=1.1, Kt=1.1, Kv=1.1), False, 0.215),
    ("R-10,L+10,Kt,Kv-10", dict(R=0.9, L=1.1, Kt=0.9, Kv=0.9), False, 0.160),
    ("gravity, weight omitted", {}, True, 0.195)])
def test_printed_listing_load_limits_by_joint1_within_2_percent(label, scale, gravity, thesis):
    """E000-V12: the listing as printed (reference replay), judged by JOINT1's overshoot as the text does,
    gives every published load limit within 2 % (ours: +1.1, +0.1, −1.6, −1.7, +0.1 %).  Fast (the replay,
    11 probes of ~0.2 s), so not marked slow."""
    p = R.AS_RUN.scaled(**scale) if scale else R.AS_RUN
    if gravity:
        p = p.replace(load_gravity=0)
    cr = R.critical_load(p, gravity=gravity, kind="carry" if gravity else "overshoot", engine="reference",
                         joints=(0,), probes=2)
    assert cr["critical_load"] == pytest.approx(thesis, rel=0.02)


@pytest.mark.slow
def test_gravity_maximum_load_with_the_payload_weight_is_the_holding_limit():
    """E000-V01: with the weight acting the arm cannot carry more than Kt·Vsat/R allows at θ = 0."""
    cr = R.critical_load(R.PUBLISHED, gravity=True, kind="carry", probes=2)
    assert cr["critical_load"] == pytest.approx(R.holding_limit_load(R.PUBLISHED), abs=0.003)
    no_w = R.critical_load(R.PUBLISHED.replace(load_gravity=0), gravity=True, kind="carry", probes=2)
    assert no_w["critical_load"] > R.holding_limit_load(R.PUBLISHED) + 0.02


@pytest.mark.slow
@pytest.mark.parametrize("kw", [dict(gravity=True), dict(gravity=True, targets=[1.0, -1.0, -1.0])],
                         ids=["unloaded-gravity", "move2"])
def test_delay_algorithm_removes_reverse_motion_without_lengthening(kw):
    ch = R.choose_delay3(R.PUBLISHED, **kw)
    assert ch["feasible"] and ch["delay3_s"] > 0
    m0 = R.metrics(R.run(R.PUBLISHED, duration=0.8, **kw))
    m1 = R.metrics(R.run(R.PUBLISHED, duration=0.8, delay3=ch["delay3_s"], **kw))
    assert abs(m0["joint2_min_position"]) > 0.01
    assert abs(m1["joint2_min_position"]) <= 1e-3
    assert m1["move_time_s"] <= m0["move_time_s"] + 1e-3
    assert max(m1["overshoot"]) <= R.OVERSHOOT_CRITERION_RAD


@pytest.mark.slow
def test_every_experiment_writes_every_plot(tmp_path):
    registry.load_all()
    for eid, e in registry.EXPERIMENTS.items():
        if e.system != "revolute":
            continue
        res = e.func(ExperimentContext(out_dir=tmp_path / eid, quick=False, plots=True))
        assert res.figures, eid
        assert len(res.figures) % 3 == 0, eid          # phase plane, step response, error curves per case
        for f in res.figures:
            assert Path(f["path"]).is_file(), f
        assert_judged(res, "revolute.md", open_mismatches=OPEN_MISMATCHES)
