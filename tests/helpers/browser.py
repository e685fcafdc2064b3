"""Headless Chromium: render a viewer page to PNG, read its DOM, check it was drawn.

A test helper, not part of the installed packages: the browser tests
(``tests/test_viz_browser.py``, which import it as ``helpers.browser``) and
``tools/make_screenshot.py`` use it.

Chromium runs with :data:`CHROMIUM_FLAGS` (headless, no sandbox, no GPU, no
background network traffic), a fresh ``--user-data-dir`` each time (removed
with retries: Chromium's helpers may still write to it as it exits), in a
process group of its own that is killed whole when it exits or times out, a
virtual window of
:data:`WINDOW` pixels and ``--virtual-time-budget`` so the page's scripts and
WebGL have drawn before the capture. WebGL runs on SwiftShader, Chromium's
CPU renderer (``--enable-unsafe-swiftshader``: the page is our own file).

:func:`check_render` decides whether a screenshot shows a drawn 3D scene: over
the frame outside the legend (:data:`LEGEND_BOX`) and meshcat's control bar,
the pixel standard deviation must exceed ``min_std`` and each given colour must
cover at least ``min_fraction`` of the pixels, where a pixel "is" a colour when
its hue is within ``hue_tolerance`` degrees of the colour's hue and it is
saturated and bright enough (shading and translucency change lightness and
saturation, not hue).
"""

from __future__ import annotations

import colorsys
import contextlib
import ctypes
import json
import logging
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path as FilePath

import numpy as np

from mmqp.errors import MmqpError

__all__ = [
    "CHROMIUM_FLAGS",
    "LEGEND_BOX",
    "WINDOW",
    "BrowserError",
    "RenderCheck",
    "capture",
    "check_render",
    "find_chromium",
    "page_status",
]

logger = logging.getLogger(__name__)

#: Where Debian's ``chromium`` package installs the browser.
CHROMIUM_PATH = "/usr/bin/chromium"

#: Flags of every Chromium run (plus a fresh ``--user-data-dir``).
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-quic",
    "--no-first-run",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",
    "--hide-scrollbars",
    "--mute-audio",
)

#: Virtual window size (width, height) [px].
WINDOW = (1280, 800)

#: Virtual time the page gets before the capture [ms].
VIRTUAL_TIME_BUDGET_MS = 4000

#: Wall-clock limit of one Chromium run on an idle machine [s] (stretched by load).
CHROMIUM_TIMEOUT = 120.0

#: Most the load stretches :data:`CHROMIUM_TIMEOUT` (load average per core).
MAX_LOAD_STRETCH = 5.0

#: Linux's prctl option that signals a child when its parent dies.
PR_SET_PDEATHSIG = 1

#: Chromium runs tried before a time-out fails the capture.
CHROMIUM_TRIES = 2

#: Tries at removing a profile folder that Chromium's helpers still write to.
PROFILE_REMOVAL_TRIES = 10

#: Screen area (left, top, right, bottom) [px] left out of :func:`check_render`:
#: the legend overlay (top left) is HTML, not the 3D canvas.
LEGEND_BOX = (0, 0, 500, 240)

#: Height of meshcat's "Open Controls" bar along the top edge [px].
CONTROL_BAR = 24

#: Defaults of :func:`check_render`.
MIN_STD = 4.0
MIN_FRACTION = 2e-4
HUE_TOLERANCE = 15.0
MIN_SATURATION = 0.25
MIN_VALUE = 0.15

_STATUS = re.compile(r'<pre id="mmqp-status">(.*?)</pre>', re.DOTALL)


class BrowserError(MmqpError):
    """Chromium is missing, failed, or the page did not report its status."""


def find_chromium() -> str | None:
    """Return the path of a Chromium executable, or None if there is none."""
    if os.access(CHROMIUM_PATH, os.X_OK):
        return CHROMIUM_PATH
    for name in ("chromium", "chromium-browser"):
        found = shutil.which(name)
        if found:
            return found
    return None


def _timeout() -> float:
    """Wall-clock limit of one Chromium run [s]: :data:`CHROMIUM_TIMEOUT`, stretched by load.

    SwiftShader draws on the CPU, so a page that takes 10 s on an idle machine
    takes several times that when every core runs a test worker; the limit grows
    with the load average per core (and never shrinks below the idle limit).
    """
    try:
        per_core = os.getloadavg()[0] / max(os.cpu_count() or 1, 1)
    except OSError:
        per_core = 1.0
    return CHROMIUM_TIMEOUT * min(max(per_core, 1.0), MAX_LOAD_STRETCH)


def _remove_profile(folder: str) -> None:
    """Remove a Chromium profile folder, retrying while late writers finish."""
    for attempt in range(PROFILE_REMOVAL_TRIES):
        shutil.rmtree(folder, ignore_errors=True)
        if not os.path.exists(folder):
            return
        time.sleep(0.2 * (attempt + 1))
    logger.warning("could not remove Chromium's profile folder %s", folder)


def _die_with_parent() -> None:
    """In the child: ask Linux to kill this process when the test process dies."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)


def _run_once(args: list[str], timeout: float) -> subprocess.CompletedProcess[str] | None:
    """Run Chromium in its own process group; kill the whole group on a time-out (None).

    Chromium also dies with the test process (``PR_SET_PDEATHSIG``): a test run that
    is killed leaves no browser behind.
    """
    with subprocess.Popen(
        args,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None,
    ) as proc:
        try:
            out, err = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            return None
        finally:  # Chromium's helpers outlive it now and then: none may keep writing
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
    return subprocess.CompletedProcess(args, proc.returncode, out, err)


def _run(url: str, extra: Sequence[str], chromium: str | None, budget_ms: int) -> str:
    exe = chromium or find_chromium()
    if exe is None:
        raise BrowserError(
            f"Chromium is not installed ({CHROMIUM_PATH} is missing); on Debian: "
            "apt-get update && apt-get install -y chromium"
        )
    for attempt in range(1, CHROMIUM_TRIES + 1):
        profile = tempfile.mkdtemp(prefix="mmqp-chromium-")
        args = [
            exe,
            *CHROMIUM_FLAGS,
            f"--user-data-dir={profile}",
            f"--window-size={WINDOW[0]},{WINDOW[1]}",
            f"--virtual-time-budget={int(budget_ms)}",
            *extra,
            url,
        ]
        timeout = _timeout()
        try:
            proc = _run_once(args, timeout)
        finally:
            _remove_profile(profile)
        if proc is not None:
            break
        logger.warning("Chromium did not finish within %.0f s (try %d)", timeout, attempt)
    else:
        raise BrowserError(
            f"Chromium did not finish within {timeout:.0f} s, {CHROMIUM_TRIES} times"
        )
    if proc.returncode != 0:
        tail = "\n".join(proc.stderr.strip().splitlines()[-5:])
        raise BrowserError(f"Chromium exited with code {proc.returncode}: {tail}")
    return proc.stdout


def _url(page: str | os.PathLike[str]) -> str:
    text = os.fspath(page)
    if re.match(r"^[a-z]+://", text):
        return text
    return FilePath(text).resolve().as_uri()


def capture(
    page: str | os.PathLike[str],
    png: str | os.PathLike[str],
    *,
    chromium: str | None = None,
    budget_ms: int = VIRTUAL_TIME_BUDGET_MS,
) -> str:
    """Render ``page`` (a file or a URL) in headless Chromium: save a PNG, return the DOM.

    One Chromium run takes the screenshot and serialises the DOM after the
    page's scripts ran (``--screenshot`` with ``--dump-dom``).

    Raises:
        BrowserError: Chromium is missing, failed, or wrote no picture.
    """
    png = FilePath(png).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    if png.exists():
        png.unlink()
    dom = _run(_url(page), [f"--screenshot={png}", "--dump-dom"], chromium, budget_ms)
    if not png.is_file() or png.stat().st_size == 0:
        raise BrowserError(f"Chromium wrote no screenshot to {str(png)!r}")
    return dom


def page_status(dom: str) -> dict:
    """Return the JSON of the page's ``mmqp-status`` element (see ``viz.page``).

    Raises:
        BrowserError: The DOM holds no status, or it is not JSON (the page's
            script did not run).
    """
    match = _STATUS.search(dom)
    if not match or not match.group(1).strip():
        raise BrowserError("the page holds no mmqp status: its script did not run")
    text = match.group(1).replace("&quot;", '"').replace("&lt;", "<").replace("&gt;", ">")
    try:
        return json.loads(text.replace("&amp;", "&"))
    except json.JSONDecodeError as exc:
        raise BrowserError(f"the page's mmqp status is not JSON: {exc}") from exc


@dataclass(frozen=True)
class RenderCheck:
    """What :func:`check_render` found in a screenshot.

    Attributes:
        std: Standard deviation of the pixel values outside the legend [0-255].
        fractions: Per colour asked for, the fraction of pixels of that colour.
        problems: Why the screenshot fails the check (empty if it passes).
    """

    std: float
    fractions: dict[str, float]
    problems: tuple[str, ...]

    @property
    def ok(self) -> bool:
        """Whether the screenshot shows a drawn scene with every colour asked for."""
        return not self.problems


def _hsv(pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return hue [deg], saturation and value of (N, 3) RGB pixels in [0, 1]."""
    high, low = pixels.max(axis=1), pixels.min(axis=1)
    spread = high - low
    sat = np.where(high > 0, spread / np.maximum(high, 1e-12), 0.0)
    r, g, b = pixels.T
    hue = np.zeros_like(high)
    colored = spread > 1e-12
    is_r = colored & (high == r)
    is_g = colored & (high == g) & ~is_r
    is_b = colored & ~is_r & ~is_g
    safe = np.maximum(spread, 1e-12)
    hue[is_r] = ((g - b)[is_r] / safe[is_r]) % 6.0
    hue[is_g] = (b - r)[is_g] / safe[is_g] + 2.0
    hue[is_b] = (r - g)[is_b] / safe[is_b] + 4.0
    return hue * 60.0, sat, high


def check_render(
    png: str | os.PathLike[str],
    colors: Sequence[str] = (),
    *,
    min_std: float = MIN_STD,
    min_fraction: float = MIN_FRACTION,
    hue_tolerance: float = HUE_TOLERANCE,
) -> RenderCheck:
    """Check that a screenshot shows a drawn scene holding each of ``colors``.

    Args:
        png: The screenshot.
        colors: Colours (``#rrggbb``) that must be present.
        min_std: Least pixel standard deviation outside the legend [0-255].
        min_fraction: Least fraction of pixels of each colour.
        hue_tolerance: Largest hue difference of a pixel of a colour [deg].
    """
    from PIL import Image

    with Image.open(png) as img:
        rgb = np.asarray(img.convert("RGB"), dtype=float) / 255.0
    mask = np.ones(rgb.shape[:2], dtype=bool)
    left, top, right, bottom = LEGEND_BOX
    mask[top:bottom, left:right] = False
    mask[:CONTROL_BAR, :] = False
    pixels = rgb[mask]
    std = float(pixels.std() * 255.0)
    problems = []
    if std <= min_std:
        problems.append(f"blank canvas: pixel std {std:.2f} ≤ {min_std}")
    hue, sat, val = _hsv(pixels)
    fractions = {}
    for color in colors:
        text = color.lstrip("#")
        target = colorsys.rgb_to_hsv(*(int(text[i : i + 2], 16) / 255.0 for i in (0, 2, 4)))
        distance = np.abs((hue - target[0] * 360.0 + 180.0) % 360.0 - 180.0)
        match = (distance <= hue_tolerance) & (sat >= MIN_SATURATION) & (val >= MIN_VALUE)
        fractions[color] = float(match.mean())
        if fractions[color] < min_fraction:
            problems.append(
                f"colour {color} covers {fractions[color]:.2e} of the picture (< {min_fraction})"
            )
    return RenderCheck(std=std, fractions=fractions, problems=tuple(problems))
