"""Tests of mmqp.path: curvature against analytic curves, arc length, sample, nearest, errors."""

from __future__ import annotations

import importlib
import logging
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

import mmqp.path.path as path_module
from mmqp.errors import ParameterError, PathError
from mmqp.path import Path, PathSample
from mmqp.path.presets import preset

CURVATURE_RTOL = 0.01  # the brief: within 1 % with 1000 points per loop
POINTS_PER_LOOP = 1000
WARP_DEPTH = 0.3  # t = 2π(u + 0.3 sin(2πu)/(2π)): spacing varies by a factor 1.86
HYPOTHESIS = settings(derandomize=True, max_examples=60, deadline=None)


def loop_parameter(n: int, *, warped: bool) -> np.ndarray:
    """(n,) angles over one loop, uniform or smoothly warped (monotone)."""
    u = np.linspace(0.0, 1.0, n, endpoint=False)
    if warped:
        u = u + WARP_DEPTH * np.sin(2.0 * np.pi * u) / (2.0 * np.pi)
    return 2.0 * np.pi * u


def circle_points(radius: float, t: np.ndarray, *, clockwise: bool = False) -> np.ndarray:
    sign = -1.0 if clockwise else 1.0
    return np.column_stack(
        (radius * np.cos(t) + 1.0, sign * radius * np.sin(t) - 2.0, np.full_like(t, 0.6))
    )


def rel_err(numeric: np.ndarray, exact: np.ndarray) -> float:
    return float(np.max(np.abs(numeric - exact) / np.abs(exact)))


# ----------------------------------------------------------------- curvature


@pytest.mark.parametrize("radius", [0.5, 2.0, 10.0])
@pytest.mark.parametrize("warped", [False, True])
def test_circle_curvature_matches_analytic(radius: float, warped: bool) -> None:
    t = loop_parameter(POINTS_PER_LOOP, warped=warped)
    path = Path.from_points(circle_points(radius, t))
    assert path.closed
    assert rel_err(path.curvature, np.full_like(t, 1.0 / radius)) < CURVATURE_RTOL
    assert rel_err(path.curvature_xy, np.full_like(t, 1.0 / radius)) < CURVATURE_RTOL
    np.testing.assert_array_equal(path.direction, 1)  # counter-clockwise seen from +z
    np.testing.assert_array_equal(path.direction_xy, 1)
    np.testing.assert_allclose(np.linalg.norm(path.tangent, axis=1), 1.0, rtol=1e-12)


@pytest.mark.parametrize("radius", [0.5, 2.0, 10.0])
def test_clockwise_circle_has_negative_direction(radius: float) -> None:
    t = loop_parameter(POINTS_PER_LOOP, warped=True)
    path = Path.from_points(circle_points(radius, t, clockwise=True))
    np.testing.assert_array_equal(path.direction, -1)
    np.testing.assert_array_equal(path.direction_xy, -1)
    assert rel_err(path.curvature, np.full_like(t, 1.0 / radius)) < CURVATURE_RTOL


def test_reference_axis_flips_direction() -> None:
    t = loop_parameter(POINTS_PER_LOOP, warped=False)
    path = Path.from_points(circle_points(2.0, t), reference_axis=(0.0, 0.0, -3.0))
    np.testing.assert_array_equal(path.direction, -1)
    np.testing.assert_array_equal(path.direction_xy, 1)  # ζ_xy is always about +z
    np.testing.assert_allclose(path.reference_axis, [0.0, 0.0, -1.0])


ELLIPSE_A, ELLIPSE_B = 1.5, 2.5


def planar_ellipse_curvature(t: np.ndarray) -> np.ndarray:
    a, b = ELLIPSE_A, ELLIPSE_B
    return a * b / (a**2 * np.sin(t) ** 2 + b**2 * np.cos(t) ** 2) ** 1.5


@pytest.mark.parametrize("warped", [False, True])
def test_planar_ellipse_curvature(warped: bool) -> None:
    t = loop_parameter(POINTS_PER_LOOP, warped=warped)
    pts = np.column_stack(
        (ELLIPSE_A * np.cos(t) + 1.75, ELLIPSE_B * np.sin(t) + 2.75, np.full_like(t, 0.6))
    )
    path = Path.from_points(pts)
    exact = planar_ellipse_curvature(t)
    assert rel_err(path.curvature, exact) < CURVATURE_RTOL
    assert rel_err(path.curvature_xy, exact) < CURVATURE_RTOL


def ellipse3d(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The paper's ellipse and its first two derivatives in t."""
    p = np.column_stack(
        (1.5 * np.cos(t) + 1.75, 2.5 * np.sin(t) + 2.75, 0.15 * np.sin(2 * t) + 0.6)
    )
    d1 = np.column_stack((-1.5 * np.sin(t), 2.5 * np.cos(t), 0.3 * np.cos(2 * t)))
    d2 = np.column_stack((-1.5 * np.cos(t), -2.5 * np.sin(t), -0.6 * np.sin(2 * t)))
    return p, d1, d2


def analytic_curvature(d1: np.ndarray, d2: np.ndarray) -> np.ndarray:
    return np.linalg.norm(np.cross(d1, d2), axis=1) / np.linalg.norm(d1, axis=1) ** 3


@pytest.mark.parametrize("warped", [False, True])
def test_ellipse_3d_curvature(warped: bool) -> None:
    t = loop_parameter(POINTS_PER_LOOP, warped=warped)
    pts, d1, d2 = ellipse3d(t)
    path = Path.from_points(pts, name="ellipse")
    assert rel_err(path.curvature, analytic_curvature(d1, d2)) < CURVATURE_RTOL
    assert rel_err(path.curvature_xy, planar_ellipse_curvature(t)) < CURVATURE_RTOL
    np.testing.assert_array_equal(path.direction_xy, 1)
    np.testing.assert_array_equal(path.direction, 1)  # (p'×p'')·z = ab > 0


def test_ellipse_preset_matches_formula_and_curvature() -> None:
    path = preset("ellipse", points=POINTS_PER_LOOP)
    t = loop_parameter(POINTS_PER_LOOP, warped=False)
    pts, d1, d2 = ellipse3d(t)
    np.testing.assert_allclose(path.points, pts, atol=1e-12)
    assert rel_err(path.curvature, analytic_curvature(d1, d2)) < CURVATURE_RTOL


def test_curvature_does_not_depend_on_spacing() -> None:
    uniform = Path.from_points(ellipse3d(loop_parameter(POINTS_PER_LOOP, warped=False))[0])
    warped = Path.from_points(ellipse3d(loop_parameter(POINTS_PER_LOOP, warped=True))[0])
    ratio = np.max(np.diff(warped.s)) / np.min(np.diff(warped.s))
    assert ratio > 1.8  # the spacing really is non-uniform
    again = np.array([uniform.sample(s).curvature for s in warped.s])
    assert rel_err(warped.curvature, again) < CURVATURE_RTOL
    again_xy = np.array([uniform.sample(s).curvature_xy for s in warped.s])
    assert rel_err(warped.curvature_xy, again_xy) < CURVATURE_RTOL


HELIX_A, HELIX_C, HELIX_LOOPS = 1.0, 0.3, 3


def helix(warped: bool, *, left_handed: bool = False) -> np.ndarray:
    """(a cos t, ±a sin t, c t) over three loops, t uniform or smoothly warped."""
    n = POINTS_PER_LOOP * HELIX_LOOPS
    u = np.linspace(0.0, 1.0, n)
    if warped:
        u = u + WARP_DEPTH * np.sin(2.0 * np.pi * HELIX_LOOPS * u) / (2.0 * np.pi * HELIX_LOOPS)
    t = 2.0 * np.pi * HELIX_LOOPS * u
    sign = -1.0 if left_handed else 1.0
    return np.column_stack((HELIX_A * np.cos(t), sign * HELIX_A * np.sin(t), HELIX_C * t))


@pytest.mark.parametrize("warped", [False, True])
def test_helix_curvature_including_open_ends(warped: bool) -> None:
    path = Path.from_points(helix(warped))
    assert not path.closed
    exact = HELIX_A / (HELIX_A**2 + HELIX_C**2)
    assert rel_err(path.curvature, np.full(len(path), exact)) < CURVATURE_RTOL
    # the floor projection is the circle of radius a
    assert rel_err(path.curvature_xy, np.full(len(path), 1.0 / HELIX_A)) < CURVATURE_RTOL
    np.testing.assert_array_equal(path.direction, 1)  # (p'×p'')·z = a² > 0
    np.testing.assert_array_equal(path.direction_xy, 1)
    left = Path.from_points(helix(warped, left_handed=True))
    assert rel_err(left.curvature, np.full(len(path), exact)) < CURVATURE_RTOL
    np.testing.assert_array_equal(left.direction, -1)
    np.testing.assert_array_equal(left.direction_xy, -1)


def test_collinear_points_have_zero_curvature_and_direction() -> None:
    rng = np.random.default_rng(7)
    steps = np.cumsum(rng.uniform(0.001, 0.1, 300))
    direction = np.array([0.3, -0.8, 0.1])
    pts = np.array([0.3, 4.0, 0.6]) + steps[:, None] * direction
    path = Path.from_points(pts)
    np.testing.assert_array_equal(path.curvature, 0.0)
    np.testing.assert_array_equal(path.curvature_xy, 0.0)
    np.testing.assert_array_equal(path.direction, 0)
    np.testing.assert_array_equal(path.direction_xy, 0)
    np.testing.assert_allclose(
        path.tangent, np.tile(direction / np.linalg.norm(direction), (300, 1))
    )


def test_vertical_line_has_no_planar_curvature() -> None:
    pts = np.column_stack((np.full(50, 1.0), np.full(50, 2.0), np.linspace(0.45, 0.75, 50)))
    path = Path.from_points(pts)
    assert np.all(np.isfinite(path.curvature_xy))
    np.testing.assert_array_equal(path.curvature_xy, 0.0)
    np.testing.assert_array_equal(path.direction_xy, 0)


@HYPOTHESIS
@given(
    angle=st.floats(0.0, 2 * np.pi),
    shift=st.tuples(*[st.floats(-50.0, 50.0)] * 3),
    scale=st.floats(0.1, 10.0),
    seed=st.integers(0, 2**32 - 1),
)
def test_curvature_is_invariant_under_rigid_motion_and_scales(
    angle: float, shift: tuple[float, float, float], scale: float, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    pts = np.cumsum(rng.uniform(-1.0, 1.0, (20, 3)), axis=0)
    base = Path.from_points(pts, closed=False)
    rot = np.array(
        [[np.cos(angle), -np.sin(angle), 0.0], [np.sin(angle), np.cos(angle), 0.0], [0, 0, 1]]
    )
    moved = Path.from_points(scale * pts @ rot.T + np.array(shift), closed=False)
    np.testing.assert_allclose(moved.curvature * scale, base.curvature, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(moved.curvature_xy * scale, base.curvature_xy, rtol=1e-6, atol=1e-9)
    np.testing.assert_array_equal(moved.direction_xy, base.direction_xy)
    np.testing.assert_allclose(moved.s, scale * base.s, rtol=1e-9)


@HYPOTHESIS
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(3, 40),
    repeat_every=st.integers(1, 5),
    closed=st.sampled_from([None, True, False]),
)
def test_random_point_sets_never_give_nan(
    seed: int, n: int, repeat_every: int, closed: bool | None
) -> None:
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-3.0, 3.0, (n, 3))
    pts = np.repeat(pts, repeat_every, axis=0)  # consecutive duplicates
    path = Path.from_points(pts, closed=closed)
    for arr in (path.s, path.tangent, path.curvature, path.curvature_xy):
        assert np.all(np.isfinite(arr))
    np.testing.assert_allclose(np.linalg.norm(path.tangent, axis=1), 1.0, rtol=1e-9)
    assert set(np.unique(path.direction)) <= {-1, 0, 1}
    assert len(path) == n


# ---------------------------------------------------------------- arc length


def test_planar_ellipse_length_matches_ramanujan() -> None:
    a, b = ELLIPSE_A, ELLIPSE_B
    t = loop_parameter(POINTS_PER_LOOP, warped=False)
    path = Path.from_points(np.column_stack((a * np.cos(t), b * np.sin(t), np.zeros_like(t))))
    ramanujan = np.pi * (3 * (a + b) - math.sqrt((3 * a + b) * (a + 3 * b)))
    assert abs(path.length - ramanujan) / ramanujan < 1e-4
    assert path.s[0] == 0.0
    assert np.all(np.diff(path.s) > 0)


def test_3d_ellipse_length_matches_quadrature() -> None:
    path = preset("ellipse")

    def speed(t: float) -> float:
        return math.sqrt(
            (1.5 * math.sin(t)) ** 2 + (2.5 * math.cos(t)) ** 2 + (0.3 * math.cos(2 * t)) ** 2
        )

    exact = quad(speed, 0.0, 2 * math.pi, limit=200)[0]
    assert abs(path.length - exact) / exact < 1e-4
    assert 12.7 < path.length < 12.9


def test_open_length_excludes_closing_chord() -> None:
    pts = np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0, 1.0, 0]])
    assert Path.from_points(pts, closed=False).length == pytest.approx(2.0)
    assert Path.from_points(pts, closed=True).length == pytest.approx(2.0 + math.sqrt(2.0))


# -------------------------------------------------------------------- sample


@pytest.fixture(scope="module")
def ellipse() -> Path:
    return preset("ellipse")


@pytest.fixture(scope="module")
def chair() -> Path:
    return preset("chair")


@pytest.fixture(scope="module")
def sine() -> Path:
    return preset("sine")


def distance_to_polyline(path: Path, q: np.ndarray) -> float:
    pts = path.points
    a = pts if path.closed else pts[:-1]
    b = np.roll(pts, -1, axis=0) if path.closed else pts[1:]
    d = b - a
    t = np.clip(np.einsum("ij,ij->i", q - a, d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
    return float(np.min(np.linalg.norm(a + t[:, None] * d - q, axis=1)))


def test_sample_at_points_returns_the_points(ellipse: Path) -> None:
    for i in (0, 1, 17, 999, len(ellipse) - 1):
        smp = ellipse.sample(ellipse.s[i])
        np.testing.assert_allclose(smp.point, ellipse.points[i], atol=1e-12)
        np.testing.assert_allclose(smp.tangent, ellipse.tangent[i], atol=1e-12)
        assert smp.curvature == pytest.approx(ellipse.curvature[i], rel=1e-12)
        assert smp.direction == ellipse.direction[i]


@HYPOTHESIS
@given(s=st.floats(-50.0, 150.0))
def test_sample_lies_on_path_with_unit_tangent(ellipse: Path, s: float) -> None:
    smp = ellipse.sample(s)
    assert isinstance(smp, PathSample)
    assert distance_to_polyline(ellipse, smp.point) < 1e-12
    assert np.linalg.norm(smp.tangent) == pytest.approx(1.0, abs=1e-12)
    assert smp.s == s
    laps = s / ellipse.length
    # at a lap boundary round-off may put the sample at the start of the next lap
    assert smp.lap == math.floor(laps) or abs(laps - round(laps)) < 1e-12
    assert ellipse.curvature.min() <= smp.curvature <= ellipse.curvature.max()
    assert smp.direction in (-1, 0, 1)


def test_sample_wraps_closed_path(ellipse: Path) -> None:
    base = ellipse.sample(3.3)
    for lap in (1, 2, 7):
        again = ellipse.sample(3.3 + lap * ellipse.length)
        np.testing.assert_allclose(again.point, base.point, atol=1e-9)
        np.testing.assert_allclose(again.tangent, base.tangent, atol=1e-9)
        assert again.lap == lap
    end = ellipse.sample(ellipse.length)
    np.testing.assert_allclose(end.point, ellipse.points[0], atol=1e-12)
    assert end.lap == 1
    # the closing segment interpolates from the last point back to the first
    mid = ellipse.sample(0.5 * (ellipse.s[-1] + ellipse.length))
    np.testing.assert_allclose(mid.point, 0.5 * (ellipse.points[-1] + ellipse.points[0]))


def test_sample_clamps_open_path(sine: Path) -> None:
    before = sine.sample(-2.0)
    np.testing.assert_allclose(before.point, sine.points[0])
    assert before.s == 0.0
    assert before.lap == 0
    after = sine.sample(sine.length + 5.0)
    np.testing.assert_allclose(after.point, sine.points[-1], atol=1e-12)
    assert after.s == sine.length


def test_sample_interpolates_and_takes_direction_from_nearer_point() -> None:
    pts = np.array([[0.0, 0.0, 0.6], [1.0, 0.0, 0.6], [2.0, 1.0, 0.6], [3.0, 1.0, 0.6]])
    path = Path.from_points(pts, closed=False)
    s0, s1 = path.s[1], path.s[2]
    smp = path.sample(s0 + 0.25 * (s1 - s0))
    expected = path.curvature[1] + 0.25 * (path.curvature[2] - path.curvature[1])
    assert smp.curvature == pytest.approx(expected)
    assert smp.direction == path.direction[1] == 1
    assert path.sample(s0 + 0.75 * (s1 - s0)).direction == path.direction[2] == -1
    np.testing.assert_allclose(smp.point, pts[1] + 0.25 * (pts[2] - pts[1]))


def test_sample_rejects_non_finite() -> None:
    path = preset("circle")
    with pytest.raises(
        ParameterError, match=r"s = nan is not accepted; accepted: a finite number \[m\]"
    ):
        path.sample(float("nan"))


# ------------------------------------------------------------------- nearest


def brute_nearest(path: Path, h: np.ndarray, lo: float, hi: float) -> float:
    """Dense reference: the arc length in [lo, hi] of the polyline point nearest to h."""
    grid = np.linspace(lo, hi, 20001)
    knots = np.append(path.s, path.length)
    ext = np.vstack((path.points, path.points[:1]))
    u = np.mod(grid, path.length)
    pts = np.column_stack([np.interp(u, knots, ext[:, k]) for k in range(3)])
    return float(grid[np.argmin(np.linalg.norm(pts - h, axis=1))])


@HYPOTHESIS
@given(
    s_prev=st.floats(0.0, 40.0),
    offset=st.tuples(*[st.floats(-0.3, 0.3)] * 3),
    along=st.floats(-0.2, 0.6),
)
def test_nearest_is_monotone_and_in_window(
    ellipse: Path, s_prev: float, offset: tuple[float, float, float], along: float
) -> None:
    h = ellipse.sample(s_prev + along).point + np.array(offset)
    s_d = ellipse.nearest(h, s_prev, ahead=0.5, behind=0.1)
    assert s_prev <= s_d <= s_prev + 0.5 + 1e-12


def test_nearest_matches_dense_search() -> None:
    path = preset("ellipse", points=300)
    rng = np.random.default_rng(11)
    for _ in range(30):
        s_prev = rng.uniform(0.0, 3 * path.length)
        h = path.sample(s_prev + rng.uniform(-0.1, 0.5)).point + rng.normal(0.0, 0.05, 3)
        lo, hi = s_prev - 0.1, s_prev + 0.5
        s_d = path.nearest(h, s_prev)
        s_ref = max(brute_nearest(path, h, lo, hi), s_prev)
        assert s_d == pytest.approx(s_ref, abs=2 * (hi - lo) / 20000)


def test_nearest_finds_points_on_path_across_laps(ellipse: Path) -> None:
    for s in (0.02, 5.0, ellipse.length - 0.01, ellipse.length + 0.03, 3 * ellipse.length + 1.0):
        h = ellipse.sample(s).point
        assert ellipse.nearest(h, s - 0.05) == pytest.approx(s, abs=1e-9)


def test_nearest_walk_100_m_on_ellipse(ellipse: Path) -> None:
    rng = np.random.default_rng(2019)
    step, goal = 0.025, 100.0
    s_d, history = 0.0, []
    for k in range(1, round(goal / step) + 1):
        h = ellipse.sample(k * step).point + rng.normal(0.0, 0.003, 3)
        s_d = ellipse.nearest(h, s_d)
        history.append(s_d)
    history = np.array(history)
    assert np.all(np.diff(history) >= 0.0)
    assert history[-1] == pytest.approx(goal, abs=0.02)
    assert ellipse.laps(history[-1]) == pytest.approx(goal / ellipse.length, abs=0.002)
    assert ellipse.sample(history[-1]).lap == 7
    assert 7.7 < ellipse.laps(history[-1]) < 7.9
    assert np.max(np.abs(history - step * np.arange(1, history.size + 1))) < 0.02


def test_nearest_follows_chair_corners(chair: Path) -> None:
    # walk a point 0.1 m inside the path (to the left of the tangent) round two laps
    s_d, step = 0.0, 0.02
    true_s = np.arange(step, 2 * chair.length, step)
    found = []
    for s in true_s:
        smp = chair.sample(s)
        left = np.cross([0.0, 0.0, 1.0], smp.tangent)
        s_d = chair.nearest(smp.point + 0.1 * left, s_d)
        found.append(s_d)
    found = np.array(found)
    assert np.all(np.diff(found) >= 0.0)
    assert np.max(np.diff(found)) < 0.05  # no jump across a corner (steps of 0.02 m)
    assert np.max(np.abs(found - true_s)) < 0.01


def test_nearest_window_prevents_shortcut_on_chair(chair: Path) -> None:
    # going up the backrest's right side x = 1.5; the left side x = 0.5 is 1 m away
    s_prev = chair.nearest(np.array([1.5, 3.0, 0.6]), 0.0, ahead=chair.length, behind=0.0)
    assert chair.sample(s_prev).point[0] == pytest.approx(1.5)
    h = np.array([0.9, 3.1, 0.6])  # nearer the left side than the right
    s_d = chair.nearest(h, s_prev)
    assert chair.sample(s_d).point[0] == pytest.approx(1.5)
    assert s_d - s_prev == pytest.approx(0.1, abs=1e-9)
    unbounded = chair.nearest(h, s_prev, ahead=chair.length)
    assert chair.sample(unbounded).point[0] == pytest.approx(0.5)  # what the window prevents


def test_nearest_open_path_clamps_at_end(sine: Path) -> None:
    h = sine.points[-1] + np.array([2.0, 0.0, 0.0])
    s_d = sine.nearest(h, sine.length - 0.2)
    assert s_d == pytest.approx(sine.length)
    assert sine.end_reached(s_d)
    assert not sine.end_reached(sine.length - 0.01)
    assert sine.nearest(sine.points[0], 0.0) == 0.0
    assert sine.nearest(h, sine.length + 3.0) == sine.length


def test_nearest_window_longer_than_a_lap() -> None:
    path = preset("circle", points=200)
    h = path.sample(1.0).point
    s_d = path.nearest(h, 0.5, ahead=3 * path.length)
    assert s_d == pytest.approx(1.0, abs=1e-9)  # the lowest s of the three copies
    # the copies behind s_prev win a tie too, and monotonicity keeps s_prev
    assert path.nearest(h, 0.5, ahead=3 * path.length, behind=2 * path.length) == 0.5
    s_d = path.nearest(path.sample(2.0).point, 10 * path.length + 0.2, ahead=2.5 * path.length)
    assert s_d == pytest.approx(10 * path.length + 2.0, abs=1e-9)


def test_nearest_rejects_bad_arguments(ellipse: Path) -> None:
    with pytest.raises(
        ParameterError, match=r"h = \[1.0, 2.0\] is not accepted; accepted: a \(3,\) point"
    ):
        ellipse.nearest([1.0, 2.0], 0.0)
    with pytest.raises(
        ParameterError, match=r"h = \[1.0, nan, 0.6\] is not accepted; accepted: a \(3,\) finite"
    ):
        ellipse.nearest([1.0, float("nan"), 0.6], 0.0)
    with pytest.raises(
        ParameterError, match=r"ahead = -1.0 is not accepted; accepted: a number >= 0 \[m\]"
    ):
        ellipse.nearest([1.0, 2.0, 0.6], 0.0, ahead=-1.0)
    with pytest.raises(
        ParameterError, match=r"s_prev = inf is not accepted; accepted: a finite number \[m\]"
    ):
        ellipse.nearest([1.0, 2.0, 0.6], float("inf"))


def test_end_reached_and_laps(ellipse: Path, sine: Path) -> None:
    assert not ellipse.end_reached(1e6)
    assert ellipse.laps(2.5 * ellipse.length) == pytest.approx(2.5)
    assert sine.laps(sine.length / 4) == pytest.approx(0.25)
    assert sine.laps(2 * sine.length) == 1.0
    assert sine.end_reached(sine.length)


# ---------------------------------------------------------------- resampled


def test_resampled_lies_on_the_same_polyline(chair: Path) -> None:
    fine = chair.resampled(3001)
    assert len(fine) == 3001
    assert fine.closed
    assert fine.name == "chair"
    assert fine.length == pytest.approx(chair.length, rel=1e-4)  # cuts the polyline's corners
    for q in fine.points[::97]:
        assert distance_to_polyline(chair, q) < 1e-12
    warped = chair.resampled(500, warp=lambda u: u**2)
    assert len(warped) == 500
    steps = np.diff(warped.s)
    assert steps[-1] > 10 * steps[0]


def test_resampled_rejects_bad_input(sine: Path) -> None:
    with pytest.raises(PathError, match=r"n = 2 is not accepted; accepted: an integer >= 3"):
        sine.resampled(2)
    with pytest.raises(PathError, match="warp"):
        sine.resampled(10, warp=lambda u: 1.0 - u)
    with pytest.raises(PathError, match="warp"):
        sine.resampled(10, warp=lambda u: 2.0 * u)


# ------------------------------------------------------------------- errors


SQUARE = [[0.0, 0.0, 0.6], [1.0, 0.0, 0.6], [1.0, 1.0, 0.6], [0.0, 1.0, 0.6]]


def test_wrong_shape_is_named() -> None:
    with pytest.raises(PathError, match=r"\(N, 3\).*got shape \(5, 2\)"):
        Path.from_points(np.zeros((5, 2)))
    with pytest.raises(PathError, match=r"got shape \(6,\)"):
        Path.from_points(np.zeros(6))


def test_ragged_input_is_rejected() -> None:
    with pytest.raises(PathError, match="not numeric"):
        Path.from_points([[0.0, 1.0, 2.0], [1.0, 2.0]])


def test_nan_names_first_bad_row() -> None:
    pts = np.array(SQUARE * 3)
    pts[5, 1] = np.nan
    pts[8, 0] = np.nan
    with pytest.raises(PathError, match=r"points\[5\].*NaN"):
        Path.from_points(pts)


def test_inf_names_first_bad_row() -> None:
    pts = np.array(SQUARE * 3)
    pts[7, 2] = -np.inf
    with pytest.raises(PathError, match=r"points\[7\].*inf"):
        Path.from_points(pts)


def test_too_few_points() -> None:
    with pytest.raises(PathError, match="at least 3 distinct points; got 2"):
        Path.from_points(SQUARE[:2])
    with pytest.raises(PathError, match="got 2 after dropping 3 repeated"):
        Path.from_points([SQUARE[0]] * 4 + [SQUARE[1]])


def test_duplicates_are_dropped_with_warning(caplog: pytest.LogCaptureFixture) -> None:
    pts = np.array([SQUARE[0], SQUARE[1], SQUARE[1], SQUARE[2], SQUARE[2], SQUARE[3]])
    pts[2] += 1e-14  # a near duplicate
    with caplog.at_level(logging.WARNING, logger="mmqp.path"):
        path = Path.from_points(pts, closed=True)
    assert "dropped 2 repeated" in caplog.text
    assert len(path) == 4
    assert np.all(np.isfinite(path.curvature))
    assert path.length == pytest.approx(4.0)


def test_repeated_first_point_closes_the_path() -> None:
    pts = np.array([*SQUARE, SQUARE[0]])
    path = Path.from_points(pts)
    assert path.closed
    assert len(path) == 4
    assert path.length == pytest.approx(4.0)
    kept = Path.from_points(pts, closed=False)
    assert not kept.closed
    assert len(kept) == 5


def test_closed_auto_detection_and_override() -> None:
    t = np.linspace(0.0, 1.5 * np.pi, 100)  # three quarters of a circle: open
    arc = np.column_stack((np.cos(t), np.sin(t), np.full_like(t, 0.6)))
    assert not Path.from_points(arc).closed
    assert Path.from_points(arc, closed=True).closed
    loop = circle_points(1.0, loop_parameter(100, warped=False))
    assert Path.from_points(loop).closed
    assert not Path.from_points(loop, closed=False).closed


def test_reference_axis_validation() -> None:
    with pytest.raises(
        PathError, match=r"reference_axis = \[0.0, 0.0, 0.0\] is not accepted; accepted: a \(3,\)"
    ):
        Path.from_points(SQUARE, reference_axis=(0.0, 0.0, 0.0))
    with pytest.raises(PathError, match="reference_axis"):
        Path.from_points(SQUARE, reference_axis=(1.0, 0.0))


def test_cusp_is_finite_and_warned(caplog: pytest.LogCaptureFixture) -> None:
    pts = [[0.0, 0.0, 0.6], [1.0, 0.0, 0.6], [2.0, 0.0, 0.6], [1.0, 0.0, 0.6], [0.0, 1e-3, 0.6]]
    with caplog.at_level(logging.WARNING, logger="mmqp.path"):
        path = Path.from_points(pts, closed=False)
    assert "turns back" in caplog.text
    assert np.all(np.isfinite(path.curvature))
    assert path.curvature[2] > 1.0  # about 2/h = 2 1/m at the reversal, not 0
    assert path.direction[2] == 0
    np.testing.assert_allclose(np.linalg.norm(path.tangent, axis=1), 1.0)


def test_path_is_immutable(ellipse: Path) -> None:
    for arr in (
        ellipse.points,
        ellipse.s,
        ellipse.tangent,
        ellipse.curvature,
        ellipse.curvature_xy,
        ellipse.direction,
        ellipse.direction_xy,
    ):
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 0
    with pytest.raises(AttributeError):
        ellipse.closed = False  # type: ignore[misc]
    smp = ellipse.sample(1.0)
    with pytest.raises(AttributeError):
        smp.s = 2.0  # type: ignore[misc]


def test_points_are_copied() -> None:
    pts = np.array(SQUARE)
    path = Path.from_points(pts)
    pts[0, 0] = 99.0
    assert path.points[0, 0] == 0.0


# -------------------------------------------------------------------- files


def test_from_file_csv_with_header_and_whitespace(tmp_path) -> None:
    t = loop_parameter(200, warped=False)
    pts = circle_points(2.0, t)
    csv = tmp_path / "loop.csv"
    csv.write_text("x,y,z\n" + "\n".join(f"{x:.17g}, {y:.17g}, {z:.17g}" for x, y, z in pts))
    path = Path.from_file(csv)
    assert path.closed
    assert path.name == "loop"
    assert len(path) == 200
    np.testing.assert_allclose(path.points, pts)
    txt = tmp_path / "loop.txt"
    txt.write_text("# comment\n\n" + "\n".join(f"{x:.17g}  {y:.17g}\t{z:.17g}" for x, y, z in pts))
    np.testing.assert_allclose(Path.from_file(txt, closed=False).points, pts)
    assert not Path.from_file(txt, closed=False).closed


def test_from_file_npy(tmp_path) -> None:
    pts = circle_points(1.0, loop_parameter(100, warped=False))
    npy = tmp_path / "loop.npy"
    np.save(npy, pts)
    path = Path.from_file(str(npy), closed=True)
    np.testing.assert_allclose(path.points, pts)


def test_missing_file_is_named(tmp_path) -> None:
    missing = tmp_path / "nowhere.csv"
    with pytest.raises(PathError, match=r"nowhere\.csv.*does not exist"):
        Path.from_file(missing)


def test_unparseable_csv_line_is_named(tmp_path) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y,z\n0,0,0.6\n1,0,0.6\n1,abc,0.6\n0,1,0.6\n")
    with pytest.raises(PathError, match=r"bad\.csv' line 4.*'1,abc,0.6'"):
        Path.from_file(bad)


def test_csv_wrong_column_count_is_named(tmp_path) -> None:
    bad = tmp_path / "two.csv"
    bad.write_text("0 0 0.6\n1 0\n")
    with pytest.raises(PathError, match=r"line 2.*2 columns"):
        Path.from_file(bad)


def test_csv_with_nan_names_file_and_row(tmp_path) -> None:
    bad = tmp_path / "nan.csv"
    bad.write_text("0,0,0.6\n1,0,0.6\nnan,1,0.6\n0,1,0.6\n")
    with pytest.raises(PathError, match=r"nan\.csv.*points\[2\].*NaN"):
        Path.from_file(bad)


def test_empty_csv(tmp_path) -> None:
    empty = tmp_path / "empty.csv"
    empty.write_text("x,y,z\n")
    with pytest.raises(PathError, match=r"empty\.csv.*no rows"):
        Path.from_file(empty)


def test_npy_of_wrong_shape_is_named(tmp_path) -> None:
    npy = tmp_path / "flat.npy"
    np.save(npy, np.zeros((4, 2)))
    with pytest.raises(PathError, match=r"flat\.npy.*shape \(4, 2\)"):
        Path.from_file(npy)


def test_corrupt_npy_is_named(tmp_path) -> None:
    npy = tmp_path / "junk.npy"
    npy.write_bytes(b"not a numpy file")
    with pytest.raises(PathError, match=r"junk\.npy"):
        Path.from_file(npy)


def test_public_names_resolve() -> None:
    assert list(path_module.__all__) == sorted(path_module.__all__)
    for name in path_module.__all__:
        assert hasattr(path_module, name)


@pytest.mark.parametrize("name", ["mmqp.path.curvature", "mmqp.path.nearest", "mmqp.path.pointset"])
def test_the_modules_path_builds_on_export_sorted_names(name: str) -> None:
    module = importlib.import_module(name)
    kind = lambda n: (0 if n.isupper() else 1 if n[0].isupper() else 2, n)  # noqa: E731
    assert module.__all__ == sorted(module.__all__, key=kind)
    for attr in module.__all__:
        assert hasattr(module, attr)
