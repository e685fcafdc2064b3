"""Parameter sets: only estimated constants change, within their ranges; runs use them."""

from __future__ import annotations

from pathlib import Path

import pytest

from mmqp.actuators import load_actuator_table
from mmqp.actuators.param_sets import (
    PARAMETER_SETS,
    apply_values,
    load_parameter_set,
    parameter_table,
    resolve_values,
)
from mmqp.errors import ConfigError
from mmqp.scenario import Scenario


@pytest.fixture(scope="module")
def table():
    return load_actuator_table()


def _set(tmp_path: Path, body: str) -> str:
    path = tmp_path / "set.toml"
    path.write_text(f"[values]\n{body}\n", encoding="utf-8")
    return str(path)


def test_absolute_values_and_positions_in_a_range(table, tmp_path):
    name = _set(tmp_path, '"drive.electronics_power" = 12.5\n"actuators.*.rotor_inertia" = 0.25')
    changed = parameter_table(table, name)
    assert changed.electronics_power == 12.5
    for old, new in zip(table.actuators, changed.actuators, strict=True):
        e = next(x for x in table.estimates if x.name == f"actuators.{old.name}.rotor_inertia")
        assert new.rotor_inertia == pytest.approx(e.low + 0.25 * (e.high - e.low))
        assert new.k_t == old.k_t and new.coulomb_friction == old.coulomb_friction
    assert {e.name: e.value for e in changed.estimates}["drive.electronics_power"] == 12.5
    assert parameter_table(table, "default") is table


@pytest.mark.parametrize(
    ("body", "fragment"),
    [
        ('"drive.efficiency" = 0.99', "drive.efficiency = 0.99 is not accepted"),
        ('"actuators.left.k_t" = 6.0', "constant = 'actuators.left.k_t' is not accepted"),
        ('"actuators.*.rotor_inertia" = 1.5', "a position in [0, 1]"),
        ('"drive.efficiency" = "high"', "a finite number"),
    ],
)
def test_bad_values_are_one_line(table, tmp_path, body, fragment):
    name = _set(tmp_path, body)
    with pytest.raises(ConfigError) as info:
        resolve_values(table, load_parameter_set(name), name)
    message = str(info.value)
    assert fragment in message and "\n" not in message


def test_scenario_rejects_an_unknown_set():
    with pytest.raises(ConfigError, match=r"^params = 'fitted' is not accepted; accepted: "):
        Scenario(params="fitted")
    assert set(PARAMETER_SETS) == {"default", "paper-fit"}


def test_shipped_sets_load_within_ranges(table):
    for name in PARAMETER_SETS:
        values = resolve_values(table, load_parameter_set(name), name)
        applied = apply_values(table, values)
        for e in applied.estimates:
            assert e.low <= e.value <= e.high


def test_the_dynamic_plant_meters_with_the_set(table, tmp_path):
    from mmqp.plant.tracking import dynamic_tracking
    from mmqp.robot import load_robot

    name = _set(tmp_path, '"drive.electronics_power" = 9.0')
    tracking = dynamic_tracking(Scenario(params=name), load_robot("paper"))
    assert tracking.meter.model.electronics_power == 9.0
