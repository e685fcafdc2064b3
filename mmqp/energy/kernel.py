"""The energy meter's tick in one compiled pass (numba): evaluate and integrate k samples.

:meth:`mmqp.energy.EnergyMeter.add` evaluates the model on a tick's k samples
(:func:`mmqp.energy.terms.power_terms`, about forty NumPy calls on (k, n) arrays)
and then integrates them; with k = 50 internal steps and n ≈ 8 motors NumPy spends
most of that time dispatching. :func:`meter_tick` is the same arithmetic, element
by element in the same order, in one compiled loop that writes only the tick's
integrals into preallocated buffers (no (k, n) array is made). Only the order of
the sums over samples and actuators differs from the BLAS products (a few ulps).

Compiled on first use and cached on disk (``cache=True``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numba import njit

__all__ = [
    "KERNEL_COLUMNS",
    "KERNEL_SCALARS",
    "TICK_TOTALS",
    "is_samples",
    "kernel_constants",
    "meter_tick",
]

#: Slots of the (len(TICK_TOTALS),) totals vector :func:`meter_tick` fills.
TICK_TOTALS = ("energy", "energy_regen", "span", "peak", "bus_sum", "saturated")

#: Per-actuator constants of the model (``EnergyModel`` names) :func:`meter_tick` reads.
KERNEL_COLUMNS = (
    "inv_kt", "resistance", "k_e", "gear", "viscous", "coulomb", "inertia", "standby",
)  # fmt: skip

#: Scalar constants of the model :func:`meter_tick` reads, in its order.
KERNEL_SCALARS = (
    "inv_eps", "electronics", "motoring", "braking", "braking_regen", "braking_drive",
    "braking_lost", "v_bus",
)  # fmt: skip

#: Dimensions of a sample array (k, n).
_SAMPLE_NDIM = 2

# Term rows, in the order of mmqp.energy.terms.ACTUATOR_TERMS.
_COPPER, _MECHANICAL, _VISCOUS, _COULOMB, _ROTOR, _GEARBOX, _STANDBY, _DRIVE, _BRAKING = range(9)


def kernel_constants(c: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """Return the (8, n) per-actuator and (8,) scalar constants of a model's constants ``c``."""
    n = int(c["n"])
    columns = np.array([np.broadcast_to(c[key], (n,)) for key in KERNEL_COLUMNS], dtype=float)
    return columns, np.array([float(c[key]) for key in KERNEL_SCALARS])


def is_samples(array: Any, n: int) -> bool:
    """Return whether ``array`` is already a (k, n) float64 ndarray (no conversion needed)."""
    return (
        isinstance(array, np.ndarray)
        and array.dtype == np.float64
        and array.ndim == _SAMPLE_NDIM
        and array.shape[1] == n
    )


@njit(cache=True, nogil=True, inline="always")
def _sample(
    t: float, w: float, a: float, c: np.ndarray, scalars: np.ndarray
) -> tuple[float, float, float, float, float, float, float, float, float, float, float]:
    """One sample of one actuator: the torques, current, voltage and powers of power_terms.

    Returns (Coulomb torque, viscous torque, rotor torque, τ_m, i, u, R i², drive loss,
    braking loss, servo power, servo power with λ = 1 minus servo power), in the
    arithmetic order of :func:`mmqp.energy.terms.power_terms`.
    """
    coulomb = math.tanh(w * scalars[0]) * c[5]
    viscous = w * c[4]
    rotor = a * c[6]
    tau_m = t + rotor
    tau_m += viscous
    tau_m += coulomb
    current = tau_m * c[0]
    voltage = current * c[1]
    copper = voltage * current
    voltage += w * c[2]
    motor_power = voltage * current
    braking = min(motor_power, 0.0)
    drive = (motor_power - braking) * (scalars[2] - 1.0)
    drive -= braking * scalars[5]
    lost = braking * -scalars[6]
    servo = motor_power + drive
    servo += lost
    servo += c[7]
    regen = braking * (scalars[4] - scalars[3])
    return coulomb, viscous, rotor, tau_m, current, voltage, copper, drive, lost, servo, regen


@njit(cache=True, nogil=True)
def meter_tick(
    tau: np.ndarray,
    omega: np.ndarray,
    alpha: np.ndarray,
    steps: np.ndarray,
    per_actuator: np.ndarray,
    scalars: np.ndarray,
    terms: np.ndarray,
    columns: np.ndarray,
    totals: np.ndarray,
) -> None:
    """Integrate one tick of k samples of n actuators (overwrites the output buffers).

    Args:
        tau: (k, n) load torque at the servo outputs [N·m].
        omega: (k, n) output speed [rad/s].
        alpha: (k, n) output acceleration [rad/s²].
        steps: (k,) interval each sample stands for [s].
        per_actuator: (8, n) constants: 1/k_t, R, k_e, k_e/k_t − 1, viscous, Coulomb,
            rotor inertia, V_bus·I_standby.
        scalars: (8,) constants: 1/ω_ε, electronics [W], 1/η_d, λ η_d, η_d,
            λ (1 − η_d), 1 − λ, V_bus [V].
        terms: (9, n) output: Σ_k dt·term [J] per term and actuator.
        columns: (5, n) output: Σ dt·servo power [J], Σ dt·current [A·s],
            Σ dt·|current| [A·s], Σ dt·saturated [s], Σ servo power [W] (for the mean).
        totals: (6,) output: Σ dt·P, Σ dt·P_regen [J], Σ dt [s], max P [W], Σ P [W],
            and 1.0 if any sample saturated (else 0.0).
    """
    k, n = tau.shape
    electronics, v_bus = scalars[1], scalars[7]
    terms[:, :] = 0.0
    columns[:, :] = 0.0
    energy = energy_regen = span = bus_sum = saturated_any = 0.0
    peak = -math.inf
    for i in range(k):
        dt = steps[i]
        bus = 0.0
        bus_regen = 0.0
        for j in range(n):
            w = omega[i, j]
            t = tau[i, j]
            coulomb, viscous, rotor, tau_m, current, voltage, copper, drive, lost, servo, regen = (
                _sample(t, w, alpha[i, j], per_actuator[:, j], scalars)
            )
            standby = per_actuator[7, j]
            servo_regen = servo + regen
            bus += servo
            bus_regen += servo_regen
            terms[_COPPER, j] += dt * copper
            terms[_MECHANICAL, j] += dt * (t * w)
            terms[_VISCOUS, j] += dt * (viscous * w)
            terms[_COULOMB, j] += dt * (coulomb * w)
            terms[_ROTOR, j] += dt * (rotor * w)
            terms[_GEARBOX, j] += dt * ((tau_m * w) * per_actuator[3, j])
            terms[_STANDBY, j] += dt * standby
            terms[_DRIVE, j] += dt * drive
            terms[_BRAKING, j] += dt * lost
            columns[0, j] += dt * servo
            columns[1, j] += dt * current
            columns[2, j] += dt * abs(current)
            columns[4, j] += servo
            if abs(voltage) > v_bus:
                columns[3, j] += dt
                saturated_any = 1.0
        bus += electronics
        bus_regen += electronics
        energy += dt * bus
        energy_regen += dt * bus_regen
        span += dt
        bus_sum += bus
        peak = max(peak, bus)
    totals[0] = energy
    totals[1] = energy_regen
    totals[2] = span
    totals[3] = peak
    totals[4] = bus_sum
    totals[5] = saturated_any
