"""A scenario in wall-clock time: the plant in its own process at the control rate, the controller in this one.

The plant process steps MuJoCo every ``control_dt`` of wall clock, as a robot's actuators do, whether the controller
has answered or not: at tick ``k`` it applies the newest command it has. A command that answers the measurement of
tick ``k`` in time is on time; any other tick is a **deadline miss** (the plant applies the last command again, a
one-tick latency). The two processes share one block of memory (:class:`~harpy_wbc.sim.transport.SharedLink`): the
plant publishes each measurement and rings the controller with one byte on its stdout pipe, the controller writes
its command back; nothing listens on a network. The plant process is ``python -m harpy_wbc.scenarios.realtime``
(the user's script is not re-run in it), told its job on stdin, and stopped by its process id if it outlives the run. The clock starts when the first command arrives (the robot is switched on
once its controller is ready), so building the MPC is not counted.

The log is the lock-step run's: one row per plant tick, the simulator's state and the command that acted, with the
internals of the controller tick that made it, and two columns of the plant's clock: ``plant_late_us`` (how late the
tick's step began) and ``plant_step_us`` (how long MuJoCo's step took). The metrics add ``realtime=True``,
``deadline_misses`` and ``deadline_miss_times_s`` (the first 20). With no
miss a run is the lock-step run, tick for tick (``tests/test_realtime.py``).
"""

from __future__ import annotations

import contextlib
import gc
import os
import pickle
import select
import subprocess
import sys
import time

import numpy as np

from harpy_wbc.errors import HarpyError, ParameterError
from harpy_wbc.log import SimLog
from harpy_wbc.scenarios.base import ScenarioSetup
from harpy_wbc.scenarios.runner import (STOP_AFTER_FALL_S, RunResult, controller_columns, controller_tick, plant_columns,
                                        run_metrics)
from harpy_wbc.sim.plant import check_drive_mode
from harpy_wbc.sim.transport import SharedLink
from harpy_wbc.types import Command

START_TIMEOUT_S = 120.0  # the plant process's set-up and the controller's first command, at most
SPIN_S = 1e-3  # the plant sleeps until this long before a tick, then waits on the clock (sleeps overrun by up to 0.9 ms)


class RealtimeError(HarpyError):
    """The plant process failed, or did not answer within its time bound."""


@contextlib.contextmanager
def _no_collector_pauses():
    """The cyclic garbage collector off for the run (its full passes take milliseconds: a missed tick each), the
    objects made so far frozen out of its reach; both restored after."""
    enabled = gc.isenabled()
    gc.collect()
    gc.freeze()
    gc.disable()
    try:
        yield
    finally:
        gc.unfreeze()
        if enabled:
            gc.enable()


def _wait_until(deadline: float) -> None:
    remaining = deadline - time.monotonic()
    if remaining > SPIN_S:
        time.sleep(remaining - SPIN_S)
    while time.monotonic() < deadline:
        pass


RING, RECORD, FAILED = b"m", b"r", b"e"  # the plant's bytes on its stdout: a new measurement; the record or error follows


def plant_process(job: dict, channel) -> None:
    """The plant's side (in its own process): the scenario's world stepped in wall-clock time. ``job``: the
    scenario's ``name``, ``params``, ``seed``, ``duration`` (s) and the link's ``link``, ``nq``, ``nv``; ``channel``:
    the unbuffered binary stream the controller's process reads."""
    from harpy_wbc.scenarios import get_scenario

    parent = os.getppid()
    setup = get_scenario(job["name"]).build(job["params"], job["seed"])  # the same world as the controller's process
    plant = setup.plant
    link = SharedLink(job["nq"], job["nv"], name=job["link"])
    dt = plant.config.control_dt
    steps = int(round(job["duration"] / dt))
    try:
        m = plant.measure()
        link.write_measurement(0, m)
        channel.write(RING)
        give_up = time.monotonic() + START_TIMEOUT_S
        while (first := link.read_command()) is None or first[0] != 0:  # the clock starts with the first command
            if time.monotonic() > give_up or os.getppid() != parent:
                raise RealtimeError("the controller sent no first command")
            time.sleep(1e-4)
        origin = time.monotonic()
        rows, missed, fall_time = [], [], None
        tick, command = first
        with _no_collector_pauses():
            for k in range(steps):
                _wait_until(origin + k * dt)
                late_us = (time.monotonic() - origin - k * dt) * 1e6
                tick, command = link.read_command() or (tick, command)  # (a busy slot: the last command stands)
                if tick != k:
                    missed.append(k)
                t_step = time.monotonic()
                m = plant.step(command)
                step_us = (time.monotonic() - t_step) * 1e6
                link.write_measurement(k + 1, m)  # first: the record below is made while the controller runs
                channel.write(RING)
                columns, down = plant_columns(setup, m, command)
                rows.append(dict(tick=tick, plant_late_us=late_us, plant_step_us=step_us, **columns))
                if fall_time is None and down:
                    fall_time = m.t
                if (fall_time is not None and m.t > fall_time + STOP_AFTER_FALL_S) or os.getppid() != parent:
                    break
        link.finish()
        channel.write(RECORD + pickle.dumps({"rows": rows, "missed": missed, "wall_s": time.monotonic() - origin},
                                            protocol=pickle.HIGHEST_PROTOCOL))
    except Exception as exc:  # reported to the controller's process, which raises it there
        link.finish()
        channel.write(FAILED + pickle.dumps(f"{type(exc).__name__}: {exc}"))
    finally:
        link.close()
        close = getattr(setup.controller, "close", None)  # (this process's copy of the controller never ran)
        if close is not None:
            close()


class _Plant:
    """The plant process seen from the controller's: its rings, then its record."""

    def __init__(self, job: dict):
        self.process = subprocess.Popen([sys.executable, "-m", "harpy_wbc.scenarios.realtime"], stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE)
        self.pid = self.process.pid
        self.process.stdin.write(pickle.dumps(job, protocol=pickle.HIGHEST_PROTOCOL))
        self.process.stdin.close()
        self._fd = self.process.stdout.fileno()
        self._tail: bytes | None = None  # what followed the record's marker
        self._marker: bytes | None = None

    def wait(self, timeout: float) -> bool:
        """Wait for rings (True: a new measurement, or the end; False: none within ``timeout`` s)."""
        if self._marker is not None or not select.select([self._fd], [], [], timeout)[0]:
            return self._marker is not None
        data = os.read(self._fd, 65536)
        if not data:
            self._marker, self._tail = FAILED, pickle.dumps("the plant process ended without a record")
            return True
        rings = len(data) - len(data.lstrip(RING))
        if rings < len(data):  # the first other byte marks the record (or the error) that follows it
            self._marker, self._tail = data[rings:rings + 1], data[rings + 1:]
        return True

    @property
    def ended(self) -> bool:
        return self._marker is not None

    def record(self, timeout: float = 30.0):
        """The plant's record (its rows, missed ticks, wall time), read to the end of its stdout."""
        give_up = time.monotonic() + timeout
        while self._marker is None and time.monotonic() < give_up:  # rings still ahead of the record
            self.wait(1.0)
        chunks = [self._tail or b""]
        while time.monotonic() < give_up:
            if not select.select([self._fd], [], [], 1.0)[0]:
                continue
            data = os.read(self._fd, 1 << 20)
            if not data:
                break
            chunks.append(data)
        else:
            raise RealtimeError(f"the plant process (pid {self.pid}) sent no whole record")
        value = pickle.loads(b"".join(chunks))
        if self._marker == FAILED:
            raise RealtimeError(f"the plant process failed: {value}")
        return value

    def stop(self) -> None:
        """Wait briefly for the process to end, then stop it by its process id."""
        try:
            self.process.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait(timeout=5.0)
        self.process.stdout.close()


def run_realtime(setup: ScenarioSetup, scenario: str, params: dict, duration: float, seed: int) -> RunResult:
    """Run the built ``setup``'s controller against its scenario's plant, rebuilt in a process of its own and stepped
    in wall-clock time, for ``duration`` s (the scenario is rebuilt there from ``scenario``, ``params``, ``seed``).

    Raises:
        ParameterError: the scenario records what the log cannot carry across processes (a ``monitor``).
        RealtimeError: the plant process failed or stopped answering.
    """
    if setup.monitor is not None:
        raise ParameterError(f"scenario {scenario!r} watches its plant with a monitor (a box contact, say), which runs "
                             "in the plant's process and does not reach the metrics: it has no --realtime run")
    plant, controller = setup.plant, setup.controller
    check_drive_mode(getattr(controller, "drive_mode", None), plant.config.drive_mode)
    nq, nv = plant.robot.model.nq, plant.robot.model.nv
    link = SharedLink(nq, nv)
    ticks: dict[int, dict] = {}
    previous = Command(joint_position=plant.actuated_positions())
    violations, last = 0, -1
    child = None
    stack = contextlib.ExitStack()
    try:
        child = _Plant(dict(name=scenario, params=params, seed=seed, duration=duration, link=link.name, nq=nq, nv=nv))
        give_up = time.monotonic() + START_TIMEOUT_S + duration + 30.0
        stack.enter_context(_no_collector_pauses())
        while True:
            if not child.wait(timeout=1.0):
                if child.process.poll() is not None or time.monotonic() > give_up:
                    raise RealtimeError(f"the plant process (pid {child.pid}) stopped answering")
                continue
            if child.ended or link.done:
                break
            newest = link.read_measurement()  # a late controller skips the ones it missed
            if newest is None or newest[0] == last:
                continue
            tick, m = newest
            last = tick
            command, violated, tick_us = controller_tick(setup, m, previous)
            link.write_command(tick, command)
            violations += violated
            previous = command
            ticks[tick] = controller_columns(setup.controller, tick_us)
        out = child.record()
    finally:
        stack.close()
        if child is not None:
            child.stop()
        link.close(unlink=True)
        close = getattr(controller, "close", None)
        if close is not None:
            close()
    log = _merge(out["rows"], ticks)
    metrics = run_metrics(log, setup, params, scenario, seed, out["wall_s"], violations)
    metrics["realtime"] = True
    metrics["deadline_misses"] = len(out["missed"])
    metrics["deadline_miss_times_s"] = [round(k * plant.config.control_dt, 3) for k in out["missed"][:20]]  # the first 20
    return RunResult(metrics=metrics, log=log, setup=setup)


def _merge(rows: list[dict], ticks: dict[int, dict]) -> SimLog:
    """The run's log: per plant tick, the simulator's row and the internals of the controller tick whose command acted
    (NaN before the first)."""
    log = SimLog()
    blank = None
    for row in rows:
        tick = row.pop("tick")
        made = ticks.get(tick)
        if made is None:
            if blank is None:
                template = next(iter(ticks.values()))
                blank = {key: np.full(np.shape(value), np.nan) for key, value in template.items()}
            made = blank
        log.append(**row, **made)
    return log


if __name__ == "__main__":  # the plant process: its job on stdin, rings and its record on stdout
    channel = os.fdopen(os.dup(1), "wb", buffering=0)
    os.dup2(2, 1)  # anything else printed goes to stderr, not into the channel
    plant_process(pickle.load(sys.stdin.buffer), channel)
