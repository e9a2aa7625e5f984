"""The walker's components on their own: the speed integral's anti-windup, the observer's impulse rule, fans on demand."""

import numpy as np
import pytest

from harpy_wbc.locomotion.fan_policy import FansOnDemand
from harpy_wbc.locomotion.observer import DisturbanceObserver, SpeedIntegral
from harpy_wbc.wbc.problem import References


def test_the_speed_integral_integrates_and_does_not_wind_up_past_its_bound():
    integral = SpeedIntegral(gain=1.0, max_bias=0.4, fraction=0.5, floor=0.05)
    assert integral.update(error=0.1, command=0.5, dt=0.5) == pytest.approx(0.05)  # k e dt, inside the bound
    for _ in range(100):
        integral.update(error=0.1, command=0.5, dt=0.5)
    assert integral.bias == pytest.approx(0.05 + 0.5 * 0.5)  # floor + fraction x command, not 5 m/s
    assert integral.update(error=-0.2, command=0.5, dt=0.5) == pytest.approx(0.3 - 0.1)  # it may always shrink
    assert SpeedIntegral(1.0, 0.1, 0.5, 0.05).update(1.0, 2.0, 1.0) == pytest.approx(0.1)  # max_bias caps it


def test_the_observer_learns_a_lasting_residual_and_not_an_impulse():
    observer = DisturbanceObserver(time_constant=0.3, impulse=30.0)
    model = np.zeros(2)
    dt, v = 0.002, np.zeros(2)
    observer.update(0.0, v, model)
    for k in range(1, 2000):  # a steady 1 m/s^2 the model does not explain: the estimate converges to it
        v = v + np.array([1.0, 0.0]) * dt
        assert not observer.update(k * dt, v, model)
    assert observer.value[0] == pytest.approx(1.0, rel=1e-3) and abs(observer.value[1]) < 1e-9
    learnt = observer.value.copy()
    assert observer.update(2000 * dt, v + np.array([0.0, 0.25]), model)  # 125 m/s^2 in one tick: a push
    np.testing.assert_array_equal(observer.value, learnt)


def test_fans_on_demand_sleep_until_woken_and_count_their_awake_time():
    fans = FansOnDemand(enabled=True, sleep_after=None, sleep_ramp=1.0, mass=4.0)
    fan_max = np.zeros(2)
    refs = References(com=np.zeros(3))
    fans.update(1.0, None, 0.0, False, refs, fan_max, 53.0)
    assert fans.asleep and refs.max_thrust_fraction == 0.0 and np.all(fan_max == 0.0)
    fans.wake(2.0, fan_max, 53.0)
    refs = References(com=np.zeros(3))
    fans.update(2.5, None, 0.0, False, refs, fan_max, 53.0)
    assert not fans.asleep and refs.max_thrust_fraction is None and np.all(fan_max == 53.0)
    assert fans.awake_time(3.0) == pytest.approx(1.0) and fans.wakes == [(2.0, None)]
    assert not FansOnDemand(False, None, 1.0, 4.0).asleep  # without fans on demand the fans never sleep


def test_a_fan_failures_gait_reaches_the_walkers_components():
    from harpy_wbc.locomotion.walker import Walker, WalkerConfig
    from harpy_wbc.model.robot import load_harpy
    from harpy_wbc.wbc.state import RobotState

    robot = load_harpy()
    walker = Walker(robot, WalkerConfig(on_fan_failure={"observer_time": 0.0, "speed_integral_gain": 0.0,
                                                        "fans_on_demand": True}))
    state = RobotState(robot).update(robot.q_neutral, np.zeros(robot.model.nv))
    walker(0.0, state)  # sets the walker up on its first tick
    assert walker.observer.time_constant > 0 and walker.speed_integral.gain > 0 and not walker.fan_policy.enabled
    walker._on_fan_failure((True, False))
    assert walker.observer.time_constant == 0.0 and walker.speed_integral.gain == 0.0 and walker.fan_policy.enabled
