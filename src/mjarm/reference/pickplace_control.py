"""Independent closed-loop integration of seed 001's control laws (numpy only; no MuJoCo).

The plant is any (M, C, G) triple of callables: the sympy-derived model
(:class:`~mjarm.reference.pickplace_dynamics.ArmDynamics`) to cross-check the MuJoCo runs, or the
source's printed eqs. 57-60 (:func:`~mjarm.reference.pickplace_source.printed_numeric`) to ask whether
the source's own equations give its reported convergence times.

Integration: classical RK4 with step h and the torque held constant over each step (zero-order hold),
the same discretisation as MuJoCo's RK4 with mjarm's once-per-step controller, so that the two agree to
round-off rather than to O(h).

Laws (q̃ = q − q_d, S = q̃̇ + λq̃, q̇_r = q̇_d − λq̃, q̈_r = q̈_d − λq̃̇):

* ``pd``           τ = −Kd q̇ − Kp (q − q*)                               (eq. 66)
* ``pd_gc``        τ = G(q) − Kd q̇ − Kp (q − q*)                         (textbook PD + gravity)
* ``pdplus``       τ = M q̈_d + C q̇_d + G − Kp q̃ − Kd q̃̇                  (eq. 71 as printed)
* ``ct``           τ = M (q̈_d − Kd q̃̇ − Kp q̃) + C q̇ + G                  (textbook computed torque)
* ``slotine_li``   τ = M q̈_r + C q̇_r + G − Kd S                          (eq. 76, 78)
* ``adaptive``     τ = Y0 + Y â − Kd S, â ← â − h Γ⁻¹ YᵀS after each step (eq. 80, integral law)
"""
from __future__ import annotations

import numpy as np


def _rk4_step(f, x, h, tau):
    k1 = f(x, tau)
    k2 = f(x + 0.5 * h * k1, tau)
    k3 = f(x + 0.5 * h * k2, tau)
    k4 = f(x + h * k3, tau)
    return x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


def integrate(plant, law: str, *, traj, q0, qd0, duration: float, h: float = 1e-3, gains: dict,
              model=None, q_star=None, regressor=None, a0=None, record_every: int = 10) -> dict:
    """Closed loop of ``plant`` under ``law`` (see module docstring).

    Args:
        plant: fn(q, q̇) -> (M (3, 3), C (3, 3), G (3,)), the simulated arm.
        traj: callable t -> (q_d, q̇_d, q̈_d).
        model: fn(q, q̇) -> (M, C, G), the model the controller believes (default: the plant).
        gains: dict with the keys the law uses: kp, kd, lam, gammas.
        regressor: for ``adaptive``: fn(q, q̇, q̇_r, q̈_r) -> (Y0 (3,), Y (3, 4)).
    Returns:
        dict of arrays t (k,), q, qd, tau (k, 3), a_hat (k, 4) or None.
    """
    model = model or plant

    def f(x, tau):
        q, qd = x[:3], x[3:]
        M, C, G = plant(q, qd)
        return np.concatenate([qd, np.linalg.solve(M, tau - C @ qd - G)])

    x = np.concatenate([np.asarray(q0, float), np.asarray(qd0, float)])
    a_hat = None if a0 is None else np.asarray(a0, float).copy()
    n = int(round(duration / h))
    ts, qs, qds, taus, ahs = [], [], [], [], []
    kp, kd, lam = gains.get("kp"), gains.get("kd"), gains.get("lam")
    tau = np.zeros(3)
    for k in range(n + 1):
        t = k * h
        q, qd = x[:3], x[3:]
        Mc, Cc, Gc = model(q, qd)
        if law in ("pd", "pd_gc"):
            tau = -kd * qd - kp * (q - q_star) + (Gc if law == "pd_gc" else 0.0)
        else:
            q_d, qd_d, qdd_d = traj(t)
            e, ed = q - q_d, qd - qd_d
            if law == "pdplus":
                tau = Mc @ qdd_d + Cc @ qd_d + Gc - kp * e - kd * ed
            elif law == "ct":
                tau = Mc @ (qdd_d - kd * ed - kp * e) + Cc @ qd + Gc
            elif law == "slotine_li":
                tau = Mc @ (qdd_d - lam * ed) + Cc @ (qd_d - lam * e) + Gc - kd * (ed + lam * e)
            elif law == "adaptive":
                S = ed + lam * e
                y0, Y = regressor(q, qd, qd_d - lam * e, qdd_d - lam * ed)
                tau = y0 + Y @ a_hat - kd * S
            else:
                raise ValueError(f"unknown law {law!r}")
        if k % record_every == 0:
            ts.append(t)
            qs.append(q.copy())
            qds.append(qd.copy())
            taus.append(tau.copy())
            if a_hat is not None:
                ahs.append(a_hat.copy())
        if k == n:
            break
        x = _rk4_step(f, x, h, tau)
        if law == "adaptive":
            a_hat = a_hat - h * (Y.T @ S) / np.asarray(gains["gammas"], float)
    return {"t": np.array(ts), "q": np.array(qs), "qd": np.array(qds), "tau": np.array(taus),
            "a_hat": np.array(ahs) if ahs else None}
