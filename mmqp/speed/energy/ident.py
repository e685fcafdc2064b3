"""Identify the energy law's power model from the plant and meter, and cache it.

Procedure (one set of runs per robot and parameter set):

1. Short runs of the scenario's own plant, meter and controller settings, at
   constant desired speeds :data:`IDENT_SPEEDS` (each at most 90 % of the
   base's straight-line speed limit) on a straight line and on horizontal
   circles of radii :data:`IDENT_RADII`, each :data:`IDENT_DISTANCE` long;
   for the error model only, the same speeds on the horizontal sine waves
   :data:`IDENT_WAVES`, whose curvature changes along them.
2. From each run, the stretch after the first :data:`SETTLE_DISTANCE` metres
   (the start transient) gives one power sample: the mean speed (distance /
   time) and the mean bus power (energy / time, all scopes' sum ``bus``), and
   one error sample: the RMS and the largest tracking error |h_d − h| there.
3. A linear least-squares fit of p0, c1, c2, d1, d2
   (:func:`~mmqp.speed.energy.model.fit_power_model`); its RMS and largest
   residual are logged and kept. The acceleration term's mass is the robot's
   total mass from its model (constant-speed runs do not excite it).
4. A linear least-squares fit of the error model e0, e1, e2 to the error
   samples (:func:`~mmqp.speed.energy.error.fit_error_model`), also logged and kept.

The result is cached as JSON in :func:`cache_folder` under a key hashing the
robot file's and URDF's content, every scenario field that changes the plant
or meter (ground model, parameter set, regeneration, gains, control period,
resolver...) and :data:`PROCEDURE_VERSION`; a change of any of them selects a
new file, and deleting the folder forces a new identification.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
from pathlib import Path as FilePath
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import pinocchio as pin

from ...errors import MmqpError
from ...files.atomic import atomic_write
from ...files.cache import cache_folder as shared_cache_folder
from ...path.path import Path
from ...robot.file import robot_meta
from .error import (
    ErrorFit,
    ErrorModel,
    ErrorSample,
    error_features,
    fit_error_model,
)
from .model import (
    FitResult,
    IdentificationError,
    PowerSample,
    SpeedPowerModel,
    fit_power_model,
)

if TYPE_CHECKING:
    from ...robot.robot import Robot
    from ...scenario import Scenario

__all__ = [
    "IDENT_RADII",
    "IDENT_SPEEDS",
    "IDENT_WAVES",
    "PROCEDURE_VERSION",
    "Identification",
    "cache_folder",
    "cache_key",
    "cached_fit",
    "identification_scenario",
    "identify",
    "identify_all",
    "measure_sample",
]

logger = logging.getLogger(__name__)

#: Bump when the procedure changes, to invalidate every cached model.
PROCEDURE_VERSION = 2


#: Sub-folder of the cache folder holding power models (:mod:`mmqp.files.cache`).
_ENERGY_LAW = "energy-law"

#: Desired speeds of the identification runs [m/s] (capped, see module docstring).
IDENT_SPEEDS = (0.2, 0.35, 0.5, 0.65)

#: Radii of the identification circles [m] (besides the straight line).
IDENT_RADII = (2.0, 1.25)

#: Amplitude and wavelength [m] of the sine waves of the error model's runs.
IDENT_WAVES = ((0.3, 3.0), (0.15, 1.6))

#: Length of each identification run [m].
IDENT_DISTANCE = 6.0

#: Start transient left out of each run [m].
SETTLE_DISTANCE = 2.0

#: Fraction of the straight-line speed limit the fastest run may ask for.
SPEED_MARGIN = 0.9

#: Points of an identification path.
PATH_POINTS = 400

#: Centre of the identification circles and the line's start [m] (the presets' workspace).
ORIGIN = (3.0, 3.0)

#: Height of the identification paths [m].
HEIGHT = 0.6

#: Scenario fields that do not change the robot's power at a given speed
#: (the path, the speed law and the online law's own options).
_PATH_FIELDS = frozenset(
    {"path", "path_noise", "path_closed", "speed_law", "v_max", "k", "distance", "duration"}
    | {"forgetting", "online_prior", "prior_params", "error_budget", "mpc_speed"}
)


class Identification(NamedTuple):
    """What the identification runs give.

    Attributes:
        power: The power model's fit.
        error: The tracking-error model's fit.
    """

    power: FitResult
    error: ErrorFit


def cache_folder() -> FilePath | None:
    """Return the folder of cached power models, or None if caching is off.

    The folder is the ``energy-law`` kind of :mod:`mmqp.files.cache`.
    """
    return shared_cache_folder(_ENERGY_LAW)


def identification_scenario(scenario: Scenario) -> Scenario:
    """Return the settings the identification runs use: ``scenario`` on the metered plant.

    The power model needs the meter, so a scenario on the kinematic plant is
    identified on the dynamic one; the runs hold one set speed, so the mpc's own
    timing choice is off (it would also price progress from the very model being
    identified, a loop).
    """
    return scenario.replace(plant="dynamic", mpc_speed="law")


def cache_key(scenario: Scenario, robot: Robot) -> str:
    """Return the hex key of a robot and parameter set (see module docstring)."""
    scenario = identification_scenario(scenario)
    settings = {k: v for k, v in scenario.to_dict().items() if k not in _PATH_FIELDS}
    blob = json.dumps(
        {"v": PROCEDURE_VERSION, "robot": robot_meta(robot), "settings": settings},
        sort_keys=True,
        default=str,
    )
    return hashlib.sha256(blob.encode("utf-8")).hexdigest()[:32]


def _line() -> Path:
    x = np.linspace(0.0, IDENT_DISTANCE + 1.0, PATH_POINTS)
    pts = np.column_stack((ORIGIN[0] + x, np.full_like(x, ORIGIN[1]), np.full_like(x, HEIGHT)))
    return Path(pts, closed=False, name="ident-line")


def _circle(radius: float) -> Path:
    t = np.linspace(0.0, 2.0 * math.pi, PATH_POINTS, endpoint=False)
    pts = np.column_stack(
        (
            ORIGIN[0] + radius * np.cos(t),
            ORIGIN[1] + radius * np.sin(t),
            np.full_like(t, HEIGHT),
        )
    )
    return Path(pts, closed=True, name=f"ident-circle-{radius:g}")


def _wave(amplitude: float, wavelength: float) -> Path:
    x = np.linspace(0.0, IDENT_DISTANCE + 2.0, 4 * PATH_POINTS)
    y = ORIGIN[1] + amplitude * np.sin(2.0 * math.pi * x / wavelength)
    pts = np.column_stack((ORIGIN[0] + x, y, np.full_like(x, HEIGHT)))
    return Path(pts, closed=False, name=f"ident-wave-{amplitude:g}-{wavelength:g}")


def measure_sample(
    scenario: Scenario, robot: Robot, path: Path, speed: float, curvature: float
) -> tuple[PowerSample, ErrorSample]:
    """Run the plant at one constant desired speed and return its steady samples.

    Args:
        scenario: Plant, meter and controller settings to use.
        robot: The robot.
        path: The identification path.
        speed: Desired end-effector speed [m/s].
        curvature: The path's curvature [1/m] for the power sample (0 for the line).

    Raises:
        IdentificationError: The run does not reach the settled stretch.
    """
    from ...build import build
    from ...sim import simulate

    trial = identification_scenario(scenario).replace(
        speed_law="constant", v_max=speed, distance=IDENT_DISTANCE, duration=None
    )
    run = simulate(build(trial, robot=robot, path=path))
    t, s, power = run["t"], run["s_d"], run["bus_power"]
    keep = s >= SETTLE_DISTANCE
    if np.count_nonzero(keep) < 2 or run.summary.status != "completed":
        raise IdentificationError(
            f"identification run status = {run.summary.status!r} is not accepted; accepted: "
            f"a completed run past {SETTLE_DISTANCE} m (path {path.name}, {speed:g} m/s)"
        )
    first = int(np.argmax(keep))
    span = float(t[-1] - t[first])
    v = float(s[-1] - s[first]) / span
    err = np.linalg.norm(np.asarray(run["h_d"])[first:] - np.asarray(run["h"])[first:], axis=1)
    grid, g, dg = error_features(path.s, path.curvature, path.closed)
    u = np.asarray(s[first:]) % grid[-1] if path.closed else np.asarray(s[first:])
    return (
        PowerSample(v, curvature, float(np.mean(power[first:]))),
        ErrorSample(
            v,
            float(np.sqrt(np.mean(np.interp(u, grid, g) ** 2))),
            float(np.sqrt(np.mean(np.interp(u, grid, dg) ** 2))),
            float(np.sqrt(np.mean(err**2))),
            float(np.max(err)),
        ),
    )


def _run_samples(scenario: Scenario, robot: Robot) -> tuple[list[PowerSample], list[ErrorSample]]:
    """Run every identification run and return its power and error samples."""
    top = SPEED_MARGIN * float(robot.velocity_limit[0])
    speeds = sorted({min(v, top) for v in IDENT_SPEEDS})
    both = [measure_sample(scenario, robot, _line(), v, 0.0) for v in speeds]
    for radius in IDENT_RADII:
        circle = _circle(radius)
        both += [measure_sample(scenario, robot, circle, v, 1.0 / radius) for v in speeds]
    errors = [e for _, e in both]
    for amplitude, wavelength in IDENT_WAVES:
        wave = _wave(amplitude, wavelength)
        errors += [measure_sample(scenario, robot, wave, v, 0.0)[1] for v in speeds]
    return [p for p, _ in both], errors


def _load(file: FilePath) -> Identification | None:
    """Return the cached fits in ``file``, or None if absent or unreadable."""
    try:
        data = json.loads(file.read_text(encoding="utf-8"))
        power = FitResult(
            SpeedPowerModel(**data["model"]),
            float(data["rms_residual"]),
            float(data["max_residual"]),
            int(data["samples"]),
        )
        e = data["error"]
        error = ErrorFit(
            ErrorModel(**e["rms"]),
            ErrorModel(**e["max"]),
            float(e["rms_residual"]),
            float(e["max_residual"]),
            int(e["samples"]),
        )
        return Identification(power, error)
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _cache_file(scenario: Scenario, robot: Robot) -> FilePath | None:
    """Return the cache file of a robot and parameter set, or None if caching is off."""
    folder = cache_folder()
    return None if folder is None else folder / f"{cache_key(scenario, robot)}.json"


def cached_fit(scenario: Scenario, robot: Robot) -> FitResult | None:
    """Return the cached power model of the scenario's plant settings, or None (nothing run)."""
    file = _cache_file(scenario, robot)
    found = None if file is None else _load(file)
    return None if found is None else found.power


def identify(scenario: Scenario, robot: Robot, *, use_cache: bool = True) -> FitResult:
    """Return the robot's power model for the scenario's plant settings (cached).

    Raises:
        IdentificationError: Too little excitation or a singular fit.
    """
    return identify_all(scenario, robot, use_cache=use_cache).power


def identify_all(scenario: Scenario, robot: Robot, *, use_cache: bool = True) -> Identification:
    """Return the robot's power and tracking-error models for the scenario's settings (cached).

    Raises:
        IdentificationError: Too little excitation or a singular fit.
    """
    file = _cache_file(scenario, robot)
    if use_cache and file is not None:
        cached = _load(file)
        if cached is not None:
            logger.debug("power model from cache %s", file)
            return cached
    logger.info("identifying the power model of robot %r (cache %s)", robot.spec.name, file)
    try:
        samples = _run_samples(scenario, robot)
    except IdentificationError:
        raise
    except MmqpError as exc:
        raise IdentificationError(f"power model identification failed: {exc}") from exc
    mass = float(pin.computeTotalMass(robot.model))
    power_samples, error_samples = samples
    fit = fit_power_model(power_samples, mass=mass)
    error = fit_error_model(error_samples)
    logger.info(
        "power model %s, RMS residual %.3g W, max %.3g W over %d runs",
        fit.model.to_dict(),
        fit.rms_residual,
        fit.max_residual,
        fit.samples,
    )
    logger.info(
        "tracking-error model (RMS) %s, RMS residual %.3g mm, max %.3g mm",
        error.rms.to_dict(),
        1e3 * error.rms_residual,
        1e3 * error.max_residual,
    )
    record: dict[str, Any] = {
        "model": fit.model.to_dict(),
        "rms_residual": fit.rms_residual,
        "max_residual": fit.max_residual,
        "samples": fit.samples,
        "data": [p._asdict() for p in power_samples],
        "error": {
            "rms": error.rms.to_dict(),
            "max": error.max.to_dict(),
            "rms_residual": error.rms_residual,
            "max_residual": error.max_residual,
            "samples": error.samples,
            "data": [e._asdict() for e in error_samples],
        },
    }
    result = Identification(fit, error)
    if file is None:
        return result
    try:
        with atomic_write(file) as f:
            json.dump(record, f, indent=2)
    except OSError as exc:
        logger.warning("power model not cached (%s): %s", file, exc)
    return result
