"""Closed-loop predictions on the MuJoCo model, and the CLI contract."""
import argparse
import math

import mujoco
import numpy as np
import pytest
from scipy.linalg import expm

from _judged import assert_judged
from mjarm.errors import ParameterError
from mjarm.reference import pickplace as ref
from mjarm.reference.pickplace_dynamics import ADAPTIVE, ArmDynamics
from mjarm.registry import EXPERIMENTS, SYSTEMS
from mjarm.systems import pickplace as pp


def _ct_error(h):
    rn = pp.run("ct", law="textbook", cycles=0.4, timestep=h, record_every=1)
    kp, kd = pp.GAINS.si("Kp_ct"), pp.GAINS.si("Kd_ct")
    A = np.array([[0, 1], [-kp, -kd]])
    err = 0.0
    for j in range(3):
        x0 = np.array([pp.E0_CT[0][j], pp.E0_CT[1][j]])
        pred = np.array([(expm(A * t) @ x0)[0] for t in rn.t[::10]])
        err = max(err, float(np.max(np.abs(pred - rn.e[::10, j]))))
    return err


def test_textbook_computed_torque_linearises_exactly():
    # exact model: q̃̈ + Kd q̃̇ + Kp q̃ = 0 per joint; the only error is the zero-order hold of τ over one step,
    # first order in h: so the error at h = 1 ms is small against the 1 rad initial error and halves with h
    e1 = _ct_error(1e-3)
    e2 = _ct_error(5e-4)
    assert e1 < 2e-3
    assert e2 < 0.6 * e1


def _lyapunov(rn, dyn, lam, gam=None):
    S = rn.ed + lam * rn.e
    V = np.array([0.5 * s @ dyn.M(q) @ s for s, q in zip(S, rn.q)])
    if gam is not None:
        true = np.array([dyn.params[n] for n in ADAPTIVE])
        V = V + 0.5 * np.sum(gam * (rn.a_hat - true) ** 2, axis=1)
    return S, V


def test_slotine_li_energy_decreases_at_rate_kd_s2():
    dyn = ArmDynamics(pp.dynamics_params())
    rn = pp.run("mct", cycles=1, record_every=1)
    lam, kd = pp.GAINS.si("lambda_mct"), pp.GAINS.si("Kd_mct")
    S, V = _lyapunov(rn, dyn, lam)
    # V = ½ SᵀMS, dV/dt = −Kd SᵀS (uses Ṁ − 2C skew): never increases ...
    assert np.all(np.diff(V) <= 1e-9 * V[0])
    # ... and its rate matches −Kd|S|² to the accuracy of a sampled derivative with ZOH (10 %)
    rate = np.gradient(V, rn.t)
    pred = -kd * np.sum(S ** 2, axis=1)
    assert np.max(np.abs(rate - pred)) < 0.1 * np.max(np.abs(pred))


def test_adaptive_lyapunov_function_decreases():
    dyn = ArmDynamics(pp.dynamics_params())
    rn = pp.run("adaptive", cycles=1, record_every=1)
    gam = np.array([pp.GAINS.si(f"gamma{k}") for k in range(1, 5)])
    S, V = _lyapunov(rn, dyn, pp.GAINS.si("lambda_ad"), gam)
    # V = ½SᵀMS + ½ãᵀΓã with dâ/dt = −Γ⁻¹YᵀS gives dV/dt = −Kd SᵀS: the integral law is the right one
    assert np.all(np.diff(V) <= 1e-9 * V[0])


def _hold(q_start, *, gravity_comp, target, seconds=5.0):
    """Largest |q − q_start| over ``seconds`` of PD regulation to ``target`` from rest at ``q_start`` (MuJoCo)."""
    model = pp.build(timestep=1e-3)
    d = mujoco.MjData(model)
    ctl = pp.PDRegulator(model, ArmDynamics(pp.dynamics_params()), target, **pp.controller_gains("pd", pp.GAINS),
                         gravity_comp=gravity_comp)
    d.qpos[:3] = q_start
    mujoco.mj_forward(model, d)
    ctl.reset(model, d)
    worst = 0.0
    for _ in range(int(round(seconds / model.opt.timestep))):
        ctl(model, d)
        mujoco.mj_step(model, d)
        worst = max(worst, float(np.abs(d.qpos[:3] - q_start).max()))
    return worst


def test_printed_pd_can_hold_only_the_potential_minimum():
    """Eq. 66 (no gravity term) holds a pose only where G(q*) = 0 (E001-09).  Statics: G(q*) = 0 at
    q* = (0, −π/2, 0), both links hanging; at the pick pose it would need a steady error Kp⁻¹ G of tens of
    radians.  Dynamics, on the MuJoCo arm from rest: aimed at q*, the printed law stays there (1e-9 rad,
    round-off); aimed at the pick pose it lets the arm fall away (> 1 rad within 5 s; measured 2.38),
    where the textbook law (+ G(q), the model equal to the plant) holds it to round-off."""
    dyn = ArmDynamics(pp.dynamics_params())
    np.testing.assert_allclose(dyn.G(pp.Q_STAR), 0, atol=1e-12)
    assert abs(dyn.G(pp.ref.Q_START)[1]) / pp.GAINS.si("Kp_pd") > 10
    assert _hold(pp.Q_STAR, gravity_comp=False, target=pp.Q_STAR) < 1e-9
    assert _hold(pp.ref.Q_START, gravity_comp=False, target=pp.ref.Q_START) > 1.0
    assert _hold(pp.ref.Q_START, gravity_comp=True, target=pp.ref.Q_START) < 1e-9


def test_convergence_time_definition():
    t = np.linspace(0, 10, 101)
    e = np.exp(-t)[:, None] * np.array([[1.0, 0.5]])
    assert pp.convergence_time(t, e, 0.01) == pytest.approx(t[np.flatnonzero(np.exp(-t) > 0.01)[-1] + 1])
    assert pp.convergence_time(t, np.ones((101, 1)), 0.01) == math.inf
    assert pp.convergence_time(t, np.zeros((101, 1)), 0.01) == 0.0


def _args(**kw):
    parser = argparse.ArgumentParser()
    pp.add_run_arguments(parser)
    argv = []
    for k, v in kw.items():
        argv += [f"--{k}"] if v is True else [f"--{k}", str(v)]
    return parser.parse_args(argv)


def test_cli_run_contract():
    assert "pickplace" in SYSTEMS
    out = SYSTEMS["pickplace"].run(_args(controller="mct", cycles=1, payload=40))
    assert set(out) >= {"system", "params", "metrics", "units"}
    assert out["system"] == "pickplace" and out["params"]["payload_plant_kg"] == 40.0
    assert "t_conv_pos_s" in out["units"]
    assert "controller mct" in SYSTEMS["pickplace"].summarize(out)


@pytest.mark.parametrize("kw", [dict(controller="lqr"), dict(payload=-1), dict(payload="nan"), dict(cycles=0),
                                dict(cycles=2.5), dict(cycles=1000), dict(law="magic"), dict(set="nope=1"),
                                dict(controller="pd", set="Kp_pd=-1"), dict(set="n_beta=0"),
                                dict(controller="mct", set="Kp_pd=60"),       # another controller's gain: ignored
                                dict(controller="adaptive", set="Kd_mct=5")])
def test_cli_bad_values_raise_parameter_error(kw):
    with pytest.raises(ParameterError):
        pp.run_cli(_args(**kw))


def test_cli_set_reaches_the_controller_gains_and_the_plant():
    """--set Kp_pd=80 doubles the printed PD law's position gain: the first torque, Kp·(q* − q0) − Kd·q̇0,
    changes by exactly 40·(q* − q0) (rtol 1e-12); --set m3 changes the plant and the controllers' model."""
    base = pp.run("pd", cycles=1, record_every=1)     # every step: tau[0] is the torque computed at t = 0
    hi = pp.run("pd", cycles=1, record_every=1, gains=pp.GAINS.replace(Kp_pd=80.0))
    q0 = base.q[0]
    np.testing.assert_allclose(hi.tau[0] - base.tau[0], 40.0 * (pp.Q_STAR - q0), rtol=1e-12, atol=1e-9)
    out = pp.run_cli(_args(controller="pd", cycles=1, set="Kp_pd=80"))
    assert out["params"]["Kp_pd"] == 80.0
    assert out["metrics"] == pp.metrics(pp.run("pd", cycles=1, gains=pp.GAINS.replace(Kp_pd=80.0)))
    out = pp.run_cli(_args(controller="mct", cycles=1, set="m3=130"))
    assert out["params"]["m3"] == 130.0 and out["params"]["payload_model_kg"] == out["params"]["payload_plant_kg"]


def test_experiments_registered_with_one_quick():
    mine = [e for e in EXPERIMENTS.values() if e.system == "pickplace"]
    assert len(mine) >= 6
    assert any(e.quick for e in mine)


def test_every_cited_errata_id_has_an_entry():
    import re
    from pathlib import Path
    root = Path(__file__).resolve().parents[1]
    headings = set(re.findall(r"^## (E001-\d\d):", (root / "docs/errata/pickplace.md").read_text(), re.M))
    cited = set(re.findall(r"E001-\d\d", Path(pp.__file__).read_text()))
    assert cited and cited <= headings, cited - headings


def test_quick_experiment_runs_and_z_matches_table6(tmp_path):
    from mjarm.registry import ExperimentContext
    res = EXPERIMENTS["pickplace.kinematics"].func(ExperimentContext(out_dir=tmp_path, quick=True, plots=False))
    z = [c for c in res.comparisons if c.id.startswith("pickplace.fk.") and c.id.endswith(".z")]
    assert len(z) == 4 and all(c.status == "match" for c in z)
    assert_judged(res, "pickplace.md")          # no mismatch; every explained value stated by its erratum


@pytest.mark.parametrize("case", [("ct", "printed"), ("mct", "printed"), ("robust", "printed"),
                                  ("adaptive", "printed"), ("pd", "textbook")])
def test_mujoco_loop_equals_independent_integration(case):
    # same RK4, same zero-order hold, same model (MuJoCo vs the sympy Lagrangian): only floating-point evaluation
    # order differs, so 1 s of closed loop (the fastest transient) agrees far below 1e-9 rad (observed ~1e-13)
    name, law = case
    rn = pp.run(name, law=law, cycles=0.2, record_every=10)
    rr = pp.reference_run(name, law, plant="derived", cycles=0.2, record_every=10)
    np.testing.assert_allclose(rn.q, rr.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(rn.qd, rr.qd, rtol=0, atol=1e-8)
    if name == "adaptive":
        np.testing.assert_allclose(rn.a_hat, rr.a_hat, rtol=1e-9)


@pytest.mark.parametrize("name,law", [("pd", "textbook"), ("ct", "printed"), ("ct", "textbook"),
                                      ("mct", "printed"), ("adaptive", "printed")])
def test_controller_step_writes_into_its_buffers(name, law):
    """Per step the laws write into buffers made at construction (the desired trajectory by
    ``Trajectory.into``, errors, q̇_r, q̈_r, S, τ, the â update); what still allocates is the lambdified
    model's return value.  Traced over windows of 1000 calls after a warm-up, the best of three (a
    one-time event elsewhere in the process, such as a cache filled or a collection, lands in one window
    only): nothing left behind beyond 64 B and a peak below 1.6 kB (measured 904-1384 B; with the
    temporaries it was 1144-2768 B)."""
    from _alloc import best_traced_window
    model = pp.build(timestep=1e-3)
    d = mujoco.MjData(model)
    ctl, _ = pp.make_controller(name, law, model)
    ctl.reset(model, d)
    for _ in range(200):
        ctl(model, d)
        d.time += 1e-3

    def step():
        ctl(model, d)
        d.time += 1e-3
    left, peak, windows = best_traced_window(step)
    assert left < 64 and peak < 1600, windows


def test_trajectory_into_equals_the_call_bit_for_bit():
    tr = ref.Trajectory()
    q, qd, qdd = np.empty(3), np.empty(3), np.empty(3)
    for t in np.random.default_rng(3).uniform(-1.0, 23.0, 500):
        want = tr(t)
        tr.into(t, q, qd, qdd)
        for a, b in zip(want, (q, qd, qdd)):
            assert np.array_equal(a, b), t
