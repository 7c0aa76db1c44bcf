"""Per-step cost, measured in one process: raw ``mj_step``, the controlled step, a whole run, the reference.

Same model, integrator (Euler) and timestep (10 µs) for the MuJoCo figures: the bare
controller + ``mj_step`` loop, and ``rectangular.run`` itself (``mjarm.sim.simulate``: the state
check and the recorder at every 250 µs sample included; per step from the difference of a
2N-step and an N-step run, so building the model does not count).  The reference is the DSL
replay (RK4 at DELT = 50 µs, numpy), reported per simulated second too since its step is 5× longer.
"""
from __future__ import annotations

import json
import time

import mujoco
import numpy as np


def _best(fn, repeats=3):
    return min(fn() for _ in range(repeats))


def measure(steps: int = 20000) -> dict:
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


def main(*, steps: int = 20000, as_json: bool = False) -> int:
    r = measure(steps)
    if as_json:
        print(json.dumps(r, indent=2))
        return 0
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
    return 0
