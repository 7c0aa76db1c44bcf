"""The electrohydraulic rotary actuator of seed 002 as an mjarm drive (servovalve + rotary motor).

Equations (seed 002, eqs 2.9-2.11), SI with the valve current in **mA** (E002-01)::

    Q   = K · I · sqrt(P_s − sgn(I)·P_L)          servovalve (2.9); flow reverses with I
    Ṗ_L = (4 β_e / V_t) · (Q − D_m θ̇ − C_tm P_L)  continuity (2.10)
    T   = η_t · P_L · D_m                          motor torque (2.11)
    |I| ≤ I_max = 15 mA                            valve saturation (ch. IV.F)

The program's own valve law uses sqrt(P_s − P_L) for both flow directions; the drive implements
the physical one (for I < 0 the supply is on the other port, the drop across the valve is
P_s + P_L).  ``|P_L|`` is clamped below P_s inside the square root.

Integration consistent with MuJoCo's step: :meth:`HydraulicServoDrive.apply` is called once per
physics step, before ``mj_step``, with the state at t_k (``mjarm.sim`` timing).  It integrates the
pressure over [t_k, t_k + h] with classical RK4 at the held current and the held hub speed
θ̇(t_k) (the same zero-order hold MuJoCo applies to ``ctrl``), and writes to ``data.ctrl`` the
torque of the step-mean pressure (Simpson's rule on the RK4 stages), which MuJoCo then holds over
the step.  With the hub locked (θ̇ = 0) the pressure sequence is the exact ODE solution up to the
RK4 error, which ``tests/test_flexible_hydraulics.py`` checks against the closed form
(:func:`mjarm.reference.flexible_beam.locked_pressure_time`).
"""
from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from ..errors import NonFiniteStateError, ParameterError


@dataclasses.dataclass(frozen=True)
class HydraulicParams:
    """Hydraulic constants in SI (seed 002 App. B, XINIT); current in mA."""

    K: float = 2.402953e-9       # XKV, m³/(s·mA·Pa^½)
    Ps: float = 1.37888e7        # PS, Pa (2000 psi)
    Dm: float = 6.2271e-5        # DM, m³/rad
    Ctm: float = 3.7064772e-13   # CTM, m³/(s·Pa)
    Vt: float = 3.05127e-4       # VT, m³
    Be: float = 690e6            # BE, Pa
    eta: float = 0.9             # TE
    I_max: float = 15.0          # mA (ch. IV.F)

    @property
    def a(self) -> float:
        return 4.0 * self.Be / self.Vt

    def flow(self, current_mA: float, PL: float) -> float:
        """Q of eq. 2.9 with the reversed-flow sign [m³/s]."""
        drop = self.Ps - math.copysign(1.0, current_mA) * PL if current_mA != 0 else self.Ps
        return self.K * current_mA * math.sqrt(max(drop, 0.0))

    def pressure_rate(self, current_mA: float, PL: float, hub_speed: float) -> float:
        """Ṗ_L of eq. 2.10 [Pa/s]."""
        return self.a * (self.flow(current_mA, PL) - self.Dm * hub_speed - self.Ctm * PL)

    def torque(self, PL: float) -> float:
        """T of eq. 2.11 [N·m]."""
        return self.eta * PL * self.Dm

    def pressure_for_torque(self, torque: float) -> float:
        return torque / (self.eta * self.Dm)

    def current_for_flow(self, Q: float, PL: float) -> float:
        """The current [mA] that makes the valve pass flow Q at load pressure P_L (inverse of 2.9)."""
        sgn = 1.0 if Q >= 0 else -1.0
        drop = max(self.Ps - sgn * PL, 1e-3 * self.Ps)
        return Q / (self.K * math.sqrt(drop))


class HydraulicServoDrive:
    """Current drive of a plain ``<motor>`` (gear 1) on the hub joint through the hydraulic actuator.

    Same interface as :mod:`mjarm.actuators`: ``apply(data, current_mA)`` and ``state(data)`` (the
    load pressure P_L [Pa], shape (:attr:`nstate`,) = (1,)).  The pressure is the drive's own state
    (MuJoCo has no hydraulic actuator); :meth:`reset` starts it (e.g. at the pressure holding the
    arm), :meth:`set_state` restores a saved ``state(data)``, so a caller that saves and restores
    MuJoCo's state saves and restores the drive's alongside it (``suite/flexible.py`` does).

    Args:
        model: compiled model.
        actuator: name of the ``<motor>`` on the hub.
        joint: name of the hub joint (its speed enters the continuity equation).
        params: :class:`HydraulicParams`.
        saturate: clip |I| at ``params.I_max`` (15 mA).
    """

    def __init__(self, model: mujoco.MjModel, actuator: str = "hub_motor", joint: str = "hub", *,
                 params: HydraulicParams = HydraulicParams(), saturate: bool = True):
        self.p = params
        self.act_id = model.actuator(actuator).id
        if abs(model.actuator_gear[self.act_id, 0] - 1.0) > 0 or model.actuator_dyntype[self.act_id] != 0:
            raise ValueError(f"actuator {actuator!r} must be a plain <motor> with gear 1")
        self.dof = model.jnt_dofadr[model.joint(joint).id]
        self.h = model.opt.timestep
        self.saturate = saturate
        self.PL = 0.0
        self.current = 0.0          # the valve current applied [mA] (after the 15 mA clamp)
        self.commanded = 0.0        # the current the controller asked for [mA] (before the clamp)

    nstate = 1   # the drive's state: (P_L,)

    def reset(self, data: mujoco.MjData, state0=0.0) -> None:
        """Start from load pressure ``state0`` [Pa] (a number or a ``state(data)`` array), zero
        current, and write the torque of that pressure to ``data.ctrl``."""
        self.set_state(data, state0)
        self.current = self.commanded = 0.0
        data.ctrl[self.act_id] = self.p.torque(self.PL)

    def set_state(self, data: mujoco.MjData, state) -> None:
        """Restore the drive's state saved by :meth:`state` (P_L [Pa], shape (1,) or a number).  The
        held current and ``data.ctrl`` are left alone: the next :meth:`apply` sets both."""
        arr = np.asarray(state, float).reshape(-1)
        if arr.size != self.nstate or not np.isfinite(arr[0]):
            raise ParameterError("state", state, f"{self.nstate} finite number: the load pressure P_L [Pa]")
        self.PL = float(arr[0])

    def apply(self, data: mujoco.MjData, current_mA) -> None:
        """Set the valve current [mA] for the coming step; advance P_L to t + h; write the torque."""
        I = float(current_mA) if isinstance(current_mA, float) else float(np.asarray(current_mA).reshape(-1)[0])
        self.commanded = I
        if not math.isfinite(I):      # the clamp below would turn a NaN command into +I_max
            raise NonFiniteStateError("flexible", float(data.time), f"the valve current command ({I} mA)")
        if self.saturate:
            I = max(-self.p.I_max, min(self.p.I_max, I))
        self.current = I
        w = float(data.qvel[self.dof])
        h, f, P = self.h, self.p.pressure_rate, self.PL
        k1 = f(I, P, w)
        k2 = f(I, P + 0.5 * h * k1, w)
        k3 = f(I, P + 0.5 * h * k2, w)
        k4 = f(I, P + h * k3, w)
        P1 = P + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        Pmid = P + 0.5 * h * (k1 + k2) / 2.0   # ≈ P(t + h/2) (second order)
        mean = (P + 4.0 * Pmid + P1) / 6.0     # Simpson: step-mean pressure
        self.PL = P1
        data.ctrl[self.act_id] = self.p.torque(mean)

    def state(self, data: mujoco.MjData) -> np.ndarray:
        """Load pressure P_L [Pa], shape (1,)."""
        return np.array([self.PL])
