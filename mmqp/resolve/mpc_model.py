"""The prediction of the ``mpc`` resolver: the robot along the horizon, linearised.

State s = (x, y, θ, q_arm) (ns = 3 + na: the base pose in the world [m, m, rad]
and the arm joints [rad]); input v = [u, ω, q̇_arm] (n = 2 + na), held for the
step's length dt [s]. One step of the unicycle and the arm is

    x⁺ = x + dt·u·cos(θ + dt·ω/2),   y⁺ = y + dt·u·sin(θ + dt·ω/2),
    θ⁺ = θ + dt·ω,                   q_arm⁺ = q_arm + dt·q̇_arm

(heading at the step's midpoint: the exact arc of a constant twist to O(dt³)).
Around a nominal rollout (s̄_k, v̄_k), with δs = s − s̄,

    δs_{k+1} = A_k δs_k + B_k (v_k − v̄_k),      A_k = ∂f/∂s,  B_k = ∂f/∂v,

and the end effector's position and velocity are linearised with the real
kinematics (Pinocchio) at s̄_k:

    h(s) ≈ h̄_k + H_k δs,            H_k = [e_x, e_y, J̄_ω, J̄_arm]
    J(s) v ≈ J̄_k v + D_k δs,        D_k = ∂(J(s) v̄_k)/∂s

(J̄ = J(s̄_k): the u column is the heading, the ω column ∂h/∂θ). D's x and y
columns are zero (J does not depend on where the base stands), its θ column is
e_z × (J̄ v̄) (J turns with the base), its arm columns are forward differences
of J v̄ with step :data:`ARM_STEP` (Pinocchio's frame-velocity derivatives are
those of a spatial velocity, not of this world-aligned one).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

if TYPE_CHECKING:
    from ..robot.robot import Robot

__all__ = ["ARM_STEP", "Prediction", "config_of", "predict", "state_of", "step", "step_jacobians"]

#: Forward-difference step of D's arm columns [rad].
ARM_STEP = 1e-7


class Prediction(NamedTuple):
    """A nominal rollout and its linearisation (N steps; shapes below).

    Attributes:
        states: (N + 1, ns) nominal states s̄_0 … s̄_N [m, m, rad, rad…].
        inputs: (N, n) nominal inputs v̄_k.
        A: (N, ns, ns) ∂f/∂s at (s̄_k, v̄_k).
        B: (N, ns, n) ∂f/∂v at (s̄_k, v̄_k) [s].
        h: (N, 3) end effector at s̄_k [m].
        J: (N, 3, n) J(s̄_k).
        H: (N, 3, ns) ∂h/∂s at s̄_k.
        D: (N, 3, ns) ∂(J v̄_k)/∂s at s̄_k [1/s].
        configs: N configurations (nq,) of s̄_k.
    """

    states: np.ndarray
    inputs: np.ndarray
    A: np.ndarray
    B: np.ndarray
    h: np.ndarray
    J: np.ndarray
    H: np.ndarray
    D: np.ndarray
    configs: tuple[np.ndarray, ...]


def state_of(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Return the state s (ns,) = (x, y, θ, q_arm) of configuration q (nq,)."""
    return np.concatenate((robot.base_pose(q), robot.arm_configuration(q)))


def config_of(robot: Robot, s: np.ndarray) -> np.ndarray:
    """Return the configuration (nq,) of state s (ns,) (other joints at neutral)."""
    return robot.configuration(s[0], s[1], s[2], s[3:])


def step(s: np.ndarray, v: np.ndarray, dt: float) -> np.ndarray:
    """Return f(s, v): the state (ns,) after input v (n,) held for dt [s] (module docstring)."""
    out = np.empty_like(s)
    u, w = v[0], v[1]
    mid = s[2] + 0.5 * dt * w
    out[0] = s[0] + dt * u * math.cos(mid)
    out[1] = s[1] + dt * u * math.sin(mid)
    out[2] = s[2] + dt * w
    out[3:] = s[3:] + dt * v[2:]
    return out


def step_jacobians(s: np.ndarray, v: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Return A = ∂f/∂s (ns, ns) and B = ∂f/∂v (ns, n) at (s, v) for a step of dt [s]."""
    ns, n = s.size, v.size
    u, w = v[0], v[1]
    mid = s[2] + 0.5 * dt * w
    c, si = math.cos(mid), math.sin(mid)
    A = np.eye(ns)
    A[0, 2] = -dt * u * si
    A[1, 2] = dt * u * c
    B = np.zeros((ns, n))
    B[0, 0], B[1, 0] = dt * c, dt * si
    B[0, 1], B[1, 1] = -0.5 * dt * dt * u * si, 0.5 * dt * dt * u * c
    B[2, 1] = dt
    B[3:, 2:] = dt * np.eye(n - 2)
    return A, B


def _ee(robot: Robot, s: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, ...]:
    """Return q, h (3,), J (3, n), H (3, ns), D (3, ns) at state s for the nominal input v."""
    q = config_of(robot, s)
    h, J = robot.kinematics(q)
    ns = s.size
    H = np.zeros((3, ns))
    H[0, 0] = H[1, 1] = 1.0
    H[:, 2] = J[:, 1]
    H[:, 3:] = J[:, 2:]
    w = J @ v
    D = np.zeros((3, ns))
    D[0, 2], D[1, 2] = -w[1], w[0]
    arm = robot.arm_q_index
    for i, index in enumerate(arm):
        qe = q.copy()
        qe[index] += ARM_STEP
        D[:, 3 + i] = (robot.jacobian(qe) @ v - w) / ARM_STEP
    return q, h, J, H, D


def predict(robot: Robot, q: np.ndarray, inputs: np.ndarray, dts: np.ndarray) -> Prediction:
    """Roll the nominal inputs out from q and linearise along the rollout.

    Args:
        robot: The robot (its own Pinocchio data is used).
        q: (nq,) measured configuration (s̄_0).
        inputs: (N, n) nominal inputs v̄_k [m/s, rad/s, rad/s].
        dts: (N,) step lengths [s].

    Returns:
        The :class:`Prediction`.
    """
    N, n = inputs.shape
    s0 = state_of(robot, q)
    ns = s0.size
    states = np.empty((N + 1, ns))
    states[0] = s0
    A, B = np.empty((N, ns, ns)), np.empty((N, ns, n))
    h, J = np.empty((N, 3)), np.empty((N, 3, n))
    H, D = np.empty((N, 3, ns)), np.empty((N, 3, ns))
    configs = []
    for k in range(N):
        dt = float(dts[k])
        A[k], B[k] = step_jacobians(states[k], inputs[k], dt)
        qk, h[k], J[k], H[k], D[k] = _ee(robot, states[k], inputs[k])
        configs.append(qk)
        states[k + 1] = step(states[k], inputs[k], dt)
    return Prediction(states, inputs, A, B, h, J, H, D, tuple(configs))
