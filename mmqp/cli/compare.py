"""``mmqp compare`` and ``mmqp sweep``."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path as FilePath
from typing import Any

from ._shared import (
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    _DefaultsFormatter,
    _name_list,
    _positive_int,
    _require_extra,
    add_option,
    scenario_overrides,
)
from .commands import COMMANDS

#: The parser and command functions are private: ``mmqp.cli`` assembles them.
__all__: list[str] = []


def _add_compare_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from ..experiments.compare import (
        DEFAULT_DISTANCE,
        PATHS,
        QUICK_DISTANCE,
        QUICK_PATHS,
        SPEED_LAWS,
        VARIANT_NAMES,
    )
    from ..experiments.compare_savings import FAIR_MAX_RATIO, FAIR_RMS_RATIO

    p = sub.add_parser(
        "compare",
        help=COMMANDS["compare"].help,
        description=(
            f"Run the comparison matrix: resolver variants {', '.join(VARIANT_NAMES)} x speed "
            f"laws {', '.join(SPEED_LAWS)} x paths {', '.join(PATHS)}, each to the same "
            f"distance ({DEFAULT_DISTANCE:g} m) on the dynamic plant with the energy meter. "
            "Each cell's saving is printed against its path's paper-law cell (pinv + roc) and "
            "its best constant-speed pinv cell, in the bus scope with servos, motion and "
            f"servo-readings beside, with fairness flags (RMS error > {FAIR_RMS_RATIO:g}x or max "
            f"error > {FAIR_MAX_RATIO:g}x the paper law's) and the saving's breakdown by group "
            "of meter terms; --bounds "
            "adds each cell's energy over its path's lower bound. Writes "
            "compare.txt/.csv/.json, plots/*.png, a self-contained report.html "
            "and every cell's Run (runs/<cell>/) to the output folder. With --config FILE the "
            "file's scenario is the base of every cell (the matrix sets path, speed law, "
            "resolver, weights and limits); --robot and --distance override it. Start "
            "postures come from the posture cache (~/.cache/mmqp/postures; the environment "
            "variable MMQP_CACHE_DIR names another folder, or off)."
        ),
        formatter_class=_DefaultsFormatter,
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help=f"the compact subset: paths {', '.join(QUICK_PATHS)} to {QUICK_DISTANCE:g} m",
    )
    p.add_argument("--config", type=FilePath, default=None, metavar="FILE",
                   help="scenario file (TOML) whose values every cell starts from")  # fmt: skip
    add_option(p, "robot", help="robot name, `mmqp robots` (default: the config's, else paper)")
    add_option(
        p,
        "distance",
        help=f"distance of every cell [m] (default: the config's, else {DEFAULT_DISTANCE:g}; "
        f"{QUICK_DISTANCE:g} with --quick)",
    )
    add_option(p, "params", help="parameter set of every cell: default, paper-fit or a TOML file")
    p.add_argument("--paths", type=_name_list, default=None, metavar="LIST",
                   help=f"comma-separated paths (default: {','.join(PATHS)})")  # fmt: skip
    p.add_argument("--speed-laws", type=_name_list, default=SPEED_LAWS, metavar="LIST",
                   help="comma-separated speed laws (any registered law)")  # fmt: skip
    p.add_argument("--resolvers", type=_name_list, default=VARIANT_NAMES, metavar="LIST",
                   help="comma-separated resolver variants, or any registered resolver "
                   "(run with W = I)")  # fmt: skip
    p.add_argument("--workers", type=_positive_int, default=None,
                   help="local worker processes (default: one per CPU)")  # fmt: skip
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the cells on this Dask scheduler (tcp://host:port)")  # fmt: skip
    p.add_argument("--out", type=FilePath, default=None,
                   help="output folder (default: runs/compare-YYYYmmdd-HHMMSS)")  # fmt: skip
    p.add_argument("--bounds", type=FilePath, default=None, metavar="DIR",
                   help="bound Runs (saved by mmqp bound: one Run folder or a folder of "
                   "them): adds each cell's energy per metre over its path's bound's")  # fmt: skip
    p.add_argument("--table", choices=("narrow", "wide"), default="narrow",
                   help="the terminal's table: narrow (within 120 columns: energy, saving, "
                   "fairness, errors, time) or wide (every column, as in compare.txt)")  # fmt: skip
    p.add_argument("--no-plots", dest="plots", action="store_false", help="skip the PNGs")
    p.add_argument(
        "--no-progress", dest="progress", action="store_false", help="hide the progress bar"
    )
    _add_uncertainty_flags(p)
    p.set_defaults(func=_cmd_compare)


def _add_uncertainty_flags(p: argparse.ArgumentParser) -> None:
    from ..experiments.uncertainty import QUICK_SAMPLES

    p.add_argument(
        "--uncertainty",
        type=_positive_int,
        default=None,
        metavar="N",
        help="re-run the headline cells (each path's paper-law cell, best constant-speed "
        "pinv cell, best saver and best fair saver) over N (≥ 2) Latin-hypercube "
        "samples of the estimated constants (mmqp params) and report each saving's "
        "median, 5-95 %% interval, same-sign share and drivers (uncertainty.json, "
        "plots/tornado.png)",
    )
    p.add_argument(
        "--uncertainty-quick",
        action="store_true",
        help=f"--quick with --uncertainty {QUICK_SAMPLES} (about two minutes on 2 cores)",
    )
    p.add_argument("--uncertainty-seed", type=int, default=0, metavar="SEED",
                   help="seed of the Latin hypercube")  # fmt: skip


def _add_sweep_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "sweep",
        help=COMMANDS["sweep"].help,
        description=(
            "Expand SPEC.toml (a [base] scenario, a [grid] of values and/or seeded [random] "
            "samples over any scenario keys; see examples/sweep_gains.toml) and run its cells "
            "on local processes, or on a Dask cluster with --scheduler. Each finished cell is "
            "appended to OUT/results.jsonl (one line, fsync'ed) and OUT/results.csv is "
            "rewritten atomically; started again, the sweep skips every finished cell (cells "
            "are keyed by a hash of their scenario and of the path file's bytes). --report "
            "summarises OUT: the best cells "
            "and the Pareto front of energy vs RMS error (report.txt, pareto.csv, pareto.png, "
            "report.html)."
        ),
        formatter_class=_DefaultsFormatter,
    )
    p.add_argument("spec", nargs="?", type=FilePath, default=None, metavar="SPEC.toml",
                   help="the sweep spec (optional with --report and --out)")  # fmt: skip
    p.add_argument("--out", type=FilePath, default=None,
                   help="results folder (default: sweeps/<spec name>)")  # fmt: skip
    p.add_argument("--workers", type=_positive_int, default=None,
                   help="local worker processes (default: one per CPU)")  # fmt: skip
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the cells on this Dask scheduler (tcp://host:port)")  # fmt: skip
    p.add_argument("--save-runs", action="store_true",
                   help="save each cell's Run in OUT/runs/<key>/")  # fmt: skip
    p.add_argument("--report", action="store_true",
                   help="summarise the results in OUT instead of running")  # fmt: skip
    p.add_argument("--no-plots", dest="plots", action="store_false",
                   help="with --report: skip pareto.png")  # fmt: skip
    p.add_argument(
        "--no-progress", dest="progress", action="store_false", help="hide the progress bar"
    )
    p.set_defaults(func=_cmd_sweep)


def _check_scheduler(args: argparse.Namespace) -> None:
    """Refuse a --scheduler that is not an address, before anything runs (exit 2)."""
    if args.scheduler is not None:
        from ..experiments.runner import check_scheduler_address

        check_scheduler_address(args.scheduler, "--scheduler")


def _cmd_compare(args: argparse.Namespace) -> int:
    _check_scheduler(args)
    if args.scheduler is not None:
        _require_extra("distributed", "sweep", "--scheduler (a Dask cluster)")
    from tqdm import tqdm

    from ..config import compose_scenario, load_scenario_fields
    from ..experiments.compare import (
        compare_plan,
        format_compare_table,
        load_bounds,
        run_compare,
        write_compare,
    )
    from ..experiments.compare_drawing import FigureDrawer
    from ..files.outputs import check_results_folder

    fields = load_scenario_fields(args.config) if args.config is not None else {}
    overrides = scenario_overrides(args)  # --robot and --distance, if typed
    base = compose_scenario(overrides={**fields, **overrides})  # defaults < file < flags
    distance = base.distance if "distance" in fields or "distance" in overrides else None
    samples = _uncertainty_samples(args)
    cells = compare_plan(
        base,
        paths=args.paths,
        speed_laws=args.speed_laws,
        variants=args.resolvers,
        distance=distance,
        quick=args.quick or args.uncertainty_quick,
    )
    table = _uncertainty_table(base.robot) if samples else None
    bounds = load_bounds(args.bounds) if args.bounds is not None else ()
    out = args.out or FilePath("runs") / time.strftime("compare-%Y%m%d-%H%M%S")
    check_results_folder(out)  # before any work: a file in the way stops here (exit 2)
    bar = tqdm(total=len(cells), unit="cell", desc="cells", disable=not args.progress or None)
    drawer = FigureDrawer(cells, bounds) if args.plots else None

    def progress(row: object, done: int, total: int) -> None:
        bar.update(1)
        if drawer is not None:
            drawer.add(row)  # a finished path's figures, while the other cells run

    try:
        result = run_compare(cells, out, workers=args.workers, scheduler=args.scheduler,
                             progress=progress, bounds=bounds)  # fmt: skip
    finally:
        bar.close()
    figures = drawer.finish(result) if drawer is not None else None
    extra: list[Any] = []
    unc_files: dict[str, Any] = {}
    intervals = None
    bands = None
    failed = bool(result.failed)
    if samples and table is not None:
        from ..experiments.uncertainty_output import paper_bands

        unc, unc_files, intervals = _run_intervals(args, result, out, table, samples, extra)
        bands = paper_bands(unc)
        failed = failed or bool(unc.failed)
    files = {
        **write_compare(result, plots=args.plots, extra=extra, figures=figures,
                        intervals=intervals, bands=bands),
        **unc_files,
    }  # fmt: skip
    print(format_compare_table(result, intervals, layout=args.table, bands=bands))
    from ..experiments.compare_run import warning_summary

    warned = warning_summary(result.rows)
    if warned:
        print("\n" + "\n".join(warned))
    if samples and table is not None:
        from ..experiments.uncertainty_output import format_uncertainty

        print("\n" + format_uncertainty(unc))
    saved = sum(1 for row in result.rows if row.run_dir)
    plots = [name for name in files if name.startswith("plots/")]
    named = [name for name in files if not name.startswith("plots/")]
    figures_text = f", plots/ ({len(plots)} PNGs)" if plots else ""
    print(f"\nwritten to {out}/: {', '.join(named)}{figures_text}, runs/ ({saved} Runs)")
    return EXIT_FAILED if failed else EXIT_OK


def _run_intervals(
    args: argparse.Namespace, result: Any, out: FilePath, table: Any, samples: int,
    extra: list[Any],
) -> tuple[Any, dict[str, Any], str]:  # fmt: skip
    """Sample the headline cells; return (the result, its files, the intervals' text)."""
    from tqdm import tqdm

    from ..experiments.compare_savings import headline_cells
    from ..experiments.uncertainty import run_uncertainty
    from ..experiments.uncertainty_output import (
        baseline_intervals_section,
        format_baseline_intervals,
        uncertainty_section,
        write_uncertainty,
    )

    cells = headline_cells(result.rows)
    bar = tqdm(total=samples * len(cells), unit="cell", desc="samples",
               disable=not args.progress or None)  # fmt: skip
    try:
        unc = run_uncertainty(
            cells, out, table, samples, seed=args.uncertainty_seed, nominal=result.rows,
            workers=args.workers, scheduler=args.scheduler,
            progress=lambda done, total: bar.update(done - bar.n),
        )  # fmt: skip
    finally:
        bar.close()
    files, tornado = write_uncertainty(unc, out, plots=args.plots)
    extra += [baseline_intervals_section(unc, len(result.rows)), uncertainty_section(unc, tornado)]
    return unc, files, format_baseline_intervals(unc, len(result.rows))


def _uncertainty_samples(args: argparse.Namespace) -> int | None:
    """N of --uncertainty (--uncertainty-quick: the quick sample), checked before running."""
    from ..errors import ConfigError
    from ..experiments.uncertainty import QUICK_SAMPLES

    if args.uncertainty_quick and args.uncertainty is None:
        return QUICK_SAMPLES
    if args.uncertainty is not None and args.uncertainty < 2:
        raise ConfigError(
            f"--uncertainty = {args.uncertainty} is not accepted; accepted: an integer ≥ 2"
        )
    return args.uncertainty


def _uncertainty_table(robot: str) -> Any:
    """The robot's actuator table, whose [estimated] entries are the factors."""
    from ..actuators.table import load_actuator_table
    from ..errors import ConfigError
    from ..robot.spec import robot_spec

    spec = robot_spec(robot)
    if spec.actuator_table is None:
        raise ConfigError(
            f"robot = {robot!r} is not accepted with --uncertainty; accepted: a robot with an "
            "actuator table whose estimated constants carry ranges"
        )
    table = load_actuator_table(spec.actuator_table)
    if not table.estimates:
        raise ConfigError(
            f"--uncertainty: robot {robot!r} has no [estimated] constant in "
            f"{spec.actuator_table}; accepted: a table with ranges (mmqp params lists them)"
        )
    return table


def _cmd_sweep(args: argparse.Namespace) -> int:
    if not args.report:
        _check_scheduler(args)
    if args.scheduler is not None and not args.report:
        _require_extra("distributed", "sweep", "--scheduler (a Dask cluster)")
    from tqdm import tqdm

    from ..experiments.sweep import (
        format_sweep_report,
        load_sweep_spec,
        run_sweep,
        sweep_report,
        write_sweep_report,
    )

    if args.spec is None and (args.out is None or not args.report):
        print("mmqp sweep: error: give SPEC.toml (or --report --out DIR)", file=sys.stderr)
        return EXIT_BAD_INPUT
    spec = load_sweep_spec(args.spec) if args.spec is not None else None
    out = args.out or FilePath("sweeps") / (spec.name if spec is not None else "sweep")
    if args.report:
        report = sweep_report(out)
        files = write_sweep_report(report, plots=args.plots)
        print(format_sweep_report(report))
        print(f"\nwritten to {out}/: {', '.join(files)}")
        return EXIT_OK
    if spec is None:  # --out without SPEC and without --report
        print("mmqp sweep: error: give SPEC.toml to run a sweep", file=sys.stderr)
        return EXIT_BAD_INPUT
    total = spec.cell_count
    bar = tqdm(total=total, unit="cell", desc="cells", disable=not args.progress or None)

    def progress(row: object, done: int, count: int) -> None:
        bar.n = done
        bar.refresh()

    try:
        result = run_sweep(
            spec,
            out,
            workers=args.workers,
            scheduler=args.scheduler,
            save_runs=args.save_runs,
            progress=progress,
        )
    except KeyboardInterrupt:
        bar.close()
        print(
            f"interrupted; the finished cells are in {out}/results.jsonl; run the same command "
            "to resume",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    finally:
        bar.close()
    print(
        f"sweep {spec.name!r}: {len(result.rows)} of {len(result.cells)} cells finished "
        f"({result.computed} run now, {result.skipped} already on disk, {result.failed} failed) "
        f"in {result.wall_time:.1f} s; results in {out}/results.csv"
    )
    print(f"summary: mmqp sweep {args.spec} --out {out} --report")
    return EXIT_FAILED if result.failed else EXIT_OK
