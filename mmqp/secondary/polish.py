"""Newton's method to full precision on a smooth minimum inside a box (the q_dm search's last step).

A quasi-Newton search with finite-difference gradients stops where its own
tolerance says so, and where it stops depends on round-off: which BLAS kernel
the CPU runs, which summation order a compiled loop chose. Where the cost is
flat (an arm joint the manipulability does not depend on, held only by a weak
pull to mid-range), that stopping point wanders by tenths of a radian between
machines, and every figure of a run starting from it moves by percent.
:func:`polish` removes that: projected Newton steps on central differences of
a wide, fixed step (:data:`POLISH_STEP`; fourth-order differences, so that
the step's truncation error stays small) converge to the point where that
difference gradient vanishes. The point depends on the cost alone,
not on the path a search took to it, and round-off moves it by about
ε·|f| / (step · curvature), 1e-11 rad on the paper robot's flattest joint.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["POLISH_ITERATIONS", "POLISH_STEP", "POLISH_TOLERANCE", "difference_gradient", "polish"]

#: Step of the central differences [in the variables' unit, rad for joints]: wide, so
#: that round-off in the cost moves the gradient by ε·|f|/step only (the truncation
#: error of fourth-order differences, step⁴·f⁽⁵⁾/30, is the same on every machine).
POLISH_STEP = 1e-3

#: Most Newton steps.
POLISH_ITERATIONS = 40

#: A Newton step shorter than this ends the polish [variables' unit] (steps then
#: shrink quadratically: the one after it is at round-off, about 1e-11 rad).
POLISH_TOLERANCE = 1e-10

#: A step is halved while it raises the cost by more than this, relative to max(|f|, 1):
#: near the end Newton's steps go to where the difference gradient vanishes, which may
#: raise the cost by a little (its truncation error).
_RISE_TOLERANCE = 1e-9

#: Curvature floor added to an indefinite Hessian's spectrum (relative to its largest).
_CURVATURE_FLOOR = 1e-9


def difference_gradient(
    cost: Callable[[np.ndarray], float], x: np.ndarray, step: float = POLISH_STEP
) -> np.ndarray:
    """Return the fourth-order central-difference gradient (n,) of ``cost`` at x (n,).

    Its truncation error, step⁴·f⁽⁵⁾/30, is the same on every machine; round-off
    moves it by about ε·|f|/step.
    """
    g = np.empty(x.size)
    for i in range(x.size):
        e = np.zeros(x.size)
        e[i] = step
        near, far = cost(x + e) - cost(x - e), cost(x + 2 * e) - cost(x - 2 * e)
        g[i] = (8.0 * near - far) / (12.0 * step)
    return g


def _hessian(cost: Callable[[np.ndarray], float], x: np.ndarray, step: float) -> np.ndarray:
    """Return the central-difference Hessian (n, n) of ``cost`` at x."""
    n = x.size
    H = np.empty((n, n))
    basis = np.eye(n) * step
    for i in range(n):
        for j in range(i, n):
            a, b = basis[i], basis[j]
            H[i, j] = H[j, i] = (
                cost(x + a + b) - cost(x + a - b) - cost(x - a + b) + cost(x - a - b)
            ) / (4.0 * step * step)
    return H


def _newton_step(H: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Return −H⁻¹g, with H's spectrum floored where it is not positive definite."""
    w, V = np.linalg.eigh(H)
    floor = _CURVATURE_FLOOR * max(float(np.max(np.abs(w))), 1e-300)
    return -(V @ ((V.T @ g) / np.maximum(w, floor)))


def polish(
    cost: Callable[[np.ndarray], float],
    x: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    *,
    step: float = POLISH_STEP,
    iterations: int = POLISH_ITERATIONS,
    tolerance: float = POLISH_TOLERANCE,
) -> np.ndarray:
    """Refine a local minimum of ``cost`` within [lower, upper] by projected Newton steps.

    A variable at a bound whose gradient pushes it outwards stays there; the
    others take Newton's step on their block of the Hessian, clipped into the
    box and halved until the cost does not rise.

    Args:
        cost: Smooth cost of x (n,).
        x: (n,) a point near the minimum (e.g. a quasi-Newton search's result).
        lower: (n,) lower bounds.
        upper: (n,) upper bounds.
        step: Central-difference step.
        iterations: Most Newton steps.
        tolerance: A step shorter than this ends the polish.

    Returns:
        (n,) the polished point, within the box.
    """
    x = np.clip(np.asarray(x, dtype=float), lower, upper)
    f = cost(x)
    for _ in range(iterations):
        g = difference_gradient(cost, x, step)
        pinned = ((x <= lower) & (g > 0.0)) | ((x >= upper) & (g < 0.0))
        free = ~pinned
        if not free.any():
            break
        d = np.zeros(x.size)
        d[free] = _newton_step(_hessian(cost, x, step)[np.ix_(free, free)], g[free])
        for _ in range(30):  # halve until the cost does not rise
            candidate = np.clip(x + d, lower, upper)
            f_new = cost(candidate)
            if f_new <= f + _RISE_TOLERANCE * max(abs(f), 1.0):
                break
            d *= 0.5
        else:
            break
        moved = float(np.max(np.abs(candidate - x)))
        x, f = candidate, f_new
        if moved <= tolerance:
            break
    return x
