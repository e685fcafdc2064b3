"""The controller's re-search of the whole path when its nearest-point window loses the path."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mmqp.build import build
from mmqp.controller import LOST_DISTANCE, KinematicController
from mmqp.errors import ParameterError
from mmqp.path import Path
from mmqp.path.nearest import GlobalSearch, window_nearest
from mmqp.results.columns import RUN_ARRAYS
from mmqp.scenario import Scenario
from mmqp.sim import simulate


def figure_eight(n=1600):
    """A closed planar figure-eight that crosses itself at its centre (1.75, 2.75, 0.6)."""
    t = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    pts = np.column_stack([1.75 + 1.2 * np.sin(t), 2.75 + 1.2 * np.sin(2 * t), np.full(n, 0.6)])
    return Path.from_points(pts, closed=True, name="figure-eight")


def brute_nearest(path, h):
    """Distance² and arc length of the nearest point, segment by segment in plain Python."""
    pts = list(path.points) + ([path.points[0]] if path.closed else [])
    knots = list(path.s) + ([path.length] if path.closed else [])
    best = (math.inf, 0.0)
    for a, b, s0, s1 in zip(pts[:-1], pts[1:], knots[:-1], knots[1:], strict=True):
        d = b - a
        t = min(max(float((h - a) @ d) / float(d @ d), 0.0), 1.0)
        off = h - (a + t * d)
        best = min(best, (float(off @ off), s0 + t * (s1 - s0)))
    return best


@pytest.fixture(scope="module")
def eight():
    return figure_eight()


@pytest.fixture(scope="module")
def eight_sim(robots, eight):
    return build(Scenario(distance=1.0, plant="kinematic"), robot=robots["paper"], path=eight)


@given(x=st.floats(0.0, 3.5), y=st.floats(1.0, 4.5), z=st.floats(0.3, 0.9))
def test_global_search_finds_the_nearest_point_of_the_whole_path(eight, x, y, z):
    h = np.array([x, y, z])
    search = GlobalSearch(eight.points, eight.s, eight.length, eight.closed)
    s, d2 = search.find(h, 0.0)
    ref_d2, _ref_s = brute_nearest(eight, h)
    assert d2 == pytest.approx(ref_d2, rel=1e-9, abs=1e-15)
    assert float(np.sum((eight.sample(s).point - h) ** 2)) == pytest.approx(d2, abs=1e-12)


def test_global_search_places_the_point_on_the_lap_at_or_after_the_progress(eight):
    search = GlobalSearch(eight.points, eight.s, eight.length, eight.closed)
    h = eight.sample(3.0).point
    for s_prev, expected in ((0.0, 3.0), (2.9, 3.0), (3.5, 3.0 + eight.length)):
        assert search.find(h, s_prev)[0] == pytest.approx(expected, abs=1e-9)
    line = Path.from_points(np.column_stack([np.linspace(0, 4, 41), np.zeros(41), np.zeros(41)]))
    opened = GlobalSearch(line.points, line.s, line.length, line.closed)
    assert opened.find(np.array([1.0, 0.2, 0.0]), 0.0)[0] == pytest.approx(1.0)
    assert opened.find(np.array([1.0, 0.2, 0.0]), 2.0)[0] == 2.0  # progress never goes back


def _controller(sim, lost):
    c = sim.controller
    return KinematicController(
        c.robot, c.path, c.speed_law, c.secondary, c.resolver, c.T0, c.gains, c.limits,
        c.ahead, c.behind, lost=lost,
    )  # fmt: skip


def test_a_jump_far_along_the_path_is_found_again(paper, eight, eight_sim):
    sim = eight_sim
    far = 0.4 * eight.length  # well beyond the window ahead of s_prev = 0
    q = sim.q0.copy()
    h = paper.fk(q)
    target = eight.sample(far).point
    # move the base so that the end effector sits on the path at s = far
    q[0] += target[0] - h[0]
    q[1] += target[1] - h[1]
    h = paper.fk(q)
    assert math.dist(h[:2], target[:2]) < 1e-9
    windowed = _controller(sim, math.inf).step(q, 0.0)
    found = _controller(sim, LOST_DISTANCE).step(q, 0.0)
    assert windowed.s_d < 0.6  # the window alone stays near the start
    assert found.s_d == pytest.approx(far, abs=0.05)
    assert np.linalg.norm(found.error) < np.linalg.norm(windowed.error)


@pytest.mark.slow
@pytest.mark.parametrize("path", ["ellipse", "figure-eight"])
def test_runs_are_unchanged_where_the_window_keeps_the_path(paper, eight, path):
    """Default scenario and a self-crossing path: the re-search never fires, same Runs."""
    scenario = Scenario(distance=3.0 if path == "ellipse" else 8.0, plant="kinematic")
    custom = eight if path == "figure-eight" else None
    runs = []
    for lost in (LOST_DISTANCE, math.inf):
        sim = build(scenario, robot=paper, path=custom)
        sim.controller.lost = lost
        runs.append(simulate(sim))
    a, b = runs
    assert a.summary.status == b.summary.status == "completed"
    for name in (n for n in RUN_ARRAYS if n != "solve_time"):  # wall time: not a result
        x, y = np.asarray(a[name]), np.asarray(b[name])
        if x.dtype.kind == "f":
            np.testing.assert_allclose(x, y, rtol=0, atol=1e-9, err_msg=name)
        else:
            assert np.array_equal(x, y), name
    assert np.max(np.diff(a["s_d"])) < 0.5  # progress went on smoothly through the crossing


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, True, "1"])
def test_lost_distance_is_checked(eight_sim, bad):
    with pytest.raises(ParameterError, match="lost"):
        _controller(eight_sim, bad)


# ---------------------------------------------------------------- compiled search


def window_reference(path, h, s_prev, ahead, behind):
    """Distance² of the nearest point in the window, segment by segment in plain Python.

    Every segment of every lap the window touches, the projection clipped to the
    part of the segment inside [lo, hi] (the definition, not the kernel's walk).
    """
    L, n, closed = path.length, len(path), path.closed
    if not closed:
        s_prev = min(max(s_prev, 0.0), L)
    lo, hi = (s_prev - behind, s_prev + ahead) if closed else (
        max(s_prev - behind, 0.0), min(s_prev + ahead, L))  # fmt: skip
    pts, knots = path.points, [*path.s, L]
    laps = range(math.floor(lo / L), math.floor(hi / L) + 1) if closed else range(1)
    best = math.inf
    for k in laps:
        for j in range(n if closed else n - 1):
            a, b = pts[j], pts[(j + 1) % n]
            s0, s1 = knots[j] + k * L, knots[j + 1] + k * L
            if s1 < lo or s0 > hi:
                continue
            d = b - a
            t_lo, t_hi = max((lo - s0) / (s1 - s0), 0.0), min((hi - s0) / (s1 - s0), 1.0)
            t = min(max(float((h - a) @ d) / float(d @ d), t_lo), t_hi)
            off = h - (a + t * d)
            best = min(best, float(off @ off))
    return best


def sample_reference(path, s):
    """Point, tangent and curvature at arc length s by the formulas of Path.sample, in Python."""
    L, n = path.length, len(path)
    u = s % L if path.closed else min(max(s, 0.0), L)
    knots = list(path.s) + ([L] if path.closed else [])
    i = min(max(np.searchsorted(knots, u, side="right") - 1, 0), (n if path.closed else n - 1) - 1)
    j = (i + 1) % n
    f = min(max((u - knots[i]) / (knots[i + 1] - knots[i]), 0.0), 1.0)
    a, b = path.points[i], path.points[j]
    t = path.tangent[i] + f * (path.tangent[j] - path.tangent[i])
    k = path.curvature[i] + f * (path.curvature[j] - path.curvature[i])
    return a + f * (b - a), t / np.linalg.norm(t), k


def open_wave(n=400):
    x = np.linspace(0.0, 4.0, n)
    return Path.from_points(np.column_stack([x, 0.3 * np.sin(3 * x), 0.6 + 0.05 * x]))


@pytest.fixture(scope="module")
def wave():
    return open_wave()


@given(
    x=st.floats(0.0, 3.5), y=st.floats(1.0, 4.5), z=st.floats(0.3, 0.9),
    s_prev=st.floats(-3.0, 30.0), ahead=st.sampled_from([0.0, 0.05, 0.5, 3.0, 12.0]),
    behind=st.sampled_from([0.0, 0.1, 0.6, 9.0]),
)  # fmt: skip
def test_compiled_window_finds_the_nearest_point_of_the_window(
    eight, x, y, z, s_prev, ahead, behind
):
    """Windows inside a lap, across its boundary and longer than a lap, on a self-crossing loop."""
    h = np.array([x, y, z])
    s = eight.nearest(h, s_prev, ahead=ahead, behind=behind)
    assert s >= s_prev
    s_best, d2 = window_nearest(*eight_args(eight), h, s_prev, ahead, behind)
    assert d2 == pytest.approx(
        window_reference(eight, h, s_prev, ahead, behind), rel=1e-9, abs=1e-14
    )
    assert s == max(s_best, s_prev)
    assert s_prev - behind - 1e-9 <= s_best <= s_prev + ahead + 1e-9
    assert float(np.sum((eight.sample(s_best).point - h) ** 2)) == pytest.approx(d2, abs=1e-12)


def eight_args(path):
    """The kernel's arguments from a path's public arrays: nodes, arc lengths, chord lengths."""
    pts = path.points
    chords = np.linalg.norm(
        np.diff(np.vstack([pts, pts[:1]]) if path.closed else pts, axis=0), axis=1
    )
    return pts, path.s, chords, path.closed, path.length


@given(
    x=st.floats(-0.5, 4.5), y=st.floats(-0.5, 0.5), s_prev=st.floats(-1.0, 5.0),
    ahead=st.sampled_from([0.0, 0.5, 9.0]), behind=st.sampled_from([0.0, 0.1, 9.0]),
)  # fmt: skip
def test_compiled_window_on_an_open_path_stays_inside_it(wave, x, y, s_prev, ahead, behind):
    h = np.array([x, y, 0.7])
    s_best, d2 = window_nearest(*eight_args(wave), h, s_prev, ahead, behind)
    assert d2 == pytest.approx(
        window_reference(wave, h, s_prev, ahead, behind), rel=1e-9, abs=1e-14
    )
    s = wave.nearest(h, s_prev, ahead=ahead, behind=behind)
    assert 0.0 <= s <= wave.length
    assert s == min(max(s_best, min(max(s_prev, 0.0), wave.length)), wave.length)


@given(s=st.floats(-20.0, 40.0))
def test_compiled_sample_follows_its_formulas(eight, wave, s):
    for path in (eight, wave):
        smp = path.sample(s)
        point, tangent, curvature = sample_reference(path, s)
        np.testing.assert_allclose(smp.point, point, rtol=0, atol=1e-12)
        np.testing.assert_allclose(smp.tangent, tangent, rtol=0, atol=1e-12)
        assert smp.curvature == pytest.approx(curvature, rel=1e-12, abs=1e-12)
        lap = math.floor(s / path.length) if path.closed else 0
        assert smp.lap in (lap, lap + 1)  # + 1: round-off just below a lap boundary
        both = path.nearest_sample(smp.point, s, ahead=0.0, behind=0.0)
        apart = path.sample(path.nearest(smp.point, s, ahead=0.0, behind=0.0))
        for x, y in zip(both, apart, strict=True):
            assert np.array_equal(x, y)


class ReferencePath(Path):
    """A path whose controller call is the plain-Python window search above and Path.sample."""

    __slots__ = ()

    def nearest_sample(self, h, s_prev, *, ahead, behind):
        s_prev = s_prev if self.closed else min(max(s_prev, 0.0), self.length)
        best, s_best = math.inf, s_prev
        for s in self._candidates(h, s_prev, ahead, behind):
            d2 = float(np.sum((self.sample(s).point - h) ** 2))
            if d2 < best:
                best, s_best = d2, s
        return self.sample(max(s_best, s_prev))

    def _candidates(self, h, s_prev, ahead, behind):
        """The window's nearest point on each of its segments (as window_reference)."""
        L, n = self.length, len(self)
        lo, hi = (s_prev - behind, s_prev + ahead) if self.closed else (
            max(s_prev - behind, 0.0), min(s_prev + ahead, L))  # fmt: skip
        knots = [*self.s, L]
        laps = range(math.floor(lo / L), math.floor(hi / L) + 1) if self.closed else range(1)
        for k in laps:
            for j in range(n if self.closed else n - 1):
                s0, s1 = knots[j] + k * L, knots[j + 1] + k * L
                if s1 < lo or s0 > hi:
                    continue
                a, d = self.points[j], self.points[(j + 1) % n] - self.points[j]
                t = float((h - a) @ d) / float(d @ d)
                t = min(max(t, max((lo - s0) / (s1 - s0), 0.0)), min((hi - s0) / (s1 - s0), 1.0))
                yield s0 + t * (s1 - s0)


@pytest.mark.slow
@pytest.mark.parametrize("which", ["ellipse", "figure-eight", "wave"])
def test_compiled_search_gives_the_runs_of_the_plain_search(paper, which):
    """Default scenario, a self-crossing loop and an open path: the same Runs (1e-9)."""
    from mmqp.path.presets import preset

    base = {"ellipse": preset("ellipse"), "figure-eight": figure_eight(), "wave": open_wave()}[
        which
    ]
    scenario = Scenario(distance=2.0 if which == "ellipse" else 3.0, plant="kinematic")
    runs = []
    for cls in (Path, ReferencePath):
        path = cls.from_points(base.points, closed=base.closed, name=base.name)
        runs.append(simulate(build(scenario, robot=paper, path=path)))
    a, b = runs
    assert a.summary.status == b.summary.status
    for name in (n for n in RUN_ARRAYS if n != "solve_time"):
        x, y = np.asarray(a[name]), np.asarray(b[name])
        if x.dtype.kind == "f":
            np.testing.assert_allclose(x, y, rtol=0, atol=1e-9, err_msg=name)
        else:
            assert np.array_equal(x, y), name


class SearchedPath(Path):
    """Path's own search, redefined: the controller then takes its generic (NumPy) route."""

    __slots__ = ()

    def nearest_sample(self, h, s_prev, *, ahead, behind):
        return Path.nearest_sample(self, h, s_prev, ahead=ahead, behind=behind)


@pytest.mark.parametrize("closed", [True, False])
def test_compiled_tick_reference_equals_the_numpy_route(paper, eight_sim, closed):
    """tick_sample (search, sample, eq. 7's error term) gives the bits of the generic route."""
    points = (figure_eight() if closed else open_wave()).points
    fused_path = Path.from_points(points, closed=closed)
    plain_path = SearchedPath.from_points(points, closed=closed)
    c = eight_sim.controller  # its speed law, secondary and resolver (not used by the search)
    fused = KinematicController(
        paper, fused_path, c.speed_law, c.secondary, c.resolver, c.T0, (0.3, 0.6, 0.9)
    )
    plain = KinematicController(
        paper, plain_path, c.speed_law, c.secondary, c.resolver, c.T0, (0.3, 0.6, 0.9)
    )
    assert fused._tick is not None and plain._tick is None
    rng = np.random.default_rng(7)
    L = fused_path.length
    for _ in range(300):
        s_prev = float(rng.uniform(-0.2 * L, 2.2 * L))
        h = fused_path.sample(s_prev).point + rng.normal(scale=0.05, size=3)
        a, b = fused._reference(h, s_prev), plain._reference(h, s_prev)
        assert a[2] == b[2]  # W(h̃)·h̃ / T0, bit for bit
        assert a[1] == pytest.approx(b[1], rel=1e-15)  # |h̃|²: NumPy's dot sums otherwise
        for x, y in zip(a[0], b[0], strict=True):
            assert np.array_equal(x, y)
    with pytest.raises(ParameterError, match="finite"):
        fused._reference(np.array([np.nan, 0.0, 0.0]), 0.0)
    with pytest.raises(ParameterError, match="s_prev"):
        fused._reference(h, math.nan)
