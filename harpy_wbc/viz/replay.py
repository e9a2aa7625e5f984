"""Offline meshcat replay of a run: a self-contained HTML page with the animation (playable offline).

The robot is drawn from the URDF's visual shapes (Pinocchio's visual geometry model), posed from the
simulator's logged configurations at ``fps`` frames per second; each fan's thrust is drawn as a bar
along its axis, 1 cm per newton. meshcat's ``static_html()`` keeps animations set with
``set_animation``, so the file plays without a server.
"""

from __future__ import annotations

import math
from pathlib import Path

import meshcat
import meshcat.geometry as mg
import meshcat.transformations as mt
import numpy as np
import pinocchio as pin

from harpy_wbc.model.robot import THRUSTER_FRAMES, HarpyModel

THRUST_BAR_M_PER_N = 0.01


def _material(rgba) -> mg.MeshLambertMaterial:
    r, g, b, a = (float(c) for c in rgba)
    color = (int(r * 255) << 16) + (int(g * 255) << 8) + int(b * 255)
    return mg.MeshLambertMaterial(color=color, opacity=a, transparent=a < 1.0)


def _shape(geometry):
    """meshcat geometry and its local offset for a coal shape (meshcat cylinders lie along y)."""
    name = type(geometry).__name__
    if name == "Box":
        return mg.Box((2.0 * np.asarray(geometry.halfSide)).tolist()), np.eye(4)
    if name == "Cylinder":
        return mg.Cylinder(2.0 * geometry.halfLength, geometry.radius), mt.rotation_matrix(math.pi / 2, [1, 0, 0])
    if name == "Sphere":
        return mg.Sphere(geometry.radius), np.eye(4)
    raise ValueError(f"replay cannot draw a {name}")


class ReplayScene:
    """A meshcat scene of Harpy and its terrain, posed from Pinocchio configurations."""

    def __init__(self, robot: HarpyModel, terrain=None, visualizer: meshcat.Visualizer | None = None):
        self.robot = robot
        self.vis = visualizer if visualizer is not None else meshcat.Visualizer()
        self.geom_model = pin.buildGeomFromUrdf(robot.model, str(robot.urdf_path), pin.GeometryType.VISUAL)
        self.geom_data = self.geom_model.createData()
        self.offsets = {}
        self.vis.delete()
        for obj in self.geom_model.geometryObjects:
            shape, offset = _shape(obj.geometry)
            path = f"harpy/{obj.name}"
            self.vis[path].set_object(shape, _material(obj.meshColor))
            self.offsets[path] = (self.geom_model.getGeometryId(obj.name), offset)
        for frame in THRUSTER_FRAMES:
            self.vis[f"thrust/{frame}"].set_object(mg.Cylinder(1.0, 0.012), _material((1.0, 0.55, 0.0, 0.9)))
        self.vis["ground"].set_object(mg.Box([20.0, 6.0, 0.01]), _material((0.85, 0.85, 0.8, 1.0)))
        self.vis["ground"].set_transform(mt.translation_matrix([0.0, 0.0, -0.005]))
        if terrain is not None:
            self._terrain(terrain)
        self.look_at([0.0, 0.0, 0.35], [1.3, -1.1, 0.75])

    def look_at(self, target, eye) -> None:
        """Point the default camera from ``eye`` at ``target`` (world frame, m)."""
        target, eye = np.asarray(target, float), np.asarray(eye, float)
        self.vis["/Cameras/default"].set_transform(mt.translation_matrix(target))
        rel = eye - target  # meshcat's camera node is y-up: world (x, y, z) is (x, z, -y) there
        self.vis["/Cameras/default/rotated/<object>"].set_property("position", [rel[0], rel[2], -rel[1]])

    def _terrain(self, terrain) -> None:
        if terrain.slope_deg:
            angle = math.radians(terrain.slope_deg)
            length = 20.0
            pose = mt.translation_matrix([terrain.slope_start_x + 0.5 * length * math.cos(angle), 0.0,
                                          0.5 * length * math.sin(angle)]) @ mt.rotation_matrix(-angle, [0, 1, 0])
            self.vis["slope"].set_object(mg.Box([length, 4.0, 0.01]), _material((0.7, 0.75, 0.7, 1.0)))
            self.vis["slope"].set_transform(pose)
        for i, box in enumerate(terrain.boxes):
            self.vis[f"box_{i}"].set_object(mg.Box(list(box.size)), _material((0.6, 0.45, 0.3, 1.0)))
            self.vis[f"box_{i}"].set_transform(mt.translation_matrix(list(box.center)))

    def transforms(self, q: np.ndarray, thrust=(0.0, 0.0)) -> dict[str, np.ndarray]:
        """World transform of every drawn object for configuration ``q`` and thrust (N)."""
        pin.forwardKinematics(self.robot.model, self.robot.data, q)
        pin.updateFramePlacements(self.robot.model, self.robot.data)
        pin.updateGeometryPlacements(self.robot.model, self.robot.data, self.geom_model, self.geom_data)
        out = {}
        for path, (gid, offset) in self.offsets.items():
            out[path] = self.geom_data.oMg[gid].homogeneous @ offset
        for frame, f in zip(THRUSTER_FRAMES, thrust):
            placement = self.robot.data.oMf[self.robot.frame_ids[frame]]
            length = max(float(f), 1e-3) * THRUST_BAR_M_PER_N
            bar = mt.translation_matrix([0.0, 0.0, 0.03 + 0.5 * length]) @ mt.rotation_matrix(math.pi / 2, [1, 0, 0]) \
                @ np.diag([1.0, length, 1.0, 1.0])
            out[f"thrust/{frame}"] = placement.homogeneous @ bar
        return out

    def show(self, q: np.ndarray, thrust=(0.0, 0.0)) -> None:
        for path, transform in self.transforms(q, thrust).items():
            self.vis[path].set_transform(transform)

    def animate(self, times, configurations, thrusts, fps: float = 30.0) -> None:
        """Set an animation of the logged run (times in s)."""
        anim = meshcat.animation.Animation(default_framerate=fps)
        times = np.asarray(times)
        n_frames = max(1, int(math.floor((times[-1] - times[0]) * fps)) + 1)
        for k in range(n_frames):
            i = min(int(np.searchsorted(times, times[0] + k / fps)), len(times) - 1)
            with anim.at_frame(self.vis, k) as frame:
                for path, transform in self.transforms(configurations[i], thrusts[i]).items():
                    frame[path].set_transform(transform)
        self.show(configurations[0], thrusts[0])
        self.vis.set_animation(anim, play=True, repetitions=1)


def write_replay(result, path: str | Path, fps: float = 30.0) -> Path:
    """Write the run's replay as one self-contained HTML file."""
    plant = result.setup.plant
    scene = ReplayScene(plant.robot, plant.config.terrain)
    log = result.log
    scene.animate(log.t, log.q, log.thrust, fps)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(scene.vis.static_html())
    return path
