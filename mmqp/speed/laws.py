"""The speed laws this package ships: constant and the paper's ROC law.

The kinematic reference of eq. (6)–(7) feeds forward ``v_d · t̂``, the desired
speed along the unit tangent of the path at the nearest point. Two laws ship
here:

* :class:`ConstantSpeed`: v_d = v_max.
* :class:`CurvatureSpeed`: the paper's law of §4.1.2, v_d = v_max / (1 + k·tanh Γ),
  with Γ the *curvature* [1/m] of the path at the nearest point (the paper calls
  Γ a radius of curvature, but its formula is the curvature), so the robot slows
  down where the path bends.

Two more, ``energy`` (:mod:`mmqp.speed.energy.law`) and its online variant
``energy-online`` (:mod:`mmqp.speed.energy.online`), are in
:mod:`mmqp.speed.energy`. :mod:`mmqp.speed.base` has the interface and the
registry, :data:`~mmqp.speed.base.SPEED_LAWS`, that names all four
(:func:`make_constant_law`, :func:`make_roc_law` are the factories of these two).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ..checks import check_choice, check_number
from .base import SpeedLaw

if TYPE_CHECKING:
    from ..scenario import Scenario

__all__ = [
    "SPEED_LAW_NAMES",
    "ConstantSpeed",
    "CurvatureSpeed",
    "make_constant_law",
    "make_roc_law",
    "make_speed_law",
]

#: The laws this package ships (accepted by :func:`make_speed_law`).
SPEED_LAW_NAMES = ("constant", "roc")


@dataclass(frozen=True)
class ConstantSpeed(SpeedLaw):
    """v_d = v_max everywhere.

    Attributes:
        v_max: Desired speed [m/s], > 0.
    """

    v_max: float

    def __post_init__(self) -> None:
        check_number("v_max", self.v_max, 0, low_open=True, unit="m/s")

    def __call__(self, curvature: float) -> float:
        """Return v_max [m/s] whatever the curvature [1/m]."""
        return self.v_max


@dataclass(frozen=True)
class CurvatureSpeed(SpeedLaw):
    """The paper's radius-of-curvature (ROC) law: v_d = v_max / (1 + k·tanh Γ).

    Attributes:
        v_max: Speed on straight stretches [m/s], > 0.
        k: Dimensionless slow-down gain, ≥ 0; in a tight curve (tanh Γ → 1)
            the speed tends to v_max / (1 + k).
    """

    v_max: float
    k: float = 1.0

    def __post_init__(self) -> None:
        check_number("v_max", self.v_max, 0, low_open=True, unit="m/s")
        check_number("k", self.k, 0)

    def __call__(self, curvature: float) -> float:
        """Return v_d [m/s] at curvature Γ [1/m] (Γ ≥ 0)."""
        return self.v_max / (1.0 + self.k * math.tanh(curvature))


def make_speed_law(name: str, v_max: float, k: float = 1.0) -> SpeedLaw:
    """Build a speed law by name: ``"constant"`` or ``"roc"`` (the paper's curvature law).

    Raises:
        ParameterError: Unknown name or out-of-range parameter.
    """
    check_choice("speed_law", name, SPEED_LAW_NAMES)
    if name == "constant":
        return ConstantSpeed(v_max)
    return CurvatureSpeed(v_max, k)


def make_constant_law(scenario: Scenario) -> SpeedLaw:
    """v_max everywhere."""
    return ConstantSpeed(scenario.v_max)


def make_roc_law(scenario: Scenario) -> SpeedLaw:
    """v_max/(1 + k tanh(curvature)): the paper's law, slower in curves."""
    return CurvatureSpeed(scenario.v_max, scenario.k)
