"""Renders under OSMesa: every model's scene draws something, and the picture follows the state.

For each ``models/<system>/scene.xml``: render every named camera at the ``home`` keyframe (or qpos0)
and assert no frame is blank; then move every joint to a random pose (seeded), and separately take a
few steps under random controls, and assert the first camera's frame changed.  The blank / changed
predicates are themselves tested on frames known to be blank, identical or different, so the model
tests cannot pass vacuously.  Renderers are used as context managers, so no OpenGL context outlives
its test (no tracebacks at interpreter exit).
"""
from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "osmesa")
os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from mjarm.models import models_dir  # noqa: E402

W, H = 320, 240
# A frame is blank when (almost) every pixel has one colour: fewer than 0.5 % of the pixels differ by
# more than 8 grey levels from the median colour (a uniform clear colour, an all-black failed context).
BLANK_FRACTION = 0.005
BLANK_LEVELS = 8
# Two frames differ when at least 0.1 % of the pixels (77 of 320x240) changed by more than 16 levels:
# a moved link covers far more; OSMesa renders the same state bit-identically (tested below).
CHANGE_FRACTION = 0.001
CHANGE_LEVELS = 16


def is_blank(img: np.ndarray) -> bool:
    """True when nearly every pixel of ``img`` (H, W, 3 uint8) has the median colour."""
    med = np.median(img.reshape(-1, img.shape[-1]), axis=0)
    off = np.abs(img.astype(int) - med).max(axis=-1) > BLANK_LEVELS
    return off.mean() < BLANK_FRACTION


def changed(a: np.ndarray, b: np.ndarray) -> float:
    """Fraction of pixels that differ by more than :data:`CHANGE_LEVELS` in some channel."""
    return float((np.abs(a.astype(int) - b.astype(int)).max(axis=-1) > CHANGE_LEVELS).mean())


def _folders():
    root = models_dir()
    return sorted(p.name for p in root.iterdir() if p.is_dir() and not p.name.startswith(("_", ".")))


MODELS = _folders()


def _load(name: str) -> mujoco.MjModel:
    path = models_dir() / name / "scene.xml"
    assert path.is_file(), f"models/{name}/ has no scene.xml, so the system cannot be rendered"
    return mujoco.MjModel.from_xml_path(str(path))


def _home(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    k = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    if k >= 0:
        mujoco.mj_resetDataKeyframe(model, data, k)
    else:
        mujoco.mj_resetData(model, data)
    mujoco.mj_forward(model, data)


def _random_pose(model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator) -> None:
    """Every hinge/slide to a random value in its range (or +-1 rad / +-0.1 m); free bodies shifted."""
    J = mujoco.mjtJoint
    for j in range(model.njnt):
        adr, typ = int(model.jnt_qposadr[j]), int(model.jnt_type[j])
        if typ in (int(J.mjJNT_HINGE), int(J.mjJNT_SLIDE)):
            if model.jnt_limited[j]:
                lo, hi = model.jnt_range[j]
            else:
                lo, hi = (-1.0, 1.0) if typ == int(J.mjJNT_HINGE) else (-0.1, 0.1)
            data.qpos[adr] = rng.uniform(lo, hi)
        elif typ == int(J.mjJNT_FREE):
            data.qpos[adr:adr + 2] += rng.uniform(-0.3, 0.3, 2)
            yaw = rng.uniform(-1.0, 1.0)
            data.qpos[adr + 3:adr + 7] = [np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]
        elif typ == int(J.mjJNT_BALL):
            q = rng.normal(size=4)
            data.qpos[adr:adr + 4] = q / np.linalg.norm(q)
    mujoco.mj_forward(model, data)


def _render(renderer: mujoco.Renderer, data, camera) -> np.ndarray:
    renderer.update_scene(data, camera=camera)
    return renderer.render().copy()


def test_models_found():
    assert MODELS, f"no model folders under {models_dir()}"


@pytest.mark.parametrize("name", MODELS)
def test_scene_renders_and_follows_the_state(name):
    model = _load(name)
    assert model.ncam >= 1, f"models/{name}/scene.xml has no named camera to render from"
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    cams = [model.camera(i).name for i in range(model.ncam)]
    with mujoco.Renderer(model, height=H, width=W) as r:
        _home(model, data)
        home = {c: _render(r, data, c) for c in cams}
        for c, img in home.items():
            assert img.shape == (H, W, 3)
            assert not is_blank(img), f"{name}: camera {c!r} renders a blank frame at the home pose"
        again = _render(r, data, cams[0])
        assert np.array_equal(again, home[cams[0]]), f"{name}: the same state rendered twice differs"

        _random_pose(model, data, rng)
        posed = _render(r, data, cams[0])
        assert not is_blank(posed)
        frac = changed(home[cams[0]], posed)
        assert frac > CHANGE_FRACTION, f"{name}: a random pose changed only {frac:.3%} of camera {cams[0]!r}"

        if model.nu:
            _home(model, data)
            lo, hi = model.actuator_ctrlrange.T
            lim = model.actuator_ctrllimited.astype(bool)
            lo, hi = np.where(lim, lo, -1.0), np.where(lim, hi, 1.0)
            qpos0 = data.qpos.copy()
            data.ctrl[:] = rng.uniform(lo, hi)                  # a random control, held for 0.3 s
            for _ in range(int(round(0.3 / model.opt.timestep))):
                mujoco.mj_step(model, data)
            assert np.all(np.isfinite(data.qpos)), f"{name}: state non-finite under random controls"
            moved = np.abs(data.qpos - qpos0).max()
            assert moved > 1e-2, f"{name}: 0.3 s of a held random control moved the state by only {moved:.2e}"
            stepped = _render(r, data, cams[0])                 # the controls moved it: the picture must follow
            assert not is_blank(stepped)
            assert not np.array_equal(stepped, home[cams[0]]), f"{name}: moved under random ctrl, same frame"


# --- the predicates and the video writer, on frames known to be blank / equal / different -----------

XML = """
<mujoco model="rod">
  <worldbody>
    <light name="top" pos="0 0 2"/>
    <geom name="floor" type="plane" size="1 1 0.1" rgba=".8 .8 .8 1"/>
    <camera name="side" pos="0 -1.2 0.5" xyaxes="1 0 0 0 0.3 1"/>
    <camera name="away" pos="0 0 5" xyaxes="1 0 0 0 -1 0"/>
    <body name="link" pos="0 0 0.6">
      <joint name="hinge" axis="0 1 0"/>
      <geom name="rod" type="capsule" fromto="0 0 0 0 0 -0.4" size="0.03" rgba=".8 .2 .2 1"/>
    </body>
  </worldbody>
</mujoco>
"""


def test_predicates():
    m = mujoco.MjModel.from_xml_string(XML)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    with mujoco.Renderer(m, height=H, width=W) as r:
        a = _render(r, d, "side")
        away = _render(r, d, "away")            # looks up into the empty sky: one clear colour
        d.qpos[0] = 1.0
        mujoco.mj_forward(m, d)
        b = _render(r, d, "side")
    assert not is_blank(a)
    assert is_blank(away)
    assert is_blank(np.zeros((H, W, 3), np.uint8))
    assert changed(a, a) == 0.0
    assert changed(a, b) > CHANGE_FRACTION


def test_render_states_writes_video_and_poster(tmp_path):
    import mediapy

    from mjarm import render, report
    report._ensure_ffmpeg()      # mediapy needs an ffmpeg; imageio-ffmpeg (a dependency) ships one
    m = mujoco.MjModel.from_xml_string(XML)
    t = np.linspace(0.0, 0.02, 21)                      # a 20 ms move ...
    figure = tmp_path / "v.png"                         # an experiment's figure with the video's stem
    figure.write_bytes(b"figure")
    out = render.render_states(m, t, np.sin(100 * t)[:, None], tmp_path / "v.mp4", camera="side",
                               time_scale=10.0, label="rod")      # ... shown 10x slowed down
    assert out["frames"] == round(0.02 * 10 * render.FPS) + 1
    # (mediapy.read_video passes -vsync, which ffmpeg >= 8 rejects: read with imageio-ffmpeg)
    import imageio_ffmpeg
    reader = imageio_ffmpeg.read_frames(out["path"])
    meta = next(reader)
    w, h = meta["size"]
    video = np.stack([np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in reader])
    assert (w, h) == (render.WIDTH, render.HEIGHT) and len(video) == out["frames"]
    assert meta["fps"] == pytest.approx(render.FPS)
    poster = mediapy.read_image(out["poster"])
    assert poster.shape[:2] == (render.HEIGHT, render.WIDTH) and not is_blank(poster[..., :3])
    assert changed(video[0], video[-1]) > CHANGE_FRACTION
    assert figure.read_bytes() == b"figure"             # the poster did not overwrite it
    # the report collects both as videos/<system>_<name>.{mp4,png}
    assert report._to_videos("v.poster.png", tmp_path, "rod") == "videos/rod_v.png"
    assert report._to_videos("v.mp4", tmp_path, "rod") == "videos/rod_v.mp4"
    assert figure.read_bytes() == b"figure"
