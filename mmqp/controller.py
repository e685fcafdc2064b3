"""The kinematic controller of §4.1: task reference (eq. 6–7) and one control tick.

At tick k the end effector is at h and its nearest path point is P_d = h_d with
arc length s_d (moving search window, monotone progress). The task reference is

    b = v_d·t̂ + W(h̃)·h̃ / T0,     h̃ = h_d − h,     W(h̃)_m = W_m / (1 + |h̃_m|)

(eq. 6–7; v_d from the speed law at the curvature of P_d, t̂ the unit tangent
there). A resolver then solves J v = b with the secondary velocity v0. With
perfect velocity tracking the error obeys h̃(k+1) = (1 − W(h̃(k)))·h̃(k) on a
straight path (eq. 19), stable for 0 < W_m < 1, which is why W_m outside (0, 1)
is rejected.

T0 (the control period) is not given in the paper; mmqp uses
:data:`DEFAULT_T0` = 0.05 s (20 Hz), a rate a serial bus of eight Dynamixel Pro
servos sustains with position, velocity and current read back every tick.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from .checks import accepted_number, check_number, reject
from .limits.box import Bounds
from .resolve import Resolver

if TYPE_CHECKING:
    from .limits.box import TickLimits
    from .limits.families import Limits
    from .path.nearest import GlobalSearch
    from .path.path import Path, PathSample
    from .resolve import Resolution
    from .robot.robot import Robot
    from .secondary.base import Secondary
    from .speed.base import SpeedLaw

__all__ = [
    "DEFAULT_GAINS",
    "DEFAULT_T0",
    "LOST_DISTANCE",
    "KinematicController",
    "Tick",
    "check_gains",
    "error_weights",
    "task_reference",
]

#: Default control period [s] (the paper does not state it).
DEFAULT_T0 = 0.05

#: Default error weights W_m for x, y, z (dimensionless, in (0, 1)).
DEFAULT_GAINS = (0.5, 0.5, 0.5)

#: Default search window of the nearest-point search, ahead and behind s_prev [m].
WINDOW_AHEAD = 0.5
WINDOW_BEHIND = 0.1

#: Distance from the window's nearest point beyond which the whole path is searched [m].
LOST_DISTANCE = 0.25


def check_gains(gains: np.ndarray | tuple[float, ...]) -> np.ndarray:
    """Validate the error weights W_m (3,) and return them as an array.

    Raises:
        ParameterError: A weight is not in the open interval (0, 1) (§4.1.5).
    """
    W = np.asarray(gains, dtype=float)
    if W.shape != (3,):
        raise reject("error weights W_m", np.asarray(gains).tolist(), "3 numbers (x, y, z)")
    bad = ~((W > 0) & (W < 1))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise reject(
            f"error weight W_m[{'xyz'[i]}]",
            float(W[i]),
            "a number in the open interval (0, 1), for the closed loop of eq. (19) to be stable",
        )
    return W


def error_weights(W_m: np.ndarray, error: np.ndarray) -> np.ndarray:
    """Return the diagonal of W(h̃) (3,): W_m / (1 + |h̃_m|) (eq. 6).

    Args:
        W_m: (3,) weights in (0, 1).
        error: (3,) position error h̃ = h_d − h [m].
    """
    return W_m / (1.0 + np.abs(error))


def task_reference(
    v_d: float, tangent: np.ndarray, error: np.ndarray, W_m: np.ndarray, T0: float
) -> np.ndarray:
    """Return b (3,) of eq. (7): v_d·t̂ + W(h̃)·h̃ / T0 [m/s].

    Args:
        v_d: Desired speed along the path [m/s].
        tangent: (3,) unit tangent at the nearest point.
        error: (3,) position error h̃ = h_d − h [m].
        W_m: (3,) error weights in (0, 1).
        T0: Control period [s].
    """
    return v_d * tangent + error_weights(W_m, error) * error / T0


def _compiled_tick(path: Path, gains: np.ndarray) -> tuple[Any, ...] | None:
    """What :meth:`KinematicController._reference` hands the compiled tick, or None.

    None when ``path`` is not a :class:`~mmqp.path.Path` or redefines
    ``nearest_sample`` (its own search is then called every tick).
    """
    from .path.path import Path, PathSample  # numba: loaded with the path, not the registries
    from .path.sample import TICK_SLOTS, tick_sample, tick_table

    if not isinstance(path, Path) or type(path).nearest_sample is not Path.nearest_sample:
        return None
    arrays = path.kernel_arrays
    table = tick_table(*arrays)
    return (
        tick_sample,
        table,
        arrays[2].shape[0],
        tuple(gains.tolist()),
        np.empty(TICK_SLOTS),
        (PathSample),
    )


class Tick(NamedTuple):
    """What one control tick computed (an immutable tuple: it is made every tick).

    Attributes:
        h: (3,) end-effector position [m].
        J: (3, n) Jacobian.
        s_d: Arc length of the nearest point [m] (unwrapped).
        sample: Path sample at s_d.
        v_d: Desired speed [m/s].
        b: (3,) task reference [m/s].
        v0: (n,) secondary velocity.
        resolution: The resolver's answer (v_c and what limited it).
    """

    h: np.ndarray
    J: np.ndarray
    s_d: float
    sample: PathSample
    v_d: float
    b: np.ndarray
    v0: np.ndarray
    resolution: Resolution

    @property
    def error(self) -> np.ndarray:
        """(3,) position error h̃ = h_d − h [m]."""
        return self.sample.point - self.h


class KinematicController:
    """Eq. (6)–(7) + a secondary objective + a resolver: v_c from the measured q.

    Args:
        robot: The robot.
        path: The path to follow.
        speed_law: Desired speed as a function of curvature.
        secondary: The null-space velocity v0.
        resolver: Eq. (11) or its QP mirror.
        T0: Control period [s], > 0.
        gains: Error weights W_m (3,), each in (0, 1).
        limits: The bound families derived every tick and given to the resolver
            (None: no bounds).
        ahead: Nearest-point window ahead of the last s_d [m].
        behind: Nearest-point window behind the last s_d [m].
        lost: When the end effector is farther than this from the window's nearest
            point [m] (the window has lost the path: a push, a jump, a start far
            along it), the whole path is searched and its nearest point taken if it
            is nearer (progress still never goes back); ``inf`` never searches.
    """

    def __init__(
        self,
        robot: Robot,
        path: Path,
        speed_law: SpeedLaw,
        secondary: Secondary,
        resolver: Resolver,
        T0: float = DEFAULT_T0,
        gains: tuple[float, ...] | np.ndarray = DEFAULT_GAINS,
        limits: Limits | None = None,
        ahead: float = WINDOW_AHEAD,
        behind: float = WINDOW_BEHIND,
        lost: float = LOST_DISTANCE,
    ) -> None:
        check_number("T0", T0, 0.0, low_open=True, unit="s")
        for key, value in (("ahead", ahead), ("behind", behind)):
            check_number(f"window {key}", value, 0.0, unit="m")
        if not (isinstance(lost, float | int) and not isinstance(lost, bool) and lost == math.inf):
            check_number("lost", lost, 0.0, low_open=True, unit="m (or inf: never)")
        self.robot = robot
        self.path = path
        self.speed_law = speed_law
        self.secondary = secondary
        self.resolver = resolver
        self.T0 = float(T0)
        self.gains = check_gains(gains).copy()  # its own copy, read-only: the compiled
        self.gains.flags.writeable = False  # tick holds the weights as numbers
        self.limits = limits
        self.ahead = float(ahead)
        self.behind = float(behind)
        self._fill: tuple[Limits, float, TickLimits] | None = None  # limits prepared for T0
        self.lost = float(lost)
        self._global: GlobalSearch | None = None  # built on the first re-search
        resolver.bind(self)  # the resolver hooks (mmqp.resolve.base): observe only if overridden
        self._observe = None if type(resolver).observe is Resolver.observe else resolver.observe
        speed = type(resolver).task_speed
        self._task_speed = None if speed is Resolver.task_speed else resolver.task_speed
        self._tick = _compiled_tick(path, self.gains)

    def _reference(
        self, h: np.ndarray, s_prev: float
    ) -> tuple[PathSample, float, tuple[float, float, float]]:
        """The window's nearest sample, |h̃|² [m²] and the error term W(h̃)·h̃ / T0 [m/s].

        One compiled call (:func:`mmqp.path.sample.tick_sample`) when the path's
        search is :class:`~mmqp.path.Path`'s own; a subclass that redefines
        ``nearest_sample`` is called instead, the rest in NumPy.
        """
        s_prev = float(s_prev)
        if not math.isfinite(s_prev):
            raise reject("s_prev", s_prev, accepted_number(unit="m"))
        if self._tick is None:
            sample = self.path.nearest_sample(h, s_prev, ahead=self.ahead, behind=self.behind)
            error = sample.point - h
            term = error_weights(self.gains, error) * error / self.T0
            return sample, float(error @ error), tuple(term.tolist())
        kernel, table, n_seg, gains, out, path_sample = self._tick
        path = self.path
        kernel(
            table, n_seg, path.closed, path.length, h, s_prev, self.ahead, self.behind,
            gains, self.T0, out,
        )  # fmt: skip
        s, lap, px, py, pz, tx, ty, tz, cv, cv_xy, zeta, zeta_xy, d2, e2, *term = out.tolist()
        if not math.isfinite(d2):
            raise reject("h", np.asarray(h).tolist(), "a (3,) finite point x, y, z [m]")
        sample = path_sample(
            s, np.array((px, py, pz)), np.array((tx, ty, tz)), cv, cv_xy, int(zeta),
            int(zeta_xy), int(lap),
        )  # fmt: skip
        return sample, e2, tuple(term)

    def _tick_box(self, q: np.ndarray, v_prev: np.ndarray | None, m: int, n: int) -> Bounds | None:
        """Derive this tick's bounds in one pass, into the resolver's buffers where it has them."""
        limits = self.limits
        if limits is None:
            return None
        fill = self._fill
        if fill is None or fill[0] is not limits or fill[1] != self.T0:
            fill = self._fill = (limits, self.T0, limits.for_tick(self.robot, self.T0))
        out = self.resolver.bound_buffers(n, m)
        if out is None:
            out = Bounds.trusted(np.empty(n), np.empty(n))
        fill[2].fill(q, v_prev, out.lower, out.upper)
        return out

    def bounds(self, q: np.ndarray, v_prev: np.ndarray | None) -> Bounds | None:
        """Return this tick's bounds at q (nq,) after the command v_prev (n,), or None."""
        if self.limits is None:
            return None
        return self.limits.bounds(self.robot, q, v_prev, self.T0)

    def _research(
        self, h: np.ndarray, s_prev: float, s_d: float, sample: PathSample, error: np.ndarray
    ) -> tuple[float, PathSample, np.ndarray]:
        """Search the whole path (the window lost it); keep the window's point unless nearer."""
        if self._global is None:
            from .path.nearest import (
                GlobalSearch,  # numba: loaded with the path, not the registries
            )

            path = self.path
            self._global = GlobalSearch(path.points, path.s, path.length, path.closed)
        s_g, d2 = self._global.find(h, s_prev)
        if not d2 < float(error @ error) or s_g == s_d:
            return s_d, sample, error
        sample = self.path.sample(s_g)
        return s_g, sample, sample.point - h

    def step(self, q: np.ndarray, s_prev: float, v_prev: np.ndarray | None = None) -> Tick:
        """Compute one tick at configuration q (nq,).

        Args:
            q: (nq,) measured configuration.
            s_prev: Progress of the previous tick [m] (0 at the start).
            v_prev: (n,) previous command (for acceleration limits), None at rest.
        """
        h, J = self.robot.kinematics(q)
        sample, e2, (cx, cy, cz) = self._reference(h, s_prev)
        s_d = sample.s
        if e2 > self.lost * self.lost:
            error = sample.point - h
            s_d, sample, error = self._research(h, float(s_prev), s_d, sample, error)
            (cx, cy, cz) = (error_weights(self.gains, error) * error / self.T0).tolist()
        v_d = self.speed_law.at(s_d, sample.curvature)
        if self._task_speed is not None:  # a resolver that plans the timing (mpc_speed)
            v_d = self._task_speed(v_d)
        if not self.path.closed:  # approach an open end without overshoot: land on it
            v_d = min(v_d, max(self.path.length - s_d, 0.0) / self.T0)
        tx, ty, tz = sample.tangent.tolist()  # eq. (7), the operations of task_reference
        b = np.array((v_d * tx + cx, v_d * ty + cy, v_d * tz + cz))
        v0 = self.secondary(self.robot, q, J, sample)
        if self._observe is not None:
            self._observe(q, s_d, sample)
        resolution = self.resolver.solve(J, b, v0, self._tick_box(q, v_prev, *J.shape))
        return Tick(h, J, s_d, sample, v_d, b, v0, resolution)
