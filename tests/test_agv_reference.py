"""Seed 004 (AGV Agilino): the analytic reference — closed forms, special cases, published numbers.

Published values cite seed 004 (OCR of the thesis excerpt) by equation / table.  Tolerances:
* ``EXACT`` (1e-12): the same formula two ways (algebraic identities, modal vs python-control);
* ``HALF_ULP`` of a printed number: a recomputation must round to the printed digits;
* looser ones say why next to them.
"""
import math

import control as ct
import numpy as np
import pytest

from mjarm.reference import agv as ref

EXACT = 1e-12
M, J, R, N = 57.9, 3.78, 0.1, 25                      # seed 004 §7.1, eq 7.4 text, after eq 7.14
JGB, JM, KW = 1.387e-4, 1.89e-4, 0.095                  # eq 7.16 text, eq 7.22
TM, TA = 4e-3, 2.73e-3                                  # eq 7.19 text


def test_half_track_from_printed_inertias():
    # eq 7.14 (Jc = -6.45e-3, three digits) gives b1 = 0.25 m; eq 7.13 (Jb = 0.3, one digit) must
    # contain it within its rounding interval [0.25, 0.35)
    b1 = ref.half_track_from_Jc(-6.45e-3, M, J, R)
    assert b1 == pytest.approx(0.25, abs=1e-12)
    lo, hi = ref.half_track_from_Jb(0.35, M, J, R), ref.half_track_from_Jb(0.25, M, J, R)
    assert lo < b1 < hi
    Jb, Jc = ref.Jb_Jc(M, J, R, b1)
    assert round(Jb, 1) == 0.3 and Jc == pytest.approx(-6.45e-3, abs=5e-6)
    # eq 7.16: the printed Jt is the printed (rounded) Jb / n^2 + JGB + JM
    assert 0.3 / N**2 + JGB + JM == pytest.approx(8.077e-4, abs=5e-8)


def test_wheel_dynamics_special_cases():
    b1 = 0.25
    Mphi, tn = ref.wheel_dynamics(np.array([3.0, -1.0]), M=M, J=J, R=R, b1=b1)
    Jb, Jc = ref.Jb_Jc(M, J, R, b1)
    np.testing.assert_allclose(Mphi, [[Jb, Jc], [Jc, Jb]], rtol=0, atol=EXACT)
    np.testing.assert_allclose(tn, 0.0, atol=EXACT)       # no velocity products with xm = ym = 0 (eq 7.12)
    # spin in place with the mass centre ahead: both wheels push the centripetal force -M xm w^2
    xm, w = 0.2, 0.7
    pl, pr = ref.wheel_speeds(0.0, w, R=R, b1=b1)
    _, tn = ref.wheel_dynamics(np.array([float(pl), float(pr)]), M=M, J=J, R=R, b1=b1, xm=xm)
    assert tn.sum() / R == pytest.approx(-M * xm * w**2, rel=EXACT)


@pytest.mark.parametrize("seed", range(5))
def test_wheel_mass_matrix_is_the_kinetic_energy(seed):
    # 1/2 phi'^T Mphi phi' must equal 1/2 M |v_G|^2 + 1/2 J w^2 of the block (eq 7.1 kinematics)
    rng = np.random.default_rng(seed)
    xm, ym, b1 = rng.uniform(-0.4, 0.4), rng.uniform(-0.2, 0.2), rng.uniform(0.15, 0.4)
    ph = rng.normal(size=2) * 10
    Mphi, _ = ref.wheel_dynamics(ph, M=M, J=J, R=R, b1=b1, xm=xm, ym=ym)
    v, w = ref.body_velocity(ph[0], ph[1], R=R, b1=b1)
    vg = np.array([v - w * ym, w * xm])                       # body-frame velocity of the mass centre
    assert 0.5 * ph @ Mphi @ ph == pytest.approx(0.5 * M * vg @ vg + 0.5 * J * w**2, rel=1e-12)


def test_motor_constants_reproduce_eq_7_18():
    Ra, La = ref.motor_electrical(8.077e-4, KW, KW, TM, TA)
    P = ref.motor_plant(Jt=8.077e-4, Ra=Ra, La=La, Kw=KW, Km=KW)
    Pp = ref.plant(KW, TM, TA, form="printed")
    num = np.asarray(P.num[0][0]) / P.den[0][0][-1]
    den = np.asarray(P.den[0][0]) / P.den[0][0][-1]
    np.testing.assert_allclose(den, np.asarray(Pp.den[0][0]) / Pp.den[0][0][-1], rtol=1e-12)
    np.testing.assert_allclose(num, np.asarray(Pp.num[0][0]) / Pp.den[0][0][-1], rtol=1e-12)
    # the factored form adds tau_arm s to the linear term (that is the whole difference)
    Pf = ref.plant(KW, TM, TA, form="factored")
    df = np.asarray(Pf.den[0][0])
    np.testing.assert_allclose(df, [TM * TA, TM + TA, 1.0], rtol=1e-12)


def test_network_readings():
    C2 = ref.controller(2, reading="corner")
    # lag networks of ratio 4 each: in band (1 << w << ... ) the gain is Kcw/(16 w); DC of s*C = Kcw
    w = 10.0
    assert abs(C2(1j * w)) == pytest.approx(23.75 / 16 / w, rel=1e-3)   # corners at <= 0.004 rad/s
    assert abs((C2 * ct.tf("s"))(1e-9j)) == pytest.approx(23.75, rel=1e-4)
    printed = ref.controller(2, reading="printed")
    assert abs(printed(1j * 1e5)) * 1e5 == pytest.approx(23.75 * 16, rel=1e-2)   # printed = two leads
    prod = ref.controller_sections(2)
    tot = prod[0] * prod[1] * prod[2]
    for wq in (0.01, 1.0, 100.0):
        assert tot(1j * wq) == pytest.approx(C2(1j * wq), rel=1e-12)


def test_requirements_eq_7_25_to_7_28():
    rq = ref.requirements()
    # seed 004 eqs 7.22, 7.25-7.28 (printed values, half a unit of their last digit)
    assert rq["Kcw_min"] == pytest.approx(23.75, abs=0.005)
    assert rq["zeta"] == pytest.approx(0.82, abs=0.01)
    assert rq["wnr"] == pytest.approx(22.56, abs=0.005)
    assert rq["wns"] == pytest.approx(9.47, abs=0.005)
    assert rq["Sp"] == pytest.approx(1.2117, abs=5e-5)
    assert rq["Tp_formula"] == pytest.approx(1.074, abs=5e-4)
    assert rq["wc"] == pytest.approx(12.9, abs=0.05)
    assert rq["GMS"] == pytest.approx(5.72, abs=0.005) and rq["PMS"] == pytest.approx(48.74, abs=0.005)
    assert rq["GMT"] == pytest.approx(1.93, abs=0.005) and rq["PMT"] == pytest.approx(55.49, abs=0.005)


def test_sp_tp_formulas_against_the_prototype():
    # the Sp formula of eq 7.26 is the exact |S| peak of the prototype (grid of 2e5 points: 1e-4)
    for z in (0.3, 0.6, 0.826):
        rq_sp = ref.requirements(overshoot=math.exp(-math.pi * z / math.sqrt(1 - z**2)))["Sp"]
        assert rq_sp == pytest.approx(ref.sp_of_prototype(z), rel=1e-4)
    # the Tp formula holds only below zeta = 1/sqrt(2); at the design's zeta = 0.826 the peak is 1
    w = np.logspace(-3, 3, 200001)
    for z, peak in ((0.5, 1 / (2 * 0.5 * math.sqrt(0.75))), (0.826, 1.0)):
        T = np.abs(1 / (1 - w**2 + 2j * z * w))
        assert T.max() == pytest.approx(peak, rel=1e-6)


def test_step_metrics_closed_forms():
    tau = 0.1
    t = np.linspace(0, 2, 200001)
    sm = ref.step_metrics(t, 1 - np.exp(-t / tau))
    assert sm.overshoot_pct == 0
    assert sm.tr_10_90 == pytest.approx(tau * math.log(9), rel=1e-6)
    assert sm.ts_2pct == pytest.approx(tau * math.log(50), abs=2e-5)   # grid 1e-5 s
    z, wn = 0.3, 10.0
    L = wn**2 / (ct.tf("s") * (ct.tf("s") + 2 * z * wn))
    tt, y = ref.closed_loop_step(L, t_end=3.0, n=300001)
    assert ref.step_metrics(tt, y).overshoot_pct == pytest.approx(100 * math.exp(-math.pi * z / math.sqrt(1 - z**2)),
                                                                  rel=1e-6)


def test_modal_step_equals_python_control():
    L = ref.controller(2) * ref.plant(KW, TM, TA)
    t, y = ref.closed_loop_step(L, t_end=1.0, n=1001)
    r = ct.step_response(ct.feedback(L, 1), t)
    np.testing.assert_allclose(y, np.squeeze(r.outputs), atol=1e-9)


def test_margins_equal_python_control_for_the_continuous_loops():
    for which in (1, 2):
        L = ref.controller(which) * ref.plant(KW, TM, TA, form="factored")
        gm, pm, _, wc = ct.margin(L)
        mg = ref.margins(L)
        assert mg["pm_deg"] == pytest.approx(pm, abs=1e-6)
        assert mg["gm_db"] == pytest.approx(20 * math.log10(gm), abs=1e-6)
        assert mg["wc"] == pytest.approx(wc, rel=1e-6)


def test_table_7_3_frequency_entries_need_factored_plant_and_corner_reading():
    # Table 7.3 (seed 004): wc 15.6 rad/s, GM 31.9 dB, PM 83.9 deg, Sp 0.71 dB, Tp 0.0018 dB
    mf = ref.margins(ref.controller(2) * ref.plant(KW, TM, TA, form="factored"))
    assert mf["wc"] == pytest.approx(15.6, abs=0.05) and mf["gm_db"] == pytest.approx(31.9, abs=0.05)
    assert mf["sp_db"] == pytest.approx(0.71, abs=0.005) and mf["tp_db"] == pytest.approx(0.0018, abs=5e-5)
    assert mf["pm_deg"] == pytest.approx(83.9, abs=0.1)    # 83.99: E004-04 (rounding band [83.91, 84.07])
    mp = ref.margins(ref.controller(2) * ref.plant(KW, TM, TA, form="printed"))
    assert abs(mp["gm_db"] - 31.9) > 4                       # the printed plant does not give Table 7.3
    ml = ref.margins(ref.controller(2, reading="printed") * ref.plant(KW, TM, TA, form="factored"))
    assert ml["wc"] > 150                                    # the printed (lead) networks do not slow the loop


def test_sampled_loop_is_the_hold_delay_approximation():
    # At Ts = 50 ms the plant poles vanish: P(z) ~ (1/Kw)/z, and in band Gcw2 ~ Kcw/16 * Ts/(z - 1)
    # (forward Euler): closed-loop poles ~ roots of z^2 - z + K, K = Kcw Ts /(16 Kw).  Errors of this
    # approximation: lag corners (<= 0.004 rad/s * Ts) and e^(-250 Ts) -> 2e-3 on the poles.
    Ts = 0.05
    L = ref.sampled_loop(ref.plant(KW, TM, TA), ref.controller(2), Ts, method="euler")
    poles = ct.feedback(L, 1).poles()
    K = 23.75 * Ts / (16 * KW)
    approx = np.roots([1, -1, K])
    dom = sorted(poles, key=lambda p: -abs(p.imag))[:2]
    for a in approx:
        assert min(abs(np.asarray(dom) - a)) < 2e-3


def test_steady_ramp_error_closed_form():
    # type-1 loop Kcw/s * motor: e(inf) = R0 / Kv; checked against the simulated error of loop 1
    Ra, La = ref.motor_electrical(8.077e-4, KW, KW, TM, TA)
    L = ref.controller(1) * ref.plant(KW, TM, TA)
    t = np.linspace(0, 2.0, 20001)
    e = ref.ramp_error_linear(L, 250.0, t)
    assert e[-1] == pytest.approx(ref.steady_ramp_error(R0=250, Kcw=23.75, Kw=KW, Km=KW, Ra=Ra), rel=1e-6)
    # loop 2: in band its gain is 16x lower, so after a 0.5 s ramp the error is ~R0*16/(Kcw/Kw)
    e2 = ref.ramp_error_linear(ref.controller(2) * ref.plant(KW, TM, TA), 250.0, np.linspace(0, 0.5, 5001))
    assert e2[-1] == pytest.approx(16.0, rel=0.01)      # 1 %: the plant lag and the unfinished transient


def test_lap_closes_and_turns_two_pi():
    lap = ref.Lap()
    t = np.linspace(0, lap.duration, 400001)
    v, w, _, _ = lap(t)
    x, y, th = ref.integrate_pose(t, v, w)
    assert th[-1] == pytest.approx(2 * math.pi, abs=1e-6)    # trapezoid rule on piecewise-linear w: ~exact
    assert math.hypot(x[-1], y[-1]) < 1e-4                   # grid 6e-5 s x 0.3 m/s
    rng = np.random.default_rng(0)
    for tq in rng.uniform(0, lap.duration, 50):
        assert lap.scalar(tq) == pytest.approx(tuple(a[0] for a in lap(tq)), abs=1e-12)


def test_matched_discretization_maps_poles():
    C = ref.controller(2)
    Cz = ref.discretize(C, 0.05, "matched")
    # poles within 5e-5 of z = 1: root-finding on the polynomial is ill-conditioned (~sqrt(eps)), so
    # check that the mapped poles z = e^{pT} are zeros of the denominator to rounding (1e-12)
    den = np.asarray(Cz.den[0][0], float)
    for p in C.poles():
        assert abs(np.polyval(den, np.exp(p * 0.05))) / np.abs(den).sum() < 1e-12
    with pytest.raises(ValueError):
        ref.discretize(C, 0.05, "no-such-method")
