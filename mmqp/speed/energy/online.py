"""The speed law ``energy-online``: the energy law, re-identified from the meter as it runs.

It starts as the ``energy`` law (:mod:`mmqp.speed.energy.law`) of a prior power
model (:mod:`mmqp.speed.energy.prior`) and, while the robot runs, fits the
model's p0, c1, c2, d1, d2 (:mod:`mmqp.speed.energy.model`) to the measured
bus power by recursive least squares (:mod:`mmqp.speed.energy.rls`), then
re-plans the speed profile over the path ahead when the fit has moved enough.
It adapts to another robot, parameter set or payload than its prior's.

**Measurements.** The simulation loop calls :meth:`OnlineEnergySpeed.observe`
once per tick with the progress s_d, the end effector's speed along the path,
the path's curvature and the tick's mean bus power. The first
:data:`SETTLE_DISTANCE` metres (the start from rest) are left out. Ticks are
grouped in windows of :data:`WINDOW_TICKS`; a window gives one RLS sample:
the mean of the regressors (1, v, v², Γ_p·v, Γ_p²·v²), with Γ_p the platform
curvature the ``energy`` law plans with (the path's planar curvature averaged
over 1 m, looked up at s), against the mean power minus the kinetic term
m·max(a, 0)·v̄, a = d(v²/2)/ds the slope of a least-squares line through the
window's v²/2 against s (m is not fitted).
The model is linear in its coefficients, so the window means obey it exactly.

**Too little excitation.** The RLS forgets the data (factor λ =
``forgetting`` per window) but not the prior, so a direction the motion does
not excite (a constant speed on a straight line does not tell c1 from c2)
keeps the prior, and the covariance stays below the prior's. It is logged
once, after :data:`EXCITATION_WINDOWS` windows, if some direction is still
unexcited.

**Re-planning rule.** After each window, the law compares the new fit with the
model its current plan was made with, on the planned speeds over the next
:data:`REPLAN_HORIZON` metres: if the RMS difference of modelled power exceeds
:data:`REPLAN_TOLERANCE` of the mean planned power, it re-plans. It also
re-plans a horizon plan when fewer than half the horizon remain in it. A
re-plan solves the same dynamic programme over the next
:data:`REPLAN_HORIZON` metres (about 160 stretches × 64² speed pairs), starting
at the current desired speed; re-plans are at least :data:`REPLAN_SPACING`
metres apart, so the cost per tick is bounded: one such programme at most
every window, none on most ticks. Beyond the horizon the build-time profile
of the prior is read.
"""

from __future__ import annotations

import logging
import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ...errors import ParameterError
from ..base import SpeedLaw
from .ident import identify_all
from .law import DEFAULT_ACCEL, EnergySpeed, curve_caps, energy_law, platform_curvature
from .model import FIT_TERMS, SpeedPowerModel
from .prior import Prior, prior_model
from .profile import DEFAULT_STEP, SpeedProfile, optimal_profile
from .rls import RecursiveFit

if TYPE_CHECKING:
    from ...path.path import Path
    from ...robot.robot import Robot
    from ...scenario import Scenario

__all__ = [
    "DEFAULT_FORGETTING",
    "EXCITATION_WINDOWS",
    "POWER_NOISE",
    "PRIOR_FLOOR",
    "PRIOR_SHARE",
    "REPLAN_HORIZON",
    "REPLAN_SPACING",
    "REPLAN_TOLERANCE",
    "SETTLE_DISTANCE",
    "STEADY_ACCEL",
    "STEADY_CURVATURE",
    "WINDOW_TICKS",
    "OnlineEnergySpeed",
    "make_online_law",
    "prior_std",
    "regressors",
]

logger = logging.getLogger(__name__)

#: Default forgetting factor λ per window (memory about 1/(1 − λ) = 100 windows, 50 s).
DEFAULT_FORGETTING = 0.99

#: Ticks averaged into one RLS sample (0.5 s at T0 = 50 ms).
WINDOW_TICKS = 10

#: Progress left out at the start (the start from rest) [m].
SETTLE_DISTANCE = 1.0

#: Assumed noise of a window's mean bus power [W] (the offline fits' RMS residual is 0.4-1.2 W).
POWER_NOISE = 2.0

#: Prior standard deviation as a share of each coefficient's magnitude.
PRIOR_SHARE = 0.3

#: Least prior standard deviation of p0, c1, c2, d1, d2 [W, W·s/m, W·s²/m², W·s, W·s²].
PRIOR_FLOOR = (5.0, 20.0, 20.0, 10.0, 10.0)

#: Relative RMS change of modelled power over the path ahead that triggers a re-plan.
REPLAN_TOLERANCE = 0.02

#: Length of the path ahead a re-plan optimises [m].
REPLAN_HORIZON = 8.0

#: Least progress between two re-plans [m].
REPLAN_SPACING = 0.5

#: Largest |acceleration| along the path of a window the fit uses [m/s²]: the power
#: model is a steady-state one (braking's copper loss, for one, is not in it).
STEADY_ACCEL = 0.05

#: Largest change of the platform curvature within a window the fit uses [1/m]
#: (entering and leaving a curve is a transient the steady-state model leaves out).
STEADY_CURVATURE = 0.1

#: Windows after which a still unexcited direction is logged (once).
EXCITATION_WINDOWS = 20


def regressors(v: NDArray[np.float64], curvature: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the (N, 5) regressors of p0, c1, c2, d1, d2 at speeds v (N,) [m/s], Γ (N,) [1/m]."""
    v = np.asarray(v, dtype=float)
    g = np.abs(np.asarray(curvature, dtype=float))
    return np.column_stack((np.ones_like(v), v, v * v, g * v, (g * v) ** 2))


def _coefficients(model: SpeedPowerModel) -> NDArray[np.float64]:
    return np.array([getattr(model, name) for name in FIT_TERMS])


def prior_std(model: SpeedPowerModel) -> NDArray[np.float64]:
    """Return the (5,) prior standard deviations: :data:`PRIOR_SHARE` of |θ|, at least the floor."""
    return np.maximum(PRIOR_SHARE * np.abs(_coefficients(model)), PRIOR_FLOOR)


class OnlineEnergySpeed(SpeedLaw):
    """The energy law whose power model is re-identified online (module docstring).

    Args:
        base: The ``energy`` law of the prior, read where no re-plan covers s.
        prior: The prior model and its source.
        robot: The robot (its speed limits give the curve caps).
        path: The path.
        forgetting: λ in (0, 1] per window.
    """

    def __init__(
        self, base: EnergySpeed, prior: Prior, robot: Robot, path: Path, forgetting: float
    ) -> None:
        self.v_max = base.v_max
        self.prior = prior
        self._base = base
        self._mass = prior.model.mass
        self._fit = RecursiveFit(
            _coefficients(prior.model),
            prior_std(prior.model),
            forgetting=forgetting,
            noise=POWER_NOISE,
        )
        self._grid_s, self._grid_g = platform_curvature(path)
        budgeted = np.interp(self._grid_s, base.profile.s, base.profile.cap)
        self._grid_cap = np.minimum(curve_caps(robot, self._grid_g, base.v_max), budgeted)
        self._length, self._closed = float(path.length), bool(path.closed)
        self._plan: tuple[float, SpeedProfile] | None = None
        self._plan_model = prior.model
        self._last_replan = -math.inf
        self._window: list[tuple[float, float, float]] = []
        self._logged_excitation = False
        self.replans = 0
        self.skipped = 0

    @property
    def model(self) -> SpeedPowerModel:
        """The current estimate of the power model (``mass`` the prior's)."""
        p0, c1, c2, d1, d2 = (float(x) for x in self._fit.theta)
        return SpeedPowerModel(p0, c1, c2, d1, d2, mass=self._mass)

    @property
    def fit(self) -> RecursiveFit:
        """The recursive fit (its covariance and excitation)."""
        return self._fit

    def _wrap(self, s: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.mod(s, self._length) if self._closed else np.clip(s, 0.0, self._length)

    def _speeds(self, s: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return the desired speeds [m/s] at progresses s (unwrapped) [m]."""
        s = np.asarray(s, dtype=float)
        base = self._base.profile
        v = np.interp(self._wrap(s), base.s, base.v)
        if self._plan is not None:
            start, plan = self._plan
            inside = (s >= start) & (s <= start + plan.s[-1])
            v = np.where(inside, np.interp(s - start, plan.s, plan.v), v)
        return v

    def at(self, s: float, curvature: float) -> float:
        """Return v_d [m/s] at progress s [m]: the latest plan ahead, else the prior's profile."""
        return float(self._speeds(np.array([s]))[0])

    def __call__(self, curvature: float) -> float:
        """Return the profile's speed at the path's start [m/s] (progress unknown)."""
        return self._base(curvature)

    def observe(self, s: float, speed: float, curvature: float, power: float) -> None:
        """Take one tick's measurement (module docstring, "Measurements").

        Args:
            s: Progress along the path at the tick [m].
            speed: End-effector speed along the path over the tick [m/s].
            curvature: The path's curvature there [1/m] (the law uses its own
                platform curvature at s instead).
            power: Mean bus power over the tick [W].
        """
        if s < SETTLE_DISTANCE:
            return
        self._window.append((float(s), float(speed), float(power)))
        if len(self._window) < WINDOW_TICKS:
            return
        data = np.array(self._window)
        self._window = []
        s_w, v_w, p_w = data[:, 0], np.maximum(data[:, 1], 0.0), data[:, 2]
        g_w = np.interp(self._wrap(s_w), self._grid_s, self._grid_g)
        if float(s_w[-1] - s_w[0]) <= 0.0:
            self._maybe_replan(float(s_w[-1]))  # no fit update; a stale plan is still renewed
            return
        accel = float(np.polyfit(s_w, 0.5 * v_w * v_w, 1)[0])  # a = d(v²/2)/ds
        if abs(accel) > STEADY_ACCEL or float(np.ptp(g_w)) > STEADY_CURVATURE:
            self.skipped += 1
            self._maybe_replan(float(s_w[-1]))
            return
        phi = regressors(v_w, g_w).mean(axis=0)
        self._fit.update(phi, float(p_w.mean()) - self._mass * max(accel, 0.0) * float(v_w.mean()))
        self._log_excitation(s)
        self._maybe_replan(float(s_w[-1]))

    def _log_excitation(self, s: float) -> None:
        if self._logged_excitation or self._fit.updates < EXCITATION_WINDOWS:
            return
        self._logged_excitation = True
        missing = self._fit.unexcited()
        if missing:
            logger.info(
                "energy-online: %d of %d directions of the power model not excited after "
                "%.1f m (too little variation of speed and curvature); the prior is kept there",
                missing,
                len(FIT_TERMS),
                s,
            )

    def _ahead(self, s: float) -> tuple[NDArray[np.float64], ...] | None:
        """Return grid arc lengths from s (relative) [m], curvatures and caps ahead, or None."""
        span = REPLAN_HORIZON if self._closed else min(REPLAN_HORIZON, self._length - s)
        if span < 2.0 * DEFAULT_STEP:
            return None
        rel = np.linspace(0.0, span, max(int(np.ceil(span / DEFAULT_STEP)), 2) + 1)
        u = self._wrap(s + rel)
        return (
            rel,
            np.interp(u, self._grid_s, self._grid_g),
            np.interp(u, self._grid_s, self._grid_cap),
        )

    def _maybe_replan(self, s: float) -> None:
        """Re-plan the path ahead if the rule of the module docstring says so."""
        if s - self._last_replan < REPLAN_SPACING:
            return
        ahead = self._ahead(s)
        if ahead is None:
            return
        rel, g, cap = ahead
        model = self.model
        stale = False
        if self._plan is not None:
            start, plan = self._plan
            end = start + float(plan.s[-1])
            stale = end - s < 0.5 * REPLAN_HORIZON and (self._closed or end < self._length)
        v = self._speeds(s + rel)
        old = self._plan_model.power(v, g)
        change = float(np.sqrt(np.mean((model.power(v, g) - old) ** 2)) / max(np.mean(old), 1e-9))
        if not (stale or change > REPLAN_TOLERANCE):
            return
        try:
            profile = optimal_profile(model, rel, g, cap, a_max=DEFAULT_ACCEL, v_start=float(v[0]))
        except ParameterError as exc:
            logger.debug("energy-online: re-plan at s = %.2f m skipped: %s", s, exc)
            return
        self._plan, self._plan_model, self._last_replan = (s, profile), model, s
        self.replans += 1
        logger.debug(
            "energy-online: re-plan %d at s = %.2f m (change %.3g), model %s",
            self.replans,
            s,
            change,
            model.to_dict(),
        )


def make_online_law(scenario: Scenario) -> OnlineEnergySpeed:
    """Build the ``energy-online`` law a scenario names: prior, its profile, the fit.

    Raises:
        MmqpError: The robot or path cannot be loaded, or the prior cannot be had.
    """
    from ...path.presets import load_path
    from ...robot.file import open_robot

    robot = open_robot(scenario.robot)
    path = load_path(scenario.path, noise=scenario.path_noise, closed=scenario.path_closed)
    # The budget's error model first: its identification fills the cache that an
    # ``auto`` prior reads, so the prior is the same on the first run and the next.
    error = None if scenario.error_budget is None else identify_all(scenario, robot).error
    prior = prior_model(scenario, robot)
    base = energy_law(
        prior.model, robot, path, scenario.v_max, error=error, budget=scenario.error_budget,
        k=scenario.k,
    )  # fmt: skip
    return OnlineEnergySpeed(base, prior, robot, path, scenario.forgetting)
