"""The speed law ``energy``: the speed profile that minimises the energy to traverse the path.

At build time the law identifies (or reads from its cache) the robot's power
model P(v, Γ, a) (:mod:`mmqp.speed.energy.ident`), computes the caps along
the path and solves the dynamic programme of :mod:`mmqp.speed.energy.profile`
for the whole path (one lap of a closed path). While running it returns the
profile's speed at the current progress s_d.

Caps: v ≤ v_max everywhere; in curves the outer wheel turns fastest, so with
the platform turning at Γ_p (the path's planar curvature averaged over
:data:`PLATFORM_WINDOW`, see :func:`platform_curvature`) the base speed must
satisfy u·(1 + |Γ_p|·t/2) ≤ u_max, with u_max the base's straight-line speed
limit and t = 2·u_max/ω_max its effective track from its limits. A v_max above
u_max is rejected by the scenario's sanity check before a run (exit 2); here it
is only logged and the profile capped at u_max. With an error budget
(:mod:`mmqp.speed.energy.budget`) the speed is also capped wherever the
identified tracking-error model predicts an error above it.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..base import SpeedLaw
from .budget import budget_cap
from .error import ErrorFit
from .ident import identify_all
from .model import SpeedPowerModel
from .profile import SpeedProfile, optimal_profile

if TYPE_CHECKING:
    from ...path.path import Path
    from ...robot.robot import Robot
    from ...scenario import Scenario

__all__ = [
    "DEFAULT_ACCEL",
    "PLATFORM_WINDOW",
    "EnergySpeed",
    "curve_caps",
    "energy_law",
    "make_energy_law",
    "platform_curvature",
]

logger = logging.getLogger(__name__)

#: Acceleration limit along the path [m/s²] of the profile.
DEFAULT_ACCEL = 0.25

#: Arc length over which the path's curvature is averaged into the platform's [m]
#: (about the arm's horizontal reach: the arm takes up the tighter bends).
PLATFORM_WINDOW = 1.0

#: Grid step of the platform curvature [m].
CURVATURE_STEP = 0.025


def curve_caps(
    robot: Robot, curvature_xy: NDArray[np.float64], v_max: float
) -> NDArray[np.float64]:
    """Return the speed caps [m/s] at planar curvatures Γ_xy [1/m] (see module docstring)."""
    u_max, w_max = float(robot.velocity_limit[0]), float(robot.velocity_limit[1])
    if v_max > u_max:
        logger.warning(
            "v_max = %g m/s is above the base's speed limit %g m/s; the energy law caps it there",
            v_max,
            u_max,
        )
    half_track = u_max / w_max
    wheel = u_max / (1.0 + np.abs(curvature_xy) * half_track)
    return np.minimum(wheel, min(v_max, u_max))


def platform_curvature(
    path: Path, window: float = PLATFORM_WINDOW
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return arc lengths s (M,) [m] and the platform's planar curvature |Γ_xy| (M,) [1/m].

    The platform does not turn as sharply as the end effector: the arm takes
    up the tight bends. Its curvature is modelled as the path's |Γ_xy|
    averaged over ``window`` metres of arc length (wrapping round a closed
    path), on a uniform grid of :data:`CURVATURE_STEP`.
    """
    n = max(int(np.ceil(path.length / CURVATURE_STEP)), 2)
    s = np.linspace(0.0, path.length, n + 1)
    src_s = np.asarray(path.s, dtype=float)
    src_g = np.abs(np.asarray(path.curvature_xy, dtype=float))
    if path.closed:
        src_s = np.append(src_s, path.length)
        src_g = np.append(src_g, src_g[0])
    g = np.interp(s, src_s, src_g)
    half = max(round(0.5 * window / (path.length / n)), 0)
    if half == 0:
        return s, g
    kernel = np.full(2 * half + 1, 1.0 / (2 * half + 1))
    padded = np.pad(g[:-1], half, mode="wrap") if path.closed else np.pad(g, half, mode="edge")
    smooth = np.convolve(padded, kernel, mode="valid")
    if path.closed:
        smooth = np.append(smooth, smooth[0])
    return s, smooth


@dataclass(frozen=True)
class EnergySpeed(SpeedLaw):
    """A precomputed speed profile read at the current progress.

    Attributes:
        v_max: The user's cap [m/s].
        profile: The optimal profile over the path (one lap of a closed path).
        closed: Whether progress wraps round the profile's length.
        model: The power model it was computed from.
    """

    v_max: float
    profile: SpeedProfile
    closed: bool
    model: SpeedPowerModel

    def at(self, s: float, curvature: float) -> float:
        """Return v_d [m/s] at progress s [m] (unwrapped on a closed path)."""
        length = float(self.profile.s[-1])
        u = s % length if self.closed else min(max(s, 0.0), length)
        return float(np.interp(u, self.profile.s, self.profile.v))

    def __call__(self, curvature: float) -> float:
        """Return the profile's speed at the path's start [m/s] (progress unknown)."""
        return float(self.profile.v[0])


def energy_law(
    model: SpeedPowerModel,
    robot: Robot,
    path: Path,
    v_max: float,
    *,
    a_max: float = DEFAULT_ACCEL,
    error: ErrorFit | None = None,
    budget: float | str | None = None,
    k: float = 1.0,
) -> EnergySpeed:
    """Return the energy law of a power model on a path.

    Args:
        model: The power model.
        robot: The robot (its base speed limits give the curve caps).
        path: The path.
        v_max: The user's speed cap [m/s].
        a_max: Acceleration limit along the path [m/s²].
        error: The tracking-error model's fit the budget reads (None: no budget).
        budget: The error budget [m], ``"paper"`` or None (:mod:`mmqp.speed.energy.budget`).
        k: The ROC law's gain (for a ``"paper"`` budget).

    Raises:
        BudgetError: A budget the robot cannot hold on the path.
    """
    s, g = platform_curvature(path)
    cap = curve_caps(robot, g, v_max)
    profile = optimal_profile(model, s, g, cap, a_max=a_max, closed=path.closed)
    if error is not None and budget is not None:
        free = np.interp(s, profile.s, profile.v)
        cap = np.minimum(cap, budget_cap(error, path, s, free, budget, v_max=v_max, k=k))
        profile = optimal_profile(model, s, g, cap, a_max=a_max, closed=path.closed)
    logger.info(
        "energy law: %.0f J modelled over %.2f m, speeds %.3g-%.3g m/s",
        profile.energy,
        path.length,
        float(profile.v.min()),
        float(profile.v.max()),
    )
    return EnergySpeed(v_max, profile, path.closed, model)


def make_energy_law(scenario: Scenario) -> EnergySpeed:
    """Build the energy law a scenario names: identify, cap, optimise.

    Raises:
        MmqpError: The robot or path cannot be loaded, or identification fails.
    """
    from ...path.presets import load_path
    from ...robot.file import open_robot

    robot = open_robot(scenario.robot)
    path = load_path(scenario.path, noise=scenario.path_noise, closed=scenario.path_closed)
    fit = identify_all(scenario, robot)
    return energy_law(
        fit.power.model,
        robot,
        path,
        scenario.v_max,
        error=fit.error,
        budget=scenario.error_budget,
        k=scenario.k,
    )
