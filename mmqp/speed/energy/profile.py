"""The energy-optimal speed profile along a path: a dynamic programme over arc length.

The path is cut into stretches of length ds; the speed at each stretch end is
chosen from a grid of K speeds, at most that point's cap. Going from speed
v_a to v_b over one stretch takes the mean speed v̄ = (v_a + v_b)/2 and the
acceleration a = (v_b² − v_a²)/(2·ds), allowed only if |a| ≤ a_max, and costs

    E = P(v̄, Γ, a) / v̄ · ds     [J]

with P the identified :class:`~mmqp.speed.energy.model.SpeedPowerModel`. A forward
pass keeps, for each speed at each point, the cheapest way to get there; a
backward pass reads the optimal speeds off. The total is the minimum of
∫ P/v ds over the grid, up to the grid's resolution (it is exact on a grid
point: the DP searches every sequence of grid speeds).

A closed path is optimised over three laps and the middle one kept, so that
its start knows what the lap before it ends with, and its end what the next
lap starts with.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...checks import check_integer, check_number
from ...errors import ParameterError
from .model import SpeedPowerModel

__all__ = [
    "DEFAULT_SPEED_STEPS",
    "DEFAULT_STEP",
    "MIN_SPEED",
    "SpeedProfile",
    "optimal_profile",
]

#: Default stretch length of the programme [m].
DEFAULT_STEP = 0.05

#: Default number of grid speeds.
DEFAULT_SPEED_STEPS = 64

#: Slowest grid speed [m/s] (the energy per metre grows without bound as v → 0).
MIN_SPEED = 0.02

#: Laps a closed path is optimised over (the middle one is kept).
CLOSED_LAPS = 3


class SpeedProfile(NamedTuple):
    """An optimal speed profile.

    Attributes:
        s: (N,) arc lengths of the grid points [m], from 0 to the path's length.
        v: (N,) optimal speeds there [m/s].
        cap: (N,) speed caps there [m/s].
        energy: Modelled energy to traverse the profile (one lap, or the open path) [J].
    """

    s: NDArray[np.float64]
    v: NDArray[np.float64]
    cap: NDArray[np.float64]
    energy: float


def _stretch_costs(
    model: SpeedPowerModel, grid: NDArray[np.float64], ds: float, a_max: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """Return the (K, K) cost [J] from speed grid[a] to grid[b] as a polynomial in |Γ|.

    The cost at curvature Γ is ``flat + lin·|Γ| + quad·Γ²`` with ``flat`` the
    (K, K) cost on a straight stretch (inf where |a| > a_max), ``quad`` (K, K)
    and ``lin`` a number: P(v̄, Γ, a)/v̄·ds = (p0 + c1·v̄ + c2·v̄² + m·max(a, 0)·v̄)/v̄·ds
    + d1·|Γ|·ds + d2·Γ²·v̄·ds. Computed once per programme, not per stretch.
    """
    va = grid[:, None]
    vb = grid[None, :]
    mean = 0.5 * (va + vb)
    accel = (vb * vb - va * va) / (2.0 * ds)
    flat = model.power(mean, 0.0, accel) / mean * ds
    flat[np.abs(accel) > a_max * (1.0 + 1e-9)] = np.inf
    return flat, model.d2 * mean * ds, model.d1 * ds


def _programme(
    model: SpeedPowerModel,
    grid: NDArray[np.float64],
    curvature: NDArray[np.float64],
    cap: NDArray[np.float64],
    ds: float,
    a_max: float,
    start: int | None = None,
) -> tuple[NDArray[np.int64], float]:
    """Return the optimal grid index at each of N points and the total cost [J].

    ``start``: the grid index the first point must take (None: any allowed one).
    """
    n = cap.size
    allowed = grid[None, :] <= cap[:, None] * (1.0 + 1e-12)
    if start is not None:
        allowed[0] = np.arange(grid.size) == start
    cost_to = np.where(allowed[0], 0.0, np.inf)
    back = np.zeros((n, grid.size), dtype=np.int64)
    flat, quad, lin = _stretch_costs(model, grid, ds, a_max)
    for i in range(n - 1):
        g = abs(0.5 * (curvature[i] + curvature[i + 1]))
        total = cost_to[:, None] + (flat + lin * g + quad * (g * g))
        back[i + 1] = np.argmin(total, axis=0)
        cost_to = total[back[i + 1], np.arange(grid.size)]
        cost_to[~allowed[i + 1]] = np.inf
    best = int(np.argmin(cost_to))
    energy = float(cost_to[best])
    if not np.isfinite(energy):
        raise ParameterError(
            "speed profile = infeasible is not accepted; accepted: caps and an acceleration "
            "limit that let the speed change between neighbouring points"
        )
    path = np.empty(n, dtype=np.int64)
    path[-1] = best
    for i in range(n - 1, 0, -1):
        path[i - 1] = back[i, path[i]]
    return path, energy


def optimal_profile(
    model: SpeedPowerModel,
    s: NDArray[np.float64],
    curvature: NDArray[np.float64],
    cap: NDArray[np.float64],
    *,
    a_max: float,
    closed: bool = False,
    step: float = DEFAULT_STEP,
    speed_steps: int = DEFAULT_SPEED_STEPS,
    v_start: float | None = None,
) -> SpeedProfile:
    """Return the speed profile minimising ∫ P(v, Γ, a)/v ds along a path.

    Args:
        model: The power model.
        s: (M,) increasing arc lengths of the path's samples [m], from 0.
        curvature: (M,) curvature at those samples [1/m].
        cap: (M,) largest speed at those samples [m/s] (v_max, wheel limits).
        a_max: Acceleration limit along the path [m/s²], > 0.
        closed: Whether the path is a loop of length ``s[-1]``.
        step: Stretch length ds [m], > 0.
        speed_steps: Number of grid speeds K, ≥ 2.
        v_start: Speed the profile must start at [m/s] (snapped to the nearest
            grid speed within the first cap; open paths only), or None (free).

    Raises:
        ParameterError: A bad argument or an infeasible programme.
    """
    check_number("a_max", a_max, 0.0, low_open=True, unit="m/s²")
    check_number("step", step, 0.0, low_open=True, unit="m")
    check_integer("speed_steps", speed_steps, 2)
    s = np.asarray(s, dtype=float)
    length = float(s[-1])
    if length <= 0.0 or np.any(np.diff(s) < 0.0):
        raise ParameterError(
            f"path length = {length:g} is not accepted; accepted: increasing arc lengths > 0 m"
        )
    n = max(int(np.ceil(length / step)), 1)
    ds = length / n
    grid_s = np.linspace(0.0, length, n + 1)
    g = np.abs(np.interp(grid_s, s, curvature))
    c = np.interp(grid_s, s, cap)
    if np.any(c < MIN_SPEED):
        raise ParameterError(
            f"speed cap = {float(c.min()):g} m/s is not accepted; accepted: at least "
            f"{MIN_SPEED} m/s everywhere on the path"
        )
    grid = np.linspace(MIN_SPEED, float(c.max()), speed_steps)
    if closed:
        laps = CLOSED_LAPS
        g_all = np.concatenate([g[:-1]] * laps + [g[-1:]])
        c_all = np.concatenate([c[:-1]] * laps + [c[-1:]])
        index, _ = _programme(model, grid, g_all, c_all, ds, a_max)
        middle = index[n : 2 * n + 1]
    else:
        start = None
        if v_start is not None:
            check_number("v_start", v_start, 0.0, unit="m/s")
            fits = np.flatnonzero(grid <= c[0] * (1.0 + 1e-12))
            start = int(fits[np.argmin(np.abs(grid[fits] - v_start))])
        middle, _ = _programme(model, grid, g, c, ds, a_max, start)
    v = grid[middle]
    mean = 0.5 * (v[1:] + v[:-1])
    accel = (v[1:] ** 2 - v[:-1] ** 2) / (2.0 * ds)
    gm = 0.5 * (g[1:] + g[:-1])
    energy = float(np.sum(model.power(mean, gm, accel) / mean * ds))
    return SpeedProfile(grid_s, v, c, energy)
