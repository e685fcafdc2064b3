"""The nearest point of a polyline to a point, searched in an arc-length window.

:func:`window_nearest` is the controller's search, compiled with numba: it turns
an arc-length window ``[s_prev − behind, s_prev + ahead]`` into a run of
consecutive segments, projects the point on each of them and returns the arc
length of the nearest projection (the lowest s on a tie), the two end segments
cut to the window. It works on the per-node arrays a path keeps anyway (node
points, arc length of each node, chord lengths): segment j runs from node j to
node j + 1, the closing segment of a loop from the last node back to node 0,
and a window crossing the lap boundary (or longer than a lap) is walked by
index arithmetic, so no segment table is laid out or copied.
:func:`segment_index` is the binary search of the segment holding an arc
length, shared with the path sample (:mod:`mmqp.path.sample`).

The module knows nothing about curvature or paths as values:
:meth:`mmqp.path.Path.nearest` checks the arguments and keeps the result
monotone.

:class:`GlobalSearch` is the re-search of the controller for when the window
has lost the path (the end effector pushed or started far from the part of the
path the window covers): the nearest point over every segment of the path,
from per-segment data precomputed once from a path's public attributes (node
points, arc lengths, closedness, length), placed on the lap at or after the
previous progress.

The compiled functions are compiled on first use and cached on disk
(``cache=True``), like the plant's (:mod:`mmqp.plant.kernel`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["GlobalSearch", "segment_index", "window_nearest", "wrap_arc"]


def _readonly(array: NDArray[Any]) -> NDArray[Any]:
    array.flags.writeable = False
    return array


@njit(cache=True, nogil=True)
def wrap_arc(s: float, length: float, closed: bool) -> tuple[float, float, int]:  # pragma: no cover
    """Return ``(s, u, lap)``: s clamped (open) or kept, u in [0, length], lap (compiled)."""
    if closed:
        lap = math.floor(s / length)
        u = s - lap * length
        if u >= length:  # round-off just below a lap boundary
            u -= length
            lap += 1
        return s, max(u, 0.0), int(lap)
    s = min(max(s, 0.0), length)
    return s, s, 0


@njit(cache=True, nogil=True)
def segment_index(knots: np.ndarray, n_seg: int, u: float) -> int:  # pragma: no cover
    """Index of the segment holding arc length ``u`` (compiled).

    Args:
        knots: (N,) arc length of each node [m], non-decreasing; node N (the
            end of a loop's closing segment) is not needed.
        n_seg: Number of segments (N for a loop, N − 1 for an open polyline).
        u: Arc length [m], wrapped into [0, length].

    Returns:
        The last j with ``knots[j] ≤ u``, clamped to ``[0, n_seg − 1]``.
    """
    lo, hi = 0, knots.shape[0]  # first index with knots[i] > u, by bisection
    while lo < hi:
        mid = (lo + hi) // 2
        if u < knots[mid]:
            hi = mid
        else:
            lo = mid + 1
    return min(max(lo - 1, 0), n_seg - 1)


@njit(cache=True, nogil=True)
def window_nearest(
    points: np.ndarray,
    knots: np.ndarray,
    seg: np.ndarray,
    closed: bool,
    length: float,
    h: np.ndarray,
    s_prev: float,
    ahead: float,
    behind: float,
) -> tuple[float, float]:  # pragma: no cover
    """Nearest point to ``h`` in the window ``[s_prev − behind, s_prev + ahead]`` (compiled).

    Args:
        points: (N, 3) nodes [m].
        knots: (N,) arc length of each node [m] (``knots[0] = 0``).
        seg: (M,) chord length of each segment [m] (M = N closed, N − 1 open).
        closed: Whether the polyline is a loop.
        length: Its length [m] (with the closing chord).
        h: (3,) point to project [m].
        s_prev: Previous progress [m], finite (unwrapped on a loop).
        ahead: Window ahead of s_prev [m], ≥ 0.
        behind: Window behind s_prev [m], ≥ 0.

    Returns:
        ``(s, d²)``: the unwrapped arc length of the nearest projection (not yet
        made monotone) [m] and its squared distance [m²] (not finite when h is
        not).
    """
    n_nodes = points.shape[0]
    n_seg = seg.shape[0]
    if closed:
        lo, hi = s_prev - behind, s_prev + ahead
    else:
        s_prev = min(max(s_prev, 0.0), length)
        lo, hi = max(s_prev - behind, 0.0), min(s_prev + ahead, length)
    _, u_lo, lap_lo = wrap_arc(lo, length, closed)
    _, u_hi, lap_hi = wrap_arc(hi, length, closed)
    first = segment_index(knots, n_seg, u_lo)
    last = (lap_hi - lap_lo) * n_seg + segment_index(knots, n_seg, u_hi)
    offset = lap_lo * length  # unwrapped s of the start of the lap of `lo`
    two_laps = last < (2 if closed else 1) * n_seg  # the window's usual case
    hx, hy, hz = h[0], h[1], h[2]
    best_d2, best_s = 0.0, 0.0
    for g in range(first, last + 1):
        j = g % n_seg
        k = g // n_seg
        # the sums of the two-lap start table then the lap's offset, or of a longer window
        start = (knots[j] + k * length) + offset if two_laps else knots[j] + (offset + k * length)
        nxt = j + 1 if j + 1 < n_nodes else 0
        ax, ay, az = points[j, 0], points[j, 1], points[j, 2]
        dx, dy, dz = points[nxt, 0] - ax, points[nxt, 1] - ay, points[nxt, 2] - az
        rx, ry, rz = hx - ax, hy - ay, hz - az
        chord = seg[j]
        t = (rx * dx + ry * dy + rz * dz) * (1.0 / chord**2)
        t = min(max(t, 0.0), 1.0)
        if g == first:  # only the two end segments of the window are cut by it
            t = max(t, (lo - start) / chord)
        if g == last:
            t = min(t, (hi - start) / chord)
        ox, oy, oz = rx - t * dx, ry - t * dy, rz - t * dz
        d2 = ox * ox + oy * oy + oz * oz
        if g == first or d2 < best_d2:
            best_d2, best_s = d2, start + t * chord
    return best_s, best_d2


class GlobalSearch:
    """The nearest point of a whole polyline, for the re-search when the window is lost.

    Args:
        points: (N, 3) nodes of the path [m] (``Path.points``).
        s: (N,) arc length of each node [m] (``Path.s``).
        length: Length of the path (one lap) [m].
        closed: Whether the path is a loop (segment N − 1 → 0 included).
    """

    __slots__ = ("_a", "_closed", "_d", "_inv2", "_length", "_seg", "_start")

    def __init__(
        self, points: NDArray[np.float64], s: NDArray[np.float64], length: float, closed: bool
    ) -> None:
        pts = np.asarray(points, dtype=float)
        ends = np.vstack([pts, pts[:1]]) if closed else pts
        knots = np.append(np.asarray(s, dtype=float), length) if closed else np.asarray(s)
        d = np.diff(ends, axis=0)
        seg = np.diff(knots)
        keep = seg > 0.0  # repeated nodes make no segment
        self._a = _readonly(ends[:-1][keep])
        self._d = _readonly(d[keep])
        self._seg = _readonly(seg[keep])
        self._inv2 = _readonly(1.0 / self._seg**2)
        self._start = _readonly(knots[:-1][keep])
        self._length = float(length)
        self._closed = bool(closed)

    def find(self, h: NDArray[np.float64], s_prev: float) -> tuple[float, float]:
        """Return the nearest point's arc length, never below ``s_prev``, and its distance².

        Args:
            h: (3,) point to project [m], finite.
            s_prev: Previous progress [m] (unwrapped on a closed path).

        Returns:
            ``(s, d²)``: on a closed path s is the unwrapped arc length of the
            nearest point on the first lap where it is ≥ s_prev; on an open path
            max(nearest, s_prev) (progress never goes back); d² [m²] is the squared
            distance from h to the nearest point.
        """
        rel = h - self._a
        t = np.einsum("ij,ij->i", rel, self._d) * self._inv2
        np.minimum(np.maximum(t, 0.0, out=t), 1.0, out=t)
        off = rel - t[:, None] * self._d
        dist2 = np.einsum("ij,ij->i", off, off)
        k = int(np.argmin(dist2))
        u = float(self._start[k] + t[k] * self._seg[k])
        if not self._closed:
            return max(u, s_prev), float(dist2[k])
        laps = math.ceil((s_prev - u) / self._length)
        return u + max(laps, 0) * self._length, float(dist2[k])
