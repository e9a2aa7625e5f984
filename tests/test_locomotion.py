"""Locomotion: the walker's pieces against closed forms, and shortened scenario runs judged from MuJoCo."""

from __future__ import annotations

import numpy as np
import pytest

from harpy_wbc import scenarios
from harpy_wbc.errors import ParameterError
from harpy_wbc.locomotion import presets
from harpy_wbc.locomotion.walker import Walker, WalkerConfig
from harpy_wbc.model.robot import load_harpy
from harpy_wbc.mpc.lip_mpc import LipMpc, MpcConfig
from harpy_wbc.reduced.lip import ThrusterLip
from harpy_wbc.scenarios.runner import run_setup
from harpy_wbc.world.terrain import Terrain
from harpy_wbc.wbc.controller import FanMonitor


def test_walker_config_rejects_bad_values():
    with pytest.raises(ParameterError, match="speed"):
        WalkerConfig(speed=5.0)
    with pytest.raises(ParameterError, match="swing_time"):
        WalkerConfig(swing_time=0.0)
    with pytest.raises(ParameterError, match="first_stance"):
        WalkerConfig(first_stance="middle")
    with pytest.raises(ParameterError, match="yaw_rate_gain"):
        WalkerConfig(yaw_rate_gain=0.0)
    with pytest.raises(ParameterError, match="speed_bias_fraction"):
        WalkerConfig(speed_bias_fraction=-0.5)
    with pytest.raises(ParameterError, match="heading_follow"):
        WalkerConfig(heading_follow=1.5)
    with pytest.raises(ParameterError, match="speed_rate"):
        WalkerConfig(speed_rate=0.0)
    with pytest.raises(ParameterError, match="roll_release_time"):
        WalkerConfig(roll_release_time=-0.1)
    with pytest.raises(ParameterError, match="dtt"):  # the MPC's own fields only, not one the walk sets
        WalkerConfig(mpc={"dtt": 0.05})
    with pytest.raises(ParameterError, match="step_time"):
        WalkerConfig(mpc={"step_time": 0.3})


def test_the_walkers_mpc_takes_its_mpc_fields():
    walker = Walker(load_harpy(), WalkerConfig(mpc={"dt": 0.05, "horizon": 30}))
    assert (walker.mpc_config.dt, walker.mpc_config.horizon) == (0.05, 30)
    assert walker.mpc_config.step_time == pytest.approx(0.3)  # still the gait's swing and double support


def test_fans_behind_the_com_shift_the_pivot_back():
    """Lift F at a longitudinal offset e moves the LIP's pivot by F e / (m g_eff) (here e < 0: back)."""
    lip = ThrusterLip(mass=4.0, z_c=0.5, arm=0.26, fan_x=-0.025)
    f = 10.0
    g_eff = 9.81 - 2 * f / 4.0
    np.testing.assert_allclose(lip.pivot_shift(f, f)[0], 2 * f * -0.025 / (4.0 * g_eff))
    # over a fixed foot the CoM then accelerates forward, as omega^2 (c - p')
    a = lip.acceleration([0.0, 0.0], [0.0, 0.0], f, f)
    assert a[0] > 0


def test_a_forward_fan_push_moves_the_pivot_back_by_the_fans_height_above_the_foot():
    """Checked against the rigid body's own balance: where the LIP comes to rest, the point foot's force
    (-F_x, m g - T) and the fans' (F_x, T) at (e, h) from the CoM sum to zero force and zero moment about it."""
    m, z_c, e, h = 4.0, 0.5, -0.025, 0.19
    lip = ThrusterLip(mass=m, z_c=z_c, arm=0.26, fan_x=e, fan_height=h)
    f, push = 8.0, 3.0  # N per fan, N forward
    rest = -lip.pivot_shift(f, f, push)[0]  # the foot this far ahead of the CoM: no acceleration
    np.testing.assert_allclose(lip.acceleration([0.0, 0.0], [rest, 0.0], f, f, push), 0.0, atol=1e-12)
    foot_force = np.array([-push, m * lip.g - 2 * f])  # (x, z), N
    moment = (-z_c) * foot_force[0] - rest * foot_force[1] + (h * push - e * 2 * f)  # r_z F_x - r_x F_z, about y
    assert abs(moment) < 1e-9
    # so the pivot's lag behind the foot is (z_c + h) tan(phi), whatever the lift: phi = atan(push / foot load)
    phi = np.arctan(push / foot_force[1])
    np.testing.assert_allclose(rest - (-lip.pivot_shift(f, f)[0]), (z_c + h) * np.tan(phi))


def test_the_uphill_push_keeps_the_feet_inside_the_pyramid_and_the_gimbals_inside_their_cone():
    """On 30 deg with mu = 0.7 and the QP's 10 % margin the pyramid allows atan(0.445) = 24 deg: the push leans the
    feet's force 14 deg back from the vertical, 16 deg from the normal, 8 deg inside; the lift that
    push_collective_fraction asks for lets the gimbals (+/-0.5 rad) tilt that far with 30 % to spare."""
    import math

    from harpy_wbc.locomotion.slope_push import PUSH_COLLECTIVE_MARGIN, push_angle, push_collective_fraction
    from harpy_wbc.wbc.problem import inscribed_friction

    mu = inscribed_friction(0.7, 0.1)
    assert mu == pytest.approx(0.7 * 0.9 / math.sqrt(2.0))
    phi = push_angle(math.radians(30.0), mu, math.radians(8.0))
    pyramid = math.atan(0.7 * 0.9 / math.sqrt(2.0))
    assert math.degrees(pyramid - (math.radians(30.0) - phi)) == pytest.approx(8.0)
    assert push_angle(math.radians(15.0), mu, math.radians(8.0)) == 0.0  # friction alone suffices
    share = push_collective_fraction(phi, 0.5)
    lift = share / PUSH_COLLECTIVE_MARGIN  # of m g, without the margin
    push = math.tan(phi) * (1.0 - lift)  # of m g: the feet's load times tan(phi)
    assert push == pytest.approx(math.tan(0.5) * lift)  # exactly at the gimbals' stop without the margin


def test_walker_rejects_a_roll_out_of_range():
    with pytest.raises(ParameterError, match="max_roll"):
        WalkerConfig(max_roll=0.8)
    with pytest.raises(ParameterError, match="roll_gain"):
        WalkerConfig(roll_gain=-0.1)


@pytest.mark.parametrize("roll_gain", [0.3, 0.0])
def test_with_the_fans_a_sideways_push_is_caught_by_rolling_the_thrust(roll_gain):
    """A 3 N s push to the left while stepping in place, which the fans cannot help with without the torso's roll (their
    gimbals only pitch): the torso now rolls against the lateral velocity and tilts the thrust with it (MuJoCo's
    state: recovered, no command over its limits, and in the half second after the push the torso rolled more than
    5 deg the way that tilts the thrust to the right). With ``roll_gain`` 0 the same push is not recovered."""
    scenario = scenarios.get_scenario("push")
    params = scenario.resolve({"impulse_ns": 3.0, "direction_deg": 90.0, "push_time": 3.0})
    setup = scenario.build(params, 0)
    setup.controller.walker.cfg.roll_gain = roll_gain
    m, log = (lambda r: (r.metrics, r.log))(run_setup(setup, "push", params, 7.0, 0))
    assert m["limit_violations"] == 0
    if roll_gain == 0.0:
        assert not m["recovered"], m
        return
    assert m["recovered"], m
    after = (log.t > 3.0) & (log.t < 3.5)
    assert np.max(log.imu_true_rpy[after, 0]) > np.radians(5.0)  # a positive roll tilts the thrust toward -y


def test_walker_rejects_a_push_without_friction():
    with pytest.raises(ParameterError, match="push_margin"):
        WalkerConfig(push_margin=0.1)
    with pytest.raises(ParameterError, match="plan_friction"):
        WalkerConfig(plan_friction=-0.5)


def test_mpc_keeps_the_com_lead_over_its_pivots_within_the_lean_window():
    """The friction window bounds x_k - p_k at the end of every sample a planned foothold carries."""
    lip = ThrusterLip(mass=4.0, z_c=0.5, arm=0.26)
    state, t_rem = np.array([0.0, 0.05, 0.9, 0.0]), 0.15  # walking fast: the free plan leads its pivots far
    leads = {}
    for window in (None, (-0.5, 0.04)):
        mpc = LipMpc(lip, MpcConfig(form="nonlinear", max_collective_fraction=0.0))
        plan = mpc.solve(state, [0.0, 0.1], "left", t_rem, velocity_ref=(0.9, 0.0), lean_window=window)
        assert plan.ok, plan.info
        sched = mpc.schedule(t_rem)
        carried = sched > 0
        pivots = plan.footholds[np.maximum(sched - 1, 0), 0]
        leads[window] = (plan.com[:, 0] - pivots)[carried]
    assert leads[None].max() > 0.06  # the window binds
    assert leads[(-0.5, 0.04)].max() <= 0.04 + 1e-6


def test_mpc_terminal_target_keeps_the_lateral_gait_going():
    """Stepping in place, the pendulum sways between feet +/- w; on that orbit the capture point lands
    2 w / (e^{wT} + 1) inside each new foot. Started on the orbit, a plan with that terminal target keeps the CoM
    on its path; one asking for the capture point on the last foot brings the CoM to rest over it."""
    import math

    lip = ThrusterLip(mass=4.0, z_c=0.5, arm=0.26)
    step, width = 0.25, 0.1
    w = lip.omega()
    inside = 2 * width / (math.exp(w * step) + 1)
    end = {}
    for flag in (True, False):
        mpc = LipMpc(lip, MpcConfig(form="nonlinear", step_time=step, max_collective_fraction=0.0, nominal_width=width,
                                    min_width=0.04, max_width=0.2, lateral_gait_offset=flag, w_velocity_lateral=0.0))
        plan = mpc.solve([0.0, 0.0, 0.0, w * (width - inside)], [0.0, width], "left", step, lane=0.0)
        assert plan.ok, plan.info
        end[flag] = abs(plan.com[-1, 1])
    assert end[True] < 0.04 < 0.06 < end[False], end


def test_mpc_disturbance_is_a_pivot_shift():
    """A constant disturbance acceleration d in the MPC's rollout equals moving every pivot by -d / omega^2."""
    lip = ThrusterLip(mass=4.0, z_c=0.5, arm=0.26)
    mpc = LipMpc(lip, MpcConfig(form="nonlinear"))
    N = mpc.N
    x0 = np.array([0.0, 0.0, 0.3, 0.0])
    piv = np.zeros(2 * N)
    thr = np.zeros(2 * N)
    d = np.array([0.4, -0.2])
    w2 = lip.omega() ** 2
    with_d = np.array(mpc._rollout(np.concatenate([x0, d]), piv, thr)).ravel()
    shifted = np.concatenate([np.full(N, -d[0] / w2), np.full(N, -d[1] / w2)])
    moved = np.array(mpc._rollout(np.concatenate([x0, [0.0, 0.0]]), piv + shifted, thr)).ravel()
    np.testing.assert_allclose(with_d, moved, atol=1e-12)


def test_fan_monitor_finds_a_dead_fan_and_spares_a_healthy_one():
    beta = np.exp(-0.002 / 0.1)
    monitor = FanMonitor(beta)
    thrust = np.array([10.0, 10.0])
    for k in range(200):  # both fans follow a 20 N command through their lag; the left dies at tick 100
        command = np.array([20.0, 20.0])
        monitor.update(k * 0.002, thrust, command)
        thrust = beta * thrust + (1 - beta) * command
        if k >= 100:
            thrust[0] = 0.0
    assert monitor.failed == [True, False]
    assert monitor.failure_time[0] == pytest.approx(101 * 0.002 + 9 * 0.002, abs=0.003)


def test_fan_monitor_finds_a_fan_that_died_at_rest_when_it_is_commanded_up():
    """A fan dead at 0 N and then commanded to 53 N falls short of its lag model by only (1 - beta) 53 = 1.06 N a tick:
    re-synchronised to the measurement each tick, the model never got 2 N ahead (and the failure was missed)."""
    beta = np.exp(-0.002 / 0.1)
    monitor = FanMonitor(beta)
    for k in range(100):  # both fans idle at 0 N until tick 50, then commanded to full; the left makes nothing
        command = np.array([53.0, 53.0]) if k >= 50 else np.zeros(2)
        thrust = np.array([0.0, 53.0 * (1.0 - beta ** max(k - 50, 0))])
        monitor.update(k * 0.002, thrust, command)
    assert monitor.failed == [True, False]
    assert monitor.failure_time[0] == pytest.approx(0.002 * (50 + 2 + 10), abs=0.005)


def test_slope_contact_frames_turn_with_the_ground():
    terrain = Terrain(slope_deg=20.0, slope_start_x=0.5)
    np.testing.assert_allclose(terrain.normal_rotation(0.0), np.eye(3))
    R = terrain.normal_rotation(1.0)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    # the normal is perpendicular to the slope's surface direction
    along = np.array([np.cos(np.radians(20)), 0.0, np.sin(np.radians(20))])
    assert abs(R[:, 2] @ along) < 1e-12 and R[2, 2] > 0
    assert terrain.height(1.5) == pytest.approx(np.tan(np.radians(20.0)))


def _check_common(m):
    assert m["limit_violations"] == 0, m
    assert not m["fell"], m


def test_walk_holds_its_commanded_speed():
    m = scenarios.run("walk", {"speed": 0.3}, duration=6.0).metrics
    _check_common(m)
    assert m["success"], m
    assert m["max_foot_slip_m"] < 0.02, m  # the slip goal while walking
    assert m["thrust_energy_j"] > 0 and m["cost_of_transport"] is not None


def test_a_fast_walk_goes_lower_and_keeps_its_speed():
    """At 1.0 m/s from the standing height the walk fell at 3.7 s (the knee on its straight-leg stop)."""
    m = scenarios.run("walk", {"speed": 1.0}, duration=6.0).metrics
    _check_common(m)
    assert m["success"] and not m["fell"], m
    assert abs(m["mean_speed_mps"] - 1.0) <= 0.2, m


def test_push_with_the_fans_is_recovered():
    m = scenarios.run("push", {"impulse_ns": 4.0, "push_time": 2.0}, duration=4.5).metrics
    _check_common(m)
    assert m["recovered"] and m["success"], m


def test_a_push_does_not_wind_up_the_speed_integral():
    """Stepping in place, a 4 N s push forward: while the robot runs on, the speed integral stays within its bound at a
    zero command (0.05 m/s), and in the last second the robot is at rest (MuJoCo's state). Unbounded, it wound to
    -0.39 m/s, and the robot walked backward after it had stopped: 0.36 m/s in the last second, not recovered."""
    scenario = scenarios.get_scenario("push")
    params = scenario.resolve({"impulse_ns": 4.0, "push_time": 3.0})
    setup = scenario.build(params, 0)
    walker, bias = setup.controller.walker, []
    result = run_setup(setup, "push", params, 7.0, 0, observer=lambda m, plant: bias.append(walker.speed_bias))
    m = result.metrics
    _check_common(m)
    assert max(abs(b) for b in bias) <= 0.05 + 1e-12
    assert m["recovered"] and m["end_speed_mps"] < 0.3, m


def test_the_legs_alone_recover_a_sideways_push():
    """Legs-only stepping (no thrust at all, the capture point's steps) catches a 1 N s push to the left, judged
    from MuJoCo's state over the last second."""
    m = scenarios.run("push", {"impulse_ns": 1.0, "direction_deg": 90.0, "thrusters": False, "push_time": 2.0},
                      duration=5.0).metrics
    _check_common(m)
    assert m["thrust_energy_j"] == 0.0
    assert m["recovered"] and m["success"], m


def test_walking_on_the_legs_alone_takes_the_legs_only_gait():
    """``walk --set thrusters=off`` used the fans' 0.25 s swings and fell within 5 s stepping in place; with the walk's
    default ``swing_time`` (0: the gait's own) it now steps on the legs-only gait's 0.21 s swings and stays up (MuJoCo's
    state), and a swing time below the range is refused by name."""
    m = scenarios.run("walk", {"thrusters": False, "speed": 0.0}, duration=8.0).metrics
    _check_common(m)
    assert m["thrust_energy_j"] == 0.0
    assert m["success"] and not m["fell"] and m["steps"] > 25, m
    with pytest.raises(ParameterError, match="swing_time"):
        scenarios.run("walk", {"swing_time": 0.1}, duration=0.1)


def test_the_legs_alone_walk_from_rest_with_longer_double_supports_and_a_gentle_start(monkeypatch):
    """``walk --set thrusters=off`` at 0.5 m/s fell 0.8 s into the walk on the in-place gait (0.03 s double supports,
    the whole speed at once). Walking, the legs alone take 0.05 s double supports and speed up at 0.5 m/s^2 (MuJoCo's
    state: no fall, the base's mean speed over the last 3 s within 20 % of the command, the fans never used), and
    without the two they fall."""
    params = {"thrusters": False, "speed": 0.5}
    r = scenarios.run("walk", params, duration=6.0)
    m = r.metrics
    _check_common(m)
    assert m["thrust_energy_j"] == 0.0 and not m["fell"], m
    assert abs(np.mean(r.log.v[r.log.t > 3.0, 0]) - 0.5) <= 0.1
    monkeypatch.setattr(presets, "LEGS_WALKING_DOUBLE_SUPPORT", presets.LEGS_ONLY_GAIT["double_support_time"])
    monkeypatch.setattr(presets, "LEGS_SPEED_RATE", 1e3)
    assert scenarios.run("walk", params, duration=6.0).metrics["fell"]


def test_a_walk_along_a_heading_starts_facing_it():
    """``walk --set heading_deg=90`` used to start facing +x: the legs alone then turned the torso 67 deg in 0.3 s
    standing and fell at 2.5 s. The walk now starts facing its heading (MuJoCo's state: the base's yaw is 90 deg at
    the start, no fall on the legs alone, and over the last 3 s it moves along +y at the command within 20 %, and
    hardly along x)."""
    r = scenarios.run("walk", {"thrusters": False, "speed": 0.5, "heading_deg": 90.0}, duration=6.0)
    m, log = r.metrics, r.log
    _check_common(m)
    x, y, z, w = log.q[0, 3:7]
    assert np.degrees(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))) == pytest.approx(90.0, abs=1e-6)
    assert not m["fell"], m
    late = log.t > 3.0
    moved = log.q[late][-1, :2] - log.q[late][0, :2]
    duration = log.t[late][-1] - log.t[late][0]
    assert abs(moved[1] / duration - 0.5) <= 0.1 and abs(moved[0]) < 0.15, moved


def test_walker_speeds_up_at_its_speed_rate():
    """The speed command is 0 at ``start_time`` and rises at ``speed_rate`` to ``speed`` (closed form, read
    from the walker while it walks on the legs alone)."""
    params = {"thrusters": False, "speed": 0.5}
    sc = scenarios.get_scenario("walk")
    setup = sc.build(sc.resolve(params), 0)
    walker, seen = setup.controller.walker, []
    run_setup(setup, "walk", sc.resolve(params), 2.0, 0, observer=lambda m, plant: seen.append((m.t, walker.speed_command)))
    start, rate = walker.cfg.start_time, walker.cfg.speed_rate
    walking = [(t, v) for t, v in seen if t > start + 0.01]
    assert walking and all(abs(v - min(0.5, rate * (t - start))) < 0.01 for t, v in walking), walking[:5]


def test_after_a_fan_failure_the_torsos_roll_eases_back_to_level():
    """The torso's roll against the lateral velocity (``roll_gain``) stops at a fan failure: from the failure found on,
    its reference eases linearly back to level over ``roll_release_time`` (0.3 s) instead of snapping back (read from
    the walker tick by tick), and the robot stands (MuJoCo's state). With instant gimbals this
    failure (left fan at 2.125 s, 0.5 m/s) never stood when the roll snapped back; on the servo-driven gimbals no
    failure of the sweep's 28 at 0.5 m/s falls either way, so the ease is tested as the law it is."""
    params = {"fail": "left", "fail_time": 2.125, "speed": 0.5}
    sc = scenarios.get_scenario("thruster-failure")
    setup = sc.build(sc.resolve(params), 0)
    walker, seen = setup.controller.walker, []
    m = run_setup(setup, "thruster-failure", sc.resolve(params), 4.5, 0,
                  observer=lambda meas, plant: seen.append((walker._last_t, walker.roll, walker._failure_time))).metrics
    assert m["limit_violations"] == 0
    assert not m["fell"] and m["stood_after_s"] is not None, m
    found = next(f for _, _, f in seen if f is not None)
    roll0 = walker._failure_roll  # the roll when the failure was found, eased from there
    release = walker.cfg.roll_release_time
    assert abs(roll0) > 0.005, roll0  # (a roll to release)
    after = [(t - found, r) for t, r, f in seen if f is not None and t > found]  # (t: the tick the walker ran)
    assert all(abs(r - roll0 * max(1.0 - dt / release, 0.0)) < 1e-9 for dt, r in after if dt < release + 0.05), after[:5]


def test_standing_on_one_fan_its_lift_is_capped_so_the_springs_keep_up():
    """Standing on one fan, the survivor lifts at most :data:`~harpy_wbc.locomotion.two_foot_stand.HALT_MAX_LIFT_FRACTION`
    (0.25) of the weight: its roll torque then asks the feet's centre of pressure no further than the ankle springs
    move the load. With instant gimbals this failure (left fan at 2.5625 s, stepping in place)
    tipped over with a cap of 0.3; on the servo-driven gimbals none of the sweep's 28 at 0 m/s falls with either cap,
    so the cap is tested on MuJoCo's thrust while the robot stands."""
    import harpy_wbc.locomotion.two_foot_stand as stand_module

    params = {"fail": "left", "fail_time": 2.5625, "speed": 0.0}
    r = scenarios.run("thruster-failure", params, duration=6.0)
    m, log = r.metrics, r.log
    assert m["limit_violations"] == 0
    assert not m["fell"] and m["stood_after_s"] is not None, m
    standing = log.t > params["fail_time"] + m["stood_after_s"] + 0.5  # (the survivor's lag: 0.1 s)
    weight = r.setup.plant.robot.mass * 9.81
    assert np.max(log.thrust[standing, 1]) <= stand_module.HALT_MAX_LIFT_FRACTION * weight + 0.05, np.max(log.thrust[standing, 1])
    assert np.max(log.thrust[standing, 1]) > 1.0  # (it lifts)


def test_with_fans_on_demand_the_fans_idle_until_the_push_and_then_catch_it():
    """``push --set fans_on_demand=on``: stepping in place on the legs' gait the fans make no thrust (MuJoCo's fans,
    under 0.05 N) until the walker's observer sees the push; it wakes them within 10 ms, and the 3 N s forward push,
    which the legs alone do not survive, is recovered. Without thrusters the key is refused by name."""
    params = {"impulse_ns": 3.0, "direction_deg": 0.0, "push_time": 3.0}
    r = scenarios.run("push", {**params, "fans_on_demand": True}, duration=7.0)
    m, log = r.metrics, r.log
    _check_common(m)
    assert np.all(log.thrust[log.t < 3.0] < 0.05), log.thrust[log.t < 3.0].max()
    assert 3.0 <= m["fans_woken_s"] <= 3.01, m["fans_woken_s"]
    assert m["recovered"] and np.max(log.thrust[log.t > 3.0]) > 5.0, m
    assert not scenarios.run("push", {**params, "thrusters": False}, duration=7.0).metrics["recovered"]
    with pytest.raises(ParameterError, match="fans_on_demand"):
        scenarios.run("push", {"thrusters": False, "fans_on_demand": True}, duration=0.1)


def test_walking_with_fans_on_demand_the_legs_walk_and_a_push_wakes_the_fans():
    """``walk --set fans_on_demand=on``: at 0.5 m/s the legs walk with the fans idle (MuJoCo's fans under 0.05 N, no
    fan energy). Pushed forward by 3 N s at 3 s (``push --set speed=0.5``), which the legs alone never recovered
    walking (0 of 8 cases in ``benchmarks/push_ratio.py --speed 0.5``), the observer wakes the fans within 10 ms and
    the walk goes on within 0.3 m/s of its velocity. Above the legs' measured 0.75 m/s the key is refused by name."""
    r = scenarios.run("walk", {"speed": 0.5, "fans_on_demand": True}, duration=5.0)
    _check_common(r.metrics)
    assert r.metrics["fans_woken_s"] is None, r.metrics
    assert abs(np.mean(r.log.v[r.log.t > 3.0, 0]) - 0.5) <= 0.1  # walking (the mean since the start has its speed-up)
    assert np.all(r.log.thrust < 0.05) and r.metrics["thrust_energy_j"] < 1.0, r.metrics
    params = {"speed": 0.5, "impulse_ns": 3.0, "direction_deg": 0.0, "push_time": 3.0}
    # after the push the walk slows to about 0.3 m/s and is back to 0.4 by 7 s (measured: the end error over 6-7 s read
    # 0.13-0.30 m/s with one MPC solve over budget or none), so the run is 9 s long (0.13 over 8-9 s)
    r = scenarios.run("push", {**params, "fans_on_demand": True}, duration=9.0)
    m, log = r.metrics, r.log
    _check_common(m)
    assert np.all(log.thrust[log.t < 3.0] < 0.05), log.thrust[log.t < 3.0].max()
    assert 3.0 <= m["fans_woken_s"] <= 3.01 and m["recovered"], m
    assert np.mean(log.v[log.t > 8.0, 0]) > 0.3  # walking on, not standing
    assert not scenarios.run("push", {**params, "thrusters": False}, duration=7.0).metrics["recovered"]
    with pytest.raises(ParameterError, match="fans_on_demand"):
        scenarios.run("walk", {"speed": 1.0, "fans_on_demand": True}, duration=0.1)


def test_woken_fans_sleep_again_once_the_walk_is_calm():
    """``fans_sleep_after_s=1``: the woken fans go back to sleep after 1 s of calm. Pushed forward by 2 N s while
    walking at 0.5 m/s, the fans wake at the push, wind down within 4 s of it and stay asleep (MuJoCo's fans under 0.05 N
    over the last 2 s), and the legs walk on without falling. The key is refused without fans on demand. (Pushed
    sideways, 90 and 45 deg, the fans wake a second time on the drift of the hand-over to the legs and stay awake:
    docs/scenarios/push.md.)"""
    params = {"speed": 0.5, "impulse_ns": 2.0, "direction_deg": 0.0, "push_time": 3.0, "fans_sleep_after_s": 1.0}
    r = scenarios.run("push", {**params, "fans_on_demand": True}, duration=9.0)
    m, log = r.metrics, r.log
    _check_common(m)
    assert m["recovered"] and m["fan_wakes"] == 1 and 3.0 <= m["fans_woken_s"] <= 3.01, m
    assert m["fans_awake_s"] < 4.0, m
    assert np.max(log.thrust[log.t > 7.0]) < 0.05
    assert np.mean(log.v[log.t > 7.0, 0]) > 0.35
    with pytest.raises(ParameterError, match="fans_sleep_after_s"):
        scenarios.run("push", {k: v for k, v in params.items() if k != "push_time"}, duration=0.1)


def test_walker_rejects_a_fans_sleep_without_fans_on_demand():
    with pytest.raises(ParameterError, match="fans_sleep_after"):
        WalkerConfig(fans_sleep_after=1.0)
    with pytest.raises(ParameterError, match="fans_sleep_ramp"):
        WalkerConfig(fans_on_demand=True, fans_sleep_after=1.0, fans_sleep_ramp=0.0)


def test_the_disturbance_observer_does_not_learn_an_impulse():
    """A 1 N s push is a 0.25 m/s velocity step in one tick: a lasting-force observer would read 125 m/s^2 for a
    tick; the walker's estimate must not move, while a small steady residual is still learnt."""
    from harpy_wbc.wbc.state import RobotState

    robot = load_harpy()
    state = RobotState(robot, native=False)
    v = np.zeros(robot.model.nv)
    state.update(robot.q_neutral, v)
    walker = Walker(robot, WalkerConfig(observer_time=0.3))
    walker._setup(state)
    thrust = np.zeros(2)
    walker._observe(0.0, state, thrust)
    v[0] = 0.25  # the push
    state.update(robot.q_neutral, v)
    walker._observe(0.002, state, thrust)
    assert np.all(np.abs(walker.disturbance) < 1e-9)
    model = walker.lip.acceleration(state.com[:2], state.foot[f"{walker.stance}_foot"]["position"][:2])
    v[0] += (model[0] + 1.0) * 0.002  # then 1 m/s^2 more than the pendulum explains, for one tick
    state.update(robot.q_neutral, v)
    walker._observe(0.004, state, thrust)
    assert walker.disturbance[0] == pytest.approx(1.0 * 0.002 / 0.3, rel=0.05)


def test_the_rolled_thrusts_sideways_effect_is_the_forward_pushs_turned_a_quarter():
    """The torso rolled by rho tilts the collective T sideways, F_y = -T sin(rho) at the fans' height: its feed-forward
    on the CoM must be what the LIP gives a forward push of that size (the pivot moves by the fans' height too),
    turned to y, and the torso's reference must tilt its z axis toward -y for a positive lateral velocity; after a
    fan failure the roll found then eases linearly to level over ``roll_release_time``."""
    from harpy_wbc.locomotion.walker import Walker
    from harpy_wbc.model.robot import load_harpy
    from harpy_wbc.wbc.problem import References
    from harpy_wbc.wbc.state import RobotState

    robot = load_harpy()
    state = RobotState(robot, native=False)
    v = np.zeros(robot.model.nv)
    v[1] = 0.5  # m/s to the left
    state.update(robot.q_neutral, v)
    walker = Walker(robot, WalkerConfig(roll_gain=0.3, max_roll=0.3))
    walker._setup(state)
    f = 7.0  # N per fan
    refs = References(com=np.zeros(3), com_acceleration=np.zeros(3), base_rotation=np.eye(3),
                      thrust_ref=np.array([[0.0, f], [0.0, f]]))
    walker._roll_thrust_refs(refs, state, 1.0)
    rho = 0.3 * 0.5
    lip, c, p = walker.lip, [0.0, 0.0], [0.0, 0.0]
    forward = lip.acceleration(c, p, f, f, 2 * f * np.sin(rho))[0] - lip.acceleration(c, p, f, f)[0]
    np.testing.assert_allclose(refs.com_acceleration, [0.0, -forward, 0.0], atol=1e-12)
    np.testing.assert_allclose(refs.base_rotation[:, 2], [0.0, -np.sin(rho), np.cos(rho)], atol=1e-12)
    without_lift = References(com=np.zeros(3), com_acceleration=np.zeros(3), base_rotation=np.eye(3),
                              thrust_ref=np.zeros((2, 2)))
    walker._roll_thrust_refs(without_lift, state, 1.0)
    np.testing.assert_array_equal(without_lift.base_rotation, np.eye(3))  # no lift, no roll
    # a fan failure found at t = 1 s with the roll rho: halfway through roll_release_time the roll is rho / 2, then 0
    walker._failure_time, walker._failure_roll = 1.0, rho
    for t, share in ((1.0 + 0.5 * walker.cfg.roll_release_time, 0.5), (1.0 + 2.0 * walker.cfg.roll_release_time, 0.0)):
        eased = References(com=np.zeros(3), com_acceleration=np.zeros(3), base_rotation=np.eye(3),
                           thrust_ref=np.array([[0.0, f], [0.0, f]]))
        walker._roll_thrust_refs(eased, state, t)
        assert walker.roll == pytest.approx(share * rho)
        np.testing.assert_allclose(eased.base_rotation[:, 2], [0.0, -np.sin(share * rho), np.cos(share * rho)], atol=1e-12)


def test_lunar_walk_feels_a_sixth_of_gravity():
    """The ground carries (from MuJoCo's contact forces) about a sixth of the weight: the fans the rest."""
    m = scenarios.run("lunar", {"gravity_fraction": 0.17}, duration=5.0).metrics
    _check_common(m)
    assert m["gravity_error_fraction"] <= 0.05, m
    assert m["mean_thrust_n"] == pytest.approx(m["relief_thrust_n"], rel=0.1)


def test_a_dead_fan_is_found_within_tens_of_milliseconds():
    m = scenarios.run("thruster-failure", {"fail_time": 2.0}, duration=2.5).metrics
    assert m["limit_violations"] == 0
    assert m["detected_after_s"] is not None and m["detected_after_s"] < 0.05, m


def test_the_default_thruster_failure_is_found_and_survived():
    """The left fan stops at 3 s while walking: the failure is found from the measured thrust within 50 ms, the robot
    stands and is up at the end of the scenario's 10 s (MuJoCo's state). This run fell at 6.3 s with an earlier controller; standing,
    about one failure case in twenty still falls (docs/scenarios/thruster-failure.md)."""
    m = scenarios.run("thruster-failure", {}, duration=10.0).metrics
    assert m["limit_violations"] == 0
    assert m["detected_after_s"] is not None and m["detected_after_s"] < 0.05, m
    assert m["success"] and not m["fell"] and m["stood_after_s"] is not None, m


@pytest.mark.parametrize("fan, fail_time", [("left", 3.5), ("right", 2.0)])
def test_one_fan_stands_the_robot_on_a_line_of_feet(fan, fail_time):
    """Two failure times that fell before the standing law: the robot stops, stands on its two feet and
    the surviving fan's gimbal holds the sagittal plane (MuJoCo's state: no fall 5 s after the failure; the
    surviving fan lifts and has tilted, the failed one gives nothing; in the last second the robot stands still)."""
    m, log = (lambda r: (r.metrics, r.log))(scenarios.run("thruster-failure", {"fail": fan, "fail_time": fail_time},
                                                        duration=fail_time + 5.0))
    assert m["limit_violations"] == 0
    assert not m["fell"], m
    assert m["stood_after_s"] is not None and m["detected_after_s"] < m["stood_after_s"] < 4.0, m
    alive, dead = (1, 0) if fan == "left" else (0, 1)
    after, last = log.t > fail_time + 1.0, log.t > fail_time + 4.0
    assert np.all(log.thrust[after, dead] == 0.0)
    assert np.mean(log.thrust[last, alive]) > 2.0  # the survivor lifts ...
    assert np.max(np.abs(log.gimbal_cmd[after, alive])) > 0.02  # ... and tilts, holding the sagittal plane (0.03-0.5 rad)
    assert np.ptp(log.com[last, 0]) < 0.02 and np.ptp(log.com[last, 1]) < 0.02  # standing, not walking


@pytest.mark.parametrize("fail_time", [3.3125, 2.78125])
def test_standing_on_one_fan_the_springs_move_the_load_where_the_stand_plans_it(fail_time):
    """Two failures that fell 1.6-1.9 s after standing with an earlier stand: the robot stood moving toward its far foot, the
    feet's loads (their ankle springs') followed the planned centre of pressure in 220 ms, and the CoM came to rest over
    that foot, where the survivor cannot lift. With the stand's spring loads (MuJoCo's state: no fall, the CoM at rest
    at least 6 cm inside both feet in the last second, the survivor lifting)."""
    m, log = (lambda r: (r.metrics, r.log))(scenarios.run("thruster-failure", {"fail": "right", "fail_time": fail_time},
                                                        duration=fail_time + 4.5))
    assert m["limit_violations"] == 0
    assert not m["fell"] and m["stood_after_s"] is not None, m
    last = log.t > fail_time + 3.5
    feet_y = log.foot_pos[last][:, :, 1]
    inside = np.minimum(np.abs(log.com[last, 1] - feet_y[:, 0]), np.abs(log.com[last, 1] - feet_y[:, 1]))
    assert np.min(inside) > 0.06, np.min(inside)
    assert np.mean(log.thrust[last, 0]) > 2.0


def test_the_hips_reach_is_the_foots_offset_on_the_adduction_stop():
    """The stand keeps the CoM this far inside each foot. Pinocchio on the URDF (``hip_reach``) against the
    closed-form leg (``leg_fk``, the parameter file's lengths and adduction stop), the neutral pose otherwise."""
    from harpy_wbc.kinematics.leg import leg_fk
    from harpy_wbc.locomotion.two_foot_stand import hip_reach
    from harpy_wbc.model.robot import load_harpy

    robot = load_harpy()
    stop = robot.params.joint_limits.hip_frontal_left[0]
    angles = [stop, *robot.q_neutral[[robot.q_index["left_hip_sagittal"], robot.q_index["left_knee"]]]]
    expected = robot.geometry.hip_frontal_offset_y + leg_fk("left", angles, robot.geometry)[1]
    assert hip_reach(robot) == pytest.approx(expected, abs=1e-4)
    assert 0.03 < hip_reach(robot) < robot.geometry.hip_frontal_offset_y + robot.geometry.hip_lateral_offset


@pytest.mark.parametrize("fail_time", [4.0625, 4.8125])
def test_stepping_toward_a_stand_the_foot_lands_out_past_the_lateral_capture_point(fail_time):
    """Two failures (left fan) that did not stand with an earlier stand and fell 1.0-1.1 s after: the fan gait's last foothold
    left the CoM 14 cm inside its stance foot, the lateral capture point ran out, and the walk in place the MPC plans
    put each next foot inside it. The step toward a stand now lands past it, and the stand keeps the CoM the hips'
    reach inside each foot (MuJoCo's state: no fall, it stands, the hips stay off their adduction stops and the CoM
    stays more than ``hip_reach`` inside both feet)."""
    from harpy_wbc.locomotion.two_foot_stand import hip_reach

    r = scenarios.run("thruster-failure", {"fail": "left", "fail_time": fail_time}, duration=fail_time + 4.5)
    m, log = r.metrics, r.log
    assert m["limit_violations"] == 0
    assert not m["fell"] and m["stood_after_s"] is not None, m
    standing = log.t > fail_time + m["stood_after_s"] + 0.1
    robot = r.setup.controller.robot
    stop = robot.params.joint_limits.hip_frontal_left[0]  # the left's adduction stop; the right's is its mirror
    assert np.min(log.joint_q[standing, 0]) > stop + 0.05 and np.max(log.joint_q[standing, 3]) < -stop - 0.05
    feet_y = log.foot_pos[standing][:, :, 1]
    inside = np.minimum(np.abs(log.com[standing, 1] - feet_y[:, 0]), np.abs(log.com[standing, 1] - feet_y[:, 1]))
    assert np.min(inside) > hip_reach(robot), np.min(inside)


@pytest.mark.parametrize("fan, fail_time", [("left", 4.875), ("right", 4.625)])
def test_when_the_capture_point_runs_out_the_step_toward_a_stand_reaches_wide(fan, fail_time):
    """Two failures stepping in place (0 m/s) that never stand with the step toward a stand moved out at most 0.4 m
    from its stance foot (with the torso's roll): the lateral capture point runs toward the failed fan's
    side past the foot. Moved out up to :data:`~harpy_wbc.locomotion.two_foot_stand.HALT_STEP_REACH` (0.5 m), it lands past
    it (MuJoCo's state: no fall, it stands, and in a double support after the failure the feet were more than
    0.42 m apart sideways)."""
    speed = 0.0
    r = scenarios.run("thruster-failure", {"fail": fan, "fail_time": fail_time, "speed": speed}, duration=fail_time + 3.0)
    m, log = r.metrics, r.log
    assert m["limit_violations"] == 0
    assert not m["fell"] and m["stood_after_s"] is not None, m
    both_down = (log.t > fail_time) & np.all(log.foot_force[:, :, 2] > 2.0, axis=1)
    apart = np.abs(log.foot_pos[both_down, 0, 1] - log.foot_pos[both_down, 1, 1])
    assert np.max(apart) > 0.42, np.max(apart)


@pytest.mark.parametrize("fail_time", [3.0, 3.5])
def test_after_a_fan_failure_the_survivors_gimbal_does_not_push_the_body(fail_time):
    """Two failure times that fell with an earlier allocation: one fan left, the QP used to tilt its gimbal to its stop
    (5-5.5 N forward), the body lunged at 1.1-1.2 m/s and fell. Stepping on, the survivor's horizontal thrust now only
    decays (MuJoCo's state: it never exceeds its value when the failure is found, the CoM stays under 0.6 m/s
    forward, no fall 5 s after the failure)."""
    m, log = (lambda r: (r.metrics, r.log))(scenarios.run(
        "thruster-failure", {"fail": "right", "fail_time": fail_time, "reaction": "legs"}, duration=fail_time + 5.0))
    assert m["limit_violations"] == 0
    assert not m["fell"], m
    window = (log.t >= fail_time + m["detected_after_s"]) & (log.t < fail_time + 1.0)
    pushing = np.abs(log.thrust[:, 0] * np.sin(log.gimbal_cmd[:, 0]))[window]  # N, the left fan's horizontal thrust
    assert np.all(pushing <= pushing[0] + 1e-6), (pushing[0], pushing.max())
    assert np.max(log.v[(log.t > fail_time) & (log.t < fail_time + 1.5), 0]) < 0.6


@pytest.mark.parametrize("fan, fail_time, duration", [("right", 3.125, 9.0), ("left", 2.5, 7.5)])
def test_on_the_legs_alone_after_a_fan_failure_the_robot_walks_on(fan, fail_time, duration):
    """Two failure times that fell before the yaw-rate law of the legs-only gait (2.4 and 5.1 s after the
    failure): the survivor winds down and the robot walks on at half speed on its legs (MuJoCo's state: no fall, the
    fans give nothing from 1 s after the failure, more than 0.4 m walked from 1 s after the failure on (3.5 s at the
    commanded 0.15 m/s would be 0.52 m; measured 0.48 m at 2.5 s, 0.57 m before the roll eased back at the failure),
    the CoM still moves forward at about 0.15 m/s at the end)."""
    m, log = (lambda r: (r.metrics, r.log))(scenarios.run(
        "thruster-failure", {"fail": fan, "fail_time": fail_time, "reaction": "legs"}, duration=duration))
    assert m["limit_violations"] == 0
    assert not m["fell"], m
    assert np.all(log.thrust[log.t > fail_time + 1.0] < 0.1)
    assert m["distance_after_failure_m"] > 0.4, m
    assert 0.1 < np.mean(log.v[log.t > duration - 2.0, 0]) < 0.2


def test_on_the_legs_after_a_fan_failure_the_feet_lift_less_loaded(monkeypatch):
    """The left fan at 3.5 s, on the legs (fell 1.0 s after the failure with 0.03 s double supports): in the legs-only gait's 0.03 s
    double supports the leaving foot's load cannot move through its ankle spring, and it lifts loaded and is dragged.
    The reaction's 0.05 s double supports (MuJoCo's state: no fall, and the median load on a foot as it lifts, after
    the survivor has wound down, under 0.6 of what it is with 0.03 s; measured 11 N against 25 N)."""

    fail_time = 3.5
    medians = {}
    for double_support in (0.03, presets.LEGS_WALKING_DOUBLE_SUPPORT):
        monkeypatch.setattr(presets, "LEGS_WALKING_DOUBLE_SUPPORT", double_support)
        r = scenarios.run("thruster-failure", {"fail": "left", "fail_time": fail_time, "reaction": "legs"}, duration=6.5)
        m, log = r.metrics, r.log
        loads = [log.foot_force[np.searchsorted(log.t, t), 0 if side == "left" else 1, 2]
                 for t, side in r.setup.controller.walker.liftoffs if t > fail_time + 0.35]
        medians[double_support] = float(np.median(loads)) if loads else np.inf
    assert m["limit_violations"] == 0
    assert not m["fell"], m  # (the last run: the reaction's own)
    assert medians[presets.LEGS_WALKING_DOUBLE_SUPPORT] < 0.6 * medians[0.03], medians


def test_on_the_legs_alone_after_a_fan_failure_the_heading_gives_way_to_the_torsos_yaw():
    """The left fan at 2.53125 s, on the legs (fell 3.9 s after the failure with the heading held: the torso's yaw
    swung to 43 deg). At each touchdown the walk's heading now moves half-way to the torso's yaw (MuJoCo's state: no
    fall in 10 s, the robot walks on, and at the end the torso's yaw is within 10 deg of the heading it walks; on the
    way the heading did move: where it ends is chaotic, -0.7 deg in one clean CI run, so the test asks its largest
    excursion to pass 2 deg)."""
    scenario = scenarios.get_scenario("thruster-failure")
    params = scenario.resolve({"fail": "left", "fail_time": 2.53125, "reaction": "legs"})
    setup = scenario.build(params, 0)
    walker, headings = setup.controller.walker, []
    result = run_setup(setup, "thruster-failure", params, 10.0, 0,
                       observer=lambda m, plant: headings.append(walker.cfg.heading))
    m, log = result.metrics, result.log
    assert m["limit_violations"] == 0
    assert not m["fell"], m
    assert m["distance_after_failure_m"] > 0.5, m
    yaw = log.imu_true_rpy[-1, 2]
    assert abs((yaw - walker.cfg.heading + np.pi) % (2 * np.pi) - np.pi) < np.radians(10.0)
    assert np.max(np.abs(headings)) > np.radians(2.0), np.degrees(np.max(np.abs(headings)))  # it did turn


def test_locomotion_scenarios_reject_bad_keys():
    with pytest.raises(ParameterError, match="slope_deg"):
        scenarios.run("slope", {"slope_deg": "90"})
    with pytest.raises(ParameterError, match="fail"):
        scenarios.run("thruster-failure", {"fail": "middle"})


def test_a_robot_touching_a_box_is_seen_from_the_contacts():
    """The jump's ``cleared`` comes from MuJoCo's contacts: a box under the left foot is touched, a box
    a metre away is not."""
    from harpy_wbc.sim.plant import HarpyPlant, PlantConfig
    from harpy_wbc.world.terrain import Box

    for x, touching in ((0.0, True), (1.0, False)):
        plant = HarpyPlant(PlantConfig(terrain=Terrain(boxes=[Box(center=(x, 0.15, 0.0), size=(0.1, 0.1, 0.02),
                                                                      name="obstacle")])))
        plant.reset()
        for _ in range(5):
            plant.step(plant._command)
        assert plant.robot_touches("obstacle") is touching


def test_jump_clears_a_box_pushing_off_with_the_legs_lands_past_it_and_walks_on():
    """Over a 0.6 m box: the legs give at least 30 % of the take-off's impulse beyond the weight (0.53 measured;
    the fans lifting off alone, crouch_m=0, 0.26)."""
    m = scenarios.run("jump", {"obstacle_height_m": 0.6}).metrics
    assert m["limit_violations"] == 0
    assert m["cleared"] and m["landing_time_s"] is not None, m
    assert m["walking_after_landing"] and not m["fell"] and m["success"], m
    assert m["landed_beyond_box"] and m["steps_after_landing"] >= 2, m
    assert m["takeoff_leg_impulse_ns"] > 0 and m["takeoff_thrust_impulse_ns"] > 0, m
    assert m["takeoff_leg_share"] >= 0.3, m


def test_slope_of_ten_degrees_is_climbed_two_metres():
    m = scenarios.run("slope", {"slope_deg": 10.0}).metrics
    _check_common(m)
    assert m["distance_along_slope_m"] >= 2.0 and m["success"], m


def test_slope_of_thirty_degrees_is_climbed_with_the_fans_pushing_uphill():
    """Past the friction angle (24 deg for the QP's pyramid) only the fans' uphill push makes the climb possible."""
    m = scenarios.run("slope", {"slope_deg": 30.0}).metrics
    _check_common(m)
    assert m["fan_push_deg"] > 10.0, m
    assert m["distance_along_slope_m"] >= 2.0 and m["success"], m
