"""Every system module imports, registers a CLI system, and its experiments are well-formed."""
import argparse

import pytest

from mjarm import registry

registry.load_all()     # so that the per-system tests below are parametrized over every system


def test_all_system_modules_import():
    registry.load_all(strict=True)
    assert not registry.LOAD_ERRORS
    assert "rectangular" in registry.SYSTEMS


def test_every_experiment_is_well_formed():
    registry.load_all(strict=True)
    assert registry.EXPERIMENTS
    for eid, e in registry.EXPERIMENTS.items():
        assert eid == f"{e.system}.{eid.split('.', 1)[1]}"
        assert e.title and e.reproduces and e.source, eid
        assert callable(e.func)
    systems_with_experiments = {e.system for e in registry.EXPERIMENTS.values()}
    quick = {e.system for e in registry.EXPERIMENTS.values() if e.quick}
    assert systems_with_experiments <= quick, f"systems without a quick experiment: {systems_with_experiments - quick}"


@pytest.mark.parametrize("name", sorted(registry.SYSTEMS))
def test_run_arguments_parse_defaults(name):
    registry.load_all(strict=True)
    s = registry.SYSTEMS[name]
    p = argparse.ArgumentParser()
    s.add_run_arguments(p)
    args = p.parse_args([])
    assert hasattr(args, "json")


@pytest.mark.parametrize("name", sorted(registry.SYSTEMS))
def test_every_system_run_takes_set_and_rejects_an_unknown_name(name):
    """`mjarm run SYSTEM --set NAME=VALUE` exists for every system; an unknown name is a ParameterError
    (exit 2) naming it, raised before anything is simulated."""
    from mjarm.errors import UnknownParameterError
    registry.load_all(strict=True)
    s = registry.SYSTEMS[name]
    p = argparse.ArgumentParser()
    s.add_run_arguments(p)
    args = p.parse_args(["--set", "no_such_parameter=1"])
    with pytest.raises(UnknownParameterError, match="no_such_parameter"):
        s.run(args)


def test_every_system_lists_its_parameters_with_provenance(capsys):
    """`mjarm params SYSTEM --json` works for every registered system: each parameter has its value as
    printed, its unit, its SI value and a source naming the seed."""
    import json
    import math

    from mjarm import cli
    registry.load_all(strict=True)
    for name in sorted(registry.SYSTEMS):
        assert cli.main(["params", name, "--json"]) == 0, name
        sets = json.loads(capsys.readouterr().out)
        assert sets, name
        for set_name, params in sets.items():
            assert params, (name, set_name)
            for pname, p in params.items():
                assert math.isfinite(p["value"]) and math.isfinite(p["si"]), (name, pname)
                assert p["unit"] and p["si_unit"], (name, pname)
                assert "seed 00" in p["source"] or "mjarm" in p["source"], (name, pname, p["source"])


def test_assign_to_sets_routes_each_name_to_every_set_that_holds_it():
    from mjarm.errors import ParameterError, UnknownParameterError
    from mjarm.params import P, ParamSet, assign_to_sets
    a = ParamSet("a", [P("x", 1.0, "m", 1.0, "m", "seed 000"), P("g", 9.8, "m/s^2", 1.0, "m/s^2", "seed 000")])
    b = ParamSet("b", [P("y", 2.0, "m", 1.0, "m", "seed 000"), P("g", 9.8, "m/s^2", 1.0, "m/s^2", "seed 000")])
    a2, b2 = assign_to_sets({"g": 9.81, "y": 3.0}, a, b)
    assert (a2.name, a2.v("g"), a2.v("x")) == ("a+set", 9.81, 1.0)
    assert (b2.name, b2.v("g"), b2.v("y")) == ("b+set", 9.81, 3.0)
    assert assign_to_sets({}, a, b) == (a, b)
    with pytest.raises(UnknownParameterError, match="allowed names are g, x, y"):
        assign_to_sets({"z": 1.0}, a, b)
    with pytest.raises(ParameterError, match="x"):
        assign_to_sets({"x": -1.0}, a, b)          # the Param's own range (lo = 0)


@pytest.mark.parametrize("name", sorted(n for n, s in registry.SYSTEMS.items() if s.critical_load))
def test_critical_load_takes_no_load_option(name):
    """`mjarm critical-load SYSTEM` searches the load, so `--load` is refused (exit 2), not parsed and ignored."""
    from mjarm import cli
    with pytest.raises(SystemExit) as ex:
        cli.main(["critical-load", name, "--load", "0.1"])
    assert ex.value.code == 2
