"""Our rows of the paper's tables, from the metered Runs: quantities, savings and notes.

Every row is a plain dict keyed by the ``key`` of the table's
:class:`~mmqp.experiments.paper_data.Quantity` specs, plus ``key`` (configuration
id), ``configuration`` (label), ``run`` (the run's id ``<table>/<configuration>``),
``status`` and ``scenario`` (a dict). The notes are sentences about each
comparison (units, choices, the paper's inconsistencies).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..checks import reject
from ..energy.scopes import BUS, MOTION, SERVO_READINGS, SERVOS, scope_energy
from ..errors import ConfigError
from ..results.run import Run
from .paper_data import (
    IMPLIED_BUDGET,
    LOW_MANIPULABILITY,
    PAPER_BUDGET,
    PAPER_EXPERIMENT2,
    PAPER_TABLE1,
    PAPER_TABLE1_SAVING,
    PAPER_TABLE2,
    START_TRANSIENT,
    TABLE2_CONFIGS,
    TABLE2_REFERENCE,
    TIME_TERMS,
)

__all__ = [
    "SCOPE_ENERGY_COLUMNS",
    "SCOPE_SAVINGS",
    "experiment2_notes",
    "experiment2_rows",
    "metered_energy",
    "saving",
    "table1_notes",
    "table1_rows",
    "table2_notes",
    "table2_rows",
    "table2_saving",
    "term_differences",
]

#: What a reference energy must be.
_POSITIVE = "a number > 0"

#: Scope → the row column holding the run's energy in that scope [J].
SCOPE_ENERGY_COLUMNS = {
    BUS: "energy_J",
    SERVOS: "servo_energy_J",
    MOTION: "motion_energy_J",
    SERVO_READINGS: "readings_energy_J",
}

#: Scope → the row column holding Table 1's saving in that scope [%].
SCOPE_SAVINGS = {
    BUS: "saving_percent",
    SERVOS: "servo_saving_percent",
    MOTION: "saving_motion_percent",
    SERVO_READINGS: "saving_servo_readings_percent",
}


def saving(e_without: float, e_with: float) -> float:
    """Return the saving of Table 1 [%]: 100 · (E_without − E_with)/E_without.

    Args:
        e_without: Energy (or charge) without ROC [J or A·s], > 0.
        e_with: Energy (or charge) with ROC, same unit.

    Raises:
        ConfigError: ``e_without`` is not > 0.
    """
    if not e_without > 0:
        raise reject("e_without", e_without, _POSITIVE, error=ConfigError)
    return 100.0 * (e_without - e_with) / e_without


def table2_saving(e_ref: float, e_i: float) -> float:
    """Return Table 2's "Energy saved" [%]: 100 · (E_ref − E_i)/E_i (docs/model.md).

    Args:
        e_ref: Energy of the reference (fourth) configuration [J].
        e_i: Energy of configuration i [J], > 0.

    Raises:
        ConfigError: ``e_i`` is not > 0.
    """
    if not e_i > 0:
        raise reject("e_i", e_i, _POSITIVE, error=ConfigError)
    return 100.0 * (e_ref - e_i) / e_i


def metered_energy(run: Run) -> dict[str, Any]:
    """Return the run's energy summary (``RunSummary.energy``).

    Raises:
        ConfigError: The run was not metered (its plant is not ``dynamic``).
    """
    if run.summary.energy is None:
        raise ConfigError(
            f"run on {run.scenario.get('path')!r} was not metered (plant "
            f"{run.scenario.get('plant')!r}); the paper's tables need plant = dynamic"
        )
    return run.summary.energy


def _bus_current(run: Run) -> np.ndarray:
    """(K,) total current drawn from the bus per tick [A]: P / V_bus (servos + electronics)."""
    return np.asarray(run["bus_power"]) / metered_energy(run)["bus_voltage"]


def _servo_energy(run: Run) -> float:
    e = metered_energy(run)
    return float(e["energy"] - e["by_term"]["electronics"])


def _readings_current(run: Run) -> float:
    """Mean of Σ_j |i_j| over the run [A]: the servos' present-current readings, summed."""
    e = metered_energy(run)
    return float(sum(e["reading_charge"].values())) / float(e["duration"])


def _common(run: Run, key: str, label: str, table: str) -> dict[str, Any]:
    e = metered_energy(run)
    s = run.summary
    readings = _readings_current(run)
    return {
        "key": key,
        "configuration": label,
        "run": f"{table}/{key}",
        "status": s.status,
        "distance_m": s.distance,
        "v_max_m_per_s": float(run.scenario["v_max"]),
        "time_s": s.duration,
        "mean_current_A": e["mean_current"],
        "voltage_V": e["bus_voltage"],
        "charge_As": e["charge"],
        "energy_J": e["energy"],
        "servo_energy_J": _servo_energy(run),
        "motion_energy_J": scope_energy(e, "motion"),
        "readings_energy_J": scope_energy(e, SERVO_READINGS),
        "readings_current_A": readings,
        "readings_power_W": readings * float(e["bus_voltage"]),
        "readings_per_metre_J_per_m": (
            scope_energy(e, SERVO_READINGS) / s.distance if s.distance > 0 else None
        ),
        "mean_power_W": e["mean_power"],
        "time_power_W": _time_power(run),
        "energy_per_metre_J_per_m": e["energy_per_metre"],
        "metres_per_joule_m_per_J": e["metres_per_joule"],
        "rms_error_mm": s.rms_error * 1e3,
        "max_error_mm": s.max_error * 1e3,
        "scenario": dict(run.scenario),
    }


def table1_rows(without: Run, with_roc: Run) -> tuple[dict[str, Any], dict[str, Any]]:
    """Return Table 1's rows from the runs without and with the ROC law.

    Current peaks are the largest and smallest total bus current over the run's
    ticks (each tick's mean of P / V_bus, servos and electronics); the largest is
    also given after the start transient (t ≥ :data:`START_TRANSIENT`). The saving is
    relative to the run without ROC (:func:`saving`), on energy and on the servos'
    energy alone (without the electronics, which the servos' own current readings
    the paper used cannot see).

    Args:
        without: The metered run with the constant speed law.
        with_roc: The metered run with the ROC law.
    """
    rows = []
    for key, label, run in (
        ("without_roc", "without ROC", without),
        ("with_roc", "with ROC", with_roc),
    ):
        row = _common(run, key, label, "table1")
        current = _bus_current(run)
        row["max_current_A"] = float(current.max())
        row["min_current_A"] = float(current.min())
        row["max_current_time_s"] = float(run["t"][int(current.argmax())])
        late = np.asarray(run["t"]) >= START_TRANSIENT
        row["max_current_after_start_A"] = float(current[late].max()) if late.any() else None
        rows.append(row)
    for column in SCOPE_SAVINGS.values():
        rows[0][column] = None
    for scope, column in SCOPE_SAVINGS.items():
        energy = SCOPE_ENERGY_COLUMNS[scope]
        rows[1][column] = saving(rows[0][energy], rows[1][energy])
    return rows[0], rows[1]


def experiment2_rows(
    without: Run, with_roc: Run, budget: float = PAPER_BUDGET
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Return experiment 2's rows: energy, J/m, m/J and the distance a budget buys.

    The distance on a budget is budget × (distance / energy), i.e. assuming the
    run's mean energy per metre holds; it is given for the printed 500 J and for
    the 500 kJ the paper's 115 m and 125 m imply.

    Args:
        without: The metered run without ROC (0.25 m/s).
        with_roc: The metered run with ROC (0.45 m/s).
        budget: The energy budget [J].
    """
    rows = []
    for key, label, run in (
        ("without_roc", f"without ROC, {without.scenario['v_max']} m/s", without),
        ("with_roc", f"with ROC, {with_roc.scenario['v_max']} m/s", with_roc),
    ):
        row = _common(run, key, label, "experiment2")
        m_per_j = row["metres_per_joule_m_per_J"]
        row["budget_distance_m"] = None if m_per_j is None else budget * m_per_j
        row["implied_budget_distance_m"] = None if m_per_j is None else IMPLIED_BUDGET * m_per_j
        rows.append(row)
    rows[0]["saving_percent"] = None
    rows[1]["saving_percent"] = saving(rows[0]["energy_J"], rows[1]["energy_J"])
    return rows[0], rows[1]


def table2_rows(runs: Mapping[str, Run]) -> tuple[dict[str, Any], ...]:
    """Return Table 2's rows from the four configurations' runs.

    Args:
        runs: Configuration key (``i``, ``ii``, ``iii``, ``iv``) → metered Run.

    Raises:
        ConfigError: A configuration is missing.
    """
    missing = [key for key, *_ in TABLE2_CONFIGS if key not in runs]
    if missing:
        raise ConfigError(
            "Table 2 needs the runs of configurations "
            f"{', '.join(k for k, *_ in TABLE2_CONFIGS)}; missing: {', '.join(missing)}"
        )
    e_ref = metered_energy(runs[TABLE2_REFERENCE])["energy"]
    rows = []
    for key, label, _, _ in TABLE2_CONFIGS:
        run = runs[key]
        row = _common(run, key, label, "table2")
        err = np.linalg.norm(np.asarray(run["h_d"]) - np.asarray(run["h"]), axis=1)
        row["accumulated_error"] = float(err.sum() * run.meta["T0"] * 1e3)
        row["energy_saved_percent"] = table2_saving(e_ref, row["energy_J"])
        row["limit_violations"] = run.summary.limit_violations
        row["arm_bound_ticks"] = int(np.count_nonzero(np.asarray(run["active"])[:, 2:].any(axis=1)))
        row["min_arm_manipulability"] = run.summary.min_arm_manipulability
        rows.append(row)
    return tuple(rows)


def term_differences(run: Run, reference: Run) -> dict[str, dict[str, float]]:
    """Return each energy term of ``run``, of ``reference`` and their difference [J].

    Args:
        run: A metered run.
        reference: The metered run it is compared with.

    Returns:
        Term name (``mmqp.energy.ENERGY_TERMS``) → {"run", "reference", "difference"} [J].
    """
    a, b = metered_energy(run)["by_term"], metered_energy(reference)["by_term"]
    return {
        term: {"run": a[term], "reference": b[term], "difference": a[term] - b[term]} for term in a
    }


# --------------------------------------------------------------------------- notes


def _time_power(run: Run) -> float:
    """Mean power of the time-proportional terms (standby + electronics) [W]."""
    e = metered_energy(run)
    return sum(e["by_term"][t] for t in TIME_TERMS) / e["duration"]


def table1_notes(rows: Sequence[dict[str, Any]]) -> tuple[str, ...]:
    """Return Table 1's notes: the paper's units, its saving's arithmetic, the current peaks."""
    without, with_roc = rows
    paper_without, paper_with = PAPER_TABLE1
    notes = [
        "The paper's 'Energy consumed [J]' is a charge in A·s (docs/model.md): 2.613 A × 190 s = "
        f"{2.613 * 190:.1f} A·s ≈ 493.273; its energy is charge × 29 V = "
        f"{paper_without['energy_J']:.0f} J and {paper_with['energy_J']:.0f} J "
        f"(mean power × time: {75.777 * 190:.0f} J and {40.571 * 325:.0f} J).",
        f"The paper's {PAPER_TABLE1_SAVING} % is (493.273 − 450.021)/493.273 = "
        f"{saving(493.273, 450.021):.2f} % (truncated); it is the same on energy, since "
        "both runs share the 29 V.",
        "Current peaks are the largest and smallest tick-mean total bus current "
        "(servos + electronics); the largest of both runs "
        + (
            "falls in the start transient (acceleration from rest)"
            if max(without["max_current_time_s"], with_roc["max_current_time_s"]) < 2.0
            else "falls after the start transient"
        )
        + f" (t = {without['max_current_time_s']:.2f} s and "
        f"{with_roc['max_current_time_s']:.2f} s).",
        f"Our time-proportional floor (servo standby + electronics) is "
        f"{without['time_power_W']:.1f} W, {without['time_power_W'] / without['voltage_V']:.2f} A; "
        f"the paper's minimum peak of {paper_with['min_current_A']} A "
        f"({paper_with['min_current_A'] * 29:.1f} W) is below it, which suggests its meter "
        "(the servos' own current readings, §5.1) did not see the computer and electronics.",
    ]
    return tuple(notes)


def experiment2_notes(rows: Sequence[dict[str, Any]]) -> tuple[str, ...]:
    """Return experiment 2's notes: the printed figures' inconsistencies, the error ratio."""
    without, with_roc = rows
    p_without, p_with = PAPER_EXPERIMENT2
    per_metre_t1 = PAPER_TABLE1[0]["energy_J"] / PAPER_TABLE1[0]["distance_m"]
    per_metre_t2 = PAPER_TABLE2[3]["energy_J"] / PAPER_TABLE2[3]["distance_m"]
    ratio = (
        with_roc["rms_error_mm"] / without["rms_error_mm"] if without["rms_error_mm"] else math.nan
    )
    return (
        "The paper's experiment-2 figures are internally inconsistent (docs/model.md): "
        f"{p_without['energy_J']:,.0f} J / 70 m = {p_without['energy_J'] / 70:,.0f} J/m "
        f"(printed {p_without['energy_per_metre_J_per_m']:.0f}), but "
        f"{p_with['energy_J']:,.0f} J / 70 m = {p_with['energy_J'] / 70:,.0f} J/m "
        f"(printed {p_with['energy_per_metre_J_per_m']:.0f}); 1/4321 J/m = "
        f"{1 / 4321:.6f} m/J (printed 0.23, i.e. m/kJ); 500 J / 4321 J/m = "
        f"{500 / 4321:.3f} m (printed 115 m, which is 500 kJ / 4321 J/m = "
        f"{500e3 / 4321:.1f} m). The printed per-metre figures are "
        f"{p_without['energy_per_metre_J_per_m'] / per_metre_t1:.0f}× Table 1's "
        f"({per_metre_t1:.0f} J/m without ROC, from charge × 29 V) and "
        f"{p_without['energy_per_metre_J_per_m'] / per_metre_t2:.0f}× Table 2's "
        f"({per_metre_t2:.0f} J/m for (iv)).",
        "The paper assumes equal errors at 0.25 m/s without ROC and 0.45 m/s with ROC; "
        f"our RMS path errors are {without['rms_error_mm']:.2f} mm and "
        f"{with_roc['rms_error_mm']:.2f} mm (ratio {ratio:.2f}).",
        "The distance on a budget assumes the run's mean energy per metre holds beyond the run.",
    )


def table2_notes(rows: Sequence[dict[str, Any]], runs: Mapping[str, Run]) -> tuple[str, ...]:
    """Return Table 2's notes: the configurations, the saving's definition, the v0 = 0 runs.

    Args:
        rows: Table 2's rows (:func:`table2_rows`).
        runs: Run id (``table2/<key>``) → Run.
    """
    notes = [
        "Configurations (i) and (ii) use secondary = 'none' (v0 = 0: the plain "
        "minimum-norm law of eq. 9, no manipulability or posture term), (iii) and (iv) "
        "the paper's eq. (13) term (secondary = 'paper').",
        "Energy saved is (E_ref − E_i)/E_i with E_ref the fourth configuration, as the "
        "paper defines it (docs/model.md): negative means the reference drew less.",
        "The paper's rows cover different distances (32.74–34.1 m); ours all stop at the "
        "same progress along the sine path.",
        "The paper does not define its 'Accumulated Error' nor give its unit; ours is "
        "∫|h_d − h| dt in mm·s.",
    ]
    with_term = min(r["min_arm_manipulability"] for r in rows[2:])
    for row in rows[:2]:
        run = runs[row["run"]]
        w_arm = np.asarray(run["w_arm"])
        limits = (
            f"went beyond an arm joint limit in {row['limit_violations']} ticks (worst "
            f"{run.summary.worst_limit_violation:.3g} rad)"
            if row["limit_violations"]
            else "stayed within its arm joint limits (0 violations; a position or velocity "
            f"bound limited an arm joint in {row['arm_bound_ticks']} ticks)"
        )
        posture = (
            f"it drifted toward a singular arm posture: min arm manipulability "
            f"{row['min_arm_manipulability']:.4f} against {with_term:.4f} with the term, "
            f"below {LOW_MANIPULABILITY} for {100 * np.mean(w_arm < LOW_MANIPULABILITY):.0f} % "
            "of the run"
            if row["min_arm_manipulability"] < LOW_MANIPULABILITY
            else f"min arm manipulability {row['min_arm_manipulability']:.4f} against "
            f"{with_term:.4f} with the term"
        )
        notes.append(
            f"Configuration {row['configuration']} (v0 = 0) {limits}; {posture}. It tracked "
            f"the path (RMS error {row['rms_error_mm']:.2f} mm), so it is kept as the "
            "paper's 'without manipulability' rather than replaced by a substitute."
        )
    return tuple(notes)
