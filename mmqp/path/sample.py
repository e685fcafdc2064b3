"""The path sample at one arc length, compiled: the interpolation of :meth:`mmqp.path.Path.sample`.

:func:`interpolate` reads the two nodes of the segment holding an arc length
straight from a path's per-node arrays (points, tangent, curvature Γ_xyz and
Γ_xy, directions ζ_xyz and ζ_xy, arc length) and interpolates them: the point
linearly along the chord (it lies on the polyline), the tangent linearly and
renormalised (the chord's direction where the two end tangents nearly cancel),
the curvatures linearly, ζ from the nearer node. :func:`nearest_sample` is
:meth:`mmqp.path.Path.nearest_sample`: the windowed nearest point
(:func:`mmqp.path.nearest.window_nearest`) and its sample in one compiled call.

:func:`tick_sample` is the controller's call: the same search and sample, the
position error and the error term of eq. (7), written into a buffer. It reads
the path from one (N, :data:`TABLE_COLUMNS`) table (:func:`tick_table`) instead
of eight arrays: numba unboxes each array argument on every call, and eight of
them cost more than the search itself (2.6 µs against 0.5 µs for one table and
a buffer, measured in a loop).

Both return plain tuples of numbers; :class:`mmqp.path.Path` makes the
:class:`~mmqp.path.PathSample` value from them. Compiled on first use and cached
on disk (``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .curvature import SPEED_FLOOR
from .nearest import segment_index, window_nearest, wrap_arc

__all__ = [
    "TABLE_COLUMNS",
    "TICK_SLOTS",
    "SampleTuple",
    "interpolate",
    "nearest_sample",
    "tick_sample",
    "tick_table",
]

#: What :func:`interpolate` returns: s [m], lap, point x, y, z [m], unit tangent
#: x, y, z, Γ_xyz [1/m], Γ_xy [1/m], ζ_xyz, ζ_xy.
SampleTuple = tuple[float, int, float, float, float, float, float, float, float, float, int, int]

#: Fraction of a segment from which ζ is taken from its end node.
NEAR_END = 0.5


@njit(cache=True, nogil=True)
def interpolate(
    points: np.ndarray,
    knots: np.ndarray,
    seg: np.ndarray,
    tangent: np.ndarray,
    curv: np.ndarray,
    curv_xy: np.ndarray,
    direction: np.ndarray,
    direction_xy: np.ndarray,
    closed: bool,
    length: float,
    s: float,
) -> SampleTuple:  # pragma: no cover
    """Interpolate the path at arc length ``s`` (compiled; see the module docstring).

    Args:
        points: (N, 3) nodes [m].
        knots: (N,) arc length of each node [m].
        seg: (M,) chord lengths [m] (M = N closed, N − 1 open).
        tangent: (N, 3) unit tangents.
        curv: (N,) Γ_xyz [1/m].
        curv_xy: (N,) Γ_xy [1/m].
        direction: (N,) ζ_xyz.
        direction_xy: (N,) ζ_xy.
        closed: Whether the path is a loop.
        length: Its length [m].
        s: Arc length [m], finite; wrapped (closed) or clamped (open).

    Returns:
        The sample as a :data:`SampleTuple`.
    """
    n_nodes = points.shape[0]
    s, u, lap = wrap_arc(s, length, closed)
    i = segment_index(knots, seg.shape[0], u)
    j = i + 1 if i + 1 < n_nodes else 0
    chord = seg[i]
    f = min(max((u - knots[i]) / chord, 0.0), 1.0)
    tx = tangent[i, 0] + f * (tangent[j, 0] - tangent[i, 0])
    ty = tangent[i, 1] + f * (tangent[j, 1] - tangent[i, 1])
    tz = tangent[i, 2] + f * (tangent[j, 2] - tangent[i, 2])
    norm = math.sqrt(tx * tx + ty * ty + tz * tz)
    dx = points[j, 0] - points[i, 0]
    dy = points[j, 1] - points[i, 1]
    dz = points[j, 2] - points[i, 2]
    if norm < SPEED_FLOOR:  # tangents of the two ends nearly opposite
        tx, ty, tz, norm = dx, dy, dz, chord
    near = j if f >= NEAR_END else i
    return (
        s,
        lap,
        points[i, 0] + f * dx,
        points[i, 1] + f * dy,
        points[i, 2] + f * dz,
        tx / norm,
        ty / norm,
        tz / norm,
        curv[i] + f * (curv[j] - curv[i]),
        curv_xy[i] + f * (curv_xy[j] - curv_xy[i]),
        int(direction[near]),
        int(direction_xy[near]),
    )


@njit(cache=True, nogil=True)
def nearest_sample(
    points: np.ndarray,
    knots: np.ndarray,
    seg: np.ndarray,
    tangent: np.ndarray,
    curv: np.ndarray,
    curv_xy: np.ndarray,
    direction: np.ndarray,
    direction_xy: np.ndarray,
    closed: bool,
    length: float,
    h: np.ndarray,
    s_prev: float,
    ahead: float,
    behind: float,
) -> tuple[float, SampleTuple]:  # pragma: no cover
    """The windowed nearest point's squared distance and its sample (compiled).

    Args:
        points: (N, 3) nodes [m].
        knots: (N,) arc length of each node [m].
        seg: (M,) chord lengths [m].
        tangent: (N, 3) unit tangents.
        curv: (N,) Γ_xyz [1/m].
        curv_xy: (N,) Γ_xy [1/m].
        direction: (N,) ζ_xyz.
        direction_xy: (N,) ζ_xy.
        closed: Whether the path is a loop.
        length: Its length [m].
        h: (3,) point to project [m].
        s_prev: Previous progress [m], finite.
        ahead: Window ahead of s_prev [m], ≥ 0.
        behind: Window behind s_prev [m], ≥ 0.

    Returns:
        ``(d², sample)``: the squared distance [m²] of the window's nearest
        point (not finite when h is not) and the sample at its arc length,
        made monotone (never below s_prev, and for an open path at most
        ``length``).
    """
    s_best, d2 = window_nearest(points, knots, seg, closed, length, h, s_prev, ahead, behind)
    if not closed:
        s_prev = min(max(s_prev, 0.0), length)
    s = max(s_best, s_prev)
    if not closed:
        s = min(s, length)
    sample = interpolate(
        points, knots, seg, tangent, curv, curv_xy, direction, direction_xy, closed, length, s
    )
    return d2, sample


#: Columns of :func:`tick_table`: point x, y, z [m], arc length [m], unit tangent
#: x, y, z, Γ_xyz [1/m], Γ_xy [1/m], ζ_xyz, ζ_xy, chord length of the segment
#: starting at the node [m] (unused on the last node of an open path).
TABLE_COLUMNS = 12

#: Length of the buffer :func:`tick_sample` writes: the :data:`SampleTuple`
#: (12), the window's d² [m²], |h̃|² [m²] and the error term W(h̃)·h̃ / T0 (3) [m/s].
TICK_SLOTS = 17


def tick_table(
    points: np.ndarray,
    knots: np.ndarray,
    seg: np.ndarray,
    tangent: np.ndarray,
    curv: np.ndarray,
    curv_xy: np.ndarray,
    direction: np.ndarray,
    direction_xy: np.ndarray,
) -> np.ndarray:
    """Pack a path's kernel arrays (as :func:`nearest_sample` takes them) into one table.

    Args:
        points: (N, 3) nodes [m].
        knots: (N,) arc length of each node [m].
        seg: (M,) chord lengths [m] (M = N closed, N − 1 open).
        tangent: (N, 3) unit tangents.
        curv: (N,) Γ_xyz [1/m].
        curv_xy: (N,) Γ_xy [1/m].
        direction: (N,) ζ_xyz.
        direction_xy: (N,) ζ_xy.

    Returns:
        (N, :data:`TABLE_COLUMNS`) read-only table, the same values (ζ as floats).
    """
    n = points.shape[0]
    table = np.zeros((n, TABLE_COLUMNS))
    table[:, 0:3] = points
    table[:, 3] = knots
    table[:, 4:7] = tangent
    table[:, 7] = curv
    table[:, 8] = curv_xy
    table[:, 9] = direction
    table[:, 10] = direction_xy
    table[: seg.shape[0], 11] = seg
    table.flags.writeable = False
    return table


@njit(cache=True, nogil=True)
def tick_sample(
    table: np.ndarray,
    n_seg: int,
    closed: bool,
    length: float,
    h: np.ndarray,
    s_prev: float,
    ahead: float,
    behind: float,
    gains: tuple[float, float, float],
    T0: float,
    out: np.ndarray,
) -> None:  # pragma: no cover
    """The controller's nearest point, its sample and the error term of eq. (7) (compiled).

    The same search and sample as :func:`nearest_sample`, then the error
    h̃ = P_d − h and W(h̃)·h̃ / T0 with W(h̃)_m = W_m / (1 + |h̃_m|), in the
    operations of :func:`mmqp.controller.task_reference`.

    Args:
        table: (N, :data:`TABLE_COLUMNS`) from :func:`tick_table`.
        n_seg: Number of segments (M).
        closed: Whether the path is a loop.
        length: Its length [m].
        h: (3,) end-effector position [m].
        s_prev: Previous progress [m], finite.
        ahead: Window ahead of s_prev [m], ≥ 0.
        behind: Window behind s_prev [m], ≥ 0.
        gains: Error weights (W_x, W_y, W_z).
        T0: Control period [s].
        out: (:data:`TICK_SLOTS`,) buffer written: the sample's 12 numbers, the
            window's d² (not finite when h is not), |h̃|² and the error term.
    """
    d2, smp = nearest_sample(
        table[:, 0:3], table[:, 3], table[:n_seg, 11], table[:, 4:7], table[:, 7],
        table[:, 8], table[:, 9], table[:, 10], closed, length, h, s_prev, ahead, behind,
    )  # fmt: skip
    s, lap, px, py, pz, tx, ty, tz, curvature, curvature_xy, zeta, zeta_xy = smp
    out[0], out[1], out[2], out[3], out[4], out[5] = s, lap, px, py, pz, tx
    out[6], out[7], out[8], out[9], out[10], out[11] = (
        ty,
        tz,
        curvature,
        curvature_xy,
        zeta,
        zeta_xy,
    )
    ex, ey, ez = px - h[0], py - h[1], pz - h[2]
    out[12] = d2
    out[13] = ex * ex + ey * ey + ez * ez
    out[14] = gains[0] / (1.0 + abs(ex)) * ex / T0
    out[15] = gains[1] / (1.0 + abs(ey)) * ey / T0
    out[16] = gains[2] / (1.0 + abs(ez)) * ez / T0
