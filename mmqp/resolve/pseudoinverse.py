"""The closed-form law of eq. (11): minimum norm plus a null-space term.

    v_c = J⁺ b + (I − J⁺ J) v0,        J⁺ = Jᵀ (J Jᵀ)⁻¹

computed as ``v0 + J⁺ (b − J v0)``, which is the same expression rearranged
(one solve of the m × m system J Jᵀ x = b − J v0 by Cholesky instead of two
products with J⁺). With weights W = diag(w) the weighted pseudo-inverse
J⁺_W = W⁻¹ Jᵀ (J W⁻¹ Jᵀ)⁻¹ replaces J⁺: it minimises ½ (v − v0)ᵀ W (v − v0)
subject to J v = b, so a large w_i makes component i costly (the paper's energy
criterion ii: platform motion costlier than arm motion). W = I is eq. (11).

Damped least squares (optional, off by default): near a singularity the smallest
singular value σ_min of J W^{-1/2} falls below ``singular_threshold`` ε and
J Jᵀ is replaced by J Jᵀ + λ² I with λ² = damping² · (1 − (σ_min/ε)²), which
is zero at σ_min = ε and grows smoothly to damping² at σ_min = 0 (Nakamura &
Hanafusa's variable damping). The task is then met only approximately.

Velocity-command saturation (the paper's "minimum norm kinematic controller
with saturation of velocity commands"): when a component exceeds its limit the
whole command is scaled by one factor, c = min_i(limit_i / |v_i|) < 1, so the
direction of v, and hence of the end-effector velocity J v, is kept and only
its magnitude shrinks. For asymmetric bounds the limit of a component is the
bound on its side; a component whose bound excludes zero cannot be met by
scaling and is clipped after the scaling (reported as ``"clipped"``).
"""

from __future__ import annotations

import functools
import math
import time
from typing import TYPE_CHECKING

import numpy as np
from scipy.linalg.lapack import dposv

from ..checks import check_number, reject
from ..limits.box import Bounds
from .base import Resolution, Resolver, Status

if TYPE_CHECKING:
    from ..robot.robot import Robot
    from ..scenario import Scenario

__all__ = ["PseudoInverse", "from_scenario"]


def from_scenario(scenario: Scenario, robot: Robot) -> PseudoInverse:
    """Eq. (11) with the scenario's weighting, damping and saturation (registered as ``pinv``)."""
    from .weights import scenario_weights

    return PseudoInverse(
        weights=scenario_weights(scenario, robot),
        damping=scenario.damping,
        saturate=scenario.saturate,
    )


class PseudoInverse(Resolver):
    """Eq. (11), optionally weighted, damped near singularities and saturated.

    Args:
        weights: (n,) positive diagonal of W, or None for W = I (eq. 11 exactly).
        damping: Largest damping λ_max [same unit as J] used near singularities;
            0 (default) disables damping.
        singular_threshold: σ_min below which damping starts (only with damping > 0).
        saturate: Scale the command into the bounds (the paper's saturation).
    """

    name = "pinv"

    def __init__(
        self,
        weights: np.ndarray | None = None,
        damping: float = 0.0,
        singular_threshold: float = 0.05,
        saturate: bool = True,
    ) -> None:
        if weights is not None:
            weights = np.asarray(weights, dtype=float)
            if weights.ndim != 1 or not np.all(np.isfinite(weights) & (weights > 0)):
                raise reject("weights", weights.tolist(), "a (n,) array of finite numbers > 0")
        for key, value in (("damping", damping), ("singular_threshold", singular_threshold)):
            check_number(key, value, 0.0)
        if damping > 0 and singular_threshold <= 0:
            raise reject("singular_threshold", singular_threshold, "a number > 0 when damping > 0")
        self.weights = weights
        self._winv = None if weights is None else 1.0 / weights
        self.damping = float(damping)
        self.singular_threshold = float(singular_threshold)
        self.saturate = bool(saturate)

    def project(self, J: np.ndarray, b: np.ndarray, v0: np.ndarray) -> np.ndarray:
        """Return the unsaturated law v0 + J⁺_W (b − J v0) (n,) for J (m, n), b (m,), v0 (n,)."""
        r = b - J @ v0
        JW = J.T if self._winv is None else J.T * self._winv[:, None]
        A = J @ JW
        if self.damping > 0:
            A = A + self._damping_sq(A) * np.eye(A.shape[0])
        _, x, info = dposv(A, r)
        if info != 0:
            # J Jᵀ is singular (a rank-deficient J): fall back to the least-squares solution.
            x = np.linalg.lstsq(A, r, rcond=None)[0]
        return v0 + JW @ x

    def _damping_sq(self, A: np.ndarray) -> float:
        sigma_min = math.sqrt(max(float(np.linalg.eigvalsh(A)[0]), 0.0))
        eps = self.singular_threshold
        if sigma_min >= eps:
            return 0.0
        return self.damping**2 * (1.0 - (sigma_min / eps) ** 2)

    def solve(
        self, J: np.ndarray, b: np.ndarray, v0: np.ndarray, bounds: Bounds | None = None
    ) -> Resolution:
        """Resolve one tick (see the module docstring for the law and the saturation)."""
        t0 = time.perf_counter()
        v = self.project(J, b, v0)
        if bounds is not None and self.saturate:
            v, active, status = _saturate(v, bounds)
        else:
            active, status = _nothing_active(v.shape[0]), Status.OK
        return Resolution(v, active, None, time.perf_counter() - t0, status)


@functools.lru_cache(maxsize=8)
def _nothing_active(n: int) -> np.ndarray:
    """A read-only (n,) all-False flag array, shared by every tick."""
    flags = np.zeros(n, dtype=bool)
    flags.flags.writeable = False
    return flags


def _saturate(v: np.ndarray, bounds: Bounds) -> tuple[np.ndarray, np.ndarray, Status]:
    """Scale v (n,) by one factor into the box; return it, the limiting flags and a status."""
    lower, upper = bounds.lower, bounds.upper
    inside = (v >= lower) & (v <= upper)
    if inside.all():
        return v, _nothing_active(v.shape[0]), Status.OK
    with np.errstate(divide="ignore", invalid="ignore"):
        limit = np.where(v > 0, upper, lower)
        ratio = np.where(v != 0, limit / v, np.inf)
    scalable = ratio > 0  # the bound on v's side admits a smaller step in v's direction
    factor = float(np.min(np.where(scalable & ~inside, ratio, np.inf)))
    if not math.isfinite(factor):
        factor = 1.0
    scaled = v * min(factor, 1.0)
    active = ~inside
    clipped = np.clip(scaled, lower, upper)
    status = Status.SATURATED if np.array_equal(clipped, scaled) else Status.CLIPPED
    return clipped, active, status
