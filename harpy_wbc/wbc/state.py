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

**Backends.** ``update`` runs in compiled code (:mod:`harpy_wbc.native`) and the attributes are read-only
views of its buffers (the small vectors a reference source keeps, positions, CoM and base pose, are copies).
``native=False`` computes the same quantities through Pinocchio's Python bindings: the independent reference
the tests hold the compiled state to. At construction the compiled model is checked against the Python one
(mass matrix and nonlinear effects at a test configuration): a model changed in Python after loading runs on
the Python path, with a warning (the whole-body QP refuses it: its rows use the URDF's model).
"""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin

from harpy_wbc import native as native_tick
from harpy_wbc.errors import HarpyError, ParameterError
from harpy_wbc.model.robot import BASE_FRAME, FOOT_FRAMES, THRUSTER_FRAMES, HarpyModel

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def native_state_prototype(robot: HarpyModel):
    """The compiled state for ``robot``: its URDF parsed once per robot, checked against this module's Python path
    (mass matrix and nonlinear effects at a test configuration).

    Raises:
        NativeBuildError: the compiled part is not installed.
        ParameterError: the Python model was changed after loading, so the URDF's compiled model is not it.
    """
    cached = getattr(robot, "_native_prototype", None)
    if isinstance(cached, ParameterError):  # checked once per robot: the URDF is not parsed again
        raise ParameterError(*cached.args)
    if cached is not None:
        return cached
    module = native_tick.load(required=True)
    proto = module.State(str(robot.urdf_path), robot.model.armature.copy(), list(FOOT_FRAMES), list(THRUSTER_FRAMES),
                         BASE_FRAME, robot.params.geometry.foot_radius)
    problem = None
    if (proto.nq, proto.nv) != (robot.model.nq, robot.model.nv):
        problem = ParameterError("the compiled model's dimensions differ from the Python model's")
    else:
        q = robot.q_neutral.copy()
        q[7:] += 0.05
        v = np.linspace(-0.3, 0.3, robot.model.nv)
        reference = RobotState(robot, native=False).update(q, v)
        proto.update(q, v)
        if not (np.allclose(proto.M, reference.M, atol=1e-9) and np.allclose(proto.h, reference.h, atol=1e-9)):
            problem = ParameterError("the Python model was changed after loading (its mass matrix differs from the "
                                     "URDF's); the whole-body QP's compiled rows use the URDF's model")
    robot._native_prototype = problem or proto
    if problem is not None:
        raise problem
    return proto


class RobotState:
    """Pinocchio quantities of ``(q, v)`` for the whole-body QP (SI units, world frame).

    Args:
        robot: the model.
        native: use the C++ tick (True: required, raise if unavailable; None: when built; False: never).
    """

    def __init__(self, robot: HarpyModel, native: bool | None = None):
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
        self.native = None  # the C++ state, when in use
        if native is not False:
            try:
                proto = native_state_prototype(robot)
            except HarpyError as exc:
                if native:
                    raise ParameterError(f"native=True, but {exc}") from None
                warnings.warn(f"RobotState: {exc}; using the Python path", stacklevel=2)
                proto = None
            if proto is not None:
                self.native = type(proto)(proto)
                self._bind_native_views()

    def _bind_native_views(self) -> None:
        n = self.native
        self.M, self.h, self.J_com, self.A_g = n.M, n.h, n.J_com, n.A_g
        self.foot = {FOOT_FRAMES[i]: {"J": n.foot_J(i), "drift": n.foot_drift(i), "Jc": n.foot_Jc(i),
                                      "contact_drift": n.foot_contact_drift(i)} for i in range(2)}
        self.thruster = {THRUSTER_FRAMES[j]: {"J": n.thruster_J(j), "R": n.thruster_R(j)} for j in range(2)}
        self._positions = [(self.foot[FOOT_FRAMES[i]], n.foot_position(i)) for i in range(2)] + [
            (self.thruster[THRUSTER_FRAMES[j]], n.thruster_position(j)) for j in range(2)]
        self._com, self._com_velocity, self._com_drift = n.com, n.com_velocity, n.com_drift
        self._base_rotation, self._base_position = n.base_rotation, n.base_position
        self.momentum, self.momentum_drift = n.momentum, n.momentum_drift

    def _update_native(self, q: np.ndarray, v: np.ndarray) -> "RobotState":
        self.native.update(np.asarray(q, dtype=float), np.asarray(v, dtype=float))
        self.q, self.v = q, v
        for entry, position in self._positions:
            entry["position"] = position.copy()
        self.base_rotation = self._base_rotation.copy()
        self.base_position = self._base_position.copy()
        self.com = self._com.copy()
        self.com_velocity = self._com_velocity.copy()
        self.com_drift = self._com_drift
        return self

    def update(self, q: np.ndarray, v: np.ndarray) -> "RobotState":
        if self.native is not None:
            return self._update_native(q, v)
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
