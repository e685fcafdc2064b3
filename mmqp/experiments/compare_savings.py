"""Who saves energy: each cell against the paper's law and the best constant-speed run.

Two **baselines** per path of the matrix (:func:`baselines_of`):

``paper``
    The paper's law: the :data:`~mmqp.experiments.compare_plan.REFERENCE_VARIANT`
    (``pinv``, eq. 11) cell with the :data:`~mmqp.experiments.compare_plan.PAPER_LAW`
    (``roc``) on that path, at the matrix's v_max.
``constant``
    The best constant-speed pinv cell: of the path's ``pinv`` cells whose speed law is
    one of :data:`~mmqp.experiments.compare_plan.CONSTANT_SPEED_LAWS`, the one with the
    lowest bus energy (with one constant law in the matrix, that law's pinv cell).

A cell's saving against a baseline is (E_base − E)/E_base in every meter scope
(:mod:`mmqp.energy.scopes`; ``bus`` is the headline): positive when the cell uses less.

**Fairness** (:func:`fairness_flags`, the paper's own rule of its experiment 2: equal
error): a cell whose RMS tracking error is more than :data:`FAIR_RMS_RATIO` times the
paper law's, or whose max error is more than :data:`FAIR_MAX_RATIO` times it, is
flagged; the flags name which error and by how much.

**Breakdown** (:func:`saving_breakdown`): the meter terms are grouped into
:data:`SAVING_GROUPS` (:data:`TERM_GROUPS`; the drive wheels' mechanical work is
``ground``, the arm joints' is ``other``), and each group's share of a bus saving is
(E_base,g − E_g)/E_base: the shares add up to the saving (the groups add up to the
bus energy).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any, NamedTuple

from ..energy.scopes import BUS, SCOPES
from .compare_plan import CONSTANT_SPEED_LAWS, PAPER_LAW, REFERENCE_VARIANT

__all__ = [
    "BASELINES",
    "BASELINE_LABELS",
    "FAIR_MAX_RATIO",
    "FAIR_RMS_RATIO",
    "GROUP_LABELS",
    "MECHANICAL",
    "MIRROR_SAVING",
    "SAVING_GROUPS",
    "TERM_GROUPS",
    "Baselines",
    "BestSavers",
    "baselines_of",
    "best_savers",
    "fair_ratio_text",
    "fairness_flags",
    "group_energies",
    "headline_cells",
    "relative_savings",
    "saving_breakdown",
]

#: The baselines every cell is measured against.
BASELINES = ("paper", "constant")

#: One line per baseline, for tables.
BASELINE_LABELS: Mapping[str, str] = MappingProxyType(
    {
        "paper": f"the paper's law ({REFERENCE_VARIANT} + {PAPER_LAW}, same path and v_max)",
        "constant": (
            f"the best constant-speed {REFERENCE_VARIANT} cell (lowest bus energy of the "
            f"path's {REFERENCE_VARIANT} cells with law {', '.join(CONSTANT_SPEED_LAWS)})"
        ),
    }
)

#: Largest RMS tracking error a fair cell may have, over the paper law's [-].
FAIR_RMS_RATIO = 1.10

#: Largest max tracking error a fair cell may have, over the paper law's [-].
FAIR_MAX_RATIO = 2.0

#: Largest |saving| against the paper's law of an exact mirror of it (not a saver) [-].
MIRROR_SAVING = 1e-9

#: The breakdown's groups, in table order.
SAVING_GROUPS = ("time", "copper", "friction", "ground", "braking", "other")

#: One line per group.
GROUP_LABELS: Mapping[str, str] = MappingProxyType(
    {
        "time": "time-proportional draw: servo standby and electronics",
        "copper": "the windings' R i²",
        "friction": "viscous, Coulomb, gearbox and drive losses",
        "ground": "the drive wheels' mechanical work: turning, rolling, platform motion",
        "braking": "braking power not recovered",
        "other": "kinetic and other: the rotors' kinetic energy, the arm's mechanical work",
    }
)

#: The one term whose group depends on the actuator (drive wheels: ground; arm: other).
MECHANICAL = "mechanical"

#: Meter term → its group (the ``mechanical`` term by the actuator's role).
TERM_GROUPS: Mapping[str, str] = MappingProxyType(
    {
        "copper": "copper",
        "viscous_friction": "friction",
        "coulomb_friction": "friction",
        "gearbox": "friction",
        "drive_loss": "friction",
        "rotor_kinetic": "other",
        "braking": "braking",
        "standby": "time",
        "electronics": "time",
    }
)


class Baselines(NamedTuple):
    """The baseline cells of one path (row objects with ``scope_energy`` and ``value``).

    Attributes:
        paper: The paper law's cell, or None (not in the matrix, or failed).
        constant: The best constant-speed pinv cell, or None.
    """

    paper: Any
    constant: Any


def _completed(row: Any) -> bool:
    return row.status == "completed" and row.scope_energy(BUS) is not None


def baselines_of(rows: Sequence[Any]) -> dict[str, Baselines]:
    """Return path → its baselines, from the matrix's rows (the module docstring's rule).

    Args:
        rows: :class:`~mmqp.experiments.compare_run.CompareRow` (or alike: ``cell``,
            ``status``, ``scope_energy``).
    """
    paper: dict[str, Any] = {}
    constant: dict[str, Any] = {}
    for row in rows:
        cell = row.cell
        if cell.variant != REFERENCE_VARIANT or not _completed(row):
            continue
        if cell.speed_law == PAPER_LAW:
            paper[cell.path] = row
        elif cell.speed_law in CONSTANT_SPEED_LAWS:
            best = constant.get(cell.path)
            if best is None or row.scope_energy(BUS) < best.scope_energy(BUS):
                constant[cell.path] = row
    paths = dict.fromkeys(r.cell.path for r in rows)
    return {p: Baselines(paper.get(p), constant.get(p)) for p in paths}


def relative_savings(row: Any, base: Any) -> dict[str, float | None]:
    """Return scope → (E_base − E)/E_base of ``row`` against ``base`` (None where unknown)."""
    out: dict[str, float | None] = dict.fromkeys(SCOPES)
    if base is None or not _completed(row) or base is row:
        return out
    for scope in SCOPES:
        e_base, energy = base.scope_energy(scope), row.scope_energy(scope)
        if e_base and energy is not None:
            out[scope] = (e_base - energy) / e_base
    return out


def fair_ratio_text(ratio: float, limit: float, digits: int = 2) -> str:
    """Return ``ratio`` with ``digits`` decimals, or more where fewer would misstate its side.

    A ratio over ``limit`` never prints as the limit or below it (1.104 against 1.1 is
    ``"1.104"``, not ``"1.10"``), nor one at or under it as above; at most 6 decimals.
    """
    for places in range(digits, 7):
        text = f"{ratio:.{places}f}"
        if (float(text) > limit) == (ratio > limit):
            return text
    return f"{ratio:.6f}"


def fairness_flags(row: Any, paper: Any) -> tuple[str, ...] | None:
    """Return the errors of ``row`` that break the fairness rule against ``paper``.

    Returns:
        () for a fair cell, ``("RMS 1.23× paper", "max 2.40× paper")``-like flags for an
        unfair one, None when there is no paper cell or no error to compare.
    """
    if paper is None or row.status != "completed":
        return None
    flags = []
    for key, name, limit in (
        ("rms_error", "RMS", FAIR_RMS_RATIO),
        ("max_error", "max", FAIR_MAX_RATIO),
    ):
        mine, theirs = row.value(key), paper.value(key)
        if mine is None or theirs is None:
            return None
        if theirs > 0 and mine > limit * theirs:
            flags.append(f"{name} {fair_ratio_text(mine / theirs, limit)}× paper")
        elif theirs == 0 and mine > 0:
            flags.append(f"{name} > 0 where the paper's is 0")
    return tuple(flags)


def group_energies(energy: Mapping[str, Any], drives: frozenset[str]) -> dict[str, float]:
    """Return group → energy [J] of a metered run; the groups add up to its bus energy.

    Args:
        energy: The run summary's ``energy`` (``breakdown`` actuator → term → J and
            ``by_term``, whose ``electronics`` is the bus-level term).
        drives: Names of the actuators with a drive role (their mechanical work is
            ``ground``).
    """
    out = dict.fromkeys(SAVING_GROUPS, 0.0)
    for actuator, terms in energy["breakdown"].items():
        for term, value in terms.items():
            if term == MECHANICAL:
                group = "ground" if actuator in drives else "other"
            else:
                group = TERM_GROUPS[term]
            out[group] += float(value or 0.0)
    out[TERM_GROUPS["electronics"]] += float(energy["by_term"].get("electronics") or 0.0)
    return out


def saving_breakdown(
    energy: Mapping[str, Any], base: Mapping[str, Any], drives: frozenset[str]
) -> dict[str, float]:
    """Return group → its share (E_base,g − E_g)/E_base of the bus saving against ``base``.

    The shares add up to (E_base − E)/E_base up to rounding.

    Args:
        energy: The cell's energy summary.
        base: The baseline's energy summary.
        drives: Drive actuators' names (:func:`group_energies`).
    """
    mine, theirs = group_energies(energy, drives), group_energies(base, drives)
    total = sum(theirs.values())
    return {g: (theirs[g] - mine[g]) / total for g in SAVING_GROUPS}


class BestSavers(NamedTuple):
    """The best savers of one path against its paper law (annotated rows, or None).

    Attributes:
        fair: The largest bus saving among the fair cells (fairness ``()``).
        any: The largest bus saving among all cells, fair or not.
    """

    fair: Any
    any: Any


def best_savers(rows: Sequence[Any]) -> dict[str, BestSavers]:
    """Return path → its best savers against the paper's law, bus scope.

    Candidates are the completed cells other than the path's baselines and other than
    exact mirrors of the paper's law (|saving| ≤ :data:`MIRROR_SAVING`); of those, the
    fair one with the largest saving and the one with the largest of all. A path with
    no candidate has ``BestSavers(None, None)``.

    Args:
        rows: Annotated rows (:func:`mmqp.experiments.compare_run.annotate`).
    """
    bases = baselines_of(rows)
    chosen = {r.cell.id for base in bases.values() for r in base if r is not None}
    best: dict[str, dict[bool, Any]] = {path: {} for path in bases}
    for row in rows:
        saving = row.vs_paper.get(BUS)
        if row.cell.id in chosen or saving is None or abs(saving) <= MIRROR_SAVING:
            continue
        for fair_only in (False, True):
            if fair_only and row.fairness != ():
                continue
            held = best[row.cell.path].get(fair_only)
            if held is None or saving > held.vs_paper[BUS]:
                best[row.cell.path][fair_only] = row
    return {p: BestSavers(b.get(True), b.get(False)) for p, b in best.items()}


def headline_cells(rows: Sequence[Any]) -> tuple[Any, ...]:
    """Return the cells the intervals sample: per path its baselines and its best savers.

    The best savers are :func:`best_savers`' (the fair one and the one of all). Cells
    are returned in the rows' order.

    Args:
        rows: Annotated rows (:func:`mmqp.experiments.compare_run.annotate`).
    """
    chosen = {
        r.cell.id
        for group in (*baselines_of(rows).values(), *best_savers(rows).values())
        for r in group
        if r is not None
    }
    return tuple(r.cell for r in rows if r.cell.id in chosen)
