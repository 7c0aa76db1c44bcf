"""`mjarm bench`: the per-system cases exist and run, and the measurement's arithmetic is right."""
import json
import math
import time

import mujoco
import pytest

from mjarm import bench, registry
from mjarm.cli import main
from mjarm.errors import MjarmError

registry.load_all()

_ONE_BODY = """<mujoco><option timestep="0.001"/><worldbody><body><joint type="hinge"/>
<geom size="0.1" mass="1"/></body></worldbody></mujoco>"""


def _model():
    return mujoco.MjModel.from_xml_string(_ONE_BODY)


@pytest.mark.parametrize("name", sorted(registry.SYSTEMS))
def test_every_system_registers_a_bench_case_that_runs(name):
    """Each case's model compiles and its run and reference take a duration (a short one here)."""
    cases = bench.system_cases([name])
    assert cases, f"{name} registers no bench case"
    for c in cases:
        m = c.model()
        assert isinstance(m, mujoco.MjModel) and m.opt.timestep > 0
        assert c.duration_s / m.opt.timestep >= 1000, "too few steps for a per-step figure"
        assert c.run_what and c.reference_what
        short = 20 * m.opt.timestep
        c.run(short)
        if c.reference is not None:
            c.reference(short)


def test_measure_case_recovers_a_known_per_step_cost():
    """A 'run' that sleeps 20 ms per simulated second: per step 20 ms / 1000 steps = 20 µs (the set-up cost
    of 30 ms cancels in the 2T − T difference); a reference at 5 ms per simulated second is 1/4 of it.
    sleep overshoots by up to ~1 ms on a loaded machine: rtol 0.25 on the 20 ms difference, 0.4 on the
    ratio (its 5 ms numerator is the noisier)."""
    def run(T):
        time.sleep(0.030 + 0.020 * T)

    def reference(T):
        time.sleep(0.030 + 0.005 * T)

    case = bench.BenchCase(system="test", name="sleep", run_what="sleeps", model=_model, run=run, duration_s=1.0,
                           reference_what="sleeps less", reference=reference)
    r = bench.measure_case(case, repeats=2)
    assert r["steps"] == 1000
    assert r["run_step_us"] == pytest.approx(20.0, rel=0.25)
    assert r["wall_s_per_simulated_s"]["mujoco_run"] == pytest.approx(0.020, rel=0.25)
    assert r["reference_over_mujoco_per_simulated_second"] == pytest.approx(0.25, rel=0.4)
    assert math.isfinite(r["raw_mj_step_us"]) and r["raw_mj_step_us"] > 0
    assert r["run_over_raw"] == pytest.approx(r["run_step_us"] / r["raw_mj_step_us"])


def test_a_closed_form_reference_is_timed_as_one_whole_call():
    """A reference whose cost does not grow with T (here 30 ms whatever T: a closed-form evaluation) has no
    2T − T difference to measure (it is noise of either sign, which the difference method refuses when it
    is not positive); flagged ``reference_closed_form`` it is timed as the whole call, 30 ms
    per 1 s simulated, against the run's 20 ms: 1.5 (rtol 0.3)."""
    def run(T):
        time.sleep(0.030 + 0.020 * T)

    def reference(T):
        time.sleep(0.030)

    kw = dict(system="test", name="closed", run_what="sleeps", model=_model, run=run, duration_s=1.0,
              reference_what="constant cost", reference=reference)
    r = bench.measure_case(bench.BenchCase(**kw, reference_closed_form=True), repeats=2)
    assert r["reference_timing"] == "whole call (closed form)"
    assert r["wall_s_per_simulated_s"]["reference"] == pytest.approx(0.030, rel=0.3)
    assert r["reference_over_mujoco_per_simulated_second"] == pytest.approx(1.5, rel=0.3)


def test_a_case_whose_cost_does_not_grow_with_its_duration_is_refused():
    """A 'run' whose 2T call is quicker than its T call (as when a set-up cost or a busy machine swamps the
    stepping) gives no per-step figure: refused, not reported as a negative cost."""
    case = bench.BenchCase(system="test", name="shrinking", run_what="T: 20 ms, 2T: nothing", model=_model,
                           run=lambda T: time.sleep(0.02 if T < 1.5 else 0.0), duration_s=1.0,
                           reference_what="none")
    with pytest.raises(MjarmError, match="not measurable"):
        bench.measure_case(case, repeats=1)


def test_cli_refuses_bad_bench_arguments(capsys):
    assert main(["bench", "--steps", "5"]) == 2
    assert "steps" in capsys.readouterr().err
    assert main(["bench", "--system", "nosuch"]) == 2
    err = capsys.readouterr().err
    assert "system" in err and "rectangular" in err


def test_cli_bench_one_system_json(capsys):
    assert main(["bench", "--system", "agv", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["rectangular_detail"] is None
    (row,) = out["systems"]
    assert row["system"] == "agv" and row["steps"] >= 1000
    for k in ("raw_mj_step_us", "run_step_us", "run_over_raw"):
        assert math.isfinite(row[k]) and row[k] > 0, k
