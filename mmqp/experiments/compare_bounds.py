"""The lower bounds of ``mmqp compare --bounds DIR``: bound Runs, read and matched to paths.

A **bound Run** is a Run folder saved by ``mmqp bound`` (read with :func:`mmqp.results.io.load_run`)
that carries, in its provenance (the Run's ``meta``), its summary or its scenario, the
fields :data:`BOUND_FIELDS`: ``kind = "bound"``, the ``path`` name, the ``distance``
it covers [m] and the ``v_max`` cap [m/s]; its energy summary has the structure of any
Run's (``energy.scopes``). ``DIR`` is one bound Run folder or a folder of them
(its immediate sub-folders holding a ``run.npz``).

A cell's **bound ratio** in a scope is its energy per metre over its path's bound's
energy per metre (the bound of the same path name and v_max): ≥ 1 when the bound is
below the cell, and equal to the energy ratio when the two distances match. A bound whose
distance differs from the cells' by more than :data:`BOUND_DISTANCE_TOLERANCE` is not
used (a note says so).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import Any

from ..checks import reject
from ..energy.scopes import SCOPES
from ..errors import ConfigError
from ..results.io import load_run
from ..results.run import Run
from .compare_plan import path_name

__all__ = [
    "BOUND_DISTANCE_TOLERANCE",
    "BOUND_FIELDS",
    "BOUND_KIND",
    "Bound",
    "bound_ratios",
    "load_bounds",
    "match_bound",
]

#: The ``kind`` of a bound Run.
BOUND_KIND = "bound"

#: The fields a bound Run must carry (in its meta, summary or scenario).
BOUND_FIELDS = ("kind", "path", "distance", "v_max")

#: Largest relative difference between a bound's distance and a cell's [-].
BOUND_DISTANCE_TOLERANCE = 0.05

#: Largest relative difference between a bound's v_max and the matrix's [-].
_V_MAX_TOLERANCE = 1e-9

_RUN_FILE = "run.npz"


@dataclass(frozen=True)
class Bound:
    """One path's lower bound.

    Attributes:
        folder: The bound Run's folder.
        path: The path's name (a preset's, or a path file's stem).
        distance: Distance the bound covers [m].
        v_max: Its speed cap [m/s].
        scopes: Scope → its energy [J] (the scopes its summary has).
        run: The Run (its speed profile and platform line for the figures).
    """

    folder: FilePath
    path: str
    distance: float
    v_max: float
    scopes: Mapping[str, float]
    run: Run

    def per_metre(self, scope: str) -> float | None:
        """Return the bound's energy per metre in ``scope`` [J/m] (None if not given)."""
        value = self.scopes.get(scope)
        return None if value is None or self.distance <= 0 else value / self.distance


def _raw_summary(folder: FilePath) -> dict[str, Any]:
    """The summary.json's summary as written (load_run drops fields it does not know)."""
    try:
        data = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        return {}
    summary = data.get("summary") if isinstance(data, dict) else None
    return summary if isinstance(summary, dict) else {}


def _field(run: Run, raw: Mapping[str, Any], name: str) -> Any:
    for source in (run.meta, raw, run.scenario):
        if source.get(name) is not None:
            return source[name]
    return None


def _read_bound(folder: FilePath) -> Bound:
    run = load_run(folder)
    raw = _raw_summary(folder)
    values = {name: _field(run, raw, name) for name in BOUND_FIELDS}
    values["distance"] = values["distance"] if raw.get("distance") is None else raw["distance"]
    where = f"bound Run {str(folder)!r}: "
    missing = [name for name, value in values.items() if value is None]
    if missing:
        raise ConfigError(
            f"{where}no {', '.join(missing)} in its meta, summary or scenario; accepted: a "
            f"Run saved by mmqp bound ({', '.join(BOUND_FIELDS)}; kind = {BOUND_KIND!r})"
        )
    if values["kind"] != BOUND_KIND:
        raise reject("kind", values["kind"], f"{BOUND_KIND!r} (a Run saved by mmqp bound)",
                     error=ConfigError, where=where)  # fmt: skip
    numbers = {}
    for name in ("distance", "v_max"):
        value = values[name]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or value <= 0:
            raise reject(name, value, "a number > 0", error=ConfigError, where=where)
        numbers[name] = float(value)
    energy = run.summary.energy or {}
    scopes = {s: float(v) for s, v in (energy.get("scopes") or {}).items() if v is not None}
    if "bus" not in scopes:
        raise ConfigError(
            f"{where}its summary has no energy.scopes.bus; accepted: a bound Run with an "
            "energy summary (as any metered Run's)"
        )
    return Bound(folder, path_name(str(values["path"])), numbers["distance"],
                 numbers["v_max"], scopes, run)  # fmt: skip


def load_bounds(folder: str | os.PathLike[str]) -> tuple[Bound, ...]:
    """Read the bound Runs of ``folder`` (itself a bound Run folder, or a folder of them).

    Raises:
        ConfigError: No Run there, a Run that is not a bound or lacks a field, or two
            bounds of the same path and v_max.
        RunFileError: A Run file that cannot be read.
    """
    root = FilePath(folder)
    if (root / _RUN_FILE).is_file():
        folders = [root]
    elif root.is_dir():
        folders = sorted(p for p in root.iterdir() if (p / _RUN_FILE).is_file())
    else:
        folders = []
    if not folders:
        raise reject("--bounds", str(root), "a bound Run folder (saved by mmqp bound) or a "
                     "folder of them", error=ConfigError)  # fmt: skip
    bounds = tuple(_read_bound(f) for f in folders)
    seen: dict[tuple[str, float], Bound] = {}
    for bound in bounds:
        key = (bound.path, bound.v_max)
        if key in seen:
            raise ConfigError(
                f"bound Runs {str(seen[key].folder)!r} and {str(bound.folder)!r} are both for "
                f"path {bound.path!r} at v_max {bound.v_max:g}; accepted: one bound per path "
                "and v_max"
            )
        seen[key] = bound
    return bounds


def match_bound(
    bounds: Sequence[Bound], path: str, v_max: float, distance: float
) -> tuple[Bound | None, str | None]:
    """Return (the bound of this path and v_max at a matching distance or None, why not)."""
    name = path_name(path)
    for bound in bounds:
        if bound.path != name or not math.isclose(bound.v_max, v_max, rel_tol=_V_MAX_TOLERANCE):
            continue
        if abs(bound.distance - distance) > BOUND_DISTANCE_TOLERANCE * distance:
            return None, (
                f"bound {str(bound.folder)!r} of path {name!r} covers {bound.distance:g} m, "
                f"the cells {distance:g} m: not used (tolerance "
                f"{100 * BOUND_DISTANCE_TOLERANCE:g} %)"
            )
        return bound, None
    return None, None


def bound_ratios(
    scopes: Mapping[str, float | None], distance: float | None, bound: Bound | None
) -> dict[str, float | None]:
    """Return scope → (E/d) / (E_bound/d_bound) of a cell (None where unknown).

    Args:
        scopes: The cell's scope → energy [J].
        distance: The cell's distance along its path [m].
        bound: Its path's bound, or None.
    """
    out: dict[str, float | None] = dict.fromkeys(SCOPES)
    if bound is None or not distance:
        return out
    for scope in SCOPES:
        energy, per_metre = scopes.get(scope), bound.per_metre(scope)
        if energy is not None and per_metre:
            out[scope] = energy / distance / per_metre
    return out
