"""Regenerate the tables in docs/ that are made from the code.

A generated block sits between ``<!-- generated: NAME -->`` and
``<!-- end generated -->``; this script replaces what is between them:

- ``scenario-options``: every Scenario field, from its Option metadata
  (:data:`mmqp.scenario.OPTIONS`);
- ``run-columns``: the Run's per-tick arrays (:data:`mmqp.results.columns.COLUMNS`);
- ``registries``: the kinds each registry holds.

Run ``python tools/gen_docs.py`` after changing them; ``--check`` (what
``tests/test_docs.py`` runs) exits 1 if a file is out of date.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"

BLOCK = re.compile(
    r"(<!-- generated: (?P<name>[a-z-]+) -->\n)(?P<body>.*?)(<!-- end generated -->)", re.S
)


def _default(value: object) -> str:
    if value is None:
        return '"none"'
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, tuple):
        return "[" + ", ".join(_default(v) for v in value) + "]"
    return f"{value:g}" if isinstance(value, float) else str(value)


def scenario_options() -> str:
    """The table of scenario settings."""
    from mmqp.cli._shared import DEFAULTS
    from mmqp.scenario import OPTIONS

    lines = [
        "| TOML | flag | field | accepted | default | what it sets |",
        "|---|---|---|---|---|---|",
    ]
    for name, option in OPTIONS.items():
        keys = " / ".join(f"`{k}`" for k in (option.key, *option.also))
        flag = option.negative or option.flag or "--" + name.replace("_", "-")
        if option.kind == "auto_bool" and option.negative:
            flag = f"{option.flag}` / `{option.negative}"
        default = _default(getattr(DEFAULTS, name))
        if option.kind in ("auto_number", "auto_bool") and getattr(DEFAULTS, name) is None:
            default = '"auto"'

        accepted = option.describe().replace("|", "\\|")
        lines.append(
            f"| `[{option.section}]` {keys} | `{flag}` | `{name}` | {accepted} | {default} "
            f"| {option.help} |"
        )
    return "\n".join(lines)


def run_columns() -> str:
    """The table of a Run's arrays."""
    from mmqp.results.columns import markdown_table

    return markdown_table()


def registries() -> str:
    """The kinds each registry holds."""
    import mmqp

    rows = ["| registry | entry-point group | name | what it is |", "|---|---|---|---|"]
    for attr in ("RESOLVERS", "SPEED_LAWS", "SECONDARIES", "PLANTS", "ROBOTS"):
        registry = getattr(mmqp, attr)
        for entry in registry.entries():
            if entry.origin != "mmqp":
                continue
            doc = registry.doc(entry.name).rstrip(".")
            rows.append(f"| `mmqp.{attr}` | `{registry.group}` | `{entry.name}` | {doc} |")
    return "\n".join(rows)


GENERATORS = {
    "scenario-options": scenario_options,
    "run-columns": run_columns,
    "registries": registries,
}


def render(text: str) -> str:
    """Return ``text`` with every generated block filled in."""

    def fill(match: re.Match[str]) -> str:
        body = GENERATORS[match.group("name")]()
        return f"{match.group(1)}{body}\n{match.group(4)}"

    return BLOCK.sub(fill, text)


def stale() -> list[Path]:
    """Return the docs whose generated blocks are out of date."""
    return [p for p in sorted(DOCS.glob("*.md")) if render(p.read_text()) != p.read_text()]


def main() -> int:
    """Rewrite (or with --check, only check) the generated blocks."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only report stale files")
    args = parser.parse_args()
    files = stale()
    if args.check:
        for path in files:
            print(f"{path.relative_to(ROOT)} is out of date: run python tools/gen_docs.py")
        return 1 if files else 0
    for path in files:
        path.write_text(render(path.read_text()))
        print(f"rewrote {path.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
