"""The version is written once (mmqp/_version.py) and shown and recorded from there."""

from __future__ import annotations

import re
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
    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out.strip() == f"mmqp {__version__}"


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
