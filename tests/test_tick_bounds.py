"""The one-pass, in-place bound derivation equals the three families applied one by one."""

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from mmqp.limits import Limits, default_accel_limit
from mmqp.limits.box import Bounds
from mmqp.resolve.qp import WeightedQP

seeds = st.integers(min_value=0, max_value=2**32 - 1)


def reference_bounds(robot, limits, q, v_prev, T0):
    """The families of mmqp.limits' docstring, one after the other, in NumPy."""
    n = robot.n
    lower, upper = np.full(n, -math.inf), np.full(n, math.inf)
    if limits.velocity:
        lower, upper = -robot.velocity_limit, robot.velocity_limit.copy()
    if limits.position:
        qa = robot.arm_configuration(q)
        rate_lo = np.minimum((robot.arm_lower - qa) / T0, 0.0)
        rate_hi = np.maximum((robot.arm_upper - qa) / T0, 0.0)
        lower[2:] = np.maximum(lower[2:], rate_lo)
        upper[2:] = np.minimum(upper[2:], rate_hi)
    if limits.acceleration:
        p = np.zeros(n) if v_prev is None else v_prev
        step = limits.accel_limit * T0
        acc_lo, acc_hi = np.maximum(p - step, lower), np.minimum(p + step, upper)
        held = acc_lo > acc_hi
        hold = np.clip(p, lower, upper)
        lower, upper = np.where(held, hold, acc_lo), np.where(held, hold, acc_hi)
    return lower, upper


@given(
    seed=seeds,
    flags=st.tuples(st.booleans(), st.booleans(), st.booleans()),
    period=st.sampled_from([0.002, 0.05, 0.2]),
    at_rest=st.booleans(),
)
def test_fill_equals_the_families_one_by_one(robot, seed, flags, period, at_rest):
    rng = np.random.default_rng(seed)
    velocity, position, acceleration = flags
    limits = Limits(velocity, position, acceleration, default_accel_limit(robot))
    qa = rng.uniform(robot.arm_lower - 0.3, robot.arm_upper + 0.3)  # some beyond a limit
    q = robot.configuration(*rng.uniform(-2, 2, 2), rng.uniform(-3, 3), qa)
    v_prev = None if at_rest else rng.uniform(-2, 2, robot.n) * robot.velocity_limit
    lower, upper = np.full(robot.n, np.nan), np.full(robot.n, np.nan)
    limits.for_tick(robot, period).fill(q, v_prev, lower, upper)
    ref_lo, ref_hi = reference_bounds(robot, limits, q, v_prev, period)
    assert np.array_equal(lower, ref_lo) and np.array_equal(upper, ref_hi)
    Bounds(lower, upper)  # the validating constructor accepts them
    fresh = limits.bounds(robot, q, v_prev, period)
    assert np.array_equal(fresh.lower, lower) and np.array_equal(fresh.upper, upper)


def test_bounds_filled_into_the_qp_workspace_give_the_copied_answer(robot):
    rng = np.random.default_rng(3)
    limits = Limits.for_robot(robot)
    tick = limits.for_tick(robot, 0.05)
    in_place, copied = WeightedQP(fallback="slack"), WeightedQP(fallback="slack")
    box = in_place.bound_buffers(robot.n, 3)
    assert box.lower is in_place._spaces[(robot.n, 3, False)].lb  # the workspace's own box
    for _ in range(20):
        qa = rng.uniform(robot.arm_lower, robot.arm_upper)
        q = robot.configuration(0.0, 0.0, 0.0, qa)
        v_prev = rng.uniform(-0.3, 0.3, robot.n) * robot.velocity_limit
        J = robot.jacobian(q)
        b = J @ (v_prev * 0.9)  # near the previous command: feasible under the bounds
        v0 = rng.normal(size=robot.n) * 0.1
        tick.fill(q, v_prev, box.lower, box.upper)
        a = in_place.solve(J, b, v0, box)
        c = copied.solve(J, b, v0, limits.bounds(robot, q, v_prev, 0.05))
        assert np.array_equal(a.v, c.v) and np.array_equal(a.active, c.active)
        assert a.status == c.status


def test_fill_rejects_non_finite_or_misshapen_input_in_one_line(robot):
    import pytest

    from mmqp.errors import ParameterError

    tick = Limits.for_robot(robot).for_tick(robot, 0.05)
    q = robot.configuration(0.0, 0.0, 0.0, 0.5 * (robot.arm_lower + robot.arm_upper))
    lower, upper = np.empty(robot.n), np.empty(robot.n)
    bad_q = q.copy()
    bad_q[robot.arm_q_index[-1]] = math.nan
    with pytest.raises(ParameterError, match=r"arm joint positions .* must be finite"):
        tick.fill(bad_q, None, lower, upper)
    with pytest.raises(ParameterError, match=r"v_prev = .* is not accepted; every entry"):
        tick.fill(q, np.full(robot.n, math.inf), lower, upper)
    with pytest.raises(ParameterError, match=r"v_prev has shape \(3,\)"):
        tick.fill(q, np.zeros(3), lower, upper)
    with pytest.raises(ParameterError, match=r"q has shape \(2,\)"):
        tick.fill(np.zeros(2), None, lower, upper)
