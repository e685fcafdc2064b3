"""The tracking-error model behind the energy law's error budget, and its fit.

The end effector's distance from the path, |h̃| [m], while it moves at speed
v [m/s] along a stretch where the path's spatial curvature (the one the
paper's ROC law reads) has RMS Γ [1/m] and its derivative along the path has
RMS Γ' [1/m²], is modelled as

    e(v, Γ, Γ') = e0 + e1·v + e2·Γ·v² + e3·Γ'·v³     [m]

* ``e0``: what the robot does not hold even at rest [m];
* ``e1·v``: the lag of the velocity loops and the ground along the path [s];
* ``e2·Γ·v²``: the lag across the path in a curve, proportional to the
  centripetal acceleration Γ·v² [s²];
* ``e3·Γ'·v³``: the lag behind a changing curve, proportional to the rate of
  change of the centripetal acceleration, Γ'·v³ [s³]. On this robot this is
  the main term: the feed-forward holds a circle to a few hundredths of a
  millimetre, the errors come where the curvature changes.

Γ and Γ' are read from the path by :func:`error_features`: the curvature on a
uniform grid, smoothed over :data:`SMOOTHING` metres, differentiated, and both
taken as RMS over a centred window of :data:`WINDOW` metres, so that a point's
features describe the stretch round it.

Two such models are fitted by linear least squares to steady stretches of
the identification runs (:mod:`mmqp.speed.energy.ident`): one to each
stretch's RMS error (the one the budget uses) and one to its largest error
(reported). The start from rest is not in the model; docs/energy-law.md
reports how far it is off on runs it was not fitted on.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from .model import MAX_CONDITION, SPEED_RESOLUTION, IdentificationError

__all__ = [
    "ERROR_TERMS",
    "FEATURE_STEP",
    "SMOOTHING",
    "WINDOW",
    "ErrorFit",
    "ErrorModel",
    "ErrorSample",
    "error_features",
    "fit_error_model",
]

#: Names of the fitted coefficients, in the order of the design matrix's columns.
ERROR_TERMS = ("e0", "e1", "e2", "e3")

#: Grid step of the error features [m].
FEATURE_STEP = 0.025

#: Boxcar over which the curvature is smoothed before it is differentiated [m].
SMOOTHING = 0.25

#: Centred window of the features' RMS [m].
WINDOW = 0.5

#: Fewest distinct speeds (rounded to 1 cm/s) and curvatures a fit needs.
MIN_ERROR_SPEEDS = 2

#: Two curvatures closer than this count as one for the excitation check [1/m].
_CURVATURE_RESOLUTION = 1e-3

#: Bisection steps of :meth:`ErrorModel.speed_cap` (v_max·2⁻⁴⁰ < 1e-9 m/s).
BISECTIONS = 40


def _boxcar(x: NDArray[np.float64], half: int, closed: bool) -> NDArray[np.float64]:
    """Return the centred moving average of x over 2·half + 1 samples."""
    if half <= 0:
        return x
    kernel = np.full(2 * half + 1, 1.0 / (2 * half + 1))
    padded = np.pad(x, half, mode="wrap" if closed else "edge")
    return np.convolve(padded, kernel, mode="valid")


def error_features(
    s: NDArray[np.float64], curvature: NDArray[np.float64], closed: bool
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Return grid arc lengths (N,) [m] and the features Γ (N,) [1/m], Γ' (N,) [1/m²].

    Args:
        s: (M,) increasing arc lengths of the path's samples [m], from 0; on
            a closed path the last is not the length (it wraps).
        curvature: (M,) spatial curvature there [1/m].
        closed: Whether the path is a loop; then ``s[-1]`` + one step closes it.
    """
    s = np.asarray(s, dtype=float)
    g = np.abs(np.asarray(curvature, dtype=float))
    if closed:
        length = float(s[-1] + (s[-1] - s[-2]))
        s, g = np.append(s, length), np.append(g, g[0])
    length = float(s[-1])
    n = max(int(np.ceil(length / FEATURE_STEP)), 2)
    grid = np.linspace(0.0, length, n + 1)
    step = length / n
    body = np.interp(grid, s, g)[:-1] if closed else np.interp(grid, s, g)
    smooth = _boxcar(body, round(0.5 * SMOOTHING / step), closed)
    if closed:
        rate = (np.roll(smooth, -1) - np.roll(smooth, 1)) / (2.0 * step)
    else:
        rate = np.gradient(smooth, step)
    half = round(0.5 * WINDOW / step)
    g_rms = np.sqrt(_boxcar(body**2, half, closed))
    dg_rms = np.sqrt(_boxcar(rate**2, half, closed))
    if closed:
        g_rms, dg_rms = np.append(g_rms, g_rms[0]), np.append(dg_rms, dg_rms[0])
    return grid, g_rms, dg_rms


class ErrorSample(NamedTuple):
    """The tracking error over one steady stretch.

    Attributes:
        v: Mean end-effector speed along the path [m/s], > 0.
        curvature: RMS curvature Γ over the stretch [1/m], ≥ 0.
        curvature_rate: RMS of dΓ/ds over the stretch [1/m²], ≥ 0.
        rms: RMS of |h̃| over the stretch [m].
        max: Largest |h̃| over the stretch [m].
    """

    v: float
    curvature: float
    curvature_rate: float
    rms: float
    max: float


@dataclass(frozen=True)
class ErrorModel:
    """e(v, Γ) of the module docstring.

    Attributes:
        e0: Error at rest [m].
        e1: Error per unit speed [s].
        e2: Error per unit centripetal acceleration Γ·v² [s²].
        e3: Error per unit rate of change of that acceleration, Γ'·v³ [s³].
    """

    e0: float
    e1: float
    e2: float
    e3: float = 0.0

    def error(
        self,
        v: NDArray[np.float64] | float,
        curvature: NDArray[np.float64] | float,
        curvature_rate: NDArray[np.float64] | float = 0.0,
    ) -> NDArray[np.float64]:
        """Return e [m] at speeds v [m/s], curvatures Γ [1/m] and rates Γ' [1/m²] (broadcast)."""
        v = np.asarray(v, dtype=float)
        g = np.abs(np.asarray(curvature, dtype=float))
        dg = np.abs(np.asarray(curvature_rate, dtype=float))
        return self.e0 + self.e1 * v + self.e2 * g * v * v + self.e3 * dg * v**3

    def speed_cap(
        self,
        budget: float,
        curvature: NDArray[np.float64],
        curvature_rate: NDArray[np.float64],
        v_max: float,
    ) -> NDArray[np.float64]:
        """Return the largest speeds [m/s] in [0, v_max] with e ≤ budget, pointwise.

        The coefficients of v are clipped at 0, so the clipped error grows
        with v and the cap is its one crossing of the budget, found by
        bisection (to 1e-9 m/s); 0 where even v = 0 exceeds the budget.

        Args:
            budget: The error budget [m].
            curvature: (M,) Γ [1/m].
            curvature_rate: (M,) Γ' [1/m²].
            v_max: Upper end of the search [m/s].
        """
        grow = self.growing()
        g = np.asarray(curvature, dtype=float)
        dg = np.asarray(curvature_rate, dtype=float)
        low = np.zeros_like(g)
        high = np.full_like(g, float(v_max))
        inside = grow.error(high, g, dg) <= budget
        for _ in range(BISECTIONS):
            mid = 0.5 * (low + high)
            ok = grow.error(mid, g, dg) <= budget
            low = np.where(ok, mid, low)
            high = np.where(ok, high, mid)
        cap = np.where(inside, float(v_max), low)
        return np.where(grow.error(0.0, g, dg) > budget, 0.0, cap)

    def growing(self) -> ErrorModel:
        """Return the model with the coefficients of v clipped at 0 (what the caps use)."""
        return ErrorModel(self.e0, max(self.e1, 0.0), max(self.e2, 0.0), max(self.e3, 0.0))

    def to_dict(self) -> dict[str, float]:
        """Return the coefficients as a JSON-ready dict."""
        return {"e0": self.e0, "e1": self.e1, "e2": self.e2, "e3": self.e3}


class ErrorFit(NamedTuple):
    """Fitted error models and how well they fit.

    Attributes:
        rms: The model of each stretch's RMS error (the budget's).
        max: The model of each stretch's largest error.
        rms_residual: RMS of measured minus modelled RMS error [m].
        max_residual: Largest |measured − modelled| RMS error [m].
        samples: How many stretches the fit used.
    """

    rms: ErrorModel
    max: ErrorModel
    rms_residual: float
    max_residual: float
    samples: int


def _design(
    v: NDArray[np.float64], g: NDArray[np.float64], dg: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Return the (n, 4) design matrix of the terms in :data:`ERROR_TERMS`."""
    return np.column_stack((np.ones_like(v), v, g * v * v, dg * v**3))


def _solve(A: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the least-squares coefficients of a column-scaled fit."""
    scale = np.linalg.norm(A, axis=0)
    return np.linalg.lstsq(A / scale, y, rcond=None)[0] / scale


def fit_error_model(samples: Sequence[ErrorSample]) -> ErrorFit:
    """Fit e0, e1, e2, e3 to steady stretches by linear least squares (RMS and max models).

    Args:
        samples: Stretches at at least :data:`MIN_ERROR_SPEEDS` distinct speeds
            and 2 distinct curvatures, some of them with a changing curvature.

    Raises:
        IdentificationError: Non-finite samples, too little excitation or a singular fit.
    """
    data = np.array([tuple(x) for x in samples], dtype=float).reshape(-1, 5)
    if not np.all(np.isfinite(data)) or np.any(data[:, 0] <= 0.0):
        raise IdentificationError(
            f"error samples = {data.shape[0]} rows with non-finite values or speeds <= 0 is "
            "not accepted; accepted: finite values with speeds > 0 m/s"
        )
    v, g, dg = data[:, 0], np.abs(data[:, 1]), np.abs(data[:, 2])
    speeds = np.unique(np.round(v / SPEED_RESOLUTION)).size
    curves = np.unique(np.round(g / _CURVATURE_RESOLUTION)).size
    A = _design(v, g, dg)
    norms = np.linalg.norm(A, axis=0)
    enough = speeds >= MIN_ERROR_SPEEDS and curves >= 2 and bool(np.all(norms > 0.0))
    cond = np.linalg.cond(A / norms) if enough and v.size >= A.shape[1] else np.inf
    if not enough or not np.isfinite(cond) or cond > MAX_CONDITION:
        raise IdentificationError(
            f"error samples = {speeds} speeds and {curves} curvatures is not accepted; "
            f"accepted: at least {MIN_ERROR_SPEEDS} speeds and 2 curvatures that separate "
            "the error model's terms"
        )
    rms_coef = _solve(A, data[:, 3])
    max_coef = _solve(A, data[:, 4])
    residual = data[:, 3] - A @ rms_coef
    return ErrorFit(
        ErrorModel(*(float(c) for c in rms_coef)),
        ErrorModel(*(float(c) for c in max_coef)),
        float(np.sqrt(np.mean(residual**2))),
        float(np.max(np.abs(residual))),
        int(v.size),
    )
