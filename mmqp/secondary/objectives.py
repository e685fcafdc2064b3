"""Secondary objectives: the velocity v0 projected into the null space of J (eq. 13).

Three kinds ship, each a callable ``secondary(robot, q, J, sample) -> v0 (n,)``:

* :class:`PaperSecondary`: eq. (13) as corrected in docs/model.md. Platform terms

      u0 = u_max / (1 + k_u·tanh(l_u·Γ_xy))
      ω0 = ζ_xy·k_ω·tanh(l_ω·Γ_xy)

  and arm terms ``v0_arm,i = K_i·(q_target,i − q_i)`` with the posture target
  ``q_target,i = q_dm,i + ζ·k_i·tanh(l_i·Γ)``. The paper prints the arm terms as
  positions inside a velocity vector; they are posture targets, so a
  proportional gain K_i [1/s] turns them into velocities. Joint 1 (the arm's
  yaw) uses the planar curvature Γ_xy and its sign ζ_xy; the other joints use
  the spatial Γ_xyz and ζ_xyz, as the paper assigns them (joint 1 leans out of
  the curve: see :meth:`PaperSecondary.targets`). On straight stretches
  (Γ = 0) the arm is pulled to q_dm, its posture of maximum manipulability.
* :class:`ManipulabilityGradient`: v0_arm = K_w·∇_q w_arm(q), the gradient of
  the arm's manipulability (central finite differences, step 1e-6 rad), with no
  platform term.
* :class:`NoSecondary`: v0 = 0, the plain minimum-norm law of eq. (9).

:func:`max_manipulability_posture` computes q_dm for a robot: the arm posture
that maximises the arm's positional manipulability w_arm = sqrt(det(J_a J_aᵀ))
(J_a: the arm columns of J) with the end effector at a given height. The arm
alone is used because the platform's columns would reward a stretched,
singular arm (the base's yaw column grows with the reach).

:mod:`mmqp.secondary.base` has the interface, :class:`~mmqp.secondary.base.Secondary`,
and the registry, :data:`~mmqp.secondary.base.SECONDARIES`, that names these three
(:func:`make_paper`, :func:`make_gradient`, :func:`make_none` are their factories).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING

import numpy as np

from ..checks import check_number, reject
from ..errors import UnreachablePathError
from .base import Secondary
from .polish import POLISH_STEP, POLISH_TOLERANCE, difference_gradient, polish
from .posture_cache import cached_posture

if TYPE_CHECKING:
    from ..path.path import Path, PathSample
    from ..robot.robot import Robot
    from ..scenario import Scenario

__all__ = [
    "SECONDARY_NAMES",
    "ManipulabilityGradient",
    "NoSecondary",
    "PaperSecondary",
    "make_gradient",
    "make_none",
    "make_paper",
    "manipulability_gradient",
    "max_manipulability_posture",
    "search_posture",
]

logger = logging.getLogger(__name__)

#: The objectives this package ships.
SECONDARY_NAMES = ("paper", "gradient", "none")

#: Finite-difference step of the manipulability gradient [rad or m].
GRADIENT_STEP = 1e-6

#: Fraction of each joint range kept free at both ends when searching q_dm.
LIMIT_MARGIN = 0.05

#: Number of seeded starting points of the q_dm search.
POSTURE_STARTS = 32

#: Weight of the pull toward the middle of the joint ranges (makes q_dm unique
#: where w_arm is flat, e.g. along the arm's yaw).
MID_RANGE_WEIGHT = 1e-2

#: Weight of the end effector's forward reach [1/m] in the q_dm search: it only
#: breaks the tie between mirror postures of equal manipulability (reaching
#: ahead of the platform or folded back over it) in favour of reaching ahead.
FORWARD_WEIGHT = 1e-3

#: Weight of the squared height error [1/m²] in the q_dm search.
HEIGHT_WEIGHT = 1e3

#: Largest height error [m] accepted for q_dm.
HEIGHT_TOLERANCE = 1e-3

#: Central-difference step of the q_dm search's quasi-Newton gradient [rad] (each
#: result is then polished to full precision: :mod:`mmqp.secondary.polish`).
SEARCH_STEP = 1e-6

#: Quasi-Newton results whose cost is above the best by more than this fraction of
#: it are not polished (a polish lowers a cost by far less: 2e-4 of it on the paper robot).
POLISH_MARGIN = 0.1

#: Costs of polished q_dm candidates this close count as a tie (broken by mid-range).
TIE_COST = 1e-10

#: The q_dm search's constants: part of the posture cache's key.
_SEARCH_SETTINGS = MappingProxyType(
    {
        "limit_margin": LIMIT_MARGIN,
        "starts": POSTURE_STARTS,
        "mid_range_weight": MID_RANGE_WEIGHT,
        "forward_weight": FORWARD_WEIGHT,
        "height_weight": HEIGHT_WEIGHT,
        "height_tolerance": HEIGHT_TOLERANCE,
        "search_step": SEARCH_STEP,
        "polish_step": POLISH_STEP,
        "polish_tolerance": POLISH_TOLERANCE,
        "polish_margin": POLISH_MARGIN,
        "tie_cost": TIE_COST,
    }
)


@dataclass(frozen=True)
class NoSecondary(Secondary):
    """v0 = 0: the plain minimum-norm law (eq. 9)."""

    def __call__(
        self, robot: Robot, q: np.ndarray, J: np.ndarray, sample: PathSample
    ) -> np.ndarray:
        """Return zeros (n,)."""
        return np.zeros(robot.n)


def _check_open_unit(name: str, value: float) -> None:
    check_number(name, value, 0)


@dataclass(frozen=True)
class PaperSecondary(Secondary):
    """Eq. (13) as corrected in docs/model.md (see the module docstring).

    Attributes:
        q_dm: (n_arm,) arm posture of maximum manipulability [rad].
        u_max: Forward speed the platform is urged to on straight stretches [m/s].
        k_u: Slow-down gain of u0 in curves (dimensionless, ≥ 0).
        l_u: Curvature scale of u0 [m].
        k_w: Yaw-rate gain of ω0 [rad/s].
        l_w: Curvature scale of ω0 [m].
        arm_gain: (n_arm,) posture gains K_i [1/s].
        arm_k: (n_arm,) posture shifts k_i in curves [rad].
        arm_l: (n_arm,) curvature scales l_i [m].
    """

    q_dm: np.ndarray
    u_max: float
    k_u: float = 1.0
    l_u: float = 1.0
    k_w: float = 0.3
    l_w: float = 2.0
    arm_gain: np.ndarray | None = None
    arm_k: np.ndarray | None = None
    arm_l: np.ndarray | None = None

    def __post_init__(self) -> None:
        q_dm = np.asarray(self.q_dm, dtype=float)
        n_arm = q_dm.size
        defaults = {
            "arm_gain": np.full(n_arm, 1.0),
            "arm_k": np.array([0.3] + [0.1] * 2 + [0.0] * max(n_arm - 3, 0))[:n_arm],
            "arm_l": np.full(n_arm, 1.0),
        }
        object.__setattr__(self, "q_dm", q_dm)
        arrays: dict[str, np.ndarray] = {}
        for key, default in defaults.items():
            value = getattr(self, key)
            array = default if value is None else np.asarray(value, dtype=float)
            if array.shape != (n_arm,) or not np.all(np.isfinite(array)):
                raise reject(
                    key,
                    np.asarray(value).tolist(),
                    f"{n_arm} finite numbers (one per arm joint)",
                )
            object.__setattr__(self, key, array)
            arrays[key] = array
        if np.any(arrays["arm_gain"] < 0):
            raise reject("arm_gain", arrays["arm_gain"].tolist(), f"{n_arm} numbers >= 0 [1/s]")
        for key in ("u_max", "k_u", "l_u", "k_w", "l_w"):
            _check_open_unit(key, getattr(self, key))
        # per joint (K_i, k_i, l_i, q_dm,i) as floats: one scalar pass per tick in __call__
        columns = (arrays["arm_gain"], arrays["arm_k"], arrays["arm_l"], q_dm)
        self._rows: tuple[tuple[float, float, float, float], ...]  # frozen: set below
        object.__setattr__(self, "_rows", tuple(zip(*(c.tolist() for c in columns), strict=True)))

    def start_posture(self) -> np.ndarray:
        """Return q_dm: a run starts from the posture eq. (13) pulls the arm to."""
        return self.q_dm

    def targets(self, sample: PathSample) -> np.ndarray:
        """Return the arm posture targets q_dm + ζ·k·tanh(l·Γ) (n_arm,) at a path sample [rad].

        Joint 1 (the arm's yaw) uses the planar Γ_xy and ζ_xy, the others Γ_xyz and ζ_xyz.
        The paper writes the shift as ± ζ·k·tanh(l·Γ); for joint 1 mmqp takes the minus
        sign, so the arm yaws out of the curve and the platform takes the inner,
        shorter line (for the paper's energy criterion ii).
        """
        arm_k, arm_l = self.arm_k, self.arm_l
        if arm_k is None or arm_l is None:  # cannot happen: __post_init__ sets both arrays
            raise TypeError("PaperSecondary.arm_k and arm_l are set by __post_init__")
        shift = np.tanh(arm_l * sample.curvature)
        shift *= sample.direction * arm_k
        shift[0] = -sample.direction_xy * arm_k[0] * math.tanh(arm_l[0] * sample.curvature_xy)
        shift += self.q_dm
        return shift

    def __call__(
        self, robot: Robot, q: np.ndarray, J: np.ndarray, sample: PathSample
    ) -> np.ndarray:
        """Return v0 = [u0, ω0, K·(q_target − q_arm)] (n,)."""
        # the arithmetic of targets(), in floats: ~3x faster than NumPy on 6-8 joints
        g_xy, z_xy = sample.curvature_xy, sample.direction_xy
        g, z = sample.curvature, sample.direction
        tanh = math.tanh
        v0 = [
            self.u_max / (1.0 + self.k_u * tanh(self.l_u * g_xy)),
            z_xy * self.k_w * tanh(self.l_w * g_xy),
        ]
        rows, qa = self._rows, robot.arm_configuration(q).tolist()
        gain, k, l, q_dm = rows[0]  # joint 1 yaws out of the curve (targets())
        v0.append(gain * (q_dm - z_xy * k * tanh(l * g_xy) - qa[0]))
        for (gain, k, l, q_dm), x in zip(rows[1:], qa[1:], strict=True):
            v0.append(gain * (q_dm + z * k * tanh(l * g) - x))
        return np.array(v0)


def manipulability_gradient(robot: Robot, q: np.ndarray, step: float = GRADIENT_STEP) -> np.ndarray:
    """Return ∂w_arm/∂q_arm (n_arm,) at q (nq,) by central finite differences.

    Args:
        robot: The robot.
        q: (nq,) configuration.
        step: Finite-difference step [rad or m].
    """
    x, y, theta = robot.base_pose(q)
    qa = robot.arm_configuration(q).copy()
    grad = np.empty(robot.arm_dofs)
    for i in range(robot.arm_dofs):
        plus, minus = qa.copy(), qa.copy()
        plus[i] += step
        minus[i] -= step
        w_plus = robot.arm_manipulability(robot.jacobian(robot.configuration(x, y, theta, plus)))
        w_minus = robot.arm_manipulability(robot.jacobian(robot.configuration(x, y, theta, minus)))
        grad[i] = (w_plus - w_minus) / (2.0 * step)
    return grad


@dataclass(frozen=True)
class ManipulabilityGradient(Secondary):
    """v0 = [0, 0, K_w·∇w_arm(q)]: climb the arm's manipulability.

    Attributes:
        gain: K_w [rad/s per unit of w_arm gradient], ≥ 0.
    """

    gain: float = 1.0

    def __post_init__(self) -> None:
        _check_open_unit("gain", self.gain)

    def __call__(
        self, robot: Robot, q: np.ndarray, J: np.ndarray, sample: PathSample
    ) -> np.ndarray:
        """Return v0 (n,) with zero platform terms and the scaled gradient on the arm."""
        v0 = np.zeros(robot.n)
        v0[2:] = self.gain * manipulability_gradient(robot, q)
        return v0


def max_manipulability_posture(robot: Robot, height: float, seed: int = 0) -> np.ndarray:
    """Return q_dm (n_arm,): the arm posture of greatest w_arm with the end effector at ``height``.

    The result of :func:`search_posture`, read from the posture cache
    (:mod:`mmqp.secondary.posture_cache`) when the same search ran before, bit for bit
    equal to a fresh search.

    Args:
        robot: The robot.
        height: End-effector height above the floor [m].
        seed: Seed of the starting points.

    Raises:
        UnreachablePathError: As :func:`search_posture` (never cached).
    """
    return cached_posture(
        robot, height, seed, _SEARCH_SETTINGS, lambda: search_posture(robot, height, seed)
    )


def search_posture(robot: Robot, height: float, seed: int = 0) -> np.ndarray:
    """Search q_dm (n_arm,) [rad] with no cache (see :func:`max_manipulability_posture`).

    The search maximises w_arm − MID_RANGE_WEIGHT·|q − q_mid|² −
    HEIGHT_WEIGHT·(h_z − height)² + FORWARD_WEIGHT·h_x over the joint ranges
    shrunk by LIMIT_MARGIN at both ends (L-BFGS-B from POSTURE_STARTS seeded
    starts, each result polished by Newton's method to full precision so that
    neither the result nor the choice between minima depends on the machine's
    round-off: :mod:`mmqp.secondary.polish`), with the base at the origin heading
    along +x: the end effector reaches ahead of the platform, which then
    follows the path behind it.

    Args:
        robot: The robot.
        height: End-effector height above the floor [m].
        seed: Seed of the starting points.

    Raises:
        UnreachablePathError: No posture within the joint ranges puts the end
            effector within HEIGHT_TOLERANCE of ``height``.
    """
    lower = robot.arm_lower + LIMIT_MARGIN * (robot.arm_upper - robot.arm_lower)
    upper = robot.arm_upper - LIMIT_MARGIN * (robot.arm_upper - robot.arm_lower)
    mid = 0.5 * (robot.arm_lower + robot.arm_upper)
    scale = robot.arm_upper - robot.arm_lower

    def cost(qa: np.ndarray) -> float:
        h, J = robot.kinematics(robot.configuration(0.0, 0.0, 0.0, qa))
        w = robot.arm_manipulability(J)
        return (
            -w
            + MID_RANGE_WEIGHT * float(np.sum(((qa - mid) / scale) ** 2))
            + HEIGHT_WEIGHT * (h[2] - height) ** 2
            - FORWARD_WEIGHT * h[0]
        )

    rng = np.random.default_rng(seed)
    starts = [np.clip(mid, lower, upper)] + [
        rng.uniform(lower, upper) for _ in range(POSTURE_STARTS - 1)
    ]
    from scipy.optimize import minimize

    def gradient(qa: np.ndarray) -> np.ndarray:
        return difference_gradient(cost, qa, SEARCH_STEP)

    box = list(zip(lower, upper, strict=True))
    local = [minimize(cost, start, jac=gradient, method="L-BFGS-B", bounds=box) for start in starts]
    least = min(float(result.fun) for result in local)
    found: list[tuple[float, np.ndarray]] = []
    for result in local:  # a minimum this much worse cannot win once polished
        if float(result.fun) > least + POLISH_MARGIN * abs(least):
            continue
        qa = polish(cost, result.x, lower, upper)
        z = robot.fk(robot.configuration(0.0, 0.0, 0.0, qa))[2]
        if abs(z - height) <= HEIGHT_TOLERANCE:
            found.append((cost(qa), qa))
    best = _best_posture(found, mid)
    if best is None:
        low, high = robot.height_range()
        raise UnreachablePathError(
            f"robot {robot.spec.name!r} finds no arm posture with its end effector at "
            f"height {height:.3f} m within its joint ranges; reachable heights are about "
            f"[{low:.3f}, {high:.3f}] m"
        )
    logger.debug("q_dm at height %.3f m: %s (cost %.6g)", height, best, cost(best))
    return best


def _best_posture(found: list[tuple[float, np.ndarray]], mid: np.ndarray) -> np.ndarray | None:
    """The lowest-cost polished posture; of postures within TIE_COST of it, the nearest to mid.

    Distinct minima whose costs differ by round-off only (a mirror posture) would
    otherwise be chosen by the round-off of the machine that ran the search.
    """
    if not found:
        return None
    least = min(c for c, _ in found)
    near = [qa for c, qa in found if c <= least + TIE_COST]
    return min(near, key=lambda qa: float(np.sum((qa - mid) ** 2)))


def make_paper(scenario: Scenario, robot: Robot, path: Path) -> Secondary:
    """Eq. (13): favour arm motion and the posture of maximum manipulability."""
    q_dm = max_manipulability_posture(robot, float(np.mean(path.points[:, 2])))
    return PaperSecondary(q_dm=q_dm, u_max=scenario.v_max, k_u=scenario.k)


def make_gradient(scenario: Scenario, robot: Robot, path: Path) -> Secondary:
    """The gradient of the arm's manipulability."""
    return ManipulabilityGradient()


def make_none(scenario: Scenario, robot: Robot, path: Path) -> Secondary:
    """v0 = 0: the plain minimum-norm law."""
    return NoSecondary()
