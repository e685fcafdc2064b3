"""Skid-steer ground forces: wheel loads, rolling resistance, the lateral friction moment.

Normal loads come from the centre of mass of the whole robot (arm pose included) by
static load transfer: with (x_c, y_c) the centre of mass in the base frame, L the
wheelbase and B the track, the wheel at (±L/2, ±B/2) carries
``N = m g (1/2 ± x_c/L)(1/2 ± y_c/B)`` (front/left positive), which balances the
weight and both tipping moments; loads are clipped at 0 (tipping is not modelled) and
the plant updates them with the dynamics.

Ground models (``PlantOptions.ground``). Every model applies its forces at the four
contacts, which slide with the chassis point's velocity minus the wheel surface's. With
the wheel speeds tied to (u, ω) by the track factor χ (below), the contact of the wheel
at (x_i, y_i) = (±L/2, ±B/2) slides with ``s_i = ω·(±c, x_i)``, c = (χ − 1)·B/2 (+ on the
left), |s_i| = ω·ρ with ``ρ = sqrt(c² + (L/2)²)`` for all four wheels, while its surface
rolls at ``v_L,R = u ∓ ω·χ·B/2``. The slip does not depend on u, so the contact forces
do no work along u: the ground's generalised force is a yaw moment plus the rolling
resistance ``μ_rr N_i`` opposing each wheel's spin.

* ``"combined-slip"`` (default) — a combined-slip (friction-circle) model after the
  shear-displacement law that Yu et al. (2010) use for skid-steered wheeled vehicles
  (after Janosi and Hanamoto): a patch point sliding for the time l/|v| it spends in
  the contact patch of length l is displaced by j = σ·x along it, σ = |s_i|/|v| the
  combined slip, and carries the shear stress μ p (1 − e^(−j/K)). Averaged over the
  patch, the force on wheel i opposes its slip with the magnitude::

      |F_i| = μ_l N_i φ(a_i),   a_i = κ σ_i,   φ(a) = 1 − (1 − e^(−a))/a  ∈ [0, 1)

  with κ = l/K (:attr:`PlantOptions.slip_stiffness`). The longitudinal and lateral
  components share one budget μ_l N_i, which no wheel ever exceeds. |v| is smoothed to
  sqrt(v² + v_ε²) with v_ε = κ ρ ω_ε,yaw / 2 (2.3 cm/s on the paper's robot), so that
  at rest the moment's slope in ω is the ``"slip"`` model's (the plant's explicit step
  needs that bound; :func:`yaw_smoothing`). The yaw moment is
  ``M(u, ω) = μ_l ρ Σ_i N_i φ(a_i)``: it tends to the ``"slip"`` model's in pure spin
  as κ → ∞, and falls as κ ρ² μ_l Σ N_i / (2 R) at large turning radii R = u/ω — the
  turning resistance falling with the radius that Morales et al. (2009) and Yu et al.
  (2010) measure.
* ``"slip"`` — isotropic Coulomb friction μ_l N_i against each contact's slip
  (smoothed like the motors'): the moment ``μ_l ρ Σ_i N_i``, the same at every radius;
  within the friction budget.
* ``"kozlowski"`` — the closed form of Kozłowski & Pazderski (2004), an *upper bound*:
  each wheel's lateral friction μ_l N_i opposes its lateral sliding speed ω·x_i, so
  M_lat = μ_l Σ_i N_i |x_i| = μ_l m g L/2, and in steady turning the traction forces
  balance M_lat at the lever B/2 while the wheel surfaces move at χ·B/2·ω, so the
  motors deliver χ·M_lat·ω: the plant applies χ·M_lat. Seen per wheel that is a
  lateral μ_l N_i plus a longitudinal μ_l N_i L/B, sqrt(1 + (L/B)²) ≈ 1.34 times the
  friction budget on the paper's robot. Turning on the spot costs
  ``χ (μ_l L/2 + μ_rr B/2) m g`` per radian, moving straight μ_rr m g per metre.
* ``"none"`` — a frictionless floor (for energy-conservation tests).

The skid-steer kinematics carries the effective track factor χ (the ICR "expansion
factor" of Mandow et al., 2007)::

    u = r (w_R + w_L)/2,      ω = r (w_R − w_L) / (χ·B)

χ defaults to ``1 + (L/B)²`` (:func:`mmqp.plant.drive.default_track_factor`; 1.79 for
the paper's robot): the steady state of a uniformly loaded skid-steer turning on the
spot with isotropic Coulomb friction, where the traction moment of the longitudinal
slip, (χ − 1)·(B/2)², balances the lateral moment, (L/2)².
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from .drive import YAW, Drive

if TYPE_CHECKING:
    from ..robot.robot import Robot

__all__ = [
    "WHEELS",
    "GroundForces",
    "com_in_base",
    "ground_forces",
    "shear_factor",
    "slip_arm",
    "wheel_forces",
    "wheel_loads",
    "yaw_factor",
    "yaw_factor_function",
    "yaw_smoothing",
]

#: Wheel order of every per-wheel array: front left, rear left, front right, rear right.
WHEELS = ("fl", "rl", "fr", "rr")

#: Below this a, φ(a)/a is evaluated by its series (the closed form cancels).
_SERIES_BELOW = 1e-3


class GroundForces(NamedTuple):
    """Ground-force constants at one configuration (see the module docstring).

    The yaw moment applied at yaw rate ω and forward speed u is
    ``moment · yaw_factor(u, ω)`` (:func:`yaw_factor`), with the factor in (−1, 1).

    Attributes:
        loads: (4,) normal loads of the wheels fl, rl, fr, rr [N].
        rolling: (n,) rolling-resistance torque at each motor's output [N·m].
        moment: Largest resisting yaw moment in the ω coordinate [N·m].
        left_share: Share (N_fl + N_rl)/Σ N of the loads on the left wheels [-].
    """

    loads: np.ndarray
    rolling: np.ndarray
    moment: float
    left_share: float = 0.5


def wheel_loads(drive: Drive, mass: float, gravity: float, com_base: np.ndarray) -> np.ndarray:
    """Return the (4,) normal loads [N] of the wheels fl, rl, fr, rr.

    Args:
        drive: The drive (its wheelbase and track).
        mass: Total mass [kg].
        gravity: Gravitational acceleration, > 0 [m/s²].
        com_base: (2,) centre of mass in the base frame [m].
    """
    fx = 0.5 + com_base[0] / drive.wheelbase
    fy = 0.5 + com_base[1] / drive.track
    weight = mass * gravity
    loads = weight * np.array([fx * fy, (1 - fx) * fy, fx * (1 - fy), (1 - fx) * (1 - fy)])
    return np.maximum(loads, 0.0)


def slip_arm(drive: Drive) -> float:
    """Return ρ = sqrt(((χ − 1) B/2)² + (L/2)²): every contact slides at |ω|·ρ [m]."""
    return math.hypot((drive.chi - 1.0) * drive.track / 2.0, drive.wheelbase / 2.0)


def ground_forces(drive: Drive, loads: np.ndarray) -> GroundForces:
    """Return the ground-force constants of the drive's ground model at these loads.

    Args:
        drive: The drive (its ground model, coefficients and geometry).
        loads: (4,) normal loads of the wheels fl, rl, fr, rr [N].
    """
    n = drive.A.shape[0]
    rolling = np.zeros(n)
    model = drive.options.ground
    total = float(loads.sum())
    share = float(loads[0] + loads[1]) / total if total > 0.0 else 0.5
    if model == "none":
        return GroundForces(loads, rolling, 0.0, share)
    lever = drive.r * drive.chain  # wheel torque μ N r, times the chain ratio at the motor
    rolling[drive.left] = drive.mu_rr * (loads[0] + loads[1]) * lever
    rolling[drive.right] = drive.mu_rr * (loads[2] + loads[3]) * lever
    if model == "kozlowski":
        moment = drive.chi * drive.mu_lat * drive.wheelbase / 2.0 * total
    else:  # "slip" and "combined-slip": the largest moment, every contact at μ N
        moment = drive.mu_lat * slip_arm(drive) * total
    return GroundForces(loads, rolling, moment, share)


def shear_factor(a: np.ndarray) -> np.ndarray:
    """Return φ(a)/a = (a − 1 + e^(−a))/a² for a ≥ 0 (1/2 at a = 0, decreasing).

    φ(a) = 1 − (1 − e^(−a))/a is the patch-averaged share of the friction budget at
    the dimensionless shear displacement a; φ(a)/a keeps the force smooth through zero
    slip.

    Args:
        a: Array of a ≥ 0 [-].
    """
    a = np.asarray(a, dtype=float)
    small = a < _SERIES_BELOW
    safe = np.where(small, 1.0, a)
    closed = (safe + np.expm1(-safe)) / (safe * safe)
    series = 0.5 - a / 6.0 + a * a / 24.0
    return np.where(small, series, closed)


def _combined_constants(drive: Drive) -> tuple[float, float, float, float, float]:
    """(κ ρ, χ B/2, v_ε², ρ, κ) of the combined-slip model."""
    rho = slip_arm(drive)
    kappa = drive.options.slip_stiffness
    # v_ε such that the moment's slope at rest, κ ρ/(2 v_ε) per rad/s, is the "slip"
    # model's 1/ω_ε,yaw: the plant's explicit step stays as stable as with the tanh.
    surface_eps = 0.5 * kappa * rho * yaw_smoothing(drive)
    return kappa * rho, drive.chi * drive.track / 2.0, surface_eps**2, rho, kappa


def _side_factors(
    drive: Drive, u: np.ndarray, omega: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Combined slip: per side (left, right), κ ρ·(φ(a)/a)/|v| and a, each of u's shape."""
    kr, half, eps2, _, _ = _combined_constants(drive)
    out = []
    for sign in (-1.0, 1.0):
        speed = np.sqrt((u + sign * half * omega) ** 2 + eps2)
        a = kr * np.abs(omega) / speed
        out += [kr * shear_factor(a) / speed, a]
    return out[0], out[2], out[1], out[3]


def yaw_factor(drive: Drive, ground: GroundForces, u: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Return the yaw moment's factor f(u, ω) ∈ (−1, 1): the moment is ground.moment · f.

    ``"kozlowski"``, ``"slip"``: tanh(ω/ω_ε,yaw). ``"combined-slip"``:
    sign(ω)·Σ_sides share·φ(a_side), written smoothly as ω κ ρ Σ share·(φ(a)/a)/|v|.

    Args:
        drive: The drive (model, geometry, κ, smoothing speed).
        ground: The ground constants (the left/right load shares).
        u: Forward speed [m/s], any shape.
        omega: Yaw rate [rad/s], u's shape.
    """
    u = np.asarray(u, dtype=float)
    omega = np.asarray(omega, dtype=float)
    model = drive.options.ground
    if model == "none":
        return np.zeros(np.broadcast(u, omega).shape)
    if model != "combined-slip":
        return np.tanh(omega / yaw_smoothing(drive))
    left, right, _, _ = _side_factors(drive, u, omega)
    share = ground.left_share
    return omega * (share * left + (1.0 - share) * right)


def yaw_factor_function(drive: Drive, ground: GroundForces) -> Callable[[float, float], float]:
    """Return f(ω_left, ω_right) of the two drive motors' output speeds, for one step.

    The same factor as :func:`yaw_factor` (tests check it), in scalar arithmetic for the
    plant's per-step loop: no arrays, no allocation.

    Args:
        drive: The drive.
        ground: The ground constants of the segment.
    """
    to_u_left, to_u_right = float(drive.A_inv[0, drive.left]), float(drive.A_inv[0, drive.right])
    to_w_left, to_w_right = (
        float(drive.A_inv[YAW, drive.left]),
        float(drive.A_inv[YAW, drive.right]),
    )
    model = drive.options.ground
    tanh, sqrt, expm1 = math.tanh, math.sqrt, math.expm1
    if model == "none":
        return lambda left, right: 0.0
    if model != "combined-slip":
        inv = 1.0 / yaw_smoothing(drive)
        yl, yr = to_w_left * inv, to_w_right * inv
        return lambda left, right: tanh(yl * left + yr * right)
    kr, half, eps2, _, _ = _combined_constants(drive)
    share_l = ground.left_share
    share_r = 1.0 - share_l
    small = _SERIES_BELOW

    def factor(left: float, right: float) -> float:
        # φ(a)/a inlined per side (no nested calls: this runs at every internal step)
        u = to_u_left * left + to_u_right * right
        w = to_w_left * left + to_w_right * right
        side = half * w
        speed_l = u - side
        speed_l = sqrt(speed_l * speed_l + eps2)
        speed_r = u + side
        speed_r = sqrt(speed_r * speed_r + eps2)
        spin = kr * abs(w)
        a = spin / speed_l
        g_l = 0.5 - a / 6.0 + a * a / 24.0 if a < small else (a + expm1(-a)) / (a * a)
        a = spin / speed_r
        g_r = 0.5 - a / 6.0 + a * a / 24.0 if a < small else (a + expm1(-a)) / (a * a)
        return w * kr * (share_l * g_l / speed_l + share_r * g_r / speed_r)

    return factor


def wheel_forces(
    drive: Drive, ground: GroundForces, u: np.ndarray, omega: np.ndarray
) -> np.ndarray:
    """Return the contacts' friction forces (k, 4, 2) [N] in the base frame.

    Wheels in :data:`WHEELS` order, components (longitudinal, lateral). Their power
    Σ_i F_i·s_i equals −ground.moment·f(u, ω)·ω (the plant's yaw moment). The rolling
    resistance, a moment about each axle, is not included.

    Args:
        drive: The drive.
        ground: The ground constants.
        u: (k,) forward speed [m/s].
        omega: (k,) yaw rate [rad/s].
    """
    u = np.atleast_1d(np.asarray(u, dtype=float))
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    c = (drive.chi - 1.0) * drive.track / 2.0
    half_base = drive.wheelbase / 2.0
    # Contact slip per unit yaw rate, (4, 2): left wheels slide forward, right backward.
    arm = np.array([[c, half_base], [c, -half_base], [-c, half_base], [-c, -half_base]])
    loads = ground.loads
    mu = drive.mu_lat
    forces = np.zeros((u.shape[0], 4, 2))
    model = drive.options.ground
    if model == "none":
        return forces
    if model == "kozlowski":
        t = np.tanh(omega / yaw_smoothing(drive))
        direction = np.sign(arm) * np.array([half_base / (drive.track / 2.0), 1.0])
        return -mu * loads[None, :, None] * t[:, None, None] * direction[None]
    if model == "slip":
        t = np.tanh(omega / yaw_smoothing(drive))
        return -mu * loads[None, :, None] * t[:, None, None] * (arm / slip_arm(drive))[None]
    left, right, _, _ = _side_factors(drive, u, omega)
    per_side = np.stack([left, left, right, right], axis=1)  # κ ρ (φ(a)/a) / |v|, (k, 4)
    scale = -mu / slip_arm(drive) * loads[None, :] * per_side * omega[:, None]
    return scale[:, :, None] * arm[None]


def com_in_base(robot: Robot, com: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Return the (2,) centre of mass in the base frame [m].

    Args:
        robot: The robot (its base pose).
        com: (3,) centre of mass in the world frame [m].
        q: (nq,) configuration.
    """
    x, y, theta = robot.base_pose(q)
    c, s = math.cos(theta), math.sin(theta)
    dx, dy = com[0] - x, com[1] - y
    return np.array([c * dx + s * dy, -s * dx + c * dy])


def yaw_smoothing(drive: Drive) -> float:
    """Smoothing yaw rate of the lateral friction: lateral speed ω_ε·r·chain at L/2 [rad/s]."""
    return drive.options.friction_speed * drive.r * drive.chain / (drive.wheelbase / 2.0)
