"""The paper's experiments as data: their settings, the tables' quantities, the printed numbers.

Acosta Núñez et al. (2019), §5.2: the paths, distances and speeds of the three
experiments, the configurations of Table 2, the quantities each of our tables
shows (:data:`QUANTITIES`, as :class:`Quantity` values) and the paper's own rows
as printed (:data:`PAPER_TABLE1`, :data:`PAPER_EXPERIMENT2`, :data:`PAPER_TABLE2`),
with the corrections of docs/model.md (units; what is a charge, what an energy).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from ..energy.meter import PAPER_BUS_VOLTAGE, charge_to_energy

__all__ = [
    "EXPERIMENT2_DISTANCE",
    "EXPERIMENT2_PATH",
    "EXPERIMENT2_V_MAX_CONSTANT",
    "EXPERIMENT2_V_MAX_ROC",
    "EXPERIMENTS",
    "EXPERIMENT_NAMES",
    "IMPLIED_BUDGET",
    "LOW_MANIPULABILITY",
    "PAPER_BUDGET",
    "PAPER_DERIVED",
    "PAPER_EXPERIMENT2",
    "PAPER_TABLE1",
    "PAPER_TABLE1_SAVING",
    "PAPER_TABLE2",
    "QUANTITIES",
    "START_TRANSIENT",
    "TABLE1_DISTANCE",
    "TABLE1_PATH",
    "TABLE1_V_MAX",
    "TABLE2_CONFIGS",
    "TABLE2_DISTANCE",
    "TABLE2_PATH",
    "TABLE2_REFERENCE",
    "TIME_TERMS",
    "Quantity",
]

#: The experiments of §5.2, by number.
EXPERIMENTS = (1, 2, 3)

#: Name of each experiment's table (file stem of its CSV/JSON and figures).
EXPERIMENT_NAMES = MappingProxyType({1: "table1", 2: "experiment2", 3: "table2"})

#: Experiment 1: the ellipse, 100 m at v_max 0.5 m/s (§5.2, Table 1).
TABLE1_PATH = "ellipse"
TABLE1_DISTANCE = 100.0  # [m]
TABLE1_V_MAX = 0.5  # [m/s]

#: Experiment 2: 70 m, 0.25 m/s without ROC against 0.45 m/s with ROC (§5.2). The
#: paper prints the experiment-1 ellipse for it (docs/model.md).
EXPERIMENT2_PATH = "ellipse"
EXPERIMENT2_DISTANCE = 70.0  # [m]
EXPERIMENT2_V_MAX_CONSTANT = 0.25  # [m/s]
EXPERIMENT2_V_MAX_ROC = 0.45  # [m/s]

#: The energy budget of experiment 2, as printed ("500 Joules as a ceiling") [J].
PAPER_BUDGET = 500.0

#: The budget the paper's 115 m and 125 m correspond to (500 kJ / 4321 J/m = 115.7 m,
#: 500 kJ / 4001 J/m = 125.0 m), reported beside the printed one [J].
IMPLIED_BUDGET = 500e3

#: Experiment 3: the sine preset (33.25 m long), run over ~33 m as Table 2's rows
#: (32.74–34.1 m). The paper gives no v_max for it: each configuration runs at the
#: v_max its implied duration gives (:func:`mmqp.experiments.paper_setup.table2_v_max`).
TABLE2_PATH = "sine"
TABLE2_DISTANCE = 33.0  # [m]

#: Energy terms that cost per second whatever the robot does (standby current of
#: the eight servos and the on-board electronics); the others depend on the motion.
TIME_TERMS = ("standby", "electronics")

#: Length of the start transient (acceleration from rest) left out of the second
#: maximum current peak of Table 1 [s].
START_TRANSIENT = 2.0

#: Arm manipulability below which Table 2's notes call a posture near-singular.
LOW_MANIPULABILITY = 0.01

#: Configurations of Table 2: (key, label, speed law, secondary).
TABLE2_CONFIGS = (
    ("i", "(i) no manipulability, no ROC", "constant", "none"),
    ("ii", "(ii) ROC, no manipulability", "roc", "none"),
    ("iii", "(iii) manipulability, no ROC", "constant", "paper"),
    ("iv", "(iv) manipulability + ROC", "roc", "paper"),
)

#: Key of Table 2's reference configuration (the paper's proposed controller).
TABLE2_REFERENCE = "iv"


@dataclass(frozen=True)
class Quantity:
    """One line of a table: a key of the row dicts, its label with unit, its format.

    Attributes:
        key: Key of the value in the row dicts.
        label: Label with unit, as printed (e.g. ``total time [s]``).
        fmt: Format spec of the value (e.g. ``.2f``).
    """

    key: str
    label: str
    fmt: str

    def format(self, value: Any) -> str:
        """Return ``value`` formatted, or ``-`` when it is None or not finite."""
        if value is None:
            return "-"
        if isinstance(value, float) and not math.isfinite(value):
            return "-"
        if isinstance(value, str):
            return value
        return format(value, self.fmt)


#: The quantities of each table, in print order.
QUANTITIES = MappingProxyType(
    {
        "table1": (
            Quantity("distance_m", "distance [m]", ".2f"),
            Quantity("v_max_m_per_s", "v_max [m/s]", ".2f"),
            Quantity("time_s", "total time [s]", ".1f"),
            Quantity("mean_current_A", "mean current [A]", ".3f"),
            Quantity("voltage_V", "voltage [V]", ".1f"),
            Quantity("charge_As", "charge [A·s] (paper: 'Energy consumed [J]')", ".3f"),
            Quantity("energy_J", "energy [J] (paper: charge × 29 V)", ".1f"),
            Quantity("servo_energy_J", "energy, servos only [J]", ".1f"),
            Quantity("motion_energy_J", "energy, motion terms only [J]", ".1f"),
            Quantity(
                "readings_current_A",
                "mean current, servo readings Σ|i| [A] (what the paper measured)",
                ".3f",
            ),
            Quantity("readings_power_W", "mean power, servo readings × V_bus [W]", ".2f"),
            Quantity("readings_energy_J", "energy, servo readings × V_bus [J]", ".1f"),
            Quantity("max_current_A", "max current peak [A]", ".3f"),
            Quantity("max_current_after_start_A", "max current peak after 2 s [A]", ".3f"),
            Quantity("min_current_A", "min current peak [A]", ".3f"),
            Quantity("mean_power_W", "mean power [W]", ".3f"),
            Quantity("time_power_W", "of which standby + electronics [W]", ".2f"),
            Quantity("rms_error_mm", "RMS path error [mm]", ".2f"),
            Quantity("saving_percent", "saving with ROC, scope bus [%]", ".2f"),
            Quantity("servo_saving_percent", "saving with ROC, servos only [%]", ".2f"),
            Quantity("saving_motion_percent", "saving with ROC, scope motion [%]", ".2f"),
            Quantity(
                "saving_servo_readings_percent", "saving with ROC, scope servo-readings [%]", ".2f"
            ),
        ),
        "experiment2": (
            Quantity("distance_m", "distance [m]", ".2f"),
            Quantity("v_max_m_per_s", "v_max [m/s]", ".2f"),
            Quantity("time_s", "total time [s]", ".1f"),
            Quantity("energy_J", "energy [J]", ".1f"),
            Quantity("energy_per_metre_J_per_m", "energy per metre [J/m]", ".1f"),
            Quantity("metres_per_joule_m_per_J", "metres per joule [m/J]", ".5f"),
            Quantity("budget_distance_m", "distance on 500 J [m]", ".2f"),
            Quantity("implied_budget_distance_m", "distance on 500 kJ [m]", ".1f"),
            Quantity("mean_power_W", "mean power [W]", ".2f"),
            Quantity("time_power_W", "of which standby + electronics [W]", ".2f"),
            Quantity("rms_error_mm", "RMS path error [mm]", ".2f"),
            Quantity("max_error_mm", "max path error [mm]", ".2f"),
            Quantity("saving_percent", "saving with ROC [%]", ".2f"),
        ),
        "table2": (
            Quantity("distance_m", "distance [m]", ".2f"),
            Quantity("v_max_m_per_s", "v_max [m/s] (from the paper's E / P)", ".3f"),
            Quantity("time_s", "total time [s] (paper: E / P)", ".1f"),
            Quantity("mean_current_A", "mean current [A]", ".3f"),
            Quantity("mean_power_W", "mean power [W]", ".2f"),
            Quantity("time_power_W", "of which standby + electronics [W]", ".2f"),
            Quantity("energy_J", "energy [J]", ".1f"),
            Quantity("servo_energy_J", "energy, servos only [J]", ".1f"),
            Quantity("voltage_V", "voltage [V]", ".1f"),
            Quantity("accumulated_error", "accumulated error (ours: ∫|e| dt [mm·s])", ".2f"),
            Quantity("rms_error_mm", "RMS path error [mm]", ".2f"),
            Quantity("energy_saved_percent", "energy saved (E_ref − E_i)/E_i [%]", ".2f"),
            Quantity("limit_violations", "arm joint-limit violations [ticks]", "d"),
            Quantity("arm_bound_ticks", "ticks a bound limited an arm joint", "d"),
            Quantity("min_arm_manipulability", "min arm manipulability", ".4f"),
        ),
    }
)


def _paper_row(key: str, configuration: str, values: Mapping[str, Any]) -> Mapping[str, Any]:
    return MappingProxyType({"key": key, "configuration": configuration, **values})


#: The paper's Table 1 as printed (§5.2, "Table 1. ... 8.76% energy saving"); the
#: "Energy consumed [J]" column is kept under ``charge_As`` (docs/model.md: it is a charge),
#: and ``energy_J`` is derived as charge × 29 V.
PAPER_TABLE1 = (
    _paper_row(
        "without_roc",
        "without ROC",
        {
            "distance_m": 100.0,
            "v_max_m_per_s": 0.5,
            "time_s": 190.0,
            "mean_current_A": 2.613,
            "voltage_V": 29.0,
            "charge_As": 493.273,
            "energy_J": charge_to_energy(493.273, PAPER_BUS_VOLTAGE),
            "max_current_A": 3.539,
            "min_current_A": 2.409,
            "mean_power_W": 75.777,
            "readings_current_A": 2.613,
            "readings_power_W": 75.777,
        },
    ),
    _paper_row(
        "with_roc",
        "with ROC",
        {
            "distance_m": 100.0,
            "v_max_m_per_s": 0.5,
            "time_s": 325.0,
            "mean_current_A": 1.399,
            "voltage_V": 29.0,
            "charge_As": 450.021,
            "energy_J": charge_to_energy(450.021, PAPER_BUS_VOLTAGE),
            "max_current_A": 2.775,
            "min_current_A": 0.521,
            "mean_power_W": 40.571,
            "readings_current_A": 1.399,
            "readings_power_W": 40.571,
            "saving_percent": 8.76,
            "saving_servo_readings_percent": 8.76,
        },
    ),
)

#: The saving the paper prints for Table 1 [%] (its caption and §6).
PAPER_TABLE1_SAVING = 8.76

#: The paper's experiment-2 figures as printed in §5.2's text (the totals are printed
#: as "302,464 Joules" and "208,102 Joules"; docs/model.md: they contradict the per-metre
#: figures, and the 115 m / 125 m follow from a 500 kJ budget, not 500 J).
PAPER_EXPERIMENT2 = (
    _paper_row(
        "without_roc",
        "without ROC, 0.25 m/s",
        {
            "distance_m": 70.0,
            "v_max_m_per_s": 0.25,
            "energy_J": 302464.0,
            "energy_per_metre_J_per_m": 4321.0,
            "metres_per_joule_m_per_J": 0.23,
            "budget_distance_m": 115.0,
        },
    ),
    _paper_row(
        "with_roc",
        "with ROC, 0.45 m/s",
        {
            "distance_m": 70.0,
            "v_max_m_per_s": 0.45,
            "energy_J": 208102.0,
            "energy_per_metre_J_per_m": 4001.0,
            "metres_per_joule_m_per_J": 0.25,
            "budget_distance_m": 125.0,
        },
    ),
)

#: The paper's Table 2 ("Results of the third experiment"), as printed; ``time_s`` is
#: derived as energy / mean power (the paper prints no time).
PAPER_TABLE2 = tuple(
    _paper_row(
        key,
        label,
        {
            "distance_m": distance,
            "time_s": energy / power,
            "mean_current_A": current,
            "mean_power_W": power,
            "energy_J": energy,
            "voltage_V": 29.4,
            "accumulated_error": error,
            "energy_saved_percent": saved,
        },
    )
    for (key, label, _, _), distance, current, power, energy, error, saved in zip(
        TABLE2_CONFIGS,
        (32.74, 32.42, 31.86, 34.1),
        (1.43, 1.07, 1.16, 1.13),
        (42.07, 31.44, 34.37, 33.33),
        (4245.36, 4400.0, 4224.48, 3976.05),
        (37.77, 36.48, 28.79, 27.65),
        (-6.34, -9.63, -5.88, 0.0),
        strict=True,
    )
)

#: Keys of the paper's values that are derived, not printed, per table.
PAPER_DERIVED = MappingProxyType(
    {"table1": ("energy_J",), "experiment2": (), "table2": ("time_s",)}
)
