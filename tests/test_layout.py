"""The tree keeps its shape: small modules and functions, no import cycle."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _checker():
    spec = importlib.util.spec_from_file_location(
        "check_layout", ROOT / "tools" / "check_layout.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_layout_has_no_problem():
    found = _checker().problems()
    assert not found, "\n".join(found)


def test_checker_finds_a_cycle():
    checker = _checker()
    assert checker._cycles({"a": {"b"}, "b": {"a"}, "c": {"a"}}) == [["a", "b"]]
    assert checker._cycles({"a": {"b"}, "b": set()}) == []
