"""Kinematics and trajectory of the seed-001 pick-and-place arm, from the printed DH table.

Independent of MuJoCo (numpy only).  Conventions (seed 001, section 4, Table 1):

    T_0^3 = Rz(θ) Tz(d1) Rx(π/2) · Rz(α) Tx(a2) · Rz(β) Tx(a3)

so the gripper point (origin of F3) is

    x = cθ·L,  y = sθ·L,  z = d1 + a2·sα + a3·s(α+β),   L = a2·cα + a3·c(α+β).     (eq. 7, corrected)

The source's eq. 8 writes ``x² + y² = L``; the correct relation is ``√(x²+y²) = |L|``: the sign of L
(whether the arm reaches over the base) is what the source loses, and why Table 6 is Table 4 rotated by
π about z0 (errata E001-01).

The trajectory is the source's 9th-degree polynomial per joint (section 7.2, eqs. 61-63) with the
closure documented in :func:`closure_conditions` (errata E001-08).
"""
from __future__ import annotations

import math

import numpy as np

PI = math.pi

# --- The source's data (seed 001, section 7.2) -------------------------------------------------
#: Table 2 (initial) = Table 3 (final) joint angles [rad], order (θ, α, β).
Q_START = np.array([0.0, 3 * PI / 4, 5 * PI / 12])
#: Table 4: joint angles [rad] at t = 1, 2, 3, 4 s.
TABLE4_T = np.array([1.0, 2.0, 3.0, 4.0])
TABLE4_Q = np.array([[PI / 4, 2 * PI / 3, PI / 3],
                     [PI / 2, 3 * PI / 4, 5 * PI / 12],
                     [PI / 2, 3 * PI / 4, 5 * PI / 12],
                     [PI / 4, 2 * PI / 3, PI / 3]])
#: Table 5 as printed: joint velocities [rad/s] at t = 1, 2, 3, 4 s.
TABLE5_QD = np.array([[0.0, 0.0, 0.0],
                      [1.0, 0.1, 0.1],
                      [0.0, 0.0, 0.0],
                      [-1.0, -0.1, -0.1]])
#: Table 6: end-effector positions [m] at t = 1, 2, 3, 4 s (4 decimals as printed).
TABLE6_P = np.array([[1.0607, 1.0607, 1.866],
                     [0.0, 1.5731, 1.2071],
                     [0.0, 1.5731, 1.2071],
                     [1.0607, 1.0607, 1.866]])
#: Section 7.1: obstacle, a 0.2 m cube "at (1.0607, 1.0607, 0)" in the Table-6 frame [m].
OBSTACLE_TABLE6_FRAME = np.array([1.0607, 1.0607, 0.0])
OBSTACLE_SIZE = 0.2
PERIOD = 5.0        # section 7.2 item 1: one cycle is 5 s


def fk(q, d1: float, a2: float, a3: float) -> np.ndarray:
    """Gripper point (origin of F3) in F0 [m]; ``q`` shape (..., 3) -> (..., 3)."""
    q = np.asarray(q, float)
    th, al, be = q[..., 0], q[..., 1], q[..., 2]
    L = a2 * np.cos(al) + a3 * np.cos(al + be)
    return np.stack([np.cos(th) * L, np.sin(th) * L, d1 + a2 * np.sin(al) + a3 * np.sin(al + be)], axis=-1)


def elbow_point(q, d1: float, a2: float) -> np.ndarray:
    """Origin of F2 (joint 3) in F0 [m]; shape (..., 3)."""
    q = np.asarray(q, float)
    th, al = q[..., 0], q[..., 1]
    L = a2 * np.cos(al)
    return np.stack([np.cos(th) * L, np.sin(th) * L, d1 + a2 * np.sin(al)], axis=-1)


def _wrap(a):
    return (np.asarray(a) + PI) % (2 * PI) - PI


def ik_all(p, d1: float, a2: float, a3: float, *, tol: float = 1e-12) -> np.ndarray:
    """All inverse-kinematics solutions (θ, α, β) for gripper point ``p`` (section 5).

    Two signs of the reach L = ±√(x²+y²) (θ and θ+π) times two elbows (±β) give four solutions,
    as the source states after eq. 22.  Angles are wrapped to (-π, π].  Returns shape (k, 3), k = 4
    for a reachable point off the z0 axis, 0 for an unreachable one.

    Raises:
        ValueError: for a point on the z0 axis (θ undetermined: a continuum of solutions).
    """
    x, y, z = map(float, p)
    r = math.hypot(x, y)
    if r < tol:
        raise ValueError("point on the z0 axis: θ is undetermined")
    h = z - d1
    sols = []
    for s in (1.0, -1.0):
        L = s * r
        th = math.atan2(s * y, s * x)
        cb = (L * L + h * h - a2 * a2 - a3 * a3) / (2 * a2 * a3)
        if abs(cb) > 1 + 1e-12:
            continue
        cb = max(-1.0, min(1.0, cb))
        for sb in (math.sqrt(1 - cb * cb), -math.sqrt(1 - cb * cb)):
            be = math.atan2(sb, cb)
            al = math.atan2(h, L) - math.atan2(a3 * sb, a2 + a3 * cb)
            sols.append((th, al, be))
    return _wrap(np.array(sols).reshape(-1, 3))


def choose(solutions: np.ndarray) -> np.ndarray:
    """The section-7.1 choice among :func:`ik_all`'s solutions.

    Rule (section 7.1, Fig. 5: "only one solution facilitates the picking up of the component from
    the top"; the solution with the end effector "pointing upward" is discarded):

    1. the gripper must point as far downward as possible: minimise sin(α+β), the vertical component
       of link 3's direction (this discards the "pointing upward" elbow);
    2. the two remaining solutions are twins, (θ, α, β) and (θ+π, π−α, −β), which put every link on the
       same line in space (the same physical pose, the link frames turned over); keep the one with
       β ≥ 0, the branch of all of Table 4's angles.
    """
    sols = np.asarray(solutions, float)
    if sols.size == 0:
        raise ValueError("no solution (point unreachable)")
    down = np.sin(sols[:, 1] + sols[:, 2])
    best = sols[down <= down.min() + 1e-9]
    pos = best[best[:, 2] >= -1e-12]
    return (pos if len(pos) else best)[0]


def ik(p, d1: float, a2: float, a3: float) -> np.ndarray:
    """The chosen inverse-kinematics solution (:func:`choose` of :func:`ik_all`)."""
    return choose(ik_all(p, d1, a2, a3))


def d1_from_table6(d1_free_z=None, a2: float = 1.0, a3: float = 1.0) -> dict:
    """Least-squares d1 that makes Table 6's z equal the FK of Table 4's angles, and the xy residual.

    z - d1 = a2 sα + a3 s(α+β) does not depend on d1's sign conventions, so d1 is the mean of
    Table6_z - (a2 sα + a3 s(α+β)); x, y do not depend on d1 at all (the residuals show the sign flip).
    """
    q = TABLE4_Q
    zrel = a2 * np.sin(q[:, 1]) + a3 * np.sin(q[:, 1] + q[:, 2])
    d1s = TABLE6_P[:, 2] - zrel
    d1 = float(np.mean(d1s))
    p = fk(q, d1, a2, a3)
    return {"d1": d1, "d1_per_row": d1s, "fk": p, "xy_residual": p[:, :2] - TABLE6_P[:, :2],
            "xy_residual_rotated": (-p[:, :2]) - TABLE6_P[:, :2],
            "radial_residual": np.hypot(p[:, 0], p[:, 1]) - np.hypot(TABLE6_P[:, 0], TABLE6_P[:, 1]),
            "z_residual": p[:, 2] - TABLE6_P[:, 2]}


# --- Trajectory (section 7.2) ------------------------------------------------------------------
DEGREE = 9


def _rows(t: float, deriv: int, degree: int = DEGREE) -> np.ndarray:
    """Row of d^deriv/dt^deriv [1, t, ..., t^degree] at t."""
    row = np.zeros(degree + 1)
    for k in range(deriv, degree + 1):
        row[k] = math.factorial(k) // math.factorial(k - deriv) * t ** (k - deriv)
    return row


def closure_conditions():
    """The conditions our 9th-degree polynomials satisfy: (time, derivative order, values (3,)).

    Ten conditions for ten coefficients (errata E001-08):
    positions at t = 0 (Table 2), 1, 2, 3, 4 (Table 4), 5 (Table 3) and zero velocity at t = 0, 5
    (section 7.2: "velocities ... are 0 at the initial and final positions") and at t = 2, 3 (the
    "stay" of item 3).  Table 5's printed velocities at t = 1, 2, 4 are not imposed: its t = 2 row
    (1, 0.1, 0.1) contradicts the stay, and with the stay imposed no degree of freedom is left.
    """
    z = np.zeros(3)
    conds = [(0.0, 0, Q_START)]
    conds += [(float(t), 0, q) for t, q in zip(TABLE4_T, TABLE4_Q)]
    conds += [(PERIOD, 0, Q_START)]
    conds += [(0.0, 1, z), (2.0, 1, z), (3.0, 1, z), (PERIOD, 1, z)]
    return conds


def printed_conditions(*, boundary: bool = True, swap_rows: bool = False):
    """The conditions as the text states them: Table 4 positions and Table 5 velocities at t = 1..4
    (the "8 constraints" of section 7.2), plus (``boundary``) the start/end positions and zero
    velocities.  ``swap_rows`` swaps Table 5's t = 1 and t = 2 rows (the reading under which the
    stay is consistent)."""
    qd = TABLE5_QD.copy()
    if swap_rows:
        qd[[0, 1]] = qd[[1, 0]]
    conds = [(float(t), 0, q) for t, q in zip(TABLE4_T, TABLE4_Q)]
    conds += [(float(t), 1, v) for t, v in zip(TABLE4_T, qd)]
    if boundary:
        z = np.zeros(3)
        conds += [(0.0, 0, Q_START), (PERIOD, 0, Q_START), (0.0, 1, z), (PERIOD, 1, z)]
    return conds


def solve_conditions(conds, degree: int = DEGREE) -> dict:
    """Least-squares coefficients for ``conds``; returns coefficients (degree+1, 3), rank, residual."""
    A = np.array([_rows(t, d, degree) for t, d, _ in conds])
    B = np.array([v for _, _, v in conds])
    coef, _, rank, sv = np.linalg.lstsq(A, B, rcond=None)
    res = A @ coef - B
    return {"coef": coef, "rank": int(rank), "n_conditions": len(conds), "n_coefficients": degree + 1,
            "max_residual": float(np.max(np.abs(res))), "residual": res, "singular_values": sv}


class Trajectory:
    """Desired joint trajectory q_d(t) (rad), periodic with period 5 s (one pick-and-place cycle).

    Within a cycle q_d(t) = Σ_k c_k t^k (k = 0..9, eqs. 61-63); ``t`` is taken modulo 5 s, so
    several cycles repeat it (section 8: "iterate the same equations for the required number of
    cycles").  The closure's conditions are symmetric about t = 2.5 s, so q(t) = q(5 − t) and q, q̇, q̈ are
    continuous from cycle to cycle (errata E001-08).
    """

    def __init__(self, coef: np.ndarray | None = None, *, period: float = PERIOD):
        self.coef = solve_conditions(closure_conditions())["coef"] if coef is None else np.asarray(coef)
        self.period = period
        n = self.coef.shape[0]
        k = np.arange(n)
        self._c1 = (self.coef[1:] * k[1:, None])
        self._c2 = (self._c1[1:] * k[1:-1, None])
        self._k = k
        self._pw = np.empty(n)                     # tau^k, for :meth:`into` (the controllers' per-step path)
        self._pw1, self._pw2 = self._pw[:-1], self._pw[:-2]

    def __call__(self, t: float):
        """(q_d, q̇_d, q̈_d) at time t [s], each shape (3,)."""
        tau = math.fmod(t, self.period) if t >= 0 else t
        n = self.coef.shape[0]
        pw = tau ** np.arange(n)
        return pw @ self.coef, pw[:-1] @ self._c1, pw[:-2] @ self._c2

    def into(self, t: float, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> None:
        """:meth:`__call__` written into the (3,) buffers ``q``, ``qd``, ``qdd``, without allocating
        (same operations, so bit-identical)."""
        tau = math.fmod(t, self.period) if t >= 0 else t
        np.power(tau, self._k, out=self._pw)
        np.matmul(self._pw, self.coef, out=q)
        np.matmul(self._pw1, self._c1, out=qd)
        np.matmul(self._pw2, self._c2, out=qdd)

    def sample(self, t: np.ndarray):
        """Vectorised: arrays of shape (len(t), 3) for q_d, q̇_d, q̈_d."""
        tau = np.mod(np.asarray(t, float), self.period)
        n = self.coef.shape[0]
        pw = tau[:, None] ** np.arange(n)[None, :]
        return pw @ self.coef, pw[:, :-1] @ self._c1, pw[:, :-2] @ self._c2


def point_box_distance(p: np.ndarray, centre: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Euclidean distance from points ``p`` (k, 3) to an axis-aligned box (0 inside) [m]."""
    d = np.maximum(np.abs(np.asarray(p) - centre) - half, 0.0)
    return np.linalg.norm(d, axis=-1)
