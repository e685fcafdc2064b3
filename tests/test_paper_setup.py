"""The paper's set-up from its tables: the ROC gain and Table 2's speeds."""

from __future__ import annotations

import numpy as np
import pytest

from mmqp.experiments.paper import paper_plan
from mmqp.experiments.paper_data import PAPER_TABLE2, TABLE1_DISTANCE, TABLE1_PATH, TABLE2_PATH
from mmqp.experiments.paper_setup import (
    paper_roc_gain,
    roc_time_factor,
    table1_time_ratio,
    table2_v_max,
)
from mmqp.path.presets import load_path


def test_the_roc_gain_reproduces_table_1s_time_ratio():
    k = paper_roc_gain()
    assert table1_time_ratio() == pytest.approx(325.0 / 190.0, rel=1e-15)
    ellipse = load_path(TABLE1_PATH)
    assert roc_time_factor(ellipse, k, TABLE1_DISTANCE) == pytest.approx(325 / 190, rel=1e-12)
    assert roc_time_factor(ellipse, 1.0, TABLE1_DISTANCE) == pytest.approx(1.44, abs=0.01)
    assert roc_time_factor(ellipse, 0.0, TABLE1_DISTANCE) == 1.0
    assert 1.5 < k < 1.8


def test_time_factor_is_the_mean_of_the_slow_down():
    """On a circle of radius r, κ = 1/r everywhere: the factor is 1 + k tanh(1/r)."""
    from mmqp.path import Path

    r = 2.0
    t = np.linspace(0, 2 * np.pi, 2001)[:-1]
    circle = Path.from_points(np.c_[r * np.cos(t), r * np.sin(t), np.zeros_like(t)], closed=True)
    assert roc_time_factor(circle, 0.7, 30.0) == pytest.approx(1 + 0.7 * np.tanh(1 / r), rel=1e-4)


def test_table_2_speeds_cover_the_printed_distance_in_the_implied_time():
    k = paper_roc_gain()
    speeds = table2_v_max(k)
    sine = load_path(TABLE2_PATH)
    for row in PAPER_TABLE2:
        key, distance, time = row["key"], row["distance_m"], row["time_s"]
        factor = roc_time_factor(sine, k, distance) if key in ("ii", "iv") else 1.0
        assert distance / speeds[key] * factor == pytest.approx(time, rel=1e-12)
    assert all(0.2 < v < 0.5 for v in speeds.values())


def test_the_paper_plan_uses_them():
    k = paper_roc_gain()
    speeds = table2_v_max(k)
    for run in paper_plan(scale=0.1):
        assert run.scenario.k == pytest.approx(k)
        if run.table == "table2":
            assert run.scenario.v_max == pytest.approx(speeds[run.key])
