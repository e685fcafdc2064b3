"""A 3D path given as a point set, not parameterised in time.

A :class:`Path` holds an ordered set of points ``(N, 3)`` [m] and everything a
path-following controller needs about it: the cumulative arc length ``s`` of
the polyline, a unit tangent, the spatial curvature Γ_xyz and the curvature
Γ_xy of its projection on the floor, and the directions of curvature ζ_xyz and
ζ_xy. :meth:`Path.sample` interpolates all of these at any arc length, and
:meth:`Path.nearest` finds the arc length of the point of the path nearest to
the end effector inside a moving search window, so that progress along the
path is monotone and never takes a shortcut to another part of the curve.

The points are read and checked by :mod:`mmqp.path.pointset`, the curvature is
computed by :mod:`mmqp.path.curvature` (with where it departs from the printed
paper), the windowed search is :mod:`mmqp.path.nearest` and the interpolation
:mod:`mmqp.path.sample` (both compiled); :class:`Path` is the value that holds
their results. The module knows nothing about robots.

Memory: a path keeps one array per quantity per node and the chord lengths
(96 bytes a point); segment vectors and a loop's two laps are index arithmetic
in the kernels. Points above :data:`MAX_SMOOTHED_POINTS` are not smoothed.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from pathlib import Path as FilePath
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import accepted_number, check_number, reject
from ..errors import PathError
from .curvature import curvature_profile, unit_axis
from .pointset import CLOSED_GAP_FACTOR as CLOSED_GAP_FACTOR  # defined here before
from .pointset import DUPLICATE_TOLERANCE, MIN_POINTS, distinct_points, measure, read_points
from .sample import SampleTuple, interpolate, nearest_sample
from .smoothing import Smoothing, log_smoothing, smooth_points

__all__ = [
    "DEFAULT_AHEAD",
    "DEFAULT_BEHIND",
    "DEFAULT_REFERENCE_AXIS",
    "DUPLICATE_TOLERANCE",
    "END_TOLERANCE",
    "MAX_SMOOTHED_POINTS",
    "MIN_POINTS",
    "Path",
    "PathSample",
]

logger = logging.getLogger(__name__)

DEFAULT_REFERENCE_AXIS = (0.0, 0.0, 1.0)
"""Reference axis n of ζ_xyz = sign((ṗ×p̈)·n): world +z (up)."""

DEFAULT_AHEAD = 0.5
"""Default length of the search window ahead of the previous arc length [m]."""

DEFAULT_BEHIND = 0.1
"""Default length of the search window behind the previous arc length [m]."""

END_TOLERANCE = 1e-9
"""An open path's end counts as reached within this arc length of it [m]."""

MAX_SMOOTHED_POINTS = 200_000
"""Most points a path is smoothed at (:mod:`mmqp.path.smoothing`); above it the points
are used as given, with a logged warning. The fit's memory and time grow with
the points (about 800 MB and 25 s at 1e6 points, measured), while a path
dense enough to need more points than this is rarely noisy at its own spacing;
resample it (:meth:`Path.resampled`) to smooth it."""


class PathSample(NamedTuple):
    """The path interpolated at one arc length (an immutable tuple: one is made every tick).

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


class _Owned(NamedTuple):
    """Points :class:`Path` may keep without a copy (just read from a file)."""

    array: NDArray[np.float64]


def _readonly(array: NDArray[Any]) -> NDArray[Any]:
    """Return ``array`` after marking it read-only."""
    array.flags.writeable = False
    return array


class Path:
    """An immutable 3D path: an ordered point set with arc length and curvature.

    Build it with :meth:`from_points`, :meth:`from_file` or a preset
    (``mmqp.path.presets.preset``). All arrays are read-only.

    The polyline through the points is the path: the arc length ``s`` is the
    sum of chord lengths and :meth:`sample` interpolates linearly between
    points. Tangent, curvature and direction are computed once per point with
    central differences over the arc length by
    :func:`mmqp.path.curvature.curvature_profile` (formulas, round-off floors and
    cusps there); at a cusp (the path turns back on itself) a warning is logged.

    Validation: the points must be an (N, 3) array of finite numbers;
    consecutive points closer than ``DUPLICATE_TOLERANCE × max(1 m, largest
    |coordinate|)`` are dropped and points joined by a chord under
    ``NEAR_DUPLICATE_FRACTION`` of the chord next to it are merged, each with a
    logged warning (:func:`mmqp.path.pointset.distinct_points`); if the last point
    repeats the first (and ``closed`` is not False) it is dropped and the path
    is closed; at least ``MIN_POINTS`` distinct points must remain.

    Args:
        points: (N, 3) x, y, z [m] in order along the path.
        closed: True for a loop (the path returns from the last point to the
            first), False for an open path, None to detect it: closed if the
            gap from the last point to the first is at most 2 × the local
            chord at the ends (:func:`mmqp.path.pointset.measure`).
        name: label of the path (presets use their name).
        reference_axis: (3,) axis n of ζ_xyz, any non-zero length; default +z.
        noise: measurement noise per coordinate [m] of the points, smoothed out
            before the curvature (:mod:`mmqp.path.smoothing`): 0 (the default) for
            none, None to estimate it from the points.

    Raises:
        PathError: the points or the reference axis are unusable (the message
            names the value and what is accepted).
    """

    __slots__ = (
        "_arrays",
        "_closed",
        "_curv",
        "_curv_xy",
        "_dir",
        "_dir_xy",
        "_knots",
        "_length",
        "_n_seg",
        "_name",
        "_points",
        "_ref_axis",
        "_s",
        "_seg",
        "_smoothing",
        "_tangent",
    )

    def __init__(
        self,
        points: ArrayLike,
        *,
        closed: bool | None = None,
        name: str = "custom",
        reference_axis: ArrayLike = DEFAULT_REFERENCE_AXIS,
        noise: float | None = 0.0,
    ) -> None:
        owned = isinstance(points, _Owned)  # read from a file: nobody else holds it
        pts, repeats_first = distinct_points(
            points.array if isinstance(points, _Owned) else points, closed, copy=not owned
        )
        if repeats_first:
            closed = True
        closed, seg, s, length = measure(pts, closed)
        axis = unit_axis(reference_axis)
        smoothing = None
        if _wants_smoothing(noise, pts.shape[0], str(name)):
            smoothing = smooth_points(pts, closed, noise)
            pts = smoothing.points
            closed, seg, s, length = measure(pts, closed)
        profile = curvature_profile(pts, seg, closed, axis)
        if smoothing is not None:
            log_smoothing(str(name), smoothing, float(np.max(profile.curvature)))
        cusp = profile.cusp
        if np.any(cusp):
            logger.warning(
                "path %r turns back on itself at %d point(s) (first at index %d): the "
                "tangent and curvature there are ill-defined",
                name,
                int(cusp.sum()),
                int(np.flatnonzero(cusp)[0]),
            )
        self._points = _readonly(pts)
        self._closed = closed
        self._name = str(name)
        self._ref_axis = _readonly(axis)
        self._s = _readonly(s)
        self._length = length
        self._tangent = _readonly(profile.tangent)
        self._curv = _readonly(profile.curvature)
        self._curv_xy = _readonly(profile.curvature_xy)
        self._dir = _readonly(profile.direction)
        self._dir_xy = _readonly(profile.direction_xy)
        self._smoothing = smoothing
        self._build_segments(seg)

    def _build_segments(self, seg: NDArray[np.float64]) -> None:
        """Keep what :meth:`sample`, :meth:`nearest` and :meth:`resampled` index into.

        Segment j runs from node j to node j + 1 (for a closed path segment
        N − 1 back to node 0): the compiled kernels find both ends by index
        arithmetic. Only the chord lengths are kept beyond the per-node arrays.

        Args:
            seg: (M,) chord lengths [m], as from :func:`mmqp.path.pointset.measure`.
        """
        self._n_seg = seg.shape[0]
        self._knots = self._s  # node arc lengths; the kernels need no end knot
        self._seg = _readonly(seg)
        # the compiled kernels' arguments (mmqp.path.sample), in their order
        self._arrays = (
            self._points, self._knots, self._seg, self._tangent, self._curv, self._curv_xy,
            self._dir, self._dir_xy,
        )  # fmt: skip

    # ------------------------------------------------------------------ builders

    @classmethod
    def from_points(
        cls,
        points: ArrayLike,
        *,
        closed: bool | None = None,
        name: str = "custom",
        reference_axis: ArrayLike = DEFAULT_REFERENCE_AXIS,
        noise: float | None = 0.0,
    ) -> Path:
        """Build a path from an ordered point set.

        Args:
            points: (N, 3) x, y, z [m] in order along the path.
            closed: True, False, or None to detect a loop (see :class:`Path`).
            name: label of the path.
            reference_axis: (3,) axis n of ζ_xyz; default +z.
            noise: noise per coordinate [m] to smooth out; 0 (default) none,
                None to estimate it (see :class:`Path`).

        Returns:
            The validated path.

        Raises:
            PathError: the points are unusable.
        """
        return cls(points, closed=closed, name=name, reference_axis=reference_axis, noise=noise)

    @classmethod
    def from_file(
        cls,
        path: str | FilePath,
        *,
        closed: bool | None = None,
        name: str | None = None,
        reference_axis: ArrayLike = DEFAULT_REFERENCE_AXIS,
        noise: float | None = None,
    ) -> Path:
        """Load a path from a ``.npy`` file or a CSV / whitespace-separated text file.

        The formats are those of :func:`mmqp.path.pointset.read_points`: an (N, 3)
        array, or three columns x, y, z [m] with an optional header line. The
        points are taken as measured: smoothed by default, with the noise
        level estimated from them.

        Args:
            path: the file.
            closed: True, False, or None to detect a loop (see :class:`Path`).
            name: label of the path; default the file name without extension.
            reference_axis: (3,) axis n of ζ_xyz; default +z.
            noise: noise per coordinate [m]; None (default) to estimate it, 0
                to use the points as they are.

        Returns:
            The validated path.

        Raises:
            PathError: the file does not exist, cannot be parsed (the message
                names the file and line), or holds unusable points.
        """
        file = FilePath(path)
        data = read_points(file)
        try:
            return cls(
                _Owned(data),
                closed=closed,
                name=file.stem if name is None else name,
                reference_axis=reference_axis,
                noise=noise,
            )
        except PathError as exc:
            raise PathError(f"path file '{file}': {exc}") from exc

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
    def smoothing(self) -> Smoothing | None:
        """The smoothing fit of measured points (noise, RMS deviation), or None."""
        return self._smoothing

    @property
    def reference_axis(self) -> NDArray[np.float64]:
        """(3,) unit axis n of ζ_xyz = sign((ṗ×p̈)·n)."""
        return self._ref_axis

    @property
    def kernel_arrays(self) -> tuple[NDArray[Any], ...]:
        """The per-node arrays of the compiled kernels (:mod:`mmqp.path.sample`), in order."""
        return self._arrays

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
            raise reject("s", s, accepted_number(unit="m"))
        return _sample_value(interpolate(*self._arrays, self._closed, self._length, s))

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
        return self._nearest(h, s_prev, ahead, behind)[1][0]

    def nearest_sample(
        self,
        h: ArrayLike,
        s_prev: float,
        *,
        ahead: float = DEFAULT_AHEAD,
        behind: float = DEFAULT_BEHIND,
    ) -> PathSample:
        """The sample at the nearest point: ``sample(nearest(h, s_prev, ...))`` in one call.

        One compiled call (the controller calls :func:`~mmqp.path.sample.tick_sample`
        unless a subclass redefines this); arguments, result and errors are those
        of :meth:`nearest` and :meth:`sample`.

        Args:
            h: (3,) point to project [m].
            s_prev: previous result [m].
            ahead: window length ahead of ``s_prev`` [m], ≥ 0.
            behind: window length behind ``s_prev`` [m], ≥ 0.

        Returns:
            The sample at the nearest point's arc length (its ``s``).

        Raises:
            ParameterError: as for :meth:`nearest`.
        """
        return _sample_value(self._nearest(h, s_prev, ahead, behind)[1])

    def _nearest(
        self, h: ArrayLike, s_prev: float, ahead: float, behind: float
    ) -> tuple[float, SampleTuple]:
        """Check the arguments of :meth:`nearest`; return the window's d² [m²] and sample."""
        hv = np.asarray(h, dtype=float)
        if hv.shape != (3,):
            raise reject("h", hv.tolist(), "a (3,) point x, y, z [m]")
        s_prev = float(s_prev)
        if not math.isfinite(s_prev):
            raise reject("s_prev", s_prev, accepted_number(unit="m"))
        for key, value in (("ahead", ahead), ("behind", behind)):
            if not (value >= 0.0 and math.isfinite(value)):
                raise reject(key, value, accepted_number(0.0, unit="m"))
        d2, sample = nearest_sample(
            *self._arrays, self._closed, self._length, hv, s_prev, float(ahead), float(behind)
        )
        if not math.isfinite(d2):
            raise reject("h", hv.tolist(), "a (3,) finite point x, y, z [m]")
        return d2, sample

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

    def resampled(
        self, n: int, *, warp: Callable[[NDArray[Any]], NDArray[Any]] | None = None
    ) -> Path:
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
            raise reject("n", n, accepted_number(MIN_POINTS, integer=True), error=PathError)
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
                raise reject(
                    "warp(u)",
                    f"values in [{np.nanmin(u):.4g}, {np.nanmax(u):.4g}] of shape {u.shape}",
                    f"a monotone map of [0, 1] into [0, 1] of shape ({n},)",
                    error=PathError,
                )
        su = u * self._length
        idx = np.clip(np.searchsorted(self._knots, su, side="right") - 1, 0, self._n_seg - 1)
        f = np.clip((su - self._knots[idx]) / self._seg[idx], 0.0, 1.0)
        nxt = idx + 1
        nxt[nxt == len(self)] = 0  # the closing segment of a loop ends at node 0
        start = self._points[idx]
        pts = start + f[:, None] * (self._points[nxt] - start)
        return Path(pts, closed=self._closed, name=self._name, reference_axis=self._ref_axis)


def _sample_value(row: SampleTuple) -> PathSample:
    """The :class:`PathSample` of a tuple from :mod:`mmqp.path.sample`."""
    s, lap, px, py, pz, tx, ty, tz, curvature, curvature_xy, direction, direction_xy = row
    return PathSample(
        s=s,
        point=np.array((px, py, pz)),
        tangent=np.array((tx, ty, tz)),
        curvature=curvature,
        curvature_xy=curvature_xy,
        direction=direction,
        direction_xy=direction_xy,
        lap=lap,
    )


def _wants_smoothing(noise: float | None, n_points: int, name: str) -> bool:
    """Whether points are to be smoothed: noise None or > 0, at most MAX_SMOOTHED_POINTS.

    Raises:
        PathError: ``noise`` is negative or not a number.
    """
    if noise is not None and check_number("noise", noise, 0.0, unit="m", error=PathError) == 0:
        return False
    if n_points > MAX_SMOOTHED_POINTS:
        logger.warning(
            "path %r: %d points, more than the %d that are smoothed (mmqp.path."
            "MAX_SMOOTHED_POINTS): its points are used as given; resample it to smooth it",
            name, n_points, MAX_SMOOTHED_POINTS,
        )  # fmt: skip
        return False
    return True
