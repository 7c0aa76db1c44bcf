"""Euler-Bernoulli reference for the physical flexible link (numpy/scipy only, no MuJoCo).

Uniform cantilever (clamped at the hub, x = 0; free at x = L) with a rigid tip body of mass M and
rotary inertia J about its centre of mass, which lies a distance e beyond the tip on the beam's
axis (the payload plate's face is at the tip, errata E002-09).  The body's centre moves by
w + e w' (small rotation); its kinetic energy ½M(ẇ + eẇ')² + ½Jẇ'² gives, through the boundary
terms of Hamilton's principle (for e = 0 the textbook case, e.g. Rao, *Vibration of Continuous
Systems*, §11.5)::

    w(0) = w'(0) = 0
    EI w''(L)  =  ω² [(J + M e²) w'(L) + M e w(L)]
    EI w'''(L) = −ω² M [w(L) + e w'(L)]

With w = a (cosh βx − cos βx) + b (sinh βx − sin βx), βL = λ, ω = λ² sqrt(EI/(ρA L⁴)), the two
tip conditions give a 2×2 determinant D(λ) = 0 whose roots are found by bracketing.  For
M = J = 0 it reduces to 1 + cos λ cosh λ = 0 (λ₁ = 1.8751041, the value of eq. 2.8).

Static tip deflection under gravity g (linear theory; the tip force M g and, through the offset,
the tip moment M g e)::

    δ = ρA g L⁴ / (8 EI) + M g L³ / (3 EI) + M g e L² / (2 EI)

And the hydraulic pressure response with the hub locked (θ̇ = 0) to a constant valve current I
(eqs 2.9-2.10 with P_L < P_s, I > 0): with s = sqrt(P_s − P_L),
Ṗ_L = a (K I s − C_tm P_L), a = 4β_e/V_t, which separates into a closed form t(P_L)
(:func:`locked_pressure_time`).
"""
from __future__ import annotations

import math

import numpy as np


def _det(lam: float, mu: float, j: float, eps: float = 0.0) -> float:
    """D(λ) (scaled): μ = M/(ρAL), j = J/(ρAL³) (J about the body's centre), ε = e/L."""
    ch, sh, c, s = math.cosh(lam), math.sinh(lam), math.cos(lam), math.sin(lam)
    # w'' , w', w, w''' at x = L for the two basis functions, in units of β^k (β = λ/L)
    # f1 = cosh − cos, f2 = sinh − sin
    f1, f2 = ch - c, sh - s
    d1f1, d1f2 = sh + s, ch - c
    d2f1, d2f2 = ch + c, sh + s
    d3f1, d3f2 = sh - s, ch + c
    # moment: d2 − (j + μ ε²) λ³ d1 − μ ε λ² w = 0   (ω² = λ⁴ EI/(ρA L⁴))
    jo = j + mu * eps * eps
    r1 = (d2f1 - jo * lam ** 3 * d1f1 - mu * eps * lam ** 2 * f1,
          d2f2 - jo * lam ** 3 * d1f2 - mu * eps * lam ** 2 * f2)
    # shear: d3 + μ λ (w + ε λ d1) = 0
    r2 = (d3f1 + mu * lam * (f1 + eps * lam * d1f1), d3f2 + mu * lam * (f2 + eps * lam * d1f2))
    return (r1[0] * r2[1] - r1[1] * r2[0]) / (ch * ch)


def clamped_tip_mass_lambdas(mu: float, j: float, n: int = 3, eps: float = 0.0) -> np.ndarray:
    """First ``n`` roots λᵢ = βᵢL of the frequency equation (shape (n,)); ε = e/L."""
    from scipy.optimize import brentq   # scipy at first use: mjarm's import stays light
    roots = []
    grid = np.linspace(1e-3, 4.0 * (n + 2), 4000 * (n + 2))
    vals = [_det(x, mu, j, eps) for x in grid]
    for a, b, fa, fb in zip(grid[:-1], grid[1:], vals[:-1], vals[1:]):
        if fa == 0.0 or fa * fb < 0:
            roots.append(brentq(_det, a, b, args=(mu, j, eps), xtol=1e-14, rtol=1e-14))
            if len(roots) == n:
                break
    return np.array(roots)


def clamped_tip_mass_frequencies(EI: float, rhoA: float, L: float, M: float = 0.0, J: float = 0.0,
                                 n: int = 3, *, e: float = 0.0) -> np.ndarray:
    """First ``n`` natural frequencies ω [rad/s] of the cantilever with a tip body (mass M, rotary
    inertia J about its centre, the centre e beyond the tip)."""
    lam = clamped_tip_mass_lambdas(M / (rhoA * L), J / (rhoA * L ** 3), n, e / L)
    return lam ** 2 * math.sqrt(EI / (rhoA * L ** 4))


def static_tip_deflection(EI: float, rhoA: float, L: float, M: float = 0.0, g: float = 9.80665, *,
                          e: float = 0.0) -> float:
    """Linear static tip deflection [m] (positive downward) under self-weight and a tip body of mass
    M whose centre is e beyond the tip."""
    return rhoA * g * L ** 4 / (8 * EI) + M * g * L ** 3 / (3 * EI) + M * g * e * L ** 2 / (2 * EI)


def locked_pressure_time(P, *, K: float, I: float, Ps: float, Ctm: float, Vt: float, Be: float,
                         P0: float = 0.0):
    """Time [s] at which the locked-hub pressure reaches ``P`` from ``P0`` (I > 0 mA, P < P∞).

    Ṗ = a (K I s − C (P_s − s²)), s = sqrt(P_s − P) → dt = −2 s ds / (a (C s² + K I s − C P_s));
    with the roots r₁ > 0 > r₂ of C s² + K I s − C P_s::

        t = −(2 / (a C (r₁ − r₂))) [ r₁ ln((s − r₁)/(s₀ − r₁)) − r₂ ln((s − r₂)/(s₀ − r₂)) ]
    """
    a = 4.0 * Be / Vt
    b = K * I
    disc = math.sqrt(b * b + 4 * Ctm * Ctm * Ps)
    r1, r2 = (-b + disc) / (2 * Ctm), (-b - disc) / (2 * Ctm)
    s = np.sqrt(Ps - np.asarray(P, float))
    s0 = math.sqrt(Ps - P0)
    return -(2.0 / (a * Ctm * (r1 - r2))) * (r1 * np.log((s - r1) / (s0 - r1)) - r2 * np.log((s - r2) / (s0 - r2)))


def locked_pressure_final(*, K: float, I: float, Ps: float, Ctm: float) -> float:
    """P∞ of the locked hub: K I sqrt(P_s − P) = C_tm P."""
    b = K * I
    r1 = (-b + math.sqrt(b * b + 4 * Ctm * Ctm * Ps)) / (2 * Ctm)
    return Ps - r1 * r1
