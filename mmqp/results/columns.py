"""The per-tick columns of a Run, defined once.

:data:`COLUMNS` names every array a simulation logs (one row per control tick),
with its shape, type, unit and meaning. The simulation's log, the Run loader's
check of required arrays, the CSV export (:data:`CSV_COLUMNS`) and the docs'
table (:func:`markdown_table`) are all made from it.

Shapes use symbols for the robot's sizes: ``nq`` (configuration), ``n``
(controlled velocity v = [u, ω, q̇_arm]) and ``actuators`` (metered motors).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import NamedTuple

import numpy as np

__all__ = [
    "COLUMNS",
    "CSV_COLUMNS",
    "RUN_ARRAYS",
    "Column",
    "CsvColumn",
    "csv_table",
    "log_shapes",
    "markdown_table",
]


class Column(NamedTuple):
    """One per-tick array of a Run.

    Attributes:
        name: Key in ``Run.arrays``.
        shape: Shape of one row: integers or the symbols ``nq``, ``n``, ``actuators``.
        dtype: NumPy type of the array.
        unit: SI unit(s), or ``""``.
        doc: What it holds.
        metered: Only dynamic (metered) runs log it.
    """

    name: str
    shape: tuple[int | str, ...]
    dtype: type
    unit: str
    doc: str
    metered: bool = False


#: Every per-tick array, in the order of the docs.
COLUMNS: tuple[Column, ...] = (
    Column("t", (), float, "s", "time"),
    Column("q", ("nq",), float, "m, rad", "configuration (planar base: x, y, cos θ, sin θ)"),
    Column("v_c", ("n",), float, "m/s, rad/s", "commanded velocity [u, ω, q̇_arm]"),
    Column("v", ("n",), float, "m/s, rad/s", "velocity over the tick (= v_c if kinematic)"),
    Column("v0", ("n",), float, "m/s, rad/s", "secondary (null-space) velocity"),
    Column("h", (3,), float, "m", "end-effector position"),
    Column("h_d", (3,), float, "m", "nearest path point"),
    Column("s_d", (), float, "m", "arc length of h_d, unwrapped"),
    Column("curvature", (), float, "1/m", "curvature Γ at h_d"),
    Column("v_d", (), float, "m/s", "desired speed"),
    Column("base", (3,), float, "m, m, rad", "base pose x, y, θ (θ unwrapped)"),
    Column("w", (), float, "", "manipulability of the whole robot (eq. 12)"),
    Column("w_arm", (), float, "", "manipulability of the arm alone"),
    Column("solve_time", (), float, "s", "resolver wall time"),
    Column("active", ("n",), bool, "", "True where a bound limited the command"),
    Column("slack", (3,), float, "m/s", "task slack σ of the QP (J v + σ = b); 0 otherwise"),
    Column("status", (), np.int8, "", "resolver status code (mmqp.resolve.Status; -1: other)"),
    Column("v_ref", ("n",), float, "m/s, rad/s", "reference given to the velocity loops", True),
    Column("tau_m", ("actuators",), float, "N·m", "mean motor torque over the tick", True),
    Column("bus_current", ("actuators",), float, "A", "mean current drawn per servo", True),
    Column("bus_power", (), float, "W", "mean bus power over the tick", True),
    Column("energy", (), float, "J", "energy drawn since the start", True),
)  # fmt: skip

#: The arrays every Run holds (metered runs hold the metered ones too).
RUN_ARRAYS: tuple[str, ...] = tuple(c.name for c in COLUMNS if not c.metered)


def log_shapes(
    nq: int, n: int, actuators: int, *, metered: bool
) -> dict[str, tuple[tuple[int, ...], type]]:
    """Return name -> (row shape, dtype) of the columns a run logs.

    Args:
        nq: Configuration size.
        n: Controlled-velocity size.
        actuators: Number of metered actuators.
        metered: Include the metered columns.
    """
    sizes = {"nq": nq, "n": n, "actuators": actuators}
    return {
        c.name: (tuple(d if isinstance(d, int) else sizes[d] for d in c.shape), c.dtype)
        for c in COLUMNS
        if metered or not c.metered
    }


class CsvColumn(NamedTuple):
    """One column of ``run.csv``.

    Attributes:
        header: Column header, with its unit (``h_x_m``).
        value: Function of the Run's arrays returning the (K,) column.
    """

    header: str
    value: Callable[[Mapping[str, np.ndarray]], np.ndarray]


def _part(name: str, index: int | None = None) -> Callable[[Mapping[str, np.ndarray]], np.ndarray]:
    if index is None:
        return lambda a: a[name]
    return lambda a: a[name][:, index]


def _error(a: Mapping[str, np.ndarray]) -> np.ndarray:
    return np.linalg.norm(a["h_d"] - a["h"], axis=1)


#: The fixed columns of ``run.csv``; the arm's joint rates follow ``omega`` (see :func:`csv_table`).
CSV_COLUMNS: tuple[CsvColumn, ...] = (
    CsvColumn("t_s", _part("t")),
    CsvColumn("s_d_m", _part("s_d")),
    *(CsvColumn(f"h_{axis}_m", _part("h", i)) for i, axis in enumerate("xyz")),
    *(CsvColumn(f"hd_{axis}_m", _part("h_d", i)) for i, axis in enumerate("xyz")),
    CsvColumn("error_m", _error),
    CsvColumn("curvature_1_per_m", _part("curvature")),
    CsvColumn("v_d_m_per_s", _part("v_d")),
    CsvColumn("base_x_m", _part("base", 0)),
    CsvColumn("base_y_m", _part("base", 1)),
    CsvColumn("base_theta_rad", _part("base", 2)),
    CsvColumn("u_m_per_s", _part("v_c", 0)),
    CsvColumn("omega_rad_per_s", _part("v_c", 1)),
    CsvColumn("w", _part("w")),
    CsvColumn("solve_time_s", _part("solve_time")),
)

#: Index in :data:`CSV_COLUMNS` before which the arm's joint rates are inserted.
_ARM_RATES_AT = next(i for i, c in enumerate(CSV_COLUMNS) if c.header == "w")


def csv_table(arrays: Mapping[str, np.ndarray]) -> tuple[list[str], np.ndarray]:
    """Return the headers and the (K, columns) table of ``run.csv`` for a Run's arrays."""
    n = arrays["v_c"].shape[1]
    arm = [CsvColumn(f"qdot{i - 1}_rad_per_s", _part("v_c", i)) for i in range(2, n)]
    columns = [*CSV_COLUMNS[:_ARM_RATES_AT], *arm, *CSV_COLUMNS[_ARM_RATES_AT:]]
    table = np.column_stack([c.value(arrays) for c in columns])
    return [c.header for c in columns], table


def markdown_table() -> str:
    """Return :data:`COLUMNS` as a Markdown table (for the docs)."""
    lines = ["| key | shape | unit | meaning |", "|---|---|---|---|"]
    for c in COLUMNS:
        shape = "(K" + "".join(f", {d}" for d in c.shape) + ")"
        doc = c.doc + (" (dynamic plant only)" if c.metered else "")
        lines.append(f"| `{c.name}` | {shape} | {c.unit or '-'} | {doc} |")
    return "\n".join(lines)
