"""``mmqp paper``: the paper's experiments of §5.2."""

from __future__ import annotations

import argparse
import time
from pathlib import Path as FilePath
from typing import Any

from ..checks import reject
from ..errors import ConfigError, MmqpError
from ._shared import EXIT_OK
from .commands import COMMANDS

#: What ``--experiments`` accepts.
EXPERIMENTS_ACCEPTED = "one or more of 1, 2, 3, comma-separated (e.g. 1,3)"


#: The parser and command functions are private: ``mmqp.cli`` assembles them.
__all__: list[str] = []


def _experiment_list(text: str) -> tuple[int, ...]:
    """Parse ``--experiments``: a comma-separated list of experiment numbers (1, 2, 3)."""
    from ..experiments import EXPERIMENTS

    items = [item.strip() for item in text.split(",") if item.strip()]
    if not items:
        raise argparse.ArgumentTypeError(str(reject("experiments", text, EXPERIMENTS_ACCEPTED)))
    chosen = []
    for item in items:
        if not item.isdigit() or int(item) not in EXPERIMENTS:
            raise argparse.ArgumentTypeError(str(reject("experiment", item, EXPERIMENTS_ACCEPTED)))
        chosen.append(int(item))
    return tuple(sorted(set(chosen)))


def _add_paper_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "paper",
        help=COMMANDS["paper"].help,
        description=(
            "Reproduce the three experiments of the paper's section 5.2 on the dynamic\n"
            "plant and its energy meter:\n"
            "  1  Table 1: ellipse, 100 m at 0.5 m/s, without and with the ROC speed law\n"
            "  2  experiment 2: ellipse, 70 m, 0.25 m/s without ROC against 0.45 m/s with ROC\n"
            "  3  Table 2: sine path, ~33 m, four configurations of the manipulability\n"
            "     term and ROC\n"
            "Prints each table beside the paper's printed numbers (charge in A·s, energy\n"
            "in J: see docs/model.md) and writes the tables (CSV, JSON), the Runs, PNG\n"
            "figures and report.md (the tables, figures and which loss terms drive the\n"
            "differences) to the output folder. Every energy figure is given per meter\n"
            "scope (bus, servos, motion, servo-readings; the headline scope is bus); the\n"
            "paper measured servo-readings. Unless --no-validation, the experiments run a\n"
            "second time under the paper-fit parameter set, and a fit/validation table sets\n"
            "the paper's figures beside mmqp's under default and paper-fit with their\n"
            "relative errors (validation.json; docs/uncertainty.md); --uncertainty N gives\n"
            "Table 1's saving its 5-95 % interval per scope. The full set takes several\n"
            "minutes; --quick runs every distance at 10 %."
        ),
        epilog=(
            "examples:\n"
            "  mmqp paper                          all three experiments, the paper's distances\n"
            "  mmqp paper --quick --out /tmp/p     a quick look (every distance x 0.1)\n"
            "  mmqp paper --experiments 1,3        Tables 1 and 2 only\n"
            "  mmqp paper --params paper-fit       the tables under the fitted constants\n"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--out",
        type=FilePath,
        default=None,
        metavar="DIR",
        help="output folder (default: runs/paper-YYYYmmdd-HHMMSS)",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="scale every distance to 10 %% (well under a minute; for tests and a first look)",
    )
    p.add_argument(
        "--experiments",
        type=_experiment_list,
        default=(1, 2, 3),
        metavar="LIST",
        help="which experiments to run, comma-separated from 1, 2, 3 (default: 1,2,3)",
    )
    p.add_argument(
        "--no-figures",
        dest="figures",
        action="store_false",
        help="do not draw the PNG figures (no matplotlib needed)",
    )
    p.add_argument(
        "--no-progress", dest="progress", action="store_false", help="hide the progress bar"
    )
    p.add_argument(
        "--params",
        default="default",
        metavar="NAME|FILE",
        help="parameter set of the tables' runs: default, paper-fit or a TOML file",
    )
    p.add_argument("--uncertainty", type=int, default=None, metavar="N",
                   help="re-run Table 1 over N (>= 2) Latin-hypercube samples of the "
                   "estimated constants: its saving per scope with a 5-95 %% interval")  # fmt: skip
    p.add_argument("--uncertainty-seed", type=int, default=0, metavar="SEED",
                   help="seed of the Latin hypercube")  # fmt: skip
    p.add_argument(
        "--no-validation",
        dest="validation",
        action="store_false",
        help="skip the second pass (default vs paper-fit) and the fit/validation table",
    )
    p.set_defaults(func=_cmd_paper)


def _validation(
    passes: dict[str, Any], main_set: str, out: FilePath, args: argparse.Namespace, scale: float
) -> str:
    """Write validation.json; return the fit/validation table and Table 1's saving per scope."""
    from ..experiments.paper_validation import format_validation, table1_signs, validation_rows
    from ..files.atomic import write_json

    rows = validation_rows(passes["default"], passes.get("paper-fit")) if args.validation else ()
    signs = table1_signs(passes[main_set])
    intervals, stats = None, {}
    if args.uncertainty:
        from ..actuators.table import load_actuator_table
        from ..experiments.paper_uncertainty import table1_uncertainty
        from ..robot.spec import robot_spec

        table = load_actuator_table(robot_spec("paper").actuator_table)
        found = table1_uncertainty(
            table, out / "uncertainty", args.uncertainty, scale=scale,
            seed=args.uncertainty_seed, nominal=signs,
        )  # fmt: skip
        intervals = {scope: (s.p05, s.p95) for scope, s in found.items()}
        stats = {
            scope: {"median": s.median, "p05": s.p05, "p95": s.p95,
                    "same_sign_share": s.same_sign, "samples": s.samples,
                    "drivers": [{"factor": f, "spearman": r} for f, r in s.drivers]}
            for scope, s in found.items()
        }  # fmt: skip
    write_json(
        out / "validation.json",
        {"format": "mmqp-paper-validation", "params": main_set, "figures": list(rows),
         "table1_saving_percent_by_scope": signs, "table1_uncertainty": stats},
    )  # fmt: skip
    return format_validation(rows, signs, intervals)


def _cmd_paper(args: argparse.Namespace) -> int:
    import importlib.util

    from tqdm import tqdm

    from ..actuators.param_sets import DEFAULT_SET, PAPER_FIT_SET, check_parameter_set
    from ..experiments import (
        QUICK_SCALE,
        RunProgress,
        format_table,
        paper_plan,
        run_paper,
        write_paper,
    )
    from ..files.outputs import check_results_folder

    scale = QUICK_SCALE if args.quick else 1.0
    main_set = check_parameter_set(args.params)
    if args.uncertainty is not None and (args.uncertainty < 2 or 1 not in args.experiments):
        raise reject(
            "--uncertainty", args.uncertainty, "an integer >= 2, with experiment 1 chosen",
            error=ConfigError,
        )  # fmt: skip
    others = [s for s in (DEFAULT_SET, PAPER_FIT_SET) if s != main_set] if args.validation else []
    plan = paper_plan(args.experiments, scale, main_set)
    out = args.out or FilePath("runs") / time.strftime("paper-%Y%m%d-%H%M%S")
    check_results_folder(out)  # before any work: a file in the way stops here (exit 2)
    if args.figures and importlib.util.find_spec("matplotlib") is None:
        raise MmqpError(
            "drawing the figures needs matplotlib; install it with `pip install mmqp[plot]` "
            "or pass --no-figures"
        )
    total = sum(float(item.scenario.distance or 0.0) for item in plan) * (1 + len(others))
    bar = tqdm(
        total=total,
        unit="m",
        desc="paper",
        disable=not args.progress or None,
        bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} m [{elapsed}<{remaining}]",
    )
    done: dict[str, float] = {}

    pass_name = [main_set]

    def progress(event: RunProgress) -> None:
        key = f"{pass_name[0]}:{event.run_id}"
        seen = done.get(key, 0.0)
        step = min(event.distance, event.target) - seen
        bar.set_description(f"run {event.index + 1}/{event.runs} {event.run_id}", refresh=False)
        if step > 0:
            bar.update(step)
            done[key] = seen + step

    passes = {}
    try:
        for name in (main_set, *others):
            pass_name[0] = name
            passes[name] = run_paper(args.experiments, scale, progress=progress, params=name)
    finally:
        bar.close()
    results = passes[main_set]
    write_paper(results, out, figures=args.figures)
    for name in others:
        write_paper(passes[name], out / name, figures=False)
    for result in results.experiments:
        print(format_table(result))
        print()
    if args.validation or args.uncertainty:
        print(_validation(passes, main_set, out, args, scale))
        print()
    print(
        f"{len(plan)} runs in {results.wall_time:.0f} s. Tables (CSV, JSON), runs, "
        f"{'figures and ' if args.figures else ''}report.md in {out}/"
    )
    return EXIT_OK
