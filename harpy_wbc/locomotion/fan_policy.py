"""Fans on demand: the fans idle until a push, and (optionally) sleep again once the walk is calm.

Asleep, the MPC plans no thrust and the QP's collective is capped at zero. An impulse the disturbance observer sees
(a push), or a low-passed velocity error above :data:`FANS_WAKE_SPEED`, wakes them. With ``sleep_after`` (s), once the
heading-frame velocity error, low-passed over :data:`FANS_CALM_TIME`, has stayed under :data:`FANS_CALM_SPEED` that
long, their collective winds down linearly over ``sleep_ramp`` (s) from what it was, and they are asleep again. A fan
failure's handler, once it has found one, owns the fans instead.
"""

from __future__ import annotations

import numpy as np

from harpy_wbc.world.constants import GRAVITY

# calm is the heading-frame velocity error, low-passed over 0.5 s (about a left-right stride of the legs' gait, so the
# sway averages out), under 0.15 m/s
FANS_CALM_TIME = 0.5  # s
FANS_CALM_SPEED = 0.15  # m/s
# ... and asleep (with sleep_after), a low-passed error above 0.3 m/s wakes them: the legs are losing the walk
FANS_WAKE_SPEED = 0.3  # m/s


class FansOnDemand:
    """The fans' sleep and wake-up (``enabled``: fans on demand at all; ``mass`` the robot's, kg)."""

    def __init__(self, enabled: bool, sleep_after: float | None, sleep_ramp: float, mass: float):
        self.enabled, self.sleep_after, self.sleep_ramp, self.mass = enabled, sleep_after, sleep_ramp, mass
        self.wakes: list[tuple[float, float | None]] = []  # (woken, asleep again or None), s
        self._calm_error = np.zeros(2)  # m/s, heading frame: the low-passed velocity error the sleep waits on
        self._calm_since: float | None = None  # s, since when it has been below FANS_CALM_SPEED
        self._calm_tick: float | None = None  # s, the last tick it was filtered
        self._winding: tuple[float, float] | None = None  # (s, N): when the fans began to wind down, and their thrust

    @property
    def asleep(self) -> bool:
        """Before an impulse has woken the fans (or after they slept again); never without ``enabled``."""
        return self.enabled and not (self.wakes and self.wakes[-1][1] is None)

    def awake_time(self, now: float | None) -> float:
        """How long (s) the fans have been awake, up to ``now`` (s)."""
        return sum((now if asleep is None else asleep) - woken for woken, asleep in self.wakes)

    def wake(self, t: float, fan_max: np.ndarray, max_thrust: float) -> None:
        """An impulse or a drift at ``t`` (s): both fans may be planned again (``fan_max``, the MPC's per-fan bound, set
        to ``max_thrust``, N; one that died meanwhile is found next tick); a wind-down stops."""
        if not (self.asleep or self._winding is not None):  # awake already (a failed fan's zero is kept)
            return
        if self.asleep:
            self.wakes.append((t, None))
        self._winding, self._calm_since = None, None
        fan_max[:] = max_thrust

    def update(self, t: float, velocity_error, thrust_now: float, failure_found: bool, refs, fan_max: np.ndarray,
               max_thrust: float) -> None:
        """Each walking tick: ``velocity_error`` the heading-frame velocity error (m/s; only read with
        ``sleep_after``), ``thrust_now`` the fans' thrust together (N), ``failure_found`` a fan failure's handler owns
        the fans; caps ``refs.max_thrust_fraction`` and the MPC's ``fan_max`` (N) while asleep or winding down."""
        if self.sleep_after is not None:  # the error only the sleep and its drift wake read
            dt = 0.0 if self._calm_tick is None else t - self._calm_tick
            self._calm_tick = t
            self._calm_error += min(dt / FANS_CALM_TIME, 1.0) * (velocity_error - self._calm_error)
            speed_error = float(np.linalg.norm(self._calm_error))
            if speed_error > FANS_WAKE_SPEED and not failure_found:  # drifting
                self.wake(t, fan_max, max_thrust)
        if self.asleep:
            refs.max_thrust_fraction = 0.0
            return
        if self.sleep_after is None or failure_found:  # a failed fan's handler owns the fans
            return
        if self._winding is None:
            calm = speed_error < FANS_CALM_SPEED
            self._calm_since = (self._calm_since if self._calm_since is not None else t) if calm else None
            if self._calm_since is not None and t - self._calm_since >= self.sleep_after:
                self._winding = (t, thrust_now)
        if self._winding is not None:
            ramp = max(0.0, 1.0 - (t - self._winding[0]) / self.sleep_ramp)
            fan_max[:] = ramp * max_thrust
            refs.max_thrust_fraction = ramp * self._winding[1] / (self.mass * GRAVITY) + 1e-3 * ramp
            if ramp == 0.0:  # asleep again
                self.wakes[-1] = (self.wakes[-1][0], t)
                self._winding = None
                refs.max_thrust_fraction = 0.0
