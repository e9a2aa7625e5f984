r"""The leg drives' Coulomb friction, fed forward and learnt online from the swing legs' dynamics.

A harmonic drive back-drives only above its starting torque (the thesis's CSF-11: 1.3 N m), so a torque controller
that ignores it stalls a slow joint and falls. The whole-body QP plans within the drives' peak less the friction
it believes in, and each joint's torque gets

.. math:: \tau_j \mathrel{+}= \hat f_j \tanh\big((\dot q_j + T \ddot q_j^{plan}) / w\big)

with the planned acceleration's lookahead ``T`` (at rest the measured rate says nothing of where the joint is
asked to go) and a smoothing width ``w``.

**The observer** (:class:`FrictionObserver`). Over the step from tick :math:`k-1` to :math:`k`, a joint of a leg
off the ground has no contact force in its row of the dynamics and no thrust (the fans are on the torso), so
:math:`M_j \ddot q + h_j = \tau_j - d\, \dot q_j - f_j\, \mathrm{sign}(\dot q_j)` with :math:`\ddot q` the
measured rates' difference over the tick and :math:`M_j, h_j, \tau_j` those of tick :math:`k-1`. Each such
sample of :math:`f_j` (the joint moving one way faster than ``min_rate`` through the tick) moves the estimate by
``gain`` of the way, and the estimate stays within ``[0, max_friction]`` (the samples are not clipped: their noise,
on the estimated base's rates, averages out). A foot on the ground gives no sample: the
unknown ground force is in its legs' rows. SI units; joint order of ``ACTUATED_JOINTS``.
"""

from __future__ import annotations

import numpy as np

from harpy_wbc.errors import ParameterError

LOOKAHEAD_S = 0.02  # s: the planned acceleration's horizon in the feed-forward's direction
SMOOTHING_RADPS = 0.1  # rad/s: the feed-forward's tanh width (full compensation above about 0.2 rad/s)


def feed_forward(friction: np.ndarray, rate: np.ndarray, planned_acceleration: np.ndarray) -> np.ndarray:
    """Each drive's friction torque to add (N m), along the motion the QP asks for."""
    return friction * np.tanh((rate + LOOKAHEAD_S * planned_acceleration) / SMOOTHING_RADPS)


class FrictionObserver:
    """Each drive's Coulomb friction (N m), from ``initial`` (the belief) on, learnt while its leg swings.

    Args:
        initial: the friction believed before any sample (N m, per joint or one for all).
        act_v: the actuated joints' velocity indices (Pinocchio layout); legs: per joint its side ("left"/"right").
        damping: the drives' viscous damping (N m s/rad), which the QP's dynamics carry too.
        dt: the control period (s).
    """

    def __init__(self, initial, act_v, legs, damping: float, dt: float, gain: float = 0.02, min_rate: float = 0.3,
                 max_friction: float = 3.0):
        if not (0.0 < gain <= 1.0 and min_rate > 0.0 and max_friction > 0.0 and dt > 0.0):
            raise ParameterError("FrictionObserver needs 0 < gain <= 1, min_rate > 0, max_friction > 0 and dt > 0")
        self.value = np.clip(np.broadcast_to(np.asarray(initial, dtype=float), (len(act_v),)), 0.0, max_friction).copy()
        self.act_v, self.legs = np.asarray(act_v), tuple(legs)
        self.damping, self.dt, self.gain, self.min_rate, self.max_friction = damping, dt, gain, min_rate, max_friction
        self.samples = np.zeros(len(act_v), dtype=int)  # per joint, the samples learnt from
        self._last = None  # tick k-1: (M rows, h, v, torque, swinging)

    def learn(self, v: np.ndarray) -> np.ndarray:
        """Learn from the step that ends at the rates ``v`` (rad/s, m/s: Pinocchio layout); returns the estimate."""
        if self._last is None or not np.all(np.isfinite(v)):
            return self.value
        a = self.act_v
        M_a, h_a, v_prev, tau_prev, swinging = self._last
        rate_prev, rate_now = v_prev[a], v[a]
        residual = tau_prev - self.damping * rate_prev - (M_a @ ((v - v_prev) / self.dt) + h_a)
        moving = (np.abs(rate_prev) > self.min_rate) & (np.abs(rate_now) > self.min_rate) & \
                 (np.sign(rate_prev) == np.sign(rate_now))
        learn = swinging & moving
        if learn.any():
            # (the sample itself unclipped: its noise averages out, where clipped at 0 it would lift a frictionless drive's)
            sample = np.sign(rate_prev[learn]) * residual[learn]
            self.value[learn] = np.clip(self.value[learn] + self.gain * (sample - self.value[learn]), 0.0, self.max_friction)
            self.samples[learn] += 1
        return self.value

    def remember(self, M: np.ndarray, h: np.ndarray, v: np.ndarray, torque: np.ndarray, contact: dict) -> None:
        """This tick's dynamics (``M``, ``h`` at rates ``v``), the ``torque`` sent (N m) and the contact plan
        (side -> weight), for the next tick to learn from."""
        swinging = np.array([contact.get(side, 0.0) <= 0.0 for side in self.legs])
        if np.all(np.isfinite(v)) and np.all(np.isfinite(torque)):
            self._last = (M[self.act_v].copy(), h[self.act_v].copy(), np.array(v, dtype=float),
                          np.array(torque, dtype=float), swinging)
        else:  # a bad sample: no step to learn from next tick
            self._last = None
