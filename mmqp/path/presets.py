"""Named path presets: the paper's ellipse and our flower, chair and sine paths.

Each preset is a documented formula sampled into a :class:`mmqp.path.Path`.
The paper (Acosta Núñez et al. 2019, §5) gives the formula of experiment 1 only
(the ellipse); its "flower", "chair" and "sine" paths appear in figures the
text does not contain, so they are defined here (docs/model.md, "Where mmqp
departs from the paper"). Every preset starts at its first point, lies at
heights within 0.45–0.75 m (the paper's range) and is in metres.

=========  ======  ==================  ==============================================
name       closed  length [m]          formula
=========  ======  ==================  ==============================================
chair      yes     13.356 (analytic)   L-shaped outline, corners filleted r = 0.25 m
circle     yes     12.566 (4π)         radius 2 m round (3, 3), z = 0.6
ellipse    yes     12.837 (numeric)    the paper's experiment 1
flower     yes     14.874 (numeric)    rose r = 2 + 0.35 cos 5t round (3, 3)
line       no      10                  (0, 0, 0.6) to (10, 0, 0.6)
sine       no      33.247 (numeric)    y = 0.65 sin(2πx/6), x ∈ [0, 30]
=========  ======  ==================  ==============================================

The lengths are those of the underlying curves; a sampled preset's polyline is
shorter by less than 1e-4 relative at the default number of points.
:data:`PRESET_DOCS` holds the formula of each preset for a command line to list.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray

from ..checks import accepted_number, one_of, reject
from ..errors import PathError, PresetNotFoundError
from .path import MIN_POINTS, Path

__all__ = [
    "CHAIR_FILLET_RADIUS",
    "CHAIR_VERTICES",
    "POINT_FILE_SUFFIXES",
    "PRESET_DOCS",
    "PRESET_NAMES",
    "PresetInfo",
    "load_path",
    "preset",
    "preset_info",
]

WORK_HEIGHT = 0.6
"""Nominal end-effector height of the presets [m] (middle of 0.45–0.75 m)."""

TWO_PI = 2.0 * math.pi

# ellipse (paper, experiment 1)
ELLIPSE_CENTRE = (1.75, 2.75)  # [m]
ELLIPSE_SEMI_AXES = (1.5, 2.5)  # along x, along y [m]
ELLIPSE_WAVE = 0.15  # amplitude of the vertical wave, two per loop [m]

# flower
FLOWER_CENTRE = (3.0, 3.0)  # [m]
FLOWER_RADIUS = 2.0  # mean radius [m]
FLOWER_PETAL_DEPTH = 0.35  # radial amplitude of the petals [m]
FLOWER_PETALS = 5
FLOWER_WAVE = 0.1  # vertical amplitude, one wave per petal [m]

# chair
CHAIR_VERTICES = (
    (0.5, 0.5),
    (3.0, 0.5),
    (3.0, 1.5),
    (1.5, 1.5),
    (1.5, 5.0),
    (0.5, 5.0),
)
"""Corners of the chair's side silhouette in the floor plane [m], counter-clockwise:
the seat is the 2.5 m × 1 m bar along x, the backrest the 1 m × 4.5 m bar along y;
(1.5, 1.5) is the one concave corner."""

CHAIR_FILLET_RADIUS = 0.25
"""Radius of the circular fillets rounding every corner of the chair [m]."""

# sine
SINE_LENGTH_X = 30.0  # extent along x [m]
SINE_AMPLITUDE = 0.65  # lateral amplitude [m]
SINE_WAVELENGTH = 6.0  # lateral wavelength [m] (five waves)
SINE_WAVE = 0.1  # vertical amplitude [m]
SINE_WAVELENGTH_Z = 10.0  # vertical wavelength [m] (three waves)

#: File suffixes that :func:`load_path` reads as a point-set file (any case).
POINT_FILE_SUFFIXES = (".csv", ".npy", ".txt")

# circle and line
CIRCLE_CENTRE = (3.0, 3.0)  # [m]
CIRCLE_RADIUS = 2.0  # [m]
LINE_LENGTH = 10.0  # [m]


@dataclass(frozen=True)
class PresetInfo:
    """What a preset is.

    Attributes:
        name: preset name.
        closed: whether the path is a loop.
        length: length of the underlying curve [m] (one loop for a closed path).
        default_points: number of points sampled by default.
        formula: the defining formula, one paragraph.
    """

    name: str
    closed: bool
    length: float
    default_points: int
    formula: str


def _angles(n: int) -> NDArray[np.float64]:
    """(n,) angles t = 2πk/n, k = 0 … n − 1 (one loop, the end point excluded) [rad]."""
    return np.linspace(0.0, TWO_PI, n, endpoint=False)


def _ellipse(n: int) -> NDArray[np.float64]:
    """The paper's experiment-1 ellipse, 3 m × 5 m with a vertical wave.

    x = 1.5 cos t + 1.75, y = 2.5 sin t + 2.75, z = 0.15 sin 2t + 0.6 [m],
    t ∈ [0, 2π) (the paper writes t = 0.1·time; same curve). Closed,
    counter-clockwise seen from above, 12.837 m per loop, starting at
    (3.25, 2.75, 0.6).

    Args:
        n: number of points, uniform in t.

    Returns:
        (n, 3) points [m].
    """
    t = _angles(n)
    (cx, cy), (a, b) = ELLIPSE_CENTRE, ELLIPSE_SEMI_AXES
    return np.column_stack(
        (a * np.cos(t) + cx, b * np.sin(t) + cy, ELLIPSE_WAVE * np.sin(2.0 * t) + WORK_HEIGHT)
    )


def _flower(n: int) -> NDArray[np.float64]:
    """A five-petal rose round (3, 3), smooth and without cusps.

    r(t) = 2.0 + 0.35 cos 5t, x = 3 + r cos t, y = 3 + r sin t,
    z = 0.6 + 0.1 cos 5t [m], t ∈ [0, 2π). Closed, counter-clockwise,
    14.874 m per loop, starting at (5.35, 3, 0.7). Its tightest bends are the
    five concave waists between petals: minimum radius of curvature 0.362 m
    in space, 0.383 m on the floor (the petal tips: 0.50 m).

    Args:
        n: number of points, uniform in t.

    Returns:
        (n, 3) points [m].
    """
    t = _angles(n)
    r = FLOWER_RADIUS + FLOWER_PETAL_DEPTH * np.cos(FLOWER_PETALS * t)
    cx, cy = FLOWER_CENTRE
    return np.column_stack(
        (
            cx + r * np.cos(t),
            cy + r * np.sin(t),
            WORK_HEIGHT + FLOWER_WAVE * np.cos(FLOWER_PETALS * t),
        )
    )


@dataclass(frozen=True)
class _Piece:
    """A straight line or a circular arc of a filleted polygon (floor plane).

    Attributes:
        anchor: (2,) start point of a line, centre of an arc [m].
        length: arc length of the piece [m].
        direction: (2,) unit direction of a line; unused for an arc.
        start_angle: polar angle of the arc's start about its centre [rad].
        sweep: signed angle swept by the arc, > 0 counter-clockwise [rad];
            0 for a line.
        radius: arc radius [m]; 0 for a line.
    """

    anchor: NDArray[np.float64]
    length: float
    direction: NDArray[np.float64]
    start_angle: float = 0.0
    sweep: float = 0.0
    radius: float = 0.0

    def at(self, local: NDArray[np.float64]) -> NDArray[np.float64]:
        """(k, 2) points at arc lengths ``local`` (k,) from the piece's start [m]."""
        if self.radius == 0.0:
            return self.anchor + local[:, None] * self.direction
        angle = self.start_angle + math.copysign(1.0, self.sweep) * local / self.radius
        return self.anchor + self.radius * np.column_stack((np.cos(angle), np.sin(angle)))


def _fillet_pieces(vertices: NDArray[np.float64], radius: float) -> list[_Piece]:
    """Split a closed polygon with circular fillets at its corners into lines and arcs.

    Each corner v_k is replaced by the arc of radius ``radius`` tangent to both
    of its edges; it starts ``radius·tan(|turn|/2)`` before the corner on the
    incoming edge, with the signed turning angle ``turn`` (> 0 to the left).

    Args:
        vertices: (V, 2) polygon corners in order [m].
        radius: fillet radius [m]; the fillets of the two ends of an edge must
            fit on it.

    Returns:
        ``2V`` pieces in order: the fillet of corner 0, the line to corner 1's
        fillet, the fillet of corner 1, and so on.
    """
    v = np.asarray(vertices, dtype=float)
    count = v.shape[0]
    arcs: list[_Piece] = []
    leave: list[NDArray[np.float64]] = []  # where each fillet ends
    reach: list[NDArray[np.float64]] = []  # where each fillet starts
    for k in range(count):
        prev, here, nxt = v[k - 1], v[k], v[(k + 1) % count]
        u_in = (here - prev) / np.linalg.norm(here - prev)
        u_out = (nxt - here) / np.linalg.norm(nxt - here)
        turn = math.atan2(u_in[0] * u_out[1] - u_in[1] * u_out[0], float(u_in @ u_out))
        back = radius * math.tan(abs(turn) / 2.0)
        t_in = here - back * u_in
        centre = t_in + math.copysign(radius, turn) * np.array((-u_in[1], u_in[0]))
        start_angle = math.atan2(t_in[1] - centre[1], t_in[0] - centre[0])
        arcs.append(_Piece(centre, radius * abs(turn), u_in, start_angle, turn, radius))
        reach.append(t_in)
        leave.append(here + back * u_out)
    pieces: list[_Piece] = []
    for k in range(count):
        chord = reach[(k + 1) % count] - leave[k]
        length = float(np.linalg.norm(chord))
        pieces += [arcs[k], _Piece(leave[k], length, chord / length)]
    return pieces


def _chair(n: int) -> NDArray[np.float64]:
    """The side silhouette of a chair: an L-shaped outline with rounded corners.

    The polygon :data:`CHAIR_VERTICES` (0.5, 0.5) → (3, 0.5) → (3, 1.5) →
    (1.5, 1.5) → (1.5, 5) → (0.5, 5) → back [m], counter-clockwise (seat along
    x, backrest along y), with every corner replaced by a circular fillet of
    radius 0.25 m tangent to both edges (five convex corners turning left, the
    concave corner (1.5, 1.5) turning right), at z = 0.6 m. Exact arcs and
    straight lines, sampled uniformly in arc length. Closed,
    14 − 6·0.25·(2 − π/2) = 13.356 m per loop, starting at (0.75, 0.5, 0.6)
    (the end of the first corner's fillet); curvature 0 on the lines and
    4 1/m on the arcs.

    Args:
        n: number of points, uniform in arc length.

    Returns:
        (n, 3) points [m].
    """
    pieces = _fillet_pieces(np.asarray(CHAIR_VERTICES), CHAIR_FILLET_RADIUS)
    pieces = pieces[1:] + pieces[:1]  # start with the first line
    bounds = np.concatenate(([0.0], np.cumsum([p.length for p in pieces])))
    s = np.linspace(0.0, bounds[-1], n, endpoint=False)
    which = np.clip(np.searchsorted(bounds, s, side="right") - 1, 0, len(pieces) - 1)
    xy = np.empty((n, 2))
    for k, piece in enumerate(pieces):
        mask = which == k
        xy[mask] = piece.at(s[mask] - bounds[k])
    return np.column_stack((xy, np.full(n, WORK_HEIGHT)))


def _sine(n: int) -> NDArray[np.float64]:
    """An open sine wave along x, about 33 m long (the paper's experiment 3).

    x ∈ [0, 30], y = 0.65 sin(2πx/6), z = 0.6 + 0.1 sin(2πx/10) [m]: five
    lateral waves and three vertical ones. Open, 33.247 m long, from
    (0, 0, 0.6) to (30, 0, 0.6); minimum radius of curvature 1.40 m (at the
    crests, 6²/(4π²·0.65) = 1.403 m on the floor).

    Args:
        n: number of points, uniform in x.

    Returns:
        (n, 3) points [m].
    """
    x = np.linspace(0.0, SINE_LENGTH_X, n)
    return np.column_stack(
        (
            x,
            SINE_AMPLITUDE * np.sin(TWO_PI * x / SINE_WAVELENGTH),
            WORK_HEIGHT + SINE_WAVE * np.sin(TWO_PI * x / SINE_WAVELENGTH_Z),
        )
    )


def _circle(n: int) -> NDArray[np.float64]:
    """A horizontal circle.

    x = 3 + 2 cos t, y = 3 + 2 sin t, z = 0.6 [m], t ∈ [0, 2π). Closed,
    counter-clockwise, 4π = 12.566 m per loop, curvature 0.5 1/m, starting at
    (5, 3, 0.6).

    Args:
        n: number of points, uniform in t.

    Returns:
        (n, 3) points [m].
    """
    t = _angles(n)
    cx, cy = CIRCLE_CENTRE
    return np.column_stack(
        (
            cx + CIRCLE_RADIUS * np.cos(t),
            cy + CIRCLE_RADIUS * np.sin(t),
            np.full(n, WORK_HEIGHT),
        )
    )


def _line(n: int) -> NDArray[np.float64]:
    """A straight line along +x.

    x ∈ [0, 10], y = 0, z = 0.6 [m]. Open, 10 m, curvature 0.

    Args:
        n: number of points, uniform in x.

    Returns:
        (n, 3) points [m].
    """
    x = np.linspace(0.0, LINE_LENGTH, n)
    return np.column_stack((x, np.zeros(n), np.full(n, WORK_HEIGHT)))


_CHAIR_LENGTH = 14.0 - len(CHAIR_VERTICES) * CHAIR_FILLET_RADIUS * (2.0 - math.pi / 2.0)

_BUILDERS: Mapping[str, tuple[Callable[[int], NDArray[np.float64]], PresetInfo]] = MappingProxyType(
    {
        "chair": (
            _chair,
            PresetInfo(
                "chair",
                True,
                _CHAIR_LENGTH,
                2000,
                "L-shaped chair silhouette (seat + backrest), polygon (0.5,0.5) (3,0.5) "
                "(3,1.5) (1.5,1.5) (1.5,5) (0.5,5) [m] counter-clockwise, every corner "
                "a circular fillet of radius 0.25 m, z = 0.6 m; closed.",
            ),
        ),
        "circle": (
            _circle,
            PresetInfo(
                "circle",
                True,
                TWO_PI * CIRCLE_RADIUS,
                1000,
                "x = 3 + 2 cos t, y = 3 + 2 sin t, z = 0.6 [m], t in [0, 2π); closed, "
                "counter-clockwise.",
            ),
        ),
        "ellipse": (
            _ellipse,
            PresetInfo(
                "ellipse",
                True,
                12.836639728241442,  # quadrature of |p'(t)| over one loop
                2000,
                "paper experiment 1: x = 1.5 cos t + 1.75, y = 2.5 sin t + 2.75, "
                "z = 0.15 sin 2t + 0.6 [m], t in [0, 2π) (t = 0.1·time); closed.",
            ),
        ),
        "flower": (
            _flower,
            PresetInfo(
                "flower",
                True,
                14.873947815775,  # quadrature of |p'(t)| over one loop
                2000,
                "rose r = 2 + 0.35 cos 5t round (3, 3): x = 3 + r cos t, y = 3 + r sin t, "
                "z = 0.6 + 0.1 cos 5t [m], t in [0, 2π); closed; min radius of "
                "curvature 0.36 m.",
            ),
        ),
        "line": (
            _line,
            PresetInfo(
                "line",
                False,
                LINE_LENGTH,
                201,
                "x in [0, 10], y = 0, z = 0.6 [m]; open.",
            ),
        ),
        "sine": (
            _sine,
            PresetInfo(
                "sine",
                False,
                33.24668170348605,  # quadrature of |p'(x)| over [0, 30]
                3000,
                "x in [0, 30], y = 0.65 sin(2πx/6), z = 0.6 + 0.1 sin(2πx/10) [m]; "
                "open, about 33 m; min radius of curvature 1.40 m.",
            ),
        ),
    }
)

PRESET_NAMES: tuple[str, ...] = tuple(sorted(_BUILDERS))
"""Names of the shipped presets, sorted."""

PRESET_DOCS: Mapping[str, str] = MappingProxyType(
    {name: _BUILDERS[name][1].formula for name in PRESET_NAMES}
)
"""Read-only map from preset name to its formula (one paragraph)."""


def preset_info(name: str) -> PresetInfo:
    """Describe a preset without building it.

    Args:
        name: one of :data:`PRESET_NAMES`.

    Returns:
        Its closedness, curve length, default point count and formula.

    Raises:
        PresetNotFoundError: ``name`` is not a preset.
    """
    try:
        return _BUILDERS[name][1]
    except (KeyError, TypeError):
        raise reject("preset", name, one_of(PRESET_NAMES), error=PresetNotFoundError) from None


def preset(name: str, *, points: int | None = None) -> Path:
    """Build a named preset path.

    The formulas are in :data:`PRESET_DOCS` and in the module docstring.

    Args:
        name: one of :data:`PRESET_NAMES` (``chair``, ``circle``, ``ellipse``,
            ``flower``, ``line``, ``sine``).
        points: number of points to sample; default per preset (2000 for the
            ellipse, flower and chair, 3000 for the sine, 1000 for the circle,
            201 for the line).

    Returns:
        The path, named after the preset.

    Raises:
        PresetNotFoundError: ``name`` is not a preset (the message lists the
            valid names).
        ParameterError: ``points`` is not an integer ≥ 3 (the chair needs ≥ 24, two
            per line and arc).
    """
    info = preset_info(name)
    builder = _BUILDERS[name][0]
    n = info.default_points if points is None else points
    minimum = 4 * len(CHAIR_VERTICES) if name == "chair" else MIN_POINTS
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < minimum:
        accepted = accepted_number(minimum, integer=True)
        raise reject("points", n, accepted, where=f"preset {name!r}: ")
    return Path.from_points(builder(int(n)), closed=info.closed, name=name)


def load_path(spec: str, *, noise: float | None = None, closed: bool | None = None) -> Path:
    """Return the preset named ``spec``, or the point set in the file ``spec``.

    Args:
        spec: A preset name (:data:`PRESET_NAMES`) or the name of a file ending in
            one of :data:`POINT_FILE_SUFFIXES` (read by :meth:`Path.from_file`).
        noise: Measurement noise per coordinate of the points [m], smoothed out
            before the curvature; None to estimate it for a file and not to
            smooth a preset; 0 never to smooth.
        closed: True or False to say whether the path is a loop; None to detect
            it (a preset knows its own).

    Returns:
        The path.

    Raises:
        PresetNotFoundError: ``spec`` is neither a preset nor a point-set file name
            (the message lists the presets).
        PathError: The file cannot be read or holds unusable points.
    """
    if spec in PRESET_NAMES:
        path = preset(spec)
        if (closed is None or closed == path.closed) and not noise:
            return path
        loop = path.closed if closed is None else closed
        return Path.from_points(path.points, closed=loop, name=spec, noise=noise or 0.0)
    if spec.lower().endswith(POINT_FILE_SUFFIXES):
        return Path.from_file(spec, closed=closed, noise=noise)
    if _looks_like_file(spec):
        raise reject(
            "path",
            spec,
            f"a preset ({', '.join(PRESET_NAMES)}) or a point-set file ending in "
            f"{', '.join(POINT_FILE_SUFFIXES)}",
            error=PathError,
        )
    return preset(spec)  # raises PresetNotFoundError listing the presets


def _looks_like_file(spec: str) -> bool:
    """True for a name with a file suffix or a folder part, or an existing file."""
    suffix = os.path.splitext(spec)[1]
    return bool(suffix) or "/" in spec or os.sep in spec or os.path.exists(spec)
