"""The ``mjarm`` command line.

    mjarm run SYSTEM [options]            one run, a human summary or --json
    mjarm critical-load SYSTEM [options]  the critical load by bisection (systems that define one)
    mjarm reproduce [--quick] ...         every registered experiment -> report/
    mjarm sweep SYSTEM ...                grids and Monte Carlo studies (batched, resumable)
    mjarm bench                           raw mj_step vs controlled step vs reference integrator
    mjarm params SYSTEM [--params SET]    the parameter table with provenance

Bad input (an unknown parameter, a value outside its range) prints one line naming the parameter, its
value and the allowed range, and exits with status 2.  A simulation that turns non-finite exits with
status 3, saying when and where.
"""
from __future__ import annotations

import argparse
import importlib
import json
import re
import sys

from .errors import (MjarmError, NonFiniteStateError, ParameterError, check_output_file, check_writable_dir,
                     whole_number)
from .results import jsonable


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # argparse takes "-1e9" for an option (its negative-number pattern has no exponent): accept the
        # exponent form too, so "--amplitude -1e9" reaches the range check like "--amplitude -1"
        num = r"(?:(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|inf|infinity|nan)"
        # and "-inf", and lists that start negative ("--step -1,1,1", "--gains -1,16"): values, not options
        self._negative_number_matcher = re.compile(rf"^-{num}(?:,\s*[-+]?{num})*$", re.IGNORECASE)

    _BAD_NUMBER = re.compile(r"argument (\S+?)(?:/\S+)?: invalid (float|int|whole_number) value: (.*)$")

    def error(self, message):  # argparse's own errors: exit 2 with one line
        m = self._BAD_NUMBER.match(message)
        if m:                   # in the package's own form: the option, the value, what is allowed
            kind = "a number" if m.group(2) == "float" else "a whole number written without an exponent or '_'"
            message = f"invalid parameter {m.group(1)}={m.group(3)}: allowed {kind}"
        self.print_usage(sys.stderr)
        print(f"mjarm: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    from . import registry
    registry.load_all()
    parser = _Parser(prog="mjarm", description="Classic robot-control studies re-run in MuJoCo.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run_p = sub.add_parser("run", help="simulate one case of a system")
    run_sub = run_p.add_subparsers(dest="system", required=True, parser_class=_Parser)
    crit_p = sub.add_parser("critical-load", help="critical load by bisection")
    crit_sub = crit_p.add_subparsers(dest="system", required=True, parser_class=_Parser)
    par_p = sub.add_parser("params", help="parameter table with provenance")
    par_p.add_argument("system", choices=sorted(registry.SYSTEMS))
    par_p.add_argument("--params", default=None, help="parameter set name")
    par_p.add_argument("--json", action="store_true")
    for name, system in sorted(registry.SYSTEMS.items()):
        sp = run_sub.add_parser(name, help=system.title)
        system.add_run_arguments(sp)
        sp.set_defaults(_handler=system.run, _summary=system.summarize)
        if system.critical_load is not None:
            cp = crit_sub.add_parser(name, help=system.title)
            (system.add_critical_load_arguments or system.add_run_arguments)(cp)
            cp.set_defaults(_handler=system.critical_load, _summary=None)
    for cmd, module, help_ in (("reproduce", "report", "run every registered experiment and write the report"),
                               ("sweep", "sweep", "many runs of one system: grids, Monte Carlo (batched, resumable)")):
        sp = sub.add_parser(cmd, help=help_)
        try:
            mod = importlib.import_module(f"mjarm.{module}")
            mod.add_arguments(sp)
            sp.set_defaults(_main=mod.main)
        except (ImportError, AttributeError):  # pragma: no cover - optional module absent or incomplete
            sp.set_defaults(_main=None)
    bench = sub.add_parser("bench", help="per-step cost: raw mj_step, controlled step, reference (every system)")
    bench.add_argument("--steps", type=whole_number, default=None,
                       help="steps of the rectangular arm's detailed figures (100 to 10000000; default 20000)")
    bench.add_argument("--system", action="append", default=None, metavar="NAME",
                       help="only this system's case(s) (repeatable; default every system, and the "
                            "rectangular detail when rectangular is included)")
    bench.add_argument("--json", action="store_true")
    return parser


def _check_output_paths(args) -> None:
    """Refuse unwritable or empty output paths before any simulation runs (``--plots DIR``,
    ``--video FILE``, ``--out DIR``), instead of failing with a traceback after it."""
    for option, attr, what in (("--plots", "plots", "the plots"), ("--out", "out", "the output")):
        val = getattr(args, attr, None)
        if option == "--out" and args.command == "reproduce":
            continue            # reproduce checks (and creates) it itself, after its other options
        if isinstance(val, str):
            check_writable_dir(option, val, what)
    video = getattr(args, "video", None)
    if isinstance(video, str):          # reproduce's --no-video is a flag of the same name
        from .render import VIDEO_SUFFIX
        check_output_file("--video", video, VIDEO_SUFFIX, "H.264 video")   # else ffmpeg fails after the run


def _print(out: dict, as_json: bool, summary) -> None:
    if as_json or summary is None:
        print(json.dumps(jsonable(out), indent=None if as_json else 2, allow_nan=False))   # strict JSON: NaN → null
    else:
        print(summary(out))


def main(argv=None) -> int:
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        _check_output_paths(args)
        if args.command in ("run", "critical-load"):
            from .params import parse_assignments, recording_reads, refuse_unread
            from .sim import mujoco_warnings_into_errors
            overrides = parse_assignments(getattr(args, "set", None))
            with mujoco_warnings_into_errors(), recording_reads() as read:
                out = args._handler(args)
            refuse_unread(overrides, read, f"`mjarm {args.command} {args.system}` with these options")
            _print(out, getattr(args, "json", False), args._summary)
            return 0
        if args.command == "params":
            return _params(args)
        if args.command in ("reproduce", "sweep"):
            if args._main is None:
                print(f"mjarm: error: the {args.command} module is not available", file=sys.stderr)
                return 1
            return int(args._main(args))
        if args.command == "bench":
            from .bench import main as bench_main
            from .sim import mujoco_warnings_into_errors
            with mujoco_warnings_into_errors():
                return int(bench_main(steps=args.steps, as_json=args.json, systems=args.system))
    except ParameterError as exc:
        print(f"mjarm: error: {exc}", file=sys.stderr)
        return 2
    except NonFiniteStateError as exc:
        print(f"mjarm: error: {exc}", file=sys.stderr)
        return 3
    except MjarmError as exc:
        print(f"mjarm: error: {exc}", file=sys.stderr)
        return 1
    return 0


def _params(args) -> int:
    import importlib
    mod = importlib.import_module(f"mjarm.systems.{args.system}")
    sets = getattr(mod, "PARAM_SETS", {})
    if not sets:
        raise ParameterError("system", args.system, "a system with PARAM_SETS")
    names = list(sets) if args.params is None else [args.params]
    for n in names:
        if n not in sets:
            raise ParameterError("--params", n, "one of " + ", ".join(sets))
    if args.json:
        print(json.dumps({n: sets[n].provenance() for n in names}, indent=2))
        return 0
    for n in names:
        print(f"# {args.system}: parameter set '{n}' — {sets[n].description}")
        for p in sets[n].values():
            print(f"  {p.name:>20} = {p.value:<12g} {p.unit:<28} = {p.si:<12.6g} {p.si_unit:<12} {p.source}"
                  + (f"  [{p.note}]" if p.note else ""))
    return 0


def entry() -> None:
    """Console entry point: ``main`` plus a quiet exit when stdout is closed early (``| head``)."""
    import os
    try:
        code = main()
        sys.stdout.flush()
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        code = 0
    sys.exit(code)


if __name__ == "__main__":
    entry()
