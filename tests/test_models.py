"""Invariants over every model folder (MuJoCo Menagerie / dm_control suite style).

Every folder in models/ has the robot XML, a scene.xml and a README.md; the scene compiles; every
body, joint, geom, site, actuator, camera and sensor is named; there is a camera for renders and a
`home` keyframe; stepping 0.5 s under random controls raises no MuJoCo warning and is deterministic.
"""

import mujoco
import numpy as np
import pytest

from mjarm.models import model_path, models_dir

FOLDERS = sorted(p.name for p in models_dir().iterdir() if p.is_dir() and not p.name.startswith("_"))


def test_resolver_finds_models():
    assert (models_dir() / "rectangular_arm" / "scene.xml").is_file()
    assert model_path("rectangular_arm").name == "scene.xml"
    with pytest.raises(FileNotFoundError):
        model_path("no_such_model")


@pytest.mark.parametrize("name", FOLDERS)
def test_folder_has_required_files(name):
    d = models_dir() / name
    assert (d / f"{name}.xml").is_file(), f"{name}/{name}.xml missing"
    assert (d / "scene.xml").is_file(), f"{name}/scene.xml missing"
    assert (d / "README.md").is_file(), f"{name}/README.md missing"


def _model(name):
    return mujoco.MjModel.from_xml_path(str(model_path(name)))


@pytest.mark.parametrize("name", FOLDERS)
def test_every_element_named_camera_and_home(name):
    m = _model(name)
    kinds = {"body": (m.nbody, mujoco.mjtObj.mjOBJ_BODY), "joint": (m.njnt, mujoco.mjtObj.mjOBJ_JOINT),
             "geom": (m.ngeom, mujoco.mjtObj.mjOBJ_GEOM), "site": (m.nsite, mujoco.mjtObj.mjOBJ_SITE),
             "actuator": (m.nu, mujoco.mjtObj.mjOBJ_ACTUATOR), "camera": (m.ncam, mujoco.mjtObj.mjOBJ_CAMERA),
             "sensor": (m.nsensor, mujoco.mjtObj.mjOBJ_SENSOR)}
    for kind, (n, obj) in kinds.items():
        start = 1 if kind == "body" else 0          # body 0 is the world
        unnamed = [i for i in range(start, n) if not mujoco.mj_id2name(m, obj, i)]
        assert not unnamed, f"{name}: unnamed {kind}(s) {unnamed}"
    assert m.ncam >= 1, f"{name}: no camera"
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home") >= 0, f"{name}: no 'home' keyframe"


@pytest.mark.parametrize("name", FOLDERS)
def test_random_controls_no_warnings_deterministic(name):
    m = _model(name)

    def roll():
        d = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
        rng = np.random.default_rng(7)
        lo, hi = m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
        limited = m.actuator_ctrllimited.astype(bool)
        n = int(round(0.5 / m.opt.timestep))
        for k in range(n):
            if k % max(1, n // 50) == 0:
                u = rng.uniform(-1, 1, m.nu)
                d.ctrl[:] = np.where(limited, lo + (u + 1) / 2 * (hi - lo), u)
            mujoco.mj_step(m, d)
        return d

    d1, d2 = roll(), roll()
    assert all(w.number == 0 for w in d1.warning), f"{name}: MuJoCo warnings {[ (i, w.number) for i, w in enumerate(d1.warning) if w.number]}"
    assert np.array_equal(d1.qpos, d2.qpos) and np.array_equal(d1.qvel, d2.qvel)


# the builder that edits each model folder's file through MjSpec (one per system module)
DEFAULT_BUILDERS = {"agv": ("agv", "build_spec"), "flexible_link": ("flexible", "build_spec"),
                    "pickplace_arm": ("pickplace", "build_spec"), "pogo": ("pogo", "build_spec"),
                    "rectangular_arm": ("rectangular", "build_spec"), "revolute_arm": ("revolute", "build_spec")}
# flexible_link.xml is written by MjSpec.to_xml (write_model_files), which prints 6 significant digits
FILE_RTOL = {"flexible_link": 1e-5}


def test_every_model_folder_has_a_default_builder():
    assert sorted(DEFAULT_BUILDERS) == FOLDERS


@pytest.mark.parametrize("name", FOLDERS)
def test_the_file_compiled_as_it_is_equals_the_default_build(name):
    """The scene a user opens in the viewer is the model mjarm runs with its default parameters: the file
    compiled as it is and the system's builder (MjSpec edits from the ParamSet, defaults) agree in the
    masses, inertias, positions, joint stiffness / damping / friction / armature, the actuators' gear,
    gains, dynamics and control range, and the timestep, integrator and gravity (rtol 1e-6: the files
    print 7-10 significant digits; 1e-5 for the MjSpec-written flexible_link.xml)."""
    import importlib
    mod_name, fn = DEFAULT_BUILDERS[name]
    built = getattr(importlib.import_module(f"mjarm.systems.{mod_name}"), fn)().compile()
    raw = mujoco.MjModel.from_xml_path(str(model_path(name)))
    rtol = FILE_RTOL.get(name, 1e-6)
    for field in ("body_mass", "body_inertia", "body_pos", "body_ipos", "jnt_stiffness", "dof_frictionloss",
                  "dof_damping", "dof_armature", "actuator_gear", "actuator_gainprm", "actuator_biasprm",
                  "actuator_dynprm", "actuator_ctrlrange"):
        np.testing.assert_allclose(getattr(raw, field), getattr(built, field), rtol=rtol, atol=1e-12,
                                   err_msg=f"{name}: {field}")
    np.testing.assert_allclose(raw.opt.timestep, built.opt.timestep, rtol=1e-12)
    np.testing.assert_allclose(raw.opt.gravity, built.opt.gravity, rtol=1e-12)
    assert raw.opt.integrator == built.opt.integrator
