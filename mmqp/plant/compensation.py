"""Dynamic compensation (§4.2): velocity references from the velocity-input model.

The kinematic controller asks for the velocity v_c; the robot's own velocity loops
follow a reference v_ref with their own dynamics, described by the velocity-input
model of eq. (2), ``M v̇ + C v + g = v_ref`` (:class:`InputModel`, below, derives M,
C, g from the plant's loops' gains). With the Euler acceleration (v(k) − v(k−1))/T0 (eq. 22) the
compensator picks v_ref so that the model reaches, after one period,

    v(k) = v_c(k) − W_v·ṽ(k−1),      ṽ = v_c − v                          (eq. 20)

which is the corrected eq. (24) (docs/model.md, "Where mmqp departs from the paper")::

    v_ref(k) = M·(v_c(k) − W_v·ṽ(k−1) − v(k−1))/T0 + C·v + g

The printed eq. (24) lacks the ``− v(k−1)`` term; without it the bracket is not a
discretised acceleration and the stability proof just below it (which uses the term)
does not follow. With the exact model the error then obeys eq. (25),
ṽ(k) = W_v·ṽ(k−1), which decays for 0 < w_i < 1; other weights are rejected.

When it helps. The Euler step predicts the velocity change T0·M⁻¹(v_ref − C v − g);
with M = H⁻¹(M̄ + D) that is T0/τ_v times the loops' demand, τ_v the loops' velocity
time constant. If the loops are slower than the control period (τ_v ≳ T0) the
prediction is close to what they do in one period and eq. (24) leads them usefully
(``tests/test_dynamic.py``: with τ_v = 2·T0 and a plant 20 % heavier than the model,
the RMS velocity error falls from 0.085 to 0.062). If they are much faster (the
plant's default loops, τ_v ≈ 8 ms against T0 = 50 ms), M/T0 ≈ 0.16 and eq. (24) asks
for a small fraction of the change the loops would make on their own: the error
grows (RMS 0.0064 without, 0.16 with compensation on the same run). Feeding the
printed g = H⁻¹ḡ forward to servos with integral action is worse still: their
integrators fight it (see :class:`InputModel`).

Here v(k−1) is the velocity measured at the tick (the result of the previous
command), and ṽ(k−1) = v_c(k−1) − v(k−1) the error it left. At the first tick after
:meth:`Compensator.reset` there is no previous command; ṽ(k−1) is then taken as
v_c(k) − v(k−1), the error the robot starts with.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import pinocchio as pin

from ..actuators.table import ActuatorTable, load_actuator_table
from ..checks import accepted_number, check_flag, check_number, reject
from .drive import YAW, build_drive
from .ground import com_in_base, ground_forces, wheel_loads, yaw_factor
from .options import PlantOptions

if TYPE_CHECKING:
    from ..robot.robot import Robot

__all__ = [
    "Compensator",
    "InputModel",
    "VelocityInputModel",
    "check_velocity_weights",
    "velocity_input_model",
]

#: What each velocity-error weight accepts.
_WEIGHT_ACCEPTED = (
    accepted_number(0.0, 1.0, low_open=True, high_open=True)
    + " (eq. 25: the velocity error ṽ(k) = W_v ṽ(k−1) decays only then)"
)

ModelFunction = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


def check_velocity_weights(W_v: object) -> np.ndarray:
    """Validate the velocity-error weights W_v and return them as a read-only (n,) array.

    Args:
        W_v: (n,) weights, or one number for every coordinate; each in the open
            interval (0, 1) (eq. 25: ṽ(k) = W_v ṽ(k−1) decays only then).

    Raises:
        ParameterError: An entry is not a number or lies outside (0, 1); the message
            names the entry and its value.
    """
    values = np.atleast_1d(np.asarray(W_v, dtype=object))
    if values.ndim != 1 or values.size == 0:
        raise reject("W_v", W_v, "one number in (0, 1) or a 1-D sequence of them")
    out = np.empty(values.size)
    for i, w in enumerate(values):
        if isinstance(w, bool) or not isinstance(w, numbers.Real) or not 0.0 < float(w) < 1.0:
            raise reject(f"W_v[{i}]", w, _WEIGHT_ACCEPTED)
        out[i] = float(w)
    out.flags.writeable = False
    return out


class Compensator:
    """The dynamic compensation controller of eq. (24), corrected (docs/model.md).

    Args:
        model_fn: (q, v) → (M (n, n), C·v (n,), g (n,)), the velocity-input model
            of eq. (2) at the measured state, e.g. :class:`InputModel` on
            the controller's nominal robot.
        W_v: (n,) velocity-error weights, each in (0, 1), or one number for all.
        T0: Control period [s], > 0.
        enabled: When False the compensator passes the kinematic command through
            (v_ref = v_c): the velocity loops get v_c directly.

    Raises:
        ParameterError: A weight is outside (0, 1) or T0 is not > 0.
    """

    def __init__(
        self, model_fn: ModelFunction, W_v: object, T0: float, enabled: bool = True
    ) -> None:
        self.model_fn = model_fn
        self.W_v = check_velocity_weights(W_v)
        self.T0 = check_number("T0", T0, 0.0, low_open=True, unit="s")
        self.enabled = check_flag("enabled", enabled)
        self._v_c_prev: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the previous command (the next call starts a new run)."""
        self._v_c_prev = None

    def __call__(self, q: np.ndarray, v: np.ndarray, v_c: np.ndarray) -> np.ndarray:
        """Return the velocity reference v_ref (n,) for this tick.

        Args:
            q: (nq,) measured configuration.
            v: (n,) measured velocity v(k−1) [u m/s, ω rad/s, arm rad/s].
            v_c: (n,) the kinematic controller's command v_c(k).

        Raises:
            ParameterError: v or v_c does not have the weights' length.
        """
        v = np.asarray(v, dtype=float)
        v_c = np.asarray(v_c, dtype=float)
        n = self.W_v.size
        if self.W_v.size == 1 and v.shape == v_c.shape and v.ndim == 1:
            n = v.size
        for name, array in (("v", v), ("v_c", v_c)):
            if array.shape != (n,):
                raise reject(f"{name}.shape", array.shape, f"({n},), the shape of W_v")
        previous = v_c if self._v_c_prev is None else self._v_c_prev
        self._v_c_prev = v_c.copy()
        if not self.enabled:
            return v_c.copy()
        error = previous - v  # ṽ(k−1) = v_c(k−1) − v(k−1)
        M, Cv, g = self.model_fn(q, v)
        return M @ (v_c - self.W_v * error - v) / self.T0 + Cv + g


class VelocityInputModel(NamedTuple):
    """The velocity-input model of eq. (2), M v̇ + C v + g = v_ref, at one state.

    Attributes:
        M: (n, n) inertia of the model [s] (H⁻¹(M̄ + D)).
        Cv: (n,) the velocity terms C·v, in the units of v.
        g: (n,) the gravity term, in the units of v.
    """

    M: np.ndarray
    Cv: np.ndarray
    g: np.ndarray


class InputModel:
    """The velocity-input model (eq. 2) of a robot with the plant's velocity loops.

    Derivation. Put the loops' proportional part, τ_m = K_P (A v_ref − A v) + I, into
    the plant's equation (P1, :mod:`mmqp.plant.plant`), M̄ standing for the rigid bodies and
    D = Aᵀ diag(J_a) A for the rotors (the plant's mass matrix is M̄ + D)::

        Aᵀ K_P A v_ref = (M̄ + D) v̇ + (C̄ + Aᵀ diag(b) A + Aᵀ K_P A) v + ḡ
                         + Aᵀ τ_c tanh(A v/ω_ε) − Q_g − Aᵀ I − d̄

    With H = Aᵀ K_P A (constant, symmetric positive definite; block-diagonal: a 2 × 2
    platform block and the arm's diagonal K_P) and P = H + Aᵀ diag(b) A (the loop's
    own proportional action plus the motors' viscous friction)::

        M = H⁻¹(M̄ + D),   C = H⁻¹(C̄ + P),   g = H⁻¹ ḡ,
        d = H⁻¹(Aᵀ τ_c tanh(A v/ω_ε) − Q_g − Aᵀ I − d̄)

    which is eq. (2) as corrected in docs/model.md. The integral term I and the Coulomb
    and ground forces (not linear in v) are in d. How I is treated decides what the
    compensator may use:

    * ``integral_holds_loads=True`` (default): the servos' integral term holds the
      static loads: in steady state (v̇ = 0, v = v_ref) it settles to exactly
      A⁻ᵀ(C̄ v + ḡ + Aᵀ f(A v) − Q_g), so H⁻¹(C̄ + Aᵀ b A) v + g + d = 0 and the
      model is ``M v̇ + v = v_ref``: M = H⁻¹(M̄ + D), C·v = v, g = 0. The integral's
      growth within one control period (K_I·T0/2 against K_P, i.e. T0/(2 τ_i) = 50 %
      with the default loops at T0 = 0.05 s) is neglected. A compensator that fed
      g = H⁻¹ḡ forward to PI servos would fight their integrators: these integrate
      v_ref − v until it is 0, and eq. (24) then settles with
      ṽ = −T0 (I − W_v)⁻¹ (M̄ + D)⁻¹ (static load).
    * ``integral_holds_loads=False``: the printed form, I left out (as for a purely
      proportional servo): C·v = H⁻¹(C̄ v + Aᵀ(b ω + τ_c tanh(ω/ω_ε)) − Q_g) + v with
      the Coulomb and ground forces lumped into C·v, and g = H⁻¹ ḡ.

    The model is computed on the robot's own (nominal) Pinocchio model: with a plant
    whose masses differ (``PlantOptions.mass_scale``) the controller keeps this one.

    Args:
        robot: The robot (its nominal model; its Data is used as scratch).
        table: The actuator table; None for the shipped one.
        options: The plant's options (loop gains, χ, friction, ground); None for the
            defaults.
        integral_holds_loads: See above.
    """

    def __init__(
        self,
        robot: Robot,
        table: ActuatorTable | None = None,
        options: PlantOptions | None = None,
        *,
        integral_holds_loads: bool = True,
    ) -> None:
        check_flag("integral_holds_loads", integral_holds_loads)
        self.robot = robot
        self.options = options if options is not None else PlantOptions()
        table = table if table is not None else load_actuator_table()
        self._drive = build_drive(robot, table, self.options)
        d = self._drive
        H = d.A.T @ (d.kp[:, None] * d.A)
        H.flags.writeable = False
        self.H = H
        self._H_inv = np.linalg.inv(self.H)
        self.integral_holds_loads = integral_holds_loads
        self._mass = float(sum(inertia.mass for inertia in robot.model.inertias))
        self._gravity = float(-robot.model.gravity.linear[2])

    def __call__(self, q: np.ndarray, v: np.ndarray) -> VelocityInputModel:
        """Return (M, C·v, g) at configuration q (nq,) and velocity v (n,)."""
        d, H_inv = self._drive, self._H_inv
        if self.integral_holds_loads:
            M = H_inv @ (self._mass_matrix(q) + d.rotor_fix)
            return VelocityInputModel(M, np.array(v, dtype=float), np.zeros(self.robot.n))
        dyn = self.robot.dynamics(q, v)
        M = H_inv @ (dyn.M + d.rotor_fix)
        omega = d.A @ v
        eps = self.options.friction_speed
        loads = d.A.T @ (d.b * omega + d.tc * np.tanh(omega / eps))
        ground = ground_forces(d, self._loads(q))
        loads += d.A.T @ (ground.rolling * np.tanh(omega / eps))
        loads[YAW] += ground.moment * float(yaw_factor(d, ground, v[0], v[YAW]))
        return VelocityInputModel(M, H_inv @ (dyn.c + loads) + v, H_inv @ dyn.g)

    def _mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M̄ = Sᵀ M S (n, n) at q, as :meth:`mmqp.robot.Robot.dynamics` computes it.

        The model with integral_holds_loads needs only the mass matrix: CRBA alone,
        without the robot's gravity and nonlinear-effects passes (the same numbers).
        """
        m, data, S = self.robot.model, self.robot.data, self.robot.S
        M = pin.crba(m, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        return S.T @ M @ S

    def _loads(self, q: np.ndarray) -> np.ndarray:
        m, data = self.robot.model, self.robot.data
        com = pin.centerOfMass(m, data, q, False)
        return wheel_loads(self._drive, self._mass, self._gravity, com_in_base(self.robot, com, q))


def velocity_input_model(
    robot: Robot,
    q: np.ndarray,
    v: np.ndarray,
    options: PlantOptions | None = None,
    *,
    table: ActuatorTable | None = None,
    integral_holds_loads: bool = True,
) -> VelocityInputModel:
    """Return the velocity-input model (eq. 2) (M, C·v, g) of ``robot`` at (q, v).

    One-off form of :class:`InputModel` (whose docstring has the derivation); build an
    ``InputModel`` once to evaluate it every tick.

    Args:
        robot: The robot (nominal model).
        q: (nq,) configuration.
        v: (n,) velocity [u m/s, ω rad/s, arm rad/s].
        options: The plant's options; None for the defaults.
        table: The actuator table; None for the shipped one.
        integral_holds_loads: Whether the loops' integral terms hold the static loads.

    Returns:
        M (n, n) [s], C·v (n,) and g (n,) in the units of v.
    """
    return InputModel(robot, table, options, integral_holds_loads=integral_holds_loads)(q, v)
