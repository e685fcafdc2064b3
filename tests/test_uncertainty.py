"""Uncertainty: intervals come from the samples; a zero range gives a zero-width interval."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from mmqp.actuators import load_actuator_table
from mmqp.cli import main
from mmqp.experiments.compare_plan import compare_plan
from mmqp.experiments.compare_run import run_compare
from mmqp.experiments.uncertainty import (
    Factor,
    factors_of,
    latin_hypercube,
    run_uncertainty,
    saving_statistics,
)
from mmqp.scenario import Scenario


def test_latin_hypercube_has_one_sample_per_stratum():
    u = latin_hypercube(5, 12, seed=3)
    assert u.shape == (12, 5)
    for column in u.T:
        assert sorted(np.floor(column * 12).astype(int)) == list(range(12))
    assert np.array_equal(u, latin_hypercube(5, 12, seed=3))


def test_statistics_are_those_of_the_samples():
    rng = np.random.default_rng(5)
    positions = rng.uniform(size=(40, 3))
    factors = (Factor("a", 0, 1, False), Factor("b", 0, 1, False), Factor("c", 2, 2, False))
    positions[:, 2] = 0.5  # a factor that did not vary
    savings = 0.05 - 0.1 * positions[:, 0] + 0.001 * rng.standard_normal(40)
    s = saving_statistics(savings, positions, factors, nominal=0.01)
    assert s.median == pytest.approx(np.median(savings))
    assert (s.p05, s.p95) == pytest.approx(tuple(np.percentile(savings, [5, 95])))
    assert s.same_sign == pytest.approx(np.mean(savings > 0))
    assert s.drivers[0][0] == "a" and s.drivers[0][1] < -0.9
    assert dict(s.drivers)["c"] is None


def test_the_shipped_factors_are_the_estimated_entries():
    table = load_actuator_table()
    entries = [f.entry for f in factors_of(table)]
    assert "drive.electronics_power" in entries and "actuators.*.rotor_inertia" in entries
    tied = {e.entry for e in table.estimates if e.opposes and e.opposes in entries}
    assert set(entries) | tied == {e.entry for e in table.estimates}


@pytest.mark.slow
def test_zero_ranges_give_zero_width_intervals(tmp_path):
    """Every estimate pinned to its value: each sample is the nominal matrix."""
    table = load_actuator_table()
    pinned = replace(
        table, estimates=tuple(replace(e, low=e.value, high=e.value) for e in table.estimates)
    )
    cells = compare_plan(
        Scenario(),
        paths=["ellipse"],
        speed_laws=["constant"],
        variants=["pinv", "qp-platform"],
        distance=0.3,
    )
    nominal = run_compare(cells, tmp_path / "nominal", workers=1)
    result = run_uncertainty(cells, tmp_path, pinned, 2, seed=1, nominal=nominal.rows, workers=1)
    assert not result.failed
    for scope, s in result.statistics["ellipse-constant-qp-platform"].items():
        assert s.p95 - s.p05 == pytest.approx(0.0, abs=1e-12), scope
        assert s.median == pytest.approx(s.nominal, rel=1e-9, abs=1e-12), scope
        assert all(rho is None for _, rho in s.drivers)
    # against the best constant-speed pinv cell (the only baseline of this matrix)
    for scope, s in result.baselines["ellipse-constant-qp-platform"]["constant"].items():
        assert s.p95 - s.p05 == pytest.approx(0.0, abs=1e-12), scope
        assert s.median == pytest.approx(s.nominal, rel=1e-9, abs=1e-12), scope


def test_uncertainty_needs_two_samples(capsys):
    assert main(["compare", "--quick", "--uncertainty", "1", "--out", "/nonexistent/x"]) == 2
    assert "--uncertainty = 1 is not accepted" in capsys.readouterr().err


@pytest.mark.slow
def test_uncertainty_quick_writes_the_json_and_the_tornado(tmp_path):
    mmqp = str(Path(sys.executable).with_name("mmqp"))
    out = tmp_path / "unc"
    args = [mmqp, "compare", "--uncertainty-quick", "--no-progress", "--out", str(out)]
    subprocess.run(args, check=True, capture_output=True, timeout=900)
    doc = json.loads((out / "uncertainty.json").read_text())
    assert doc["format"] == "mmqp-uncertainty" and doc["samples"] == 8
    # compare samples its headline cells: each path's baselines and best savers
    assert "ellipse-roc-pinv" in doc["against_baselines"]
    for bases in doc["against_baselines"].values():
        for scopes in bases.values():
            cell = scopes["bus"]
            assert cell["p05"] <= cell["median"] <= cell["p95"]
            assert 0.0 <= cell["same_sign_share"] <= 1.0 and cell["drivers"]
    assert "intervals: 8 Latin-hypercube samples" in (out / "compare.txt").read_text()
    assert (out / "plots" / "tornado.png").stat().st_size > 0
    assert "Uncertainty" in (out / "report.html").read_text()


def test_opposed_entries_keep_the_no_load_friction():
    """The Coulomb/viscous split moves both ways at once: τ_c + b·ω0 stays the datasheet's."""
    from mmqp.experiments.uncertainty import sample_values

    table = load_actuator_table()
    factors = factors_of(table)
    assert not {"actuators.*.coulomb_friction", "actuators.*.viscous_friction"} <= {
        f.entry for f in factors
    }
    for u in latin_hypercube(len(factors), 5, seed=9):
        values = sample_values(table, factors, u)
        for spec in table.actuators:
            w0 = spec.coulomb_friction / spec.viscous_friction  # the even split's speed
            total = (
                values[f"actuators.{spec.name}.coulomb_friction"]
                + w0 * values[f"actuators.{spec.name}.viscous_friction"]
            )
            assert total == pytest.approx(2 * spec.coulomb_friction, rel=1e-12)


@pytest.mark.slow
def test_paper_uncertainty_gives_table_1_an_interval_per_scope(tmp_path):
    from mmqp.energy.scopes import SCOPES
    from mmqp.experiments.paper_uncertainty import table1_uncertainty

    stats = table1_uncertainty(load_actuator_table(), tmp_path, 3, scale=0.02, seed=2)
    assert set(stats) == set(SCOPES)
    for s in stats.values():
        assert s.samples == 3 and s.p05 <= s.median <= s.p95
    assert len(list((tmp_path / "samples").glob("s*.toml"))) == 3
