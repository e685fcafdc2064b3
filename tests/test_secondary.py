import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mmqp.errors import ParameterError, UnreachablePathError
from mmqp.path import PathSample
from mmqp.secondary.objectives import (
    ManipulabilityGradient,
    NoSecondary,
    PaperSecondary,
    manipulability_gradient,
    max_manipulability_posture,
)


def sample(g=0.0, g_xy=0.0, z=0, z_xy=0):
    return PathSample(
        s=0.0,
        point=np.zeros(3),
        tangent=np.array([1.0, 0, 0]),
        curvature=g,
        curvature_xy=g_xy,
        direction=z,
        direction_xy=z_xy,
        lap=0,
    )


@pytest.fixture(scope="module")
def q_dm_paper(robots):
    return max_manipulability_posture(robots["paper"].copy(), 0.6)


@pytest.mark.slow
def test_q_dm_puts_the_end_effector_at_the_height_and_is_a_local_maximum(paper, q_dm_paper):
    q = paper.configuration(0, 0, 0, q_dm_paper)
    assert paper.fk(q)[2] == pytest.approx(0.6, abs=1e-3)
    assert paper.within_limits(q)
    w = paper.arm_manipulability(paper.jacobian(q))
    rng = np.random.default_rng(0)
    worse = 0
    for _ in range(50):
        other = q_dm_paper + rng.normal(scale=0.05, size=paper.arm_dofs)
        from mmqp.build import initial_configuration  # noqa: F401  (import check only)

        qo = paper.configuration(0, 0, 0, np.clip(other, paper.arm_lower, paper.arm_upper))
        if abs(paper.fk(qo)[2] - 0.6) < 5e-3:
            worse += paper.arm_manipulability(paper.jacobian(qo)) <= w + 1e-3
        else:
            worse += 1
    assert worse == 50
    assert w > 0.01  # far from a singular arm


@pytest.mark.slow
def test_q_dm_is_reproducible(paper, q_dm_paper):
    assert np.allclose(max_manipulability_posture(paper, 0.6), q_dm_paper)


@pytest.mark.slow
def test_unreachable_height(paper):
    with pytest.raises(
        UnreachablePathError, match=r"height 5.000 m .* reachable heights are about"
    ):
        max_manipulability_posture(paper, 5.0)


@pytest.mark.slow
def test_paper_v0_on_a_straight_stretch(paper, q_dm_paper):
    sec = PaperSecondary(q_dm=q_dm_paper, u_max=0.5)
    qa = q_dm_paper + 0.1
    q = paper.configuration(0, 0, 0, qa)
    v0 = sec(paper, q, paper.jacobian(q), sample())
    assert v0[0] == pytest.approx(0.5)
    assert v0[1] == 0.0
    assert np.allclose(v0[2:], -0.1 * sec.arm_gain)


@pytest.mark.slow
def test_paper_v0_in_a_curve_follows_eq_13_corrected(paper, q_dm_paper):
    sec = PaperSecondary(q_dm=q_dm_paper, u_max=0.5, k_u=1.0, l_u=1.0, k_w=0.3, l_w=2.0)
    q = paper.configuration(0, 0, 0, q_dm_paper)
    s = sample(g=0.8, g_xy=0.6, z=-1, z_xy=1)
    v0 = sec(paper, q, paper.jacobian(q), s)
    assert v0[0] == pytest.approx(0.5 / (1 + math.tanh(0.6)))
    assert v0[1] == pytest.approx(0.3 * math.tanh(1.2))
    target = sec.targets(s)
    assert target[0] == pytest.approx(
        q_dm_paper[0] - 1 * sec.arm_k[0] * math.tanh(0.6)
    )  # leans out
    assert target[1] == pytest.approx(q_dm_paper[1] - 1 * sec.arm_k[1] * math.tanh(0.8))
    assert np.allclose(v0[2:], sec.arm_gain * (target - q_dm_paper))
    # the sign follows the direction of the curve
    mirrored = sec(paper, q, paper.jacobian(q), sample(g=0.8, g_xy=0.6, z=1, z_xy=-1))
    assert mirrored[1] == pytest.approx(-v0[1])


@pytest.mark.slow
def test_paper_v0_rejects_bad_gains(q_dm_paper):
    with pytest.raises(ParameterError, match=r"arm_gain = \[1.0\] is not accepted; accepted: 6"):
        PaperSecondary(q_dm=q_dm_paper, u_max=0.5, arm_gain=[1.0])
    with pytest.raises(ParameterError, match=r"k_w = -1.0 is not accepted"):
        PaperSecondary(q_dm=q_dm_paper, u_max=0.5, k_w=-1.0)


def test_manipulability_gradient_matches_a_directional_derivative(robot):
    rng = np.random.default_rng(9)
    qa = 0.5 * (robot.arm_lower + robot.arm_upper) + rng.uniform(-0.2, 0.2, robot.arm_dofs)
    q = robot.configuration(0.3, 0.1, 0.2, qa)
    g = manipulability_gradient(robot, q)
    d = rng.normal(size=robot.arm_dofs)
    eps = 1e-5
    w = lambda x: robot.arm_manipulability(robot.jacobian(robot.configuration(0.3, 0.1, 0.2, x)))  # noqa: E731
    fd = (w(qa + eps * d) - w(qa - eps * d)) / (2 * eps)
    assert g @ d == pytest.approx(fd, rel=1e-5, abs=1e-9)
    v0 = ManipulabilityGradient(gain=2.0)(robot, q, robot.jacobian(q), sample())
    assert np.allclose(v0[:2], 0) and np.allclose(v0[2:], 2.0 * g)


def test_no_secondary_is_zero(paper):
    q = paper.configuration(0, 0, 0, np.zeros(6))
    assert not NoSecondary()(paper, q, paper.jacobian(q), sample()).any()


@settings(max_examples=60, deadline=None)
@given(
    g=st.floats(0, 50), g_xy=st.floats(0, 50), z=st.sampled_from((-1, 0, 1)),
    z_xy=st.sampled_from((-1, 0, 1)), seed=st.integers(0, 2**32 - 1),
)  # fmt: skip
def test_paper_v0_is_the_targets_formula(robots, g, g_xy, z, z_xy, seed):
    # __call__ evaluates eq. (13) in floats; targets() is the array form of the same
    paper = robots["paper"]
    rng = np.random.default_rng(seed)
    n_arm = paper.n - 2
    sec = PaperSecondary(
        q_dm=rng.uniform(-1, 1, n_arm), u_max=0.5, arm_gain=rng.uniform(0, 2, n_arm),
        arm_k=rng.uniform(-0.5, 0.5, n_arm), arm_l=rng.uniform(0, 3, n_arm),
    )  # fmt: skip
    q = paper.configuration(0.0, 0.0, 0.0, rng.uniform(-1, 1, n_arm))
    s = sample(g=g, g_xy=g_xy, z=z, z_xy=z_xy)
    v0 = sec(paper, q, paper.jacobian(q), s)
    expected = sec.arm_gain * (sec.targets(s) - paper.arm_configuration(q))
    assert v0.shape == (paper.n,)
    assert np.allclose(v0[2:], expected, rtol=0, atol=1e-14)
