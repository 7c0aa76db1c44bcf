"""What every curve-following arm of seed 000 shares: the recorded move, its band times, the
MuJoCo-vs-reference comparison, the critical-load search and the ``--step`` option.

The rectangular (inches, ch. VI) and revolute (rad, ch. IX) arms define their own metrics — their
move times are read differently — on top of these.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from .errors import ParameterError, check_count, check_finite_number, parse_number


@dataclasses.dataclass
class Move:
    """One closed-loop run of a curve-following arm, shapes (k, n) over n axes / joints.

    Units are the system's thesis units (in or rad): C, Ċ the ideal model, Ẋ the commanded
    velocity, CR, ĊR the arm (motor), R the command; V amplifier volts, current in A, Km the model
    gain.
    """

    t: np.ndarray
    c: np.ndarray
    cdot: np.ndarray
    xdot: np.ndarray
    cr: np.ndarray
    crdot: np.ndarray
    r: np.ndarray
    v: np.ndarray
    current: np.ndarray
    km: np.ndarray
    meta: dict

    @property
    def error(self) -> np.ndarray:
        """R − CR."""
        return self.r - self.cr


def last_exit(t: np.ndarray, err: np.ndarray, band: float) -> float:
    """Time after which |err| stays ≤ band: the first sample after the last excursion.

    ``t[0]`` if it never leaves the band, nan if it is still outside at the last sample.
    """
    out = np.abs(err) > band
    if not out.any():
        return float(t[0])
    i = int(np.flatnonzero(out)[-1])
    return float(t[i + 1]) if i + 1 < len(t) else float("nan")


def overshoot(cr: np.ndarray, r_final: np.ndarray) -> np.ndarray:
    """Per axis, the largest excursion beyond ``r_final`` in the direction of the move (≤ 0: none)."""
    direction = np.where(r_final - cr[0] >= 0, 1.0, -1.0)
    return ((cr - r_final) * direction).max(axis=0)


def compare_moves(a: Move, b: Move, metrics: Callable[[Move], dict]) -> dict:
    """``a`` (MuJoCo) vs ``b`` (reference): the largest |ΔCR| per axis as a fraction of the stroke
    (``b`` interpolated onto ``a.t``), and the differences of ``metrics``' settling and move times."""
    cr_b = np.stack([np.interp(a.t, b.t, b.cr[:, i]) for i in range(a.cr.shape[1])], axis=1)
    stroke = np.maximum(np.abs(a.r[-1] - a.cr[0]), 1e-12)
    dpos = np.abs(a.cr - cr_b).max(axis=0) / stroke
    ma, mb = metrics(a), metrics(b)
    return {"max_position_diff_fraction_of_stroke": dpos.tolist(),
            "settle_time_diff_s": (np.array(ma["settle_time_s"]) - np.array(mb["settle_time_s"])).tolist(),
            "move_time_diff_s": ma["move_time_s"] - mb["move_time_s"]}


def lower_end_message(lo: float) -> str:
    """Why a search refuses a lower end ``lo`` at which the predicate already holds (a search assumes
    its lower end passes; :func:`threshold_search`, :func:`mjarm.batch.check_lower_end`)."""
    return f"fails already at the search's lower end {lo:g}: the threshold is below the bracket (lower the lower end)"


def check_bracket(lo, hi, tol, probes) -> tuple[float, float, float, int]:
    """A threshold search's bracket and step, checked: finite lo < hi, tol > 0 (0 never ends), probes a
    whole number ≥ 1; :class:`ParameterError` naming the bad one otherwise."""
    lo = check_finite_number("lo", lo)
    hi = check_finite_number("hi", hi)
    if not lo < hi:
        raise ParameterError("lo", lo, f"below hi = {hi:g} (an empty bracket)")
    tol = check_finite_number("tol", tol, lo=0.0, lo_open=True)
    return lo, hi, tol, check_count("probes", probes, what="probes per round")


def threshold_search(fails: Callable, make_args: Callable, *, lo: float, hi: float, tol: float,
                     probes: int = 1, pool=None) -> dict:
    """k-section for the smallest x in (lo, hi] with ``fails(make_args(x))`` (assumed monotone).

    ``probes`` values are tried per round (in ``pool``, a ``concurrent.futures`` executor, when
    given; ``fails`` must then be a picklable module-level function).  Returns ``{"lo", "hi",
    "evaluations", "failed_at_hi"}``; when ``hi`` itself does not fail the search stops there.
    The search assumes ``lo`` does not fail (lo = 0, the unloaded arm, is never probed); for lo > 0 a
    bracket that still ends at ``lo`` has ``lo`` probed, and if it fails there ParameterError says the
    threshold is below the bracket (instead of a value just above ``lo``).
    """
    lo, hi, _, _ = check_bracket(lo, hi, tol, probes)
    nev, lo0 = 1, float(lo)
    if not fails(make_args(hi)):
        return {"lo": hi, "hi": hi, "evaluations": nev, "failed_at_hi": False}
    while hi - lo > tol:
        xs = np.linspace(lo, hi, probes + 2)[1:-1]
        args = [make_args(float(x)) for x in xs]
        res = list(pool.map(fails, args)) if pool is not None else [fails(a) for a in args]
        nev += len(res)
        for x, bad in zip(xs, res):
            if bad:
                hi = float(x)
                break
            lo = float(x)
    if lo0 > 0 and lo == lo0:
        nev += 1
        if fails(make_args(lo0)):
            raise ParameterError("lo", lo0, f"a lower end that does not fail ({lower_end_message(lo0)})")
    return {"lo": lo, "hi": hi, "evaluations": nev, "failed_at_hi": True}


def parse_vector(option: str, text: str | None, n: int, *, lo: float, hi: float, unit: str) -> list[float] | None:
    """Parse ``"a,b,c"`` (a CLI option such as ``--step``) into n finite numbers in [lo, hi]."""
    allowed = f"{n} comma-separated numbers ({unit})"
    if text is None:
        return None
    if not str(text).strip():
        raise ParameterError(option, text, allowed)
    try:
        values = [parse_number(s) for s in text.split(",")]
    except ValueError:
        raise ParameterError(option, text, allowed) from None
    if len(values) != n:
        raise ParameterError(option, text, allowed)
    return [check_finite_number(f"{option}[{i}]", x, lo=lo, hi=hi) for i, x in enumerate(values)]
