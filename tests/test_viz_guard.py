"""The live viewer's guards: loopback Host and Origin only, no temporary folder left behind.

Real HTTP requests against a real server, and a real ``mmqp view`` process stopped
by SIGTERM.
"""

import os
import signal
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

import psutil
import pytest
from mmqp.viz.live import FOLDER_PREFIX
from mmqp.viz.scene import SceneOptions, build_scene
from mmqp.viz.server import loopback_host, loopback_origin

from mmqp import viz
from mmqp.files.tempdirs import private_folder, remove_stale
from mmqp.results.io import save_run
from mmqp.scenario import Scenario
from mmqp.sim import simulate

#: A WebSocket handshake key (any 16 bytes in base64).
KEY = "dGhlIHNhbXBsZSBub25jZQ=="


@pytest.fixture(scope="module")
def run():
    return simulate(Scenario(distance=0.5, plant="kinematic"))


def request(port, path="/static/", host=None, extra=""):
    """Send one raw HTTP/1.1 GET to 127.0.0.1:port; return the status code."""
    host = f"127.0.0.1:{port}" if host is None else host
    text = f"GET {path} HTTP/1.1\r\nHost: {host}\r\n{extra}Connection: close\r\n\r\n"
    with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
        s.sendall(text.encode("latin-1"))
        first = s.makefile("rb").readline().decode("latin-1")
    return int(first.split()[1])


def upgrade(origin):
    return (
        "Upgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Version: 13\r\n"
        f"Sec-WebSocket-Key: {KEY}\r\nOrigin: {origin}\r\n"
    )


def test_only_loopback_names_on_the_servers_port_pass():
    for name in ("127.0.0.1", "localhost", "LOCALHOST", "[::1]"):
        assert loopback_host(f"{name}:7001", 7001)
    for host in ("127.0.0.1:7002", "evil.example:7001", "127.0.0.1", "", None,
                 "127.0.0.1.evil.example:7001", "localhost:7001@evil", "0.0.0.0:7001"):  # fmt: skip
        assert not loopback_host(host, 7001), host
    assert not loopback_host("127.0.0.1:7001", None)
    assert loopback_origin("http://localhost:7001", 7001)
    for origin in ("http://evil.example:7001", "https://127.0.0.1:7001", "null", "",
                   "http://127.0.0.1:7002", "file://"):  # fmt: skip
        assert not loopback_origin(origin, 7001), origin


@pytest.mark.slow
def test_the_server_refuses_foreign_hosts_and_origins(run, caplog):
    scene = build_scene([run], SceneOptions(strobe=0, meshes=False))
    with viz.LiveViewer(scene) as viewer:
        port = int(viewer.url.rsplit(":", 1)[1].split("/")[0])
        for host in (f"127.0.0.1:{port}", f"localhost:{port}", f"[::1]:{port}"):
            assert request(port, host=host) == 200
        assert request(port, "/static/main.min.js") == 200
        assert request(port, host=f"evil.example:{port}") == 403  # DNS rebinding
        assert request(port, "/static/main.min.js", host="evil.example") == 403
        assert request(port, host=f"127.0.0.1:{port + 1}") == 403
        assert request(port, "/", extra=upgrade(f"http://127.0.0.1:{port}")) == 101
        assert request(port, "/", extra=upgrade("http://evil.example")) == 403
        assert request(port, "/", host=f"evil.example:{port}",
                       extra=upgrade(f"http://evil.example:{port}")) == 403  # fmt: skip
        log = (viewer.folder / "server.log").read_text(encoding="utf-8")
    assert log.count("refused") >= 4, log
    assert "evil.example" in log


def test_stale_folders_of_ended_processes_are_removed(tmp_path):
    ended = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                           capture_output=True, text=True, check=True)  # fmt: skip
    stale = tmp_path / f"{FOLDER_PREFIX}{ended.stdout.strip()}-abc"
    mine = tmp_path / f"{FOLDER_PREFIX}{os.getpid()}-def"
    other = tmp_path / f"{FOLDER_PREFIX}notapid"
    for folder in (stale, mine, other):
        folder.mkdir()
        (folder / "page.html").write_text("x")
    new = private_folder(FOLDER_PREFIX, tmp_path)
    assert not stale.exists()
    assert mine.is_dir() and other.is_dir() and new.is_dir()
    assert new.name.startswith(f"{FOLDER_PREFIX}{os.getpid()}-")
    assert remove_stale(FOLDER_PREFIX, tmp_path) == []


def viewer_folders(pid):
    return list(Path(tempfile.gettempdir()).glob(f"{FOLDER_PREFIX}{pid}-*"))


@pytest.mark.slow
@pytest.mark.parametrize("how", [signal.SIGTERM, signal.SIGINT])
def test_mmqp_view_stopped_by_a_signal_leaves_no_folder_and_no_server(run, tmp_path, how):
    saved = save_run(run, tmp_path / "run")
    cmd = [sys.executable, "-m", "mmqp.cli", "view", str(saved), "--strobe", "0", "--boxes"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert "live viewer: http://127.0.0.1:" in line, proc.stderr.read()
        (server,) = psutil.Process(proc.pid).children()
        assert len(viewer_folders(proc.pid)) == 1
        proc.send_signal(how)
        assert proc.wait(timeout=20) == 0
        server.wait(timeout=10)
        assert viewer_folders(proc.pid) == []
        assert "Traceback" not in proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
