"""The receding-horizon resolver ``mpc``: eq. (7)'s task held along the next seconds of path.

Each tick plans N steps (the first T0 long, the other N − 1 sharing the rest of
the horizon H) of the command v = [u, ω, q̇_arm] and applies the first. The plan
minimises the energy weighting's quadratic motor losses ½ (v − v0)ᵀ W (v − v0)
(:mod:`mmqp.weights`), summed over the steps in proportion to their length,
with the end-effector task as a constraint at every step:

* step 0: this tick's J v_0 = b exactly (eq. 7, what ``qp`` solves), within
  this tick's bounds;
* step k ≥ 1: eq. (7) at the predicted state, J(s_k) v_k = v_d,k t̂_k +
  g_k (p_k − h(s_k)), linearised around the nominal rollout
  (:mod:`mmqp.resolve.mpc_model`) into J̄_k v_k + E_k δs_k = r_k with
  E_k = D_k + diag(g_k) H_k and r_k = v_d,k t̂_k + g_k (p_k − h̄_k). The gain
  g_k = (1 − (1 − W(h̃_k))^(dt_k/T0)) / dt_k is eq. (19)'s error decay per tick,
  (1 − W), compounded over a step of dt_k (W(h̃_k)/T0 when dt_k = T0);
  given a slack σ_k of weight ρ (the linearisation may make a later step
  infeasible where the real robot is not);
* p_k, t̂_k and v_d,k are the path's point, tangent and the speed law's speed at
  the planned progress σ_k (σ_0 = s_d, σ_{k+1} = σ_k + dt_k v_d,k): the timing
  is the speed law's, the plan chooses how the platform and the arm share it
  (the platform's line through curves within the arm's reach);
* v0_k is the secondary objective at the nominal state s̄_k;
* with N > 1 each step is also pulled towards its nominal input,
  ½ μ (v_k − v̄_k)ᵀ W (v_k − v̄_k) (μ: the scenario's ``mpc_proximal``, default 10): the trust
  region of a real-time iteration, which keeps one tick's plan from exploiting
  a linearisation the next tick no longer agrees with (without it the energy
  weighting's first moves chatter);
* bounds over the horizon: the velocity limits on every v_k (k ≥ 1) and the
  arm's joint ranges on every predicted δs_k (where the bound families are on);
  the acceleration family only on v_0.

The nominal inputs are the previous plan shifted by one tick (read at the new
steps' start times), rolled out from the measured q; on the first tick, and
after a failure, they are this tick's eq. (11) solution held. One
linearisation and one OSQP solve per tick (a real-time iteration), warm-started
from the previous solution. With N = 1 the plan is this tick alone and the
first move is the weighted QP of eq. (11)'s mirror (with W = I, eq. (11)).

The resolver reads the path, speed law, secondary, gains and T0 from the
controller (:meth:`Resolver.bind`) and the measured q and s_d every tick
(:meth:`Resolver.observe`). A failed solve raises :class:`NoSolutionFound`
(fallback ``raise``) or gives the saturated pseudo-inverse (any other fallback).
"""

from __future__ import annotations

import logging
import math
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from ..checks import check_choice, check_integer, check_number, reject
from ..errors import ParameterError
from .base import FALLBACKS, Bounds, NoSolutionFound, Resolution, Resolver, Status
from .mpc_model import Prediction, predict
from .mpc_options import DEFAULT_HORIZON, DEFAULT_PROXIMAL, DEFAULT_STEPS, MAX_STEPS
from .mpc_qp import INFINITY, HorizonQP, TaskRows
from .pseudoinverse import PseudoInverse

if TYPE_CHECKING:
    from ..path import Path, PathSample
    from ..robot import Robot
    from ..scenario import Scenario
    from ..speed import SpeedLaw
    from .base import ControllerContext

__all__ = [
    "DEFAULT_HORIZON",
    "DEFAULT_STEPS",
    "MAX_STEPS",
    "MPC_SLACK_WEIGHT",
    "RecedingHorizon",
    "from_scenario",
    "step_lengths",
]

logger = logging.getLogger(__name__)

#: Weight ρ of the later steps' task slack, relative to W.
MPC_SLACK_WEIGHT = 1e6


#: A component within this distance of a bound is reported active [m/s or rad/s].
ACTIVE_TOLERANCE = 1e-7


def step_lengths(horizon: float, steps: int, T0: float) -> np.ndarray:
    """Return the N step lengths [s]: T0, then N − 1 equal steps over the rest of the horizon.

    Raises:
        ParameterError: steps is not an integer in [1, MAX_STEPS], or (N > 1) the
            horizon is shorter than N·T0 (a later step shorter than a tick).
    """
    check_integer("mpc_steps", steps, 1, MAX_STEPS)
    check_number("mpc_horizon", horizon, 0.0, low_open=True, unit="s")
    if steps > 1 and horizon < steps * T0 - 1e-12:
        raise reject(
            "mpc_horizon",
            horizon,
            f"at least mpc_steps·T0 = {steps * T0:g} s (every step at least one tick long)",
        )
    if steps == 1:
        return np.array([T0])
    return np.array([T0] + [(horizon - T0) / (steps - 1)] * (steps - 1))


class RecedingHorizon(Resolver):
    """The ``mpc`` resolver (module docstring).

    Args:
        weights: (n,) diagonal of W (> 0), or None for W = I.
        horizon: Horizon H [s] (≥ steps·T0 when steps > 1).
        steps: N, in [1, MAX_STEPS].
        fallback: One of :data:`~mmqp.resolve.base.FALLBACKS`: ``raise`` raises
            :class:`NoSolutionFound` on a failed solve, the others use the
            saturated pseudo-inverse for that tick.
        slack_weight: ρ of the later steps' task slack (> 0).
        settings: OSQP settings over :data:`~mmqp.resolve.mpc_qp.HORIZON_SETTINGS`.
        proximal_weight: μ ≥ 0, used when N > 1 (default
            :data:`~mmqp.resolve.mpc_options.DEFAULT_PROXIMAL`).
    """

    name = "mpc"

    def __init__(
        self,
        weights: np.ndarray | None = None,
        horizon: float = DEFAULT_HORIZON,
        steps: int = DEFAULT_STEPS,
        *,
        fallback: str = "raise",
        slack_weight: float = MPC_SLACK_WEIGHT,
        settings: dict[str, Any] | None = None,
        proximal_weight: float = DEFAULT_PROXIMAL,
    ) -> None:
        if weights is not None:
            weights = np.array(weights, dtype=float)
            if weights.ndim != 1 or not np.all(np.isfinite(weights) & (weights > 0)):
                raise reject("weights", weights.tolist(), "a (n,) array of finite numbers > 0")
        check_choice("fallback", fallback, FALLBACKS)
        check_integer("mpc_steps", steps, 1, MAX_STEPS)
        self.horizon = check_number("mpc_horizon", horizon, 0.0, low_open=True, unit="s")
        self.steps = int(steps)
        self.weights = weights
        self.fallback = fallback
        self.slack_weight = check_number("slack_weight", slack_weight, 0.0, low_open=True)
        self.settings = settings
        self.proximal_weight = check_number("proximal_weight", proximal_weight, 0.0)
        self._pinv = PseudoInverse(weights=weights)
        self._context: ControllerContext | None = None
        self._qp: HorizonQP | None = None
        self._observed: tuple[np.ndarray, float, PathSample] | None = None
        self._plan: np.ndarray | None = None  # (N, n) the last plan's inputs
        self.last_prediction: Prediction | None = None
        self.last_plan: np.ndarray | None = None

    def __repr__(self) -> str:
        return f"RecedingHorizon(horizon={self.horizon:g} s, steps={self.steps})"

    # ------------------------------------------------------------------ hooks
    def bind(self, context: ControllerContext) -> None:
        """Take the controller's robot, path, speed law, secondary, gains and T0."""
        self._context = context
        robot = context.robot
        self.dts = step_lengths(self.horizon, self.steps, context.T0)
        w = self.weights if self.weights is not None else np.ones(robot.n)
        if w.size != robot.n:
            raise ParameterError(
                f"the mpc weights have {w.size} entries; robot {robot.spec.name!r} needs n = "
                f"{robot.n}"
            )
        self._qp = HorizonQP(
            w, self.dts, 3 + robot.arm_dofs, self.slack_weight, self.settings, self.proximal_weight
        )
        starts = np.concatenate(([0.0], np.cumsum(self.dts)[:-1]))
        later = np.searchsorted(starts, starts + context.T0 + 1e-12, side="right") - 1
        self._shift = np.minimum(later, self.steps - 1)  # old step read at each new step
        limits = context.limits
        vel = robot.velocity_limit if limits is not None and limits.velocity else None
        self._vel = np.full(robot.n, INFINITY) if vel is None else np.asarray(vel, dtype=float)
        self._arm_range = (robot.arm_lower, robot.arm_upper)
        self._position = limits is not None and limits.position
        self._plan = None

    def observe(
        self, q: np.ndarray, s_d: float | None = None, sample: PathSample | None = None
    ) -> None:
        """Keep this tick's q (nq,), progress s_d [m] and path sample for :meth:`solve`."""
        self._observed = None if s_d is None or sample is None else (q, s_d, sample)

    # ------------------------------------------------------------------ one tick
    def solve(
        self, J: np.ndarray, b: np.ndarray, v0: np.ndarray, bounds: Bounds | None = None
    ) -> Resolution:
        """Plan the horizon and return its first move (module docstring).

        Args:
            J: (3, n) task Jacobian at the measured q.
            b: (3,) task reference of eq. (7) [m/s].
            v0: (n,) secondary velocity at q.
            bounds: This tick's box on v_0, or None.

        Raises:
            ParameterError: The resolver was not bound to a controller, or solve was
                called without :meth:`observe` this tick.
            NoSolutionFound: OSQP failed and the fallback is ``raise``.
        """
        t0 = time.perf_counter()
        if self._context is None or self._observed is None or self._qp is None:
            raise ParameterError(
                "the mpc resolver plans along the path and needs its controller: use it "
                "through KinematicController (bind once, observe every tick)"
            )
        q, s_d, sample = self._observed
        self._observed = None
        J = np.asarray(J, dtype=float)
        nominal = self._nominal(J, b, v0, bounds)
        pred = predict(self._context.robot, q, nominal, self.dts)
        task = self._task(self._context, pred, b, v0, bounds, s_d, sample)
        self._qp.fill(pred, J, task)
        z, status = self._qp.solve()
        if z is None:
            return self._fall_back(self._qp, status, J, b, v0, bounds, t0)
        n, N = J.shape[1], self.steps
        plan = z[: N * n].reshape(N, n)
        self._plan = plan
        self.last_prediction, self.last_plan = pred, plan
        v = plan[0].copy()
        if bounds is None:
            active = np.zeros(n, dtype=bool)
        else:
            active = np.minimum(v - bounds.lower, bounds.upper - v) <= ACTIVE_TOLERANCE
        return Resolution(v, active, None, time.perf_counter() - t0, Status.OK)

    def _nominal(
        self, J: np.ndarray, b: np.ndarray, v0: np.ndarray, bounds: Bounds | None
    ) -> np.ndarray:
        """The nominal inputs (N, n): the last plan shifted by one tick, or eq. (11) held."""
        if self._plan is not None:
            return self._plan[self._shift]
        v = self._pinv.solve(J, b, v0, bounds).v
        return np.tile(v, (self.steps, 1))

    def _task(
        self,
        ctx: ControllerContext,
        pred: Prediction,
        b: np.ndarray,
        v0: np.ndarray,
        bounds: Bounds | None,
        s_d: float,
        sample: PathSample,
    ) -> TaskRows:
        """The task rows r_k, E_k, the secondary v0_k and the bounds of this tick's horizon."""
        robot, path, law, T0 = ctx.robot, ctx.path, ctx.speed_law, ctx.T0
        N, n, ns = self.steps, robot.n, 3 + robot.arm_dofs
        E, r, v0s = np.zeros((N, 3, ns)), np.empty((N, 3)), np.empty((N, n))
        r[0], v0s[0] = b, v0
        progress = s_d
        for k in range(1, N):
            progress += self.dts[k - 1] * self._speed(progress, sample, path, law, T0)
            sample = path.sample(progress)
            v_d = self._speed(progress, sample, path, law, T0)
            err = sample.point - pred.h[k]
            dt = self.dts[k]  # eq. (19)'s decay (1 − W)^(dt/T0) over a step of dt, as a rate
            gain = (1.0 - (1.0 - ctx.gains / (1.0 + np.abs(err))) ** (dt / T0)) / dt
            E[k] = pred.D[k] + gain[:, None] * pred.H[k]
            r[k] = v_d * sample.tangent + gain * err
            v0s[k] = ctx.secondary(robot, pred.configs[k], pred.J[k], sample)
        lower, upper = np.empty((N, n)), np.empty((N, n))
        lower[1:], upper[1:] = -self._vel, self._vel
        if bounds is None:
            lower[0], upper[0] = -INFINITY, INFINITY
        else:
            lower[0], upper[0] = bounds.lower, bounds.upper
        ds_lower, ds_upper = np.full((N, ns), -INFINITY), np.full((N, ns), INFINITY)
        if self._position:
            arm = pred.states[1:, 3:]
            lo, hi = self._arm_range
            ds_lower[:, 3:] = np.minimum(lo - arm, 0.0)
            ds_upper[:, 3:] = np.maximum(hi - arm, 0.0)
        return TaskRows(E, r, v0s, lower, upper, ds_lower, ds_upper)

    @staticmethod
    def _speed(s: float, sample: PathSample, path: Path, law: SpeedLaw, T0: float) -> float:
        """v_d at progress s (the controller's rule: an open path's end is not overshot)."""
        v_d = law.at(s, sample.curvature)
        if not path.closed:
            v_d = min(v_d, max(path.length - s, 0.0) / T0)
        return float(v_d)

    def _fall_back(
        self,
        qp: HorizonQP,
        status: str,
        J: np.ndarray,
        b: np.ndarray,
        v0: np.ndarray,
        bounds: Bounds | None,
        t0: float,
    ) -> Resolution:
        """A failed solve: raise, or the saturated pseudo-inverse for this tick."""
        problem = qp.matrices()
        qp.reset()
        self._plan = None
        if self.fallback == "raise":
            raise NoSolutionFound(
                f"the mpc horizon QP found no solution ({status}); the problem is attached "
                "as .problem",
                problem,
                status,
                "osqp",
            )
        result = self._pinv.solve(J, b, v0, bounds)
        if not math.isfinite(float(np.dot(result.v, result.v))):
            raise NoSolutionFound(
                f"the mpc horizon QP found no solution ({status}) and the pseudo-inverse "
                "is not finite",
                problem,
                status,
                "osqp",
            )
        logger.warning("mpc: %s; using the saturated pseudo-inverse for this tick", status)
        elapsed = time.perf_counter() - t0
        return Resolution(result.v, result.active, None, elapsed, Status.FALLBACK_PINV)


def from_scenario(scenario: Scenario, robot: Robot) -> RecedingHorizon:
    """The ``mpc`` resolver with the scenario's weighting, horizon, steps, μ and fallback.

    Raises:
        ParameterError: The horizon is shorter than mpc_steps·T0.
    """
    from ..weights import scenario_weights

    step_lengths(scenario.mpc_horizon, scenario.mpc_steps, scenario.T0)
    return RecedingHorizon(
        weights=scenario_weights(scenario, robot),
        horizon=scenario.mpc_horizon,
        steps=scenario.mpc_steps,
        fallback=scenario.fallback,
        proximal_weight=scenario.mpc_proximal,
    )
