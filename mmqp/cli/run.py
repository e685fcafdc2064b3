"""``mmqp run``, ``mmqp presets`` and ``mmqp robots``."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path as FilePath

from ..errors import SimulationError
from ..kinematic import DEFAULT_GAINS, DEFAULT_T0
from ..resolve.qp import FALLBACKS
from ..scenario import (
    GROUND_NAMES,
    PLANT_NAMES,
    RESOLVER_NAMES,
    WEIGHT_NAMES,
    Scenario,
)
from ..secondary import SECONDARY_NAMES
from ..speed import SPEED_LAW_NAMES
from ._shared import (
    DEFAULTS,
    EXIT_INTERRUPTED,
    EXIT_OK,
    TYPED_OPTIONS,
    _DefaultsFormatter,
    _limit_list,
    _record_typed,
)


def _config_scenario(args: argparse.Namespace) -> Scenario:
    """The scenario of ``run --config``: defaults < the file < the flags typed."""
    from ..config import load_scenario_fields

    fields = load_scenario_fields(args.config)
    typed = getattr(args, TYPED_OPTIONS, set())
    flags = _scenario_from_args(args).to_dict()
    merged = {**fields, **{key: value for key, value in flags.items() if key in typed}}
    return Scenario.from_dict({**DEFAULTS.to_dict(), **merged})


def _add_run_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run",
        help="simulate one scenario and save its Run",
        description=(
            "Simulate one scenario and save the Run as run.npz, summary.json and run.csv in "
            "the output folder. By default the robot is the dynamic plant (rigid-body "
            "dynamics, the servos' velocity loops, skid-steer ground forces) and an energy "
            "meter integrates what its eight motors draw; --plant kinematic tracks the "
            "commands perfectly instead. Ctrl-C stops the run and saves what was computed."
        ),
        formatter_class=_DefaultsFormatter,
    )
    g = p.add_argument_group("robot and path")
    g.add_argument("--robot", default=DEFAULTS.robot, help="robot: paper or tiago")
    g.add_argument(
        "--path",
        default=DEFAULTS.path,
        help="path preset name, or a CSV/NPY file of x,y,z points [m]",
    )
    g = p.add_argument_group("speed")
    g.add_argument(
        "--speed-law",
        choices=SPEED_LAW_NAMES,
        default=DEFAULTS.speed_law,
        help="roc: v_max/(1 + k tanh(curvature)); constant: v_max",
    )
    g.add_argument("--v-max", type=float, default=DEFAULTS.v_max, help="largest speed [m/s]")
    g.add_argument("--k", type=float, default=DEFAULTS.k, help="ROC slow-down gain")
    g = p.add_argument_group("how far")
    g.add_argument(
        "--distance",
        type=float,
        default=DEFAULTS.distance,
        help="stop after this progress along the path [m]",
    )
    g.add_argument("--duration", type=float, default=None, help="stop after this time [s]")
    g = p.add_argument_group("controller")
    g.add_argument(
        "--T0", "--t0", dest="T0", type=float, default=DEFAULT_T0, help="control period [s]"
    )
    g.add_argument(
        "--gains",
        type=float,
        nargs=3,
        default=list(DEFAULT_GAINS),
        metavar=("WX", "WY", "WZ"),
        help="error weights W_m, each in (0, 1)",
    )
    g.add_argument(
        "--resolver",
        choices=RESOLVER_NAMES,
        default=DEFAULTS.resolver,
        help="pinv: the closed-form law of eq. (11), saturated into the bounds; "
        "qp: its weighted QP mirror, bounds as constraints",
    )
    g.add_argument(
        "--solver",
        default=DEFAULTS.solver,
        help="QP backend for --resolver qp (any installed qpsolvers backend)",
    )
    g.add_argument(
        "--weights",
        choices=WEIGHT_NAMES,
        default=DEFAULTS.weights,
        help="identity: W = I; platform: platform motion costlier than arm motion; "
        "energy: W from the actuators' copper and friction losses",
    )
    g.add_argument(
        "--limits",
        type=_limit_list,
        default=",".join(DEFAULTS.limits),
        help="bound families, comma-separated: velocity, position, acceleration (or none)",
    )
    g.add_argument(
        "--slack",
        action="store_true",
        help="give the QP a task slack (always feasible; the slack is logged)",
    )
    g.add_argument(
        "--fallback",
        choices=FALLBACKS,
        default=DEFAULTS.fallback,
        help="what a QP failure does: raise, retry with slack, or use pinv",
    )
    g.add_argument(
        "--platform-weight",
        type=float,
        default=DEFAULTS.platform_weight,
        help="cost ratio of platform to arm motion for --weights platform",
    )
    g.add_argument(
        "--secondary",
        choices=SECONDARY_NAMES,
        default=DEFAULTS.secondary,
        help="null-space objective: paper (eq. 13), gradient (manipulability), none",
    )
    g.add_argument(
        "--damping",
        type=float,
        default=DEFAULTS.damping,
        help="largest damped-least-squares factor near singularities (0: off)",
    )
    g.add_argument(
        "--no-saturate",
        dest="saturate",
        action="store_false",
        help="do not scale commands into the bounds (pinv: eq. (11) as printed)",
    )
    g = p.add_argument_group("plant and energy")
    g.add_argument(
        "--plant",
        choices=PLANT_NAMES,
        default=DEFAULTS.plant,
        help="dynamic: rigid-body dynamics, servo velocity loops, skid-steer ground forces and "
        "the energy meter; kinematic: perfect velocity tracking, not metered",
    )
    g.add_argument(
        "--compensation",
        action="store_true",
        help="use the dynamic compensation of eq. (24) (dynamic plant)",
    )
    g.add_argument(
        "--W-v", "--w-v", dest="W_v", type=float, default=DEFAULTS.W_v,
        help="velocity-error weight of eq. (24), in (0, 1)",
    )  # fmt: skip
    g.add_argument("--ground", choices=GROUND_NAMES, default=DEFAULTS.ground, help="ground model")
    g.add_argument(
        "--regeneration",
        type=float,
        default=DEFAULTS.regeneration,
        help="fraction of braking power returned to the battery, in [0, 1]",
    )
    g.add_argument(
        "--mass-scale",
        type=float,
        default=DEFAULTS.mass_scale,
        help="plant masses over the controller's model (1: perfect model)",
    )
    g.add_argument(
        "--disturbance",
        type=float,
        default=DEFAULTS.disturbance,
        help="amplitude of seeded bounded disturbances [N or N·m]",
    )
    g.add_argument("--seed", type=int, default=DEFAULTS.seed, help="seed of the disturbances")
    g = p.add_argument_group("output")
    g.add_argument(
        "--out",
        type=FilePath,
        default=None,
        help="output folder (default: runs/run-YYYYmmdd-HHMMSS)",
    )
    g.add_argument(
        "--plots",
        action="store_true",
        help="also draw top_view.png, errors.png and velocities.png (needs matplotlib)",
    )
    g.add_argument(
        "--no-progress", dest="progress", action="store_false", help="hide the progress bar"
    )
    g = p.add_argument_group("scenario file")
    g.add_argument(
        "--config",
        type=FilePath,
        default=None,
        metavar="FILE",
        help="scenario file (TOML, see examples/): its values replace the defaults, and the "
        "flags typed on the command line replace the file's",
    )
    _record_typed(p)
    p.set_defaults(func=_cmd_run)


def _scenario_from_args(args: argparse.Namespace) -> Scenario:
    return Scenario(
        robot=args.robot,
        path=args.path,
        speed_law=args.speed_law,
        v_max=args.v_max,
        k=args.k,
        distance=args.distance,
        duration=args.duration,
        T0=args.T0,
        gains=tuple(args.gains),
        resolver=args.resolver,
        solver=args.solver,
        weights=args.weights,
        limits=args.limits,
        slack=args.slack,
        fallback=args.fallback,
        plant=args.plant,
        compensation=args.compensation,
        W_v=args.W_v,
        ground=args.ground,
        regeneration=args.regeneration,
        mass_scale=args.mass_scale,
        disturbance=args.disturbance,
        seed=args.seed,
        platform_weight=args.platform_weight,
        secondary=args.secondary,
        damping=args.damping,
        saturate=args.saturate,
    )


def format_summary(summary: dict, title: str) -> str:
    """Return a Run summary as an aligned two-column table."""
    rows = [
        ("status", summary["status"], ""),
        ("distance along path", f"{summary['distance']:.3f}", "m"),
        ("laps", f"{summary['laps']:.2f}", ""),
        ("duration", f"{summary['duration']:.2f}", "s"),
        ("RMS error", f"{summary['rms_error'] * 1e3:.3f}", "mm"),
        ("max error", f"{summary['max_error'] * 1e3:.3f}", "mm"),
    ]
    if summary.get("rms_error_after_first_lap") is not None:
        rows.append(
            ("RMS error after lap 1", f"{summary['rms_error_after_first_lap'] * 1e3:.3f}", "mm")
        )
    rows += [
        ("platform distance", f"{summary['platform_distance']:.3f}", "m"),
        ("platform rotation", f"{summary['platform_rotation']:.3f}", "rad"),
        ("arm joint travel", f"{summary['arm_joint_travel']:.3f}", "rad"),
        ("min manipulability (arm)", f"{summary['min_arm_manipulability']:.4f}", ""),
        ("saturated ticks", f"{summary['saturated_ticks']}", ""),
        ("joint-limit violations", f"{summary['limit_violations']}", "ticks"),
        ("worst joint-limit excess", f"{summary['worst_limit_violation']:.3g}", "rad"),
        ("slack ticks", f"{summary['slack_ticks']}", ""),
        ("max slack", f"{summary['max_slack']:.3g}", "m/s"),
        ("fallback ticks", f"{summary['fallback_ticks']}", ""),
        ("solve time median", f"{summary['solve_time_median'] * 1e6:.1f}", "µs"),
        ("solve time p99", f"{summary['solve_time_p99'] * 1e6:.1f}", "µs"),
    ]
    energy = summary.get("energy")
    if energy:
        per_m = energy["energy_per_metre"]
        rows += [
            ("velocity RMS error", f"{summary['velocity_rms_error']:.4f}", ""),
            ("energy", f"{energy['energy']:.1f}", "J"),
            ("energy, regenerating bound", f"{energy['energy_regen_bound']:.1f}", "J"),
            ("charge", f"{energy['charge']:.2f}", "A·s"),
            ("mean current", f"{energy['mean_current']:.3f}", "A"),
            ("mean power", f"{energy['mean_power']:.2f}", "W"),
            ("peak power", f"{energy['peak_power']:.1f}", "W"),
            ("energy per metre", f"{per_m:.2f}" if per_m is not None else "-", "J/m"),
        ]
    width = max(len(r[0]) for r in rows)
    vwidth = max(len(r[1]) for r in rows)
    lines = [title, "-" * len(title)]
    lines += [f"{name:<{width}}  {value:>{vwidth}} {unit}".rstrip() for name, value, unit in rows]
    return "\n".join(lines)


def _cmd_run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from ..io import save_run
    from ..sim import build_simulation, simulate

    scenario = _scenario_from_args(args)
    if args.config is not None:
        scenario = _config_scenario(args)
    out = args.out or FilePath("runs") / time.strftime("run-%Y%m%d-%H%M%S")
    sim = build_simulation(scenario)
    total = scenario.distance
    bar = tqdm(
        total=total,
        unit="m",
        desc="path",
        disable=not args.progress or None,
        bar_format="{l_bar}{bar}| {n:.1f}/{total_fmt} m [{elapsed}<{remaining}]",
    )
    last = [0.0]

    def progress(s: float) -> None:
        step = (min(s, total) if total else s) - last[0]
        if step > 0:
            bar.update(step)
            last[0] += step

    code = EXIT_OK
    try:
        run = simulate(sim, progress=progress)
    except SimulationError as exc:
        bar.close()
        if exc.run is not None:
            save_run(exc.run, out)
            print(f"saved the partial run in {out}", file=sys.stderr)
        raise
    finally:
        bar.close()
    save_run(run, out)
    if args.plots:
        from ..plots import plot_errors, plot_top_view, plot_velocities

        label = f"{scenario.resolver} ({scenario.weights}), {scenario.speed_law} law"
        plot_top_view([(label, run)], out / "top_view.png")
        plot_errors([(label, run)], out / "errors.png")
        plot_velocities([(label, run)], out / "velocities.png")
    if run.summary.status == "interrupted":
        code = EXIT_INTERRUPTED
    solver = f" {scenario.solver}" if scenario.resolver == "qp" else ""
    limits = ", ".join(scenario.limits) or "none"
    title = (
        f"{scenario.robot} on {scenario.path}: {scenario.speed_law} law, "
        f"v_max {scenario.v_max} m/s, resolver {scenario.resolver}{solver} "
        f"({scenario.weights}; limits: {limits})"
    )
    print(format_summary(run.summary.to_dict(), title))
    print(f"\nRun saved in {out}/ (run.npz, summary.json, run.csv)")
    return code


def _cmd_presets(args: argparse.Namespace) -> int:
    from ..presets import PRESET_DOCS, PRESET_NAMES, preset

    for name in PRESET_NAMES:
        path = preset(name)
        kind = "closed" if path.closed else "open"
        print(f"{name:<8} {path.length:7.2f} m  {kind:<6}  {PRESET_DOCS[name]}")
    return EXIT_OK


def _cmd_robots(args: argparse.Namespace) -> int:
    from ..robot import ROBOTS, load_robot

    for entry in ROBOTS.entries():  # the shipped robots, then those of plugins
        robot = load_robot(entry.name)
        origin = "" if entry.origin == "mmqp" else f" (from {entry.origin})"
        print(
            f"{entry.name:<6} n = {robot.n}: [u, omega, {', '.join(robot.arm_joint_names)}]; "
            f"end effector {robot.spec.ee_frame!r}; urdf {robot.spec.urdf}{origin}"
        )
    return EXIT_OK
