"""``--set NAME=VALUE`` on a parameter the run never reads is refused (exit 2), never dropped silently.

Two mechanisms: the systems refuse the cases they know about before running (``refuse_overrides``,
with the reason), and the CLI records every parameter the run reads (``params.recording_reads``) and
refuses an override that was never read (``params.refuse_unread``).  The second is checked here against
the parameter tables themselves: for each case below, every parameter of the system that the run did
not read must be refused when overridden, and the ones it read must be accepted.
"""
import importlib

import pytest

from mjarm import params as mp
from mjarm.cli import main
from mjarm.errors import ParameterError

# (system, options): one cheap run per case; the options select which parameters are live
CASES = [
    ("rectangular", ["--duration", "0.01"]),
    ("revolute", ["--duration", "0.02", "--gravity"]),
    ("agv", ["--duration", "0.2"]),
    ("agv", ["--duration", "0.2", "--scenario", "lap"]),
    ("pogo", ["--duration", "0.05", "--controller", "lqr"]),
    ("pickplace", ["--cycles", "1"]),
    ("flexible", ["--duration", "0.05"]),
    ("flexible", ["--duration", "0.05", "--model", "physical"]),
]


def _settable(system: str, opts, capsys) -> set[str]:
    """The names ``--set`` takes, as the CLI itself lists them for an unknown name."""
    assert main(["run", system, *opts, "--set", "no_such_parameter=1"]) == 2
    err = capsys.readouterr().err
    assert "allowed names are " in err
    return set(err.split("allowed names are ")[1].strip().split(", "))


def _system_params(system: str) -> dict[str, mp.Param]:
    mod = importlib.import_module(f"mjarm.systems.{system}")
    out: dict[str, mp.Param] = {}
    for obj in vars(mod).values():
        if isinstance(obj, mp.ParamSet):
            for k in obj:
                out.setdefault(k, obj._param(k))
    return out


def _altered(p: mp.Param) -> float:
    """A value inside ``p``'s range and different from its value."""
    if p.unit == "flag":
        return 1.0 - p.value
    if p.integer:
        v = p.value + 1
        return v if p.hi is None or v <= p.hi else p.value - 1
    v = p.value * 1.01 if p.value else 0.01
    return v if p.hi is None or v <= p.hi else p.value * 0.99


def _reads(system, opts, capsys) -> set:
    with mp.recording_reads() as read:
        assert main(["run", system, "--json", *opts]) == 0
    capsys.readouterr()
    return read


@pytest.mark.parametrize("system, opts", CASES, ids=[f"{s}{''.join(o[2:])}" for s, o in CASES])
def test_every_parameter_a_run_does_not_read_is_refused_when_overridden(system, opts, capsys):
    table = _system_params(system)
    settable = _settable(system, opts, capsys)
    assert settable <= set(table)
    read = _reads(system, opts, capsys)
    unread = sorted(k for k in settable if k not in read)
    assert set(read) & set(table), "the run read none of its system's parameters: the recorder is not wired"
    for name in unread:
        argv = ["run", system, "--json", *opts, "--set", f"{name}={_altered(table[name]):.12g}"]
        assert main(argv) == 2, f"--set {name} was accepted though the run never reads it"
        err = capsys.readouterr().err
        assert f"invalid parameter {name}=" in err and "allowed" in err


@pytest.mark.parametrize("system, opts, name", [
    ("agv", ["--duration", "0.2"], "Kcw"),
    ("pogo", ["--duration", "0.05", "--controller", "lqr"], "Rm"),
    ("flexible", ["--duration", "0.05"], "KV"),
    ("revolute", ["--duration", "0.02", "--gravity"], "g"),
])
def test_an_override_the_run_reads_is_accepted_and_changes_the_result(system, opts, name, capsys):
    import json
    table = _system_params(system)
    assert main(["run", system, "--json", *opts]) == 0
    base = json.loads(capsys.readouterr().out)
    v = table[name].value * 1.2
    assert main(["run", system, "--json", *opts, "--set", f"{name}={v:.12g}"]) == 0
    changed = json.loads(capsys.readouterr().out)
    assert changed["metrics"] != base["metrics"], f"--set {name} was read but changed no metric"


@pytest.mark.parametrize("system, opts, name", [
    ("agv", ["--duration", "0.2"], "overshoot"),      # eq 7.23's design spec: the run uses the designed gains
    ("pogo", ["--duration", "0.05", "--controller", "lqr"], "Vm"),
    ("flexible", ["--duration", "0.05"], "C1"),       # the reference's own shape function constants
    ("flexible", ["--duration", "0.05"], "G"),
])
def test_known_silent_overrides_are_now_refused(system, opts, name, capsys):
    table = _system_params(system)
    assert main(["run", system, *opts, "--set", f"{name}={_altered(table[name]):.12g}"]) == 2
    err = capsys.readouterr().err
    assert f"invalid parameter {name}=" in err and "never reads" in err


def test_critical_load_with_parallel_probes_sees_the_parents_reads(capsys):
    """The probes run in worker processes, whose reads the recorder cannot see: the handler builds the
    case in the parent, so a controller constant is still counted as read there."""
    assert main(["critical-load", "rectangular", "--probes", "2", "--json", "--set", "Km1=0.5"]) == 0
    capsys.readouterr()


def test_the_recorder_counts_reads_only():
    ps = mp.ParamSet("t", [mp.P("a", 1.0, "-", 1, "-", "here"), mp.P("b", 2.0, "-", 1, "-", "here"),
                           mp.P("c", 3.0, "-", 1, "-", "here")])
    with mp.recording_reads() as outer:
        q = ps.replace(a=1.5).scaled(b=2.0)            # building and --set: not reads
        assert "c" in q and "zz" not in q
        mp.refuse_override(q, q, "a", "a check")      # a check: not a read
        q.as_dict()                                   # JSON output: not a read
        assert outer == set()
        with mp.recording_reads() as inner:
            assert q.v("a") == 1.5 and q.si("b") == 4.0
        assert inner == {"a", "b"}
        q["c"]
    assert outer == {"a", "b", "c"}
    assert not mp._RECORDERS
    with pytest.raises(ParameterError, match="never reads b"):
        mp.refuse_unread({"a": 1.0, "b": 2.0}, {"a"}, "this run")
    mp.refuse_unread({"a": 1.0}, {"a"}, "this run")
