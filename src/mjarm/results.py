"""Result objects: a compared quantity, an experiment's outcome.

A :class:`Comparison` is one number mjarm computes next to the number the source publishes, with a
stated tolerance and a status:

* ``"match"``: within tolerance;
* ``"explained"``: outside tolerance, and an errata entry (``docs/errata/<system>.md``, id in ``errata``)
  says why with evidence;
* ``"mismatch"``: outside tolerance and not (yet) explained.  Mismatches are results, not crashes.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any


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

    def __post_init__(self):
        if not self.status:
            self.status = self.judge()

    def within(self) -> bool | None:
        sv = self.source_value
        if isinstance(sv, (list, tuple)) and len(sv) == 2:      # a band read off a plot
            lo, hi = sv
            return self.value is not None and lo <= self.value <= hi
        if not isinstance(sv, (int, float)) or self.value is None:
            return None
        if self.value is None or not math.isfinite(self.value):
            return False
        tol = 0.0
        if self.rtol is not None:
            tol = max(tol, self.rtol * abs(sv))
        if self.atol is not None:
            tol = max(tol, self.atol)
        return abs(self.value - sv) <= tol

    def judge(self) -> str:
        ok = self.within()
        if ok:
            return "match"
        return "explained" if self.errata else "mismatch"

    @property
    def tolerance(self) -> str:
        parts = []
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
        if isinstance(sv, (int, float)) and isinstance(v, (int, float)) and sv != 0:
            return f"{v - sv:+.4g} {self.unit} ({(v - sv) / abs(sv):+.2%})"
        return f"{v!r} vs {sv!r}"

    def as_json(self) -> dict:
        return {"id": self.id, "source": self.source, "figure_or_table": self.figure_or_table,
                "quantity": self.quantity, "unit": self.unit, "source_value": self.source_value,
                "value": self.value, "value_text_params": self.value_text_params,
                "tolerance": self.tolerance, "status": self.status, "note": self.note,
                "errata": self.errata}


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
        self.comparisons.append(c)
        return c

    def figure(self, path, caption: str) -> None:
        self.figures.append({"path": str(path), "caption": caption})

    def as_json(self) -> dict:
        return {"experiment": self.experiment, "system": self.system, "title": self.title,
                "reproduces": self.reproduces, "comparisons": [c.as_json() for c in self.comparisons],
                "figures": self.figures, "metrics": _jsonable(self.metrics), "crossval": _jsonable(self.crossval),
                "videos": self.videos, "runtime_s": self.runtime_s, "notes": self.notes}


def _jsonable(x):
    import numpy as np
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


jsonable = _jsonable
