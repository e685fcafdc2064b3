"""paper-fit: the stored set is within its ranges and reproduces its recorded fit."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from mmqp.actuators import load_actuator_table
from mmqp.actuators.param_sets import load_parameter_set, resolve_values
from mmqp.experiments.paper_fit import FIT_DISTANCE, fit_targets, table1_readings_power
from mmqp.experiments.paper_validation import format_validation, validation_rows

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

STORED = Path(__file__).resolve().parents[1] / "urdf" / "paper_fit.toml"


def _record() -> dict:
    return tomllib.loads(STORED.read_text(encoding="utf-8"))


def test_the_stored_set_is_within_its_ranges_and_records_its_fit():
    table = load_actuator_table()
    values = resolve_values(table, load_parameter_set("paper-fit"), "paper-fit")
    estimates = {e.name: e for e in table.estimates}
    assert set(values) == set(estimates)
    for name, value in values.items():
        assert estimates[name].low <= value <= estimates[name].high, name
    fit = _record()["fit"]
    assert fit["targets_W"] == pytest.approx(list(fit_targets()))
    assert fit["distance_m"] == FIT_DISTANCE
    for p, t, e in zip(fit["fitted_W"], fit["targets_W"], fit["relative_errors"], strict=True):
        assert e == pytest.approx((p - t) / t)


@pytest.mark.slow
def test_the_stored_set_reproduces_table_1_to_its_recorded_fit_error():
    fit = _record()["fit"]
    powers = table1_readings_power("paper-fit", fit["distance_m"], workers=1)
    assert list(powers) == pytest.approx(fit["fitted_W"], rel=1e-6)


def test_validation_rows_set_each_printed_figure_beside_both_sets():
    from types import SimpleNamespace

    def results(power):
        table1 = SimpleNamespace(
            name="table1",
            rows=({"configuration": "a", "readings_power_W": power, "saving_percent": -1.0},
                  {"configuration": "b", "readings_power_W": power / 2}),
            paper=({"mean_power_W": 100.0}, {"mean_power_W": 40.0}),
        )  # fmt: skip
        return SimpleNamespace(experiments=(table1,))

    rows = validation_rows(results(150.0), results(110.0))
    assert [r["role"] for r in rows] == ["fit", "fit"]
    assert rows[0]["default_error"] == pytest.approx(0.5)
    assert rows[0]["paper_fit_error"] == pytest.approx(0.1)
    assert rows[1]["default_error"] == pytest.approx(75 / 40 - 1)
    text = format_validation(rows, {"bus": -1.0, "motion": 2.0}, {"bus": (-3.0, 0.5)})
    assert "+50.0%" in text and "spends more, 5-95 % [-3.00 %, +0.50 %]" in text
