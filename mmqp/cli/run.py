"""``mmqp run``, ``mmqp presets`` and ``mmqp robots``."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path as FilePath
from typing import TYPE_CHECKING, Any

from ..errors import SimulationError
from ._shared import (
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_STALLED,
    _DefaultsFormatter,
    add_scenario_options,
    scenario_overrides,
)
from .commands import COMMANDS

if TYPE_CHECKING:
    from ..results.run import Run

__all__ = ["RUN_DESCRIPTION", "format_summary"]

#: What ``mmqp run --help`` says the command does.
RUN_DESCRIPTION = (
    "Simulate one scenario and save the Run as run.npz, summary.json and run.csv in "
    "the output folder. By default the robot is the dynamic plant (rigid-body "
    "dynamics, the servos' velocity loops, skid-steer ground forces) and an energy "
    "meter integrates what its eight motors draw; --plant kinematic tracks the "
    "commands perfectly instead. Ctrl-C stops the run and saves what was computed."
)


def _add_presets_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "presets",
        help=COMMANDS["presets"].help,
        description="List the shipped path presets with their formulas and lengths.",
    )
    p.set_defaults(func=_cmd_presets)


def _add_run_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "run",
        help=COMMANDS["run"].help,
        description=RUN_DESCRIPTION,
        formatter_class=_DefaultsFormatter,
    )
    add_scenario_options(p)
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
    p.set_defaults(func=_cmd_run)


def format_summary(summary: dict[str, Any], title: str) -> str:
    """Return a Run summary as an aligned two-column table."""
    rows = [
        ("status", summary["status"], ""),
        ("distance along path", f"{summary['distance']:.3f}", "m"),
    ]
    if summary.get("laps") is not None:  # a closed path
        rows.append(("laps", f"{summary['laps']:.2f}", ""))
    if summary.get("path_noise") is not None:  # a smoothed (measured) path
        rows.append(("path noise (per coordinate)", f"{summary['path_noise'] * 1e3:.3g}", "mm"))
        rows.append(
            ("path smoothing RMS deviation", f"{summary['path_smoothing_rms'] * 1e3:.3g}", "mm")
        )
    rows += [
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
        estimated = " (actuators estimated)" if energy.get("actuators") == "estimated" else ""
        rows += [
            ("velocity RMS error", f"{summary['velocity_rms_error']:.4f}", ""),
            ("energy" + estimated, f"{energy['energy']:.1f}", "J"),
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

    from ..build import build
    from ..config import compose_scenario
    from ..files.outputs import check_output_folder
    from ..sim import simulate

    out = args.out or FilePath("runs") / time.strftime("run-%Y%m%d-%H%M%S")
    check_output_folder(out)  # before any work: a file in the way stops here (exit 2)
    scenario = compose_scenario(args.config, scenario_overrides(args))
    sim = build(scenario)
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

    try:
        run = simulate(sim, progress=progress)
    except SimulationError as exc:
        bar.close()
        if exc.run is not None:
            where = _save(exc.run, out)
            print(f"saved the partial run in {where}", file=sys.stderr)
        raise
    finally:
        bar.close()
    where = _save(run, out)
    if args.plots and where == out:
        from ..results.plots import plot_errors, plot_top_view, plot_velocities

        label = f"{scenario.resolver} ({scenario.weights}), {scenario.speed_law} law"
        plot_top_view([(label, run)], out / "top_view.png")
        plot_errors([(label, run)], out / "errors.png")
        plot_velocities([(label, run)], out / "velocities.png")
    solver = f" {scenario.solver}" if scenario.resolver == "qp" else ""
    limits = ", ".join(scenario.limits) or "none"
    title = (
        f"{scenario.robot} on {scenario.path}: {scenario.speed_law} law, "
        f"v_max {scenario.v_max} m/s, resolver {scenario.resolver}{solver} "
        f"({scenario.weights}; limits: {limits})"
    )
    print(format_summary(run.summary.to_dict(), title))
    print(f"\nRun saved in {where}/ (run.npz, summary.json, run.csv)")
    return _exit_code(run, where != out)


def _exit_code(run: Run, moved: bool) -> int:
    """The exit status of a finished run (see ``mmqp --help``)."""
    from ..sim import STALL_PROGRESS, STALL_TIME

    status = run.summary.status
    if status == "interrupted":
        return EXIT_INTERRUPTED
    if status == "stalled":
        s = float(run["s_d"][-1]) if run.ticks else 0.0
        print(
            f"mmqp run: error: the run stalled at s = {s:.3f} m (no {STALL_PROGRESS * 100:g} cm "
            f"of progress in {STALL_TIME:g} s); likely causes: a path of steps too small or "
            "doubling back on itself, a gain (k, the controller gains) or limits that hold "
            "the speed near 0, or an unreachable stretch",
            file=sys.stderr,
        )
        return EXIT_STALLED
    return EXIT_FAILED if moved else EXIT_OK


def _save(run: Run, out: FilePath) -> FilePath:
    """Save ``run`` in ``out``; if that fails, in a fallback folder, and say so."""
    from ..errors import RunFileError
    from ..files.outputs import fallback_folder
    from ..results.io import save_run

    try:
        save_run(run, out)
        return out
    except (OSError, RunFileError) as exc:
        fallback = fallback_folder("run")
        save_run(run, fallback)
        print(
            f"mmqp run: error: could not save the Run in {out} ({exc}); "
            f"saved it in {fallback} instead",
            file=sys.stderr,
        )
        return fallback


def _cmd_presets(args: argparse.Namespace) -> int:
    from ..path.presets import PRESET_DOCS, PRESET_NAMES, preset

    for name in PRESET_NAMES:
        path = preset(name)
        kind = "closed" if path.closed else "open"
        print(f"{name:<8} {path.length:7.2f} m  {kind:<6}  {PRESET_DOCS[name]}")
    return EXIT_OK
