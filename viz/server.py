"""The live viewer's server: meshcat's ZMQ/WebSocket bridge, bound to 127.0.0.1 only.

meshcat 0.3.2's server (``meshcat.servers.zmqserver.ZMQWebSocketBridge``)
binds its ZMQ socket to the host it is given (127.0.0.1 by default), but its
web server calls tornado's ``Application.listen(port)`` with no address, which
listens on **every** interface (0.0.0.0 and ::), and ``--zmq-url`` does not
change that. :class:`LoopbackBridge` keeps meshcat's bridge and

* hands it an application whose ``listen`` always binds to 127.0.0.1;
* binds the ZMQ socket to ``tcp://127.0.0.1:*`` (a free port the OS picks);
* serves the mmqp page (legend, camera buttons) at ``/static/``, meshcat's
  viewer assets beside it, and meshcat's WebSocket at ``/``;
* answers only requests whose ``Host`` header names the loopback interface
  (``127.0.0.1``, ``localhost`` or ``[::1]``, with the server's port), so a
  page of another site cannot reach it through DNS rebinding, and accepts a
  WebSocket only from a page of such an origin (``http://127.0.0.1:PORT`` …);
  anything else gets 403 and a log line.

Run as ``python -m mmqp.viz.server --page PAGE.html --ready READY.json [--port P]``
(:class:`mmqp.viz.live.LiveViewer` does this): once both sockets listen, it writes
``{"zmq_url": …, "web_url": …, "pid": …}`` to READY.json (atomically) and
serves until it is terminated or its parent process exits.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import sys
from collections.abc import Sequence
from pathlib import Path as FilePath
from typing import Any

import tornado.ioloop
import tornado.web
import zmq
from meshcat.servers.zmqserver import (
    VIEWER_ROOT,
    StaticFileHandlerNoCache,
    WebSocketHandler,
    ZMQWebSocketBridge,
)

from mmqp.files.atomic import write_json

__all__ = [
    "LOOPBACK",
    "LOOPBACK_NAMES",
    "LoopbackBridge",
    "loopback_host",
    "loopback_origin",
    "main",
]

logger = logging.getLogger(__name__)

#: The only address the live viewer listens on.
LOOPBACK = "127.0.0.1"

#: Host names that mean this machine's loopback interface (the ``Host`` header's form).
LOOPBACK_NAMES = ("127.0.0.1", "localhost", "[::1]")

#: The only scheme of a page allowed to open the WebSocket.
ORIGIN_SCHEME = "http://"

#: HTTP status of a refused request.
FORBIDDEN = 403

#: How often the server checks that its parent process is still there [ms].
PARENT_CHECK_MS = 1000


def loopback_host(host: str | None, port: int | None) -> bool:
    """Return whether a ``Host`` header names this server on the loopback interface.

    Args:
        host: The header's value (``127.0.0.1:7000``), or None if absent.
        port: The port the server listens on (None: not known yet, nothing passes).
    """
    if not host or port is None:
        return False
    return host.strip().lower() in {f"{name}:{port}" for name in LOOPBACK_NAMES}


def loopback_origin(origin: str | None, port: int | None) -> bool:
    """Return whether an ``Origin`` header is a page of this server (``http://127.0.0.1:PORT``)."""
    if not origin or not origin.lower().startswith(ORIGIN_SCHEME):
        return False
    return loopback_host(origin[len(ORIGIN_SCHEME) :].rstrip("/"), port)


class _LoopbackApplication(tornado.web.Application):
    """A tornado application that listens on 127.0.0.1 whatever its caller asks.

    Attributes:
        port: The port it last listened on (the one the checks compare with).
    """

    port: int | None = None

    def listen(self, port: int, address: str | None = None, **kwargs: Any) -> Any:
        """Listen on ``LOOPBACK:port`` (meshcat passes no address, i.e. every interface)."""
        server = super().listen(port, address=LOOPBACK, **kwargs)
        self.port = port
        return server


def _refuse_foreign_host(handler: tornado.web.RequestHandler) -> None:
    """Raise 403 (and log it) unless the request's ``Host`` is a loopback name."""
    port = getattr(handler.application, "port", None)
    host = handler.request.headers.get("Host")
    if not loopback_host(host, port):
        logger.warning(
            "refused %s %s: Host %r is not 127.0.0.1, localhost or [::1] on port %s",
            handler.request.method, handler.request.path, host, port,
        )  # fmt: skip
        raise tornado.web.HTTPError(FORBIDDEN)


class _StaticHandler(StaticFileHandlerNoCache):
    """meshcat's viewer assets, for loopback hosts only."""

    def prepare(self) -> None:
        _refuse_foreign_host(self)


class _SocketHandler(WebSocketHandler):
    """meshcat's WebSocket, for loopback hosts and pages of a loopback origin only."""

    def prepare(self) -> None:
        _refuse_foreign_host(self)

    def check_origin(self, origin: str) -> bool:
        """Accept only pages served by this server (``http://127.0.0.1:PORT`` and the like)."""
        port = getattr(self.application, "port", None)
        if loopback_origin(origin, port):
            return True
        logger.warning("refused a WebSocket from origin %r (port %s)", origin, port)
        return False


class _PageHandler(tornado.web.RequestHandler):
    """Serve the mmqp viewer page."""

    def prepare(self) -> None:
        _refuse_foreign_host(self)

    def initialize(self, page: str) -> None:
        self._page = page

    def get(self) -> None:
        self.set_header("Content-Type", "text/html; charset=utf-8")
        self.set_header("Cache-Control", "no-store")
        self.write(self._page)


class LoopbackBridge(ZMQWebSocketBridge):
    """meshcat's bridge with every socket on 127.0.0.1 and the mmqp page at ``/static/``.

    Args:
        page: HTML of the viewer page (:func:`mmqp.viz.page.live_html`).
        port: Web server port, or None for meshcat's choice (the first free
            port from 7000).
    """

    def __init__(self, page: str, port: int | None = None) -> None:
        self._page = page
        super().__init__(zmq_url=f"tcp://{LOOPBACK}:*", host=LOOPBACK, port=port)

    def make_app(self) -> tornado.web.Application:
        """Return the loopback application: mmqp page, meshcat assets, WebSocket."""
        return _LoopbackApplication(
            [
                (r"/static/(?:index\.html)?", _PageHandler, {"page": self._page}),
                (r"/static/(.*)", _StaticHandler, {"path": VIEWER_ROOT}),
                (r"/", _SocketHandler, {"bridge": self}),
            ]
        )

    def setup_zmq(self, url: str) -> tuple[Any, Any, str]:
        """Bind the ZMQ socket to ``url``; return it with the endpoint actually bound."""
        socket, stream, _ = super().setup_zmq(url)
        endpoint = socket.getsockopt(zmq.LAST_ENDPOINT).decode("ascii")
        return socket, stream, endpoint


def main(argv: Sequence[str] | None = None) -> int:
    """Serve the live viewer (see the module docstring); return the exit code."""
    parser = argparse.ArgumentParser(prog="python -m mmqp.viz.server", description=__doc__)
    parser.add_argument("--page", type=FilePath, required=True, help="HTML page to serve")
    parser.add_argument("--ready", type=FilePath, required=True, help="JSON file to write")
    parser.add_argument("--port", type=int, default=None, help="web server port")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    page = args.page.read_text(encoding="utf-8")
    try:
        bridge = LoopbackBridge(page, args.port)
    except OSError as exc:
        logger.error("cannot listen on %s:%s: %s", LOOPBACK, args.port, exc)
        return 2
    parent = os.getppid()

    def check_parent() -> None:
        if os.getppid() != parent:
            logger.info("parent process %d is gone; stopping", parent)
            tornado.ioloop.IOLoop.current().stop()

    tornado.ioloop.PeriodicCallback(check_parent, PARENT_CHECK_MS).start()
    write_json(
        args.ready, {"zmq_url": bridge.zmq_url, "web_url": bridge.web_url, "pid": os.getpid()}
    )
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
