"""A huge path: its peak memory, its CSV reader, and smoothing left off above a point count."""

import json
import logging
import subprocess
import sys

import numpy as np
import pytest

from mmqp.path.path import MAX_SMOOTHED_POINTS, Path
from mmqp.path.pointset import read_points

#: Issue 14's target for loading and building a 1e6-point path CSV [MB].
TARGET_MB = 250.0

_CHILD = """
import json, resource, sys
def peak_mb():
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return (rss if sys.platform == "darwin" else rss * 1024) / 1e6
from mmqp.path import Path
path = Path.from_file(sys.argv[1])
built = peak_mb()
smp = path.nearest_sample(path.points[123456] + 0.01, 0.0, ahead=5000.0, behind=0.0)
print(json.dumps({"points": len(path), "peak_mb": built, "queried_mb": peak_mb(),
                  "s": smp.s, "s_node": path.s[123456]}))
"""


@pytest.mark.slow
def test_a_million_point_csv_path_is_built_in_under_250_mb(tmp_path):
    """Fresh interpreter: load and build a 1e6-point CSV path; its peak RSS (ru_maxrss).

    As ``mmqp bench --sections rss`` measures it: loaded and built. The first query
    then loads the compiled kernels (numba's runtime, about 60 MB whatever the path).
    """
    file = tmp_path / "huge.csv"
    t = np.linspace(0.0, 2 * np.pi, 1_000_000, endpoint=False)
    points = np.column_stack([1000 * np.cos(t), 600 * np.sin(t), 0.8 + 0.1 * np.sin(7 * t)])
    np.savetxt(file, points, delimiter=",", header="x,y,z", comments="", fmt="%.9f")
    # through a small interpreter: Linux keeps a parent's peak in ru_maxrss across
    # fork and exec, so a child of this (large) test process would report its peak
    hop = "import subprocess, sys; sys.exit(subprocess.run(sys.argv[1:]).returncode)"
    done = subprocess.run(
        [sys.executable, "-c", hop, sys.executable, "-c", _CHILD, str(file)],
        capture_output=True, text=True, check=True, timeout=600,
    )  # fmt: skip
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report["points"] == 1_000_000
    assert report["s"] == pytest.approx(report["s_node"], abs=0.02)  # the search works on it
    assert report["peak_mb"] < TARGET_MB, f"peak {report['peak_mb']:.0f} MB"


def _ellipse(n):
    t = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    return np.column_stack([2.0 * np.cos(t), np.sin(t), 0.6 + 0.05 * np.sin(3 * t)])


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("x,y,z\n1,2,3\n4,5,6\n", [[1, 2, 3], [4, 5, 6]]),
        ("\n x, y ,z\r\n 1.5 , 2,3\r\n\n4,5 ,6e-3\n", [[1.5, 2, 3], [4, 5, 6e-3]]),
        ("1 2 3\n4\t5 6\n", [[1, 2, 3], [4, 5, 6]]),
        ("1,2,3\n4 5 6\n", [[1, 2, 3], [4, 5, 6]]),  # mixed delimiters: the line parser
        ("# made by hand\n1,2,3\n# more\n4,5,6\n", [[1, 2, 3], [4, 5, 6]]),  # comments too
        ("1_0,2,3\n", [[10, 2, 3]]),
    ],
)
def test_csv_layouts_read_the_same_numbers(tmp_path, text, expected):
    file = tmp_path / "p.csv"
    file.write_text(text, encoding="utf-8")
    np.testing.assert_array_equal(read_points(file), np.array(expected, dtype=float))


def test_numpy_reader_and_line_parser_agree_on_every_digit(tmp_path):
    pts = np.random.default_rng(4).normal(scale=300.0, size=(2000, 3))
    plain, commented = tmp_path / "plain.csv", tmp_path / "commented.csv"
    np.savetxt(plain, pts, delimiter=",", header="x,y,z", comments="", fmt="%.17g")
    commented.write_text("# a comment sends it to the line parser\n" + plain.read_text())
    np.testing.assert_array_equal(read_points(plain), pts)
    np.testing.assert_array_equal(read_points(commented), pts)


def test_points_above_the_smoothing_limit_are_used_as_given(caplog):
    pts = _ellipse(MAX_SMOOTHED_POINTS + 1)
    with caplog.at_level(logging.WARNING, logger="mmqp.path"):
        big = Path.from_points(pts, noise=None)
    assert big.smoothing is None
    assert "used as given" in caplog.text
    np.testing.assert_array_equal(big.points, pts)
    small = Path.from_points(_ellipse(2000), noise=None)
    assert small.smoothing is not None  # below the limit the fit still runs
