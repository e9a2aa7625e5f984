"""A run's figures as PNG files (matplotlib, no display needed), each signal against its reference and limit.

``write_plots(result, directory)`` writes:

* ``joint_angles_left.png``, ``joint_angles_right.png``: measured joint angles per leg, the command (position
  drive), and the joint's range from the URDF, with the time spent on a stop marked;
* ``joint_torques.png``: each drive's torque against its peak (``drive.peak_torque``, 8.5 N m);
* ``body_height_thrust.png``: base height and CoM height against the CoM reference; each fan's thrust against
  its command, the QP's allocation, the MPC's plan and the fan's 53 N;
* ``ground_reaction_forces.png``: normal force per foot (MuJoCo's contacts) against the QP's plan, and the
  friction ratio |f_t| / f_n against the friction coefficient;
* ``pitch_roll.png``: the IMU's pitch and roll, the controller's filtered estimate where it has one, the truth;
* ``top_view.png``: CoM path, where the feet stood, the planned footholds and the capture point, seen from above;
* ``solve_times.png``: the controller's tick and the MPC's solves (microseconds);
* ``capture_offsets.png`` (the thesis baseline): the capture law's foot offsets;
* ``state_estimate.png`` (with ``estimator=on``): the base velocity the controller estimated against MuJoCo's, its
  error, the tilt and yaw errors and the horizontal drift.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from harpy_wbc.metrics import CONTACT_FORCE_N  # noqa: E402
from harpy_wbc.metrics.estimate import estimate_errors  # noqa: E402
from harpy_wbc.model.robot import ACTUATED_JOINTS, LEG_JOINTS  # noqa: E402
from harpy_wbc.world import SIDES  # noqa: E402

COLORS = {"left": "tab:blue", "right": "tab:red"}
LIMIT = {"color": "tab:red", "lw": 0.8, "ls": "--"}


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _finite(values) -> bool:
    return bool(np.any(np.isfinite(values)))


def write_plots(result, directory: str | Path) -> list[Path]:
    """Write the run's figures into ``directory`` (created); returns the paths."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    log, name = result.log, result.metrics["scenario"]
    robot = result.setup.plant.robot
    p = robot.params
    t = log.t
    paths = []
    lower = np.degrees(robot.model.lowerPositionLimit[[robot.q_index[n] for n in ACTUATED_JOINTS]])
    upper = np.degrees(robot.model.upperPositionLimit[[robot.q_index[n] for n in ACTUATED_JOINTS]])
    dt = result.setup.plant.config.control_dt
    for i, side in enumerate(SIDES):
        fig, axes = plt.subplots(3, 1, figsize=(8, 6.5), sharex=True)
        for j, joint in enumerate(LEG_JOINTS):
            ax, k = axes[j], 3 * i + j
            angle = np.degrees(log.joint_q[:, k])
            ax.plot(t, angle, color=COLORS[side], label="measured")
            if result.setup.plant.config.drive_mode == "position":
                ax.plot(t, np.degrees(log.joint_cmd[:, k]), "k--", lw=0.8, label="command")
            on_stop = (angle <= lower[k] + 0.5) | (angle >= upper[k] - 0.5)
            ax.axhline(lower[k], **LIMIT, label="range (URDF)")
            ax.axhline(upper[k], **LIMIT)
            if on_stop.any():
                ax.fill_between(t, lower[k], upper[k], where=on_stop, color="tab:red", alpha=0.12, lw=0,
                                label=f"within 0.5 deg of a stop: {on_stop.sum() * dt:.2f} s")
            ax.set_ylabel(f"{joint} (deg)")
            ax.grid(alpha=0.3)
            ax.legend(loc="upper right", fontsize=7)
        axes[0].set_title(f"{name}: {side} leg joint angles")
        axes[-1].set_xlabel("time (s)")
        paths.append(_save(fig, out / f"joint_angles_{side}.png"))

    fig, axes = plt.subplots(3, 1, figsize=(8, 6.5), sharex=True)
    for j, joint in enumerate(LEG_JOINTS):
        ax = axes[j]
        for i, side in enumerate(SIDES):
            ax.plot(t, log.joint_torque[:, 3 * i + j], color=COLORS[side], lw=0.8, label=side)
        ax.axhline(p.drive.peak_torque, **LIMIT, label=f"peak {p.drive.peak_torque} N m")
        ax.axhline(-p.drive.peak_torque, **LIMIT)
        ax.set_ylabel(f"{joint} (N m)")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=7, ncol=3)
    axes[0].set_title(f"{name}: drive torques (as applied)")
    axes[-1].set_xlabel("time (s)")
    paths.append(_save(fig, out / "joint_torques.png"))

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    ax1.plot(t, log.q[:, 2], "0.5", lw=0.8, label="base z")
    ax1.plot(t, log.com[:, 2], "k", label="CoM z")
    if log.has("com_ref") and _finite(log.com_ref[:, 2]):
        ax1.plot(t, log.com_ref[:, 2], "k--", lw=0.8, label="CoM reference")
    ax1.set_ylabel("height (m)")
    ax1.set_title(f"{name}: height and thrust")
    ax1.legend(loc="upper right", fontsize=7)
    ax1.grid(alpha=0.3)
    for i, side in enumerate(SIDES):
        c = COLORS[side]
        ax2.plot(t, log.thrust[:, i], color=c, label=f"{side} fan")
        ax2.plot(t, log.thrust_cmd[:, i], color=c, lw=0.5, alpha=0.5, label="command" if i == 0 else None)
        if log.has("thrust_plan") and _finite(log.thrust_plan[:, i]):
            ax2.plot(t, log.thrust_plan[:, i], color=c, lw=0.6, ls=":", label="MPC plan" if i == 0 else None)
    ax2.axhline(p.thruster.max_thrust, **LIMIT, label=f"{p.thruster.max_thrust:.0f} N per fan")
    ax2.set_ylabel("thrust (N)")
    top = float(np.nanmax(np.concatenate([log.thrust.ravel(), log.thrust_cmd.ravel(), [1.0]])))
    # the limit line is shown when the thrust comes within a third of it; the panel is scaled to the thrust
    ax2.set_ylim(0.0, 1.1 * (p.thruster.max_thrust if top > 0.66 * p.thruster.max_thrust else top))
    ax2.set_xlabel("time (s)")
    ax2.legend(loc="upper right", fontsize=7, ncol=2)
    ax2.grid(alpha=0.3)
    paths.append(_save(fig, out / "body_height_thrust.png"))

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    mu = p.contact.friction
    for i, side in enumerate(SIDES):
        f = log.foot_force[:, i]
        ax1.plot(t, f[:, 2], color=COLORS[side], label=f"{side} (MuJoCo)")
        if log.has("planned_force") and _finite(log.planned_force[:, i, 2]):
            ax1.plot(t, log.planned_force[:, i, 2], color=COLORS[side], lw=0.7, ls="--",
                     label="QP plan" if i == 0 else None)
        stance = f[:, 2] > CONTACT_FORCE_N
        ratio = np.where(stance, np.linalg.norm(f[:, :2], axis=1) / np.maximum(f[:, 2], 1e-9), np.nan)
        ax2.plot(t, ratio, color=COLORS[side], lw=0.8, label=side)
    ax2.axhline(mu, **LIMIT, label=f"friction coefficient {mu}")
    ax1.set_ylabel("normal force (N)")
    ax1.set_title(f"{name}: ground reaction forces")
    ax2.set_ylabel("|f_t| / f_n in stance")
    ax2.set_ylim(0.0, 1.25 * mu)
    ax2.set_xlabel("time (s)")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=7)
    paths.append(_save(fig, out / "ground_reaction_forces.png"))

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for ax, k, column, label in ((ax1, 1, "pitch_f", "pitch"), (ax2, 0, "roll_f", "roll")):
        ax.plot(t, np.degrees(log.imu_rpy[:, k]), color="0.7", lw=0.6, label="IMU")
        if _finite(getattr(log, column)):
            ax.plot(t, np.degrees(getattr(log, column)), "k", label="controller's filter")
        ax.plot(t, np.degrees(log.imu_true_rpy[:, k]), "g:", lw=0.8, label="true (MuJoCo)")
        ax.set_ylabel(f"{label} (deg)")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=7)
    ax1.set_title(f"{name}: pitch and roll")
    ax2.set_xlabel("time (s)")
    paths.append(_save(fig, out / "pitch_roll.png"))

    paths.append(_top_view(log, name, out / "top_view.png"))

    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.plot(t, log.tick_us, color="0.4", lw=0.5, label="controller tick")
    if log.has("mpc_solve_us") and _finite(log.mpc_solve_us):
        solved = np.isfinite(log.mpc_solve_us)
        ax.plot(t[solved], log.mpc_solve_us[solved], ".", color="tab:purple", ms=3, label="MPC solve")
    ax.axhline(1e6 * dt, **LIMIT, label=f"control period {1e3 * dt:.0f} ms")
    ax.set_yscale("log")
    ax.set_ylabel("time (us)")
    ax.set_xlabel("simulated time (s)")
    ax.set_title(f"{name}: solve times (this machine's wall clock)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="upper right", fontsize=7)
    paths.append(_save(fig, out / "solve_times.png"))

    baseline = not (log.has("capture_point") and _finite(log.capture_point))
    if baseline and _finite(log.capture) and np.nanpercentile(np.abs(log.capture), 95) > 1e-3:
        fig, ax = plt.subplots(figsize=(8, 3.5))
        ax.plot(t, log.capture[:, 0], label="x (forward)")
        ax.plot(t, log.capture[:, 1], label="y (left)")
        ax.set_ylabel("capture offset (m)")
        ax.set_xlabel("time (s)")
        ax.set_title(f"{name}: the capture law's foot offsets")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
        paths.append(_save(fig, out / "capture_offsets.png"))

    errors = estimate_errors(log)
    if errors and len(errors["t"]):  # the controller ran on the base-state estimator: its view against MuJoCo's
        te = errors["t"]
        fig, (ax1, ax2, ax3) = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
        for k, (axis, color) in enumerate((("x", "tab:blue"), ("y", "tab:orange"), ("z", "tab:green"))):
            ax1.plot(te, errors["true_velocity"][:, k], color=color, lw=1.0, label=f"{axis} (MuJoCo)")
            ax1.plot(te, errors["true_velocity"][:, k] + errors["velocity"][:, k], color="k", lw=0.6, ls="--",
                     label="estimate" if k == 0 else None)
            ax2.plot(te, errors["velocity"][:, k], color=color, lw=0.8, label=axis)
        ax1.set_ylabel("base velocity (m/s)")
        ax1.set_title(f"{name}: the controller's base estimate against MuJoCo's state")
        ax2.set_ylabel("velocity error (m/s)")
        ax3.plot(te, np.degrees(np.hypot(errors["attitude"][:, 0], errors["attitude"][:, 1])), "k", lw=0.8, label="tilt (deg)")
        ax3.plot(te, np.degrees(errors["attitude"][:, 2]), "tab:purple", lw=0.8, label="yaw (deg)")
        ax3.plot(te, 100.0 * np.hypot(errors["position"][:, 0], errors["position"][:, 1]), "tab:red", lw=0.8,
                 label="horizontal drift (cm)")
        ax3.set_ylabel("attitude error (deg), drift (cm)")
        ax3.set_xlabel("time (s)")
        for ax in (ax1, ax2, ax3):
            ax.grid(alpha=0.3)
            ax.legend(loc="upper right", fontsize=7, ncol=4)
        paths.append(_save(fig, out / "state_estimate.png"))
    return paths


def _top_view(log, name: str, path: Path) -> Path:
    """CoM path, where each foot touched down against where the plan put it, and the capture point, seen from above
    (world x, y)."""
    fig, ax = plt.subplots(figsize=(8, 5))
    ax.plot(log.com[:, 0], log.com[:, 1], "k", lw=1.0, label="CoM")
    planned = log.has("foothold") and _finite(log.foothold)
    for i, side in enumerate(SIDES):
        stance = log.foot_force[:, i, 2] > CONTACT_FORCE_N
        down = np.flatnonzero(stance[1:] & ~stance[:-1]) + 1  # touchdowns
        down = np.concatenate([[0], down]) if stance[0] else down
        ax.plot(log.foot_pos[down, i, 0], log.foot_pos[down, i, 1], "o", color=COLORS[side], ms=6,
                label=f"{side} foot touchdown")
        if planned:
            before = down[down > 0] - 1  # the plan the swing flew to
            ax.plot(log.foothold[before, 0], log.foothold[before, 1], "o", mfc="none", color="goldenrod", ms=9,
                    label="planned foothold" if i == 0 else None)
    if log.has("capture_point") and _finite(log.capture_point):
        ax.plot(log.capture_point[:, 0], log.capture_point[:, 1], color="tab:purple", lw=0.6, label="capture point")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m, world)")
    ax.set_ylabel("y (m, world)")
    ax.set_title(f"{name}: seen from above")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=7)
    return _save(fig, path)
