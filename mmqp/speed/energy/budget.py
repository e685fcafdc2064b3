"""The energy law's tracking-error budget: a speed cap where the error model says so.

The scenario option ``error_budget`` takes

* a number B [m]: a pointwise budget. Wherever the error model
  (:class:`~mmqp.speed.energy.error.ErrorModel`, with the path's features
  Γ(s), Γ'(s) of :func:`~mmqp.speed.energy.error.error_features`) predicts
  e(v, s) > B, the speed is capped at the largest v with e(v, s) ≤ B;
* ``"paper"``: the paper's equal-error rule. The target is the RMS over time
  of the error the model predicts for the paper's ROC law, v_roc(s) =
  v_max/(1 + k·tanh Γ(s)), over one lap (or the open path); the pointwise
  level is then the largest level L whose capped profile min(v_free(s),
  cap_L(s)) has a predicted RMS error at most that target (bisection on L),
  v_free being the energy law's profile without a budget. Where the path
  is gentle the law keeps its speed; only the stretches that would push the
  RMS above the paper law's are slowed.
* ``None`` (``"none"``): no budget; the law is unchanged.

The caps enter the same dynamic programme as v_max and the wheel caps, so
the acceleration limit and the energy optimum are kept. RMS "over time"
weights each stretch ds by its duration ds/v, as the run's RMS error weights
each tick.

A number below what the model predicts at the programme's slowest speed
(:data:`~mmqp.speed.energy.profile.MIN_SPEED`) somewhere on the path, or
below the model's own RMS residual (a budget it cannot resolve), is rejected
with one line (:class:`BudgetError`, exit 2 from the CLI).
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ...errors import ParameterError
from .error import FEATURE_STEP, ErrorFit, ErrorModel, error_features
from .profile import MIN_SPEED

if TYPE_CHECKING:
    from ...path.path import Path

__all__ = [
    "LEVEL_BISECTIONS",
    "BudgetError",
    "budget_cap",
    "paper_error",
    "predicted_rms",
]

logger = logging.getLogger(__name__)

#: Bisection steps on the pointwise level of a ``"paper"`` budget.
LEVEL_BISECTIONS = 30

#: The word that selects the paper-relative budget (as in :mod:`mmqp.scenario`).
PAPER = "paper"


class BudgetError(ParameterError):
    """An error budget the robot cannot hold on the path, even at the slowest speed."""


def _features(path: Path, s: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
    """Return |Γ| (raw), the RMS features Γ, Γ' of the path at arc lengths s."""
    grid, g, dg = error_features(path.s, path.curvature, path.closed)
    raw_s, raw = np.asarray(path.s, dtype=float), np.abs(np.asarray(path.curvature, dtype=float))
    if path.closed:
        raw_s, raw = np.append(raw_s, grid[-1]), np.append(raw, raw[0])
    u = np.clip(s, 0.0, grid[-1])
    return np.interp(u, raw_s, raw), np.interp(u, grid, g), np.interp(u, grid, dg)


def predicted_rms(
    model: ErrorModel,
    s: NDArray[np.float64],
    v: NDArray[np.float64],
    g: NDArray[np.float64],
    dg: NDArray[np.float64],
) -> float:
    """Return the time-weighted RMS [m] of the predicted error along a profile.

    Args:
        model: The error model.
        s: (N,) arc lengths [m], increasing.
        v: (N,) speeds there [m/s], > 0.
        g: (N,) Γ features [1/m].
        dg: (N,) Γ' features [1/m²].
    """
    e = np.maximum(model.error(v, g, dg), 0.0)
    ds = np.gradient(np.asarray(s, dtype=float))
    dt = ds / np.maximum(v, MIN_SPEED)
    return float(np.sqrt(np.sum(e * e * dt) / np.sum(dt)))


def paper_error(model: ErrorModel, path: Path, v_max: float, k: float) -> float:
    """Return the model's RMS error [m] of the ROC law v_max/(1 + k·tanh Γ) on the path."""
    s = np.linspace(0.0, float(path.length), max(int(np.ceil(path.length / FEATURE_STEP)), 2) + 1)
    raw, g, dg = _features(path, s)
    v = v_max / (1.0 + k * np.tanh(raw))  # mmqp.speed.CurvatureSpeed, vectorised
    return predicted_rms(model, s, v, g, dg)


def _level_for(
    model: ErrorModel,
    s: NDArray[np.float64],
    free: NDArray[np.float64],
    g: NDArray[np.float64],
    dg: NDArray[np.float64],
    target: float,
) -> float:
    """Return the largest pointwise level whose capped profile's RMS error is ≤ target."""
    low = float(np.max(model.error(MIN_SPEED, g, dg)))
    high = float(np.max(model.error(free, g, dg)))
    if predicted_rms(model, s, free, g, dg) <= target or high <= low:
        return high
    for _ in range(LEVEL_BISECTIONS):
        mid = 0.5 * (low + high)
        v = np.minimum(free, model.speed_cap(mid, g, dg, float(free.max())))
        if predicted_rms(model, s, np.maximum(v, MIN_SPEED), g, dg) <= target:
            low = mid
        else:
            high = mid
    return low


def budget_cap(
    fit: ErrorFit,
    path: Path,
    s: NDArray[np.float64],
    free: NDArray[np.float64],
    budget: float | str,
    *,
    v_max: float,
    k: float,
) -> NDArray[np.float64]:
    """Return the error budget's speed caps (N,) [m/s] at arc lengths s.

    Args:
        fit: The error model's fit (its RMS model is used; its residual bounds a budget).
        path: The path.
        s: (N,) arc lengths [m] where the caps are wanted (one lap).
        free: (N,) the law's speeds there without a budget [m/s] (for ``"paper"``;
            their maximum bounds the caps).
        budget: A budget [m], > 0, or ``"paper"`` (module docstring).
        v_max: The user's cap [m/s] (of the ROC law a ``"paper"`` budget reads).
        k: The ROC law's gain.

    Raises:
        BudgetError: A number the robot cannot hold on the path.
    """
    model = fit.rms
    _, g, dg = _features(path, s)
    free = np.asarray(free, dtype=float)
    if budget == PAPER:
        target = paper_error(model, path, v_max, k)
        level = _level_for(model, s, free, g, dg, target)
        logger.info(
            "error budget: the ROC law's predicted RMS error %.3g mm on %r; pointwise level "
            "%.3g mm",
            1e3 * target,
            path.name,
            1e3 * level,
        )
    else:
        level = float(budget)
        slowest = float(np.max(model.growing().error(MIN_SPEED, g, dg)))  # as speed_cap sees it
        if level < max(slowest, fit.rms_residual):
            raise BudgetError(
                f"error_budget = {level:g} is not accepted; accepted: at least "
                f"{max(slowest, fit.rms_residual):.3g} m on path {path.name!r} (the larger of "
                f"the error model's prediction at the slowest speed, {MIN_SPEED} m/s, and its "
                "RMS residual)"
            )
    cap = model.speed_cap(level, g, dg, float(np.max(free)))
    return np.maximum(cap, MIN_SPEED)
