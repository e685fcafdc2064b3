"""The power-cost QP ``qp-power``: the command of least modelled electrical power.

Decision variable x = [v (n), ã (1), t⁺ (K), t⁻ (K)] (+ σ (m) with the slack on), with
K = k + 1 L1 rows (the k motor speeds A v and the yaw rate ω)::

    minimise    s·[vᵀ H v + (v − v_prev)ᵀ H_a (v − v_prev) + g(q)ᵀ v + ã²
                   + c(q)ᵀ (t⁺ + t⁻)] + ε·½ ‖v − v0‖²
                + ½ δ (ã² + ‖t⁺‖² + ‖t⁻‖²)  (+ ½ ρ ‖σ‖²)
    subject to  J v (+ σ) = b
                A v − t⁺_m + t⁻_m = 0,   ω − ã/√(γ D(u*)) − t⁺_ω + t⁻_ω = 0
                lb ≤ v ≤ ub,   t⁺, t⁻ ≥ 0

H, the acceleration term H_a (the rotors' inertial copper loss from the previous
command v_prev over T0), g(q), the L1 costs c(q) (Coulomb, rolling, the braking half
of gravity; γ M_max for the yaw row) and the turning slope D(u*) are the power model's
(:mod:`mmqp.resolve.power_model`). Splitting ω = a + (t⁺_ω − t⁻_ω) with the cost
γ D a² + γ M_max |t⁺_ω − t⁻_ω| is the Huber function of the turning power exactly;
ã = a·√(γ D) keeps the cost matrix constant (only A changes with u*, which the
backends update every tick anyway). s is ``power_scale`` (1: the model's watts), ε
the v0 weight (scenario option ``power_v0_weight``). The design was v0 at low priority
(ε small against H's diagonal, 0.6–118); measured, every ε below 1000 lost the path on
some cell of the compare matrix (the per-tick minimiser lets the arm take the curves
until its reach runs out, then the platform cannot turn fast enough), so the default
:data:`~mmqp.resolve.power_defaults.DEFAULT_V0_WEIGHT` = 1000 keeps v0 as the larger
term and the power terms move the command within it (docs/qp-power.md).

The bounds are ``qp``'s box lb ≤ v ≤ ub only. Bounding |A v| by the motors' speed
limits through t⁺, t⁻ ≤ ω_max was tried: on the compare matrix it made 2–7 of 8 cells
infeasible (the task then needs more than the bounded motors give), so it is not done.

The L1 terms. With c > 0 at most one of t⁺_i, t⁻_i is non-zero at the optimum (else
lowering both by their minimum keeps the row and lowers the cost), so
t⁺ + t⁻ = |L v| and the QP minimises the |ω_m| terms exactly. The auxiliary block of
the cost is only semi-definite; the regularisation δ =
:data:`~mmqp.resolve.power_defaults.AUX_REGULARISATION` × (largest diagonal entry of
the v-block) makes it definite for the active-set and Cholesky-based backends
(daqp, quadprog) and adds ½ δ ‖L v‖² to the cost, a change of about 1e-10 relative to
the quadratic terms.

The limit of eq. (11). With s = 0 the cost is ε·½ ‖v − v0‖² + ½ δ ‖aux‖²: the v-part
is the ``qp`` mirror with W = ε I, whose solution is eq. (11), J⁺ b + (I − J⁺J) v0,
where no bound is active; the auxiliary block moves it by O(δ ‖L‖²/ε) (tests: < 1e-8).
With only quadratic terms (c = 0, g = 0, no turning) it is the weighted pseudo-inverse
with W = 2 s H + ε I and v0 shifted by −s W⁻¹g.

Everything else (backends, native paths, warm starts, the defect check, the task
slack, the fallbacks and their statuses) is :class:`~mmqp.resolve.qp.WeightedQP`'s, on
this problem's larger workspace; the ``pinv`` fallback uses the diagonal of
2 s H + ε I as its weights.

Configuration. The gravity term needs the tick's configuration: the controller calls
:meth:`PowerQP.observe` with q before each :meth:`~PowerQP.solve` (a caller that
does not gets the gravity term of the last q observed, none at first). u* is the
previous command's forward speed (0 at first).
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from ..checks import check_number
from ..controller import DEFAULT_T0
from ..errors import ConfigError, ParameterError
from ..limits.box import Bounds
from .base import DEFAULT_BACKEND, Resolution, Status
from .power_defaults import AUX_REGULARISATION, DEFAULT_V0_WEIGHT
from .power_model import PowerModel, build_power_model
from .qp import DEFAULT_SLACK_WEIGHT, SLACK_TOLERANCE, WeightedQP, tick_arrays
from .workspace import Workspace

if TYPE_CHECKING:
    from ..actuators.table import ActuatorTable
    from ..path.path import PathSample
    from ..plant.options import PlantOptions
    from ..robot.robot import Robot
    from ..scenario import Scenario

__all__ = [
    "AUX_REGULARISATION",
    "DEFAULT_V0_WEIGHT",
    "PowerQP",
    "PowerWorkspace",
    "from_scenario",
]


class PowerWorkspace(Workspace):
    """The workspace of x = [v, ã, t⁺, t⁻ (, σ)] with the task and L1 rows (module docstring).

    Args:
        hessian: (n, n) v-block of the cost matrix.
        L: (K, n) L1 rows (the last one the yaw rate's).
        m: Task rows.
        slack: Whether x holds σ (m,).
        rho: Slack weight ρ.
        turning: Cost matrix entry of ã (2 s).
        delta: Regularisation δ of the auxiliary block.

    With no L1 rows (K = 0, s = 0) there is no ã and no t: x = [v (, σ)].

    Attributes:
        nv, K: Velocities and L1 rows; t_plus, t_minus, sigma: slices of x.
        v_lb, v_ub: (nv,) views of the box of v (the resolver's bound buffers).
        c1_plus, c1_minus: (K,) views of the L1 costs in q; q_v: (nv,) view of v's.
        A_v: (m, nv) view of J in A; turn: index of ã's entry in the yaw row of A
            (None without L1 rows).
    """

    def __init__(
        self,
        hessian: np.ndarray,
        L: np.ndarray,
        m: int,
        slack: bool,
        rho: float,
        turning: float,
        delta: float,
    ) -> None:
        nv, K = hessian.shape[0], L.shape[0]
        na = 1 if K else 0  # ã exists with the L1 rows (the last one is ω's)
        N = nv + na + 2 * K + (m if slack else 0)
        super().__init__(np.ones(N), m + K, False, rho)
        self.nv, self.K, self.has_slack = nv, K, slack
        self.t_plus = slice(nv + na, nv + na + K)
        self.t_minus = slice(nv + na + K, nv + na + 2 * K)
        self.sigma = slice(nv + na + 2 * K, N)
        self.P[...] = 0.0
        self.P[:nv, :nv] = hessian
        aux = np.arange(nv, nv + na + 2 * K)
        self.P[aux, aux] = delta
        self.A[m:, :nv] = L
        self.A[m:, self.t_plus] = -np.eye(K)
        self.A[m:, self.t_minus] = np.eye(K)
        self.turn = (m + K - 1, nv) if K else None
        if K:
            self.P[nv, nv] += turning
        if slack:
            sig = np.arange(nv + na + 2 * K, N)
            self.P[sig, sig] = rho
            self.A[:m, self.sigma] = np.eye(m)
        self.upper[N + m :] = 0.0
        self.lower[N + m :] = 0.0
        self.lower[nv + na : nv + na + 2 * K] = 0.0  # t⁺, t⁻ ≥ 0; ã and σ stay free

        self.q_v = self.q[:nv]
        self.c1_plus, self.c1_minus = self.q[self.t_plus], self.q[self.t_minus]
        self.A_v = self.A[:m, :nv]
        self.v_lb, self.v_ub = self.lower[:nv], self.upper[:nv]
        self.b_task_upper, self.b_task_lower = self.upper[N : N + m], self.lower[N : N + m]


class PowerQP(WeightedQP):
    """The QP of least modelled electrical power (module docstring).

    Args:
        robot: The robot (its model gives the gravity torques).
        table: Its actuator table (after any parameter set); None: the robot's own.
        plant_options: The plant's options (ground model, χ); None: the defaults.
        v0_weight: ε > 0 of the term ε·½‖v − v0‖² [W per unit²].
        power_scale: s ≥ 0 multiplying the power terms (0: eq. 11's limit).
        regeneration: λ in [0, 1] of the meter: the share of braking power returned.
        T0: Control period [s] of the acceleration term (the copper loss of the rotors'
            inertial torque from the previous command to this one).
        backend, slack, slack_weight, fallback, native, warm_start, settings: As for
            :class:`~mmqp.resolve.qp.WeightedQP`.

    Raises:
        ConfigError: The robot has no actuator table.
        ParameterError: ε, s or λ out of range, or an option of WeightedQP rejected.
        SolverNotFound: The backend is not installed.
    """

    name = "qp-power"

    def __init__(
        self,
        robot: Robot,
        table: ActuatorTable | None = None,
        *,
        plant_options: PlantOptions | None = None,
        v0_weight: float = DEFAULT_V0_WEIGHT,
        power_scale: float = 1.0,
        regeneration: float = 0.0,
        T0: float = DEFAULT_T0,
        backend: str = DEFAULT_BACKEND,
        slack: bool = False,
        slack_weight: float = DEFAULT_SLACK_WEIGHT,
        fallback: str = "raise",
        native: bool | None = None,
        warm_start: bool = True,
        settings: dict[str, Any] | None = None,
    ) -> None:
        eps = check_number("power_v0_weight", v0_weight, 0.0, low_open=True)
        scale = check_number("power_scale", power_scale, 0.0)
        regeneration = check_number("regeneration", regeneration, 0.0, 1.0)
        table = table if table is not None else robot.actuators()
        if table is None:
            raise ConfigError(
                f"robot = {robot.spec.name!r} is not accepted by resolver qp-power; accepted: "
                "a robot with an actuator table (the power model needs its motors)"
            )
        model = build_power_model(robot, table, plant_options, T0)
        self.model: PowerModel = model
        self.v0_weight, self.power_scale = eps, scale
        n = model.n
        self.hessian = 2.0 * scale * (model.quadratic + model.inertial) + eps * np.eye(n)
        self.hessian.flags.writeable = False
        super().__init__(
            weights=np.diag(self.hessian).copy(),
            backend=backend,
            slack=slack,
            slack_weight=slack_weight,
            fallback=fallback,
            native=native,
            warm_start=warm_start,
            settings=settings,
        )
        yaw_row = np.zeros((1, n))
        yaw_row[0, 1] = 1.0
        self.L = np.vstack([model.A, yaw_row]) if scale > 0.0 else np.zeros((0, n))
        self.regeneration = regeneration
        self._c1 = np.zeros(model.A.shape[0] + 1)
        self.delta = AUX_REGULARISATION * float(np.max(np.diag(self.hessian)))
        self._robot = robot
        self._data = robot.model.createData()
        self._linear = np.zeros(n)
        self._gravity_l1 = np.zeros(model.A.shape[0])
        self._slope = model.yaw_slope()
        self._turn_gain = model.yaw_gain * float(model.ground.moment)
        self.u_star = 0.0
        self.v_prev = np.zeros(n)
        self._pull = -2.0 * scale * np.asarray(model.inertial)  # linear cost per v_prev
        self._free: Bounds | None = None

    def __repr__(self) -> str:
        return (
            f"PowerQP(backend={self.backend!r}, native={self.native}, "
            f"power_v0_weight={self.v0_weight:g}, power_scale={self.power_scale:g}, "
            f"slack={self.slack}, fallback={self.fallback!r})"
        )

    # ------------------------------------------------------------------ per tick
    def observe(
        self, q: np.ndarray, s_d: float | None = None, sample: PathSample | None = None
    ) -> None:
        """Linearise the gravity term at the configuration q (nq,) (module docstring).

        ``s_d`` and ``sample`` (the progress along the path) are not used.
        """
        import pinocchio as pin

        g = self._robot.S.T @ pin.computeGeneralizedGravity(self._robot.model, self._data, q)
        linear, l1 = self.model.gravity_terms(g[2:], self.regeneration)
        self._linear = self.power_scale * linear
        self._gravity_l1 = self.power_scale * l1

    def costs(self) -> tuple[np.ndarray, np.ndarray, float]:
        """Return the tick's linear cost of v (n,), L1 costs (K,) and ã's factor 1/√(γ D).

        The linear cost is the gravity part (without −ε v0), all scaled by s [W/(unit v)].
        """
        c = np.zeros(self.model.A.shape[0] + 1)
        c[:-1] = self.power_scale * self.model.coulomb + self._gravity_l1
        c[-1] = self.power_scale * self._turn_gain
        slope = self.model.yaw_gain * self._slope(self.u_star)
        return self._linear.copy(), c, (1.0 / math.sqrt(slope) if slope > 0.0 else 0.0)

    def _space(self, n: int, m: int, slack: bool) -> Workspace:
        if n != self.model.n:
            raise ParameterError(
                f"J has n = {n} columns but the power model has {self.model.n} velocities; "
                "build the resolver for the robot whose Jacobian it is given"
            )
        ws = PowerWorkspace(
            self.hessian,
            self.L,
            m,
            slack,
            self.slack_weight,
            2.0 * self.power_scale,
            self.delta,
        )
        self._spaces[(n, m, slack)] = ws
        return ws

    def bound_buffers(self, n: int, m: int) -> Bounds:
        """Return the box of v in the workspace of (n, m), to be filled in place."""
        ws = cast(
            PowerWorkspace, self._spaces.get((n, m, self.slack)) or self._space(n, m, self.slack)
        )
        return Bounds.trusted(ws.v_lb, ws.v_ub)

    def _workspace(
        self,
        J: np.ndarray,
        b: np.ndarray,
        v0: np.ndarray,
        bounds: Bounds | None,
        slack: bool,
    ) -> Workspace:
        J, b, v0 = tick_arrays(J, b, v0, bounds)
        m, n = J.shape
        ws = cast(PowerWorkspace, self._spaces.get((n, m, slack)) or self._space(n, m, slack))
        np.multiply(-self.v0_weight, v0, out=ws.q_v)
        ws.q_v += self._linear
        ws.q_v += self._pull @ self.v_prev
        if ws.turn is not None:  # s > 0: the L1 rows and the turning split
            c = self._c1
            np.add(self.model.coulomb * self.power_scale, self._gravity_l1, out=c[:-1])
            c[-1] = self.power_scale * self._turn_gain
            ws.c1_plus[...] = c
            ws.c1_minus[...] = c
            slope = self.model.yaw_gain * self._slope(self.u_star)
            ws.A[ws.turn] = -1.0 / math.sqrt(slope) if slope > 0.0 else 0.0
        ws.A_v[...] = J
        ws.b_task_upper[...] = b
        ws.b_task_lower[...] = b
        ws.bounded = True
        if bounds is None:
            ws.v_ub[...] = math.inf
            ws.v_lb[...] = -math.inf
        elif bounds.lower is not ws.v_lb:
            ws.v_ub[...] = bounds.upper
            ws.v_lb[...] = bounds.lower
        return ws

    def solve(
        self, J: np.ndarray, b: np.ndarray, v0: np.ndarray, bounds: Bounds | None = None
    ) -> Resolution:
        """Resolve one tick: the command of least modelled power (module docstring).

        Args:
            J: (m, n) task Jacobian.
            b: (m,) task velocity reference [m/s].
            v0: (n,) secondary velocity.
            bounds: Box bounds on v, or None.

        Returns:
            As :meth:`WeightedQP.solve`; this command is the next tick's v_prev (and
            its u the next tick's u*).
        """
        if bounds is None:  # the box of t ≥ 0 is always there: pass an infinite one for v
            n = np.shape(J)[1] if np.ndim(J) == 2 else 0
            if self._free is None or self._free.lower.shape != (n,):
                self._free = Bounds.trusted(np.full(n, -math.inf), np.full(n, math.inf))
            bounds = self._free
        result = super().solve(J, b, v0, bounds)
        self.u_star = float(result.v[0])
        self.v_prev = result.v
        return result

    def _resolution(
        self,
        x: np.ndarray,
        ws: Workspace,
        bounds: Bounds | None,
        status: Status,
        t0: float,
    ) -> Resolution:
        ws = cast(PowerWorkspace, ws)
        v = x[: ws.nv].copy()
        sigma = x[ws.sigma].copy() if ws.has_slack else None
        if bounds is None:
            active = np.zeros(ws.nv, dtype=bool)
        else:
            gap = np.minimum(v - bounds.lower, bounds.upper - v)
            active = gap <= self.active_tolerance
        if sigma is not None and status is Status.OK and np.abs(sigma).max() > SLACK_TOLERANCE:
            status = Status.SLACK
        return Resolution(v, active, sigma, time.perf_counter() - t0, status)


def from_scenario(scenario: Scenario, robot: Robot) -> PowerQP:
    """The power-cost QP with the scenario's backend, slack, fallback, ground and ε.

    Registered as the resolver ``qp-power``.
    """
    from ..actuators.param_sets import parameter_table
    from ..plant.options import PlantOptions

    table = robot.actuators()
    if table is None:
        raise ConfigError(
            f"robot = {robot.spec.name!r} is not accepted by resolver qp-power; accepted: "
            "a robot with an actuator table (the power model needs its motors)"
        )
    return PowerQP(
        robot,
        parameter_table(table, scenario.params),
        plant_options=PlantOptions(ground=scenario.ground),
        v0_weight=scenario.power_v0_weight,
        regeneration=scenario.regeneration,
        T0=scenario.T0,
        backend=scenario.solver,
        slack=scenario.slack,
        fallback=scenario.fallback,
    )
