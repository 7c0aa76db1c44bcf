"""The hydraulic servo drive (seed 002 eqs 2.9-2.11) against closed forms."""
from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from mjarm.reference import flexible_beam as eb
from mjarm.systems import flexible as fx
from mjarm.systems.flexible_hydraulics import HydraulicParams, HydraulicServoDrive

# RK4 on the pressure ODE with h = 0.2 ms: local error ~ (a·K·I·h)^5-scale, far below 1e-7 s in time
LOCKED_TIME_ATOL = 1e-7   # s (0.05 % of one step)


@pytest.mark.parametrize("current", [1.0, 5.0, 15.0])
def test_locked_hub_pressure_step_matches_closed_form(current):
    err, P_end, P_inf = fx.locked_step_error(current, 0.1 if current > 1 else 0.3)
    assert err < LOCKED_TIME_ATOL
    assert P_end <= P_inf


def test_locked_final_pressure_balances_leakage():
    hp = HydraulicParams()
    P = eb.locked_pressure_final(K=hp.K, I=2.0, Ps=hp.Ps, Ctm=hp.Ctm)
    assert hp.K * 2.0 * math.sqrt(hp.Ps - P) == pytest.approx(hp.Ctm * P, rel=1e-9)


def test_reversed_flow_and_saturation():
    hp = HydraulicParams()
    # I < 0: the supply is on the other port, drop P_s + P_L
    assert hp.flow(-3.0, 2e6) == pytest.approx(hp.K * -3.0 * math.sqrt(hp.Ps + 2e6), rel=1e-14)
    assert hp.flow(3.0, 2e6) == pytest.approx(hp.K * 3.0 * math.sqrt(hp.Ps - 2e6), rel=1e-14)
    assert hp.current_for_flow(hp.flow(-4.0, 1e6), 1e6) == pytest.approx(-4.0, rel=1e-12)
    m = fx.physical_model(0.0)
    d = mujoco.MjData(m)
    drv = HydraulicServoDrive(m, params=hp)
    drv.reset(d, 0.0)
    drv.apply(d, 40.0)
    assert drv.current == 15.0
    drv.apply(d, -40.0)
    assert drv.current == -15.0


def test_torque_is_eta_pl_dm_and_state_is_pressure():
    hp = HydraulicParams()
    m = fx.physical_model(0.0)
    d = mujoco.MjData(m)
    drv = HydraulicServoDrive(m, params=hp)
    drv.reset(d, 1.0e6)
    assert d.ctrl[0] == pytest.approx(0.9 * 1.0e6 * 6.2271e-5, rel=1e-14)
    assert drv.state(d).shape == (1,) and drv.state(d)[0] == 1.0e6


def test_drive_holds_the_arm_at_the_static_pressure():
    """Starting from static equilibrium with P_L = hold torque/(η D_m) and the leakage current, the
    arm stays put: hub drift over 0.2 s below 1e-5 rad (leakage is compensated exactly)."""
    m = fx.physical_model(2.115)
    d0 = fx.static_equilibrium(m, 0.0)
    d = mujoco.MjData(m)
    d.qpos[:] = d0.qpos
    hp = fx.hydraulic_params()
    drv = HydraulicServoDrive(m, params=hp)
    P0 = hp.pressure_for_torque(d0.qfrc_bias[0])
    drv.reset(d, P0)
    I = hp.current_for_flow(hp.Ctm * P0, P0)
    for _ in range(1000):
        drv.apply(d, I)
        mujoco.mj_step(m, d)
    assert abs(d.qpos[0]) < 1e-5
    assert np.all(np.isfinite(d.qpos))
