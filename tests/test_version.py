"""The version is written once (mmqp/_version.py) and shown and recorded from there."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

import pytest

import mmqp
from mmqp._version import __version__
from mmqp.cli import main
from mmqp.experiments.sweep import versions as sweep_versions
from mmqp.files.provenance import package_versions
from mmqp.results.io import load_run, save_run
from mmqp.scenario import Scenario
from mmqp.sim import simulate

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]

#: A release version as PEP 440 writes it (no local or dev parts in a release).
RELEASE = re.compile(r"^\d+\.\d+\.\d+((a|b|rc)\d+)?(\.post\d+)?$")


def test_the_version_is_a_release_version():
    assert RELEASE.match(__version__), __version__


def test_pyproject_reads_the_version_from_the_single_source():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert "version" not in project["project"]
    assert "version" in project["project"]["dynamic"]
    dynamic = project["tool"]["setuptools"]["dynamic"]["version"]
    assert dynamic == {"attr": "mmqp._version.__version__"}


def test_the_installed_metadata_is_the_single_source():
    # An editable install keeps the metadata of the day it was installed: after a
    # version bump, `pip install -e ".[test]"` again.
    assert version("mmqp") == __version__


def test_no_other_file_of_the_package_writes_a_version():
    assigns = re.compile(r"^__version__\s*=", re.MULTILINE)
    found = [
        path.relative_to(ROOT).as_posix()
        for folder in ("mmqp", "viz", "benchmarks", "urdf")
        for path in (ROOT / folder).rglob("*.py")
        if assigns.search(path.read_text(encoding="utf-8"))
    ]
    assert found == ["mmqp/_version.py"]


def test_the_package_attribute_is_the_single_source():
    assert mmqp.__version__ == __version__


def test_mmqp_version_shows_it(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"mmqp {__version__}"


def test_verbose_version_names_what_ran_the_numerics(capsys):
    assert main(["--version", "--verbose"]) == 0
    out = capsys.readouterr().out
    first, record = out.split("\n", 1)
    assert first == f"mmqp {__version__}"
    record = json.loads(record)
    assert record["versions"]["mmqp"] == __version__
    assert record["machine"]["cpu_model"]
    blas = [lib for lib in record["numerics"]["blas"] if lib["internal_api"] == "openblas"]
    assert blas and all(lib["architecture"] and lib["num_threads"] >= 1 for lib in blas)


def test_a_run_under_another_kernel_records_it(tmp_path):
    """What a user comparing two machines needs: the kernel, in the Run's header."""
    code = (
        "import json, mmqp; run = mmqp.simulate(mmqp.Scenario(distance=0.1, plant='kinematic'));"
        " print(json.dumps(run.meta['numerics']))"
    )
    env = {**os.environ, "OPENBLAS_CORETYPE": "Prescott", "OPENBLAS_NUM_THREADS": "1",
           "MMQP_CACHE_DIR": str(tmp_path)}  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout  # fmt: skip
    numerics = json.loads(out.strip().splitlines()[-1])
    assert numerics["environment"]["OPENBLAS_CORETYPE"] == "Prescott"
    kernels = {lib["architecture"] for lib in numerics["blas"] if lib["internal_api"] == "openblas"}
    assert kernels and kernels <= {"Prescott", "Katmai"}  # OpenBLAS names its SSE3 kernel Katmai


@pytest.mark.slow
def test_every_run_records_it(tmp_path):
    run = simulate(Scenario(distance=0.3, plant="kinematic"))
    assert run.meta["versions"]["mmqp"] == __version__
    assert load_run(save_run(run, tmp_path / "run")).meta["versions"]["mmqp"] == __version__


def test_sweeps_and_benchmarks_record_it():
    from mmqp.benchmarks.common import package_versions as bench_versions

    assert package_versions(["mmqp"]) == {"mmqp": __version__}
    assert sweep_versions()["mmqp"] == __version__
    assert bench_versions()["mmqp"] == __version__
