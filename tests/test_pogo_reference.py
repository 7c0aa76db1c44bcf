"""The pogo reference (numpy/scipy only) against closed forms: no MuJoCo here.

Tolerances:
* FORM_ATOL = 1e-9 rad: the report's equations and the Lagrange derivation are the same ODE when the
  perpendicular wheels get the report's inertia; DOP853 at rtol 1e-11 keeps both to ~1e-10.
* ENERGY_RTOL = 1e-7: energy balance E(t) + ∫R·i² dt = E(0) along a DOP853 run (rtol 1e-11);
  the trapezoid quadrature of the dissipation at 1 ms over a 5 s run is good to ~1e-8 of E.
* SMALL_SWING_RTOL = 1e-4: at 0.5° amplitude the pendulum period exceeds the linear one by
  θ0²/16 ≈ 5e-6; 1e-4 leaves room for the zero-crossing interpolation at 1 ms sampling.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from mjarm.reference import pogo as ref

FORM_ATOL = 1e-9
ENERGY_RTOL = 1e-7
SMALL_SWING_RTOL = 1e-4
C = ref.Constants(kappa=8.0, mw=0.26)


def test_reference_imports_no_mujoco():
    import ast
    import inspect
    tree = ast.parse(inspect.getsource(ref))
    names = {a.name for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom)) for a in n.names}
    mods = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert not any("mujoco" in x for x in names | {m or "" for m in mods})
    assert not any(x.startswith(("mjarm", ".")) for x in {m or "" for m in mods} if x)


def test_appendix_formulas_by_hand():
    # Ipa = (1/4+1/12)·1·0.35² + (1/12)·1·0.1² + 0.6·0.35² + 3·0.52·0.1² + 2·0.52·0.35²
    ipa = (1 / 3) * 0.1225 + 0.01 / 12 + 0.6 * 0.1225 + 3 * 0.52 * 0.01 + 2 * 0.52 * 0.1225
    assert C.Ipa == pytest.approx(ipa, rel=1e-15)
    assert C.mp == pytest.approx(0.5 + 0.52 + 0.52 + 0.6, rel=1e-15)
    assert C.Imc == pytest.approx(0.52 * 0.01, rel=1e-15)
    assert C.Imc / C.Ipa == pytest.approx(0.0201, abs=1e-4)     # the report's optimum ratio ≈ 0.02
    assert C.no_load_speed == pytest.approx(8790 * math.pi / 30, rel=1e-15)


def test_report_form_equals_lagrange_with_the_reports_inertia():
    x0 = [math.radians(160), 0.0, 0.0, 0.0, 0.0]
    t = np.linspace(0, 3, 301)
    a = ref.integrate(C, x0, t, volts=0.0, form="report")
    b = ref.integrate(C, x0, t, volts=0.0, form="lagrange", c_perp=C.c_rr)
    np.testing.assert_allclose(a, b, rtol=0, atol=FORM_ATOL)
    A, J, G = C.lagrange_terms(C.c_rr)
    assert A == pytest.approx(C.Ipa, rel=1e-14) and G == pytest.approx(C.mp * C.g * C.l, rel=1e-14)


def test_first_principles_inertia_differs_by_two_and_a_half_mm_rr2():
    A_fp, _, _ = C.lagrange_terms()          # c_perp = 1/2
    assert C.Ipa - A_fp == pytest.approx(2.5 * C.mm * C.Rr ** 2, rel=1e-12)


@pytest.mark.parametrize("form", ["report", "lagrange"])
def test_energy_balance_along_a_shorted_swing(form):
    x0 = [math.radians(160), 0.0, 0.0, 0.0, 0.0]
    t = np.linspace(0, 5, 5001)
    x = ref.integrate(C, x0, t, volts=0.0, form=form)
    A, J, G = C.lagrange_terms(None if form == "lagrange" else C.c_rr)
    a1, w1, w2, i = x[:, 0], x[:, 2], x[:, 3], x[:, 4]
    E = 0.5 * (A + J) * w1 ** 2 + J * w1 * w2 + 0.5 * J * w2 ** 2 + G * np.cos(a1) + 0.5 * C.L * i ** 2
    diss = np.concatenate([[0.0], np.cumsum(0.5 * (C.R * i[1:] ** 2 + C.R * i[:-1] ** 2) * np.diff(t))])
    np.testing.assert_allclose(E + diss, E[0], rtol=0, atol=ENERGY_RTOL * abs(E[0]))
    assert diss[-1] > 1e-3 * abs(E[0])     # the shorted motor does dissipate


def test_small_swing_without_motor_coupling_is_a_pendulum():
    c = dataclasses.replace(C, kappa=1e-9)       # no coupling: the wheel spins freely
    for form, A in (("report", C.Ipa), ("lagrange", C.lagrange_terms()[0])):
        t = np.arange(0, 10, 1e-3)
        x = ref.integrate(c, [math.pi - math.radians(0.5), 0, 0, 0, 0], t, form=form)
        f, _ = ref.crossing_frequency(t, x[:, 0], math.pi)
        assert f == pytest.approx(math.sqrt(C.mp * C.g * C.l / A) / (2 * math.pi), rel=SMALL_SWING_RTOL)


def test_linear_model_is_the_jacobian_of_the_equations():
    for about, a in (("upright", 0.0), ("hanging", math.pi)):
        A, B = ref.linear_model(C, about=about)
        x = np.array([a, 0, 0, 0, 0.0])
        eps = 1e-7
        J = np.column_stack([(ref.rhs_report(0, x + eps * e, C, 0.0) - ref.rhs_report(0, x - eps * e, C, 0.0))
                             / (2 * eps) for e in np.eye(5)])
        np.testing.assert_allclose(A, J, rtol=0, atol=1e-6 * np.abs(A).max())
        dv = (ref.rhs_report(0, x, C, 1e-3) - ref.rhs_report(0, x, C, -1e-3)) / 2e-3
        np.testing.assert_allclose(B[:, 0], dv, rtol=1e-9, atol=1e-12)


def test_third_order_model_is_the_limit_of_vanishing_inductance():
    c = dataclasses.replace(C, L=1e-8)
    ev5 = np.sort_complex(np.linalg.eigvals(ref.linear_model(c)[0]))
    ev3 = np.sort_complex(np.linalg.eigvals(ref.linear_model(C, with_current=False)[0]))
    slow = ev5[np.abs(ev5) < 1e3]
    slow = slow[np.abs(slow) > 1e-6]           # drop α2's zero eigenvalue (absent in the 3rd-order model)
    np.testing.assert_allclose(np.sort_complex(slow), ev3, rtol=1e-5)


def test_report_dft_bins_and_the_adjacent_report_values():
    """0.74 and 0.78 Hz fall in adjacent bins of appendix C's axis f = Fs/2·linspace(0, 1, NFFT/2)."""
    t = np.arange(401) / 20.0
    bin_hz = 10.0 / 255.0
    peaks = []
    for f0 in (0.74, 0.78):
        f, amp, fp = ref.report_dft(180.0 + 10.0 * np.sin(2 * math.pi * f0 * t))
        assert abs(f[1] - f[0] - bin_hz) < 1e-15
        assert abs(fp - f0) <= bin_hz / 2 + 1e-12
        peaks.append(round(fp / bin_hz))
    assert peaks[1] - peaks[0] == 1


def test_crossing_frequency_of_a_sine():
    t = np.arange(0, 20, 1e-3)
    f, n = ref.crossing_frequency(t, np.sin(2 * math.pi * 0.8123 * t + 0.3), 0.0)
    assert f == pytest.approx(0.8123, rel=1e-6) and n == 16


def test_bisection_follows_the_appendix_algorithm():
    thr = np.array([7.3, 0.2, 45.0, 95.0])
    a, n = ref.bisect_max_angle(lambda a0: a0 <= thr, np.zeros(4), np.full(4, 90.0), 0.5)
    assert n == 8                                   # 90/2^8 = 0.35 < 0.5 ≤ 90/2^7
    step = 90.0 / 2 ** 8
    np.testing.assert_allclose(a[:3], np.floor(thr[:3] / step) * step)
    assert a[3] == 90.0 - step                      # never tests b = 90 itself


def test_batch_rk4_agrees_with_dop853():
    c = C
    for a0, V in ((math.radians(9.0), 24.0), (math.radians(10.0), 24.0)):
        ymin = ref.batch_rk4(np.array([a0]), Ipa=c.Ipa, mpgl=c.mp * c.g * c.l, Imc=c.Imc, kt=c.kappa * c.Km,
                             R=c.R, L=c.L, volts=V, duration=1.0, h=5e-4, stop_below=-10.0)
        t = np.linspace(0, 1, 2001)
        x = ref.integrate(c, [a0, 0, 0, 0, 0], t, volts=V)
        assert ymin[0] == pytest.approx(x[:, 0].min(), abs=1e-6)
