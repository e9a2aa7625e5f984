"""The LIP MPC in its own process: the same plans as in this one, stopped by its process id, a dead child refused."""

import gc
import os
import signal
import time

import numpy as np
import pytest

from harpy_wbc.mpc.beside import MpcBeside, MpcProcessError
from harpy_wbc.mpc.lip_mpc import LipMpc, MpcConfig
from harpy_wbc.reduced.lip import ThrusterLip
from harpy_wbc.scenarios import run

LIP = ThrusterLip(mass=4.0, z_c=0.5, arm=0.2, fan_x=-0.03)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def _problems():
    rng = np.random.default_rng(5)
    for k in range(6):
        state = np.array([0.01 * k, -0.02, 0.3 + 0.02 * k, 0.05])
        yield (state, np.array([0.0, 0.1]), "left" if k % 2 else "right", 0.2 - 0.02 * k), {
            "velocity_ref": (0.3, 0.0), "thrust_now": rng.uniform(0.0, 8.0, size=2)}


def test_the_process_plans_what_this_process_plans():
    """The same problems in the same order (so the same warm starts): the same plans, to the bit."""
    here, beside = LipMpc(LIP, MpcConfig(form="nonlinear")), MpcBeside(LIP, MpcConfig(form="nonlinear"))
    try:
        for k, (args, kwargs) in enumerate(_problems()):
            if k == 3:
                here.fan_max[1] = beside.fan_max[1] = 0.0  # a failed fan, planned without
            a = here.solve(*args, **kwargs)
            beside.submit(*args, **kwargs)
            b = beside.result()
            for name in ("footholds", "thrust", "com", "com_velocity", "dcm"):
                np.testing.assert_array_equal(getattr(b, name), getattr(a, name), err_msg=name)
        assert beside.failures == here.failures
    finally:
        beside.close()


def test_the_process_is_stopped_by_its_pid_when_closed_or_dropped():
    beside = MpcBeside(LIP)
    args, kwargs = next(_problems())
    beside.solve(*args, **kwargs)
    pid = beside.pid
    assert _alive(pid)
    beside.close()
    assert not _alive(pid)
    dropped = MpcBeside(LIP)
    dropped.solve(*args, **kwargs)
    pid = dropped.pid
    del dropped
    gc.collect()
    deadline = time.monotonic() + 5.0
    while _alive(pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(pid)


def test_a_dead_process_is_a_typed_error_not_a_hang():
    beside = MpcBeside(LIP)
    args, kwargs = next(_problems())
    beside.solve(*args, **kwargs)
    os.kill(beside.pid, signal.SIGKILL)
    with pytest.raises(MpcProcessError, match="MPC's process"):
        beside.solve(*args, **kwargs)
    with pytest.raises(MpcProcessError, match="no plan"):
        MpcBeside(LIP).result()


def test_a_walk_with_the_mpc_beside_the_tick_walks_and_stops_its_process():
    result = run("walk", {"mpc_beside": True}, duration=3.0)
    m = result.metrics
    assert m["success"] and m["mpc_failures"] == 0 and m["mpc_solve_us"]["median"] is not None
    mpc = result.setup.controller.walker.mpc
    assert isinstance(mpc, MpcBeside) and not _alive(mpc.pid)
