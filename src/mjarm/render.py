"""Offline renders with MuJoCo's :class:`mujoco.Renderer` under OSMesa, written with mediapy.

``MUJOCO_GL`` defaults to ``osmesa`` when no display is set (set before mujoco creates a context).
:func:`render_states` replays recorded states (qpos, optionally act) at a chosen time scale, so
millisecond moves can be slowed down; the time scale is written on every frame.
"""
from __future__ import annotations

import numbers
import os

if not os.environ.get("DISPLAY") and "MUJOCO_GL" not in os.environ:
    os.environ["MUJOCO_GL"] = "osmesa"
if os.environ.get("MUJOCO_GL") == "osmesa":
    os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

from pathlib import Path  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

WIDTH, HEIGHT, FPS = 640, 480, 30


def _stamp(frame: np.ndarray, text: str) -> np.ndarray:
    """Write ``text`` on the frame (top-left), with PIL (a matplotlib dependency)."""
    from PIL import Image, ImageDraw
    img = Image.fromarray(frame)
    draw = ImageDraw.Draw(img)
    draw.rectangle([4, 4, 8 + 7 * len(text), 20], fill=(0, 0, 0))
    draw.text((8, 6), text, fill=(255, 255, 255))
    return np.asarray(img)


def _use_bundled_ffmpeg(mediapy) -> None:
    """Point mediapy at imageio-ffmpeg's binary when no system ffmpeg is on PATH."""
    import shutil
    if shutil.which("ffmpeg") is None:
        import imageio_ffmpeg
        mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())


MAX_FPS = 240                # an encoder bound, not physics: 8x the videos' 30 fps (FPS)
MAX_FRAMES = 60_000          # 33 min at 30 fps: far above any run's video (10 s at 50x: 15 001 frames)
VIDEO_SUFFIX = ".mp4"


def _check_render_args(model, times, qpos, path, camera, time_scale, label, width, height, fps, before_render,
                       poster):
    """The validated ``(times, qpos, path, number of frames)`` of :func:`render_states`, or ParameterError."""
    from .errors import ParameterError, check_count, check_finite_number, check_output_file
    if not isinstance(model, mujoco.MjModel):
        raise ParameterError("model", model, "a mujoco.MjModel")
    cams = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(model.ncam)]
    cam_allowed = ("one of the model's cameras: " + ", ".join(repr(c) for c in cams) if cams else
                   "-1 (the free camera: the model has no named camera)") + f", or an index in [-1, {model.ncam - 1}]"
    if isinstance(camera, mujoco.MjvCamera):
        pass
    elif isinstance(camera, str):
        if camera not in cams:
            raise ParameterError("camera", camera, cam_allowed)
    elif isinstance(camera, bool) or not isinstance(camera, numbers.Integral) or not -1 <= camera < model.ncam:
        raise ParameterError("camera", camera, cam_allowed)
    check_count("width", width, lo=1, hi=int(model.vis.global_.offwidth),
                what="pixels (up to the model's offscreen buffer, <visual><global offwidth>)")
    check_count("height", height, lo=1, hi=int(model.vis.global_.offheight),
                what="pixels (up to the model's offscreen buffer, <visual><global offheight>)")
    for name, x, hi in (("fps", fps, float(MAX_FPS)), ("time_scale", time_scale, None)):
        check_finite_number(name, x, lo=0.0, lo_open=True, hi=hi)
    if not isinstance(label, str):
        raise ParameterError("label", label, "a string")
    if before_render is not None and not callable(before_render):
        raise ParameterError("before_render", before_render, "None or a function (model, data, scene) -> None")
    if not isinstance(poster, bool):
        raise ParameterError("poster", poster, "True or False")
    try:
        t = np.asarray(times, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError("times", times, "a 1-D array of finite, non-decreasing times [s]") from None
    if t.ndim != 1 or len(t) == 0 or not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        raise ParameterError("times", f"array of shape {t.shape}" if t.ndim != 1 or len(t) == 0 else
                             ("non-finite" if not np.all(np.isfinite(t)) else "decreasing"),
                             "a 1-D array of at least one finite, non-decreasing time [s]")
    try:
        q = np.asarray(qpos, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError("qpos", qpos, f"an array of shape ({len(t)}, {model.nq})") from None
    if q.ndim == 1 and model.nq == 1:
        q = q[:, None]
    if q.shape != (len(t), model.nq):
        raise ParameterError("qpos", f"array of shape {q.shape}",
                             f"shape ({len(t)}, {model.nq}): one row per time, one column per qpos of the model")
    bad = ~np.all(np.isfinite(q), axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise ParameterError("qpos", f"non-finite row {i} (t = {t[i]:.6g} s)", "finite positions at every time")
    span = float(t[-1] - t[0])
    nframes = max(2, int(round(span * time_scale * fps)) + 1)
    if nframes > MAX_FRAMES:        # before the path check, which creates the folder
        raise ParameterError("time_scale", time_scale, f"a value giving at most {MAX_FRAMES} frames (here "
                             f"{span:g} s simulated x time_scale x fps {fps:g} gives {nframes})")
    return t, q, check_output_file("path", path, VIDEO_SUFFIX, "H.264 video"), nframes


def render_states(model: mujoco.MjModel, times: np.ndarray, qpos: np.ndarray, path: str | Path, *,
                  camera: str, time_scale: float = 1.0, label: str = "", width: int = WIDTH,
                  height: int = HEIGHT, fps: int = FPS, before_render=None, poster: bool = True) -> dict:
    """Render recorded ``qpos`` (shape (k, nq)) at ``times`` into an mp4 (and a poster ``<stem>.poster.png``).

    Args:
        time_scale: video seconds per simulated second (e.g. 10 for a 10× slow-motion).
        before_render: optional ``fn(model, data, scene)`` to adjust the scene (e.g. rotate a pinion
            geom to the motor angle) before each frame is drawn.
    Returns:
        ``{"path": mp4, "poster": png, "frames": n}``.
    Raises:
        ParameterError: before anything is rendered, for a bad size (1 to the model's offscreen buffer),
            fps (0, :data:`MAX_FPS`], time_scale (> 0; at most :data:`MAX_FRAMES` frames), camera (one of the
            model's), times (finite, non-decreasing), qpos (finite, shape (len(times), nq)) or path (a
            writable ``.mp4``; its folder is created).
    """
    times, qpos, path, nframes = _check_render_args(model, times, qpos, path, camera, time_scale, label, width,
                                                    height, fps, before_render, poster)
    span = float(times[-1] - times[0])          # the frame stamp is in ms below 2 s of simulated time, else in s
    import mediapy

    _use_bundled_ffmpeg(mediapy)
    data = mujoco.MjData(model)
    frame_times = times[0] + np.arange(nframes) / fps / time_scale
    speed = "real time" if time_scale == 1 else f"{time_scale:g}x slow motion" if time_scale > 1 else f"{1 / time_scale:g}x fast"
    poster_index = nframes * 2 // 3
    kept = {}

    def frames(renderer):           # streamed to the encoder: a long video does not sit in memory
        for k, ft in enumerate(frame_times):
            i = min(int(np.searchsorted(times, ft)), len(times) - 1)
            data.qpos[:] = qpos[i]
            data.time = times[i]
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=camera)
            if before_render is not None:
                before_render(model, data, renderer.scene)
            img = renderer.render()
            clock = f"{times[i] * 1e3:7.1f} ms" if span < 2.0 else f"{times[i]:7.2f} s"
            frame = _stamp(img, f"{label}  t = {clock}  ({speed})")
            if k == poster_index:
                kept["poster"] = frame
            yield frame

    with mujoco.Renderer(model, height=height, width=width) as renderer:
        mediapy.write_video(str(path), frames(renderer), fps=fps)
    out = {"path": str(path), "frames": nframes}
    if poster:
        ppath = path.with_suffix(".poster.png")     # never an experiment's figure (<stem>.png)
        mediapy.write_image(str(ppath), kept["poster"])
        out["poster"] = str(ppath)
    return out
