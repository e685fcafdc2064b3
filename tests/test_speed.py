import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from mmqp.errors import ParameterError
from mmqp.speed import ConstantSpeed, CurvatureSpeed, make_speed_law


def test_constant_speed():
    assert ConstantSpeed(0.4)(0.0) == 0.4
    assert ConstantSpeed(0.4)(5.0) == 0.4


def test_roc_law_values():
    law = CurvatureSpeed(0.5, k=2.0)
    assert law(0.0) == 0.5
    assert law(0.7) == pytest.approx(0.5 / (1 + 2 * math.tanh(0.7)))
    assert law(1e6) == pytest.approx(0.5 / 3)


@given(a=st.floats(0, 50), b=st.floats(0, 50))
def test_roc_law_slows_down_where_curvature_grows(a, b):
    law = CurvatureSpeed(0.5, k=1.0)
    lo, hi = sorted((a, b))
    assert law(hi) <= law(lo) <= 0.5


def test_make_speed_law():
    assert isinstance(make_speed_law("roc", 0.5, 1.0), CurvatureSpeed)
    assert isinstance(make_speed_law("constant", 0.5), ConstantSpeed)
    message = r"speed_law = 'fast' is not accepted; accepted: one of constant, roc"
    with pytest.raises(ParameterError, match=message):
        make_speed_law("fast", 0.5)


@pytest.mark.parametrize("v", [0.0, -1.0, float("nan"), float("inf")])
def test_v_max_must_be_positive(v):
    message = r"v_max = .* is not accepted; accepted: a number > 0 \[m/s\]"
    with pytest.raises(ParameterError, match=message):
        ConstantSpeed(v)


def test_k_must_be_non_negative():
    with pytest.raises(ParameterError, match=r"k = -1 is not accepted"):
        CurvatureSpeed(0.5, k=-1)
