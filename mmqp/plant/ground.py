"""Skid-steer ground forces: wheel loads, rolling resistance, the lateral friction moment.

Normal loads come from the centre of mass of the whole robot (arm pose included) by
static load transfer: with (x_c, y_c) the centre of mass in the base frame, L the
wheelbase and B the track, the wheel at (±L/2, ±B/2) carries
``N = m g (1/2 ± x_c/L)(1/2 ± y_c/B)`` (front/left positive), which balances the
weight and both tipping moments; loads are clipped at 0 (tipping is not modelled) and
the plant updates them with the dynamics.

Ground models (``PlantOptions.ground``):

* ``"kozlowski"`` — the closed form of Kozłowski & Pazderski (2004): each wheel's
  lateral friction force is μ_l N_i opposing its lateral sliding speed ω·x_i (the axle
  centre does not slide sideways, vy = 0), so the yaw rate meets the resisting moment
  M_lat = μ_l Σ_i N_i |x_i| = μ_l m g L/2 whatever the speed; each wheel also meets a
  rolling resistance μ_rr N_i opposing its spin. The skid-steer kinematics carries
  the effective track factor χ (the ICR "expansion factor" of Mandow et al., 2007)::

      u = r (w_R + w_L)/2,      ω = r (w_R − w_L) / (χ·B)

  so turning needs χ times the wheel-speed difference of pure rolling; the excess is
  longitudinal slip. In steady turning the traction forces balance M_lat at the
  geometric lever B/2 while the wheel surfaces move at χ·B/2·ω, so the motors deliver
  χ·M_lat·ω: the plant applies the moment χ·M_lat (lateral friction plus the
  longitudinal slip loss) in the ω coordinate. Turning on the spot thus costs
  ``χ (μ_l L/2 + μ_rr B/2) m g`` per radian, moving straight μ_rr m g per metre.
* ``"slip"`` — a per-wheel slip model in the spirit of Yu et al. (2009), reduced to
  this plant's kinematics: each contact slides with the velocity of the chassis point
  minus the wheel surface's, (±(χ − 1)·ω·B/2 longitudinal, ω·x_i lateral), and meets
  isotropic Coulomb friction μ_l N_i against that slip (smoothed like the motors'). With
  the wheel speeds tied to (u, ω) by χ the slip is proportional to ω, so the moment is
  ``μ_l Σ_i N_i sqrt(((χ − 1) B/2)² + x_i²)``; unlike Yu et al. there are no
  independent wheel-slip states, so the resistance does not vary with the turning
  radius. Rolling resistance as in ``"kozlowski"``.
* ``"none"`` — a frictionless floor (for energy-conservation tests).

χ defaults to ``1 + (L/B)²`` (:func:`mmqp.plant.drive.default_track_factor`; 1.79 for
the paper's robot): the steady state of a uniformly loaded skid-steer turning on the
spot with isotropic Coulomb friction, where the traction moment of the longitudinal
slip, (χ − 1)·(B/2)², balances the lateral moment, (L/2)².
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from .drive import Drive

if TYPE_CHECKING:
    from ..robot import Robot

__all__ = [
    "GroundForces",
    "com_in_base",
    "ground_forces",
    "wheel_loads",
    "yaw_smoothing",
]


class GroundForces(NamedTuple):
    """Ground-force constants at one configuration (see the module docstring).

    Attributes:
        loads: (4,) normal loads of the wheels fl, rl, fr, rr [N].
        rolling: (n,) rolling-resistance torque at each motor's output [N·m].
        moment: Resisting yaw moment in the ω coordinate [N·m].
    """

    loads: np.ndarray
    rolling: np.ndarray
    moment: float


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


def ground_forces(drive: Drive, loads: np.ndarray) -> GroundForces:
    """Return the ground-force constants of the drive's ground model at these loads.

    Args:
        drive: The drive (its ground model, coefficients and geometry).
        loads: (4,) normal loads of the wheels fl, rl, fr, rr [N].
    """
    n = drive.A.shape[0]
    rolling = np.zeros(n)
    model = drive.options.ground
    if model == "none":
        return GroundForces(loads, rolling, 0.0)
    lever = drive.r * drive.chain  # wheel torque μ N r, times the chain ratio at the motor
    rolling[drive.left] = drive.mu_rr * (loads[0] + loads[1]) * lever
    rolling[drive.right] = drive.mu_rr * (loads[2] + loads[3]) * lever
    half_base = drive.wheelbase / 2.0
    if model == "kozlowski":
        moment = drive.chi * drive.mu_lat * half_base * float(loads.sum())
    else:  # "slip"
        slide = math.hypot((drive.chi - 1.0) * drive.track / 2.0, half_base)
        moment = drive.mu_lat * slide * float(loads.sum())
    return GroundForces(loads, rolling, moment)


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
