"""Everything the READMEs import or name (``mmqp.x.y``) imports from a checkout.

The suite runs on an editable install of a plain checkout, so this is what a
reader of README.md and viz/README.md gets.
"""

from __future__ import annotations

import ast
import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
READMES = ("README.md", "viz/README.md")

_BLOCK = re.compile(r"^```python\n(.*?)^```", re.DOTALL | re.MULTILINE)
_NAME = re.compile(r"`((?:mmqp|viz)(?:\.[A-Za-z_]\w*)+)")


def _imports(text: str) -> list[tuple[str, str | None]]:
    """(module, name or None) of every import statement in the Python blocks."""
    out = []
    for block in _BLOCK.findall(text):
        for node in ast.walk(ast.parse(block)):
            if isinstance(node, ast.Import):
                out += [(alias.name, None) for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                out += [(node.module, alias.name) for alias in node.names]
    return out


def _resolve(dotted: str) -> object:
    """Import the longest module prefix of ``dotted`` and look the rest up on it."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ModuleNotFoundError:
            continue
        for attr in parts[cut:]:
            obj = getattr(obj, attr)
        return obj
    raise ModuleNotFoundError(dotted)


def _cases():
    for readme in READMES:
        text = (ROOT / readme).read_text(encoding="utf-8")
        shown = {module if name is None else f"{module}.{name}" for module, name in _imports(text)}
        for dotted in sorted(shown | set(_NAME.findall(text))):
            yield pytest.param(dotted, id=f"{readme}:{dotted}")


@pytest.mark.parametrize("dotted", list(_cases()))
def test_what_the_readme_shows_imports(dotted):
    assert _resolve(dotted) is not None


def test_the_readmes_show_imports():
    assert any(_imports((ROOT / readme).read_text(encoding="utf-8")) for readme in READMES)
