"""Constant provenance: estimated ranges are checked, listed and flagged by mmqp params."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from mmqp.actuators import load_actuator_table
from mmqp.actuators.constants import ESTIMATED, SOURCED, parameter_rows
from mmqp.cli import main
from mmqp.errors import ActuatorError

SHIPPED = Path(__file__).resolve().parents[1] / "urdf" / "actuators.toml"

#: Constants the shipped table must mark estimated (no datasheet gives them).
MUST_BE_ESTIMATED = (
    "drive.efficiency",
    "drive.electronics_power",
    "platform.chain_ratio",
    "platform.rolling_resistance",
    "platform.lateral_friction",
    "actuators.left.coulomb_friction",
    "actuators.joint6.rotor_inertia",
)


def _with_entry(tmp_path: Path, old: str, new: str) -> Path:
    text = SHIPPED.read_text(encoding="utf-8")
    assert old in text
    path = tmp_path / "table.toml"
    path.write_text(text.replace(old, new), encoding="utf-8")
    return path


def test_every_constant_is_sourced_or_estimated_within_its_range():
    table = load_actuator_table(SHIPPED)
    rows = {r.name: r for r in parameter_rows(table)}
    assert set(rows) == set(table.constants())
    for name in MUST_BE_ESTIMATED:
        assert rows[name].status == ESTIMATED, name
    for row in rows.values():
        assert row.note.strip(), f"{row.name} has neither a source nor a reason"
        if row.status == ESTIMATED:
            assert row.low <= row.value <= row.high, row.name
        else:
            assert row.status == SOURCED and row.low is None and row.high is None
    assert rows["actuators.left.k_t"].status == SOURCED
    assert rows["actuators.left.standby_current"].status == SOURCED


def test_relative_ranges_scale_with_each_actuators_value():
    table = load_actuator_table(SHIPPED)
    estimates = {e.name: e for e in table.estimates}
    for spec in table.actuators:
        e = estimates[f"actuators.{spec.name}.rotor_inertia"]
        assert (e.low, e.high) == pytest.approx((0.5 * spec.rotor_inertia, 2 * spec.rotor_inertia))


BAD_TABLES = {
    "value outside its range": (
        '"drive.efficiency" = { range = [0.80, 0.95]',
        '"drive.efficiency" = { range = [0.50, 0.85]',
        "drive.efficiency = 0.9 is not accepted; accepted: a value within its stated range",
    ),
    "negative efficiency": (
        '"drive.efficiency" = { range = [0.80, 0.95]',
        '"drive.efficiency" = { range = [-0.2, 0.95]',
        "accepted: an efficiency range within (0, 1]",
    ),
    "low above high": (
        '"platform.rolling_resistance" = { range = [0.01, 0.03]',
        '"platform.rolling_resistance" = { range = [0.03, 0.01]',
        "accepted: [low, high] with low ≤ high",
    ),
    "unknown constant": (
        '"platform.lateral_friction" =',
        '"platform.lateral_fricton" =',
        "[estimated] constant = 'platform.lateral_fricton' is not accepted",
    ),
    "negative range of a friction": (
        '"actuators.*.coulomb_friction" = { range = [0.0, 2.0]',
        '"actuators.*.coulomb_friction" = { range = [-1.0, 2.0]',
        "is never negative",
    ),
}


@pytest.mark.parametrize("case", list(BAD_TABLES))
def test_bad_estimate_is_one_line_exit_2(case, tmp_path, capsys):
    old, new, fragment = BAD_TABLES[case]
    path = _with_entry(tmp_path, old, new)
    with pytest.raises(ActuatorError):
        load_actuator_table(path)
    assert main(["params", "--table", str(path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0] and str(path) in lines[0], lines


def test_params_prints_a_table_and_json(capsys):
    assert main(["params"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"^drive\.electronics_power\s+20\s+W\s+ESTIMATED\s+\[8, 35\]", out, re.M)
    assert re.search(r"^actuators\.left\.k_t\s+5\.843\s+N·m/A\s+sourced", out, re.M)
    assert main(["params", "--robot", "paper", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["format"] == "mmqp-params"
    by_name = {c["name"]: c for c in doc["constants"]}
    assert by_name["drive.efficiency"]["low"] == 0.8
    assert by_name["drive.efficiency"]["status"] == ESTIMATED


def test_params_unknown_robot_is_exit_2(capsys):
    assert main(["params", "--robot", "walle"]) == 2
    assert "robot = 'walle' is not accepted" in capsys.readouterr().err
