"""The compiled loop of :meth:`mmqp.limits.box.TickLimits.fill`.

:func:`fill_bounds` intersects the three families of one tick (the rules of
:mod:`mmqp.limits`) component by component, written straight into the
caller's lower and upper arrays. The scalar Python loop it replaces cost about
4 µs a tick on 8–10 components, as much as the daqp solve; one compiled call
with its arrays costs about a quarter of that. Compiled on first use and cached
on disk (``cache=True``), like the path's kernels (:mod:`mmqp.path.sample`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["fill_bounds"]


@njit(cache=True, nogil=True)
def fill_bounds(
    table: np.ndarray,
    arm_q: np.ndarray,
    platform: int,
    q: np.ndarray,
    position: bool,
    v_prev: np.ndarray,
    T0: float,
    lower: np.ndarray,
    upper: np.ndarray,
) -> bool:  # pragma: no cover
    """Intersect the three families of one tick into lower and upper (compiled).

    Args:
        table: (n, 4) per component: speed limit [m/s or rad/s], q_min, q_max
            [rad or m], a_max·T0 [m/s or rad/s] (±inf for a family that is off).
        arm_q: (n − platform,) index in q of each arm component.
        platform: Number of components before the arm's (no position range).
        q: (nq,) configuration (read only when ``position``).
        position: Whether the joint-range family is on (else x = 0).
        v_prev: (n,) previous command [m/s or rad/s] (zeros when the acceleration
            family is off or at rest).
        T0: Control period [s] (> 0).
        lower: (n,) written with the lower bounds.
        upper: (n,) written with the upper bounds.

    Returns:
        Whether every arm position read and every v_prev entry was finite (when
        not, lower and upper hold no usable bounds).
    """
    finite = True
    for i in range(table.shape[0]):
        vmax, q_min, q_max, step = table[i, 0], table[i, 1], table[i, 2], table[i, 3]
        xi = 0.0
        if position and i >= platform:
            xi = q[arm_q[i - platform]]
            if not math.isfinite(xi):
                finite = False
        p = v_prev[i]
        if not math.isfinite(p):
            finite = False
        lo = (q_min - xi) / T0
        hi = (q_max - xi) / T0
        if lo > 0.0:
            lo = 0.0
        if hi < 0.0:
            hi = 0.0
        if lo < -vmax:
            lo = -vmax
        if hi > vmax:
            hi = vmax
        acc_lo = p - step
        acc_hi = p + step
        if acc_lo < lo:
            acc_lo = lo
        if acc_hi > hi:
            acc_hi = hi
        if acc_lo > acc_hi:
            acc_lo = acc_hi = min(max(p, lo), hi)
        lower[i] = acc_lo
        upper[i] = acc_hi
    return finite
