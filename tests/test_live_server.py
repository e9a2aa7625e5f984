"""The live view's meshcat server: on 127.0.0.1 only, ended by its process id, and by its lifetime."""

import time
from urllib.parse import urlparse

from harpy_wbc.viz.server import LocalMeshcat


def _listening(port: int) -> set[str]:
    """Local addresses (hex, as /proc/net/tcp gives them) listening on ``port``."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            rows = open(table).read().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            local, state = row.split()[1], row.split()[3]
            address, hex_port = local.split(":")
            if state == "0A" and int(hex_port, 16) == port:
                found.add(address)
    return found


def test_server_listens_on_loopback_only_and_stops_by_pid():
    server = LocalMeshcat(lifetime=60.0)
    try:
        url = urlparse(server.url)
        assert url.hostname == "127.0.0.1"
        web, zmq_port = url.port, int(server.zmq_url.rsplit(":", 1)[1])
        for port in (web, zmq_port):
            assert _listening(port) == {"0100007F"}, port  # 127.0.0.1, no 0.0.0.0 or ::
        import meshcat.geometry as mg

        server.vis["box"].set_object(mg.Box([0.1, 0.1, 0.1]))  # the client talks to it
    finally:
        server.close()
    assert server.process.poll() is not None
    assert _listening(web) == set()


def test_server_ends_itself_after_its_lifetime():
    server = LocalMeshcat(lifetime=2.0)
    try:
        deadline = time.monotonic() + 30.0
        while server.process.poll() is None and time.monotonic() < deadline:
            time.sleep(0.2)
        assert server.process.poll() is not None
    finally:
        server.close()
