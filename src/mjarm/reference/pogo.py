"""Independent reference of the RoboPogo reaction-wheel pendulum (seed 003), numpy/scipy only.

Two sets of equations of motion are implemented here, both integrated with scipy and neither
touching MuJoCo:

**The report's equations** (seed 003 sec. 2.3, fig. 6; the appendix A2 lines ``Ipa = ...``,
``mp = ...``, ``Imc = tau*mm*Rr^2``).  The section-2.3 equation images are not in the OCR text;
mjarm reads them as the moment balance of the rod about the foot a and of the rotating inertia
about its centre c, with T the internal torque on the wheel (reaction −T on the rod)::

    Ipa·α̈1 = mp·g·l·sin α1 − T                     (rod, α1 absolute, 0 = upright)
    Imc·(α̈1 + α̈2) = T                               (wheel, α2 relative to the rod)
    T = κ·Km·i,   L·di/dt = V − R·i − κ·Km·α̇2       (motor through gear κ)

    Ipa = (β²+μ)·mr·l² + ν·mr·r² + me·l² + c_rr·mm·Rr² + 2·mm·l²   (appendix: c_rr = 3)
    mp  = mr·β + γ·(mm + 2·mw + me),   mm = 2·mw,   Imc = τ·mm·Rr²

**A first-principles derivation** (Lagrange, from the components the report lists in sec. 2.2):
rod (mr at β·l, own inertia μ·mr·l² + ν·mr·r²), extra mass me at l, the perpendicular wheel pair
(mm at l, hoops rotated about a diameter: ½·mm·Rr²), the rotating wheel pair (mm at l, spin
inertia τ·mm·Rr² about c).  With q = (α1, α2)::

    M = [[A + Imc, Imc], [Imc, Imc]],   A = Σ_rod-fixed (m·d² + J) + mm·l²
    M·q̈ = [G·sin α1, T],                G = g·Σ m·d   (all masses)

The two coincide exactly when A equals the report's Ipa, i.e. when the perpendicular wheels are
given the report's inertia c_rr·mm·Rr² instead of ½·mm·Rr² (see docs/errata/pogo.md, E003-01).

State vector everywhere: x = (α1, α2, α̇1, α̇2, i) in rad, rad, rad/s, rad/s, A.
"""
from __future__ import annotations

import dataclasses
import math
import numbers

import numpy as np


@dataclasses.dataclass(frozen=True)
class Constants:
    """SI constants of one pogo configuration (plain floats; built from a ParamSet by the system)."""

    l: float = 0.35
    r: float = 0.1
    mr: float = 1.0
    beta: float = 0.5
    mu: float = 1.0 / 12.0
    nu: float = 1.0 / 12.0
    me: float = 0.6
    Rr: float = 0.1
    mw: float = 0.24
    gamma: float = 1.0
    tau: float = 1.0
    c_rr: float = 3.0          # coefficient of mm·Rr² in Ipa (appendix: 3)
    c_perp: float = 0.5        # first-principles: perpendicular hoops about a diameter, ½·mm·Rr²
    g: float = 9.807
    kappa: float = 7.0
    Km: float = 24.0 / (8790.0 * math.pi / 30.0)   # Ke = Kt [V·s/rad = N·m/A]
    R: float = 2.45
    L: float = 0.0245

    @property
    def mm(self) -> float:
        return 2.0 * self.mw

    @property
    def Imc(self) -> float:
        return self.tau * self.mm * self.Rr ** 2

    @property
    def Ipa(self) -> float:
        """The appendix A2 formula (with c_rr as the coefficient of mm·Rr²)."""
        return ((self.beta ** 2 + self.mu) * self.mr * self.l ** 2 + self.nu * self.mr * self.r ** 2
                + self.me * self.l ** 2 + self.c_rr * self.mm * self.Rr ** 2 + 2.0 * self.mm * self.l ** 2)

    @property
    def mp(self) -> float:
        return self.mr * self.beta + self.gamma * (self.mm + 2.0 * self.mw + self.me)

    # first-principles components: (mass, distance from a along the rod, own inertia about y)
    def components(self, c_perp: float | None = None):
        cp = self.c_perp if c_perp is None else c_perp
        mm, l = self.mm, self.l
        rod_fixed = [(self.mr, self.beta * l, self.mu * self.mr * l ** 2 + self.nu * self.mr * self.r ** 2),
                     (self.me, self.gamma * l, 0.0),
                     (mm, self.gamma * l, cp * mm * self.Rr ** 2)]
        wheel = (mm, self.gamma * l, self.Imc)
        return rod_fixed, wheel

    def lagrange_terms(self, c_perp: float | None = None):
        """(A, Imc, G): rod-equation inertia A, wheel spin inertia, gravity moment G [N·m]."""
        rod_fixed, (mw_, dw, Jw) = self.components(c_perp)
        A = sum(m * d * d + J for m, d, J in rod_fixed) + mw_ * dw * dw
        G = self.g * (sum(m * d for m, d, _ in rod_fixed) + mw_ * dw)
        return A, Jw, G

    @property
    def no_load_speed(self) -> float:
        """Motor no-load speed at 24 V [rad/s] (= 8790 rpm by the definition of Ke)."""
        return 24.0 / self.Km


def rhs_report(t, x, c: Constants, volts):
    """Time derivative of x under the report's equations; ``volts`` is a number or ``volts(t, x)``."""
    a1, _a2, w1, w2, i = x
    V = volts(t, x) if callable(volts) else volts
    T = c.kappa * c.Km * i
    a1dd = (c.mp * c.g * c.l * math.sin(a1) - T) / c.Ipa
    a2dd = T / c.Imc - a1dd
    di = (V - c.R * i - c.kappa * c.Km * w2) / c.L
    return np.array([w1, w2, a1dd, a2dd, di])


def rhs_lagrange(t, x, c: Constants, volts, c_perp: float | None = None):
    """Time derivative of x under the first-principles (Lagrange) equations."""
    a1, _a2, w1, w2, i = x
    V = volts(t, x) if callable(volts) else volts
    A, J, G = c.lagrange_terms(c_perp)
    T = c.kappa * c.Km * i
    M = np.array([[A + J, J], [J, J]])
    qdd = np.linalg.solve(M, np.array([G * math.sin(a1), T]))
    di = (V - c.R * i - c.kappa * c.Km * w2) / c.L
    return np.array([w1, w2, qdd[0], qdd[1], di])


def integrate(c: Constants, x0, t_eval, *, volts=0.0, form: str = "report", c_perp: float | None = None,
              rtol: float = 1e-11, atol: float = 1e-12):
    """Integrate from x0 (shape (5,)) and return states at ``t_eval`` (shape (k, 5)).

    ``form`` is ``"report"`` or ``"lagrange"``; DOP853 with the stated tolerances.
    """
    from scipy.integrate import solve_ivp   # scipy at first use: mjarm's import stays light
    if form == "report":
        f = lambda t, x: rhs_report(t, x, c, volts)  # noqa: E731
    elif form == "lagrange":
        f = lambda t, x: rhs_lagrange(t, x, c, volts, c_perp)  # noqa: E731
    else:
        raise ValueError(f"form must be 'report' or 'lagrange', not {form!r}")
    t_eval = np.asarray(t_eval, float)
    # a non-finite input never meets DOP853's tolerance: the step shrinks without end (a hang, not an error)
    if not callable(volts) and not math.isfinite(float(volts)):
        raise ValueError(f"integrate: volts={volts!r}; allowed a finite number or a function volts(t, x)")
    if not (np.all(np.isfinite(np.asarray(x0, float))) and np.all(np.isfinite(t_eval)) and t_eval.size >= 2
            and np.all(np.diff(t_eval) > 0)):
        raise ValueError("integrate: x0 and t_eval must be finite, t_eval increasing with at least 2 points")
    sol = solve_ivp(f, (float(t_eval[0]), float(t_eval[-1])), np.asarray(x0, float), method="DOP853",
                    t_eval=t_eval, rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(sol.message)
    return sol.y.T


def linear_model(c: Constants, *, about: str = "upright", with_current: bool = True):
    """Continuous linear model (A, B) of the report's equations about upright (α1 = 0) or hanging (π).

    States (α1, α2, α̇1, α̇2, i) with input V when ``with_current``; otherwise the report's
    3rd-order model (α1, α̇1, α̇2) with L = 0 (appendix: "LmoverRm NOT USED IN LINEAR MODEL"),
    where T = κ·Km·(V − κ·Km·α̇2)/R.
    """
    s = 1.0 if about == "upright" else -1.0
    k = c.mp * c.g * c.l * s / c.Ipa         # d(α̈1)/dα1 from gravity
    kt = c.kappa * c.Km
    if with_current:
        A = np.zeros((5, 5))
        A[0, 2] = A[1, 3] = 1.0
        A[2, 0] = k
        A[2, 4] = -kt / c.Ipa
        A[3, 0] = -k
        A[3, 4] = kt / c.Imc + kt / c.Ipa
        A[4, 3] = -kt / c.L
        A[4, 4] = -c.R / c.L
        B = np.zeros((5, 1))
        B[4, 0] = 1.0 / c.L
        return A, B
    b = kt / c.R                               # T = b·V − b·kt·α̇2
    A = np.array([[0.0, 1.0, 0.0],
                  [k, 0.0, b * kt / c.Ipa],
                  [-k, 0.0, -b * kt * (1.0 / c.Imc + 1.0 / c.Ipa)]])
    B = np.array([[0.0], [-b / c.Ipa], [b * (1.0 / c.Imc + 1.0 / c.Ipa)]])
    return A, B


# ---------------------------------------------------------------------------------------------
# Vectorised fixed-step integration of the report's equations over a batch of configurations
# ---------------------------------------------------------------------------------------------

def _check_batch(fn: str, a1_0, volts, duration, h) -> np.ndarray:
    """``a1_0`` as a float array, or ValueError naming the bad argument (0 < h <= duration, finite)."""
    if not (math.isfinite(h) and math.isfinite(duration) and 0.0 < h <= duration):
        raise ValueError(f"{fn}: duration={duration!r}, h={h!r}; allowed 0 < h <= duration, finite")
    a1_0 = np.asarray(a1_0, float)
    if not np.all(np.isfinite(a1_0)) or not np.all(np.isfinite(volts)):
        raise ValueError(f"{fn}: a1_0={a1_0!r}, volts={volts!r}; allowed finite numbers")
    return a1_0


def batch_rk4(a1_0, *, Ipa, mpgl, Imc, kt, R, L, volts, duration, h=5e-4, stop_below=0.0, stop_above=None):
    """Classic RK4 of the report's equations for arrays of configurations (all shape (n,)).

    Starts from rest at α1 = a1_0 with zero current and constant terminal voltage ``volts``.
    Returns the minimum of α1 over the run for each configuration (the appendix's
    ``y = min(rod.signals.values(:,1))``); a run stops counting once α1 ≤ ``stop_below``
    (reached upright) or, if given, ≥ ``stop_above`` (fell).
    """
    a1_0 = _check_batch("batch_rk4", a1_0, volts, duration, h)
    x = np.zeros((5,) + a1_0.shape)
    x[0] = a1_0
    ymin = a1_0.copy()
    active = np.ones(a1_0.shape, bool)

    def f(x):
        T = kt * x[4]
        a1dd = (mpgl * np.sin(x[0]) - T) / Ipa
        return np.stack([x[2], x[3], a1dd, T / Imc - a1dd, (volts - R * x[4] - kt * x[3]) / L])

    n = int(round(duration / h))
    for _ in range(n):
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        np.minimum(ymin, np.where(active, x[0], ymin), out=ymin)
        active &= x[0] > stop_below
        if stop_above is not None:
            active &= x[0] < stop_above
        if not active.any():
            break
    return ymin


def bisect_max_angle(reaches, lo: float, hi: float, accuracy: float, *, appendix: bool = True):
    """The appendix A2 bisection, vectorised: ``reaches(a0) -> bool array`` over a batch.

    ``a = 0; b = 90; e = accuracy; while e >= accuracy: a1_0 = a + (b-a)/2; sim; if y <= 0: a = a1_0
    else: b = a1_0; e = |b - a|``.  Returns ``a`` (the largest tested angle that reached upright;
    0 if none) and the number of simulations.  Works on arrays ``lo``/``hi`` of the batch shape.
    """
    a = np.array(lo, float)
    b = np.array(hi, float)
    e = np.full(np.broadcast(a, b).shape, accuracy)
    nsim = 0
    while np.any(e >= accuracy):
        mid = a + (b - a) / 2
        ok = reaches(mid)
        nsim += 1
        a = np.where(ok, mid, a)
        b = np.where(ok, b, mid)
        e = np.abs(b - a)
    return a, nsim


# ---------------------------------------------------------------------------------------------
# Frequency estimates of a free swing
# ---------------------------------------------------------------------------------------------

def report_dft(angle_deg, *, Fs: float = 20.0, L: int = 401):
    """Appendix C: ``NFFT = 2^nextpow2(L); Y = fft(angle−180, NFFT)/L; f = Fs/2*linspace(0,1,NFFT/2)``.

    ``angle_deg`` sampled at Fs from t = 0 (at least L samples; degrees from upright).
    Returns (f, |Y| single-sided = 2|Y(1:NFFT/2)|, peak frequency [Hz]).
    """
    y = np.asarray(angle_deg, float)[:L] - 180.0
    nfft = 1 << int(math.ceil(math.log2(L)))
    Y = np.fft.fft(y, nfft) / L
    f = Fs / 2 * np.linspace(0.0, 1.0, nfft // 2)
    amp = 2 * np.abs(Y[: nfft // 2])
    k = int(np.argmax(amp[1:])) + 1
    return f, amp, float(f[k])


def crossing_frequency(t, angle, centre: float):
    """Mean frequency from linearly interpolated upward crossings of ``centre`` [Hz] (and count)."""
    y = np.asarray(angle, float) - centre
    idx = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    if len(idx) < 2:
        return float("nan"), len(idx)
    tc = t[idx] - y[idx] * (t[idx + 1] - t[idx]) / (y[idx + 1] - y[idx])
    return float((len(tc) - 1) / (tc[-1] - tc[0])), len(tc)


def batch_swing(a1_0, *, Ipa, mpgl, Imc, kt, R, L, duration, h=1e-3, record_every=1, volts=0.0):
    """Vectorised RK4 trajectories of α1 (shape (k, n)) from rest at a1_0 with constant voltage.

    Used for the free-swing frequency over the whole appendix grid (one column per configuration).
    """
    a1_0 = _check_batch("batch_swing", a1_0, volts, duration, h)
    if isinstance(record_every, bool) or not isinstance(record_every, numbers.Integral) or record_every < 1:
        raise ValueError(f"batch_swing: record_every={record_every!r}; allowed a whole number >= 1")
    x = np.zeros((5,) + a1_0.shape)
    x[0] = a1_0

    def f(x):
        T = kt * x[4]
        a1dd = (mpgl * np.sin(x[0]) - T) / Ipa
        return np.stack([x[2], x[3], a1dd, T / Imc - a1dd, (volts - R * x[4] - kt * x[3]) / L])

    n = int(round(duration / h))
    out = [x[0].copy()]
    for k in range(1, n + 1):
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        if k % record_every == 0:
            out.append(x[0].copy())
    return np.arange(len(out)) * h * record_every, np.array(out)
