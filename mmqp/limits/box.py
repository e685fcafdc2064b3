"""The tick's box on v: :class:`Bounds`, and :class:`TickLimits`, which fills it in place.

:class:`Bounds` is the box lower ≤ v ≤ upper a resolver keeps the command in
(:meth:`mmqp.limits.families.Limits.bounds` derives it every tick).

:class:`TickLimits` is :meth:`mmqp.limits.families.Limits.bounds` prepared once for one
robot and one control period: the velocity box, the arm's joint ranges divided
by T0 and the acceleration steps a_max·T0 are kept in an (n, 4) table, and
:meth:`TickLimits.fill` intersects the families of one tick in a single compiled
loop over the n components, writing lower and upper straight into the caller's
(n,) arrays (e.g. the box of a QP workspace: no intermediate arrays). The rules
(position widened to contain 0, acceleration yielding to the other two) are the
module docstring of :mod:`mmqp.limits.families`; :func:`mmqp.limits.kernel.fill_bounds`
implements them, for :meth:`TickLimits.fill` and so for
:meth:`~mmqp.limits.families.Limits.bounds` too (tests check its floats against the
rules written out in NumPy).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError

__all__ = ["PLATFORM", "Bounds", "TickLimits"]

#: Components of v before the arm joints: the platform's u and ω (no position range).
PLATFORM = 2


@dataclass(frozen=True)
class Bounds:
    """Box bounds lb ≤ v ≤ ub on the controlled velocity.

    Attributes:
        lower: (n,) lower bounds (u [m/s], ω [rad/s], arm [rad/s]); may be −inf.
        upper: (n,) upper bounds; lower ≤ upper element-wise.
    """

    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self) -> None:
        lower = np.asarray(self.lower, dtype=float)
        upper = np.asarray(self.upper, dtype=float)
        if lower.shape != upper.shape or lower.ndim != 1:
            raise ParameterError(
                f"bounds must be two (n,) arrays of one shape; got {lower.shape} and {upper.shape}"
            )
        if np.any(np.isnan(lower)) or np.any(np.isnan(upper)) or np.any(lower > upper):
            bad = int(np.flatnonzero(~(lower <= upper))[0])
            lo, hi = float(lower[bad]), float(upper[bad])
            raise ParameterError(
                f"bound {bad} is empty or NaN: lower = {lo!r} > upper = {hi!r}; "
                "every lower bound must be <= its upper bound"
            )
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)

    @classmethod
    def trusted(cls, lower: np.ndarray, upper: np.ndarray) -> Bounds:
        """Wrap (n,) float arrays known to satisfy lower ≤ upper without NaN, unchecked.

        For per-tick code that guarantees the invariant by construction (the
        checks of ``__init__`` cost as much as deriving the bounds); tests check
        such producers with the validating constructor.
        """
        bounds = object.__new__(cls)
        object.__setattr__(bounds, "lower", lower)
        object.__setattr__(bounds, "upper", upper)
        return bounds

    @classmethod
    def symmetric(cls, limit: np.ndarray) -> Bounds:
        """Return −limit ≤ v ≤ limit for a (n,) array of non-negative limits."""
        limit = np.asarray(limit, dtype=float)
        return cls(-limit, limit)

    def violation(self, v: np.ndarray) -> float:
        """Return the largest amount by which v (n,) leaves the box (0 inside)."""
        return float(max(0.0, np.max(self.lower - v), np.max(v - self.upper)))


def _finite(values: list[float]) -> bool:
    """Whether every entry is finite (one sum; a scan only if the sum is not)."""
    return math.isfinite(sum(values)) or all(map(math.isfinite, values))


class TickLimits:
    """The bound families of one robot at one control period, filled in place every tick.

    Built by :meth:`mmqp.limits.Limits.for_tick`; holds no per-tick state.

    Args:
        arm_q: (n − 2,) indices of the arm joints in q (nq,) (components 2 … n − 1).
        nq: Size of q.
        velocity: (n,) largest |v_i| [m/s or rad/s], or None (family off).
        arm_range: (q_min, q_max), (n − 2,) each [rad or m], or None (family off).
        accel_step: (n,) a_max·T0 [m/s or rad/s], or None (family off).
        T0: Control period [s] (> 0, checked by the caller).
    """

    __slots__ = (
        "T0", "_acceleration", "_arm_q", "_kernel", "_limits", "_nq", "_position", "_table",
        "_zeros", "n",
    )  # fmt: skip

    def __init__(
        self,
        arm_q: np.ndarray,
        nq: int,
        velocity: np.ndarray | None,
        arm_range: tuple[np.ndarray, np.ndarray] | None,
        accel_step: np.ndarray | None,
        T0: float,
    ) -> None:
        arm = len(arm_q)
        n = self.n = arm + PLATFORM
        self.T0 = float(T0)
        self._nq = nq
        self._arm_q = np.asarray(arm_q, dtype=np.intp)
        self._position = arm_range is not None
        self._acceleration = accel_step is not None
        inf = [math.inf] * n
        speed = inf if velocity is None else velocity.tolist()
        q_min = [-math.inf] * n
        q_max = list(inf)
        if arm_range is not None:
            q_min[PLATFORM:] = arm_range[0].tolist()
            q_max[PLATFORM:] = arm_range[1].tolist()
        step = inf if accel_step is None else accel_step.tolist()
        self._limits = tuple(zip(speed, q_min, q_max, step, strict=True))
        self._table = np.array(self._limits, dtype=float).reshape(n, 4)
        self._table.flags.writeable = False
        self._zeros = np.zeros(n)
        self._zeros.flags.writeable = False
        from .kernel import fill_bounds  # numba: loaded when bounds are derived

        self._kernel = fill_bounds

    def fill(
        self,
        q: np.ndarray,
        v_prev: np.ndarray | None,
        lower: np.ndarray,
        upper: np.ndarray,
    ) -> None:
        """Write this tick's bounds at q (nq,) after v_prev (n,) into lower and upper (n,).

        Args:
            q: (nq,) measured configuration.
            v_prev: (n,) previous command, or None at rest (zeros).
            lower: (n,) array written with the lower bounds.
            upper: (n,) array written with the upper bounds.

        Raises:
            ParameterError: q or v_prev has the wrong shape or a non-finite entry.
        """
        position = self._position
        if position:
            if not isinstance(q, np.ndarray):
                q = np.asarray(q, dtype=float)
            if q.shape != (self._nq,):
                raise ParameterError(
                    f"q has shape {q.shape}; accepted: a ({self._nq},) configuration"
                )
        else:
            q = self._zeros  # not read
        v = self._zeros
        if self._acceleration and v_prev is not None:
            v = v_prev if isinstance(v_prev, np.ndarray) else np.asarray(v_prev, dtype=float)
            if v.shape != (self.n,):
                self._previous(v)  # raises, with the message of the plain path
        if not self._kernel(
            self._table, self._arm_q, PLATFORM, q, position, v, self.T0, lower, upper
        ):
            if position:
                self._arm_positions(q)  # raises, naming the arm's values
            self._previous(v)  # or this one, naming v_prev's

    def _arm_positions(self, q: np.ndarray) -> list[float]:
        """Return [0, 0, *q_arm] (n,) after checking q's shape and the arm's finiteness."""
        if not isinstance(q, np.ndarray):
            q = np.asarray(q, dtype=float)
        if q.shape != (self._nq,):
            raise ParameterError(f"q has shape {q.shape}; accepted: a ({self._nq},) configuration")
        qa: list[float] = q[self._arm_q].tolist()
        if not _finite(qa):
            raise ParameterError(f"q holds arm joint positions {qa}; all must be finite [rad or m]")
        return [0.0] * PLATFORM + qa

    def _previous(self, v_prev: np.ndarray | None) -> list[float]:
        """Return v_prev (n,) as a list (zeros for None) after checking it."""
        if v_prev is None:
            return [0.0] * self.n
        if not isinstance(v_prev, np.ndarray):
            v_prev = np.asarray(v_prev, dtype=float)
        if v_prev.shape != (self.n,):
            raise ParameterError(
                f"v_prev has shape {v_prev.shape}; accepted: a finite ({self.n},) velocity, "
                "or None for a robot at rest"
            )
        v: list[float] = v_prev.tolist()
        if not _finite(v):
            raise ParameterError(f"v_prev = {v} is not accepted; every entry must be finite")
        return v
