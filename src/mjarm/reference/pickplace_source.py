"""The source's own M, C, G (seed 001, section 6.5, eqs. 57-60), transcribed as printed.

Symbols are those of :mod:`mjarm.reference.pickplace_dynamics`; the source's ``g`` (centre-of-mass
distance of link 3) is ``g3`` and its literal 9.81 is ``g0``; ``sαβ``, ``cαβ`` are sin(α+β), cos(α+β).
Where the OCR is ambiguous the reading chosen is noted (errata E001-03..E001-06 give the evidence).

:func:`compare` evaluates the printed terms against the independent derivation, symbolically.
"""
from __future__ import annotations

import functools

import numpy as np
import sympy as sp

from .pickplace_dynamics import symbolic


@functools.lru_cache(maxsize=None)
def printed():
    """Eqs. 57 (M), 59 (C), 60 (G) as printed: dict with sympy M (3×3), C (3×3), G (3×1)."""
    s = symbolic()
    th, al, be = s["q"]
    thd, ald, bed = s["qd"]
    P = s["p"]
    m2, m3, a2, b, g, g0 = P["m2"], P["m3"], P["a2"], P["b"], P["g3"], P["g0"]
    Iyy1, Ixx2, Iyy2, Izz2 = P["Iyy1"], P["Ixx2"], P["Iyy2"], P["Izz2"]
    Ixx3, Iyy3, Izz3 = P["Ixx3"], P["Iyy3"], P["Izz3"]
    sa, ca = sp.sin(al), sp.cos(al)
    sab, cab = sp.sin(al + be), sp.cos(al + be)
    sb, cb = sp.sin(be), sp.cos(be)
    # eq. 57
    M = sp.Matrix([
        [m2 * b**2 * ca**2 + m3 * (a2 * ca - g * cab)**2 + Iyy1 + Ixx2 * sa**2 + Iyy2 * ca**2
         + Ixx3 * sab**2 + Iyy3 * cab**2, 0, 0],
        [0, m2 * b**2 + m3 * a2**2 + m3 * g**2 + 2 * m3 * a2 * g * cb + Izz2 + Izz3, m3 * a2 * g * cb + m3 * g**2],
        [0, m3 * a2 * g * cb + m3 * g**2, m3 * g**2 + Izz3]])
    # eq. 59
    k2 = Ixx2 - Iyy2 - m2 * b**2 - m3 * a2**2
    k3 = Ixx3 - Iyy3 - m3 * g**2
    C11 = (sa * ca * ald * k2 + cab * sab * (ald + bed) * k3 + a2 * g * m3 * sab * ca * (ald + bed)
           + a2 * g * m3 * sa * cab * ald)
    C12 = sa * ca * thd * k2 + sab * cab * thd * k3 + (m3 * a2 * g * sa * cab + m3 * a2 * g * ca * sab) * thd
    C13 = sab * cab * thd * k3 + thd * (a2 * g * m3 * sab * ca)
    C = sp.Matrix([
        [C11, C12, C13],
        [-C12, -m3 * a2 * g * sb * bed, -m3 * a2 * g * sb * ald - a2 * g * sb * m3 * bed],
        [-C13, m3 * a2 * g * sb * ald, 0]])
    # eq. 60 (9.81 -> g0)
    a3 = sp.Symbol("a3", real=True)
    G = sp.Matrix([0, g0 * m2 * a2 * ca + g0 * m3 * a2 * ca + g0 * m3 * a3 * cab, g0 * m3 * a3 * cab])
    return {"M": M, "C": C, "G": G}


def _simp(e):
    return sp.simplify(sp.trigsimp(sp.expand_trig(sp.expand(e))))


@functools.lru_cache(maxsize=None)
def compare() -> dict:
    """Term-by-term differences printed − derived, simplified (sympy expressions).

    Returns dict with ``dM`` (3×3), ``dC`` (3×3), ``dG`` (3×1), ``skew_printed`` (Ṁ−2C + (Ṁ−2C)ᵀ for the
    printed M and C: zero iff the skew-symmetry claim holds), ``skew_derived`` (same for ours) and
    ``dCqd`` (the difference of C q̇, which is what enters the equations of motion).
    """
    s, src = symbolic(), printed()
    q, qd = s["q"], s["qd"]

    def mdot(M):
        return sum((M.diff(qi) * qdi for qi, qdi in zip(q, qd)), sp.zeros(3, 3))

    a3 = sp.Symbol("a3", real=True)
    out = {"dM": (src["M"] - s["M"]).applyfunc(_simp),
           "dC": (src["C"] - s["C"]).applyfunc(_simp),
           "dG": (src["G"] - s["G"]).applyfunc(_simp)}
    out["dCqd"] = (src["C"] * sp.Matrix(qd) - s["C"] * sp.Matrix(qd)).applyfunc(_simp)
    Np = mdot(src["M"]) - 2 * src["C"]
    Nd = mdot(s["M"]) - 2 * s["C"]
    out["skew_printed"] = (Np + Np.T).applyfunc(_simp)
    out["skew_derived"] = (Nd + Nd.T).applyfunc(_simp)
    out["a3"] = a3
    return out


def as_text(expr_matrix) -> list[str]:
    """Non-zero entries of a sympy matrix as ``"(i,j): expr"`` lines (1-based indices)."""
    lines = []
    for i in range(expr_matrix.rows):
        for j in range(expr_matrix.cols):
            e = expr_matrix[i, j]
            if e != 0:
                lines.append(f"({i + 1},{j + 1}): {sp.sstr(sp.factor(e))}")
    return lines


def printed_numeric(params: dict):
    """Lambdified printed M(q), C(q, q̇), G(q) for numeric use with ``params`` (plus ``a3``)."""
    s, src = symbolic(), printed()
    from .pickplace_dynamics import PARAMS
    a3 = sp.Symbol("a3", real=True)
    args = (*s["q"], *s["qd"], *[s["p"][n] for n in PARAMS], a3)
    fM, fC, fG = (sp.lambdify(args, src[k], "numpy") for k in ("M", "C", "G"))
    pv = [float(params[n]) for n in PARAMS] + [float(params["a3"])]

    def M(q):
        return np.asarray(fM(*q, 0, 0, 0, *pv), float)

    def C(q, qd):
        return np.asarray(fC(*q, *qd, *pv), float)

    def G(q):
        return np.asarray(fG(*q, 0, 0, 0, *pv), float).reshape(3)
    return M, C, G


def printed_mcg(params: dict):
    """fn(q, q̇) -> (M, C, G) of the printed eqs. 57-60 in one lambdified call (for integration)."""
    s, src = symbolic(), printed()
    from .pickplace_dynamics import PARAMS
    a3 = sp.Symbol("a3", real=True)
    args = (*s["q"], *s["qd"], *[s["p"][n] for n in PARAMS], a3)
    f = sp.lambdify(args, (src["M"], src["C"], src["G"]), "numpy", cse=True)
    pv = [float(params[n]) for n in PARAMS] + [float(params["a3"])]

    def mcg(q, qd):
        m, c, g = f(*q, *qd, *pv)
        return np.asarray(m, float), np.asarray(c, float), np.asarray(g, float).reshape(3)
    return mcg
