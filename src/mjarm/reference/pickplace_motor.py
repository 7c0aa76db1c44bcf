"""Independent reference of the geared seed-000 motor, its saturating amplifier and the inner current loop
(numpy/scipy only; no MuJoCo, no mjarm physics import).

Motor (seed 000, eq. 3.1 and Table 1), on a joint through a gearbox of ratio n (ω_m = n q̇, τ_joint = n τ_m)::

    L di/dt = V − R i − Ke n q̇,          τ_joint = n Kt i − n² Bm q̇ − n² Jm q̈   (rotor reflected)

Amplifier (seed 000, ch. III.B): V = clip(V_cmd, −Vsat, +Vsat).

Inner loop (mjarm's design, docs/errata/pickplace.md E001-14), sampled with period h, V held over the step:

    i* = (τ_cmd / n + Bm n q̇) / (Kt)                  the torque command as a current command; the known
                                                      viscous loss of the rotor is fed forward
    V_cmd = R (i* − a i) / (1 − a) + Ke n q̇,  a = exp(−h R / L)

With V and q̇ held over [t_k, t_k + h] the exact solution of the current equation is

    i(t_k + h) = a i_k + (1 − a) (V − Ke n q̇_k) / R                                          (1)

so V_cmd is the deadbeat law: unsaturated, i(t_k + h) = i* exactly (an inverse motor model with
back-EMF feedforward, R i* + Ke n q̇, plus proportional current feedback of gain R a / (1 − a)).
Saturated, (1) still holds with V = ±Vsat.

:func:`required_voltage` is the design equation for the gear ratio (the voltage the amplifier must deliver
to follow a joint trajectory exactly), :func:`simulate_single_joint` the exact zero-order-hold
discretisation (matrix exponential) of one joint of constant inertia J driven through this loop.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np


@dataclasses.dataclass(frozen=True)
class GearedMotor:
    """SI constants: Kt [N·m/A], Ke [V·s/rad], R [Ω], L [H], Jm [kg·m²], Bm [N·m·s/rad], Vsat [V], n [-]."""

    Kt: float
    Ke: float
    R: float
    L: float
    Jm: float
    Bm: float
    Vsat: float
    n: float

    @property
    def stall_torque(self) -> float:
        """Motor-shaft stall torque at ±Vsat, Kt Vsat / R [N·m]."""
        return self.Kt * self.Vsat / self.R

    @property
    def no_load_speed(self) -> float:
        """Motor-shaft no-load speed at Vsat, Vsat / Ke [rad/s] (Bm neglected)."""
        return self.Vsat / self.Ke


def decay(m: GearedMotor, h: float) -> float:
    """a = exp(−h R / L): the current's decay over one step."""
    return math.exp(-h * m.R / m.L)


def current_command(m: GearedMotor, tau_cmd, qd):
    """i* = (τ_cmd / n + Bm n q̇) / Kt [A]."""
    return (np.asarray(tau_cmd, float) / m.n + m.Bm * m.n * np.asarray(qd, float)) / m.Kt


def inner_loop_voltage(m: GearedMotor, tau_cmd, qd, i, h: float):
    """(V_cmd, V) [V]: the deadbeat voltage command and the amplifier's saturated output."""
    a = decay(m, h)
    v_cmd = m.R * (current_command(m, tau_cmd, qd) - a * np.asarray(i, float)) / (1.0 - a) + m.Ke * m.n * np.asarray(qd, float)
    return v_cmd, np.clip(v_cmd, -m.Vsat, m.Vsat)


def current_update(m: GearedMotor, i, V, qd, h: float):
    """Eq. (1): the current after one step with V and q̇ held [A]."""
    a = decay(m, h)
    return a * np.asarray(i, float) + (1.0 - a) * (np.asarray(V, float) - m.Ke * m.n * np.asarray(qd, float)) / m.R


def locked_current(m: GearedMotor, V: float, t, i0: float = 0.0):
    """Current step response with the rotor locked (q̇ = 0): i(t) = V/R + (i0 − V/R) exp(−t R / L)."""
    t = np.asarray(t, float)
    return V / m.R + (i0 - V / m.R) * np.exp(-t * m.R / m.L)


def required_voltage(m: GearedMotor, tau, qd, qdd, n: float | None = None):
    """The terminal voltage that makes the joint follow (q̇, q̈) against the link torque τ exactly [V].

    τ = M q̈ + C q̇ + G of the link alone; the rotor's inertia and viscous loss are added:
    i = (τ / n + n Jm q̈ + n Bm q̇) / Kt, V = R i + Ke n q̇ (L di/dt neglected: L/R = 0.11 ms).
    """
    n = m.n if n is None else n
    tau, qd, qdd = (np.asarray(x, float) for x in (tau, qd, qdd))
    return m.R / m.Kt * (tau / n + n * (m.Jm * qdd + m.Bm * qd)) + m.Ke * n * qd


def ratio_design(m: GearedMotor, tau, qd, qdd, ns) -> dict:
    """Feasibility of each gear ratio in ``ns`` for one joint's (τ, q̇, q̈) samples.

    Returns the simple bounds (n ≥ peak|τ| / stall torque, n ≤ no-load speed / peak|q̇|), the peak
    |V| over the samples for each n, the feasible interval (peak |V| ≤ Vsat) and the n of least peak |V|.
    """
    ns = np.asarray(ns, float)
    vpk = np.array([float(np.max(np.abs(required_voltage(m, tau, qd, qdd, n)))) for n in ns])
    ok = ns[vpk <= m.Vsat]
    k = int(np.argmin(vpk))
    return {"n_min_stall": float(np.max(np.abs(tau)) / m.stall_torque),
            "n_max_no_load": float(m.no_load_speed / np.max(np.abs(qd))),
            "feasible": (float(ok.min()), float(ok.max())) if ok.size else None,
            "n_best": float(ns[k]), "v_peak_best": float(vpk[k]), "v_peak": vpk}


def simulate_single_joint(m: GearedMotor, J: float, *, h: float, steps: int, controller, q0=0.0, qd0=0.0,
                          i0=0.0, b_extra: float = 0.0):
    """One joint of constant link inertia J [kg·m²] and no load, driven through the inner loop.

    State x = (q, q̇, i); with V held over the step the system is linear,

        (J + n² Jm) q̈ = n Kt i − (n² Bm + b_extra) q̇,   L di/dt = V − R i − Ke n q̇,

    and is advanced exactly by the matrix exponential of the augmented system (zero-order hold).
    ``controller(t, q, q̇) -> τ_cmd`` is called once per step.  Returns dict t, q, qd, i, V, tau_cmd.
    """
    from scipy.linalg import expm   # scipy at first use: mjarm's import stays light
    Jt = J + m.n ** 2 * m.Jm
    A = np.array([[0.0, 1.0, 0.0],
                  [0.0, -(m.n ** 2 * m.Bm + b_extra) / Jt, m.n * m.Kt / Jt],
                  [0.0, -m.Ke * m.n / m.L, -m.R / m.L]])
    B = np.array([0.0, 0.0, 1.0 / m.L])
    aug = np.zeros((4, 4))
    aug[:3, :3], aug[:3, 3] = A, B
    E = expm(aug * h)
    Ad, Bd = E[:3, :3], E[:3, 3]
    x = np.array([q0, qd0, i0], float)
    out = {k: np.empty(steps + 1) for k in ("t", "q", "qd", "i", "V", "tau_cmd")}
    for k in range(steps + 1):
        t = k * h
        tau = float(controller(t, x[0], x[1]))
        _, V = inner_loop_voltage(m, tau, x[1], x[2], h)
        for key, val in (("t", t), ("q", x[0]), ("qd", x[1]), ("i", x[2]), ("V", float(V)), ("tau_cmd", tau)):
            out[key][k] = val
        if k < steps:
            x = Ad @ x + Bd * float(V)
    return out
