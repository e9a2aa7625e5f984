"""The walking stack: the torque-control stack driven by a walker, and the ERG while it stands."""

from __future__ import annotations

from harpy_wbc.governor.erg import ComGovernor
from harpy_wbc.locomotion.walker import Walker
from harpy_wbc.stack import WbcController
from harpy_wbc.wbc.problem import WbcConfig


class StandPhaseGovernor:
    """The ERG on the CoM reference while the walker stands (the weight shift is a reference step);
    once it walks, its CoM reference is the measured state and the MPC's plan, passed through."""

    def __init__(self, governor: ComGovernor, walker: Walker):
        self.governor, self.walker = governor, walker

    def __call__(self, t, state, refs):
        if self.walker.phase == "stand":
            return self.governor(t, state, refs)
        return refs


class WalkingController(WbcController):
    """The whole-body controller driven by a walker; its log carries the walker's phase and plan."""

    def __init__(self, robot, walker: Walker, config: WbcConfig, governor=None, estimator=None):
        super().__init__(robot, walker, config, governor=governor, estimator=estimator)
        self.walker = walker
        self._logged_plan = None  # the MPC plan whose solve time is logged already

    def close(self) -> None:
        """Stop what the walker started (the MPC's process, with ``mpc_beside``)."""
        self.walker.close()

    @property
    def mpc_failures(self) -> int:
        return self.walker.mpc.failures if self.walker.mpc is not None else 0

    def __call__(self, m):
        command = super().__call__(m)
        plan = self.walker.plan
        if plan is not None and len(plan.footholds):  # logged, like the capture point, relative to the CoM
            foothold = self.walker.heading.to_world(plan.footholds[0]) - self.state.com[:2]
            self.log["capture_x"], self.log["capture_y"] = float(foothold[0]), float(foothold[1])
            self.log["foothold"] = self.walker.heading.to_world(plan.footholds[0])
            self.log["capture_point"] = self.walker.heading.to_world(plan.dcm)
            self.log["thrust_plan"] = plan.thrust[0]
            if plan is not self._logged_plan:  # solved on this tick
                self.log["mpc_solve_us"] = plan.solve_us
                self._logged_plan = plan
        return command
