"""A Run: everything one simulation logged, and its summary.

Arrays: one row per control tick k (K ticks), the columns of
:data:`mmqp.results.columns.COLUMNS` (``mmqp.results.columns.markdown_table()`` lists them
with shapes, units and meaning).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ..resolve.base import Status
from .ticklog import iter_chunks

__all__ = ["Run", "RunSummary", "summarize"]

#: Slack above which a tick counts as using it [m/s]; below it, σ is the solver's
#: round-off, and counts neither as a slack tick nor towards ``max_slack``.
SLACK_TICK_TOLERANCE = 1e-4

#: Relative round-off of a limit: an excess of at most this × max(|limit|, 1) over a
#: position or velocity limit [rad, m or their rates] is round-off of the saturation,
#: and counts neither as a violation nor towards the worst violation.
LIMIT_ROUNDOFF = 1e-9

#: Status codes of ticks where the QP fell back (slack retry or pseudo-inverse).
FALLBACK_CODES = Status.fallback_codes()


@dataclass(frozen=True)
class RunSummary:
    """The figures of a Run (SI units).

    Attributes:
        status: ``completed``, ``end-of-path``, ``interrupted`` or ``stalled``.
        ticks: Number of control ticks.
        duration: Simulated time [s].
        distance: Progress along the path [m].
        laps: Loops of a closed path completed (distance / loop length); None
            for an open path.
        rms_error: RMS distance of the end effector from its nearest path point [m].
        max_error: Largest such distance [m].
        rms_error_after_first_lap: The same after the first loop of a closed
            path [m] (None on an open path or before a loop is done).
        platform_distance: ∫|u| dt [m].
        platform_rotation: ∫|ω| dt [rad].
        arm_joint_travel: Σ_i ∫|q̇_i| dt over the arm joints [rad].
        min_manipulability: Smallest w over the run.
        min_arm_manipulability: Smallest w_arm over the run.
        saturated_ticks: Ticks in which a bound limited the command.
        limit_violations: Ticks in which an arm joint was beyond its position limit by
            more than round-off (LIMIT_ROUNDOFF × max(|limit|, 1)).
        worst_limit_violation: Largest such excursion [rad or m] (0 with no violation).
        velocity_violations: Ticks in which |v_i| exceeded its velocity limit by more
            than round-off (LIMIT_ROUNDOFF × max(limit, 1)).
        worst_velocity_violation: Largest such excess (0 with no violation).
        solve_time_median: Median resolver time [s].
        solve_time_p99: 99th percentile of the resolver time [s].
        slack_ticks: Ticks whose task slack ‖σ‖∞ exceeded SLACK_TICK_TOLERANCE.
        max_slack: Largest ‖σ‖∞ of those ticks [m/s] (0 with no slack tick).
        fallback_ticks: Ticks in which the QP fell back (slack retry or pinv).
        velocity_rms_error: RMS of |v_c(k) − v(k+1)|, the command against the
            velocity the robot reached by the next tick (0 for a kinematic run).
        path_noise: Noise level per coordinate of a smoothed (measured) path's
            points [m], estimated or given (:mod:`mmqp.path.smoothing`); None when
            the path was not smoothed.
        path_smoothing_rms: RMS deviation of the smoothed path from its input
            points [m]; None when it was not smoothed.
        energy: The energy meter's summary (``mmqp.energy.EnergySummary.to_dict()``:
            energy [J], energy_regen_bound [J], charge [A·s], mean_current [A],
            mean_power [W], peak_power [W], energy_per_metre [J/m], breakdowns by
            actuator and by term), or None for a kinematic run.
    """

    status: str
    ticks: int
    duration: float
    distance: float
    laps: float | None
    rms_error: float
    max_error: float
    rms_error_after_first_lap: float | None
    platform_distance: float
    platform_rotation: float
    arm_joint_travel: float
    min_manipulability: float
    min_arm_manipulability: float
    saturated_ticks: int
    limit_violations: int
    worst_limit_violation: float
    velocity_violations: int
    worst_velocity_violation: float
    solve_time_median: float
    solve_time_p99: float
    slack_ticks: int = 0
    max_slack: float = 0.0
    fallback_ticks: int = 0
    velocity_rms_error: float = 0.0
    path_noise: float | None = None
    path_smoothing_rms: float | None = None
    energy: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        """Return the summary as a JSON-ready dict."""
        return asdict(self)


@dataclass(frozen=True)
class Run:
    """One simulation: its scenario, per-tick arrays, summary and metadata.

    Attributes:
        scenario: The scenario as a dict (``Scenario.to_dict()``).
        arrays: Per-tick arrays keyed as in the module docstring (read-only): a dict,
            or for a long run a :class:`mmqp.results.ticklog.SpilledArrays` that reads each
            array from disk when asked for it.
        summary: The run's figures.
        meta: Robot joint names, path length, package versions, T0.
    """

    scenario: dict[str, Any]
    arrays: Mapping[str, np.ndarray]
    summary: RunSummary
    meta: dict[str, Any]

    def __getitem__(self, key: str) -> np.ndarray:
        """Return the per-tick array ``key``."""
        return self.arrays[key]

    @property
    def ticks(self) -> int:
        """Number of control ticks logged."""
        return int(self.arrays["t"].shape[0])


def summarize(
    arrays: Mapping[str, np.ndarray],
    *,
    status: str,
    T0: float,
    path_length: float,
    closed: bool,
    arm_lower: np.ndarray,
    arm_upper: np.ndarray,
    velocity_limit: np.ndarray,
    arm_index: np.ndarray,
    s_start: float = 0.0,
    energy: dict[str, Any] | None = None,
) -> RunSummary:
    """Compute a :class:`RunSummary` from a Run's arrays, one chunk of ticks at a time.

    The arrays are walked in blocks of :data:`mmqp.results.ticklog.CHUNK_TICKS` ticks
    (:func:`mmqp.results.ticklog.iter_chunks`), so a long, spilled run is summarised without
    being loaded whole; a run of one block gives exactly the whole-array figures.

    Args:
        arrays: The per-tick arrays (see the module docstring).
        status: How the run ended.
        T0: Control period [s].
        path_length: Length of the path (one loop if closed) [m].
        closed: Whether the path is closed.
        arm_lower: (n_arm,) arm position limits [rad or m].
        arm_upper: (n_arm,) arm position limits [rad or m].
        velocity_limit: (n,) velocity limits.
        arm_index: (n_arm,) indices of the arm joints in q.
        s_start: Arc length where the run started [m].
        energy: The energy meter's summary as a dict, or None.
    """
    totals = _Totals(path_length if closed else None)
    limits = (arm_lower, arm_upper, velocity_limit, arm_index)
    for block in iter_chunks(arrays, SUMMARY_ARRAYS):
        totals.add(block, limits, s_start)
    K = totals.ticks
    solve = np.concatenate(totals.solve) if totals.solve else np.zeros(0)
    distance = float(totals.last_s - s_start) if K else 0.0
    return RunSummary(
        status=status,
        ticks=K,
        duration=float(K * T0),
        distance=distance,
        laps=distance / path_length if closed else None,
        rms_error=totals.err.rms(),
        max_error=totals.err.largest,
        rms_error_after_first_lap=totals.after.rms() if totals.after.count else None,
        platform_distance=float(totals.travel[0]) * T0,
        platform_rotation=float(totals.travel[1]) * T0,
        arm_joint_travel=float(totals.travel[2]) * T0,
        min_manipulability=totals.w_min if K else 0.0,
        min_arm_manipulability=totals.w_arm_min if K else 0.0,
        saturated_ticks=totals.counts[0],
        limit_violations=totals.counts[1],
        worst_limit_violation=totals.worst[0],
        velocity_violations=totals.counts[2],
        worst_velocity_violation=totals.worst[1],
        solve_time_median=float(np.median(solve)) if K else 0.0,
        solve_time_p99=float(np.percentile(solve, 99)) if K else 0.0,
        slack_ticks=totals.counts[3],
        max_slack=totals.slack.largest,
        fallback_ticks=totals.counts[4],
        velocity_rms_error=totals.tracking.rms(),
        energy=energy,
    )


#: The arrays :func:`summarize` reads.
SUMMARY_ARRAYS = ("t", "h", "h_d", "s_d", "v", "v_c", "q", "w", "w_arm", "active",
                  "solve_time", "slack", "status")  # fmt: skip


class _SquareSum:
    """Running sum of squares, count and largest value of a non-negative series."""

    def __init__(self) -> None:
        self.total = 0.0
        self.count = 0
        self.largest = 0.0

    def add(self, x: np.ndarray) -> None:
        if x.size:
            self.total += float(np.sum(x**2))
            self.count += int(x.size)
            self.largest = max(self.largest, float(x.max()))

    def rms(self) -> float:
        return math.sqrt(self.total / self.count) if self.count else 0.0


class _Totals:
    """The running figures of :func:`summarize` over blocks of ticks."""

    def __init__(self, lap: float | None) -> None:
        self.lap = lap  # progress after which a closed path's first loop is done [m]
        self.ticks = 0
        self.last_s = 0.0
        self.err, self.after, self.tracking, self.slack = (_SquareSum() for _ in range(4))
        self.travel = [0.0, 0.0, 0.0]
        self.w_min = self.w_arm_min = math.inf
        self.counts = [0, 0, 0, 0, 0]  # saturated, limit, velocity, slack, fallback ticks
        self.worst = [0.0, 0.0]  # position-limit and velocity-limit excess
        self.solve: list[np.ndarray] = []
        self._v_c_last: np.ndarray | None = None

    def add(self, b: dict[str, np.ndarray], limits: tuple[np.ndarray, ...], s0: float) -> None:
        lower, upper, velocity_limit, arm_index = limits
        err = np.linalg.norm(b["h_d"] - b["h"], axis=1)
        self.ticks += int(err.shape[0])
        self.last_s = float(b["s_d"][-1])
        self.err.add(err)
        if self.lap is not None:
            self.after.add(err[b["s_d"] - s0 >= self.lap])
        v = b["v"]
        self.travel[0] += float(np.sum(np.abs(v[:, 0])))
        self.travel[1] += float(np.sum(np.abs(v[:, 1])))
        self.travel[2] += float(np.sum(np.abs(v[:, 2:])))
        self.w_min = min(self.w_min, float(b["w"].min()))
        self.w_arm_min = min(self.w_arm_min, float(b["w_arm"].min()))
        qa = b["q"][:, arm_index]
        # Counters and extremes share one threshold each: an excess within round-off
        # (LIMIT_ROUNDOFF, SLACK_TICK_TOLERANCE) is 0 for both.
        beyond = np.maximum(np.maximum(lower - qa, 0.0), np.maximum(qa - upper, 0.0))
        position_tol = LIMIT_ROUNDOFF * np.maximum(np.maximum(np.abs(lower), np.abs(upper)), 1.0)
        beyond = np.where(beyond > position_tol, beyond, 0.0)
        excess = np.maximum(np.abs(v) - velocity_limit, 0.0)
        excess = np.where(excess > LIMIT_ROUNDOFF * np.maximum(velocity_limit, 1.0), excess, 0.0)
        slack_norm = np.abs(b["slack"]).max(axis=1)
        slack_norm = np.where(slack_norm > SLACK_TICK_TOLERANCE, slack_norm, 0.0)
        self.slack.add(slack_norm)
        self.counts[0] += int(np.count_nonzero(b["active"].any(axis=1)))
        self.counts[1] += int(np.count_nonzero((beyond > 0).any(axis=1)))
        self.counts[2] += int(np.count_nonzero((excess > 0).any(axis=1)))
        self.counts[3] += int(np.count_nonzero(slack_norm > 0))
        self.counts[4] += int(np.count_nonzero(np.isin(b["status"], FALLBACK_CODES)))
        if beyond.size:
            self.worst[0] = max(self.worst[0], float(beyond.max()))
        if excess.size:
            self.worst[1] = max(self.worst[1], float(excess.max()))
        self.solve.append(b["solve_time"])
        v_c = b["v_c"]
        if self._v_c_last is not None:  # the pair across the block boundary
            self.tracking.add(np.linalg.norm(self._v_c_last - v[:1], axis=1))
        self.tracking.add(np.linalg.norm(v_c[:-1] - v[1:], axis=1))
        self._v_c_last = np.array(v_c[-1:])
