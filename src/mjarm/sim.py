"""The one simulation loop every system and controller goes through.

Timing (what runs when): :func:`simulate` calls ``controller(model, data)`` once per physics step,
*before* ``mj_step``.  At that moment ``data.time``, ``qpos``, ``qvel`` and ``act`` (the dcmotor
currents) hold the state at t_k; the controller writes ``data.ctrl``, which MuJoCo holds constant
(zero-order hold) over [t_k, t_k + h].  Under the Euler and implicitfast integrators this is exactly
what a ``mjcb_control`` callback would see (MuJoCo calls it once per step, inside ``mj_forward``, after
the position and velocity stages; :func:`control_callback` installs one and the tests prove the two
paths give bit-identical trajectories).  Under RK4, ``mjcb_control`` is called at each of the four
stages, which matches DSL's evaluation of the DERIVATIVE section at every RK stage, but a stateful
controller must then not advance its state inside the callback; the per-step hook is the path mjarm
uses.

Recording: signals are sampled at t_k *before* the controller runs, so a signal that reads
``data.ctrl`` records the control held over the step that ended at t_k (the previous step's; the
initial ``ctrl`` at t = 0), while positions, velocities and currents are the state at t_k.  This is
the zero-order-hold convention of a sampled-data plot: the value shown at t_k is what acted up to t_k.

Non-finite states stop the run with :class:`~mjarm.errors.NonFiniteStateError` saying when and in
which state vector; MuJoCo's own bad-qacc auto-reset is detected through its warning counters and
reported the same way (it would otherwise silently restart the simulation).
"""
from __future__ import annotations

import contextlib
import dataclasses
import math
import sys
from collections.abc import Callable
from typing import Protocol

import mujoco
import numpy as np

from .errors import NonFiniteStateError, check_count, check_finite_number

_WARN = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS,
         mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADCTRL)


class StateGuard:
    """:func:`check_state` for one (model, data) with its views cached, for the recording loop.

    The fast path sums each state vector once (a sum is finite iff every element is, unless finite
    values overflow it, which only sends the check to the full test) and reads the live warning
    counters; anything suspicious goes to :func:`check_state`, which raises with the details.
    About 6 µs instead of 15 µs a check (rectangular arm, 2026-12-20)."""

    __slots__ = ("system", "model", "data", "_arrays", "_warn", "warn0")

    def __init__(self, system: str, model, data):
        self.system, self.model, self.data = system, model, data
        self._arrays = tuple(a for a in (data.qpos, data.qvel, data.act, data.ctrl) if a.size)
        self._warn = tuple(data.warning[w] for w in _WARN)
        self.warn0 = [w.number for w in self._warn]

    def __call__(self, t_now: float, t_prev: float) -> None:
        suspicious = False
        with np.errstate(over="ignore", invalid="ignore"):   # finite overflow, inf − inf: no warning, no raise
            for a in self._arrays:
                if not math.isfinite(a.sum()):
                    suspicious = True
                    break
        if not suspicious:
            for w, n0 in zip(self._warn, self.warn0):
                if w.number > n0:
                    suspicious = True
                    break
        if suspicious:
            check_state(self.system, self.model, self.data, self.warn0, t_now, t_prev)


class Controller(Protocol):
    """One signature for every controller: ``reset`` then one call per physics step."""

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData) -> None: ...

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None: ...


@dataclasses.dataclass
class Trace:
    """Recorded signals of one run.

    Attributes:
        t: times [s], shape (k,).
        signals: name -> array of shape (k, ...) in the units the recorder states.
        units: name -> unit string.
        meta: parameters and model the run came from.
    """

    t: np.ndarray
    signals: dict
    units: dict
    meta: dict = dataclasses.field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]


@dataclasses.dataclass(frozen=True)
class Signal:
    """A recorded quantity: ``fn(model, data) -> array`` (shape fixed), and its unit."""

    fn: Callable
    unit: str = ""


_MUJOCO_WARNINGS: list[str] = []
#: the words MuJoCo's text uses for the warnings check_state turns into errors
_WARN_WORD = {mujoco.mjtWarning.mjWARN_BADQACC: "QACC", mujoco.mjtWarning.mjWARN_BADQPOS: "QPOS",
              mujoco.mjtWarning.mjWARN_BADQVEL: "QVEL", mujoco.mjtWarning.mjWARN_BADCTRL: "CTRL"}


def _mujoco_warning(text: str) -> None:
    """Handler: a bad-state warning (which check_state reports) is kept for its error message; any
    other MuJoCo warning (arena full, ...) is printed to stderr at once, as MuJoCo would."""
    if any(f" {word} " in f" {text} " for word in _WARN_WORD.values()):
        _MUJOCO_WARNINGS.append(text)
    else:
        print(f"WARNING: {text.strip()}", file=sys.stderr)


@contextlib.contextmanager
def mujoco_warnings_into_errors():
    """Route MuJoCo's bad-state warning text (e.g. "Nan, Inf or huge value in QACC at DOF 0 ...") into
    :class:`NonFiniteStateError` messages instead of a separate stderr line, for the duration (the CLI's
    runs); other warnings still go to stderr, and a kept one no error used is printed on exit.
    MuJoCo's handler is process-global; the previous one is restored on exit."""
    try:
        with _installed(mujoco.get_mju_user_warning, mujoco.set_mju_user_warning, _mujoco_warning):
            yield
    finally:
        for text in _MUJOCO_WARNINGS:
            print(f"WARNING: {text.strip()}", file=sys.stderr)
        _MUJOCO_WARNINGS.clear()


def _take_mujoco_warning(w) -> str:
    """The kept MuJoCo text of warning ``w`` (removed from the list), or ''."""
    word = _WARN_WORD.get(w, "")
    for i in range(len(_MUJOCO_WARNINGS) - 1, -1, -1):
        if f" {word} " in f" {_MUJOCO_WARNINGS[i]} ":
            return _MUJOCO_WARNINGS.pop(i).strip()
    return ""


def check_state(system: str, model, data, warn0, t_now: float, t_prev: float) -> None:
    """Raise if the state is non-finite or MuJoCo flagged (and auto-reset) a bad state.

    ``t_now`` is the simulated time by step count (MuJoCo's auto-reset sets ``data.time`` back to
    0, so it cannot be trusted after a warning); ``t_prev`` the previous check's time.
    """
    for name in ("qpos", "qvel", "act", "ctrl"):
        arr = getattr(data, name)
        if arr.size and not np.all(np.isfinite(arr)):
            bad = int(np.flatnonzero(~np.isfinite(arr))[0])
            raise NonFiniteStateError(system, t_now, f"data.{name}[{bad}] (last finite check at t = {t_prev:.6g} s)")
    for w, n0 in zip(_WARN, warn0):
        if data.warning[w].number > n0:
            text = _take_mujoco_warning(w)
            said = f" (MuJoCo: {text})" if text else ""
            raise NonFiniteStateError(system, t_now,
                                      f"MuJoCo warning {mujoco.mjtWarning(w).name} (index {data.warning[w].lastinfo}), "
                                      f"raised between t = {t_prev:.6g} s and t = {t_now:.6g} s; MuJoCo reset the "
                                      f"state{said}")


#: the longest run :func:`simulate` takes [s]: a bound on the record it allocates, not a physical limit
#: (the longest study here, pick-and-place's 40 cycles, is 200 s; 1e5 s is 27.8 h simulated)
MAX_DURATION_S = 1e5


def simulate(model: mujoco.MjModel, data: mujoco.MjData, controller: Controller | None, *,
             duration: float, signals: dict[str, Signal], record_every: int = 1,
             system: str = "", meta: dict | None = None,
             events: Callable | None = None) -> Trace:
    """Step ``model`` from the current ``data`` for ``duration`` seconds.

    Args:
        controller: called once per step before ``mj_step`` (None: ctrl left as is).
        signals: what to record, every ``record_every`` steps (and at t = 0).
        events: optional ``events(model, data)`` called after each step (payload pick-up, ...).
    Returns:
        :class:`Trace`.
    """
    h = model.opt.timestep
    duration = check_finite_number("duration", duration, lo=h, hi=MAX_DURATION_S)      # at least one step
    check_count("record_every", record_every, what="steps")
    nsteps = int(round(duration / h))
    nrec = nsteps // record_every + 1
    first = {k: np.asarray(s.fn(model, data), float) for k, s in signals.items()}
    rec = {k: np.empty((nrec,) + v.shape) for k, v in first.items()}
    t = np.empty(nrec)
    guard = StateGuard(system, model, data)
    step = mujoco.mj_step
    if controller is not None:
        controller.reset(model, data)
    items = [(k, s.fn, rec[k]) for k, s in signals.items()]
    irec = 0
    t0 = float(data.time)
    t_prev = t0
    for k in range(nsteps + 1):
        if k % record_every == 0:
            t_now = t0 + k * h
            guard(t_now, t_prev)
            t_prev = t_now
            t[irec] = data.time
            for _, fn, arr in items:
                arr[irec] = fn(model, data)
            irec += 1
        if k == nsteps:
            break
        if controller is not None:
            controller(model, data)
        step(model, data)
        if events is not None:
            events(model, data)
    guard(t0 + nsteps * h, t_prev)
    return Trace(t=t[:irec], signals={k: v[:irec] for k, v in rec.items()},
                 units={k: s.unit for k, s in signals.items()}, meta=dict(meta or {}))




@contextlib.contextmanager
def control_callback(controller: Callable):
    """Install ``controller(model, data)`` as MuJoCo's process-global ``mjcb_control`` (restored on exit).

    MuJoCo calls it from inside ``mj_forward``: once per step under Euler/implicitfast, four times
    per step under RK4.  Not re-entrant across threads (the callback is process-global).
    """
    with _installed(mujoco.get_mjcb_control, mujoco.set_mjcb_control, controller):
        yield


@contextlib.contextmanager
def _installed(get, set_, fn):
    """One of MuJoCo's process-global hooks set to ``fn`` for the duration, the previous one restored."""
    old = get()
    set_(fn)
    try:
        yield
    finally:
        set_(old)
