"""Physics tests of the seed-002 flexible link: the thesis' ERLS program and the physical MuJoCo arm.

Tolerances are named and justified where they are defined.  Source values carry their citation.
"""
from __future__ import annotations

import argparse
import math

import mujoco
import numpy as np
import pytest

from mjarm.errors import ParameterError
from mjarm.reference import flexible_beam as eb
from mjarm.reference import flexible_erls as erls
from mjarm.systems import flexible as fx

# printed constants carry 9-10 significant digits: a recomputation agrees to ~1e-9 relative
PRINTED_DIGITS_RTOL = 2e-8
# the printed shape constants make ψ(0) = 1 only to their own rounding (C1·A1 products, ~1e-10)
SHAPE_BC_ATOL = 1e-8
# exact arithmetic identities evaluated in double precision
ROUNDOFF = 1e-11


def test_reference_constants_are_the_paramsets():
    """The numpy reference's defaults are exactly the provenance-carrying ParamSets (defined once)."""
    import dataclasses
    assert fx.program_constants() == erls.ProgramConstants()
    sf = erls.ShapeFunction()
    for name, key in (("C1", "C1"), ("C2", "C2"), ("A1", "A1P"), ("A2", "A2P"), ("b1", "BETA1"), ("b2", "BETA2")):
        assert getattr(sf, name) == fx.PROGRAM.v(key)
    assert erls.G == fx.PROGRAM.v("G")
    assert dataclasses.asdict(fx.hydraulic_params())["K"] == fx.PROGRAM.si("KV")


# ---------------------------------------------------------------------------------------------
# The program's shape function (App. B COMMON /FCDATA/, ch. II.C eqs 2.7-2.8)
# ---------------------------------------------------------------------------------------------
def test_shape_constants_recomputed_from_eq_2_8():
    """C1, C2, A1P, A2P, BETA1, BETA2 follow from β₁L, β₂L of eq. 2.8 and L = 0.9985 m."""
    printed = erls.ShapeFunction()
    ours = erls.ShapeFunction.from_modes(0.9985)
    for name in ("C1", "C2", "A1", "A2", "b1", "b2"):
        assert getattr(ours, name) == pytest.approx(getattr(printed, name), rel=PRINTED_DIGITS_RTOL), name


def test_shape_function_boundary_conditions():
    """ψ is clamped at the hub (x = −L) and, at the tip, has ψ = 1, ψ' = 0 (zero slope!), ψ'' = ψ''' = 0."""
    sf, L = erls.ShapeFunction(), 0.9985
    assert sf.psi(-L) == pytest.approx(0.0, abs=SHAPE_BC_ATOL)
    assert sf.psi(-L, 1) == pytest.approx(0.0, abs=SHAPE_BC_ATOL * 10)
    assert sf.psi(0.0) == pytest.approx(1.0, abs=SHAPE_BC_ATOL)
    assert sf.psi(0.0, 1) == pytest.approx(0.0, abs=SHAPE_BC_ATOL)   # not the clamped-free mode's slope
    assert sf.psi(0.0, 2) == pytest.approx(0.0, abs=ROUNDOFF)
    assert sf.psi(0.0, 3) == pytest.approx(0.0, abs=ROUNDOFF)
    # the clamped-free first mode normalised to a unit tip displacement has tip slope 1.3765/L
    b1L = 1.875104069
    s1 = (math.cosh(b1L) + math.cos(b1L)) / (math.sinh(b1L) + math.sin(b1L))
    phi = lambda x: math.cosh(b1L * x) - math.cos(b1L * x) - s1 * (math.sinh(b1L * x) - math.sin(b1L * x))  # noqa
    dphi = lambda x: b1L * (math.sinh(b1L * x) + math.sin(b1L * x) - s1 * (math.cosh(b1L * x) - math.cos(b1L * x)))  # noqa
    assert dphi(1.0) / phi(1.0) == pytest.approx(1.3765, rel=1e-4)


def test_dqg4_exact_for_degree_seven():
    """IMSL DQG4 (4-point Gauss) integrates x⁷ − 3x⁴ + 2 exactly."""
    f = lambda x: x ** 7 - 3 * x ** 4 + 2  # noqa: E731
    a, b = -0.9985, 0.0
    exact = (b ** 8 - a ** 8) / 8 - 3 * (b ** 5 - a ** 5) / 5 + 2 * (b - a)
    assert erls.dqg4(f, a, b) == pytest.approx(exact, rel=1e-14)


def test_program_stiffness_is_twice_the_euler_bernoulli_frequency():
    """E002-06: with the zero-tip-slope shape, the clamped no-load frequency sqrt(Kn/Mnn) is
    4.52 Hz, about twice Euler-Bernoulli's 2.29 Hz (EB first clamped-free mode)."""
    m = erls.ErlsModel(0.0)
    f_erls = math.sqrt(m.K0 / m.Mnn) / (2 * math.pi)
    beam = fx.Beam.from_params()
    f_eb = eb.clamped_tip_mass_frequencies(beam.EI, beam.rhoA, beam.L, 0, 0, 1)[0] / (2 * math.pi)
    assert f_eb == pytest.approx(2.2947, rel=1e-3)
    assert 1.9 < f_erls / f_eb < 2.0


# ---------------------------------------------------------------------------------------------
# The thesis' controller and model
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("load", [0.0, 2.115, 4.233])
def test_computed_torque_gives_the_commanded_total_acceleration(load):
    """With T = T_req applied exactly (eq. 3.11), Φ̈ = K_p(Φ_d − Φ) − K_v Φ̇ at any state."""
    m = erls.ErlsModel(load, zeta=0.3)
    rng = np.random.default_rng(2)
    for _ in range(20):
        th, thd, V, Vd = rng.uniform(-1, 1), rng.uniform(-2, 2), rng.uniform(-0.2, 0.2), rng.uniform(-1, 1)
        T = m.required_torque(th, thd, V, Vd, 1.0, 4.0, 4.0)[0]
        thdd, Vdd = m.accelerations(th, thd, V, Vd, T)
        phi, phid = th + V / m.c.L, thd + Vd / m.c.L
        want = 4.0 * (1.0 - phi) - 4.0 * phid
        assert thdd + Vdd / m.c.L == pytest.approx(want, abs=1e-9 * max(1.0, abs(T)))


def test_ideal_actuator_total_angle_is_the_critically_damped_response():
    """Closed form: e(t) = e₀ (1 + ωt) e^(−ωt) for Kv = 2ω, Kp = ω² (ideal torque, no hydraulics).
    RK4 at 1 ms on a 1 rad/s loop: truncation ~1e-13; the loop is exactly linear in Φ."""
    run = erls.simulate_thesis(erls.ErlsModel(2.115), kv=2.0, kp=1.0, dt=0.001, method="rk4", hydraulics=False,
                               duration=3.0)
    e0 = 1.0 - run.phi[0]
    closed = 1.0 - e0 * (1 + run.t) * np.exp(-run.t)
    assert np.max(np.abs(run.phi - closed)) < 1e-9


# seed 002, Table 5 (no load): 82.559, 84.041, 89.969 N·m; acceptance: within 0.1 %
@pytest.mark.parametrize("gains,published", [((2.0, 1.0), 82.559), ((4.0, 4.0), 84.041), ((8.0, 16.0), 89.969)])
def test_table5_no_load_row(gains, published):
    run = erls.simulate_thesis(erls.ErlsModel(0.0), kv=gains[0], kp=gains[1], method="rk4")
    assert np.max(np.abs(run.torque_req)) == pytest.approx(published, rel=1e-3)


# seed 002, Table 2 (rad) and App. B XINIT POSO(2) = −0.146064149 m; 5 printed digits → 5e-4
@pytest.mark.parametrize("load,published", [(2.115, -0.14628), (4.233, -0.23155)])
def test_table2_initial_angles_reconstructed(load, published):
    assert erls.table2_initial_deflection(load) / 0.9985 == pytest.approx(published, rel=5e-4)


def test_table2_no_load_magnitude_and_poso2():
    assert abs(erls.table2_initial_deflection(0.0) / 0.9985) == pytest.approx(0.06111, rel=5e-4)
    assert erls.table2_initial_deflection(2.1151) == pytest.approx(-0.146064149, rel=1e-4)


def test_inverse_hydraulics_is_the_one_step_inverse_up_to_its_sqrt_mismatch():
    """REC (3.13) sizes the current with sqrt|P_s − P_Lr| while the valve (2.9) passes
    K·I·sqrt(P_s − P_L): one explicit Euler step of DELT then lands at exactly
    P_Lr + DELT·a·[Q_r (r − 1) + C_tm (P_Lr − P_L)], r = sqrt((P_s − P_L)/(P_s − P_Lr)) —
    the overdrive behind E002-05 (here +8 % of the pressure step)."""
    m = erls.ErlsModel(0.0)
    c = m.c
    PL, thd, T = 5e5, 0.3, 60.0
    I = m.required_current(T, PL, thd)
    P1 = PL + c.DELT * m.pressure_rate(I, PL, thd)
    PLr = T / (c.TE * c.DM)
    Qr = c.DM * thd + c.CTM * PLr + c.VT * (PLr - PL) / (4 * c.BE * c.DELT)
    r = math.sqrt((c.PS - PL) / (c.PS - PLr))
    a = 4 * c.BE / c.VT
    expected = PLr + c.DELT * a * (Qr * (r - 1) + c.CTM * (PLr - PL))
    assert P1 == pytest.approx(expected, rel=ROUNDOFF)
    assert (P1 - PLr) / (PLr - PL) == pytest.approx(0.0826, abs=5e-4)


@pytest.mark.parametrize("load", [0.0, 2.115, 4.233])
def test_mujoco_twin_matches_the_erls_equations_at_random_states(load):
    """MuJoCo's qacc of the twin (point mass on a slide + program gravity as qfrc_applied) equals
    eqs 2.1-2.2 at random states (double-precision round-off, 1e-12 relative)."""
    me = erls.ErlsModel(load, zeta=0.3)
    m = fx.erls_twin_spec(me).compile()
    d = mujoco.MjData(m)
    rng = np.random.default_rng(7)
    for _ in range(25):
        th, thd, V, Vd, T = (rng.uniform(-1, 1), rng.uniform(-2, 2), rng.uniform(-0.2, 0.2), rng.uniform(-1, 1),
                             rng.uniform(-100, 100))
        d.qpos[:], d.qvel[:], d.ctrl[0] = [th, V], [thd, Vd], T
        d.qfrc_applied[:] = fx.erls_twin_forces(me, th, thd, V, Vd)
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(d.qacc, me.accelerations(th, thd, V, Vd, T), rtol=1e-12, atol=1e-12)


def test_mujoco_twin_trajectory_equals_the_reference():
    """Same RK4 scheme, controller evaluated at every stage (mjcb_control): identical to 1e-12 rad."""
    t, phi = fx.run_erls_twin(2.115, kv=4.0, kp=4.0, duration=1.0)
    ref = erls.simulate_thesis(erls.ErlsModel(2.115), kv=4.0, kp=4.0, method="rk4", dt=0.001,
                               hydraulics=False, duration=1.0)
    assert np.max(np.abs(phi - ref.phi)) < 1e-12


def test_4233kg_divergence_comes_from_rec_valve_drop():
    """E002-09: with the Lagrangian payload Coriolis sign the 4.233 kg step diverges; with REC's drop at
    the present pressure it is bounded.  E002-16: with the program's sign (as run) it is bounded too."""
    with pytest.raises((FloatingPointError, ValueError, OverflowError)):
        erls.simulate_thesis(erls.ErlsModel(4.233, load_coriolis="physical"), kv=8.0, kp=16.0, method="rk4")
    for m in (erls.ErlsModel(4.233, consistent_inverse=True, load_coriolis="physical"), erls.ErlsModel(4.233)):
        run = erls.simulate_thesis(m, kv=8.0, kp=16.0, method="rk4")
        assert np.all(np.isfinite(run.phi)) and abs(run.phi[-1] - 1.0) < 0.02


# ---------------------------------------------------------------------------------------------
# Euler-Bernoulli reference
# ---------------------------------------------------------------------------------------------
def test_frequency_equation_reduces_to_eq_2_8():
    """M = J = 0: 1 + cos λ cosh λ = 0 → λ₁, λ₂ of eq. 2.8 (1.875104069, 4.694091133)."""
    lam = eb.clamped_tip_mass_lambdas(0.0, 0.0, 3)
    assert lam[0] == pytest.approx(1.875104069, rel=1e-9)
    assert lam[1] == pytest.approx(4.694091133, rel=1e-9)
    assert lam[2] == pytest.approx(7.854757438, rel=1e-9)


def test_tip_mass_limit_matches_the_spring_mass_estimate():
    """Heavy tip mass, J = 0: ω₁ → sqrt(3EI/L³ / (M + 0.2357 ρAL)) (Rayleigh; exact within 0.1 % at μ = 20)."""
    EI, rhoA, L = 81.3, 4.86, 1.0
    M = 20 * rhoA * L
    w = eb.clamped_tip_mass_frequencies(EI, rhoA, L, M, 0.0, 1)[0]
    assert w == pytest.approx(math.sqrt(3 * EI / L ** 3 / (M + 0.2357 * rhoA * L)), rel=1e-3)


def _hermite_fe_cantilever(EI, rhoA, L, M, J, e, n_el=40):
    """Test-local finite elements (cubic Hermite beam, consistent mass) of the clamped beam with a
    rigid tip body: its mass matrix on (w, w') at the tip is [[M, M e], [M e, J + M e²]] (the centre
    at w + e w').  Returns (K, Mass, f_gravity per g) on the free DOFs; shares no code with
    flexible_beam."""
    h = L / n_el
    ke = EI / h ** 3 * np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                                 [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]])
    me = rhoA * h / 420 * np.array([[156, 22 * h, 54, -13 * h], [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                                    [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h * h, -22 * h, 4 * h * h]])
    fe = rhoA * h * np.array([0.5, h / 12, 0.5, -h / 12])
    nd = 2 * (n_el + 1)
    K, Ms, f = np.zeros((nd, nd)), np.zeros((nd, nd)), np.zeros(nd)
    for i in range(n_el):
        sl = slice(2 * i, 2 * i + 4)
        K[sl, sl] += ke
        Ms[sl, sl] += me
        f[sl] += fe
    Ms[-2:, -2:] += np.array([[M, M * e], [M * e, J + M * e * e]])
    f[-2:] += np.array([M, M * e])
    return K[2:, 2:], Ms[2:, 2:], f[2:]


@pytest.mark.parametrize("M,J,e", [(2.115, 3.03e-3, 0.00794), (4.233, 6.07e-3, 0.00794), (10.0, 0.02, 0.1),
                                   (0.5, 1e-4, -0.05)])
def test_tip_body_offset_frequencies_and_deflection_match_finite_elements(M, J, e):
    """The offset tip body's frequency equation and static deflection (flexible_beam) against 40 cubic
    Hermite elements (error ~h⁴: < 1e-6 on f₁-f₃ here; tolerance 1e-5), including a large offset and
    a negative one (centre inside the beam)."""
    from scipy.linalg import eigh
    EI, rhoA, L, g = 81.30, 4.8638, 0.9985, 9.80665
    K, Ms, f = _hermite_fe_cantilever(EI, rhoA, L, M, J, e)
    w_fe = np.sqrt(eigh(K, Ms, eigvals_only=True)[:3])
    np.testing.assert_allclose(eb.clamped_tip_mass_frequencies(EI, rhoA, L, M, J, 3, e=e), w_fe, rtol=1e-5)
    delta_fe = np.linalg.solve(K, g * f)[-2]
    assert eb.static_tip_deflection(EI, rhoA, L, M, g, e=e) == pytest.approx(delta_fe, rel=1e-9)


def _hermite_cantilever_frequencies(EI, rhoA, L, tip_mass_matrix, n_el=40, n=3):
    """First ``n`` frequencies [rad/s] of a clamped beam of ``n_el`` Hermite-cubic elements (consistent
    mass) with a 2x2 tip mass matrix on the free end's (w, w') — a computation independent of the
    frequency equation in :mod:`mjarm.reference.flexible_beam`."""
    from scipy.linalg import eigh
    h = L / n_el
    k = EI / h ** 3 * np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                                [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]])
    m = rhoA * h / 420 * np.array([[156, 22 * h, 54, -13 * h], [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                                   [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h * h, -22 * h, 4 * h * h]])
    nd = 2 * (n_el + 1)
    K, M = np.zeros((nd, nd)), np.zeros((nd, nd))
    for el in range(n_el):
        K[2 * el:2 * el + 4, 2 * el:2 * el + 4] += k
        M[2 * el:2 * el + 4, 2 * el:2 * el + 4] += m
    M[-2:, -2:] += tip_mass_matrix
    return np.sqrt(eigh(K[2:, 2:], M[2:, 2:], eigvals_only=True, subset_by_index=[0, n - 1]))


FE_FREQ_RTOL = 1e-5    # 40 Hermite elements against the frequency equation (measured 6e-7 on f3)
FE_DROP_ATOL = 1e-5    # the offset's relative frequency drop, the two computations (measured 3e-8)


def test_the_offset_matters_at_the_issues_tolerance():
    """Neglecting the payload plate's 7.9 mm offset moves f₂ and f₃ of the 2.115 kg arm by more than 1 % (the
    acceptance tolerance), so the model carries it (E002-09).  Same tip-inertia M·e² + J_c either way; the
    offset adds the coupling M·e between the tip's deflection and slope.  The drops (0.74 %, 1.30 %, 1.16 %)
    from the frequency equation are checked against a Hermite finite-element beam built here."""
    beam = fx.Beam.from_params()
    load, e = 2.115, fx.payload_offset()
    j_tip = fx.tip_inertia(load)
    old = eb.clamped_tip_mass_frequencies(beam.EI, beam.rhoA, beam.L, load, j_tip, 3)
    new = fx.euler_bernoulli_frequencies(load, 3)
    fe_old = _hermite_cantilever_frequencies(beam.EI, beam.rhoA, beam.L, np.array([[load, 0.0], [0.0, j_tip]]))
    fe_new = _hermite_cantilever_frequencies(beam.EI, beam.rhoA, beam.L,
                                             np.array([[load, load * e], [load * e, j_tip]]))
    np.testing.assert_allclose(fe_old, old, rtol=FE_FREQ_RTOL)
    np.testing.assert_allclose(fe_new, new, rtol=FE_FREQ_RTOL)
    drop = 1 - np.asarray(new) / np.asarray(old)
    np.testing.assert_allclose(drop, 1 - fe_new / fe_old, atol=FE_DROP_ATOL)
    assert drop[0] > 0 and drop[1] > 0.01 and drop[2] > 0.01
    assert fx.payload_offset() == pytest.approx(5 / 16 * 0.0254, abs=2e-6)   # half the 5/8 in plate


# ---------------------------------------------------------------------------------------------
# The physical MuJoCo arm
# ---------------------------------------------------------------------------------------------
EB_RTOL = 0.01   # the issue's acceptance: first three frequencies and static deflection within 1 %


@pytest.mark.parametrize("load", [0.0, 2.115, 4.233])
def test_physical_arm_matches_euler_bernoulli(load):
    beam = fx.Beam.from_params()
    m = fx.physical_model(load)
    e, Jc = fx.payload_offset(), fx.payload_centroidal_inertia(load)
    w_ref = eb.clamped_tip_mass_frequencies(beam.EI, beam.rhoA, beam.L, load, Jc, 3, e=e)
    np.testing.assert_allclose(fx.clamped_frequencies(m, 3), w_ref, rtol=EB_RTOL)
    assert fx.linear_static_deflection(m) == pytest.approx(
        eb.static_tip_deflection(beam.EI, beam.rhoA, beam.L, load, fx.G_PHYS, e=e), rel=EB_RTOL)


def test_convergence_orders_hencky_two_naive_one():
    """Errors fall as N^-p: Hencky bar chain p ≈ 2, naive hinge layout p ≈ 1 (fit 16 → 32)."""
    st = fx.convergence_study(Ns=(16, 32), loads=(2.115,))
    for key in ("f1", "f2", "f3", "static"):
        assert 1.9 < st["orders"]["hencky_2.115"][key] < 2.1, key
        assert 0.85 < st["orders"]["naive_2.115"][key] < 1.1, key


def test_payload_spec_edit_reads_back():
    m = fx.physical_model(4.233)
    tip = m.body("tip").id
    assert m.body_mass[tip] == pytest.approx(4.233, rel=1e-12)
    # about the hinge axis y through the payload's centre, which sits e beyond the tip (XIL(1,2)/M_L);
    # the XML stores the box size with 6 significant digits
    assert m.body_inertia[tip][1] == pytest.approx(fx.payload_centroidal_inertia(4.233), rel=1e-5)
    np.testing.assert_allclose(m.body_ipos[tip], [fx.payload_offset(), 0, 0], atol=1e-8)
    # about the tip: the program's XIL(2,2) + XIL(3,3), scaled with the load
    assert m.body_inertia[tip][1] + 4.233 * fx.payload_offset() ** 2 == pytest.approx(
        (1.77679e-4 + 2.986791e-3) * 4.233 / 2.1151, rel=1e-5)
    assert m.body_mass[m.body("hub").id] == pytest.approx(9.00011451, rel=1e-6)   # 6 digits in the XML
    # rotor ½·m·r² about its axis; r is stored with 6 digits (r² to ≤ 2e-5)
    assert m.body_inertia[m.body("hub").id][2] == pytest.approx(2 * 0.02746713, rel=2e-5)


def test_model_file_is_the_builder_output():
    """models/flexible_link/flexible_link.xml == build_spec() (same masses and stiffnesses)."""
    from mjarm.models import load_spec
    a = load_spec("flexible_link").compile()
    b = fx.build_spec().compile()
    assert a.nq == b.nq == fx.DEFAULT_N + 1
    np.testing.assert_allclose(a.body_mass, b.body_mass, rtol=1e-5)      # the XML keeps 6 digits
    np.testing.assert_allclose(a.jnt_stiffness, b.jnt_stiffness, rtol=1e-5)


def test_model_invariants_named_camera_keyframe_no_warnings():
    from mjarm.models import load_spec
    spec = load_spec("flexible_link")
    m = spec.compile()
    for objtype, n in ((mujoco.mjtObj.mjOBJ_BODY, m.nbody), (mujoco.mjtObj.mjOBJ_JOINT, m.njnt),
                       (mujoco.mjtObj.mjOBJ_GEOM, m.ngeom), (mujoco.mjtObj.mjOBJ_SITE, m.nsite),
                       (mujoco.mjtObj.mjOBJ_ACTUATOR, m.nu), (mujoco.mjtObj.mjOBJ_SENSOR, m.nsensor)):
        for i in range(1 if objtype == mujoco.mjtObj.mjOBJ_BODY else 0, n):
            assert mujoco.mj_id2name(m, objtype, i), (objtype, i)
    assert m.camera("side").id >= 0
    assert m.key("home").id >= 0
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    drive = fx.HydraulicServoDrive(m, params=fx.hydraulic_params())
    drive.reset(d, 0.0)
    rng = np.random.default_rng(0)
    for k in range(2000):
        if k % 50 == 0:
            I = rng.uniform(-15, 15)
        drive.apply(d, I)
        mujoco.mj_step(m, d)
    assert all(d.warning[w].number == 0 for w in range(len(d.warning)))
    assert np.all(np.isfinite(d.qpos))


def test_physical_run_is_deterministic():
    """Same inputs, same trajectory, bit for bit (exact equality; one simulation loop, mjarm.sim)."""
    a = fx.run_physical(2.115, controller="shaped", duration=0.5)
    b = fx.run_physical(2.115, controller="shaped", duration=0.5)
    assert np.array_equal(a.qpos, b.qpos) and np.array_equal(a.current, b.current)


def test_tip_coordinates_of_a_rigid_rotation():
    """Straight beam rotated by θ: V = 0, Φ = θ, tip at L·(cos θ, sin θ)."""
    m = fx.physical_model(0.0)
    d = mujoco.MjData(m)
    d.qpos[0] = 0.7
    d.qvel[0] = 0.3
    mujoco.mj_forward(m, d)
    th, thd, V, Vd, phi = fx.tip_coordinates(m, d)
    assert (th, thd, phi) == pytest.approx((0.7, 0.3, 0.7), abs=1e-12)
    assert abs(V) < 1e-12 and abs(Vd) < 1e-12


def test_tip_rates_are_the_time_derivatives_of_the_tip_coordinates():
    """θ̇ and V̇ of a bent, moving beam (random state) against central differences of θ and V along
    qpos ± ε·qvel (mj_integratePos): an independent check of the Jacobian formula for V̇."""
    m = fx.physical_model(2.115)
    d = mujoco.MjData(m)
    rng = np.random.default_rng(7)
    tc = fx.TipCoordinates(m)
    eps = 1e-6
    for _ in range(5):
        d.qpos[:] = rng.normal(0.0, 0.05, m.nq)
        d.qvel[:] = rng.normal(0.0, 0.5, m.nv)
        mujoco.mj_forward(m, d)
        th, thd, V, Vd, phi = tc(d)
        side = []
        for sgn in (1.0, -1.0):
            dd = mujoco.MjData(m)
            dd.qpos[:] = d.qpos
            mujoco.mj_integratePos(m, dd.qpos, d.qvel, sgn * eps)
            mujoco.mj_kinematics(m, dd)
            side.append(fx.tip_coordinates(m, dd))
        assert thd == pytest.approx((side[0][0] - side[1][0]) / (2 * eps), rel=1e-6, abs=1e-9)
        assert Vd == pytest.approx((side[0][2] - side[1][2]) / (2 * eps), rel=1e-5, abs=1e-9)
        assert phi == pytest.approx(th + V / fx.TABLE1.si("L"), abs=1e-15)


def test_tip_coordinates_take_the_runs_link_length():
    """Φ = θ + V/L with the L given (a bent beam: V ≠ 0); the shaped servo's hub target and the recorded Φ
    use the run's L, so a run with another L still ends at its tip target (it ended 1.3 % short at
    L = 0.7 m when the target used Table 1's L)."""
    m = fx.physical_model(0.0)
    d = mujoco.MjData(m)
    d.qpos[0] = 0.5
    d.qpos[1:] = 0.02
    mujoco.mj_forward(m, d)
    a, b = fx.TipCoordinates(m)(d), fx.TipCoordinates(m, L=2.0)(d)
    assert abs(a[2]) > 0.01 and a[:4] == b[:4]
    assert b[4] == pytest.approx(b[0] + b[2] / 2.0, abs=1e-15) and a[4] - b[4] > 1e-3
    with pytest.raises(ParameterError, match="parameter L="):
        fx.TipCoordinates(m, L=0.0)
    t1 = fx.TABLE1.replace(L=0.7)
    run = fx.run_physical(2.115, controller="shaped", t1=t1)
    assert run.diverged_at is None
    assert run.phi[-1] == pytest.approx(1.0, abs=0.02 * 1.0)           # the issue's 2 % of the 1 rad move
    model = fx.physical_model(2.115, beam=fx.Beam.from_params(t1, fx.PROGRAM))
    dl = mujoco.MjData(model)
    dl.qpos[:] = run.qpos[-1]
    mujoco.mj_kinematics(model, dl)
    th, _, V, _, phi = fx.TipCoordinates(model, 0.7)(dl)
    assert run.phi[-1] == pytest.approx(th + V / 0.7, abs=1e-12)


def test_thesis_controller_step_allocates_nothing_that_grows():
    """The thesis controller on the physical arm runs every 0.2 ms step: the ids are looked up and the
    Jacobian allocated once (it looked them up and allocated p, J·q̇ at every step: 24 → 12.7 µs for the
    tip coordinates on this machine, the kinematics recomputed from qpos included).  Best of three windows
    of 1000 calls: < 64 B left, < 1 kB peak."""
    from _alloc import best_traced_window
    m = fx.physical_model(2.115)
    d0 = fx.static_equilibrium(m, 0.0)
    d = mujoco.MjData(m)
    d.qpos[:] = d0.qpos
    mujoco.mj_forward(m, d)
    drive = fx.HydraulicServoDrive(m, params=fx.hydraulic_params(fx.PROGRAM))
    drive.reset(d, 0.0)
    model = erls.ErlsModel(2.115, fx.program_constants(fx.PROGRAM, fx.TABLE1))
    ctl = fx.ThesisControllerPhysical(drive, model, target=1.0, kv=8.0, kp=16.0)
    ctl.reset(m, d)
    for _ in range(100):
        ctl(m, d)
    left, peak, windows = best_traced_window(lambda: ctl(m, d))
    assert left < 64 and peak < 1000, windows


# ---------------------------------------------------------------------------------------------
# Thesis controller on the physical arm: internal dynamics
# ---------------------------------------------------------------------------------------------
def test_tau_to_phi_is_non_minimum_phase_on_the_physical_arm():
    """The physical arm's τ → Φ = θ + V/L has a right-half-plane zero (E002-11); τ → θ has none;
    the ERLS one-mode model's zeros lie on the imaginary axis (B44 > 0)."""
    m = fx.physical_model(0.0)
    A, B, Cphi, Cth = fx.linear_plant(m)
    assert np.max(fx.transmission_zeros(A, B, Cphi).real) > 10.0           # 1/s, far from round-off
    assert np.max(fx.transmission_zeros(A, B, Cth).real) < 0.0
    z = fx.erls_zeros(0.0)
    assert np.max(np.abs(z.real)) < 1e-9 * np.max(np.abs(z))


# ---------------------------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------------------------
def _args(**kw):
    p = argparse.ArgumentParser()
    fx.add_run_arguments(p)
    ns = p.parse_args([])
    for k, v in kw.items():
        setattr(ns, k, v)
    return ns


def test_cli_run_returns_the_contract():
    out = fx.run(_args(load=0.0, gains="2,1"))
    assert set(out) == {"system", "params", "metrics", "units"}
    assert out["metrics"]["max_required_torque"] == pytest.approx(82.559, rel=1e-3)   # Table 5
    assert "flexible" in fx.summarize(out)


def test_cli_says_why_the_thesis_controller_on_the_physical_arm_is_not_a_move():
    """A run of the thesis controller on the physical arm (amperes, radians of overshoot) carries the
    note that its zero dynamics are unstable (E002-11, which test_tau_to_phi_is_non_minimum_phase_on_the_
    physical_arm backs); the shaped controller's run and the thesis model's do not."""
    out = fx.run(_args(model="physical", load=2.115, duration=0.2))
    assert "E002-11" in out["note"] and "note: " in fx.summarize(out)
    assert "note" not in fx.run(_args(model="physical", controller="shaped", load=2.115, duration=0.2))
    assert "note" not in fx.run(_args(load=0.0, gains="2,1", duration=0.1))


@pytest.mark.parametrize("kw", [dict(load=-1.0), dict(gains="2"), dict(gains="a,b"), dict(target=float("nan")),
                                dict(damping=-0.1), dict(model="rigid"), dict(controller="lqr"),
                                dict(input="ramp"), dict(model="thesis", controller="shaped"), dict(set=["nope=1"]),
                                dict(set=["E=-1"]), dict(set=["PS"]),
                                # options that would be silently ignored are refused
                                dict(model="physical", controller="shaped", gains="2,1"),
                                dict(model="physical", controller="shaped", input="planned"),
                                dict(video="/tmp/never.mp4"), dict(exaggerate=5.0)])
def test_cli_bad_values_raise_parameter_error(kw):
    with pytest.raises(ParameterError):
        fx.run(_args(**kw))


# ---------------------------------------------------------------------------------------------
# Slow: the new controller's goals on the physical arm
# ---------------------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("load", [0.0, 2.115, 4.233])
def test_new_controller_moves_the_tip_within_15_mA(load):
    """The controller asks for at most 15 mA (the current before the valve's clamp), so the clamp never
    acts (the applied current equals the commanded one at every sample)."""
    run = fx.run_physical(load, controller="shaped", target=1.0)
    assert run.diverged_at is None
    assert np.max(np.abs(run.current_commanded)) <= 15.0
    np.testing.assert_array_equal(run.current, run.current_commanded)
    met = fx.motion_metrics(run.t, run.phi, 1.0, after=run.meta["move_end"])
    assert met["residual_after_move_rad"] < 0.02          # goal: little residual vibration (≤ 2 % of the move)
    assert met["settling_time_s"] < run.t[-1]


def test_cli_set_reaches_the_thesis_model_and_the_physical_arm():
    """--set E scales the thesis model's stiffness Kn = EI·∫ψ''² and the physical arm's hinge stiffnesses
    EI/ℓ by the same factor, so the clamped frequencies scale by its square root (rtol 1e-9); the
    output records the override; a Table 1 name and a program name can be set together."""
    f = 0.81
    t1 = fx.TABLE1.replace(E=f * fx.TABLE1.v("E"))
    k0 = erls.ErlsModel(0.0, fx.program_constants()).K0
    k1 = erls.ErlsModel(0.0, fx.program_constants(fx.PROGRAM, t1)).K0
    assert k1 / k0 == pytest.approx(f, rel=1e-12)
    w0 = fx.clamped_frequencies(fx.physical_model(0.0, from_file=False))   # the file's numbers are rounded (6e-7)
    w1 = fx.clamped_frequencies(fx.physical_model(0.0, beam=fx.Beam.from_params(t1)))
    np.testing.assert_allclose(w1 / w0, math.sqrt(f), rtol=1e-9)
    out = fx.run(_args(load=0.0, gains="2,1", set=[f"E={f * fx.TABLE1.v('E')}", "PS=2.0e7"]))
    assert out["params"]["set"] == {"E": f * fx.TABLE1.v("E"), "PS": 2.0e7}
    # the no-load run's maximum is still its required torque at t = 0 (eq. 3.11 at rest, a + b·Kp) for the
    # stiffer model's own Table 2 deflection V0 ∝ 1/EI
    m = erls.ErlsModel(0.0, fx.program_constants(fx.PROGRAM, t1))
    sp = m.t0_split(erls.table2_initial_deflection(0.0, m.c))
    assert out["metrics"]["max_required_torque"] == pytest.approx(abs(sp["a"] + sp["b"] * 1.0), rel=1e-9)
