"""Every system module imports, registers a CLI system, and its experiments are well-formed."""
import argparse

import pytest

from mjarm import registry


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


@pytest.mark.parametrize("name", sorted(registry.SYSTEMS) or ["rectangular"])
def test_run_arguments_parse_defaults(name):
    registry.load_all(strict=True)
    s = registry.SYSTEMS[name]
    p = argparse.ArgumentParser()
    s.add_run_arguments(p)
    args = p.parse_args([])
    assert hasattr(args, "json")
