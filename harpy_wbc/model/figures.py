"""Headline figures of the robot (mass, size, limits, thrust-to-weight), computed from the loaded model."""

from __future__ import annotations

import math

import numpy as np

from harpy_wbc.model.robot import THRUSTER_FRAMES, HarpyModel
from harpy_wbc.world.constants import GRAVITY


def robot_figures(robot: HarpyModel) -> dict:
    """Figures of Harpy in its neutral standing pose, SI units (angles in degrees for people)."""
    p = robot.params
    q = robot.q_neutral
    g = p.geometry
    thrusters = [robot.frame_position(q, f) for f in THRUSTER_FRAMES]
    feet = [robot.frame_position(q, f"{s}_foot") for s in ("left", "right")]
    torso_top = q[2] + g.torso_center[2] + 0.5 * g.torso_size[2]
    top = max([torso_top] + [t[2] + 0.5 * g.duct_length for t in thrusters])
    bottom = min(f[2] for f in feet) - g.foot_radius
    half_width = max([abs(t[1]) + 0.5 * g.duct_diameter for t in thrusters] + [abs(f[1]) + g.foot_radius for f in feet])
    weight = robot.mass * GRAVITY
    limits = {}
    for name, jid in robot.joint_ids.items():
        lo, hi = robot.model.lowerPositionLimit[robot.q_index[name]], robot.model.upperPositionLimit[robot.q_index[name]]
        unit = "m" if "spring" in name else "deg"
        scale = 1.0 if unit == "m" else 180.0 / math.pi
        limits[name] = {"lower": round(lo * scale, 3), "upper": round(hi * scale, 3), "unit": unit,
                        "effort": float(robot.model.effortLimit[robot.v_index[name]]),
                        "velocity": float(robot.model.velocityLimit[robot.v_index[name]])}
    return {
        "mass_kg": round(robot.mass, 4),
        "standing_height_m": round(float(top - bottom), 4),
        "width_m": round(float(2 * half_width), 4),
        "hip_height_m": round(float(q[2]), 4),
        "leg_reach_m": [round(robot.geometry.min_reach, 4), round(robot.geometry.max_reach, 4)],
        "thrust_max_n": p.thruster.max_thrust,
        "thrust_to_weight": round(2 * p.thruster.max_thrust / weight, 3),
        "thruster_lateral_arm_m": round(float(np.mean([abs(t[1]) for t in thrusters])), 4),
        "joint_peak_torque_nm": p.drive.peak_torque,
        "joint_max_velocity_radps": p.drive.max_velocity,
        "ankle_spring": {"stiffness_npm": p.ankle_spring.stiffness, "preload_n": p.ankle_spring.preload,
                         "stroke_m": p.ankle_spring.stroke},
        "friction": p.contact.friction,
        "joint_limits": limits,
        "urdf": str(robot.urdf_path),
    }
