"""Independent reference of the seed-004 AGV "Agilino" (numpy / scipy / python-control only).

Nothing here imports MuJoCo or an mjarm physics module: these are the thesis' own equations, rebuilt
from the physics where the OCR garbled them, so that the MuJoCo model can be checked against them.

Equations (seed 004, ch. 7; numbering of the thesis)
----------------------------------------------------
Rigid body on the plane, logic centre O midway between the wheels, mass centre at r_m = (x_m, y_m)
in the body frame, J the yaw inertia about the mass centre, b1 the half track, R the wheel radius
(eqs 7.1-7.5, re-derived; the printed 7.1-7.3 agree with this)::

    M (v' - x_m w^2 - y_m w')                        = (tau_L + tau_R) / R
    (J + M (x_m^2 + y_m^2)) w' + x_m M w v - y_m M v' = b1 (tau_R - tau_L) / R

with the differential-drive kinematics (eq 7.20 and its yaw counterpart)::

    v = R (phi_R' + phi_L') / 2,      w = R (phi_R' - phi_L') / (2 b1)

In wheel coordinates this is ``Mphi(x_m, y_m) phi'' + tau_n(phi') = tau`` (eqs 7.6-7.11, which the OCR
destroyed); :func:`wheel_dynamics` returns both terms.  With x_m = y_m = 0 (eqs 7.12-7.14)::

    Jb = R^2/4 (M + J / b1^2),   Jc = R^2/4 (M - J / b1^2)

Motor at the motor shaft (eqs 7.15-7.19), the total inertia Jt = Jb/n^2 + J_GB + J_M::

    Jt phi_m'' + beta_t phi_m' + tau_d / n = Km Ia,   E = Kw phi_m',   Va = Ra Ia + La Ia' + E
    phi_m'/Va = (1/Kw) / (1 + tau_mec s + tau_mec tau_arm s^2),  tau_mec = Jt Ra/(Kw Km), tau_arm = La/Ra
"""
from __future__ import annotations

import dataclasses
import functools
import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:                   # the annotations only; the functions import it through _control()
    import control as ct

# --------------------------------------------------------------------------------------------------
# Parameters that follow from printed ones (eqs 7.13-7.19)
# --------------------------------------------------------------------------------------------------


def half_track_from_Jb(Jb: float, M: float, J: float, R: float) -> float:
    """b1 [m] solving eq 7.13, Jb = R^2/4 (M + J/b1^2)."""
    x = 4.0 * Jb / R**2 - M
    if x <= 0:
        raise ValueError("Jb too small for eq 7.13 to have a real half-track")
    return math.sqrt(J / x)


def half_track_from_Jc(Jc: float, M: float, J: float, R: float) -> float:
    """b1 [m] solving eq 7.14, Jc = R^2/4 (M - J/b1^2)."""
    x = M - 4.0 * Jc / R**2
    if x <= 0:
        raise ValueError("Jc too large for eq 7.14 to have a real half-track")
    return math.sqrt(J / x)


def Jb_Jc(M: float, J: float, R: float, b1: float) -> tuple[float, float]:
    """(Jb, Jc) [kg m^2] of eqs 7.13-7.14 (mass centre on the logic centre)."""
    return R**2 / 4 * (M + J / b1**2), R**2 / 4 * (M - J / b1**2)


def motor_electrical(Jt: float, Kw: float, Km: float, tau_mec: float, tau_arm: float) -> tuple[float, float]:
    """(Ra [ohm], La [H]) from eq 7.19: tau_mec = Jt Ra / (Kw Km), tau_arm = La / Ra."""
    Ra = tau_mec * Kw * Km / Jt
    return Ra, tau_arm * Ra


def friction_torque(phidot_m, *, viscous: float, coulomb: float, smooth: float = 0.0):
    """Eq 6.9 at the motor shaft: tau_f = beta phi_m' + tau_c sign(phi_m') [N m].

    The thesis prints only the positive-speed branch (``0.0029 phi_m' + 0.207``); the Coulomb part is
    taken odd in speed.  ``smooth`` > 0 replaces sign() by tanh(phi'/smooth).
    """
    w = np.asarray(phidot_m, float)
    sg = np.tanh(w / smooth) if smooth > 0 else np.sign(w)
    return viscous * w + coulomb * sg


# --------------------------------------------------------------------------------------------------
# Planar rigid-body dynamics in wheel coordinates (eqs 7.1-7.11 rebuilt)
# --------------------------------------------------------------------------------------------------


def wheel_dynamics(phidot, *, M: float, J: float, R: float, b1: float, xm: float = 0.0, ym: float = 0.0):
    """Mass matrix and velocity-product torques of the chassis in wheel coordinates.

    Args:
        phidot: wheel speeds (phi_L', phi_R') [rad/s], shape (2,).
    Returns:
        (Mphi, tau_n): Mphi shape (2, 2) [kg m^2] and tau_n shape (2,) [N m] such that
        ``Mphi @ phi'' + tau_n = (tau_L, tau_R)`` (wheel-side torques that reach the ground).
    """
    pl, pr = phidot
    v = R * (pr + pl) / 2
    w = R * (pr - pl) / (2 * b1)
    Jo = J + M * (xm**2 + ym**2)
    # generalized accelerations -> (v', w'):  v' = R/2 (pL''+pR''),  w' = R/(2 b1) (pR''-pL'')
    dv = np.array([R / 2, R / 2])
    dw = np.array([-R / (2 * b1), R / (2 * b1)])
    # A: (tau_L+tau_R)/R = M v' - M ym w' - M xm w^2 ;  B: b1 (tau_R-tau_L)/R = Jo w' - ym M v' + xm M w v
    A_acc = M * dv - M * ym * dw
    A_b = -M * xm * w**2
    B_acc = Jo * dw - ym * M * dv
    B_b = xm * M * w * v
    # tau_L = R/2 (A - B/b1), tau_R = R/2 (A + B/b1)
    Mphi = np.vstack([R / 2 * (A_acc - B_acc / b1), R / 2 * (A_acc + B_acc / b1)])
    tau_n = np.array([R / 2 * (A_b - B_b / b1), R / 2 * (A_b + B_b / b1)])
    return Mphi, tau_n


def body_velocity(phidot_L, phidot_R, *, R: float, b1: float):
    """Differential-drive kinematics: (v [m/s], w [rad/s]) from wheel speeds [rad/s] (eq 7.20)."""
    return R * (np.asarray(phidot_R) + phidot_L) / 2, R * (np.asarray(phidot_R) - phidot_L) / (2 * b1)


def wheel_speeds(v, w, *, R: float, b1: float):
    """Inverse kinematics: (phi_L', phi_R') [rad/s] from (v, w)."""
    v, w = np.asarray(v, float), np.asarray(w, float)
    return (v - b1 * w) / R, (v + b1 * w) / R


# --------------------------------------------------------------------------------------------------
# Transfer functions and compensators (eqs 7.18, 7.29, 7.30)
# --------------------------------------------------------------------------------------------------
@functools.cache
def _control():
    """(python-control, its Laplace variable s), imported at first use: the import costs ~2 s, which
    every ``mjarm`` command paid (``--help`` too) when this module imported it."""
    import control
    return control, control.tf("s")


def plant(Kw: float, tau_mec: float, tau_arm: float, *, form: str = "printed") -> ct.TransferFunction:
    """Motor speed / armature voltage, eq 7.18.

    form:
        ``"printed"``: (1/Kw) / (1 + tau_mec s + tau_mec tau_arm s^2) (exact for the R-L motor);
        ``"factored"``: (1/Kw) / ((1 + tau_mec s)(1 + tau_arm s)) (the usual tau_arm << tau_mec
        approximation; it adds tau_arm s to the denominator's linear term).
    """
    S = _control()[1]
    if form == "printed":
        return (1 / Kw) / (1 + tau_mec * S + tau_mec * tau_arm * S**2)
    if form == "factored":
        return (1 / Kw) / ((1 + tau_mec * S) * (1 + tau_arm * S))
    raise ValueError(f"unknown plant form {form!r}")


#: Eq 7.30 lag-network numbers as printed: (1 + a s)/(1 + b s) with (a, b) = (0.004, 0.001), (0.0004, 0.0001).
NETWORK_NUMBERS = ((0.004, 0.001), (0.0004, 0.0001))


def controller(which: int | str, *, Kcw: float = 23.75, reading: str = "corner") -> ct.TransferFunction:
    """Velocity controller Gcw1 (eq 7.29) or Gcw2 (eq 7.30).

    reading (controller 2 only):
        ``"printed"``: (1 + 0.004 s)/(1 + 0.001 s) (1 + 0.0004 s)/(1 + 0.0001 s): the numbers read as time
        constants, which makes two *lead* networks (zero below pole);
        ``"inverted"``: zero and pole time constants swapped (lag networks, but at 250-10000 rad/s);
        ``"corner"``: the numbers read as corner frequencies [rad/s], (1 + s/0.004)/(1 + s/0.001) ...,
        i.e. two lag networks of ratio 4 (high-frequency gain 1/16): the reading that reproduces
        Table 7.3 (errata E004-03).
    """
    S = _control()[1]
    c1 = Kcw / S
    if int(which) == 1:
        return c1
    if int(which) != 2:
        raise ValueError(f"unknown controller {which!r}")
    out = c1
    for a, b in NETWORK_NUMBERS:
        if reading == "printed":
            out = out * (1 + a * S) / (1 + b * S)
        elif reading == "inverted":
            out = out * (1 + b * S) / (1 + a * S)
        elif reading == "corner":
            out = out * (1 + S / a) / (1 + S / b)
        else:
            raise ValueError(f"unknown network reading {reading!r}")
    return out


def controller_sections(which: int | str, *, Kcw: float = 23.75, reading: str = "corner") -> list:
    """The controller as a cascade of first-order sections [Kcw/s, network 1, network 2].

    Their product is :func:`controller`; run section by section, the sampled controller stays well
    conditioned even when the lag poles (1e-4 rad/s) map to z = 1 - 1e-9 at a 0.1 ms step.
    """
    S = _control()[1]
    secs = [Kcw / S]
    if int(which) == 1:
        return secs
    for a, b in NETWORK_NUMBERS:
        if reading == "printed":
            secs.append((1 + a * S) / (1 + b * S))
        elif reading == "inverted":
            secs.append((1 + b * S) / (1 + a * S))
        elif reading == "corner":
            secs.append((1 + S / a) / (1 + S / b))
        else:
            raise ValueError(f"unknown network reading {reading!r}")
    return secs


def first_order_coeffs(sec_z) -> tuple[float, float, float]:
    """(b0, b1, a1) of a discrete first-order section y_k = b0 u_k + b1 u_k-1 - a1 y_k-1."""
    num = np.atleast_1d(np.asarray(sec_z.num[0][0], float))
    den = np.atleast_1d(np.asarray(sec_z.den[0][0], float))
    num = np.concatenate([np.zeros(2 - len(num)), num]) if len(num) < 2 else num
    if len(den) != 2 or len(num) != 2:
        raise ValueError("not a first-order section")
    return num[0] / den[0], num[1] / den[0], den[1] / den[0]


# --------------------------------------------------------------------------------------------------
# Metrics
# --------------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class LoopMetrics:
    """Frequency-domain figures of a loop L (Tables 7.2-7.3): dB, deg, rad/s."""

    gm_db: float
    pm_deg: float
    wc: float
    w180: float
    sp_db: float
    tp_db: float
    stable: bool


def loop_metrics(L, *, wmin: float = 1e-4, wmax: float | None = None, n: int = 40000) -> LoopMetrics:
    """GM, PM, crossover, and the peaks of S = 1/(1+L) and T = L/(1+L) on a log grid.

    For a discrete-time L the grid stops at the Nyquist frequency.
    """
    ct = _control()[0]
    gm, pm, w180, wc = ct.margin(L)
    if wmax is None:
        wmax = math.pi / L.dt if L.isdtime(strict=True) else 1e5
    w = np.logspace(math.log10(wmin), math.log10(wmax), n)
    Lw = np.squeeze(L(np.exp(1j * w * L.dt)) if L.isdtime(strict=True) else L(1j * w))
    Sm, Tm = np.abs(1 / (1 + Lw)), np.abs(Lw / (1 + Lw))
    T = ct.feedback(L, 1)
    poles = T.poles()
    stable = bool(np.all(np.abs(poles) < 1)) if L.isdtime(strict=True) else bool(np.all(poles.real < 0))
    db = lambda x: 20 * math.log10(x) if (x is not None and np.isfinite(x) and x > 0) else float("inf")
    return LoopMetrics(db(gm), float(pm), float(wc), float(w180), db(Sm.max()), db(Tm.max()), stable)


@dataclasses.dataclass(frozen=True)
class StepMetrics:
    """Step-response figures; every rise/settling definition computed, the table's ones named."""

    overshoot_pct: float
    tr_0_100: float     # first time y reaches the final value (the definition that reproduces Tables 7.2-7.3)
    tr_10_90: float
    tr_5_95: float
    ts_2pct: float      # last exit from the +-2 % band
    ts_5pct: float


def step_metrics(t, y, yfinal: float = 1.0) -> StepMetrics:
    """Metrics of a step response y(t) (shape (k,)); first crossings linearly interpolated."""
    t, y = np.asarray(t, float), np.asarray(y, float) / yfinal

    def first(level):
        i = np.flatnonzero(y >= level)
        if not len(i):
            return float("nan")
        i = i[0]
        if i == 0:
            return float(t[0])
        return float(t[i - 1] + (level - y[i - 1]) * (t[i] - t[i - 1]) / (y[i] - y[i - 1]))

    def settle(band):
        out = np.flatnonzero(np.abs(y - 1) > band)
        if not len(out):
            return float(t[0])
        i = out[-1]
        return float(t[min(i + 1, len(t) - 1)])

    return StepMetrics(float(max(y.max() - 1, 0) * 100), first(1.0), first(0.9) - first(0.1),
                       first(0.95) - first(0.05), settle(0.02), settle(0.05))


def closed_loop_step(L, t_end: float = 3.0, n: int = 300001):
    """(t, y) of the unit step of T = L/(1+L).

    Continuous: evaluated in closed form on a fine grid, y(t) = C V diag((e^{lambda t} - 1)/lambda)
    V^-1 B + D (modal form of the state-space realisation; needs distinct nonzero poles, true for
    every stable loop here).  Discrete: python-control's step response at the samples.
    """
    ct = _control()[0]
    T = ct.feedback(L, 1)
    if T.isdtime(strict=True):
        t = np.arange(0, t_end + T.dt / 2, T.dt)
        r = ct.step_response(T, t)
        return np.asarray(r.time), np.squeeze(np.asarray(r.outputs))
    t = np.linspace(0, t_end, n)
    ssys = ct.ss(T)
    A, B, C, D = (np.asarray(x, float) for x in (ssys.A, ssys.B, ssys.C, ssys.D))
    from scipy.linalg import matrix_balance
    A, Tb = matrix_balance(A)                 # diagonal similarity: better-conditioned eigenvectors
    B, C = np.linalg.solve(Tb, B), C @ Tb
    lam, V = np.linalg.eig(A)
    if np.any(np.abs(lam) < 1e-12) or np.linalg.cond(V) > 1e10:
        r = ct.step_response(T, t)
        return np.asarray(r.time), np.squeeze(np.asarray(r.outputs))
    cv = (C @ V).ravel()
    vb = np.linalg.solve(V, B).ravel()
    E = np.expm1(np.outer(t, lam)) / lam
    y = (E @ (cv * vb)).real + D[0, 0]
    return t, y


# --------------------------------------------------------------------------------------------------
# Requirements (eqs 7.22-7.28)
# --------------------------------------------------------------------------------------------------


def requirements(*, overshoot: float = 0.01, tr: float = 0.2, ts: float = 0.5, alpha: float = 0.02,
                 R0: float = 250.0, ebar: float = 1.0, Kw: float = 0.095) -> dict:
    """The requirement translations of eqs 7.22 and 7.25-7.28, as printed (second-order prototype).

    ``Tp_formula`` is 1/(2 zeta sqrt(1-zeta^2)) as printed; it is the resonance peak only for
    zeta < 1/sqrt(2): for larger zeta the prototype has no peak and Tp = 1 (``Tp_true``).
    """
    ls = abs(math.log(overshoot))
    z = ls / math.sqrt(math.pi**2 + ls**2)
    wnr = (math.pi - math.acos(z)) / (tr * math.sqrt(1 - z**2))
    wns = -math.log(alpha) / (ts * z)
    wn = max(wnr, wns)
    Tp = 1 / (2 * z * math.sqrt(1 - z**2))
    r8 = math.sqrt(1 + 8 * z**2)
    Sp = 2 * z * math.sqrt(2 + 4 * z**2 + 2 * r8) / (r8 + 4 * z**2 - 1)
    wc = wn * math.sqrt(math.sqrt(1 + 4 * z**4) - 2 * z**2)
    GMS, PMS = Sp / (Sp - 1), 2 * math.degrees(math.asin(1 / (2 * Sp)))
    GMT, PMT = 1 + 1 / Tp, 2 * math.degrees(math.asin(1 / (2 * Tp)))
    return {"Kcw_min": R0 * Kw / ebar, "zeta": z, "wnr": wnr, "wns": wns, "wn": wn,
            "Tp_formula": Tp, "Tp_true": Tp if z < 1 / math.sqrt(2) else 1.0, "Sp": Sp, "wc": wc,
            "GMS": GMS, "PMS": PMS, "GMT": GMT, "PMT": PMT, "GM": max(GMS, GMT), "PM": max(PMS, PMT),
            "ws": 2 * math.pi / 0.05}


def sp_of_prototype(z: float) -> float:
    """Exact peak of |S| for T = wn^2/(s^2 + 2 z wn s + wn^2) (numerical check of eq 7.26)."""
    w = np.logspace(-3, 3, 200001)
    s = 1j * w
    Sv = (s**2 + 2 * z * s) / (s**2 + 2 * z * s + 1)
    return float(np.abs(Sv).max())


# --------------------------------------------------------------------------------------------------
# Sampled loop (Ts = 50 ms)
# --------------------------------------------------------------------------------------------------
DISCRETIZATIONS = ("zoh", "tustin", "backward_diff", "euler", "matched")


def discretize(C, Ts: float, method: str):
    """Controller C(s) -> C(z).

    ``zoh``, ``tustin``, ``backward_diff``, ``euler`` (forward difference): python-control's
    sample_system.  ``matched``: poles and zeros mapped by z = e^{sT}, zeros at infinity moved to
    z = -1 up to the pole count minus one, gain matched at w = 1 rad/s (the DC gain is infinite
    because of the integrator; 1 rad/s is above the lag corners and far below Nyquist).
    """
    ct = _control()[0]
    if method not in DISCRETIZATIONS:
        raise ValueError(f"unknown discretization {method!r}")
    if method != "matched":
        return ct.sample_system(C, Ts, method=method)
    zc = np.exp(np.asarray(C.zeros()) * Ts)
    pc = np.exp(np.asarray(C.poles()) * Ts)
    nz_inf = len(pc) - len(zc) - 1
    zc = np.concatenate([zc, -np.ones(max(nz_inf, 0))])
    num, den = np.real(np.poly(zc)), np.real(np.poly(pc))
    Cz = ct.tf(num, den, Ts)
    w0 = 1.0
    k = abs(np.squeeze(C(1j * w0))) / abs(np.squeeze(Cz(np.exp(1j * w0 * Ts))))
    return ct.tf(k * num, den, Ts)


def freq_response(L, w):
    """L(jw) (continuous) or L(e^{jwT}) (discrete), shape like w."""
    w = np.asarray(w, float)
    x = np.exp(1j * w * L.dt) if L.isdtime(strict=True) else 1j * w
    num, den = (np.asarray(a, float).ravel() for a in (L.num[0][0], L.den[0][0]))
    return np.polyval(num, x) / np.polyval(den, x)


def margins(L, *, wmin: float = 1e-5, n: int = 200001) -> dict:
    """Gain and phase margins from the frequency response on a dense log grid (up to Nyquist).

    Every gain crossover (|L| = 1) and phase crossover (L real negative) is found; PM is the smallest
    phase margin over the gain crossovers, ``gm_db`` the gain increase that reaches -1 from the
    phase crossovers with |L| < 1 (inf if none), ``gm_down_db`` the gain *reduction* margin from
    crossovers with |L| > 1 (conditionally stable loops).  Stability from the closed-loop poles.
    """
    ct = _control()[0]
    wmax = (math.pi / L.dt) * (1 - 1e-9) if L.isdtime(strict=True) else 1e5
    w = np.logspace(math.log10(wmin), math.log10(wmax), n)
    Lw = freq_response(L, w)
    mag = np.abs(Lw)
    gc = np.flatnonzero(np.diff(np.sign(mag - 1)) != 0)
    pms, wcs = [], []
    for i in gc:
        f = (0 - math.log(mag[i])) / (math.log(mag[i + 1]) - math.log(mag[i]))
        wc = w[i] * (w[i + 1] / w[i]) ** f
        Lc = freq_response(L, np.array([wc]))[0]
        ang = float(np.degrees(np.angle(Lc)))            # (-180, 180]; > 0 means a phase below -180
        pms.append(180.0 + ang if ang <= 0 else ang - 180.0)
        wcs.append(float(wc))
    im = Lw.imag
    pc = np.flatnonzero((np.diff(np.sign(im)) != 0) & (Lw.real[:-1] < 0))
    gms_up, gms_dn, w180 = [], [], []
    for i in pc:
        f = im[i] / (im[i] - im[i + 1])
        wp = w[i] + f * (w[i + 1] - w[i])
        m = abs(freq_response(L, np.array([wp]))[0])
        (gms_up if m < 1 else gms_dn).append(-20 * math.log10(m))
        w180.append(float(wp))
    T = ct.feedback(ct.ss(L), 1)
    p = np.linalg.eigvals(np.asarray(T.A, float)) if np.asarray(T.A).size else np.array([])
    stable = bool(np.all(np.abs(p) < 1)) if L.isdtime(strict=True) else bool(np.all(p.real < 0))
    Sm, Tm = np.abs(1 / (1 + Lw)), np.abs(Lw / (1 + Lw))
    k = int(np.argmin(pms)) if pms else None
    return {"stable": stable, "pm_deg": pms[k] if pms else float("inf"), "wc": wcs[k] if pms else float("nan"),
            "gm_db": min(gms_up) if gms_up else float("inf"), "gm_down_db": max(gms_dn) if gms_dn else float("-inf"),
            "w180": w180, "n_gain_crossovers": len(wcs), "sp_db": 20 * math.log10(Sm.max()),
            "tp_db": 20 * math.log10(Tm.max()), "max_abs_pole": float(np.abs(p).max()) if p.size else 0.0}


def sampled_loop(P, C, Ts: float, *, method: str = "tustin", delay: int = 0):
    """Discrete loop C(z) z^-delay P_zoh(z): plant sampled exactly behind a zero-order hold."""
    ct = _control()[0]
    Pz = ct.sample_system(P, Ts, method="zoh")
    Cz = discretize(C, Ts, method)
    L = Cz * Pz
    if delay:
        L = L * ct.tf([1], [1] + [0] * delay, Ts)
    return L


def ss_arrays(sys) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) as float arrays of a SISO system (for the per-step controller)."""
    ct = _control()[0]
    ssys = ct.ss(sys)
    return (np.asarray(ssys.A, float), np.asarray(ssys.B, float).reshape(-1, 1),
            np.asarray(ssys.C, float).reshape(1, -1), np.asarray(ssys.D, float).reshape(1, 1))


# --------------------------------------------------------------------------------------------------
# Reference trajectories (seed 004 §7.4 straight start, §6 lap)
# --------------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Lap:
    """The lap used in place of the missing Fig 6.1: two straights joined by two half circles.

    The robot starts from rest, accelerates at ``acc`` to ``v`` (within the first straight); the lap ends
    back at the start point, moving at ``v``, after the second half circle.  On entering each half circle the yaw
    rate ramps linearly from 0 to v/radius over ``t_ramp`` (and back at the exit) so that the wheel
    speed references are continuous.  Each turn changes the heading by exactly pi.
    """

    v: float = 0.3
    acc: float = 1.0
    straight: float = 1.5
    radius: float = 0.6
    t_ramp: float = 0.5

    def segments(self):
        """[(duration, v_start, v_end, w_start, w_end)] piecewise-linear (v, w) profile."""
        wt = self.v / self.radius
        t_acc = self.v / self.acc
        t_str = self.straight / self.v
        # half circle: ramps contribute wt*t_ramp/2 each; the plateau makes up the rest of pi
        t_hold = (math.pi - wt * self.t_ramp) / wt
        if t_hold < 0:
            raise ValueError("t_ramp too long for the turn")
        d_acc = self.v * t_acc / 2
        turn = [(self.t_ramp, self.v, self.v, 0.0, wt), (t_hold, self.v, self.v, wt, wt),
                (self.t_ramp, self.v, self.v, wt, 0.0)]
        return ([(t_acc, 0.0, self.v, 0.0, 0.0), (max(t_str - d_acc / self.v, 0.0), self.v, self.v, 0, 0)]
                + turn + [(t_str, self.v, self.v, 0, 0)] + turn)

    @property
    def duration(self) -> float:
        return sum(s[0] for s in self.segments())

    def scalar(self, t: float) -> tuple[float, float, float, float]:
        """(v, w, v', w') at one time t (fast path of __call__, for per-step controllers)."""
        tab = self.__dict__.get("_tab")
        if tab is None:
            import bisect
            segs = [s for s in self.segments() if s[0] > 0]
            starts = np.cumsum([0.0] + [s[0] for s in segs])
            tab = (bisect.bisect_right, list(starts[:-1]), segs)
            object.__setattr__(self, "_tab", tab)
        bis, starts, segs = tab
        i = bis(starts, t) - 1
        if i < 0:
            i = 0
        dur, v0, v1, w0, w1 = segs[i]
        f = (t - starts[i]) / dur
        if f >= 1.0:          # past the end: hold the final values
            return v1, w1, 0.0, 0.0
        return v0 + (v1 - v0) * f, w0 + (w1 - w0) * f, (v1 - v0) / dur, (w1 - w0) / dur

    def __call__(self, t):
        """(v, w, v', w') at time(s) t."""
        t = np.atleast_1d(np.asarray(t, float))
        v = np.full_like(t, self.v)
        w = np.zeros_like(t)
        dv = np.zeros_like(t)
        dw = np.zeros_like(t)
        t0 = 0.0
        for dur, v0, v1, w0, w1 in self.segments():
            m = (t >= t0) & (t < t0 + dur)
            if dur > 0:
                f = (t[m] - t0) / dur
                v[m] = v0 + (v1 - v0) * f
                w[m] = w0 + (w1 - w0) * f
                dv[m] = (v1 - v0) / dur
                dw[m] = (w1 - w0) / dur
            t0 += dur
        return v, w, dv, dw


@dataclasses.dataclass(frozen=True)
class StraightStart:
    """§7.4: from rest at constant acceleration ``acc`` [m/s^2] up to ``v`` [m/s], then constant."""

    v: float = 0.5
    acc: float = 1.0
    duration: float = 1.5

    def scalar(self, t: float) -> tuple[float, float, float, float]:
        """(v, w, v', w') at one time t."""
        if t < self.v / self.acc:
            return self.acc * t, 0.0, self.acc, 0.0
        return self.v, 0.0, 0.0, 0.0

    def __call__(self, t):
        t = np.atleast_1d(np.asarray(t, float))
        ta = self.v / self.acc
        v = np.where(t < ta, self.acc * t, self.v)
        dv = np.where(t < ta, self.acc, 0.0)
        z = np.zeros_like(t)
        return v, z, dv, z


def integrate_pose(t, v, w):
    """Planar pose (x, y, theta) from body velocities by the trapezoid rule, shapes (k,)."""
    from scipy.integrate import cumulative_trapezoid
    th = cumulative_trapezoid(w, t, initial=0.0)
    x = cumulative_trapezoid(v * np.cos(th), t, initial=0.0)
    y = cumulative_trapezoid(v * np.sin(th), t, initial=0.0)
    return x, y, th


def motor_plant(*, Jt: float, Ra: float, La: float, Kw: float, Km: float, beta: float = 0.0):
    """Exact R-L motor + inertia speed/voltage TF: Km / ((Jt s + beta)(La s + Ra) + Km Kw) (eq 7.17)."""
    S = _control()[1]
    return Km / ((Jt * S + beta) * (La * S + Ra) + Km * Kw)


@dataclasses.dataclass(frozen=True)
class Trapezoid:
    """Straight run: accelerate at ``acc`` to ``v``, hold ``hold`` s, brake at -``acc`` to rest, rest ``rest`` s.

    With acc = 1 m/s^2 the motor-speed ramps are +-250 rad/s^2 (§7.3, eq 7.20: R0 = n v'/R).
    """

    v: float = 0.5
    acc: float = 1.0
    hold: float = 1.0
    rest: float = 0.5

    @property
    def t_ramp(self) -> float:
        return self.v / self.acc

    @property
    def duration(self) -> float:
        return 2 * self.t_ramp + self.hold + self.rest

    def scalar(self, t: float):
        ta = self.t_ramp
        if t < ta:
            return self.acc * t, 0.0, self.acc, 0.0
        if t < ta + self.hold:
            return self.v, 0.0, 0.0, 0.0
        if t < 2 * ta + self.hold:
            return self.v - self.acc * (t - ta - self.hold), 0.0, -self.acc, 0.0
        return 0.0, 0.0, 0.0, 0.0

    def __call__(self, t):
        out = np.array([self.scalar(float(x)) for x in np.atleast_1d(t)])
        return out[:, 0], out[:, 1], out[:, 2], out[:, 3]


def ramp_error_linear(L, R0: float, t):
    """Speed error e(t) = r - y of the loop L for a ramp r = R0 t (continuous), shape like t."""
    ct = _control()[0]
    Sns = ct.feedback(1, L)
    r = ct.forced_response(Sns, T=np.asarray(t, float), U=R0 * np.asarray(t, float))
    return np.squeeze(np.asarray(r.outputs))


def steady_ramp_error(*, R0: float, Kcw: float, Kw: float, Km: float, Ra: float, beta: float = 0.0) -> float:
    """Steady ramp error of the type-1 loop Kcw/s * motor with viscous friction beta (t -> infinity).

    Velocity constant Kv = Kcw Km / (Ra beta + Km Kw): e = R0 / Kv.  (The networks of Gcw2 have unit DC
    gain, so this is the same for both controllers — but reached only after the networks' slowest
    time constant, 1/0.0001 s.)
    """
    return R0 * (Ra * beta + Km * Kw) / (Kcw * Km)
