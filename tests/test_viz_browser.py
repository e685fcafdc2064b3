"""The viewer in a real browser: Debian's Chromium, headless, on the exported page.

Each test renders a page once with ``helpers.browser.capture`` (a screenshot and
the DOM after the page's scripts ran) and checks both: the screenshot shows a
drawn 3D canvas with the robot's and the Runs' colours, and the page's own
status says its scene holds the ghosts, robots and traces the commands asked
for. In CI (``CI`` set) a missing Chromium fails; elsewhere it skips.
"""

import base64
import json
import os
import re

import numpy as np
import pinocchio as pin
import pytest
import umsgpack
from mmqp.viz.page import COMMANDS_VARIABLE
from mmqp.viz.scene import ROOT, SceneOptions, build_scene

from mmqp import viz
from mmqp.scenario import Scenario
from mmqp.sim import simulate

from helpers.browser import BrowserError, capture, check_render, find_chromium, page_status

STROBE = 6

#: The paper robot's joint colour in its URDF (0.95, 0.45, 0.1).
ROBOT_ORANGE = "#f27319"

#: A hue nothing in the scene has: the colour check must not find it.
ABSENT_CYAN = "#00bcd4"


@pytest.fixture(scope="module")
def chromium():
    exe = find_chromium()
    if exe is None:
        message = (
            "/usr/bin/chromium is missing: the browser tests need Debian's chromium "
            "(apt-get update && apt-get install -y chromium; .ci/run installs it)"
        )
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    return exe


#: Tick the page is opened at (``#t=`` in its URL): 5 s into the runs.
SEEK_TICK = 100


@pytest.fixture(scope="module")
def runs():
    law = Scenario(distance=3.0, plant="kinematic")
    return simulate(law), simulate(law.replace(resolver="qp", weights="energy"))


@pytest.fixture(scope="module")
def scene(runs):
    return build_scene([("law", runs[0]), ("QP", runs[1])], SceneOptions(strobe=STROBE))


@pytest.fixture(scope="module")
def exported(scene, tmp_path_factory):
    return viz.write_html(scene, tmp_path_factory.mktemp("page") / "scene.html")


def embedded_commands(html):
    match = re.search(rf"window\.{COMMANDS_VARIABLE} = (\[.*?\]);</script>", html)
    return [umsgpack.unpackb(base64.b64decode(x)) for x in json.loads(match.group(1))]


@pytest.mark.slow
def test_the_exported_two_run_scene_renders_in_chromium(
    chromium, runs, scene, exported, tmp_path, robots
):
    # what the file carries: both runs' ghosts, robots and traces
    commands = embedded_commands(exported.read_text(encoding="utf-8"))
    paths = {c["path"] for c in commands if c["type"] == "set_transform"}
    objects = {c["path"] for c in commands if c["type"] == "set_object"}
    n_visuals = sum(1 for p in objects if p.startswith(f"{ROOT}/run1/ghosts/00/"))
    assert n_visuals == 23  # the paper robot's visual elements
    for run in ("run1", "run2"):
        ghosts = {p.split("/")[5] for p in paths if p.startswith(f"{ROOT}/{run}/ghosts/")}
        assert ghosts == {f"{g:02d}" for g in range(STROBE)}
        assert {f"{ROOT}/{run}/ee_trace", f"{ROOT}/{run}/platform_trace"} <= objects
    assert f"{ROOT}/paths/0" in objects

    # what the browser made of it, offline from a file:// URL, seeked to SEEK_TICK
    png = tmp_path / "scene.png"
    seek = float(runs[0]["t"][SEEK_TICK])
    url = f"{exported.resolve().as_uri()}#t={seek}"
    status = page_status(capture(url, png, chromium=chromium))
    assert status["errors"] == [] and status["webgl"] is True
    assert status["time"] == pytest.approx(seek)
    assert status["applied"] == len(scene.commands)
    for run in ("run1", "run2"):
        drawn = status["runs"][run]
        assert drawn["ghosts"] == STROBE
        assert drawn["ghost_meshes"] == STROBE * n_visuals
        assert drawn["robot_meshes"] == n_visuals + 1  # and the footprint disc
        assert drawn["lines"] == 2  # end-effector and platform traces
    assert status["runs"]["paths"]["lines"] == 1
    assert status["actions"] == 2 * 11  # one clip per joint node per robot

    # the playback put each robot where Pinocchio puts it at that time
    robot = robots["paper"].copy()
    data = robot.model.createData()
    for r, run in enumerate(runs):
        pin.forwardKinematics(robot.model, data, run["q"][SEEK_TICK])
        nodes = status["runs"][f"run{r + 1}"]["robot_nodes"]
        assert set(nodes) == set(robot.model.names[1:])
        for j in range(1, robot.model.njoints):
            expected = data.oMi[j].translation
            assert np.allclose(nodes[robot.model.names[j]], expected, atol=1e-5)

    colors = [entry.color for entry in scene.legend]
    check = check_render(png, [*colors, ROBOT_ORANGE])
    assert check.ok, check.problems
    assert check.std > 10
    assert check_render(png, [ABSENT_CYAN]).fractions[ABSENT_CYAN] < 1e-4


@pytest.mark.slow
def test_a_page_that_does_not_render_is_caught(chromium, exported, tmp_path):
    html = exported.read_text(encoding="utf-8")
    start = html.index("<script>\n")  # meshcat's inlined viewer library
    end = html.index("</script>", start)
    broken = tmp_path / "broken.html"
    broken.write_text(html[:start] + "<script>\nthis is not a viewer\n" + html[end:], "utf-8")
    png = tmp_path / "broken.png"
    status = page_status(capture(broken, png, chromium=chromium))
    assert status["webgl"] is False and status["errors"]
    check = check_render(png, [viz.RUN_COLORS[0]])
    assert not check.ok
    assert any(p.startswith("blank canvas") for p in check.problems), check.problems

    silent = tmp_path / "silent.html"  # no script ran at all: no status to read
    silent.write_text("<!DOCTYPE html><html><body><p>nothing</p></body></html>", "utf-8")
    with pytest.raises(BrowserError, match=r"holds no mmqp status: its script did not run"):
        page_status(capture(silent, tmp_path / "silent.png", chromium=chromium))


@pytest.mark.slow
def test_the_live_viewer_page_renders_over_its_websocket(chromium, tmp_path):
    run = simulate(Scenario(distance=2.0, plant="kinematic"))
    scene = build_scene([run], SceneOptions(strobe=3, camera="top"))
    with viz.LiveViewer(scene) as viewer:
        png = tmp_path / "live.png"
        status = page_status(capture(viewer.url, png, chromium=chromium))
    assert status["errors"] == [] and status["applied"] == 0  # commands came from the server
    assert status["runs"]["run1"]["ghosts"] == 3
    check = check_render(png, [scene.legend[0].color, ROBOT_ORANGE])
    assert check.ok, check.problems
