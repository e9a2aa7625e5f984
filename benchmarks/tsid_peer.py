#!/usr/bin/env python3
"""The peer-comparable task set in TSID, timed on recorded states. Runs in TSID's own environment.

TSID needs another boost than pin 3.8.0, so it cannot share harpy_wbc's environment; ``harpy-wbc bench
--with-tsid`` builds that environment (``.venv-tsid``: pin 4.0.0, libtsid built from source against
it without build isolation, the tsid bindings) and runs this script there:

    .venv-tsid/bin/python benchmarks/tsid_peer.py URDF STATES.npz

``STATES.npz`` holds ``q`` and ``v`` in the URDF's layout without mimic joints (the tarsus joints are
independent joints here, as in placo). Tasks: CoM, base orientation, posture, two point contacts with
friction cones (mu from the file), torque bounds. Prints one JSON line: {"median": us, "p99": us}.
"""

import json
import sys
import time

import numpy as np
import pinocchio as pin
import tsid


def main(urdf: str, states_path: str) -> None:
    states = np.load(states_path)
    qs, vs = states["q"], states["v"]
    mu, tau_max = float(states["mu"]), float(states["tau_max"])
    robot = tsid.RobotWrapper(urdf, [], pin.JointModelFreeFlyer(), False)
    model = robot.model()
    formulation = tsid.InverseDynamicsFormulationAccForce("tsid", robot, False)
    q0, v0 = qs[0], vs[0]
    formulation.computeProblemData(0.0, q0, v0)
    data = formulation.data()
    keep = []  # TSID keeps references to its tasks and contacts, not ownership: hold them here
    for name in ("left_foot", "right_foot"):
        contact = tsid.ContactPoint(name, robot, name, np.array([0.0, 0.0, 1.0]), mu, 2.0, 200.0)
        contact.setKp(10.0 * np.ones(3))
        contact.setKd(2.0 * np.sqrt(10.0) * np.ones(3))
        contact.useLocalFrame(False)
        contact.setReference(robot.framePosition(data, model.getFrameId(name)))
        formulation.addRigidContact(contact, 1e-4)
        keep.append(contact)
    com_task = tsid.TaskComEquality("com", robot)
    com_task.setKp(60.0 * np.ones(3))
    com_task.setKd(15.0 * np.ones(3))
    formulation.addMotionTask(com_task, 100.0, 1, 0.0)
    com_ref = tsid.TrajectoryEuclidianConstant("com_ref", robot.com(data))
    base_task = tsid.TaskSE3Equality("torso", robot, "base_link")
    base_task.setKp(150.0 * np.ones(6))
    base_task.setKd(25.0 * np.ones(6))
    base_task.setMask(np.array([0.0, 0.0, 0.0, 1.0, 1.0, 1.0]))
    formulation.addMotionTask(base_task, 30.0, 1, 0.0)
    base_ref = tsid.TrajectorySE3Constant("base_ref", robot.framePosition(data, model.getFrameId("base_link")))
    posture_task = tsid.TaskJointPosture("posture", robot)
    posture_task.setKp(50.0 * np.ones(robot.nv - 6))
    posture_task.setKd(10.0 * np.ones(robot.nv - 6))
    formulation.addMotionTask(posture_task, 0.3, 1, 0.0)
    posture_ref = tsid.TrajectoryEuclidianConstant("posture_ref", q0[7:])
    bounds = tsid.TaskActuationBounds("torque_bounds", robot)
    bounds.setBounds(-tau_max * np.ones(robot.na), tau_max * np.ones(robot.na))
    formulation.addActuationTask(bounds, 1.0, 0, 0.0)
    solver = tsid.SolverHQuadProgFast("qp")
    solver.resize(formulation.nVar, formulation.nEq, formulation.nIn)
    times = []
    for k, (q, v) in enumerate(zip(qs, vs)):
        t0 = time.perf_counter()
        com_task.setReference(com_ref.computeNext())
        base_task.setReference(base_ref.computeNext())
        posture_task.setReference(posture_ref.computeNext())
        problem = formulation.computeProblemData(k * 0.002, q, v)
        solver.solve(problem)
        times.append(time.perf_counter() - t0)
    t = np.array(times) * 1e6
    print(json.dumps({"median": round(float(np.median(t)), 2), "p99": round(float(np.percentile(t, 99)), 2)}))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
