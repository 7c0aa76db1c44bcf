"""The actuator layer: from the physical input at a device's terminals to MuJoCo's ``data.ctrl``.

Every drive has the same two-method interface, so controllers and environments never special-case
a system:

* ``apply(data, u)``: set the terminal input ``u`` (shape ``(n,)``, SI: volts, amperes, N·m);
* ``state(data)``: the device's internal state a real controller could measure (current, pressure).

:class:`DCMotorDrive` wraps MuJoCo's native ``<dcmotor>`` (voltage in, armature current as its
activation, torque out through the transmission ``gear``).  MuJoCo's dcmotor has one motor constant
K = sqrt(Kt·Ke) (XML reference, actuator/dcmotor/motorconst).  A source motor with Kt ≠ Ke (in SI) is
represented *exactly* by scaling the terminal voltage and the reported current:

    L di/dt = V − R i − Ke ω,  τ = Kt i      (source motor, e.g. seed 000 eq. 3.1)

with i' = s·i, s = sqrt(Kt/Ke), K = sqrt(Kt·Ke) becomes

    L di'/dt = s·V − R i' − K ω,  τ = K i'  (MuJoCo's dcmotor fed with s·V),

so the drive writes ``ctrl = s·V`` and reports ``i = act / s``.
"""
from __future__ import annotations

import math

import mujoco
import numpy as np


def dcmotor_voltage_scale(kt_si: float, ke_si: float) -> float:
    """s = sqrt(Kt/Ke): terminal-voltage scale that makes dcmotor (K = sqrt(Kt·Ke)) exact."""
    return math.sqrt(kt_si / ke_si)


class DCMotorDrive:
    """Voltage drive of one or more MuJoCo ``<dcmotor>`` actuators (vectorised).

    Args:
        model: compiled model.
        names: actuator names, in the order of ``u``.
        voltage_scale: per-actuator s = sqrt(Kt/Ke) (see module docstring); 1 when Kt = Ke.
    """

    def __init__(self, model: mujoco.MjModel, names, voltage_scale=1.0):
        self.names = list(names)
        self.ids = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in self.names])
        if np.any(self.ids < 0):
            missing = [n for n, i in zip(self.names, self.ids) if i < 0]
            raise KeyError(f"no actuator named {missing}")
        self.act_adr = model.actuator_actadr[self.ids].copy()
        self.scale = np.broadcast_to(np.asarray(voltage_scale, float), self.ids.shape).copy()
        self.inv_scale = 1.0 / self.scale
        self._contiguous = bool(np.all(np.diff(self.ids) == 1))
        self._lo = int(self.ids[0]) if len(self.ids) else 0
        self._hi = self._lo + len(self.ids)

    def apply(self, data: mujoco.MjData, volts: np.ndarray) -> None:
        """Set terminal voltages [V], shape (n,) (or (nsim, n) on batched data)."""
        if self._contiguous:
            np.multiply(volts, self.scale, out=data.ctrl[..., self._lo:self._hi])
        else:
            data.ctrl[..., self.ids] = volts * self.scale

    def current(self, data: mujoco.MjData) -> np.ndarray:
        """Armature currents [A], shape (n,) (the dcmotor activation, unscaled)."""
        return data.act[..., self.act_adr] * self.inv_scale

    state = current


class TorqueDrive:
    """Ideal torque (or force) source on ``<motor>`` actuators with unit gear: ``ctrl = u``."""

    def __init__(self, model: mujoco.MjModel, names):
        self.names = list(names)
        self.ids = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in self.names])
        if np.any(self.ids < 0):
            raise KeyError(f"no actuator named {[n for n, i in zip(self.names, self.ids) if i < 0]}")

    def apply(self, data: mujoco.MjData, u: np.ndarray) -> None:
        data.ctrl[self.ids] = u

    def state(self, data: mujoco.MjData) -> np.ndarray:
        return data.actuator_force[self.ids].copy()
