"""Parameters with provenance.

Every number mjarm takes from a source is a :class:`Param`: its value *as printed* (source units), the
factor to SI, where it was printed (seed, section / equation / table / appendix) and a note where the
source is ambiguous.  A :class:`ParamSet` is an immutable, named collection of them ("as-run": the
values of the program listing the published figures came from; "published": the values the text
states).  Variations (``--set NAME=VALUE``, ±10 % robustness cases) go through
:meth:`ParamSet.replace` / :meth:`ParamSet.scaled`, which validate the new value against the
parameter's allowed range and return a new set; models are then rebuilt from the set via ``MjSpec``.
"""
from __future__ import annotations

import contextlib
import dataclasses
import math
from collections.abc import Iterator, Mapping

from .errors import (ParameterError, UnknownParameterError, check_finite_number, parse_number,
                     range_text)


@dataclasses.dataclass(frozen=True)
class Param:
    """One source number.

    Attributes:
        name: identifier used in code, CLI ``--set`` and JSON (e.g. ``"Kt"``).
        value: the value in the source's units (``unit``).
        unit: the unit as the source prints it (e.g. ``"oz-in/amp"``).
        to_si: factor such that ``value * to_si`` is the SI value.
        si_unit: the SI unit of ``si``.
        source: where the value is printed: seed id and section / equation / table / appendix.
        note: ambiguity, OCR damage, or the reason a value was chosen.
        lo, hi: the allowed range (closed; ``lo_open`` makes the lower bound open).
    """

    name: str
    value: float
    unit: str
    to_si: float
    si_unit: str
    source: str
    note: str = ""
    lo: float | None = 0.0
    hi: float | None = None
    lo_open: bool = False
    integer: bool = False       # a count or a flag: only whole values (flags: 0 or 1)

    def __post_init__(self):
        # a table entry is checked like a --set value: its own range holds it, the range is a range, and
        # the factor to SI is a finite positive number (a NaN or out-of-range value fails at import)
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError("name", self.name, "a non-empty string")
        for bound in ("lo", "hi"):
            b = getattr(self, bound)
            if b is not None and (isinstance(b, bool) or not isinstance(b, (int, float)) or math.isnan(b)):
                raise ParameterError(f"{self.name} ({bound})", b, "None or a number")
        if self.lo is not None and self.hi is not None and self.lo > self.hi:
            raise ParameterError(f"{self.name} (lo, hi)", (self.lo, self.hi), "a range with lo <= hi")
        # the one validation of a value, whether from a table, replace() or --set; stored as floats
        object.__setattr__(self, "to_si", check_finite_number(f"{self.name} (to_si)", self.to_si, lo=0.0,
                                                              lo_open=True))
        object.__setattr__(self, "value", self._validated(self.value))

    @property
    def si(self) -> float:
        """The value in SI units."""
        return self.value * self.to_si

    def _validated(self, value) -> float:
        """``float(value)`` if this parameter can take it, else ParameterError naming the range."""
        v = check_finite_number(self.name, value, lo=self.lo, hi=self.hi, lo_open=self.lo_open,
                                allow_bool=self.unit == "flag")
        if self.integer and not v.is_integer():
            allowed = "0 or 1 (a flag)" if self.unit == "flag" else \
                f"a whole number in {range_text(self.lo, self.hi, self.lo_open, lambda x: f'{x:g}')}"
            raise ParameterError(self.name, value, allowed)
        return v

    def with_value(self, value) -> "Param":
        """A copy with a new value in source units, validated by ``__post_init__`` (True / False only for
        a flag)."""
        return dataclasses.replace(self, value=value)

    def as_dict(self) -> dict:
        return {"value": self.value, "unit": self.unit, "si": self.si, "si_unit": self.si_unit,
                "source": self.source, "note": self.note}


_WHOLE_UNITS = ("flag", "bits", "samples")


def P(name, value, unit, to_si, si_unit, source, note="", *, lo=0.0, hi=None, lo_open=False,
      integer: bool | None = None) -> Param:
    """Shorthand constructor for :class:`Param` (keeps parameter tables readable).  ``integer`` defaults
    to True for the whole-number units (flag, bits, samples); a flag is 0 or 1."""
    if integer is None:
        integer = unit in _WHOLE_UNITS
    if unit == "flag":
        lo, hi = 0.0, 1.0
    return Param(name, value, unit, to_si, si_unit, source, note, lo, hi, lo_open, integer)


#: the open :func:`recording_reads` sets (usually none: then a read costs one truthiness test)
_RECORDERS: list[set] = []


@contextlib.contextmanager
def recording_reads():
    """Record the names of every parameter read (``p[name]``, ``p.v``, ``p.si``) from any
    :class:`ParamSet` inside the block: ``with recording_reads() as names: ...``.  Building, copying,
    ``--set`` and the refusal checks do not count as reads, nor does ``as_dict`` (JSON output).  The CLI
    uses it to refuse a ``--set`` the run never read (:func:`refuse_unread`)."""
    names: set = set()
    _RECORDERS.append(names)
    try:
        yield names
    finally:                    # by identity: two recorders can hold equal sets
        del _RECORDERS[next(i for i, r in enumerate(_RECORDERS) if r is names)]


class ParamSet(Mapping):
    """An immutable, named set of :class:`Param` keyed by name."""

    def __init__(self, name: str, params: Mapping[str, Param] | list[Param], *, description: str = ""):
        if isinstance(params, Mapping):
            for k, p in params.items():
                if getattr(p, "name", None) != k:          # is a Param: checked in the loop below
                    raise ParameterError(f"params[{k!r}]", p, f"a Param named {k!r}")
            items = list(params.values())
        else:
            try:
                items = list(params)
            except TypeError:
                raise ParameterError("params", params, "a list of Param or a mapping of name to Param") from None
        self._p = {}
        for p in items:
            if not isinstance(p, Param):
                raise ParameterError("params", p, "Param objects only")
            if p.name in self._p:
                raise ParameterError("params", p.name, f"each parameter name once (set {name!r} has it twice)")
            self._p[p.name] = p
        self.name = name
        self.description = description

    # Mapping protocol
    def __getitem__(self, key: str) -> Param:
        if _RECORDERS and isinstance(key, str):
            for names in _RECORDERS:
                names.add(key)
        try:                                # inline, not self._param(key): p.v() is read in setup loops
            return self._p[key]
        except (KeyError, TypeError):       # TypeError: an unhashable key (a list ...) is no name either
            raise UnknownParameterError(key, self._p) from None

    def _param(self, key: str) -> Param:
        """``self[key]`` without counting as a read (for building, ``--set`` and checks)."""
        try:
            return self._p[key]
        except (KeyError, TypeError):       # TypeError: an unhashable key (a list ...) is no name either
            raise UnknownParameterError(key, self._p) from None

    def __contains__(self, key) -> bool:
        try:
            return key in self._p
        except TypeError:
            return False

    def __iter__(self) -> Iterator[str]:
        return iter(self._p)

    def __len__(self) -> int:
        return len(self._p)

    def __repr__(self) -> str:
        return f"ParamSet({self.name!r}, {len(self)} params)"

    def v(self, key: str) -> float:
        """Value in source units."""
        return self[key].value

    def si(self, key: str) -> float:
        """Value in SI units."""
        return self[key].si

    def replace(self, *, label: str | None = None, **values) -> "ParamSet":
        """A new set with some values replaced (source units); unknown names raise ParameterError."""
        if label is not None and (not isinstance(label, str) or not label.strip()):
            raise ParameterError("label", label, "None (keep the set's name) or a non-empty string")
        new = dict(self._p)
        for k, val in values.items():
            new[k] = self._param(k).with_value(val)
        return ParamSet(label or self.name, new, description=self.description)

    def scaled(self, *, label: str | None = None, **factors) -> "ParamSet":
        """A new set with values multiplied by factors (e.g. ``Kt=1.1``); a factor is a finite number
        (not a boolean), and the product must lie in the parameter's range."""
        values = {}
        for k, f in factors.items():
            v = self._param(k).value
            values[k] = v * check_finite_number(f"{k} (scale factor)", f)
        return self.replace(label=label, **values)

    def values(self):  # type: ignore[override]
        return self._p.values()

    def as_dict(self) -> dict:
        """Source-unit values keyed by name (for JSON output)."""
        return {k: p.value for k, p in self._p.items()}

    def provenance(self) -> dict:
        return {k: p.as_dict() for k, p in self._p.items()}

    def differences(self, other: "ParamSet") -> dict:
        """Names whose values differ from ``other``: ``{name: (self_value, other_value)}``."""
        if not isinstance(other, ParamSet):
            raise ParameterError("other", other, "a ParamSet")
        out = {}
        for k, p in self._p.items():
            q = other._p.get(k)
            if q is None or not math.isclose(p.value, q.value, rel_tol=0, abs_tol=0):
                out[k] = (p.value, None if q is None else q.value)
        return out


def parse_assignments(items: list[str] | None, *, option: str = "--set") -> dict[str, float]:
    """Parse ``["NAME=VALUE", ...]`` (CLI ``--set``, or the ``option`` named in errors, e.g. the sweep's
    ``--option``) into a dict; malformed items raise ParameterError."""
    out: dict[str, float] = {}
    if isinstance(items, str):      # one "NAME=VALUE", not a list of its characters
        items = [items]
    for item in items or []:
        if not isinstance(item, str) or "=" not in item or not item.partition("=")[0].strip():
            raise ParameterError(option, item, "NAME=VALUE (a name, '=', a number)")
        k, _, val = item.partition("=")
        k = k.strip()
        if k in out:                # two values for one name: neither silently wins
            raise ParameterError(option, item, f"each NAME once ({k} is already set to {out[k]:g})")
        try:
            out[k] = parse_number(val.strip())   # range and finiteness are checked by Param.with_value
        except ValueError:
            raise ParameterError(k, val.strip(), "a number" + (" (written without '_')" if "_" in val else "")) \
                from None
    return out


def assign_to_sets(values: Mapping[str, float], *sets: ParamSet) -> tuple[ParamSet, ...]:
    """``sets`` with ``values`` (``--set`` overrides, source units) applied to every set that holds each
    name (labelled ``<name>+set`` where changed); a name no set holds raises UnknownParameterError
    listing all names."""
    if not sets:
        raise ParameterError("sets", sets, "at least one ParamSet")
    for s in sets:
        if not isinstance(s, ParamSet):
            raise ParameterError("sets", s, "ParamSet objects")
    if not isinstance(values, Mapping):
        raise ParameterError("values", values, "a mapping of parameter name to value")
    known = {k for s in sets for k in s}
    for k in values:
        if k not in known:
            raise UnknownParameterError(k, known)
    out = []
    for s in sets:
        kv = {k: v for k, v in values.items() if k in s}
        out.append(s.replace(label=s.name + "+set", **kv) if kv else s)
    return tuple(out)


def apply_set_arguments(items: list[str] | None, *sets: ParamSet) -> tuple[ParamSet, ...]:
    """The CLI's ``--set NAME=VALUE`` items (:func:`parse_assignments`) applied to ``sets``
    (:func:`assign_to_sets`): one call for every ``mjarm run SYSTEM``."""
    return assign_to_sets(parse_assignments(items), *sets)


def refuse_override(p: ParamSet, base: ParamSet, name: str, why: str) -> None:
    """ParameterError if ``--set`` changed ``name`` from ``base``'s value where it would have no effect
    (``why`` says where it acts instead)."""
    new, old = p._param(name).value, base._param(name).value     # a check, not a read
    if new != old:
        raise ParameterError(name, new, f"{old:g} here: {why}")


def refuse_overrides(p: ParamSet, base: ParamSet, names, why: str) -> None:
    """:func:`refuse_override` for each of ``names`` (the parameters this case does not read)."""
    for name in names:
        refuse_override(p, base, name, why)


def refuse_unread(values: Mapping[str, float], read: set, what: str) -> None:
    """ParameterError for the first ``--set`` name in ``values`` that the run (``what``) never read
    (:func:`recording_reads`): an override with no effect is refused, not dropped silently.  The
    systems refuse the known cases before running (:func:`refuse_overrides`, with the reason); this
    catches the rest after the run."""
    for name, value in values.items():
        if name not in read:
            raise ParameterError(name, value, f"no override here: {what} never reads {name}, so it would "
                                 "have had no effect")
