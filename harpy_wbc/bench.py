"""``harpy-wbc bench``: controller timing on a moving state, with a breakdown and peers.

The states come from a closed-loop run of the ``stand`` scenario with a 2 N s push (MuJoCo, torque
control): thousands of realistic ``(q, v, thrust)`` with the whole-body QP working hard. Each is then
replayed through a fresh controller, timing every tick:

* ``wbc_tick_us``: the full Harpy tick (Pinocchio state, references and ERG, QP build, proxsuite
  solve, command), with ``wbc_breakdown_us`` per stage (medians);
* ``peer_task_us``: our tick on a peer-comparable task set (no thrusters: CoM, torso orientation,
  posture, two point contacts with friction pyramids, torque bounds);
* ``peers.placo.tick_us``: the same task set in placo's DynamicsSolver (same environment), per tick
  (state update, kinematics, solve);
* ``peers.tsid.tick_us``: with ``--with-tsid``, the same task set in TSID, in its own environment
  (``.venv-tsid``, built on request: see :mod:`harpy_wbc.bench_tsid`); null otherwise;
* ``interleaved_us``: our full tick, our peer task set and placo's run one after the other on each state; the
  placo ratios (``peer_ratios``) are taken from it, so a machine whose speed drifts between runs slows all alike;
* ``mpc_solve_us``: the LIP MPC's nonlinear form by real-time iterations; ``mpc`` has both forms,
  the horizon and the solver plugin.

Every figure is ``{median, p99}`` in microseconds over ``ticks`` ticks.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from harpy_wbc.model.plain_layout import plain_layout
from harpy_wbc.model.robot import load_harpy


def _stats(samples) -> dict:
    a = np.asarray(samples, dtype=float) * 1e6
    return {"median": round(float(np.median(a)), 2), "p99": round(float(np.percentile(a, 99)), 2)}


def record_states(ticks: int) -> list:
    """Measurements of a stand-with-push closed loop (cycled to ``ticks``)."""
    from harpy_wbc import scenarios

    scenario = scenarios.get_scenario("stand")
    params = scenario.resolve({"push_ns": 2.0, "push_time": 0.3})
    setup = scenario.build(params, 0)
    plant, controller = setup.plant, setup.controller
    m = plant.measure()
    out = []
    for _ in range(min(ticks, 1000)):
        out.append(m)
        m = plant.step(controller(m))
    return [out[i % len(out)] for i in range(ticks)]


def _wbc_controller(robot, thrusters: bool):
    from harpy_wbc.governor.erg import ComGovernor
    from harpy_wbc.stack import WbcController
    from harpy_wbc.wbc.controller import StandingReference
    from harpy_wbc.wbc.problem import WbcConfig
    from harpy_wbc.wbc.state import RobotState

    config = WbcConfig()
    if not thrusters:
        config.use_thrusters = False
        config.weights = dict(config.weights, angular_momentum=0.0)
    com = RobotState(robot).update(robot.q_neutral, np.zeros(robot.model.nv)).com.copy()
    governor = ComGovernor.for_robot(robot, config) if thrusters else None
    return WbcController(robot, StandingReference(com=com, posture=robot.q_neutral.copy()), config, governor=governor)


def time_wbc(states, thrusters: bool = True) -> dict:
    robot = load_harpy()
    controller = _wbc_controller(robot, thrusters)
    totals, parts = [], {}
    for m in states:
        t0 = time.perf_counter()
        controller(m)
        totals.append(time.perf_counter() - t0)
        for key, value in controller.timing.items():
            parts.setdefault(key, []).append(value)
    return {"tick": _stats(totals), "breakdown": {k: _stats(v)["median"] for k, v in parts.items()},
            "qp_failures": controller.qp_failures}


def placo_tick(robot):
    """The peer task set in placo's DynamicsSolver: a function of one measurement that runs placo's tick
    (state update, kinematics, solve)."""
    import placo

    from harpy_wbc.model.parameters import DEFAULT_URDF
    from harpy_wbc.wbc.state import RobotState

    robot = load_harpy()
    wrapper = placo.RobotWrapper(str(DEFAULT_URDF), placo.Flags.ignore_collisions)
    solver = placo.DynamicsSolver(wrapper)
    solver.dt = 0.002
    solver.mask_fbase(False)
    solver.enable_torque_limits(True)
    com = RobotState(robot).update(robot.q_neutral, np.zeros(robot.model.nv)).com.copy()
    com_task = solver.add_com_task(com)
    com_task.configure("com", "soft", 100.0)
    orientation = solver.add_orientation_task("base_link", np.eye(3))
    orientation.configure("torso", "soft", 30.0)
    posture = solver.add_joints_task()
    names = ["left_hip_frontal", "left_hip_sagittal", "left_knee", "right_hip_frontal", "right_hip_sagittal", "right_knee"]
    posture.set_joints({n: float(robot.q_neutral[robot.q_index[n]]) for n in names})
    posture.configure("posture", "soft", 0.3)
    for side in ("left", "right"):
        gear = solver.add_gear_task()
        gear.set_gear(f"{side}_tarsus_joint", f"{side}_knee", -1.0)  # placo ignores <mimic>
        gear.configure(f"{side}_pantograph", "hard", 1.0)
        springs = solver.add_joints_task()
        springs.set_joints({f"{side}_ankle_spring": 0.0})
        springs.configure(f"{side}_spring", "soft", 1.0)
        foot = solver.add_position_task(f"{side}_foot", np.zeros(3))
        contact = solver.add_point_contact(foot)
        contact.mu = robot.params.contact.friction
        contact.unilateral = True
    mapping = plain_layout(robot, wrapper.model)

    def tick(m):
        q, qd = mapping(m.q, m.v)
        wrapper.state.q = q
        wrapper.state.qd = qd
        wrapper.update_kinematics()
        solver.solve(False)

    return tick


def time_placo(states) -> dict:
    """The peer task set in placo's DynamicsSolver, on the same states."""
    tick = placo_tick(load_harpy())
    times = []
    for m in states:
        t0 = time.perf_counter()
        tick(m)
        times.append(time.perf_counter() - t0)
    return {"tick": _stats(times)}


def time_interleaved(states) -> dict:
    """Our full tick, our peer task set and placo's, one after the other on each state: a machine whose speed drifts
    (a shared or throttled core) slows all three alike, so their ratios hold where separate runs' do not."""
    robot = load_harpy()
    runs = {"full": _wbc_controller(robot, thrusters=True), "peer": _wbc_controller(robot, thrusters=False),
            "placo": placo_tick(robot)}
    times = {name: [] for name in runs}
    for m in states:
        for name, tick in runs.items():
            t0 = time.perf_counter()
            tick(m)
            times[name].append(time.perf_counter() - t0)
    return {name: _stats(t) for name, t in times.items()}


def time_mpc(ticks: int) -> dict:
    """The LIP MPC's solve time (both forms) over a reduced-model walk in place with a lateral push."""
    from harpy_wbc.mpc.lip_mpc import LipMpc, MpcConfig
    from harpy_wbc.reduced.lip import ThrusterLip

    lip = ThrusterLip.for_robot(load_harpy())
    out = {}
    for form in ("qp", "nonlinear"):
        config = MpcConfig(form=form)
        mpc = LipMpc(lip, config)
        s = np.array([0.0, 0.0, 0.0, 0.4])
        foot, side, t_step, thrust, dt = np.array([0.0, -0.15]), "right", 0.0, np.zeros(2), 0.01
        times = []
        for _ in range(ticks):
            plan = mpc.solve(s, foot, side, config.step_time - t_step, (0.0, 0.0), thrust)
            times.append(plan.solve_us * 1e-6)
            thrust = plan.thrust[0].copy()
            s = lip.step(s, foot, dt, thrust[0], thrust[1])
            t_step += dt
            if t_step >= config.step_time - 1e-9:
                foot, side, t_step = plan.footholds[0].copy(), ("left" if side == "right" else "right"), 0.0
            if abs(s[1] - foot[1]) > 1.0:  # keep timing realistic states
                s, foot, side, t_step = np.array([0.0, 0.0, 0.0, -0.44]), np.array([0.0, -0.15]), "right", 0.0
                mpc.reset()
        out[form] = {**_stats(times), "failures": mpc.failures}
    out["horizon"] = f"{config.horizon} x {config.dt} s = {config.horizon * config.dt:.1f} s ({config.horizon * config.dt / config.step_time:.2f} steps of {config.step_time} s)"
    out["plugin"] = config.plugin
    return out


def run_bench(ticks: int = 3000, progress: bool = False, with_tsid: bool = False) -> dict:
    def say(text):
        if progress:
            print(text, file=sys.stderr, flush=True)

    say(f"recording {ticks} states of a pushed stand in MuJoCo ...")
    states = record_states(ticks)
    say("timing the full Harpy QP ...")
    full = time_wbc(states, thrusters=True)
    say("timing the peer task set (ours, placo) ...")
    peer = time_wbc(states, thrusters=False)
    placo_times = time_placo(states)
    say("timing ours and placo's interleaved, tick by tick (the ratios) ...")
    interleaved = time_interleaved(states)
    ratio = interleaved["peer"]["median"] / interleaved["placo"]["median"]
    ratios = {"placo": round(ratio, 3)}
    say("timing the LIP MPC (QP and nonlinear forms) ...")
    mpc = time_mpc(min(ticks, 2000))
    if with_tsid:
        from harpy_wbc.bench_tsid import time_tsid

        say("timing TSID in its own environment (.venv-tsid; built when missing) ...")
        tsid = time_tsid(states, load_harpy(), say)
    else:
        tsid = {"tick_us": None, "note": "not run: TSID needs its own environment; use --with-tsid"}
    if tsid.get("tick_us"):  # TSID runs in its own process: its ratio is against our separate peer run
        ratios["tsid"] = round(peer["tick"]["median"] / tsid["tick_us"]["median"], 3)
    ratios["full_tick_vs_placo_peer"] = round(interleaved["full"]["median"] / interleaved["placo"]["median"], 3)
    return {
        "ticks": ticks,
        "wbc_tick_us": full["tick"],
        "wbc_breakdown_us": full["breakdown"],
        "wbc_qp_failures": full["qp_failures"],
        "peer_task_us": peer["tick"],
        "peer_breakdown_us": peer["breakdown"],
        "peers": {"placo": {"tick_us": placo_times["tick"]}, "tsid": tsid},
        "interleaved_us": interleaved,
        "peer_ratio_placo": round(ratio, 3),
        "peer_ratios": ratios,
        "mpc_solve_us": mpc["nonlinear"],
        "mpc": mpc,
        "goals": goals(ratios, mpc),
    }


# the speed goals: (what, the figure's key, the aim, the must), ratios against peers measured in the same run
GOALS = (("peer task set / placo", "placo", 1.0, 1.3), ("peer task set / TSID", "tsid", 1.0, None),
         ("full Harpy tick / placo's peer tick", "full_tick_vs_placo_peer", 1.0, 1.5))
MPC_GOALS = {"median": (250.0, 400.0), "p99": (1000.0, None)}  # us: (aim, must)


def goals(ratios: dict, mpc: dict) -> list:
    """Each speed goal with the figure measured: ``met`` is ``"aim"``, ``"must"``, ``"no"`` or ``"not run"``."""
    out = []

    def judge(figure, aim, must):
        if figure is None:
            return "not run"
        return "aim" if figure <= aim else "must" if must is not None and figure <= must else "no"

    for what, key, aim, must in GOALS:
        figure = ratios.get(key)
        out.append({"goal": what, "figure": figure, "aim": aim, "must": must, "met": judge(figure, aim, must)})
    for form in ("qp", "nonlinear"):
        for stat, (aim, must) in MPC_GOALS.items():
            figure = mpc[form][stat]
            out.append({"goal": f"LIP MPC {form} form {stat} (us)", "figure": figure, "aim": aim, "must": must,
                        "met": judge(figure, aim, must)})
    return out
