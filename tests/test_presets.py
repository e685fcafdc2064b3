"""Tests of mmqp.path.presets: every preset builds and has its documented shape."""

from __future__ import annotations

import math

import numpy as np
import pytest

import mmqp.path.presets as presets_module
from mmqp.errors import ParameterError, PathError, PresetNotFoundError
from mmqp.path import Path
from mmqp.path.presets import (
    CHAIR_FILLET_RADIUS,
    CHAIR_VERTICES,
    PRESET_DOCS,
    PRESET_NAMES,
    preset,
    preset_info,
)

HEIGHT_RANGE = (0.45, 0.75)  # the paper's range of end-effector heights [m]
HEIGHT_TOL = 1e-12
LENGTH_RTOL = 1e-4

EXPECTED = {
    # name: (closed, first point)
    "chair": (True, (0.75, 0.5, 0.6)),
    "circle": (True, (5.0, 3.0, 0.6)),
    "ellipse": (True, (3.25, 2.75, 0.6)),
    "flower": (True, (5.35, 3.0, 0.7)),
    "line": (False, (0.0, 0.0, 0.6)),
    "sine": (False, (0.0, 0.0, 0.6)),
}


def test_names_are_sorted_and_documented() -> None:
    assert isinstance(PRESET_NAMES, tuple)
    assert list(PRESET_NAMES) == sorted(PRESET_NAMES)
    assert set(PRESET_NAMES) == set(EXPECTED)
    assert set(PRESET_DOCS) == set(PRESET_NAMES)
    for name in PRESET_NAMES:
        assert len(PRESET_DOCS[name]) > 20
        assert preset_info(name).formula == PRESET_DOCS[name]
    with pytest.raises(TypeError):
        PRESET_DOCS["new"] = "x"  # type: ignore[index]


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_preset_builds_with_documented_shape(name: str) -> None:
    path = preset(name)
    info = preset_info(name)
    closed, first = EXPECTED[name]
    assert isinstance(path, Path)
    assert path.name == name
    assert path.closed is closed is info.closed
    assert len(path) == info.default_points
    np.testing.assert_allclose(path.points[0], first, atol=1e-12)
    assert path.length == pytest.approx(info.length, rel=LENGTH_RTOL)
    assert path.length <= info.length  # a polyline inscribed in the curve is shorter
    z = path.points[:, 2]
    assert z.min() >= HEIGHT_RANGE[0] - HEIGHT_TOL
    assert z.max() <= HEIGHT_RANGE[1] + HEIGHT_TOL
    assert np.all(np.isfinite(path.curvature))


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_points_option(name: str) -> None:
    path = preset(name, points=400)
    assert len(path) == 400
    assert path.length == pytest.approx(preset_info(name).length, rel=2e-3)


def test_sine_is_33_m_with_gentle_bends() -> None:
    path = preset("sine")
    assert 32.0 <= path.length <= 34.0
    assert 1.0 / path.curvature.max() >= 0.8
    assert 1.0 / path.curvature.max() == pytest.approx(1.40, abs=0.01)
    np.testing.assert_allclose(path.points[-1], [30.0, 0.0, 0.6], atol=1e-12)
    x = path.points[:, 0]
    k = 2 * math.pi / 6.0
    a = 0.65
    planar = a * k**2 * np.abs(np.sin(k * x)) / (1 + (a * k * np.cos(k * x)) ** 2) ** 1.5
    inner = slice(5, -5)
    np.testing.assert_allclose(path.curvature_xy[inner], planar[inner], rtol=0.01, atol=1e-3)


def test_flower_is_followable() -> None:
    path = preset("flower")
    assert 1.0 / path.curvature.max() >= 0.3
    assert 1.0 / path.curvature.max() == pytest.approx(0.362, abs=0.002)
    # the floor projection against the polar-curve formula
    t = np.linspace(0.0, 2 * math.pi, len(path), endpoint=False)
    r = 2.0 + 0.35 * np.cos(5 * t)
    dr = -1.75 * np.sin(5 * t)
    ddr = -8.75 * np.cos(5 * t)
    exact = np.abs(r**2 + 2 * dr**2 - r * ddr) / (r**2 + dr**2) ** 1.5
    # (an absolute floor where the curvature passes near 0 between waist and petal)
    np.testing.assert_allclose(path.curvature_xy, exact, rtol=0.01, atol=1e-4)
    # concave waists turn clockwise, petal tips counter-clockwise
    assert set(np.unique(path.direction_xy)) == {-1, 1}


def test_ellipse_turns_counter_clockwise() -> None:
    path = preset("ellipse")
    np.testing.assert_array_equal(path.direction_xy, 1)
    assert path.length == pytest.approx(12.8366, abs=1e-3)


def test_chair_geometry() -> None:
    path = preset("chair")
    xy = path.points[:, :2]
    np.testing.assert_array_equal(path.points[:, 2], 0.6)
    # every corner is cut by its fillet: nearest path point at r(√2 − 1) from it
    for vertex in CHAIR_VERTICES:
        gap = np.min(np.linalg.norm(xy - np.array(vertex), axis=1))
        assert gap == pytest.approx(CHAIR_FILLET_RADIUS * (math.sqrt(2) - 1), abs=2e-3)
    # straight lines have zero curvature, arcs 1/r
    assert np.mean(path.curvature == 0.0) > 0.7
    on_arc = path.curvature > 3.99  # (junction points of a line and an arc lie between)
    np.testing.assert_allclose(path.curvature[on_arc], 1 / CHAIR_FILLET_RADIUS, rtol=0.01)
    arc_share = 6 * CHAIR_FILLET_RADIUS * math.pi / 2 / path.length
    assert np.mean(on_arc) == pytest.approx(arc_share, abs=0.01)
    # five convex corners turn left, the concave one right
    assert set(np.unique(path.direction_xy)) == {-1, 0, 1}
    right = path.direction_xy == -1
    np.testing.assert_allclose(xy[right].mean(axis=0), [1.5 + 0.1, 1.5 + 0.1], atol=0.05)
    assert path.length == pytest.approx(14.0 - 6 * 0.25 * (2 - math.pi / 2), rel=LENGTH_RTOL)


def test_line_is_straight() -> None:
    path = preset("line")
    assert path.length == pytest.approx(10.0)
    np.testing.assert_array_equal(path.curvature, 0.0)
    np.testing.assert_array_equal(path.direction, 0)


def test_circle_curvature() -> None:
    path = preset("circle")
    np.testing.assert_allclose(path.curvature, 0.5, rtol=1e-4)
    np.testing.assert_array_equal(path.direction, 1)


def test_unknown_preset_lists_valid_names() -> None:
    with pytest.raises(
        PresetNotFoundError,
        match=r"preset = 'chiar' is not accepted; accepted: one of chair, circle, ellipse, flower",
    ) as info:
        preset("chiar")
    assert isinstance(info.value, PathError)
    with pytest.raises(
        PresetNotFoundError, match=r"preset = '' is not accepted; accepted: one of chair"
    ):
        preset_info("")


@pytest.mark.parametrize("points", [2, 0, -5, 3.5, True, "100"])
def test_bad_point_count(points: object) -> None:
    with pytest.raises(
        ParameterError,
        match=r"preset 'ellipse': points = .* is not accepted; accepted: an integer >= 3$",
    ):
        preset("ellipse", points=points)  # type: ignore[arg-type]


def test_chair_needs_enough_points() -> None:
    with pytest.raises(
        ParameterError, match=r"points = 20 is not accepted; accepted: an integer >= 24"
    ):
        preset("chair", points=20)
    assert len(preset("chair", points=24)) == 24


def test_public_names_resolve() -> None:
    assert list(presets_module.__all__) == sorted(presets_module.__all__)
    for name in presets_module.__all__:
        assert hasattr(presets_module, name)
