"""The thesis's figures for a run, as PNG files (matplotlib, no display needed).

``write_plots(result, directory)`` writes:

* ``joint_angles_left.png``, ``joint_angles_right.png``: commanded and measured joint angles per leg
  (thesis figs. "Joint angles for left/right leg");
* ``body_height_thrust.png``: base height and each fan's thrust (thesis fig. "Body position and thruster force");
* ``ground_reaction_forces.png``: normal and tangential force per foot, from MuJoCo's contacts;
* ``pitch_roll.png``: raw and filtered IMU pitch and roll (thesis fig. "Filtered pitch and roll data");
* ``capture_point.png``: the capture law's foot offsets (thesis fig. "Capture point co-ordinate generation");
* ``state_estimate.png`` (with ``estimator=on``): the base velocity the controller estimated against MuJoCo's, its
  error, the tilt and yaw errors and the horizontal drift.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from harpy_wbc.metrics.estimate import estimate_errors  # noqa: E402
from harpy_wbc.model.robot import LEG_JOINTS  # noqa: E402

COLORS = {"left": "tab:blue", "right": "tab:red"}


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_plots(result, directory: str | Path) -> list[Path]:
    """Write the run's figures into ``directory`` (created); returns the paths."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    log, name = result.log, result.metrics["scenario"]
    t = log.t
    paths = []
    for i, side in enumerate(("left", "right")):
        fig, axes = plt.subplots(3, 1, figsize=(8, 6.5), sharex=True)
        for j, joint in enumerate(LEG_JOINTS):
            ax = axes[j]
            ax.plot(t, np.degrees(log.joint_q[:, 3 * i + j]), color=COLORS[side], label="measured")
            if result.setup.plant.config.drive_mode == "position":
                ax.plot(t, np.degrees(log.joint_cmd[:, 3 * i + j]), "k--", lw=0.8, label="command")
            ax.set_ylabel(f"{joint} (deg)")
            ax.grid(alpha=0.3)
        axes[0].legend(loc="upper right", fontsize=8)
        axes[0].set_title(f"{name}: {side} leg joint angles")
        axes[-1].set_xlabel("time (s)")
        paths.append(_save(fig, out / f"joint_angles_{side}.png"))

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    ax1.plot(t, log.q[:, 2], "k")
    ax1.set_ylabel("base height z (m)")
    ax1.set_title(f"{name}: body height and thrust")
    ax1.grid(alpha=0.3)
    for i, side in enumerate(("left", "right")):
        ax2.plot(t, log.thrust[:, i], color=COLORS[side], label=f"{side} fan")
    ax2.set_ylabel("thrust (N)")
    # at least 0 .. 1 N: with the fans off the solver's 1e-12 N round-off would fill the panel
    ax2.set_ylim(0.0, max(1.0, 1.05 * float(np.max(log.thrust, initial=0.0))))
    ax2.set_xlabel("time (s)")
    ax2.legend(loc="upper right", fontsize=8)
    ax2.grid(alpha=0.3)
    paths.append(_save(fig, out / "body_height_thrust.png"))

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for i, side in enumerate(("left", "right")):
        f = log.foot_force[:, i]
        ax1.plot(t, f[:, 2], color=COLORS[side], label=side)
        ax2.plot(t, np.linalg.norm(f[:, :2], axis=1), color=COLORS[side], label=side)
    ax1.set_ylabel("normal force (N)")
    ax1.set_title(f"{name}: ground reaction forces (MuJoCo contacts)")
    ax2.set_ylabel("tangential force (N)")
    ax2.set_xlabel("time (s)")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    paths.append(_save(fig, out / "ground_reaction_forces.png"))

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for ax, k, column, label in ((ax1, 1, "pitch_f", "pitch"), (ax2, 0, "roll_f", "roll")):
        ax.plot(t, np.degrees(log.imu_rpy[:, k]), color="0.7", lw=0.6, label="IMU (noisy)")
        ax.plot(t, np.degrees(getattr(log, column)), "k", label="filtered")
        ax.plot(t, np.degrees(log.imu_true_rpy[:, k]), "g:", lw=0.8, label="true")
        ax.axhline(3.0, color="tab:orange", lw=0.6, ls="--")
        ax.axhline(-3.0, color="tab:orange", lw=0.6, ls="--", label="+/-3 deg band")
        ax.set_ylabel(f"{label} (deg)")
        ax.grid(alpha=0.3)
    ax1.legend(loc="upper right", fontsize=8)
    ax1.set_title(f"{name}: pitch and roll")
    ax2.set_xlabel("time (s)")
    paths.append(_save(fig, out / "pitch_roll.png"))

    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.plot(t, log.capture[:, 0], label="x (forward)")
    ax.plot(t, log.capture[:, 1], label="y (left)")
    ax.set_ylabel("capture offset (m)")
    ax.set_xlabel("time (s)")
    ax.set_title(f"{name}: capture point coordinates")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    paths.append(_save(fig, out / "capture_point.png"))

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
