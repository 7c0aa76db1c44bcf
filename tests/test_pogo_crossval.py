"""MuJoCo pogo against the independent scipy reference, the fast paths against plain loops.

Tolerances:
* Euler is first order in h (the current is exact, the mechanics semi-implicit Euler), so the
  largest angle error against DOP853 must halve with h: ORDER_BAND = [1.8, 2.2] for the ratio of
  errors at h and h/2.  The absolute bounds are C·h with C read off the h = 0.5 ms runs at twice
  their measured values (swing: 4.6e-4 rad → SWING_ATOL = 1e-3 rad; full-voltage run from 5°, 1 s:
  8.5e-3 rad → FULLV_ATOL = 2e-2 rad at 0.5 ms).
* FEAS_ATOL = 0.1°: the fine bisection (0.05°) plus the Euler-vs-RK4 threshold shift (~0.03°).
"""
from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from mjarm.reference import pogo as ref
from mjarm.systems import pogo as P

ORDER_BAND = (1.8, 2.2)
SWING_ATOL = 1e-3
FULLV_ATOL = 2e-2
FEAS_ATOL = 0.1


def _max_angle_error(h, x0, volts, duration):
    m = P.build(P.AS_RUN, timestep=h)
    tr = P.mj_run(m, x0, duration=duration, volts=volts)
    xr = ref.integrate(P.constants(P.AS_RUN), x0, tr.t, volts=volts)
    return float(np.max(np.abs(tr["x"][:, 0] - xr[:, 0])))


@pytest.mark.parametrize("x0,volts,duration,atol", [
    ([math.radians(160), 0, 0, 0, 0], 0.0, 3.0, SWING_ATOL),
    ([math.radians(5), 0, 0, 0, 0], 24.0, 1.0, FULLV_ATOL)])
def test_mujoco_matches_reference_and_converges_first_order(x0, volts, duration, atol):
    e1 = _max_angle_error(5e-4, x0, volts, duration)
    e2 = _max_angle_error(2.5e-4, x0, volts, duration)
    assert e1 < atol
    assert ORDER_BAND[0] < e1 / e2 < ORDER_BAND[1]


def test_grid_rollout_equals_a_plain_step_loop_exactly():
    """Fast path (no sensors, constraint stage off, chunked rollouts) vs mj_step on the full model."""
    kap, mw, V, a0 = 6.0, 0.2, 24.0, math.radians(7.0)
    g = P.GridRollout(P.AS_RUN, [kap], [mw], chunk_s=0.05)
    try:
        y = g.min_angle(np.array([a0]), volts=V, duration=0.6, stop_above=10.0)
    finally:
        g.close()
    m = P.build(P.AS_RUN, kappa=kap, mw=mw)
    d = mujoco.MjData(m)
    d.qpos[m.joint("foot").qposadr[0]] = a0
    d.ctrl[0] = V
    ymin = a0
    chunk = int(round(0.05 / m.opt.timestep))
    for k in range(int(round(0.6 / m.opt.timestep))):
        mujoco.mj_step(m, d)
        ymin = min(ymin, d.qpos[0])
        if ymin <= 0 and (k + 1) % chunk == 0:      # the fast path stops at the end of a decided chunk
            break
    assert ymin <= 0
    assert y[0] == ymin


def test_feasibility_mujoco_equals_reference_on_corner_configurations():
    kw = dict(kappas=[4.0, 10.0], mws=[0.14, 0.34], volts=24.0, fine_deg=0.05)
    a = P.feasibility_map(P.AS_RUN, **kw)
    b = P.feasibility_map(P.AS_RUN, engine="reference", **kw)
    np.testing.assert_allclose(a["fine_angle_deg"], b["fine_angle_deg"], rtol=0, atol=FEAS_ATOL)
    # and the appendix's own bracket arithmetic: coarse values lie on the 90/2^8 grid
    np.testing.assert_allclose(a["max_angle_deg"] / (90 / 256), np.round(a["max_angle_deg"] / (90 / 256)), atol=1e-12)


@pytest.mark.slow
def test_feasibility_map_does_not_depend_on_the_stop_time():
    """2 s is long enough: 4 s gives the same coarse map (reference, whole as-run grid)."""
    a = P.feasibility_map(P.AS_RUN, engine="reference", volts=24.0, fine_deg=None, duration=2.0)
    b = P.feasibility_map(P.AS_RUN, engine="reference", volts=24.0, fine_deg=None, duration=4.0)
    assert np.array_equal(a["max_angle_deg"], b["max_angle_deg"])


def test_closed_loop_batch_equals_single_run_through_simulate():
    """balance_batch (rollouts per Ts, vectorised law) reproduces the simulate() path bit for bit."""
    a0 = 6.0
    tr, law, m = P.run_recovery(P.AS_RUN, a0_deg=a0, duration=0.5)
    b = P.balance_batch(P.AS_RUN, np.array([math.radians(a0)]), 0.0, duration=0.5)
    assert b["final_a1"][0] == tr["x"][-1, 0]


def test_free_swing_frequency_is_the_linear_model_with_amplitude_correction():
    """20° about hanging: f ≈ f_lin·(1 − θ0²/16); 1 % covers the shorted-motor damping's coupling."""
    fs = P.free_swing(P.AS_RUN, duration=10.0)
    f_lin = P.linear_hanging_frequency(P.constants(P.AS_RUN))
    th0 = math.radians(20.0)
    assert fs["f_cross"] == pytest.approx(f_lin * (1 - th0 ** 2 / 16), rel=0.01)
