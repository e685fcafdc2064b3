"""Meter scopes: every term classified once, each scope's energy from its definition."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mmqp.actuators import load_actuator_table
from mmqp.energy import ENERGY_TERMS, EnergyMeter, EnergyModel
from mmqp.energy.scopes import (
    ADDITIVE_SCOPES,
    HEADLINE_SCOPE,
    SCOPE_DESCRIPTIONS,
    SCOPES,
    SERVO_READINGS,
    TERM_SCOPES,
    scope_energy,
    scope_label,
    scope_terms,
)
from mmqp.errors import ParameterError

#: The meter's internal step [s] and samples per tick of the random runs.
STEP = 1e-3
SAMPLES = 40
RTOL = 1e-9


@pytest.fixture(scope="module")
def metered():
    """A meter over six seeded random ticks (motoring and braking), with every sample."""
    table = load_actuator_table()
    model = EnergyModel(table)
    meter = EnergyMeter(model)
    rng = np.random.default_rng(11)
    n = len(model.names)
    samples = []
    for _ in range(6):
        tau, omega = 10 * rng.standard_normal((SAMPLES, n)), 2 * rng.standard_normal((SAMPLES, n))
        alpha = 5 * rng.standard_normal((SAMPLES, n))
        samples.append(meter.add(tau, omega, alpha, STEP))
    return table, meter.summary(distance=1.0), samples


def test_every_meter_term_is_classified_and_nothing_else():
    unclassified = [t for t in ENERGY_TERMS if t not in TERM_SCOPES]
    assert not unclassified, (
        f"meter terms with no scope in mmqp.energy.scopes.TERM_SCOPES: {unclassified}"
    )
    assert set(TERM_SCOPES) <= set(ENERGY_TERMS), "TERM_SCOPES names a term the meter lacks"
    for term, scopes in TERM_SCOPES.items():
        assert scopes and set(scopes) <= set(ADDITIVE_SCOPES), term
        assert "bus" in scopes, f"{term} is on the bus, so scope bus must count it"


def test_scopes_nest_and_differ_by_the_time_terms():
    assert set(scope_terms("bus")) == set(ENERGY_TERMS)
    assert set(scope_terms("bus")) - set(scope_terms("servos")) == {"electronics"}
    assert set(scope_terms("servos")) - set(scope_terms("motion")) == {"standby"}
    assert set(SCOPES) == set(SCOPE_DESCRIPTIONS) and HEADLINE_SCOPE in SCOPES


def test_scope_energies_follow_their_definitions(metered):
    table, summary, samples = metered
    e = summary.to_dict()
    by_term = summary.by_term
    assert summary.scopes["bus"] == summary.energy
    servos = sum(by_term[t] for t in ENERGY_TERMS if t != "electronics")
    assert math.isclose(summary.scopes["servos"], servos, rel_tol=RTOL)
    assert math.isclose(
        summary.scopes["servos"] - summary.scopes["motion"], by_term["standby"], rel_tol=RTOL
    )
    assert math.isclose(
        summary.scopes["bus"] - summary.scopes["servos"], by_term["electronics"], rel_tol=1e-6
    )
    # servo-readings: V_bus Σ_j ∫|i_j| dt, with |i_j| recomputed from the copper term R i².
    resistance = np.array([spec.resistance for spec in table.actuators])
    amps = sum(float(np.sqrt(ev.term("copper") / resistance).sum()) * STEP for ev in samples)
    expected = table.bus_voltage * amps
    assert math.isclose(summary.scopes[SERVO_READINGS], expected, rel_tol=RTOL)
    assert math.isclose(scope_energy(e, SERVO_READINGS), expected, rel_tol=RTOL)
    for scope in SCOPES:
        assert scope_energy(e, scope) == pytest.approx(summary.scopes[scope], rel=1e-12)


def test_servo_readings_ignore_standby_and_electronics():
    """A servo at rest draws standby and electronics but its register reads no current."""
    model = EnergyModel(load_actuator_table())
    meter = EnergyMeter(model)
    n = len(model.names)
    meter.add(np.zeros((5, n)), np.zeros((5, n)), np.zeros((5, n)), STEP)
    summary = meter.summary(distance=0.0)
    assert summary.scopes[SERVO_READINGS] == 0.0
    assert summary.scopes["motion"] == pytest.approx(0.0, abs=1e-12)
    assert summary.scopes["servos"] == pytest.approx(summary.by_term["standby"], rel=1e-12)


def test_unknown_scope_is_one_clear_line():
    with pytest.raises(ParameterError, match=r"^scope = 'wheels' is not accepted; accepted: "):
        scope_label("wheels")
    with pytest.raises(ParameterError, match="servo-readings"):
        scope_energy({"energy": 1.0, "by_term": {}}, "all")
