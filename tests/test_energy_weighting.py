"""The energy-weighted QP keeps the arm in range: W shares the task, v0 keeps its null part."""

from __future__ import annotations

import numpy as np

from mmqp.resolve import PseudoInverse, WeightedQP
from mmqp.resolve.base import Status
from mmqp.resolve.weights import null_space_target
from mmqp.scenario import Scenario
from mmqp.sim import simulate


def test_null_space_target_is_eq_11s_null_space_term(paper):
    rng = np.random.default_rng(5)
    q = paper.configuration(
        0.0, 0.0, 0.3, paper.arm_lower + 0.4 * (paper.arm_upper - paper.arm_lower)
    )
    _, J = paper.kinematics(q)
    v0 = rng.normal(size=paper.n)
    n = null_space_target(J, v0)
    assert np.abs(J @ n).max() < 1e-12
    assert np.abs(n - (np.eye(paper.n) - np.linalg.pinv(J) @ J) @ v0).max() < 1e-12


def test_weighted_command_is_the_null_part_plus_the_weighted_task_share(paper):
    rng = np.random.default_rng(6)
    q = paper.configuration(
        0.0, 0.0, 0.0, paper.arm_lower + 0.6 * (paper.arm_upper - paper.arm_lower)
    )
    _, J = paper.kinematics(q)
    b, v0 = rng.normal(size=3), rng.normal(size=paper.n)
    w = rng.uniform(1.0, 200.0, paper.n)
    Winv = 1.0 / w
    share = Winv * (J.T @ np.linalg.solve((J * Winv) @ J.T, b))
    expected = null_space_target(J, v0) + share
    assert np.abs(PseudoInverse(weights=w).solve(J, b, v0).v - expected).max() < 1e-10
    assert np.abs(WeightedQP(weights=w).solve(J, b, v0).v - expected).max() < 1e-8


def test_energy_weighted_qp_keeps_the_chair_without_falling_back():
    """The chair's constant-speed qp-energy cell (30 m, dynamic plant): before, its arm drifted
    to its joint ranges (RMS 8.3 mm, max 36 mm against pinv's 1.07 / 8.0)."""
    base = Scenario(path="chair", speed_law="constant", limits=("velocity", "position"),
                    fallback="slack", distance=30.0)  # fmt: skip
    run = simulate(base.replace(resolver="qp", weights="energy"))
    pinv = simulate(base.replace(resolver="pinv"))
    assert run.summary.status == "completed"
    assert not np.isin(run["status"], Status.fallback_codes()).any()
    assert run.summary.max_error < pinv.summary.max_error
    assert run.summary.rms_error < 1.2 * pinv.summary.rms_error
