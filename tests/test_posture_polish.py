"""The q_dm search is well-posed: Newton's polish lands on one point whatever the start."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mmqp.secondary import search_posture
from mmqp.secondary.polish import difference_gradient, polish

#: A quartic bowl with one stiff and one nearly flat direction (curvatures 900 and 5e-4,
#: as the paper robot's q_dm cost), its minimum at X_STAR.
X_STAR = np.array([0.3, -0.2, 0.05])
CURVATURE = np.array([900.0, 1.0, 5e-4])


def bowl(x: np.ndarray) -> float:
    d = x - X_STAR
    return float(0.5 * np.sum(CURVATURE * d * d) + 0.1 * d[0] ** 4 + 0.01 * d[1] ** 3 * d[0])


LOWER, UPPER = np.full(3, -1.0), np.full(3, 1.0)


def test_difference_gradient_is_fourth_order_accurate():
    x = np.array([0.1, 0.2, -0.3])
    exact = np.array([np.cos(0.1), -2 * 0.2 * np.sin(0.2**2), -3 * 0.3**2])

    def f(y):
        return float(np.sin(y[0]) + np.cos(y[1] ** 2) - y[2] ** 3)

    assert np.abs(difference_gradient(f, x, 1e-3) - exact).max() < 1e-12


@given(st.lists(st.floats(-0.9, 0.9), min_size=3, max_size=3))
def test_polish_lands_on_the_minimum_from_any_nearby_start(start):
    x = polish(bowl, np.array(start), LOWER, UPPER)
    # the flat direction too: a quasi-Newton stop would leave it wherever it was
    assert np.abs(x - X_STAR).max() < 1e-9


def test_a_variable_pushed_against_its_bound_stays_there():
    lower = np.array([-1.0, -1.0, 0.2])  # the minimum's third coordinate (0.05) is outside
    x = polish(bowl, np.array([0.0, 0.0, 0.5]), lower, UPPER)
    assert x[2] == 0.2
    assert np.abs(x[:2] - X_STAR[:2]).max() < 1e-9


@pytest.mark.slow
def test_q_dm_does_not_jump_under_a_1e_12_change_of_height(paper):
    """Before the polish the paper robot's q_dm moved by up to 0.4 rad under this change."""
    a = search_posture(paper, 0.6)
    b = search_posture(paper, 0.6 + 1e-12)
    assert np.abs(a - b).max() < 1e-9
