"""The live meshcat viewer: a server on loopback, the arm and the plan's ghost in the browser."""

from __future__ import annotations

import atexit
import contextlib
import io
import os
import socket
import subprocess
import sys
import time
from collections.abc import Sequence
from urllib.parse import urlsplit

from rrp_arm.arm.model import ArmModel
from rrp_arm.exceptions import ViewerError
from rrp_arm.io.animation import ArmScene, caption
from rrp_arm.study.scenarios import ScenarioResult

SERVER_TIMEOUT = 3.0  # for a meshcat server to answer [s]
START_TIMEOUT = 10.0  # for the server this process starts [s]


def check_zmq_url(zmq_url: str) -> None:
    """Raise :class:`ViewerError` unless ``zmq_url`` is ``tcp://HOST:PORT`` (or ``ipc://PATH``)."""
    try:
        parts = urlsplit(zmq_url)
        tcp = parts.scheme == "tcp" and bool(parts.hostname) and parts.port is not None
        ok = (tcp and not parts.path) or (parts.scheme == "ipc" and len(zmq_url) > len("ipc://"))
    except ValueError:  # a bracket left open, a port out of range or not a number
        ok = False
    if not ok or any(c.isspace() for c in zmq_url):
        raise ViewerError(f"invalid --zmq-url {zmq_url!r}: expected tcp://HOST:PORT")


def check_server(zmq_url: str) -> str:
    """Return the web URL of the meshcat server at ``zmq_url`` (meshcat's client would hang).

    Raises:
        ViewerError: The address is malformed or nothing answers within ``SERVER_TIMEOUT``.
    """
    import zmq

    check_zmq_url(zmq_url)
    context: zmq.Context = zmq.Context.instance()
    sock = context.socket(zmq.REQ)
    sock.setsockopt(zmq.LINGER, 0)
    try:
        sock.connect(zmq_url)
        sock.send(b"url")
        if not sock.poll(int(SERVER_TIMEOUT * 1000)):
            raise ViewerError(f"no meshcat server answers at {zmq_url} within {SERVER_TIMEOUT:g} s")
        return sock.recv().decode("utf-8")
    except zmq.ZMQError as exc:
        raise ViewerError(f"cannot reach a meshcat server at {zmq_url}: {exc}") from None
    finally:
        sock.close()


def start_server(port: int | None = None) -> tuple[subprocess.Popen[str], str, str]:
    """Start ``rrp_arm.app.meshcat_server`` on ``port``; return (process, zmq_url, web_url).

    Raises:
        ViewerError: The port is invalid or busy, or the server did not start.
    """
    args = [sys.executable, "-u", "-m", "rrp_arm.app.meshcat_server", "--parent", str(os.getpid())]
    if port is not None:
        if not 1 <= port <= 65535:
            raise ViewerError(f"invalid port {port}: expected 1 to 65535")
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
            try:
                probe.bind(("127.0.0.1", port))
            except OSError:
                raise ViewerError(f"port {port} is already in use on 127.0.0.1") from None
        args += ["--port", str(port)]
    proc = subprocess.Popen(
        args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    urls: dict[str, str] = {}
    deadline = time.monotonic() + START_TIMEOUT
    assert proc.stdout is not None and proc.stderr is not None  # both are pipes
    while len(urls) < 2:
        line = proc.stdout.readline()
        if not line:
            err = proc.stderr.read().strip().splitlines()
            proc.wait()
            last = err[-1] if err else "no output"
            raise ViewerError(f"the meshcat server did not start: {last}")
        key, _, value = line.strip().partition("=")
        if key in ("zmq_url", "web_url"):
            urls[key] = value
        if time.monotonic() > deadline:
            proc.kill()
            raise ViewerError(f"the meshcat server did not start within {START_TIMEOUT:g} s")
    return proc, urls["zmq_url"], urls["web_url"]


class LiveViewer:
    """The arm, the plan's ghost and the tip paths in meshcat (a server on ``port`` or ``zmq_url``).

    Raises:
        ViewerError: See :func:`start_server` and :func:`check_server`.
    """

    def __init__(self, arm: ArmModel, *, zmq_url: str | None = None, port: int | None = None):
        import meshcat

        self._proc: subprocess.Popen[str] | None = None
        if zmq_url is None:
            self._proc, zmq_url, self.url = start_server(port)
            # The server also dies with this process (--parent); stopping it at exit is tidier.
            atexit.register(self.close)
        else:
            self.url = check_server(zmq_url)
        # meshcat prints its own "You can open the visualizer..." line; the CLI prints the URL.
        with contextlib.redirect_stdout(io.StringIO()):
            self.vis = meshcat.Visualizer(zmq_url=zmq_url)
        self.scene = ArmScene(arm, self.vis)

    def display(self, q: Sequence[float], q_plan: Sequence[float] | None = None) -> None:
        """Show the arm at ``q`` (and the ghost at ``q_plan``, default: with it)."""
        self.scene.display(q, q_plan)

    def play(self, result: ScenarioResult, speed: float = 1.0) -> float:
        """Play a scenario (the simulated arm, the plan's ghost, both tip paths) at ``speed``.

        Returns:
            How long the playback lasts [s] (``speed`` 1 is real time).
        """
        seconds = self.scene.play(result, speed=speed)
        self.scene.show_caption(f"{caption(result)} Playing {seconds:.1f} s at {speed:g}×.")
        return seconds

    def close(self) -> None:
        """Stop the server this viewer started (a server given by ``zmq_url`` is left alone)."""
        if self._proc is not None:
            self._proc.kill()
            self._proc.wait()
            self._proc = None
            atexit.unregister(self.close)

    def __enter__(self) -> LiveViewer:
        """Use as a context manager: the server stops on exit."""
        return self

    def __exit__(self, *exc) -> None:
        """Stop the server."""
        self.close()
