"""Uncertainty of every saving over the estimated constants' ranges.

The **factors** are the actuator table's ``[estimated]`` entries (:mod:`mmqp.actuators.estimates`):
one per entry, so ``actuators.*.rotor_inertia`` is one uncertainty about the motor class
that moves every servo's constant by the same share of its own range. Each factor's
position u ∈ [0, 1] in its range is drawn by a seeded Latin hypercube
(:class:`scipy.stats.qmc.LatinHypercube`); sample i is written as a parameter set of
absolute values (:mod:`mmqp.actuators.param_sets`: ``samples/s<i>.toml``) and the whole matrix is
re-run with it on the cell engine (:func:`mmqp.experiments.runner.run_cells`: local
processes, or a Dask cluster). The samples replace the base scenario's parameter set.

For every cell and meter scope (:mod:`mmqp.energy.scopes`) the saving against the reference
cell of the same sample gives N values; :func:`saving_statistics` reports their median,
5 % and 95 % percentiles (linear interpolation, :func:`numpy.percentile`), the share of
samples whose saving has the sign of the **nominal** saving (the matrix at the table's
own values), and the factors that drive it: Spearman's rank correlation between the
factor's positions and the savings (a factor with a zero-width range has none). The
reference cells, and cells whose saving stays below :data:`ZERO_SAVING` in every sample
(exact mirrors of the reference), are left out.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from ..actuators.table import ActuatorTable
from ..checks import reject
from ..energy.scopes import HEADLINE_SCOPE, SCOPES
from ..errors import ConfigError
from ..files.atomic import atomic_write
from .compare_plan import REFERENCE_VARIANT, CompareCell
from .compare_run import CompareRow, row_of, savings_of
from .compare_savings import baselines_of, relative_savings
from .runner import Task, run_cells

__all__ = [
    "DRIVER_COUNT",
    "QUICK_SAMPLES",
    "UNCERTAINTY_FORMAT",
    "ZERO_SAVING",
    "Factor",
    "SavingStatistics",
    "UncertaintyResult",
    "factors_of",
    "latin_hypercube",
    "run_uncertainty",
    "sample_values",
    "saving_statistics",
    "spearman",
    "uncertainty_document",
    "write_sample",
]

#: Identifies uncertainty.json.
UNCERTAINTY_FORMAT = "mmqp-uncertainty"

#: Samples of ``--uncertainty-quick``.
QUICK_SAMPLES = 8

#: Drivers reported per saving (largest |ρ| first).
DRIVER_COUNT = 3

#: Folder of the sample parameter sets inside the output folder.
SAMPLES_FOLDER = "samples"

#: Largest |saving| still read as none (an exact mirror of the reference cell) [-].
ZERO_SAVING = 1e-9

#: Percentiles of the reported interval [%].
PERCENTILES = (5.0, 95.0)


@dataclass(frozen=True)
class Factor:
    """One uncertain input: an ``[estimated]`` entry of the actuator table.

    Attributes:
        entry: The entry's key (a dotted name, or a pattern with ``*``).
        low: Low end [constant's unit] (a pattern: the first matched constant's).
        high: High end, ≥ low.
        pattern: True when the entry matches several constants (one position moves each
            by the same share of its own range).
    """

    entry: str
    low: float
    high: float
    pattern: bool


def factors_of(table: ActuatorTable) -> tuple[Factor, ...]:
    """Return one factor per independent ``[estimated]`` entry of ``table``, in file order.

    Of two entries that oppose each other only the first is a factor; the second follows
    it (position 1 − u).
    """
    out: dict[str, Factor] = {}
    for e in table.estimates:
        if e.entry not in out and e.opposes not in out:
            out[e.entry] = Factor(e.entry, e.low, e.high, "*" in e.entry)
    return tuple(out.values())


def sample_values(
    table: ActuatorTable, factors: Sequence[Factor], u: np.ndarray
) -> dict[str, float]:
    """Return dotted constant name → absolute value for one sample's positions ``u``.

    Args:
        table: The actuator table.
        factors: Its factors (:func:`factors_of`).
        u: (len(factors),) positions in [0, 1].
    """
    column = {f.entry: j for j, f in enumerate(factors)}
    out = {}
    for e in table.estimates:
        if e.entry in column:
            position = float(u[column[e.entry]])
        else:
            position = 1.0 - float(u[column[e.opposes]])
        value = e.low + position * e.width
        out[e.name] = min(max(value, e.low), e.high)
    return out


def latin_hypercube(n_factors: int, samples: int, seed: int) -> np.ndarray:
    """Return (samples, n_factors) positions in [0, 1), one stratum per sample and factor."""
    from scipy.stats import qmc

    return np.asarray(qmc.LatinHypercube(d=n_factors, seed=seed).random(samples))


@dataclass(frozen=True)
class SavingStatistics:
    """What N samples say about one saving (fractions, not percent).

    Attributes:
        nominal: The saving at the table's own values (None if not computed).
        median: Median over the samples.
        p05: 5th percentile.
        p95: 95th percentile.
        same_sign: Share of samples whose saving has the nominal's sign (of the median
            when there is no nominal), in [0, 1].
        samples: The number of samples with a saving.
        drivers: (factor entry, Spearman ρ) of the strongest factors, largest |ρ| first;
            ρ is None for a factor that did not vary.
    """

    nominal: float | None
    median: float
    p05: float
    p95: float
    same_sign: float
    samples: int
    drivers: tuple[tuple[str, float | None], ...]


def spearman(x: np.ndarray, y: np.ndarray) -> float | None:
    """Spearman's rank correlation of two (N,) arrays; None if either is constant or N < 3."""
    if np.ptp(x) == 0.0 or np.ptp(y) == 0.0 or len(x) < 3:
        return None
    from scipy.stats import spearmanr

    rho = float(spearmanr(x, y).statistic)
    return rho if math.isfinite(rho) else None


def saving_statistics(
    values: Sequence[float],
    positions: np.ndarray,
    factors: Sequence[Factor],
    nominal: float | None = None,
) -> SavingStatistics:
    """Summarise the savings of N samples.

    Args:
        values: (N,) the saving of each sample.
        positions: (N, d) each sample's factor positions.
        factors: The d factors.
        nominal: The saving at the table's own values, or None.

    Raises:
        ConfigError: No sample, or shapes that do not match.
    """
    v = np.asarray(values, dtype=float)
    if v.size == 0 or positions.shape != (v.size, len(factors)):
        raise ConfigError(
            f"samples = {v.size} with positions {positions.shape} is not accepted; accepted: "
            f"at least one saving and an (N, {len(factors)}) array of positions"
        )
    median = float(np.median(v))
    p05, p95 = (float(p) for p in np.percentile(v, PERCENTILES))
    sign = np.sign(nominal if nominal is not None else median)
    rhos = [(f.entry, spearman(positions[:, j], v)) for j, f in enumerate(factors)]
    rhos.sort(key=lambda item: -abs(item[1]) if item[1] is not None else 1.0)
    return SavingStatistics(
        nominal=nominal,
        median=median,
        p05=p05,
        p95=p95,
        same_sign=float(np.mean(np.sign(v) == sign)),
        samples=int(v.size),
        drivers=tuple(rhos[:DRIVER_COUNT]),
    )


@dataclass(frozen=True)
class UncertaintyResult:
    """The matrix over N samples of the estimated constants.

    Attributes:
        factors: The factors, in column order of ``positions``.
        positions: (N, d) positions of each sample.
        seed: The Latin hypercube's seed.
        savings: Cell id → scope → (N,) saving per sample (NaN where none).
        statistics: Cell id → scope → the saving's statistics (cells with savings only).
        wall_time: Wall time of the samples' cells [s].
        failed: Ids ``<sample>/<cell>`` of cells that failed.
        baselines: Cell id → baseline (``paper``, ``constant``,
            :mod:`~mmqp.experiments.compare_savings`) → scope → the statistics of the
            saving against that baseline of the same sample (cells with one only).
    """

    factors: tuple[Factor, ...]
    positions: np.ndarray
    seed: int
    savings: Mapping[str, Mapping[str, np.ndarray]]
    statistics: Mapping[str, Mapping[str, SavingStatistics]]
    wall_time: float
    failed: tuple[str, ...]
    baselines: Mapping[str, Mapping[str, Mapping[str, SavingStatistics]]] = field(
        default_factory=dict
    )


def write_sample(
    folder: FilePath, i: int, table: ActuatorTable, factors: Sequence[Factor], u: np.ndarray
) -> str:
    """Write sample i as a parameter set of absolute values, one per estimated constant."""
    path = folder / SAMPLES_FOLDER / f"s{i:03d}.toml"
    lines = [f"# Latin-hypercube sample {i} of the estimated constants", "[values]"]
    values = sample_values(table, factors, u)
    lines += [f'"{name}" = {value!r}' for name, value in values.items()]
    with atomic_write(path) as handle:
        handle.write("\n".join(lines) + "\n")
    return str(path.resolve())


def _statistics(
    cells: Sequence[CompareCell],
    savings: Mapping[str, Mapping[str, np.ndarray]],
    positions: np.ndarray,
    factors: Sequence[Factor],
    nominal: Mapping[str, CompareRow],
) -> dict[str, dict[str, SavingStatistics]]:
    out: dict[str, dict[str, SavingStatistics]] = {}
    for cell in cells:
        for scope in SCOPES:
            v = savings[cell.id][scope]
            ok = np.isfinite(v)
            mirror = ok.any() and bool(np.all(np.abs(v[ok]) < ZERO_SAVING))
            if not ok.any() or cell.variant == REFERENCE_VARIANT or mirror:
                continue
            row = nominal.get(cell.id)
            base = row.savings.get(scope) if row is not None else None
            stats = saving_statistics(v[ok], positions[ok], factors, base)
            out.setdefault(cell.id, {})[scope] = stats
    return out


def run_uncertainty(
    cells: Sequence[CompareCell],
    folder: str | os.PathLike[str],
    table: ActuatorTable,
    samples: int,
    *,
    seed: int = 0,
    nominal: Sequence[CompareRow] = (),
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> UncertaintyResult:
    """Re-run the matrix over ``samples`` Latin-hypercube samples of the estimated constants.

    Args:
        cells: The matrix (:func:`mmqp.experiments.compare_plan.compare_plan`).
        folder: Output folder (the sample parameter sets go to ``samples/``).
        table: The robot's actuator table (its ``[estimated]`` entries are the factors).
        samples: N, ≥ 2.
        seed: Seed of the Latin hypercube.
        nominal: The matrix's rows at the table's own values (for the same-sign share).
        workers: Local worker processes (default: one per CPU).
        scheduler: Dask scheduler address, or None.
        progress: Called with (cells done, cells in all).

    Raises:
        ConfigError: Fewer than 2 samples, or a table with no estimated constant.
    """
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 2:
        raise reject("uncertainty", samples, "an integer ≥ 2 (samples)", error=ConfigError)
    n = samples
    factors = factors_of(table)
    if not factors:
        raise ConfigError(
            "uncertainty: the actuator table has no [estimated] constant; accepted: a table "
            "whose estimated constants carry ranges (mmqp params lists them)"
        )
    out = FilePath(folder)
    positions = latin_hypercube(len(factors), n, seed)
    files = [write_sample(out, i, table, factors, positions[i]) for i in range(n)]
    tasks = [Task(c.scenario.replace(params=f).to_dict(), None) for f in files for c in cells]
    rows: dict[int, CompareRow] = {}
    start = time.perf_counter()
    for outcome in run_cells(tasks, workers=workers, scheduler=scheduler):
        rows[outcome.index] = row_of(cells[outcome.index % len(cells)], outcome.row)
        if progress is not None:
            progress(len(rows), len(tasks))
    wall = time.perf_counter() - start
    savings = {c.id: {s: np.full(n, np.nan) for s in SCOPES} for c in cells}
    against: dict[str, dict[str, dict[str, np.ndarray]]] = {}
    failed = []
    for i in range(n):
        group = savings_of([rows[i * len(cells) + j] for j in range(len(cells))])
        _baseline_savings(group, i, n, against)
        for row in group:
            if row.status != "completed":
                failed.append(f"s{i:03d}/{row.cell.id}")
            for scope, value in row.savings.items():
                if value is not None:
                    savings[row.cell.id][scope][i] = value
    by_id = {r.cell.id: r for r in nominal}
    return UncertaintyResult(
        factors=factors,
        positions=positions,
        seed=seed,
        savings=savings,
        statistics=_statistics(cells, savings, positions, factors, by_id),
        wall_time=wall,
        failed=tuple(failed),
        baselines=_baseline_statistics(against, positions, factors, by_id),
    )


def _baseline_savings(
    group: Sequence[CompareRow], i: int, n: int, out: dict[str, dict[str, dict[str, np.ndarray]]]
) -> None:
    """Record sample i's savings against its own baselines into ``out`` (cell → basis → scope)."""
    bases = baselines_of(group)
    for row in group:
        for basis, base in bases[row.cell.path]._asdict().items():
            for scope, value in relative_savings(row, base).items():
                if value is None:
                    continue
                cell = out.setdefault(row.cell.id, {}).setdefault(basis, {})
                cell.setdefault(scope, np.full(n, np.nan))[i] = value


def _baseline_statistics(
    against: Mapping[str, Mapping[str, Mapping[str, np.ndarray]]],
    positions: np.ndarray,
    factors: Sequence[Factor],
    nominal: Mapping[str, CompareRow],
) -> dict[str, dict[str, dict[str, SavingStatistics]]]:
    out: dict[str, dict[str, dict[str, SavingStatistics]]] = {}
    for cell, bases in against.items():
        row = nominal.get(cell)
        for basis, scopes in bases.items():
            reference = (row.vs_paper if basis == "paper" else row.vs_constant) if row else {}
            for scope, values in scopes.items():
                ok = np.isfinite(values)
                stats = saving_statistics(values[ok], positions[ok], factors, reference.get(scope))
                out.setdefault(cell, {}).setdefault(basis, {})[scope] = stats
    return out


def _stats_json(s: SavingStatistics) -> dict[str, Any]:
    return {
        "nominal": s.nominal,
        "median": s.median,
        "p05": s.p05,
        "p95": s.p95,
        "same_sign_share": s.same_sign,
        "samples": s.samples,
        "drivers": [{"factor": f, "spearman": rho} for f, rho in s.drivers],
    }


def uncertainty_document(result: UncertaintyResult) -> dict[str, Any]:
    """Return uncertainty.json's content (savings as fractions, not percent)."""
    return {
        "format": UNCERTAINTY_FORMAT,
        "version": 1,
        "method": "Latin hypercube over the [estimated] ranges; Spearman rank correlation",
        "headline_scope": HEADLINE_SCOPE,
        "seed": result.seed,
        "samples": int(result.positions.shape[0]),
        "wall_time_s": result.wall_time,
        "failed": list(result.failed),
        "factors": [
            {"entry": f.entry, "low": f.low, "high": f.high, "pattern": f.pattern}
            for f in result.factors
        ],
        "positions": result.positions.tolist(),
        "cells": {
            cell: {scope: _stats_json(s) for scope, s in scopes.items()}
            for cell, scopes in result.statistics.items()
        },
        "against_baselines": {
            cell: {
                basis: {scope: _stats_json(s) for scope, s in scopes.items()}
                for basis, scopes in bases.items()
            }
            for cell, bases in result.baselines.items()
        },
    }
