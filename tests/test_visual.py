"""Visual checks the way a person looks: meshcat pages in headless Chromium, and MuJoCo's own render.

Where Chromium is missing these tests skip with a message saying how to get it; in CI (CI=true) they
must run, so a missing Chromium fails them.
"""

import contextlib
import io
import os

import numpy as np
import pytest
from PIL import Image

from harpy_wbc.viz.browser import INSTALL_HINT, chromium_path, screenshot
from harpy_wbc.viz.replay import pose_page, project

W, H = 800, 600
BEHIND = [-1.6, 0.0, 0.6]  # camera behind the robot: its left is on the picture's left
FRONT = [1.6, 0.3, 0.6]


@pytest.fixture(scope="module", autouse=True)
def need_chromium():
    if chromium_path() is None:
        if os.environ.get("CI"):
            pytest.fail(f"CI must run the visual checks: {INSTALL_HINT}")
        pytest.skip(f"visual checks need Chromium: {INSTALL_HINT}")


def _pose(robot):
    q = robot.q_neutral.copy()
    robot.set_leg_angles(q, "left", [0.25, 0.9, 1.4])
    robot.set_leg_angles(q, "right", [-0.1, 0.3, 1.0])
    return q


def _picture(robot, q, tmp_path, name, **kwargs):
    with contextlib.redirect_stdout(io.StringIO()):  # meshcat's server announces its URL
        page = pose_page(robot, q, tmp_path / f"{name}.html", **kwargs)
    png = screenshot(page, tmp_path / f"{name}.png", W, H)
    return np.asarray(Image.open(png).convert("RGB")).astype(float)


def _masks(img):
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    blue = (b > r + 60) & (b > g + 30)  # the left leg (0.2, 0.45, 0.85)
    red = (r > 120) & (g < 0.45 * r) & (b > 0.12 * r) & (b < 0.5 * r)  # the right leg (0.85, 0.3, 0.2)
    orange = (r > 150) & (g > 0.45 * r) & (g < 0.75 * r) & (b < 0.15 * r)  # thrust bars (1.0, 0.55, 0.0)
    return blue, red, orange


def _leg_points(robot, q, side):
    import pinocchio as pin

    pin.forwardKinematics(robot.model, robot.data, q)
    pin.updateFramePlacements(robot.model, robot.data)
    joints = [robot.data.oMi[robot.model.getJointId(f"{side}_{j}")].translation for j in
              ("hip_sagittal", "knee", "tarsus_joint", "ankle_spring")]
    return np.array([a + t * (b - a) for a, b in zip(joints[:-1], joints[1:]) for t in np.linspace(0, 1, 8)])


def _centroid(mask):
    ys, xs = np.nonzero(mask)
    return np.array([xs.mean(), ys.mean()])


def test_page_is_not_blank_and_the_legs_are_where_kinematics_puts_them(robot, tmp_path):
    q = _pose(robot)
    img = _picture(robot, q, tmp_path, "behind", eye=BEHIND)
    assert (img.sum(axis=2) < 740).mean() > 0.01  # something is drawn
    blue, red, _ = _masks(img)
    assert blue.sum() > 150 and red.sum() > 150
    for side, mask in (("left", blue), ("right", red)):
        expected = project(_leg_points(robot, q, side), BEHIND, W, H).mean(axis=0)
        assert np.linalg.norm(_centroid(mask) - expected) < 20.0, side  # pixels
    assert _centroid(blue)[0] < _centroid(red)[0]  # seen from behind, the left leg is on the left


def test_seen_from_the_front_the_left_leg_is_on_the_right(robot, tmp_path):
    q = _pose(robot)
    blue, red, _ = _masks(_picture(robot, q, tmp_path, "front", eye=FRONT))
    assert _centroid(blue)[0] > _centroid(red)[0]
    expected = project(_leg_points(robot, q, "left"), FRONT, W, H).mean(axis=0)
    assert np.linalg.norm(_centroid(blue) - expected) < 20.0


def test_the_check_catches_a_robot_drawn_wrong(robot, tmp_path):
    """Draw the left hip frontal with the wrong sign: the picture no longer matches the kinematics."""
    q = _pose(robot)
    wrong = q.copy()
    wrong[robot.q_index["left_hip_frontal"]] *= -1.0
    blue, _, _ = _masks(_picture(robot, wrong, tmp_path, "wrong", eye=BEHIND))
    expected = project(_leg_points(robot, q, "left"), BEHIND, W, H).mean(axis=0)
    assert np.linalg.norm(_centroid(blue) - expected) > 20.0


def test_thrust_arrows_appear_only_with_thrust(robot, tmp_path):
    q = _pose(robot)
    _, _, orange_on = _masks(_picture(robot, q, tmp_path, "thrust_on", thrust=(25.0, 25.0), eye=BEHIND))
    _, _, orange_off = _masks(_picture(robot, q, tmp_path, "thrust_off", thrust=(0.0, 0.0), eye=BEHIND))
    assert orange_on.sum() > 200 and orange_off.sum() < 20
    # the bars stand above the fans
    top = project([robot.frame_position(q, "left_thruster")], BEHIND, W, H)[0]
    assert _centroid(orange_on)[1] < top[1]


def test_mujoco_render_has_the_same_silhouette(robot, tmp_path):
    """MuJoCo's offscreen render (EGL) of the same pose and camera covers the same pixels as meshcat's."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco

    from harpy_wbc.sim.plant import HarpyPlant, PlantConfig

    q = _pose(robot)
    img = _picture(robot, q, tmp_path, "silhouette", eye=BEHIND)
    meshcat_mask = img.sum(axis=2) < 750
    meshcat_mask[:25, W // 2:] = False  # meshcat's "Open Controls" bar
    plant = HarpyPlant(PlantConfig(), robot)
    plant.reset(q)
    model, data = plant.model, plant.data
    model.vis.global_.fovy = 75.0  # meshcat's camera
    model.vis.global_.offwidth, model.vis.global_.offheight = W, H
    renderer = mujoco.Renderer(model, H, W)
    cam = mujoco.MjvCamera()
    eye = np.array(BEHIND)
    forward = -eye / np.linalg.norm(eye)
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = 0.0
    cam.distance = float(np.linalg.norm(eye))
    cam.azimuth = float(np.degrees(np.arctan2(forward[1], forward[0])))
    cam.elevation = float(np.degrees(np.arcsin(forward[2])))
    renderer.enable_segmentation_rendering()
    renderer.update_scene(data, camera=cam)
    seg = renderer.render()
    floor = model.geom("floor").id
    mujoco_mask = (seg[..., 0] >= 0) & (seg[..., 0] != floor) & (seg[..., 1] == mujoco.mjtObj.mjOBJ_GEOM)
    renderer.close()
    iou = (meshcat_mask & mujoco_mask).sum() / (meshcat_mask | mujoco_mask).sum()
    overlay = np.stack([meshcat_mask, mujoco_mask, np.zeros_like(mujoco_mask)], axis=-1).astype(np.uint8) * 255
    Image.fromarray(overlay).save(tmp_path / "silhouettes.png")  # red: meshcat only, green: MuJoCo only, yellow: both
    assert iou > 0.85, iou


@pytest.fixture(scope="module")
def short_walk():
    from harpy_wbc import scenarios

    return scenarios.run("walk", duration=1.6)


def _green(img):
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (g > r + 15) & (g > b + 15)  # ground forces (0.1, 0.75, 0.2) and their translucent cones


def test_replay_overlays_follow_the_log(robot, short_walk, tmp_path):
    """Two moments of one walk's replay: each thrust bar is drawn as long as the logged thrust makes it (1 cm/N),
    and the force bar of a foot in the air is gone while the stance foot's shows."""
    import pinocchio as pin

    from harpy_wbc.viz.replay import THRUST_BAR_M_PER_N, replay_scene

    log = short_walk.log
    with contextlib.redirect_stdout(io.StringIO()):
        scene = replay_scene(short_walk)
    scene.clean_background()
    eye = [0.95, -0.3, 0.15]  # closer than a replay's own camera, more in front: longer bars, feet apart
    scene.look_from(eye)
    page = tmp_path / "walk.html"
    page.write_text(scene.vis.window.html())
    rows = np.minimum(np.searchsorted(log.t, log.t[0] + scene.frame_times), len(log.t) - 1)
    left_z, right_z = log.foot_force[rows, 0, 2], log.foot_force[rows, 1, 2]
    thrust = log.thrust[rows, 0]
    # the strongest left thrust while the right foot swings, and a moment near half of it with both feet down
    swing = np.flatnonzero((right_z < 0.5) & (left_z > 10.0) & (scene.frame_times > 0.3))
    high = swing[np.argmax(thrust[swing])]
    both = np.flatnonzero((right_z > 10.0) & (left_z > 10.0) & (scene.frame_times > 0.3))
    low = both[np.argmin(np.abs(thrust[both] - 0.5 * thrust[high]))]
    assert thrust[high] > 6.0 and thrust[low] < 0.7 * thrust[high]  # the moments are different enough to tell
    drawn = {}
    for k in (high, low):
        i = rows[k]
        img = np.asarray(Image.open(screenshot(page, tmp_path / f"t{k}.png", W, H, moment=scene.frame_times[k]))
                         .convert("RGB")).astype(float)
        shift = scene.frame_shift[k]
        pin.forwardKinematics(robot.model, robot.data, log.q[i])
        pin.updateFramePlacements(robot.model, robot.data)
        fan = robot.data.oMf[robot.frame_ids["left_thruster"]]
        length = log.thrust[i, 0] * THRUST_BAR_M_PER_N
        ends = [fan.act(np.array([0.0, 0.0, 0.03 + s])) + shift for s in (0.0, length)]
        a, b = project(ends, eye, W, H)
        axis = (b - a) / np.linalg.norm(b - a)
        _, _, orange = _masks(img)
        ys, xs = np.nonzero(orange)
        pixels = np.column_stack([xs, ys]) - a
        along, across = pixels @ axis, pixels @ np.array([-axis[1], axis[0]])
        near = (np.abs(across) < 8.0) & (along > -10.0) & (along < np.linalg.norm(b - a) + 25.0)
        assert near.sum() > 20, f"no thrust bar drawn at t = {scene.frame_times[k]} s"
        drawn[k] = along[near].max() - along[near].min()
        expected = float(np.linalg.norm(b - a))
        assert abs(drawn[k] - expected) < 0.25 * expected + 4.0, (scene.frame_times[k], drawn[k], expected)
        green = _green(img)
        radius = robot.params.geometry.foot_radius
        for side, loaded in (("left", True), ("right", log.foot_force[i, 1, 2] > 2.0)):
            contact = robot.data.oMf[robot.frame_ids[f"{side}_foot"]].translation - [0.0, 0.0, radius] + shift
            u, v = project([contact], eye, W, H)[0].astype(int)
            around = green[max(v - 12, 0):v + 12, max(u - 12, 0):u + 12].sum()
            if loaded:
                assert around > 30, (side, scene.frame_times[k], around)
            else:
                assert around < 5, (side, scene.frame_times[k], around)
    assert drawn[high] > 1.3 * drawn[low]

