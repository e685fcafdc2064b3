"""The docs that are generated from the code are current, and stay inside the repository."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _generator():
    file = ROOT / "tools" / "gen_docs.py"
    spec = importlib.util.spec_from_file_location("gen_docs", file)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_generated_tables_are_current():
    stale = _generator().stale()
    assert not stale, f"run python tools/gen_docs.py: {[p.name for p in stale]} are stale"


def test_every_field_is_in_the_settings_table():
    text = (ROOT / "docs" / "scenario.md").read_text()
    from mmqp.scenario import OPTIONS

    for name in OPTIONS:
        assert f"| `{name}` |" in text


def test_docs_link_nothing_outside_the_repository():
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        text = page.read_text()
        assert "../shared" not in text, page.name
        for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", text):
            if target.startswith(("http://", "https://", "mailto:")):
                continue
            assert (page.parent / target).exists(), f"{page.name} links to missing {target}"
