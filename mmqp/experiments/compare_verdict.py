"""The comparison's verdict: per path, who saved how much energy at what tracking cost.

:func:`verdict_of` reads the annotated rows (:func:`mmqp.experiments.compare_run.annotate`)
and picks nothing of its own: the reference is the path's paper-law cell
(:func:`~mmqp.experiments.compare_savings.baselines_of`), the savers are
:func:`~mmqp.experiments.compare_savings.best_savers`' (the same cells ``--uncertainty``
samples), the savings and fairness flags are the rows', the QP mirror's agreement is
:func:`~mmqp.experiments.compare_run.mirror_pairs`'. :func:`format_verdict` prints it in
at most :data:`VERDICT_WIDTH` columns, 4 lines a path, and :func:`verdict_document` is
compare.json's ``verdict`` object.

A cell **lost the path** (:func:`lost_cells`) when it failed (the reason: its error) or
its Run ended other than ``completed`` (stalled, interrupted, end of the path: the reason
says where along the distance it stopped).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any, NamedTuple

from ..energy.scopes import BUS
from .compare_plan import PAPER_LAW, REFERENCE_VARIANT
from .compare_run import CompareResult, CompareRow, MirrorPair, mirror_pairs
from .compare_savings import (
    FAIR_MAX_RATIO,
    FAIR_RMS_RATIO,
    baselines_of,
    best_savers,
    fair_ratio_text,
)

__all__ = [
    "MARKS",
    "MARK_LEGEND",
    "MIRROR_AGREEMENT",
    "VERDICT_WIDTH",
    "PathVerdict",
    "format_verdict",
    "lost_cells",
    "row_marks",
    "verdict_document",
    "verdict_of",
]

#: Widest line of the verdict, in columns.
VERDICT_WIDTH = 100

#: Largest relative energy difference at which the QP mirror "agrees" with pinv [-].
MIRROR_AGREEMENT = 1e-6

#: Marks of the table's first column: the reference and the best savers (per path).
MARKS = MappingProxyType({"paper": "=", "fair": "*", "any": "+"})

#: The marks' legend.
MARK_LEGEND = (
    "= the paper's law (the reference)  * the best fair saver  + the best saver of all\n"
    "vs paper: bus saving against the paper's law; fair: yes, or which error is over its limit"
)

#: A 5–95 % interval of a saving: (5th, 95th percentile), fractions.
Band = tuple[float, float]


class PathVerdict(NamedTuple):
    """What one path's cells say.

    Attributes:
        path: The path.
        paper: The paper law's row (pinv + roc), or None.
        fair: The best fair saver's row, or None.
        best: The best saver's row of all cells, fair or not, or None.
        mirror: The path's pinv/qp pairs, one per speed law.
    """

    path: str
    paper: CompareRow | None
    fair: CompareRow | None
    best: CompareRow | None
    mirror: tuple[MirrorPair, ...]


def verdict_of(result: CompareResult) -> list[PathVerdict]:
    """Return one :class:`PathVerdict` per path, in the matrix's order."""
    rows = result.rows
    bases, savers, pairs = baselines_of(rows), best_savers(rows), mirror_pairs(rows)
    return [
        PathVerdict(
            path,
            bases[path].paper,
            savers[path].fair,
            savers[path].any,
            tuple(p for p in pairs if p.path == path),
        )
        for path in bases
    ]


def row_marks(result: CompareResult) -> dict[str, str]:
    """Return cell id → its mark (:data:`MARKS`): the paper law, best fair saver, best saver."""
    marks: dict[str, str] = {}
    for path, base in baselines_of(result.rows).items():
        if base.paper is not None:
            marks[base.paper.cell.id] = MARKS["paper"]
        savers = best_savers(result.rows)[path]
        for kind in ("any", "fair"):  # the fair mark wins when one cell is both
            row = getattr(savers, kind)
            if row is not None:
                marks[row.cell.id] = MARKS[kind]
    return marks


def lost_cells(result: CompareResult) -> list[tuple[CompareRow, str]]:
    """Return (row, reason) of every cell that lost its path (the module docstring)."""
    out = []
    for row in result.rows:
        if row.status != "completed":
            out.append((row, f"failed: {row.error or 'no error given'}"))
            continue
        status = row.value("status_run")
        if status not in (None, "completed"):
            done, goal = row.value("distance"), row.cell.scenario.distance
            where = f" at {done:.2f} of {goal:g} m" if done is not None and goal else ""
            out.append((row, f"{status}{where}"))
    return out


def _ratio(row: CompareRow, paper: CompareRow, key: str) -> float | None:
    mine, theirs = row.value(key), paper.value(key)
    if mine is None or not theirs:
        return None
    return float(mine) / float(theirs)


def _cost(row: CompareRow, paper: CompareRow) -> str:
    """Tracking cost against the paper law: ``RMS 1.05×, max 1.20×``."""
    rms, peak = _ratio(row, paper, "rms_error"), _ratio(row, paper, "max_error")
    limits = (("RMS", rms, FAIR_RMS_RATIO), ("max", peak, FAIR_MAX_RATIO))
    parts = [f"{n} {fair_ratio_text(v, limit)}×" for n, v, limit in limits if v is not None]
    return ", ".join(parts) or "error unknown"


def _saving(row: CompareRow, bands: Mapping[str, Band]) -> str:
    saving = row.vs_paper.get(BUS) or 0.0
    text = f"saves {100 * saving:.2f} %" if saving > 0 else f"uses {-100 * saving:.2f} % more"
    band = bands.get(row.cell.id)
    if band is not None:
        text += f" [{100 * band[0]:+.2f}, {100 * band[1]:+.2f}]"
    return text


def _name(row: CompareRow) -> str:
    return f"{row.cell.variant} + {row.cell.speed_law}"


def _laws(pairs: Sequence[MirrorPair]) -> str:
    return f"{len(pairs)} law{'s' if len(pairs) > 1 else ''}"


def _mirror(pairs: Sequence[MirrorPair]) -> str:
    """``agrees with pinv to 5.7e-16 in energy (3 laws, no bound active)``, and the rest."""
    if not pairs:
        return "no qp and pinv cells to compare"
    free = [p for p in pairs if not p.active]
    active = [p for p in pairs if p.active]
    worst_free = max((p.difference for p in free), default=0.0)
    worst_active = max((p.difference for p in active), default=0.0)
    word = "agrees with" if worst_free <= MIRROR_AGREEMENT else "differs from"
    if not active:
        return f"{word} pinv to {worst_free:.1e} in energy ({_laws(free)}, no bound active)"
    if not free:
        laws = _laws(active)
        return f"differs from pinv by {worst_active:.1e} in energy ({laws}, a bound active)"
    return (
        f"{word} pinv to {worst_free:.0e} ({_laws(free)}, no bound); "
        f"{worst_active:.0e} ({_laws(active)}, a bound active)"
    )


def _path_lines(v: PathVerdict, bands: Mapping[str, Band]) -> list[str]:
    paper = v.paper
    if paper is None:
        return [f"{v.path}: no paper-law cell ({REFERENCE_VARIANT} + {PAPER_LAW}): no saving"]
    energy, per_metre = paper.value("energy"), paper.value("energy_per_metre")
    rms, peak = paper.value("rms_error"), paper.value("max_error")
    head = f"{v.path}: paper law {REFERENCE_VARIANT} + {PAPER_LAW}"
    if energy is not None:
        head += f" {energy:.1f} J ({per_metre:.2f} J/m)"
    if rms is not None and peak is not None:
        head += f", RMS {1e3 * rms:.3f} mm, max {1e3 * peak:.3f} mm"
    lines = [head]
    if v.fair is None:
        lines.append("  best fair saver: none (no fair cell other than the baselines)")
    else:
        none = "none saves; " if (v.fair.vs_paper.get(BUS) or 0.0) <= 0 else ""
        fair = f"{none}{_name(v.fair)} {_saving(v.fair, bands)}, {_cost(v.fair, paper)}"
        lines.append(f"  best fair saver: {fair}")
    if v.best is None or v.best is v.fair:
        lines.append("  best of all:     the same cell" if v.best else "  best of all:     none")
    else:
        cost = _cost(v.best, paper)
        line = f"  best of all:     {_name(v.best)} {_saving(v.best, bands)}, {cost}"
        if v.best.fairness:
            line += " (unfair)"
        lines.append(line)
    lines.append(f"  QP mirror (qp):  {_mirror(v.mirror)}")
    return lines


#: Longest reason of a lost cell in the verdict (the notes have it whole).
_REASON_WIDTH = 48

#: Lines the lost cells may take in the verdict.
_LOST_LINES = 2


def _lost_lines(lost: Sequence[tuple[CompareRow, str]]) -> list[str]:
    """``lost the path: <id> <reason>; ...`` in at most :data:`_LOST_LINES` lines."""
    if not lost:
        return ["lost the path: none (every cell covered its distance)"]
    items = [f"{row.cell.id} {_clip(why, _REASON_WIDTH)}" for row, why in lost]
    lines = [f"lost the path ({len(lost)}): {items[0]}"]
    for k, item in enumerate(items[1:], start=1):
        if len(lines[-1]) + 2 + len(item) <= VERDICT_WIDTH:
            lines[-1] += f"; {item}"
        elif len(lines) < _LOST_LINES:
            lines.append(f"  {item}")
        else:
            more = f"; {len(items) - k} more in the notes"
            lines[-1] = _clip(lines[-1], VERDICT_WIDTH - len(more)) + more
            break
    return lines


def _clip(line: str, width: int = VERDICT_WIDTH) -> str:
    return line if len(line) <= width else line[: width - 1] + "…"


def format_verdict(
    result: CompareResult, bands: Mapping[str, Band] | None = None, details: str | None = None
) -> str:
    """Return the verdict: a heading, 4 lines a path, the lost cells, where the details are.

    Args:
        result: The annotated matrix.
        bands: Cell id → the 5–95 % interval of its bus saving against the paper's law
            (``--uncertainty``), or None.
        details: Where the details are (default: the result's folder's files).
    """
    bands = bands or {}
    lines = [
        f"verdict: bus energy against the paper's law per path; fair: RMS ≤ {FAIR_RMS_RATIO:g}× "
        f"and max ≤ {FAIR_MAX_RATIO:g}× its error"
    ]
    for v in verdict_of(result):
        lines += _path_lines(v, bands)
    lines += _lost_lines(lost_cells(result))
    if bands:
        lines.append("[a, b]: the saving's 5-95 % interval over the estimated constants' samples")
    if details is None:
        details = (
            f"details: the table below; every column in {result.folder}/compare.txt, "
            "compare.csv, report.html"
        )
    lines.append(details)
    return "\n".join(_clip(line) for line in lines)


def _cell(row: CompareRow | None, paper: CompareRow | None, bands: Mapping[str, Band]) -> Any:
    if row is None:
        return None
    band = bands.get(row.cell.id)
    out: dict[str, Any] = {
        "id": row.cell.id,
        "variant": row.cell.variant,
        "speed_law": row.cell.speed_law,
        "saving_vs_paper_law": row.vs_paper.get(BUS),
        "saving_interval_5_95": list(band) if band is not None else None,
        "fairness_flags": None if row.fairness is None else list(row.fairness),
    }
    if paper is not None:
        out["rms_error_over_paper"] = _ratio(row, paper, "rms_error")
        out["max_error_over_paper"] = _ratio(row, paper, "max_error")
    return out


def verdict_document(
    result: CompareResult, bands: Mapping[str, Band] | None = None
) -> dict[str, Any]:
    """Return compare.json's ``verdict``: per path the reference, savers, mirror; lost cells."""
    bands = bands or {}
    paths = {}
    for v in verdict_of(result):
        paths[v.path] = {
            "paper_law": None if v.paper is None else v.paper.cell.id,
            "best_fair_saver": _cell(v.fair, v.paper, bands),
            "best_saver": _cell(v.best, v.paper, bands),
            "qp_mirror": [p._asdict() for p in v.mirror],
        }
    return {
        "scope": BUS,
        "fairness": {"rms_ratio": FAIR_RMS_RATIO, "max_ratio": FAIR_MAX_RATIO},
        "paths": paths,
        "lost": [{"id": r.cell.id, "reason": why} for r, why in lost_cells(result)],
        "text": format_verdict(result, bands).splitlines(),
    }
