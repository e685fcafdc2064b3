"""The receding-horizon resolver ``mpc``: eq. (7)'s task held along the next seconds of path.

Each tick plans N steps (the first T0 long, the other N − 1 sharing the rest of
the horizon H) of the command v = [u, ω, q̇_arm] and applies the first. The plan
minimises the energy weighting's quadratic motor losses ½ (v − v0)ᵀ W (v − v0)
(:mod:`mmqp.resolve.weights`), summed over the steps in proportion to their length,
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
* with ``mpc_speed`` other than ``law`` (docs/mpc.md) the later steps' speeds
  are decision variables ν_k instead of v_d,k: the reference ν_k t̂_k + g_k (p_k
  − h(s_k)) with p_k moved by the earlier steps' progress, p_k ≈ p̄_k + t̂_k
  Σ_{1≤j<k} dt_j (ν_j − ν̄_j), linear in ν around the nominal progress
  (the last plan's speeds shifted); 0 ≤ ν_k ≤ the law's v_d,k (``slower``) or
  v_max (``vmax``); a cost −π (dt_k/T0) ν_k with π = w_u λ / (2 c2), λ [J/m]
  what a metre left for later costs and c2 the power model's speed-quadratic
  loss (:func:`progress_terms`). The next tick's task speed is the plan's ν_1
  (:meth:`RecedingHorizon.task_speed`);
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
linearisation and one exact QP solve per tick (a real-time iteration): the
horizon QP condensed onto the inputs and solved by daqp from an empty working
set (:mod:`mmqp.resolve.mpc_condensed`). With N = 1 the plan is this tick alone and the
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
from ..limits.box import Bounds
from .base import FALLBACKS, NoSolutionFound, Resolution, Resolver, Status
from .mpc_model import Prediction, predict
from .mpc_options import (
    DEFAULT_HORIZON,
    DEFAULT_PROXIMAL,
    DEFAULT_SPEED,
    DEFAULT_STEPS,
    MAX_STEPS,
    SPEED_CHOICES,
)
from .mpc_qp import INFINITY, HorizonQP, TaskRows
from .pseudoinverse import PseudoInverse

if TYPE_CHECKING:
    from ..path.path import Path, PathSample
    from ..robot.robot import Robot
    from ..scenario import Scenario
    from ..speed.base import SpeedLaw
    from .base import ControllerContext

__all__ = [
    "DEFAULT_HORIZON",
    "DEFAULT_STEPS",
    "MAX_STEPS",
    "MPC_SLACK_WEIGHT",
    "RecedingHorizon",
    "from_scenario",
    "progress_terms",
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
        settings: daqp settings over :data:`~mmqp.resolve.mpc_qp.HORIZON_SETTINGS`.
        proximal_weight: μ ≥ 0, used when N > 1 (default
            :data:`~mmqp.resolve.mpc_options.DEFAULT_PROXIMAL`).
        speed: ``law`` (the speed law's timing), ``slower`` (a progress speed ν_k
            per later step in [0, the law's v_d]) or ``vmax`` (in [0, v_max]).
        progress_price: What a metre of progress within the horizon saves later
            [J/m], ≥ 0 (used unless ``speed`` is ``law``).
        speed_loss: The power model's speed-quadratic loss c2 [W·s²/m²], > 0: the
            scale that turns the price into the cost's units (module docstring).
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
        speed: str = DEFAULT_SPEED,
        progress_price: float = 0.0,
        speed_loss: float = 1.0,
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
        self.speed = check_choice("mpc_speed", speed, SPEED_CHOICES)
        self.progress_price = check_number("progress_price", progress_price, 0.0, unit="J/m")
        self.speed_loss = check_number("speed_loss", speed_loss, 0.0, low_open=True, unit="W·s²/m²")
        self._pinv = PseudoInverse(weights=weights)
        self._context: ControllerContext | None = None
        self._qp: HorizonQP | None = None
        self._observed: tuple[np.ndarray, float, PathSample] | None = None
        self._plan: np.ndarray | None = None  # (N, n) the last plan's inputs
        self._speeds: np.ndarray | None = None  # (N,) the last plan's progress speeds
        self._v_now: float | None = None  # this tick's task speed (task_speed)
        self._nu0 = 0.0  # the task speed the current plan started from [m/s]
        self.last_speeds: np.ndarray | None = None  # (N,) ν̄_0 and the chosen ν_1 … ν_{N−1}
        self.last_solution: np.ndarray | None = None  # the QP's z (mpc_qp's layout)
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
        self._timed = self.speed != "law" and self.steps > 1
        price = w[0] * self.progress_price / (2.0 * self.speed_loss) if self._timed else None
        self._qp = HorizonQP(
            w, self.dts, 3 + robot.arm_dofs, self.slack_weight, self.settings,
            self.proximal_weight, price,
        )  # fmt: skip
        starts = np.concatenate(([0.0], np.cumsum(self.dts)[:-1]))
        later = np.searchsorted(starts, starts + context.T0 + 1e-12, side="right") - 1
        self._shift = np.minimum(later, self.steps - 1)  # old step read at each new step
        limits = context.limits
        vel = robot.velocity_limit if limits is not None and limits.velocity else None
        self._vel = np.full(robot.n, INFINITY) if vel is None else np.asarray(vel, dtype=float)
        self._arm_range = (robot.arm_lower, robot.arm_upper)
        self._position = limits is not None and limits.position
        self._plan = self._speeds = None
        self._v_max = float(context.speed_law.v_max)

    def task_speed(self, v_d: float) -> float:
        """This tick's task speed [m/s]: the last plan's ν_1 (``slower``: at most v_d).

        The speed law's v_d itself with ``mpc_speed = "law"``, one step, or no plan
        (the first tick, after a failure).
        """
        v = float(v_d)
        if self._timed and self._speeds is not None:
            planned = float(self._speeds[1])
            v = min(v, planned) if self.speed == "slower" else min(planned, self._v_max)
        self._v_now = v
        return v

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
            NoSolutionFound: The horizon QP failed and the fallback is ``raise``.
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
        if self._timed:
            lay = self._qp.layout
            self._speeds = np.concatenate(([self._nu0], z[lay.nu(1) : lay.nu(N - 1) + 1]))
            self.last_speeds = self._speeds
        self.last_prediction, self.last_plan, self.last_solution = pred, plan, z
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

    def _timing(
        self, ctx: ControllerContext, s_d: float, sample: PathSample
    ) -> tuple[list[PathSample], np.ndarray, np.ndarray | None]:
        """The samples at the nominal progress, the nominal speeds ν̄ (N,) and their caps.

        ν̄_0 is this tick's task speed; ν̄_k (k ≥ 1) the speed law's v_d at the
        step's progress, or (choosing the timing) the last plan's shifted and
        clipped into [0, cap_k], cap_k the law's v_d (``slower``) or v_max
        (``vmax``), both within an open path's end rule. The caps are None when
        the timing is the law's.
        """
        path, law, T0, N = ctx.path, ctx.speed_law, ctx.T0, self.steps
        law_now = self._speed(s_d, sample, path, law, T0)
        nu = np.empty(N)
        nu[0] = law_now if self._v_now is None else self._v_now
        if not path.closed:
            nu[0] = min(nu[0], max(path.length - s_d, 0.0) / T0)
        self._nu0, self._v_now = float(nu[0]), None
        caps = np.empty(N) if self._timed else None
        previous = None if self._speeds is None else self._speeds[self._shift]
        samples, progress = [sample], s_d
        for k in range(1, N):
            progress += self.dts[k - 1] * nu[k - 1]
            sample = path.sample(progress)
            samples.append(sample)
            nu[k] = self._speed(progress, sample, path, law, T0)
            if caps is not None:
                cap = nu[k] if self.speed == "slower" else self._v_max
                if not path.closed:
                    cap = min(cap, max(path.length - progress, 0.0) / T0)
                caps[k] = cap
                nu[k] = cap if previous is None else min(max(previous[k], 0.0), cap)
        return samples, nu, caps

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
        robot, T0 = ctx.robot, ctx.T0
        N, n, ns = self.steps, robot.n, 3 + robot.arm_dofs
        E, r, v0s = np.zeros((N, 3, ns)), np.empty((N, 3)), np.empty((N, n))
        r[0], v0s[0] = b, v0
        samples, nu, caps = self._timing(ctx, s_d, sample)
        C = None if caps is None else np.zeros((N, 3, N - 1))
        for k in range(1, N):
            sample = samples[k]
            err = sample.point - pred.h[k]
            dt = self.dts[k]  # eq. (19)'s decay (1 − W)^(dt/T0) over a step of dt, as a rate
            gain = (1.0 - (1.0 - ctx.gains / (1.0 + np.abs(err))) ** (dt / T0)) / dt
            E[k] = pred.D[k] + gain[:, None] * pred.H[k]
            r[k] = nu[k] * sample.tangent + gain * err
            if C is not None:  # ν_k along t̂_k; earlier ν_j move p_k by dt_j t̂_k
                C[k, :, k - 1] = sample.tangent
                C[k, :, : k - 1] = (gain * sample.tangent)[:, None] * self.dts[1:k]
                r[k] -= C[k] @ nu[1:]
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
        if caps is None:
            return TaskRows(E, r, v0s, lower, upper, ds_lower, ds_upper)
        return TaskRows(E, r, v0s, lower, upper, ds_lower, ds_upper, C, np.zeros(N - 1), caps[1:])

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
        self._plan = self._speeds = None
        if self.fallback == "raise":
            raise NoSolutionFound(
                f"the mpc horizon QP found no solution ({status}); the problem is attached "
                "as .problem",
                problem,
                status,
                "daqp",
            )
        result = self._pinv.solve(J, b, v0, bounds)
        if not math.isfinite(float(np.dot(result.v, result.v))):
            raise NoSolutionFound(
                f"the mpc horizon QP found no solution ({status}) and the pseudo-inverse "
                "is not finite",
                problem,
                status,
                "daqp",
            )
        logger.warning("mpc: %s; using the saturated pseudo-inverse for this tick", status)
        elapsed = time.perf_counter() - t0
        return Resolution(result.v, result.active, None, elapsed, Status.FALLBACK_PINV)


def progress_terms(scenario: Scenario, robot: Robot) -> tuple[float, float]:
    """The price of progress [J/m] and the speed-quadratic loss c2 [W·s²/m²] of a scenario.

    From the offline identification of the scenario's robot and parameter set
    (run once, then cached), or the actuator-table estimate when ``online_prior``
    is ``table`` (:func:`mmqp.speed.energy.prior.prior_model`), so that the price
    does not depend on what the cache already holds: a metre the horizon does not
    cover is driven later at v_ref = v_max, costing its time-proportional draw
    p0/v_ref and its quadratic loss c2·v_ref (the speed-linear loss c1 is paid
    per metre whenever it is driven, so it does not price the timing).
    """
    from ..speed.energy.prior import prior_model

    source = (
        scenario if scenario.online_prior == "table" else scenario.replace(online_prior="ident")
    )
    prior = prior_model(source, robot)
    model = prior.model
    logger.info("mpc: progress priced from the %s power model: %s", prior.source, model.to_dict())
    if not model.c2 > 0.0:
        raise reject(
            "power model c2", model.c2, "a speed-quadratic loss > 0 W·s²/m² (to price progress)"
        )
    v_ref = scenario.v_max
    return model.p0 / v_ref + model.c2 * v_ref, model.c2


def from_scenario(scenario: Scenario, robot: Robot) -> RecedingHorizon:
    """The ``mpc`` resolver with the scenario's weighting, horizon, steps, μ, timing and fallback.

    Raises:
        ParameterError: The horizon is shorter than mpc_steps·T0.
        ConfigError: ``mpc_speed`` chooses the timing and the robot has no power
            model (no actuator table, nothing identified).
    """
    from .weights import scenario_weights

    step_lengths(scenario.mpc_horizon, scenario.mpc_steps, scenario.T0)
    fixed = scenario.mpc_speed == "law" or scenario.mpc_steps == 1  # no later step to time
    price, loss = (0.0, 1.0) if fixed else progress_terms(scenario, robot)
    return RecedingHorizon(
        weights=scenario_weights(scenario, robot),
        horizon=scenario.mpc_horizon,
        steps=scenario.mpc_steps,
        fallback=scenario.fallback,
        proximal_weight=scenario.mpc_proximal,
        speed=scenario.mpc_speed,
        progress_price=price,
        speed_loss=loss,
    )
