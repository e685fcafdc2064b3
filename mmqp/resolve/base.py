"""The interface every redundancy resolver implements.

A resolver turns the task ``J v = b`` (J: (m, n), b: (m,)) and a secondary
velocity v0 (n,) into the commanded velocity v (n,). The closed-form law of
eq. (11) and the QP that mirrors it share this interface, so a simulation can
swap one for the other.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from enum import Enum
from typing import TYPE_CHECKING, NamedTuple, Protocol

import numpy as np

from ..errors import MmqpError
from ..limits.box import Bounds

if TYPE_CHECKING:
    from ..limits.families import Limits
    from ..path.path import Path, PathSample
    from ..robot.robot import Robot
    from ..secondary.base import Secondary
    from ..speed.base import SpeedLaw

__all__ = [
    "DEFAULT_BACKEND",
    "FALLBACKS",
    "UNKNOWN_CODE",
    "ControllerContext",
    "NoSolutionFound",
    "Resolution",
    "Resolver",
    "Status",
]

#: QP backend of the ``qp`` resolver unless a scenario names another.
DEFAULT_BACKEND = "daqp"

#: What a QP failure does: raise, retry with a task slack, or use the pseudo-inverse.
FALLBACKS = ("raise", "slack", "pinv")


class Status(str, Enum):
    """What limited or replaced a tick's solution (a ``str``: ``Status.OK == "ok"``).

    Each status has a small integer :attr:`code`, the value a Run logs per tick
    in its ``status`` array; :meth:`code_of` gives -1 for a status word that is
    not one of these (a plugin resolver's own).
    """

    OK = "ok"
    SATURATED = "saturated"
    CLIPPED = "clipped"
    SLACK = "slack"
    FALLBACK_SLACK = "fallback-slack"
    FALLBACK_PINV = "fallback-pinv"

    @property
    def code(self) -> int:
        """The integer logged in a Run's ``status`` array."""
        return _CODES[self]

    @property
    def is_fallback(self) -> bool:
        """True when the QP failed and another method gave the command."""
        return self in (Status.FALLBACK_SLACK, Status.FALLBACK_PINV)

    @classmethod
    def code_of(cls, status: str) -> int:
        """Return the code of a status word, or :data:`UNKNOWN_CODE` for another word."""
        try:
            return cls(status).code
        except ValueError:
            return UNKNOWN_CODE

    @classmethod
    def fallback_codes(cls) -> tuple[int, ...]:
        """Return the codes of the fallback statuses."""
        return tuple(s.code for s in cls if s.is_fallback)

    def __str__(self) -> str:
        return self.value


_CODES = {status: code for code, status in enumerate(Status)}

#: The code logged for a status word that is not a :class:`Status`.
UNKNOWN_CODE = -1


class Resolution(NamedTuple):
    """What a resolver returns for one tick (an immutable tuple: it is made every tick).

    Attributes:
        v: (n,) commanded velocity [u m/s, ω rad/s, arm rad/s].
        active: (n,) True where a bound limits the command.
        slack: (m,) task slack σ (J v + σ = b) or None when the task is exact.
        solve_time: Wall time of the solve [s].
        status: A :class:`Status` (a plugin may give its own word, logged as -1).
    """

    v: np.ndarray
    active: np.ndarray
    slack: np.ndarray | None
    solve_time: float
    status: str


class ControllerContext(Protocol):
    """What the controller that uses a resolver tells it once (:meth:`Resolver.bind`).

    :class:`~mmqp.controller.KinematicController` is one: a resolver that plans
    ahead (``mpc``) reads the path, the speed law, the secondary objective, the
    gains and the period from it.

    Attributes:
        robot: The robot.
        path: The path being followed.
        speed_law: The desired speed along it.
        secondary: The null-space velocity v0 (callable on robot, q, J, sample).
        T0: Control period [s].
        gains: (3,) error weights W_m of eq. (6).
        limits: The bound families of each tick, or None.
    """

    robot: Robot
    path: Path
    speed_law: SpeedLaw
    secondary: Secondary
    T0: float
    gains: np.ndarray
    limits: Limits | None


class Resolver(ABC):
    """Redundancy resolution: v from J v = b, a secondary velocity v0 and bounds.

    Three hooks, no-ops by default, let a resolver use more than one tick's task:
    :meth:`bind` (once, by the controller), :meth:`task_speed` and :meth:`observe`
    (every tick, before :meth:`solve`; the controller skips the call for a
    resolver that does not override them).
    """

    #: Short name used in Runs and reports.
    name: str = "resolver"

    @abstractmethod
    def solve(
        self, J: np.ndarray, b: np.ndarray, v0: np.ndarray, bounds: Bounds | None = None
    ) -> Resolution:
        """Resolve one tick.

        Args:
            J: (m, n) task Jacobian.
            b: (m,) task velocity reference [m/s].
            v0: (n,) secondary (null-space) velocity.
            bounds: Box bounds on v, or None for none.

        Returns:
            The commanded velocity and what limited it.
        """

    def bind(self, context: ControllerContext) -> None:
        """Learn the controller this resolver serves (called once by it; default: ignored).

        Args:
            context: The controller (robot, path, speed law, secondary, T0, gains, limits).
        """
        return None

    def task_speed(self, v_d: float) -> float:
        """Return the speed [m/s] this tick's task uses, given the speed law's v_d (default: v_d).

        For a resolver that plans the timing too (``mpc`` with ``mpc_speed``
        other than ``law``): the speed its last plan chose for this tick. The
        controller calls it only for a resolver that overrides it, before an open
        path's end rule.
        """
        return v_d

    def observe(
        self, q: np.ndarray, s_d: float | None = None, sample: PathSample | None = None
    ) -> None:
        """See this tick's state just before :meth:`solve` (default: ignored).

        For a resolver whose problem depends on more than J, b and v0: the
        configuration (``qp-power``'s gravity term) or the progress along the path
        (``mpc``). The controller calls it only for a resolver that overrides it.

        Args:
            q: (nq,) measured configuration.
            s_d: Progress of the nearest path point [m] (unwrapped), or None.
            sample: The path sample at s_d, or None.
        """
        return None

    def bound_buffers(self, n: int, m: int) -> Bounds | None:
        """Return arrays this resolver reads its bounds from, to be filled in place, or None.

        A caller that derives the bounds every tick may write them straight into
        these (n,) arrays and pass the returned :class:`Bounds` to :meth:`solve`,
        which then copies nothing. They are overwritten by the next fill: do not
        keep them. The default (None) asks the caller for fresh arrays each tick.

        Args:
            n: Number of velocities (columns of J).
            m: Number of task rows.
        """
        return None


class NoSolutionFound(MmqpError):
    """A resolver found no usable command for one tick (a simulation then stops).

    Attributes:
        problem: What the resolver was given (for the QP a ``qpsolvers.Problem``,
            a copy safe to keep).
        status: The backend's status (e.g. ``"daqp exitflag -1 (infeasible)"``).
        backend: The backend's name.
    """

    def __init__(self, message: str, problem: object, status: str, backend: str) -> None:
        super().__init__(message)
        self.problem = problem
        self.status = status
        self.backend = backend
