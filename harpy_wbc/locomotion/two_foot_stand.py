r"""Standing on two point feet: the walker's ``halt``, the thruster-failure reaction's stand.

Two point feet side by side are a pendulum sagittally, held by the fans' gimbals; the capture point is servoed onto the feet's line through the gimbals'
horizontal force, and laterally through the centre of pressure (:meth:`TwoFootStand.refs`). The centre of
pressure is where the feet's loads put it, and a foot's load along its tarsus is its passive ankle spring's
:math:`F_0 + k s` (15 N + 3000 N/m): above the preload a load moves only as fast as the legs compress one spring
and relax the other. The QP, which sees one tick, does not do that by itself (measured: 220 ms to move 25 N onto
a foot just landed, while the CoM ran on toward it), so the stand asks for the loads
(:attr:`~harpy_wbc.wbc.problem.References.spring_load`) that put the centre of pressure where it is planned.
Stepping toward a stand (:meth:`TwoFootStand.step_out`), each foot lands past where the lateral capture point
will be at its touchdown (the MPC's walk in place lands inside it, so that the sway swings back), and the stand keeps the
CoM at least :func:`hip_reach` inside each foot (nearer, the hip is on its adduction stop). Standing, the QP's
weight on the feet's forces is :data:`HALT_FORCE_REGULARIZATION`.

Frames: the heading frame (:class:`~harpy_wbc.locomotion.heading.Heading`) for the plan, the world for the references.
"""

from __future__ import annotations

import math

import numpy as np

from harpy_wbc.locomotion.heading import Heading
from harpy_wbc.locomotion.slope_push import PUSH_COLLECTIVE_MARGIN
from harpy_wbc.model.robot import HarpyModel
from harpy_wbc.reduced.lip import ThrusterLip
from harpy_wbc.wbc.problem import References
from harpy_wbc.wbc.state import RobotState

HALT_CAPTURE_GAIN = 3.0  # 1/s: standing on a line of feet, the sagittal capture point's decay rate
HALT_LIFT_FRACTION = 0.15  # standing on a line of feet, the fans lift at least this share of the weight ...
# ... and at most this (the gimbals' reach is tan(gamma) of it). One fan lifting rolls the body toward the other foot,
# and the feet's loads follow through their ankle springs slowly: at 0.3 (11.8 N) a stand at 0 m/s drifted toward
# the failed fan's foot at 0.2-0.27 m/s and tipped over it 2 s after it began; 0.25 stands 168 of 168 failures at 0
# and 0.5 m/s (167 with 0.3), and as many as 0.3 at 0.3, 0.7 and 1.0 m/s (294 of 294, 28 of 28, 7 of 28)
HALT_MAX_LIFT_FRACTION = 0.25
HALT_COP_MARGIN = 0.02  # m: standing, the centre of pressure is planned this far inside the feet
HALT_ENTRY_MARGIN = 0.01  # m: a stand begins only with the lateral capture point this far inside the hips' reach
HALT_STEP_MARGIN = 0.03  # m: stepping toward a stand, the swing foot lands this much further out than that asks
# m: ... but moved out no further than this from the stance foot, sideways. On its abduction stop (0.5 rad) a foot is
# 0.39 m from the torso's middle, and the torso moves toward it in the swing: a 0.47 m step was landed (0.4 m left the
# capture point past the foot in 2 of 56 failure cases at 0 and 0.5 m/s, docs/scenarios/thruster-failure.md)
HALT_STEP_REACH = 0.5
HALT_MAX_STAGGER = 0.08  # m: a stand begins only with the feet this close to side by side (along the heading)
HALT_FORCE_REGULARIZATION = 1e-1  # standing, the QP's weight on the feet's forces (1e-4 walking), N^-2: see TwoFootStand.refs


def hip_reach(robot: HarpyModel) -> float:
    """How close (m) to the torso's middle, sideways, a foot can come: its lateral offset from the base with the hip
    frontal joint on its adduction stop (the neutral pose otherwise, torso level). Standing on two feet, the CoM can
    come no nearer a foot than this: the hip is on its stop there, and the QP loses the leg (measured: the foot then
    squeezes the other one, 7 N sideways each, and slides)."""
    import pinocchio as pin

    q = robot.q_neutral.copy()
    i = robot.q_index["left_hip_frontal"]
    q[i] = robot.model.lowerPositionLimit[i]
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return float(data.oMf[robot.frame_ids["left_foot"]].translation[1] - q[1])


class TwoFootStand:
    """Standing on two point feet, the fans holding the sagittal plane (module doc).

    Args:
        lip: the walker's pendulum (its mass, height, fans).
        hip_reach: how close to the torso's middle a foot can come (m, :func:`hip_reach`).
        gimbal_range: the fans' gimbal range (rad).
        heading: the walk's heading frame (shared with the walker: it turns with it).
    """

    def __init__(self, lip: ThrusterLip, hip_reach: float, gimbal_range: float, heading: Heading):
        self.lip, self.hip_reach, self.heading = lip, hip_reach, heading
        self.tan_gimbal = math.tan(gimbal_range)

    def frame(self, state: RobotState) -> tuple:
        """The feet's, the CoM's and its velocity's horizontal coordinates in the heading frame (m, m/s)."""
        left, right = (self.heading.to_frame(state.foot[f"{s}_foot"]["position"][:2]) for s in ("left", "right"))
        return left, right, self.heading.to_frame(state.com[:2]), self.heading.to_frame(state.com_velocity[:2])

    def plan(self, state: RobotState, failed, cop_y: float | None = None) -> dict:
        """The sagittal half of :meth:`refs`: the feet's line, the fans' lift and horizontal force (heading
        frame, SI units). The pivot is the line's point at ``cop_y``, the centre of pressure's lateral position
        (the CoM's when None): on staggered feet, moving the centre of pressure sideways moves it along x too."""
        left, right, com, velocity = self.frame(state)
        dy = right[1] - left[1]
        y = com[1] if cop_y is None else cop_y
        x_line = left[0] + (y - left[1]) * (right[0] - left[0]) / dy if abs(dy) > 1e-6 else 0.5 * (left[0] + right[0])
        alive = [j for j in range(2) if not failed[j]]
        lip, tan_gimbal = self.lip, self.tan_gimbal
        weight = lip.mass * lip.g
        fans = np.zeros(2)  # N, the lift of each fan

        def sagittal(fans):  # the fans' horizontal force that servoes xi onto the feet's line, and omega then
            w = lip.omega(*fans)
            g_eff = w * w * lip.z_c
            xi = com[0] + velocity[0] / w
            pivot = xi + HALT_CAPTURE_GAIN / w * (xi - x_line)
            f_x = (x_line + lip.pivot_shift(*fans)[0] - pivot) * lip.mass * g_eff / (lip.z_c + lip.fan_height)
            return f_x, w

        f_x, w, reachable = 0.0, lip.omega(), False
        if alive:
            fans[alive] = HALT_LIFT_FRACTION * weight / len(alive)
            f_x, _ = sagittal(fans)
            lift = min(max(PUSH_COLLECTIVE_MARGIN * abs(f_x) / tan_gimbal, HALT_LIFT_FRACTION * weight), HALT_MAX_LIFT_FRACTION * weight)
            fans[alive] = lift / len(alive)
            f_x, w = sagittal(fans)
            reachable = abs(f_x) <= lift * tan_gimbal
            f_x = min(max(f_x, -lift * tan_gimbal), lift * tan_gimbal)
        return {"left": left, "right": right, "com": com, "velocity": velocity, "x_line": x_line, "alive": alive,
                "fans": fans, "f_x": f_x, "omega": w, "reachable": reachable}

    def can_stand(self, state: RobotState, failed=(False, False)) -> bool:
        """Whether the feet, both down now, can hold the robot standing (:meth:`refs`): side by side across the
        heading, the gimbals able to hold the sagittal plane, and the lateral capture point, moved by the roll torque
        of the lift that takes, at least :data:`HALT_ENTRY_MARGIN` inside the feet (else the next step is still
        needed)."""
        plan = self.plan(state, failed)
        left, right = plan["left"], plan["right"]
        if not plan["reachable"] or abs(left[0] - right[0]) >= HALT_MAX_STAGGER:
            return False
        lip, fans = self.lip, plan["fans"]
        xi_y = plan["com"][1] + plan["velocity"][1] / plan["omega"]
        inside = self.hip_reach + HALT_ENTRY_MARGIN
        low, high = min(left[1], right[1]) + inside, max(left[1], right[1]) - inside
        return low < xi_y - lip.pivot_shift(*fans)[1] < high

    def refs(self, state: RobotState, z_ref: float, contact: dict, base_rotation: np.ndarray, posture: np.ndarray,
             failed=(False, False)) -> References:
        """Stand on both feet: the CoM laterally to the middle of the feet, the torso at ``base_rotation``, the CoM
        ``z_ref`` high (m, world), the feet's ``contact`` weights and the ``posture`` as given.

        Two point feet side by side hold the robot laterally (their centre of pressure moves between them) but not
        sagittally: there it is a pendulum over the feet's line, held by the fans' gimbals, whose horizontal force
        ``F_x`` (at the fans' height) moves its pivot (:class:`~harpy_wbc.reduced.lip.ThrusterLip`):
        ``p'_x = x_s + T e / (m g_eff) - F_x (z_c + h) / (m g_eff)``, ``x_s`` the feet's line under the CoM. The
        capture point is servoed onto the line, ``p'_x = xi + (k / omega)(xi - x_s)``, so ``xi`` decays at ``k``
        (:data:`HALT_CAPTURE_GAIN`); ``F_x`` goes to the QP as the fans' plan, with the lift the gimbals need
        (``|F_x| <= tan(gamma) T``), at least :data:`HALT_LIFT_FRACTION` of the weight so the lagging fans can act now.
        Laterally the same law moves the centre of pressure between the feet.
        """
        lip = self.lip
        weight = lip.mass * lip.g
        left, right, com, velocity = self.frame(state)
        # laterally a pendulum over the centre of pressure p_y, which the feet can put anywhere between them, and the
        # roll torque of the fans as they are now: the CoM comes to rest over the middle moved by that torque
        made = np.minimum(np.asarray(getattr(state, "thrust", np.zeros(2)), float), 0.45 * weight)
        w_y = lip.omega(*made)
        shift_y = lip.pivot_shift(*made)[1]
        xi_y = com[1] + velocity[1] / w_y
        middle = 0.5 * (left[1] + right[1])
        room = max(0.5 * abs(left[1] - right[1]) - self.hip_reach, 0.0)  # the CoM's reach either side of the middle
        target_y = middle + min(max(shift_y, -room), room)
        low, high = min(left[1], right[1]) + HALT_COP_MARGIN, max(left[1], right[1]) - HALT_COP_MARGIN
        cop_y = min(max(xi_y + HALT_CAPTURE_GAIN / w_y * (xi_y - target_y) - shift_y, low), high)
        accel_y = w_y * w_y * (com[1] - cop_y - shift_y)
        # sagittally about the feet's line where that centre of pressure is
        plan = self.plan(state, failed, cop_y)
        x_line, alive, fans, f_x, w = plan["x_line"], plan["alive"], plan["fans"], plan["f_x"], plan["omega"]
        accel_x = w * w * (com[0] - (x_line + lip.pivot_shift(fans[0], fans[1], f_x)[0]))
        thrust = np.zeros((2, 2))
        for j in alive:
            thrust[j] = [f_x / len(alive), fans[j]]
        accel = self.heading.to_world([accel_x, accel_y])
        target, ref_velocity = state.com[:2], state.com_velocity[:2]
        refs = References(com=np.array([target[0], target[1], z_ref]),
                          com_velocity=np.array([ref_velocity[0], ref_velocity[1], 0.0]),
                          com_acceleration=np.array([accel[0], accel[1], 0.0]), base_rotation=base_rotation,
                          posture=posture, contact=contact, thrust_ref=thrust, thrust_effort=0.05)
        # the feet's loads that put the centre of pressure at cop_y: the ankle springs must be compressed to them
        load = max(weight - float(np.sum(made)), 0.0)
        share = min(max((cop_y - left[1]) / (right[1] - left[1]), 0.0), 1.0) if abs(right[1] - left[1]) > 1e-6 else 0.5
        refs.spring_load = {"left": (1.0 - share) * load, "right": share * load}
        # each foot's load is pinned for the tick to its spring's, so a CoM acceleration the loads cannot give is asked
        # of the feet's squeeze: their tarsi lean, and a lateral force pair moves load between them. Held for seconds
        # at the friction pyramid's edge, it slid the feet 6-7 cm; a heavier weight on the forces keeps it small
        refs.force_regularization = HALT_FORCE_REGULARIZATION
        return refs

    def step_out(self, xi: float, stance: float, sign: float, foothold: np.ndarray) -> np.ndarray:
        """Stepping toward a stand: the foothold (heading frame, m) moved out sideways (``sign`` +1 for a left foot)
        so that the lateral capture point ``xi`` predicted at its touchdown is inside it by the hips' reach,
        :data:`HALT_ENTRY_MARGIN` and :data:`HALT_STEP_MARGIN`, at most :data:`HALT_STEP_REACH` from the stance foot
        (lateral ``stance``, m); a foothold further out is kept."""
        room = self.hip_reach + HALT_ENTRY_MARGIN + HALT_STEP_MARGIN
        out = stance + sign * min(max(sign * (xi - stance) + room, 0.0), HALT_STEP_REACH)
        return np.array([foothold[0], sign * max(sign * foothold[1], sign * out)])
