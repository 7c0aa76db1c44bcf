"""Rectangular arm (seed 000, ch. III-VI): MuJoCo vs the thesis' equations and the DSL replay.

Tolerances:
* 1e-9 relative: the same linear algebra computed twice (mass matrix, force mapping), limited only
  by double rounding of the unit conversions;
* 1 % of the stroke / 1 ms: closed-loop MuJoCo (Euler, 10 µs, ZOH amplifier) vs the DSL replay
  (RK4 at DELT = 50 µs, amplifier evaluated per stage): the issue's acceptance target;
* ±1 ms on the thesis' 42 ms: a time read off a plot.
"""
import mujoco
import numpy as np
import pytest

from mjarm import units as U
from mjarm.errors import NonFiniteStateError, ParameterError, UnknownParameterError
from mjarm.sim import Signal, control_callback, simulate
from mjarm.systems import rectangular as R

RNG = np.random.default_rng(20261212)
SETS = [R.AS_RUN, R.PUBLISHED]


@pytest.mark.parametrize("p", SETS, ids=lambda p: p.name)
def test_effective_inertia_matches_eqs_5_4_to_5_6(p):
    """mj_fullM (slide masses + armature·gear²) times r² equals the motor-side inertia, rtol 1e-9."""
    for load in np.concatenate([[0.0, 0.83, 1.5], RNG.uniform(0, 3, 20)]):
        arm = R.build(p, load=float(load))
        m = arm.model
        d = mujoco.MjData(m)
        d.qpos[:] = RNG.uniform(-0.05, 0.05, 3)
        d.qvel[:] = RNG.uniform(-1, 1, 3)
        mujoco.mj_forward(m, d)
        M = np.zeros((3, 3))
        mujoco.mj_fullM(m, d, M)
        assert np.allclose(M - np.diag(np.diag(M)), 0.0, atol=1e-12), "no inertial coupling (ch. V.A)"
        order = [m.joint(a).dofadr[0] for a in R.AXES]
        j_mujoco = np.diag(M)[order] * p.si("r") ** 2 / U.OZINS2_KGM2
        np.testing.assert_allclose(j_mujoco, R.effective_inertia(p, float(load)), rtol=1e-9)


def test_published_effective_inertia_equals_printed_values():
    """Ch. IV.B prints J_EF = 0.167, 0.043, 0.100 oz·in·s² (3 decimals), which need r = 0.5 in."""
    np.testing.assert_allclose(R.effective_inertia(R.PUBLISHED, 0.0), [0.167, 0.043, 0.100], atol=5e-4)
    with_1in = R.PUBLISHED.replace(r=1.0)
    assert abs(R.effective_inertia(with_1in, 0.0)[0] - 0.167) > 0.3


def test_transfer_function_poles_of_eq_4_4_recomputed():
    """Eq. 4.4: G = (1/Kv)/(s(s/p_m + 1)(s/p_e + 1)) with p_m = Kt·Kv/(J·R) = 9.589, 37.242, 16.014 and p_e = R/L = 9100."""
    p = R.PUBLISHED
    kk_r = p.v("Kt") * p.v("Kv") / p.v("R")
    # from the J_EF values as printed (3 decimals) the poles are reproduced to the printed digits ...
    np.testing.assert_allclose(kk_r / np.array([0.167, 0.043, 0.100]), [9.589, 37.242, 16.014], atol=6e-4)
    # ... while the unrounded J_EF2 = 0.04325 gives 37.03: the thesis computed from the rounded value (E000-R02)
    pm = kk_r / R.effective_inertia(p, 0.0)
    np.testing.assert_allclose(pm, [9.589, 37.027, 16.014], atol=6e-4)
    assert p.v("R") / p.v("L") == pytest.approx(9100.0)
    assert 1.0 / p.v("Kv") == pytest.approx(9.88, abs=0.005)


def test_km_from_gain_crossover_with_python_control():
    """Ch. IV.B: Km = ω_c² where |G(jω_c)| = 1; recomputed from the parameters with python-control."""
    import control
    p = R.PUBLISHED
    j = R.effective_inertia(p, 0.0)
    wc = []
    for ji in j:
        pm = p.v("Kt") * p.v("Kv") / (ji * p.v("R"))
        g = control.tf([1.0 / p.v("Kv")], [1.0 / pm, 1.0, 0.0]) * control.tf([1.0], [p.v("L") / p.v("R"), 1.0])
        gm, pm_deg, w_pc, w_gc = control.margin(g)       # w_gc: gain crossover |G(jω)| = 1
        wc.append(w_gc)
    wc = np.array(wc)
    # thesis read 7.7, 9.5, 8.8 rad/s off Bode plots; Km1 = 7.7² = 59.29 is reproduced to 0.1 %
    assert wc[0] ** 2 == pytest.approx(59.29, rel=2e-3)
    np.testing.assert_allclose(wc, [7.7, 9.5, 8.8], rtol=0.02)


@pytest.mark.parametrize("p", SETS, ids=lambda p: p.name)
def test_force_and_back_emf_mapping(p):
    """At random states: L·di/dt = V − R·i − Kv·ω (eq. 3.1) and slide force = Kt·i/r, rtol 1e-9.

    MuJoCo's dcmotor computes the force from the current *after* this step's exact update (it is
    an act-early actuator), so the force is checked at the voltage that holds the current constant.
    """
    arm = R.build(p)
    m = arm.model
    d = mujoco.MjData(m)
    dof = [m.joint(a).dofadr[0] for a in R.AXES]
    for _ in range(200):
        d.qvel[:] = RNG.uniform(-2, 2, 3)           # m/s
        i_true = RNG.uniform(-20, 20, 3)            # A
        d.act[arm.drive.act_adr] = i_true * arm.drive.scale
        omega = d.qvel[dof] / p.si("r")
        volts = RNG.uniform(-150, 150, 3)
        arm.drive.apply(d, volts)
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(arm.drive.current(d), i_true, rtol=1e-12)
        didt = d.act_dot[arm.drive.act_adr] / arm.drive.scale
        np.testing.assert_allclose(didt, (volts - p.si("R") * i_true - p.si("Kv") * omega) / p.si("L"),
                                   rtol=1e-9, atol=1e-9 * 150 / p.si("L"))
        hold = p.si("R") * i_true + p.si("Kv") * omega
        arm.drive.apply(d, hold)
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(d.qfrc_actuator[dof], p.si("Kt") * i_true / p.si("r"), rtol=1e-9)


@pytest.mark.parametrize("p", SETS, ids=lambda p: p.name)
def test_gravity_torque_tl3(p):
    """Z-axis gravity force equals TL3/r: (M2+M3+MM)·g (as-run, App. E) or with Load (eq. 5.6)."""
    load = 0.5
    arm = R.build(p, load=load, gravity=True)
    m = arm.model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    z = m.joint("z").dofadr[0]
    net = d.qfrc_bias[z] - d.qfrc_passive[z]          # gravity minus gravity compensation (payload, as-run)
    m_grav = p.v("m2") + p.v("m3") + p.v("mm") + (load if p.v("gravity_load_in_TL3") else 0.0)
    np.testing.assert_allclose(net, m_grav * U.OZS2_PER_IN_KG * p.si("g"), rtol=1e-9)
    x, y = m.joint("x").dofadr[0], m.joint("y").dofadr[0]
    assert d.qfrc_bias[x] == 0.0 and d.qfrc_bias[y] == 0.0


def test_parameters_read_back_from_compiled_model():
    p = R.AS_RUN.scaled(Kt=1.1, Kv=1.1, R=0.9, L=1.1)
    m = R.build(p, load=0.3).model
    a = m.actuator("y_motor")
    assert a.gear[0] == pytest.approx(1 / p.si("r"), rel=1e-12)
    assert m.actuator_dynprm[a.id, 0] == pytest.approx(p.si("L") / p.si("R"), rel=1e-12)
    assert m.body("payload").mass[0] == pytest.approx(0.3 * U.OZS2_PER_IN_KG, rel=1e-12)
    assert m.body("x_carriage").mass[0] == pytest.approx((p.v("m1") + p.v("mm")) * U.OZS2_PER_IN_KG, rel=1e-12)
    s = np.sqrt(p.si("Kt") / p.si("Kv"))
    assert m.actuator_ctrlrange[a.id, 1] == pytest.approx(150.0 * s, rel=1e-12)


@pytest.mark.parametrize("integrator,exact", [("euler", True), ("implicitfast", True), ("rk4", False)])
def test_current_step_against_first_order_lag(integrator, exact):
    """Locked rotor, 1 V step: Euler/implicitfast integrate the current exactly; RK4 does not (first order)."""
    err = R.current_step_error(R.AS_RUN, integrator=integrator)
    if exact:
        assert err < 1e-9
    else:
        assert err > 1e-3, "MuJoCo's RK4 applies the exact update to the stage-averaged derivative"


def test_mjcb_control_call_counts():
    """mjcb_control is process-global and called once per step (Euler), four times per step (RK4)."""
    for integ, per_step in (("euler", 1), ("rk4", 4)):
        m = R.build(R.AS_RUN, integrator=integ).model
        d = mujoco.MjData(m)
        calls = []
        with control_callback(lambda m_, d_: calls.append(d_.time)):
            for _ in range(10):
                mujoco.mj_step(m, d)
        assert len(calls) == 10 * per_step
    assert mujoco.get_mjcb_control() is None


def test_callback_path_equals_per_step_hook():
    """Under Euler, driving the controller from mjcb_control gives bit-identical states to the hook."""
    from mjarm.controllers import CurveFollower

    def make():
        arm = R.build(R.AS_RUN)
        ctl = CurveFollower(arm.drive, arm.encoders, km0=[59.29, 90.25, 77.44], command=[2.0, 2.0, 2.0])
        return arm.model, mujoco.MjData(arm.model), ctl

    m, d, ctl = make()
    tr = simulate(m, d, ctl, duration=0.01, signals={"q": Signal(lambda m_, d_: d_.qpos.copy())})
    m2, d2, ctl2 = make()
    ctl2.reset(m2, d2)
    qs = [d2.qpos.copy()]
    with control_callback(ctl2):
        for _ in range(len(tr.t) - 1):
            mujoco.mj_step(m2, d2)
            qs.append(d2.qpos.copy())
    assert np.array_equal(np.array(qs), tr["q"])


def _assert_agree(mv, ref):
    cv = R.compare_moves(mv, ref)
    assert max(cv["max_position_diff_fraction_of_stroke"]) < 0.01
    assert np.max(np.abs(cv["settle_time_diff_s"])) < 1e-3
    return cv


def test_unloaded_move_matches_reference_and_thesis():
    mv, ref = R.run(R.AS_RUN), R.reference_run(R.AS_RUN)
    cv = _assert_agree(mv, ref)
    assert abs(cv["move_time_diff_s"]) < 1e-3
    m = R.metrics(mv)
    assert m["axis_order"] == ["y", "z", "x"]                        # ch. VI.B.1.a
    assert m["move_time_s"] * 1e3 == pytest.approx(42.0, abs=1.0)    # Fig. 6.2, read off a plot
    assert max(m["steady_state_error"]) < 1e-4                       # 'of the order of 1e-5 in'


@pytest.mark.parametrize("seed", [1, 2])
def test_random_cases_match_reference(seed):
    """Random payloads below the critical load and random ±10 % motor constants."""
    rng = np.random.default_rng(seed)
    f = {k: float(rng.uniform(0.9, 1.1)) for k in ("Kt", "Kv", "R", "L")}
    p = R.AS_RUN.scaled(**f)
    load = float(rng.uniform(0.0, 0.6))
    targets = rng.uniform(0.3, 1.5, 3) * rng.choice([-1, 1], 3)
    _assert_agree(R.run(p, load=load, targets_in=targets), R.reference_run(p, load=load, targets_in=targets))


def test_gravity_move_matches_reference():
    _assert_agree(R.run(R.AS_RUN, gravity=True), R.reference_run(R.AS_RUN, gravity=True))


def test_critical_load_closed_form_is_the_bisection_to_5_percent():
    """The bisection (MuJoCo) and the closed form J* = Kt·Vsat/(R·K1²·Km·Vsat) agree within 5 %."""
    res = R.critical_load(R.AS_RUN, tol=0.01)
    assert res["critical_load"] == pytest.approx(R.critical_load_analytic(R.AS_RUN).min(), rel=0.05)
    assert res["critical_load"] == pytest.approx(0.83, rel=0.05)      # Figs 6.4-6.12


@pytest.mark.slow
@pytest.mark.parametrize("name", list(R.ROBUSTNESS_CASES))
def test_critical_loads_reproduce_thesis(name):
    factors, thesis, _ = R.ROBUSTNESS_CASES[name]
    p = R.AS_RUN.scaled(**factors) if factors else R.AS_RUN
    assert R.critical_load(p)["critical_load"] == pytest.approx(thesis, rel=0.05)


def test_deterministic():
    a, b = R.run(R.AS_RUN, duration=0.02), R.run(R.AS_RUN, duration=0.02)
    assert np.array_equal(a.cr, b.cr) and np.array_equal(a.v, b.v)


def test_no_warnings_under_random_voltages():
    arm = R.build(R.AS_RUN, gravity=True, load=0.5)
    m, d = arm.model, mujoco.MjData(arm.model)
    rng = np.random.default_rng(0)
    for k in range(int(round(2.0 / m.opt.timestep))):        # 2 s of simulated time, new voltages every ms
        if k % 100 == 0:
            u = rng.uniform(-150, 150, 3)
        arm.drive.apply(d, u)
        mujoco.mj_step(m, d)
    assert all(w.number == 0 for w in d.warning)
    assert np.all(np.isfinite(d.qpos))


def test_bad_input_names_the_parameter():
    with pytest.raises(ParameterError, match="load"):
        R.build(load=-1.0)
    with pytest.raises(ParameterError, match="Kt"):
        R.AS_RUN.replace(Kt=float("nan"))
    with pytest.raises(UnknownParameterError, match="Foo"):
        R.AS_RUN.replace(Foo=1.0)
    with pytest.raises(ParameterError, match="timestep"):
        R.run(timestep=3e-5)      # does not divide T = 250 µs


def test_non_finite_state_stops_with_time_and_place():
    arm = R.build(R.AS_RUN)
    m, d = arm.model, mujoco.MjData(arm.model)

    class Bad:
        def reset(self, m_, d_):
            pass

        def __call__(self, m_, d_):
            d_.ctrl[:] = np.nan if d_.time > 1e-3 else 0.0

    with pytest.raises(NonFiniteStateError, match=r"t = 0\.00"):
        simulate(m, d, Bad(), duration=0.01, signals={}, system="rectangular")


@pytest.mark.parametrize("vector", ["qpos", "qvel", "act", "ctrl"])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_state_guard_names_the_vector_and_element(vector, bad):
    """simulate's cached fast check (sum finiteness) reports exactly what check_state reports."""
    from mjarm.sim import StateGuard
    arm = R.build(R.AS_RUN)
    m, d = arm.model, mujoco.MjData(arm.model)
    guard = StateGuard("rectangular", m, d)
    guard(0.0, 0.0)                                  # finite: silent
    getattr(d, vector)[1] = bad
    with pytest.raises(NonFiniteStateError, match=rf"data\.{vector}\[1\]"):
        guard(0.5, 0.25)


def test_state_guard_large_finite_values_and_warnings():
    """Finite values whose sum overflows are not an error; a new MuJoCo bad-state warning is."""
    from mjarm.sim import StateGuard
    arm = R.build(R.AS_RUN)
    m, d = arm.model, mujoco.MjData(arm.model)
    guard = StateGuard("rectangular", m, d)
    import warnings
    d.qvel[:] = 1e308                                # sum overflows to inf, every element finite
    with warnings.catch_warnings():
        warnings.simplefilter("error")               # no numpy RuntimeWarning either
        guard(0.0, 0.0)
    with np.errstate(all="raise"):                   # a caller's strict errstate does not leak out
        guard(0.0, 0.0)
    d.qvel[:] = 0.0
    d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number += 1
    with pytest.raises(NonFiniteStateError, match="BADQACC"):
        guard(0.1, 0.0)


@pytest.mark.parametrize("velocity", ["measured", "estimator"])
def test_curve_follower_does_not_allocate(velocity):
    """The per-step call and the sample (every T: Km estimate, switch test, model reset) run on
    preallocated buffers: over a whole move (6000 steps, 240 samples; the best of three moves) nothing is left
    behind and the traced peak stays below 2 kB (measured 1.08 kB: MjData's view objects; the sample with temporaries peaked at
    3.1-3.3 kB)."""
    import tracemalloc

    from mjarm.controllers import CurveFollower
    arm = R.build(R.AS_RUN, timestep=R.MUJOCO_TIMESTEP)
    m, d = arm.model, mujoco.MjData(arm.model)
    ctl = CurveFollower(arm.drive, arm.encoders, km0=[59.29, 90.25, 77.44], command=[2.0, 2.0, 2.0],
                        velocity=velocity)
    d2 = mujoco.MjData(m)
    tracemalloc.start()                      # traced from the start: one-time caches land in the warm-up
    ctl.reset(m, d)
    for _ in range(6000):                    # a whole move first (every code path once)
        ctl(m, d)
        mujoco.mj_step(m, d)
    windows = []
    for _ in range(3):                       # then the same move again, measured: the best of three (a
        mujoco.mj_resetData(m, d2)           # one-time event elsewhere in the process lands in one only)
        ctl.reset(m, d2)
        tracemalloc.reset_peak()
        cur0, _ = tracemalloc.get_traced_memory()
        for _ in range(6000):
            ctl(m, d2)
            mujoco.mj_step(m, d2)
        cur, peak = tracemalloc.get_traced_memory()
        windows.append((peak - cur0, cur - cur0))
    tracemalloc.stop()
    assert min(w[0] for w in windows) < 2048 and min(w[1] for w in windows) < 512, windows


def test_critical_load_cli_max_load_bounds_the_search(capsys):
    """--max-load is the bisection's upper end: below the critical load (0.83) nothing overshoots, and
    the answer says so and where the search stopped; a non-positive bound is refused (exit 2)."""
    import json

    from mjarm.cli import main
    assert main(["critical-load", "rectangular", "--max-load", "0.5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["critical_load"] is None and "0.5" in out["note"] and "--max-load" in out["note"]
    assert main(["critical-load", "rectangular", "--max-load", "0"]) == 2
    assert "--max-load" in capsys.readouterr().err


@pytest.mark.parametrize("argv", [["run", "rectangular"], ["critical-load", "rectangular"], ["run", "revolute"],
                                  ["critical-load", "revolute"]])
def test_cli_refuses_delt_where_only_the_replay_uses_it(argv, capsys):
    """DELT is the DSL listing's RK4 step; a MuJoCo run would ignore it, so --set DELT is refused (exit 2)."""
    from mjarm.cli import main
    assert main(argv + ["--set", "DELT=0.00007"]) == 2
    assert "DELT" in capsys.readouterr().err


def test_cli_negative_numbers_in_exponent_form_reach_the_range_check(capsys):
    """"--load -1.5e-1" is a value, not an option: the one-line range error names --load and the value as
    typed (exit 2)."""
    from mjarm.cli import main
    assert main(["run", "rectangular", "--load", "-1.5e-1"]) == 2
    err = capsys.readouterr().err
    assert "--load='-1.5e-1'" in err and "[0.0, 100.0]" in err and "expected one argument" not in err


def test_cli_exit_codes(capsys):
    from mjarm.cli import main
    assert main(["run", "rectangular", "--load", "-1"]) == 2
    assert "--load" in capsys.readouterr().err
    assert main(["run", "rectangular", "--set", "Nope=3"]) == 2
    assert main(["run", "rectangular", "--params", "bogus"]) == 2
    assert main(["run", "rectangular", "--json", "--duration", "0.05"]) == 0
    import json
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"system", "params", "metrics", "units"}
    assert len(out["metrics"]["settle_time_s"]) == 3


def test_cli_warning_routing_keeps_other_mujoco_warnings_on_stderr(capfd):
    """Under mujoco_warnings_into_errors only the bad-state texts are held for the error message; any
    other MuJoCo warning (here the arena running full) is still printed, and the old handler returns."""
    from mjarm.sim import mujoco_warnings_into_errors
    xml = ('<mujoco><size memory="12K"/><worldbody>'
           + "".join(f'<body pos="0 0 {0.1 * i}"><freejoint/><geom size=".1"/></body>' for i in range(10))
           + "</worldbody></mujoco>")
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    before = mujoco.get_mju_user_warning()
    with mujoco_warnings_into_errors():
        for _ in range(5):
            mujoco.mj_step(m, d)
    assert mujoco.get_mju_user_warning() is before
    assert d.warning[mujoco.mjtWarning.mjWARN_CNSTRFULL].number > 0
    assert "WARNING: Insufficient arena memory" in capfd.readouterr().err
