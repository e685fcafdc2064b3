"""Actuator electrical model and energy meter: what the servos draw from the battery bus.

Per actuator j, with output-shaft quantities (:mod:`mmqp.actuators`): τ the *load*
torque the servo delivers to its joint or wheels [N·m], ω the output speed [rad/s] and
α the output acceleration [rad/s²]::

    τ_m = τ + J_a α + b ω + τ_c tanh(ω/ω_ε)        motor torque at the output [N·m]
    i   = τ_m / k_t                                current [A]
    u   = R i + k_e ω                              motor voltage [V]
    p   = u i                                      electrical power at the motor [W]
    p_s = V_bus I_standby + d(p)                   drawn from the bus by the servo [W]
    d(p) = p / η_d          if p ≥ 0               (motoring, through the drive)
         = λ η_d p          if p < 0               (braking; λ = regeneration factor)
    P   = Σ_j p_s,j + P_electronics                bus power [W]
    E   = ∫ P dt [J],   Q = ∫ P / V_bus dt = E / V_bus [A·s]

Departures from the printed forms, on purpose:

* Coulomb friction is ``τ_c tanh(ω/ω_ε)`` rather than ``τ_c sign(ω)`` (the
  :class:`~mmqp.actuators.ActuatorSpec` docstring's steady-state form): the smoothing
  speed ω_ε (:data:`DEFAULT_SMOOTHING_SPEED`) keeps the power continuous through
  ω = 0 and makes a servo holding still draw no friction current.
* ``|u| ≤ V_bus`` (the model's design) is *reported*, not enforced: samples with
  ``|u| > V_bus`` are flagged (``saturated``) and metered as they are. Clipping belongs
  to the plant, which must then deliver less torque or speed.

Power breakdown: the servo power splits into the terms of :data:`ACTUATOR_TERMS`
(copper, mechanical, friction, rotor, gearbox, standby, drive losses and ``braking``,
the braking power not recovered, (1 − λ)|p| for p < 0), which
:mod:`mmqp.energy.terms` defines and computes; they add up to P at every sample.

Regeneration bound: every evaluation also carries ``p_s`` with λ = 1 (ideal
regeneration through the drive), and the meter integrates it; since λ η_d p ≥ η_d p
for p < 0, the bound is never above the energy metered with the model's own λ.

Integration rule: **rectangle** (one value per interval). Each sample k handed to
:meth:`EnergyMeter.add` stands for an interval of length dt_k during which the power is
the sample's: ``E = Σ_k P_k dt_k``, ``T = Σ_k dt_k``, and each term's energy is
``Σ_k term_k dt_k``. This matches a plant that holds the torque over each internal
step (evaluate at the step's start, or better its midpoint), it needs no sample from
the previous call, and it keeps the bookkeeping exact: the rule is linear, so the
integrated terms add up to the integrated power just as the samples do.

Summaries (:class:`EnergySummary`, :class:`EnergyLog`) and the paper's units
(:func:`charge_to_energy`: Table 1's "Energy consumed [J]" column is a charge in A·s,
docs/model.md) are in :mod:`mmqp.energy.summary`. Every name of those two modules that
callers use is re-exported here.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from ..actuators.table import ActuatorTable
from ..checks import check_flag, check_number, reject
from ..errors import ParameterError
from .kernel import TICK_TOTALS, is_samples, kernel_constants, meter_tick
from .scopes import scope_energies
from .summary import (
    PAPER_BUS_VOLTAGE,
    EnergyLog,
    EnergySummary,
    charge_to_energy,
    energy_to_charge,
)
from .terms import (
    ACTUATOR_TERMS,
    ENERGY_TERMS,
    SAMPLE_AXIS,
    EnergyEvaluation,
    power_terms,
)

__all__ = [
    "ACTUATOR_TERMS",
    "DEFAULT_SMOOTHING_SPEED",
    "ENERGY_TERMS",
    "PAPER_BUS_VOLTAGE",
    "EnergyEvaluation",
    "EnergyLog",
    "EnergyMeter",
    "EnergyModel",
    "EnergySummary",
    "TickPower",
    "charge_to_energy",
    "energy_to_charge",
]

#: Default smoothing speed ω_ε of the Coulomb friction tanh(ω/ω_ε) [rad/s]: the
#: friction torque reaches 76 % of τ_c at 0.01 rad/s and 99.9 % at 0.04 rad/s, far
#: below the servos' ~4 rad/s speed range.
DEFAULT_SMOOTHING_SPEED = 0.01

#: Number of per-actuator power terms (rows of a meter's breakdown).
_N_TERMS = len(ACTUATOR_TERMS)


@dataclass(frozen=True)
class EnergyModel:
    """The actuators' electrical model, built from an actuator table (never mutated).

    Attributes:
        table: The actuator table (:func:`mmqp.actuators.load_actuator_table`); its
            actuator order is the column order of every sample array.
        regeneration: Regeneration factor λ in [0, 1]: the fraction of the braking power
            (after the drive efficiency) returned to the bus; 0 (default) means the
            servos cannot regenerate (Dynamixel servos have no regenerative path), 1
            ideal regeneration; drives with regenerative braking reach 0.6–0.9. What is
            not returned is booked as the ``braking`` term.
        smoothing_speed: ω_ε of the Coulomb friction τ_c tanh(ω/ω_ε) [rad/s], > 0.
        include_rotor_inertia: Add J_a α to the load torque (default). Set False when the
            load torques handed to :meth:`evaluate` already contain the reflected rotor
            inertia (e.g. inverse dynamics on a model with armature); the
            ``rotor_kinetic`` term is then 0 and the rotor's power is in ``mechanical``.

    Raises:
        ParameterError: On construction, if ``table`` is not an ActuatorTable, λ is not a
            number in [0, 1], or ω_ε is not a finite number > 0.
    """

    table: ActuatorTable
    regeneration: float = 0.0
    smoothing_speed: float = DEFAULT_SMOOTHING_SPEED
    include_rotor_inertia: bool = True
    _k: dict[str, Any] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.table, ActuatorTable):
            accepted = "an ActuatorTable (mmqp.actuators.load_actuator_table())"
            raise reject("table", self.table, accepted)
        lam = check_number("regeneration", self.regeneration, 0.0, 1.0)
        eps = check_number(
            "smoothing_speed", self.smoothing_speed, 0.0, low_open=True, unit="rad/s"
        )
        check_flag("include_rotor_inertia", self.include_rotor_inertia)
        object.__setattr__(self, "regeneration", lam)
        object.__setattr__(self, "smoothing_speed", eps)

        specs = self.table.actuators
        eta = self.table.drive_efficiency
        v_bus = self.table.bus_voltage

        def column(attr: str) -> np.ndarray:
            values = np.array([getattr(spec, attr) for spec in specs], dtype=float)
            values.flags.writeable = False
            return values

        k_t = column("k_t")
        k_e = column("k_e")
        inertia = column("rotor_inertia")
        if not self.include_rotor_inertia:
            inertia = np.zeros_like(inertia)
        constants = {
            "n": len(specs),
            "names": self.table.names,
            "v_bus": v_bus,
            "inv_kt": 1.0 / k_t,
            "resistance": column("resistance"),
            "k_e": k_e,
            "gear": k_e / k_t - 1.0,
            "viscous": column("viscous_friction"),
            "coulomb": column("coulomb_friction"),
            "inertia": inertia,
            "inv_eps": 1.0 / eps,
            "standby": v_bus * column("standby_current"),
            "electronics": self.table.electronics_power,
            # d(p) = factor · p with factor = 1/η_d (p ≥ 0) or λ η_d (p < 0).
            "motoring": 1.0 / eta,
            "braking": lam * eta,
            "braking_regen": eta,
            "braking_drive": lam * (1.0 - eta),
            "braking_lost": 1.0 - lam,
            "ones": np.ones(len(specs)),  # row sums as a product: faster than sum(axis=1)
        }
        for value in constants.values():
            if isinstance(value, np.ndarray):
                value.flags.writeable = False
        object.__setattr__(self, "_k", constants)

    @property
    def names(self) -> tuple[str, ...]:
        """Actuator names, in table order: the columns of every (k, n) array."""
        return self._k["names"]

    @property
    def bus_voltage(self) -> float:
        """Bus voltage V_bus [V]."""
        return self._k["v_bus"]

    @property
    def electronics_power(self) -> float:
        """Power of the computer and boards, drawn whenever the robot is on [W]."""
        return self._k["electronics"]

    def _as_samples(self, name: str, value: Any) -> np.ndarray:
        """Return ``value`` as a (k, n) float array, or raise naming it (shape only)."""
        n = self._k["n"]
        try:
            array = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise reject(name, value, f"a (k, {n}) array of finite numbers") from exc
        if array.ndim != 2 or array.shape[1] != n:
            accepted = (
                f"(k, {n}), k samples of the {n} actuators {', '.join(self.names)} "
                f"(reshape one sample to (1, {n}))"
            )
            raise reject(f"{name}.shape", array.shape, accepted)
        return array

    def _raise_non_finite(self, **arrays: np.ndarray) -> None:
        """Raise naming the first input holding nan or inf (or the overflow)."""
        for name, array in arrays.items():
            if not np.isfinite(array).all():
                bad = np.argwhere(~np.isfinite(array))[0]
                raise reject(
                    f"{name}[{bad[0]}, {bad[1]}]",
                    float(array[tuple(bad)]),
                    f"a finite number (sample {bad[0]} of actuator {self.names[bad[1]]!r})",
                )
        raise ParameterError(
            "the bus power overflowed (inputs finite but too large for float64); accepted: "
            "torques, speeds and accelerations of physical size"
        )

    def evaluate(self, tau: Any, omega: Any, alpha: Any) -> EnergyEvaluation:
        """Evaluate the electrical model at k samples of the n actuators.

        Args:
            tau: (k, n) load torque the servos deliver at their output [N·m].
            omega: (k, n) output speed [rad/s].
            alpha: (k, n) output acceleration [rad/s²].

        Returns:
            Currents, voltages, powers, the power terms and the saturation flags.

        Raises:
            ParameterError: If an array is not (k, n), the shapes differ, or a value is
                not finite (the message names the array, the sample and the actuator).
        """
        tau = self._as_samples("tau", tau)
        omega = self._as_samples("omega", omega)
        alpha = self._as_samples("alpha", alpha)
        if not tau.shape == omega.shape == alpha.shape:
            shapes = (tau.shape, omega.shape, alpha.shape)
            accepted = f"one shape (k, {self._k['n']}) for all three"
            raise reject("(tau, omega, alpha) shapes", shapes, accepted)
        # Non-finite or overflowing inputs are reported below as a ParameterError, so
        # numpy's warnings about them would only be noise.
        with np.errstate(over="ignore", invalid="ignore"):
            ev = power_terms(self._k, tau, omega, alpha)
        # Any nan or inf in the inputs reaches τ_m (b, J_a ≥ 0 turn inf into inf or nan),
        # hence p and P: checking the (k,) bus power checks all three inputs.
        if not np.isfinite(ev.bus_power).all():
            self._raise_non_finite(tau=tau, omega=omega, alpha=alpha)
        return ev


class TickPower(NamedTuple):
    """The mean powers of one metered tick (:meth:`EnergyMeter.add_tick`).

    Attributes:
        servo_power: (n,) mean servo input power of each actuator over the tick [W].
        bus_power: Mean bus power over the tick [W].
    """

    servo_power: np.ndarray
    bus_power: float


class EnergyMeter:
    """Integrates an :class:`EnergyModel` over a run, tick by tick (rectangle rule).

    Each :meth:`add` is one control tick: k samples (the plant's internal steps), each
    standing for an interval dt_k. Energy, charge and time are ``Σ_k P_k dt_k``,
    ``Σ_k P_k dt_k / V_bus`` and ``Σ_k dt_k``; every term is integrated the same way, so
    the breakdown adds up (to rounding) to the energy.

    Args:
        model: The electrical model (it is not mutated; several meters may share it).
    """

    def __init__(self, model: EnergyModel) -> None:
        if not isinstance(model, EnergyModel):
            raise reject("model", model, "an EnergyModel")
        self._model = model
        self._kernel_columns, self._kernel_scalars = kernel_constants(model._k)
        n = len(model.names)
        self._tick_terms = np.empty((_N_TERMS, n))
        self._tick_columns = np.empty((5, n))
        self._tick_totals = np.empty(len(TICK_TOTALS))
        self._last_steps: tuple[tuple[float, int], np.ndarray] = ((math.nan, 0), np.zeros(0))
        self.reset()

    def reset(self) -> None:
        """Forget every sample: energies, time, peak power and the log back to zero."""
        n = len(self._model.names)
        self._energy = 0.0
        self._energy_regen = 0.0
        self._duration = 0.0
        self._peak = -math.inf
        self._by_actuator = np.zeros(n)
        self._terms = np.zeros((_N_TERMS, n))
        self._electronics = 0.0
        self._saturated_time = np.zeros(n)
        self._reading_charge = np.zeros(n)
        self._rows: list[tuple[Any, ...]] = []
        self._unsaturated = np.zeros(n, dtype=bool)
        self._unsaturated.flags.writeable = False

    @property
    def model(self) -> EnergyModel:
        """The electrical model the meter integrates."""
        return self._model

    @property
    def names(self) -> tuple[str, ...]:
        """Actuator names, in table order."""
        return self._model.names

    @property
    def energy(self) -> float:
        """Energy so far, E = ∫ P dt [J]."""
        return self._energy

    @property
    def energy_regen_bound(self) -> float:
        """Energy so far metered with λ = 1 [J]."""
        return self._energy_regen

    @property
    def charge(self) -> float:
        """Charge so far, Q = E / V_bus [A·s]."""
        return self._energy / self._model.bus_voltage

    @property
    def duration(self) -> float:
        """Metered time so far, T = Σ dt [s]."""
        return self._duration

    @property
    def peak_power(self) -> float:
        """Largest bus power sample so far [W] (−inf before the first sample)."""
        return self._peak

    def _check_dt(self, dt: Any, k: int) -> np.ndarray:
        """Return the (k,) interval lengths [s] of the samples, from a scalar or an array."""
        accepted = f"a number > 0 [s], or a (k,) = ({k},) array of them"
        if isinstance(dt, numbers.Real) and not isinstance(dt, bool):
            step = float(dt)
            if not (math.isfinite(step) and step > 0.0):
                raise reject("dt", dt, accepted)
            return np.full(k, step)
        try:
            steps = np.asarray(dt, dtype=float)
        except (TypeError, ValueError) as exc:
            raise reject("dt", dt, accepted) from exc
        if steps.shape != (k,):
            raise reject("dt.shape", steps.shape, f"({k},), one interval per sample")
        if not (np.isfinite(steps).all() and (steps > 0.0).all()):
            raise reject("dt", steps, accepted)
        return steps

    def add(self, tau: Any, omega: Any, alpha: Any, dt: Any) -> EnergyEvaluation:
        """Meter one tick of k samples.

        Args:
            tau: (k, n) load torque at the servo outputs [N·m].
            omega: (k, n) output speed [rad/s].
            alpha: (k, n) output acceleration [rad/s²].
            dt: Length of the interval each sample stands for [s]: one number for
                evenly spaced samples, or a (k,) array.

        Returns:
            The model's evaluation of the samples (for the caller's own use).

        Raises:
            ParameterError: If an array has the wrong shape or a non-finite value, or dt
                is not > 0. Nothing is metered then.
        """
        ev = self._model.evaluate(tau, omega, alpha)
        steps = self._check_dt(dt, ev.bus_power.shape[0])
        span = float(steps.sum())
        energy = float(steps @ ev.bus_power)
        by_actuator = steps @ ev.servo_power
        motor_current = steps @ ev.current
        if np.count_nonzero(ev.saturated):
            self._saturated_time += steps @ ev.saturated
            saturated = ev.saturated.any(axis=SAMPLE_AXIS)
        else:
            saturated = self._unsaturated
        self._energy += energy
        self._energy_regen += float(steps @ ev.bus_power_regen)
        self._duration += span
        self._by_actuator += by_actuator
        self._reading_charge += steps @ np.abs(ev.current)
        self._terms += steps @ ev.terms
        self._electronics += self._model.electronics_power * span
        self._peak = max(self._peak, float(ev.bus_power.max()))
        v_bus = self._model.bus_voltage
        self._rows.append(
            (
                self._duration,
                span,
                energy / span,
                self._energy,
                self._energy / v_bus,
                motor_current / span,
                by_actuator / (span * v_bus),
                saturated,
            )
        )
        return ev

    def _tick_steps(self, dt: Any, k: int) -> np.ndarray:
        """:meth:`_check_dt`, reusing the last (k,) array for the same number dt."""
        if type(dt) is float and self._last_steps[0] == (dt, k):
            return self._last_steps[1]
        steps = self._check_dt(dt, k)
        if type(dt) is float:
            steps.flags.writeable = False
            self._last_steps = ((dt, k), steps)
        return steps

    def add_tick(self, tau: Any, omega: Any, alpha: Any, dt: Any) -> TickPower:
        """Meter one tick of k samples as :meth:`add` does, in one compiled pass.

        The same integrals (to a few ulps: only the summation order differs) without
        building the model's (k, n) evaluation; returns the tick's mean powers only.

        Args:
            tau: (k, n) load torque at the servo outputs [N·m].
            omega: (k, n) output speed [rad/s].
            alpha: (k, n) output acceleration [rad/s²].
            dt: Interval each sample stands for [s]: a number, or a (k,) array.

        Returns:
            The tick's mean servo powers (n,) and mean bus power [W].

        Raises:
            ParameterError: As :meth:`add`; nothing is metered then.
        """
        model = self._model
        if not all(is_samples(a, self._kernel_columns.shape[1]) for a in (tau, omega, alpha)):
            tau = model._as_samples("tau", tau)
            omega = model._as_samples("omega", omega)
            alpha = model._as_samples("alpha", alpha)
        if not tau.shape == omega.shape == alpha.shape:
            model.evaluate(tau, omega, alpha)  # raises, naming the shapes
        k = tau.shape[SAMPLE_AXIS]
        steps = self._tick_steps(dt, k)
        terms, columns, totals = self._tick_terms, self._tick_columns, self._tick_totals
        meter_tick(
            np.ascontiguousarray(tau), np.ascontiguousarray(omega), np.ascontiguousarray(alpha),
            steps, self._kernel_columns, self._kernel_scalars, terms, columns, totals,
        )  # fmt: skip
        energy, energy_regen, span, peak, bus_sum, saturated_any = totals.tolist()
        if not math.isfinite(bus_sum):
            with np.errstate(over="ignore", invalid="ignore"):
                model.evaluate(tau, omega, alpha)  # raises, naming the array and sample
        if saturated_any:
            self._saturated_time += columns[3]
            saturated = columns[3] > 0.0
        else:
            saturated = self._unsaturated
        self._energy += energy
        self._energy_regen += energy_regen
        self._duration += span
        self._by_actuator += columns[0]
        self._reading_charge += columns[2]
        self._terms += terms
        self._electronics += model.electronics_power * span
        self._peak = max(self._peak, peak)
        v_bus = model.bus_voltage
        self._rows.append(
            (
                self._duration,
                span,
                energy / span,
                self._energy,
                self._energy / v_bus,
                columns[1] / span,
                columns[0] / (span * v_bus),
                saturated,
            )
        )
        return TickPower(columns[4] / k, bus_sum / k)

    def log(self) -> EnergyLog:
        """Return the per-tick record so far (one row per :meth:`add`)."""
        n = len(self.names)
        if self._rows:
            columns = list(zip(*self._rows, strict=True))
            scalars = [np.array(col, dtype=float) for col in columns[:5]]
            motor, bus = (np.array(col, dtype=float) for col in columns[5:7])
            saturated = np.array(columns[7], dtype=bool)
        else:
            scalars = [np.zeros(0) for _ in range(5)]
            motor = np.zeros((0, n))
            bus = np.zeros((0, n))
            saturated = np.zeros((0, n), dtype=bool)
        time, duration, bus_power, energy, charge = scalars
        return EnergyLog(
            names=self.names,
            time=time,
            duration=duration,
            bus_power=bus_power,
            energy=energy,
            charge=charge,
            motor_current=motor,
            bus_current=bus,
            saturated=saturated,
        )

    def summary(self, distance: float) -> EnergySummary:
        """Return the run's energy figures.

        Args:
            distance: Distance covered along the path [m], finite and ≥ 0.

        Returns:
            The frozen summary (J, A·s, A, W, J/m, m/J, breakdowns).

        Raises:
            ParameterError: If ``distance`` is negative or not finite, or nothing has been
                metered yet.
        """
        d = check_number("distance", distance, 0.0, unit="m")
        if self._duration <= 0.0:
            raise ParameterError(
                "the meter holds no samples (duration 0 s); call add() before summary()"
            )
        names = self.names
        v_bus = self._model.bus_voltage
        energy = self._energy
        charge = energy / v_bus
        by_term = {term: float(self._terms[t].sum()) for t, term in enumerate(ACTUATOR_TERMS)}
        by_term["electronics"] = float(self._electronics)
        breakdown = {
            name: {term: float(self._terms[t, j]) for t, term in enumerate(ACTUATOR_TERMS)}
            for j, name in enumerate(names)
        }
        reading = {name: float(q) for name, q in zip(names, self._reading_charge, strict=True)}
        metered = {"energy": energy, "by_term": by_term, "bus_voltage": v_bus}
        return EnergySummary(
            energy=energy,
            energy_regen_bound=self._energy_regen,
            charge=charge,
            mean_current=charge / self._duration,
            mean_power=energy / self._duration,
            peak_power=self._peak,
            duration=self._duration,
            distance=d,
            energy_per_metre=energy / d if d > 0.0 else None,
            metres_per_joule=d / energy if energy > 0.0 else None,
            bus_voltage=v_bus,
            regeneration=self._model.regeneration,
            by_actuator={name: float(e) for name, e in zip(names, self._by_actuator, strict=True)},
            by_term=by_term,
            breakdown=breakdown,
            saturated_time={
                name: float(t) for name, t in zip(names, self._saturated_time, strict=True)
            },
            reading_charge=reading,
            scopes=scope_energies({**metered, "reading_charge": reading}),
        )
