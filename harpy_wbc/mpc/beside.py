"""The LIP MPC in its own process, beside the whole-body tick.

CasADi holds Python's global interpreter lock while it evaluates, so a thread does not take the MPC's solve off
the control loop; a process does. :class:`MpcBeside` keeps :class:`~harpy_wbc.mpc.lip_mpc.LipMpc`'s interface for
what the walker uses (``fan_max``, ``failures``, ``lean_relaxed``, ``reset``) and splits ``solve`` in two:
:meth:`submit` sends the problem of this tick and returns at once, :meth:`result` waits for its plan. The walker
submits at a re-plan tick and takes the plan two ticks later, so the plan of the state at tick ``k`` reaches the QP
at tick ``k + 2`` (:data:`~harpy_wbc.locomotion.walker.MPC_BESIDE_DELAY_TICKS`) and the solve runs while the plant steps.

The process is started when the object is made, which waits until the child has built its MPC (about a second: a
plant that runs in wall-clock time must not wait for it at the first plan). It is ``python -m harpy_wbc.mpc.beside``,
a fresh interpreter that shares nothing with the parent and does not re-run its main script, talks pickled messages
over its stdin and stdout, and is
stopped by its own process id when :meth:`close` is called, when the object is collected, or when the parent ends;
it ends itself when its stdin closes.
"""

from __future__ import annotations

import pickle
import select
import subprocess
import sys
import weakref

import numpy as np

from harpy_wbc.errors import HarpyError
from harpy_wbc.mpc.lip_mpc import LipMpc, MpcConfig, MpcPlan
from harpy_wbc.reduced.lip import ThrusterLip

START_TIMEOUT_S = 60.0  # the child builds its CasADi functions before the first plan
SOLVE_TIMEOUT_S = 30.0  # far past any budget: a child this late is gone


class MpcProcessError(HarpyError):
    """The MPC's process died or stopped answering."""


def _serve(inbox, outbox) -> None:
    """The child: one LipMpc (from the first message), answering the parent's messages in order until stdin closes."""
    lip, config = pickle.load(inbox)
    mpc = LipMpc(lip, config)
    pickle.dump(("ready",), outbox, protocol=pickle.HIGHEST_PROTOCOL)
    outbox.flush()
    while True:
        try:
            message = pickle.load(inbox)
        except (EOFError, OSError):
            return
        kind = message[0]
        if kind == "solve":
            _, args, kwargs, fan_max = message
            mpc.fan_max[:] = fan_max
            plan = mpc.solve(*args, **kwargs)
            pickle.dump((plan, mpc.failures, mpc.lean_relaxed), outbox, protocol=pickle.HIGHEST_PROTOCOL)
            outbox.flush()
        elif kind == "reset":
            mpc.reset()
        elif kind == "stop":
            return


def _stop(process: subprocess.Popen) -> None:
    """Close the child's stdin (it ends), then stop it by its process id if it has not."""
    try:
        process.stdin.close()
    except OSError:
        pass
    try:
        process.wait(timeout=2.0)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait(timeout=2.0)
    process.stdout.close()


class MpcBeside:
    """A :class:`LipMpc` of ``lip`` and ``config`` in a child process (module doc)."""

    def __init__(self, lip: ThrusterLip, config: MpcConfig | None = None):
        self.lip, self.cfg = lip, config or MpcConfig()
        self.fan_max = np.full(2, lip.max_thrust)  # N per fan, sent with every solve (as LipMpc's)
        self.failures = 0
        self.lean_relaxed = 0
        self.last_plan: MpcPlan | None = None
        self.pending = False
        self._process: subprocess.Popen | None = None
        self._finalizer = None
        self._start()

    @property
    def pid(self) -> int | None:
        return None if self._process is None else self._process.pid

    def _start(self) -> None:
        self._process = subprocess.Popen([sys.executable, "-m", "harpy_wbc.mpc.beside"], stdin=subprocess.PIPE,
                                         stdout=subprocess.PIPE)
        self._finalizer = weakref.finalize(self, _stop, self._process)
        self._send((self.lip, self.cfg))
        if self._receive(START_TIMEOUT_S) != ("ready",):
            self.close()
            raise MpcProcessError("the MPC's process did not start")

    def _receive(self, timeout: float):
        if not select.select([self._process.stdout], [], [], timeout)[0]:
            self.close()
            raise MpcProcessError(f"the MPC's process gave no answer in {timeout:.0f} s")
        try:
            return pickle.load(self._process.stdout)
        except (EOFError, OSError, pickle.UnpicklingError) as exc:
            self.close()
            raise MpcProcessError(f"the MPC's process died ({exc!r})") from None

    def _send(self, message) -> None:
        try:
            pickle.dump(message, self._process.stdin, protocol=pickle.HIGHEST_PROTOCOL)
            self._process.stdin.flush()
        except (OSError, ValueError) as exc:
            self.close()
            raise MpcProcessError(f"the MPC's process is gone ({exc})") from None

    def submit(self, *args, **kwargs) -> None:
        """Send this tick's problem (:meth:`LipMpc.solve`'s arguments); the plan comes from :meth:`result`."""
        if self.pending:
            self.result()
        self._send(("solve", args, kwargs, self.fan_max.copy()))
        self.pending = True

    def result(self) -> MpcPlan:
        """The plan of the last :meth:`submit` (waits for it)."""
        if not self.pending:
            raise MpcProcessError("no plan was asked for")
        plan, self.failures, self.lean_relaxed = self._receive(SOLVE_TIMEOUT_S)
        self.pending = False
        self.last_plan = plan
        return plan

    def solve(self, *args, **kwargs) -> MpcPlan:
        """:meth:`submit` and :meth:`result` at once (LipMpc's interface; blocks)."""
        self.submit(*args, **kwargs)
        return self.result()

    def reset(self) -> None:
        self._send(("reset",))

    def close(self) -> None:
        """Stop the child (by its process id, if it does not stop when asked)."""
        if self._finalizer is not None:
            self._finalizer()
        self.pending = False


if __name__ == "__main__":
    import os

    protocol = os.fdopen(os.dup(1), "wb")  # the answers' channel; anything else printed goes to stderr
    os.dup2(2, 1)
    _serve(sys.stdin.buffer, protocol)
