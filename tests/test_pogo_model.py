"""Pogo (seed 003) MJCF model: naming, parameter read-back, mass matrix and motor against the equations.

Tolerances:
* MASS_RTOL = 1e-12: MuJoCo's composite inertia is a handful of floating-point sums of the same
  inertias the report's formula adds (round-off only).
* the dcmotor one-step current is compared with the closed form i = V/R·(1 − e^{−hR/L}) at 1e-13
  relative (MuJoCo's exact activation update under Euler/implicitfast).
* FD_ATOL = 1e-8: centred finite differences (eps 1e-6) of a map that is linear in the current and
  smooth in the angle: truncation ~eps²·|∂³f| ≪ 1e-8.
"""
from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from mjarm.errors import ParameterError
from mjarm.models import model_path
from mjarm.reference import pogo as ref
from mjarm.systems import pogo as P

MASS_RTOL = 1e-12
FD_ATOL = 1e-8


def test_model_files_and_every_element_named():
    for f in ("pogo.xml", "scene.xml", "README.md"):
        assert model_path("pogo", f).is_file()
    m = P.build(P.AS_RUN, scene=True)
    for objtype, n in ((mujoco.mjtObj.mjOBJ_BODY, m.nbody), (mujoco.mjtObj.mjOBJ_JOINT, m.njnt),
                       (mujoco.mjtObj.mjOBJ_GEOM, m.ngeom), (mujoco.mjtObj.mjOBJ_SITE, m.nsite),
                       (mujoco.mjtObj.mjOBJ_ACTUATOR, m.nu), (mujoco.mjtObj.mjOBJ_SENSOR, m.nsensor),
                       (mujoco.mjtObj.mjOBJ_CAMERA, m.ncam)):
        for i in range(1 if objtype == mujoco.mjtObj.mjOBJ_BODY else 0, n):   # body 0 is the world
            assert mujoco.mj_id2name(m, objtype, i), (objtype, i)
    assert m.camera("side").id >= 0
    assert m.key("home").id >= 0
    assert np.all(m.key("home").qpos == 0)


def test_spec_edits_read_back_by_name():
    m = P.build(P.AS_RUN, kappa=6.5, mw=0.2)
    c = P.constants(P.AS_RUN)
    mm = 0.4
    assert m.actuator("motor").gear[0] == 6.5
    assert m.body("wheel").mass[0] == pytest.approx(mm, rel=1e-15)
    assert m.body("module").mass[0] == pytest.approx(c.me + mm, rel=1e-15)
    assert m.body("wheel").inertia[1] == pytest.approx(mm * c.Rr ** 2, rel=1e-15)        # τ·mm·Rr²
    assert m.body("module").inertia[1] == pytest.approx(3 * mm * c.Rr ** 2, rel=1e-15)   # c_rr·mm·Rr²
    km = 24.0 / (8790 * math.pi / 30)
    assert m.actuator("motor").gainprm[0] == 2.45                                         # R
    assert m.actuator("motor").gainprm[1] == pytest.approx(km, rel=1e-15)                 # K = Ke = Kt
    assert m.actuator("motor").dynprm[0] == pytest.approx(0.01, rel=1e-15)                # L/R
    assert list(m.actuator("motor").ctrlrange) == [-24.0, 24.0]
    assert m.opt.gravity[2] == -9.807


def test_bad_values_raise_parameter_error():
    with pytest.raises(ParameterError):
        P.build(P.AS_RUN, kappa=-1.0)
    with pytest.raises(ParameterError):
        P.build(P.AS_RUN, mw=float("nan"))
    with pytest.raises(ParameterError):
        P.AS_RUN.replace(mw=-0.1)
    with pytest.raises(ParameterError):
        P.param_set("nonsense")


def test_param_sets_keep_the_reports_inconsistencies():
    diff = P.AS_RUN.differences(P.PUBLISHED)
    assert diff["kappa_min"] == (4.0, 1.0) and diff["kappa_max"] == (10.0, 40.0)
    assert diff["V_feas"] == (12.0, 24.0)
    for prm in P.AS_RUN.values():
        assert prm.source.startswith("seed 003"), prm.name


@pytest.mark.parametrize("kappa,mw", [(8.0, 0.26), (4.0, 0.14), (10.0, 0.34)])
def test_mass_matrix_and_gravity_equal_the_reports_equations(kappa, mw):
    """M = [[Ipa + Imc, Imc], [Imc, Imc]], bias = (−mp·g·l·sin α1, 0) at random states (M is constant)."""
    m = P.build(P.AS_RUN, kappa=kappa, mw=mw)
    d = mujoco.MjData(m)
    c = P.constants(P.AS_RUN, kappa=kappa, mw=mw)
    Mref = np.array([[c.Ipa + c.Imc, c.Imc], [c.Imc, c.Imc]])
    rng = np.random.default_rng(3)
    M = np.zeros((2, 2))
    for _ in range(20):
        x = np.r_[rng.uniform(-np.pi, np.pi, 2), rng.uniform(-50, 50, 2), 0.0]
        P.set_state(m, d, x)
        mujoco.mj_fullM(m, d, M)
        np.testing.assert_allclose(M, Mref, rtol=MASS_RTOL, atol=0)
        g = c.mp * c.g * c.l
        np.testing.assert_allclose(d.qfrc_bias, [-g * math.sin(x[0]), 0.0], rtol=0, atol=MASS_RTOL * g)


@pytest.mark.parametrize("integrator", ["euler", "implicitfast"])
def test_dcmotor_current_is_integrated_exactly(integrator):
    m = P.build(P.AS_RUN, integrator=integrator, timestep=1e-3)
    d = mujoco.MjData(m)
    P.set_state(m, d, [0.0, 0.0, 0.0, 0.0, 0.0])
    d.ctrl[0] = 24.0
    mujoco.mj_step(m, d)
    i_exact = 24.0 / 2.45 * (1.0 - math.exp(-1e-3 / 0.01))
    assert d.act[0] == pytest.approx(i_exact, rel=1e-13)


def test_dcmotor_current_is_only_approximate_under_rk4():
    """The documented reason for not using RK4: one step of the current is not exact."""
    m = P.build(P.AS_RUN, integrator="rk4", timestep=1e-3)
    d = mujoco.MjData(m)
    P.set_state(m, d, [0.0, 0.0, 0.0, 0.0, 0.0])
    d.ctrl[0] = 24.0
    mujoco.mj_step(m, d)
    i_exact = 24.0 / 2.45 * (1.0 - math.exp(-1e-3 / 0.01))
    assert abs(d.act[0] / i_exact - 1) > 1e-9


def test_transition_fd_equals_the_analytic_linear_model():
    """mjd_transitionFD about upright equals the report's linear model under MuJoCo's Euler step.

    With actearly (dcmotor default) MuJoCo updates the current first, exactly, then the velocity with
    the new current, then the position with the new velocity:
    i⁺ = e·i + (1−e)/R·(V − κK·α̇2), v⁺ = v + h·(G·q + b·i⁺), q⁺ = q + h·v⁺, e = exp(−hR/L),
    with G and b the α1 and i columns of the continuous linear model (ref.linear_model).
    """
    for kappa, mw in ((8.0, 0.26), (5.0, 0.3)):
        m = P.build(P.AS_RUN, kappa=kappa, mw=mw)
        d = mujoco.MjData(m)
        P.set_state(m, d, [0.0, 0.0, 0.0, 0.0, 0.0])
        A = np.zeros((5, 5))
        B = np.zeros((5, 1))
        mujoco.mjd_transitionFD(m, d, 1e-6, 1, A, B, None, None)
        c = P.constants(P.AS_RUN, kappa=kappa, mw=mw)
        Ac, Bc = ref.linear_model(c)
        h = m.opt.timestep
        e = math.exp(-h * c.R / c.L)
        Ai = np.zeros((5, 5))
        Ai[4, 4], Ai[4, 3] = e, -(1 - e) / c.R * c.kappa * c.Km       # i⁺ row
        Bi = np.zeros((5, 1))
        Bi[4, 0] = (1 - e) / c.R
        Av = np.zeros((5, 5))
        Av[2:4, 2:4] = np.eye(2)
        Av[2:4] += h * (Ac[2:4, :4] @ np.eye(4, 5)) + h * np.outer(Ac[2:4, 4], Ai[4])
        Bv = h * np.outer(Ac[2:4, 4], Bi[4])
        Ad = np.zeros((5, 5))
        Ad[0:2] = np.eye(5)[0:2] + h * Av[2:4]
        Ad[2:4] = Av[2:4]
        Ad[4] = Ai[4]
        Bd = np.zeros((5, 1))
        Bd[0:2] = h * Bv
        Bd[2:4] = Bv
        Bd[4] = Bi[4]
        np.testing.assert_allclose(A, Ad, rtol=0, atol=FD_ATOL)
        np.testing.assert_allclose(B, Bd, rtol=0, atol=FD_ATOL)
        # and (A_d − I)/h tends to the continuous model at first order: halving h halves every entry's error
        # (ratio 1.8-2.2; measured 1.95-2.00), for the entries whose error is above round-off
        m2 = P.build(P.AS_RUN, kappa=kappa, mw=mw, timestep=h / 2)
        d2 = mujoco.MjData(m2)
        P.set_state(m2, d2, [0.0, 0.0, 0.0, 0.0, 0.0])
        A2 = np.zeros((5, 5))
        mujoco.mjd_transitionFD(m2, d2, 1e-6, 1, A2, np.zeros((5, 1)), None, None)
        e1 = np.abs((A - np.eye(5))[:4] / h - Ac[:4])
        e2 = np.abs((A2 - np.eye(5))[:4] / (h / 2) - Ac[:4])
        sel = e1 > 1e-6 * np.abs(Ac).max()
        assert sel.sum() >= 6
        ratio = e1[sel] / e2[sel]
        assert np.all((ratio > 1.8) & (ratio < 2.2)), ratio


def test_no_warnings_under_random_voltages():
    m = P.build(P.AS_RUN)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    rng = np.random.default_rng(0)
    for _ in range(4000):
        d.ctrl[0] = rng.uniform(-24, 24)
        mujoco.mj_step(m, d)
    assert all(d.warning[w].number == 0 for w in range(len(d.warning)))
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.act))


def test_deterministic():
    runs = [P.mj_run(P.build(P.AS_RUN), [0.1, 0, 0, 0, 0], duration=0.3, volts=24.0)["x"] for _ in range(2)]
    assert np.array_equal(runs[0], runs[1])
