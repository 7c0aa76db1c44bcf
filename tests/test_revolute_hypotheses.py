"""Revolute arm: the physics behind the open-mismatch findings (errata E000-V03, V05, V06, V09).

Tolerances and why:
* closed-form deceleration limits (``deceleration_limit_load``) against hand values to 1e-3 oz·s²/in
  (the hand values are the same algebra rounded to 4 digits);
* JOINT2's simulated overshoot onset within ±5 % of its closed-form limit: the closed form neglects the
  coupling, the centripetal terms, Bm and the back-emf (each < 3 % of the stall torque near the end of
  the move) — checked by MuJoCo runs at 0.95× and 1.05× the limit against the 1e-3 rad criterion;
* gravity delay "the same at every band" to ±3 ms (12 samples of 0.25 ms): the curve-following tail
  is the same curve with and without gravity, the band times differ only by sampling;
* the printed FLAG test: bit-identical trajectories for positive steps (the test cannot differ there),
  1 % of the stroke where it changes Km (moves with negative steps; the acceptance band of the
  MuJoCo-vs-reference comparison);
* E000-V05 rows 2, 8, 9, 10 (the replay's hypothesis options): see the section's header below.
"""
import numpy as np
import pytest

from mjarm.reference import revolute_dsl as RD
from mjarm.systems import revolute as R

P = R.PUBLISHED


def test_curve_deceleration_is_the_derivative_of_the_commanded_curve():
    """Ẋ = sqrt(2·KM·VSAT)·K1·sqrt(E): along Ė = −Ẋ, dẊ/dt = −K1²·KM·VSAT (22.815 rad/s² for KM = 0.4225)."""
    km, vsat, k1 = 0.4225, 150.0, 0.6
    a = np.sqrt(2 * km * vsat) * k1
    e = np.linspace(0.05, 1.0, 50)
    xdot = a * np.sqrt(e)
    dxdt = a / (2 * np.sqrt(e)) * (-xdot)                 # dẊ/dE · dE/dt
    assert np.allclose(dxdt, -RD.curve_deceleration(km, vsat, k1), rtol=1e-12)
    assert RD.curve_deceleration(km, vsat, k1) == pytest.approx(22.815, abs=1e-3)


def test_closed_form_limits_against_hand_values():
    """E000-V06/V09: stall torque 2373.6 oz·in; JOINT2 at the end pose (1, 1) needs D22 + Jm = 2373.6/22.815,
    i.e. 100·(0.227 + 2(1 + cos 1)·m3') = 104.07 → m3' = 0.2639, L = 0.2229 (the listing's SIN: 0.1798);
    move #2's JOINT3 at θ = 0 with gravity: (2373.6 − 3864·m3')/(100·m3' + 0.033) = 216 → L = 0.0519."""
    c0, cg = R.reference_constants(P), R.reference_constants(P, gravity=True)
    assert RD.deceleration_limit_load(1, (1, 1, 1), c0, direction=1.0) == pytest.approx(0.2229, abs=1e-3)
    assert RD.deceleration_limit_load(1, (1, 1, 1), c0, direction=1.0, trig="sin") == pytest.approx(0.1798, abs=1e-3)
    assert RD.deceleration_limit_load(2, (0, 0, 0), cg, direction=-1.0) == pytest.approx(0.0519, abs=1e-3)
    # the capacity equals the demand at the limit
    lim = RD.deceleration_limit_load(1, (1, 1, 1), c0, direction=1.0)
    cap = RD.deceleration_capacity(1, (1, 1, 1), c0, direction=1.0, load=lim)
    assert cap == pytest.approx(RD.curve_deceleration(0.4225), rel=1e-9)


def test_joint2_overshoot_onset_is_its_end_pose_deceleration_limit():
    """E000-V06: JOINT2 overshoots (> 1e-3 rad) once its stall torque can no longer give the curve's
    deceleration at the final pose; the text's cos θ3 puts that at 0.223 (the thesis: 'at 0.2'), the
    printed SIN(CR3) at 0.180 — the thesis' 0.2 lies between."""
    lim = RD.deceleration_limit_load(1, (1, 1, 1), R.reference_constants(P), direction=1.0)
    below = R.metrics(R.run(P, load=0.95 * lim, duration=0.7))["overshoot"][1]
    above = R.metrics(R.run(P, load=1.05 * lim, duration=0.7))["overshoot"][1]
    assert below < R.OVERSHOOT_CRITERION_RAD < above
    lim_sin = RD.deceleration_limit_load(1, (1, 1, 1), R.reference_constants(P), direction=1.0, trig="sin")
    assert lim_sin < 0.2 < lim


def test_move2_joint3_would_overshoot_alone_and_is_held_by_joint2s_reaction():
    """E000-V09: in move #2 (+1, −1, −1) with gravity, JOINT3's own stall torque cannot give its curve's
    216 rad/s² deceleration above L = 0.052-0.060 (the thesis' JOINT3 overshoots between 0.055 and 0.065);
    in the mechanical model it does not overshoot at 0.065 because JOINT2, accelerating downward, pushes
    it back through −D32·θ̈2: over JOINT3's deceleration that torque exceeds JOINT3's torque deficit."""
    load, tg = 0.065, [1.0, -1.0, -1.0]
    cg = R.reference_constants(P, load=load, gravity=True)
    assert RD.deceleration_limit_load(2, (0, 0, 0), R.reference_constants(P, gravity=True), direction=-1.0) < 0.055
    mv = R.run(P, load=load, gravity=True, targets=tg, duration=0.6, record_every=1)
    assert R.metrics(mv)["overshoot"][2] < 1e-4
    c = RD.coefficients(mv.cr, cg)
    acc = np.gradient(mv.crdot, mv.t, axis=0)
    sel = (mv.t > 0.045) & (mv.t < 0.100)                  # JOINT3 on its deceleration curve
    assert np.all(mv.crdot[sel, 2] < 0) and np.mean(acc[sel, 2]) > 0.5 * RD.curve_deceleration(4.0)
    need = RD.curve_deceleration(4.0)
    stall = P.v("Kt") * P.v("Vsat") / P.v("R")
    deficit = need * (c["D33"][sel] + P.v("Jm")) - (stall - c["G3"][sel])   # > 0: JOINT3 alone falls short
    reaction = -c["D32"][sel] * acc[sel, 1]
    assert np.mean(deficit) > 0
    assert np.mean(reaction) > 2 * np.mean(deficit)


def test_gravity_adds_the_same_delay_at_every_band():
    """E000-V05: gravity delays JOINT2 in its full-acceleration phase; the curve it then follows is the same,
    so every band reading (2 % ... 1e-4 rad) gives the same +46 ms — none gives the thesis' +85 ms."""
    t0, tg = (R.band_times(R.reference_run(P, gravity=g, duration=0.8, velocity="measured", switch="cdot"))
              for g in (False, True))
    d = np.array([tg[b] - t0[b] for b in t0])
    assert np.ptp(d) <= 0.003
    assert 0.040 < d.mean() < 0.052
    assert d.max() < 0.085 * 0.75


def test_gravity_joint2_is_at_full_voltage_until_it_reaches_its_curve():
    """E000-V05: with gravity JOINT2's amplifier stays at +VSAT from the first step until JOINT2 reaches its
    curve (175 ms; 102 ms without gravity), so its motion up to there is the plant's response to 150 V
    whatever the SAMPLE section does; the curve after it is fixed by KM0, K1, VSAT.  Band: the switch
    within 2 ms of ĊR2 reaching Ẋ2 (a few samples of the sampled model reset)."""
    for gravity, window in ((True, (0.170, 0.180)), (False, (0.098, 0.106))):
        mv = R.run(P, gravity=gravity, duration=0.25, record_every=1)
        t, s = mv.t, mv.t > 0
        t_sat = t[s][np.argmax(mv.v[s, 1] < P.v("Vsat") - 1e-6)]
        t_curve = t[s][np.argmax(mv.crdot[s, 1] >= mv.xdot[s, 1])]
        assert window[0] < t_sat < window[1]
        assert abs(t_sat - t_curve) < 0.002


def test_printed_flag_test_is_identical_for_positive_steps_and_only_freezes_km_for_negative_ones():
    """E000-V03: the printed `V.LT.VSAT` is true at once for a negative move (V = −VSAT): that joint's Km is
    never adapted; for the unit steps of the published runs it is the |V| < VSAT test exactly."""
    a = R.reference_run(P, gravity=True, duration=0.45)
    b = R.reference_run(P, gravity=True, duration=0.45, flag="signed")
    assert np.array_equal(a.cr, b.cr) and np.array_equal(a.km, b.km)
    kw = dict(gravity=True, load=0.065, targets=[1.0, -1.0, -1.0], duration=0.45)
    a = R.reference_run(P, **kw)
    b = R.reference_run(P, flag="signed", **kw)
    assert b.km[-1, 1] == P.v("Km2") and b.km[-1, 2] == P.v("Km3")
    assert a.km[-1, 2] != pytest.approx(P.v("Km3"), rel=0.1)
    assert np.abs(a.cr - b.cr).max() < 0.01


def test_curve_from_adapted_km_breaks_the_gravity_free_move_time():
    """E000-V05: recomputing the curve from the adapted Km (not in the listings) would slow the gravity run —
    and the gravity-free run with it, to twice the thesis' 335 ms: rejected."""
    m = R.metrics(R.reference_run(P, duration=0.8, curve="adapted"))
    assert m["move_time_s"] > 0.335 * 1.5


# ---- E000-V05 rows 2, 8, 9, 10: the replay's hypothesis options (and MuJoCo where mechanical) -------------------
# Tolerances: "same move" comparisons to 1 ms (4 samples of the 0.25 ms record; the MuJoCo-vs-reference agreement
# of E000-V05 row 11 is 0.5 ms); closed-form torques and coefficients to 1e-9 relative (the same algebra, the SI
# conversion exact).

def _torque_g(p=P):
    """Closed-form G2, G3 at the start pose (all joints 0: links 2, 3 horizontal) [oz·in] (App. J)."""
    c = RD.coefficients(np.zeros(3), R.reference_constants(p, gravity=True))
    return float(c["G2"]), float(c["G3"])


def test_single_sin_options_change_only_the_named_coefficient_and_keep_the_printed_forms():
    """Row 2: d22="sin" (d23="sin") gives the listing's D22 (D23) and the text's everything else; trig alone still
    selects both (the as-run and published forms unchanged)."""
    q = np.random.default_rng(1).uniform(-1.5, 1.5, (20, 3))
    c0 = R.reference_constants(P, load=0.05)
    text, lst = RD.coefficients(q, c0, "cos"), RD.coefficients(q, c0, "sin")
    for opt, key in (("d22", "D22"), ("d23", "D23")):
        one = RD.coefficients(q, c0, "cos", **{opt: "sin"})
        for k in text:
            assert np.allclose(one[k], lst[k] if k == key else text[k], rtol=1e-12, atol=0)
    assert RD.Listing(trig="sin").d22_form == RD.Listing(trig="sin").d23_form == "sin"
    assert (RD.Listing(trig="cos", d22="sin").d22_form, RD.Listing(trig="cos", d22="sin").d23_form) == ("sin", "cos")
    with pytest.raises(ValueError):
        RD.Listing(d22="tan")


def test_sin_in_d22_alone_makes_the_mass_matrix_indefinite_and_move2_diverges_with_either_coupling():
    """Row 2: with SIN(CR3) in D22 = (m2+m3')d2² + 2m3'd2d3·sin θ3 + m3'd3² but cos θ3 in D23 = D32 = m3'd3² +
    m3'd2d3·cos θ3 (m3' = m3 + load), (D22+Jm)(D33+Jm) − D23·D32 turns negative near θ3 = −0.49 from load ≈ 0.051:
    the mass matrix is indefinite in move #2's elbow range (the text's form stays definite), so the replay diverges at
    0.055 whatever the coupling (the lagged form converges iff D23·D32 < J2·J3, the same condition) — not a
    property of the lagged coupling.  Bracket 0.045-0.055 for the bisection on the θ3 grid; 0.9×/1.1× either side."""
    lim = R.d22_sin_indefinite_load()
    assert 0.045 < lim < 0.055
    q = np.array([0.0, 0.0, -0.49])
    for load, sign in ((0.9 * lim, 1.0), (1.1 * lim, -1.0)):
        M = RD.mass_matrix(q, R.reference_constants(P, load=load), d22="sin")
        assert sign * (M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1]) > 0
        Mc = RD.mass_matrix(q, R.reference_constants(P, load=load))          # the text's form stays definite
        assert Mc[1, 1] * Mc[2, 2] - Mc[1, 2] * Mc[2, 1] > 0
    for coupling in ("previous", "simultaneous"):
        with pytest.raises(FloatingPointError):
            R.reference_run(P, gravity=True, load=0.055, targets=[1.0, -1.0, -1.0], duration=0.3, d22="sin",
                            coupling=coupling)


def test_mujoco_gravity_force_is_g2_g3_at_the_start_pose_and_the_flip_reverses_it():
    """Rows 8-9 on MuJoCo: the weights' generalized force at the start pose is −(0, G2, G3) (App. J: G2 = 1194.0,
    G3 = 158.4 oz·in: the links are horizontal, gravity opposes the positive moves of JOINT2 and JOINT3); the
    frozen hypothesis applies exactly that, the flip makes JOINT2's (JOINT3's) +G2 (+G3): gravity then helps it."""
    import mujoco
    from mjarm import units as U
    g2, g3 = _torque_g()
    assert g2 == pytest.approx(1194.0, abs=0.05) and g3 == pytest.approx(158.4, abs=0.05)
    arm = R.build(P, gravity=True)
    d = mujoco.MjData(arm.model)
    mujoco.mj_resetDataKeyframe(arm.model, d, arm.model.key("home").id)
    f = R.gravity_force(arm.model, d, P.si("g")) / U.OZIN_NM
    assert np.allclose(f, [0.0, -g2, -g3], rtol=1e-9, atol=1e-9)
    mujoco.mj_forward(arm.model, d)
    assert np.allclose(-d.qfrc_bias / U.OZIN_NM, f, rtol=1e-9, atol=1e-9)
    for sign, expect in (((1.0, -1.0, 1.0), [0.0, g2, -g3]), ((1.0, 1.0, -1.0), [0.0, -g2, g3])):
        d.qfrc_applied[:] = 0.0
        R._gravity_hypothesis(arm, d, P, "pose", sign)
        mujoco.mj_forward(arm.model, d)
        assert np.allclose((d.qfrc_applied - d.qfrc_bias) / U.OZIN_NM, expect, rtol=1e-9, atol=1e-9)


def test_g2_flipped_shortens_the_move_below_the_gravity_free_one():
    """Row 9: G2 > 0 at the start pose opposes JOINT2's +1 rad move; flipped, it helps JOINT2 through its
    full-acceleration phase, so JOINT2's reverse motion ends sooner and the move is shorter than even without
    gravity (both engines; MuJoCo and replay within 1 ms with the same SAMPLE reconstruction)."""
    kw = dict(velocity="measured", switch="cdot")
    m0 = R.metrics(R.reference_run(P, duration=0.45, **kw))
    mg = R.metrics(R.reference_run(P, gravity=True, duration=0.45, **kw))
    mf = R.metrics(R.reference_run(P, gravity=True, duration=0.45, g2_sign=-1.0, **kw))
    mj = R.metrics(R.run(P, gravity=True, duration=0.45, gravity_sign=(1.0, -1.0, 1.0)))
    assert _torque_g()[0] > 0
    assert mf["move_time_s"] < m0["move_time_s"] < mg["move_time_s"]
    assert mf["joint2_reverse_s"] < m0["joint2_reverse_s"] < mg["joint2_reverse_s"]
    assert abs(mj["move_time_s"] - mf["move_time_s"]) <= 0.001


def test_g3_flipped_speeds_joint3_and_leaves_joint2s_move():
    """Row 9: G3 = 158 oz·in is 7 % of JOINT3's stall torque and reaches JOINT2 only through the coupling; flipped,
    JOINT3 (against gravity in the unit move) settles sooner, and JOINT2 — which sets the move time through its own
    full-voltage phase against G2 — stays within 1 ms (both engines)."""
    mg = R.metrics(R.reference_run(P, gravity=True, duration=0.45))
    mf = R.metrics(R.reference_run(P, gravity=True, duration=0.45, g3_sign=-1.0))
    mj = R.metrics(R.run(P, gravity=True, duration=0.45, gravity_sign=(1.0, 1.0, -1.0)))
    assert mf["settle_time_s"][2] < mg["settle_time_s"][2]
    assert abs(mf["move_time_s"] - mg["move_time_s"]) <= 0.001
    assert abs(mj["move_time_s"] - mg["move_time_s"]) <= 0.001


def test_gravity_frozen_at_the_start_pose_cannot_shorten_the_move_and_adds_little():
    """Row 8: G2 ∝ cos θ2 (and G3 ∝ cos(θ2+θ3)) fall as the arm rises, so the torque frozen at the start pose is the
    largest: the move cannot get shorter.  Through JOINT2's full-voltage phase (≤ 175 ms, where gravity's delay is
    made) θ2 stays below 0.3 rad (cos θ2 ≥ 0.95: the frozen G2 is at most 5 % too large there), so the extra delay
    is a small part of gravity's +46 ms (bound: 25 %); MuJoCo (constant qfrc_applied, no gravity field) agrees
    with the replay within 1 ms."""
    kw = dict(velocity="measured", switch="cdot")
    m0 = R.metrics(R.reference_run(P, duration=0.45, **kw))
    mv = R.reference_run(P, gravity=True, duration=0.45, record_every=1, **kw)
    mg = R.metrics(mv)
    mf = R.metrics(R.reference_run(P, gravity=True, duration=0.45, gravity_torque="start", **kw))
    mj = R.metrics(R.run(P, gravity=True, duration=0.45, gravity_torque="start"))
    assert np.cos(mv.cr[mv.t <= 0.175, 1]).min() >= 0.95
    extra, delay = mf["move_time_s"] - mg["move_time_s"], mg["move_time_s"] - m0["move_time_s"]
    assert 0.0 <= extra < 0.25 * delay
    assert abs(mj["move_time_s"] - mf["move_time_s"]) <= 0.001


def test_no_model_reset_before_the_switch_switches_early_and_then_drives_joint2_as_before():
    """Row 10: without the reset the model runs free on KM·VSAT and (KM from |CR − CR0|, blind to JOINT2's
    reverse motion) reaches its curve early (~52 ms with gravity): JOINT2 switches, and from then the model is
    reset every sample again, so the amplifier is back at +VSAT within one sample and JOINT2 reaches its curve
    when it did (175 ms): JOINT2 within 2e-3 rad of the reset run to 180 ms.  Without gravity nothing switches
    early (the model only switches a few ms later).  Either way the move after JOINT2's switch is its curve, fixed
    by KM0, K1, VSAT (INITIAL): move times within 2 ms (0.6 % of the move); MuJoCo (``run(model_reset=
    "after_switch")``) within 1 ms of the replay."""
    vs = P.v("Vsat")
    for gravity in (True, False):
        a = R.reference_run(P, gravity=gravity, duration=0.45, record_every=1)
        b = R.reference_run(P, gravity=gravity, duration=0.45, record_every=1, model_reset="after_switch")
        t = b.t
        s = t > 0
        below_b = t[s][b.v[s, 1] < vs - 1e-6]
        below_a = t[s][a.v[s, 1] < vs - 1e-6]
        if gravity:
            assert 0.03 < below_b[0] < 0.08 < below_a[0]                        # the early, model-side switch
            back = (t > below_b[0] + P.v("T")) & (t < below_a[0] - 0.002)
            assert np.all(b.v[back, 1] >= vs - 1e-6)                              # full voltage again until the curve
            early = t <= 0.18
            assert np.abs(a.cr[early, 1] - b.cr[early, 1]).max() < 2e-3
        else:
            assert 0.0 <= below_b[0] - below_a[0] < 0.010
        assert abs(R.metrics(a)["move_time_s"] - R.metrics(b)["move_time_s"]) <= 0.002
    # MuJoCo's curve follower without the reset (controller variant) against the replay with its reconstruction
    mj = R.metrics(R.run(P, gravity=True, duration=0.45, model_reset="after_switch"))
    rf = R.metrics(R.reference_run(P, gravity=True, duration=0.45, model_reset="after_switch", velocity="measured",
                                   switch="cdot"))
    assert abs(mj["move_time_s"] - rf["move_time_s"]) <= 0.001


def test_load_weight_in_g3_only_changes_g2_alone():
    """E000-V01's 'weight in G3 only' reading: G2 loses the payload's weight, G3 keeps it (closed form)."""
    from mjarm.reference import revolute_dsl as r
    rng = np.random.default_rng(7)
    q = rng.uniform(-np.pi, np.pi, size=(50, 3))
    both = r.RevoluteConstants(load=0.2, g=386.4)
    g3only = r.RevoluteConstants(load=0.2, g=386.4, load_gravity_g2=0.0)
    cb, c3 = r.coefficients(q, both, "cos"), r.coefficients(q, g3only, "cos")
    m2, m3, d2, d3, g = both.m2, both.m3, both.d2, both.d3, both.g
    c2, c23 = np.cos(q[:, 1]), np.cos(q[:, 1] + q[:, 2])
    np.testing.assert_allclose(c3["G2"], (m2 + m3) * g * d2 * c2 + m3 * g * d3 * c23, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(c3["G3"], cb["G3"], rtol=1e-12, atol=1e-9)
    for key in ("D11", "D22", "D23", "D32", "D33"):
        np.testing.assert_array_equal(c3[key], cb[key])


def _joint1_overshoot(p, load, gravity, engine):
    dur = 1.0 if gravity else R.DURATION
    run = R.reference_run if engine == "reference" else R.run
    kw = {"record_every": 5} if engine == "reference" else {}
    m = R.metrics(run(p, load=load, gravity=gravity, duration=dur, **kw))
    return m["overshoot"], m["settle_time_s"]


def test_printed_listing_with_the_texts_joint1_criterion_brackets_every_published_load():
    """E000-V12: the listing as printed (SIN(CR3), lagged coupling; reference replay), with the payload's
    weight left out of G2, G3 as its G2 = (M2+M3)*G*D2*... writes it, and the text's criterion (JOINT1's
    overshoot), has JOINT1 within 1e-3 rad at 0.95× and beyond it at 1.05× of the published nominal
    critical load 0.157 and of the gravity maximum 0.195.  By any joint's overshoot it would fail below
    0.157 already (JOINT2's, 1.3e-3 rad there).  The text's cos θ3 form (MuJoCo) still holds JOINT1 at
    1.05 × 0.195 — its maximum is 0.2099 (+7.6 %)."""
    crit = R.OVERSHOOT_CRITERION_RAD
    for p, published, gravity in ((R.AS_RUN, 0.157, False), (R.AS_RUN.replace(load_gravity=0), 0.195, True)):
        below, settle = _joint1_overshoot(p, 0.95 * published, gravity, "reference")
        above, _ = _joint1_overshoot(p, 1.05 * published, gravity, "reference")
        assert below[0] <= crit < above[0], (published, below, above)
        assert np.all(np.isfinite(settle)) and max(settle) < 1.0 - 0.02      # it carries the load (kind "carry")
    at_published, _ = _joint1_overshoot(R.AS_RUN, 0.157, False, "reference")
    assert at_published[1] > crit >= at_published[0]                          # JOINT2 first, by the any-joint rule
    text_form, _ = _joint1_overshoot(R.PUBLISHED.replace(load_gravity=0), 1.05 * 0.195, True, "mujoco")
    assert max(text_form) <= crit


def test_printed_listing_move2_starts_overshooting_in_joint3_inside_the_theses_bracket():
    """E000-V09/V12: move #2 (+1, −1, −1) with gravity, the listing as printed with the payload's weight omitted:
    no joint beyond 1e-3 rad at the thesis' 0.055, JOINT3 beyond it (and first) at 0.065."""
    p = R.AS_RUN.replace(load_gravity=0)
    kw = dict(gravity=True, targets=[1.0, -1.0, -1.0], duration=0.8)
    lo = R.metrics(R.reference_run(p, load=0.055, **kw))["overshoot"]
    hi = R.metrics(R.reference_run(p, load=0.065, **kw))["overshoot"]
    assert max(lo) <= R.OVERSHOOT_CRITERION_RAD
    assert hi[2] > R.OVERSHOOT_CRITERION_RAD and int(np.argmax(hi)) == 2
