"""The live viewer: a loopback meshcat server in a child process, fed a Scene.

:class:`LiveViewer` writes the scene's page (:func:`mmqp.viz.page.live_html`) to a
temporary folder, starts :mod:`mmqp.viz.server` (``python -m mmqp.viz.server``) as a
child process, waits for it to report its URLs, and sends the scene's commands
over meshcat's ZMQ protocol (one request per command: type, path, msgpack).
Browsers that open :attr:`LiveViewer.url` later receive the whole scene from
the server. Both sockets listen on 127.0.0.1 only (see :mod:`mmqp.viz.server`).

Use it as a context manager so the server always stops::

    with LiveViewer(scene) as viewer:
        print(viewer.url)
        viewer.wait()   # until Ctrl-C

The server also stops by itself when the process that started it exits.
The temporary folder (``mmqp-view-<pid>-…`` under the system's temporary
directory: the page, the server's log) goes on every exit path: :meth:`close`
removes it (normal exit, exception, Ctrl-C, and SIGTERM inside
:func:`sigterm_as_interrupt`), and the next viewer removes the folders of
viewers that were killed (SIGKILL), see :mod:`mmqp.files.tempdirs`.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path as FilePath
from types import FrameType, TracebackType
from typing import Any

import umsgpack
import zmq

from mmqp.checks import accepted_number, reject
from mmqp.errors import MmqpError
from mmqp.files.tempdirs import private_folder

from .page import live_html
from .scene import ROOT, Scene

__all__ = ["FOLDER_PREFIX", "START_TIMEOUT", "LiveViewer", "ViewerError", "sigterm_as_interrupt"]

logger = logging.getLogger(__name__)

#: Seconds the server may take to start listening.
START_TIMEOUT = 30.0

#: Seconds one command may take to be acknowledged by the server.
COMMAND_TIMEOUT = 30.0

#: Seconds the server is given to stop before it is killed.
STOP_TIMEOUT = 5.0

#: Poll interval while waiting for the server [s].
POLL = 0.05

#: Largest TCP port number.
MAX_PORT = 65535

#: Name prefix of the viewer's temporary folders (followed by the owner's pid).
FOLDER_PREFIX = "mmqp-view-"


class ViewerError(MmqpError):
    """The live viewer's server could not start, or stopped answering."""


class LiveViewer:
    """A meshcat server on 127.0.0.1 showing one Scene.

    Args:
        scene: The scene to show.
        port: Web server port (1 … 65535), or None for the first free port from 7000.

    Attributes:
        url: The page to open (``http://127.0.0.1:PORT/static/``), once started.
        zmq_url: The server's ZMQ endpoint, once started.
        pid: Process id of the server, once started.
    """

    def __init__(self, scene: Scene, port: int | None = None) -> None:
        if port is not None and not (isinstance(port, int) and 1 <= port <= MAX_PORT):
            accepted = accepted_number(1, MAX_PORT, integer=True)
            raise reject("port", port, f"{accepted} (a TCP port), or None for a free one")
        self.scene = scene
        self.port = port
        self.url: str | None = None
        self.zmq_url: str | None = None
        self.pid: int | None = None
        self._proc: subprocess.Popen[bytes] | None = None
        self._folder: FilePath | None = None
        self._context: zmq.Context[Any] | None = None
        self._socket: zmq.Socket[Any] | None = None

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> LiveViewer:
        """Start the server, send the scene; return self.

        Raises:
            ViewerError: The server did not start (port in use, …) or did not answer.
        """
        if self._proc is not None:
            return self
        self._folder = private_folder(FOLDER_PREFIX)
        page, ready, log = (self._folder / n for n in ("page.html", "ready.json", "server.log"))
        page.write_text(live_html(self.scene), encoding="utf-8")
        args = [sys.executable, "-m", "mmqp.viz.server", "--page", str(page), "--ready", str(ready)]
        if self.port is not None:
            args += ["--port", str(self.port)]
        env = dict(os.environ)
        package_parent = str(FilePath(__file__).resolve().parent.parent)
        env["PYTHONPATH"] = os.pathsep.join(
            p for p in (package_parent, env.get("PYTHONPATH", "")) if p
        )
        with open(log, "wb") as log_file:
            self._proc = subprocess.Popen(
                args, stdin=subprocess.DEVNULL, stdout=log_file, stderr=log_file, env=env
            )
        try:
            info = self._wait_ready(self._proc, ready, log)
            self.url, self.zmq_url, self.pid = info["web_url"], info["zmq_url"], info["pid"]
            self._connect(info["zmq_url"])
            self.show(self.scene)
        except BaseException:
            self.close()
            raise
        logger.info("live viewer at %s (server pid %d)", self.url, self.pid)
        return self

    def _wait_ready(
        self, proc: subprocess.Popen[bytes], ready: FilePath, log: FilePath
    ) -> dict[str, Any]:
        deadline = time.monotonic() + START_TIMEOUT
        while time.monotonic() < deadline:
            if ready.is_file():
                return json.loads(ready.read_text(encoding="utf-8"))
            if proc.poll() is not None:
                text = log.read_text(encoding="utf-8", errors="replace").strip()
                last = text.splitlines()[-1] if text else f"exit code {proc.returncode}"
                where = f"port {self.port}" if self.port is not None else "a free port"
                raise ViewerError(
                    f"the live viewer's server could not start on 127.0.0.1 ({where}): {last}"
                )
            time.sleep(POLL)
        raise ViewerError(
            f"the live viewer's server did not start within {START_TIMEOUT:.0f} s; see {log}"
        )

    def _connect(self, zmq_url: str) -> None:
        self._context = zmq.Context()
        self._socket = self._context.socket(zmq.REQ)
        self._socket.setsockopt(zmq.RCVTIMEO, int(COMMAND_TIMEOUT * 1000))
        self._socket.setsockopt(zmq.SNDTIMEO, int(COMMAND_TIMEOUT * 1000))
        self._socket.setsockopt(zmq.LINGER, 0)
        self._socket.connect(zmq_url)

    def send(self, command: dict[str, Any]) -> None:
        """Send one lowered meshcat command and wait for the server's acknowledgement.

        Raises:
            ViewerError: The viewer is not started or the server did not answer.
        """
        if self._socket is None:
            raise ViewerError("the live viewer is not started; call start() first")
        try:
            self._socket.send_multipart(
                [
                    command["type"].encode("utf-8"),
                    command.get("path", "").encode("utf-8"),
                    umsgpack.packb(command),
                ]
            )
            reply = self._socket.recv()
        except zmq.error.Again as exc:
            raise ViewerError(
                f"the live viewer's server did not answer within {COMMAND_TIMEOUT:.0f} s"
            ) from exc
        if reply != b"ok":
            raise ViewerError(f"the live viewer's server refused a command: {reply!r}")

    def show(self, scene: Scene) -> None:
        """Replace what the viewer shows under ``/meshcat/mmqp`` by ``scene``.

        The page's legend stays the one of the scene given at construction.
        """
        self.send({"type": "delete", "path": ROOT})
        for command in scene.commands:
            self.send(command)

    def running(self) -> bool:
        """Return whether the server process is alive."""
        return self._proc is not None and self._proc.poll() is None

    def wait(self, poll: float = 0.5) -> int:
        """Block until the server process exits (or KeyboardInterrupt); return its exit code."""
        if self._proc is None:
            raise ViewerError("the live viewer is not started; call start() first")
        while self._proc.poll() is None:
            time.sleep(poll)
        return int(self._proc.returncode)

    def close(self) -> None:
        """Stop the server (terminate, then kill) and remove its temporary folder."""
        if self._socket is not None:
            self._socket.close(linger=0)
            self._socket = None
        if self._context is not None:
            self._context.term()
            self._context = None
        if self._proc is not None:
            if self._proc.poll() is None:
                self._proc.terminate()
                try:
                    self._proc.wait(STOP_TIMEOUT)
                except subprocess.TimeoutExpired:
                    self._proc.kill()
                    self._proc.wait(STOP_TIMEOUT)
            self._proc = None
        if self._folder is not None:
            shutil.rmtree(self._folder, ignore_errors=True)
            self._folder = None

    @property
    def folder(self) -> FilePath | None:
        """The temporary folder of the page and the server's log, while started."""
        return self._folder

    def __enter__(self) -> LiveViewer:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Within the block, turn SIGTERM into KeyboardInterrupt, so cleanups run.

    Does nothing outside the main thread (only it may set signal handlers).
    The previous handler is restored on the way out.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum: int, frame: FrameType | None) -> None:
        raise KeyboardInterrupt(f"signal {signum}")

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
