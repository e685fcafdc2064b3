"""The simulated robot: rigid-body dynamics, per-motor velocity loops, skid-steer ground forces.

The plant integrates the reduced equation of motion of the robot (v = [u, ω, q̇_arm],
n coordinates, see :mod:`mmqp.robot`)::

    (M̄ + D) v̇ + c̄ + ḡ = Aᵀ (τ_m − f(ω)) + Q_g(q, v) + d̄                    (P1)

with

* ``A`` (n × n): the map from v to the n motors' OUTPUT speeds ω = A v, in the
  actuator table's order (:func:`mmqp.plant.drive.motor_map`). An arm motor turns its
  joint 1:1; a side motor turns the two wheels of its side through a chain,
  ω_side = w_side / chain_ratio, with the skid-steer wheel speeds
  w_L,R = (u ∓ ω·χ·track/2) / r.
* ``M̄`` the rigid bodies' mass matrix reduced through the no-side-slip map S
  (Pinocchio's CRBA) and ``D = Aᵀ diag(J_a) A`` the rotor inertias. Pinocchio already
  holds the rotor inertias as armature (``Robot`` puts J_a on the arm joints and
  J_a / (2·chain_ratio²) on each wheel, spinning at the *geometric* rate of S, so
  ``Robot.dynamics`` returns M̄ + D but for that); the plant replaces the wheel term by
  the rotors' true speed A v, which differs from S only in turning (χ ≠ 1). The
  rotor inertia is therefore counted once.
* ``c̄`` Coriolis and centrifugal terms, ``ḡ`` gravity (flat, horizontal ground).
* ``f(ω) = b ω + τ_c tanh(ω/ω_ε)`` each motor's own friction (viscous and smoothed
  Coulomb, from the actuator table; ω_ε = :data:`~mmqp.plant.options.FRICTION_SPEED`,
  the energy meter's smoothing speed, so that the meter, adding f back to the load
  torque, recovers τ_m).
* ``Q_g`` the ground forces (generalized forces in v), see :mod:`mmqp.plant.ground`.
* ``d̄`` optional bounded disturbances (generalized forces), uniform in ±amplitude per
  coordinate, drawn from a seeded generator, held constant over each control period.

Velocity loops. Each motor runs a PI loop on its own output speed, as a Dynamixel in
velocity mode does (default gains: :mod:`mmqp.plant.drive`)::

    ω_ref = A v_ref,   e = ω_ref − ω,   τ_m = sat(K_P e + I),   İ = K_I e

``sat`` clips τ_m to the torque limit |τ_m| ≤ torque_limit and to what the bus voltage
can drive, |R τ_m/k_t + k_e ω| ≤ V_bus, i.e.
``k_t (−V_bus − k_e ω)/R ≤ τ_m ≤ k_t (V_bus − k_e ω)/R``. The integral state is clamped
to the same bounds (anti-windup). The internal steps and their integration are in
:mod:`mmqp.plant.stepping`.

Segments. A full CRBA per 1 ms step would cost ~40 µs in Python, so the dynamics are
evaluated once per segment (``dynamics_every`` internal steps; one control period by
default): M̄ (CRBA), C̄ v + ḡ and its derivatives (RNEA derivatives), the normal loads
and the disturbance. Within the segment M̄ is held and C̄ v + ḡ is linearised in the
configuration travelled since the segment's start and in v, which makes the
freezing error second order. Measured on the 100 m ellipse (the kinematic
controller's v_c replayed as v_ref, 287 s): the once-per-tick plant and one updated
every step differ by at most 1.1e-6 m/s or rad/s in velocity, 3e-8 m in the base
position, 4e-4 N·m in motor torque and 1e-7 (relative) in the motors' work; in the
hardest case, the unpowered arm falling freely at up to 20 J of kinetic energy, the
energy drifts by 5–20 % over 10 s with 50 ms segments and by 0.4–1.3 % with 5 ms
segments (0.2–0.9 %, the integrator's own error, with 1 ms). Each step's torque is
checked against the saturation bounds as the segment runs; a segment where any
torque or integral state would clip is run again with clipping.

Cost. Per segment: Pinocchio's RNEA derivatives, CRBA and centre of mass, then one
compiled call each for the segment's matrix, its internal steps, the base's arcs,
and per period one for the records (:mod:`mmqp.plant.kernel`,
:mod:`mmqp.plant.assembly`, numba). A control period of 50 steps costs 4–5× less
than it did as NumPy code (0.45 ms, 9 µs a step; docs/benchmarks.md has the figures).

The velocity-input model of eq. (2), ``M v̇ + C v + g = v_ref``, follows from (P1)
and the loops; see :class:`mmqp.plant.compensation.InputModel`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import pinocchio as pin

from ..actuators.table import ActuatorTable, load_actuator_table
from ..checks import check_number, reject
from ..errors import SimulationError
from .assembly import GROUND_MODEL_CODES, ground_power, period_records, segment_matrix
from .drive import YAW, build_drive
from .ground import (
    _SERIES_BELOW,
    GroundForces,
    _combined_constants,
    com_in_base,
    ground_forces,
    wheel_loads,
    yaw_factor,
    yaw_smoothing,
)
from .options import PlantOptions
from .stepping import (
    Segment,
    StepLog,
    advance,
    run_clipped,
    run_unclipped,
    step_constants,
    torque_bounds,
)

if TYPE_CHECKING:
    from ..robot.robot import Robot

__all__ = ["Plant", "PlantStep"]

#: Relative tolerance for T0 being a whole number of internal steps.
_STEP_TOLERANCE = 1e-9


class PlantStep(NamedTuple):
    """What one :meth:`Plant.step` did: the end state and every internal step's figures.

    Per-step arrays have k = T0/dt rows; actuator arrays have one column per motor in
    the actuator table's order (:attr:`Plant.actuator_names`). Row j describes internal
    step j, from ω_j−1 to ω_j: ``tau_m[j]`` is the torque held during it, ``alpha[j]``
    = (ω_j − ω_j−1)/dt and ``omega[j]`` = (ω_j−1 + ω_j)/2 the step's mid speed, so that
    the rectangle rule of the energy meter is exact: Σ τ_m·omega·dt is the motors'
    work, Σ J_a·alpha·omega·dt the change of the rotors' kinetic energy.

    Attributes:
        q: (nq,) configuration at the end.
        v: (n,) velocity at the end.
        t: (k,) time at the end of each internal step [s].
        tau_m: (k, n_act) motor torque at the output shaft [N·m] (current × k_t).
        tau: (k, n_act) load torque τ = τ_m − J_a α − f(ω) [N·m]: what the motor
            delivers to its joint or wheels; the energy meter adds J_a α and f(ω)
            (b ω + τ_c tanh(ω/ω_ε)) back.
        omega: (k, n_act) output speed at the middle of each step [rad/s].
        alpha: (k, n_act) output acceleration [rad/s²].
        friction: (k, n_act) the motor's own friction f(omega) [N·m].
        torque_saturated: (k, n_act) τ_m was clipped at the torque limit.
        voltage_saturated: (k, n_act) τ_m was clipped at the bus-voltage bound.
        ground_power: (k,) power dissipated by the ground forces (rolling resistance
            and turning friction) [W], ≥ 0.
    """

    q: np.ndarray
    v: np.ndarray
    t: np.ndarray
    tau_m: np.ndarray
    tau: np.ndarray
    omega: np.ndarray
    alpha: np.ndarray
    friction: np.ndarray
    torque_saturated: np.ndarray
    voltage_saturated: np.ndarray
    ground_power: np.ndarray


class Plant:
    """The simulated mobile manipulator (see the module docstring for the equations).

    Attributes:
        robot: The robot (kinematics, S, integrate); its model is not mutated (the plant
            works on its own copy, with the masses scaled by ``options.mass_scale``).
        table: The actuator table.
        options: The options.
        actuator_names: Actuator names, the column order of every PlantStep array.
        A: (n_act, n) map from v to the motors' output speeds.
        track_factor: The effective track factor χ used.
        kp: (n_act,) proportional gains [N·m·s/rad].
        ki: (n_act,) integral gains [N·m/rad].
        mass: Total mass of the plant (after ``mass_scale``) [kg].
        q: (nq,) current configuration (a copy).
        v: (n,) current velocity (a copy).
        t: Current time [s].
        steps: Internal steps taken since the last reset.

    Args:
        robot: The robot.
        table: The actuator table; None for the shipped one (``urdf/actuators.toml``).
        options: The options; None for the defaults.

    Raises:
        ParameterError: A physical parameter or an option is not accepted, or the
            table does not match the robot (the message names the value).
    """

    def __init__(
        self,
        robot: Robot,
        table: ActuatorTable | None = None,
        options: PlantOptions | None = None,
    ) -> None:
        self.robot = robot
        self.options = options if options is not None else PlantOptions()
        self.table = table if table is not None else load_actuator_table()
        self._drive = build_drive(robot, self.table, self.options)
        model = _scaled_model(robot, self.options.mass_scale)
        self._model = model
        self._data = model.createData()
        self.mass = float(sum(inertia.mass for inertia in model.inertias))
        check_number("total mass", self.mass, 0.0, low_open=True, unit="kg", where=_where(robot))
        self._gravity = float(-model.gravity.linear[2])
        self._rng = np.random.default_rng(self.options.seed)
        self._constants = step_constants(self._drive)
        self._lower = np.tril_indices(model.nv, -1)
        self._S = np.ascontiguousarray(robot.S, dtype=float)
        self._zero_acceleration = np.zeros(model.nv)
        self._root_q = model.joints[model.getJointId("root_joint")].idx_q
        n = robot.n
        self._q = pin.neutral(model)
        self._v = np.zeros(n)
        self._integral = np.zeros(n)
        self._steps = 0
        self.reset(self._q)

    # ------------------------------------------------------------------ properties
    @property
    def actuator_names(self) -> tuple[str, ...]:
        """Actuator names in table order (the columns of every PlantStep array)."""
        return self._drive.names

    @property
    def A(self) -> np.ndarray:
        """(n_act, n) map from v to the motors' output speeds (read-only)."""
        return self._drive.A

    @property
    def track_factor(self) -> float:
        """The effective track factor χ used."""
        return self._drive.chi

    @property
    def kp(self) -> np.ndarray:
        """(n_act,) proportional gains [N·m·s/rad] (read-only)."""
        return self._drive.kp

    @property
    def ki(self) -> np.ndarray:
        """(n_act,) integral gains [N·m/rad] (read-only)."""
        return self._drive.ki

    @property
    def q(self) -> np.ndarray:
        """(nq,) current configuration (a copy)."""
        return self._q.copy()

    @property
    def v(self) -> np.ndarray:
        """(n,) current velocity [u m/s, ω rad/s, arm rad/s] (a copy)."""
        return self._v.copy()

    @property
    def t(self) -> float:
        """Current time since the last reset [s]."""
        return self._steps * self.options.dt

    @property
    def steps(self) -> int:
        """Internal steps taken since the last reset."""
        return self._steps

    @property
    def integral(self) -> np.ndarray:
        """(n_act,) the loops' integral states [N·m] (a copy)."""
        return self._integral.copy()

    # ------------------------------------------------------------------ state
    def reset(self, q: np.ndarray, v: np.ndarray | None = None) -> None:
        """Put the robot at configuration q (nq,) with velocity v (n,) (default 0), t = 0.

        With ``options.preload`` the loops' integral states are set to the torque
        that holds the state (gravity, Coriolis, friction and ground forces at v);
        otherwise they start at 0. The disturbance generator is re-seeded.

        Raises:
            ParameterError: q or v has the wrong shape or a non-finite entry.
        """
        nq, n = self._model.nq, self.robot.n
        q = np.array(q, dtype=float)
        v = np.zeros(n) if v is None else np.array(v, dtype=float)
        if q.shape != (nq,) or not np.all(np.isfinite(q)):
            raise reject("q", q, f"a finite array of shape ({nq},)")
        if v.shape != (n,) or not np.all(np.isfinite(v)):
            raise reject("v", v, f"a finite array of shape ({n},)")
        self._q, self._v = q, v
        self._steps = 0
        self._rng = np.random.default_rng(self.options.seed)
        self._integral = np.zeros(n)
        if self.options.preload:
            d = self._drive
            _, nle, _, _, ground = self._dynamics(q, v)
            omega = d.A @ v
            tanh = np.tanh(omega / self.options.friction_speed)
            hold = d.A_inv.T @ nle + d.b * omega + (d.tc + ground.rolling) * tanh
            hold += d.A_inv.T[:, YAW] * ground.moment * float(yaw_factor(d, ground, v[0], v[YAW]))
            lo, hi = self._bounds(omega)
            self._integral = np.minimum(np.maximum(hold, lo), hi)

    def wheel_loads(self, q: np.ndarray | None = None) -> np.ndarray:
        """Return the (4,) normal loads [N] of the wheels fl, rl, fr, rr at q (default: now)."""
        q = self._q if q is None else np.asarray(q, dtype=float)
        com = pin.centerOfMass(self._model, self._data, q, False)
        return wheel_loads(self._drive, self.mass, self._gravity, com_in_base(self.robot, com, q))

    def _bounds(self, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds (n_act,) of τ_m at output speed omega (n_act,)."""
        return torque_bounds(self._drive, omega)

    def _dynamics(
        self, q: np.ndarray, v: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, GroundForces]:
        """The dynamics at (q, v), reduced to v.

        Returns:
            M̄ (n, n) with the rotors; C̄ v + ḡ (n,); its derivatives (n, n) with
            respect to the configuration (along S) and to v; the ground constants.
        """
        m, data, S = self._model, self._data, self.robot.S
        pin.crba(m, data, q)
        M = data.M  # upper triangle filled by CRBA
        M[self._lower] = M.T[self._lower]
        M_bar = S.T @ M @ S + self._drive.rotor_fix
        d_dq, d_dv, _ = pin.computeRNEADerivatives(m, data, q, S @ v, self._zero_acceleration)
        nle = S.T @ data.tau
        com = pin.centerOfMass(m, data, q, False)
        loads = wheel_loads(self._drive, self.mass, self._gravity, com_in_base(self.robot, com, q))
        return M_bar, nle, S.T @ d_dq @ S, S.T @ d_dv @ S, ground_forces(self._drive, loads)

    def _segment(self, q: np.ndarray, v: np.ndarray, disturbance: np.ndarray) -> Segment:
        """The constants of the next segment of internal steps, from (q, v) at its start.

        C̄ v + ḡ is linearised about the segment's start in the configuration (through
        the motor angles travelled since, Δθ = A Δ∫v) and in v; M̄ is held. With
        AM = A M̄⁻¹ and step = dt·AM Aᵀ, the explicit velocity change of a step is
        ``big @ X``, X = [τ or I, e, ω, tanh(ω/ω_ε), Δθ/dt, f_yaw(ω), 1],
        with the column blocks step, step·K_P, −step·b − dt·AM ∂c̄/∂v A⁻¹,
        −step·(τ_c + rolling), −dt²·AM ∂c̄/∂q A⁻¹, −dt·moment·AM[:, ω] and
        dt·AM (d̄ − c̄ + ∂c̄/∂v v); the implicit Coulomb slope is dt·diag(step)·τ_c/ω_ε.
        Pinocchio's algorithms run here; the reduction through S and the matrix are one
        compiled call (:func:`~mmqp.plant.assembly.segment_matrix`).
        """
        d, m, data = self._drive, self._model, self._data
        n = d.A.shape[0]
        d_dq, d_dv, _ = pin.computeRNEADerivatives(
            m, data, q, self.robot.S @ v, self._zero_acceleration
        )
        M_upper = pin.crba(m, data, q)
        com = pin.centerOfMass(m, data, q, False)
        loads = wheel_loads(d, self.mass, self._gravity, com_in_base(self.robot, com, q))
        ground = ground_forces(d, loads)
        big = np.empty((n, 5 * n + 2))
        implicit = np.empty(n)
        implicit0 = np.empty(n)
        segment_matrix(
            M_upper, d_dq, d_dv, data.tau, self._S, d.rotor_fix, d.A, d.A_inv, d.kp, d.b,
            d.tc + ground.rolling, float(ground.moment), v, disturbance,
            self.options.dt, self.options.friction_speed, big, implicit, implicit0,
        )  # fmt: skip
        return Segment(big=big, implicit=implicit, implicit0=implicit0, ground=ground)

    # ------------------------------------------------------------------ stepping
    def step(self, v_ref: np.ndarray, T0: float, *, torque: np.ndarray | None = None) -> PlantStep:
        """Run one control period T0 with the velocity reference v_ref held.

        Args:
            v_ref: (n,) velocity reference [u m/s, ω rad/s, arm rad/s]; the motors'
                references are A v_ref.
            T0: Control period [s], a whole number of internal steps.
            torque: Optional (n_act,) motor torques [N·m] held over the period
                instead of the velocity loops (current mode; still saturated);
                ``np.zeros(n_act)`` turns the motors off. The integral states are
                left as they are.

        Returns:
            The end state and the per-internal-step figures.

        Raises:
            ParameterError: T0 is not a positive whole number of internal steps, or an
                array has the wrong shape.
            SimulationError: v_ref or the state went non-finite (the message names the
                internal step and its time); the plant keeps the state it had before
                the call.
        """
        k, v_ref, torque = self._check_step(v_ref, T0, torque)
        n = self.robot.n
        d = self._drive
        amp = self.options.disturbance
        disturbance = (
            np.zeros(n) if amp is None else self._rng.uniform(-1.0, 1.0, n) * np.asarray(amp)
        )
        log = StepLog.empty(k, n)
        omega_start = d.A @ self._v
        with np.errstate(all="ignore"):
            q, omega, integral, saturated, grounds = self._run_segments(
                d.A @ v_ref, torque, disturbance, omega_start, log
            )
            return self._finish(q, omega, integral, omega_start, log, saturated, grounds)

    def _check_step(
        self, v_ref: np.ndarray, T0: float, torque: np.ndarray | None
    ) -> tuple[int, np.ndarray, np.ndarray | None]:
        """Check :meth:`step`'s arguments; return (k internal steps, v_ref, torque) as arrays.

        Raises:
            ParameterError: T0 is not a positive whole number of internal steps, or an
                array has the wrong shape.
            SimulationError: v_ref is not finite.
        """
        dt, n = self.options.dt, self.robot.n
        T0 = check_number("T0", T0, 0.0, low_open=True, unit="s")
        k = round(T0 / dt)
        if k < 1 or abs(k * dt - T0) > _STEP_TOLERANCE * max(T0, dt):
            raise reject("T0", T0, f"a whole number k >= 1 of internal steps dt = {dt!r} s")
        v_ref = np.asarray(v_ref, dtype=float)
        if v_ref.shape != (n,):
            raise reject("v_ref.shape", v_ref.shape, f"({n},)")
        if not np.isfinite(v_ref).all():
            raise SimulationError(
                f"v_ref = {v_ref.tolist()} is not finite at internal step {self._steps} "
                f"(t = {self.t:.4f} s); the plant stopped there"
            )
        if torque is not None:
            torque = np.asarray(torque, dtype=float)
            if torque.shape != (n,) or not np.all(np.isfinite(torque)):
                raise reject("torque", torque, f"a finite array of shape ({n},) [N·m]")
        return k, v_ref, torque

    def _run_segments(
        self,
        omega_ref: np.ndarray,
        torque: np.ndarray | None,
        disturbance: np.ndarray,
        omega_start: np.ndarray,
        log: StepLog,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool, list[tuple[int, int, GroundForces]]]:
        """Run the control period's segments from the current state; fill ``log``.

        Returns:
            (q, ω, I) at the end, whether any segment ran with clipping, and each
            segment's (start, stop, ground constants).
        """
        d, dt = self._drive, self.options.dt
        k = log.omega.shape[0]
        every = self.options.dynamics_every or k
        q, omega, integral = self._q, omega_start, self._integral
        saturated = False
        grounds: list[tuple[int, int, GroundForces]] = []
        for start in range(0, k, every):
            stop = min(start + every, k)
            seg = self._segment(q, d.A_inv @ omega, disturbance)
            fast = None
            if torque is None:
                fast = self._run_fast(seg, omega, integral, omega_ref, start, stop, log)
            if fast is None:
                saturated = True
                omega, integral = self._run_clipped(
                    seg, omega, integral, omega_ref, torque, start, stop, log
                )
            else:
                omega, integral = fast
            rows = log.omega[start:stop]
            self._check_finite(rows, start)
            q = advance(self.robot, self._root_q, q, rows, d.A_inv, dt)
            grounds.append((start, stop, seg.ground))
        return q, omega, integral, saturated, grounds

    def _check_finite(self, rows: np.ndarray, start: int) -> None:
        """Raise SimulationError naming the first internal step whose speeds are not finite."""
        if not np.isfinite(rows).all():
            bad = start + int(np.argmax(~np.isfinite(rows).all(axis=1)))
            step = self._steps + bad
            raise SimulationError(
                f"the plant state is not finite at internal step {step} "
                f"(t = {(step + 1) * self.options.dt:.4f} s); the plant stopped there"
            )

    def _run_fast(
        self,
        seg: Segment,
        omega: np.ndarray,
        integral: np.ndarray,
        omega_ref: np.ndarray,
        start: int,
        stop: int,
        log: StepLog,
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """Run steps start..stop − 1 without clipping (:func:`~mmqp.plant.stepping.run_unclipped`).

        Returns (ω, I) at the end, or None if the segment must be run with clipping.
        """
        return run_unclipped(
            self._drive, seg, omega, integral, omega_ref, start, stop, log, self._constants
        )

    def _run_clipped(
        self,
        seg: Segment,
        omega: np.ndarray,
        integral: np.ndarray,
        omega_ref: np.ndarray,
        torque: np.ndarray | None,
        start: int,
        stop: int,
        log: StepLog,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Run steps start..stop − 1 with clipping (:func:`~mmqp.plant.stepping.run_clipped`)."""
        return run_clipped(
            self._drive, seg, omega, integral, omega_ref, torque, start, stop, log, self._constants
        )

    def _finish(
        self,
        q: np.ndarray,
        omega: np.ndarray,
        integral: np.ndarray,
        omega_start: np.ndarray,
        log: StepLog,
        saturated: bool,
        grounds: list[tuple[int, int, GroundForces]],
    ) -> PlantStep:
        """Commit the new state and build the PlantStep from the logs (compiled records)."""
        d, opts, dt = self._drive, self.options, self.options.dt
        tau_m, after = log.tau_m, log.omega
        k, n = tau_m.shape
        alpha, middle = np.empty((k, n)), np.empty((k, n))
        friction, load = np.empty((k, n)), np.empty((k, n))
        period_records(
            omega_start, tau_m, after, d.J, d.b, d.tc, opts.friction_speed, dt,
            alpha, middle, friction, load,
        )  # fmt: skip
        for start, stop, ground in grounds:
            self._ground_power(ground, middle[start:stop], log.ground_power[start:stop])
        if saturated:
            before = np.vstack((omega_start[None, :], after[:-1]))
            lo, hi = self._bounds(before)
            limit = np.broadcast_to(d.torque_limit, before.shape)
            clipped_hi = log.command > tau_m
            clipped_lo = log.command < tau_m
            voltage_hi = hi < limit
            voltage_lo = lo > -limit
            voltage_sat = (clipped_hi & voltage_hi) | (clipped_lo & voltage_lo)
            torque_sat = (clipped_hi & ~voltage_hi) | (clipped_lo & ~voltage_lo)
        else:
            torque_sat = np.zeros((k, n), dtype=bool)
            voltage_sat = torque_sat.copy()
        t = (self._steps + np.arange(1, k + 1)) * dt
        self._q = q
        self._v = d.A_inv @ omega
        self._integral = integral
        self._steps += k
        return PlantStep(
            q=q.copy(),
            v=self._v.copy(),
            t=t,
            tau_m=tau_m,
            tau=load,
            omega=middle,
            alpha=alpha,
            friction=friction,
            torque_saturated=torque_sat,
            voltage_saturated=voltage_sat,
            ground_power=log.ground_power,
        )

    def _ground_power(self, ground: GroundForces, omega: np.ndarray, out: np.ndarray) -> None:
        """Write into out (k,) the power [W] the ground dissipates at the (k, n_act) speeds.

        One compiled call (:func:`~mmqp.plant.assembly.ground_power`): the NumPy
        expressions of :func:`~mmqp.plant.ground.yaw_factor` and the rolling
        resistance, summed in another order (a few ulps).
        """
        d = self._drive
        smoothing, (kr, half, eps2, _, _) = yaw_smoothing(d), _combined_constants(d)
        ground_power(
            omega, ground.rolling, float(ground.moment), d.A_inv[0], d.A_inv[YAW],
            self.options.friction_speed, GROUND_MODEL_CODES[d.options.ground],
            (smoothing, kr, half, eps2, float(ground.left_share), _SERIES_BELOW), out,
        )  # fmt: skip


def _where(robot: Robot) -> str:
    return f"robot {robot.spec.name!r}: "


def _scaled_model(robot: Robot, scale: float) -> pin.Model:
    """Return a copy of the robot's Pinocchio model with every link's mass and inertia scaled.

    Raises:
        ParameterError: A body's mass is negative or not finite.
    """
    model = pin.Model(robot.model)
    for i, inertia in enumerate(model.inertias):
        check_number(
            f"mass of body {model.names[i]!r}", inertia.mass, 0.0, unit="kg", where=_where(robot)
        )
        if scale != 1.0:
            model.inertias[i] = pin.Inertia(
                scale * inertia.mass, inertia.lever, scale * inertia.inertia
            )
    return model
