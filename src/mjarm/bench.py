"""Per-step cost, measured in one process: raw ``mj_step``, the controlled step, a whole run, the reference.

Two parts.

*The rectangular arm in detail* (:func:`measure`): same model, integrator (Euler) and timestep (10 µs)
for the MuJoCo figures: the bare controller + ``mj_step`` loop, and ``rectangular.run`` itself
(``mjarm.sim.simulate``: the state check and the recorder at every 250 µs sample included; per step
from the difference of a 2N-step and an N-step run, so building the model does not count).  The
reference is the DSL replay (RK4 at DELT = 50 µs, numpy), reported per simulated second too since its
step is 5× longer.

*Every system* (:func:`measure_case`): each system module registers ``bench`` (a function returning
:class:`BenchCase` s) with its :class:`~mjarm.registry.System`; a case names the system's own
controlled MuJoCo run and the independent reference its cross-validation compares it with.  Raw
``mj_step`` on the same compiled model (zero controls, from its ``home`` keyframe if it has one), the
whole controlled run per step, and both per simulated second: all from the difference of a 2T and a T
run (best of ``repeats``), so set-up costs (compiling, static equilibria, lambdify) cancel.
"""
from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable

import mujoco


@dataclasses.dataclass(frozen=True, kw_only=True)
class BenchCase:
    """One system's timed pair: its controlled MuJoCo run and the reference it is cross-validated against.

    ``model()`` compiles the model ``run`` steps (same timestep and options), for the raw ``mj_step``
    figure; ``run(T)`` and ``reference(T)`` simulate ``T`` seconds and return anything.  ``reference`` is
    ``None`` where the system has no timed reference (say so in ``reference_what``).
    ``reference_closed_form``: the reference evaluates a closed-form solution at the run's instants
    instead of integrating, so its cost barely grows with ``T``; it is timed as one whole call of ``T``
    (set-up included, best of the repeats) rather than by the 2T − T difference, which is noise there.
    """

    system: str
    name: str
    run_what: str
    model: Callable[[], mujoco.MjModel]
    run: Callable[[float], object]
    duration_s: float
    reference_what: str
    reference: Callable[[float], object] | None = None
    reference_closed_form: bool = False


def _timed(fn, *args) -> float:
    t0 = time.perf_counter()
    fn(*args)
    return time.perf_counter() - t0


def _difference(fn, T: float, repeats: int, what: str) -> float:
    """Wall time of ``fn(2T)`` minus ``fn(T)`` [s] (each the best of ``repeats``, after one untimed call
    that pays first-call costs: imports, lambdify, caches): the cost of T seconds without the set-up."""
    from .errors import MjarmError
    fn(T)
    one, two = [], []
    for _ in range(repeats):
        one.append(_timed(fn, T))
        two.append(_timed(fn, 2 * T))
    diff = min(two) - min(one)
    if not diff > 0.0:
        raise MjarmError(f"bench: {what}: {2 * T:g} s took {min(two):.4f} s, not longer than {T:g} s "
                         f"({min(one):.4f} s); the set-up dominates or the machine is busy, so the per-step "
                         f"figure is not measurable (raise the case's duration_s)")
    return diff


def measure_case(case: BenchCase, *, repeats: int = 3) -> dict:
    """Raw ``mj_step``, the controlled run and the reference, per step and per simulated second."""
    from .errors import ParameterError, check_count, check_finite_number
    if not isinstance(case, BenchCase):
        raise ParameterError("case", case, "a mjarm.bench.BenchCase")
    check_count("repeats", repeats, lo=1, what="timed repetitions")
    T = check_finite_number(f"{case.system} / {case.name}: duration_s", case.duration_s, lo=0.0, lo_open=True)
    m = case.model()
    h = float(m.opt.timestep)
    n = int(round(T / h))
    if n < 1:                   # no step to time: a division by zero below
        raise ParameterError(f"{case.system} / {case.name}: duration_s", case.duration_s,
                             f"at least one timestep of the model ({h:g} s)")
    d = mujoco.MjData(m)

    def raw():
        if m.nkey:
            mujoco.mj_resetDataKeyframe(m, d, 0)
        else:
            mujoco.mj_resetData(m, d)
        t0 = time.perf_counter()
        for _ in range(n):
            mujoco.mj_step(m, d)
        return (time.perf_counter() - t0) / n

    raw_s = min(raw() for _ in range(repeats))
    run_s = _difference(case.run, T, repeats, f"{case.system} / {case.name}, run") / n
    out = {"system": case.system, "case": case.name, "run": case.run_what, "reference": case.reference_what,
           "timestep_s": h, "simulated_s": T, "steps": n,
           "raw_mj_step_us": raw_s * 1e6, "run_step_us": run_s * 1e6, "run_over_raw": run_s / raw_s,
           "wall_s_per_simulated_s": {"mujoco_run": run_s * n / T, "reference": None},
           "reference_over_mujoco_per_simulated_second": None}
    out["reference_timing"] = None
    if case.reference is not None:
        if case.reference_closed_form:
            case.reference(T)                           # first-call costs, as in _difference
            ref_per_sim = _best(lambda: _timed(case.reference, T), repeats) / T
            out["reference_timing"] = "whole call (closed form)"
        else:
            ref_per_sim = _difference(case.reference, T, repeats, f"{case.system} / {case.name}, reference") / T
            out["reference_timing"] = "2T - T difference"
        out["wall_s_per_simulated_s"]["reference"] = ref_per_sim
        out["reference_over_mujoco_per_simulated_second"] = ref_per_sim / (run_s * n / T)
    return out


def system_cases(names=None, *, option: str = "system") -> list[BenchCase]:
    """The registered cases of ``names`` (default None: every system; one name or a list of names), in
    registration order.  ``option``: how errors name the selection (the CLI's ``--system``)."""
    from .errors import ParameterError
    from .registry import SYSTEMS, load_all
    load_all()
    with_bench = [s for s in SYSTEMS.values() if s.bench is not None]
    known = {s.name for s in with_bench}
    if isinstance(names, str):          # one name, not its letters
        names = [names]
    if names is not None:
        try:
            names = list(names)
        except TypeError:
            raise ParameterError(option, names, "None (every system) or a list of system names") from None
        if not names:                   # an empty selection is a mistake, not "every system"
            raise ParameterError(option, names, "None (every system) or at least one of " + ", ".join(sorted(known)))
        for nm in names:
            if nm not in known:
                raise ParameterError(option, nm, "one of " + ", ".join(sorted(known)))
        with_bench = [s for s in with_bench if s.name in names]
    return [c for s in with_bench for c in s.bench()]


def _best(fn, repeats=3):
    return min(fn() for _ in range(repeats))


DEFAULT_STEPS = 20000      # the rectangular detail's step count: 0.2 s simulated at 10 µs


STEPS_RANGE = (100, 10_000_000)   # the detail's step count: >= 100 for a timing above the clock's noise, <= 1e7 (100 s simulated at 10 µs)


def _check_steps(steps, name: str = "steps") -> int:
    from .errors import check_count
    return check_count(name, steps, lo=STEPS_RANGE[0], hi=STEPS_RANGE[1], what="steps")


def measure(steps: int = DEFAULT_STEPS) -> dict:
    _check_steps(steps)         # 0 was a division by zero, a negative count an error about "duration"
    from .controllers import CurveFollower
    from .systems import rectangular as R

    arm = R.build(R.AS_RUN, timestep=R.MUJOCO_TIMESTEP)
    m = arm.model

    def raw():
        d = mujoco.MjData(m)
        d.ctrl[:] = 10.0
        t0 = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(m, d)
        return (time.perf_counter() - t0) / steps

    def controlled():
        d = mujoco.MjData(m)
        ctl = CurveFollower(arm.drive, arm.encoders, km0=[59.29, 90.25, 77.44], command=[2.0, 2.0, 2.0])
        ctl.reset(m, d)
        t0 = time.perf_counter()
        for _ in range(steps):
            ctl(m, d)
            mujoco.mj_step(m, d)
        return (time.perf_counter() - t0) / steps

    def full_run():
        h = R.MUJOCO_TIMESTEP
        t0 = time.perf_counter()
        R.run(R.AS_RUN, duration=steps * h)
        t1 = time.perf_counter()
        R.run(R.AS_RUN, duration=2 * steps * h)
        t2 = time.perf_counter()
        return ((t2 - t1) - (t1 - t0)) / steps

    def reference():
        t0 = time.perf_counter()
        R.reference_run(R.AS_RUN, duration=steps * R.MUJOCO_TIMESTEP)
        return (time.perf_counter() - t0) / (steps * R.MUJOCO_TIMESTEP / R.AS_RUN.v("DELT"))

    raw_s, ctl_s, run_s, ref_s = _best(raw), _best(controlled), _best(full_run), _best(reference)
    ref_per_sim_s = ref_s / R.AS_RUN.v("DELT")
    ctl_per_sim_s = ctl_s / R.MUJOCO_TIMESTEP
    t0 = time.perf_counter()
    crit = R.critical_load(R.AS_RUN)
    t1 = time.perf_counter()
    crit2 = R.critical_load(R.AS_RUN, probes=2)
    t2 = time.perf_counter()
    return {"raw_mj_step_us": raw_s * 1e6, "controlled_step_us": ctl_s * 1e6, "reference_step_us": ref_s * 1e6,
            "controlled_over_raw": ctl_s / raw_s, "reference_over_controlled_per_step": ref_s / ctl_s,
            "run_loop_step_us": run_s * 1e6, "run_loop_over_raw": run_s / raw_s,
            "wall_s_per_simulated_s": {"mujoco_controlled_10us": ctl_per_sim_s, "reference_rk4_50us": ref_per_sim_s},
            "reference_over_controlled_per_simulated_second": ref_per_sim_s / ctl_per_sim_s,
            "critical_load_bisection_s": {"1 process": t1 - t0, "2 probes in 2 processes": t2 - t1},
            "critical_load": [crit["critical_load"], crit2["critical_load"]],
            "critical_load_bracket": [crit.get("bracket"), crit2.get("bracket")], "steps": steps}


def _fmt(x, spec):
    return "—" if x is None else format(x, spec)


def cases_table(rows: list[dict]) -> str:
    head = (f"{'system / case':40s} {'h':>8s} {'raw mj_step':>12s} {'run/step':>10s} {'run/raw':>8s} "
            f"{'MuJoCo s/s':>10s} {'ref s/s':>8s} {'ref/MuJoCo':>10s}")
    lines = [head]
    for r in rows:
        w = r["wall_s_per_simulated_s"]
        lines.append(f"{r['system'] + ' / ' + r['case']:40s} {r['timestep_s'] * 1e6:6.0f}µs "
                     f"{r['raw_mj_step_us']:9.2f} µs {r['run_step_us']:7.2f} µs {r['run_over_raw']:7.2f}× "
                     f"{w['mujoco_run']:10.3f} {_fmt(w['reference'], '8.4f')} "
                     f"{_fmt(r['reference_over_mujoco_per_simulated_second'], '10.3f')}"
                     + ("  (closed form: whole call)" if r.get("reference_timing") == "whole call (closed form)"
                        else ""))
    lines.append("(run = the system's whole controlled run per physics step; s/s = wall seconds per simulated "
                 "second; ref = the independent reference it is cross-validated against)")
    for r in rows:
        lines.append(f"  {r['system']} / {r['case']}: {r['run']}; reference: {r['reference']}")
    return "\n".join(lines)


def main(*, steps: int | None = None, as_json: bool = False, systems=None) -> int:
    """``mjarm bench``: the rectangular arm in detail (unless ``systems`` excludes it), then every system's case.

    ``steps``: the detail's step count (default :data:`DEFAULT_STEPS`); refused when the detail does not run."""
    from .errors import ParameterError
    detail = not systems or "rectangular" in systems
    if steps is not None and not detail:
        raise ParameterError("--steps", steps, "only with the rectangular arm's detail (add --system rectangular, "
                             "or give no --system)")
    steps = DEFAULT_STEPS if steps is None else _check_steps(steps, "--steps")
    cases = system_cases(systems, option="--system")
    rows = [measure_case(c) for c in cases]
    r = measure(steps) if detail else None
    if as_json:
        print(json.dumps({"rectangular_detail": r, "systems": rows}, indent=2))
        return 0
    if r is not None:
        _print_detail(r)
        print()
    print(cases_table(rows))
    return 0


def _print_detail(r: dict) -> None:
    print(f"raw mj_step            {r['raw_mj_step_us']:8.2f} µs/step  (rectangular arm, Euler, 10 µs)")
    print(f"controlled step        {r['controlled_step_us']:8.2f} µs/step  ratio {r['controlled_over_raw']:.2f}× raw")
    print(f"whole run (simulate)   {r['run_loop_step_us']:8.2f} µs/step  ratio {r['run_loop_over_raw']:.2f}× raw "
          f"(state check + recorder at every sample)")
    print(f"reference (DSL, RK4)   {r['reference_step_us']:8.2f} µs/step  ratio {r['reference_over_controlled_per_step']:.2f}× controlled")
    w = r["wall_s_per_simulated_s"]
    print(f"per simulated second: MuJoCo {w['mujoco_controlled_10us']:.2f} s, reference {w['reference_rk4_50us']:.2f} s "
          f"(reference/MuJoCo {r['reference_over_controlled_per_simulated_second']:.2f})")
    c = r["critical_load_bisection_s"]
    br = ["[" + ", ".join(f"{x:.4f}" for x in b) + "]" if b else "" for b in r["critical_load_bracket"]]
    print(f"critical-load bisection: {c['1 process']:.1f} s in 1 process, {c['2 probes in 2 processes']:.1f} s with 2 probes "
          f"(result {r['critical_load'][0]} {br[0]} / {r['critical_load'][1]} {br[1]}: the two searches' grids differ, "
          f"each bracket holds the threshold)")
