"""The control stack: the stages of one tick, each a small protocol, run in order by :class:`WbcController`.

    measurement -> estimator -> robot state -> planner -> governor -> whole-body QP -> command

* **Measurement gate** (:class:`~harpy_wbc.estimation.measurement_gate.MeasurementGate`): a non-finite or
  impossible sample is replaced by the last good one, so none reaches a filter, an observer or a plan.
* **Estimator** (:class:`Estimator`): the base's pose and twist from what the robot senses (None: the plant's
  state, as a simulator gives it), e.g. :class:`~harpy_wbc.estimation.base_state.BaseStateEstimator`. It is told
  the contacts the last tick planned.
* **Planner** (:class:`Planner`): the references to track this tick, e.g.
  :class:`~harpy_wbc.wbc.controller.StandingReference`, the walker (MPC footholds and thrust), the jump.
* **Governor** (:class:`Governor`, optional): filters the references so the constraints hold along the way (the ERG,
  :class:`~harpy_wbc.governor.erg.ComGovernor`).
* **Whole-body QP** (:class:`~harpy_wbc.wbc.controller.WholeBodyQp`): ground forces, thrust and torques.
* **Fan monitor** (:class:`~harpy_wbc.wbc.controller.FanMonitor`): a fan found failed is reported to the planner
  (``state.fan_failed``) and left out of the allocation.

Each stage only sees what the stack hands it; none calls another. The data between them are typed records:
:class:`~harpy_wbc.types.Measurement`, :class:`~harpy_wbc.wbc.state.RobotState`,
:class:`~harpy_wbc.wbc.problem.References`, :class:`~harpy_wbc.types.Command`.
"""

from __future__ import annotations

from time import perf_counter
from typing import Protocol

import numpy as np

from harpy_wbc.estimation.measurement_gate import MeasurementGate
from harpy_wbc.model.robot import HarpyModel
from harpy_wbc.types import Command, Measurement
from harpy_wbc.wbc.controller import FanMonitor, WholeBodyQp
from harpy_wbc.wbc.problem import References, WbcConfig
from harpy_wbc.wbc.state import RobotState


class Estimator(Protocol):
    def __call__(self, m: Measurement, contact_plan: dict) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` in Pinocchio's layout from a measurement and the last tick's planned contact weights."""
        ...


class Planner(Protocol):
    def __call__(self, t: float, state: RobotState) -> References:
        """This tick's references (world frame, SI) at time ``t`` (s)."""
        ...


class Governor(Protocol):
    def __call__(self, t: float, state: RobotState, refs: References) -> References:
        """The references, filtered so the constraints hold."""
        ...


class WbcController:
    """The torque-control stack: estimator (optional), planner, governor (optional), whole-body QP, fan monitor.

    Args:
        robot: the model.
        reference: the planner, ``(t, state) -> References``.
        config: the QP's weights, gains and margins (``config.dt`` must be the plant's control period).
        solver: the QP backend (:class:`~harpy_wbc.wbc.controller.WholeBodyQp`).
        governor: optional, ``(t, state, refs) -> refs``.
        estimator: optional, ``(measurement, contact_plan) -> (q, v)``, already reset to the start pose; None reads
            the base's pose and twist from the measurement (the simulator's truth).
    """

    drive_mode = WholeBodyQp.drive_mode

    def __init__(self, robot: HarpyModel, reference: Planner, config: WbcConfig | None = None, solver: str = "daqp",
                 governor: Governor | None = None, estimator: Estimator | None = None):
        self.robot = robot
        self.estimator = estimator
        self.reference = reference
        self.governor = governor
        self.gate = MeasurementGate(robot)  # no non-finite or impossible sample reaches a filter or a plan
        self.qp = WholeBodyQp(robot, config, solver=solver)
        self.state = RobotState(robot, native=True)
        self.fans = FanMonitor(self.qp.builder.beta)
        self.contact_plan = {"left": 1.0, "right": 1.0}  # the last tick's planned contact weights (the estimator's)
        self.estimate: tuple[float, np.ndarray, np.ndarray] | None = None  # (t, q, v) the last tick used
        self.log: dict = {}
        self.timing: dict = {}

    # the QP stage's figures and parts, by their names on the stack
    config = property(lambda self: self.qp.config)
    solver = property(lambda self: self.qp.solver)
    qp_failures = property(lambda self: self.qp.qp_failures)
    last_diagnosis = property(lambda self: self.qp.last_diagnosis)
    last_solution = property(lambda self: self.qp.last_solution)
    tau_max = property(lambda self: self.qp.tau_max)
    max_thrust = property(lambda self: self.qp.max_thrust)

    @property
    def builder(self):
        return self.qp.builder

    @builder.setter
    def builder(self, builder) -> None:
        self.qp.builder = builder

    def __call__(self, m: Measurement) -> Command:
        t0 = perf_counter()
        m = self.gate(m)
        if self.estimator is not None:
            q, v = self.estimator(m, self.contact_plan)
            self.estimate = (m.t, q, v)
        else:
            q, v = m.q, m.v
        state = self.state.update(q, v)
        thrust = np.asarray(m.thrust, dtype=float)
        state.thrust = thrust  # what the fans make now (N), measured
        failed = self.fans.failed
        state.fan_failed = failed  # fans out of use (the planner replans without them)
        for fan, out in zip(self.qp.builder.thrusters, failed):
            if fan.enabled == out:  # (set only on a change: a change counts as a new thruster revision)
                fan.enabled = not out
        t1 = perf_counter()
        refs = self.reference(m.t, state)
        com_plan = np.array(refs.com, dtype=float)
        if self.governor is not None:
            refs = self.governor(m.t, state, refs)
        self.contact_plan = dict(refs.contact)
        t2 = perf_counter()
        command = self.qp(state, refs, thrust)
        self.fans.update(m.t, state.thrust, command.thrust)
        solution, qp = self.qp.last_solution, self.qp.timing
        self.timing = {"pinocchio": t1 - t0, "references": t2 - t1, "build": qp["build"], "solve": qp["solve"],
                       "command": perf_counter() - t2 - qp["build"] - qp["solve"]}  # the record, the fan monitor
        self.log = {"qp_ok": float(solution.ok), "planned_force": solution.forces, "com_ref": refs.com,
                    "com_plan": com_plan, "thrust_qp": solution.thrust_command, "thrust_cmd": command.thrust}
        return command
