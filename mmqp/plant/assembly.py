"""Compiled (numba) array work around the internal steps: one call each per segment or period.

With n ≈ 8 motors every NumPy operation of the plant step costs its dispatch (≈ 1 µs),
not its arithmetic; the segment's matrix, the base's arc and the period's records
each take a dozen or more of them. These functions are the same array expressions,
compiled and fused (numba; matrix products and the inverse still go to BLAS/LAPACK),
so each is one call:

* :func:`segment_matrix`: the reduction through S of Pinocchio's mass matrix and RNEA
  derivatives and the segment's step matrix of :class:`mmqp.plant.stepping.Segment`
  (the equations are in :meth:`mmqp.plant.Plant._segment`'s docstring);
* :func:`base_arc`: the base's exact arcs over a segment (:func:`mmqp.plant.stepping.advance`);
* :func:`period_records`: each internal step's acceleration, mid speed, motor friction
  and load torque (:class:`mmqp.plant.PlantStep`);
* :func:`ground_power`: the power the ground forces dissipate at each step's mid
  speed (:meth:`mmqp.plant.Plant._ground_power`: rolling resistance and the yaw
  moment through :func:`mmqp.plant.ground.yaw_factor`, the same expressions).

Compiled on first use and cached on disk (``cache=True``).
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np
from numba import njit

__all__ = ["GROUND_MODEL_CODES", "base_arc", "ground_power", "period_records", "segment_matrix"]

#: :func:`ground_power`'s code of each ground model's yaw factor: none, tanh, combined slip.
GROUND_MODEL_CODES = MappingProxyType({"none": 0, "kozlowski": 1, "slip": 1, "combined-slip": 2})

#: Index of ω in v = [u, ω, q̇_arm] (:data:`mmqp.plant.drive.YAW`).
_YAW = 1


@njit(cache=True, nogil=True)
def segment_matrix(
    M_upper: np.ndarray,
    d_dq: np.ndarray,
    d_dv: np.ndarray,
    tau: np.ndarray,
    S: np.ndarray,
    rotor_fix: np.ndarray,
    A: np.ndarray,
    A_inv: np.ndarray,
    kp: np.ndarray,
    b: np.ndarray,
    coulomb: np.ndarray,
    moment: float,
    v: np.ndarray,
    disturbance: np.ndarray,
    dt: float,
    eps: float,
    big: np.ndarray,
    implicit: np.ndarray,
    implicit0: np.ndarray,
) -> None:  # pragma: no cover  (compiled; exercised through Plant.step)
    """Fill the segment's step matrix ``big`` (n, 5n + 2) and its implicit terms (n,).

    Args:
        M_upper: (nv, nv) CRBA's mass matrix, upper triangle filled.
        d_dq: (nv, nv) ∂(C v + g)/∂q from Pinocchio's RNEA derivatives.
        d_dv: (nv, nv) ∂(C v + g)/∂v.
        tau: (nv,) C v + g (RNEA at zero acceleration).
        S: (nv, n) the no-side-slip map.
        rotor_fix: (n, n) the rotors' correction of M̄.
        A: (n, n) motor map.
        A_inv: (n, n) its inverse.
        kp: (n,) proportional gains [N·m·s/rad].
        b: (n,) viscous friction [N·m·s/rad].
        coulomb: (n,) Coulomb friction plus rolling resistance [N·m].
        moment: The turning-friction moment [N·m].
        v: (n,) velocity at the segment's start.
        disturbance: (n,) generalized disturbance.
        dt: Internal step [s].
        eps: The friction smoothing speed ω_ε [rad/s].
        big: (n, 5n + 2) output: the step matrix (:class:`mmqp.plant.stepping.Segment`).
        implicit: (n,) output: dt·diag(A M̄⁻¹ Aᵀ)·(τ_c + rolling)/ω_ε.
        implicit0: (n,) output: 1 + implicit.
    """
    n = A.shape[0]
    M = M_upper.copy()
    nv = M.shape[0]
    for i in range(nv):
        for j in range(i):
            M[i, j] = M[j, i]
    St = np.ascontiguousarray(S.T)
    M_bar = St @ M @ S + rotor_fix
    nle = St @ tau
    nle_dq = St @ d_dq @ S
    nle_dv = St @ d_dv @ S
    AM = A @ np.linalg.inv(M_bar)
    step = dt * (AM @ np.ascontiguousarray(A.T))
    for i in range(n):
        stiff = step[i, i] * coulomb[i] / eps
        implicit[i] = stiff
        implicit0[i] = 1.0 + stiff
    damping = dt * (AM @ nle_dv @ A_inv)
    position = dt * dt * (AM @ nle_dq @ A_inv)
    drift = dt * (AM @ (disturbance - nle + nle_dv @ v))
    for i in range(n):
        for c in range(n):
            s = step[i, c]
            big[i, c] = s
            big[i, n + c] = s * kp[c]
            big[i, 2 * n + c] = -s * b[c] - damping[i, c]
            big[i, 3 * n + c] = -s * coulomb[c]
            big[i, 4 * n + c] = -position[i, c]
        big[i, 5 * n] = -dt * moment * AM[i, _YAW]
        big[i, 5 * n + 1] = drift[i]


@njit(cache=True, nogil=True)
def base_arc(
    omega: np.ndarray, A_inv: np.ndarray, theta: float, dt: float, v_sum: np.ndarray
) -> tuple[float, float, float]:  # pragma: no cover  (compiled)
    """The base's motion over k internal steps of constant twist (exact arcs).

    Args:
        omega: (k, n) output speeds of each step [rad/s]; v = A⁻¹ ω.
        A_inv: (n, n) inverse motor map.
        theta: Heading at the start [rad].
        dt: Internal step [s].
        v_sum: (n,) output: Σ v over the steps.

    Returns:
        (dx, dy, dθ): the base's displacement [m] in the world and its turn [rad];
        each step is a chord of length 2 (u/ω) sin(ω dt/2) at the mid-step heading.
    """
    k, n = omega.shape
    v = omega @ np.ascontiguousarray(A_inv.T)
    for c in range(n):
        v_sum[c] = 0.0
    heading = 0.0
    dx = 0.0
    dy = 0.0
    for j in range(k):
        for c in range(n):
            v_sum[c] += v[j, c]
        turn = v[j, _YAW] * dt
        heading += turn
        half = 0.5 * turn
        chord = v[j, 0] * dt * (np.sin(half) / half if half != 0.0 else 1.0)
        middle = heading - half + theta
        dx += chord * np.cos(middle)
        dy += chord * np.sin(middle)
    return dx, dy, heading


@njit(cache=True, nogil=True)
def period_records(
    omega_start: np.ndarray,
    tau_m: np.ndarray,
    after: np.ndarray,
    J: np.ndarray,
    b: np.ndarray,
    tc: np.ndarray,
    eps: float,
    dt: float,
    alpha: np.ndarray,
    middle: np.ndarray,
    friction: np.ndarray,
    load: np.ndarray,
) -> None:  # pragma: no cover  (compiled)
    """Fill each step's α, mid speed, motor friction f and load torque τ = τ_m − J α − f.

    Args:
        omega_start: (n,) output speed before the first step [rad/s].
        tau_m: (k, n) motor torque held over each step [N·m].
        after: (k, n) output speed at the end of each step [rad/s].
        J: (n,) rotor inertia at the output [kg·m²].
        b: (n,) viscous friction [N·m·s/rad].
        tc: (n,) Coulomb friction [N·m].
        eps: Friction smoothing speed ω_ε [rad/s].
        dt: Internal step [s].
        alpha: (k, n) output: (ω_j − ω_j−1)/dt [rad/s²].
        middle: (k, n) output: (ω_j−1 + ω_j)/2 [rad/s].
        friction: (k, n) output: b·middle + τ_c·tanh(middle/ω_ε) [N·m].
        load: (k, n) output: τ_m − J·alpha − friction [N·m].
    """
    k, n = after.shape
    for j in range(k):
        for c in range(n):
            before = omega_start[c] if j == 0 else after[j - 1, c]
            a = (after[j, c] - before) / dt
            m = 0.5 * (before + after[j, c])
            f = b[c] * m + tc[c] * np.tanh(m / eps)
            alpha[j, c] = a
            middle[j, c] = m
            friction[j, c] = f
            load[j, c] = tau_m[j, c] - J[c] * a - f


@njit(cache=True, nogil=True)
def _shear(a: float, small: float) -> float:  # pragma: no cover  (compiled)
    """φ(a)/a of :func:`mmqp.plant.ground.shear_factor`, for one a ≥ 0."""
    if a < small:
        return 0.5 - a / 6.0 + a * a / 24.0
    return (a + np.expm1(-a)) / (a * a)


@njit(cache=True, nogil=True)
def ground_power(
    middle: np.ndarray,
    rolling: np.ndarray,
    moment: float,
    a_u: np.ndarray,
    a_w: np.ndarray,
    friction_speed: float,
    model: int,
    constants: tuple[float, float, float, float, float, float],
    out: np.ndarray,
) -> None:  # pragma: no cover  (compiled)
    """Fill out (k,) with the ground's power [W] at the (k, n) mid speeds ``middle``.

    P = Σ tanh(ω/ω_ε)·ω·rolling + moment·f(u, ω_z)·ω_z, u = A⁻¹[u] ω and ω_z =
    A⁻¹[ω] ω, f the ground model's yaw factor (:func:`mmqp.plant.ground.yaw_factor`).

    Args:
        middle: (k, n) output speeds [rad/s].
        rolling: (n,) rolling-resistance torque of each output [N·m].
        moment: Largest yaw moment of the ground [N·m].
        a_u: (n,) row of A⁻¹ giving the forward speed u [m/s].
        a_w: (n,) row of A⁻¹ giving the yaw rate [rad/s].
        friction_speed: Motor friction smoothing speed ω_ε [rad/s].
        model: :data:`GROUND_MODEL_CODES` of the ground model.
        constants: (yaw smoothing speed [rad/s], κ ρ, χ B/2 [m], v_ε² [m²/s²], left
            load share, series threshold of φ(a)/a).
        out: (k,) written.
    """
    smoothing, kr, half, eps2, share, small = constants
    k, n = middle.shape
    for j in range(k):
        roll = 0.0
        u = 0.0
        w = 0.0
        for c in range(n):
            m = middle[j, c]
            roll += np.tanh(m / friction_speed) * m * rolling[c]
            u += m * a_u[c]
            w += m * a_w[c]
        if model == 0:
            factor = 0.0
        elif model == 1:
            factor = np.tanh(w / smoothing)
        else:
            spin = kr * abs(w)
            speed = np.sqrt((u - half * w) ** 2 + eps2)
            left = kr * _shear(spin / speed, small) / speed
            speed = np.sqrt((u + half * w) ** 2 + eps2)
            right = kr * _shear(spin / speed, small) / speed
            factor = w * (share * left + (1.0 - share) * right)
        out[j] = roll + moment * factor * w
