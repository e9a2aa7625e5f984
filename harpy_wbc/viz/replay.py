"""meshcat views of Harpy: the offline replay of a run, the live view, and single-pose pages.

The robot is drawn from the URDF's visual shapes (Pinocchio's visual geometry model). Overlays a
control person wants to see: each fan's thrust as an orange bar along its axis (1 cm per newton),
the CoM (a black ball) and its ground projection, each foot's ground reaction force as a green bar
(1 cm per 2 N) with its friction cone while the foot bears load (translucent), the capture point
(a purple disc on the ground) and the next planned foothold (yellow disc).

A replay is one HTML file, written with no server (:mod:`harpy_wbc.viz.static_scene`). Its animation
carries each object's position, rotation, scale and visibility per frame, so bars change length
and overlays appear and vanish as in the log; the scene moves under the camera so that the robot
stays in view. ``replay.html#t=1.5`` opens it stopped at 1.5 s.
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
from harpy_wbc.viz.static_scene import static_visualizer
from harpy_wbc.world import SIDES

THRUST_BAR_M_PER_N = 0.01
GRF_BAR_M_PER_N = 0.005
SCALED = {f"thrust/{frame}" for frame in THRUSTER_FRAMES} | {f"overlays/grf_{side}" for side in SIDES}  # the bars
COLORS = {"thrust": (1.0, 0.55, 0.0, 0.95), "com": (0.05, 0.05, 0.05, 1.0), "grf": (0.1, 0.75, 0.2, 0.9),
          "cone": (0.1, 0.75, 0.2, 0.18), "capture": (0.55, 0.2, 0.75, 1.0), "foothold": (0.95, 0.85, 0.1, 0.9)}


def _bar(start: np.ndarray, vector: np.ndarray) -> np.ndarray | None:
    """Transform that maps meshcat's unit cylinder (along y, centred) onto the segment start -> start + vector
    (None for a segment too short to draw)."""
    length = float(np.linalg.norm(vector))
    if length < 1e-6:
        return None
    y = vector / length
    x = np.cross(y, [0.0, 0.0, 1.0]) if abs(y[2]) < 0.99 else np.cross(y, [1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    z = np.cross(x, y)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = x, y * length, z
    T[:3, 3] = start + 0.5 * vector
    return T


def decompose(transform: np.ndarray) -> tuple[list, list, list]:
    """Position, quaternion (x, y, z, w, three.js order) and scale of a transform ``[R diag(s) | p]`` (R a rotation)."""
    scale = np.linalg.norm(transform[:3, :3], axis=0)
    rotation = np.eye(4)
    rotation[:3, :3] = transform[:3, :3] / scale
    w, x, y, z = mt.quaternion_from_matrix(rotation)
    return transform[:3, 3].tolist(), [x, y, z, w], scale.tolist()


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

    def __init__(self, robot: HarpyModel, terrain=None, visualizer: meshcat.Visualizer | None = None,
                 show_ground: bool = True):
        self.robot = robot
        self.vis = visualizer if visualizer is not None else static_visualizer()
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
            self.vis[f"thrust/{frame}"].set_object(mg.Cylinder(1.0, 0.012), _material(COLORS["thrust"]))
        self.vis["overlays/com"].set_object(mg.Sphere(0.025), _material(COLORS["com"]))
        self.vis["overlays/com_ground"].set_object(mg.Cylinder(0.003, 0.03), _material(COLORS["com"]))
        self.vis["overlays/capture_point"].set_object(mg.Cylinder(0.004, 0.03), _material(COLORS["capture"]))
        mu = robot.params.contact.friction
        for side in SIDES:
            self.vis[f"overlays/grf_{side}"].set_object(mg.Cylinder(1.0, 0.008), _material(COLORS["grf"]))
            # a cone of half-angle atan(mu), 0.12 m tall, apex at the contact point
            self.vis[f"overlays/cone_{side}"].set_object(mg.Cylinder(0.12, radiusTop=0.12 * mu, radiusBottom=0.0),
                                                          _material(COLORS["cone"]))
        self.vis["overlays/foothold"].set_object(mg.Cylinder(0.003, 0.03), _material(COLORS["foothold"]))
        self.frame_times = np.zeros(0)  # the animation's frame times (s from the log's start)
        self.frame_shift = np.zeros((0, 3))  # per frame, where the scene is moved to keep the robot in view (m)
        self.ground_bounds: tuple | None = None  # ((x_min, y_min), (x_max, y_max)) of the floor drawn, m
        if show_ground:
            self.fit_ground((-10.0, -3.0), (10.0, 3.0))
        if terrain is not None:
            self._terrain(terrain)
        self.camera = [1.3, -1.1, 0.6]
        self.look_from(self.camera)

    def fit_ground(self, low, high, margin: float = 0.0) -> None:
        """Draw the floor (1 cm thick, its top at z = 0) over the world rectangle ``low``-``high`` (x, y; m), grown by
        ``margin`` on every side."""
        low, high = np.asarray(low, float) - margin, np.asarray(high, float) + margin
        size, centre = high - low, 0.5 * (low + high)
        self.vis["ground"].set_object(mg.Box([float(size[0]), float(size[1]), 0.01]), _material((0.85, 0.85, 0.8, 1.0)))
        self.vis["ground"].set_transform(mt.translation_matrix([float(centre[0]), float(centre[1]), -0.005]))
        self.ground_bounds = (tuple(low.tolist()), tuple(high.tolist()))

    def look_from(self, eye) -> None:
        """Put the default camera at ``eye`` (world frame, m). meshcat's orbit controls look at the world origin."""
        self.camera = [float(v) for v in eye]
        # meshcat's camera node is y-up: world (x, y, z) is (x, z, -y) there
        self.vis["/Cameras/default/rotated/<object>"].set_property("position", [self.camera[0], self.camera[2], -self.camera[1]])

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

    def transforms(self, q: np.ndarray, thrust=(0.0, 0.0), forces=None, capture=None,
                   foothold=None) -> dict[str, np.ndarray | None]:
        """World transform of every drawn object (None: not drawn) for configuration ``q``, thrust (N), foot forces
        (2 x 3, N, world; None hides them), the capture point and the next foothold (world x, y; m)."""
        pin.forwardKinematics(self.robot.model, self.robot.data, q)
        pin.updateFramePlacements(self.robot.model, self.robot.data)
        pin.updateGeometryPlacements(self.robot.model, self.robot.data, self.geom_model, self.geom_data)
        out: dict[str, np.ndarray | None] = {}
        for path, (gid, offset) in self.offsets.items():
            out[path] = self.geom_data.oMg[gid].homogeneous @ offset
        for frame, f in zip(THRUSTER_FRAMES, thrust):
            placement = self.robot.data.oMf[self.robot.frame_ids[frame]]
            length = float(f) * THRUST_BAR_M_PER_N
            if not length > 1e-3:  # under 0.1 N (or NaN): no bar
                out[f"thrust/{frame}"] = None
                continue
            bar = mt.translation_matrix([0.0, 0.0, 0.03 + 0.5 * length]) @ mt.rotation_matrix(math.pi / 2, [1, 0, 0]) \
                @ np.diag([1.0, length, 1.0, 1.0])
            out[f"thrust/{frame}"] = placement.homogeneous @ bar
        com = pin.centerOfMass(self.robot.model, self.robot.data, q)
        out["overlays/com"] = mt.translation_matrix(com)
        flat = mt.rotation_matrix(math.pi / 2, [1, 0, 0])  # meshcat cylinders along y -> along z

        def disc(xy):
            if xy is None or not np.all(np.isfinite(xy)):
                return None
            return mt.translation_matrix([float(xy[0]), float(xy[1]), 0.002]) @ flat

        out["overlays/com_ground"] = disc(com[:2])
        out["overlays/capture_point"] = disc(capture)
        out["overlays/foothold"] = disc(foothold)
        radius = self.robot.params.geometry.foot_radius
        for i, side in enumerate(SIDES):
            foot = self.robot.data.oMf[self.robot.frame_ids[f"{side}_foot"]].translation
            contact = foot - np.array([0.0, 0.0, radius])
            f = None if forces is None else np.asarray(forces[i], float)
            loaded = f is not None and f[2] > 2.0
            out[f"overlays/grf_{side}"] = _bar(contact, GRF_BAR_M_PER_N * f) if loaded else None
            out[f"overlays/cone_{side}"] = mt.translation_matrix(contact + [0.0, 0.0, 0.06]) @ flat if loaded else None
        return out

    def show(self, q: np.ndarray, thrust=(0.0, 0.0), forces=None, capture=None, foothold=None) -> None:
        for path, transform in self.transforms(q, thrust, forces, capture, foothold).items():
            self.vis[path].set_property("visible", transform is not None)
            if transform is not None:
                self.vis[path].set_transform(transform)

    def clean_background(self) -> None:
        """White background, no grid or axes (for pictures that are measured)."""
        self.vis["/Background"].set_property("visible", False)
        self.vis["/Grid"].set_property("visible", False)
        self.vis["/Axes"].set_property("visible", False)

    def animate(self, times, configurations, thrusts, fps: float = 30.0, forces=None, captures=None, footholds=None,
                follow=None) -> None:
        """Set an animation of the logged run (times in s; thrusts n x 2, N; forces n x 2 x 3, N; captures and
        footholds n x 2, world m; ``follow`` n x 3, the world point (m) the camera looks at, None: the origin)."""
        anim = meshcat.animation.Animation(default_framerate=fps)
        times = np.asarray(times)
        n_frames = max(1, int(math.floor((times[-1] - times[0]) * fps)) + 1)
        self.frame_times = np.arange(n_frames) / fps
        rows = np.minimum(np.searchsorted(times, times[0] + self.frame_times), len(times) - 1)
        self.frame_shift = np.zeros((n_frames, 3))
        if follow is not None:
            self.frame_shift[:] = -np.asarray(follow, float)[rows]
        shown: dict[str, bool] = {}
        for k, i in enumerate(rows):
            with anim.at_frame(self.vis, k) as frame:
                if follow is not None:
                    frame.set_transform(mt.translation_matrix(self.frame_shift[k]))
                for path, transform in self.transforms(configurations[i], thrusts[i], _row(forces, i), _row(captures, i),
                                                       _row(footholds, i)).items():
                    visible = transform is not None
                    if k == 0 or shown[path] != visible:  # visibility is a step track: its changes suffice
                        frame[path].set_property("visible", "boolean", visible)
                        shown[path] = visible
                    if visible:
                        position, quaternion, scale = decompose(transform)
                        frame[path].set_property("position", "vector3", position)
                        frame[path].set_property("quaternion", "quaternion", quaternion)
                        if path in SCALED:
                            frame[path].set_property("scale", "vector3", scale)
        self.show(configurations[0], thrusts[0], _row(forces, 0), _row(captures, 0), _row(footholds, 0))
        self.vis.set_animation(anim, play=True, repetitions=1)


def _row(series, i: int):
    """Row ``i`` of an optional logged series (None: not logged)."""
    return None if series is None else series[i]


REPLAY_EYE = (0.6, -1.5, 0.35)  # the replay's camera, from the CoM it follows (m, world axes): from the right side
FOLLOW_SMOOTHING_S = 0.5  # the camera follows the CoM averaged over this window (s): steps do not shake it


def _smoothed(times: np.ndarray, xy: np.ndarray, window: float) -> np.ndarray:
    """``xy`` (n x k) averaged over a centred window of ``window`` seconds."""
    dt = float(np.median(np.diff(times))) if len(times) > 1 else 1.0
    half = max(0, int(round(0.5 * window / dt)))
    padded = np.pad(xy, ((half, half), (0, 0)), mode="edge")
    kernel = np.ones(2 * half + 1) / (2 * half + 1)
    return np.column_stack([np.convolve(padded[:, c], kernel, mode="valid") for c in range(xy.shape[1])])


def replay_scene(result, fps: float = 30.0) -> ReplayScene:
    """The animated scene of a run (:func:`write_replay` saves it): the floor covers the whole path, 3 m beyond it,
    and the camera follows the robot's CoM."""
    plant = result.setup.plant
    scene = ReplayScene(plant.robot, plant.config.terrain)
    log = result.log
    captures = None
    if log.has("capture_point") and np.any(np.isfinite(log.capture_point)):
        captures = log.capture_point
    elif log.has("capture") and np.any(np.isfinite(log.capture)):
        captures = log.com[:, :2] + log.capture  # the capture law's offsets are from the CoM
    footholds = log.foothold if log.has("foothold") and np.any(np.isfinite(log.foothold)) else None
    follow = _smoothed(log.t, log.com, FOLLOW_SMOOTHING_S)  # up a slope and over a box too
    scene.animate(log.t, log.q, log.thrust, fps, forces=log.foot_force, captures=captures, footholds=footholds,
                  follow=follow)
    base = log.q[:, :2]
    scene.fit_ground(np.minimum(base.min(axis=0), -3.0), np.maximum(base.max(axis=0), 3.0), margin=3.0)
    for helper in ("/Grid", "/Axes"):  # meshcat's grid and axes stay at the viewer's origin: not the world's
        scene.vis[helper].set_property("visible", False)
    scene.look_from(REPLAY_EYE)
    return scene


def write_replay(result, path: str | Path, fps: float = 30.0) -> Path:
    """Write the run's replay as one self-contained HTML file (no server is started)."""
    scene = replay_scene(result, fps)
    path = Path(path)
    path.write_text(scene.vis.window.html(f"harpy_wbc replay: {result.metrics['scenario']}"))
    return path


def pose_page(robot: HarpyModel, q: np.ndarray, path: str | Path, thrust=(0.0, 0.0), forces=None, eye=None,
              clean: bool = True) -> Path:
    """A self-contained page of one pose (for visual checks): white background, no ground by default."""
    scene = ReplayScene(robot, show_ground=not clean)
    if clean:
        scene.clean_background()
    if eye is not None:
        scene.look_from(eye)
    scene.show(q, thrust, forces)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(scene.vis.window.html())
    return path


def project(points, eye, width: int, height: int, fov_deg: float = 75.0) -> np.ndarray:
    """Pixel coordinates (u right, v down) of world ``points`` seen by meshcat's default camera.

    meshcat's camera is a three.js perspective camera with a 75 deg vertical field of view, at
    ``eye``, looking at the world origin with world z up (checked against screenshots in the tests).
    """
    eye = np.asarray(eye, float)
    f = -eye
    f /= np.linalg.norm(f)
    r = np.cross(f, [0.0, 0.0, 1.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    d = np.atleast_2d(points) - eye
    xc, yc, zc = d @ r, d @ u, d @ f
    t = math.tan(math.radians(fov_deg) / 2)
    x_ndc = xc / zc / (t * width / height)
    y_ndc = yc / zc / t
    return np.column_stack([(x_ndc + 1) / 2 * width, (1 - y_ndc) / 2 * height])
