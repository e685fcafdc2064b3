"""The comparison matrix's cells: resolver variant × speed law × path, from a base scenario.

:func:`compare_plan` builds the cells, each to the same distance along its path;
the matrix owns the path, speed law, resolver, weights and limits of each cell,
everything else (robot, v_max, k, T0, gains, plant options...) comes from the base.
A resolver **variant** (:class:`Variant`) is a resolver with its weights and
limits, looked up by name with :func:`variant`: the four of :data:`VARIANTS`,
or any resolver of :data:`mmqp.resolve.RESOLVERS` (a plugin's too), which
runs with W = I and the matrix's limits. Speed laws are any of
:data:`mmqp.speed.SPEED_LAWS`.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path as FilePath

from ..checks import one_of, reject
from ..errors import ConfigError
from ..scenario import Scenario
from .keys import cell_key

__all__ = [
    "CONSTANT_SPEED_LAWS",
    "DEFAULT_DISTANCE",
    "MATRIX_FALLBACK",
    "MATRIX_LIMITS",
    "OPEN_PATH_MARGIN",
    "PAPER_LAW",
    "PATHS",
    "QUICK_DISTANCE",
    "QUICK_PATHS",
    "REFERENCE_VARIANT",
    "SPEED_LAWS",
    "VARIANTS",
    "VARIANT_NAMES",
    "CompareCell",
    "Variant",
    "compare_plan",
    "path_name",
    "variant",
]

#: Bound families of every cell of the matrix.
MATRIX_LIMITS = ("velocity", "position")

#: What a QP cell does on a tick with no solution within its bounds: one infeasible
#: tick (the energy-weighted QP on the chair, with the energy law) would otherwise
#: stop the whole cell; the slack keeps it running and the table counts it.
MATRIX_FALLBACK = "slack"


@dataclass(frozen=True)
class Variant:
    """One resolver row of the matrix: a resolver with its weights and limits.

    Attributes:
        name: Short name (``pinv``, ``qp``, ``qp-platform``, ``qp-energy``, ``qp-power``, ``mpc``).
        label: What it is, for tables.
        resolver: Scenario ``resolver``.
        weights: Scenario ``weights``.
        limits: Scenario ``limits`` (bound families).
        fallback: Scenario ``fallback``: what a QP does on a tick its bounds make
            infeasible (``slack``: solve again with the task slack, logged as
            ``fallback-slack`` and counted in the slack column; ``pinv`` ignores it).
    """

    name: str
    label: str
    resolver: str
    weights: str
    limits: tuple[str, ...] = MATRIX_LIMITS
    fallback: str = MATRIX_FALLBACK


#: The resolver variants, the reference first.
VARIANTS = (
    Variant("pinv", "pseudo-inverse, eq. (11)", "pinv", "identity"),
    Variant("qp", "QP mirror", "qp", "identity"),
    Variant("qp-platform", "QP, platform-weighted", "qp", "platform"),
    Variant("qp-energy", "QP, energy-weighted", "qp", "energy"),
    Variant("qp-power", "QP, modelled electrical power", "qp-power", "identity"),
    Variant("mpc", "receding horizon, energy-weighted", "mpc", "energy"),
)

#: Names of the variants.
VARIANT_NAMES = tuple(v.name for v in VARIANTS)

#: The variant every saving is measured against.
REFERENCE_VARIANT = "pinv"

#: Speed laws of the matrix.
SPEED_LAWS = ("constant", "roc", "energy")

#: The paper's speed law: with :data:`REFERENCE_VARIANT` it is **the paper's law**, the
#: baseline of every saving against the paper.
PAPER_LAW = "roc"

#: Speed laws that hold one speed along the whole path: the matrix's cells of
#: :data:`REFERENCE_VARIANT` with one of them are the constant-speed baselines.
CONSTANT_SPEED_LAWS = ("constant",)

#: Paths of the matrix.
PATHS = ("ellipse", "flower", "chair", "sine")

#: Paths of the quick subset.
QUICK_PATHS = ("ellipse", "sine")

#: Distance every cell runs along its path [m] (the open sine path is 33.25 m long).
DEFAULT_DISTANCE = 30.0

#: Distance of the quick subset [m].
QUICK_DISTANCE = 4.0

#: Distance an open path must extend past the target, so the run stops on distance [m].
OPEN_PATH_MARGIN = 0.5


@dataclass(frozen=True)
class CompareCell:
    """One cell of the matrix.

    Attributes:
        id: ``<path>-<speed law>-<variant>``; also the Run's folder name.
        path: Path preset (or file).
        speed_law: Speed law.
        variant: Variant name.
        scenario: The full scenario.
    """

    id: str
    path: str
    speed_law: str
    variant: str
    scenario: Scenario

    @property
    def key(self) -> str:
        """The scenario's stable hash (:func:`mmqp.experiments.keys.cell_key`)."""
        return cell_key(self.scenario)

    @property
    def path_name(self) -> str:
        """The path's name: the preset's, or a path file's stem."""
        return path_name(self.path)


def path_name(path: str) -> str:
    """Return a path's name: a preset's own, or a path file's stem (``flat.csv`` → ``flat``)."""
    return FilePath(path).stem if os.sep in path or "." in path else path


def variant(name: str) -> Variant:
    """Return the resolver variant called ``name``.

    Raises:
        ConfigError: No variant or resolver has that name (the message lists them).
    """
    from ..resolve import RESOLVERS

    for candidate in VARIANTS:
        if candidate.name == name:
            return candidate
    if isinstance(name, str) and name in RESOLVERS:
        return Variant(name, RESOLVERS.doc(name) or name, name, "identity")
    extra = [r for r in RESOLVERS.names() if r not in VARIANT_NAMES]
    raise reject("resolver variant", name, one_of([*VARIANT_NAMES, *extra]), error=ConfigError)


def _choose(kind: str, names: Sequence[str], accepted: Sequence[str] | None) -> tuple[str, ...]:
    """Return ``names`` as a tuple if it is not empty, names each once and is accepted."""
    names = tuple(names)
    if not names:
        what = f"one or more of {', '.join(accepted)}" if accepted else f"one or more {kind}s"
        raise reject(f"{kind}s", names, what, error=ConfigError)
    if accepted is not None:
        for name in names:
            if name not in accepted:
                raise reject(kind, name, one_of(accepted), error=ConfigError)
    if len(set(names)) != len(names):
        raise reject(f"{kind}s", names, f"each {kind} once", error=ConfigError)
    return names


def _check_distance(paths: Sequence[str], distance: float) -> None:
    """Refuse a distance longer than an open path (less its margin)."""
    from ..path.presets import load_path

    for path in paths:
        loaded = load_path(path)
        longest = loaded.length - OPEN_PATH_MARGIN
        if not loaded.closed and distance > longest:
            raise reject(
                "distance",
                distance,
                f"a number <= {longest:.2f} [m] (path {path!r} is open and "
                f"{loaded.length:.2f} m long), or leave the path out",
                error=ConfigError,
            )


def compare_plan(
    base: Scenario | None = None,
    *,
    paths: Sequence[str] | None = None,
    speed_laws: Sequence[str] = SPEED_LAWS,
    variants: Sequence[str] = VARIANT_NAMES,
    distance: float | None = None,
    quick: bool = False,
) -> tuple[CompareCell, ...]:
    """Return the cells of the matrix (paths outermost, then speed laws, then variants).

    Args:
        base: Scenario every cell starts from (default: the embedded defaults).
        paths: Path presets or files (default :data:`PATHS`, or :data:`QUICK_PATHS`).
        speed_laws: Speed laws.
        variants: Variant names (:data:`VARIANT_NAMES`).
        distance: Distance of every cell [m] (default :data:`DEFAULT_DISTANCE`, or
            :data:`QUICK_DISTANCE` with ``quick``).
        quick: The compact subset.

    Raises:
        ConfigError: An unknown name, or an open path shorter than the distance.
    """
    from ..speed.base import SPEED_LAWS as SPEED_LAW_REGISTRY

    base = base if base is not None else Scenario()
    paths = _choose("path", paths if paths is not None else (QUICK_PATHS if quick else PATHS), None)
    speed_laws = _choose("speed law", speed_laws, SPEED_LAW_REGISTRY.names())
    chosen = [variant(v) for v in variants]
    _choose("resolver variant", variants, None)
    if distance is None:
        distance = QUICK_DISTANCE if quick else DEFAULT_DISTANCE
    _check_distance(paths, distance)
    cells = []
    for path in paths:
        name = path_name(path)
        for law in speed_laws:
            for v in chosen:
                scenario = base.replace(
                    path=path,
                    speed_law=law,
                    resolver=v.resolver,
                    weights=v.weights,
                    limits=v.limits,
                    fallback=v.fallback,
                    distance=float(distance),
                    duration=None,
                )
                cells.append(CompareCell(f"{name}-{law}-{v.name}", path, law, v.name, scenario))
    return tuple(cells)
