"""Bad input to the Python API (not only the CLI) gets a ParameterError naming the parameter, and a
simulation that turns non-finite stops with NonFiniteStateError: the cases an audit of the public
functions found silent (a wrong answer returned as if fine) or failing with a raw numpy error."""
import math
import re

import numpy as np
import pytest

from mjarm.errors import NonFiniteStateError, ParameterError
from mjarm.moves import threshold_search
from mjarm.systems import flexible as fx
from mjarm.systems import pickplace as pp
from mjarm.systems import pogo
from mjarm.systems import rectangular as R


def _named(name: str) -> str:
    """The match of a ParameterError whose parameter part (before '=') names ``name`` (a plain name, or a
    regex when it holds a backslash), not any message that mentions the word elsewhere."""
    pat = name if "\\" in name else re.escape(name)
    return rf"parameter [^=]*(?<!\w){pat}(?!\w)[^=]*="



@pytest.mark.parametrize("duration, name", [(-1.0, "duration"), (float("nan"), "duration"), (0.0, "duration"),
                                            (math.inf, "duration")])
def test_simulate_refuses_a_duration_that_is_not_at_least_one_step(duration, name):
    with pytest.raises(ParameterError, match=f"invalid parameter {name}="):
        pogo.run_recovery(pogo.AS_RUN, a0_deg=2.0, duration=duration)


@pytest.mark.parametrize("every", [0, -5, 2.5])
def test_simulate_refuses_a_record_interval_that_is_not_a_positive_count(every):
    with pytest.raises(ParameterError, match="record_every"):
        R.run(R.AS_RUN, duration=0.001, record_every=every)


def test_a_nan_valve_current_stops_the_run_instead_of_becoming_plus_15_mA():
    """The valve clamp max(-15, min(15, nan)) is +15 mA: a NaN command used to run on at full current."""
    with pytest.raises(ParameterError, match="kv"):               # a NaN gain is refused up front
        fx.run_physical(0.0, controller="thesis", kv=float("nan"), duration=0.2)
    model = fx.physical_model(0.0)
    import mujoco
    data = mujoco.MjData(model)
    drive = fx.HydraulicServoDrive(model, params=fx.hydraulic_params(), saturate=True)
    drive.reset(data, 0.0)
    with pytest.raises(NonFiniteStateError, match="valve current"):
        drive.apply(data, float("nan"))


@pytest.mark.parametrize("controller, kw", [("shaped", {"kv": 100.0}), ("shaped", {"input": "planned"}),
                                            ("thesis", {"move_time": 1.0}), ("thesis", {"shaping": False}),
                                            ("thesis", {"input": "xyz"})])
def test_run_physical_refuses_the_other_controllers_keywords(controller, kw):
    """kv, kp, input are the thesis controller's; move_time, shaping the shaped servo's: given to the
    other one they used to be ignored (kv=100 with the shaped servo gave a bit-identical run)."""
    with pytest.raises(ParameterError, match=next(iter(kw))):
        fx.run_physical(0.0, controller=controller, duration=0.05, **kw)


def test_balance_batch_does_not_report_a_diverged_run_as_recovered():
    """With skip_checks MuJoCo resets a diverged rollout to the upright qpos0, which used to read as a
    recovery; a NaN start used to return recovered=True."""
    with pytest.raises(ParameterError, match="a0_rad"):
        pogo.balance_batch(pogo.AS_RUN, [float("nan")], 0.0)
    with pytest.raises(NonFiniteStateError, match="simulation 1"):
        pogo.balance_batch(pogo.AS_RUN, [0.1, 0.1], 0.0, impulse=[0.0, 1e9], duration=0.5)
    ok = pogo.balance_batch(pogo.AS_RUN, np.radians([2.0]), 0.0, duration=1.0)
    assert ok["recovered"].tolist() == [True]


@pytest.mark.parametrize("kw, name", [({"controller": "mct", "law": "textbook"}, "--law"),
                                      ({"controller": "adaptive", "law": "textbook"}, "--law"),
                                      ({"controller": "ct", "gear": 50.0}, "gear"),
                                      ({"controller": "ct", "rotor_model": True}, "rotor_model"),
                                      ({"controller": "ct", "cycles": -1}, "cycles")])
def test_pickplace_run_refuses_what_it_would_ignore_or_mislabel(kw, name):
    """mct/adaptive with law='textbook' ran the printed law under the textbook label; the motor drive's
    gear and rotor model were dropped with the torque drive."""
    with pytest.raises(ParameterError, match=_named(name)):
        pp.run(**kw)


def test_threshold_search_refuses_a_lower_end_that_already_fails():
    with pytest.raises(ParameterError, match="lower end"):
        threshold_search(lambda x: x > 0.3, lambda x: x, lo=0.5, hi=2.0, tol=0.01)
    res = threshold_search(lambda x: x > 0.7, lambda x: x, lo=0.5, hi=2.0, tol=0.01)
    assert res["lo"] < 0.7 <= res["hi"] and res["hi"] - res["lo"] <= 0.01


@pytest.mark.parametrize("kw, name", [({"engine": "xyz"}, "engine"), ({"probes": 0}, "probes"),
                                      ({"tol": -1.0}, "tol"), ({"tol": float("nan")}, "tol"),
                                      ({"lo": 3.0, "hi": 2.0}, "lo")])
def test_critical_load_refuses_a_search_it_cannot_do(kw, name):
    """probes=0 and tol<0 used to hang, engine='xyz' ran the reference, lo > hi returned 2.5."""
    with pytest.raises(ParameterError, match=f"invalid parameter {name}="):
        R.critical_load(R.AS_RUN, **kw)


def test_revolute_gravity_hypotheses_need_gravity():
    from mjarm.systems import revolute as V
    with pytest.raises(ParameterError, match="gravity_torque"):
        V.run(V.PUBLISHED, gravity_torque="start", duration=0.01)
    with pytest.raises(ParameterError, match="duration"):
        V.critical_load(V.PUBLISHED, duration=0.0)      # 0 used to mean "the default" silently


def test_rectangular_pickup_and_disturbance_are_not_combined_silently():
    with pytest.raises(ParameterError, match="disturbance"):
        R.run(R.AS_RUN, duration=0.01, pickup={"load": 0.1}, disturbance={"t0": 0.005})


@pytest.mark.parametrize("kw, name", [({"reference": None}, "reference"), ({"method": "abc"}, "method"),
                                      ({"delay": 0.5}, "delay"), ({"controller": "centralized", "sampled": True},
                                                                  "sampled")])
def test_agv_run_loop_refuses_what_it_would_truncate_or_ignore(kw, name):
    from mjarm.systems import agv
    args = {"reference": agv.StepReference(1.0), "duration": 0.01, **kw}
    with pytest.raises(ParameterError, match=_named(name)):
        agv.run_loop(agv.PUBLISHED, **args)
    with pytest.raises(ParameterError, match="which"):
        agv.SpeedLoop(3, period=0.05)                   # used to build controller 2


def test_sweep_api_refuses_a_factor_the_runs_never_read(tmp_path):
    from mjarm import sweep
    design = sweep.Design("grid", (sweep.Factor("DELT", 1e-5, 5e-5, 2),))
    with pytest.raises(ParameterError, match="DELT is not read"):
        sweep.run_sweep("rectangular", design, out_dir=tmp_path / "s", metrics=["move_time_s"], progress=False,
                        plots=False)


def test_pogo_feasibility_and_sampling_refuse_what_would_hang_or_change_the_law():
    with pytest.raises(ParameterError, match="accuracy_deg"):
        pogo.feasibility_map(pogo.AS_RUN, accuracy_deg=0.0, kappas=[8.0], mws=[0.25])   # used to hang
    with pytest.raises(ParameterError, match="volts"):
        pogo.feasibility_map(pogo.AS_RUN, volts=float("nan"), kappas=[8.0], mws=[0.25])  # used to give 0°
    with pytest.raises(ParameterError, match="kappas"):
        pogo.feasibility_map(pogo.AS_RUN, kappas=[-5.0], mws=[0.25])
    with pytest.raises(ParameterError, match="timestep"):
        pogo.run_recovery(pogo.AS_RUN, a0_deg=2.0, duration=0.1, timestep=3e-4)   # not a divisor of Ts


def test_flexible_model_and_reference_refuse_silent_substitutes():
    from mjarm.reference import flexible_erls as erls
    with pytest.raises(ParameterError, match="n_segments"):
        fx.physical_model(0.0, n_segments=2.7)
    with pytest.raises(ParameterError, match="zeta_struct"):
        fx.physical_model(0.0, zeta_struct=-1.0)
    with pytest.raises(ParameterError, match="from_file"):
        fx.physical_model(0.0, n_segments=4, from_file=True)
    with pytest.raises(ValueError, match="method='abc'"):         # the reference imports nothing of mjarm
        erls.simulate_thesis(erls.ErlsModel(0.0), method="abc")   # used to run Euler
    with pytest.raises(ValueError, match="input='xyz'"):
        erls.simulate_thesis(erls.ErlsModel(0.0), input="xyz")    # used to run the planned ramp


def test_pogo_reference_refuses_a_nan_voltage_instead_of_hanging():
    from mjarm.reference import pogo as pref
    c = pogo.constants(pogo.AS_RUN)
    with pytest.raises(ValueError, match="volts=nan"):
        pref.integrate(c, [0.1, 0, 0, 0, 0], np.linspace(0, 0.1, 5), volts=float("nan"))


def test_a_boolean_is_a_value_only_for_a_flag():
    with pytest.raises(ParameterError, match="Kt=True"):
        R.AS_RUN.replace(Kt=True)                    # used to be taken as 1.0 oz·in/A
    assert R.AS_RUN.replace(gravity_load_in_TL3=True).v("gravity_load_in_TL3") == 1.0


def test_the_reference_replays_check_their_inputs_like_the_mujoco_runs():
    from mjarm.systems import revolute as V
    with pytest.raises(ParameterError, match="load"):
        R.reference_run(R.AS_RUN, load=-1.0)
    with pytest.raises(ParameterError, match="velocity"):
        R.reference_run(R.AS_RUN, velocity="xyz", duration=0.001)     # used to use the measured velocity
    with pytest.raises(ParameterError, match="duration"):
        V.reference_run(V.PUBLISHED, duration=float("nan"))


@pytest.mark.parametrize("make, name", [
    (lambda S: S.Design("grid", (S.Factor("Kt", 14.0, 15.0, -3),)), "levels"),
    (lambda S: S.Design("grid", (S.Factor("Kt", 14.0, 15.0, 2),), n=50, seed=3), "design"),   # used to be ignored
    (lambda S: S.Design("monte_carlo", (S.Factor("Kt", 14.0, 15.0),), n=-2), "n"),
    (lambda S: S.Design("monte_carlo", (S.Factor("Kt", 15.0, 14.0),), n=2), "factor Kt"),
    (lambda S: S.Design("cases", (S.Factor("Kt", 0.0, 0.0),), cases=((14.4, 0.9),)), "case"),
])
def test_a_sweep_design_is_checked_when_made(make, name):
    from mjarm import sweep
    with pytest.raises(ParameterError, match=_named(name)):
        make(sweep)


def test_balance_batch_refuses_a_timestep_that_does_not_divide_ts():
    """It used to run a 9.9 ms sample period at timestep 3e-4 (Ts = 10 ms) and report recovered."""
    with pytest.raises(ParameterError, match="timestep"):
        pogo.balance_batch(pogo.AS_RUN, np.radians([2.0]), 0.0, duration=0.2, timestep=3e-4)


# ---------------------------------------------------------------------------------------------
# Session 8: the findings stop 15 left alone
# ---------------------------------------------------------------------------------------------
def test_drives_refuse_unknown_actuators_and_non_positive_constants():
    """An unknown actuator name is a ParameterError listing the model's actuators (was a KeyError); a
    voltage scale of 0 made the reported current infinite; a zero resistance a NaN feed-forward gain."""
    from mjarm.actuators import DCMotorDrive, TorqueCommandMotorDrive
    from mjarm.controllers.curve_following import JointEncoders
    model = R.build(R.AS_RUN).model
    with pytest.raises(ParameterError, match=r"actuator names.*x_motor"):
        DCMotorDrive(model, ["nope"])
    with pytest.raises(ParameterError, match=r"actuator names.*x_motor"):
        JointEncoders(model, ["x_motor", "nope"])
    for scale in (0.0, -1.0, float("nan")):
        with pytest.raises(ParameterError, match="voltage_scale"):
            DCMotorDrive(model, R.ACTUATORS, scale)
    good = dict(kt=1.0, ke=1.0, resistance=1.0, inductance=1e-3, bm=0.0, vsat=10.0)
    for name in ("kt", "ke", "resistance", "inductance", "vsat"):
        with pytest.raises(ParameterError, match=_named(name)):
            TorqueCommandMotorDrive(model, R.ACTUATORS, **{**good, name: 0.0})
    with pytest.raises(ParameterError, match="bm"):
        TorqueCommandMotorDrive(model, R.ACTUATORS, **{**good, "bm": -1.0})


def test_the_suite_refuses_a_bad_action_with_the_spec_shape():
    """A NaN / wrong-length / non-numeric action used to surface as dm_control's PhysicsError or a
    numpy broadcast error; an action beyond a bounded spec is not an error (the amplifier saturates)."""
    from mjarm import suite
    env = suite.load("pogo", suite.TASKS_BY_DOMAIN["pogo"][0])
    env.reset()
    for bad in (np.array([np.nan]), np.zeros(2), "abc", "1.5", np.array([np.inf]), np.array([1j]), True):
        with pytest.raises(ParameterError, match=r"action=.*1 finite number"):
            env.step(bad)
    env.reset()
    ts = env.step(np.array([1e6]))          # saturates at the spec's bound, as the hardware does
    assert np.all(np.isfinite(ts.observation["current"]))
    env.step(0.0)                            # a number or a (1,) array for a one-input domain
    arm = suite.load("rectangular", suite.TASKS_BY_DOMAIN["rectangular"][0])
    arm.reset()
    for bad in (0.0, np.zeros(2), np.zeros((1, 3)), ["1", "2", "3"], [0.0, np.nan, 0.0]):
        with pytest.raises(ParameterError, match=r"action=.*3 finite numbers"):
            arm.step(bad)
    arm.step([0.0, 1.0, -1.0])               # a list of three numbers is an action


@pytest.mark.parametrize("kw, name", [({"omega": 0.0, "zeta": 0.1}, "omega"), ({"omega": 10.0, "zeta": 1.0}, "zeta"),
                                      ({"omega": float("nan"), "zeta": 0.0}, "omega"),
                                      ({"omega": 10.0, "zeta": -0.1}, "zeta")])
def test_zv_shaper_refuses_a_zero_frequency_and_an_overdamped_mode(kw, name):
    with pytest.raises(ParameterError, match=_named(name)):
        fx.zv_shaper(**kw)


@pytest.mark.parametrize("kw, name", [({"margin": -1.0}, "margin"), ({"margin": 0.0}, "margin"),
                                      ({"candidates": 0}, "candidates"), ({"q0": (0.0, float("nan"), 0.0)}, "q0"),
                                      ({"q0": (0.0, 0.0)}, "q0"), ({"load": -0.1}, "load")])
def test_choose_delay3_refuses_a_margin_or_start_pose_it_cannot_use(kw, name):
    """A margin ≤ 0 gave d_min ≤ 0, a delay that cannot remove the reverse motion, reported feasible."""
    from mjarm.systems import revolute as V
    with pytest.raises(ParameterError, match=_named(name)):
        V.choose_delay3(V.PUBLISHED, refine=False, **kw)


def test_references_refuse_a_negative_duration_load_or_gain():
    """batch_rk4 / batch_swing with duration -1 returned the start angle as if a run had happened; the
    ERLS model took a negative payload; simulate_thesis(kv=nan) failed with 'math domain error'."""
    from mjarm.reference import flexible_erls as erls
    from mjarm.reference import pogo as ref
    kw = dict(Ipa=1.0, mpgl=1.0, Imc=1.0, kt=1.0, R=1.0, L=1.0, volts=1.0)
    for fn in (ref.batch_rk4, ref.batch_swing):
        with pytest.raises(ValueError, match="duration=-1"):
            fn([0.1], duration=-1.0, **kw)
        with pytest.raises(ValueError, match="a1_0"):
            fn([float("nan")], duration=0.01, **kw)
    with pytest.raises(ValueError, match="load_kg=-1"):
        erls.ErlsModel(-1.0)
    with pytest.raises(ValueError, match="zeta"):
        erls.ErlsModel(0.0, zeta=-0.1)
    with pytest.raises(ValueError, match="kv=nan"):
        fx.thesis_run(0.0, float("nan"), 16.0)
    with pytest.raises(ValueError, match="saturation_mA"):
        fx.thesis_run(0.0, 8.0, 16.0, saturation=0.0)


def test_a_cases_design_refuses_the_fields_it_would_ignore():
    from mjarm.sweep import Design, Factor
    f = (Factor("Kt", 0.0, 0.0),)
    for kw in ({"n": 3}, {"seed": 1}):
        with pytest.raises(ParameterError, match="design='cases'"):
            Design("cases", f, cases=((1.0,),), **kw)
    with pytest.raises(ParameterError, match="cases=0"):
        Design("cases", f, cases=())
    with pytest.raises(ParameterError, match="design='cases'"):
        Design("cases", (Factor("Kt", 0.0, 1.0, n=3),), cases=((1.0,),))


def test_pickplace_metrics_of_a_run_shorter_than_a_second():
    """The peak torque after 1 s is NaN for a run that ends before 1 s (was numpy's zero-size error)."""
    rn = pp.run("pd", cycles=0.1)
    m = pp.metrics(rn)
    assert rn.t[-1] < 1.0 and all(math.isnan(x) for x in m["peak_torque_after_1s_Nm"])
    assert all(x > 0 for x in m["peak_torque_Nm"])


def test_pogo_voltage_parameters_share_the_runs_bound():
    """--set V_feas=80 used to be accepted (parameter bound 100 V) although a run or map takes ≤ VOLTS_MAX."""
    for name in ("Vmax", "Vm", "V_feas"):
        with pytest.raises(ParameterError, match=_named(name)):
            pogo.AS_RUN.replace(**{name: pogo.VOLTS_MAX + 1.0})
        assert pogo.AS_RUN.replace(**{name: pogo.VOLTS_MAX}).v(name) == pogo.VOLTS_MAX


def test_the_batch_searches_and_moves_refuse_what_would_hang_or_return_nothing():
    """tol = 0 never ended a batched k-section; duration -1 returned move time 0 and overshoot -inf (the
    review of session 8); a batched voltage scale of 0 made the current infinite."""
    from mjarm.batch import RectangularBatch, ksection_search, predicted_threshold_search

    def probe(ids, x):
        return np.asarray(x) > 0.5, {}
    for kw, name in (({"tol": 0.0}, "tol"), ({"lo": 1.0}, "lo"), ({"probes": 0}, "probes"),
                     ({"hi": float("nan")}, "hi")):
        args = {"lo": 0.0, "hi": 1.0, "tol": 0.01, "probes": 1, **kw}
        with pytest.raises(ParameterError, match=_named(name)):
            ksection_search(probe, 2, **args)
        with pytest.raises(ParameterError, match=_named(name)):
            predicted_threshold_search(probe, 2, np.ones((2, 1)), **args)
    res = ksection_search(probe, 2, lo=0.0, hi=1.0, tol=0.01)
    assert np.all(np.abs(res["hi"] - 0.5) <= 0.01) and np.all(res["lo"] <= 0.5)
    rb = RectangularBatch([R.AS_RUN])
    for d in (-1.0, 0.0, float("nan")):
        with pytest.raises(ParameterError, match="duration"):
            rb.run_moves(duration=d)
        with pytest.raises(ParameterError, match="duration"):
            rb.critical_load(duration=d)
    with pytest.raises(ParameterError, match="tol"):
        rb.critical_load(tol=0.0)
    from mjarm.batch import BatchDCMotorDrive
    with pytest.raises(ParameterError, match="voltage_scale"):
        BatchDCMotorDrive(R.build(R.AS_RUN).model, R.ACTUATORS, 0.0, nsim=2)


def test_render_run_refuses_a_negative_exaggeration():
    """exaggerate=-1 silently mirrored the bending through the API (the CLI refused it)."""
    with pytest.raises(ParameterError, match="exaggerate"):
        fx.render_run(0.0, None, "/tmp/never.mp4", exaggerate=-1.0)


def test_a_boolean_is_not_a_number_anywhere():
    """check_finite_number refuses True / np.True_ (it used to return 1.0, and each caller wrote its own
    bool test); only a flag takes one."""
    from mjarm.errors import check_finite_number
    for b in (True, False, np.True_):
        with pytest.raises(ParameterError, match="not a boolean"):
            check_finite_number("x", b)
    assert check_finite_number("x", True, allow_bool=True) == 1.0
    assert check_finite_number("x", "2.5") == 2.5                  # the CLI's numbers arrive as strings
    with pytest.raises(ParameterError, match="parameter duration="):
        R.run(R.AS_RUN, duration=True)
    with pytest.raises(ParameterError, match="parameter load="):
        R.run(R.AS_RUN, load=True)
