"""Measured paths: smoothing of noisy points, second-order differences on uneven steps,
near-duplicates, closed-loop detection and its override, and open-path ends.

All data are synthetic and seeded, with an analytic curvature to compare with.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path as FilePath

import numpy as np
import pytest

from mmqp.cli import main
from mmqp.config import load_scenario
from mmqp.errors import ConfigError, PathError
from mmqp.path import Path
from mmqp.path.presets import PRESET_NAMES, load_path, preset
from mmqp.path.smoothing import estimate_noise, smooth_points
from mmqp.results.io import load_run
from mmqp.scenario import Scenario
from mmqp.sim import simulate

RADIUS = 1.5  # [m]
CENTRE = (3.0, 3.0)  # [m], as the circle preset
HEIGHT = 0.6  # [m]
POINTS = 1500


def noisy_circle(sigma: float, *, seed: int = 0, n: int = POINTS, radius: float = RADIUS):
    """(n, 3) points of a horizontal circle with Gaussian noise σ on every coordinate."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    points = np.column_stack(
        (CENTRE[0] + radius * np.cos(t), CENTRE[1] + radius * np.sin(t), np.full(n, HEIGHT))
    )
    return points + rng.normal(0.0, sigma, points.shape)


def relative_errors(path: Path, truth: float | np.ndarray) -> np.ndarray:
    return np.abs(path.curvature / truth - 1.0)


@pytest.mark.parametrize(
    ("sigma", "median_limit", "p95_limit"),
    [(1e-3, 0.05, 0.15), (1e-4, 0.01, 0.03)],
)
@pytest.mark.parametrize("seed", [0, 1])
def test_noisy_circle_curvature_targets(sigma, median_limit, p95_limit, seed) -> None:
    path = Path.from_points(noisy_circle(sigma, seed=seed), noise=None)
    rel = relative_errors(path, 1.0 / RADIUS)
    assert np.median(rel) < median_limit
    assert np.percentile(rel, 95) < p95_limit
    assert set(np.unique(path.direction)) == {1}
    assert set(np.unique(path.direction_xy)) == {1}
    fit = path.smoothing
    assert fit is not None and fit.estimated
    assert fit.noise == pytest.approx(sigma, rel=0.15)
    assert fit.resolvable(float(path.curvature.max()))


def test_without_smoothing_the_noisy_circle_is_unusable() -> None:
    """The failure the smoothing exists for (a test that the targets can fail)."""
    raw = Path.from_points(noisy_circle(1e-3), noise=0.0)
    assert np.median(relative_errors(raw, 1.0 / RADIUS)) > 10.0
    assert set(np.unique(raw.direction)) == {-1, 1}


def test_given_noise_is_used_as_given() -> None:
    path = Path.from_points(noisy_circle(1e-3, seed=3), noise=1e-3)
    assert path.smoothing is not None and not path.smoothing.estimated
    assert path.smoothing.noise == 1e-3
    assert np.median(relative_errors(path, 1.0 / RADIUS)) < 0.05


def test_noise_estimate_sees_the_noise_and_not_the_curve() -> None:
    clean = noisy_circle(0.0)
    assert estimate_noise(clean, True) < 1e-9
    for sigma in (1e-4, 1e-3, 1e-2):
        assert estimate_noise(noisy_circle(sigma, seed=5), True) == pytest.approx(sigma, rel=0.15)


def test_smoothing_rms_deviation_is_the_noise_across_the_path() -> None:
    noisy = noisy_circle(1e-3, seed=2)
    fit = smooth_points(noisy, True)
    # across a space curve the noise has two of its three components
    assert fit.rms_deviation == pytest.approx(math.sqrt(2.0) * 1e-3, rel=0.2)
    assert fit.rms_deviation == pytest.approx(
        float(np.sqrt(np.mean(np.sum((fit.points - noisy) ** 2, axis=1)))), rel=1e-12
    )


@pytest.mark.parametrize("name", ["ellipse", "flower", "sine", "circle", "chair"])
def test_smoothing_clean_points_costs_no_accuracy(name: str) -> None:
    clean = preset(name)
    smoothed = Path.from_points(clean.points, closed=clean.closed, noise=None)
    scale = float(np.max(clean.curvature))
    np.testing.assert_allclose(smoothed.curvature, clean.curvature, rtol=0, atol=1e-6 * scale)
    np.testing.assert_allclose(smoothed.points, clean.points, rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", PRESET_NAMES)
def test_presets_are_not_smoothed(name: str) -> None:
    assert preset(name).smoothing is None
    assert load_path(name).smoothing is None


def test_unresolvable_curvature_warns(caplog: pytest.LogCaptureFixture) -> None:
    noisy = noisy_circle(1e-2, n=100, radius=0.2, seed=4)
    with caplog.at_level(logging.WARNING, logger="mmqp.path.smoothing"):
        Path.from_points(noisy, noise=None)
    assert "not resolvable" in caplog.text
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="mmqp.path.smoothing"):
        Path.from_points(noisy_circle(1e-3), noise=None)
    assert "not resolvable" not in caplog.text


@pytest.mark.parametrize("bad", [-1e-3, float("nan"), "loud", True])
def test_bad_noise_is_one_clear_error(bad) -> None:
    with pytest.raises(PathError, match=r"noise = .* is not accepted; accepted: a number >= 0"):
        Path.from_points(noisy_circle(1e-3, n=50), noise=bad)


# ------------------------------------------------------------ uneven sampling


def ellipse_points(t: np.ndarray, a: float = 2.0, b: float = 1.2) -> np.ndarray:
    return np.column_stack((3.0 + a * np.cos(t), 3.0 + b * np.sin(t), np.full_like(t, HEIGHT)))


def ellipse_curvature(t: np.ndarray, a: float = 2.0, b: float = 1.2) -> np.ndarray:
    return a * b / (a**2 * np.sin(t) ** 2 + b**2 * np.cos(t) ** 2) ** 1.5


def uneven_angles(n: int, depth: float = 0.6) -> np.ndarray:
    """Angles over a loop from the end of the long axis, sparsest at the start/end (ratio 4)."""
    u = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return 0.5 * math.pi + u + depth * np.sin(u)


@pytest.mark.parametrize("reader", ["points", "file"])
def test_clean_uneven_loop_is_closed_and_accurate(reader: str, tmp_path: FilePath) -> None:
    t = uneven_angles(600)
    points = ellipse_points(t)
    chords = np.linalg.norm(np.diff(points, axis=0), axis=1)
    gap = np.linalg.norm(points[0] - points[-1])
    assert gap > 1.5 * np.median(chords)  # what a median-chord rule took for open
    if reader == "points":
        path = Path.from_points(points)
    else:
        file = tmp_path / "loop.csv"
        np.savetxt(file, points, delimiter=",", fmt="%.9f")
        path = Path.from_file(file)  # smoothed by default, noise estimated
    assert path.closed
    assert np.max(relative_errors(path, ellipse_curvature(t))) < 0.005


def flower(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r = 2.0 + 0.35 * np.cos(5 * t)
    dr = -1.75 * np.sin(5 * t)
    ddr = -8.75 * np.cos(5 * t)
    exact = np.abs(r**2 + 2 * dr**2 - r * ddr) / (r**2 + dr**2) ** 1.5
    return np.column_stack((r * np.cos(t), r * np.sin(t), np.full_like(t, HEIGHT))), exact


def test_curvature_is_second_order_on_randomly_uneven_steps() -> None:
    """Doubling the points on random steps divides the error by about 4 (not 2)."""
    rng = np.random.default_rng(11)
    errors = []
    for n in (500, 1000, 2000, 4000):
        points, _ = flower(np.sort(rng.uniform(0.0, 2.0 * math.pi, n)))
        path = Path.from_points(points, closed=True)  # (may merge a near-duplicate or two)
        _, exact = flower(np.arctan2(path.points[:, 1], path.points[:, 0]))
        errors.append(float(np.median(np.abs(path.curvature_xy - exact))))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all(ratios > 3.0), ratios


def test_near_duplicates_are_merged(caplog: pytest.LogCaptureFixture) -> None:
    t = np.linspace(0.0, 2.0 * math.pi, 1000, endpoint=False)
    points = ellipse_points(t)
    twins = points[::50] + np.array([0.35e-6, 0.0, 0.0])  # a CSV's rounding
    doubled = np.insert(points, np.arange(0, 1000, 50) + 1, twins, axis=0)
    with caplog.at_level(logging.WARNING, logger="mmqp.path.pointset"):
        path = Path.from_points(doubled)
    assert "merged 20 near-duplicate" in caplog.text
    assert len(path) == 1000
    # 0.44 % at the merged points, whose means sit 0.18 µm off the curve (170 1/m unmerged)
    assert np.max(relative_errors(path, ellipse_curvature(t))) < 1e-2


def test_graded_sampling_is_not_merged() -> None:
    t = 2.0 * math.pi * np.linspace(0.0, 1.0, 400, endpoint=False) ** 3
    assert len(Path.from_points(ellipse_points(t), closed=True)) == 400


# -------------------------------------------------------- closed / open option


def test_closed_override_and_options(tmp_path: FilePath) -> None:
    loop = ellipse_points(np.linspace(0.0, 2.0 * math.pi, 300, endpoint=False))
    file = tmp_path / "loop.csv"
    np.savetxt(file, loop, delimiter=",")
    assert load_path(str(file)).closed
    assert not load_path(str(file), closed=False).closed
    open_arc = loop[:200]
    assert not Path.from_points(open_arc).closed
    assert Path.from_points(open_arc, closed=True).closed
    assert not load_path("circle", closed=False).closed  # a preset can be opened too

    toml = tmp_path / "s.toml"
    toml.write_text(f'[path]\nfile = "{file}"\nclosed = false\nnoise = 0.0005\n')
    scenario = load_scenario(toml)
    assert scenario.path_closed is False and scenario.path_noise == 0.0005
    toml.write_text('[path]\nclosed = "auto"\nnoise = "auto"\n')
    scenario = load_scenario(toml)
    assert scenario.path_closed is None and scenario.path_noise is None
    with pytest.raises(ConfigError, match=r"closed = .* is not accepted; accepted: true, false"):
        Scenario(path_closed="sometimes")
    with pytest.raises(ConfigError, match=r"path_noise = -1.0 is not accepted"):
        Scenario(path_noise=-1.0)


def test_closed_and_noise_flags(capsys: pytest.CaptureFixture[str]) -> None:
    from mmqp.cli import build_parser
    from mmqp.cli._shared import scenario_overrides

    parser = build_parser()
    args = parser.parse_args(["run", "--open", "--path-noise", "auto"])
    assert scenario_overrides(args) == {"path_closed": False, "path_noise": None}
    args = parser.parse_args(["run", "--closed", "--path-noise", "0.001"])
    assert scenario_overrides(args) == {"path_closed": True, "path_noise": 0.001}
    assert main(["run", "--path-noise", "-2", "--no-progress"]) == 2
    assert "path_noise = -2.0 is not accepted" in capsys.readouterr().err


# ------------------------------------------------------------------ open ends


def helix(turns: float = 0.5, n: int = 400) -> np.ndarray:
    t = np.linspace(0.0, 2.0 * math.pi * turns, n)
    return np.column_stack((3.0 + np.cos(t), 3.0 + np.sin(t), 0.5 + 0.05 * t))


@pytest.mark.slow
def test_open_path_end_is_approached_not_overshot(tmp_path: FilePath) -> None:
    file = tmp_path / "helix.csv"
    np.savetxt(file, helix(), delimiter=",")
    run = simulate(Scenario(path=str(file), plant="kinematic", distance=None, duration=60.0))
    assert run.summary.status == "end-of-path"
    err = np.linalg.norm(run["h_d"] - run["h"], axis=1)
    # the last tick, after the step that lands on the end, is an ordinary tick
    assert err[-1] <= 2.0 * np.max(err[:-1])
    assert run.summary.max_error < 5e-4
    assert run["s_d"][-1] == pytest.approx(load_path(str(file)).length, abs=1e-3)
    assert run.summary.laps is None
    assert run.summary.path_noise is not None


@pytest.mark.slow
def test_run_on_a_noisy_recorded_circle(tmp_path: FilePath, capsys) -> None:
    """`mmqp run` on a measured circle moves at the ROC law's speed for its true curvature."""
    file = tmp_path / "recorded.csv"
    np.savetxt(file, noisy_circle(1e-3, seed=9), delimiter=",", header="x,y,z", comments="")
    out = tmp_path / "run"
    argv = ["run", "--path", str(file), "--plant", "kinematic", "--distance", "3", "--no-progress"]
    assert main([*argv, "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "path noise" in text and "laps" in text
    noisy = load_run(out)
    clean_file = tmp_path / "clean.csv"
    np.savetxt(clean_file, noisy_circle(0.0), delimiter=",")
    clean = simulate(Scenario(path=str(clean_file), plant="kinematic", distance=3.0))
    # the ROC law v_max/(1 + k tanh Γ) at Γ = 1/1.5 1/m (it would sit near v_max/2 at Γ ≈ 76)
    assert np.mean(noisy["v_d"]) == pytest.approx(np.mean(clean["v_d"]), rel=0.01)
    assert np.mean(clean["v_d"]) == pytest.approx(0.5 / (1.0 + math.tanh(1.0 / RADIUS)), rel=0.01)
    assert noisy.summary.path_noise == pytest.approx(1e-3, rel=0.15)


@pytest.mark.parametrize(("name", "tolerance"), [("circle", 1e-9), ("line", 1e-9), ("chair", 1e-4)])
def test_uniformly_sampled_presets_keep_the_three_point_curvature(name, tolerance) -> None:
    """On equal steps p'' is the three-point formula (the unevenness term is 0).

    The chair's chords differ by round-off except at its 16 line-arc junctions,
    where the curvature jumps and the two differ by 1e-5 relative.
    """
    path = preset(name)
    p = np.asarray(path.points)
    if path.closed:
        prev, nxt, cur = np.roll(p, 1, axis=0), np.roll(p, -1, axis=0), p
    else:
        prev, cur, nxt = p[:-2], p[1:-1], p[2:]
    hm = np.linalg.norm(cur - prev, axis=1)[:, None]
    hp = np.linalg.norm(nxt - cur, axis=1)[:, None]
    d1 = hm / (hp * (hm + hp)) * (nxt - cur) - hp / (hm * (hm + hp)) * (prev - cur)
    d2 = 2.0 * ((prev - cur) / (hm * (hm + hp)) + (nxt - cur) / (hp * (hm + hp)))
    three_point = np.linalg.norm(np.cross(d1, d2), axis=1) / np.linalg.norm(d1, axis=1) ** 3
    inner = path.curvature if path.closed else path.curvature[1:-1]
    scale = max(float(np.max(three_point)), 1e-300)
    expected = np.where(inner == 0.0, 0.0, three_point)
    np.testing.assert_allclose(inner, expected, rtol=0, atol=tolerance * scale)
