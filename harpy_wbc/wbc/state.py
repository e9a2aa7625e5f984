r"""The kinematics and dynamics of one robot state, computed once per tick (pink's ``Configuration``).

For ``(q, v)`` in Pinocchio's layout it caches the mass matrix ``M`` (with the drives' armature), the
nonlinear effects ``h`` (Coriolis, centrifugal, gravity), and for each frame the QP needs:

* the feet's **contact point** at the bottom of the foot sphere, offset ``d = (0, 0, -r)`` (world)
  from the foot frame: :math:`J_c = J_v - [d]_\times J_\omega`, drift
  :math:`\dot J_c v = a_v - [d]_\times (\dot J_\omega v)`. The contact point stays at the sphere's bottom
  (``d`` is constant in the world), so the sphere rolls without slipping when
  :math:`v_o + \omega \times d = 0`, i.e. :math:`J_c \dot v + \dot J_c v = 0`;
* the feet's frame origin (swing tracking): :math:`J_v`, drift :math:`a_v` (classical, ``v_dot = 0``);
  velocities are ``J v`` where needed;
* each thruster's frame: linear Jacobian and rotation (a force along its axes maps to generalized
  forces by :math:`J_t^T R_t`);
* the CoM: :math:`J_{com}`, drift; the centroidal map :math:`A_g` and drift :math:`\dot A_g v`.

All Jacobians are in ``LOCAL_WORLD_ALIGNED`` (frame origin, world axes).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from harpy_wbc.model.robot import BASE_FRAME, FOOT_FRAMES, THRUSTER_FRAMES, HarpyModel

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


class RobotState:
    """Pinocchio quantities of ``(q, v)`` for the whole-body QP (SI units, world frame)."""

    def __init__(self, robot: HarpyModel):
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.nv = robot.model.nv
        self._zero = np.zeros(self.nv)
        self.foot_radius = robot.params.geometry.foot_radius
        self._offset = np.array([0.0, 0.0, -self.foot_radius])
        self._offset_skew = skew(self._offset)
        self._foot_ids = [robot.frame_ids[name] for name in FOOT_FRAMES]
        self._thruster_ids = [robot.frame_ids[name] for name in THRUSTER_FRAMES]
        self._base_id = robot.frame_ids[BASE_FRAME]
        self._lower = np.tril_indices(self.nv, -1)

    def update(self, q: np.ndarray, v: np.ndarray) -> "RobotState":
        m, d = self.model, self.data
        self.q, self.v = q, v
        pin.forwardKinematics(m, d, q, v, self._zero)
        pin.updateFramePlacements(m, d)
        pin.computeJointJacobians(m, d)  # reuses the kinematics just computed
        # Pinocchio 3.8's crba with mimic joints in its default (LOCAL) convention is right only on a fresh
        # Data: reused tick after tick it returns a wrong M (off by 0.08-0.15 after one tick, see
        # tests/test_wbc.py). The WORLD convention recomputes everything and agrees with a fresh Data to 1e-15.
        M = pin.crba(m, d, q, pin.Convention.WORLD)  # upper triangle
        M[self._lower] = M.T[self._lower]
        self.M = M
        self.h = pin.nonLinearEffects(m, d, q, v)
        self.foot = {}
        offset, sk = self._offset, self._offset_skew
        for name, fid in zip(FOOT_FRAMES, self._foot_ids):
            jac = pin.getFrameJacobian(m, d, fid, _LWA)
            acc = pin.getFrameClassicalAcceleration(m, d, fid, _LWA).vector
            jv, jw = jac[:3], jac[3:]
            jc = jv - sk @ jw
            self.foot[name] = {
                "position": d.oMf[fid].translation,
                "J": jv,
                "drift": acc[:3],
                "Jc": jc,
                "contact_drift": acc[:3] - sk @ acc[3:],
            }
        self.thruster = {}
        for name, fid in zip(THRUSTER_FRAMES, self._thruster_ids):
            placement = d.oMf[fid]
            self.thruster[name] = {"J": pin.getFrameJacobian(m, d, fid, _LWA)[:3], "R": placement.rotation,
                                   "position": placement.translation}
        base = d.oMf[self._base_id]
        self.base_rotation = base.rotation
        self.base_position = base.translation
        self.com = pin.centerOfMass(m, d, q, v, self._zero)
        self.com_velocity = d.vcom[0].copy()
        self.com_drift = d.acom[0].copy()
        self.J_com = pin.jacobianCenterOfMass(m, d, False)
        self.A_g = pin.computeCentroidalMap(m, d, q)
        pin.computeCentroidalMomentumTimeVariation(m, d, q, v, self._zero)
        self.momentum = d.hg.vector  # [linear, angular] about the CoM
        self.momentum_drift = d.dhg.vector
        return self
