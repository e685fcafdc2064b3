"""Make ``viz/screenshot.png``: the paper's law against the energy-weighted QP, one lap.

Simulates two Runs of the paper robot on the ellipse preset (the dynamic plant
and its energy meter, the ROC speed law, 12.8 m, just under one lap): the
paper's closed-form law (``pinv``, W = I) and the weighted QP with the energy
weighting (``qp``, ``energy``). Builds their two-run stroboscopic scene (10
ghosts each, at the same path points), exports the static HTML, renders it in
headless Chromium with the test suite's helper (``tests/helpers/browser.py``)
and checks the picture (``check_render``) before writing it. About 20 s; needs
Debian's ``chromium`` and the ``test`` extra (meshcat, pillow).

Run from the repository root after ``pip install -e ".[test]"``::

    .venv/bin/python tools/make_screenshot.py              # 3D view -> viz/screenshot.png
    .venv/bin/python tools/make_screenshot.py --camera top --out /tmp/top.png --html /tmp/top.html
"""

from __future__ import annotations

import argparse
import logging
import shutil
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path as FilePath

from mmqp.viz.page import write_html
from mmqp.viz.scene import CAMERA_NAMES, SceneOptions, build_scene

from mmqp.scenario import Scenario
from mmqp.sim import simulate

ROOT = FilePath(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))  # the Chromium helper lives beside the tests

from helpers.browser import BrowserError, capture, check_render, page_status  # noqa: E402

__all__ = ["DISTANCE", "GHOSTS", "main", "make_screenshot"]

logger = logging.getLogger("make_screenshot")

#: Progress of each Run [m]: just under one lap of the ellipse (12.84 m).
DISTANCE = 12.8

#: Ghosts per Run.
GHOSTS = 10

#: Where the picture goes by default.
DEFAULT_OUT = ROOT / "mmqp.viz" / "screenshot.png"


def make_screenshot(out: FilePath, *, camera: str = "3d", html: FilePath | None = None) -> FilePath:
    """Simulate, build, export, render and check the two-run scene; write ``out``.

    Raises:
        BrowserError: Chromium is missing or the page did not render.
    """
    law = Scenario(distance=DISTANCE)
    qp = law.replace(resolver="qp", weights="energy")
    runs = []
    for label, scenario in (("paper's law (pinv, W = I)", law), ("QP, energy W", qp)):
        logger.info("simulating %s", label)
        runs.append((label, simulate(scenario)))
    options = SceneOptions(strobe=GHOSTS, camera=camera)
    scene = build_scene(runs, options)
    with tempfile.TemporaryDirectory(prefix="mmqp-shot-") as tmp:
        page = write_html(scene, FilePath(tmp) / "scene.html")
        png = FilePath(tmp) / "screenshot.png"
        status = page_status(capture(page, png))
        colors = [entry.color for entry in scene.legend]
        check = check_render(png, colors)
        if not check.ok or status["errors"] or not status["webgl"]:
            raise BrowserError(
                f"the scene did not render: {'; '.join(check.problems)} {status['errors']}"
            )
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(png, out)
        if html is not None:
            shutil.copyfile(page, html)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Command line of the script; return the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=FilePath, default=DEFAULT_OUT, help="PNG to write")
    parser.add_argument("--camera", choices=CAMERA_NAMES, default="3d", help="camera preset")
    parser.add_argument("--html", type=FilePath, default=None, help="also keep the HTML here")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    out = make_screenshot(args.out, camera=args.camera, html=args.html)
    logger.info("wrote %s", out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
