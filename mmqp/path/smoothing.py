"""Smoothing of measured point sets over arc length, before the curvature is taken.

A point set digitised, scanned or recorded by teaching carries measurement
noise; its curvature (a second derivative) amplifies that noise by 1/h², so a
circle of radius 1.5 m sampled every 6 mm with 1 mm of noise has curvature
errors a hundred times the curvature itself. :func:`smooth_points` fits a
penalised smooth curve to the points first:

* **Parameter.** The points are parameterised by their chord arc length u.
  A shift of a point *along* the path moves its u with it, so only the noise
  *across* the path is seen and removed; the along-path part is a change of
  sampling, which the curvature does not depend on.
* **Noise level σ** [m per coordinate]: given, or estimated by
  :func:`estimate_noise` from the residual of a local cubic through five
  consecutive points (the fourth divided difference, which a smooth curve
  leaves at the round-off level), scaled to an unbiased σ and taken as a
  median so that a few bad points do not inflate it. The noise across the
  path has :data:`ACROSS_COMPONENTS` components; σ is the standard deviation
  per coordinate of isotropic noise that has the measured variance across.
* **Fit** (a discrete smoothing spline, the Whittaker smoother): the points z
  minimise ``Σ|y_i − z_i|² + λ Σ_j Δ_j |D z|_j²`` where D is the second
  divided difference over arc length (non-uniform, wrapping round a closed
  path) and Δ_j the arc length it spans. λ = ρ·ℓ⁴ for a point density ρ [1/m]
  and a *smoothing length* ℓ [m]: a wave of wavelength 2πℓ keeps half of its
  amplitude.
* **Choice of ℓ.** Fitting the points as closely as the noise allows (the
  discrepancy principle) leaves far too much noise in a second derivative. ℓ
  is instead the shortest length at which the curvature noise left, σ_κ
  (propagated exactly through the fit, at a few points), is at most
  :data:`NOISE_FRACTION` of the path's mean curvature (at least
  :data:`CURVATURE_FLOOR`). The bias this costs grows as (ℓ/R)⁴ on a bend of
  radius R.
* **Resolvable?** :meth:`Smoothing.resolvable` is False when the curvature
  noise left stays above :data:`CURVATURE_NOISE_LIMIT` (ℓ reached the top of
  :data:`LENGTH_SEARCH`), when bends tighter than the smoothing length are
  flattened (:data:`FLATTEN_LIMIT`), or when the fit strays from the points
  by more than the noise explains (:data:`DEVIATION_LIMIT`); the caller warns.

On clean data σ is at the round-off level, ℓ is a small fraction of the point
spacing and the points are returned practically unchanged.
"""

from __future__ import annotations

import logging
import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:  # SciPy is imported when a path is smoothed (about 50 MB of memory)
    import scipy.sparse as sp

__all__ = [
    "ACROSS_COMPONENTS",
    "CHI2_MEDIAN",
    "CURVATURE_FLOOR",
    "CURVATURE_NOISE_LIMIT",
    "DEVIATION_LIMIT",
    "FLATTEN_LIMIT",
    "LENGTH_SEARCH",
    "NOISE_FRACTION",
    "Smoothing",
    "estimate_noise",
    "log_smoothing",
    "smooth_points",
]

logger = logging.getLogger(__name__)

ACROSS_COMPONENTS = 2
"""Components of the noise across a path in space (the along-path one moves the
chord parameter with the point and is not seen)."""

CHI2_MEDIAN = 2.0 * math.log(2.0)
"""Median of a χ² variable with :data:`ACROSS_COMPONENTS` = 2 degrees of freedom:
|r|²/σ² of the residual vector r across the path."""

NOISE_FRACTION = 0.01
"""Curvature noise left by the smoothing, as a fraction of the mean curvature."""

CURVATURE_FLOOR = 0.1
"""Smallest mean curvature the noise target is taken against [1/m] (a radius of
10 m), so that a straight line is not smoothed without end."""

DEVIATION_LIMIT = 1.5
"""Largest RMS deviation of the fit from the points, in units of the noise
across the path (√2·σ), that counts as resolved."""

CURVATURE_NOISE_LIMIT = 0.05
"""Largest standard deviation of the curvature noise left after smoothing that
counts as resolved [1/m]: the ROC law depends on tanh Γ, so this moves the
desired speed by at most about 5 % (k = 1)."""

FLATTEN_LIMIT = 0.5
"""Largest ℓ·Γ_max (smoothing length times the largest curvature) that counts as
resolved: above it, bends of radius below 2ℓ are noticeably flattened."""

LENGTH_SEARCH = (1e-3, 0.25)
"""Range searched for the smoothing length ℓ: from this fraction of the median
point spacing up to this fraction of the path's length."""

#: Points of the local cubic fit that estimates the noise (a fourth divided difference).
_NOISE_STENCIL = 5

#: Penalty order: second divided differences (a cubic smoothing spline).
_ORDER = 2

#: Tolerance on log ℓ of the search for the smoothing length.
_SEARCH_XTOL = 1e-3

#: Points at which the curvature noise is propagated through the fit.
_NOISE_PROBES = 9


class Smoothing(NamedTuple):
    """The smooth fit of a measured point set (see the module docstring).

    Attributes:
        points: (N, 3) smoothed points, one per input point [m].
        noise: noise level σ used, per coordinate [m].
        estimated: whether ``noise`` was estimated from the data (else given).
        rms_deviation: RMS distance of the smoothed points from the input points [m].
        length_scale: smoothing length ℓ [m] (0 when nothing was smoothed).
        curvature_noise: standard deviation of the curvature noise left [1/m].
    """

    points: NDArray[np.float64]
    noise: float
    estimated: bool
    rms_deviation: float
    length_scale: float
    curvature_noise: float

    def resolvable(self, max_curvature: float) -> bool:
        """Whether the curvature is resolved at this noise (module docstring).

        Args:
            max_curvature: largest curvature of the smoothed path [1/m].
        """
        across = math.sqrt(ACROSS_COMPONENTS) * self.noise
        return (
            self.curvature_noise <= CURVATURE_NOISE_LIMIT
            and self.length_scale * max_curvature <= FLATTEN_LIMIT
            and self.rms_deviation <= DEVIATION_LIMIT * across
        )


def _arc_parameter(points: NDArray[np.float64], closed: bool) -> tuple[NDArray[np.float64], float]:
    """(N,) chord arc length at each point [m] and the length (with the closing chord)."""
    chords = np.linalg.norm(np.diff(points, axis=0), axis=1)
    u = np.concatenate(([0.0], np.cumsum(chords)))
    length = float(u[-1] + np.linalg.norm(points[0] - points[-1])) if closed else float(u[-1])
    return u, length


def _stencils(
    u: NDArray[np.float64], length: float, closed: bool, width: int
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Index windows of ``width`` consecutive points and their parameter offsets.

    Returns:
        ``(idx, offsets)``: (M, width) point indices and (M, width) offsets of
        u from the window's first point [m]; M = N (wrapping) for a closed
        path, N − width + 1 for an open one.
    """
    n = u.size
    if closed:
        start = np.arange(n)
        raw = start[:, None] + np.arange(width)
        u_ext = np.concatenate((u, u + length))
        offsets = u_ext[raw] - u_ext[raw[:, :1]]
        return raw % n, offsets
    start = np.arange(n - width + 1)
    idx = start[:, None] + np.arange(width)
    return idx, u[idx] - u[idx[:, :1]]


def _divided_weights(offsets: NDArray[np.float64], order: int) -> NDArray[np.float64]:
    """(M, w) weights of the ``order``-th derivative of the interpolating polynomial.

    With ``w = order + 1`` points the derivative is constant (``order!`` times
    the divided difference), so it does not matter where it is evaluated.
    """
    width = offsets.shape[1]
    scale = offsets[:, -1:]  # spans of the windows, > 0
    x = offsets / scale
    vander = x[:, np.newaxis, :] ** np.arange(width)[np.newaxis, :, np.newaxis]
    rhs = np.zeros((offsets.shape[0], width, 1))
    rhs[:, order, 0] = math.factorial(order)
    w = np.linalg.solve(vander, rhs)[:, :, 0]
    return w / scale**order


def estimate_noise(points: NDArray[np.float64], closed: bool) -> float:
    """Estimate the noise level σ across the path, per coordinate [m].

    Each run of five consecutive points gives the residual r = Σ w_j y_j of
    their fourth divided difference (zero for any cubic), and r/|w| has the
    noise σ per coordinate; the along-path part moves with the chord parameter,
    so |r/|w||²/σ² is χ² with :data:`ACROSS_COMPONENTS` degrees of freedom for
    isotropic noise, and σ² is its median over the runs divided by
    :data:`CHI2_MEDIAN` (robust to a few bad points).

    Args:
        points: (N, 3) distinct consecutive points [m], N ≥ 5.
        closed: whether the path wraps round.

    Returns:
        σ [m] (0 for fewer than five points).
    """
    if points.shape[0] < _NOISE_STENCIL:
        return 0.0
    u, length = _arc_parameter(points, closed)
    idx, offsets = _stencils(u, length, closed, _NOISE_STENCIL)
    w = _divided_weights(offsets, _NOISE_STENCIL - 1)
    residual = np.einsum("mj,mjc->mc", w, points[idx]) / np.linalg.norm(w, axis=1)[:, None]
    squared = np.sum(residual**2, axis=1)
    return float(np.sqrt(np.median(squared) / CHI2_MEDIAN))


def _penalty(u: NDArray[np.float64], length: float, closed: bool) -> sp.csc_matrix:
    """(N, N) sparse P = Dᵀ diag(Δ) D of the second divided differences over arc length."""
    import scipy.sparse as sp

    n = u.size
    idx, offsets = _stencils(u, length, closed, _ORDER + 1)
    w = _divided_weights(offsets, _ORDER)
    span = offsets[:, -1] / _ORDER
    rows = np.repeat(np.arange(idx.shape[0]), idx.shape[1])
    d = sp.csr_matrix((w.ravel(), (rows, idx.ravel())), shape=(idx.shape[0], n))
    return sp.csc_matrix(d.T @ sp.diags(span) @ d)


def _fit(
    points: NDArray[np.float64], penalty: sp.csc_matrix, lam: float
) -> tuple[NDArray[np.float64], object]:
    """Smoothed points for weight λ, and the factorisation of I + λP."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    n = points.shape[0]
    factor = splu(sp.csc_matrix(sp.identity(n) + lam * penalty))
    return factor.solve(points), factor


def _second_derivative(
    smoothed: NDArray[np.float64], closed: bool
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Index windows and weights of d²p/ds² on the smoothed points' own arc length."""
    u, length = _arc_parameter(smoothed, closed)
    idx, offsets = _stencils(u, length, closed, _ORDER + 1)
    return idx, _divided_weights(offsets, _ORDER)


def _curvature_noise(
    stencil: tuple[NDArray[np.int64], NDArray[np.float64]], factor: object, sigma: float
) -> float:
    """Median standard deviation of the curvature noise at a few points [1/m].

    The second derivative at a point is a weighted sum wᵢ of smoothed points,
    each a row of S = (I + λP)⁻¹ applied to the data; so its noise per
    coordinate is σ·|S wᵢ| (S is symmetric), and on an arc-length parameter
    (|p'| = 1) that is the noise of the curvature.
    """
    idx, w = stencil
    n = int(idx.max()) + 1
    probes = np.unique(np.linspace(0, idx.shape[0] - 1, _NOISE_PROBES).astype(int))
    spread = []
    for m in probes:
        row = np.zeros(n)
        np.add.at(row, idx[m], w[m])
        spread.append(float(np.linalg.norm(factor.solve(row))))  # type: ignore[attr-defined]
    return sigma * float(np.median(spread))


def _reference_curvature(
    smoothed: NDArray[np.float64], stencil: tuple[NDArray[np.int64], NDArray[np.float64]]
) -> float:
    """Mean |d²p/ds²| of the smoothed points, at least :data:`CURVATURE_FLOOR` [1/m]."""
    idx, w = stencil
    second = np.einsum("mj,mjc->mc", w, smoothed[idx])
    return max(float(np.mean(np.linalg.norm(second, axis=1))), CURVATURE_FLOOR)


def smooth_points(
    points: NDArray[np.float64], closed: bool, noise: float | None = None
) -> Smoothing:
    """Fit a smooth curve to measured points (the module docstring).

    Args:
        points: (N, 3) distinct consecutive points [m], N ≥ 3.
        closed: whether the path wraps round.
        noise: noise level σ per coordinate [m], > 0; None to estimate it
            (:func:`estimate_noise`).

    Returns:
        The fit; its points equal the input when the noise is too small to
        matter (the curvature noise is below its target without smoothing).
    """
    estimated = noise is None
    sigma = estimate_noise(points, closed) if noise is None else float(noise)
    unchanged = Smoothing(points.copy(), sigma, estimated, 0.0, 0.0, 0.0)
    n = points.shape[0]
    if sigma <= 0.0 or n < _ORDER + 2:
        return unchanged
    u, length = _arc_parameter(points, closed)
    penalty = _penalty(u, length, closed)
    density = n / length

    def attempt(log_ell: float) -> tuple[NDArray[np.float64], float, float]:
        smoothed, factor = _fit(points, penalty, density * math.exp(log_ell) ** (2 * _ORDER))
        stencil = _second_derivative(smoothed, closed)
        spread = _curvature_noise(stencil, factor, sigma)
        return smoothed, spread, NOISE_FRACTION * _reference_curvature(smoothed, stencil)

    def excess(log_ell: float) -> float:
        _, spread, allowed = attempt(log_ell)
        return math.log(spread / allowed)

    lo = math.log(LENGTH_SEARCH[0] * float(np.median(np.diff(u))))
    hi = math.log(LENGTH_SEARCH[1] * length)
    if excess(lo) <= 0.0:
        return unchanged
    from scipy.optimize import brentq

    log_ell = hi if excess(hi) >= 0.0 else brentq(excess, lo, hi, xtol=_SEARCH_XTOL)
    smoothed, spread, _ = attempt(log_ell)
    return Smoothing(smoothed, sigma, estimated, _rms(smoothed - points), math.exp(log_ell), spread)


def log_smoothing(name: str, fit: Smoothing, max_curvature: float) -> None:
    """Log what the smoothing of path ``name`` did; warn when its curvature is not resolved.

    Args:
        name: label of the path.
        fit: the smoothing.
        max_curvature: largest curvature of the smoothed path [1/m].
    """
    logger.info(
        "path %r: noise %.3g m per coordinate (%s), smoothed over %.3g m; RMS deviation "
        "from the points %.3g m, curvature noise left %.3g 1/m",
        name, fit.noise, "estimated" if fit.estimated else "given", fit.length_scale,
        fit.rms_deviation, fit.curvature_noise,
    )  # fmt: skip
    if not fit.resolvable(max_curvature):
        logger.warning(
            "path %r: the curvature is not resolvable at a noise of %.3g m: smoothing length "
            "%.3g m against a smallest radius of %.3g m, curvature noise %.3g 1/m, RMS deviation "
            "%.3g m; the speed law sees a distorted curvature (see docs/own-path.md)",
            name, fit.noise, fit.length_scale, 1.0 / max(max_curvature, 1e-300),
            fit.curvature_noise, fit.rms_deviation,
        )  # fmt: skip


def _rms(deviation: NDArray[np.float64]) -> float:
    """RMS of the row norms of an (N, 3) array [m]."""
    return float(np.sqrt(np.mean(np.sum(deviation**2, axis=1))))
