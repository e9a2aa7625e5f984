"""The ablation keys (``governor``, ``roll_term``), the roll term's sign in MuJoCo, and ``constraint_violations``."""

from types import SimpleNamespace

import numpy as np
import pytest

from harpy_wbc.metrics import CONE_EDGE, constraint_violations
from harpy_wbc.scenarios import get_scenario, run


def _log(forces, thrust):
    forces = np.asarray(forces, dtype=float)
    return SimpleNamespace(foot_force=forces, foot_pos=np.zeros(forces.shape), thrust=np.asarray(thrust, dtype=float))


def test_constraint_violations_count_ticks_at_the_cone_edge_pulling_or_past_a_fans_range():
    mu, top = 0.7, 53.0
    inside = [[0.5 * mu * 20.0, 0.0, 20.0], [0.0, 0.0, 0.0]]  # half the friction limit; the other foot in the air
    edge = [[0.0, mu * 20.0, 20.0], [0.0, 0.0, 30.0]]  # on the cone's edge (MuJoCo slides it there)
    light = [[5.0, 0.0, 1.0], [0.0, 0.0, 30.0]]  # 1 N: not a stance foot, its ratio is not counted
    pulls = [[0.0, 0.0, -3.0], [0.0, 0.0, 30.0]]
    log = _log([inside, edge, light, pulls, inside], [[5.0, 5.0]] * 4 + [[5.0, 53.5]])
    assert constraint_violations(log, mu, top) == (3, 1)  # the edge, the pull, the fan past 53 N
    just_inside = [[0.0, 0.99 * CONE_EDGE * mu * 20.0, 20.0], [0.0, 0.0, 0.0]]
    assert constraint_violations(_log([just_inside], [[0.0, 0.0]]), mu, top) == (0, 0)


def test_governor_off_hands_the_plan_to_the_qp_and_on_governs_the_weight_shift():
    """The walk's ERG acts during the stand's weight shift (0.1-0.5 s): on, the QP's CoM reference lags the plan;
    off, it is the plan."""
    shift = {}
    for governor in (True, False):
        log = run("walk", {"governor": governor}, duration=0.5).log
        shift[governor] = float(np.max(np.linalg.norm(log.com_ref - log.com_plan, axis=1)))
    assert shift[False] == 0.0
    assert shift[True] > 1e-3


def test_the_ablation_keys_are_on_every_full_stack_scenario():
    for name in ("walk", "push", "lunar", "thruster-failure", "slope", "jump"):
        keys = get_scenario(name).keys
        names = {k.name for k in keys}
        assert {"governor", "roll_term"} <= names, name


@pytest.fixture(scope="module")
def sideways_push():
    """A 4 N s push to the left while walking at 0.3 m/s: the fans' differential thrust catches it."""
    return run("push", {"speed": 0.3, "direction_deg": 90.0, "impulse_ns": 4.0, "push_time": 2.5}, duration=4.5)


def test_the_lips_roll_torque_has_mujocos_sign(sideways_push):
    """The angular momentum balance about the CoM in single support, the foot's contact point ``p`` at height
    ``z`` below the CoM: ``F_y z = F_z (y - p_y) - tau_r`` (the rate of angular momentum left out), and the LIP
    writes ``tau_r / F_z`` as the pivot shift. Regressed on MuJoCo's ground forces, the package's own pivot shift
    (:meth:`ThrusterLip.pivot_shift`) must enter with a negative coefficient: its sign flipped, the coefficient
    turns positive and this fails. (With the angular momentum's rate left out the fit is loose: the coefficients
    are about 0.65 for the pendulum term and -0.3 for the shift, not 1 and -1.)"""
    log = sideways_push.log
    lip = sideways_push.setup.controller.reference.lip
    assert lip.roll_term == 1.0
    forces = log.foot_force
    loaded = forces[:, :, 2] > 2.0
    ticks = np.where((loaded[:, 0] ^ loaded[:, 1]) & (log.t > 1.0))[0]  # single support, after the stand
    stance = np.where(loaded[ticks, 0], 0, 1)
    foot = log.foot_pos[ticks, stance]
    com = log.com[ticks]
    radius = sideways_push.setup.plant.robot.params.geometry.foot_radius
    f_y, f_z = forces[ticks, :, 1].sum(axis=1), forces[ticks, :, 2].sum(axis=1)
    height = com[:, 2] - (foot[:, 2] - radius)
    shift = np.array([lip.pivot_shift(left, right)[1] for left, right in log.thrust[ticks]])
    assert np.sqrt(np.mean(shift**2)) > 0.01  # the fans' roll torque moves the pivot by centimetres here
    regressors = np.column_stack([f_z * (com[:, 1] - foot[:, 1]), f_z * shift, np.ones(len(ticks))])
    pendulum, roll, _ = np.linalg.lstsq(regressors, f_y * height, rcond=None)[0]
    assert pendulum > 0.3
    assert roll < -0.15


def test_the_takeoff_impulses_share_the_weight_in_proportion_to_the_forces():
    """0.1 s of 40 N from the feet and 20 N from the fans on a 4 kg body (weight 39.24 N), then a coast: the
    net upward impulse is (60 - 39.24) x 0.1 = 2.076 N s, two thirds of it the legs' (their share of the force)."""
    from harpy_wbc.metrics.jump import takeoff_impulses

    dt, mass = 0.002, 4.0
    t = np.arange(0.0, 0.3, dt)
    pushing = t < 0.1
    accel = np.where(pushing, 60.0 / mass - 9.81, -9.81)
    velocity = np.cumsum(accel) * dt
    log = SimpleNamespace(t=t, com=np.column_stack([np.zeros((len(t), 2)), 0.5 + np.cumsum(velocity) * dt]),
                          foot_force=np.zeros((len(t), 2, 3)), thrust=np.where(pushing[:, None], 10.0, 0.0) * np.ones((1, 2)),
                          q=np.tile(np.array([0, 0, 0.5, 0, 0, 0, 1.0]), (len(t), 1)), gimbal_cmd=np.zeros((len(t), 2)))
    log.foot_force[pushing, :, 2] = 20.0
    out = takeoff_impulses(log, 0.0, mass)
    net = (60.0 - mass * 9.81) * 0.1
    assert out["takeoff_leg_impulse_ns"] == pytest.approx(net * 40.0 / 60.0, rel=0.03)
    assert out["takeoff_thrust_impulse_ns"] == pytest.approx(net * 20.0 / 60.0, rel=0.03)
    assert out["takeoff_leg_share"] == pytest.approx(2.0 / 3.0, abs=0.01)
