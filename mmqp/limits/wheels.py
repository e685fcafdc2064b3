"""The skid-steer's wheel speeds as two general rows on (u, ω): part of the velocity family.

A skid-steer's side wheels turn at w_L,R = (u ∓ ω·B_eff/2)/r, with B_eff = χ·B the
effective track (B the distance between the wheel contact lines, χ the track factor
of the skid-steer kinematics, :func:`mmqp.plant.drive.default_track_factor`, the
plant's own default: 1.79 for the paper's robot). Each side's motor limits its
wheels to |w| ≤ ω_wheel,max, so the command must satisfy

    −u_max ≤ u − ω·B_eff/2 ≤ u_max,      −u_max ≤ u + ω·B_eff/2 ≤ u_max,

with u_max = r·ω_wheel,max (0.735 m/s for the paper's robot). These couple u and ω:
the box |u| ≤ u_max, |ω| ≤ ω_max = 2 u_max/B of the velocity family is only the
bounding box of the diamond they cut (a turn at full forward speed asks the outer
wheel for u_max + |ω|·B_eff/2). :class:`WheelRows` holds them as G v ∈ [−h, h],
G (2, n), for the QP-based resolvers (general rows beside the box, not a box).

They belong to the ``velocity`` family, not to a family of their own: the velocity
family is the actuators' speed limits, and on the platform the actuators are the
side motors, whose limit is exactly these rows (the box on u and ω is derived from
the same wheel limit, :func:`mmqp.robot.model.joint_limits`). A scenario that turns
``velocity`` off drops both.

A robot without wheel geometry (``RobotSpec.base_limits`` only: a kinematic
unicycle) has no rows. The track factor is that of the robot's actuator table's
wheelbase, χ = 1 + (L/B)² (the plant's default); without a table, χ = 1.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..robot.robot import Robot

__all__ = ["WheelRows", "effective_track", "wheel_rows"]


@dataclass(frozen=True, eq=False)
class WheelRows:
    """Two-sided general rows −limit ≤ G v ≤ limit on v = [u, ω, q̇_arm] (module docstring).

    Attributes:
        G: (2, n) read-only rows: the left wheel's rim speed u − ω·B_eff/2, then the
            right's u + ω·B_eff/2 [m/s per unit of v].
        limit: (2,) read-only rim speed limits u_max = r·ω_wheel,max [m/s].
        track: The effective track B_eff = χ·B [m].
    """

    G: np.ndarray
    limit: np.ndarray
    track: float

    @property
    def rows(self) -> int:
        """Number of rows (2)."""
        return int(self.G.shape[0])

    def speeds(self, v: np.ndarray) -> np.ndarray:
        """Return the wheels' rim speeds G v [m/s] of one (n,) or many (k, n) commands."""
        return np.asarray(v, dtype=float) @ self.G.T

    def violation(self, v: np.ndarray) -> float:
        """Return the largest amount [m/s] by which v (n,) or (k, n) exceeds a row (0 inside)."""
        return float(max(0.0, float(np.max(np.abs(self.speeds(v)) - self.limit))))


def effective_track(robot: Robot) -> float:
    """Return B_eff = χ·B [m] of ``robot`` (module docstring), or NaN without wheels."""
    spec = robot.spec
    if not spec.wheeled:
        return float("nan")
    from ..plant.drive import default_track_factor

    table = robot.actuators()
    chi = 1.0 if table is None else default_track_factor(table.wheelbase, spec.track)
    return float(chi * spec.track)


def wheel_rows(robot: Robot) -> WheelRows | None:
    """Return the wheel-speed rows of ``robot``, or None for a base without wheel geometry."""
    spec = robot.spec
    if not spec.wheeled:
        return None
    half = effective_track(robot) / 2.0
    G = np.zeros((2, robot.n))
    G[:, 0] = 1.0
    G[0, 1], G[1, 1] = -half, half
    limit = np.full(2, spec.wheel_speed_limit * spec.wheel_radius)
    G.flags.writeable = False
    limit.flags.writeable = False
    return WheelRows(G, limit, 2.0 * half)
