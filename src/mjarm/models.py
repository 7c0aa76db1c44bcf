"""Finding and loading the MJCF models in ``models/``.

Each system has a folder ``models/<name>/`` with ``<name>.xml`` (the robot), ``scene.xml`` (the
robot plus floor, lights and cameras for renders) and a ``README.md`` (where every number came
from).  The folder is installed as the package ``mjarm.mjcf`` (see ``pyproject.toml``), so the
resolver works from a source checkout, an editable install and a wheel alike.
"""
from __future__ import annotations

import os
from pathlib import Path

import mujoco

REQUIRED_FILES = ("scene.xml", "README.md")


def models_dir() -> Path:
    """The directory holding the model folders (``$MJARM_MODELS`` overrides)."""
    env = os.environ.get("MJARM_MODELS")
    if env:
        return Path(env)
    try:
        from importlib.resources import files
        p = Path(str(files("mjarm.mjcf")))
        if (p / "rectangular_arm").is_dir():
            return p
    except ModuleNotFoundError:
        pass
    return Path(__file__).resolve().parents[2] / "models"


def model_path(name: str, file: str | None = None) -> Path:
    """Path of ``models/<name>/<file>`` (default ``scene.xml``); raises FileNotFoundError naming it."""
    p = models_dir() / name / (file or "scene.xml")
    if not p.is_file():
        raise FileNotFoundError(f"model file not found: {p}")
    return p


def load_spec(name: str, file: str | None = None) -> mujoco.MjSpec:
    """Parse ``models/<name>/<file>`` into an editable :class:`mujoco.MjSpec`."""
    return mujoco.MjSpec.from_file(str(model_path(name, file)))


def compile_spec(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """Compile a spec, turning MuJoCo's compile errors into ValueError with the model name."""
    try:
        return spec.compile()
    except Exception as exc:  # mujoco raises ValueError / FatalError
        raise ValueError(f"MuJoCo could not compile model {spec.modelname!r}: {exc}") from exc


def integrator_by_name(name: str) -> int:
    table = {"euler": mujoco.mjtIntegrator.mjINT_EULER, "rk4": mujoco.mjtIntegrator.mjINT_RK4,
             "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
             "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}
    from .errors import ParameterError
    try:
        return table[name.lower()]
    except KeyError:
        raise ParameterError("integrator", name, "one of " + ", ".join(table)) from None
