"""Seed 004 (AGV Agilino): the MuJoCo model against the rebuilt equations.

Tolerances:
* ``RANDOM_STATE`` 1e-9: MuJoCo's inertia against eqs 7.6-7.11 at random states (same physics,
  rounding only);
* the dcmotor is integrated to first order in the step h by MuJoCo (measured: the error of a voltage
  step halves when h halves) — closed-loop comparisons carry tolerances derived from that;
* contact-model tolerances (soft contacts creep ~1e-4 m/s) are stated where used.
"""
import argparse
import math

import mujoco
import numpy as np
import pytest

from mjarm.errors import ParameterError
from mjarm.reference import agv as ref
from mjarm.sim import Signal, simulate
from mjarm.systems import agv

RANDOM_STATE = 1e-9
PS = agv.PUBLISHED
D = agv.derived(PS)


@pytest.mark.parametrize("trolley", [False, True])
def test_mass_matrix_matches_planar_model_at_random_headings(trolley):
    model, data = agv.build_model(PS, trolley=trolley)
    ti = agv.trolley_inertia(PS, with_trolley=trolley)
    Mref, _ = ref.wheel_dynamics(np.zeros(2), M=ti["M"], J=ti["J"], R=PS.si("R"), b1=D["b1"], xm=ti["xm"], ym=ti["ym"])
    Mref = Mref + (PS.si("n") ** 2 * D["Jmg"] + PS.si("I_wheel")) * np.eye(2)
    rng = np.random.default_rng(3)
    for _ in range(5):
        th = rng.uniform(-math.pi, math.pi)
        data.qpos[3:7] = [math.cos(th / 2), 0, 0, math.sin(th / 2)]
        data.qpos[0:2] = rng.normal(size=2)
        data.qpos[7:9] = rng.normal(size=2)
        mujoco.mj_forward(model, data)
        np.testing.assert_allclose(agv.reduced_mass_matrix(model, data), Mref, rtol=0, atol=RANDOM_STATE)


def test_parameters_read_back_from_the_compiled_model():
    model, _ = agv.build_model(PS)
    n = PS.si("n")
    assert model.body_subtreemass[model.body("chassis").id] == pytest.approx(PS.si("M"), rel=1e-12)
    for side, sgn in (("left", 1), ("right", -1)):
        assert model.body(f"wheel_{side}").pos[1] == pytest.approx(sgn * 0.25, abs=1e-12)   # b1 from eq 7.14
        a = model.actuator(f"motor_{side}")
        assert a.gear[0] == n
        assert a.gainprm[0] == pytest.approx(D["Ra"], rel=1e-12)          # resistance
        assert a.gainprm[1] == pytest.approx(PS.si("Km"), rel=1e-12)      # K = sqrt(Kt Ke) = Kw
        assert a.dynprm[0] == pytest.approx(PS.si("tau_arm"), rel=1e-9)   # L/R = tau_arm (eq 7.19)
        assert model.actuator_armature[a.id] == pytest.approx(PS.si("JGB") + PS.si("JM"), rel=1e-12)
        beta = PS.si("beta_L" if side == "left" else "beta_R")
        assert float(np.ravel(model.actuator_damping[a.id])[0]) == pytest.approx(beta, rel=1e-12)
        assert model.dof_frictionloss[model.joint(f"wheel_{side}").dofadr[0]] == pytest.approx(n * 0.207, rel=1e-12)
    m0, _ = agv.build_model(PS, friction=False)
    assert np.all(m0.dof_frictionloss == 0) and np.all(m0.actuator_damping == 0)


def test_mjcf_dcmotors_carry_the_eq_7_19_electrical_constants():
    """A wiring check, not a physics one: both compiled dcmotors have eq 7.19's Ra, the printed Km = Kw as
    motor constant and L/R = the printed tau_arm (2.73 ms).  tau_mec itself cannot be checked here: Ra was
    derived from it (E004-05).  The dynamics these constants give are checked against the motor's transfer
    function by the voltage-step tests below."""
    model, _ = agv.build_model(PS)
    for name in agv.MOTORS:
        a = model.actuator(name)
        assert a.gainprm[0] == pytest.approx(D["Ra"], rel=1e-12)
        assert a.gainprm[1] == pytest.approx(PS.si("Km"), rel=1e-12)
        assert a.dynprm[0] == pytest.approx(PS.si("tau_arm"), rel=1e-12)
        assert a.dynprm[0] == pytest.approx(D["La"] / D["Ra"], rel=1e-12)


def _open_loop(volts, *, friction, duration, timestep=None):
    model, data = agv.build_model(PS, friction=friction, timestep=timestep)
    data.ctrl[:] = volts
    enc = agv.JointEncoders(model, agv.MOTORS)
    return simulate(model, data, None, duration=duration, record_every=10,
                    signals={"w": Signal(lambda m, d: enc.rate(d)), "body": Signal(agv.body_signals)})


def _bare_motors(h):
    # the two motors on wheels of the straight-motion inertia, no chassis or contacts (inline model)
    Iw = (D["J_straight"] - D["Jmg"]) * PS.si("n") ** 2
    act = "".join(f'<dcmotor name="motor_{s}" joint="wheel_{s}" gear="25" motorconst="0.095 0.095" resistance="{D["Ra"]}" '
                  f'inductance="{D["La"]} 0" armature="{D["Jmg"]}"/>' for s in ("left", "right"))
    bodies = "".join(f'<body name="{s}" pos="{i} 0 0"><joint name="wheel_{s}" axis="0 1 0"/>'
                     f'<inertial pos="0 0 0" mass="1" diaginertia="{Iw} {Iw} {Iw}"/></body>'
                     for i, s in enumerate(("left", "right")))
    xml = (f'<mujoco><option timestep="{h}" integrator="implicitfast" gravity="0 0 0"/>'
           f'<worldbody>{bodies}</worldbody><actuator>{act}</actuator></mujoco>')
    return mujoco.MjModel.from_xml_string(xml)


def test_dcmotor_voltage_step_converges_first_order():
    # the exact TF of eq 7.17 with J_straight; MuJoCo's error must halve with h (first order; accept
    # a ratio 1.8-2.2) and be < 1 % of the final speed at the model's 0.1 ms (measured 0.73 %)
    import control as ct
    P = ref.motor_plant(Jt=D["J_straight"], Ra=D["Ra"], La=D["La"], Kw=PS.si("Kw"), Km=PS.si("Km"))
    errs = []
    for h in (2e-4, 1e-4):
        m = _bare_motors(h)
        d = mujoco.MjData(m)
        d.ctrl[:] = 1.0
        tr = simulate(m, d, None, duration=0.04, signals={"w": Signal(lambda m_, d_: d_.qvel[:2] * 25)})
        y = np.squeeze(ct.step_response(P, tr.t).outputs)
        errs.append(float(np.abs(tr["w"][:, 0] - y).max() * PS.si("Kw")))
    assert errs[1] < 0.01
    assert 1.8 < errs[0] / errs[1] < 2.2


def test_agv_voltage_step_vs_motor_tf():
    # the whole AGV (chassis on soft contacts): 0.1 V keeps the traction inside the friction cone; the
    # contact compliance adds ~0.6 % that does not vanish with h -> 1.5 % at 0.1 ms (measured 1.3 %)
    import control as ct
    P = ref.motor_plant(Jt=D["J_straight"], Ra=D["Ra"], La=D["La"], Kw=PS.si("Kw"), Km=PS.si("Km"))
    tr = _open_loop(0.1, friction=False, duration=0.04)
    y = 0.1 * np.squeeze(ct.step_response(P, tr.t).outputs)
    assert np.abs(tr["w"][:, 0] - y).max() / (0.1 / PS.si("Kw")) < 0.015


def test_friction_steady_speed_closed_form():
    # steady state of eq 7.17 + eq 6.9: V = Ra i + Kw w, Km i = beta w + tau_c ->
    # w = (Km V - Ra tau_c) / (Km Kw + Ra beta); the two sides differ only by beta (0.0029 vs 0.0032)
    V = 6.0
    tr = _open_loop(V, friction=True, duration=0.6)
    for j, beta in enumerate((PS.si("beta_L"), PS.si("beta_R"))):
        w = (PS.si("Km") * V - D["Ra"] * PS.si("tau_c")) / (PS.si("Km") * PS.si("Kw") + D["Ra"] * beta)
        # 1e-3: the robot yaws slowly (unequal friction) and the soft contacts creep ~1e-4
        assert tr["w"][-1, j] == pytest.approx(w, rel=1e-3)


def test_skids_take_no_traction_and_wheels_carry_the_weight():
    model, data = agv.build_model(PS)
    data.ctrl[:] = [8.0, 4.0]                     # accelerate and turn
    skid = {model.geom("skid_front").id, model.geom("skid_rear").id}
    f = np.zeros(6)
    for _ in range(3000):
        mujoco.mj_step(model, data)
        wheel_n = 0.0
        for i in range(data.ncon):
            c = data.contact[i]
            mujoco.mj_contactForce(model, data, i, f)
            if skid & {c.geom1, c.geom2}:
                assert c.dim == 1                   # frictionless: normal row only
                assert np.all(f[1:] == 0)
            else:
                wheel_n += f[0]
    assert wheel_n > 0.85 * PS.si("M") * 9.81       # softer skids: the wheels carry the weight


def test_differential_drive_kinematics():
    # loop 2 driving the motors to 20 and 40 rad/s (moderate accelerations: no slip)
    class Two:
        def __call__(self, t):
            return (20.0, 40.0)
    _, tr = agv.run_loop(PS, controller="2", reference=Two(), duration=0.8, record_every=10)
    w_m = tr["motor_speed"]
    v, w = ref.body_velocity(w_m[:, 0] / 25, w_m[:, 1] / 25, R=0.1, b1=D["b1"])
    # soft-contact creep: 1e-3 m/s, 5e-3 rad/s (measured < 1e-4)
    np.testing.assert_allclose(tr["body"][:, 3], v, atol=1e-3)
    np.testing.assert_allclose(tr["body"][:, 4], w, atol=5e-3)
    # right faster -> turning left: w = R (40 - 20)/(n 2 b1) = 0.16 rad/s once loop 2 has settled (2 %)
    assert tr["body"][-1, 4] == pytest.approx(0.1 * 20 / (25 * 2 * D["b1"]), rel=0.02)


@pytest.mark.parametrize("which, tol", [(1, 0.03), (2, 0.005)])
def test_closed_loop_step_frictionless_vs_linear(which, tol):
    # tol: loop 1 (wc = 181 rad/s, PM 28 deg) amplifies the first-order integration error (~0.9 % of
    # the step for the bare motor at 0.1 ms) and the contact compliance -> 3 %; loop 2 (wc 15.6) 0.5 %
    dur = 0.3 if which == 1 else 1.2
    _, tr = agv.run_loop(PS, controller=str(which), reference=agv.StepReference(1.0), duration=dur,
                         friction=False, record_every=2)
    y = tr["motor_speed"][:, 0]
    assert np.abs(y - agv.linear_prediction(PS, which, tr.t)).max() < tol
    # symmetric model: left = right to rounding (the contact solver mixes the two wheels' rows)
    np.testing.assert_allclose(tr["motor_speed"][:, 0], tr["motor_speed"][:, 1], atol=1e-12)


def test_sampled_loop_matches_discrete_prediction_at_the_samples():
    # at Ts = 50 ms the integration error averages out; 1e-3 of the step (measured ~1e-4)
    _, tr = agv.run_loop(PS, controller="2", sampled=True, method="backward_diff", reference=agv.StepReference(1.0),
                         duration=1.0, friction=False, record_every=50)
    P = ref.motor_plant(Jt=D["J_straight"], Ra=D["Ra"], La=D["La"], Kw=PS.si("Kw"), Km=PS.si("Km"))
    tk, yk = ref.closed_loop_step(ref.sampled_loop(P, ref.controller(2), 0.05, method="backward_diff"), t_end=1.0)
    ym = np.interp(tk, tr.t, tr["motor_speed"][:, 0])
    assert np.abs(ym - yk).max() < 1e-3


def test_runs_are_deterministic():
    a = agv.run_loop(PS, controller="2", reference=agv.StepReference(20.0), duration=0.2)[1]
    b = agv.run_loop(PS, controller="2", reference=agv.StepReference(20.0), duration=0.2)[1]
    np.testing.assert_array_equal(a["motor_speed"], b["motor_speed"])
    np.testing.assert_array_equal(a["body"], b["body"])


def test_torque_split_closes_and_matches_contact_forces():
    _, tr = agv.run_loop(PS, controller="2", reference=agv.StepReference(75.0), duration=0.3, split=True)
    sp = tr["split"]
    np.testing.assert_allclose(sp[:, 0], sp[:, 1] + sp[:, 2] + sp[:, 3], atol=1e-12)   # by construction
    # independent: the contact rows' generalized force at the wheel (1e-4 N m: wheel/chassis coupling
    # through the wheel's own 1e-4 kg m^2 spin inertia when the chassis pitches)
    np.testing.assert_allclose(sp[:, 3], sp[:, 4], atol=1e-4)
    moving = np.abs(tr["motor_speed"]) > 5
    f69 = ref.friction_torque(tr["motor_speed"], viscous=np.array([0.0029, 0.0032]), coulomb=0.207)
    np.testing.assert_allclose(sp[:, 1][moving], f69[moving], atol=1e-6)    # eq 6.9 at the motor shaft


def _ns(**kw):
    base = dict(controller="2", sampled=False, method=None, delay=None, scenario="step", amplitude=None,
                duration="0.05", no_friction=False, trolley=False, set=None, json=True, plots=None, video=None)
    base.update(kw)
    return argparse.Namespace(**base)


def test_cli_run_returns_the_contract():
    out = agv.run(_ns())
    assert {"system", "params", "metrics", "units"} <= set(out)
    assert out["system"] == "agv" and out["params"]["n"] == 25
    assert set(out["metrics"]) <= set(out["units"])


@pytest.mark.parametrize("bad", [dict(controller="3"), dict(scenario="fly"), dict(method="rk9"), dict(delay="2"),
                                 dict(sampled=True, controller="centralized"), dict(set=["nope=1"]),
                                 dict(set=["M=-1"]), dict(duration="-1"), dict(amplitude="nan"),
                                 dict(scenario="ramp", amplitude="2.0"),    # options that would be ignored
                                 dict(method="tustin"), dict(delay="1")])
def test_cli_bad_values_raise_parameter_error(bad):
    with pytest.raises(ParameterError):
        agv.run(_ns(**bad))


def test_home_keyframe_rests_on_the_floor():
    # after 0.3 s of settling the axle is at the wheel radius minus the contact penetration (< 1 mm)
    model, data = agv.build_model(PS)
    assert data.qpos[2] == pytest.approx(0.1, abs=1e-3)
    assert np.abs(data.qvel).max() == 0.0                          # build_model zeroes the velocities


@pytest.mark.parametrize("trolley", [False, True])
def test_variants_random_voltages_no_warnings(trolley):
    model, data = agv.build_model(PS, trolley=trolley, friction=True)
    rng = np.random.default_rng(11)
    for k in range(4000):
        if k % 200 == 0:
            data.ctrl[:] = rng.uniform(-2.0, 2.0, 2)
        mujoco.mj_step(model, data)
    assert all(w.number == 0 for w in data.warning)
    assert np.all(np.isfinite(data.qpos))


def test_cli_unstable_run_exits_3_with_mujocos_own_words(capfd):
    """A run MuJoCo flags (here a huge gain makes CTRL non-finite) exits 3 with one mjarm line that
    carries MuJoCo's warning text; MuJoCo's own stderr line is not printed beside it."""
    from mjarm.cli import main
    assert main(["run", "agv", "--set", "Kcw=1e9"]) == 3
    err = capfd.readouterr().err
    assert "mjWARN_BADCTRL" in err and "(MuJoCo: Nan, Inf or huge value in CTRL" in err
    assert not any(line.startswith("WARNING:") for line in err.splitlines())


@pytest.mark.parametrize("which, method, delay", [(1, "tustin", 0), (2, "tustin", 0), (2, "zoh", 1),
                                                  (2, "matched", 0)])
def test_speed_loop_sample_is_the_cascade_of_its_sections(which, method, delay):
    """SpeedLoop.update on a random error sequence equals scipy's lfilter run section by section on the
    same discretized sections (python-control's C(z), an implementation that shares nothing with the
    in-place recursion), for both motors, with the one-sample delay shifting the output (rtol 1e-12)."""
    from scipy.signal import lfilter
    Ts = 0.05
    loop = agv.SpeedLoop(which, period=Ts, method=method, delay=delay)
    loop.reset_filter()
    rng = np.random.default_rng(7)
    e = rng.normal(0.0, 5.0, (400, 2))
    got = np.array([loop.update(el, er) for el, er in e])
    want = e.copy()
    for sec in agv.ref.controller_sections(which):
        cz = agv.ref.discretize(sec, Ts, method)
        num = np.atleast_1d(np.asarray(cz.num[0][0], float))
        den = np.atleast_1d(np.asarray(cz.den[0][0], float))
        num = np.concatenate([np.zeros(len(den) - len(num)), num])     # C(z) in powers of z: align
        want = lfilter(num, den, want, axis=0)
    if delay:
        want = np.vstack([np.zeros((1, 2)), want[:-1]])
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.max(np.abs(want)))


def test_speed_loop_step_allocates_no_containers():
    """The continuous loop runs every 0.1 ms physics step: its sections' state is updated in place.
    Traced over windows of 1000 calls after a warm-up, the best of three: nothing left behind beyond
    64 B and a peak below 1 kB (the float temporaries of the arithmetic; the list-based version
    allocated two lists per section per step)."""
    from _alloc import best_traced_window
    model, data = agv.build_model()
    loop = agv.SpeedLoop(2, period=model.opt.timestep, reference=agv.StepReference(1.0))
    loop.reset(model, data)
    for _ in range(200):
        loop(model, data)
    left, peak, windows = best_traced_window(lambda: loop(model, data))
    assert left < 64 and peak < 1000, windows
