"""Every quick-matrix cell is well-posed: a 1e-12 m nudge of its path or start moves nothing.

``tools/check_sensitivity.py`` runs each cell as it is, with its path raised by
1e-12 m and with its platform's start moved by 1e-12 m; the energy, RMS and
max error must move by less than 1e-6 relative. Before the q_dm search was
polished (docs/reproducibility.md) they moved by up to 53 %.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from helpers.tools import load_tool

ROOT = Path(__file__).resolve().parents[1]


def _tool():
    return load_tool("check_sensitivity")


@pytest.mark.slow
def test_every_quick_cell_moves_less_than_the_tolerance(tmp_path):
    tool = _tool()
    report = tmp_path / "sensitivity.json"
    assert tool.main(["--json", str(report)]) == 0
    changes = json.loads(report.read_text())
    assert len(changes) == 36
    assert max(max(c.values()) for c in changes.values()) < tool.TOLERANCE


def test_a_jumping_cell_fails_the_check(monkeypatch, capsys):
    tool = _tool()
    monkeypatch.setattr(tool, "sensitivity", lambda scenario: {"energy": 0.05, "rms_error": 0.0,
                                                               "max_error": 0.0})  # fmt: skip
    assert tool.main(["--cells", "ellipse-roc-pinv"]) == 1
    assert "MOVES" in capsys.readouterr().out
