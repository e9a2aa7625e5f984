"""Run a scenario in closed loop: plant and controller, tick by tick, logged and measured.

Every command is checked against the robot's limits before it reaches the plant; a command entry
that is not finite is replaced by the previous command's and counted as a limit violation, so no NaN
ever reaches an actuator.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from harpy_wbc.metrics import compute_metrics, fallen
from harpy_wbc.model.robot import ACTUATED_JOINTS
from harpy_wbc.scenarios.base import ScenarioSetup
from harpy_wbc.errors import ParameterError
from harpy_wbc.log import SimLog, controller_row
from harpy_wbc.sim.plant import check_drive_mode
from harpy_wbc.types import Command

STOP_AFTER_FALL_S = 0.5


@dataclass
class RunResult:
    metrics: dict
    log: SimLog
    setup: ScenarioSetup


def command_violations(command: Command, setup: ScenarioSetup, previous: Command | None = None) -> int:
    """How many entries of ``command`` are outside the robot's limits or not finite; with the ``previous`` command,
    also each gimbal asked to turn faster than its servo can (``thruster.gimbal_rate``)."""
    plant = setup.plant
    robot = plant.robot
    p = robot.params
    count = 0
    if plant.config.drive_mode == "position":
        q = np.asarray(command.joint_position, dtype=float)
        lower = robot.model.lowerPositionLimit[[robot.q_index[n] for n in ACTUATED_JOINTS]]
        upper = robot.model.upperPositionLimit[[robot.q_index[n] for n in ACTUATED_JOINTS]]
        count += int(np.sum(~np.isfinite(q) | (q < lower - 1e-9) | (q > upper + 1e-9)))
    else:  # (plain floats: this runs every tick; a NaN fails every comparison, so it counts)
        limit = p.drive.peak_torque + 1e-9
        count += sum(not abs(x) <= limit for x in np.asarray(command.joint_torque, dtype=float).tolist())
    low, high = p.thruster.min_thrust - 1e-9, p.thruster.max_thrust + 1e-9
    count += sum(not low <= x <= high for x in np.asarray(command.thrust, dtype=float).tolist())
    limit = p.thruster.gimbal_range + 1e-9
    gimbal = np.asarray(command.gimbal, dtype=float)
    count += sum(not abs(x) <= limit for x in gimbal.tolist())
    if previous is not None:
        step = p.thruster.gimbal_rate * plant.config.control_dt + 1e-9
        count += sum(not abs(x) <= step for x in (gimbal - np.asarray(previous.gimbal, dtype=float)).tolist())
    return count


def _sanitize(command: Command, previous: Command) -> Command:
    def clean(new, old):
        new = np.asarray(new, dtype=float)
        return np.where(np.isfinite(new), new, old)

    return Command(joint_position=clean(command.joint_position, previous.joint_position),
                   joint_torque=clean(command.joint_torque, np.zeros(6)),
                   thrust=clean(command.thrust, np.zeros(2)), gimbal=clean(command.gimbal, np.zeros(2)),
                   mode=command.mode)


def controller_tick(setup: ScenarioSetup, measurement, previous: Command) -> tuple[Command, int, float]:
    """One tick of the set-up's controller, checked: its command (a non-finite entry replaced by ``previous``'s), the
    command's limit violations (:func:`command_violations`), and the tick's time (microseconds)."""
    t0 = time.perf_counter()
    command = setup.controller(measurement)
    tick_us = (time.perf_counter() - t0) * 1e6
    return _sanitize(command, previous), command_violations(command, setup, previous), tick_us


def controller_columns(controller, tick_us: float) -> dict:
    """The log's columns of the controller's last tick: its internals (NaN where it has none), its time and, with a
    base-state estimator, the estimate it used."""
    internals = getattr(controller, "log", {}) or {}
    columns = dict(pitch_f=internals.get("pitch", np.nan), roll_f=internals.get("roll", np.nan),
                   capture=[internals.get("capture_x", np.nan), internals.get("capture_y", np.nan)], tick_us=tick_us,
                   **controller_row(internals))
    estimate = getattr(controller, "estimate", None)
    if estimate is not None:  # what the controller took the base to be at the measurement's time (before this step)
        columns.update(estimate_t=estimate[0], estimate_q=estimate[1], estimate_v=estimate[2])
    return columns


def plant_columns(setup: ScenarioSetup, measurement, command: Command) -> tuple[dict, bool]:
    """The log's columns of the plant after a step (the simulator's state, the command that acted) and whether the
    robot has fallen (:func:`~harpy_wbc.metrics.fallen`)."""
    plant = setup.plant
    com, _ = plant.center_of_mass()
    rpy = plant.true_rpy()
    other = plant.other_body_on_ground()
    columns = dict(
        t=measurement.t, q=measurement.q, v=measurement.v, com=com, foot_pos=plant.foot_positions(),
        foot_force=[measurement.foot_forces["left"], measurement.foot_forces["right"]], other_contact=float(other),
        thrust=measurement.thrust, thrust_cmd=command.thrust, gimbal_cmd=getattr(command, "gimbal", (np.nan, np.nan)),
        joint_cmd=command.joint_position if plant.config.drive_mode == "position" else command.joint_torque,
        joint_q=plant.actuated_positions(), joint_torque=plant.joint_torques(), joint_vel=plant.joint_velocities(),
        imu_rpy=measurement.imu_rpy, imu_true_rpy=rpy)
    down = fallen(measurement.q[:3], rpy, other, setup.nominal_height, plant.config.terrain.height)
    return columns, down


def run_metrics(log: SimLog, setup: ScenarioSetup, params: dict, scenario: str, seed: int, wall: float,
                violations: int) -> dict:
    """The metrics of a run's log (:func:`~harpy_wbc.metrics.compute_metrics`) with the controller's counts."""
    controller = setup.controller
    mpc_us = log.mpc_solve_us[np.isfinite(log.mpc_solve_us)] if len(log) else np.zeros(0)
    return compute_metrics(log, setup, params, scenario, seed, wall, violations,
                           qp_failures=getattr(controller, "qp_failures", None),
                           mpc_failures=getattr(controller, "mpc_failures", None),
                           mpc_us=mpc_us if mpc_us.size else None)


def run_setup(setup: ScenarioSetup, scenario: str, params: dict, duration: float, seed: int,
              progress=None, observer=None) -> RunResult:
    """Run a built set-up for ``duration`` seconds; ``progress(fraction)`` is called now and then,
    ``observer(measurement, plant)`` after every tick (a live viewer, say)."""
    plant, controller = setup.plant, setup.controller
    dt = plant.config.control_dt
    check_drive_mode(getattr(controller, "drive_mode", None), plant.config.drive_mode)
    qp_dt = getattr(getattr(controller, "config", None), "dt", None)
    if getattr(controller, "drive_mode", None) == "torque" and qp_dt is not None and abs(qp_dt - dt) > 1e-12:
        raise ParameterError(f"the controller's QP period is {qp_dt} s but the plant's control period is {dt} s: "
                             "build the controller with WbcConfig(dt=plant.config.control_dt)")
    steps = int(round(duration / dt))
    if steps < 1:
        raise ParameterError(f"duration {duration} s is shorter than one control period ({dt} s)")
    log = SimLog()
    measurement = plant.measure()
    previous = Command(joint_position=plant.actuated_positions())
    violations = 0
    fall_time = None
    wall_start = time.perf_counter()
    try:
        for k in range(steps):
            command, violated, tick_us = controller_tick(setup, measurement, previous)
            violations += violated
            previous = command
            measurement = plant.step(command)
            if setup.monitor is not None:
                setup.monitor(plant)
            columns, down = plant_columns(setup, measurement, command)
            log.append(**columns, **controller_columns(controller, tick_us))
            if fall_time is None and down:
                fall_time = measurement.t
            if fall_time is not None and measurement.t > fall_time + STOP_AFTER_FALL_S:
                break
            if observer is not None:
                observer(measurement, plant)
            if progress is not None and k % 100 == 0:
                progress(k / steps)
    finally:  # what the controller started (an MPC process) ends with the run
        close = getattr(controller, "close", None)
        if close is not None:
            close()
    wall = time.perf_counter() - wall_start
    if progress is not None:
        progress(1.0)
    metrics = run_metrics(log, setup, params, scenario, seed, wall, violations)
    return RunResult(metrics=metrics, log=log, setup=setup)
