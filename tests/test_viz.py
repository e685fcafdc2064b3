"""The meshcat viewer (viz): scene commands against Pinocchio, inputs, CLI, live server.

The browser tests (real headless Chromium) are in test_viz_browser.py.
"""

import base64
import importlib
import json
import logging
import re
import signal
import socket
import subprocess
import sys
import time
import urllib.request

import numpy as np
import pinocchio as pin
import psutil
import pytest
import umsgpack
from mmqp.viz.page import COMMANDS_VARIABLE, static_html
from mmqp.viz.scene import ROOT, SceneOptions, build_scene, decimate, strobe_targets, strobe_ticks

from mmqp import viz
from mmqp.cli import build_parser, main
from mmqp.errors import ParameterError, RunFileError
from mmqp.results.io import save_run
from mmqp.results.run import Run
from mmqp.scenario import Scenario
from mmqp.sim import simulate

VIZ_MODULES = ["mmqp.viz", "mmqp.viz.visuals", "mmqp.viz.scene", "mmqp.viz.page",
               "mmqp.viz.live", "mmqp.viz.server", "mmqp.viz.cameras", "mmqp.viz.commands",
               "mmqp.viz.drawing", "mmqp.viz.sampling", "helpers.browser"]  # fmt: skip

STROBE = 7


@pytest.fixture(scope="module")
def runs():
    law = Scenario(distance=3.0, plant="kinematic")
    qp = law.replace(resolver="qp", weights="energy")
    return simulate(law), simulate(qp)


@pytest.fixture(scope="module")
def scene(runs):
    return build_scene([("law", runs[0]), ("qp", runs[1])], SceneOptions(strobe=STROBE))


@pytest.fixture(scope="module")
def saved(runs, tmp_path_factory):
    folder = tmp_path_factory.mktemp("runs")
    return save_run(runs[0], folder / "a").parent, save_run(runs[1], folder / "b")


def matrix(command):
    """The (4, 4) matrix of a lowered set_transform (column-major in meshcat)."""
    return np.array(command["matrix"], dtype=float).reshape(4, 4).T


def transform(scene, path):
    found = scene.find("set_transform", path)
    assert len(found) == 1, path
    return matrix(found[0])


def line_points(scene, path):
    (command,) = scene.find("set_object", path)
    position = command["object"]["geometries"][0]["data"]["attributes"]["position"]
    return np.frombuffer(position["array"].data, dtype=np.float32).reshape(-1, 3)


def geometry_model(robot):
    return pin.buildGeomFromUrdf(
        robot.model, robot.spec.urdf, pin.GeometryType.VISUAL, package_dirs=[]
    )


# --------------------------------------------------------------------------- API


def isort_key(name):
    return (0 if name.isupper() else 1 if name[0].isupper() else 2), name


@pytest.mark.parametrize("name", VIZ_MODULES)
def test_every_public_name_resolves_and_all_is_sorted(name):
    module = importlib.import_module(name)
    assert module.__all__ == sorted(module.__all__, key=isort_key), name
    for attr in module.__all__:
        assert hasattr(module, attr), f"{name}.{attr}"


# ------------------------------------------------------------------------ ghosts


@pytest.mark.slow
def test_ghosts_stand_at_even_arc_length_and_at_the_same_path_points(runs, scene):
    assert len(scene.ghosts) == 2 * STROBE
    for r in (0, 1):
        ghosts = [g for g in scene.ghosts if g.run == r]
        assert [g.index for g in ghosts] == list(range(STROBE))
        s_d = np.asarray(runs[r]["s_d"])
        targets = np.array([g.s for g in ghosts])
        assert np.allclose(np.diff(targets), np.diff(targets)[0], rtol=1e-12)  # even spacing
        step = np.max(np.diff(s_d))
        for g in ghosts:
            assert g.path == f"{ROOT}/run{r + 1}/ghosts/{g.index:02d}"
            assert s_d[g.tick] >= g.s - 1e-12  # the ghost's tick reached its target ...
            assert g.tick == 0 or s_d[: g.tick].max() < g.s  # ... and is the first to
            assert s_d[g.tick] - g.s <= step
    # same targets for both runs, so ghost j of each stands at the same path point
    a = [g for g in scene.ghosts if g.run == 0]
    b = [g for g in scene.ghosts if g.run == 1]
    assert [g.s for g in a] == [g.s for g in b]
    lo = max(float(r["s_d"][0]) for r in runs)
    hi = min(float(np.max(r["s_d"])) for r in runs)
    assert a[0].s == pytest.approx(lo) and a[-1].s == pytest.approx(hi)
    steps = max(np.max(np.diff(r["s_d"])) for r in runs)
    for ga, gb in zip(a, b, strict=True):
        assert abs(runs[0]["s_d"][ga.tick] - runs[1]["s_d"][gb.tick]) <= steps


@pytest.mark.slow
def test_every_ghost_link_is_where_pinocchio_puts_it(runs, scene, robots):
    robot = robots["paper"].copy()
    geom = geometry_model(robot)
    gdata = geom.createData()
    data = robot.model.createData()
    names = {i: robot.model.names[i] for i in range(robot.model.njoints)}
    checked = 0
    for ghost in scene.ghosts:
        q = np.asarray(runs[ghost.run]["q"])[ghost.tick]
        pin.forwardKinematics(robot.model, data, q)
        pin.updateGeometryPlacements(robot.model, data, geom, gdata)
        for i, obj in enumerate(geom.geometryObjects):
            joint = f"{ghost.path}/{names[obj.parentJoint]}"
            element = f"{joint}/{obj.name}"
            world = transform(scene, joint) @ transform(scene, element)
            assert np.allclose(world, gdata.oMg[i].homogeneous, atol=1e-9), element
            (made,) = scene.find("set_object", element)
            material = made["object"]["materials"][0]
            assert material["opacity"] == pytest.approx(SceneOptions().ghost_opacity)
            checked += 1
    assert checked == 2 * STROBE * len(geom.geometryObjects)


@pytest.mark.slow
def test_the_scene_is_shifted_to_the_orbit_point_and_the_presets_frame_it(scene):
    shift = transform(scene, ROOT)
    assert np.allclose(shift[:3, :3], np.eye(3)) and shift[2, 3] == 0.0
    top, oblique = scene.preset("top"), scene.preset("3d")
    center = -shift[:3, 3]
    assert np.allclose(top.target[:2], center[:2]) and np.allclose(oblique.target, top.target)
    above = np.subtract(top.position, top.target)
    assert above[2] > 2.0 and np.hypot(above[0], above[1]) < 1e-2 * above[2]  # looks down
    side = np.subtract(oblique.position, oblique.target)
    assert side[2] > 0 and np.hypot(side[0], side[1]) > side[2] / 2  # a 3D view
    with pytest.raises(
        ParameterError, match=r"camera = 'side' is not accepted; accepted: one of 3d, top"
    ):
        scene.preset("side")


@pytest.mark.slow
def test_the_robot_is_animated_through_pinocchio_poses_in_run_time(runs, scene, robots):
    robot = robots["paper"].copy()
    data = robot.model.createData()
    (command,) = [c for c in scene.commands if c["type"] == "set_animation"]
    clips = {a["path"]: a["clip"] for a in command["animations"]}
    assert command["options"]["play"] is False
    joints = [j for j in range(1, robot.model.njoints)]
    for r, run in enumerate(runs):
        ticks = scene.frame_ticks[r]
        assert len(ticks) == run.ticks  # T0 = 50 ms: fewer ticks than 30 keyframes/s
        for j in joints:
            clip = clips[f"{ROOT}/run{r + 1}/robot/{robot.model.names[j]}"]
            assert clip["fps"] == scene.fps
            tracks = {t["name"]: t["keys"] for t in clip["tracks"]}
            for i in (0, len(ticks) // 2, len(ticks) - 1):
                k = ticks[i]
                pin.forwardKinematics(robot.model, data, run["q"][k])
                pose = data.oMi[j]
                key = tracks[".position"][i]
                assert key["time"] == pytest.approx((run["t"][k] - run["t"][0]) * scene.fps)
                assert np.allclose(key["value"], pose.translation, atol=1e-12)
                x, y, z, w = tracks[".quaternion"][i]["value"]  # three.js order
                assert np.allclose(pin.Quaternion(w, x, y, z).matrix(), pose.rotation)


@pytest.mark.slow
def test_traces_and_path_are_the_runs_arrays(runs, scene):
    for r, run in enumerate(runs):
        ticks = scene.trace_ticks[r]
        ee = line_points(scene, f"{ROOT}/run{r + 1}/ee_trace")
        assert np.allclose(ee, run["h"][ticks], atol=1e-6)
        floor = line_points(scene, f"{ROOT}/run{r + 1}/platform_trace")
        assert np.allclose(floor[:, :2], run["base"][ticks, :2], atol=1e-6)
        assert np.all(floor[:, 2] > 0) and np.all(floor[:, 2] < 0.01)
    path = line_points(scene, f"{ROOT}/paths/0")
    assert np.allclose(path[0], path[-1])  # the ellipse is closed
    assert not scene.find("set_object", f"{ROOT}/paths/1")  # both runs share one path


@pytest.mark.slow
def test_legend_names_each_run_with_its_colour(scene):
    assert [e.label for e in scene.legend] == ["law", "qp"]
    assert [e.color for e in scene.legend] == list(viz.RUN_COLORS[:2])
    assert all("RMS error" in e.details for e in scene.legend)
    html = static_html(scene)
    for entry in scene.legend:
        assert f'style="background:{entry.color}"' in html and entry.label in html


@pytest.mark.slow
def test_the_export_is_self_contained_and_deterministic(runs, scene):
    html = static_html(scene)
    assert not re.search(r"<script[^>]+src=|<link\b|@import", html)  # nothing to fetch
    match = re.search(rf"window\.{COMMANDS_VARIABLE} = (\[.*?\]);</script>", html)
    embedded = [umsgpack.unpackb(base64.b64decode(x)) for x in json.loads(match.group(1))]
    assert len(embedded) == len(scene.commands)
    assert [c["path"] for c in embedded] == [c["path"] for c in scene.commands]
    again = build_scene([("law", runs[0]), ("qp", runs[1])], SceneOptions(strobe=STROBE))
    assert static_html(again) == html  # uuids derive from scene paths


@pytest.mark.slow
def test_default_labels_come_from_the_scenarios_and_are_unique(runs):
    assert viz.default_labels(runs) == ["pinv, identity W", "qp, energy W"]
    assert viz.default_labels([runs[0], runs[0]]) == [
        "pinv, identity W [1]",
        "pinv, identity W [2]",
    ]


# ------------------------------------------------------------------------ sampling


def test_decimate_keeps_the_ends_and_at_most_the_cap():
    assert decimate(5, 10).tolist() == [0, 1, 2, 3, 4]
    idx = decimate(1_000_001, 4000)
    assert len(idx) <= 4000 and idx[0] == 0 and idx[-1] == 1_000_000
    assert np.all(np.diff(idx) > 0) and np.ptp(np.diff(idx)) <= 1  # evenly spaced


def test_strobe_ticks_take_the_first_tick_that_reaches_each_target():
    s = np.array([0.0, 0.4, 0.3, 0.9, 1.2, 2.0])  # dips back once
    assert strobe_ticks(s, [0.0, 0.35, 0.5, 2.0]).tolist() == [0, 1, 3, 5]
    assert strobe_targets([s], 1).tolist() == [0.0]
    assert strobe_targets([s], 0).size == 0
    with pytest.raises(ParameterError, match=r"share no progress range"):
        strobe_targets([np.array([0.0, 1.0]), np.array([2.0, 3.0])], 3)


@pytest.mark.slow
def test_a_huge_run_is_decimated_not_refused(runs):
    base = runs[0]
    K = 500_000
    reps = -(-K // base.ticks)

    def tile(x):
        x = np.asarray(x)
        return np.tile(x, (reps,) + (1,) * (x.ndim - 1))[:K]

    lap = np.repeat(np.arange(reps), base.ticks)[:K]
    arrays = {key: tile(base[key]) for key in ("q", "h", "h_d", "base")}
    arrays["s_d"] = tile(base["s_d"]) + lap * (base["s_d"][-1] + 0.02)
    arrays["t"] = np.arange(K) * base.meta["T0"]
    huge = Run(base.scenario, arrays, base.summary, base.meta)
    start = time.perf_counter()
    scene = build_scene([huge], SceneOptions(strobe=5))
    html = static_html(scene)
    elapsed = time.perf_counter() - start
    options = SceneOptions()
    assert len(scene.trace_ticks[0]) == options.max_trace_points
    assert len(scene.frame_ticks[0]) == options.max_frames
    assert scene.trace_ticks[0][-1] == K - 1 and scene.frame_ticks[0][-1] == K - 1
    assert len(scene.ghosts) == 5 and scene.ghosts[-1].tick == K - 1
    assert len(html) < 10e6 and elapsed < 10.0


@pytest.mark.slow
def test_non_finite_ticks_are_left_out(runs, caplog):
    base = runs[0]
    arrays = {key: np.array(base[key]) for key in base.arrays}
    arrays["q"][5] = np.nan
    broken = Run(base.scenario, arrays, base.summary, base.meta)
    with caplog.at_level(logging.WARNING, logger="mmqp.viz.scene"):
        scene = build_scene([broken], SceneOptions(strobe=3))
    assert "1 ticks with non-finite values are not drawn" in caplog.text
    assert 5 not in scene.trace_ticks[0].tolist()


# -------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"strobe": -1}, r"strobe = -1 is not accepted; accepted: an integer in \[0, 200\]"),
        ({"strobe": 201}, r"strobe = 201 is not accepted"),
        ({"camera": "side"}, r"camera = 'side' is not accepted; accepted: one of 3d, top"),
        (
            {"ghost_opacity": 0.0},
            r"ghost_opacity = 0.0 is not accepted; accepted: a number in \(0, 1\]",
        ),
        ({"max_frames": 1}, r"max_frames = 1 is not accepted; accepted: an integer >= 2"),
        ({"fps": 0}, r"fps = 0 is not accepted; accepted: a number > 0"),
        ({"colors": ("red",)}, r"colour = 'red' is not accepted; accepted: a hex colour '#rrggbb'"),
        ({"colors": ()}, r"colors = \(\) is not accepted; accepted: at least one"),
    ],
)
def test_bad_options_are_refused_with_the_accepted_range(change, message):
    with pytest.raises(ParameterError, match=message):
        SceneOptions(**change)


@pytest.mark.slow
def test_no_run_or_too_many_runs_are_refused(runs):
    with pytest.raises(ParameterError, match=r"no Run to draw; give at least one"):
        build_scene([])
    with pytest.raises(ParameterError, match=r"3 Runs but 2 colours"):
        build_scene([*runs, runs[0]], SceneOptions(colors=("#000000", "#ffffff")))


@pytest.mark.slow
def test_a_run_that_does_not_fit_its_robot_is_refused(runs):
    base = runs[0]
    arrays = dict(base.arrays, q=np.asarray(base["q"])[:, :5])
    with pytest.raises(
        RunFileError, match=r"q has shape \(171, 5\), but robot 'paper' has nq = 18"
    ):
        build_scene([("cut", Run(base.scenario, arrays, base.summary, base.meta))])
    arrays = {k: v for k, v in base.arrays.items() if k != "base"}
    with pytest.raises(RunFileError, match=r"Run 'x' lacks the arrays base"):
        build_scene([("x", Run(base.scenario, arrays, base.summary, base.meta))])


def _other_version(npz, out):
    with np.load(npz) as data:
        arrays = {k: data[k] for k in data.files}
    header = json.loads(str(arrays.pop("__meta__")))
    header["version"] = 99
    np.savez(out, __meta__=np.array(json.dumps(header)), **arrays)
    return out


def test_missing_truncated_and_other_version_runs_give_clear_errors(saved, tmp_path, capsys):
    npz = saved[1]
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(npz.read_bytes()[: npz.stat().st_size // 2])
    cases = [
        (tmp_path / "nowhere.npz", r"Run file '.*nowhere.npz' does not exist"),
        (truncated, r"Run file '.*truncated.npz' is truncated or corrupt"),
        (
            _other_version(npz, tmp_path / "v99.npz"),
            r"Run file '.*v99.npz' has format version 99; this mmqp reads version 1",
        ),
    ]
    for path, message in cases:
        assert main(["view", str(path), "--html", str(tmp_path / "x.html")]) == 2
        err = capsys.readouterr().err
        assert re.search(r"mmqp view: error: " + message, err), err
    assert not (tmp_path / "x.html").exists()


# ---------------------------------------------------------------------------- CLI


def test_cli_view_writes_one_static_file_for_two_runs(saved, tmp_path, capsys):
    out = tmp_path / "compare.html"
    folder, npz = saved
    assert main(["view", str(folder), str(npz), "--strobe", "4", "--html", str(out)]) == 0
    assert "opens offline in any browser" in capsys.readouterr().out
    html = out.read_text(encoding="utf-8")
    assert "pinv, identity W" in html and "qp, energy W" in html
    assert html.count('class="run"') == 2


def test_cli_view_help_states_the_default_strobe():
    parser = build_parser()
    view = parser._subparsers._group_actions[0].choices["view"]
    assert f"(default: {viz.DEFAULT_STROBE})" in view.format_help()


def test_cli_view_refuses_a_bad_strobe(saved, tmp_path, capsys):
    assert main(["view", str(saved[0]), "--strobe", "500", "--html", str(tmp_path / "x")]) == 2
    assert "strobe = 500 is not accepted" in capsys.readouterr().err


# ------------------------------------------------------------------------- live


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def listening(pid):
    return [
        c.laddr
        for c in psutil.Process(pid).net_connections(kind="inet")
        if c.status == psutil.CONN_LISTEN
    ]


@pytest.mark.slow
def test_the_live_viewer_listens_on_loopback_only(runs):
    scene = build_scene([runs[0]], SceneOptions(strobe=2))
    port = free_port()
    with viz.LiveViewer(scene, port=port) as viewer:
        addresses = listening(viewer.pid)
        assert len(addresses) == 2  # web server and ZMQ socket
        assert {a.ip for a in addresses} == {"127.0.0.1"}  # never 0.0.0.0 or ::
        assert viewer.url == f"http://127.0.0.1:{port}/static/"
        assert port in {a.port for a in addresses}
        with urllib.request.urlopen(viewer.url, timeout=10) as page:
            assert scene.title in page.read().decode("utf-8")
        pid = viewer.pid
    assert not psutil.pid_exists(pid) or psutil.Process(pid).status() == psutil.STATUS_ZOMBIE


@pytest.mark.slow
def test_the_live_viewer_reports_a_port_in_use(runs):
    scene = build_scene([runs[0]], SceneOptions(strobe=0))
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(viz.ViewerError, match=rf"could not start on 127.0.0.1 \(port {port}\)"):
            viz.LiveViewer(scene, port=port).start()
    with pytest.raises(
        ParameterError, match=r"port = 0 is not accepted; accepted: an integer in \[1, 65535\]"
    ):
        viz.LiveViewer(scene, port=0)


@pytest.mark.slow
def test_cli_view_serves_until_interrupted(saved):
    port = free_port()
    cmd = [sys.executable, "-m", "mmqp.cli", "view", str(saved[1]), "--strobe", "2",
           "--port", str(port)]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert f"live viewer: http://127.0.0.1:{port}/static/" in line, proc.stderr.read()
        (server,) = psutil.Process(proc.pid).children()
        assert {a.ip for a in listening(server.pid)} == {"127.0.0.1"}
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=15) == 0
        server.wait(timeout=10)
        assert not server.is_running()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
