"""A 3D path given as a point set, not parameterised in time.

A :class:`Path` holds an ordered set of points ``(N, 3)`` [m] and everything a
path-following controller needs about it: the cumulative arc length ``s`` of
the polyline, a unit tangent, the spatial curvature Γ_xyz and the curvature
Γ_xy of its projection on the floor, and the directions of curvature ζ_xyz and
ζ_xy. :meth:`Path.sample` interpolates all of these at any arc length, and
:meth:`Path.nearest` finds the arc length of the point of the path nearest to
the end effector inside a moving search window, so that progress along the
path is monotone and never takes a shortcut to another part of the curve.

The module knows nothing about robots.

Where this departs from the printed paper (Acosta Núñez et al. 2019, see
docs/model.md, "Where mmqp departs from the paper"):

* §4.1.2 / eq. (3): Γ is the **curvature** κ = |ṗ×p̈|/|ṗ|³ in 1/m (the paper
  calls it "radius of curvature").
* §4.1.2: the printed first difference ṗ(k) = (p(k−1) − p(k+1))/(2Ts) has a
  sign slip; the central difference used here is p(k+1) − p(k−1) over the
  step, so that ζ has the right sign.
* Ts in the differences: the point set has no time stamps, so the derivatives
  are taken with respect to the arc length s (ṗ = dp/ds) with non-uniform
  three-point formulas; Γ then does not depend on how the points are spaced.
* eq. (14): |ṙ×r̈|³/|ṙ|³ is an exponent slip; Γ_xy = |ṙ×r̈|/|ṙ|³ as in eq. (15).
* eqs. (14)/(15), ζ: a vector has no sign. ζ_xy is the sign of the z
  component of ṙ×r̈ (r = [x, y, 0]); ζ_xyz is the sign of (ṗ×p̈)·n for a
  reference axis n (default +z, the ``reference_axis`` option).
"""

from __future__ import annotations

import bisect
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path as FilePath

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import ParameterError, PathError

__all__ = [
    "DEFAULT_AHEAD",
    "DEFAULT_BEHIND",
    "DEFAULT_REFERENCE_AXIS",
    "DUPLICATE_TOLERANCE",
    "END_TOLERANCE",
    "MIN_POINTS",
    "Path",
    "PathSample",
]

logger = logging.getLogger(__name__)

MIN_POINTS = 3
"""Fewest distinct points a path may have (three are needed for a curvature)."""

DUPLICATE_TOLERANCE = 1e-12
"""Relative tolerance for repeated points: two consecutive points closer than
``DUPLICATE_TOLERANCE × max(1 m, largest |coordinate|)`` are one point (so
1e-12 m for a path within a metre of the origin)."""

CLOSED_GAP_FACTOR = 1.5
"""``closed=None`` treats a path as closed when the gap from its last point back
to its first is at most this many median segment lengths."""

DEFAULT_REFERENCE_AXIS = (0.0, 0.0, 1.0)
"""Reference axis n of ζ_xyz = sign((ṗ×p̈)·n): world +z (up)."""

DEFAULT_AHEAD = 0.5
"""Default length of the search window ahead of the previous arc length [m]."""

DEFAULT_BEHIND = 0.1
"""Default length of the search window behind the previous arc length [m]."""

END_TOLERANCE = 1e-9
"""An open path's end counts as reached within this arc length of it [m]."""

_ROUND_OFF_FACTOR = 64.0
"""Curvature below ``_ROUND_OFF_FACTOR·ε·scale/(h₋h₊)`` (ε machine epsilon,
scale the largest |coordinate|) is round-off of collinear points; it is set to
exactly 0 and its direction ζ to 0."""

_SPEED_FLOOR = 1e-3
"""|dp/ds| below this (a turn of more than about 179.9° between two chords)
marks a cusp; the tangent there falls back to the chord ahead, the curvature
is |d²p/ds²| and the directions are 0."""

_XY_SPEED_FLOOR = 1e-6
"""|dr/ds| of the floor projection below this (the path runs straight up or
down) gives Γ_xy = 0 and ζ_xy = 0: the projection stands still there."""

_EPS = float(np.finfo(float).eps)


@dataclass(frozen=True)
class PathSample:
    """The path interpolated at one arc length.

    Attributes:
        s: arc length of the sample [m]; for a closed path unwrapped (it counts
            on past ``length`` lap after lap), for an open path clamped to
            ``[0, length]``.
        point: (3,) point of the path at ``s`` [m].
        tangent: (3,) unit tangent at ``s``.
        curvature: spatial curvature Γ_xyz at ``s`` [1/m].
        curvature_xy: curvature Γ_xy of the floor projection at ``s`` [1/m].
        direction: direction of curvature ζ_xyz ∈ {−1, 0, +1}.
        direction_xy: direction of curvature ζ_xy ∈ {−1, 0, +1}.
        lap: number of full loops of a closed path done before ``s``
            (``floor(s / length)``); always 0 for an open path.
    """

    s: float
    point: NDArray[np.float64]
    tangent: NDArray[np.float64]
    curvature: float
    curvature_xy: float
    direction: int
    direction_xy: int
    lap: int


def _readonly(array: NDArray) -> NDArray:
    """Return ``array`` after marking it read-only."""
    array.flags.writeable = False
    return array


def _fd_weights(offsets: NDArray[np.float64], order: int) -> NDArray[np.float64]:
    """Finite-difference weights at offset 0 from the Taylor (Vandermonde) system.

    Args:
        offsets: (m,) parameter offsets of the stencil points from the point
            where the derivative is wanted [m]; distinct.
        order: derivative order (< m).

    Returns:
        (m,) weights w with f^(order)(0) ≈ Σ w_j f(offsets_j), exact for
        polynomials of degree m − 1.
    """
    m = offsets.size
    powers = np.arange(m)
    vandermonde = offsets[np.newaxis, :] ** powers[:, np.newaxis]
    rhs = np.zeros(m)
    rhs[order] = math.factorial(order)
    return np.linalg.solve(vandermonde, rhs)


def _arc_derivatives(
    points: NDArray[np.float64], seg: NDArray[np.float64], closed: bool
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """First and second derivatives dp/ds, d²p/ds² at every point.

    Interior points (every point of a closed path, which wraps round) use the
    non-uniform three-point central formulas with h₋ = s_i − s_{i−1} and
    h₊ = s_{i+1} − s_i::

        p'  = h₋/(h₊(h₋+h₊))·(p_{i+1} − p_i) − h₊/(h₋(h₋+h₊))·(p_{i−1} − p_i)
        p'' = 2·[(p_{i−1} − p_i)/(h₋(h₋+h₊)) + (p_{i+1} − p_i)/(h₊(h₋+h₊))]

    The two ends of an open path use one-sided second-order formulas: three
    points for p' and four points for p'' (three if the path has only three
    points, then p'' is first-order there).

    Args:
        points: (N, 3) distinct consecutive points [m].
        seg: (M,) chord lengths [m]; M = N for a closed path (the last one is
            the closing chord), N − 1 for an open one.
        closed: whether the path wraps round.

    Returns:
        ``(d1, d2, hh)``: (N, 3) dp/ds [-], (N, 3) d²p/ds² [1/m], and (N,) the
        product of the two step lengths of each stencil [m²] (used for the
        round-off floor).
    """
    if closed:
        prev = np.roll(points, 1, axis=0)
        nxt = np.roll(points, -1, axis=0)
        hm = np.roll(seg, 1)
        hp = seg
        cur = points
    else:
        prev, cur, nxt = points[:-2], points[1:-1], points[2:]
        hm, hp = seg[:-1], seg[1:]
    dm = prev - cur
    dp = nxt - cur
    hsum = hm + hp
    d1_in = (hm / (hp * hsum))[:, None] * dp - (hp / (hm * hsum))[:, None] * dm
    d2_in = 2.0 * ((1.0 / (hm * hsum))[:, None] * dm + (1.0 / (hp * hsum))[:, None] * dp)
    if closed:
        return d1_in, d2_in, hm * hp

    n = points.shape[0]
    d1 = np.empty_like(points)
    d2 = np.empty_like(points)
    hh = np.empty(n)
    d1[1:-1], d2[1:-1], hh[1:-1] = d1_in, d2_in, hm * hp
    s = np.concatenate(([0.0], np.cumsum(seg)))
    n2 = min(4, n)
    for end, idx in (("start", np.arange(n2)), ("end", np.arange(n - 1, n - 1 - n2, -1))):
        offsets = s[idx] - s[idx[0]]
        w1 = _fd_weights(offsets[:3], 1)
        w2 = _fd_weights(offsets, 2)
        rel = points[idx] - points[idx[0]]
        row = 0 if end == "start" else n - 1
        d1[row] = w1 @ rel[:3]
        d2[row] = w2 @ rel
        hh[row] = abs(offsets[1]) * abs(offsets[2] - offsets[1])
    return d1, d2, hh


def _is_number(field: str) -> bool:
    """Whether a text field parses as a float."""
    try:
        float(field)
    except ValueError:
        return False
    return True


def _parse_text(file: FilePath) -> NDArray[np.float64]:
    """Read x, y, z columns from a CSV or whitespace-separated text file.

    Blank lines and lines starting with ``#`` are skipped; the first other line
    may be a header (it is skipped if none of its fields is a number, so that a
    malformed first row of numbers is reported, not taken for a header).

    Args:
        file: text file to read.

    Returns:
        (N, 3) points [m].

    Raises:
        PathError: the file cannot be read or a line is not three numbers.
    """
    try:
        text = file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise PathError(f"cannot read path file '{file}': {exc}") from exc
    rows: list[list[float]] = []
    header_allowed = True
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        fields = [f.strip() for f in line.split(",")] if "," in line else line.split()
        try:
            if len(fields) != 3:
                raise ValueError(f"{len(fields)} columns")
            values = [float(f) for f in fields]
        except ValueError as exc:
            if header_allowed and not any(_is_number(f) for f in fields):
                header_allowed = False
                continue
            raise PathError(
                f"path file '{file}' line {lineno}: cannot parse {line!r} ({exc}); "
                "expected three numbers x, y, z [m] separated by commas or whitespace"
            ) from exc
        header_allowed = False
        rows.append(values)
    if not rows:
        raise PathError(f"path file '{file}' holds no rows of three numbers x, y, z [m]")
    return np.asarray(rows, dtype=float)


class Path:
    """An immutable 3D path: an ordered point set with arc length and curvature.

    Build it with :meth:`from_points`, :meth:`from_file` or a preset
    (``mmqp.presets.preset``). All arrays are read-only.

    The polyline through the points is the path: the arc length ``s`` is the
    sum of chord lengths and :meth:`sample` interpolates linearly between
    points. Tangent, curvature and direction are computed once per point with
    central differences over the arc length (see the module docstring for the
    formulas and where they depart from the printed paper):

    * Γ_xyz = |p'×p''|/|p'|³ and Γ_xy = |x'y'' − y'x''|/(x'² + y'²)^{3/2} [1/m]
      (the second is the curvature of the floor projection r = [x, y, 0]);
    * ζ_xyz = sign((p'×p'')·n) with n the unit ``reference_axis`` (default +z),
      ζ_xy = sign(x'y'' − y'x'') (the z component of r'×r'');
    * closed paths wrap round; the two ends of an open path use one-sided
      second-order differences (three points for p', four for p'');
    * curvature at the round-off level of collinear points
      (< 64·ε·scale/(h₋h₊)) is exactly 0, and ζ is 0 there;
    * where the floor projection stands still (|r'| < 1e-6) Γ_xy = 0, ζ_xy = 0;
    * at a cusp (the path turns back on itself, |p'| < 1e-3) a warning is
      logged, the tangent is the chord ahead, Γ = |p''| (large but finite,
      about 2/h at a reversal) and ζ = 0.

    Validation: the points must be an (N, 3) array of finite numbers;
    consecutive points closer than ``DUPLICATE_TOLERANCE × max(1 m, largest
    |coordinate|)`` are dropped with a logged warning; if the last point repeats
    the first (and ``closed`` is not False) it is dropped and the path is
    closed; at least ``MIN_POINTS`` distinct points must remain.

    Args:
        points: (N, 3) x, y, z [m] in order along the path.
        closed: True for a loop (the path returns from the last point to the
            first), False for an open path, None to detect it: closed if the
            gap from the last point to the first is at most 1.5 × the median
            segment length.
        name: label of the path (presets use their name).
        reference_axis: (3,) axis n of ζ_xyz, any non-zero length; default +z.

    Raises:
        PathError: the points or the reference axis are unusable (the message
            names the value and what is accepted).
    """

    __slots__ = (
        "_closed",
        "_curv",
        "_curv_xy",
        "_dir",
        "_dir_xy",
        "_knot_list",
        "_knots",
        "_length",
        "_n_seg",
        "_name",
        "_points",
        "_pts_ext",
        "_ref_axis",
        "_s",
        "_seg",
        "_seg_vec",
        "_table",
        "_tangent",
        "_win_a",
        "_win_d",
        "_win_inv2",
        "_win_len",
        "_win_start",
    )

    def __init__(
        self,
        points: ArrayLike,
        *,
        closed: bool | None = None,
        name: str = "custom",
        reference_axis: ArrayLike = DEFAULT_REFERENCE_AXIS,
    ) -> None:
        pts, repeats_first = self._validated_points(points, closed)
        if repeats_first:
            closed = True
        n = pts.shape[0]
        closing = float(np.linalg.norm(pts[0] - pts[-1]))
        chords = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if closed is None:
            closed = bool(closing <= CLOSED_GAP_FACTOR * float(np.median(chords)))
        closed = bool(closed)
        axis = self._validated_axis(reference_axis)

        seg = np.append(chords, closing) if closed else chords
        s = np.concatenate(([0.0], np.cumsum(chords)))
        length = float(s[-1] + closing) if closed else float(s[-1])

        d1, d2, hh = _arc_derivatives(pts, seg, closed)
        speed = np.linalg.norm(d1, axis=1)
        cusp = speed < _SPEED_FLOOR
        if np.any(cusp):
            logger.warning(
                "path %r turns back on itself at %d point(s) (first at index %d): the "
                "tangent and curvature there are ill-defined",
                name,
                int(cusp.sum()),
                int(np.flatnonzero(cusp)[0]),
            )
        speed_safe = np.maximum(speed, _SPEED_FLOOR)
        scale = max(1.0, float(np.max(np.abs(pts))))
        noise = _ROUND_OFF_FACTOR * _EPS * scale / hh  # round-off level of |p''| [1/m]

        ahead_chord = np.empty_like(pts)
        ahead_chord[:-1] = np.diff(pts, axis=0)
        ahead_chord[-1] = (pts[0] - pts[-1]) if closed else (pts[-1] - pts[-2])
        ahead_chord /= np.linalg.norm(ahead_chord, axis=1)[:, None]
        tangent = np.where(cusp[:, None], ahead_chord, d1 / speed_safe[:, None])

        cross = np.cross(d1, d2)
        cross_norm = np.linalg.norm(cross, axis=1)
        bent = cross_norm > speed_safe * noise
        curvature = np.where(bent, cross_norm / speed_safe**3, 0.0)
        along_axis = cross @ axis
        direction = np.where(
            bent & (np.abs(along_axis) > speed_safe * noise), np.sign(along_axis), 0.0
        ).astype(np.int64)

        speed_xy = np.hypot(d1[:, 0], d1[:, 1])
        cross_z = cross[:, 2]
        bent_xy = (speed_xy >= _XY_SPEED_FLOOR) & (np.abs(cross_z) > speed_xy * noise)
        speed_xy_safe = np.maximum(speed_xy, _XY_SPEED_FLOOR)
        curvature_xy = np.where(bent_xy, np.abs(cross_z) / speed_xy_safe**3, 0.0)
        direction_xy = np.where(bent_xy, np.sign(cross_z), 0.0).astype(np.int64)

        # At a cusp p' vanishes and so does p'×p''; |p''| (the curvature of a
        # unit-speed curve, about 2/h at a reversal) is the large finite value.
        curvature = np.where(cusp, np.linalg.norm(d2, axis=1), curvature)
        curvature_xy = np.where(cusp, np.hypot(d2[:, 0], d2[:, 1]), curvature_xy)
        direction[cusp] = 0
        direction_xy[cusp] = 0

        self._points = _readonly(pts)
        self._closed = closed
        self._name = str(name)
        self._ref_axis = _readonly(axis)
        self._s = _readonly(s)
        self._length = length
        self._tangent = _readonly(tangent)
        self._curv = _readonly(curvature)
        self._curv_xy = _readonly(curvature_xy)
        self._dir = _readonly(direction)
        self._dir_xy = _readonly(direction_xy)

        # Segment tables for sample() and nearest(). Segment j runs from node j to
        # node j + 1 ("extended" arrays repeat the first point after the last one
        # of a closed path). For a closed path the segment arrays of nearest()
        # hold two laps, so that a window crossing the lap boundary is one slice.
        wrap = (lambda a: np.concatenate((a, a[:1]))) if closed else (lambda a: a)
        pts_ext = wrap(pts)
        knots = np.append(s, length) if closed else s.copy()
        seg_vec = np.diff(pts_ext, axis=0)
        self._n_seg = n if closed else n - 1
        self._pts_ext = _readonly(pts_ext)
        self._knots = _readonly(knots)
        self._knot_list = tuple(knots.tolist())  # bisect on a tuple beats np.searchsorted
        self._seg = _readonly(seg.copy())
        self._seg_vec = _readonly(seg_vec)
        laps = 2 if closed else 1
        self._win_start = _readonly(np.concatenate([knots[:-1] + k * length for k in range(laps)]))
        self._win_a = _readonly(np.tile(pts_ext[:-1], (laps, 1)))
        self._win_d = _readonly(np.tile(seg_vec, (laps, 1)))
        self._win_len = _readonly(np.tile(seg, laps))
        self._win_inv2 = _readonly(1.0 / self._win_len**2)
        # One row per segment of the values sample() interpolates, so that a
        # sample costs one row lookup: point, chord, tangent at both ends,
        # curvature, Γ_xy and ζ at both ends, start s and length.
        tan_ext, k_ext, kxy_ext = wrap(tangent), wrap(curvature), wrap(curvature_xy)
        z_ext, zxy_ext = wrap(direction), wrap(direction_xy)
        self._table = _readonly(
            np.column_stack(
                (
                    pts_ext[:-1],
                    seg_vec,
                    tan_ext[:-1],
                    tan_ext[1:],
                    k_ext[:-1],
                    k_ext[1:],
                    kxy_ext[:-1],
                    kxy_ext[1:],
                    z_ext[:-1],
                    z_ext[1:],
                    zxy_ext[:-1],
                    zxy_ext[1:],
                    knots[:-1],
                    seg,
                )
            )
        )

    # ------------------------------------------------------------------ builders

    @classmethod
    def from_points(
        cls,
        points: ArrayLike,
        *,
        closed: bool | None = None,
        name: str = "custom",
        reference_axis: ArrayLike = DEFAULT_REFERENCE_AXIS,
    ) -> Path:
        """Build a path from an ordered point set.

        Args:
            points: (N, 3) x, y, z [m] in order along the path.
            closed: True, False, or None to detect a loop (see :class:`Path`).
            name: label of the path.
            reference_axis: (3,) axis n of ζ_xyz; default +z.

        Returns:
            The validated path.

        Raises:
            PathError: the points are unusable.
        """
        return cls(points, closed=closed, name=name, reference_axis=reference_axis)

    @classmethod
    def from_file(
        cls,
        path: str | FilePath,
        *,
        closed: bool | None = None,
        name: str | None = None,
        reference_axis: ArrayLike = DEFAULT_REFERENCE_AXIS,
    ) -> Path:
        """Load a path from a ``.npy`` file or a CSV / whitespace-separated text file.

        A ``.npy`` file holds an (N, 3) array. Any other file is text: three
        numeric columns x, y, z [m] separated by commas or whitespace, an
        optional one-line header, blank lines and ``#`` comment lines ignored.

        Args:
            path: the file.
            closed: True, False, or None to detect a loop (see :class:`Path`).
            name: label of the path; default the file name without extension.
            reference_axis: (3,) axis n of ζ_xyz; default +z.

        Returns:
            The validated path.

        Raises:
            PathError: the file does not exist, cannot be parsed (the message
                names the file and line), or holds unusable points.
        """
        file = FilePath(path)
        if not file.is_file():
            raise PathError(
                f"path file '{file}' does not exist or is not a file (expected a .npy file with an "
                "(N, 3) array or a CSV/text file with columns x, y, z [m])"
            )
        if file.suffix.lower() == ".npy":
            try:
                data = np.load(file, allow_pickle=False)
            except (OSError, ValueError) as exc:
                raise PathError(f"cannot read path file '{file}' as .npy: {exc}") from exc
            if data.ndim != 2 or data.shape[1] != 3:
                raise PathError(
                    f"path file '{file}' holds an array of shape {data.shape}; "
                    "expected an (N, 3) array of x, y, z [m]"
                )
        else:
            data = _parse_text(file)
        try:
            return cls(
                data,
                closed=closed,
                name=file.stem if name is None else name,
                reference_axis=reference_axis,
            )
        except PathError as exc:
            raise PathError(f"path file '{file}': {exc}") from exc

    @staticmethod
    def _validated_points(
        points: ArrayLike, closed: bool | None
    ) -> tuple[NDArray[np.float64], bool]:
        """Check shape and finiteness and drop repeated points.

        Returns:
            ``(points, repeats_first)``: a fresh (N, 3) array of distinct
            consecutive points, and whether a last point repeating the first was
            dropped (the path is then closed).
        """
        try:
            pts = np.array(points, dtype=float)
        except (TypeError, ValueError) as exc:
            raise PathError(
                f"points must be an (N, 3) array of numbers x, y, z [m]; got "
                f"{type(points).__name__} that is not numeric ({exc})"
            ) from exc
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise PathError(f"points must be an (N, 3) array of x, y, z [m]; got shape {pts.shape}")
        finite = np.isfinite(pts).all(axis=1)
        if not finite.all():
            row = int(np.flatnonzero(~finite)[0])
            kind = "NaN" if np.isnan(pts[row]).any() else "inf"
            raise PathError(
                f"points[{row}] = {pts[row].tolist()} contains {kind}; every coordinate "
                "must be a finite number [m]"
            )
        n_given = pts.shape[0]
        if n_given == 0:
            raise PathError(f"a path needs at least {MIN_POINTS} distinct points; got 0")
        tol = DUPLICATE_TOLERANCE * max(1.0, float(np.max(np.abs(pts))))
        while pts.shape[0] > 1:
            keep = np.concatenate(([True], np.linalg.norm(np.diff(pts, axis=0), axis=1) >= tol))
            if keep.all():
                break
            pts = pts[keep]
        n_dropped = n_given - pts.shape[0]
        if n_dropped:
            logger.warning(
                "dropped %d repeated consecutive point(s) (closer than %.3g m to the point "
                "before) from a path of %d points",
                n_dropped,
                tol,
                n_given,
            )
        repeats_first = bool(
            closed is not False and pts.shape[0] > 1 and np.linalg.norm(pts[-1] - pts[0]) < tol
        )
        if repeats_first:
            logger.info("last point repeats the first: dropped it and closed the path")
            pts = pts[:-1]
        if pts.shape[0] < MIN_POINTS:
            extra = f" after dropping {n_dropped} repeated point(s)" if n_dropped else ""
            raise PathError(
                f"a path needs at least {MIN_POINTS} distinct points; got {pts.shape[0]}{extra}"
            )
        return pts, repeats_first

    @staticmethod
    def _validated_axis(reference_axis: ArrayLike) -> NDArray[np.float64]:
        """Return the unit reference axis, or raise PathError."""
        try:
            axis = np.array(reference_axis, dtype=float)
        except (TypeError, ValueError) as exc:
            raise PathError(
                f"reference_axis must be a (3,) non-zero vector; got {reference_axis!r}"
            ) from exc
        if axis.shape != (3,) or not np.isfinite(axis).all() or np.linalg.norm(axis) == 0.0:
            raise PathError(
                f"reference_axis must be a (3,) finite non-zero vector; got {axis.tolist()}"
            )
        return axis / np.linalg.norm(axis)

    # ---------------------------------------------------------------- properties

    @property
    def points(self) -> NDArray[np.float64]:
        """(N, 3) points of the path [m], read-only."""
        return self._points

    @property
    def closed(self) -> bool:
        """Whether the path is a loop (from the last point back to the first)."""
        return self._closed

    @property
    def name(self) -> str:
        """Label of the path."""
        return self._name

    @property
    def reference_axis(self) -> NDArray[np.float64]:
        """(3,) unit axis n of ζ_xyz = sign((ṗ×p̈)·n)."""
        return self._ref_axis

    @property
    def s(self) -> NDArray[np.float64]:
        """(N,) cumulative chord length at each point [m]; ``s[0] = 0``."""
        return self._s

    @property
    def length(self) -> float:
        """Length of the polyline [m]; for a closed path including the closing chord."""
        return self._length

    @property
    def tangent(self) -> NDArray[np.float64]:
        """(N, 3) unit tangent dp/ds at each point."""
        return self._tangent

    @property
    def curvature(self) -> NDArray[np.float64]:
        """(N,) spatial curvature Γ_xyz = |p'×p''|/|p'|³ at each point [1/m]."""
        return self._curv

    @property
    def curvature_xy(self) -> NDArray[np.float64]:
        """(N,) curvature Γ_xy of the floor projection r = [x, y, 0] [1/m]."""
        return self._curv_xy

    @property
    def direction(self) -> NDArray[np.int64]:
        """(N,) direction of curvature ζ_xyz = sign((p'×p'')·n) ∈ {−1, 0, +1}."""
        return self._dir

    @property
    def direction_xy(self) -> NDArray[np.int64]:
        """(N,) direction of curvature ζ_xy = sign(z of r'×r'') ∈ {−1, 0, +1}."""
        return self._dir_xy

    def __len__(self) -> int:
        """Number of points."""
        return self._points.shape[0]

    def __repr__(self) -> str:
        kind = "closed" if self._closed else "open"
        return f"Path(name={self._name!r}, points={len(self)}, {kind}, length={self._length:.4f} m)"

    # ------------------------------------------------------------------- queries

    def _wrap(self, s: float) -> tuple[float, float, int]:
        """Return ``(s, u, lap)``: s clamped (open) or kept, u in [0, length], lap."""
        length = self._length
        if self._closed:
            lap = math.floor(s / length)
            u = s - lap * length
            if u >= length:  # round-off just below a lap boundary
                u -= length
                lap += 1
            return s, max(u, 0.0), lap
        s = min(max(s, 0.0), length)
        return s, s, 0

    def sample(self, s: float) -> PathSample:
        """Interpolate the path at arc length ``s``.

        The point is interpolated linearly along its segment (it lies on the
        polyline); tangent (renormalised), Γ_xyz and Γ_xy linearly between the
        two neighbouring points; ζ is taken from the nearer point.

        Args:
            s: arc length [m]. For a closed path any value (the sample is at
                ``s mod length`` and ``lap = s // length``); for an open path
                clamped to ``[0, length]``.

        Returns:
            The sample.

        Raises:
            ParameterError: ``s`` is not finite.
        """
        s = float(s)
        if not math.isfinite(s):
            raise ParameterError(f"arc length s must be a finite number [m]; got {s}")
        s, u, lap = self._wrap(s)
        i = self._segment_index(u)
        (
            px, py, pz, dx, dy, dz,
            ax, ay, az, bx, by, bz,
            k0, k1, kxy0, kxy1, z0, z1, zxy0, zxy1,
            s0, seg,
        ) = self._table[i].tolist()  # fmt: skip
        f = min(max((u - s0) / seg, 0.0), 1.0)
        tx, ty, tz = ax + f * (bx - ax), ay + f * (by - ay), az + f * (bz - az)
        norm = math.sqrt(tx * tx + ty * ty + tz * tz)
        if norm < _SPEED_FLOOR:  # tangents of the two ends nearly opposite
            tx, ty, tz, norm = dx, dy, dz, seg
        near_end = f >= 0.5
        return PathSample(
            s=s,
            point=np.array((px + f * dx, py + f * dy, pz + f * dz)),
            tangent=np.array((tx / norm, ty / norm, tz / norm)),
            curvature=k0 + f * (k1 - k0),
            curvature_xy=kxy0 + f * (kxy1 - kxy0),
            direction=int(z1 if near_end else z0),
            direction_xy=int(zxy1 if near_end else zxy0),
            lap=lap,
        )

    def _segment_index(self, u: float) -> int:
        """Index of the segment holding wrapped arc length ``u`` ∈ [0, length]."""
        i = bisect.bisect_right(self._knot_list, u) - 1
        return min(max(i, 0), self._n_seg - 1)

    def nearest(
        self,
        h: ArrayLike,
        s_prev: float,
        *,
        ahead: float = DEFAULT_AHEAD,
        behind: float = DEFAULT_BEHIND,
    ) -> float:
        """Arc length of the point of the path nearest to ``h``, searched near ``s_prev``.

        Only the arc-length window ``[s_prev − behind, s_prev + ahead]`` is
        searched (wrapping round a closed path, where s keeps counting past
        ``length`` lap after lap; clipped to ``[0, length]`` on an open path):
        ``h`` is projected on every segment in the window at once and the
        nearest projection wins (the lowest s on a tie). The window keeps the
        search from taking a shortcut to another part of the path that passes
        close by. The result is monotone: never below ``s_prev``.

        Args:
            h: (3,) point to project, e.g. the end-effector position [m].
            s_prev: previous result [m] (0 at the start).
            ahead: window length ahead of ``s_prev`` [m], ≥ 0.
            behind: window length behind ``s_prev`` [m], ≥ 0.

        Returns:
            s_d ≥ s_prev [m] (for an open path also ≤ ``length``).

        Raises:
            ParameterError: ``h`` is not a finite (3,) vector, ``s_prev`` is not
                finite, or a window length is negative.
        """
        hv = np.asarray(h, dtype=float)
        if hv.shape != (3,):
            raise ParameterError(f"h must be a (3,) point [m]; got shape {hv.shape}")
        s_prev = float(s_prev)
        if not math.isfinite(s_prev):
            raise ParameterError(f"s_prev must be a finite arc length [m]; got {s_prev}")
        if not (ahead >= 0.0 and behind >= 0.0 and math.isfinite(ahead + behind)):
            raise ParameterError(
                f"search window lengths must be finite and >= 0 m; got ahead={ahead}, "
                f"behind={behind}"
            )
        length, m = self._length, self._n_seg
        if self._closed:
            lo, hi = s_prev - behind, s_prev + ahead
        else:
            s_prev = min(max(s_prev, 0.0), length)
            lo, hi = max(s_prev - behind, 0.0), min(s_prev + ahead, length)
        _, u_lo, lap_lo = self._wrap(lo)
        _, u_hi, lap_hi = self._wrap(hi)
        first = self._segment_index(u_lo)
        last = (lap_hi - lap_lo) * m + self._segment_index(u_hi)
        offset = lap_lo * length  # unwrapped s of the start of the lap of `lo`
        if last < self._win_len.shape[0]:
            window = slice(first, last + 1)  # the usual case: views, no copies
        else:  # window longer than a lap: index round the loop
            g = np.arange(first, last + 1)
            window = g % m
            offset = offset + (g // m) * length  # win_start[j] = knots[j] for j < m
        start = self._win_start[window] + offset
        seg = self._win_len[window]
        d = self._win_d[window]
        rel = hv - self._win_a[window]
        t = np.einsum("ij,ij->i", rel, d) * self._win_inv2[window]
        np.minimum(np.maximum(t, 0.0, out=t), 1.0, out=t)
        # only the two end segments of the window are cut by it
        t[0] = max(t[0], (lo - start[0]) / seg[0])
        t[-1] = min(t[-1], (hi - start[-1]) / seg[-1])
        off = rel - t[:, None] * d
        dist2 = np.einsum("ij,ij->i", off, off)
        k = int(np.argmin(dist2))
        if not math.isfinite(dist2[k]):
            raise ParameterError(f"h must be a finite (3,) point [m]; got {hv.tolist()}")
        s_best = float(start[k] + t[k] * seg[k])
        result = max(s_best, s_prev)
        return result if self._closed else min(result, length)

    def end_reached(self, s: float) -> bool:
        """Whether arc length ``s`` is at the end of an open path (never for a closed one).

        Args:
            s: arc length [m].

        Returns:
            True for an open path when ``s ≥ length − END_TOLERANCE``.
        """
        return (not self._closed) and float(s) >= self._length - END_TOLERANCE

    def laps(self, s: float) -> float:
        """How many times the path has been travelled at arc length ``s``.

        Args:
            s: arc length [m].

        Returns:
            ``s / length``: for a closed path the (fractional) number of loops;
            for an open path the fraction done, clamped to ``[0, 1]``.
        """
        if self._closed:
            return float(s) / self._length
        return min(max(float(s), 0.0), self._length) / self._length

    def resampled(self, n: int, *, warp: Callable[[NDArray], NDArray] | None = None) -> Path:
        """A new path with ``n`` points along this polyline.

        The points are placed at arc lengths ``length·warp(u)`` for ``u``
        uniform on [0, 1] (without the end point for a closed path), by linear
        interpolation of the point set; so they lie on this polyline, not on an
        underlying smooth curve.

        Args:
            n: number of points, ≥ 3.
            warp: monotone non-decreasing map of [0, 1] into [0, 1] (vectorised,
                (n,) → (n,)) for non-uniform spacing; default the identity.

        Returns:
            The resampled path (same closedness, name and reference axis).

        Raises:
            PathError: ``n`` < 3 or ``warp`` is not a monotone map into [0, 1].
        """
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < MIN_POINTS:
            raise PathError(f"resampled() needs an integer n >= {MIN_POINTS}; got {n!r}")
        u = np.linspace(0.0, 1.0, int(n), endpoint=not self._closed)
        if warp is not None:
            u = np.asarray(warp(u), dtype=float)
            if (
                u.shape != (n,)
                or not np.isfinite(u).all()
                or u.min() < 0.0
                or u.max() > 1.0
                or np.any(np.diff(u) < 0.0)
            ):
                raise PathError(
                    "warp must map [0, 1] monotonically into [0, 1] with shape "
                    f"({n},); got values in [{np.nanmin(u):.4g}, {np.nanmax(u):.4g}] "
                    f"of shape {u.shape}"
                )
        su = u * self._length
        idx = np.clip(np.searchsorted(self._knots, su, side="right") - 1, 0, self._n_seg - 1)
        f = np.clip((su - self._knots[idx]) / self._seg[idx], 0.0, 1.0)
        pts = self._pts_ext[idx] + f[:, None] * self._seg_vec[idx]
        return Path(pts, closed=self._closed, name=self._name, reference_axis=self._ref_axis)
