"""mjarm: classic robot-control studies re-run in MuJoCo, checked number by number against their sources."""
import os as _os

# Offline rendering: MuJoCo reads MUJOCO_GL when it first creates a context, and PyOpenGL reads
# PYOPENGL_PLATFORM at import; default both to OSMesa on a machine without a display.
if not _os.environ.get("DISPLAY") and "MUJOCO_GL" not in _os.environ:
    _os.environ["MUJOCO_GL"] = "osmesa"
if _os.environ.get("MUJOCO_GL") == "osmesa":
    _os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
try:
    from importlib.metadata import PackageNotFoundError, version

    __version__ = version("mjarm")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without installing
    __version__ = "0.1.0"
