"""The actuators' power terms: their names, the evaluation record, the equations.

Power breakdown. Since ``u i = R i² + (k_e/k_t) τ_m ω`` and
``τ_m ω = τ ω + J_a α ω + b ω² + τ_c tanh(ω/ω_ε) ω``, the servo power of
:mod:`mmqp.energy`'s model splits into the terms of :data:`ACTUATOR_TERMS`::

    copper            R i²                          winding loss
    mechanical        τ ω                           what reaches the joint (< 0 when braking)
    viscous_friction  b ω²
    coulomb_friction  τ_c tanh(ω/ω_ε) ω
    rotor_kinetic     J_a α ω                       rate of change of the rotor's kinetic energy
    gearbox           (k_e/k_t − 1) τ_m ω           the gearbox term (k_e ≠ k_t in the table)
    standby           V_bus I_standby
    drive_loss        (1/η_d − 1) p  motoring;  λ (1 − η_d) |p|  braking (the drive's loss
                      on the regenerated power)
    braking           (1 − λ) |p|  braking (p < 0): braking, not recovered — the motor's
                      negative power that never reaches the bus (dissipated in the drive's
                      braking circuit and the winding); 0 when motoring

and ``P = Σ_j Σ_terms + P_electronics`` (:data:`ENERGY_TERMS` adds ``electronics``).
The two braking entries add up to d(p) − p = (λ η_d − 1) p, what braking costs the bus
relative to a motor that returned all of |p|. λ is the regeneration factor
(:class:`mmqp.energy.EnergyModel`, scenario option ``regeneration``): in [0, 1], 0 by
default because Dynamixel servos have no regenerative path to the supply; with λ = 0
the whole |p| is ``braking`` and nothing of it is ``drive_loss``.
The gearbox term stands for the gearbox's efficiency folded into k_t/k_e (0.83–0.87
in the shipped table). It has the sign of τ_m ω, so when a motor is back-driven
(braking) it is negative: a real gearbox loses power in both directions, so this
term credits braking slightly and makes the regenerating bound a little optimistic.
With the default λ = 0 braking power is not returned to the bus anyway.
Neither the drive loss nor braking is ever negative. The sum of the terms equals P up to
floating-point rounding at every sample; the meter integrates every term with the same
rule, so the integrated breakdown adds up to the integrated energy.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..checks import check_choice

__all__ = [
    "ACTUATOR_TERMS",
    "ENERGY_TERMS",
    "SAMPLE_AXIS",
    "EnergyEvaluation",
    "power_terms",
]

#: Per-actuator power terms, in the order of :attr:`EnergyEvaluation.terms`.
ACTUATOR_TERMS = (
    "copper",
    "mechanical",
    "viscous_friction",
    "coulomb_friction",
    "rotor_kinetic",
    "gearbox",
    "standby",
    "drive_loss",
    "braking",
)

#: Every energy term of a run: the per-actuator terms, then the bus-level electronics.
ENERGY_TERMS = (*ACTUATOR_TERMS, "electronics")

#: Sample arrays are (k, n): k samples of n actuators.
SAMPLE_AXIS = 0

_N_TERMS = len(ACTUATOR_TERMS)
(
    _COPPER,
    _MECHANICAL,
    _VISCOUS,
    _COULOMB,
    _ROTOR,
    _GEARBOX,
    _STANDBY,
    _DRIVE,
    _BRAKING,
) = range(_N_TERMS)


@dataclass(frozen=True)
class EnergyEvaluation:
    """The electrical model evaluated at k samples of n actuators (table order).

    The arrays are fresh for every evaluation; the caller may keep them.

    Attributes:
        names: (n,) actuator names, the column order of every (k, n) array.
        current: (k, n) motor current i [A].
        voltage: (k, n) motor voltage u [V] (not clipped to the bus).
        motor_power: (k, n) electrical power at the motor p = u i [W].
        servo_power: (k, n) power the servo draws from the bus p_s [W], with the
            model's regeneration factor λ.
        servo_power_regen: (k, n) the same with λ = 1 (ideal regeneration) [W].
        bus_power: (k,) P = Σ_j p_s + P_electronics [W].
        bus_power_regen: (k,) the same with λ = 1 [W].
        terms: (len(ACTUATOR_TERMS), k, n) power terms [W], in the order of
            :data:`ACTUATOR_TERMS`; ``terms.sum(axis=0)`` equals ``servo_power`` up to
            rounding.
        saturated: (k, n) True where |u| > V_bus (the servo could not apply it).
    """

    names: tuple[str, ...]
    current: np.ndarray
    voltage: np.ndarray
    motor_power: np.ndarray
    servo_power: np.ndarray
    servo_power_regen: np.ndarray
    bus_power: np.ndarray
    bus_power_regen: np.ndarray
    terms: np.ndarray
    saturated: np.ndarray

    def term(self, name: str) -> np.ndarray:
        """Return the (k, n) power of one term [W].

        Args:
            name: One of :data:`ACTUATOR_TERMS`.

        Returns:
            A view into :attr:`terms`.

        Raises:
            ParameterError: If ``name`` is not a term (the message lists them).
        """
        check_choice("term", name, ACTUATOR_TERMS)
        return self.terms[ACTUATOR_TERMS.index(name)]


def power_terms(
    c: Mapping[str, Any], tau: np.ndarray, omega: np.ndarray, alpha: np.ndarray
) -> EnergyEvaluation:
    """Evaluate the electrical model's equations on checked (k, n) arrays.

    Args:
        c: The model's constants (:class:`mmqp.energy.EnergyModel` builds them once):
            ``n``, ``names``, ``v_bus``, ``inv_kt``, ``resistance``, ``k_e``, ``gear``
            (k_e/k_t − 1), ``viscous``, ``coulomb``, ``inertia``, ``inv_eps``,
            ``standby`` (V_bus I_standby), ``electronics``, ``motoring`` (1/η_d),
            ``braking`` (λ η_d), ``braking_regen`` (η_d), ``braking_drive``
            (λ (1 − η_d)), ``braking_lost`` (1 − λ) and ``ones``.
        tau: (k, n) load torque at the servo outputs [N·m].
        omega: (k, n) output speed [rad/s].
        alpha: (k, n) output acceleration [rad/s²].

    Returns:
        The evaluation (fresh arrays).
    """
    k = tau.shape[SAMPLE_AXIS]
    terms = np.empty((_N_TERMS, k, c["n"]))
    copper = terms[_COPPER]
    viscous = terms[_VISCOUS]
    coulomb = terms[_COULOMB]
    rotor = terms[_ROTOR]
    gearbox = terms[_GEARBOX]
    drive = terms[_DRIVE]

    # The friction and inertia torques go into their (adjacent) term slots first,
    # and become powers there with one product by ω.
    np.multiply(omega, c["inv_eps"], out=coulomb)
    np.tanh(coulomb, out=coulomb)
    coulomb *= c["coulomb"]
    np.multiply(omega, c["viscous"], out=viscous)
    np.multiply(alpha, c["inertia"], out=rotor)
    tau_m = tau + rotor
    tau_m += viscous
    tau_m += coulomb
    friction_and_rotor = terms[_VISCOUS : _ROTOR + 1]
    friction_and_rotor *= omega

    current = tau_m * c["inv_kt"]
    voltage = current * c["resistance"]  # R i
    np.multiply(voltage, current, out=copper)  # R i²
    np.multiply(omega, c["k_e"], out=drive)  # scratch: back-EMF k_e ω
    voltage += drive
    motor_power = voltage * current
    np.multiply(tau, omega, out=terms[_MECHANICAL])
    np.multiply(tau_m, omega, out=gearbox)
    gearbox *= c["gear"]
    terms[_STANDBY] = c["standby"]

    braking = _drive_and_braking(c, motor_power, drive, terms[_BRAKING])
    servo_power = motor_power + drive
    servo_power += terms[_BRAKING]
    servo_power += c["standby"]
    # λ = 1 adds (1 − λ) η_d p to the braking samples.
    braking *= c["braking_regen"] - c["braking"]
    servo_power_regen = servo_power + braking

    bus_power = servo_power @ c["ones"]
    bus_power += c["electronics"]
    bus_power_regen = servo_power_regen @ c["ones"]
    bus_power_regen += c["electronics"]
    saturated = np.abs(voltage) > c["v_bus"]
    return EnergyEvaluation(
        names=c["names"],
        current=current,
        voltage=voltage,
        motor_power=motor_power,
        servo_power=servo_power,
        servo_power_regen=servo_power_regen,
        bus_power=bus_power,
        bus_power_regen=bus_power_regen,
        terms=terms,
        saturated=saturated,
    )


def _drive_and_braking(
    c: Mapping[str, Any], motor_power: np.ndarray, drive: np.ndarray, lost: np.ndarray
) -> np.ndarray:
    """Fill the drive loss and braking slots; return min(p, 0) (k, n) [W].

    d(p) − p = (1/η_d − 1) p for p ≥ 0, or λ (1 − η_d)|p| (drive loss) + (1 − λ)|p|
    (braking, not recovered) for p < 0.
    """
    braking = np.minimum(motor_power, 0.0)
    np.subtract(motor_power, braking, out=drive)
    drive *= c["motoring"] - 1.0
    drive -= braking * c["braking_drive"]
    np.multiply(braking, -c["braking_lost"], out=lost)
    return braking
