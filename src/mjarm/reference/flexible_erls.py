"""The thesis' own ERLS model of the single flexible link, rebuilt as its program computes it (seed 002).

Independent of MuJoCo (numpy/scipy only, no mjarm physics import).  Everything is SI; the valve
current is in **milliamperes** (the only unit in which the program's constants make sense, see
docs/errata/flexible.md E002-01).

Model (seed 002, eqs 2.1-2.2, App. A, App. B subroutines FORM, XLMMQQ, XLMMQN, XLMF, SMKN, SMMNQ,
SMFN, SMMNN, BIGFOR).  Generalised coordinates: θ (ERLS / hub angle) and V (tip displacement
normal to the ERLS line).  With one shape function ψ(x), x ∈ [-L, 0] measured from the tip,
ξ = L + x the distance from the hub, ρA the mass per length, a rigid tip load (mass M_L, first
moment M_x, second moments I_xx, I_yy) and a rotor inertia J_r::

    Mqq θ̈ + Mqn V̈ = Fq + T                                     (2.1)
    Mnq θ̈ + Mnn V̈ + c V̇ + Kn V = Fn                              (2.2)

    Mqq = ρA·Λ₃ + ρA V² ∫ψ² + M_L (L² + V²) + 2 M_x L + I_xx + I_yy + J_r
    Mqn = Mnq = ρA ∫ξψ + M_L L + M_x
    Mnn = ρA ∫ψ² + M_L
    Kn  = EI ∫ψ''² − ρA ∫ψ² θ̇²                                   (SMKN)
    Fq  = −2 (ρA ∫ψ² ∓ M_L) V V̇ θ̇ − g cosθ (ρA Λ₂ + M_L L + M_x) + g sinθ V (ρA ∫ψ + M_L)
          (the program's sign of the payload's Coriolis term is + M_L, the Lagrangian's − M_L: E002-16)
    Fn  = M_L θ̇² V − g cosθ (ρA ∫ψ + M_L)

where the program writes the rigid-arm moments with L = 1 (H11 = [ρA, −ρA/2, 0], XMQQ = ρA/3):
Λ₃ = 1/3 and Λ₂ = L − 1/2 "as run" (E002-03), versus L³/3 and L²/2 for the true arm.  The
integrals are taken, as in the program, by ONE 4-point Gauss rule over [−L, 0] (IMSL DQG4), or
exactly (``quadrature="exact"``).

Controller (eqs 3.1-3.12, subroutines CCO and REQTO): with Φ = θ + V/L,
B22 = Mqn − Mqq/L, B44 = Mnn − Mnq/L, CTA = B22/B44::

    T_req = (Mqq − CTA·Mnq)·(K_p (Φ_d − Φ) − K_v Φ̇) + CTA·(Fn − Kn V − c V̇) − Fq      (3.11)

Inverse hydraulics (3.13, subroutine REC), with the program's finite-difference pressure rate
over DELT = 0.006 s::

    P_Lr = T_req/(η_t D_m);  Q_r = D_m θ̇ + C_tm P_Lr + V_t (P_Lr − P_L)/(4 β_e·0.006)
    I_r  = Q_r / (K_v sqrt|P_s − P_Lr|)

Forward hydraulics (2.9-2.11, the program's DERIVATIVE section)::

    Ṗ_L = (4 β_e / V_t) (K_v I sqrt(P_s − P_L) − D_m θ̇ − C_tm P_L);   T = η_t P_L D_m

Integration: CSMP ``METHOD ADAMS`` (fixed-step second-order Adams-Bashforth), DELT = 0.006 s,
one derivative evaluation per step; the current applied in an evaluation is the required current
computed at the end of the previous one (the program's NOSORT order: XIINP = DEIC at the top).
"""
from __future__ import annotations

import dataclasses
import math
import numbers

import numpy as np

G = 9.8066  # m/s², FORM: G(3,1) = -9.80660000000000
INCH = 0.0254  # m
# The printed run's payload XIL (FORM) is that of one steel plate, 5.125 in square and 5/8 in thick, bolted
# with a face at the tip (E002-09): XIL(1,2) = m·t/2, XIL(2,2) = m·t²/3, XIL(3,3) = m·h²/12.
PLATE_SIDE_M = 5.125 * INCH
PLATE_THICKNESS_M = 0.625 * INCH


def plate_payload_moments(mass_kg: float, side_m: float = PLATE_SIDE_M,
                          thickness_m: float = PLATE_THICKNESS_M) -> tuple[float, float, float]:
    """(M_x, I_xx, I_yy) of a square plate of uniform density with one face at the tip (x outward
    along the arm, y transverse in the bending plane, moments about the tip): m·t/2, m·t²/3, m·h²/12,
    the form of FORM's XIL (errata E002-09)."""
    m, h, t = float(mass_kg), float(side_m), float(thickness_m)
    return m * t / 2.0, m * t * t / 3.0, m * h * h / 12.0


DIVERGED = 1e3  # |θ|, |V|, |θ̇|, |V̇| beyond this (rad, m, rad/s, m/s): the run has diverged

# 4-point Gauss-Legendre nodes/weights exactly as printed in IMSL DQG4 (App. B)
_DQG4_C = (0.43056815579702629, 0.16999052179242813)
_DQG4_W = (0.17392742256872693, 0.32607257743127307)


def dqg4(f, xl: float, xu: float) -> float:
    """IMSL DQG4: one 4-point Gauss rule over [xl, xu] (App. B), exact for degree-7 polynomials."""
    a, b = 0.5 * (xu + xl), xu - xl
    c1, c2 = _DQG4_C[0] * b, _DQG4_C[1] * b
    y = _DQG4_W[0] * (f(a + c1) + f(a - c1))
    return b * (y + _DQG4_W[1] * (f(a + c2) + f(a - c2)))


@dataclasses.dataclass(frozen=True)
class ShapeFunction:
    """ψ(x) = C1 ψ₁ + C2 ψ₂, ψᵢ = Aᵢ(cos βᵢx + cosh βᵢx) + sin βᵢx + sinh βᵢx, x ∈ [−L, 0] from the tip.

    Program constants (App. B, COMMON /FCDATA/).  Each ψᵢ is a clamped-free mode (clamped at
    x = −L, free at x = 0); C1, C2 make ψ(0) = 1 and ψ'(0) = 0 (Gannon's V(0) coefficient with the
    tip slope φ(0) constrained to zero).
    """

    C1: float = 0.515462194
    C2: float = -0.205906794
    A1: float = 1.362220557
    A2: float = 0.981867539
    b1: float = 1.877920950
    b2: float = 4.701142847

    def psi(self, x, d: int = 0):
        """d-th derivative of ψ at x (d = 0..3)."""
        x = np.asarray(x, float)
        out = 0.0
        for C, A, b in ((self.C1, self.A1, self.b1), (self.C2, self.A2, self.b2)):
            c, ch, s, sh = np.cos(b * x), np.cosh(b * x), np.sin(b * x), np.sinh(b * x)
            terms = [(A * (c + ch) + s + sh), (A * (-s + sh) + c + ch),
                     (A * (-c + ch) - s + sh), (A * (s + sh) - c + ch)][d]
            out = out + C * b ** d * terms
        return out

    @classmethod
    def from_modes(cls, L: float, b1L: float = 1.875104069, b2L: float = 4.694091133) -> "ShapeFunction":
        """Recompute every constant from β₁L, β₂L (eq. 2.8) and C1..C4 (ch. II.C)."""
        b1, b2 = b1L / L, b2L / L
        A1 = (math.sin(b1L) + math.sinh(b1L)) / (math.cos(b1L) + math.cosh(b1L))
        A2 = (math.sin(b2L) + math.sinh(b2L)) / (math.cos(b2L) + math.cosh(b2L))
        C1 = 2 * b2 / (4 * A1 * b2 - 4 * A2 * b1)
        C2 = -2 * b1 / (4 * A1 * b2 - 4 * A2 * b1)
        return cls(C1, C2, A1, A2, b1, b2)


@dataclasses.dataclass(frozen=True)
class ProgramConstants:
    """App. B XINIT / FORM constants (SI; current in mA).  See flexible.py for provenance."""

    L: float = 0.9985            # XLL, m
    A: float = 6.17795e-4        # effective cross-section, m²
    rho: float = 7861.05         # XMU, kg/m³
    E: float = 2.0e11            # Pa
    ZI: float = 4.065e-10        # m⁴ (OCR "4.065D-1"; reconstructed, E002-02)
    rho_A_H11: float = 4.856519  # H11(1,1), kg/m (= rho*A)
    Jr: float = 2 * 0.02746713   # XIR(2,2)+XIR(3,3), kg·m²
    DM: float = 6.2271e-5        # m³/rad
    TE: float = 0.9              # torque efficiency
    CTM: float = 3.7064772e-13   # m³/(s·Pa)
    KV: float = 2.402953e-9      # m³/(s·mA·Pa^0.5)
    PS: float = 1.37888e7        # Pa
    VT: float = 3.05127e-4       # m³
    BE: float = 690e6            # Pa
    ITORQ: float = 44.55495051   # initial torque of the 2.1151 kg run, N·m
    DELT: float = 0.006          # s
    ML_ref: float = 2.1151       # load of the printed run, kg
    MX_ref: float = 0.016785459  # XIL(1,2), kg·m
    Ixx_ref: float = 1.77679e-4  # XIL(2,2), kg·m²
    Iyy_ref: float = 2.986791e-3  # XIL(3,3), kg·m²
    f_damp_hz: float = 2.0       # "fundamental frequency predicted to be 2 Hz" (ch. IV.E)

    @property
    def EI(self) -> float:
        return self.E * self.ZI

    @property
    def rhoA(self) -> float:
        return self.rho * self.A


def table2_initial_deflection(load_kg: float, c: ProgramConstants = ProgramConstants(), *,
                              L_formula: float = 1.0) -> float:
    """The tip deflection V(0) [m] the program starts from (Table 2 × L; POSO(2) = −0.146064149).

    Reconstructed (E002-04): the arm weight ρA·g lumped at mid-span of a unit-length cantilever,
    5PL³/(48EI), plus the tip load M_L·g, PL³/(3EI), both with L = 1, and downward (negative).
    """
    EI = c.EI
    Lf = L_formula
    w = c.rhoA * G
    return -(5 * w * Lf ** 3 / (48 * EI) + load_kg * G * Lf ** 3 / (3 * EI))


class ErlsModel:
    """The program's one-shape-function ERLS model of the arm with tip load ``load_kg``.

    Args:
        load_kg: tip payload M_L (0, 2.115, 4.233 in the thesis).
        constants: program constants.
        quadrature: ``"dqg4"`` (as run) or ``"exact"`` (scipy quad).
        unit_length_arm: True (as run): rigid-arm moments with L = 1 (E002-03).
        load_inertia: ``"scaled"``: XIL of the printed 2.1151 kg run scaled by M_L/2.1151 (the
            program lists only that run's values); ``"point"``: a point mass at the tip;
            ``"plates"``: a stack of the printed run's steel plate (:func:`plate_payload_moments`),
            its thickness in proportion to M_L (4.233 kg: two plates, E002-09).
        zeta: small-motion damping ratio; the program adds c·V̇ with c = 2ζω, ω = 2π·2 Hz (ch. IV.E).
        consistent_inverse: REC with sqrt|P_s − P_L| instead of the program's sqrt|P_s − P_Lr|.
        h41_ocr: the load's gravity row H41 as the OCR of FORM reads it, [M_L, 0, M_x] (M_x in the
            sin θ column, so no M_x·g at θ = 0), instead of [M_L, M_x, 0] (E002-08 hypothesis table).
        load_coriolis: ``"program"`` (as run): XLMF adds the payload's velocity-force trace TFP,
            ``FTT = −2ρA·FP + SP + TFP + FTHP``, where the Lagrangian (and SMFN's ``FN = FP − SP + TP``
            for the same kind of trace) subtracts it, so the payload's Coriolis torque enters Fq as
            **+2 M_L V V̇ θ̇**; ``"physical"``: −2 M_L V V̇ θ̇ (E002-16).
    """

    def __init__(self, load_kg: float, constants: ProgramConstants = ProgramConstants(), *,
                 quadrature: str = "dqg4", unit_length_arm: bool = True, load_inertia: str = "scaled",
                 zeta: float = 0.0, shape: ShapeFunction | None = None, consistent_inverse: bool = False,
                 h41_ocr: bool = False, load_coriolis: str = "program"):
        c = self.c = constants
        self.consistent_inverse = bool(consistent_inverse)
        self.h41_ocr = bool(h41_ocr)
        if load_coriolis not in ("program", "physical"):
            raise ValueError(f"load_coriolis must be 'program' or 'physical', not {load_coriolis!r}")
        self.load_coriolis = load_coriolis
        self._cor_load = 1.0 if load_coriolis == "program" else -1.0   # sign of 2·M_L·V·V̇·θ̇ in Fq
        self.shape = shape or ShapeFunction()
        self.load = float(load_kg)
        if not (math.isfinite(self.load) and self.load >= 0.0):
            raise ValueError(f"ErlsModel: load_kg={load_kg!r}; allowed a finite mass >= 0 [kg]")
        if not (math.isfinite(zeta) and zeta >= 0.0):
            raise ValueError(f"ErlsModel: zeta={zeta!r}; allowed a finite damping ratio >= 0")
        L = c.L
        ps = self.shape.psi
        if quadrature == "dqg4":
            integ = lambda f: dqg4(f, -L, 0.0)  # noqa: E731
        elif quadrature == "exact":
            from scipy.integrate import quad
            integ = lambda f: quad(f, -L, 0.0, epsabs=1e-13, epsrel=1e-13, limit=200)[0]  # noqa: E731
        else:
            raise ValueError(f"quadrature must be 'dqg4' or 'exact', not {quadrature!r}")
        self.I_psi2 = integ(lambda x: ps(x) ** 2)           # XMQQP
        self.I_psi = integ(lambda x: ps(x))                 # H21(1,3)/(ρA)
        self.I_xipsi = integ(lambda x: (L + x) * ps(x))     # function SIX
        self.I_k = integ(lambda x: ps(x, 2) ** 2)           # XK11/(EI), function EIGHT squared
        rA = c.rho_A_H11 if unit_length_arm else c.rhoA
        self.rhoA = rA
        self.Lam3 = 1.0 / 3.0 if unit_length_arm else L ** 3 / 3.0
        self.Lam2 = (L - 0.5) if unit_length_arm else L ** 2 / 2.0
        s = self.load / c.ML_ref
        if load_inertia == "scaled":
            self.MX, self.Ixx, self.Iyy = c.MX_ref * s, c.Ixx_ref * s, c.Iyy_ref * s
        elif load_inertia == "point":
            self.MX = self.Ixx = self.Iyy = 0.0
        elif load_inertia == "plates":
            self.MX, self.Ixx, self.Iyy = plate_payload_moments(self.load, thickness_m=PLATE_THICKNESS_M * s)
        else:
            raise ValueError(f"load_inertia must be 'scaled', 'point' or 'plates', not {load_inertia!r}")
        self.K0 = c.EI * self.I_k
        self.Mnn = rA * self.I_psi2 + self.load
        self.Mqn = rA * self.I_xipsi + self.load * L + self.MX
        self.damping = 2.0 * zeta * 2 * math.pi * c.f_damp_hz

    # -- equations of motion -------------------------------------------------------------------
    def terms(self, th, thd, V, Vd):
        """(Mqq, Mqn, Mnq, Mnn, Kn, Fq, Fn) at a state (eqs 2.1-2.2 without the torque)."""
        c, ML, L, rA = self.c, self.load, self.c.L, self.rhoA
        Mqq = (rA * self.Lam3 + rA * V * V * self.I_psi2 + ML * (L * L + V * V) + 2 * self.MX * L
               + self.Ixx + self.Iyy + c.Jr)
        Kn = self.K0 - rA * self.I_psi2 * thd * thd
        cs, sn = math.cos(th), math.sin(th)
        mx_c, mx_s = (0.0, self.MX) if self.h41_ocr else (self.MX, 0.0)
        Fq = (2.0 * (-rA * self.I_psi2 + self._cor_load * ML) * V * Vd * thd
              - G * cs * (rA * self.Lam2 + ML * L + mx_c) + G * sn * (V * (rA * self.I_psi + ML) + mx_s))
        Fn = ML * thd * thd * V - G * cs * (rA * self.I_psi + ML)
        return Mqq, self.Mqn, self.Mqn, self.Mnn, Kn, Fq, Fn

    def accelerations(self, th, thd, V, Vd, torque):
        """(θ̈, V̈) from eqs 2.1-2.2 (subroutines BIGFOR, XLEQ)."""
        Mqq, Mqn, Mnq, Mnn, Kn, Fq, Fn = self.terms(th, thd, V, Vd)
        r1 = Fq + torque
        r2 = Fn - Kn * V - self.damping * Vd
        det = Mqq * Mnn - Mqn * Mnq
        return (r1 * Mnn - Mqn * r2) / det, (Mqq * r2 - Mnq * r1) / det

    def gravity_torque(self, th=0.0, V=0.0) -> float:
        """−Fq at rest: the torque that holds the arm (ITORQ of the printed run)."""
        return -self.terms(th, 0.0, V, 0.0)[5]

    def static_deflection(self) -> float:
        """The model's own static tip deflection at θ = 0: Kn V = Fn."""
        return self.terms(0.0, 0.0, 0.0, 0.0)[6] / self.K0

    # -- the thesis controller (CCO, REQTO) ----------------------------------------------------
    def required_torque(self, th, thd, V, Vd, phi_d, kv, kp):
        """T_req of eq. 3.11 (Φ̈_d = Φ̇_d = 0 as in the thesis); returns (T, CTB, FCO)."""
        L = self.c.L
        Mqq, Mqn, Mnq, Mnn, Kn, Fq, Fn = self.terms(th, thd, V, Vd)
        B22 = Mqn - Mqq / L
        B44 = Mnn - Mnq / L
        cta = B22 / B44
        ctb = Mqq - cta * Mnq
        fco = cta * Fn - cta * Kn * V - Fq - cta * self.damping * Vd
        phi, phid = th + V / L, thd + Vd / L
        return ctb * (-kv * phid + kp * (phi_d - phi)) + fco, ctb, fco

    def t0_split(self, V0: float, phi_d: float = 1.0, th0: float = 0.0) -> dict:
        """T_req at rest (θ̇ = V̇ = 0) as a + b·K_p: a = FCO (gain-independent), b = CTB·(Φ_d − Φ₀),
        with FCO's parts CTA·Fn, −CTA·Kn·V₀, −Fq (Table 5's maxima at t = 0, E002-08)."""
        L = self.c.L
        Mqq, Mqn, Mnq, Mnn, Kn, Fq, Fn = self.terms(th0, 0.0, V0, 0.0)
        cta = (Mqn - Mqq / L) / (Mnn - Mnq / L)
        ctb = Mqq - cta * Mnq
        out = {"a": cta * Fn - cta * Kn * V0 - Fq, "b": ctb * (phi_d - th0 - V0 / L), "CTA": cta, "CTB": ctb,
               "CTA_Fn": cta * Fn, "minus_CTA_Kn_V0": -cta * Kn * V0, "minus_Fq": -Fq}
        return {k: float(v) for k, v in out.items()}

    # -- hydraulics ------------------------------------------------------------------------------
    def required_current(self, torque, PL, thd, *, dt_fd: float | None = None) -> float:
        """Subroutine REC (eq. 3.13): the valve current [mA] for ``torque``.

        As run, the valve drop is taken at the *required* pressure, sqrt|P_s − P_Lr|; with
        ``self.consistent_inverse`` at the present pressure, sqrt|P_s − P_L| (the exact one-step
        inverse of 2.9-2.10; E002-09).
        """
        c = self.c
        dt = c.DELT if dt_fd is None else dt_fd
        PLr = torque / (c.TE * c.DM)
        Q = c.DM * thd + c.CTM * PLr + c.VT * (PLr - PL) / (4.0 * c.BE * dt)
        drop = (c.PS - PL) if self.consistent_inverse else (c.PS - PLr)
        return Q / (c.KV * math.sqrt(abs(drop)))

    def pressure_rate(self, current_mA, PL, thd) -> float:
        """Ṗ_L of eqs 2.9-2.10 as the program codes it (sqrt(P_s − P_L) for both flow directions)."""
        c = self.c
        Q = current_mA * c.KV * math.sqrt(abs(c.PS - PL))
        return 4.0 * c.BE / c.VT * (Q - c.DM * thd - c.CTM * PL)


@dataclasses.dataclass
class ThesisRun:
    """One run of the thesis program: arrays of shape (k,) at every step, SI (current in mA)."""

    t: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    V: np.ndarray
    V_dot: np.ndarray
    phi: np.ndarray
    phi_dot: np.ndarray
    phi_ddot: np.ndarray
    torque_req: np.ndarray
    torque_act: np.ndarray
    current: np.ndarray
    PL: np.ndarray
    phi_d: np.ndarray
    diverged_at: float | None = None   # set by ``on_diverge="truncate"``: the run stops before this time [s]


def advance(method: str, x, f, f_prev, t: float, h: float, stage, on_diverge: str):
    """One step of the program's integrator from (t, x) with derivative f: ``"ab2"`` (METHOD ADAMS:
    x + h(3f − f_prev)/2, Euler on the first step), ``"rk4"`` (``stage(t, x)`` evaluated at the three
    further stages) or ``"euler"``.  An arithmetic failure (the run blowing up) gives an all-inf state
    when ``on_diverge == "truncate"`` and is raised otherwise."""
    try:
        if method == "ab2" and f_prev is not None:
            return x + h * (1.5 * f - 0.5 * f_prev)
        if method == "rk4":
            k2 = stage(t + h / 2, x + h / 2 * f)
            k3 = stage(t + h / 2, x + h / 2 * k2)
            k4 = stage(t + h, x + h * k3)
            return x + h / 6 * (f + 2 * k2 + 2 * k3 + k4)
        return x + h * f
    except (OverflowError, ValueError, ZeroDivisionError):
        if on_diverge != "truncate":
            raise
        return np.full(len(x), np.inf)


def planned_input(t, phi0, target, slope=2.0):
    """Ramp from the initial angle with ``slope`` rad/s, then hold at ``target`` (Fig. 4.16)."""
    return np.minimum(phi0 + slope * np.asarray(t), target) if target >= phi0 else \
        np.maximum(phi0 - slope * np.asarray(t), target)


def simulate_thesis(model: ErlsModel, *, target: float = 1.0, kv: float = 2.0, kp: float = 1.0,
                    duration: float = 5.0, dt: float | None = None, input: str = "step",
                    saturation_mA: float | None = None, V0: float | None = None,
                    initial_torque: float | None = None, method: str = "ab2",
                    initial_current: float = 0.0, delay: bool = False,
                    hydraulics: bool = True, on_diverge: str = "raise") -> ThesisRun:
    """Run the program: state (θ, V, θ̇, V̇, P_L), fixed-step AB2 (CSMP ADAMS) or ``"euler"``.

    Args:
        V0: initial tip deflection [m] (default: Table 2's, :func:`table2_initial_deflection`).
        initial_torque: ITORQ [N·m] (default: the model's gravity torque at θ = 0 except for the
            printed 2.1151 kg run, whose ITORQ = 44.55495051 is used).
        saturation_mA: limit the applied current to ±this (Figs 4.24-4.26: 15 mA).
        hydraulics: False applies the required torque directly (ideal actuator).
        delay: True applies in each evaluation the current computed in the previous one.
        on_diverge: ``"raise"`` (FloatingPointError) or ``"truncate"``: return the run up to the last
            step before the divergence test fails (for plotting a diverging run).
    """
    if method not in ("ab2", "euler", "rk4"):
        raise ValueError(f"simulate_thesis: method={method!r}; allowed 'ab2', 'euler' or 'rk4'")
    if input not in ("step", "planned"):
        raise ValueError(f"simulate_thesis: input={input!r}; allowed 'step' or 'planned'")
    if on_diverge not in ("raise", "truncate"):
        raise ValueError(f"simulate_thesis: on_diverge={on_diverge!r}; allowed 'raise' or 'truncate'")
    for name, val in (("target", target), ("kv", kv), ("kp", kp), ("initial_current", initial_current),
                      ("V0", 0.0 if V0 is None else V0),
                      ("initial_torque", 0.0 if initial_torque is None else initial_torque)):
        if not (isinstance(val, numbers.Real) and not isinstance(val, bool) and math.isfinite(val)):
            raise ValueError(f"simulate_thesis: {name}={val!r}; allowed a finite number")
    if saturation_mA is not None and not (isinstance(saturation_mA, numbers.Real) and math.isfinite(saturation_mA)
                                          and saturation_mA > 0):
        raise ValueError(f"simulate_thesis: saturation_mA={saturation_mA!r}; allowed None or a finite current > 0 [mA]")
    c = model.c
    h = c.DELT if dt is None else dt
    if not (math.isfinite(duration) and duration > 0 and math.isfinite(h) and 0 < h <= duration):
        raise ValueError(f"simulate_thesis: duration={duration!r}, dt={h!r}; allowed 0 < dt <= duration, finite")
    n = int(round(duration / h))
    L = c.L
    if V0 is None:
        V0 = table2_initial_deflection(model.load, c)
    if initial_torque is None:
        initial_torque = c.ITORQ if abs(model.load - c.ML_ref) < 1e-9 else model.gravity_torque(0.0, V0)
    x = np.array([0.0, V0, 0.0, 0.0, initial_torque / (c.DM * c.TE)])  # θ, V, θ̇, V̇, P_L
    phi0 = V0 / L
    keys = ("theta", "theta_dot", "V", "V_dot", "phi", "phi_dot", "phi_ddot", "torque_req", "torque_act",
            "current", "PL", "phi_d")
    out = {k: np.empty(n + 1) for k in keys}
    t = np.arange(n + 1) * h
    sat = math.inf if saturation_mA is None else saturation_mA

    def deriv(tk, xk, cur):
        th, V, thd, Vd, PL = xk
        phi_d = target if input == "step" else float(planned_input(tk, phi0, target))
        Treq = model.required_torque(th, thd, V, Vd, phi_d, kv, kp)[0]
        if cur is None:                       # current computed from the same state (no delay)
            cur = model.required_current(Treq, PL, thd)
        applied = max(-sat, min(sat, cur))
        torque = c.TE * PL * c.DM if hydraulics else Treq
        thdd, Vdd = model.accelerations(th, thd, V, Vd, torque)
        PLd = model.pressure_rate(applied, PL, thd) if hydraulics else 0.0
        return np.array([thd, Vd, thdd, Vdd, PLd]), (phi_d, Treq, torque, applied, thdd, Vdd, cur)

    held = initial_current if delay else None
    f_prev = None
    for k in range(n + 1):
        f, (phi_d, Treq, torque, applied, thdd, Vdd, cur) = deriv(t[k], x, held)
        th, V, thd, Vd, PL = x
        for key, val in zip(keys, (th, thd, V, Vd, th + V / L, thd + Vd / L, thdd + Vdd / L, Treq, torque,
                                   applied, PL, phi_d)):
            out[key][k] = val
        if k == n:
            break
        xn = advance(method, x, f, f_prev, t[k], h, lambda tt, xx: deriv(tt, xx, held)[0], on_diverge)
        f_prev = f
        if delay:
            held = model.required_current(Treq, PL, thd)
        if not np.all(np.isfinite(xn)) or np.max(np.abs(xn[:4])) > DIVERGED:
            if on_diverge == "truncate":
                return ThesisRun(t=t[:k + 1], diverged_at=float(t[k + 1]),
                                 **{key: val[:k + 1] for key, val in out.items()})
            raise FloatingPointError(f"thesis model diverged at t = {t[k]:.4g} s")
        x = xn
    return ThesisRun(t=t, **out)


def settling_time(t, y, final, *, band=0.02, relative_to=None) -> float:
    """First time after which |y − final| ≤ band·|relative_to or final| for good (inf if never)."""
    ref = abs(final if relative_to is None else relative_to)
    outside = np.flatnonzero(np.abs(np.asarray(y) - final) > band * ref)
    if outside.size == 0:
        return float(t[0])
    if outside[-1] == len(t) - 1:
        return math.inf
    return float(t[outside[-1] + 1])
