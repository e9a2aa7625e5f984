"""The jump's figures from a run's log (MuJoCo's forces and state, world frame, SI units)."""

from __future__ import annotations

import math

import numpy as np

from harpy_wbc.metrics import CONTACT_FORCE_N
from harpy_wbc.world.constants import GRAVITY
from harpy_wbc.world.frames import base_rotation


def takeoff_impulses(log, start: float | None, mass: float) -> dict:
    """The vertical impulses beyond the weight's during the take-off, from the feet and from the fans (N s), by
    MuJoCo's forces. The take-off runs from the jump's start (``start``, s) until the CoM's upward velocity peaks
    before the apex: a leg-driven jump's push ends about when its feet leave the ground, a fan-driven one's climb goes
    on in the air. At each tick the weight is borne by the two in proportion to their forces, so the two impulses add
    up to the net upward impulse ``integral (F_feet + T_z - m g)^+ dt``. The fans' vertical force is their thrust
    along the body's z axis turned by the gimbal's angle (about the body's y)."""
    out = {"takeoff_leg_impulse_ns": None, "takeoff_thrust_impulse_ns": None, "takeoff_leg_share": None}
    if start is None or len(log.t) < 3:
        return out
    after = np.where(log.t >= start)[0]
    if len(after) < 3:
        return out
    height = log.com[after, 2]
    apex = int(np.argmax(height))
    rate = np.gradient(height, log.t[after])
    peak = int(np.argmax(rate[:apex + 1]))  # the end of the upward push
    window = np.zeros(len(log.t), dtype=bool)
    window[after[0]:after[peak] + 1] = True
    feet = log.foot_force[window, :, 2].sum(axis=1)
    fans = np.zeros(len(feet))
    for k, (q, thrust, gimbal) in enumerate(zip(log.q[window], log.thrust[window], log.gimbal_cmd[window])):
        up = base_rotation(q)[2]  # the world's z in the base's axes: row 2 of world-from-base
        fans[k] = sum(t * (math.sin(g) * up[0] + math.cos(g) * up[2]) for t, g in zip(thrust, np.nan_to_num(gimbal)))
    total = feet + fans
    weight = mass * GRAVITY
    beyond = np.where(total > weight, 1.0 - weight / np.where(total > 0, total, 1.0), 0.0)
    dt = float(np.median(np.diff(log.t))) if len(log.t) > 1 else 0.0
    legs, thrust = float(np.sum(feet * beyond) * dt), float(np.sum(fans * beyond) * dt)
    out.update(takeoff_leg_impulse_ns=round(legs, 3), takeoff_thrust_impulse_ns=round(thrust, 3),
               takeoff_leg_share=round(legs / (legs + thrust), 3) if legs + thrust > 0 else None)
    return out


def landed_beyond(log, landed: float, far_face: float) -> bool:
    """Both feet's first touchdowns after ``landed`` (s) are past the box's far face (x, m), by MuJoCo's contacts."""
    for i in range(2):
        down = np.where((log.t >= landed) & (log.foot_force[:, i, 2] > CONTACT_FORCE_N))[0]
        if not len(down) or log.foot_pos[down[0], i, 0] <= far_face:
            return False
    return True
