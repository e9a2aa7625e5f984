"""A meshcat server for the live view: on 127.0.0.1 only, with a lifetime, stopped by its process id.

meshcat's own server listens on every interface and outlives a killed client. :class:`LocalMeshcat` starts
``python -m harpy_wbc.viz.server`` in its own session, binds its web and ZeroMQ ports to 127.0.0.1, ends
it after ``lifetime`` seconds at most, and stops it (SIGTERM, then SIGKILL) when closed::

    with LocalMeshcat(lifetime=600.0) as server:
        server.vis["box"].set_object(meshcat.geometry.Box([0.1, 0.1, 0.1]))
        print(server.url)
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import signal
import subprocess
import sys
import time

from harpy_wbc.errors import HarpyError

HOST = "127.0.0.1"


class LocalMeshcat:
    """A meshcat server process on 127.0.0.1 and a visualizer connected to it.

    Args:
        lifetime: the server ends itself after this many seconds (s), whatever its client does.
        start_timeout: how long to wait for the server to announce its ports (s).
    """

    def __init__(self, lifetime: float = 3600.0, start_timeout: float = 20.0):
        import meshcat

        if not 0.0 < lifetime <= 86400.0:
            raise HarpyError(f"the meshcat server's lifetime must be in (0, 86400] s, got {lifetime!r}")
        self.process = subprocess.Popen([sys.executable, "-u", "-m", "harpy_wbc.viz.server", "--lifetime", str(lifetime)],
                                        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                                        start_new_session=True)
        try:
            self.zmq_url, self.url = self._announced(start_timeout)
            with contextlib.redirect_stdout(io.StringIO()):  # meshcat's client prints the URL itself
                self.vis = meshcat.Visualizer(zmq_url=self.zmq_url)
        except BaseException:
            self.close()
            raise

    def _announced(self, timeout: float) -> tuple[str, str]:
        found: dict[str, str] = {}
        deadline = time.monotonic() + timeout
        while len(found) < 2:
            if time.monotonic() > deadline or self.process.poll() is not None:
                raise HarpyError("the meshcat server did not start (is port 7000 or 6000 free on 127.0.0.1?)")
            line = self.process.stdout.readline().strip()
            for key in ("zmq_url", "web_url"):
                if line.startswith(key + "="):
                    found[key] = line.split("=", 1)[1]
        return found["zmq_url"], found["web_url"]

    @property
    def pid(self) -> int:
        return self.process.pid

    def close(self) -> None:
        """Stop the server by its process id (its session's group: SIGTERM, then SIGKILL after 5 s)."""
        if self.process.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.process.pid, signal.SIGTERM)
            try:
                self.process.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait(timeout=5.0)
        if self.process.stdout is not None:
            self.process.stdout.close()

    def __enter__(self) -> "LocalMeshcat":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def serve(lifetime: float) -> None:
    """Run meshcat's bridge with both ports on 127.0.0.1 until SIGTERM or ``lifetime`` seconds."""
    import tornado.ioloop
    import tornado.web
    from meshcat.servers import zmqserver

    class LocalApplication(tornado.web.Application):
        def listen(self, port, address=None, **kwargs):  # meshcat passes no address: all interfaces
            return super().listen(port, address=HOST, **kwargs)

    class LocalBridge(zmqserver.ZMQWebSocketBridge):
        def make_app(self):
            return LocalApplication([
                (r"/static/(.*)", zmqserver.StaticFileHandlerNoCache,
                 {"path": zmqserver.VIEWER_ROOT, "default_filename": zmqserver.VIEWER_HTML}),
                (r"/", zmqserver.WebSocketHandler, {"bridge": self}),
            ])

    bridge = LocalBridge(host=HOST)
    print(f"zmq_url={bridge.zmq_url}")
    print(f"web_url={bridge.web_url}")
    loop = tornado.ioloop.IOLoop.current()
    loop.call_later(lifetime, loop.stop)
    signal.signal(signal.SIGTERM, lambda *_: loop.add_callback_from_signal(loop.stop))
    bridge.run()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="a meshcat server on 127.0.0.1 with a lifetime")
    parser.add_argument("--lifetime", type=float, default=3600.0, help="seconds before the server ends itself")
    serve(parser.parse_args(argv).lifetime)


if __name__ == "__main__":
    main()
