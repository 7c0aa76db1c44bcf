"""Revolute arm (seed 000, ch. VII-VIII): the MuJoCo model against the thesis' equations.

Tolerances:
* rtol 1e-9 (atol 1e-12 of the largest entry): MuJoCo's mass matrix / bias forces vs eqs. 7.3-7.5
  evaluated in numpy — the same mechanics computed twice, limited by double rounding; the tiny
  inertia 1e-10 kg·m² given to each point mass is added to the analytic matrix exactly
  (M11 += 3I, M22 += 2I, M33 += I, M23 = M32 += I; an isotropic inertia adds no bias force);
* atol 5e-4 oz·in·s²: the effective inertias printed with 3 decimals (ch. VIII.C);
* a ±0.05 rad/s band on the crossovers read off the Bode plots (Figs 8.1-8.5, 0.65, 0.65, 2 rad/s),
  ±0.2 for JOINT3's (2 rad/s is printed with one digit).
"""
import mujoco
import numpy as np
import pytest

from mjarm import units as U
from mjarm.errors import ParameterError
from mjarm.reference import revolute_dsl as RD
from mjarm.systems import revolute as R

RNG = np.random.default_rng(7301)
N_STATES = 1000
RTOL = 1e-9


def _analytic(p, load, gravity, q, qd):
    cst = R.reference_constants(p, load=load, gravity=gravity)
    M = RD.mass_matrix(q, cst, "cos") * U.OZINS2_KGM2
    b = RD.bias(q, qd, cst, "cos") * U.OZIN_NM
    I = R.POINT_INERTIA_SI
    M = M + np.array([[3 * I, 0, 0], [0, 2 * I, I], [0, I, I]])
    return M, b


def _mujoco(model, data, q, qd):
    data.qpos[:] = q
    data.qvel[:] = qd
    mujoco.mj_forward(model, data)
    M = np.zeros((3, 3))
    mujoco.mj_fullM(model, data, M)
    return M, data.qfrc_bias.copy()


@pytest.mark.parametrize("gravity", [False, True], ids=["no-gravity", "gravity"])
@pytest.mark.parametrize("load", [0.0, 0.157])
def test_mass_matrix_and_bias_equal_eqs_7_3_to_7_5(load, gravity):
    """mj_fullM and qfrc_bias equal D11 ... G3 (ch. VII, App. G) at 1000 random states, rtol 1e-9."""
    p = R.PUBLISHED
    arm = R.build(p, load=load, gravity=gravity)
    m, d = arm.model, mujoco.MjData(arm.model)
    worst_M = worst_b = 0.0
    for _ in range(N_STATES):
        q = RNG.uniform(-np.pi, np.pi, 3)
        qd = RNG.uniform(-10, 10, 3)
        Mm, bm = _mujoco(m, d, q, qd)
        Ma, ba = _analytic(p, load, gravity, q, qd)
        scale_b = max(np.abs(ba).max(), 1e-300)
        np.testing.assert_allclose(Mm, Ma, rtol=RTOL, atol=RTOL * np.abs(Ma).max())
        np.testing.assert_allclose(bm, ba, rtol=RTOL, atol=RTOL * scale_b)
        worst_M = max(worst_M, np.abs(Mm - Ma).max() / np.abs(Ma).max())
        worst_b = max(worst_b, np.abs(bm - ba).max() / scale_b)
    assert worst_M < RTOL and worst_b < RTOL


def test_effective_inertias_at_zero_equal_printed_values():
    """Ch. VIII.C: J_EF = 39.133, 39.133, 4.133 oz·in·s² at θ2 = θ3 = 0 (eqs. 8.1-8.3)."""
    arm = R.build(R.PUBLISHED)
    M, _ = _mujoco(arm.model, mujoco.MjData(arm.model), np.zeros(3), np.zeros(3))
    I = R.POINT_INERTIA_SI
    jef = (np.diag(M) - np.array([3 * I, 2 * I, I])) / U.OZINS2_KGM2
    np.testing.assert_allclose(jef, [39.133, 39.133, 4.133], atol=5e-4)
    # the listing's SIN(CR3) form gives D22 = 30.9 at θ3 = 0: not the printed 39.133 (errata E000-V02)
    Ms = RD.mass_matrix(np.zeros(3), R.reference_constants(R.AS_RUN), "sin")
    assert Ms[1, 1] == pytest.approx(30.933, abs=5e-4)


def test_listing_sin_form_is_not_symmetric_and_text_form_is():
    q = RNG.uniform(-np.pi, np.pi, (200, 3))
    cst = R.reference_constants(R.PUBLISHED)
    Mc = RD.mass_matrix(q, cst, "cos")
    Ms = RD.mass_matrix(q, cst, "sin")
    np.testing.assert_allclose(Mc, np.swapaxes(Mc, -1, -2), rtol=0, atol=1e-14)
    assert np.abs(Ms[:, 1, 2] - Ms[:, 2, 1]).max() > 1.0     # D23 ≠ D32 by up to m3·d2·d3·√2 = 5.8


def test_coefficients_equal_point_mass_kinematics():
    """Independent check of App. G: M = Σ m_k J_kᵀ J_k from the positions G.5-G.7, G.14-G.16
    (complex-step Jacobians: exact to rounding, rtol 1e-9), and the bias from Christoffel symbols of
    that M plus dV/dq by central differences (h = 1e-5: truncation ~1e-8 relative, rtol 1e-6)."""
    cst = RD.RevoluteConstants(g=386.4, load=0.05)
    m2, m3 = cst.m2, cst.m3 + cst.load

    def pos(q):  # noqa: D401  (works for complex q: complex-step differentiation)
        t1, t2, t3 = q
        r2 = cst.d2 * np.cos(t2)
        r3 = r2 + cst.d3 * np.cos(t2 + t3)
        return (np.array([r2 * np.cos(t1), r2 * np.sin(t1), cst.d1 + cst.d2 * np.sin(t2)]),
                np.array([r3 * np.cos(t1), r3 * np.sin(t1), cst.d1 + cst.d2 * np.sin(t2) + cst.d3 * np.sin(t2 + t3)]))

    def M_of(q, h=1e-30):
        J2, J3 = np.zeros((3, 3)), np.zeros((3, 3))
        for i in range(3):
            e = np.zeros(3, complex); e[i] = 1j * h
            a = pos(q + e)
            J2[:, i] = a[0].imag / h
            J3[:, i] = a[1].imag / h
        return m2 * J2.T @ J2 + m3 * J3.T @ J3 + np.diag(cst.jm)

    def V_of(q):
        p2, p3 = pos(q)
        return cst.g * (m2 * p2[2] + m3 * p3[2])

    for _ in range(30):
        q = RNG.uniform(-np.pi, np.pi, 3)
        qd = RNG.uniform(-5, 5, 3)
        np.testing.assert_allclose(RD.mass_matrix(q, cst, "cos"), M_of(q), rtol=1e-9, atol=1e-9 * 40)
        h = 1e-5
        dM = []
        for k in range(3):
            e = np.zeros(3); e[k] = h
            dM.append((M_of(q + e) - M_of(q - e)) / (2 * h))
        c = np.zeros(3)
        for i in range(3):
            for j in range(3):
                for k in range(3):
                    c[i] += 0.5 * (dM[k][i, j] + dM[j][i, k] - dM[i][j, k]) * qd[j] * qd[k]
        gq = np.array([(V_of(q + h * np.eye(3)[k]) - V_of(q - h * np.eye(3)[k])) / (2 * h) for k in range(3)])
        np.testing.assert_allclose(RD.bias(q, qd, cst, "cos"), c + gq, rtol=1e-6, atol=1e-6 * np.abs(c + gq).max())


def _motor_tf(p, jef_si, *, with_damping):
    """θ/V of eq. 3.1: Kt / (s[(L s + R)(J s + B) + Kt Kv]) (SI)."""
    import control
    kt, kv, r, l = p.si("Kt"), p.si("Kv"), p.si("R"), p.si("L")
    b = p.si("Bm") if with_damping else 0.0
    den = np.polymul([1.0, 0.0], np.polyadd(np.polymul([l, r], [jef_si, b]), [kt * kv]))
    return control.tf([kt], den)


@pytest.mark.parametrize("with_damping", [False, True], ids=["no-Bm", "with-Bm"])
def test_motor_transfer_functions_and_crossovers_of_ch_viii(with_damping):
    """Ch. VIII.C: G1 = G2 = 9.88/(s(s/0.041+1)(s/9100+1)); the −40 dB/dec asymptote crosses 0 dB at
    0.65, 0.65, 2 rad/s (Figs 8.1, 8.3, 8.5), hence Km = ω² = 0.4225, 0.4225, 4.0; recomputed here with
    python-control from Table 1 and J_EF (bands: read off a plot, see module docstring)."""
    import control
    p = R.PUBLISHED
    arm = R.build(p)
    M, _ = _mujoco(arm.model, mujoco.MjData(arm.model), np.zeros(3), np.zeros(3))
    jef = np.diag(M)
    w_asym, w_exact, pm = [], [], []
    for j in range(3):
        G = _motor_tf(p, jef[j], with_damping=with_damping)
        poles = np.sort(np.abs(control.poles(G)))     # 0, mechanical, electrical
        k_int = control.dcgain(control.minreal(G * control.tf([1, 0], [1]), verbose=False))
        if j < 2:
            assert poles[1] == pytest.approx(0.041, abs=0.0015)
            assert k_int == pytest.approx(9.88 if not with_damping else 9.62, abs=0.01)
        assert poles[2] == pytest.approx(9100.0, rel=1e-3)
        w_asym.append(np.sqrt(k_int * poles[1]))      # |k/(s·s/p)| = 1
        pm.append(poles[1])
        _gm, _pm, _wcg, wcp = control.margin(G)
        w_exact.append(wcp)
    w_asym = np.array(w_asym)
    assert 0.60 <= w_asym[0] <= 0.70 and 0.60 <= w_asym[1] <= 0.70
    assert 1.80 <= w_asym[2] <= 2.20
    # the exact |G(jw)| = 1 lies below the asymptote's crossing by ~(p_m/w)^2/2 (2 % for JOINT3, whose
    # mechanical pole 0.39-0.40 rad/s is close to w); bound: (p_m/w)^2
    assert np.all(np.abs(np.array(w_exact) - w_asym) / w_asym < (np.array(pm) / w_asym) ** 2)
    # Km = ω²: the thesis squares its rounded readings; ours are Kt/(R·J_EF) (B neglected)
    if not with_damping:
        np.testing.assert_allclose(w_asym ** 2, p.v("Kt") / (p.v("R") * np.array([39.133, 39.133, 4.133])), rtol=1e-3)


def test_model_hygiene_names_camera_home_and_no_warnings():
    arm = R.build(R.PUBLISHED, load=0.1, gravity=True)
    m = arm.model
    for objtype, n in ((mujoco.mjtObj.mjOBJ_BODY, m.nbody), (mujoco.mjtObj.mjOBJ_JOINT, m.njnt),
                       (mujoco.mjtObj.mjOBJ_GEOM, m.ngeom), (mujoco.mjtObj.mjOBJ_ACTUATOR, m.nu),
                       (mujoco.mjtObj.mjOBJ_SENSOR, m.nsensor), (mujoco.mjtObj.mjOBJ_CAMERA, m.ncam)):
        for i in range(1 if objtype == mujoco.mjtObj.mjOBJ_BODY else 0, n):
            assert mujoco.mj_id2name(m, objtype, i), f"unnamed {objtype} {i}"
    assert m.camera("overview").id >= 0
    assert m.key("home").id >= 0
    runs = []
    for _ in range(2):
        d = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
        rng = np.random.default_rng(5)
        for k in range(20000):                         # 1 s at 50 µs
            if k % 200 == 0:
                d.ctrl[:] = rng.uniform(-150, 150, 3)
            mujoco.mj_step(m, d)
        assert all(d.warning[w].number == 0 for w in range(len(d.warning)))
        runs.append(d.qpos.copy())
    assert np.array_equal(runs[0], runs[1]), "identical inputs must give identical results"


def test_spec_edits_read_back_by_name():
    p = R.PUBLISHED.scaled(Kt=1.1, R=0.9).replace(d2=12.0)
    arm = R.build(p, load=0.2, gravity=True)
    m = arm.model
    assert m.body("payload").mass[0] == pytest.approx(0.2 * U.OZS2_PER_IN_KG, rel=1e-12)
    assert m.body("link3").pos[0] == pytest.approx(12.0 * U.IN_M, rel=1e-12)
    a = m.actuator("shoulder_motor")
    assert a.gainprm[0] == pytest.approx(0.91 * 0.9, rel=1e-12)                      # resistance
    k = np.sqrt(14.4 * 1.1 * U.OZIN_PER_A_NM_PER_A * 0.1012)
    assert a.gainprm[1] == pytest.approx(k, rel=1e-12)                               # K = sqrt(Kt·Ke)
    assert m.opt.gravity[2] == pytest.approx(-386.4 * U.IN_M, rel=1e-12)
    assert m.body_gravcomp[m.body("payload").id] == 0.0
    m0 = R.build(R.PUBLISHED.replace(load_gravity=0), load=0.2).model
    assert m0.body_gravcomp[m0.body("payload").id] == 1.0


def test_listing_form_cannot_be_built_and_bad_values_raise():
    with pytest.raises(ParameterError):
        R.build_spec(R.AS_RUN)
    with pytest.raises(ParameterError):
        R.build_spec(R.PUBLISHED, load=-0.1)
    with pytest.raises(ParameterError):
        R.PUBLISHED.replace(Kt=float("nan"))
    with pytest.raises(ParameterError):
        R.run(R.PUBLISHED, timestep=3e-5)
