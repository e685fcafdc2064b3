"""Sweep specs: a TOML file naming a base scenario and the values to vary, and its cells.

A sweep spec is a TOML file::

    [sweep]
    name = "gains"            # optional label
    samples = 16              # number of random samples (needed with [random])
    seed = 7                  # seed of the random samples

    [base]                    # the scenario every cell starts from: the keys and
    plant = "kinematic"       # tables of a scenario file (see mmqp.config)
    distance = 10.0

    [grid]                    # every combination of these values (a cartesian product)
    k = [0.5, 1.0, 2.0]
    weights = ["identity", "platform"]

    [random]                  # seeded samples; each sample is crossed with the grid
    v_max = { uniform = [0.2, 0.6] }        # low, high (floats)
    T0 = { loguniform = [0.02, 0.1] }       # low > 0, high
    seed = { integers = [0, 100] }          # low, high, both included
    solver = { choice = ["daqp", "osqp"] }  # one of the listed values

Keys of ``[grid]`` and ``[random]`` are the Scenario's field names (any of
them). A spec needs at least one of the two tables. :func:`load_sweep_spec`
reads and checks a spec; :meth:`SweepSpec.cells` expands it to its cells, each
one Scenario with its stable key (:func:`mmqp.experiments.keys.cell_key`).
"""

from __future__ import annotations

import itertools
import logging
import math
import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from ..checks import check_integer, reject
from ..config import SCENARIO_KEYS, check_value, parse_scenario_fields, read_toml, resolve_path
from ..errors import ConfigError
from ..scenario import Scenario
from .keys import cell_key

__all__ = [
    "DISTRIBUTIONS",
    "MAX_CELLS",
    "SPEC_TABLES",
    "SWEEP_KEYS",
    "Cell",
    "Distribution",
    "SweepSpec",
    "jsonable",
    "load_sweep_spec",
    "short_value",
]

logger = logging.getLogger(__name__)

#: Random distributions a ``[random]`` key may name.
DISTRIBUTIONS = ("uniform", "loguniform", "integers", "choice")

#: Keys of the ``[sweep]`` table.
SWEEP_KEYS = ("name", "samples", "seed")

#: Tables of a spec.
SPEC_TABLES = ("sweep", "base", "grid", "random")

#: Most cells one spec may expand to (checked before any cell is built).
MAX_CELLS = 100_000


@dataclass(frozen=True)
class Distribution:
    """A seeded random choice of one scenario key's value.

    Attributes:
        kind: ``uniform`` (low, high), ``loguniform`` (low > 0, high), ``integers``
            (low, high, both included) or ``choice`` (the values).
        args: The bounds or the values.
    """

    kind: str
    args: tuple[Any, ...]

    def sample(self, rng: np.random.Generator) -> Any:
        """Draw one value with ``rng``."""
        if self.kind == "uniform":
            return float(rng.uniform(self.args[0], self.args[1]))
        if self.kind == "loguniform":
            low, high = math.log(self.args[0]), math.log(self.args[1])
            return float(math.exp(rng.uniform(low, high)))
        if self.kind == "integers":
            return int(rng.integers(self.args[0], self.args[1], endpoint=True))
        return self.args[int(rng.integers(len(self.args)))]


@dataclass(frozen=True)
class Cell:
    """One scenario of a sweep.

    Attributes:
        index: Position in the spec's expansion (0-based).
        key: Stable hash of the scenario (:func:`cell_key`).
        scenario: The scenario.
        values: (key, value) pairs the spec varied for this cell, in spec order.
    """

    index: int
    key: str
    scenario: Scenario
    values: tuple[tuple[str, Any], ...]

    @property
    def label(self) -> str:
        """The varied values as ``k=v`` text."""
        return ", ".join(f"{k}={short_value(v)}" for k, v in self.values) or "base"


def short_value(value: Any) -> str:
    """Return a value as short text for labels (floats to 4 significant digits)."""
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(short_value(v) for v in value) + "]"
    return str(value)


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep spec (see the module docstring).

    Attributes:
        name: Label of the sweep.
        base: The base scenario's fields (only those the spec sets).
        grid: (key, values) pairs of the grid, in spec order.
        random: (key, distribution) pairs, in spec order.
        samples: Number of random samples (0 without ``[random]``).
        seed: Seed of the random samples.
        origin: The spec file (for messages).
    """

    name: str
    base: Mapping[str, Any]
    grid: tuple[tuple[str, tuple[Any, ...]], ...] = ()
    random: tuple[tuple[str, Distribution], ...] = ()
    samples: int = 0
    seed: int = 0
    origin: str = "<spec>"

    def __post_init__(self) -> None:
        if not self.grid and not self.random:
            raise ConfigError(
                f"{self.origin}: the spec varies nothing; add a [grid] table (lists of values) "
                "or a [random] table (distributions) over scenario keys"
            )
        if self.random and self.samples < 1:
            raise reject(
                "samples",
                self.samples,
                "an integer >= 1 with a [random] table",
                error=ConfigError,
                where=f"{self.origin}: [sweep] ",
            )
        if self.cell_count > MAX_CELLS:
            sizes = " x ".join(str(len(v)) for _, v in self.grid)
            if self.random:
                sizes = f"{sizes} x {self.samples} samples" if sizes else f"{self.samples} samples"
            raise reject(
                "cells",
                self.cell_count,
                f"at most MAX_CELLS = {MAX_CELLS} cells per spec ({sizes}); split the sweep "
                "or lower samples",
                error=ConfigError,
                where=f"{self.origin}: ",
            )

    @property
    def cell_count(self) -> int:
        """Cells the spec expands to before repeats are dropped (computed, not built)."""
        return math.prod(len(v) for _, v in self.grid) * (self.samples if self.random else 1)

    def cells(self) -> tuple[Cell, ...]:
        """Expand the spec: every random sample crossed with every grid point.

        Raises:
            ConfigError: A cell's scenario is invalid (the message names the cell's values).
        """
        return tuple(self.iter_cells())

    def _draws(self) -> Iterator[tuple[tuple[str, Any], ...]]:
        if not self.random:
            yield ()
            return
        rng = np.random.default_rng(self.seed)
        for _ in range(self.samples):
            yield tuple((k, dist.sample(rng)) for k, dist in self.random)

    def iter_cells(self) -> Iterator[Cell]:
        """Yield the cells one by one, as :meth:`cells` lists them (lazily)."""
        base = Scenario(**self.base)
        grid_keys = [k for k, _ in self.grid]
        seen: dict[str, int] = {}
        count = 0
        for drawn in self._draws():
            for point in itertools.product(*(values for _, values in self.grid)):
                values = tuple(zip(grid_keys, point, strict=True)) + drawn
                try:
                    scenario = base.replace(**dict(values))
                except ConfigError as exc:
                    label = ", ".join(f"{k}={short_value(v)}" for k, v in values)
                    raise ConfigError(f"{self.origin}: cell ({label}): {exc}") from exc
                key = cell_key(scenario)
                if key in seen:
                    logger.warning(
                        "cell %d repeats cell %d (same scenario); run once", count, seen[key]
                    )
                    continue
                seen[key] = count
                yield Cell(count, key, scenario, values)
                count += 1

    def to_dict(self) -> dict[str, Any]:
        """Return the spec as JSON-ready data."""
        return {
            "name": self.name,
            "base": jsonable(dict(self.base)),
            "grid": {k: jsonable(list(v)) for k, v in self.grid},
            "random": {k: {d.kind: jsonable(list(d.args))} for k, d in self.random},
            "samples": self.samples,
            "seed": self.seed,
            "origin": self.origin,
        }


def jsonable(value: Any) -> Any:
    """Return ``value`` with every tuple turned into a list, recursively (JSON-ready)."""
    if isinstance(value, tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, list):
        return [jsonable(v) for v in value]
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    return value


def load_sweep_spec(path: str | os.PathLike[str]) -> SweepSpec:
    """Read and validate a sweep spec.

    Raises:
        ConfigError: Malformed TOML, an unknown table or key, a value of the wrong type
            or out of range; the message names the file, the table and key, and what
            is accepted.
    """
    data, text = read_toml(path)
    origin = str(path)
    _check_tables(data, origin)
    name, samples, seed = _sweep_table(data.get("sweep", {}), path, origin)
    folder = FilePath(os.fspath(path)).parent
    base = parse_scenario_fields(
        data.get("base", {}), origin=origin, text=text, base_dir=folder, table="base"
    )
    if "path" in base:
        check_path_file(base["path"], f"{origin}: [base] ")
    try:
        Scenario(**base)
    except ConfigError as exc:
        raise ConfigError(f"{origin}: [base] {exc}") from exc
    grid = _grid(data.get("grid", {}), origin, folder)
    random = _random(data.get("random", {}), dict(grid), origin, folder)
    return SweepSpec(
        name=name,
        base=base,
        grid=grid,
        random=random,
        samples=samples if random else 0,
        seed=seed,
        origin=origin,
    )


def _check_tables(data: Mapping[str, Any], origin: str) -> None:
    for table in data:
        if table not in SPEC_TABLES:
            raise ConfigError(
                f"{origin}: table or key {table!r} is not accepted; accepted: the tables "
                f"{', '.join(f'[{t}]' for t in SPEC_TABLES)}"
            )
        if not isinstance(data[table], dict):
            raise reject(
                table, data[table], f"a table [{table}]", error=ConfigError, where=f"{origin}: "
            )


def _sweep_table(
    head: Mapping[str, Any], path: str | os.PathLike[str], origin: str
) -> tuple[str, int, int]:
    """Return the ``[sweep]`` table's name, samples and seed (checked)."""
    where = f"{origin}: [sweep] "
    for key in head:
        if key not in SWEEP_KEYS:
            raise ConfigError(
                f"{where}key {key!r} is not accepted; accepted: {', '.join(SWEEP_KEYS)}"
            )
    name = head.get("name", FilePath(os.fspath(path)).stem)
    if not isinstance(name, str) or not _confined(name):
        raise reject(
            "name",
            name,
            "a folder name inside sweeps/: not empty, no slash or backslash, not '.' or '..'",
            error=ConfigError,
            where=where,
        )
    samples = check_integer("samples", head.get("samples", 0), 0, error=ConfigError, where=where)
    seed = check_integer("seed", head.get("seed", 0), 0, error=ConfigError, where=where)
    return name, samples, seed


def _confined(name: str) -> bool:
    """Whether ``name`` is one folder name (it cannot leave the sweeps folder)."""
    return bool(name.strip()) and name not in (".", "..") and not any(c in name for c in "/\\:\0")


def check_path_file(value: Any, where: str) -> Any:
    """Refuse a path that is neither a preset name nor an existing file (up front)."""
    from ..path.presets import PRESET_NAMES

    if isinstance(value, str) and value not in PRESET_NAMES and not os.path.isfile(value):
        raise reject(
            "path",
            value,
            "a path preset name (`mmqp presets`) or an existing CSV/NPY file (relative to "
            "the spec's folder or the working directory)",
            error=ConfigError,
            where=where,
        )
    return value


def _grid(
    table: Mapping[str, Any], origin: str, folder: FilePath
) -> tuple[tuple[str, tuple[Any, ...]], ...]:
    where = f"{origin}: [grid] "
    grid = []
    for key, values in table.items():
        _check_sweep_key(key, where)
        if not isinstance(values, list) or not values:
            raise reject(
                key, values, f"a non-empty list of values of {key}", error=ConfigError, where=where
            )
        grid.append((key, tuple(_check_item(key, v, where, folder) for v in values)))
    return tuple(grid)


def _random(
    table: Mapping[str, Any], grid: Mapping[str, Any], origin: str, folder: FilePath
) -> tuple[tuple[str, Distribution], ...]:
    where = f"{origin}: [random] "
    random = []
    for key, spec in table.items():
        _check_sweep_key(key, where)
        if key in grid:
            raise ConfigError(f"{where}{key} is also in [grid]; vary each key in one table")
        random.append((key, _distribution(key, spec, where, folder)))
    return tuple(random)


def _check_sweep_key(key: str, where: str) -> None:
    if key not in SCENARIO_KEYS:
        raise ConfigError(
            f"{where}scenario key {key!r} is not accepted; accepted: {', '.join(SCENARIO_KEYS)}"
        )


def _check_item(key: str, value: Any, where: str, folder: FilePath | None = None) -> Any:
    checked = check_value(key, value, where)
    if key == "path":
        checked = check_path_file(resolve_path(checked, folder), where)
    try:
        Scenario().replace(**{key: checked})
    except ConfigError as exc:
        message = str(exc)
        if "distance [m] or duration" in message:  # a None on its own is fine in a cell
            return checked
        raise ConfigError(f"{where}{message}") from exc
    return checked


def _distribution(key: str, spec: Any, where: str, folder: FilePath | None = None) -> Distribution:
    accepted = (
        f"an inline table with one of {', '.join(DISTRIBUTIONS)}, e.g. "
        f"{key} = {{ uniform = [low, high] }}"
    )
    if not isinstance(spec, dict) or len(spec) != 1 or next(iter(spec)) not in DISTRIBUTIONS:
        raise reject(key, spec, accepted, error=ConfigError, where=where)
    kind, args = next(iter(spec.items()))
    name = f"{key}.{kind}"
    if not isinstance(args, list) or not args:
        raise reject(name, args, "a non-empty list", error=ConfigError, where=where)
    if kind == "choice":
        return Distribution(kind, tuple(_check_item(key, v, where, folder) for v in args))
    numeric = all(isinstance(a, (int, float)) and not isinstance(a, bool) for a in args)
    if len(args) != 2 or not numeric or not args[0] <= args[1]:
        raise reject(
            name, args, "[low, high], two numbers with low <= high", error=ConfigError, where=where
        )
    if kind == "integers" and not all(isinstance(a, int) for a in args):
        raise reject(name, args, "two integers", error=ConfigError, where=where)
    if kind == "loguniform" and args[0] <= 0:
        raise reject(name, args, "0 < low <= high", error=ConfigError, where=where)
    for bound in args:  # both bounds must be values the key accepts
        _check_item(key, bound if kind == "integers" else float(bound), where)
    return Distribution(kind, tuple(args))
