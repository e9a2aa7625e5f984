#!/usr/bin/env python3
"""Regenerate the figures and replays the docs show (docs/figures/NAME/*.png, docs/replays/NAME.html).

Usage: python scripts/make_doc_figures.py [NAME ...]   (default: every documented run)
"""

import contextlib
import io
import json
import sys
from pathlib import Path

from harpy_wbc import scenarios
from harpy_wbc.viz.plots import write_plots
from harpy_wbc.viz.replay import write_replay

DOCS = Path(__file__).resolve().parents[1] / "docs"
RUNS = {  # name: (scenario, overrides, duration or None for the scenario's own)
    "drop-walk": ("drop-walk", {}, None),
    "trot-capture": ("trot-capture", {"push_ns": 1.5}, None),
    "stand": ("stand", {"push_ns": 2.0}, None),
    "walk": ("walk", {"speed": 0.5}, 8.0),
    "walk-estimator": ("walk", {"speed": 0.5, "estimator": True}, 6.0),
    "slope": ("slope", {"slope_deg": 30.0}, None),
    "jump": ("jump", {"obstacle_height_m": 1.0}, None),
    "push": ("push", {"impulse_ns": 3.0}, None),
    "lunar": ("lunar", {"gravity_fraction": 0.17}, 6.0),
    "thruster-failure": ("thruster-failure", {"fail": "left"}, 10.0),  # the default: the left fan at 3 s
}


def snapshots(result, directory: Path, picks: dict, camera=(1.6, -1.8, 0.9)) -> None:
    """Replay frames as pictures, ``picks`` = {name: log index} -> directory/NAME.png, the camera following the base
    from ``camera`` (m, relative to it)."""
    import meshcat.transformations as mt

    from harpy_wbc.viz.browser import chromium_path, screenshot
    from harpy_wbc.viz.replay import ReplayScene

    if chromium_path() is None:
        print("snapshots skipped: no chromium")
        return
    log, plant = result.log, result.setup.plant
    for name, k in picks.items():
        scene = ReplayScene(plant.robot, plant.config.terrain)
        scene.show(log.q[k], log.thrust[k], log.foot_force[k])
        scene.vis.set_transform(mt.translation_matrix([-float(log.q[k, 0]), -float(log.q[k, 1]), 0.55 - float(log.q[k, 2])]))
        scene.look_from(list(camera))
        page = directory / f"{name}.html"
        page.write_text(scene.vis.static_html())
        screenshot(page, directory / f"{name}.png", width=800, height=500)
        page.unlink()


def jump_snapshots(result, directory: Path) -> None:
    """The jump's apex and the pose 1 s after its landing, with the box (docs/figures/jump/{apex,landed}.png)."""
    import numpy as np

    log, landing = result.log, result.metrics["landing_time_s"]
    picks = {"apex": int(np.argmax(log.q[:, 2]))}
    if landing is not None:
        picks["landed"] = int(np.searchsorted(log.t, landing + 1.0))
    snapshots(result, directory, picks)


def slope_snapshots(result, directory: Path) -> None:
    """Two poses on the slope, 9 s and 12 s into the run (docs/figures/slope/climb_*.png)."""
    import numpy as np

    snapshots(result, directory, {f"climb_{t}s": min(int(np.searchsorted(result.log.t, t)), len(result.log) - 1) for t in (9, 12)},
              camera=(-0.6, -2.0, 0.5))  # from the side and downhill: uphill the camera would be inside the slope


def replay_moments(page: Path, directory: Path, moments) -> None:
    """Pictures of a replay at ``moments`` (s): directory/replay_Ts.png."""
    from harpy_wbc.viz.browser import chromium_path, screenshot

    if chromium_path() is None:
        print("replay pictures skipped: no chromium")
        return
    for t in moments:
        screenshot(page, directory / f"replay_{t:.1f}s.png", width=800, height=500, moment=t)


def robot_picture(directory: Path) -> None:
    """The standing robot from the front (docs/figures/robot/front.png)."""
    from harpy_wbc import load_harpy
    from harpy_wbc.viz.browser import chromium_path, screenshot
    from harpy_wbc.viz.replay import pose_page

    if chromium_path() is None:
        return
    robot = load_harpy()
    directory.mkdir(parents=True, exist_ok=True)
    page = pose_page(robot, robot.q_neutral, directory / "front.html", thrust=(12.0, 12.0), eye=[1.4, 0.5, 0.5])
    screenshot(page, directory / "front.png", width=700, height=500)
    page.unlink()


def main(names) -> int:
    if not names:
        robot_picture(DOCS / "figures" / "robot")
    for name in names or RUNS:
        scenario, overrides, duration = RUNS[name]
        result = scenarios.run(scenario, overrides, duration=duration)
        write_plots(result, DOCS / "figures" / name)
        page = DOCS / "replays" / f"{name}.html"
        if name == "walk-estimator":
            page = DOCS / "figures" / name / "replay.html"
        with contextlib.redirect_stdout(io.StringIO()):
            write_replay(result, page)
        if name == "walk":
            replay_moments(page, DOCS / "figures" / name, (1.0, 2.0))
        if name == "walk-estimator":
            page.unlink()
        metrics = {k: v for k, v in result.metrics.items() if k not in ("wall_time_s", "realtime_factor", "controller_tick_us")}
        (DOCS / "figures" / name / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
        if name == "jump":
            jump_snapshots(result, DOCS / "figures" / name)
        if name == "slope":
            slope_snapshots(result, DOCS / "figures" / name)
        print(f"{name}: success {result.metrics['success']}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
