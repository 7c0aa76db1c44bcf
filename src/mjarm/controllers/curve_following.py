"""Velocity curve following with an adaptive second-order model (seed 000, ch. III-IV).

Kalogiros (1987).  For each joint (vectorised over joints, any number of them):

* ideal model, eq. 3.2:            C̈ = Km·V   (C in motor rad; the model state is integrated exactly
                                    over each physics step with V held, i.e. C += Ċh + ½KmVh²);
* commanded velocity, eq. 3.14:    Ẋ = sign(E)·A·K1·sqrt|E|,  E = R − C,  A = sqrt(2·Km0·Vsat) (3.12),
                                    A fixed from the initial Km0 (the listing computes it in INITIAL);
* saturating amplifier (App. C):   V = LIMIT(−Vsat, Vsat, K2·(Ẋ − K·Ċ));
* every sample T (ch. IV.C):       if the model has not reached the curve (switch test: |Ċ| > |Ẋ|
                                    with the same sign; the listing's ``IF (CDOT.GT.XDOT) SW=1`` for
                                    positive moves), Km ← 2·|CR − CR₀| / (Vsat·(N·T)²)  (eq. 4.9, with
                                    |V| = Vsat during full acceleration); then the model state is reset
                                    to the motor's: C ← CR, Ċ ← ĊR.
* ĊR is either the measured velocity (as the listings do) or the estimator of eqs. 4.10-4.11
  (``velocity="estimator"``): ĊR(N) = 2[CR(N) − CR(N−1)]/T − ĊR(N−1) with ĊR(N−1) first recomputed
  as [CR(N) − CR(N−2)]/(2T) once two samples are known, and replaced by the model velocity at the
  sample where the switch occurs (the text's switching correction).

A new command (a change of R) starts a new move: N, the switch flag and Km are reset.
"""
from __future__ import annotations

import mujoco
import numpy as np

from ..actuators import actuator_ids
from ..errors import ParameterError, check_finite_number


class JointEncoders:
    """Motor-shaft angle and rate through each actuator's joint transmission: θ = gear·q.

    Reads ``qpos``/``qvel`` (the state at the current time); ``data.actuator_length`` would be one
    step stale after ``mj_step``.  Works on an ``MjData`` (arrays (n,)) and on anything with batched
    ``qpos``/``qvel`` of shape (nsim, nq) (e.g. :class:`mjarm.batch.BatchData`), giving (nsim, n).
    """

    def __init__(self, model: mujoco.MjModel, actuator_names):
        ids = actuator_ids(model, actuator_names)
        jnt = model.actuator_trnid[ids, 0]
        self.qadr = model.jnt_qposadr[jnt].copy()
        self.dadr = model.jnt_dofadr[jnt].copy()
        self.gear = model.actuator_gear[ids, 0].copy()

    def angle(self, data, out: np.ndarray | None = None) -> np.ndarray:
        """θ = gear·q [rad]; into ``out`` (shape (n,) or (nsim, n)) without allocating when given."""
        return self._geared(data.qpos, self.qadr, out)

    def rate(self, data, out: np.ndarray | None = None) -> np.ndarray:
        """θ̇ = gear·q̇ [rad/s]; into ``out`` without allocating when given."""
        return self._geared(data.qvel, self.dadr, out)

    def _geared(self, arr, adr, out):
        if out is None:
            return arr[..., adr] * self.gear
        np.take(arr, adr, axis=-1, out=out)
        out *= self.gear
        return out


class CurveFollower:
    """The adaptive curve-following joint drive, for n joints (and optionally nsim simulations).

    Args:
        drive: an actuator drive with ``apply(data, volts)`` (e.g. :class:`mjarm.actuators.DCMotorDrive`).
        encoders: :class:`JointEncoders` (motor angle and rate).
        km0: initial model gains Km [rad/(V·s²)], shape (n,) or (nsim, n) for a batch.
        command: target motor angles R [rad], broadcastable to km0's shape, or a callable
            ``command(t) -> array``; a callable should return the *same array object* while the
            command does not change (it is compared by identity first, by value only otherwise).
        vsat: amplifier saturation [V]; k1: curve constant K1; k2: amplifier gain K2;
        k: model velocity feedback gain K; t_sample: sampling interval T [s];
        velocity: "measured" or "estimator".
        model_reset: "always" (ch. IV.C: every sample resets the model C <- CR, Cdot <- CRdot) or
            "after_switch" (a hypothesis of errata E000-V05, not the thesis' algorithm: a joint's model runs
            free on the adapted Km until that joint has switched to curve following).
        new_move_on_command_change: a change of R starts a new move (False: a disturbance pulse on
            the command, as in App. D, leaves N, the switch flag and Km alone).

    Per-step cost: about 15 in-place numpy calls, no allocation; the sample (every T) about 25, no
    allocation either (preallocated buffers; test ``test_curve_follower_does_not_allocate``).
    """

    def __init__(self, drive, encoders: JointEncoders, *, km0, command, vsat=150.0, k1=0.6, k2=1.0e4,
                 k=1.0, t_sample=2.5e-4, velocity="measured", new_move_on_command_change=True,
                 model_reset="always"):
        self.drive, self.enc = drive, encoders
        self.km0 = np.array(km0, float)
        for name, val in (("vsat", vsat), ("k1", k1), ("k2", k2), ("k", k), ("t_sample", t_sample)):
            check_finite_number(name, val, lo=0.0, lo_open=True)
        for i, km in enumerate(self.km0.ravel()):
            check_finite_number(f"km0[{i}]", km, lo=0.0, lo_open=True)
        if velocity not in ("measured", "estimator"):
            raise ParameterError("velocity", velocity, "'measured' or 'estimator'")
        self.vsat, self.k1, self.k2, self.k, self.T = float(vsat), float(k1), float(k2), float(k), float(t_sample)
        self.velocity = velocity
        self.new_move_on_command_change = bool(new_move_on_command_change)
        if model_reset not in ("always", "after_switch"):
            raise ParameterError("model_reset", model_reset, "'always' or 'after_switch'")
        self.model_reset = model_reset
        self.a_k1 = np.sqrt(2.0 * self.km0 * self.vsat) * self.k1       # A·K1, eq. 3.12 (fixed from Km0)
        self._k2_a_k1 = self.k2 * self.a_k1
        self._k2_k = self.k2 * self.k
        self._dynamic = callable(command)
        shape = self.km0.shape
        self.shape = shape
        if self._dynamic:
            self._command = command
        else:
            fixed = np.broadcast_to(np.asarray(command, float), shape).copy()
            self._command = lambda t: fixed
        # state (preallocated; updated in place on the hot path)
        z = lambda: np.zeros(shape)  # noqa: E731
        self.c, self.cdot, self.km, self.v, self.rth = z(), z(), self.km0.copy(), z(), z()
        self.switched = np.zeros(shape, bool)
        self._cr0, self._crprev, self._crprev2, self._vest = z(), z(), z(), z()
        self._e, self._sq, self._tmp = z(), z(), z()
        self._kmh, self._kmh2 = z(), z()
        # sample buffers (_sample): encoder readings, estimator terms, the switching test
        self._cr, self._crdot, self._b1, self._b2, self._b3 = z(), z(), z(), z(), z()
        bz = lambda: np.zeros(shape, bool)  # noqa: E731
        self._sw, self._sw2, self._newly, self._upd = bz(), bz(), bz(), bz()
        self._last_cmd = None
        self._nsamp = 0
        self._t_next = 0.0

    @property
    def xdot(self) -> np.ndarray:
        """Commanded velocity Ẋ = sign(E)·A·K1·sqrt|E| of the last step (eq. 3.14) [rad/s]."""
        return self._sq * self.a_k1

    # -- lifecycle -------------------------------------------------------------------------
    def reset(self, model, data) -> None:
        cr = self.enc.angle(data)
        self.c[...] = cr
        self.cdot[...] = self.enc.rate(data)
        self._last_cmd = self._command(float(data.time))
        self.rth[...] = self._last_cmd
        self._sq[...] = 0.0
        self._h = model.opt.timestep
        self._start_move(float(data.time), cr)

    def _start_move(self, t, cr):
        self.km[...] = self.km0
        self._gains()
        self.switched[...] = False
        self._cr0[...] = cr
        self._nsamp = 0
        self._t_next = t

    def _gains(self):
        h = self._h
        np.multiply(self.km, h, out=self._kmh)
        np.multiply(self.km, 0.5 * h * h, out=self._kmh2)

    # -- one physics step ---------------------------------------------------------------------
    def __call__(self, model, data) -> None:
        t = data.time
        if self._dynamic:
            rth = self._command(t)
            if rth is not self._last_cmd:
                self._last_cmd = rth
                if not np.array_equal(rth, self.rth):
                    self.rth[...] = rth
                    if self.new_move_on_command_change:
                        self._start_move(t, self.enc.angle(data))
        if t >= self._t_next - 1e-9 * self.T:
            self._sample(data)
            self._t_next += self.T
        tmp, v = self._tmp, self.v
        # sign(E)·sqrt|E|, E = R − C   (eq. 3.14 without A·K1)
        e = np.subtract(self.rth, self.c, out=self._e)
        np.abs(e, out=tmp)
        np.sqrt(tmp, out=tmp)
        np.copysign(tmp, e, out=self._sq)
        # V = LIMIT(−Vsat, Vsat, K2·(Ẋ − K·Ċ))
        np.multiply(self.cdot, -self._k2_k, out=v)
        np.multiply(self._sq, self._k2_a_k1, out=tmp)
        v += tmp
        np.minimum(v, self.vsat, out=v)
        np.maximum(v, -self.vsat, out=v)
        # model C̈ = Km·V, integrated exactly over the step with V held
        np.multiply(self.cdot, self._h, out=tmp)
        self.c += tmp
        np.multiply(v, self._kmh2, out=tmp)
        self.c += tmp
        np.multiply(v, self._kmh, out=tmp)
        self.cdot += tmp
        self.drive.apply(data, v)

    def _sample(self, data) -> None:
        """One sampling instant (every T; ch. IV.C): estimate Km while the joint accelerates (eq. 4.9),
        detect the switch to curve following, reset the model to the measurement.  In place."""
        cr = self.enc.angle(data, out=self._cr)
        crdot, b1, b2 = self._crdot, self._b1, self._b2
        n = self._nsamp
        if self.velocity == "measured":
            self.enc.rate(data, out=crdot)
        elif n == 0:
            crdot[...] = 0.0
        else:
            np.subtract(cr, self._crprev, out=crdot)                # eq. 4.10: 2·(CR − CR₋₁)/T − v̂
            np.multiply(crdot, 2.0, out=crdot)
            np.divide(crdot, self.T, out=crdot)
            if n == 1:
                crdot -= self._vest
            else:                                                   # eq. 4.11: v̂ = (CR − CR₋₂)/(2T)
                np.subtract(cr, self._crprev2, out=b1)
                np.divide(b1, 2.0 * self.T, out=b1)
                crdot -= b1
        if n > 0:
            np.multiply(self._sq, self.a_k1, out=b2)                # Ẋ of the last step (eq. 3.14)
            sw, sw2 = self._sw, self._sw2
            np.sign(self.cdot, out=b1)
            np.equal(b1, np.sign(b2, out=self._b3), out=sw2)        # Ċ and Ẋ of the same sign ...
            np.abs(self.cdot, out=b1)
            np.abs(b2, out=b2)
            np.greater(b1, b2, out=sw)                              # ... and |Ċ| > |Ẋ|
            sw &= sw2
            np.logical_not(self.switched, out=self._newly)
            self._newly &= sw
            self.switched |= sw
            upd = np.logical_not(self.switched, out=self._upd)
            if upd.any():
                tn = n * self.T
                np.subtract(cr, self._cr0, out=b1)                  # eq. 4.9: Km = 2|CR − CR0|/(Vsat·t²)
                np.abs(b1, out=b1)
                np.multiply(b1, 2.0, out=b1)
                np.divide(b1, self.vsat * tn * tn, out=b1)
                np.copyto(self.km, b1, where=upd)
                self._gains()
            if self.velocity == "estimator":
                np.copyto(crdot, self.cdot, where=self._newly)     # switching-time correction (ch. IV.C)
            if self.model_reset == "always":
                self.c[...] = cr
                self.cdot[...] = crdot
            else:                                                   # only the joints that have switched
                np.copyto(self.c, cr, where=self.switched)
                np.copyto(self.cdot, crdot, where=self.switched)
        if self.velocity == "estimator":
            self._vest[...] = crdot
            self._crprev2[...] = self._crprev
            self._crprev[...] = cr
        self._nsamp = n + 1
