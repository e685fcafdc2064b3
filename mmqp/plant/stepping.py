"""The plant's internal steps over one segment: the velocity loops and the integrator.

Integration: semi-implicit Euler at the internal step dt (default 1 ms), in motor
coordinates ω = A v: ω ← ω + dt·α, then q follows the new velocity
(q ← q ⊕ S v dt, the base along the exact arc of its constant twist; done for a
whole segment at once by :func:`advance`, which is the same as step by step). The
stiff part of the Coulomb friction, its slope τ_c/ω_ε near ω = 0, is taken implicitly
per motor (a diagonal linearly implicit step), so that ω_ε can be as small as the
meter's.

Each step's velocity change is one product of the segment's matrix
(:attr:`Segment.big`, built by :meth:`mmqp.plant.Plant._segment`) with a buffer X of
every vector the step needs. :func:`run_unclipped` is the hot loop (no clipping; it
gives up when a torque or an integral state leaves its bounds) and
:func:`run_clipped` the same step with the torque and voltage clipping; both run the
whole segment in one compiled call (:mod:`mmqp.plant.kernel`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from .assembly import base_arc
from .drive import YAW, Drive
from .ground import _SERIES_BELOW, GroundForces, _combined_constants, yaw_smoothing
from .kernel import steps_clipped, steps_unclipped

if TYPE_CHECKING:
    from ..robot.robot import Robot

__all__ = [
    "Segment",
    "StepConstants",
    "StepLog",
    "advance",
    "run_clipped",
    "run_unclipped",
    "step_constants",
    "torque_bounds",
    "yaw_parameters",
]


class Segment(NamedTuple):
    """Constants held over one segment of internal steps (n = number of motors).

    Attributes:
        big: (n, 5n + 2) the step's matrix: dω (before the implicit division) =
            big @ X, X = [τ or I, e, ω, tanh(ω/ω_ε), Δθ/dt, f_yaw(ω), 1].
        implicit: (n,) dt·diag(A M̄⁻¹ Aᵀ)·τ_coulomb/ω_ε.
        implicit0: (n,) 1 + dt·diag(A M̄⁻¹ Aᵀ)·τ_coulomb/ω_ε.
        ground: The ground-force constants at the segment's start.
    """

    big: np.ndarray
    implicit: np.ndarray
    implicit0: np.ndarray
    ground: GroundForces


class StepLog(NamedTuple):
    """Per-internal-step records of one control period, (k, n) unless noted.

    Attributes:
        tau_m: Motor torque held over each step [N·m].
        omega: Output speed at the end of each step [rad/s].
        command: The loops' torque before clipping [N·m].
        ground_power: (k,) power dissipated by the ground forces [W].
    """

    tau_m: np.ndarray
    omega: np.ndarray
    command: np.ndarray
    ground_power: np.ndarray

    @classmethod
    def empty(cls, k: int, n: int) -> StepLog:
        """Return an uninitialised log of k steps of n motors."""
        return cls(
            tau_m=np.empty((k, n)),
            omega=np.empty((k, n)),
            command=np.empty((k, n)),
            ground_power=np.empty(k),
        )


def torque_bounds(drive: Drive, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the lower and upper bounds of τ_m [N·m] at output speed omega [rad/s].

    Args:
        drive: The drive (torque limits, motor constants, saturation options).
        omega: (n_act,) or (k, n_act) output speeds.

    Returns:
        (lo, hi), each of omega's shape (or (n_act,) without voltage saturation).
    """
    hi = drive.torque_limit.copy()
    lo = -hi
    if drive.options.voltage_saturation:
        kt_over_r = drive.kt / drive.R
        back = drive.ke * omega
        hi = np.minimum(hi, kt_over_r * (drive.bus_voltage - back))
        lo = np.maximum(lo, kt_over_r * (-drive.bus_voltage - back))
    return lo, hi


class StepConstants(NamedTuple):
    """The drive's constants in the compiled loops' layout (:mod:`mmqp.plant.kernel`).

    Attributes:
        gains: (3, n) rows K_P [N·m·s/rad], K_I·dt [N·m/rad·s], 1/ω_ε [s/rad].
        bounds: (4, n) rows torque limit [N·m], k_t/R [N·m/V], k_e [V·s/rad], bus
            voltage [V].
        voltage: Whether the bus-voltage bound applies.
    """

    gains: np.ndarray
    bounds: np.ndarray
    voltage: bool


#: The ground models' codes in :func:`yaw_parameters` (``kernel.yaw_factor``).
_YAW_CODES = {"none": 0.0, "kozlowski": 1.0, "slip": 1.0, "combined-slip": 2.0}


def step_constants(drive: Drive) -> StepConstants:
    """Return the drive's constants laid out for the compiled loops."""
    opts = drive.options
    n = drive.kp.shape[0]
    gains = np.empty((3, n))
    gains[0] = drive.kp
    gains[1] = drive.ki * opts.dt
    gains[2] = 1.0 / opts.friction_speed
    bounds = np.empty((4, n))
    bounds[0] = drive.torque_limit
    bounds[1] = drive.kt / drive.R
    bounds[2] = drive.ke
    bounds[3] = drive.bus_voltage
    return StepConstants(gains, bounds, bool(opts.voltage_saturation))


def yaw_parameters(drive: Drive, ground: GroundForces) -> np.ndarray:
    """The ground model's yaw factor f_yaw(ω_left, ω_right) as (15,) numbers for the kernel.

    The same factor as :func:`mmqp.plant.ground.yaw_factor_function` (the reference
    step uses that one; ``tests/test_plant_speed.py`` compares), laid out as [left
    row, right row, model code (0 none, 1 tanh, 2 combined slip), A⁻¹[u, left],
    A⁻¹[u, right], A⁻¹[ω, left], A⁻¹[ω, right], the tanh's two weights, κ ρ, χ B/2,
    v_ε², the left and right load shares, the series threshold].

    Args:
        drive: The drive (A⁻¹, the ground model's options).
        ground: The segment's ground constants (the load shares).
    """
    p = np.zeros(15)
    p[0], p[1] = float(drive.left), float(drive.right)
    p[2] = _YAW_CODES[drive.options.ground]
    p[3], p[4] = float(drive.A_inv[0, drive.left]), float(drive.A_inv[0, drive.right])
    p[5], p[6] = float(drive.A_inv[YAW, drive.left]), float(drive.A_inv[YAW, drive.right])
    if p[2] == 1.0:
        inv = 1.0 / yaw_smoothing(drive)
        p[7], p[8] = p[5] * inv, p[6] * inv
    elif p[2] == 2.0:
        kr, half, eps2, _, _ = _combined_constants(drive)
        p[9], p[10], p[11] = kr, half, eps2
        p[12] = ground.left_share
        p[13] = 1.0 - p[12]
        p[14] = _SERIES_BELOW
    return p


def run_unclipped(
    drive: Drive,
    seg: Segment,
    omega: np.ndarray,
    integral: np.ndarray,
    omega_ref: np.ndarray,
    start: int,
    stop: int,
    log: StepLog,
    constants: StepConstants | None = None,
) -> tuple[np.ndarray, np.ndarray] | None:
    """Run internal steps start..stop − 1 without clipping (the hot loop, compiled).

    Args:
        drive: The drive.
        seg: The segment's constants.
        omega: (n,) output speeds at the start [rad/s] (not modified).
        integral: (n,) the loops' integral states at the start [N·m] (not modified).
        omega_ref: (n,) the loops' speed references [rad/s].
        start: First internal step (row of ``log``).
        stop: One past the last.
        log: Where the steps are recorded (rows start..stop − 1).
        constants: :func:`step_constants` of the drive (computed when None).

    Returns:
        (ω, I) at the end, or None if a torque or an integral state left its bounds
        somewhere in the segment (the logged rows are then meaningless): the caller
        runs the segment again with :func:`run_clipped`, which clips and overwrites
        them.
    """
    c = constants if constants is not None else step_constants(drive)
    w, integral_end = omega.copy(), integral.copy()
    fits = steps_unclipped(
        seg.big, seg.implicit, seg.implicit0, w, integral_end, omega_ref,
        c.gains, c.bounds, yaw_parameters(drive, seg.ground), c.voltage,
        log.tau_m, log.omega, log.command, start, stop,
    )  # fmt: skip
    return (w, integral_end) if fits else None


def run_clipped(
    drive: Drive,
    seg: Segment,
    omega: np.ndarray,
    integral: np.ndarray,
    omega_ref: np.ndarray,
    torque: np.ndarray | None,
    start: int,
    stop: int,
    log: StepLog,
    constants: StepConstants | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Run internal steps start..stop − 1 with the torque and voltage clipping (compiled).

    The same step as :func:`run_unclipped`, with X = [τ_m, 0, ω, tanh(ω/ω_ε), Δθ/dt,
    f_yaw(ω), 1]: the loops' torque (or ``torque``, (n,) [N·m], when
    given) is clipped before it enters, and the integral state is clamped to the same
    bounds. Arguments as for :func:`run_unclipped`.

    Returns:
        (ω, I) at the end of the segment.
    """
    c = constants if constants is not None else step_constants(drive)
    w, integral_end = omega.copy(), integral.copy()
    held = omega_ref if torque is None else torque
    steps_clipped(
        seg.big, seg.implicit, seg.implicit0, w, integral_end, omega_ref,
        held, torque is not None, c.gains, c.bounds, yaw_parameters(drive, seg.ground), c.voltage,
        log.tau_m, log.omega, log.command, start, stop,
    )  # fmt: skip
    return w, integral_end


def advance(
    robot: Robot, root_q: int, q: np.ndarray, omega: np.ndarray, A_inv: np.ndarray, dt: float
) -> np.ndarray:
    """Move q (nq,) through k internal steps of output speeds omega, each held for dt [s].

    Semi-implicit Euler: the same as k calls of ``robot.integrate`` with v = A⁻¹ ω:
    the arm and wheel joints add up, and the base composes the exact arcs of its k
    constant twists (each a chord of length 2 (u/ω) sin(ω dt/2) at the mid-step
    heading; :func:`~mmqp.plant.assembly.base_arc`, compiled).

    Args:
        robot: The robot (integrate, base pose).
        root_q: Index in q of the planar root joint's (x, y, cos θ, sin θ).
        q: (nq,) configuration at the start.
        omega: (k, n) output speeds of each internal step [rad/s].
        A_inv: (n, n) inverse motor map (v = A⁻¹ ω).
        dt: Internal step [s].

    Returns:
        (nq,) configuration at the end.
    """
    x, y, theta = robot.base_pose(q)
    v_sum = np.empty(omega.shape[1])
    dx, dy, turn = base_arc(omega, A_inv, theta, dt, v_sum)
    q_new = robot.integrate(q, v_sum, dt)
    theta_new = theta + turn
    q_new[root_q : root_q + 4] = (x + dx, y + dy, math.cos(theta_new), math.sin(theta_new))
    return q_new
