"""The energy meter: what the actuators draw from the bus, by term and by scope.

The package's modules, each one idea:

* ``meter`` — the actuators' electrical model and the meter that integrates it;
* ``terms`` — the power terms: their names, the evaluation record, the equations;
* ``summary`` — what a metered run reports: its summary, its per-tick log, the paper's units;
* ``scopes`` — meter scopes: which part of the metered energy a figure counts;
* ``kernel`` — the meter's tick in one compiled pass (numba).

The names below are loaded lazily (PEP 562): ``from mmqp.energy import EnergyMeter``
imports :mod:`mmqp.energy.meter` and what it needs, nothing else.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..registry import lazy_face

if TYPE_CHECKING:
    from .meter import EnergyMeter, EnergyModel, TickPower
    from .scopes import HEADLINE_SCOPE, SCOPES, scope_energies, scope_energy, scope_label
    from .summary import EnergyLog, EnergySummary, charge_to_energy, energy_to_charge
    from .terms import ACTUATOR_TERMS, ENERGY_TERMS, EnergyEvaluation, power_terms

__all__ = [
    "ACTUATOR_TERMS",
    "ENERGY_TERMS",
    "HEADLINE_SCOPE",
    "SCOPES",
    "EnergyEvaluation",
    "EnergyLog",
    "EnergyMeter",
    "EnergyModel",
    "EnergySummary",
    "TickPower",
    "charge_to_energy",
    "energy_to_charge",
    "power_terms",
    "scope_energies",
    "scope_energy",
    "scope_label",
]

#: Public name -> the submodule that defines it.
_SOURCES = {
    "ACTUATOR_TERMS": "terms",
    "ENERGY_TERMS": "terms",
    "HEADLINE_SCOPE": "scopes",
    "SCOPES": "scopes",
    "EnergyEvaluation": "terms",
    "EnergyLog": "summary",
    "EnergyMeter": "meter",
    "EnergyModel": "meter",
    "EnergySummary": "summary",
    "TickPower": "meter",
    "charge_to_energy": "summary",
    "energy_to_charge": "summary",
    "power_terms": "terms",
    "scope_energies": "scopes",
    "scope_energy": "scopes",
    "scope_label": "scopes",
}

__getattr__, __dir__ = lazy_face(__name__, _SOURCES)
