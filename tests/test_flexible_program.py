"""Seed 002: the loaded rows of Table 5, the App. B evaluation order, the figure map, the drive state.

Physics against the thesis' printed numbers and against closed forms; tolerances named where defined.
"""
from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from mjarm.errors import ParameterError

from mjarm.reference import flexible_erls as erls
from mjarm.reference.flexible_csmp import simulate_program
from mjarm.systems import flexible as fx
from mjarm.systems.flexible_hydraulics import HydraulicServoDrive

# Table 5 prints 5 significant digits: ±0.005 N·m on every entry
PRINT_ATOL = 0.005
# the slope (T(16) − T(1))/15 of a printed row is known to ±2·0.005/15
SLOPE_ATOL = 2 * PRINT_ATOL / 15
ROUNDOFF = 1e-9


def test_table5_2115kg_row_is_the_t0_algebra_with_our_gain_slope():
    """Table 5's 2.115 kg maxima lie exactly on T = a + b·Kp (the required torque at t = 0, eq. 3.11
    at rest), and b = CTB·(Φ_d − Φ₀) of the program's model from Table 2's deflection matches it;
    the gain-independent part a differs by the same amount at every gain (E002-08)."""
    pub = fx.TABLE5[2.115]
    b_pub = (pub[2] - pub[0]) / 15
    a_pub = pub[0] - b_pub
    assert a_pub + 4 * b_pub == pytest.approx(pub[1], abs=2 * PRINT_ATOL)       # three points on one line
    sp = erls.ErlsModel(2.115).t0_split(erls.table2_initial_deflection(2.115))
    assert sp["b"] == pytest.approx(b_pub, abs=SLOPE_ATOL)
    ours = [sp["a"] + sp["b"] * kp for _, kp in fx.GAINS]
    d = [o - p for o, p in zip(ours, pub)]
    assert max(d) - min(d) <= 2 * PRINT_ATOL                                    # gain-independent offset
    # the slope pins the initial deflection: dT/dKp changes by 15.8 N·m per m of V(0)
    sp2 = erls.ErlsModel(2.115).t0_split(erls.table2_initial_deflection(2.115) + 1e-3)
    assert abs(sp2["b"] - b_pub) > 10 * SLOPE_ATOL


def test_required_torque_at_t0_does_not_depend_on_the_initial_pressure():
    """T_req is algebraic in (θ, θ̇, V, V̇): ITORQ (the initial load pressure) cannot shift Table 5's t = 0
    maxima (E002-08 hypothesis 'gravity torque at the start pose')."""
    m = erls.ErlsModel(2.115)
    t0 = [erls.simulate_thesis(m, kv=2, kp=1, method="rk4", duration=0.006, initial_torque=T).torque_req[0]
          for T in (0.0, fx.PROGRAM.v("ITORQ"), m.gravity_torque(), 100.0)]
    assert np.ptp(t0) == pytest.approx(0.0, abs=ROUNDOFF)


def test_table5_maxima_at_t0_need_the_programs_payload_coriolis_sign():
    """E002-16: Table 5's 2.115 kg row is exactly linear in Kp, so the thesis' runs never exceeded
    T_req(0).  With XLMF's sign of the payload Coriolis term (+2 M_L V V̇ θ̇, as run) the rebuilt
    program's maximum is T_req(0) at every load and gain; with the Lagrangian sign the 2.115 kg maximum
    comes one step later, > 5 N·m above T_req(0) (the spring-back from Table 2's deflection)."""
    for coriolis in ("program", "physical"):
        for load in (0.0, 2.115):
            m = erls.ErlsModel(load, load_coriolis=coriolis)
            for kv, kp in fx.GAINS:
                run = erls.simulate_thesis(m, kv=kv, kp=kp, method="rk4", duration=0.3)
                excess = float(np.max(np.abs(run.torque_req)) - abs(run.torque_req[0]))
                if coriolis == "physical" and load > 0:
                    assert excess > 5.0 and np.argmax(np.abs(run.torque_req)) == 1
                else:
                    assert excess == pytest.approx(0.0, abs=ROUNDOFF)


def test_programs_coriolis_sign_changes_nothing_at_rest_or_without_payload():
    """The sign only multiplies M_L·V·V̇·θ̇: T_req(0) (Table 5's no-load row, the 2.115 kg offset) and the
    no-load dynamics are the same under both signs (round-off)."""
    for load in fx.LOADS:
        V0 = erls.table2_initial_deflection(load)
        a = erls.ErlsModel(load).t0_split(V0)
        b = erls.ErlsModel(load, load_coriolis="physical").t0_split(V0)
        assert a == b
    r1 = erls.simulate_thesis(erls.ErlsModel(0.0), kv=4, kp=4, method="rk4", duration=0.5)
    r2 = erls.simulate_thesis(erls.ErlsModel(0.0, load_coriolis="physical"), kv=4, kp=4, method="rk4", duration=0.5)
    assert np.max(np.abs(r1.torque_req - r2.torque_req)) == 0.0
    # the program's term: the Lagrangian Fq minus 4 M_L V V̇ θ̇ ... with the opposite sign
    st = (0.3, 1.7, -0.12, 0.9)
    d = erls.ErlsModel(2.115).terms(*st)[5] - erls.ErlsModel(2.115, load_coriolis="physical").terms(*st)[5]
    assert d == pytest.approx(4 * 2.115 * st[2] * st[3] * st[1], rel=1e-12)


def test_h41_ocr_reading_moves_the_gravity_moment_by_mx_g():
    """H41 = [M_L, 0, M_x] (OCR of FORM) removes M_x·g from Fq at θ = 0: a drops by g·M_x = 0.1646 N·m."""
    V0 = erls.table2_initial_deflection(2.115)
    a = erls.ErlsModel(2.115).t0_split(V0)["a"]
    a_ocr = erls.ErlsModel(2.115, h41_ocr=True).t0_split(V0)["a"]
    m = erls.ErlsModel(2.115)
    assert a - a_ocr == pytest.approx(erls.G * m.MX, rel=1e-12)


def test_tp_through_matmul_with_m2_fits_the_2115kg_row_but_moves_the_no_load_row():
    """E002-08 H11: XLMF's TP with the leftover M = 2 shifts T_req(0) by g·V₀·ρA∫ψ (closed form, at every
    load), which with H3 brings the 2.115 kg row to Table 5 within its rounding — and moves the 0 kg row,
    which the as-run program reproduces to 1e-3 N·m, by −1.85 N·m: not an explanation of both rows."""
    for load in (0.0, 2.115, 4.233):
        V0 = erls.table2_initial_deflection(load)
        m = erls.ErlsModel(load)
        a = m.t0_split(V0)["a"]
        a_m2 = fx._TPMatmulM2Model(load).t0_split(V0)["a"]
        assert a_m2 - a == pytest.approx(erls.G * V0 * m.rhoA * m.I_psi, rel=1e-12)
    kps = [kp for _, kp in fx.GAINS]
    split = fx._TPMatmulM2Model(2.115, h41_ocr=True).t0_split(erls.table2_initial_deflection(2.115))
    for kp, pub in zip(kps, fx.TABLE5[2.115]):
        assert split["a"] + split["b"] * kp == pytest.approx(pub, abs=PRINT_ATOL)
    V0 = erls.table2_initial_deflection(0.0)
    m0 = erls.ErlsModel(0.0)
    shift0 = erls.G * V0 * m0.rhoA * m0.I_psi                  # −1.85 N·m, 370× the printed rounding
    assert abs(shift0) > 100 * PRINT_ATOL
    split0 = fx._TPMatmulM2Model(0.0).t0_split(V0)
    for kp, pub in zip(kps, fx.TABLE5[0.0]):
        # the as-run program reproduces the 0 kg row to 1e-3 N·m, so the row is off by the shift itself
        assert split0["a"] + split0["b"] * kp - pub == pytest.approx(shift0, abs=2e-3)



def test_printed_payload_xil_is_a_5_125_in_square_5_8_in_steel_plate():
    """E002-09: FORM's XIL for the 2.1151 kg load are the second moments of one steel plate, 5.125 in square
    and 5/8 in thick, one face at the tip: m·h²/12 and m·t²/3 to the printed digits, m·t/2 within
    2e-4 (0.003 mm of thickness); at the program's density XMU the plate weighs 2.1147 kg (printed 2.1151).
    The 4.233 kg load (2.0013 × 2.1151) is then two such plates."""
    c = erls.ProgramConstants()
    mx, ixx, iyy = erls.plate_payload_moments(c.ML_ref)
    assert iyy == pytest.approx(c.Iyy_ref, abs=5e-10)      # printed 2.986791D-3: half its last digit
    assert ixx == pytest.approx(c.Ixx_ref, abs=5e-10)      # printed 1.77679D-4
    assert mx == pytest.approx(c.MX_ref, rel=2e-4)
    plate_mass = c.rho * erls.PLATE_SIDE_M ** 2 * erls.PLATE_THICKNESS_M
    assert plate_mass == pytest.approx(c.ML_ref, rel=3e-4)
    # a stack whose thickness grows with the mass: at the printed load it is the printed XIL itself
    m = erls.ErlsModel(c.ML_ref, load_inertia="plates")
    assert (m.MX, m.Ixx, m.Iyy) == pytest.approx((c.MX_ref, c.Ixx_ref, c.Iyy_ref), rel=2e-4)
    two = erls.ErlsModel(4.233, load_inertia="plates")
    s = 4.233 / c.ML_ref
    assert two.MX == pytest.approx(c.MX_ref * s * s, rel=2e-4)       # CG at the stack's mid-thickness
    assert two.Iyy == pytest.approx(c.Iyy_ref * s, rel=2e-6)

def test_nosort_order_keeps_the_t0_algebra_and_the_no_load_row():
    """The App. B NOSORT order (stale copies) changes nothing at t = 0: under RK4 at DELT the no-load
    Table 5 row is still reproduced within the acceptance 0.1 %."""
    for (kv, kp), pub in zip(fx.GAINS, fx.TABLE5[0.0]):
        run = simulate_program(erls.ErlsModel(0.0), kv=kv, kp=kp, method="rk4")
        ref = erls.simulate_thesis(erls.ErlsModel(0.0), kv=kv, kp=kp, method="rk4", duration=0.006)
        assert run.torque_req[0] == pytest.approx(ref.torque_req[0], abs=ROUNDOFF)
        assert np.max(np.abs(run.torque_req)) == pytest.approx(pub, rel=fx.TOL_TABLE5_NOLOAD)


PRESSURE_LOOP = dict(T=50.0, rel_error0=1e-6)   # locked hub, 50 N·m held; a 1e-6 pressure error (linear regime)
# the loop is simulated in its linear regime (errors ≤ 1e-3 relative): roots agree to 1e-3
LINEAR_RTOL = 1e-3


def _pressure_loop(stale: bool, steps: int = 60):
    """Locked hub, constant required torque: AB2 at DELT on the program's pressure loop (REC + valve).
    Returns (largest root modulus of the linear recurrence fitted to the simulated error
    e_k = P_L − P_Lr after the Euler start-up, the loop gain r = −DELT·∂Ṗ_L/∂e)."""
    m = erls.ErlsModel(0.0)
    c = m.c
    h = c.DELT
    T = PRESSURE_LOOP["T"]
    PLr = T / (c.TE * c.DM)
    rate = lambda P: m.pressure_rate(m.required_current(T, P, 0.0), P, 0.0)  # noqa: E731
    dP = 1e-3 * PLr
    r = -h * (rate(PLr + dP) - rate(PLr - dP)) / (2 * dP)
    PL = PLr * (1 + PRESSURE_LOOP["rel_error0"])
    PL_prev = PL
    f_prev = None
    err = []
    for _ in range(steps):
        f = rate(PL_prev) if stale else rate(PL)          # NOSORT: DIFF1 from the previous pass's copies
        PL_prev = PL
        PL = PL + h * (f if f_prev is None else 1.5 * f - 0.5 * f_prev)
        f_prev = f
        err.append(PL - PLr)
    e = np.array(err[2:]) / PLr
    n = 3 if stale else 2
    A = np.column_stack([e[n - 1 - i:len(e) - 1 - i] for i in range(n)])
    coef = np.linalg.lstsq(A, e[n:], rcond=None)[0]
    return float(max(abs(np.roots(np.concatenate([[1.0], -coef]))))), r


def test_nosort_ab2_pressure_loop_is_unstable_in_closed_form():
    """E002-15: REC sizes the current for a deadbeat pressure step over DELT (eq. 3.13), so the loop's
    rate is Ṗ_L = −(r/DELT)·e with r = 1 + DELT·(4β_e/V_t)·C_tm·(…) = 1.02 (leakage).  In the NOSORT
    order DIFF1 uses the previous pass's copies: AB2 at DELT gives z³ − z² + 1.5 r z − 0.5 r, roots
    |z| = 1.1228 at r = 1 and 1.137 at the program's r — the printed program cannot run as ordered.
    With the copies fresh z² − (1 − 1.5 r) z − 0.5 r: |z| = 1 at r = 1 (E002-14), 1.028 with leakage."""
    assert max(abs(np.roots([1, -1, 1.5, -0.5]))) == pytest.approx(1.12280, abs=1e-5)
    assert max(abs(np.roots([1, 0.5, -0.5]))) == pytest.approx(1.0, abs=1e-12)
    z_stale, r = _pressure_loop(True)
    z_fresh, r2 = _pressure_loop(False)
    assert r == r2 and r == pytest.approx(1.02, abs=0.005)
    assert z_stale == pytest.approx(max(abs(np.roots([1, -1, 1.5 * r, -0.5 * r]))), rel=LINEAR_RTOL)
    assert z_fresh == pytest.approx(max(abs(np.roots([1, -(1 - 1.5 * r), -0.5 * r]))), rel=LINEAR_RTOL)
    assert z_stale > 1.13 and 1.0 < z_fresh < 1.03


def test_nosort_ab2_program_diverges_at_every_load():
    """The printed order with METHOD ADAMS at DELT diverges within 0.15 s even with no load."""
    for load in fx.LOADS:
        run = simulate_program(erls.ErlsModel(load), kv=8, kp=16, method="ab2", on_diverge="truncate")
        assert run.diverged_at is not None and run.diverged_at < 0.15


def test_figure_map_covers_figs_4_1_to_4_26():
    assert sorted(fx.THESIS_FIGURES, key=lambda s: int(s.split(".")[1])) == [f"4.{i}" for i in range(1, 27)]
    for num, (q, kind, load, how) in fx.THESIS_FIGURES.items():
        assert load in fx.LOADS and how
        assert all(qq in fx._FIG_Q for qq in q.split("+"))


def test_truncated_run_stops_before_the_divergence():
    m = erls.ErlsModel(4.233, load_coriolis="physical")
    run = erls.simulate_thesis(m, kv=8, kp=16, method="rk4", on_diverge="truncate")
    assert run.diverged_at is not None and run.t[-1] < run.diverged_at
    assert np.all(np.isfinite(run.phi)) and np.max(np.abs(run.V)) <= erls.DIVERGED
    with pytest.raises(FloatingPointError):
        erls.simulate_thesis(m, kv=8, kp=16, method="rk4")


def test_drive_state_round_trip_reproduces_the_pressure_trajectory():
    """state()/set_state(): saving MuJoCo's and the drive's state, stepping, restoring and stepping
    again gives the same pressure and hub motion (bit for bit: same arithmetic)."""
    model = fx.physical_model(2.115)
    data = mujoco.MjData(model)
    drive = HydraulicServoDrive(model)
    drive.reset(data, np.array([3.0e6]))
    assert drive.state(data).shape == (drive.nstate,) and drive.state(data)[0] == 3.0e6

    def run(n):
        out = []
        for k in range(n):
            drive.apply(data, 5.0 * math.sin(0.01 * k))
            mujoco.mj_step(model, data)
            out.append((drive.state(data)[0], data.qpos[0]))
        return out

    run(20)
    sig = mujoco.mjtState.mjSTATE_FULLPHYSICS
    saved = (np.empty(mujoco.mj_stateSize(model, sig)), drive.state(data).copy())
    mujoco.mj_getState(model, data, saved[0], sig)
    a = run(30)
    mujoco.mj_setState(model, data, saved[0], sig)
    drive.set_state(data, saved[1])
    b = run(30)
    assert a == b
    with pytest.raises(ParameterError, match="state"):
        drive.set_state(data, [1.0, 2.0])
    with pytest.raises(ParameterError, match="state"):
        drive.set_state(data, float("nan"))


def _xlmf_matrices(th, thd, V, Vd, L, XIL, XIR):
    """The App. B FORM matrices (W_θ, D, Ḋ, W_θθθ̇², W_θθ̇ …) and XLMF's trace TFP, as printed."""
    c, s = math.cos(th), math.sin(th)
    WTH = np.array([[0, 0, 0], [-L * s, -s, -c], [L * c, c, -s]])
    WD = WTH * thd
    WRDD = np.array([[0, 0, 0], [-L * c, -c, s], [-L * s, -s, -c]]) * thd ** 2
    DL1 = np.array([[1, 0, 0], [0, 1, 0], [V, 0, 1]])
    DL1D = np.array([[0, 0, 0], [0, 0, 0], [Vd, 0, 0]])
    ARTH = np.array([[0, 0, 0], [0, -s, -c], [0, c, -s]])
    ARRDD = np.array([[0, 0, 0], [0, -c, s], [0, -s, -c]]) * thd ** 2
    FPF = WTH @ DL1 @ XIL @ DL1.T @ WRDD.T
    FPS = 2 * (WTH @ DL1 @ XIL @ DL1D.T @ WD.T)
    FPT = ARTH @ XIR @ ARRDD.T
    return np.trace(FPF + FPS + FPT)


def test_xlmf_trace_is_plus_two_ml_v_vdot_thetadot():
    """E002-16: XLMF's TFP (the payload and rotor velocity-force trace, FPF + 2·FPS + FPT of App. B)
    evaluated with the printed matrices equals +2 M_L V V̇ θ̇ — and XLMF *adds* it to FTT, where the
    Lagrangian force is −∫ ∂r/∂θ · r̈_velocity dm = −TFP.  Our "program" Fq carries exactly +TFP."""
    c = erls.ProgramConstants()
    XIL = np.array([[2.1151, c.MX_ref, 0], [c.MX_ref, c.Ixx_ref, 0], [0, 0, c.Iyy_ref]])
    XIR = np.diag([fx.PROGRAM.v("XMR"), fx.PROGRAM.v("XIR22"), fx.PROGRAM.v("XIR22")])
    rng = np.random.default_rng(3)
    m_prog = erls.ErlsModel(2.1151, load_inertia="scaled")
    m_phys = erls.ErlsModel(2.1151, load_inertia="scaled", load_coriolis="physical")
    for _ in range(10):
        th, thd, V, Vd = rng.uniform(-1, 1), rng.uniform(-3, 3), rng.uniform(-0.2, 0.2), rng.uniform(-2, 2)
        tfp = _xlmf_matrices(th, thd, V, Vd, c.L, XIL, XIR)
        assert tfp == pytest.approx(2 * 2.1151 * V * Vd * thd, rel=1e-12, abs=1e-12)
        fq_prog = m_prog.terms(th, thd, V, Vd)[5]
        fq_phys = m_phys.terms(th, thd, V, Vd)[5]
        assert fq_prog - fq_phys == pytest.approx(2 * tfp, rel=1e-12, abs=1e-12)
