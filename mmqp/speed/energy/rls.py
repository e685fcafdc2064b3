"""Recursive least squares with forgetting that keeps its prior where the data say nothing.

The estimate after k updates minimises

    Σ_i λ^(k−i) (y_i − φ_iᵀθ)² / σ²  +  (θ − θ₀)ᵀ R₀ (θ − θ₀)

with φ_i (n,) the regressors, y_i the measurements, λ ∈ (0, 1] the forgetting
factor, σ the measurement noise and R₀ = diag(1/s_j²) the prior's information
(s_j its standard deviation per coefficient). Only the data term is forgotten;
the prior term is not. That is the "regularised" (or "stabilised") form of
exponential forgetting: in a direction the data never excite (a constant speed
on a straight line says nothing about c1 and c2 separately), plain RLS with
forgetting divides the covariance by λ every update and winds up without
bound; here the information matrix stays ≥ R₀, so the covariance stays
≤ R₀⁻¹ and the estimate keeps the prior there.

**Noise.** σ is not assumed: each sample is weighted by 1/σ_k² with σ_k² the
forgetting-weighted mean of the squared innovations e = y − φᵀθ (the
residual before the update), at least the given floor σ_min². When the model
fits the data poorly (a path whose transients the model leaves out), σ_k
grows and the prior keeps more weight in the directions the data excite
weakly; the well-excited combinations still follow the data.

It is recursive in information form: the data's information S and its
moment r are updated in O(n²) per sample (S ← λS + φφᵀ/σ_k², r ← λr + φy/σ_k²)
and the estimate is θ = θ₀ + (S + R₀)⁻¹ (r − S θ₀), one n × n Cholesky
solve (n = 5 here: microseconds).

Precisely, for any direction u with S u = 0, uᵀ R₀ (θ − θ₀) = 0: the estimate
differs from the prior only in the directions the data excite, measured in
the prior's metric.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ...checks import check_number
from ...errors import ParameterError

__all__ = ["EXCITED", "RecursiveFit"]

#: A direction counts as excited once the data's information along it is at
#: least this multiple of the prior's (the data outweigh the prior there).
EXCITED = 1.0


class RecursiveFit:
    """Exponentially forgetting least squares regularised toward a prior (module docstring).

    Args:
        prior: (n,) prior coefficients θ₀.
        prior_std: (n,) prior standard deviations s_j, > 0 (units of θ).
        forgetting: λ in (0, 1]; 1 never forgets (memory about 1/(1 − λ) updates).
        noise: Least measurement noise σ_min [units of y], > 0 (module docstring).

    Raises:
        ParameterError: A non-finite prior, a non-positive deviation or noise,
            or λ outside (0, 1].
    """

    def __init__(
        self,
        prior: NDArray[np.float64],
        prior_std: NDArray[np.float64],
        *,
        forgetting: float,
        noise: float,
    ) -> None:
        prior = np.array(prior, dtype=float)
        std = np.array(prior_std, dtype=float)
        if prior.ndim != 1 or std.shape != prior.shape or not np.all(np.isfinite(prior)):
            raise ParameterError(
                f"prior = {prior.tolist()} is not accepted; accepted: a finite vector with one "
                "standard deviation per entry"
            )
        if not np.all(np.isfinite(std)) or np.any(std <= 0.0):
            raise ParameterError(
                f"prior_std = {std.tolist()} is not accepted; accepted: finite numbers > 0"
            )
        check_number("forgetting", forgetting, 0.0, 1.0, low_open=True)
        check_number("noise", noise, 0.0, low_open=True)
        self._prior = prior
        self._info0 = np.diag(1.0 / std**2)
        self._scale = std  # R₀^(-1/2), for the excitation measure
        self._lambda = float(forgetting)
        self._floor = float(noise) ** 2
        self._variance = self._floor
        n = prior.size
        self._S = np.zeros((n, n))
        self._r = np.zeros(n)
        self._theta = prior.copy()
        self.updates = 0

    @property
    def prior(self) -> NDArray[np.float64]:
        """(n,) the prior coefficients θ₀ (a copy)."""
        return self._prior.copy()

    @property
    def theta(self) -> NDArray[np.float64]:
        """(n,) the current estimate θ (a copy)."""
        return self._theta.copy()

    @property
    def noise(self) -> float:
        """The current noise estimate σ_k (at least the floor) [units of y]."""
        return float(np.sqrt(max(self._variance, self._floor)))

    @property
    def covariance(self) -> NDArray[np.float64]:
        """(n, n) the estimate's covariance (S + R₀)⁻¹, bounded by R₀⁻¹."""
        return np.asarray(np.linalg.inv(self._S + self._info0), dtype=np.float64)

    def update(self, phi: NDArray[np.float64], y: float) -> NDArray[np.float64]:
        """Add one measurement y = φᵀθ + noise and return the new estimate (n,).

        A non-finite φ or y is skipped (the estimate is returned unchanged).
        """
        phi = np.asarray(phi, dtype=float)
        if phi.shape != self._prior.shape:
            raise ParameterError(
                f"regressor shape = {phi.shape} is not accepted; accepted: {self._prior.shape}"
            )
        if not (np.all(np.isfinite(phi)) and np.isfinite(y)):
            return self.theta
        lam = self._lambda
        innovation = float(y) - float(phi @ self._theta)
        self._variance = lam * self._variance + (1.0 - lam) * innovation**2
        if lam == 1.0:  # no forgetting: the running mean of the squared innovations
            self._variance += (innovation**2 - self._variance) / (self.updates + 1)
        w = 1.0 / max(self._variance, self._floor)
        self._S = lam * self._S + w * np.outer(phi, phi)
        self._r = lam * self._r + w * phi * float(y)
        rhs = self._r - self._S @ self._prior
        chol = np.linalg.cholesky(self._S + self._info0)
        self._theta = self._prior + np.linalg.solve(chol.T, np.linalg.solve(chol, rhs))
        self.updates += 1
        return self.theta

    def excitation(self) -> NDArray[np.float64]:
        """Return the (n,) ascending eigenvalues of the data's information over the prior's.

        The eigenvalues of R₀^(-1/2) S R₀^(-1/2): a direction with a value
        below :data:`EXCITED` is decided mostly by the prior.
        """
        scaled = self._scale[:, None] * self._S * self._scale[None, :]
        return np.linalg.eigvalsh(0.5 * (scaled + scaled.T))

    def excited_directions(self) -> NDArray[np.float64]:
        """Return the (k, n) orthonormal directions the data have excited.

        In prior-scaled coordinates (θ_j / s_j): the eigenvectors of
        :meth:`excitation` whose eigenvalue is at least :data:`EXCITED`.
        """
        scaled = self._scale[:, None] * self._S * self._scale[None, :]
        values, vectors = np.linalg.eigh(0.5 * (scaled + scaled.T))
        return vectors[:, values >= EXCITED].T

    def unexcited(self) -> int:
        """Return how many directions the data have not yet excited (see :meth:`excitation`)."""
        return int(np.count_nonzero(self.excitation() < EXCITED))
