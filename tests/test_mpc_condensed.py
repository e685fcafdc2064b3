"""The mpc resolver's condensed horizon QP is the sparse one, solved exactly."""

from __future__ import annotations

import numpy as np
import pytest
import qpsolvers

from mmqp.build import build
from mmqp.resolve.mpc_condensed import condense, expand, solve_condensed
from mmqp.resolve.mpc_qp import HORIZON_SETTINGS
from mmqp.scenario import Scenario
from mmqp.sim import simulate


def _last_tick(**fields):
    """A short kinematic mpc run on the flower; its resolver holds the last tick's problem."""
    scenario = Scenario(path="flower", resolver="mpc", plant="kinematic", distance=1.0,
                        mpc_horizon=1.0, mpc_steps=6, limits=("velocity", "position"),
                        **fields)  # fmt: skip
    sim = build(scenario)
    simulate(sim)
    return sim.controller.resolver


@pytest.fixture(scope="module", params=["law", "vmax"])
def mpc(request):
    return _last_tick(mpc_speed=request.param)


def test_the_solution_satisfies_every_row_of_the_sparse_problem(mpc):
    p, z = mpc._qp.matrices(), mpc.last_solution
    Az = p["A"] @ z
    assert np.all(Az >= p["l"] - 1e-9) and np.all(Az <= p["u"] + 1e-9)


def test_the_solution_is_the_sparse_problems_optimum(mpc):
    """A different solver (an interior point, Clarabel) on the sparse layout agrees."""
    p, z = mpc._qp.matrices(), mpc.last_solution
    A, lo, up = p["A"].toarray(), p["l"], p["u"]
    eq = lo == up
    finite = ~eq & (up < 1e19)
    finite_lo = ~eq & (lo > -1e19)
    G = np.vstack((A[finite], -A[finite_lo]))
    h = np.concatenate((up[finite], -lo[finite_lo]))
    ref = qpsolvers.solve_qp(p["P"].toarray(), p["q"], G, h, A[eq], lo[eq], solver="clarabel",
                             tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12)  # fmt: skip
    assert ref is not None
    n = mpc._qp.layout.N * mpc._qp.layout.n
    assert np.abs(z[:n] - ref[:n]).max() < 1e-6

    def cost(x):
        return 0.5 * x @ (p["P"] @ x) + p["q"] @ x

    assert cost(z) <= cost(ref) + 1e-9 * max(1.0, abs(cost(ref)))


def test_the_condensed_cost_is_positive_definite_and_the_solve_repeatable(mpc):
    qp = mpc._qp
    problem = condense(qp.layout, qp._dense, qp._q, qp._p_diag, qp._l, qp._u)
    assert np.linalg.eigvalsh(problem.H).min() > 0.0
    x1, s1, _ = solve_condensed(problem, HORIZON_SETTINGS)
    x2, s2, _ = solve_condensed(problem, HORIZON_SETTINGS)
    assert s1 == s2 == "ok" and np.array_equal(x1, x2)
    assert np.array_equal(expand(qp.layout, problem, x1), mpc.last_solution)


def test_the_solution_moves_continuously_with_the_data(mpc):
    """A 1e-12 change of the cost moves the answer by about that much, not by a jump."""
    qp = mpc._qp
    problem = condense(qp.layout, qp._dense, qp._q, qp._p_diag, qp._l, qp._u)
    x, _, _ = solve_condensed(problem, HORIZON_SETTINGS)
    nudged = problem._replace(f=problem.f + 1e-12 * np.linspace(-1.0, 1.0, problem.f.size))
    y, status, _ = solve_condensed(nudged, HORIZON_SETTINGS)
    assert status == "ok" and np.abs(x - y).max() < 1e-8
