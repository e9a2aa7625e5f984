"""Measurements and commands between two processes through shared memory (one block, no server, no socket).

A :class:`SharedLink` holds one measurement slot (the plant writes, the controller reads) and one command slot (the
controller writes, the plant reads), each under a sequence lock: the writer makes the slot's counter odd, writes,
and makes it even again; a reader copies the slot and keeps the copy only if the counter was even and unchanged, so
it never sees half a sample; a slot found busy reads as no news (the last sample read stands). Each slot carries its tick: the command for the measurement of tick ``k`` carries
``k``, which tells the plant whether the controller answered in time. The newest sample wins: there is no queue.
A flag: ``done`` (the plant has stopped). SI units, the layouts of
:class:`~harpy_wbc.types.Measurement` and :class:`~harpy_wbc.types.Command`.
"""

from __future__ import annotations

from multiprocessing import resource_tracker, shared_memory

import numpy as np

from harpy_wbc.types import Command, Measurement

_MODES = {None: 0.0, "position": 1.0, "torque": 2.0}
_MODE_NAMES = {0: None, 1: "position", 2: "torque"}
_FLAGS = 1  # done


class _Slot:
    """A sequence-locked array of float64 in the shared block."""

    def __init__(self, block: np.ndarray):
        self._lock, self._data = block[:1], block[1:]

    @property
    def written(self) -> bool:
        """Written at least once."""
        return bool(self._lock[0])

    def write(self, values: np.ndarray) -> None:
        self._lock[0] += 1.0  # odd: being written
        self._data[:] = values
        self._lock[0] += 1.0  # even: whole

    def read(self, tries: int = 200) -> np.ndarray | None:
        """The slot's values, or None while the writer keeps it busy (a writer paused mid-write by the scheduler)."""
        for _ in range(tries):
            before = float(self._lock[0])
            if before % 2.0 == 0.0:
                values = self._data.copy()
                if float(self._lock[0]) == before:
                    return values
        return None


class SharedLink:
    """One measurement slot and one command slot for a robot with ``nq``, ``nv`` (Pinocchio layout).

    Create it in one process (``SharedLink(nq, nv)``), attach in the other (``SharedLink(nq, nv, name=link.name)``);
    the creator unlinks it (:meth:`close` with ``unlink=True``).
    """

    def __init__(self, nq: int, nv: int, name: str | None = None):
        self.nq, self.nv = nq, nv
        self._m_size = 1 + 1 + nq + nv + 3 + 3 + 1 + 3 + 6 + 2  # tick, t, q, v, rpy, gyro, has accel, accel, forces, thrust
        self._c_size = 1 + 1 + 6 + 6 + 2 + 2  # tick, mode, joint positions, torques, thrust, gimbal
        size = 8 * (_FLAGS + 1 + self._m_size + 1 + self._c_size)
        self._shm = shared_memory.SharedMemory(name=name, create=name is None, size=size)
        if name is not None:  # attached: the creator owns the block (Python < 3.13 would unlink it when this one exits)
            resource_tracker.unregister(self._shm._name, "shared_memory")
        self.name = self._shm.name
        block = np.ndarray((size // 8,), dtype=np.float64, buffer=self._shm.buf)
        if name is None:
            block[:] = 0.0
        self._flags = block[:_FLAGS]
        m0 = _FLAGS
        self._measurement = _Slot(block[m0:m0 + 1 + self._m_size])
        c0 = m0 + 1 + self._m_size
        self._command = _Slot(block[c0:c0 + 1 + self._c_size])
        self._block = block

    # ---- the plant's flag
    @property
    def done(self) -> bool:
        """The plant has stopped."""
        return bool(self._flags[0])

    def finish(self) -> None:
        self._flags[0] = 1.0

    # ---- samples
    def write_measurement(self, tick: int, m: Measurement) -> None:
        accel = np.zeros(3) if m.imu_accel is None else m.imu_accel
        self._measurement.write(np.concatenate((
            [tick, m.t], m.q, m.v, m.imu_rpy, m.imu_gyro, [m.imu_accel is not None], accel,
            m.foot_forces["left"], m.foot_forces["right"], m.thrust)))

    def read_measurement(self) -> tuple[int, Measurement] | None:
        """The newest measurement and its tick (None: none yet, or its slot busy)."""
        x, nq, nv = self._measurement.read(), self.nq, self.nv
        if x is None or not self._measurement.written:
            return None
        i = 2 + nq + nv
        accel = x[i + 7:i + 10] if x[i + 6] else None
        forces = {"left": x[i + 10:i + 13], "right": x[i + 13:i + 16]}
        return int(x[0]), Measurement(t=float(x[1]), q=x[2:2 + nq], v=x[2 + nq:i], imu_rpy=x[i:i + 3],
                                      imu_gyro=x[i + 3:i + 6], foot_forces=forces, thrust=x[i + 16:i + 18],
                                      imu_accel=accel)

    def write_command(self, tick: int, c: Command) -> None:
        self._command.write(np.concatenate(([tick, _MODES[c.mode]], c.joint_position, c.joint_torque, c.thrust,
                                            c.gimbal)))

    def read_command(self) -> tuple[int, Command] | None:
        """The newest command and the tick of the measurement it answers (None: none yet, or its slot busy)."""
        x = self._command.read()
        if x is None or not self._command.written:
            return None
        return int(x[0]), Command(joint_position=x[2:8], joint_torque=x[8:14], thrust=x[14:16], gimbal=x[16:18],
                                  mode=_MODE_NAMES[int(x[1])])

    def close(self, unlink: bool = False) -> None:
        self._flags = self._measurement = self._command = self._block = None
        self._shm.close()
        if unlink:
            self._shm.unlink()
