"""Result objects: a compared quantity, an experiment's outcome.

A :class:`Comparison` is one number mjarm computes next to the number the source publishes, with a
stated tolerance and a status:

* ``"match"``: within tolerance;
* ``"explained"``: outside tolerance, and an errata entry (``docs/errata/<system>.md``, id in ``errata``)
  says why with evidence;
* ``"mismatch"``: outside tolerance and not (yet) explained.  Mismatches are results, not crashes.

The status is always judged (:meth:`Comparison.judge`), never set: a ``status`` passed in must be the
judged one.  A text source value (``"y z x"``, ``"yes"``) matches the same text.

``kind`` says what the source's number is: ``"equal"`` (a value to reproduce within rtol/atol, or a
band ``(lo, hi)`` read off a plot), ``"at_most"`` / ``"at_least"`` (a bound the source states or
requires, e.g. "within 15 mA": the value must not exceed it by more than the tolerance).  A value
that is not finite (a threshold never reached, a time that never came) is never within tolerance;
``results.json`` writes it as ``null`` with ``value_flag`` naming it ("inf", "-inf", "nan") and
the note saying what it means.
"""
from __future__ import annotations

import dataclasses
import math
import numbers
import os
from typing import Any

import numpy as np


@dataclasses.dataclass
class Comparison:
    """One quantity compared with the source (the ``results.json`` schema of the report)."""

    id: str                      # unique, e.g. "rectangular.critical_load.nominal"
    source: str                  # e.g. "seed 000 (Kalogiros 1987)"
    figure_or_table: str         # e.g. "Figs 6.4-6.12, ch. VI.B.1.a"
    quantity: str                # human name
    unit: str                    # the source's unit
    source_value: Any            # the published number (float) or a band/str where read off a plot
    value: float | None          # mjarm, with the parameters the source ran (as-run)
    value_text_params: float | None = None  # mjarm, with the parameters the text states
    rtol: float | None = None
    atol: float | None = None
    errata: str | None = None    # errata entry id (explains an out-of-tolerance value)
    note: str = ""
    status: str = ""
    kind: str = "equal"          # "equal" | "at_most" | "at_least" (see the module docstring)

    KINDS = ("equal", "at_most", "at_least")

    def __post_init__(self):
        from .errors import ParameterError
        if self.kind not in self.KINDS:
            raise ParameterError("kind", self.kind, " | ".join(self.KINDS))
        if self.kind != "equal" and not _is_number(self.source_value):
            raise ParameterError("source_value", self.source_value, f"a number for kind {self.kind!r}")
        for name in ("rtol", "atol"):       # a NaN or negative tolerance was silently no tolerance
            tol = getattr(self, name)
            if tol is not None and not (_is_number(tol) and 0.0 <= tol < math.inf):
                raise ParameterError(name, tol, "None or a finite number >= 0")
        sv = self.source_value
        if isinstance(sv, np.ndarray) and sv.ndim == 1:
            sv = self.source_value = tuple(sv.tolist())         # a band as an array: judged as a band
        if isinstance(sv, (list, tuple)):
            if not (len(sv) == 2 and all(_is_number(x) and math.isfinite(x) for x in sv) and sv[0] <= sv[1]):
                raise ParameterError("source_value", sv, "a band (lo, hi) of two finite numbers with lo <= hi")
        elif _is_number(sv):
            if not math.isfinite(sv):
                raise ParameterError("source_value", sv, "a finite number, a band (lo, hi) or a text")
        elif not isinstance(sv, str):       # a bool was compared as 0 / 1, None never
            raise ParameterError("source_value", sv, "a finite number, a band (lo, hi) or a text")
        if not isinstance(sv, str):         # a number to compare with: mjarm's values are numbers too
            for name in ("value", "value_text_params"):
                v = getattr(self, name)
                if v is not None and not _is_number(v):
                    raise ParameterError(name, v, "None or a number (the source value is a number or a band)")
        judged = self.judge()
        if self.status and self.status != judged:   # a status set by hand was a hard-coded result
            raise ParameterError("status", self.status,
                                 f"'' or {judged!r}: the status is judged from the value, the source value, "
                                 "the tolerance and the errata id, not set")
        self.status = judged

    def within(self) -> bool | None:
        sv = self.source_value
        if isinstance(sv, (list, tuple)) and len(sv) == 2:      # a band read off a plot
            lo, hi = sv
            if self.value is None or not math.isfinite(self.value):
                return False
            # the stated tolerance widens the band at each end (rtol relative to that end)
            tlo = max(self.rtol * abs(lo) if self.rtol is not None else 0.0, self.atol or 0.0)
            thi = max(self.rtol * abs(hi) if self.rtol is not None else 0.0, self.atol or 0.0)
            return lo - tlo <= self.value <= hi + thi
        if isinstance(sv, str):                                 # a text: the same text (e.g. "y z x")
            return None if self.value is None else self.value == sv
        if not _is_number(sv) or self.value is None:
            return None
        if not math.isfinite(self.value):
            return False
        tol = 0.0
        if self.rtol is not None:
            tol = max(tol, self.rtol * abs(sv))
        if self.atol is not None:
            tol = max(tol, self.atol)
        if self.kind == "at_most":
            return self.value <= sv + tol
        if self.kind == "at_least":
            return self.value >= sv - tol
        return abs(self.value - sv) <= tol

    def judge(self) -> str:
        ok = self.within()
        if ok:
            return "match"
        return "explained" if self.errata else "mismatch"

    @property
    def tolerance(self) -> str:
        parts = []
        if self.kind == "at_most":
            parts.append(f"≤ {self.source_value:g}")
        elif self.kind == "at_least":
            parts.append(f"≥ {self.source_value:g}")
        if isinstance(self.source_value, (list, tuple)):
            parts.append(f"band [{self.source_value[0]}, {self.source_value[1]}]")
        if self.rtol is not None:
            parts.append(f"rtol {self.rtol:g}")
        if self.atol is not None:
            parts.append(f"atol {self.atol:g}")
        return ", ".join(parts) or "—"

    def miss(self) -> str:
        """How far the value is from the source value (for the report's mismatch lines)."""
        sv, v = self.source_value, self.value
        if _is_number(sv) and _is_number(v) and sv != 0:
            return f"{v - sv:+.4g} {self.unit} ({(v - sv) / abs(sv):+.2%})"
        return f"{v!r} vs {sv!r}"

    def as_json(self) -> dict:
        d = {"id": self.id, "source": self.source, "figure_or_table": self.figure_or_table,
             "quantity": self.quantity, "unit": self.unit, "source_value": self.source_value,
             "value": _finite_or_none(self.value), "value_text_params": _finite_or_none(self.value_text_params),
             "tolerance": self.tolerance, "kind": self.kind, "status": self.status, "note": self.note,
             "errata": self.errata}
        for key, v in (("value_flag", self.value), ("value_text_params_flag", self.value_text_params)):
            if isinstance(v, (int, float)) and not math.isfinite(v):
                d[key] = repr(float(v))              # "inf", "-inf", "nan"
        return d


@dataclasses.dataclass
class ExperimentResult:
    """What one registered experiment produced."""

    experiment: str
    system: str
    title: str
    reproduces: str
    comparisons: list[Comparison] = dataclasses.field(default_factory=list)
    figures: list[dict] = dataclasses.field(default_factory=list)   # {"path", "caption"}
    metrics: dict = dataclasses.field(default_factory=dict)
    crossval: dict = dataclasses.field(default_factory=dict)        # name -> {"max_error", "tolerance", "unit"}
    videos: list[dict] = dataclasses.field(default_factory=list)     # {"path", "poster", "caption"}
    runtime_s: float = 0.0
    notes: list[str] = dataclasses.field(default_factory=list)

    def add(self, c: Comparison) -> Comparison:
        if not isinstance(c, Comparison):       # else as_json fails later, far from the cause
            from .errors import ParameterError
            raise ParameterError("c", c, "a Comparison")
        self.comparisons.append(c)
        return c

    def figure(self, path, caption: str) -> None:
        from .errors import ParameterError
        if not isinstance(path, (str, os.PathLike)) or not str(path).strip():
            raise ParameterError("path", path, "the path of the figure file (a non-empty str or Path)")
        if not isinstance(caption, str):
            raise ParameterError("caption", caption, "a string")
        self.figures.append({"path": str(path), "caption": caption})

    def as_json(self) -> dict:
        return {"experiment": self.experiment, "system": self.system, "title": self.title,
                "reproduces": self.reproduces, "comparisons": [c.as_json() for c in self.comparisons],
                "figures": self.figures, "metrics": _jsonable(self.metrics), "crossval": _jsonable(self.crossval),
                "videos": self.videos, "runtime_s": self.runtime_s, "notes": self.notes}


def _is_number(x) -> bool:
    """A real number (Python or numpy), not a boolean (``np.bool_`` is no ``numbers.Real``)."""
    return isinstance(x, numbers.Real) and not isinstance(x, bool)


def _finite_or_none(v):
    if isinstance(v, (int, float)) and not isinstance(v, bool) and not math.isfinite(v):
        return None
    return v


_PLAIN = (str, int, bool, type(None))


def _jsonable(x):
    t = type(x)
    if t is float:                          # the common leaves first: a report holds ~1e5 of them
        return x if math.isfinite(x) else None
    if t in _PLAIN:
        return x
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return _jsonable(x.item())          # a numpy NaN becomes null like a Python one; np.bool_ a bool
    if isinstance(x, (set, frozenset)):     # no order of its own: sorted where the items allow it
        items = [_jsonable(v) for v in x]
        try:
            return sorted(items)
        except TypeError:
            return sorted(items, key=repr)
    if isinstance(x, os.PathLike):
        return os.fspath(x)
    if isinstance(x, float) and not math.isfinite(x):   # a float subclass
        return None
    return x


jsonable = _jsonable
