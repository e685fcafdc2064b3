"""A Scenario: every choice of one simulation, as plain values.

A :class:`Scenario` names the robot, the path, the speed law, the resolver and
its weights, the secondary objective, the gains, T0, the plant and how far to
run. It is a frozen value that round-trips through a dict (JSON/TOML), so a Run
records exactly what produced it. :mod:`mmqp.build` turns it into the objects
of a simulation.

Each field carries its :class:`~mmqp.options.Option` (TOML table and key, flag,
help, unit, what it accepts) in its dataclass metadata: the checks below, the
TOML rules of :mod:`mmqp.config` and the flags of ``mmqp run`` are generated
from it. The names a field accepts come from the registries of
:mod:`mmqp.speed`, :mod:`mmqp.secondary`, :mod:`mmqp.resolve` and
:mod:`mmqp.plant.tracking`, so a registered kind is accepted everywhere. This module
imports no heavy dependency (no Pinocchio, SciPy or QP backend).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from .actuators.param_sets import check_parameter_set
from .controller import DEFAULT_GAINS, DEFAULT_T0
from .errors import ConfigError
from .limits.families import DEFAULT_FAMILIES, LIMIT_FAMILIES
from .options import Option, convert
from .plant.base import PLANTS
from .plant.options import GROUND_MODELS
from .resolve import DEFAULT_BACKEND, FALLBACKS, RESOLVERS
from .resolve.mpc_options import (
    DEFAULT_HORIZON,
    DEFAULT_PROXIMAL,
    DEFAULT_SPEED,
    DEFAULT_STEPS,
    MAX_STEPS,
    SPEED_CHOICES,
)
from .resolve.power_defaults import DEFAULT_V0_WEIGHT
from .resolve.weights import DEFAULT_PLATFORM_WEIGHT, WEIGHTING_NAMES
from .secondary.base import SECONDARIES
from .speed.base import SPEED_LAWS

__all__ = [
    "BUDGET_PAPER",
    "DEFAULT_LIMITS",
    "LIMIT_FAMILIES",
    "ONLINE_PRIORS",
    "OPTIONS",
    "PRIOR_PLANT",
    "Scenario",
]

#: Where the ``energy-online`` law's prior comes from (:mod:`mmqp.speed.energy.prior`).
ONLINE_PRIORS = ("auto", "ident", "table")

#: The ``error_budget`` value that means "the error the paper's ROC law is predicted to have".
BUDGET_PAPER = "paper"

#: The ``prior_params`` value that means "the plant's own parameter set".
PRIOR_PLANT = "plant"

#: Bound families on by default (see :mod:`mmqp.limits`).
DEFAULT_LIMITS = DEFAULT_FAMILIES


def _option(default: Any, **metadata: Any) -> Any:
    return dataclasses.field(default=default, metadata={"option": Option(**metadata)})


@dataclass(frozen=True)
class Scenario:
    """One simulation's settings (SI units). Every field is checked on construction.

    Attributes:
        robot: Robot name (``mmqp robots`` lists them) or a robot file (``*.toml``).
        path: Path preset name or the file of a point set (CSV/NPY).
        path_noise: Measurement noise per coordinate of the path's points [m],
            smoothed out before the curvature (:mod:`mmqp.path.smoothing`); None
            (``auto``): estimated for a file, no smoothing for a preset; 0: none.
        path_closed: True or False to say whether the path is a loop; None
            (``auto``): detected from the gap between its ends.
        speed_law: A registered speed law (``roc``: v_max/(1 + k·tanh Γ); ``constant``;
            ``energy``: the energy-optimal profile along the path).
        v_max: Largest desired end-effector speed [m/s].
        k: Slow-down gain of the ROC law (dimensionless).
        forgetting: Forgetting factor λ of ``energy-online``'s recursive fit,
            per window of 10 ticks, in [0.5, 1].
        online_prior: Where ``energy-online``'s power model starts: ``auto``,
            ``ident`` or ``table`` (:mod:`mmqp.speed.energy.prior`).
        prior_params: The parameter set that prior is for (``plant``: ``params``).
        error_budget: Tracking-error budget of ``energy`` and ``energy-online``
            [m], ``"paper"`` (the model's RMS error of the ROC law on the path,
            :mod:`mmqp.speed.energy.budget`) or None (no budget).
        distance: Progress along the path at which the run stops [m], or None.
        duration: Simulated time at which the run stops [s], or None.
        T0: Control period [s].
        gains: Error weights W_m (x, y, z), each in (0, 1).
        resolver: A registered resolver (``pinv``: eq. 11, saturated into the
            bounds; ``qp``: its weighted QP mirror, bounds as constraints;
            ``qp-power``: the QP of least modelled electrical power;
            ``mpc``: a receding horizon over the path ahead).
        solver: QP backend (any installed qpsolvers backend) for ``qp``.
        weights: ``identity`` (W = I), ``platform`` (platform motion
            ``platform_weight`` times costlier) or ``energy`` (W from the
            actuator model).
        platform_weight: Cost ratio of platform to arm motion for ``platform``.
        power_v0_weight: Weight ε of the term ε·½‖v − v0‖² of ``qp-power`` (its
            power terms are in watts).
        limits: Bound families applied every tick: any of ``velocity``,
            ``position`` (joint ranges as rate bounds), ``acceleration``.
        slack: Give the QP a task slack (always feasible; σ is logged).
        fallback: What a QP failure does: ``raise``, ``slack`` or ``pinv``.
        mpc_horizon: Horizon of the ``mpc`` resolver [s] (at least mpc_steps·T0).
        mpc_steps: Steps over that horizon (1: this tick alone, eq. (11)'s QP mirror).
        mpc_proximal: Weight μ ≥ 0 of the pull of each planned step towards the
            shifted previous plan (with more than one step; 0: none).
        mpc_speed: How the ``mpc`` resolver times its plan: ``law`` (the speed
            law's v_d), ``slower`` (it chooses each later step's speed in
            [0, v_d]) or ``vmax`` (in [0, v_max]).
        plant: A registered plant (``dynamic``: rigid-body dynamics, servo
            velocity loops, skid-steer ground forces, energy meter;
            ``kinematic``: v = v_c, not metered).
        compensation: Use the dynamic compensation of eq. (24) (dynamic plant).
            Off by default: with the servos' fast velocity loops (≈ 8 ms against
            T0 = 50 ms) its Euler model under-predicts what the loops do in one
            period and tracking gets worse (see :mod:`mmqp.plant.compensation`).
        W_v: Velocity-error weight of eq. (24), in (0, 1).
        ground: Ground model of the dynamic plant (``combined-slip``, ``kozlowski``, ``slip``,
            ``none``; :mod:`mmqp.plant.ground`).
        regeneration: Fraction λ of braking power the servos return to the bus, in [0, 1].
        params: Parameter set of the plant's and meter's estimated constants
            (:mod:`mmqp.actuators.param_sets`): ``default``, ``paper-fit`` or a TOML file.
        mass_scale: Plant masses over the controller's model (1: a perfect model).
        disturbance: Amplitude of seeded bounded disturbances on every coordinate
            [N or N·m] (0: none).
        seed: Seed of the disturbances.
        secondary: A registered secondary objective (``paper``: eq. 13;
            ``gradient``: manipulability gradient; ``none``: v0 = 0).
        damping: Largest damped-least-squares λ near singularities (0: none).
        saturate: Scale commands into the velocity limits (the paper's saturation).
    """

    robot: str = _option(
        "paper", section="robot", key="name", kind="str",
        help="robot name (`mmqp robots`) or a robot file robot.toml (docs/own-robot.md)",
        accepted="a robot name (`mmqp robots` lists them) or a robot file (*.toml)",
    )  # fmt: skip
    path: str = _option(
        "ellipse", section="path", key="preset", also=("file",), kind="str",
        help="path preset name, or a CSV/NPY file of x,y,z points [m]",
        accepted="a path preset name (`mmqp presets`) or a CSV/NPY file",
    )  # fmt: skip
    path_noise: float | None = _option(
        None, section="path", key="noise", kind="auto_number", unit="m", low=0.0,
        help="measurement noise per coordinate of the path's points, smoothed out before "
        "the curvature; auto (default): estimated for a file, no smoothing for a preset; "
        "0: no smoothing",
    )  # fmt: skip
    path_closed: bool | None = _option(
        None, section="path", key="closed", kind="auto_bool", flag="--closed",
        negative="--open",
        help="treat the path as a closed loop, travelled lap after lap (--open: as open, "
        "ending at its last point; default: detected from the gap between its ends)",
    )  # fmt: skip
    speed_law: str = _option(
        "roc", section="speed", key="law", kind="choice", choices=SPEED_LAWS,
        help="speed law (energy identifies the robot's power and error models on first use, "
        "20 short runs, then reads them from its cache; docs/energy-law.md)",
    )  # fmt: skip
    v_max: float = _option(
        0.5, section="speed", key="v_max", unit="m/s", low=0.0, low_open=True,
        help="largest speed",
    )  # fmt: skip
    k: float = _option(1.0, section="speed", key="k", low=0.0, help="ROC slow-down gain")
    forgetting: float = _option(
        0.99, section="speed", key="forgetting", low=0.5, high=1.0,
        help="energy-online: forgetting factor of its recursive fit per 10-tick window, in "
        "[0.5, 1] (1: never forget; memory about 1/(1 - forgetting) windows)",
    )  # fmt: skip
    online_prior: str = _option(
        "auto", section="speed", key="online_prior", kind="choice",
        choices=ONLINE_PRIORS,
        help="energy-online: where its power model starts: auto (the cached offline "
        "identification, else the actuator-table estimate), ident (identify if not cached) "
        "or table",
    )  # fmt: skip
    prior_params: str = _option(
        "plant", section="speed", key="prior_params", kind="str",
        help="energy-online: parameter set its prior is for (plant: the plant's own params; "
        "or default, paper-fit, a TOML file)",
    )  # fmt: skip
    error_budget: float | str | None = _option(
        BUDGET_PAPER, section="speed", key="error_budget", kind="length", unit="m", low=0.0,
        low_open=True, words=(BUDGET_PAPER,),
        help="energy, energy-online: cap the speed wherever the identified tracking-error "
        "model predicts an error above this budget; paper (default): the RMS error the model "
        "predicts for the ROC law at the same v_max and k on this path; none: no budget "
        "(docs/energy-law.md#error-budget)",
    )  # fmt: skip
    distance: float | None = _option(
        100.0, section="run", key="distance", kind="length", unit="m", low=0.0, low_open=True,
        help="stop after this progress along the path",
    )  # fmt: skip
    duration: float | None = _option(
        None, section="run", key="duration", kind="length", unit="s", low=0.0, low_open=True,
        help="stop after this time",
    )  # fmt: skip
    T0: float = _option(
        DEFAULT_T0, section="controller", key="T0", unit="s", low=0.0, low_open=True,
        flag="--T0", aliases=("--t0",), help="control period",
    )  # fmt: skip
    gains: tuple[float, float, float] = _option(
        DEFAULT_GAINS, section="controller", key="gains", kind="vector", size=3, low=0.0,
        high=1.0, low_open=True, high_open=True, metavar=("WX", "WY", "WZ"),
        help="error weights W_m, each in (0, 1)",
    )  # fmt: skip
    resolver: str = _option(
        "pinv", section="resolver", key="kind", kind="choice", choices=RESOLVERS,
        help="resolver",
    )  # fmt: skip
    solver: str = _option(
        DEFAULT_BACKEND, section="resolver", key="solver", kind="str",
        accepted="the name of an installed qpsolvers backend",
        help="QP backend for --resolver qp (any installed qpsolvers backend)",
    )  # fmt: skip
    weights: str = _option(
        "identity", section="resolver", key="weights", kind="choice", choices=WEIGHTING_NAMES,
        help="identity: W = I; platform: platform motion costlier than arm motion; "
        "energy: W from the actuators' copper and friction losses",
    )  # fmt: skip
    platform_weight: float = _option(
        DEFAULT_PLATFORM_WEIGHT, section="resolver", key="platform_weight", low=0.0,
        low_open=True, help="cost ratio of platform to arm motion for --weights platform",
    )  # fmt: skip
    power_v0_weight: float = _option(
        DEFAULT_V0_WEIGHT, section="resolver", key="power_v0_weight", low=0.0,
        low_open=True, unit="W/(m/s)² or W/(rad/s)²",
        help="weight ε of the term ε·½‖v − v0‖² of --resolver qp-power (its power terms "
        "are in W; below the default the per-tick minimiser loses the path)",
    )  # fmt: skip
    limits: tuple[str, ...] = _option(
        DEFAULT_LIMITS, section="resolver", key="limits", kind="families",
        choices=LIMIT_FAMILIES,
        help="bound families, comma-separated: velocity, position, acceleration (or none)",
    )  # fmt: skip
    slack: bool = _option(
        False, section="resolver", key="slack", kind="bool",
        help="give the QP a task slack (always feasible; the slack is logged)",
    )  # fmt: skip
    fallback: str = _option(
        "raise", section="resolver", key="fallback", kind="choice", choices=FALLBACKS,
        help="what a QP failure does: raise, retry with slack, or use pinv",
    )  # fmt: skip
    mpc_horizon: float = _option(
        DEFAULT_HORIZON, section="resolver", key="mpc_horizon", unit="s", low=0.0, low_open=True,
        help="horizon of --resolver mpc: the path ahead it plans over (at least "
        "mpc_steps·T0; docs/mpc.md)",
    )  # fmt: skip
    mpc_steps: int = _option(
        DEFAULT_STEPS, section="resolver", key="mpc_steps", kind="int", low=1, high=MAX_STEPS,
        help="steps of --resolver mpc over its horizon (the first is one tick; 1: this tick "
        "alone)",
    )  # fmt: skip
    mpc_proximal: float = _option(
        DEFAULT_PROXIMAL, section="resolver", key="mpc_proximal", low=0.0,
        help="weight of the pull of --resolver mpc's plan towards its previous one, against "
        "chatter (0: none)",
    )  # fmt: skip
    mpc_speed: str = _option(
        DEFAULT_SPEED, section="resolver", key="mpc_speed", kind="choice", choices=SPEED_CHOICES,
        help="how --resolver mpc times its plan: law (the speed law's v_d), slower (it "
        "chooses each later step's speed up to v_d) or vmax (up to v_max); docs/mpc.md",
    )  # fmt: skip
    plant: str = _option(
        "dynamic", section="plant", key="kind", kind="choice", choices=PLANTS, help="plant",
    )  # fmt: skip
    compensation: bool = _option(
        False, section="plant", key="compensation", kind="bool",
        help="use the dynamic compensation of eq. (24) (dynamic plant)",
    )  # fmt: skip
    W_v: float = _option(
        0.5, section="plant", key="W_v", low=0.0, high=1.0, low_open=True, high_open=True,
        flag="--W-v", aliases=("--w-v",), help="velocity-error weight of eq. (24), in (0, 1)",
    )  # fmt: skip
    ground: str = _option(
        "combined-slip", section="plant", key="ground", kind="choice",
        choices=GROUND_MODELS,
        help="ground model: combined-slip (friction circle, default); kozlowski (closed "
        "form, an upper bound); slip (Coulomb, radius-independent); none",
    )  # fmt: skip
    regeneration: float = _option(
        0.0, section="plant", key="regeneration", low=0.0, high=1.0,
        help="fraction of braking power returned to the battery, in [0, 1] (0: the servos "
        "cannot regenerate; the rest is booked as the 'braking' term)",
    )  # fmt: skip
    params: str = _option(
        "default", section="plant", key="params", kind="str",
        help="parameter set of the estimated constants: default, paper-fit or a TOML file",
    )  # fmt: skip
    mass_scale: float = _option(
        1.0, section="plant", key="mass_scale", low=0.0, low_open=True,
        help="plant masses over the controller's model (1: perfect model)",
    )  # fmt: skip
    disturbance: float = _option(
        0.0, section="plant", key="disturbance", low=0.0, unit="N or N·m",
        help="amplitude of seeded bounded disturbances",
    )  # fmt: skip
    seed: int = _option(
        0, section="plant", key="seed", kind="int", low=0, help="seed of the disturbances"
    )
    secondary: str = _option(
        "paper", section="controller", key="secondary", kind="choice", choices=SECONDARIES,
        help="null-space objective",
    )  # fmt: skip
    damping: float = _option(
        0.0, section="controller", key="damping", low=0.0,
        help="largest damped-least-squares factor near singularities (0: off)",
    )  # fmt: skip
    saturate: bool = _option(
        True, section="controller", key="saturate", kind="bool", negative="--no-saturate",
        help="do not scale commands into the bounds (pinv: eq. (11) as printed)",
    )  # fmt: skip

    def __post_init__(self) -> None:
        for name, option in OPTIONS.items():
            object.__setattr__(self, name, convert(option, name, getattr(self, name)))
        check_parameter_set(self.params)
        if self.prior_params != PRIOR_PLANT:
            check_parameter_set(self.prior_params)
        if self.distance is None and self.duration is None:
            raise ConfigError(
                "distance = None and duration = None is not accepted; accepted: a distance [m] "
                "or a duration [s] (or both)"
            )

    @property
    def prior_parameter_set(self) -> str:
        """The parameter set of ``energy-online``'s prior: ``prior_params``, or ``params``.

        ``params`` when ``prior_params`` is ``"plant"`` (:data:`PRIOR_PLANT`).
        """
        return self.params if self.prior_params == PRIOR_PLANT else self.prior_params

    def replace(self, **changes: Any) -> Scenario:
        """Return a copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Return the scenario as a JSON-ready dict."""
        data = dataclasses.asdict(self)
        data["gains"] = list(self.gains)
        data["limits"] = list(self.limits)
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Scenario:
        """Build a scenario from a dict, rejecting unknown keys by name.

        Raises:
            ConfigError: An unknown key or a bad value.
        """
        unknown = sorted(set(data) - set(OPTIONS))
        if unknown:
            raise ConfigError(
                f"scenario keys {', '.join(unknown)} are not accepted; accepted: "
                f"{', '.join(sorted(OPTIONS))}"
            )
        return cls(**data)


#: Each field's :class:`~mmqp.options.Option`, in field order (read-only).
OPTIONS: MappingProxyType[str, Option] = MappingProxyType(
    {f.name: f.metadata["option"] for f in dataclasses.fields(Scenario)}
)
