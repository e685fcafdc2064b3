import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mmqp.errors import ParameterError
from mmqp.resolve import Bounds, PseudoInverse

seeds = st.integers(min_value=0, max_value=2**32 - 1)


def state(robot, seed):
    rng = np.random.default_rng(seed)
    qa = rng.uniform(robot.arm_lower, robot.arm_upper)
    q = robot.configuration(*rng.uniform(-2, 2, 2), rng.uniform(-3, 3), qa)
    J = robot.jacobian(q)
    return rng, J


@given(seed=seeds)
def test_null_space_projector_annihilates(robot, seed):
    _, J = state(robot, seed)
    Jp = J.T @ np.linalg.inv(J @ J.T)
    N = np.eye(robot.n) - Jp @ J
    assert np.abs(J @ N).max() < 1e-10
    assert np.abs(N @ N - N).max() < 1e-10  # a projector


@given(seed=seeds)
def test_end_effector_velocity_does_not_depend_on_v0(robot, seed):
    rng, J = state(robot, seed)
    b = rng.normal(size=3)
    law = PseudoInverse()
    base = law.solve(J, b, np.zeros(robot.n)).v
    for _ in range(3):
        v0 = rng.normal(scale=2.0, size=robot.n)
        v = law.solve(J, b, v0).v
        assert np.abs(J @ v - b).max() < 1e-10
        assert np.abs(J @ v - J @ base).max() < 1e-10


@given(seed=seeds)
def test_law_equals_eq_11_printed_form(robot, seed):
    rng, J = state(robot, seed)
    b, v0 = rng.normal(size=3), rng.normal(size=robot.n)
    Jp = np.linalg.pinv(J)
    eq11 = Jp @ b + (np.eye(robot.n) - Jp @ J) @ v0
    assert np.abs(PseudoInverse().solve(J, b, v0).v - eq11).max() < 1e-10


@given(seed=seeds)
def test_weighted_law_minimises_the_weighted_distance_to_v0(robot, seed):
    rng, J = state(robot, seed)
    b, v0 = rng.normal(size=3), rng.normal(size=robot.n)
    w = rng.uniform(0.5, 5.0, robot.n)
    v = PseudoInverse(weights=w).solve(J, b, v0).v
    assert np.abs(J @ v - b).max() < 1e-10
    # any other solution v + N z of J v = b costs more
    N = np.eye(robot.n) - np.linalg.pinv(J) @ J
    cost = lambda x: 0.5 * np.sum(w * (x - v0) ** 2)  # noqa: E731
    for _ in range(5):
        other = v + N @ rng.normal(scale=0.1, size=robot.n)
        assert cost(other) >= cost(v) - 1e-12
    # the KKT condition: W (v − v0) lies in the row space of J
    lam = np.linalg.lstsq(J.T, w * (v - v0), rcond=None)[0]
    assert np.abs(J.T @ lam - w * (v - v0)).max() < 1e-9


def test_identity_weights_are_eq_11(paper):
    rng, J = state(paper, 1)
    b, v0 = rng.normal(size=3), rng.normal(size=paper.n)
    a = PseudoInverse().solve(J, b, v0).v
    c = PseudoInverse(weights=np.ones(paper.n)).solve(J, b, v0).v
    assert np.abs(a - c).max() < 1e-13


def test_damping_is_off_away_from_singularities_and_bounded_near_them():
    rng = np.random.default_rng(0)
    J = rng.normal(size=(3, 8))
    b, v0 = rng.normal(size=3), np.zeros(8)
    exact = PseudoInverse().solve(J, b, v0).v
    damped = PseudoInverse(damping=0.1, singular_threshold=1e-3).solve(J, b, v0).v
    assert np.abs(exact - damped).max() < 1e-14
    # a nearly singular J: rows 0 and 1 almost parallel
    Js = J.copy()
    Js[1] = Js[0] + 1e-7 * rng.normal(size=8)
    big = np.linalg.norm(PseudoInverse().solve(Js, b, v0).v)
    small = np.linalg.norm(PseudoInverse(damping=0.1).solve(Js, b, v0).v)
    assert big > 1e5 and small < 1e3


def test_saturation_scales_the_whole_command_and_keeps_its_direction():
    rng = np.random.default_rng(2)
    J = rng.normal(size=(3, 8))
    b = 10 * rng.normal(size=3)
    law = PseudoInverse()
    raw = law.project(J, b, np.zeros(8))
    limit = np.full(8, 0.5 * np.abs(raw).max())
    out = law.solve(J, b, np.zeros(8), Bounds.symmetric(limit))
    assert out.status == "saturated"
    assert np.abs(out.v).max() == pytest.approx(limit[0])
    ratio = out.v / raw
    assert np.allclose(ratio, ratio[0])  # one factor for every component
    assert np.allclose(np.cross(J @ out.v, b), 0, atol=1e-9)  # same task direction
    assert out.active.any()


def test_no_saturation_inside_the_limits():
    rng = np.random.default_rng(4)
    J = rng.normal(size=(3, 8))
    b = 0.01 * rng.normal(size=3)
    out = PseudoInverse().solve(J, b, np.zeros(8), Bounds.symmetric(np.full(8, 10.0)))
    assert out.status == "ok" and not out.active.any()
    unsat = PseudoInverse(saturate=False).solve(
        J, 100 * b, np.zeros(8), Bounds.symmetric(np.ones(8))
    )
    assert unsat.status == "ok"


def test_bounds_that_exclude_zero_are_clipped_after_scaling():
    J = np.eye(3, 4)
    b = np.array([2.0, 0.0, 0.0])
    bounds = Bounds(np.array([-1.0, 0.1, -1, -1]), np.array([1.0, 1.0, 1, 1]))
    out = PseudoInverse().solve(J, b, np.zeros(4), bounds)
    assert out.status == "clipped"
    assert bounds.violation(out.v) == 0.0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"weights": np.array([1.0, -1.0])},
            r"weights = \[1.0, -1.0\] is not accepted; accepted: a \(n,\) array",
        ),
        ({"damping": -0.1}, r"damping = -0.1 is not accepted"),
        (
            {"damping": 0.1, "singular_threshold": 0.0},
            r"singular_threshold = 0.0 is not accepted; accepted: a number > 0",
        ),
    ],
)
def test_bad_parameters(kwargs, message):
    with pytest.raises(ParameterError, match=message):
        PseudoInverse(**kwargs)


def test_bad_bounds():
    with pytest.raises(ParameterError, match=r"bound 1 is empty or NaN: lower = 2.0 > upper = 1.0"):
        Bounds(np.array([0.0, 2.0]), np.array([1.0, 1.0]))
