"""Pink (``pin-pink``) as the external baseline: its ``solve_ik`` against mmqp's QP tick.

On the same robot (a copy of its Pinocchio model with the planar base), the
same states and the same backend with the same settings, in the same process:

* ``pink_tick``: ``Configuration.update(q)`` (forward kinematics and frame
  Jacobians) + ``FrameTask.set_target`` (the end effector moved by b·T0, a
  position-only task) + ``pink.solve_ik`` with the model's own configuration
  and velocity limits; ``pink_solve`` is the ``solve_ik`` call alone.
* ``mmqp_tick``: ``Robot.kinematics`` + the bounds (velocity, position,
  acceleration) derived in place into the QP workspace + ``WeightedQP(backend=...).solve``;
  ``mmqp_solve`` the solve
  alone.

Pink always goes through ``qpsolvers.solve_problem``; mmqp runs daqp through
its native API, so daqp is also timed with mmqp through qpsolvers (the row
``daqp (qpsolvers)``), which separates the API's share of the ratio from the
machinery's. The problems are not identical: Pink moves the planar joint's
three velocities (the base may slide sideways) and adds a small damping; mmqp
keeps the unicycle constraint and the null-space term v0. Both are one
velocity-level QP per tick of about the same size. The calls are interleaved in
a seeded random order with the garbage collector paused.
"""

from __future__ import annotations

import gc
import logging
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import pinocchio as pin

from mmqp.limits.families import Limits
from mmqp.resolve.qp import BACKEND_SETTINGS, WeightedQP
from mmqp.resolve.qp import NATIVE_BACKENDS as QP_NATIVE  # backends with a native path

from .common import interleaved, timing_stats
from .states import BenchStates

if TYPE_CHECKING:
    from mmqp.robot.robot import Robot

__all__ = ["PinkTick", "measure_pink", "pink_available"]

#: The issue's target: Pink's tick over mmqp's, with the default backend.
TARGET_SPEEDUP = 5.0


def pink_available() -> bool:
    """Return whether ``pin-pink`` can be imported."""
    try:
        import pink  # noqa: F401
    except ImportError:
        return False
    return True


class PinkTick:
    """Pink's differential IK on a copy of the robot's model (the user's is not mutated).

    Args:
        robot: The mmqp robot.
        T0: Control period [s].
        backend: qpsolvers backend name.
    """

    def __init__(self, robot, T0: float, backend: str) -> None:
        import pink
        from pink.tasks import FrameTask

        self._solve_ik = pink.solve_ik
        self.model = pin.Model(robot.model)
        self.data = self.model.createData()
        self.frame = robot.spec.ee_frame
        self.T0 = T0
        self.backend = backend
        self.settings = dict(BACKEND_SETTINGS.get(backend, {}))
        self.task = FrameTask(self.frame, position_cost=1.0, orientation_cost=0.0)
        self.configuration = pink.Configuration(self.model, self.data, pin.neutral(self.model))

    def update(self, q: np.ndarray, b: np.ndarray) -> None:
        """Take q (nq,) and the task velocity b (3,) [m/s] of a tick."""
        self.configuration.update(q)
        target = self.configuration.get_transform_frame_to_world(self.frame).copy()
        target.translation = target.translation + b * self.T0
        self.task.set_target(target)

    def solve(self) -> np.ndarray:
        """Return Pink's velocity (nv,) for the last update."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return self._solve_ik(
                self.configuration, [self.task], self.T0, solver=self.backend,
                safety_break=False, **self.settings,
            )  # fmt: skip


class _Problems(NamedTuple):
    """The states both tick methods are timed on: q (K, nq), b (K, 3) [m/s], v0, v_prev (K, n)."""

    robot: Robot
    T0: float
    limits: Limits
    qs: np.ndarray
    bs: list[np.ndarray]
    v0s: np.ndarray
    vps: np.ndarray


@dataclass(frozen=True)
class _Record:
    """What the timed methods collect: split times [s], Pink's failures, mmqp's APIs."""

    times: dict[str, list[float]] = field(default_factory=dict)
    failures: dict[str, int] = field(default_factory=dict)
    apis: dict[str, str] = field(default_factory=dict)  # label → the API mmqp solves through


def _problems(states: BenchStates, count: int) -> _Problems:
    """Pick ``count`` evenly spaced states and their task velocities b = J v_c."""
    robot = states.sim.robot
    idx = np.linspace(0, states.count - 1, min(count, states.count)).astype(int)
    qs, vcs = states.q[idx], states.v_c[idx]
    bs = [robot.jacobian(q) @ v for q, v in zip(qs, vcs, strict=True)]
    limits = Limits.for_robot(robot)
    return _Problems(robot, states.T0, limits, qs, bs, states.v0[idx], states.v_prev[idx])


def _pink_method(problems: _Problems, backend: str, record: _Record) -> Callable[[int], None]:
    """Return Pink's timed tick on state k (a failed solve is counted, not timed)."""
    from pink.exceptions import NoSolutionFound as PinkNoSolution

    pt = PinkTick(problems.robot.copy(), problems.T0, backend)
    tick = record.times.setdefault(f"pink_tick/{backend}", [])
    solve = record.times.setdefault(f"pink_solve/{backend}", [])
    record.failures[backend] = 0
    qs, bs, failures, clock = problems.qs, problems.bs, record.failures, time.perf_counter

    def call(k: int) -> None:
        t0 = clock()
        pt.update(qs[k], bs[k])
        t1 = clock()
        try:
            pt.solve()
        except PinkNoSolution:  # its backend found no solution: not timed, counted
            failures[backend] += 1
            return
        t2 = clock()
        tick.append(t2 - t0)
        solve.append(t2 - t1)

    return call


def _mmqp_method(
    problems: _Problems, label: str, backend: str, native: bool | None, record: _Record
) -> Callable[[int], None]:
    """Return mmqp's timed QP tick on state k: kinematics + bounds + WeightedQP.solve."""
    qp = WeightedQP(backend=backend, native=native, fallback="slack")
    record.apis[label] = "native" if qp.native else "qpsolvers"
    tick = record.times.setdefault(f"mmqp_tick/{label}", [])
    solve = record.times.setdefault(f"mmqp_solve/{label}", [])
    robot, limits, T0 = problems.robot, problems.limits, problems.T0
    qs, bs, v0s, vps, clock = (
        problems.qs,
        problems.bs,
        problems.v0s,
        problems.vps,
        time.perf_counter,
    )

    fill = limits.for_tick(robot, T0).fill
    box = qp.bound_buffers(robot.n, len(bs[0]))

    def call(k: int) -> None:
        t0 = clock()
        _h, J = robot.kinematics(qs[k])
        fill(qs[k], vps[k], box.lower, box.upper)  # in place, as the controller does
        t1 = clock()
        qp.solve(J, bs[k], v0s[k], box)
        t2 = clock()
        tick.append(t2 - t0)
        solve.append(t2 - t1)

    return call


def _run_quietly(methods: dict[str, Callable[[int], None]], count: int) -> None:
    """Run the interleaved methods with the garbage collector paused and warnings muted.

    Pink logs a warning on the root logger for every state a hair outside a joint
    limit (the runs' position bounds hold to ~1e-4): they are kept out of the table.
    """
    previous = logging.root.manager.disable
    logging.disable(logging.WARNING)
    gc.collect()
    gc.disable()
    try:
        interleaved(methods, count)  # the methods keep their own split times
    finally:
        gc.enable()
        logging.disable(previous)


def _row(label: str, backend: str, record: _Record) -> dict:
    """Return the table row of one variant: the four timings, the two ratios, the failures."""
    times = record.times
    row = {
        "backend": backend,
        "mmqp_api": record.apis[label],
        "pink_tick": timing_stats(times[f"pink_tick/{backend}"]),
        "pink_solve": timing_stats(times[f"pink_solve/{backend}"]),
        "mmqp_tick": timing_stats(times[f"mmqp_tick/{label}"]),
        "mmqp_solve": timing_stats(times[f"mmqp_solve/{label}"]),
    }
    row["tick_ratio"] = row["pink_tick"]["median_us"] / row["mmqp_tick"]["median_us"]
    row["solve_ratio"] = row["pink_solve"]["median_us"] / row["mmqp_solve"]["median_us"]
    row["pink_failures"] = record.failures[backend]
    return row


def measure_pink(states: BenchStates, backends: tuple[str, ...], count: int) -> dict:
    """Time Pink's tick and mmqp's QP tick per backend on ``count`` states.

    Pink calls that raise ``NoSolutionFound`` are counted in ``pink_failures`` and
    left out of its times.

    Returns:
        label → ``backend``, ``mmqp_api`` (``native`` or ``qpsolvers``),
        ``pink_tick``, ``pink_solve``, ``mmqp_tick``, ``mmqp_solve``
        (:func:`~mmqp.benchmarks.common.timing_stats` [µs] each), ``tick_ratio`` and
        ``solve_ratio`` (Pink over mmqp, medians) and ``pink_failures``. The label
        is the backend's name, or ``"<name> (qpsolvers)"`` for mmqp through
        qpsolvers where WeightedQP has a native path (daqp).
    """
    problems = _problems(states, count)
    record = _Record()
    # mmqp's variants: each backend as WeightedQP runs it (daqp natively), and a
    # backend with a native path also through qpsolvers, as Pink runs every backend
    variants = [(b, b, None) for b in backends] + [
        (f"{b} (qpsolvers)", b, False) for b in backends if b in QP_NATIVE
    ]
    methods: dict[str, Callable[[int], None]] = {}
    for backend in backends:
        methods[f"pink/{backend}"] = _pink_method(problems, backend, record)
    for label, backend, native in variants:
        methods[f"mmqp/{label}"] = _mmqp_method(problems, label, backend, native, record)
    _run_quietly(methods, len(problems.qs))
    return {label: _row(label, backend, record) for label, backend, _native in variants}
