"""What a metered run reports: its energy summary, its per-tick log, the paper's units.

Paper's tables: Table 1's column "Energy consumed [J]" is charge in A·s (docs/model.md);
:func:`charge_to_energy` turns it into joules (E = Q × V_bus), :func:`energy_to_charge`
back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..checks import check_number

__all__ = [
    "PAPER_BUS_VOLTAGE",
    "EnergyLog",
    "EnergySummary",
    "charge_to_energy",
    "energy_to_charge",
]

#: The bus voltage the paper multiplies its charges by to get joules [V] (docs/model.md).
PAPER_BUS_VOLTAGE = 29.0


def charge_to_energy(charge: float, bus_voltage: float = PAPER_BUS_VOLTAGE) -> float:
    """Return the energy [J] of a charge drawn at a constant bus voltage: E = Q × V_bus.

    docs/model.md: Table 1's "Energy consumed [J]" column of the paper is a charge in A·s;
    ``charge_to_energy(493.273)`` ≈ 14.3 kJ puts it beside Table 2 and this meter.

    Args:
        charge: Charge Q [A·s], finite.
        bus_voltage: Bus voltage V_bus [V], finite and > 0 (default: the paper's 29 V).

    Returns:
        The energy E [J].

    Raises:
        ParameterError: If ``charge`` is not finite, or ``bus_voltage`` is not > 0.
    """
    q = check_number("charge", charge, unit="A·s")
    v = check_number("bus_voltage", bus_voltage, 0.0, low_open=True, unit="V")
    return q * v


def energy_to_charge(energy: float, bus_voltage: float = PAPER_BUS_VOLTAGE) -> float:
    """Return the charge [A·s] drawn at a constant bus voltage for an energy: Q = E / V_bus.

    Args:
        energy: Energy E [J], finite.
        bus_voltage: Bus voltage V_bus [V], finite and > 0 (default: the paper's 29 V).

    Returns:
        The charge Q [A·s], comparable with the paper's Table 1 column.

    Raises:
        ParameterError: If ``energy`` is not finite, or ``bus_voltage`` is not > 0.
    """
    e = check_number("energy", energy, unit="J")
    v = check_number("bus_voltage", bus_voltage, 0.0, low_open=True, unit="V")
    return e / v


def _json_float(value: float) -> float | None:
    number = float(value)
    return number if math.isfinite(number) else None


@dataclass(frozen=True)
class EnergySummary:
    """Energy figures of a metered run, in the units of both of the paper's tables.

    Attributes:
        energy: E = ∫ P dt, with the model's regeneration factor [J].
        energy_regen_bound: The same run metered with λ = 1 (ideal regeneration) [J];
            never above ``energy``.
        charge: Q = ∫ P / V_bus dt = E / V_bus [A·s] (the paper's Table 1 column).
        mean_current: Q / T, mean bus current [A].
        mean_power: E / T [W].
        peak_power: Largest sample of the bus power P [W].
        duration: T = Σ dt [s].
        distance: Distance along the path the run covered [m].
        energy_per_metre: E / distance [J/m]; None when distance = 0.
        metres_per_joule: distance / E [m/J]; None when E ≤ 0.
        bus_voltage: V_bus [V].
        regeneration: The model's regeneration factor λ [-].
        by_actuator: Actuator name → energy its servo drew from the bus, ∫ p_s dt [J].
            ``sum(by_actuator.values()) + by_term["electronics"] == energy``.
        by_term: Term of :data:`~mmqp.energy.terms.ENERGY_TERMS` → energy over all actuators [J];
            ``sum(by_term.values()) == energy``.
        breakdown: Actuator name → (term of :data:`~mmqp.energy.terms.ACTUATOR_TERMS` → energy [J]);
            each actuator's terms add up to its ``by_actuator`` entry.
        saturated_time: Actuator name → time with |u| > V_bus [s].
        reading_charge: Actuator name → ∫ |i| dt, the motor current its present-current
            register reports, integrated [A·s] (the ``servo-readings`` scope,
            :mod:`mmqp.energy.scopes`).
        scopes: Scope of :data:`mmqp.energy.scopes.SCOPES` → the run's energy in it [J].
    """

    energy: float
    energy_regen_bound: float
    charge: float
    mean_current: float
    mean_power: float
    peak_power: float
    duration: float
    distance: float
    energy_per_metre: float | None
    metres_per_joule: float | None
    bus_voltage: float
    regeneration: float
    by_actuator: dict[str, float]
    by_term: dict[str, float]
    breakdown: dict[str, dict[str, float]]
    saturated_time: dict[str, float]
    reading_charge: dict[str, float]
    scopes: dict[str, float]

    def to_dict(self) -> dict[str, Any]:
        """Return the summary as plain JSON types (floats, None, nested dicts)."""
        out: dict[str, Any] = {}
        for key, value in self.__dict__.items():
            if isinstance(value, dict):
                out[key] = {
                    name: (
                        {t: _json_float(e) for t, e in entry.items()}
                        if isinstance(entry, dict)
                        else _json_float(entry)
                    )
                    for name, entry in value.items()
                }
            elif value is None:
                out[key] = None
            else:
                out[key] = _json_float(value)
        return out


@dataclass(frozen=True)
class EnergyLog:
    """Per-tick record of an :class:`EnergyMeter`: one row per :meth:`EnergyMeter.add`.

    Attributes:
        names: (n,) actuator names, the column order.
        time: (m,) time at the end of each tick [s].
        duration: (m,) length of each tick, Σ dt [s].
        bus_power: (m,) mean bus power P over the tick [W].
        energy: (m,) energy so far, at the end of each tick [J].
        charge: (m,) charge so far [A·s].
        motor_current: (m, n) mean motor current i over the tick (signed) [A].
        bus_current: (m, n) mean current each servo draws from the bus, p_s / V_bus [A].
        saturated: (m, n) True if |u| > V_bus at any sample of the tick.
    """

    names: tuple[str, ...]
    time: np.ndarray
    duration: np.ndarray
    bus_power: np.ndarray
    energy: np.ndarray
    charge: np.ndarray
    motor_current: np.ndarray
    bus_current: np.ndarray
    saturated: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        """Return the log as plain JSON types (lists of floats and booleans)."""
        return {
            key: list(value) if key == "names" else np.asarray(value).tolist()
            for key, value in self.__dict__.items()
        }
