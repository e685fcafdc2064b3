"""Meter scopes: which part of the metered energy a figure counts.

A saving or an energy level means nothing until it says what was counted. The meter
(:mod:`mmqp.energy`) books every joule the bus delivers into one term of
:data:`~mmqp.energy.terms.ENERGY_TERMS`; a **scope** is a named subset of those terms,
or, for ``servo-readings``, a quantity read from the meter's currents:

``bus``
    Everything the battery delivers: every term, the on-board electronics included.
``servos``
    The servos alone: every per-actuator term (motor, friction, gearbox, rotor, drive
    loss, standby), no electronics. What a current clamp on the servo power line reads.
``motion``
    The terms that grow with motion and load: ``servos`` without ``standby``. Standby
    and electronics draw the same power whether the robot moves or not, so they scale
    with time only; this scope shows what a controller changes by moving differently.
``servo-readings``
    What the servos' own present-current registers report, summed and multiplied by the
    bus voltage, as the paper did (§5.1: "through one of the properties of the motor
    network", Table 1's 2.613 A at 29 V = 75.8 W). The register reports the **motor**
    current i_j that the servo's current loop controls (it is signed by the torque's
    direction; the magnitude is what a sum of readings adds up), not the servo's supply
    current: it does not see the drive's loss, the servo's standby draw or the
    electronics, and it counts a motor current at the bus voltage although the motor
    sees only u_j ≤ V_bus. So::

        P_readings = V_bus · Σ_j |i_j|,      E_readings = V_bus · Σ_j ∫ |i_j| dt

    with |i_j| = √(copper_j / R_j) (the meter's copper term, R i²). It is not a sum of
    terms; the meter integrates Σ_j ∫|i_j| dt as ``reading_charge``.

:data:`TERM_SCOPES` classifies every meter term into the additive scopes once; a test
fails when the meter gains a term this table does not classify.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

from ..checks import check_choice

__all__ = [
    "ADDITIVE_SCOPES",
    "BUS",
    "HEADLINE_SCOPE",
    "MOTION",
    "SCOPES",
    "SCOPE_DESCRIPTIONS",
    "SERVOS",
    "SERVO_READINGS",
    "TERM_SCOPES",
    "scope_energies",
    "scope_energy",
    "scope_label",
    "scope_terms",
]

#: The scope that sums every term of the meter.
BUS = "bus"

#: The servos, without the on-board electronics.
SERVOS = "servos"

#: The terms that depend on motion and load.
MOTION = "motion"

#: What the servos' present-current registers report × the bus voltage.
SERVO_READINGS = "servo-readings"

#: Every scope, widest first.
SCOPES = (BUS, SERVOS, MOTION, SERVO_READINGS)

#: Scopes that are sums of meter terms (``servo-readings`` is read from the currents).
ADDITIVE_SCOPES = (BUS, SERVOS, MOTION)

#: The scope of every saving mmqp prints unless it names another one.
HEADLINE_SCOPE = BUS

_MOTOR_AND_DRIVE = (BUS, SERVOS, MOTION)

#: Meter term → the additive scopes that count it (one table for every term).
TERM_SCOPES: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        "copper": _MOTOR_AND_DRIVE,
        "mechanical": _MOTOR_AND_DRIVE,
        "viscous_friction": _MOTOR_AND_DRIVE,
        "coulomb_friction": _MOTOR_AND_DRIVE,
        "rotor_kinetic": _MOTOR_AND_DRIVE,
        "gearbox": _MOTOR_AND_DRIVE,
        "drive_loss": _MOTOR_AND_DRIVE,
        "braking": _MOTOR_AND_DRIVE,
        "standby": (BUS, SERVOS),
        "electronics": (BUS,),
    }
)

#: One line per scope, for tables and ``--help``.
SCOPE_DESCRIPTIONS: Mapping[str, str] = MappingProxyType(
    {
        BUS: "everything the battery delivers (servos and on-board electronics)",
        SERVOS: "the servos: motors, friction, gearboxes, drives and standby; no electronics",
        MOTION: "the terms that depend on motion and load: servos without standby",
        SERVO_READINGS: (
            "the servos' present-current registers: V_bus × Σ|motor current| (the paper's §5.1)"
        ),
    }
)


def scope_terms(scope: str) -> tuple[str, ...]:
    """Return the meter terms an additive scope sums, in :data:`TERM_SCOPES` order.

    Raises:
        ParameterError: ``scope`` is not one of :data:`ADDITIVE_SCOPES`.
    """
    check_choice("scope", scope, ADDITIVE_SCOPES)
    return tuple(term for term, scopes in TERM_SCOPES.items() if scope in scopes)


def scope_energy(energy: Mapping[str, Any], scope: str) -> float:
    """Return a metered run's energy [J] in one scope.

    Args:
        energy: An energy summary as a dict (``EnergySummary.to_dict()``, i.e. the
            ``energy`` of a Run summary): ``by_term`` [J], ``bus_voltage`` [V] and,
            for ``servo-readings``, ``reading_charge`` (actuator → ∫|i| dt [A·s]).
        scope: One of :data:`SCOPES`.

    Returns:
        The energy [J]: for ``bus`` the metered ``energy`` itself (Σ terms to rounding),
        for the other additive scopes the sum of their terms over ``by_term`` (a term
        the run did not meter counts 0).

    Raises:
        ParameterError: ``scope`` is not a scope.
    """
    check_choice("scope", scope, SCOPES)
    if scope == SERVO_READINGS:
        charge = sum(float(q) for q in energy["reading_charge"].values())
        return float(energy["bus_voltage"]) * charge
    if scope == BUS:
        return float(energy["energy"])
    by_term = energy["by_term"]
    return float(sum(float(by_term.get(term) or 0.0) for term in scope_terms(scope)))


def scope_energies(energy: Mapping[str, Any]) -> dict[str, float]:
    """Return scope → energy [J] of a metered run, for every scope of :data:`SCOPES`."""
    return {scope: scope_energy(energy, scope) for scope in SCOPES}


def scope_label(scope: str = HEADLINE_SCOPE) -> str:
    """Return ``scope: description``, the phrase printed beside a saving."""
    check_choice("scope", scope, SCOPES)
    return f"{scope} ({SCOPE_DESCRIPTIONS[scope]})"
