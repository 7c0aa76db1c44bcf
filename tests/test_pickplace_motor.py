"""The seed-000 motor drive of the pick-and-place arm (errata E001-14): MuJoCo's dcmotor + the drive's inner loop
against the analytic current response and the independent numpy reference (reference/pickplace_motor.py)."""
import argparse
import tracemalloc

import mujoco
import numpy as np
import pytest
from scipy.linalg import expm

from mjarm.errors import ParameterError
from mjarm.models import compile_spec, integrator_by_name
from mjarm.reference import pickplace_motor as refm
from mjarm.systems import pickplace as pp
from mjarm.systems import rectangular

SEED000 = ("Kt", "Kv", "R", "L", "Jm", "Bm", "Vsat")


def _locked(h, *, gravity=False):
    """All three joints locked by 1e12 kg·m² of armature (ω ~ 1e-10 rad/s at 1e3 N·m): no back-EMF."""
    spec = pp.build_spec(scene=False, drive="motor")
    spec.option.timestep = h
    spec.option.integrator = integrator_by_name(pp.MOTOR_INTEGRATOR)
    if not gravity:
        spec.option.gravity = [0.0, 0.0, 0.0]
    for j in pp.JOINTS:
        spec.joint(j).armature = 1e12
    m = compile_spec(spec)
    d = mujoco.MjData(m)
    d.qpos[:3] = pp.ref.Q_START
    mujoco.mj_forward(m, d)
    return m, d, pp.make_drive(m, "motor")


def test_motor_params_are_the_seed000_param_objects():
    for k in SEED000:
        assert pp.MOTOR[k] is rectangular.AS_RUN[k]           # reused, not retyped: same provenance
        assert pp.MOTOR[k].source.startswith("seed 000")
    for g in pp.GEAR_NAMES:
        assert pp.MOTOR[g].source.startswith("mjarm design, derived from")


def test_locked_rotor_current_step_is_the_analytic_exponential():
    # implicitfast integrates L di/dt = V − R i (ω = 0) exactly for V held: i(t) = V/R (1 − e^{−tR/L}) at every
    # step, h = 10 µs (h R/L = 0.09) and h = 1 ms (9.1): rtol 1e-9 of V/R (round-off and the 1e-10 rad/s drift)
    mots = pp.motor_constants()
    for h, steps in ((1e-5, 100), (1e-3, 3)):
        m, d, drv = _locked(h)
        volts = np.array([10.0, -40.0, 150.0])
        worst = 0.0
        for _ in range(steps):
            drv.motor.apply(d, volts)
            mujoco.mj_step(m, d)
            exact = np.array([refm.locked_current(mo, v, d.time) for mo, v in zip(mots, volts)])
            worst = max(worst, float(np.max(np.abs(drv.current(d) - exact) / (np.abs(volts) / mots[0].R))))
        assert worst < 1e-9, (h, worst)


def test_inner_loop_is_deadbeat_unsaturated_and_exponential_at_vsat():
    h = 1e-3
    m, d, drv = _locked(h)
    mots = pp.motor_constants()
    n_kt = np.array([mo.n * mo.Kt for mo in mots])
    # unsaturated: i* = τ/(n Kt) (q̇ = 0) reached at the end of the first step, from any current
    d.act[:3] = np.array([5.0, -20.0, 30.0]) * drv.motor.scale
    tau = np.array([500.0, -3000.0, 1500.0])
    drv.apply(d, tau)
    assert not drv.saturated.any()
    mujoco.mj_step(m, d)
    np.testing.assert_allclose(drv.current(d), tau / n_kt, rtol=1e-9)
    # saturated: a command far beyond stall holds V = ±Vsat and i follows Vsat/R (1 − e^{−tR/L}) from 0
    m, d, drv = _locked(1e-5)
    big = np.array([1e5, -1e5, 1e5])
    t = []
    for _ in range(50):
        drv.apply(d, big)
        assert drv.saturated.all()
        np.testing.assert_array_equal(drv.volts, np.sign(big) * mots[0].Vsat)
        mujoco.mj_step(m, d)
        t.append(d.time)
    exact = refm.locked_current(mots[0], mots[0].Vsat, d.time)
    np.testing.assert_allclose(np.abs(drv.current(d)), exact, rtol=1e-9)


def test_random_states_one_step_equals_reference():
    # full arm (gravity on), random pose, speed, current and torque command: the drive's voltage equals the
    # reference inner loop (atol 1e-9 V) and MuJoCo's current after one step equals the exact update (1) of
    # reference/pickplace_motor.py with ω = n q̇ held (rtol 1e-9 of the stall current); both branches occur
    model = pp.build(scene=False, drive="motor")
    data = mujoco.MjData(model)
    drv = pp.make_drive(model, "motor")
    mots = pp.motor_constants()
    h = model.opt.timestep
    rng = np.random.default_rng(7)
    i_stall = mots[0].Vsat / mots[0].R
    sat_seen = unsat_seen = 0
    for _ in range(300):
        mujoco.mj_resetData(model, data)
        data.qpos[:3] = rng.uniform(-np.pi, np.pi, 3)
        data.qvel[:3] = rng.uniform(-2.0, 2.0, 3)
        i0 = rng.uniform(-150.0, 150.0, 3)
        data.act[drv.act_adr] = i0 * drv.motor.scale
        tau = rng.uniform(-8000.0, 8000.0, 3)
        qd = data.qvel[:3].copy()
        mujoco.mj_forward(model, data)
        drv.apply(data, tau)
        for j, mo in enumerate(mots):
            v_cmd, v = refm.inner_loop_voltage(mo, tau[j], qd[j], i0[j], h)
            assert abs(drv.v_cmd[j] - v_cmd) < 1e-9 * max(1.0, abs(v_cmd))
            assert abs(drv.volts[j] - v) < 1e-9
            sat_seen += bool(drv.saturated[j])
            unsat_seen += not drv.saturated[j]
        volts = drv.volts.copy()
        mujoco.mj_step(model, data)
        expect = np.array([refm.current_update(mo, i0[j], volts[j], qd[j], h) for j, mo in enumerate(mots)])
        np.testing.assert_allclose(drv.current(data), expect, rtol=0, atol=1e-9 * i_stall)
    assert sat_seen > 50 and unsat_seen > 50


@pytest.mark.parametrize("case", [dict(), dict(q0=0.4, qd0=-0.8, i0=60.0, target=-0.6, q23=(2.6, 0.3))])
def test_one_joint_free_against_the_exact_zoh_reference(case):
    # θ free (α, β locked): MuJoCo (implicitfast: current exact for the held V and ω, mechanics first order)
    # against the exact matrix-exponential discretisation of (q, q̇, i).  The amplifier saturates at the start.
    # Tolerances at h = 1 ms: 2e-3 rad over a 1 rad move, 5e-3 of the peak current; and first-order
    # convergence, halving h cuts both errors to < 0.7 of theirs (observed 0.58 and 0.38)
    a = pp.single_joint_check(1e-3, **case)
    b = pp.single_joint_check(5e-4, **case)
    assert a["t_saturated_s"] > 0.0
    assert a["locked_drift_rad"] < 1e-8
    assert a["err_q"] < 2e-3 and a["err_i_rel"] < 5e-3
    assert b["err_q"] < 0.7 * a["err_q"] and b["err_i_rel"] < 0.7 * a["err_i_rel"]


_RNG = np.random.default_rng(11)
_RANDOM_CASES = [dict(q0=float(a), qd0=float(b), i0=float(c), target=float(d), q23=(float(e), float(f)))
                 for a, b, c, d, e, f in zip(_RNG.uniform(-1, 1, 3), _RNG.uniform(-1, 1, 3), _RNG.uniform(-100, 100, 3),
                                             _RNG.uniform(-1.5, 1.5, 3), _RNG.uniform(0.5, 2.8, 3), _RNG.uniform(-1, 1.5, 3))]


@pytest.mark.parametrize("case", _RANDOM_CASES)
def test_one_joint_free_random_states(case):
    # random pose of the locked joints (so a random link inertia M11), initial angle, speed, current, target:
    # the same tolerances as above, scaled with the size of the move; the current's against the stall current
    # Vsat/R (165 A): a large initial current makes the first step's error (ω changing within it) dominate
    a = pp.single_joint_check(1e-3, **case)
    move = max(1.0, abs(case["target"] - case["q0"]))
    assert a["err_q"] < 2e-3 * move and a["err_i_stall"] < 5e-3


@pytest.mark.slow
def test_motor_drive_experiment_has_no_unexplained_mismatch(tmp_path):
    from mjarm.registry import EXPERIMENTS, ExperimentContext
    res = EXPERIMENTS["pickplace.motor_drive"].func(ExperimentContext(out_dir=tmp_path, quick=False, plots=True))
    assert all(c.status != "mismatch" for c in res.comparisons)
    assert all(c.status == "match" for c in res.comparisons if "rotor_model" in c.id or "peak_voltage" in c.id)
    for name, cv in res.crossval.items():
        assert cv["max_error"] <= cv["tolerance"], name
    assert res.figures


def test_gear_design_bounds_and_choice():
    des = pp.gear_design()
    assert des["stall_torque_motor_Nm"] == pytest.approx(
        pp.MOTOR.si("Kt") * pp.MOTOR.si("Vsat") / pp.MOTOR.si("R"), rel=1e-12)
    assert des["no_load_speed_motor_rad_s"] == pytest.approx(pp.MOTOR.si("Vsat") / pp.MOTOR.si("Kv"), rel=1e-12)
    for name, g in zip(pp.JOINTS, pp.GEAR_NAMES):
        d = des["joints"][name]
        lo, hi = d["feasible"]
        # the stall-torque and no-load-speed bounds are necessary: the exact interval lies inside them
        assert d["n_min_stall"] <= lo and hi <= d["n_max_no_load"]
        n = pp.MOTOR.si(g)
        assert lo <= n <= hi and d["v_peak_chosen"] <= pp.MOTOR.si("Vsat")
        assert abs(n - d["n_best"]) <= 1.0                 # the Param is the stated rule's result (1-step grid)
    assert des["common_ratio_feasible"] is not None


def test_rotor_aware_computed_torque_linearises_the_geared_arm():
    # with M + diag(n² Jm) in the model and the drive feeding n² Bm q̇ forward, q̃̈ + Kd q̃̇ + Kp q̃ = 0 holds
    # again as long as V stays inside ±Vsat (β saturates for 4 ms at t = 0: not over the window checked from 0.05 s
    # on, where the error is compared with the linear prediction from the state at 0.05 s).  Tolerance 2e-3 rad:
    # the first-order step error of the zero-order hold and implicitfast (the torque source on RK4: < 2e-3 rad)
    rn = pp.run("ct", law="textbook", cycles=0.4, drive="motor", rotor_model=True, record_every=1)
    kp, kd = pp.GAINS.si("Kp_ct"), pp.GAINS.si("Kd_ct")
    A = np.array([[0, 1], [-kp, -kd]])
    k0 = int(round(0.05 / (rn.t[1] - rn.t[0])))
    err = 0.0
    for j in range(3):
        x0 = np.array([rn.e[k0, j], rn.ed[k0, j]])
        pred = np.array([(expm(A * (t - rn.t[k0])) @ x0)[0] for t in rn.t[k0::20]])
        err = max(err, float(np.max(np.abs(pred - rn.e[k0::20, j]))))
    assert err < 2e-3
    assert np.max(rn.drive_signals["saturated"][k0:]) == 0.0


def test_unmodelled_rotor_inertia_is_what_the_motor_costs():
    # same controller (link model only), same integrator.  The drive delivers τ_cmd (n² Bm q̇ fed forward), so the
    # geared plant is (M + Jr) q̈ + C q̇ + G = M v + C q̇ + G with Jr = diag(n² Jm), v = q̈_d − Kd q̃̇ − Kp q̃:
    #     q̃̈ + Kd q̃̇ + Kp q̃ = −(M + Jr)⁻¹ Jr v.
    # The difference of the tracking errors (motor − torque source) is this forced response, integrated here
    # exactly (ZOH of the forcing, sampled from the motor run): tolerance 5 % of its peak, the first-order
    # integration error of the two runs (observed 3.4 %).  No amplifier saturates on this run.
    from mjarm.reference.pickplace_dynamics import ArmDynamics
    rt = pp.run("ct", law="textbook", cycles=1, integrator="implicitfast", record_every=1)
    rm = pp.run("ct", law="textbook", cycles=1, drive="motor", record_every=1)
    assert np.max(rm.drive_signals["saturated"]) == 0.0
    dyn = ArmDynamics(pp.dynamics_params())
    Jr = np.diag(pp.reflected_rotor_inertia())
    kp, kd = pp.GAINS.si("Kp_ct"), pp.GAINS.si("Kd_ct")
    h = rm.t[1] - rm.t[0]
    E = expm(np.array([[0.0, 1.0, 0.0], [-kp, -kd, 1.0], [0.0, 0.0, 0.0]]) * h)
    Ad, Bd = E[:2, :2], E[:2, 2]
    x = np.zeros((3, 2))
    pred = np.zeros_like(rm.e)
    traj = pp.ref.Trajectory()
    for k, t in enumerate(rm.t):
        pred[k] = x[:, 0]
        q_d, qd_d, qdd_d = traj(t)
        v = qdd_d - kd * (rm.qd[k] - qd_d) - kp * (rm.q[k] - q_d)
        w = -np.linalg.solve(dyn.M(rm.q[k]) + Jr, Jr @ v)
        x = x @ Ad.T + np.outer(w, Bd)
    diff = rm.e - rt.e
    assert np.max(np.abs(diff - pred)) < 0.05 * np.max(np.abs(pred))
    assert np.max(np.abs(pred[:, 1:])) > 10 * 7e-4          # well above either run's own integration error
    np.testing.assert_allclose(np.diag(Jr), [pp.MOTOR.si(g) ** 2 * pp.MOTOR.si("Jm") for g in pp.GEAR_NAMES],
                               rtol=1e-15)


def test_drive_apply_does_not_allocate():
    model = pp.build(scene=False, drive="motor")
    data = mujoco.MjData(model)
    drv = pp.make_drive(model, "motor")
    tau = np.array([100.0, -2000.0, 900.0])
    drv.apply(data, tau)
    tracemalloc.start()
    before = tracemalloc.take_snapshot()
    for _ in range(2000):
        drv.apply(data, tau)
    after = tracemalloc.take_snapshot()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    grown = sum(s.size_diff for s in after.compare_to(before, "filename") if s.size_diff > 0)
    assert peak < 4096 and grown < 4096, (peak, grown)    # a few Python view objects at most, no arrays


def test_torque_default_is_unchanged():
    model = pp.build(scene=False)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert [model.actuator(i).name for i in range(model.nu)] == list(pp.ACTUATORS)
    mm = pp.build(scene=False, drive="motor")
    assert [mm.actuator(i).name for i in range(mm.nu)] == list(pp.MOTOR_ACTUATORS)
    np.testing.assert_allclose(mm.actuator_gear[:, 0], [pp.MOTOR.si(g) for g in pp.GEAR_NAMES])


def _args(**kw):
    parser = argparse.ArgumentParser()
    pp.add_run_arguments(parser)
    argv = []
    for k, v in kw.items():
        argv += [f"--{k}", str(v)]
    return parser.parse_args(argv)


@pytest.mark.parametrize("kw,name", [(dict(drive="servo"), "--drive"), (dict(drive="motor", gear=-5), "--gear n_theta"),
                                     (dict(drive="motor", gear="0,1,2"), "--gear n_theta"),
                                     (dict(drive="motor", gear="1,2"), "--gear"),
                                     (dict(drive="motor", gear="nan"), "--gear n_theta"),
                                     (dict(gear=100), "--gear")])
def test_bad_drive_input_raises_parameter_error(kw, name):
    with pytest.raises(ParameterError) as ei:
        pp.run_cli(_args(controller="ct", cycles=1, **kw))
    assert ei.value.name == name
    assert ei.value.allowed


def test_bad_drive_keywords():
    with pytest.raises(ParameterError):
        pp.run("ct", drive="hydraulic", cycles=0.01)
    with pytest.raises(ParameterError):
        pp.run("ct", drive="motor", gear=-1.0, cycles=0.01)
    with pytest.raises(ParameterError):
        pp.MOTOR.replace(n_alpha=0.0)


def test_cli_exit_code_2_on_bad_gear():
    from mjarm.cli import main
    assert main(["run", "pickplace", "--drive", "motor", "--gear", "-3"]) == 2


def test_cli_motor_run_contract():
    out = pp.run_cli(_args(controller="ct", law="textbook", cycles=1, drive="motor", gear="300"))
    assert out["params"]["drive"] == "motor" and out["params"]["motor"]["n_beta"] == 300.0
    assert {"peak_current_A", "peak_voltage_V", "time_in_saturation_s"} <= set(out["metrics"])
    assert max(out["metrics"]["peak_voltage_V"]) <= pp.MOTOR.si("Vsat")
    assert "drive motor" in pp.summarize(out)


def test_motor_model_hygiene_under_random_commands():
    # zero MuJoCo warnings and a finite state for 2 s of random torque commands (±8000 N·m, far past the
    # amplifier) through the motor drive from random states, gravity on
    model = pp.build(drive="motor")
    data = mujoco.MjData(model)
    drv = pp.make_drive(model, "motor")
    rng = np.random.default_rng(3)
    data.qpos[:3] = rng.uniform(-np.pi, np.pi, 3)
    data.qvel[:3] = rng.uniform(-2, 2, 3)
    tau = np.zeros(3)
    for _ in range(2000):
        tau[:] = rng.uniform(-8000.0, 8000.0, 3)
        drv.apply(data, tau)
        mujoco.mj_step(model, data)
    assert all(w.number == 0 for w in data.warning)
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.act))
    assert np.all(np.abs(drv.volts) <= pp.MOTOR.si("Vsat"))
