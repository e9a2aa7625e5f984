r"""Ducted-fan thrusters as the plant sees them: one-way thrust, spin-up lag, a slew-limited gimbal, failure.

Each fan follows its command through a first-order lag, :math:`\dot f = (f_{cmd} - f) / \tau`
(``thruster.time_constant``), with the command clipped to ``[min_thrust, max_thrust]``. A failed fan
gives no force from its failure time on. The force acts at the thruster frame's origin along its +z
axis tilted by the gimbal angle about the frame's y axis. The gimbal is a servo: its angle moves toward
the commanded one (clipped to ``+/-gimbal_range``) at most at ``gimbal_rate`` (rad/s).
"""

from __future__ import annotations

import math

import numpy as np

from harpy_wbc.errors import ParameterError


class ThrusterBank:
    """The two fans ``[left, right]``: lagged, clipped, failable thrust (N)."""

    def __init__(self, max_thrust: float, time_constant: float, gimbal_range: float, min_thrust: float = 0.0,
                 gimbal_rate: float = math.inf):
        if not time_constant >= 0:
            raise ParameterError(f"thruster time constant must be >= 0 s, got {time_constant!r}")
        if not gimbal_rate > 0:
            raise ParameterError(f"gimbal rate must be > 0 rad/s, got {gimbal_rate!r}")
        self.gimbal_rate = float(gimbal_rate)
        self.gimbal = np.zeros(2)  # rad, the gimbals' angles now
        self.min_thrust = float(min_thrust)
        self.max_thrust = float(max_thrust)
        self.time_constant = float(time_constant)
        self.gimbal_range = float(gimbal_range)
        self.thrust = np.zeros(2)
        self.failed = np.zeros(2, dtype=bool)
        self.failure_time = [math.inf, math.inf]

    def fail(self, side: str, time: float) -> None:
        """Make a fan stop at ``time`` (s)."""
        if side not in ("left", "right"):
            raise ParameterError(f"thruster side must be 'left' or 'right', got {side!r}")
        self.failure_time[0 if side == "left" else 1] = float(time)

    def clip_command(self, command) -> list[float]:
        """The command as the ESCs can follow it (N per fan, plain floats: this runs every physics step): finite
        values only, within the thrust range."""
        lo, hi = self.min_thrust, self.max_thrust
        return [min(max(c, lo), hi) if math.isfinite(c) else min(max(0.0, lo), hi)
                for c in np.asarray(command, dtype=float).reshape(2).tolist()]

    def step(self, command, t: float, dt: float) -> np.ndarray:
        """Advance the fans by ``dt`` seconds toward ``command`` (N); returns the thrust now (N)."""
        cmd = self.clip_command(command)
        thrust = self.thrust.tolist()
        if self.time_constant == 0:
            thrust = cmd
        else:
            a = 1.0 - math.exp(-dt / self.time_constant)  # exact for a constant command over dt
            thrust = [x + a * (c - x) for x, c in zip(thrust, cmd)]
        failed = [t >= self.failure_time[0], t >= self.failure_time[1]]
        self.failed = np.array(failed)
        self.thrust = np.array([0.0 if f else x for f, x in zip(failed, thrust)])
        return self.thrust.copy()

    def step_gimbal(self, command, dt: float) -> np.ndarray:
        """Move the gimbals by ``dt`` seconds toward ``command`` (rad; a non-finite entry holds its gimbal), at most
        ``gimbal_rate dt``; returns the angles now (rad)."""
        g_max, step = self.gimbal_range, self.gimbal_rate * dt
        angles = self.gimbal.tolist()
        for j, c in enumerate(np.asarray(command, dtype=float).reshape(2).tolist()):
            target = min(max(c, -g_max), g_max) if math.isfinite(c) else angles[j]
            angles[j] += min(max(target - angles[j], -step), step)
        self.gimbal = np.array(angles)
        return self.gimbal.copy()

    def direction(self, rotation: np.ndarray, gimbal: float) -> np.ndarray:
        """World thrust direction for a thruster frame rotation and a gimbal angle (clipped to range)."""
        g = float(gimbal) if math.isfinite(gimbal) else 0.0
        g = min(max(g, -self.gimbal_range), self.gimbal_range)
        return rotation @ np.array([math.sin(g), 0.0, math.cos(g)])
