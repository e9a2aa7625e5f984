"""Wall-clock runs: the plant in its own process keeps its clock, whether the controller answers in time or not."""

import time

import numpy as np
import pytest

from harpy_wbc import scenarios
from harpy_wbc.errors import ParameterError
from harpy_wbc.scenarios.realtime import run_realtime
from harpy_wbc.sim.transport import SharedLink


def test_a_measurement_and_a_command_cross_the_shared_link_whole(robot):
    from harpy_wbc.sim import HarpyPlant, PlantConfig
    from harpy_wbc.types import Command

    m = HarpyPlant(PlantConfig(), robot).reset()
    nq, nv = robot.model.nq, robot.model.nv
    writer = SharedLink(nq, nv)
    reader = SharedLink(nq, nv, name=writer.name)
    try:
        assert reader.read_measurement() is None and reader.read_command() is None  # nothing written yet
        writer.write_measurement(7, m)
        tick, got = reader.read_measurement()
        assert tick == 7 and got.t == m.t and np.array_equal(got.q, m.q) and np.array_equal(got.v, m.v)
        assert np.array_equal(got.foot_forces["right"], m.foot_forces["right"]) and np.array_equal(got.thrust, m.thrust)
        command = Command(joint_torque=np.arange(6.0), thrust=np.array([3.0, 4.0]), gimbal=np.array([0.1, -0.2]),
                          mode="torque")
        reader.write_command(7, command)
        tick, back = writer.read_command()
        assert tick == 7 and back.mode == "torque" and np.array_equal(back.joint_torque, command.joint_torque)
        assert np.array_equal(back.gimbal, command.gimbal)
    finally:
        reader.close()
        writer.close(unlink=True)


def test_a_stand_in_wall_clock_time_is_the_lock_step_stand():
    lock_step = scenarios.run("stand", duration=1.0)
    start = time.monotonic()
    realtime = scenarios.run("stand", duration=1.0, realtime=True)
    assert time.monotonic() - start >= 1.0  # the plant kept the wall clock
    m = realtime.metrics
    assert m["realtime"] and m["success"] and isinstance(m["deadline_misses"], int)
    assert len(realtime.log) == len(lock_step.log) == 500
    # how many ticks miss depends on the machine's load (`harpy-wbc run ... --realtime` reports it); what holds
    # whatever the load: with none missed the run is the lock-step run, and a few missed barely move a stand
    if m["deadline_misses"] == 0:
        assert np.array_equal(realtime.log.q, lock_step.log.q)
    else:  # a missed tick repeats the last command: the stand moves little for it
        assert np.max(np.abs(realtime.log.q[:, :3] - lock_step.log.q[:, :3])) < 0.01


class _Late:
    """A controller that answers 3 ms late, beyond the 2 ms period."""

    def __init__(self, controller):
        self.inner = controller
        self.drive_mode = controller.drive_mode

    def __call__(self, m):
        command = self.inner(m)
        time.sleep(0.003)
        return command


def test_the_plant_does_not_wait_for_a_late_controller():
    scenario = scenarios.get_scenario("stand")
    params = scenario.resolve({})
    setup = scenario.build(params, 0)
    setup.controller = _Late(setup.controller)
    start = time.monotonic()
    result = run_realtime(setup, "stand", params, 0.5, 0)
    assert time.monotonic() - start < 0.5 + 10.0  # (the set-up and the plant process's start included)
    ticks = len(result.log)
    assert ticks == 250 and result.metrics["deadline_misses"] >= 0.9 * ticks  # every answer too late
    # ... and the plant kept its clock regardless: its last tick began about 0.5 s after its first (on a loaded
    # machine a tick may start late, never early, and the plant catches up)
    assert 0.0 <= np.median(result.log.plant_late_us) < 2000.0


def test_a_scenario_with_a_monitor_has_no_realtime_run():
    with pytest.raises(ParameterError, match="monitor"):
        scenarios.run("jump", duration=0.5, realtime=True)
