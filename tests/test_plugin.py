"""An out-of-tree plugin: kinds from another package work everywhere with no edit to mmqp.

The plugin's files are taken from docs/extending.md as they are shown there; the
test lays them out as an installed package (its code and a ``.dist-info`` with
the entry points, on PYTHONPATH, which is what ``pip install`` leaves behind)
and runs the commands the page promises.
"""

from __future__ import annotations

import csv
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from mmqp.resolve import RESOLVERS

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "extending.md"
MMQP = str(Path(sys.executable).with_name("mmqp"))

pytestmark = pytest.mark.slow


def _blocks() -> dict[str, str]:
    """Return the page's code blocks that start with ``# <file name>``, by file name."""
    files = {}
    for body in re.findall(r"```(?:python|toml)\n(.*?)```", PAGE.read_text(), re.S):
        first, _, rest = body.partition("\n")
        if first.startswith("# ") and first[2:].endswith((".py", ".toml")):
            files[first[2:].strip()] = rest
    return files


@pytest.fixture(scope="module")
def plugin(tmp_path_factory):
    """Lay the plugin out as an installed distribution; return the environment to run in."""
    site = tmp_path_factory.mktemp("site")
    blocks = _blocks()
    project = tomllib.loads(blocks.pop("pyproject.toml"))["project"]
    for name, text in blocks.items():
        file = site / name
        file.parent.mkdir(parents=True, exist_ok=True)
        file.write_text(text)
    (site / "mmqp_demo_plugin" / "__init__.py").write_text('"""mmqp demo plugin."""\n')
    dist = site / f"{project['name'].replace('-', '_')}-{project['version']}.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text(
        f"Metadata-Version: 2.1\nName: {project['name']}\nVersion: {project['version']}\n"
    )
    lines = []
    for group, points in project["entry-points"].items():
        lines.append(f"[{group}]")
        lines += [f"{name} = {target}" for name, target in points.items()]
    (dist / "entry_points.txt").write_text("\n".join(lines) + "\n")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(site), env.get("PYTHONPATH", "")])
    return env


def _mmqp(env, *args, cwd=None):
    return subprocess.run(
        [MMQP, *args], env=env, cwd=cwd, capture_output=True, text=True, timeout=600
    )


def test_the_page_shows_one_file_per_kind():
    assert set(_blocks()) == {
        "mmqp_demo_plugin/damped.py",
        "mmqp_demo_plugin/cruise.py",
        "mmqp_demo_plugin/midrange.py",
        "mmqp_demo_plugin/tiago_arm.py",
        "pyproject.toml",
    }


def test_compare_runs_the_plugin_resolver_and_speed_law(plugin, tmp_path):
    out = tmp_path / "compare"
    done = _mmqp(
        plugin, "compare", "--resolvers", "damped,pinv", "--speed-laws", "cruise,roc",
        "--quick", "--no-progress", "--workers", "2", "--out", str(out),
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    rows = list(csv.DictReader((out / "compare.csv").open()))
    cells = {(r["resolver"], r["speed_law"]) for r in rows}
    assert ("damped", "cruise") in cells and ("pinv", "roc") in cells
    cells_json = json.loads((out / "compare.json").read_text())["cells"]
    assert any("damped" in json.dumps(c) and "cruise" in json.dumps(c) for c in cells_json)
    html = (out / "report.html").read_text()
    assert "damped" in html and "cruise" in html
    damped = [r for r in rows if r["resolver"] == "damped"]
    assert all(r["status"] == "completed" for r in damped)


def test_run_help_toml_and_listing_see_every_kind(plugin, tmp_path):
    help_text = _mmqp(plugin, "run", "--help").stdout
    for name in ("damped", "cruise", "midrange"):
        assert name in help_text
    robots = _mmqp(plugin, "robots")
    assert robots.returncode == 0, robots.stderr
    assert "tiago-arm" in robots.stdout
    done = _mmqp(
        plugin, "run", "--robot", "tiago-arm", "--secondary", "midrange", "--path", "circle",
        "--plant", "kinematic", "--distance", "1", "--no-progress", "--out", str(tmp_path / "r"),
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["scenario"]["robot"] == "tiago-arm"
    assert summary["meta"]["n"] == 9  # u, ω and the seven arm joints
    toml = tmp_path / "plugin.toml"
    toml.write_text(
        '[resolver]\nkind = "damped"\n[speed]\nlaw = "cruise"\n[plant]\nkind = "kinematic"\n'
        "[run]\ndistance = 1.0\n"
    )
    done = _mmqp(
        plugin, "run", "--config", str(toml), "--no-progress", "--out", str(tmp_path / "t")
    )
    assert done.returncode == 0, done.stderr
    scenario = json.loads((tmp_path / "t" / "summary.json").read_text())["scenario"]
    assert (scenario["resolver"], scenario["speed_law"]) == ("damped", "cruise")


def test_without_the_plugin_the_names_are_refused_in_one_line(tmp_path):
    done = _mmqp(dict(os.environ), "run", "--resolver", "damped", "--plant", "kinematic")
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        "mmqp run: error: resolver = 'damped' is not accepted; accepted: one of "
        + ", ".join(e.name for e in RESOLVERS.entries() if e.origin == "mmqp")
    ]
