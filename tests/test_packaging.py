"""The package as users install it: build, check, install without extras, run the main job.

``python -m build`` makes the sdist and, from it, the wheel (of a copy of the
checkout, so the tree is left as it was); ``twine check`` reads both. The wheel
goes into a fresh virtual environment with its declared dependencies and no
extras (pip uses the machine's index and cache), and ``mmqp compare --quick`` and
``mmqp run`` run there from an empty folder; ``mmqp view`` and ``--scheduler``
stop at once with the extra they need. About 2 minutes alone on 2 cores (half of
it the install).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest

from mmqp._version import __version__

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]

#: Not copied into the build's source tree: local state of a checkout.
LOCAL_STATE = (
    ".git", ".venv", "build", "dist", "*.egg-info", "__pycache__", ".pytest_cache",
    ".ruff_cache", ".hypothesis", "runs", "sweeps", "out",
)  # fmt: skip

#: Data files the wheel must hold.
WHEEL_DATA = (
    "mmqp/py.typed",
    "mmqp/urdf/paper_robot.urdf",
    "mmqp/urdf/actuators.toml",
    "mmqp/urdf/tiago_actuators.toml",
)

#: Parts of a wheel member's path that mean test or development tooling.
DEV_PARTS = re.compile(r"(^|/)(tests?|tools|helpers|conftest\.py)(/|$)")
DEV_FILES = ("browser.py", "make_screenshot.py", "build_paper_robot.py", "check_layout.py",
             "record_golden.py")  # fmt: skip

#: Imports an install without extras must not have (one per extra).
EXTRAS_MODULES = (
    "meshcat", "distributed", "pink", "proxsuite", "quadprog", "piqp", "clarabel", "casadi",
)  # fmt: skip

#: Time limits [s].
BUILD_TIMEOUT = 300
INSTALL_TIMEOUT = 420
RUN_TIMEOUT = 300


def _run(args, *, timeout, cwd=None, env=None) -> subprocess.CompletedProcess:
    proc = subprocess.run(
        [str(a) for a in args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )
    assert proc.returncode == 0, f"{args} exited {proc.returncode}:\n{proc.stdout}\n{proc.stderr}"
    return proc


@pytest.fixture(scope="module")
def dists(tmp_path_factory) -> dict[str, Path]:
    """The sdist and the wheel built from a copy of the checkout."""
    tmp = tmp_path_factory.mktemp("packaging")
    source = tmp / "source"
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(*LOCAL_STATE))
    out = tmp / "dist"
    _run([sys.executable, "-m", "build", "--outdir", out, source], timeout=BUILD_TIMEOUT)
    found = {"wheel": list(out.glob("mmqp-*.whl")), "sdist": list(out.glob("mmqp-*.tar.gz"))}
    assert all(len(files) == 1 for files in found.values()), found
    return {kind: files[0] for kind, files in found.items()}


@pytest.fixture(scope="module")
def plain_env(tmp_path_factory, dists) -> Path:
    """A fresh virtual environment holding the wheel with its core dependencies only."""
    venv = tmp_path_factory.mktemp("plain-venv")
    _run([sys.executable, "-m", "venv", venv], timeout=INSTALL_TIMEOUT)
    bindir = venv / "bin"
    _run([bindir / "python", "-m", "pip", "install", dists["wheel"]], timeout=INSTALL_TIMEOUT)
    return bindir


def _clean_env() -> dict[str, str]:
    """The environment without anything that would put the checkout on the path."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env.pop("VIRTUAL_ENV", None)
    return env


def test_twine_accepts_both(dists):
    _run([sys.executable, "-m", "twine", "check", "--strict", *dists.values()], timeout=120)


def test_the_wheel_holds_the_library_and_its_data_only(dists):
    with zipfile.ZipFile(dists["wheel"]) as wheel:
        names = wheel.namelist()
        metadata = wheel.read(f"mmqp-{__version__}.dist-info/METADATA").decode()
    for data in WHEEL_DATA:
        assert data in names, data
    assert f"mmqp-{__version__}.dist-info/licenses/LICENSE" in names
    top = {name.split("/")[0] for name in names}
    assert top == {"mmqp", f"mmqp-{__version__}.dist-info"}, top  # viz/ is mmqp.viz
    for package in ("viz", "benchmarks", "urdf", "speed/energy", "results", "plant", "plan"):
        assert f"mmqp/{package}/__init__.py" in names, package
    dev = [n for n in names if DEV_PARTS.search(n) or n.rsplit("/", 1)[-1] in DEV_FILES]
    assert not dev, dev
    assert not [n for n in names if n.endswith((".png", ".md", ".csv", ".json", ".pyc"))]
    assert re.search(rf"^Version: {re.escape(__version__)}$", metadata, re.MULTILINE)
    assert re.search(r"^License-Expression: BSD-3-Clause$", metadata, re.MULTILINE)
    assert re.search(r"^Requires-Dist: matplotlib>=[\d.]+$", metadata, re.MULTILINE)


def test_the_sdist_holds_the_source(dists):
    with tarfile.open(dists["sdist"]) as sdist:
        names = {name.split("/", 1)[1] for name in sdist.getnames() if "/" in name}
    for path in (
        "pyproject.toml", "LICENSE", "CITATION.cff", "README.md", "mmqp/_version.py",
        "mmqp/py.typed", "urdf/paper_robot.urdf", "urdf/actuators.toml",
        "tests/conftest.py", "tests/helpers/browser.py", "tools/build_paper_robot.py",
        "docs/install.md",
    ):  # fmt: skip
        assert path in names, path
    assert not [n for n in names if "__pycache__" in n or n.endswith(".pyc")]


def test_the_plain_install_runs_the_main_job(plain_env, tmp_path):
    env = _clean_env()
    python = plain_env / "python"
    check = "import importlib.util as u, sys; print([m for m in sys.argv[1:] if u.find_spec(m)])"
    extras = _run([python, "-c", check, *EXTRAS_MODULES], timeout=60, cwd=tmp_path, env=env)
    assert extras.stdout.strip() == "[]", f"an extra got installed: {extras.stdout}"
    mmqp = plain_env / "mmqp"
    shown = _run([mmqp, "--version"], timeout=60, cwd=tmp_path, env=env).stdout
    assert shown.strip() == f"mmqp {__version__}"

    _run([mmqp, "compare", "--quick", "--no-progress", "--out", "cmp"], timeout=RUN_TIMEOUT,
         cwd=tmp_path, env=env)  # fmt: skip
    for name in ("compare.csv", "compare.json", "compare.txt", "report.html"):
        assert (tmp_path / "cmp" / name).stat().st_size > 0, name
    assert list((tmp_path / "cmp" / "plots").glob("*.png"))
    assert "data:image/png;base64," in (tmp_path / "cmp" / "report.html").read_text()

    _run([mmqp, "run", "--plant", "kinematic", "--distance", "2", "--out", "run"],
         timeout=RUN_TIMEOUT, cwd=tmp_path, env=env)  # fmt: skip
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["summary"]["distance"] >= 2.0 - 1e-9
    assert summary["meta"]["versions"]["mmqp"] == __version__
    located = _run([python, "-c", "import mmqp; print(mmqp.__file__)"], timeout=60,
                   cwd=tmp_path, env=env).stdout  # fmt: skip
    assert Path(located.strip()).is_relative_to(plain_env.parent), located


def test_the_plain_install_names_the_extra_a_command_lacks(plain_env, tmp_path):
    env, mmqp = _clean_env(), plain_env / "mmqp"
    spec = ROOT / "examples" / "sweep_gains.toml"
    cases = [
        (["view", "nowhere", "--html", "v.html"], "mmqp[viz]"),
        (["sweep", spec, "--scheduler", "tcp://127.0.0.1:9", "--out", "sw"], '"mmqp[sweep]"'),
        (["compare", "--quick", "--scheduler", "tcp://127.0.0.1:9", "--out", "c"], '"mmqp[sweep]"'),
    ]
    for args, extra in cases:
        proc = subprocess.run([mmqp, *args], cwd=tmp_path, env=env, capture_output=True,
                              text=True, timeout=RUN_TIMEOUT, check=False)  # fmt: skip
        assert proc.returncode == 2, (args, proc.stdout, proc.stderr)
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and extra in lines[0], (args, proc.stderr)
    assert not list(tmp_path.iterdir()), "a command did some work before it stopped"
