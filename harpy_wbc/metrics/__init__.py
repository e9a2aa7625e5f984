"""The metrics of a run (``../shared/DESIGN.md`` section 4), computed from the simulator's log.

Definitions, all from MuJoCo's state and contact forces, never from the controller's plan:

* ``fell``: the base below 40 % of its nominal height above the ground, |roll| or |pitch| above
  60 deg, or a body other than a foot touching the ground, at any tick.
* ``distance_m``: base displacement along the direction of travel; ``mean_speed_mps`` that over the
  time since the walk started. ``max_lateral_drift_m``: the base's largest displacement across the direction of
  travel (horizontal, to its left or right) from where it was when the walk started.
* ``max_friction_ratio``: the largest ``|f_t| / f_n`` of a foot in stance (f_n > 2 N).
* ``max_foot_slip_m``: the largest horizontal travel of a foot (its sphere's centre) within one contact
  (f_n > 2 N). A sphere that rolls moves its centre without sliding (``r`` per radian of roll), so
  ``max_foot_sliding_m`` is the sliding alone: the contact point's motion over the ground,
  ``s = sum (dp + dtheta x (-r n))`` within a contact (``dp`` the centre's step, ``dtheta`` the foot's
  rotation step, ``n`` the ground's normal), its largest tangential norm.
* ``thrust_energy_j``: the fans' electrical energy (``harpy_wbc.energy``); ``joint_energy_j`` the
  drives' positive mechanical work plus the magnitude of their negative work, ``sum |tau qdot| dt``
  sampled at the control rate; ``cost_of_transport`` = their sum / (m g distance), null when the
  robot travelled less than 5 cm.
* ``limit_violations``: commands outside torque, joint-range, thrust or gimbal limits, or not finite
  (each entry of each tick counts once); the controller must keep it at 0.
* ``constraint_violations``: control ticks where the simulator's forces leave what the stack must keep: a stance
  foot's contact force at the edge of the ground's friction cone, ``|f_t| >= 0.95 mu f_n`` in the ground's frame
  (MuJoCo's elliptic cone cannot be left: a force asked beyond it is held at its edge and the foot slides), a foot
  pulling (``f_n < 0``), or a fan's thrust outside ``[0, max]``. ``friction_edge_ticks`` counts the first kind alone.
"""

from __future__ import annotations

import math

import numpy as np

from harpy_wbc.energy import thrust_energy
from harpy_wbc.world.constants import GRAVITY

CONTACT_FORCE_N = 2.0
CONE_EDGE = 0.95  # a stance force at this share of the friction limit is on the cone's edge (sliding)
FALL_HEIGHT_FRACTION = 0.4
FALL_ANGLE = math.radians(60.0)


def fallen(base_position, rpy, other_contact: bool, nominal_height: float, ground_height) -> bool:
    """The fall test of one instant (see module doc); ``ground_height(x, y)`` is the terrain under the base."""
    low = base_position[2] - ground_height(base_position[0], base_position[1]) < FALL_HEIGHT_FRACTION * nominal_height
    return bool(low or abs(rpy[0]) > FALL_ANGLE or abs(rpy[1]) > FALL_ANGLE or other_contact)


def fall_flags(log, nominal_height: float, ground_height) -> np.ndarray:
    """The fall test at every tick of a log."""
    return np.array([fallen(q[:3], rpy, other > 0.5, nominal_height, ground_height)
                     for q, rpy, other in zip(log.q, log.imu_true_rpy, log.other_contact)])


def foot_slip(log) -> float:
    """Largest horizontal travel of a foot during one contact (m)."""
    worst = 0.0
    for i in range(2):
        start = None
        for pos, force in zip(log.foot_pos[:, i], log.foot_force[:, i]):
            if force[2] > CONTACT_FORCE_N:
                if start is None:
                    start = pos[:2]
                worst = max(worst, float(np.linalg.norm(pos[:2] - start)))
            else:
                start = None
    return worst


def foot_sliding(log, robot, terrain=None) -> float:
    """Largest tangential sliding of a foot's contact point during one contact (m); see the module doc."""
    import pinocchio as pin

    model, data = robot.model, robot.model.createData()
    frames = [robot.frame_ids["left_foot"], robot.frame_ids["right_foot"]]
    radius = robot.params.geometry.foot_radius
    worst = 0.0
    previous = [None, None]  # per foot: (centre, rotation) of the last sample in contact
    slide = [np.zeros(3), np.zeros(3)]
    for q, forces in zip(log.q, log.foot_force):
        in_contact = [forces[i, 2] > CONTACT_FORCE_N for i in range(2)]
        if not any(in_contact):
            previous = [None, None]
            continue
        pin.framesForwardKinematics(model, data, q)
        for i in range(2):
            if not in_contact[i]:
                previous[i] = None
                continue
            placement = data.oMf[frames[i]]
            centre, rotation = placement.translation.copy(), placement.rotation.copy()
            normal = np.array([0.0, 0.0, 1.0]) if terrain is None else terrain.normal_rotation(centre[0], centre[1])[:, 2]
            if previous[i] is None:
                slide[i] = np.zeros(3)
            else:
                p0, r0 = previous[i]
                turn = r0 @ pin.log3(r0.T @ rotation)  # the rotation step, world axes
                slide[i] += (centre - p0) + np.cross(turn, -radius * normal)
                tangential = slide[i] - float(slide[i] @ normal) * normal
                worst = max(worst, float(np.linalg.norm(tangential)))
            previous[i] = (centre, rotation)
    return worst


def constraint_violations(log, mu: float, max_thrust: float, terrain=None) -> tuple[int, int]:
    """(ticks with any violation, ticks with a foot at its friction cone's edge); see the module doc."""
    forces = np.asarray(log.foot_force, dtype=float)  # n x 2 x 3, world
    if terrain is None or not hasattr(terrain, "normal_rotation"):
        normals = np.broadcast_to(np.array([0.0, 0.0, 1.0]), forces.shape)
    else:
        normals = np.array([[terrain.normal_rotation(float(p[0]), float(p[1]))[:, 2] for p in tick] for tick in log.foot_pos])
    f_n = np.sum(forces * normals, axis=2)
    f_t = np.linalg.norm(forces - f_n[..., None] * normals, axis=2)
    stance = f_n > CONTACT_FORCE_N
    edge = np.any(stance & (f_t >= CONE_EDGE * mu * np.where(stance, f_n, 1.0)), axis=1)
    pulls = np.any(f_n < -1e-6, axis=1)
    thrust = np.asarray(log.thrust, dtype=float)
    fans = np.any((thrust < -1e-6) | (thrust > max_thrust + 1e-6) | ~np.isfinite(thrust), axis=1)
    return int(np.sum(edge | pulls | fans)), int(np.sum(edge))


def lateral_drift(log, direction, start: int = 0) -> float:
    """The base's largest horizontal displacement across ``direction`` (m) from its position at tick ``start`` on."""
    direction = np.asarray(direction, dtype=float)[:2]
    across = np.array([-direction[1], direction[0]]) / np.linalg.norm(direction)
    offsets = (log.q[start:, :2] - log.q[start, :2]) @ across
    return float(np.max(np.abs(offsets))) if offsets.size else 0.0


def _percentiles(values) -> dict:
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return {"median": None, "p99": None}
    return {"median": round(float(np.median(values)), 2), "p99": round(float(np.percentile(values, 99)), 2)}


def compute_metrics(log, setup, params: dict, scenario: str, seed: int, wall_time: float, violations: int,
                    qp_failures: int | None = None, mpc_failures: int | None = None, mpc_us=None) -> dict:
    """The metrics JSON object of one run."""
    robot = setup.plant.robot
    t = log.t
    sim_time = float(t[-1]) if len(t) else 0.0
    falls = fall_flags(log, setup.nominal_height, setup.plant.config.terrain.height)
    direction = np.asarray(setup.travel_direction, dtype=float)
    direction = direction / np.linalg.norm(direction)
    start = np.searchsorted(t, setup.walk_start)
    start = min(start, len(t) - 1)
    distance = float(direction @ (log.q[-1, :2] - log.q[start, :2]))
    moving_time = max(sim_time - float(t[start]), 1e-9)
    forces = log.foot_force
    normal = forces[:, :, 2]
    tangential = np.linalg.norm(forces[:, :, :2], axis=2)
    stance = normal > CONTACT_FORCE_N
    friction_ratio = float(np.max(tangential[stance] / normal[stance])) if stance.any() else 0.0
    plant_mu = getattr(setup.plant.config, "mu", None)
    terrain = getattr(setup.plant.config, "terrain", None)
    violated, at_edge = constraint_violations(log, robot.params.contact.friction if plant_mu is None else plant_mu,
                                              robot.params.thruster.max_thrust, terrain)
    e_thrust = thrust_energy(t, log.thrust, robot.params)
    e_joint = float(np.sum(np.abs(log.joint_torque * log.joint_vel)) * setup.plant.config.control_dt)
    weight = robot.mass * GRAVITY
    metrics = {
        "scenario": scenario,
        "params": params,
        "seed": seed,
        "sim_time_s": round(sim_time, 4),
        "wall_time_s": round(wall_time, 3),
        "realtime_factor": round(sim_time / wall_time, 2) if wall_time > 0 else None,
        "fell": bool(falls.any()),
        "fall_time_s": round(float(t[np.argmax(falls)]), 3) if falls.any() else None,
        "success": False,
        "distance_m": round(distance, 4),
        "mean_speed_mps": round(distance / moving_time, 4),
        "max_lateral_drift_m": round(lateral_drift(log, direction, start), 4),
        "max_roll_deg": round(float(np.degrees(np.max(np.abs(log.imu_true_rpy[:, 0])))), 3),
        "max_pitch_deg": round(float(np.degrees(np.max(np.abs(log.imu_true_rpy[:, 1])))), 3),
        "thrust_mean_n": [round(float(x), 3) for x in log.thrust.mean(axis=0)],
        "thrust_max_n": [round(float(x), 3) for x in log.thrust.max(axis=0)],
        "thrust_energy_j": round(e_thrust, 2),
        "joint_energy_j": round(e_joint, 2),
        "cost_of_transport": round((e_thrust + e_joint) / (weight * distance), 3) if distance > 0.05 else None,
        "max_friction_ratio": round(friction_ratio, 4),
        "max_foot_slip_m": round(foot_slip(log), 4),
        "max_foot_sliding_m": round(foot_sliding(log, robot, terrain), 4),
        "limit_violations": int(violations),
        "constraint_violations": violated,
        "friction_edge_ticks": at_edge,
        "qp_failures": qp_failures,
        "mpc_failures": mpc_failures,
        "controller_tick_us": _percentiles(log.tick_us),
        "mpc_solve_us": _percentiles(mpc_us) if mpc_us is not None else {"median": None, "p99": None},
    }
    if setup.extra_metrics is not None:
        metrics.update(setup.extra_metrics(log))
    metrics["success"] = bool(setup.success(log, metrics))
    return metrics
