"""``mmqp bench``: what to measure (:class:`BenchSettings`) and the run of it.

The run returns one report (plain data); :mod:`mmqp.benchmarks.tables` turns it
into the terminal table, Markdown and CSV, and writes the files.

Sections (each can be chosen with ``sections``):

* ``stages``: per-stage tick costs on each robot (:mod:`mmqp.benchmarks.stages`);
* ``memory``: what one controller tick allocates, by tracemalloc
  (:mod:`mmqp.benchmarks.memory`);
* ``backends``: solve time and accuracy of every installed backend, through
  qpsolvers and natively (:mod:`mmqp.benchmarks.backends`);
* ``pink``: Pink's ``solve_ik`` against mmqp's QP tick per backend
  (:mod:`mmqp.benchmarks.pink_baseline`);
* ``throughput``: the kinematic and dynamic simulation of experiment 1
  (:mod:`mmqp.benchmarks.throughput`);
* ``mpc``: the ``mpc`` resolver's whole controller tick along paths, p50/p99
  against T0 (:mod:`mmqp.benchmarks.mpc`);
* ``compare``: the whole default ``mmqp compare`` (not in ``--quick``);
* ``rss``: peak resident memory of 1 km and 10 km kinematic runs and of a
  1e6-point path, each in a fresh process (:mod:`mmqp.benchmarks.rss`; not in
  ``--quick``).

Every performance target (:mod:`mmqp.benchmarks.targets`) is evaluated on the
finished report, in ``report["targets"]``, with its value and met / not met
(``None`` where its section did not run). Ratios are measured within one
run, so the noise of a shared machine hits both sides alike; absolute figures
move with the machine's load (the JSON records the load average before and
after).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from mmqp.checks import check_integer, check_number, reject
from mmqp.errors import ConfigError

from .common import machine, quiet_stdout

__all__ = [
    "QUICK",
    "ROBOTS",
    "SECTIONS",
    "BenchSettings",
    "all_correct",
    "incorrect_backends",
    "run_bench",
]

logger = logging.getLogger(__name__)

#: Sections, in the order they run.
SECTIONS = ("stages", "memory", "backends", "pink", "throughput", "mpc", "compare", "rss")

#: Robots measured.
ROBOTS = ("paper", "tiago")

#: Fewest states or problems a section may be given (a median and a p99 need two).
MIN_COUNT = 2

#: The note of a run without Pink.
PINK_MISSING = 'pink skipped: pin-pink is not installed (pip install "mmqp[bench]")'

#: The note of a run stopped by Ctrl-C.
INTERRUPTED = "interrupted (Ctrl-C): the results are those of the sections finished before it"


@dataclass(frozen=True)
class BenchSettings:
    """What one ``mmqp bench`` measures.

    Attributes:
        robots: Robots of the stages, backends and Pink sections.
        sections: Sections to run (a subset of :data:`SECTIONS`).
        states: Least number of tick states per robot (stages).
        run_distance: Length of the run the states come from [m].
        backend_problems: Problems per set and robot (backends).
        pink_states: States per robot and backend (pink).
        memory_ticks: Ticks traced per robot and controller (memory).
        sim_distance: Distance of the throughput simulations [m].
        compare_quick: Time ``mmqp compare --quick`` instead of the full matrix.
        rss_distances: Distances of the rss section's kinematic runs [m].
        quick: Whether these are the quick settings (recorded in the report).
    """

    robots: tuple[str, ...] = ROBOTS
    sections: tuple[str, ...] = SECTIONS
    states: int = 10_000
    run_distance: float = 100.0
    backend_problems: int = 10_000
    pink_states: int = 10_000
    memory_ticks: int = 2_000
    sim_distance: float = 100.0
    compare_quick: bool = False
    rss_distances: tuple[float, ...] = (1000.0, 10_000.0)
    quick: bool = False

    def __post_init__(self) -> None:
        for key, values, accepted in (("robots", self.robots, ROBOTS),
                                      ("sections", self.sections, SECTIONS)):  # fmt: skip
            bad = [v for v in values if v not in accepted]
            if bad or not values:
                raise reject(
                    key, list(values), f"one or more of {', '.join(accepted)}", error=ConfigError
                )
        for key in ("states", "backend_problems", "pink_states", "memory_ticks"):
            check_integer(key, getattr(self, key), MIN_COUNT, error=ConfigError)
        for key in ("run_distance", "sim_distance"):
            check_number(key, getattr(self, key), 0.0, low_open=True, unit="m", error=ConfigError)


#: The ``--quick`` settings: a smoke test of seconds (no comparison matrix).
QUICK = BenchSettings(
    sections=("stages", "memory", "backends", "pink", "throughput", "mpc"),
    states=600,
    run_distance=5.0,
    backend_problems=20,
    pink_states=30,
    memory_ticks=50,
    sim_distance=5.0,
    quick=True,
)


def run_bench(settings: BenchSettings, progress: Callable[[str], None] | None = None) -> dict:
    """Run the chosen sections and return the report (plain data, for JSON).

    Ctrl-C (KeyboardInterrupt) stops the run; the report then holds every section
    finished before it and ``"interrupted": True``. An error in a section stops it
    too, keeping the finished sections, with the error in ``"error"`` (and logged).

    Args:
        settings: What to measure.
        progress: Called with the name of each step as it starts.
    """
    from .backends import backend_names
    from .natives import NATIVE_BACKENDS
    from .targets import evaluate_targets

    started = time.perf_counter()
    report: dict[str, Any] = {
        "benchmark": "mmqp bench",
        "machine": machine(),
        "settings": dataclasses.asdict(settings),
        "notes": [],
        "interrupted": False,
        "error": None,
    }
    missing = [b for b in NATIVE_BACKENDS if b not in backend_names()]
    if missing and "backends" in settings.sections:
        report["notes"].append(
            f"backends not installed, not measured: {', '.join(missing)} "
            '(pip install "mmqp[solvers]")'
        )
    try:
        _measure(settings, report, progress or (lambda _step: None))
    except KeyboardInterrupt:
        report["interrupted"] = True
        report["notes"].append(INTERRUPTED)
    except Exception as exc:  # keep the finished sections; the caller reports the error
        logger.exception("mmqp bench stopped by an error")
        report["error"] = f"{type(exc).__name__}: {exc}"
        report["notes"].append(f"stopped by an error ({report['error']}); finished sections kept")
    report["machine_after"] = {"load_average": machine()["load_average"]}
    report["targets"] = evaluate_targets(report)
    report["wall_time_s"] = time.perf_counter() - started
    report["correct"] = all_correct(report)
    return report


def _measure(settings: BenchSettings, report: dict, tell: Callable[[str], None]) -> None:
    """Run the sections of ``settings``, writing each result into ``report`` as it ends."""
    from .backends import backend_names, measure_backends
    from .memory import measure_memory
    from .pink_baseline import measure_pink, pink_available
    from .stages import measure_stages
    from .states import real_run_states
    from .throughput import TARGET_DYNAMIC_REAL_TIME, measure_compare, measure_simulation

    sections = settings.sections
    needs_states = {"stages", "memory", "backends", "pink"} & set(sections)
    for robot in settings.robots if needs_states else ():
        tell(f"{robot}: states from a {settings.run_distance:g} m run")
        states = real_run_states(robot, settings.states, settings.run_distance)
        entry = report.setdefault("robots", {}).setdefault(robot, {})
        if "stages" in sections:
            tell(f"{robot}: stages")
            entry["stages"] = measure_stages(states)
        if "memory" in sections:
            tell(f"{robot}: memory per tick")
            entry["memory"] = measure_memory(states, settings.memory_ticks)
        if "backends" in sections:
            tell(f"{robot}: backends")
            with quiet_stdout():
                entry["backends"] = measure_backends(states, settings.backend_problems)
        if "pink" in sections:
            if pink_available():
                tell(f"{robot}: Pink")
                with quiet_stdout():
                    entry["pink"] = measure_pink(states, backend_names(), settings.pink_states)
            elif PINK_MISSING not in report["notes"]:
                report["notes"].append(PINK_MISSING)
    if "throughput" in sections:
        tell("throughput: kinematic and dynamic simulation")
        throughput = {
            plant: measure_simulation(plant, settings.sim_distance)
            for plant in ("kinematic", "dynamic")
        }
        rtf = throughput["dynamic"]["real_time_factor"]
        throughput["target"] = {
            "value": rtf,
            "target": f">= {TARGET_DYNAMIC_REAL_TIME:g}",
            "met": bool(rtf >= TARGET_DYNAMIC_REAL_TIME),
        }
        report["throughput"] = throughput
    if "mpc" in sections:  # the mpc resolver's real time (benchmarks/mpc.py)
        report["mpc"] = _section_mpc(settings, tell)
    if "compare" in sections:
        tell("compare: the default matrix" + (" (--quick)" if settings.compare_quick else ""))
        report["compare"] = measure_compare(quick=settings.compare_quick)
    if "rss" in sections:
        from .rss import PATH_POINTS, measure_rss

        runs = ", ".join(f"{d:g} m" for d in settings.rss_distances)
        tell(f"rss: kinematic runs of {runs}, a {PATH_POINTS:.0e}-point path")
        report["rss"] = measure_rss(settings.rss_distances)


def _section_mpc(settings: BenchSettings, tell: Callable[[str], None]) -> dict:
    from .mpc import MPC_PATHS, measure_mpc

    tell(f"mpc: controller tick along {', '.join(MPC_PATHS)}, {settings.sim_distance:g} m")
    return measure_mpc(settings.sim_distance)


def incorrect_backends(report: dict) -> list[str]:
    """Return "robot backend/api/set" of every backend result that is not correct."""
    return [
        f"{robot} {key}"
        for robot, entry in report.get("robots", {}).items()
        for key, row in entry.get("backends", {}).get("results", {}).items()
        if not row["correct"]
    ]


def all_correct(report: dict) -> bool:
    """Return whether every backend returned a correct solution on every problem."""
    return not incorrect_backends(report)


# ---------------------------------------------------------------------------- output
