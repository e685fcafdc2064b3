"""The power model behind the energy speed law, and its least-squares fit.

The electrical power the robot draws while its end effector moves along the
path at speed v [m/s], on a stretch of curvature Γ [1/m], accelerating at
a [m/s²], is modelled as

    P(v, Γ, a) = p0 + c1·v + c2·v² + d1·|Γ|·v + d2·Γ²·v² + m·max(a, 0)·v   [W]

* ``p0``: the time-proportional draw (servo standby, electronics, holding the
  arm against gravity) [W];
* ``c1·v``: losses proportional to speed (Coulomb friction, rolling) [W];
* ``c2·v²``: losses quadratic in speed (viscous friction, copper) [W];
* ``d1·|Γ|·v``, ``d2·Γ²·v²``: turning losses, linear and quadratic in the
  yaw rate ω = Γ·v of a skid-steer base [W];
* ``m·max(a, 0)·v``: the kinetic energy put in while speeding up, booked as
  lost (the servos do not regenerate by default) [W].

The energy per metre is then P/v = p0/v + c1 + c2·v + d1·|Γ| + d2·Γ²·v
(+ m·a when speeding up), whose minimum on a stretch of constant curvature
is at v* = √(p0 / (c2 + d2·Γ²)).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...errors import MmqpError

__all__ = [
    "FIT_TERMS",
    "MIN_SPEEDS",
    "FitResult",
    "IdentificationError",
    "PowerSample",
    "SpeedPowerModel",
    "fit_power_model",
]

#: Names of the fitted coefficients, in the order of the design matrix's columns.
FIT_TERMS = ("p0", "c1", "c2", "d1", "d2")

#: Fewest distinct speeds (rounded to 1 cm/s) a fit needs on the straight line.
MIN_SPEEDS = 3

#: Largest accepted condition number of the column-scaled design matrix.
MAX_CONDITION = 1e8

#: Two speeds closer than this count as one for the excitation check [m/s].
SPEED_RESOLUTION = 0.01

#: Two curvatures closer than this count as one for the excitation check [1/m].
CURVATURE_RESOLUTION = 1e-3


class IdentificationError(MmqpError):
    """The power model cannot be identified (too little excitation, a singular fit)."""


class PowerSample(NamedTuple):
    """One steady-state measurement.

    Attributes:
        v: Mean end-effector speed along the path [m/s], > 0.
        curvature: Curvature of the stretch [1/m], ≥ 0.
        power: Mean bus power over the stretch [W].
    """

    v: float
    curvature: float
    power: float


@dataclass(frozen=True)
class SpeedPowerModel:
    """P(v, Γ, a) of the module docstring.

    Attributes:
        p0: Constant draw [W].
        c1: Speed-linear loss [W·s/m].
        c2: Speed-quadratic loss [W·s²/m²].
        d1: Turning loss linear in yaw rate [W·s/rad].
        d2: Turning loss quadratic in yaw rate [W·s²/rad²].
        mass: Effective mass whose kinetic energy speeding up costs [kg].
    """

    p0: float
    c1: float
    c2: float
    d1: float = 0.0
    d2: float = 0.0
    mass: float = 0.0

    def power(
        self,
        v: NDArray[np.float64] | float,
        curvature: NDArray[np.float64] | float,
        accel: NDArray[np.float64] | float = 0.0,
    ) -> NDArray[np.float64]:
        """Return P [W] at speeds v [m/s], curvatures Γ [1/m] and accelerations a [m/s²].

        The arguments broadcast against each other (any shapes NumPy accepts).
        """
        v = np.asarray(v, dtype=float)
        g = np.abs(np.asarray(curvature, dtype=float))
        a = np.maximum(np.asarray(accel, dtype=float), 0.0)
        return (
            self.p0
            + self.c1 * v
            + self.c2 * v * v
            + self.d1 * g * v
            + self.d2 * (g * v) ** 2
            + self.mass * a * v
        )

    def cruise_speed(self, curvature: float = 0.0) -> float:
        """Return the speed [m/s] minimising energy per metre at a constant curvature [1/m].

        ``inf`` when the quadratic terms do not grow (no finite optimum).
        """
        quad = self.c2 + self.d2 * curvature * curvature
        if quad <= 0.0 or self.p0 <= 0.0:
            return math.inf
        return math.sqrt(self.p0 / quad)

    def to_dict(self) -> dict[str, float]:
        """Return the coefficients as a JSON-ready dict."""
        return {
            "p0": self.p0,
            "c1": self.c1,
            "c2": self.c2,
            "d1": self.d1,
            "d2": self.d2,
            "mass": self.mass,
        }


class FitResult(NamedTuple):
    """A fitted power model and how well it fits.

    Attributes:
        model: The coefficients (``mass`` as given to the fit).
        rms_residual: RMS of measured minus modelled power over the samples [W].
        max_residual: Largest |measured − modelled| power [W].
        samples: How many samples the fit used.
    """

    model: SpeedPowerModel
    rms_residual: float
    max_residual: float
    samples: int


def _design(v: NDArray[np.float64], g: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the (n, 5) design matrix of the terms in :data:`FIT_TERMS`."""
    return np.column_stack((np.ones_like(v), v, v * v, g * v, (g * v) ** 2))


def _check_excitation(v: NDArray[np.float64], g: NDArray[np.float64]) -> None:
    """Raise IdentificationError unless the samples can separate every term."""
    straight = np.abs(g) < CURVATURE_RESOLUTION
    speeds = np.unique(np.round(v[straight] / SPEED_RESOLUTION))
    curves = np.unique(np.round(g[~straight] / CURVATURE_RESOLUTION))
    if speeds.size < MIN_SPEEDS or curves.size < 2:
        raise IdentificationError(
            f"identification runs = {speeds.size} speeds on a line and {curves.size} "
            f"curvatures is not accepted; accepted: at least {MIN_SPEEDS} speeds and 2 "
            "curvatures (too little excitation)"
        )


def fit_power_model(samples: Sequence[PowerSample], *, mass: float = 0.0) -> FitResult:
    """Fit p0, c1, c2, d1, d2 to steady-state samples by linear least squares.

    Args:
        samples: Measurements at constant speed; at least :data:`MIN_SPEEDS`
            distinct speeds on a straight line and 2 distinct curvatures.
        mass: Effective mass [kg] of the acceleration term (not fitted: steady
            runs do not excite it).

    Raises:
        IdentificationError: Too few or non-finite samples, or a singular fit.
    """
    data = np.array([tuple(x) for x in samples], dtype=float).reshape(-1, 3)
    if not np.all(np.isfinite(data)) or np.any(data[:, 0] <= 0.0):
        raise IdentificationError(
            f"power samples = {data.shape[0]} rows with non-finite values or speeds <= 0 is "
            "not accepted; accepted: finite values with speeds > 0 m/s"
        )
    v, g, p = data[:, 0], np.abs(data[:, 1]), data[:, 2]
    _check_excitation(v, g)
    A = _design(v, g)
    scale = np.linalg.norm(A, axis=0)
    cond = np.linalg.cond(A / scale)
    if not np.isfinite(cond) or cond > MAX_CONDITION:
        raise IdentificationError(
            f"power model fit condition number = {cond:.3g} is not accepted; accepted: "
            f"at most {MAX_CONDITION:.0e} (the samples do not separate the terms)"
        )
    coef = np.linalg.lstsq(A / scale, p, rcond=None)[0] / scale
    residual = p - A @ coef
    p0, c1, c2, d1, d2 = (float(c) for c in coef)
    model = SpeedPowerModel(p0, c1, c2, d1, d2, mass=float(mass))
    return FitResult(
        model,
        float(np.sqrt(np.mean(residual**2))),
        float(np.max(np.abs(residual))),
        int(v.size),
    )
