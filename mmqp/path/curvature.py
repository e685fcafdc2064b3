"""Curvature of a point set: arc-length differences, tangent, Γ and ζ at every point.

:func:`arc_derivatives` takes p' = dp/ds and p'' = d²p/ds² along the arc
length s of the polyline; :func:`curvature_profile` turns them into what a
:class:`mmqp.path.Path` stores per point:

* Γ_xyz = |p'×p''|/|p'|³ and Γ_xy = |x'y'' − y'x''|/(x'² + y'²)^{3/2} [1/m]
  (the second is the curvature of the floor projection r = [x, y, 0]);
* ζ_xyz = sign((p'×p'')·n) for a unit reference axis n, ζ_xy = sign(x'y'' − y'x'');
* curvature at the round-off level of collinear points is exactly 0, and ζ is
  0 there (:data:`ROUND_OFF_FACTOR`);
* where the floor projection stands still Γ_xy = 0, ζ_xy = 0 (:data:`XY_SPEED_FLOOR`);
* at a cusp (:data:`SPEED_FLOOR`) the tangent is the chord ahead, Γ = |p''| and ζ = 0.

The module knows nothing about paths as values, only about arrays of points.

Where this departs from the printed paper (Acosta Núñez et al. 2019, see
docs/model.md, "Where mmqp departs from the paper"):

* §4.1.2 / eq. (3): Γ is the **curvature** κ = |ṗ×p̈|/|ṗ|³ in 1/m (the paper
  calls it "radius of curvature").
* §4.1.2: the printed first difference ṗ(k) = (p(k−1) − p(k+1))/(2Ts) has a
  sign slip; the central difference used here is p(k+1) − p(k−1) over the
  step, so that ζ has the right sign.
* Ts in the differences: the point set has no time stamps, so the derivatives
  are taken with respect to the arc length s (ṗ = dp/ds) with non-uniform
  formulas of second order (:func:`arc_derivatives`); Γ then does not depend
  on how the points are spaced, and stays accurate on uneven steps.
* eq. (14): |ṙ×r̈|³/|ṙ|³ is an exponent slip; Γ_xy = |ṙ×r̈|/|ṙ|³ as in eq. (15).
* eqs. (14)/(15), ζ: a vector has no sign. ζ_xy is the sign of the z
  component of ṙ×r̈ (r = [x, y, 0]); ζ_xyz is the sign of (ṗ×p̈)·n for a
  reference axis n (default +z, the ``reference_axis`` option).
"""

from __future__ import annotations

import math
from typing import NamedTuple, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import reject
from ..errors import PathError

__all__ = [
    "BLOCK_ROWS",
    "ROUND_OFF_FACTOR",
    "SPEED_FLOOR",
    "XY_SPEED_FLOOR",
    "CurvatureProfile",
    "arc_derivatives",
    "curvature_profile",
    "fd_weights",
    "unit_axis",
]

ROUND_OFF_FACTOR = 64.0
"""Curvature below ``ROUND_OFF_FACTOR·ε·scale/(h₋h₊)`` (ε machine epsilon,
scale the largest |coordinate|) is round-off of collinear points; it is set to
exactly 0 and its direction ζ to 0."""

SPEED_FLOOR = 1e-3
"""|dp/ds| below this (a turn of more than about 179.9° between two chords)
marks a cusp; the tangent there falls back to the chord ahead, the curvature
is |d²p/ds²| and the directions are 0."""

XY_SPEED_FLOOR = 1e-6
"""|dr/ds| of the floor projection below this (the path runs straight up or
down) gives Γ_xy = 0 and ζ_xy = 0: the projection stands still there."""

_EPS = float(np.finfo(float).eps)

#: Points of the stencil of p''' (the unevenness correction of p'').
_P3_WIDTH = 5

#: Points of the one-sided p'' at an open end (exact for cubics).
_END_WIDTH = 4

BLOCK_ROWS = 16_384
"""Points :func:`curvature_profile` computes at a time: its temporaries (windows,
weights, derivatives) take about 1 KB a point, so a block stays near 16 MB
whatever the length of the path."""


class CurvatureProfile(NamedTuple):
    """Tangent, curvature and direction of curvature at every point of a point set.

    Attributes:
        tangent: (N, 3) unit tangent dp/ds.
        curvature: (N,) spatial curvature Γ_xyz [1/m].
        curvature_xy: (N,) curvature Γ_xy of the floor projection [1/m].
        direction: (N,) ζ_xyz ∈ {−1, 0, +1} (int64).
        direction_xy: (N,) ζ_xy ∈ {−1, 0, +1} (int64).
        cusp: (N,) True where the path turns back on itself (|p'| < :data:`SPEED_FLOOR`).
    """

    tangent: NDArray[np.float64]
    curvature: NDArray[np.float64]
    curvature_xy: NDArray[np.float64]
    direction: NDArray[np.int64]
    direction_xy: NDArray[np.int64]
    cusp: NDArray[np.bool_]


def fd_weights(offsets: NDArray[np.float64], order: int) -> NDArray[np.float64]:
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
    # float64 by construction; numpy's stubs widen a power with an int exponent array
    return cast(NDArray[np.float64], np.linalg.solve(vandermonde, rhs))


def _window_weights(
    s_knots: NDArray[np.float64],
    length: float,
    closed: bool,
    width: int,
    back: int,
    order: int,
    rows: NDArray[np.int64],
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Weights of the ``order``-th derivative at the points ``rows`` from a window of points.

    The window of point i holds ``width`` consecutive points starting ``back``
    points before i (wrapping round a closed path; shifted inside an open one
    near its ends, so one-sided there); the weights are those of the
    polynomial through them (as :func:`fd_weights`) at the point's arc length.
    Each row depends on its own window only, so a block of rows gives the same
    weights as the whole path.

    Args:
        s_knots: (N,) arc length at each point [m].
        length: length of a closed path, with the closing chord [m].
        closed: whether the path wraps round.
        width: points in a window (≤ N).
        back: points of the window before the point itself.
        order: derivative order (< width).
        rows: (R,) indices of the points wanted.

    Returns:
        ``(idx, w)``: (R, width) point indices and (R, width) weights [1/m^order].
    """
    n = s_knots.size
    i = rows
    start = i - back if closed else np.clip(i - back, 0, n - width)
    raw = start[:, None] + np.arange(width)
    s_raw = s_knots[raw % n] + np.floor_divide(raw, n) * length if closed else s_knots[raw]
    offsets = s_raw - s_knots[i][:, None]
    scale = np.max(np.abs(offsets), axis=1, keepdims=True)
    vander = (offsets / scale)[:, np.newaxis, :] ** np.arange(width)[np.newaxis, :, np.newaxis]
    rhs = np.zeros((i.size, width, 1))
    rhs[:, order, 0] = math.factorial(order)
    weights = np.linalg.solve(vander, rhs)[:, :, 0] / scale**order
    return raw % n, weights


def _apply(
    points: NDArray[np.float64],
    window: tuple[NDArray[np.int64], NDArray[np.float64]],
    rows: NDArray[np.int64],
) -> NDArray[np.float64]:
    """(R, 3) Σ_j w_ij (p_idx_ij − p_i) at the points ``rows``: a derivative from window weights."""
    idx, w = window
    return cast(
        NDArray[np.float64], np.einsum("nj,njc->nc", w, points[idx] - points[rows][:, None, :])
    )


def arc_derivatives(
    points: NDArray[np.float64],
    seg: NDArray[np.float64],
    closed: bool,
    rows: NDArray[np.int64] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """First and second derivatives dp/ds, d²p/ds² at every point, second-order on any steps.

    p' is the three-point formula (central, or one-sided at an open end),
    which is second-order on uneven steps. The three-point p'' is only
    first-order there: its error is (h₊ − h₋)/3 times p''' (h₋, h₊ the steps
    before and after). p'' is the three-point formula minus that term, with
    p''' from the five points i−2…i+2 (shifted inside near an open end; at an
    open end itself p'' is the one-sided four-point formula), so it is
    second-order on any steps, and on uniform steps (h₊ = h₋) it is the
    three-point formula itself: uniformly sampled paths keep their values.
    With fewer than five points p'' is the three-point formula.

    Args:
        points: (N, 3) distinct consecutive points [m].
        seg: (M,) chord lengths [m]; M = N for a closed path (the last one is
            the closing chord), N − 1 for an open one.
        closed: whether the path wraps round.
        rows: (R,) indices of the points wanted (the same values as those rows
            of the whole path); None for every point.

    Returns:
        ``(d1, d2, hh)``: (R, 3) dp/ds [-], (R, 3) d²p/ds² [1/m], and (R,) the
        product of the two step lengths next to each point (one-sided at an
        open end) [m²] (used for the round-off floor).
    """
    n = points.shape[0]
    s = np.concatenate(([0.0], np.cumsum(seg)))
    return _derivatives(points, seg, closed, s, np.arange(n) if rows is None else rows)


def _derivatives(
    points: NDArray[np.float64],
    seg: NDArray[np.float64],
    closed: bool,
    s: NDArray[np.float64],
    rows: NDArray[np.int64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """:func:`arc_derivatives` at ``rows``, given s = [0, cumsum(seg)] [m]."""
    n = points.shape[0]
    s_knots, length = s[:n], float(s[-1])
    d1 = _apply(points, _window_weights(s_knots, length, closed, 3, 1, 1, rows), rows)
    d2 = _apply(points, _window_weights(s_knots, length, closed, 3, 1, 2, rows), rows)
    if closed:
        h_before, h_after = seg[rows - 1], seg[rows]
    else:
        steps = np.concatenate(([0.0], seg, [0.0]))
        h_before, h_after = steps[rows], steps[rows + 1]
    if n >= _P3_WIDTH:
        d3 = _apply(points, _window_weights(s_knots, length, closed, _P3_WIDTH, 2, 3, rows), rows)
        d2 -= ((h_after - h_before) / 3.0)[:, None] * d3
        ends = rows[(rows == 0) | (rows == n - 1)]
        if not closed and ends.size:
            end_weights = _window_weights(s_knots, length, closed, _END_WIDTH, 0, 2, ends)
            d2[np.searchsorted(rows, ends)] = _apply(points, end_weights, ends)
    if closed:
        hh = seg[rows - 1] * seg[rows]
    else:
        before = seg[np.clip(rows - 1, 0, n - 2)]
        after = seg[np.clip(rows, 0, n - 2)]
        before[rows == 0] = seg[1]
        after[rows == n - 1] = seg[-2]
        hh = before * after
    return d1, d2, hh


def unit_axis(reference_axis: ArrayLike) -> NDArray[np.float64]:
    """Return the (3,) unit reference axis n of ζ_xyz = sign((p'×p'')·n).

    Raises:
        PathError: not a (3,) finite non-zero vector.
    """
    accepted = "a (3,) finite non-zero vector"
    try:
        axis = np.array(reference_axis, dtype=float)
    except (TypeError, ValueError) as exc:
        raise reject("reference_axis", reference_axis, accepted, error=PathError) from exc
    if axis.shape != (3,) or not np.isfinite(axis).all() or np.linalg.norm(axis) == 0.0:
        raise reject("reference_axis", axis.tolist(), accepted, error=PathError)
    return axis / np.linalg.norm(axis)


def _ahead_chords(
    points: NDArray[np.float64], closed: bool, rows: NDArray[np.int64]
) -> NDArray[np.float64]:
    """(R, 3) unit chord from each point to the next (the last open one: the chord before)."""
    n = points.shape[0]
    nxt = rows + 1
    start = rows.copy()
    last = rows == n - 1
    if closed:
        nxt[last] = 0
    else:
        nxt[last], start[last] = n - 1, n - 2
    chord = points[nxt] - points[start]
    chord /= np.linalg.norm(chord, axis=1)[:, None]
    return chord


def curvature_profile(
    points: NDArray[np.float64],
    seg: NDArray[np.float64],
    closed: bool,
    axis: NDArray[np.float64],
) -> CurvatureProfile:
    """Tangent, Γ_xyz, Γ_xy, ζ_xyz and ζ_xy at every point (the module docstring).

    Computed :data:`BLOCK_ROWS` points at a time (each point's values depend
    on its own window only), so that the temporaries stay small on a huge path.

    Args:
        points: (N, 3) distinct consecutive points [m].
        seg: (M,) chord lengths [m], as for :func:`arc_derivatives`.
        closed: whether the path wraps round.
        axis: (3,) unit reference axis n of ζ_xyz.

    Returns:
        The profile; the caller reports the cusps (``profile.cusp``).
    """
    n = points.shape[0]
    s = np.concatenate(([0.0], np.cumsum(seg)))
    scale = max(1.0, float(np.max(np.abs(points))))
    out = CurvatureProfile(
        np.empty((n, 3)), np.empty(n), np.empty(n), np.empty(n, dtype=np.int64),
        np.empty(n, dtype=np.int64), np.empty(n, dtype=bool),
    )  # fmt: skip
    for lo in range(0, n, BLOCK_ROWS):
        rows = np.arange(lo, min(lo + BLOCK_ROWS, n))
        block = _profile_rows(points, seg, closed, axis, s, scale, rows)
        for whole, part in zip(out, block, strict=True):
            whole[lo : lo + rows.size] = part
    return out


def _profile_rows(
    points: NDArray[np.float64],
    seg: NDArray[np.float64],
    closed: bool,
    axis: NDArray[np.float64],
    s: NDArray[np.float64],
    scale: float,
    rows: NDArray[np.int64],
) -> CurvatureProfile:
    """The profile at the points ``rows`` (s = [0, cumsum(seg)], scale = max(1, max |p|))."""
    d1, d2, hh = _derivatives(points, seg, closed, s, rows)
    speed = np.linalg.norm(d1, axis=1)
    cusp = speed < SPEED_FLOOR
    speed_safe = np.maximum(speed, SPEED_FLOOR)
    noise = ROUND_OFF_FACTOR * _EPS * scale / hh  # round-off level of |p''| [1/m]

    tangent = np.where(cusp[:, None], _ahead_chords(points, closed, rows), d1 / speed_safe[:, None])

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
    bent_xy = (speed_xy >= XY_SPEED_FLOOR) & (np.abs(cross_z) > speed_xy * noise)
    speed_xy_safe = np.maximum(speed_xy, XY_SPEED_FLOOR)
    curvature_xy = np.where(bent_xy, np.abs(cross_z) / speed_xy_safe**3, 0.0)
    direction_xy = np.where(bent_xy, np.sign(cross_z), 0.0).astype(np.int64)

    # At a cusp p' vanishes and so does p'×p''; |p''| (the curvature of a
    # unit-speed curve, about 2/h at a reversal) is the large finite value.
    curvature = np.where(cusp, np.linalg.norm(d2, axis=1), curvature)
    curvature_xy = np.where(cusp, np.hypot(d2[:, 0], d2[:, 1]), curvature_xy)
    direction[cusp] = 0
    direction_xy[cusp] = 0
    return CurvatureProfile(tangent, curvature, curvature_xy, direction, direction_xy, cusp)
