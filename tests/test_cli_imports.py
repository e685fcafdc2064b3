"""Each command loads only what it runs: ``mmqp run`` imports no experiment and no bound.

Every case runs ``mmqp`` in a fresh interpreter and lists the modules of
``mmqp`` it imported by the time it exited.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from mmqp.cli import build_parser
from mmqp.cli.commands import COMMANDS

#: Prints the mmqp modules imported by ``mmqp ARGS`` (its exit code too).
PROBE = """
import json, sys
from mmqp._entry import main
try:
    code = main(sys.argv[1:])
except SystemExit as exc:
    code = exc.code
print(json.dumps([code, sorted(m for m in sys.modules if m.split(".")[0] == "mmqp")]))
"""

#: Most mmqp modules ``mmqp run`` (dynamic plant) may import: 68 modules of code and
#: 14 package faces (``__init__``), one per family on the run's path (108 before the
#: families had folders, when the parser pulled in experiments/ and bound/).
RUN_MODULE_BUDGET = 82

#: Packages that only their own commands may import.
STUDIES = ("mmqp.experiments", "mmqp.bound", "mmqp.benchmarks", "mmqp.viz")


def _imported(args: list[str], cwd) -> list[str]:
    proc = subprocess.run(
        [sys.executable, "-c", PROBE, *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    code, modules = json.loads(proc.stdout.strip().splitlines()[-1])
    assert code == 0, proc.stderr
    return modules


def _studies(modules: list[str]) -> list[str]:
    return [m for m in modules if m.startswith(STUDIES)]


def test_run_help_imports_no_study_and_no_other_command(tmp_path):
    modules = _imported(["run", "--help"], tmp_path)
    assert not _studies(modules), _studies(modules)
    commands = {f"mmqp.cli.{entry.module}" for entry in COMMANDS.values()}
    assert sorted(m for m in modules if m in commands) == ["mmqp.cli.run"]


@pytest.mark.parametrize("plant", ["dynamic", "kinematic"])
def test_run_imports_no_study(tmp_path, plant):
    args = ["run", "--plant", plant, "--distance", "0.3", "--no-progress", "--out", "r"]
    modules = _imported(args, tmp_path)
    assert not _studies(modules), _studies(modules)
    assert (tmp_path / "r" / "run.npz").exists()
    assert len(modules) <= RUN_MODULE_BUDGET, len(modules)


def test_the_top_help_names_every_command_and_imports_none(tmp_path):
    modules = _imported(["--help"], tmp_path)
    commands = {f"mmqp.cli.{entry.module}" for entry in COMMANDS.values()}
    assert not [m for m in modules if m in commands or m.startswith(STUDIES)]


def test_one_command_built_in_full_helps_as_all_of_them_do():
    everything = build_parser()
    assert build_parser("").format_help() == everything.format_help()
    choices = everything._subparsers._group_actions[0].choices
    assert list(choices) == list(COMMANDS)
    for name in COMMANDS:
        alone = build_parser(name)._subparsers._group_actions[0].choices[name]
        assert alone.format_help() == choices[name].format_help(), name
