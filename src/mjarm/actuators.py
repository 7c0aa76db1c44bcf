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

from .errors import ParameterError


def actuator_ids(model: mujoco.MjModel, names) -> np.ndarray:
    """The ids of the named actuators, or :class:`ParameterError` naming the missing ones and the
    model's actuators (an unknown name is a bad input, not a ``KeyError``)."""
    names = list(names)
    ids = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, str(n)) for n in names], int)
    if np.any(ids < 0) or not names:
        known = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(model.nu)]
        missing = [n for n, i in zip(names, ids) if i < 0]
        raise ParameterError("actuator names", missing if names else names,
                             f"one or more of this model's actuators {known}")
    return ids


def positive_per_actuator(name: str, x, shape, *, zero: bool = False) -> np.ndarray:
    """``x`` broadcast to ``shape``, or :class:`ParameterError` unless every entry is finite and > 0
    (``zero``: >= 0)."""
    allowed = f"finite numbers {'>=' if zero else '>'} 0 (one, or one per actuator: shape {shape})"
    try:
        a = np.broadcast_to(np.asarray(x, float), shape).copy()
    except (TypeError, ValueError):
        raise ParameterError(name, x, allowed) from None
    if not np.all(np.isfinite(a) & ((a >= 0) if zero else (a > 0))):
        raise ParameterError(name, x, allowed)
    return a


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
        self.ids = actuator_ids(model, self.names)
        self.act_adr = model.actuator_actadr[self.ids].copy()
        if np.any(self.act_adr < 0):
            raise ParameterError("actuator names", self.names, "dcmotor actuators (with a current state)")
        self.scale = positive_per_actuator("voltage_scale", voltage_scale, self.ids.shape)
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
        self.ids = actuator_ids(model, self.names)

    def apply(self, data: mujoco.MjData, u: np.ndarray) -> None:
        data.ctrl[self.ids] = u

    def state(self, data: mujoco.MjData) -> np.ndarray:
        return data.actuator_force[self.ids].copy()


class TorqueCommandMotorDrive:
    """Joint-torque interface to geared ``<dcmotor>`` actuators: an inner current loop and a saturating amplifier.

    ``apply(data, tau)`` takes the same joint torques [N·m] as :class:`TorqueDrive`, so torque-level
    controllers need not know the motor.  Once per step (period h, voltage held, see :mod:`mjarm.sim`):

        i* = (τ / n + Bm n q̇) / Kt                        current command (rotor viscous loss fed forward)
        V_cmd = R (i* − a i) / (1 − a) + Ke n q̇,  a = exp(−h R / L)
        V = clip(V_cmd, −Vsat, Vsat)                       the amplifier

    which is deadbeat for the exact step solution of L di/dt = V − R i − Ke ω with V and ω held
    (i(t+h) = a i + (1 − a)(V − Ke ω)/R; MuJoCo's dcmotor under Euler/implicitfast): unsaturated, the
    current reaches i* at the end of the step.  The gear n is the actuator's ``gear``; Kt ≠ Ke is handled
    by :class:`DCMotorDrive`'s voltage scale.  The rotor inertia n² Jm is not compensated (q̈ is not
    measured).  No allocation per call: ``v_cmd``, ``volts``, ``i_cmd`` and ``saturated`` are buffers
    overwritten by each ``apply``.

    Args:
        model: compiled model (its ``opt.timestep`` is the loop's period h).
        names: dcmotor actuator names (each on one hinge/slide joint).
        kt, ke, resistance, inductance, bm, vsat: SI motor constants (scalars or per actuator).
    """

    def __init__(self, model: mujoco.MjModel, names, *, kt, ke, resistance, inductance, bm, vsat):
        names = list(names)                  # once: a generator would arrive empty at DCMotorDrive
        shape = (len(names),)
        self.kt, self.ke, self.r, self.l, self.vsat = (
            positive_per_actuator(n, x, shape) for n, x in (
                ("kt", kt), ("ke", ke), ("resistance", resistance), ("inductance", inductance), ("vsat", vsat)))
        self.bm = positive_per_actuator("bm", bm, shape, zero=True)
        self.motor = DCMotorDrive(model, names, np.sqrt(self.kt / self.ke))
        self.names, self.ids = self.motor.names, self.motor.ids
        self.gear = model.actuator_gear[self.ids, 0].copy()
        self.dof = model.jnt_dofadr[model.actuator_trnid[self.ids, 0]].copy()
        self.act_adr = self.motor.act_adr
        h = float(model.opt.timestep)
        a = np.exp(-h * self.r / self.l)
        self.fb_gain = self.r * a / (1.0 - a)                  # R a / (1 − a) [Ω]
        self.ff_gain = self.r / (1.0 - a)                      # R / (1 − a) [Ω]
        self._inv_n_kt = 1.0 / (self.gear * self.kt)
        self._bm_n_over_kt = self.bm * self.gear / self.kt
        self._ke_n = self.ke * self.gear
        self._lo = -self.vsat
        self.i_cmd = np.zeros(shape)
        self.v_cmd = np.zeros(shape)
        self.volts = np.zeros(shape)
        self.saturated = np.zeros(shape, bool)
        self._qd = np.zeros(shape)
        self._i = np.zeros(shape)
        self._tmp = np.zeros(shape)

    def current(self, data: mujoco.MjData) -> np.ndarray:
        """Armature currents [A] (a new array)."""
        return self.motor.current(data)

    state = current

    def apply(self, data: mujoco.MjData, tau: np.ndarray) -> None:
        """Joint torque commands τ [N·m], shape (n,), to terminal voltages (see the class docstring)."""
        np.take(data.qvel, self.dof, out=self._qd)
        np.take(data.act, self.act_adr, out=self._i)
        np.multiply(self._i, self.motor.inv_scale, out=self._i)
        np.multiply(tau, self._inv_n_kt, out=self.i_cmd)
        np.multiply(self._qd, self._bm_n_over_kt, out=self._tmp)
        np.add(self.i_cmd, self._tmp, out=self.i_cmd)
        np.multiply(self.i_cmd, self.ff_gain, out=self.v_cmd)
        np.multiply(self._i, self.fb_gain, out=self._tmp)
        np.subtract(self.v_cmd, self._tmp, out=self.v_cmd)
        np.multiply(self._qd, self._ke_n, out=self._tmp)
        np.add(self.v_cmd, self._tmp, out=self.v_cmd)
        np.clip(self.v_cmd, self._lo, self.vsat, out=self.volts)
        np.not_equal(self.volts, self.v_cmd, out=self.saturated)
        self.motor.apply(data, self.volts)
