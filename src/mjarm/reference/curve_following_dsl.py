"""Replay of the seed-000 DSL/VS programs for the rectangular arm (Appendices C, D, E, F).

Kalogiros (1987), "Automatic control of robot motion", NPS thesis.  The listing integrates, for
each axis i (motor angle CRi in rad, thesis units oz·in·s):

* the ideal model (eq. 3.2):           C̈ = KM·V,
* the curve (eqs. 3.12-3.14, App. C):  Ẋ = sign(E)·A·K1·sqrt|E|,  A = sqrt(2·KM0·VSAT), E = RTH − C,
* the amplifier (App. C):              V = LIMIT(−VSAT, VSAT, K2·(Ẋ − K·Ċ)),
* the servo motor (eq. 3.1, App. C):   MP = REALPL(0, L/R, (V − KV·ĊR)/R)  (first-order lag),
                                       ĊR̈ = (KT·MP − BM·ĊR − TL)/JTOT,
  with JTOT = J + JM, and the listing's ``JM = TM*RO`` (text eq. 4.1: ``TM*RO**2``),

by fixed-step RK4 (``METHOD RKSFX``, ``DELT``), every derivative evaluation recomputing Ẋ and V
(DSL's DERIVATIVE section runs at every RK stage), and a SAMPLE section every ``T`` that updates KM
by eq. 4.9 while the model has not reached the curve and resets the model state to the motor state
(ch. IV.C).  Written with numpy only, vectorised over the axes; shares no code with the MuJoCo path.
"""
from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class DSLAxes:
    """Per-axis constants of the DSL program, thesis units (arrays of shape (n,)).

    jtot: total inertia seen by the motor [oz·in·s²]; kt [oz·in/A]; kv [V·s/rad]; r [ohm];
    l [H]; bm [oz·in·s/rad]; tl: constant load torque [oz·in] (the listing's TL1..TL3);
    km0: initial model gain [rad/(V·s²)]; ref: step command in motor rad.
    """

    jtot: np.ndarray
    kt: np.ndarray
    kv: np.ndarray
    r: np.ndarray
    l: np.ndarray
    bm: np.ndarray
    tl: np.ndarray
    km0: np.ndarray
    ref: np.ndarray


@dataclasses.dataclass(frozen=True)
class DSLController:
    """Controller constants of the listing (Appendix C PARAM cards)."""

    k: float = 1.0          # velocity feedback gain K
    k1: float = 0.6         # curve scaling constant K1
    k2: float = 10000.0     # amplifier gain K2
    vsat: float = 150.0     # amplifier saturation [V]
    t_sample: float = 0.00025  # SAMPLE interval T = DELS [s]
    delt: float = 0.00005   # RK4 step DELT [s]
    signed_switch: bool = False  # False: the listing's ``IF (CDOT.GT.XDOT) SW=1``; True: |Ċ| > |Ẋ|
    velocity: str = "measured"   # "measured": ĊR as integrated; "estimator": eqs. 4.10-4.11


@dataclasses.dataclass
class DSLTrace:
    """Recorded signals, sampled every ``record_every`` RK steps (thesis units, motor rad)."""

    t: np.ndarray          # (k,)
    c: np.ndarray          # (k, n) model position C
    cdot: np.ndarray       # (k, n) model velocity Ċ
    xdot: np.ndarray       # (k, n) commanded velocity Ẋ
    cr: np.ndarray         # (k, n) motor position CR
    crdot: np.ndarray      # (k, n) motor velocity ĊR
    current: np.ndarray    # (k, n) armature current MP [A]
    v: np.ndarray          # (k, n) amplifier output [V]
    km: np.ndarray         # (k, n) model gain after the last SAMPLE
    rth: np.ndarray        # (k, n) command [rad]


def simulate(axes: DSLAxes, ctl: DSLController, t_final: float, *, command=None,
             record_every: int = 1, cr0=None) -> DSLTrace:
    """Integrate the DSL program from rest to ``t_final``.

    Args:
        axes: per-axis constants.
        ctl: controller constants.
        t_final: FINTIM [s].
        command: optional callable ``command(t) -> (n,)`` giving RTH in motor rad; default the
            listing's ``REF*STEP(0.0)``.
        record_every: record every k-th RK step.
        cr0: optional initial motor/model positions (n,) [rad].
    """
    n = axes.jtot.shape[0]
    h = ctl.delt
    nsteps = int(round(t_final / h))
    steps_per_sample = int(round(ctl.t_sample / h))
    a = np.sqrt(2.0 * axes.km0 * ctl.vsat)      # A is computed once, in INITIAL, from the initial KM
    km = axes.km0.astype(float).copy()
    if command is None:
        ref = axes.ref.astype(float)
        command = lambda t: ref  # noqa: E731  (REF*STEP(0.0))
    # state y = [C, Ċ, MP, CR, ĊR] each (n,)
    y = np.zeros((5, n))
    if cr0 is not None:
        y[0] = cr0
        y[3] = cr0
    tau_e = axes.l / axes.r

    def deriv(t, y):
        c, cdot, mp, cr, crdot = y
        e = command(t) - c
        xdot = np.sign(e) * a * ctl.k1 * np.sqrt(np.abs(e))
        xdot = np.where(e >= 0.0, a * ctl.k1 * np.sqrt(np.abs(e)), xdot)
        v = np.clip(ctl.k2 * (xdot - ctl.k * cdot), -ctl.vsat, ctl.vsat)
        vm = v - axes.kv * crdot
        dmp = (vm / axes.r - mp) / tau_e
        crddot = (axes.kt * mp - axes.bm * crdot - axes.tl) / axes.jtot
        return np.stack([cdot, v * km, dmp, crdot, crddot]), xdot, v

    nrec = nsteps // record_every + 1
    rec = {k: np.zeros((nrec, n)) for k in ("c", "cdot", "xdot", "cr", "crdot", "current", "v", "km", "rth")}
    trec = np.zeros(nrec)
    sw = np.zeros(n, dtype=bool)
    nsamp = 0
    cr_hist = [None, None]      # CR(N-1), CR(N-2) for the estimator
    vest_prev = np.zeros(n)
    last_xdot = np.zeros(n)
    last_v = np.zeros(n)
    _, last_xdot, last_v = deriv(0.0, y)
    irec = 0
    for k in range(nsteps + 1):
        t = k * h
        if k % steps_per_sample == 0:
            # SAMPLE section (App. C): runs at t = 0, T, 2T, ...
            crdot_meas = y[4].copy()
            if ctl.velocity == "estimator":
                if nsamp == 0:
                    vest = np.zeros(n)
                elif cr_hist[1] is None:
                    vest = 2.0 * (y[3] - cr_hist[0]) / ctl.t_sample - vest_prev        # eq. 4.10
                else:
                    prev = (y[3] - cr_hist[1]) / (2.0 * ctl.t_sample)                  # eq. 4.11
                    vest = 2.0 * (y[3] - cr_hist[0]) / ctl.t_sample - prev
                crdot_meas = vest
            if nsamp > 0:
                if ctl.signed_switch:
                    switching = (np.abs(y[1]) > np.abs(last_xdot)) & (np.sign(y[1]) == np.sign(last_xdot))
                else:
                    switching = y[1] > last_xdot
                newly = switching & ~sw
                sw |= switching
                upd = ~sw
                km = np.where(upd, np.abs(2.0 * y[3]) / ((nsamp * ctl.t_sample) ** 2 * np.where(last_v == 0, 1.0, last_v)), km)
                if ctl.velocity == "estimator":
                    # at the switching sample, the stored velocity is the model's (ch. IV.C)
                    crdot_meas = np.where(newly, y[1], crdot_meas)
                y[0] = y[3]
                y[1] = crdot_meas
            if ctl.velocity == "estimator":
                vest_prev = crdot_meas.copy()
                cr_hist = [y[3].copy(), cr_hist[0]]
            nsamp += 1
        if k % record_every == 0:
            trec[irec] = t
            for name, val in (("c", y[0]), ("cdot", y[1]), ("current", y[2]), ("cr", y[3]), ("crdot", y[4]),
                              ("xdot", last_xdot), ("v", last_v), ("km", km), ("rth", command(t))):
                rec[name][irec] = val
            irec += 1
        if k == nsteps:
            break
        k1_, _, _ = deriv(t, y)
        k2_, _, _ = deriv(t + h / 2, y + h / 2 * k1_)
        k3_, _, _ = deriv(t + h / 2, y + h / 2 * k2_)
        k4_, last_xdot, last_v = deriv(t + h, y + h * k3_)
        y = y + h / 6.0 * (k1_ + 2 * k2_ + 2 * k3_ + k4_)
        if not np.all(np.isfinite(y)):
            raise FloatingPointError(f"DSL replay: non-finite state at t = {t + h:.6g} s")
    return DSLTrace(t=trec[:irec], **{k: v[:irec] for k, v in rec.items()})
