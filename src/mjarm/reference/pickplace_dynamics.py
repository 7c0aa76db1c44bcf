"""Lagrangian dynamics of the seed-001 arm, derived here with sympy (no MuJoCo).

    M(q) q̈ + C(q, q̇) q̇ + G(q) = τ,      q = (θ, α, β)                     (seed 001, eq. 56)

Derivation (independent of the source's frame algebra, eqs. 27-50): the DH chain of Table 1 gives
the rotation R_i and the centre-of-mass position p_i of each link in F0 as sympy expressions;
v_i = ∂p_i/∂q · q̇, ω_i from the skew part of R_i^T Ṙ_i (body frame), and

    T = Σ_i ½ m_i v_iᵀv_i + ½ ω_iᵀ I_i ω_i,   V = Σ_i m_i g0 z_i,
    M = ∂²T/∂q̇²,  C_ij = Σ_k ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i) q̇_k  (Christoffel),  G = ∂V/∂q.

Links (the source's class, section 6): link 1 is on the z0 axis (only its moment ``Iyy1`` about z0
enters); link 2 has its centre of mass at distance ``b`` along x2; link 3 (with the payload lumped
into it, section 8.3) at distance ``g3`` along x3 — the source calls this distance ``g`` and also
uses 9.81 for gravity; here gravity is ``g0``.  Inertias are principal, about the centre of mass, in
the link frame (x along the link; z the joint axis).

Parameter names (all SI): d1, a2, m2, b, Iyy1, Ixx2, Iyy2, Izz2, m3, g3, Ixx3, Iyy3, Izz3, g0.

sympy is imported by the functions that derive (its import costs ~0.6 s, which importing this module
made every ``mjarm`` command pay).
"""
from __future__ import annotations

import functools

import numpy as np

PARAMS = ("d1", "a2", "m2", "b", "Iyy1", "Ixx2", "Iyy2", "Izz2", "m3", "g3", "Ixx3", "Iyy3", "Izz3", "g0")
#: the parameters the adaptive controller estimates (section 8.3, eq. 80), in this order
ADAPTIVE = ("m3", "Ixx3", "Iyy3", "Izz3")


def _rz(a):
    import sympy as sp
    return sp.Matrix([[sp.cos(a), -sp.sin(a), 0], [sp.sin(a), sp.cos(a), 0], [0, 0, 1]])


def _rx(a):
    import sympy as sp
    return sp.Matrix([[1, 0, 0], [0, sp.cos(a), -sp.sin(a)], [0, sp.sin(a), sp.cos(a)]])


@functools.lru_cache(maxsize=None)
def symbolic():
    """Symbols and sympy expressions: dict with q, qd, p (dict name->symbol), T, V, M, C, G."""
    import sympy as sp
    th, al, be = q = sp.symbols("theta alpha beta", real=True)
    qd = sp.symbols("thetad alphad betad", real=True)
    p = {n: sp.Symbol(n, real=True) for n in PARAMS}
    d1, a2 = p["d1"], p["a2"]
    R1 = _rz(th) * _rx(sp.pi / 2)
    o1 = sp.Matrix([0, 0, d1])
    R2 = R1 * _rz(al)
    R3 = R2 * _rz(be)
    o2 = o1 + R2 * sp.Matrix([a2, 0, 0])
    c2 = o1 + R2 * sp.Matrix([p["b"], 0, 0])
    c3 = o2 + R3 * sp.Matrix([p["g3"], 0, 0])
    qv, qdv = sp.Matrix(q), sp.Matrix(qd)

    def omega_body(R):
        Rdot = sum((R.diff(qi) * qdi for qi, qdi in zip(q, qd)), sp.zeros(3, 3))
        W = (R.T * Rdot).applyfunc(lambda e: sp.trigsimp(sp.expand(e)))
        return sp.Matrix([W[2, 1], W[0, 2], W[1, 0]])

    w1 = omega_body(_rz(th))            # link 1: body frame = F0 turned by θ (its z is z0 = y1)
    w2, w3 = omega_body(R2), omega_body(R3)
    v2 = c2.jacobian(qv) * qdv
    v3 = c3.jacobian(qv) * qdv
    I2 = sp.diag(p["Ixx2"], p["Iyy2"], p["Izz2"])
    I3 = sp.diag(p["Ixx3"], p["Iyy3"], p["Izz3"])
    T = (sp.Rational(1, 2) * p["Iyy1"] * w1[2] ** 2
         + sp.Rational(1, 2) * p["m2"] * (v2.T * v2)[0] + sp.Rational(1, 2) * (w2.T * I2 * w2)[0]
         + sp.Rational(1, 2) * p["m3"] * (v3.T * v3)[0] + sp.Rational(1, 2) * (w3.T * I3 * w3)[0])
    V = p["g0"] * (p["m2"] * c2[2] + p["m3"] * c3[2])     # link 1's height is constant
    M = sp.hessian(T, qd).applyfunc(sp.expand)
    G = sp.Matrix([sp.diff(V, qi) for qi in q])
    C = sp.zeros(3, 3)
    for i in range(3):
        for j in range(3):
            C[i, j] = sum(sp.Rational(1, 2) * (M[i, j].diff(q[k]) + M[i, k].diff(q[j]) - M[j, k].diff(q[i])) * qd[k]
                          for k in range(3))
    return {"q": q, "qd": qd, "p": p, "T": T, "V": V, "M": M, "C": C, "G": G,
            "tip": o2 + R3 * sp.Matrix([p["g3"], 0, 0]).subs(p["g3"], 0)}


@functools.lru_cache(maxsize=None)
def _lambdified():
    import sympy as sp
    s = symbolic()
    args = (*s["q"], *s["qd"], *[s["p"][n] for n in PARAMS])
    return (sp.lambdify(args, s["M"], "numpy", cse=True), sp.lambdify(args, s["C"], "numpy", cse=True),
            sp.lambdify(args, s["G"], "numpy", cse=True))


@functools.lru_cache(maxsize=None)
def _lambdified_mcg():
    """M, C, G flattened (9 + 9 + 3 entries) as one scalar function of plain floats (math module:
    no array is built per call; ~4 µs instead of ~20 µs for the numpy-module version)."""
    import sympy as sp
    s = symbolic()
    args = (*s["q"], *s["qd"], *[s["p"][n] for n in PARAMS])
    return sp.lambdify(args, list(s["M"]) + list(s["C"]) + list(s["G"]), "math", cse=True)


@functools.lru_cache(maxsize=None)
def _lambdified_regressor():
    import sympy as sp
    s = symbolic()
    qrd = sp.symbols("qr1d qr2d qr3d", real=True)
    qrdd = sp.symbols("qr1dd qr2dd qr3dd", real=True)
    tau = s["M"] * sp.Matrix(qrdd) + s["C"] * sp.Matrix(qrd) + s["G"]
    a = [s["p"][n] for n in ADAPTIVE]
    Y = tau.jacobian(sp.Matrix(a))
    y0 = tau.subs({ai: 0 for ai in a})
    args = (*s["q"], *s["qd"], *qrd, *qrdd, *[s["p"][n] for n in PARAMS])
    return sp.lambdify(args, list(y0) + list(Y), "math", cse=True)     # 3 + 12 floats (as _lambdified_mcg)


class ArmDynamics:
    """Numeric M(q), C(q, q̇), G(q) for one parameter set (lambdified from :func:`symbolic`).

    Args:
        params: mapping with every name of :data:`PARAMS` (SI units).
    """

    def __init__(self, params):
        missing = [n for n in PARAMS if n not in params]
        if missing:
            raise KeyError(f"missing dynamic parameters {missing}")
        self.params = {n: float(params[n]) for n in PARAMS}
        self._pv = tuple(self.params[n] for n in PARAMS)
        self._M, self._C, self._G = _lambdified()
        self._MCG = None
        self._Y = None
        self._mcg_buf = np.empty(21)
        self._mcg_views = (self._mcg_buf[:9].reshape(3, 3), self._mcg_buf[9:18].reshape(3, 3), self._mcg_buf[18:])
        self._y_buf = np.empty(3 + 3 * len(ADAPTIVE))
        self._y_views = (self._y_buf[:3], self._y_buf[3:].reshape(3, len(ADAPTIVE)))

    def with_params(self, **changes) -> "ArmDynamics":
        return ArmDynamics({**self.params, **changes})

    def M(self, q) -> np.ndarray:
        """Mass matrix [kg·m²], shape (3, 3)."""
        return np.asarray(self._M(*q, 0.0, 0.0, 0.0, *self._pv), float)

    def C(self, q, qd) -> np.ndarray:
        """Christoffel Coriolis/centrifugal matrix [kg·m²/s], shape (3, 3); Ṁ − 2C is skew."""
        return np.asarray(self._C(*q, *qd, *self._pv), float)

    def G(self, q) -> np.ndarray:
        """Gravity torque ∂V/∂q [N·m], shape (3,)."""
        return np.asarray(self._G(*q, 0.0, 0.0, 0.0, *self._pv), float).reshape(3)

    def bias(self, q, qd) -> np.ndarray:
        """C(q, q̇) q̇ + G(q) [N·m] (MuJoCo's ``qfrc_bias``)."""
        return self.C(q, qd) @ np.asarray(qd, float) + self.G(q)

    def qdd(self, q, qd, tau) -> np.ndarray:
        """Forward dynamics q̈ = M⁻¹(τ − C q̇ − G) [rad/s²]."""
        return np.linalg.solve(self.M(q), np.asarray(tau, float) - self.bias(q, qd))

    def mcg(self, q, qd):
        """(M, C, G) in one lambdified call (the controllers' per-step path; equals M(), C(), G()).

        The three arrays are views of one buffer that the next call overwrites: use them, or copy."""
        if self._MCG is None:
            self._MCG = _lambdified_mcg()
        self._mcg_buf[:] = self._MCG(*q, *qd, *self._pv)
        return self._mcg_views

    def regressor_fast(self, q, qd, qrd, qrdd) -> tuple[np.ndarray, np.ndarray]:
        """Same as :meth:`regressor`, from the symbolic Jacobian ∂τ_r/∂a (one lambdified call).

        Views of one buffer that the next call overwrites (as :meth:`mcg`)."""
        if self._Y is None:
            self._Y = _lambdified_regressor()
        self._y_buf[:] = self._Y(*q, *qd, *qrd, *qrdd, *self._pv)
        return self._y_views

    def regressor(self, q, qd, qrd, qrdd) -> tuple[np.ndarray, np.ndarray]:
        """Slotine-Li split M q̈_r + C q̇_r + G = Y0 + Y·a, a = (m3, Ixx3, Iyy3, Izz3) (eq. 80).

        The dynamics are linear in :data:`ADAPTIVE` (g3 held fixed), so column k of Y is the
        difference between the model with a_k = 1 and a_k = 0 (others 0).  Returns (Y0 (3,), Y (3, 4)).
        """
        def tau(dyn):
            return dyn.M(q) @ qrdd + dyn.C(q, qd) @ qrd + dyn.G(q)
        zero = self.with_params(**{n: 0.0 for n in ADAPTIVE})
        y0 = tau(zero)
        Y = np.empty((3, len(ADAPTIVE)))
        for k, n in enumerate(ADAPTIVE):
            Y[:, k] = tau(zero.with_params(**{n: 1.0})) - y0
        return y0, Y


def composite_link3(*, m_link: float, l_com: float, I_link, m_pay: float, l_pay: float, I_pay) -> dict:
    """Link 3 and a payload rigidly fixed to it, both with centres on the x3 axis, as one body.

    Mass m = m_link + m_pay, centre g3 = (m_link l_com + m_pay l_pay)/m, principal inertias about the
    composite centre by the parallel-axis theorem (offsets along x3 add to Iyy and Izz only).
    """
    m = m_link + m_pay
    g3 = (m_link * l_com + m_pay * l_pay) / m
    dl, dp = l_com - g3, l_pay - g3
    Ixx = I_link[0] + I_pay[0]
    Iyy = I_link[1] + m_link * dl ** 2 + I_pay[1] + m_pay * dp ** 2
    Izz = I_link[2] + m_link * dl ** 2 + I_pay[2] + m_pay * dp ** 2
    return {"m3": m, "g3": g3, "Ixx3": Ixx, "Iyy3": Iyy, "Izz3": Izz}
