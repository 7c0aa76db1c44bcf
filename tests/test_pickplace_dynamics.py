"""The sympy Lagrangian vs MuJoCo, and the source's printed M, C, G (eqs. 57-60) term by term."""
import math

import mujoco
import numpy as np
import pytest

from mjarm.reference import pickplace as ref
from mjarm.reference.pickplace_dynamics import ADAPTIVE, ArmDynamics, composite_link3
from mjarm.reference.pickplace_source import printed_numeric
from mjarm.systems import pickplace as pp

#: MuJoCo (CRB / RNE in double precision) vs the lambdified closed form: round-off level ~1e-14 observed,
#: 1e-9 is the issue's acceptance tolerance and leaves room for cancellation near singular poses
RTOL_MJ = 1e-9
#: central difference of M along q̇ with step 1e-6: truncation O(h²)·|M'''| ~ 1e-10, round-off 1e-16/h ~ 1e-10
RTOL_FD = 1e-6


@pytest.fixture(scope="module")
def dyn():
    return ArmDynamics(pp.dynamics_params())


@pytest.fixture(scope="module")
def printed():
    return printed_numeric({**pp.dynamics_params(), "a3": 1.0})


def _states(n, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(-math.pi, math.pi, (n, 3)), rng.uniform(-3, 3, (n, 3))


def test_mujoco_equals_lagrangian_at_1000_states(dyn):
    model = pp.build()
    d = mujoco.MjData(model)
    M = np.zeros((3, 3))
    for q, qd in zip(*_states(1000, 7)):
        d.qpos[:], d.qvel[:] = q, qd
        mujoco.mj_forward(model, d)
        mujoco.mj_fullM(model, d, M)
        Mr, br = dyn.M(q), dyn.bias(q, qd)
        np.testing.assert_allclose(M, Mr, rtol=RTOL_MJ, atol=RTOL_MJ * np.max(np.abs(Mr)))
        np.testing.assert_allclose(d.qfrc_bias, br, rtol=RTOL_MJ, atol=RTOL_MJ * max(1.0, np.max(np.abs(br))))


def test_mujoco_equals_lagrangian_for_a_changed_payload():
    p = pp.PHYSICAL.replace(payload=80.0)
    model = pp.build(p)
    dyn = ArmDynamics(pp.dynamics_params(p))
    d = mujoco.MjData(model)
    M = np.zeros((3, 3))
    for q, qd in zip(*_states(50, 8)):
        d.qpos[:], d.qvel[:] = q, qd
        mujoco.mj_forward(model, d)
        mujoco.mj_fullM(model, d, M)
        np.testing.assert_allclose(M, dyn.M(q), rtol=RTOL_MJ, atol=RTOL_MJ * 1e3)


def test_fast_paths_equal_reference_paths(dyn):
    for q, qd in zip(*_states(20, 9)):
        M, C, G = dyn.mcg(q, qd)
        np.testing.assert_allclose(M, dyn.M(q), rtol=1e-13, atol=1e-11)
        np.testing.assert_allclose(C, dyn.C(q, qd), rtol=1e-13, atol=1e-11)
        a, b = np.sin(q), np.cos(qd)
        y0, Y = dyn.regressor_fast(q, qd, a, b)
        y0r, Yr = dyn.regressor(q, qd, a, b)
        np.testing.assert_allclose(Y, Yr, rtol=1e-10, atol=1e-9)
        # linear in the adaptive parameters: Y0 + Y a = M q̈r + C q̇r + G
        av = np.array([dyn.params[n] for n in ADAPTIVE])
        np.testing.assert_allclose(y0 + Y @ av, M @ b + C @ a + G, rtol=1e-11, atol=1e-9)


def test_composite_link3_closed_form():
    c = composite_link3(m_link=125, l_com=0.5, I_link=(0, 0, 0), m_pay=30, l_pay=1.0, I_pay=(0, 0, 0))
    assert c["g3"] == pytest.approx(92.5 / 155, rel=1e-15)
    # two point masses: I = Σ m (l − g3)² = m1 m2 (l2 − l1)²/(m1 + m2)
    assert c["Izz3"] == pytest.approx(125 * 30 * 0.25 / 155, rel=1e-13)


def _mdot(Mf, q, qd, h=1e-6):
    return (Mf(q + h * qd) - Mf(q - h * qd)) / (2 * h)


def test_skew_symmetry_ours_and_printed(dyn, printed):
    Mp, Cp, _ = printed
    for q, qd in zip(*_states(50, 10)):
        N = _mdot(dyn.M, q, qd) - 2 * dyn.C(q, qd)
        np.testing.assert_allclose(N + N.T, 0, atol=RTOL_FD * np.max(np.abs(N)))
        # the source's claim (section 6.5) holds for ITS pair (M, C): C is the Christoffel C of its M
        Np = _mdot(Mp, q, qd) - 2 * Cp(q, qd)
        np.testing.assert_allclose(Np + Np.T, 0, atol=RTOL_FD * np.max(np.abs(Np)))


def test_printed_M_differs_by_the_sign_of_the_reach_and_a_missing_Izz3(dyn, printed):
    Mp, _, _ = printed
    P = dyn.params
    for q, _ in zip(*_states(50, 11)):
        dM = Mp(q) - dyn.M(q)
        al, be = q[1], q[2]
        # E001-03: (a2 cα − g cαβ)² instead of (a2 cα + g cαβ)²
        assert dM[0, 0] == pytest.approx(-4 * P["a2"] * P["g3"] * P["m3"] * math.cos(al) * math.cos(al + be),
                                         rel=1e-9, abs=1e-9)
        # E001-04: M23 = M32 without Izz3
        assert dM[1, 2] == pytest.approx(-P["Izz3"], rel=1e-12)
        assert dM[2, 1] == pytest.approx(-P["Izz3"], rel=1e-12)
        assert abs(dM[1, 1]) < 1e-9 and abs(dM[2, 2]) < 1e-9


def test_printed_G_uses_link_lengths_for_com_distances(dyn, printed):
    _, _, Gp = printed
    P = dyn.params
    for q, _ in zip(*_states(20, 12)):
        al, ab = q[1], q[1] + q[2]
        # E001-05: the printed G is ours with b -> a2 and g -> a3 in the potential energy
        lever2 = P["g0"] * ((P["m2"] * P["a2"] + P["m3"] * P["a2"]) * math.cos(al) + P["m3"] * 1.0 * math.cos(ab))
        assert Gp(q)[1] == pytest.approx(lever2, rel=1e-12)
        assert dyn.G(q)[1] == pytest.approx(
            P["g0"] * ((P["m2"] * P["b"] + P["m3"] * P["a2"]) * math.cos(al) + P["m3"] * P["g3"] * math.cos(ab)), rel=1e-12)
    # at the pick pose the printed shoulder gravity torque is larger than the true one
    q = ref.Q_START
    assert abs(Gp(q)[1]) > abs(dyn.G(q)[1])


@pytest.mark.slow
def test_symbolic_term_by_term_differences():
    import sympy as sp
    from mjarm.reference.pickplace_source import compare
    from mjarm.reference.pickplace_dynamics import symbolic
    c, s = compare(), symbolic()
    p = s["p"]
    th, al, be = s["q"]
    assert sp.simplify(c["dM"][0, 0] + 4 * p["a2"] * p["g3"] * p["m3"] * sp.cos(al) * sp.cos(al + be)) == 0
    assert c["dM"][1, 2] == -p["Izz3"] and c["dM"][1, 1] == 0 and c["dM"][2, 2] == 0
    assert all(e == 0 for e in c["skew_printed"]) and all(e == 0 for e in c["skew_derived"])
    # C entries that differ are exactly the ones containing the g3 cross term (sign of the reach)
    assert all(c["dC"][i, j] == 0 for i, j in ((1, 1), (1, 2), (2, 1), (2, 2)))
    # E001-05: the printed G3 uses a3 where the COM distance g3 belongs
    assert sp.simplify(c["dG"][2] - p["g0"] * p["m3"] * (c["a3"] - p["g3"]) * sp.cos(al + be)) == 0
