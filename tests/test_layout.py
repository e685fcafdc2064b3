"""The tree keeps its shape: small modules and functions, layers that point down, no cycle."""

from __future__ import annotations

from pathlib import Path

import pytest

from helpers.tools import load_tool

ROOT = Path(__file__).resolve().parents[1]


def _checker():
    return load_tool("check_layout")


def _tree(root: Path, files: dict[str, str]) -> Path:
    """Lay out ``files`` (path -> source) under ``root``, with the package faces they need."""
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        for parent in path.relative_to(root).parents:
            init = root / parent / "__init__.py"
            if parent != Path(".") and not init.exists():
                init.write_text('"""A package."""\n')
    return root


def test_layout_has_no_problem():
    found = _checker().problems()
    assert not found, "\n".join(found)


def test_the_spine_is_short():
    """At most 14 modules at the top of mmqp/; every family of modules is a folder."""
    top = sorted(p.stem for p in (ROOT / "mmqp").glob("*.py"))
    assert len(top) <= 14, top


def test_checker_finds_a_cycle():
    checker = _checker()
    assert checker._cycles({"a": {"b"}, "b": {"a"}, "c": {"a"}}) == [["a", "b"]]
    assert checker._cycles({"a": {"b"}, "b": set()}) == []


def test_every_layer_entry_names_a_module_of_the_tree():
    checker = _checker()
    names = {checker._module_name(p, ROOT) for p in checker._modules(ROOT)}
    for _, entries in checker.LAYERS:
        for entry in entries:
            assert entry in names, entry
    for importer, imported in checker.DECLARED:
        assert importer in names and imported in names, (importer, imported)


@pytest.mark.parametrize(
    ("files", "expected"),
    [
        (
            {"mmqp/errors.py": "from .sim import simulate\n", "mmqp/sim.py": "simulate = 1\n"},
            "mmqp/errors.py:1: mmqp.errors (foundation) imports mmqp.sim (spine) at module level",
        ),
        (
            {
                "mmqp/path/path.py": "def f():\n    from ..results.run import Run\n",
                "mmqp/results/run.py": "Run = 1\n",
            },
            "mmqp.path.path (models) imports mmqp.results.run (results): upward, and not in "
            "DECLARED",
        ),
        (
            {
                "mmqp/errors.py": "if TYPE_CHECKING:\n    from .results.run import Run\n",
                "mmqp/results/run.py": "from ..errors import MmqpError\n",
            },
            "type-only import cycle: mmqp.errors -> mmqp.results.run",
        ),
        (
            {
                "mmqp/path/__init__.py": '_SOURCES = {"Path": "path"}\n',
                "mmqp/path/path.py": "Path = 1\n",
                "mmqp/build.py": "from .path import Path\n",
            },
            "mmqp/build.py:1: mmqp.build imports Path from the face mmqp.path",
        ),
        ({"mmqp/gadget.py": "x = 1\n"}, "mmqp.gadget is in no layer"),
    ],
    ids=["module-level", "in-a-function", "type-only-cycle", "through-a-face", "no-layer"],
)
def test_checker_finds_what_the_layers_forbid(tmp_path, files, expected):
    found = _checker().problems(_tree(tmp_path, files))
    assert any(expected in line for line in found), found


def test_checker_allows_what_the_layers_allow(tmp_path):
    files = {
        # down, at module level and in a function
        "mmqp/sim.py": (
            "from .errors import MmqpError\n\ndef f():\n    from .path.path import Path\n"
        ),
        "mmqp/errors.py": "MmqpError = 1\n",
        "mmqp/path/path.py": "Path = 1\n",
        # up, but for type checkers only and closing no cycle
        "mmqp/resolve/qp.py": "if TYPE_CHECKING:\n    from ..scenario import Scenario\n",
        "mmqp/scenario.py": "Scenario = 1\n",
        # up, inside a function, declared with its reason
        "mmqp/speed/energy/ident.py": "def identify():\n    from ...sim import f\n",
        "mmqp/build.py": "x = 1\n",
    }
    assert _checker().problems(_tree(tmp_path, files)) == []
