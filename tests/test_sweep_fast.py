"""The fast critical-load search of mjarm.batch: predicted, grid-aligned brackets and the settled stop.

Exact-equality tests: the fast search must return the bisection's brackets and values bit for bit.
What it relies on is stated and checked here: (1) the search grid is the bisection's own tree;
(2) any search on the grid that finds the pair (passing point, failing point) returns the same
bracket when the predicate is monotone (checked on synthetic monotone predicates, any prediction);
(3) overshooting is monotone in the payload (probed on a fine grid, slow test); (4) a probe stopped
as settled cannot change its verdict (the overshoot after the stop, run on, stays below half the
criterion).
"""
from __future__ import annotations

import numpy as np
import pytest

from mjarm.batch import RectangularBatch, grid_search, ksection_search, search_grid
from mjarm.errors import ParameterError
from mjarm.moves import lower_end_message, threshold_search
from mjarm.systems import rectangular as R


def _random_params(rng, n):
    return [R.AS_RUN.scaled(Kt=a, Kv=b, R=c, L=d) for a, b, c, d in rng.uniform(0.9, 1.1, (n, 4))]


def test_search_grid_is_the_bisection_tree():
    assert np.array_equal(search_grid(0.0, 2.0, 0.005, 1), np.arange(513) / 256)
    g = search_grid(0.0, 0.4, 0.002, 2)          # the revolute's trisection: 3^5 leaves
    assert g.size == 244 and g[0] == 0.0 and g[-1] == 0.4


@pytest.mark.parametrize("lo,hi,tol,probes", [(0.0, 2.0, 0.005, 1), (0.0, 0.4, 0.002, 2), (0.1, 1.7, 0.01, 3)])
def test_grid_search_equals_threshold_search_for_monotone_predicates(lo, hi, tol, probes):
    """For a monotone predicate (x > θ) the grid search ends on threshold_search's bracket exactly,
    whatever the prediction: right, off by many cells, outside [lo, hi], nan; θ below the first cut
    and beyond hi included."""
    rng = np.random.default_rng(0)
    g = search_grid(lo, hi, tol, probes)
    thetas = np.concatenate([rng.uniform(lo - 0.05, hi + 0.05, 300), g[[0, 1, 2, -2, -1]], [lo - 1, hi + 1]])
    preds = np.concatenate([thetas[:100] + rng.normal(0, 0.003, 100), rng.uniform(lo - 0.5, hi + 0.5, 100),
                            np.full(thetas.size - 200, np.nan)])
    preds[:5] = [-np.inf, np.inf, lo, hi, 1e9]

    def probe(ids, x):
        return x > thetas[ids], {}

    got = grid_search(probe, thetas.size, g, preds)
    full = ksection_search(probe, thetas.size, lo=lo, hi=hi, tol=tol, probes=probes)
    below = 0
    for i, th in enumerate(thetas):
        if lo > 0 and th < lo:          # fails already at the lower end: a failure with its reason, not a value
            below += 1
            with pytest.raises(ParameterError, match="lower end"):
                threshold_search(lambda x: x > th, lambda x: x, lo=lo, hi=hi, tol=tol, probes=probes)
            for res in (got, full):
                assert res["failed"][i] == lower_end_message(lo) and not res["fails_at_hi"][i]
                assert np.isnan(res["lo"][i]) and np.isnan(res["hi"][i])
            continue
        assert i not in got["failed"] and i not in full["failed"]
        ref = threshold_search(lambda x: x > th, lambda x: x, lo=lo, hi=hi, tol=tol, probes=probes)
        assert got["fails_at_hi"][i] == ref["failed_at_hi"] == full["fails_at_hi"][i]
        assert (got["lo"][i], got["hi"][i]) == (ref["lo"], ref["hi"]) == (full["lo"][i], full["hi"][i]), (i, th)
    assert below > 0 or lo == 0
    ok = np.isfinite(preds) & (np.abs(preds - thetas) < np.diff(g).min()) & (thetas >= lo)
    assert ok.sum() > 20
    assert got["evaluations"][ok].max() <= 3          # prediction within a cell: 2 runs (3 across a cell edge)


def test_predicted_search_with_settled_stop_is_bit_identical_to_the_bisection():
    """Random ±10 % samples: critical loads and brackets == the batched bisection (itself == 
    rectangular.critical_load, test_sweep_batch.py), with far fewer physics steps."""
    ps = _random_params(np.random.default_rng(42), 6)
    ref_b = RectangularBatch(ps)
    ref = ref_b.critical_load()
    fast_b = RectangularBatch(ps)
    fast = fast_b.critical_load(search="predicted", settle_stop=True, pilot=3)
    assert np.array_equal(fast["critical_load"], ref["critical_load"])
    assert np.array_equal(fast["bracket"], ref["bracket"])
    assert np.isfinite(ref["critical_load"]).all()
    assert fast_b.sim_steps.sum() < 0.6 * ref_b.sim_steps.sum()


def test_settled_stop_cannot_change_a_verdict():
    """Probes just below, at and just above the critical load run to the end with the settled test
    only recorded: after it first holds, the overshoot never exceeds half the criterion (the bound
    it is built on), so the stopped probe's verdict is the full run's."""
    ps = _random_params(np.random.default_rng(5), 4)
    crit = R.OVERSHOOT_CRITERION_IN
    cases = [(p, load) for p in ps for load in (0.0, 0.4, 0.78, 0.82, 0.86, 0.9, 1.2)]
    rb = RectangularBatch([c[0] for c in cases], nthread=2)
    loads = np.array([c[1] for c in cases])
    rb.set_loads(loads)
    ids = np.arange(len(cases))
    vs = rb.settled_speeds(loads, ids)
    assert (vs > 0).all()
    mv = rb.run_moves(duration=0.12, stop_settled=vs, verify_settled=True)
    fired = np.isfinite(mv.settled_at)
    full_verdict = mv.overshoot.max(axis=1) > crit
    assert fired[~full_verdict].mean() > 0.9               # nearly every passing probe can stop early
    assert np.median(mv.settled_at[fired]) < 0.07           # vs the probe's 0.12 s
    assert np.all(mv.overshoot_after_settled[fired] <= 0.5 * crit)
    # the settled test never holds before an overshooting probe has crossed the criterion
    stop = rb.run_moves(duration=0.12, stop_overshoot=crit, stop_settled=vs)
    assert np.array_equal(stop.overshoot.max(axis=1) > crit, full_verdict)
    assert not np.any(stop.stopped_settled & stop.stopped_early)


@pytest.mark.slow
def test_overshoot_is_monotone_in_the_payload_on_a_fine_grid():
    """The assumption of the predicted search, probed: around each sample's critical load, every
    grid point (2/512 oz·s²/in apart) 12 cells below passes and every one 12 cells above fails, and the
    largest overshoot grows with the payload across the threshold."""
    ps = _random_params(np.random.default_rng(9), 4)
    cl = RectangularBatch(ps).critical_load(search="predicted", settle_stop=True, pilot=3)
    g = search_grid(0.0, 2.0, 0.005, 1)
    cases, loads = [], []
    for p, (lo, hi) in zip(ps, cl["bracket"]):
        k = int(np.searchsorted(g, lo))
        for j in range(k - 12, k + 14):
            cases.append(p)
            loads.append(g[j])
    rb = RectangularBatch(cases, nthread=2)
    rb.set_loads(loads)
    over = rb.run_moves(duration=0.12).overshoot.max(axis=1).reshape(len(ps), -1)
    verdict = over > R.OVERSHOOT_CRITERION_IN
    for row in verdict:
        assert not row[:13].any() and row[13:].all()
    assert np.all(np.diff(over[:, 8:], axis=1) > 0)


@pytest.mark.slow
def test_predicted_search_bit_identical_on_64_samples():
    ps = _random_params(np.random.default_rng(2026), 64)
    ref = RectangularBatch(ps, nthread=2).critical_load()
    fast = RectangularBatch(ps, nthread=2).critical_load(search="predicted", settle_stop=True)
    assert np.array_equal(fast["critical_load"], ref["critical_load"])
    assert np.array_equal(fast["bracket"], ref["bracket"])
