"""Errors mjarm raises on bad input and on simulations that go wrong.

Every error names what was wrong; the CLI turns :class:`ParameterError` into a one-line message and
exit code 2.
"""
from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path


class MjarmError(Exception):
    """Base class of mjarm's own errors."""


class ParameterError(MjarmError, ValueError):
    """A parameter (or option) has a value outside its allowed range, or an unknown name.

    The message always names the parameter, the value given and what is allowed.
    """

    def __init__(self, name: str, value, allowed: str):
        self.name, self.value, self.allowed = name, value, allowed
        super().__init__(f"invalid parameter {name}={value!r}: allowed {allowed}")


class UnknownParameterError(ParameterError, KeyError):
    """A parameter name that the system does not have."""

    def __init__(self, name: str, known):
        self.name, self.value = name, None
        self.allowed = "one of " + ", ".join(sorted(known))
        Exception.__init__(self, f"unknown parameter {name!r}: allowed names are {', '.join(sorted(known))}")

    def __str__(self):
        return self.args[0]


class NonFiniteStateError(MjarmError, FloatingPointError):
    """The simulation state became non-finite (NaN or inf)."""

    def __init__(self, system: str, time_s: float, where: str):
        self.system, self.time_s, self.where = system, time_s, where
        super().__init__(f"{system}: state became non-finite at t = {time_s:.6g} s in {where}")


def range_text(lo, hi, lo_open: bool = False, fmt=repr) -> str:
    """``[lo, hi]`` as an allowed range reads: ``(`` for an open or infinite lower end, ``)`` for an
    infinite upper end (inf itself is never allowed); None is infinite."""
    lo_s = "(-inf" if lo is None else f"{'(' if lo_open else '['}{fmt(lo)}"
    hi_s = "inf)" if hi is None else f"{fmt(hi)}]"
    return f"{lo_s}, {hi_s}"


def is_bool(x) -> bool:
    """A Python or a numpy boolean (``np.bool_`` is no ``bool``)."""
    return isinstance(x, bool) or (type(x).__name__ in ("bool_", "bool") and type(x).__module__ == "numpy")


def _no_digit_separator(text):
    """``text``, or a ``ValueError`` for Python's digit separator: ``float("1_0")`` is 10, which nobody
    typing "1_0" on a command line meant."""
    if isinstance(text, str) and "_" in text:
        raise ValueError(f"a number written with '_': {text!r}")
    return text


def parse_number(text) -> float:
    """``float(text)`` for a number or the text of one, without the digit separator."""
    return float(_no_digit_separator(text))


def whole_number(text) -> int:
    """The argparse ``type`` of the whole-number options: ``int(text)`` without the digit separator."""
    return int(_no_digit_separator(text))


def check_finite_number(name: str, value, *, lo: float | None = None, hi: float | None = None,
                        lo_open: bool = False, allow_bool: bool = False) -> float:
    """Return ``float(value)`` or raise :class:`ParameterError` naming ``name`` and the range.  A
    boolean is refused (``True`` is not 1 oz·in/A) unless ``allow_bool`` (a flag); a numeric string is
    parsed (the CLI's numbers arrive as strings), without Python's digit separators ("1_0" is no 10)."""
    allowed = f"a finite number in {range_text(lo, hi, lo_open, repr)}"
    if not allow_bool and is_bool(value):
        raise ParameterError(name, value, allowed + " (not a boolean)")
    if isinstance(value, str) and "_" in value:
        raise ParameterError(name, value, allowed + " (written without '_')")
    try:
        x = float(value)                # (the digit separator is refused above, with its own message)
    except (TypeError, ValueError):
        raise ParameterError(name, value, allowed) from None
    if not math.isfinite(x):
        raise ParameterError(name, value, allowed)
    if lo is not None and (x < lo or (lo_open and x == lo)):
        raise ParameterError(name, value, allowed)
    if hi is not None and x > hi:
        raise ParameterError(name, value, allowed)
    return x


def check_count(name: str, value, *, lo: int = 1, hi: int | None = None, what: str = "") -> int:
    """Return ``int(value)`` for a whole number (an int, not a bool or a float) in [lo, hi], or raise
    :class:`ParameterError` naming ``name`` (``what``: what is counted, for the message)."""
    import numbers
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < lo or \
            (hi is not None and value > hi):
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ParameterError(name, value, f"a whole number{' of ' + what if what else ''} {rng}")
    return int(value)


def check_writable_dir(name: str, path, what: str, shown: str | None = None) -> Path:
    """``Path(path)``, created with its parents if needed, if it is a writable directory; else
    :class:`ParameterError` naming ``name`` (``what``: what goes there, for the message)."""
    shown = str(path) if shown is None else shown
    if not isinstance(path, (str, os.PathLike)) or not str(path).strip():
        raise ParameterError(name, shown, f"a non-empty path of {what}")
    d = Path(path)
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ParameterError(name, shown, f"a path where {what} can be created ({exc.strerror})") from None
    if not d.is_dir():
        raise ParameterError(name, shown, f"a directory for {what}, not a file")
    try:                                    # a real write: as root, os.access says yes even on /proc
        with tempfile.TemporaryFile(dir=d):
            pass
    except OSError as exc:
        raise ParameterError(name, shown, f"a writable directory for {what} ({exc.strerror})") from None
    return d


def check_output_file(name: str, path, suffix: str, what: str) -> Path:
    """``Path(path)`` if a ``suffix`` file (e.g. ".mp4"; ``what``: "video") can be written there: a file path, not a
    directory, in a folder that exists or can be created and is writable (it is created); else
    :class:`ParameterError` naming ``name``."""
    allowed = f"a file path ending in {suffix} (a {what})"
    if not isinstance(path, (str, os.PathLike)) or not str(path).strip() or Path(path).name in ("", ".", ".."):
        raise ParameterError(name, path, allowed)
    p = Path(path)
    if p.is_dir():
        raise ParameterError(name, str(path), allowed + ", not a directory")
    if p.suffix.lower() != suffix:
        raise ParameterError(name, str(path), allowed)
    check_writable_dir(name, p.parent, f"the {what}'s folder", shown=str(path))
    return p
