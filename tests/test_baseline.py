"""The thesis's baseline controller keeps every command within its limits, whatever it measures."""

import numpy as np

from harpy_wbc.control.baseline import BaselineConfig, ThesisBaselineController
from harpy_wbc.gait.schedule import walk
from harpy_wbc.kinematics.saturation import JointSaturation
from harpy_wbc.types import Measurement


def test_commands_stay_in_range_and_speed_under_random_measurements(robot):
    ctl = ThesisBaselineController(robot, BaselineConfig(gait=walk(t_start=0.0), capture_gain=3.0), dt=0.002)
    sat = JointSaturation.from_parameters(robot.params)
    rng = np.random.default_rng(0)
    previous = None
    for k in range(2000):
        rpy = rng.normal(scale=0.4, size=3)
        gyro = rng.normal(scale=5.0, size=3)
        if k % 97 == 0:
            rpy[1] = np.nan  # a dropped IMU sample
        m = Measurement(t=k * 0.002, q=robot.q_neutral, v=rng.normal(size=robot.model.nv), imu_rpy=rpy,
                        imu_gyro=gyro, foot_forces={}, thrust=np.zeros(2))
        cmd = ctl(m)
        assert np.all(np.isfinite(cmd.joint_position)) and np.all(np.isfinite(cmd.thrust))
        for i, side in enumerate(("left", "right")):
            q = cmd.joint_position[3 * i:3 * i + 3]
            assert np.all(q >= sat.lower[side] - 1e-12) and np.all(q <= sat.upper[side] + 1e-12)
        if previous is not None:
            assert np.max(np.abs(cmd.joint_position - previous)) <= robot.params.drive.max_velocity * 0.002 + 1e-12
        assert np.all(cmd.thrust >= 0.0) and np.all(cmd.thrust <= robot.params.thruster.max_thrust)
        previous = cmd.joint_position.copy()
    assert ctl.gate.rejected == 21  # each dropped sample is caught (the first, with nothing to hold yet, by the filter)
