"""Record the summaries of ``mmqp compare --quick`` and ``mmqp paper --quick``.

The restructuring test (``tests/test_golden.py``) re-runs both commands and
requires every summary field to equal these to 1e-9 relative, so that a change
of layout is shown not to change a number. Re-record only when a change of
behaviour is intended, and say so in the CHANGELOG::

    python tools/record_golden.py            # writes tests/data/golden_quick.json
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "data" / "golden_quick.json"

#: The two commands whose Runs are recorded, by the name of their output folder.
COMMANDS = {
    "compare": ["compare", "--quick", "--no-plots", "--no-progress", "--workers", "1"],
    "paper": ["paper", "--quick", "--no-figures", "--no-progress"],
}

#: Summary fields that measure the machine, not the model.
TIMING_FIELDS = ("solve_time_median", "solve_time_p99")


def summaries(folder: Path) -> dict[str, dict]:
    """Return every Run's summary under ``folder``, keyed by its relative folder."""
    out = {}
    for file in sorted(folder.rglob("summary.json")):
        summary = json.loads(file.read_text())["summary"]
        for key in TIMING_FIELDS:
            summary.pop(key, None)
        out[file.parent.relative_to(folder).as_posix()] = summary
    return out


def run_all(mmqp: str, env: dict[str, str] | None = None) -> dict[str, dict]:
    """Run both commands with the ``mmqp`` executable and collect their summaries.

    Args:
        mmqp: The ``mmqp`` executable.
        env: Variables set over this process's environment for both commands
            (e.g. another BLAS kernel: ``tests/test_golden.py``'s machine variants).
    """
    record = {}
    environment = {**os.environ, **(env or {})}
    with tempfile.TemporaryDirectory() as tmp:
        for name, args in COMMANDS.items():
            out = Path(tmp) / name
            subprocess.run(
                [mmqp, *args, "--out", str(out)], check=True, capture_output=True, env=environment
            )
            record[name] = summaries(out)
    return record


def main() -> None:
    """Write the golden file."""
    mmqp = str(Path(sys.executable).with_name("mmqp"))
    GOLDEN.write_text(json.dumps(run_all(mmqp), indent=1, sort_keys=True) + "\n")
    print(f"wrote {GOLDEN}")


if __name__ == "__main__":
    main()
