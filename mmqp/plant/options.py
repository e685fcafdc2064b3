"""How the plant is simulated: :class:`PlantOptions`, its defaults and its checks.

This module imports only numpy and mmqp's light modules (no Pinocchio), so that the
scenario and configuration layers can read :data:`GROUND_MODELS` and the defaults
without loading the dynamics.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..checks import check_choice, check_flag, check_integer, check_number, reject

__all__ = [
    "DEFAULT_DT",
    "FRICTION_SPEED",
    "GROUND_MODELS",
    "INTEGRAL_TIME",
    "SLIP_STIFFNESS",
    "SLIP_STIFFNESS_RANGE",
    "PlantOptions",
    "check_numbers",
]

#: Default internal step of the plant [s].
DEFAULT_DT = 1e-3

#: Smoothing speed ω_ε of the Coulomb friction τ_c tanh(ω/ω_ε) [rad/s]; the same as
#: :data:`mmqp.energy.meter.DEFAULT_SMOOTHING_SPEED`, so the meter recovers τ_m exactly.
FRICTION_SPEED = 0.01

#: Ground models :class:`PlantOptions` accepts (see :mod:`mmqp.plant.ground`).
GROUND_MODELS = ("combined-slip", "kozlowski", "slip", "none")

#: Default κ = l/K of the ``"combined-slip"`` ground model (contact patch length over
#: the shear deformation modulus) [-]. An estimate: at κ = 20 a wheel uses half its
#: friction budget at a combined slip σ ≈ 0.08 and 90 % at σ ≈ 0.5, the order of the
#: slip curves of rubber on hard floors (docs/model.md, "Ground").
SLIP_STIFFNESS = 20.0

#: Plausible range of κ [-] (docs/model.md): patch lengths of 1–4 cm over shear moduli
#: of 0.7–2 mm for rubber on hard ground.
SLIP_STIFFNESS_RANGE = (5.0, 60.0)

#: Integral time τ_i of the default velocity loops, K_I = K_P/τ_i [s].
INTEGRAL_TIME = 0.05

#: Flags of :class:`PlantOptions` (each True or False).
_FLAGS = ("torque_saturation", "voltage_saturation", "motor_friction", "preload")

#: What ``dynamics_every`` accepts.
_DYNAMICS_EVERY = "an integer >= 1 (internal steps) or None (once per control period)"


def check_numbers(
    name: str, values: Any, low: float, *, low_open: bool = False, unit: str = ""
) -> tuple[float, ...]:
    """Return ``values`` as a tuple of floats, each finite and above ``low``.

    Args:
        name: What the values set, for the message (entries are named ``name[i]``).
        values: A sequence (or 1-D array) of numbers.
        low: Lower bound of every entry.
        low_open: The bound itself is excluded.
        unit: Unit text, e.g. ``"N·m·s/rad"``.

    Raises:
        ParameterError: ``values`` is not a sequence, or an entry is not accepted (the
            message names the entry).
    """
    if isinstance(values, (str, bytes)) or not isinstance(values, Sequence | np.ndarray):
        raise reject(name, values, f"a sequence of numbers, one per entry [{unit}]")
    return tuple(
        check_number(f"{name}[{i}]", x, low, low_open=low_open, unit=unit)
        for i, x in enumerate(values)
    )


@dataclass(frozen=True)
class PlantOptions:
    """How the plant is simulated (SI units). Validated on construction.

    Attributes:
        dt: Internal step [s], > 0; each control period T0 must be a whole number of
            steps.
        ground: Ground model, one of :data:`GROUND_MODELS` (default
            ``"combined-slip"``, :mod:`mmqp.plant.ground`).
        track_factor: Effective track factor χ ≥ 1 of the skid-steer kinematics
            ω = r (w_R − w_L)/(χ·track); None for
            :func:`mmqp.plant.drive.default_track_factor`.
        rolling_resistance: Rolling-resistance coefficient μ_rr ≥ 0; None for the
            actuator table's ``[platform] rolling_resistance``.
        lateral_friction: Lateral friction coefficient μ_l ≥ 0; None for the table's
            ``[platform] lateral_friction``.
        slip_stiffness: κ = l/K > 0 of the ``"combined-slip"`` model: contact patch
            length over the shear deformation modulus [-]; see :data:`SLIP_STIFFNESS`.
        integral_time: τ_i of the default integral gains, K_I = K_P/τ_i [s], > 0.
        kp: Proportional gains per actuator in table order [N·m·s/rad], each > 0; None
            for the default k_t·k_e/R (the back-EMF damping of a voltage-driven servo).
        ki: Integral gains per actuator in table order [N·m/rad], each > 0; None for
            the default.
        torque_saturation: Clip τ_m to each motor's torque_limit.
        voltage_saturation: Clip τ_m to |R τ_m/k_t + k_e ω| ≤ V_bus.
        motor_friction: Apply the motors' viscous and Coulomb friction.
        friction_speed: Smoothing speed ω_ε of tanh(ω/ω_ε) [rad/s], > 0; it also
            smooths the ground forces (wheel-surface speed ω_ε·r·chain_ratio).
        disturbance: Amplitudes (n,) of the disturbance d̄ per coordinate of v [N or
            N·m], each ≥ 0; None for no disturbance.
        seed: Seed of the disturbance generator.
        mass_scale: Factor on every link's mass and inertia in the plant (> 0), e.g. 1.2
            for a plant 20 % heavier than the controller's model. The rotors are the
            table's, unscaled.
        dynamics_every: Internal steps between updates of M̄, c̄ + ḡ (linearised in
            between) and the normal loads (> 0); None for once per control period
            (per :meth:`mmqp.plant.Plant.step`).
        preload: On :meth:`mmqp.plant.Plant.reset`, set the loops' integral state to
            the torque that holds the initial state (as servos that were already
            holding it); False starts the integrators at zero.

    Raises:
        ParameterError: On construction, an option is not accepted (the message names
            it, its value and what is accepted).
    """

    dt: float = DEFAULT_DT
    ground: str = "combined-slip"
    track_factor: float | None = None
    rolling_resistance: float | None = None
    lateral_friction: float | None = None
    slip_stiffness: float = SLIP_STIFFNESS
    integral_time: float = INTEGRAL_TIME
    kp: tuple[float, ...] | None = None
    ki: tuple[float, ...] | None = None
    torque_saturation: bool = True
    voltage_saturation: bool = True
    motor_friction: bool = True
    friction_speed: float = FRICTION_SPEED
    disturbance: tuple[float, ...] | None = None
    seed: int = 0
    mass_scale: float = 1.0
    dynamics_every: int | None = None
    preload: bool = True

    def __post_init__(self) -> None:
        setattr_ = object.__setattr__
        setattr_(self, "dt", check_number("dt", self.dt, 0.0, low_open=True, unit="s"))
        check_choice("ground", self.ground, GROUND_MODELS)
        if self.track_factor is not None:
            chi = check_number("track_factor", self.track_factor, 1.0, unit="-")
            setattr_(self, "track_factor", chi)
        for key in ("rolling_resistance", "lateral_friction"):
            if getattr(self, key) is not None:
                setattr_(self, key, check_number(key, getattr(self, key), 0.0, unit="-"))
        kappa = check_number("slip_stiffness", self.slip_stiffness, 0.0, low_open=True, unit="-")
        setattr_(self, "slip_stiffness", kappa)
        tau_i = check_number("integral_time", self.integral_time, 0.0, low_open=True, unit="s")
        setattr_(self, "integral_time", tau_i)
        if self.kp is not None:
            setattr_(self, "kp", check_numbers("kp", self.kp, 0.0, low_open=True, unit="N·m·s/rad"))
        if self.ki is not None:
            setattr_(self, "ki", check_numbers("ki", self.ki, 0.0, low_open=True, unit="N·m/rad"))
        for key in _FLAGS:
            check_flag(key, getattr(self, key))
        eps = check_number("friction_speed", self.friction_speed, 0.0, low_open=True, unit="rad/s")
        setattr_(self, "friction_speed", eps)
        if self.disturbance is not None:
            amplitudes = check_numbers("disturbance", self.disturbance, 0.0, unit="N or N·m")
            setattr_(self, "disturbance", amplitudes)
        check_integer("seed", self.seed)
        scale = check_number("mass_scale", self.mass_scale, 0.0, low_open=True, unit="-")
        setattr_(self, "mass_scale", scale)
        every = self.dynamics_every
        if every is not None and (
            isinstance(every, bool) or not isinstance(every, numbers.Integral) or every < 1
        ):
            raise reject("dynamics_every", every, _DYNAMICS_EVERY)
