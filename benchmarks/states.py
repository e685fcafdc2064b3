"""The states every benchmark times: the ticks of a real run, subdivided.

A benchmark that times random configurations only would miss what a run does
(postures near the manipulability optimum, bounds that bind on the turns), so
the states come from a run of the paper's experiment 1 (the embedded defaults:
ellipse, ROC law, v_max 0.5 m/s) on the dynamic plant, resolved by the QP
mirror with all three bound families (velocity, position, acceleration). Between
two logged ticks the configuration is interpolated with ``pin.interpolate``
(v_c, the previous command, v0 and s_d linearly) until there are at least the
number of states asked for.

Why the QP run: its commands meet its own bounds, and the bounds are linear in
(q, v_prev, v) jointly, so every interpolated state's task b = J v_c is
feasible under the limits there too. A pseudo-inverse run's commands break the
acceleration bounds now and then, and the QP of such a state has no solution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from mmqp.build import Simulation, build
from mmqp.path.path import PathSample
from mmqp.results.run import Run
from mmqp.scenario import LIMIT_FAMILIES, Scenario
from mmqp.sim import simulate

__all__ = ["BenchStates", "bench_scenario", "real_run_states", "require_completed"]

#: Distance of the run the states come from [m] (``quick``: :data:`QUICK_DISTANCE`).
DISTANCE = 100.0
QUICK_DISTANCE = 5.0


def bench_scenario(robot: str, distance: float) -> Scenario:
    """Return the scenario the states of ``robot`` come from (module docstring)."""
    return Scenario(
        robot=robot, distance=distance, resolver="qp", limits=LIMIT_FAMILIES, fallback="slack"
    )


def require_completed(run: Run, what: str) -> Run:
    """Return ``run`` if it completed; re-raise a Ctrl-C it absorbed; else raise.

    ``simulate`` turns Ctrl-C into a Run with status ``interrupted`` (so that a user
    keeps what was computed); a benchmark must stop instead, and must not time a
    run that stopped early.

    Raises:
        KeyboardInterrupt: The run was interrupted.
        RuntimeError: The run ended otherwise than ``completed`` (stalled, end of path).
    """
    status = run.summary.status
    if status == "interrupted":
        raise KeyboardInterrupt
    if status != "completed":
        raise RuntimeError(
            f"{what} ended {status!r} after {run.summary.distance:.2f} m; a benchmark needs "
            "a completed run"
        )
    return run


@dataclass(frozen=True)
class BenchStates:
    """Tick states of one robot, from a real run.

    Attributes:
        sim: The built simulation of :attr:`scenario` (its robot, path, controller
            and plant; the run below came from it).
        run: The run itself.
        q: (N, nq) configurations.
        v_c: (N, n) the run's command at each state (interpolated).
        v_prev: (N, n) the command one tick before (for the acceleration bounds).
        v0: (N, n) the secondary velocity the run used.
        s_prev: (N,) progress of the previous tick [m] (where the nearest-point
            search of the controller starts).
        samples: The path sample at each state's progress.
        subdivision: States per logged tick.
    """

    sim: Simulation
    run: Run
    q: np.ndarray
    v_c: np.ndarray
    v_prev: np.ndarray
    v0: np.ndarray
    s_prev: np.ndarray
    samples: tuple[PathSample, ...]
    subdivision: int

    @property
    def count(self) -> int:
        """Number of states N."""
        return int(self.q.shape[0])

    @property
    def T0(self) -> float:
        """Control period of the run [s]."""
        return float(self.sim.scenario.T0)


def real_run_states(robot: str, target: int, distance: float = DISTANCE) -> BenchStates:
    """Run the default scenario on ``robot`` and subdivide its ticks into ≥ ``target`` states.

    Args:
        robot: ``paper`` or ``tiago``.
        target: Least number of states (≥ 1).
        distance: Length of the run [m].

    Raises:
        KeyboardInterrupt: Ctrl-C during the run.
        RuntimeError: The run did not complete, or logged fewer than two ticks.
    """
    sim = build(bench_scenario(robot, distance))
    run = require_completed(simulate(sim), f"the {robot} run the states come from")
    model = sim.robot.model
    q_run, vc_run, v0_run, s_run = run["q"], run["v_c"], run["v0"], run["s_d"]
    K = q_run.shape[0]
    if K < 2:
        raise RuntimeError(f"the {robot} run logged {K} tick(s); a benchmark needs two or more")
    r = max(1, math.ceil(target / (K - 1)))
    qs, vcs, vps, v0s, sps = [], [], [], [], []
    for k in range(K - 1):
        vc_before = vc_run[k - 1] if k else np.zeros_like(vc_run[0])  # tick 0: from rest
        s_before = s_run[k - 1] if k else 0.0
        for j in range(r):
            a = j / r
            qs.append(pin.interpolate(model, q_run[k], q_run[k + 1], a))
            vcs.append((1 - a) * vc_run[k] + a * vc_run[k + 1])
            vps.append((1 - a) * vc_before + a * vc_run[k])
            v0s.append((1 - a) * v0_run[k] + a * v0_run[k + 1])
            sps.append((1 - a) * s_before + a * s_run[k])
    s_d = np.repeat(s_run[:-1], r) + np.tile(np.arange(r) / r, K - 1) * np.repeat(np.diff(s_run), r)
    samples = tuple(sim.path.sample(float(s)) for s in s_d)
    return BenchStates(
        sim=sim,
        run=run,
        q=np.array(qs),
        v_c=np.array(vcs),
        v_prev=np.array(vps),
        v0=np.array(v0s),
        s_prev=np.array(sps),
        samples=samples,
        subdivision=r,
    )
