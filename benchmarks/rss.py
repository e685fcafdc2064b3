"""Peak resident memory (RSS) of long runs and of a huge path, each in a fresh process.

* ``runs``: the defaults (paper robot, ellipse, ROC law) on the kinematic plant
  over each of ``distances`` (1 km and 10 km by default), simulated and saved
  as a Run folder; the child process reports its own peak resident set size
  (``resource.getrusage``, ``ru_maxrss``). ``bytes_per_tick`` is the growth of
  the peak between the shortest and the longest run divided by their difference
  in ticks: flat memory reads close to 0 (it was about 2 KB before the log was
  chunked). Target: 10 km under :data:`TARGET_RUN_MB`.
* ``path``: a CSV file of :data:`PATH_POINTS` points (an ellipse of 1000 m by
  600 m), loaded and built into an :class:`mmqp.path.Path`. Target: under
  :data:`TARGET_PATH_MB`.

Each measure runs in its own interpreter, so imports and earlier sections do not
count twice; the figures include the interpreter and the imported libraries
(about 130 MB for a run with Pinocchio).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = [
    "PATH_POINTS",
    "TARGET_PATH_MB",
    "TARGET_RUN_MB",
    "md_rss",
    "measure_rss",
    "rss_rows",
    "rss_table",
]

#: The issue's targets [MB]: a 10 km kinematic run, and loading + building a 1e6-point path.
TARGET_RUN_MB = 400.0
TARGET_PATH_MB = 250.0

#: Distance of the run the run target applies to [m].
TARGET_RUN_DISTANCE = 10_000.0

#: Points of the path measure.
PATH_POINTS = 1_000_000

#: Bytes in one MB (as ``ru_maxrss`` is reported in KiB on Linux, bytes on macOS).
MB = 1e6

#: Seconds a child process may take.
CHILD_TIMEOUT = 3600

_PEAK = """
import resource, sys
def peak():
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss if sys.platform == "darwin" else rss * 1024
"""

_RUN = (
    _PEAK
    + """
import json, time
from mmqp.results.io import save_run
from mmqp.scenario import Scenario
from mmqp.sim import simulate
start = time.perf_counter()
run = simulate(Scenario(plant="kinematic", distance=float(sys.argv[1])))
save_run(run, sys.argv[2])
print(json.dumps({"ticks": run.ticks, "distance_m": run.summary.distance,
                  "peak_bytes": peak(), "wall_s": time.perf_counter() - start}))
"""
)

_PATH = (
    _PEAK
    + """
import json, time
import numpy as np
n = int(sys.argv[1])
t = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
points = np.column_stack([1000 * np.cos(t), 600 * np.sin(t), 0.8 + 0.1 * np.sin(7 * t)])
np.savetxt(sys.argv[2], points, delimiter=",", header="x,y,z", comments="", fmt="%.9f")
del t, points
from mmqp.path import Path
before = peak()
start = time.perf_counter()
path = Path.from_file(sys.argv[2])
print(json.dumps({"points": len(path), "peak_bytes": peak(), "writing_peak_bytes": before,
                  "wall_s": time.perf_counter() - start}))
"""
)


#: A small interpreter that runs its arguments as a command and passes on its exit code.
_HOP = "import subprocess, sys; sys.exit(subprocess.run(sys.argv[1:]).returncode)"


def _child(script: str, *args: str) -> dict[str, Any]:
    """Run ``script`` in a fresh interpreter; return the JSON it prints."""
    # through a small interpreter: Linux keeps a parent's peak in ru_maxrss across fork
    # and exec, so a direct child of a large bench process would report the bench's peak
    done = subprocess.run(
        [sys.executable, "-c", _HOP, sys.executable, "-c", script, *args],
        capture_output=True, text=True, check=False, timeout=CHILD_TIMEOUT,
    )  # fmt: skip
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or [f"exit code {done.returncode}"])[-1]
        raise RuntimeError(f"memory measure failed: {last}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def measure_rss(
    distances: Sequence[float], path_points: int | None = PATH_POINTS
) -> dict[str, Any]:
    """Measure the peak memory of kinematic runs over ``distances`` [m] and of a huge path.

    Args:
        distances: Run distances [m], at least two for ``bytes_per_tick``.
        path_points: Points of the path measure, or None to leave it out.

    Returns:
        ``runs`` (one entry per distance: ticks, peak_mb, wall_s), ``bytes_per_tick``,
        ``targets`` and, unless left out, ``path``.
    """
    report: dict[str, Any] = {"runs": []}
    with tempfile.TemporaryDirectory(prefix="mmqp-bench-rss-") as folder:
        for i, distance in enumerate(distances):
            r = _child(_RUN, str(distance), str(Path(folder) / f"run{i}"))
            report["runs"].append({**r, "peak_mb": r["peak_bytes"] / MB})
        if path_points:
            p = _child(_PATH, str(path_points), str(Path(folder) / "path.csv"))
            report["path"] = {**p, "peak_mb": p["peak_bytes"] / MB}
    runs = sorted(report["runs"], key=lambda r: r["ticks"])
    if len(runs) >= 2 and runs[-1]["ticks"] > runs[0]["ticks"]:
        grown = runs[-1]["peak_bytes"] - runs[0]["peak_bytes"]
        report["bytes_per_tick"] = grown / (runs[-1]["ticks"] - runs[0]["ticks"])
    targets = {}
    for r in report["runs"]:
        if r["distance_m"] >= TARGET_RUN_DISTANCE * (1 - 1e-6):
            targets["run_10km"] = _target(r["peak_mb"], TARGET_RUN_MB)
    if "path" in report and report["path"]["points"] >= PATH_POINTS:
        targets["path_1e6_points"] = _target(report["path"]["peak_mb"], TARGET_PATH_MB)
    report["targets"] = targets
    return report


def _target(value: float, limit: float) -> dict[str, Any]:
    return {"value": value, "target": f"< {limit:g} MB", "met": bool(value < limit)}


def rss_table(report: dict[str, Any]) -> list[str]:
    """The terminal table of the rss section (empty if it was not run)."""
    mem = report.get("rss")
    if not mem:
        return []
    lines = ["Peak resident set (RSS) of a fresh process (kinematic runs, saved)"]
    head = f"{'measure':<22} {'ticks/points':>12} {'peak MB':>9} {'wall s':>8}"
    lines += [head, "-" * len(head)]
    for r in mem["runs"]:
        lines.append(f"{'run ' + format(r['distance_m'], '.0f') + ' m':<22} {r['ticks']:>12} "
                     f"{r['peak_mb']:>9.1f} {r['wall_s']:>8.1f}")  # fmt: skip
    if "path" in mem:
        p = mem["path"]
        lines.append(f"{'path CSV, built':<22} {p['points']:>12} {p['peak_mb']:>9.1f} "
                     f"{p['wall_s']:>8.1f}")  # fmt: skip
    if "bytes_per_tick" in mem:
        lines.append(f"  growth with distance: {round(mem['bytes_per_tick']):d} bytes per tick")
    for name, t in mem["targets"].items():
        lines.append(f"  {name}: {t['value']:.0f} MB (target {t['target']}: "
                     f"{'met' if t['met'] else 'NOT met'})")  # fmt: skip
    return lines


def rss_rows(report: dict[str, Any]) -> list[dict[str, Any]]:
    """The rows of the rss section for ``bench.csv``."""
    mem = report.get("rss", {})
    rows = [{"section": "rss", "robot": "paper", "name": f"run_{r['distance_m']:.0f}m_peak",
             "value": r["peak_mb"], "unit": "MB"} for r in mem.get("runs", [])]  # fmt: skip
    if "path" in mem:
        rows.append({"section": "rss", "robot": "-", "name": "path_1e6_points_peak",
                     "value": mem["path"]["peak_mb"], "unit": "MB"})  # fmt: skip
    if "bytes_per_tick" in mem:
        rows.append({"section": "rss", "robot": "paper", "name": "bytes_per_tick",
                     "value": mem["bytes_per_tick"], "unit": "B/tick"})  # fmt: skip
    return rows


def md_rss(report: dict[str, Any]) -> list[str]:
    """The rss section as a Markdown table."""
    mem = report.get("rss")
    if not mem:
        return []
    lines = ["", "| measure | ticks / points | peak RSS | wall |", "|---|---|---|---|"]
    for r in mem["runs"]:
        lines.append(f"| kinematic run, {r['distance_m'] / 1000:.3g} km, saved | {r['ticks']} | "
                     f"{r['peak_mb']:.0f} MB | {r['wall_s']:.0f} s |")  # fmt: skip
    if "path" in mem:
        p = mem["path"]
        lines.append(f"| path CSV loaded and built | {p['points']} | {p['peak_mb']:.0f} MB | "
                     f"{p['wall_s']:.0f} s |")  # fmt: skip
    if "bytes_per_tick" in mem:
        lines.append(f"\nGrowth with distance: {round(mem['bytes_per_tick']):d} bytes per tick.")
    return lines
