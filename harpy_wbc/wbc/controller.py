"""The whole-body QP stage: the robot's state and this tick's references -> joint torques and thrust commands.

:class:`WholeBodyQp` builds the QP of one tick and solves it. A failed solve never raises and never sends NaN: it
is counted in ``qp_failures``, the solver's
diagnosis (the constraint set that could not be met) is kept in ``last_diagnosis``, and the QP is
solved again with the joint-range acceleration bounds relaxed (torque, thrust and friction limits
still hold). If that fails too, the controller repeats its last good torques, clipped to the limits,
and holds the fans at no more than the thrust they make now (zero torque if it never had a good solve).

A :class:`FanMonitor` compares each fan's measured thrust with what its lag model predicts from the last
command; a fan found failed is left out of the allocation from then on. The stack that runs these stages in
order (estimator, planner, governor, this QP) is :class:`harpy_wbc.stack.WbcController`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from time import perf_counter

import numpy as np

from harpy_wbc.model.robot import ACTUATED_JOINTS, HarpyModel
from harpy_wbc.types import Command
from harpy_wbc.wbc.friction import FrictionObserver, feed_forward
from harpy_wbc.wbc.problem import References, WbcBuilder, WbcConfig
from harpy_wbc.wbc.solve import WbcSolver, relaxed
from harpy_wbc.wbc.state import RobotState


RISING_N = 1e-3  # N a tick: a fan whose thrust rises by more than this is following its command


class FanMonitor:
    r"""Finds a failed fan from the measured thrust.

    Each fan's lag model runs open loop on the commands, :math:`\hat T_{k+1} = \beta \hat T_k + (1 - \beta) T_{cmd,k}`,
    re-synchronised to the measurement while the two agree within ``resync`` N; a fan that makes ``tolerance`` N
    (or 30 %) less than its model for ``ticks`` ticks in a row has failed. The model is not re-synchronised to a
    measurement further below it: a fan that dies at rest and is then commanded up falls short of its model by only
    :math:`(1 - \beta) T_{cmd}` a tick (1.06 N at 53 N with the fans' 0.1 s lag), which must add up to be found
    (re-synchronised every tick below ``tolerance``, it never was: measured walking in place, a fan dead at 2 N was
    commanded to 53 N for 0.65 s and not found, and the robot fell). A fan short of its model but rising, or not asked
    for more than it makes, is slower than the model, not dead, and is not counted: a fan lagging 0.2 s where the
    model has 0.1 s was otherwise found "failed" 28 ms into a walk, both fans at once.
    """

    def __init__(self, beta, tolerance: float = 2.0, ticks: int = 10, resync: float = 0.5):
        self.beta = np.broadcast_to(np.asarray(beta, dtype=float), (2,)).tolist()  # per fan (left, right)
        self.tolerance, self.ticks, self.resync = tolerance, ticks, resync
        self.failed = [False, False]
        self.failure_time: list[float | None] = [None, None]
        self._model: list | None = None  # per fan, the thrust the lag model predicts (N)
        self._last: list | None = None  # per fan, the last measured thrust (N)
        self._asked: list | None = None  # per fan, the command the measurement answers (N)
        self._count = [0, 0]

    def update(self, t: float, measured: np.ndarray, command: np.ndarray) -> None:
        """Compare the measurement with the model; advance the model with the command just sent."""
        measured, command = np.asarray(measured, dtype=float).tolist(), np.asarray(command, dtype=float).tolist()
        if self._model is None:
            self._model, self._last, self._asked = list(measured), list(measured), list(measured)
        model, beta, last, asked = self._model, self.beta, self._last, self._asked
        for j in range(2):
            # short of the model and not rising: counted while it is asked for more than it makes (a dead fan), held
            # while it is not (a slow fan whose command dropped), reset as soon as it rises (a slow fan following)
            short = model[j] - measured[j] > max(self.tolerance, 0.3 * model[j])
            rising = measured[j] > last[j] + RISING_N
            if not short or rising:
                self._count[j] = 0
            elif asked[j] - measured[j] > self.resync:
                self._count[j] += 1
            last[j], asked[j] = measured[j], command[j]
            if self._count[j] >= self.ticks and not self.failed[j]:
                self.failed[j], self.failure_time[j] = True, t
            if model[j] - measured[j] <= self.resync and not self.failed[j]:
                model[j] = measured[j]  # healthy: follow the measurement
            model[j] = beta[j] * model[j] + (1.0 - beta[j]) * command[j]


@dataclass
class StandingReference:
    """Stand still: CoM at ``com`` (m, world), base level with heading ``yaw`` (rad), posture ``posture``."""

    com: np.ndarray
    posture: np.ndarray
    yaw: float = 0.0

    def __post_init__(self):
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        self._rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def __call__(self, t: float, state: RobotState) -> References:
        return References(com=self.com.copy(), base_rotation=self._rotation, posture=self.posture)


class WholeBodyQp:
    """The torque-control whole-body QP of one tick (its commands need a plant with ``drive_mode="torque"``).

    Args:
        robot: the model.
        config: the QP's weights, gains and margins (``config.dt`` the plant's control period, s).
        solver: QP backend: ``"daqp"`` (default, by measurement), ``"proxsuite"``, or a qpsolvers name.
    """

    drive_mode = "torque"

    def __init__(self, robot: HarpyModel, config: WbcConfig | None = None, solver: str = "daqp"):
        self.robot = robot
        self.config = config or WbcConfig()
        self.builder = WbcBuilder(robot, self.config)
        p = robot.params
        self.tau_max = p.drive.peak_torque
        self.solver = WbcSolver(solver, max_thrust=p.thruster.max_thrust, gimbal_range=self.builder.gimbal,
                                tau_max=self.tau_max)
        self.max_thrust = p.thruster.max_thrust
        self.qp_failures = 0
        self.last_diagnosis: str | None = None
        self.last_solution = None
        self._last_command: Command | None = None
        self._gimbal = np.zeros(2)
        self.timing: dict = {}
        c = self.config
        self.friction = None  # the drives' friction observer (with a friction feed-forward and friction_observer)
        if c.drive_friction_comp_nm > 0.0 and c.friction_observer:
            legs = [name.split("_", 1)[0] for name in ACTUATED_JOINTS]
            self.friction = FrictionObserver(0.0, self.builder.act_v, legs, self.builder.damping, c.dt)

    def __call__(self, state: RobotState, refs: References, thrust: np.ndarray) -> Command:
        """The command for this tick: ``state`` the robot now, ``refs`` what to track, ``thrust`` the fans'
        measured thrust (N, [left, right])."""
        (t_l, t_r), (g_l, g_r) = thrust.tolist(), self._gimbal.tolist()
        refs.thrust_prev = np.array([[t_l * math.sin(g_l), t_l * math.cos(g_l)], [t_r * math.sin(g_r), t_r * math.cos(g_r)]])
        refs.gimbal_prev = self._gimbal  # the servos' angles now: this tick's thrust turns at most gimbal_rate dt from them
        t2 = perf_counter()
        problem = self.builder.build(state, refs)
        t3 = perf_counter()
        solution = self.solver.solve(problem)
        t4 = perf_counter()
        if not solution.ok:
            self.qp_failures += 1
            self.last_diagnosis = solution.diagnosis
            # the joint-range bounds are the one set a safe command may give up for a tick: the robot's
            # torque, thrust and friction limits still hold in the relaxed solve
            retry = self.solver.solve(relaxed(problem, "joint_limits"))
            if retry.ok:
                solution = retry
        self.last_solution = solution
        if solution.ok:  # (the solver's command is within the torque, thrust and gimbal limits)
            torque = solution.torque
            friction = self.config.drive_friction_comp_nm
            if friction > 0.0:  # the drives' Coulomb friction, fed forward along each joint's motion (smoothed at rest)
                act = self.builder.act_v
                if self.friction is not None:
                    friction = self.friction.learn(state.v)
                torque = np.clip(torque + feed_forward(friction, state.v[act], solution.dv[act]), -self.tau_max, self.tau_max)
            command = Command(joint_torque=torque, thrust=solution.thrust_command, gimbal=solution.gimbal, mode="torque")
            self._last_command = command
        else:
            # hold: the last good torques, and the fans at the thrust they make now (never spin them up
            # blindly: the lag would keep pushing long after the failure)
            last = self._last_command
            safe_thrust = np.clip(np.nan_to_num(thrust), 0.0, self.max_thrust)
            command = Command(joint_torque=np.zeros(6) if last is None else np.clip(last.joint_torque, -self.tau_max, self.tau_max),
                              thrust=safe_thrust if last is None else np.minimum(last.thrust, safe_thrust),
                              gimbal=self._gimbal.copy(), mode="torque")
        self._gimbal = command.gimbal  # (a fresh array each tick: the solution's, or the copy above)
        if self.friction is not None:
            self.friction.remember(state.M, state.h, state.v, command.joint_torque, refs.contact)
        self.timing = {"build": t3 - t2, "solve": t4 - t3, "command": perf_counter() - t4}
        return command
