"""Model invariants, parameter read-back and kinematics of the seed-001 pick-and-place arm."""
import math

import mujoco
import numpy as np
import pytest

from mjarm.models import model_path, models_dir
from mjarm.reference import pickplace as ref
from mjarm.systems import pickplace as pp

#: exact-arithmetic agreement of two double-precision evaluations of the same trigonometric chain
FK_ATOL = 1e-12
#: Table 6 prints 4 decimals (1.866: 3), so a correct entry is within half a unit of the 3rd decimal
TABLE6_ATOL = 5e-4


@pytest.fixture(scope="module")
def model():
    return pp.build()


def test_model_folder_has_required_files():
    folder = models_dir() / "pickplace_arm"
    for f in ("pickplace_arm.xml", "scene.xml", "README.md"):
        assert (folder / f).is_file(), f
    assert model_path("pickplace_arm").name == "scene.xml"


def test_every_element_named_camera_and_home(model):
    for objtype, n in ((mujoco.mjtObj.mjOBJ_BODY, model.nbody), (mujoco.mjtObj.mjOBJ_JOINT, model.njnt),
                       (mujoco.mjtObj.mjOBJ_GEOM, model.ngeom), (mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu),
                       (mujoco.mjtObj.mjOBJ_SITE, model.nsite), (mujoco.mjtObj.mjOBJ_CAMERA, model.ncam),
                       (mujoco.mjtObj.mjOBJ_SENSOR, model.nsensor), (mujoco.mjtObj.mjOBJ_LIGHT, model.nlight)):
        for i in range(n):
            if objtype == mujoco.mjtObj.mjOBJ_BODY and i == 0:
                continue   # the world body
            assert mujoco.mj_id2name(model, objtype, i), (objtype, i)
    assert model.camera("overview").id >= 0
    k = model.keyframe("home")
    np.testing.assert_allclose(k.qpos, ref.Q_START, rtol=0, atol=1e-15)


def test_zero_warnings_under_random_torques_and_deterministic(model):
    def roll(seed):
        d = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, d, model.keyframe("home").id)
        rng = np.random.default_rng(seed)
        for _ in range(2000):
            d.ctrl[:] = rng.uniform(-3000, 3000, model.nu)
            mujoco.mj_step(model, d)
        assert all(d.warning[w].number == 0 for w in range(len(d.warning)))
        assert np.all(np.isfinite(d.qpos))
        return d.qpos.copy(), d.qvel.copy()
    a, b = roll(3), roll(3)
    np.testing.assert_array_equal(a[0], b[0])   # same seed, same computation: bit-identical
    np.testing.assert_array_equal(a[1], b[1])


def test_parameters_read_back_by_name(model):
    I = pp.link_inertias()
    p = pp.PHYSICAL
    assert model.body("link1").mass[0] == p.si("m1")
    assert model.body("link2").mass[0] == p.si("m2")
    assert model.body("link3").mass[0] == p.si("m3")
    assert model.body("carton").mass[0] == p.si("payload")
    np.testing.assert_allclose(model.body("link2").inertia, I["link2"], rtol=1e-12)
    np.testing.assert_allclose(model.body("link3").inertia, I["link3"], rtol=1e-12)
    np.testing.assert_allclose(model.body("carton").inertia, I["carton"], rtol=1e-12)
    np.testing.assert_allclose(model.body("link3").ipos, [p.si("lc3"), 0, 0], atol=1e-15)
    np.testing.assert_allclose(model.opt.gravity, [0, 0, -9.81], atol=0)
    # the XML's literal values agree with the ParamSet (the file is not generated from it)
    raw = mujoco.MjModel.from_xml_path(str(model_path("pickplace_arm")))
    np.testing.assert_allclose(raw.body_mass, model.body_mass, rtol=1e-15)
    np.testing.assert_allclose(raw.body_inertia, model.body_inertia, rtol=1e-12)


def test_payload_variation_goes_through_mjspec():
    m = pp.build(pp.PHYSICAL.replace(payload=50.0))
    assert m.body("carton").mass[0] == 50.0
    # box inertia scales with the mass: I = m/12 (y²+z², ...)
    np.testing.assert_allclose(m.body("carton").inertia, np.array([3.125, 3.125, 5.0]) * 50 / 30, rtol=1e-12)


def test_uniform_cylinder_inertia_closed_form():
    I = pp.link_inertias()
    # m = 100 kg, r = 0.1 m, L = 1 m: m r²/2 = 0.5, m (3r² + L²)/12 = 103/12
    np.testing.assert_allclose(I["link2"], (0.5, 103 / 12, 103 / 12), rtol=1e-14)


def test_mujoco_gripper_matches_reference_fk(model):
    d = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    for _ in range(200):
        q = rng.uniform(-math.pi, math.pi, 3)
        d.qpos[:] = q
        mujoco.mj_kinematics(model, d)
        np.testing.assert_allclose(d.site("gripper").xpos, ref.fk(q, 1.0, 1.0, 1.0), atol=FK_ATOL)


def test_d1_from_table6_is_one_metre():
    fit = ref.d1_from_table6()
    # each row's d1 is within the table's rounding of 1 m
    np.testing.assert_allclose(fit["d1_per_row"], 1.0, atol=TABLE6_ATOL)
    np.testing.assert_allclose(fit["z_residual"], 0.0, atol=TABLE6_ATOL)


def test_table6_is_the_fk_turned_by_pi():
    p = ref.fk(ref.TABLE4_Q, 1.0, 1.0, 1.0)
    # as printed, x and y disagree (the sign of the reach): E001-01
    assert np.max(np.abs(p[:, :2] - ref.TABLE6_P[:, :2])) > 2.0
    # turned by π about z0 they agree to the table's precision, and the radii agree without turning
    np.testing.assert_allclose(-p[:, :2], ref.TABLE6_P[:, :2], atol=TABLE6_ATOL)
    np.testing.assert_allclose(np.hypot(p[:, 0], p[:, 1]), np.hypot(*ref.TABLE6_P[:, :2].T), atol=TABLE6_ATOL)


def test_ik_four_solutions_all_reach_the_point():
    rng = np.random.default_rng(1)
    for _ in range(200):
        q = rng.uniform(-math.pi, math.pi, 3)
        p = ref.fk(q, 1.0, 1.0, 1.0)
        if math.hypot(p[0], p[1]) < 1e-3 or abs(abs(q[2]) - math.pi) < 1e-3:
            continue
        sols = ref.ik_all(p, 1.0, 1.0, 1.0)
        assert sols.shape == (4, 3)
        np.testing.assert_allclose(ref.fk(sols, 1.0, 1.0, 1.0), np.broadcast_to(p, (4, 3)), atol=1e-9)
        # the original q is one of the four
        dq = np.abs(np.angle(np.exp(1j * (sols - q))))
        assert np.min(np.max(dq, axis=1)) < 1e-7


def test_ik_choice_round_trip_in_the_chosen_branch():
    rng = np.random.default_rng(2)
    n = 0
    while n < 200:
        q = np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(0.05, 3.0)])
        sols = ref.ik_all(ref.fk(q, 1, 1, 1), 1, 1, 1)
        # q belongs to the chosen branch when it has the lowest-pointing gripper of the four
        if np.sin(q[1] + q[2]) > np.min(np.sin(sols[:, 1] + sols[:, 2])) + 1e-6:
            continue
        n += 1
        np.testing.assert_allclose(ref.ik(ref.fk(q, 1, 1, 1), 1, 1, 1), q, atol=1e-8)


def test_ik_of_table4_positions_returns_table4_angles():
    for q in ref.TABLE4_Q:
        np.testing.assert_allclose(ref.ik(ref.fk(q, 1, 1, 1), 1, 1, 1), q, atol=1e-9)
    # and the chosen solution for the Table-6 point is θ − π of Table 4 (E001-01)
    np.testing.assert_allclose(ref.ik(ref.TABLE6_P[1], 1, 1, 1), [-math.pi / 2, 3 * math.pi / 4, 5 * math.pi / 12],
                               atol=2e-4)


def test_ik_unreachable_and_axis():
    assert ref.ik_all([3.0, 0.0, 1.0], 1, 1, 1).shape == (0, 3)
    with pytest.raises(ValueError):
        ref.ik_all([0.0, 0.0, 2.0], 1, 1, 1)
