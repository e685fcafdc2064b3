"""The report of ``mmqp bench`` as text: the terminal table, Markdown and CSV rows.

The report is the plain data :func:`mmqp.benchmarks.suite.run_bench` returns;
:func:`write_bench` writes it as ``bench.json``, ``bench.csv``, ``bench.txt`` (the
terminal table) and ``bench.md`` (the README's tables), atomically.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from .common import write_results
from .rss import md_rss, rss_rows, rss_table
from .suite import incorrect_backends

__all__ = [
    "CSV_FIELDS",
    "bench_rows",
    "format_bench",
    "format_markdown",
    "load_warning",
    "write_bench",
]

#: CSV columns of ``bench.csv``.
CSV_FIELDS = (
    "section", "robot", "name", "backend", "api", "problems", "median_us", "p99_us",
    "mean_us", "n", "max_err", "max_eq_residual", "max_bound_violation", "failures",
    "correct", "value", "unit",
)  # fmt: skip


def _f(value: Any, spec: str = ".1f") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return format(value, spec)


#: One line per tick stage, for the legend under the stage table (what each times;
#: :mod:`mmqp.benchmarks.stages` has the full definitions).
STAGE_LEGEND = {
    "fk_J": "Pinocchio: h and J in one pass",
    "fk_J_frames": "Pinocchio: every frame, then J",
    "kinematics": "Robot.kinematics(q)",
    "v0": "the secondary velocity, eq. (13)",
    "eq11": "eq. (11), no bounds",
    "eq11_naive": "eq. (11) with np.linalg.pinv",
    "limits": "the tick's three bound families",
    "qp_build": "the QP as a qpsolvers.Problem",
    "qp_solve": "the QP solved (default backend)",
    "eq11_tick": "kinematics + v0 + eq11",
    "eq11_tick_naive": "kinematics + v0 + eq11_naive",
    "qp_tick": "kinematics + v0 + limits + qp_solve",
    "eq11_limits_tick": "kinematics + v0 + limits + eq. (11) saturated",
    "control_tick_pinv": "a controller step, pinv",
    "control_tick_qp": "a controller step, QP",
    "compensation": "eq. (24)",
    "plant_step": "one 1 ms-stepped control period of the plant",
    "meter_step": "one period of the energy meter",
}


def _stage_legend(names: list[str]) -> list[str]:
    """The stage names' legend, two to a line."""
    items = [f"{n}: {STAGE_LEGEND[n]}" for n in names if n in STAGE_LEGEND]
    return ["  " + "; ".join(items[k : k + 2]) for k in range(0, len(items), 2)]


def _stage_table(report: dict) -> list[str]:
    robots = {r: e["stages"] for r, e in report.get("robots", {}).items() if "stages" in e}
    if not robots:
        return []
    counts = ", ".join(f"{r}: {s['states']} states" for r, s in robots.items())
    lines = [f"Tick stages [µs] ({counts}, from real runs)"]
    head = f"{'stage':<20}" + "".join(f"{r + ' median':>14}{'p99':>9}" for r in robots)
    lines += [head, "-" * len(head)]
    names = next(iter(robots.values()))["stages"]
    for name in names:
        cells = "".join(
            f"{_f(s['stages'][name]['median_us'], '.2f'):>14}{_f(s['stages'][name]['p99_us']):>9}"
            for s in robots.values()
        )
        lines.append(f"{name:<20}{cells}")
    lines += ["stages:", *_stage_legend(list(names)), ""]
    for robot, s in robots.items():
        for name, t in s["targets"].items():
            verdict = "met" if t["met"] else "NOT met"
            lines.append(
                f"  {robot:<6} {name:<28} {t['value']:6.3f}  (target {t['target']}: {verdict})"
            )
        for name, value in s["ratios"].items():
            lines.append(f"  {robot:<6} {name:<28} {value:6.3f}")
        if s["qp_fallback_states"]:
            lines.append(
                f"  {robot:<6} {s['qp_fallback_states']} of {s['states']} states: the bounds cut "
                "the task (the QP answered through its slack retry)"
            )
    return lines


def _backend_table(report: dict) -> list[str]:
    rows = [
        (robot, row)
        for robot, entry in report.get("robots", {}).items()
        for row in entry.get("backends", {}).get("results", {}).values()
    ]
    if not rows:
        return []
    lines = [
        "QP backends, one solve with the data built [µs]; free: no bounds, err = |v − v_eq11|; "
        "bound: limits active, err = |v − v_daqp|",
    ]
    head = (
        f"{'robot':<6} {'backend':<9} {'api':<10} {'set':<6} {'median':>8} {'p99':>8} "
        f"{'max err':>9} {'eq res':>9} {'bound viol':>10} {'fail':>5} {'ok':>4}"
    )
    lines += [head, "-" * len(head)]
    for robot, r in rows:
        lines.append(
            f"{robot:<6} {r['backend']:<9} {r['api']:<10} {r['problems']:<6} "
            f"{_f(r['median_us']):>8} {_f(r['p99_us']):>8} {_f(r['max_err'], '.1e'):>9} "
            f"{_f(r['max_eq_residual'], '.1e'):>9} {_f(r['max_bound_violation'], '.1e'):>10} "
            f"{r['failures']:>5} {'yes' if r['correct'] else 'NO':>4}"
        )
    return lines + _thin_notes(report.get("robots", {}))


def _thin_notes(robots: dict) -> list[str]:
    """One line per robot whose bound set left out problems feasible by too thin a margin."""
    lines = []
    for robot, entry in robots.items():
        backends = entry.get("backends", {})
        if backends.get("thin_left_out"):
            lines.append(
                f"{robot}: {backends['thin_left_out']} bound-active problems left out of the "
                f"bound set, feasible by less than {backends['feasibility_margin']:g} "
                "(benchmarks/backends.py: FEASIBILITY_MARGIN)"
            )
    return lines


def _pink_table(report: dict) -> list[str]:
    rows = [
        (robot, backend, row)
        for robot, entry in report.get("robots", {}).items()
        for backend, row in entry.get("pink", {}).items()
    ]
    if not rows:
        return []
    lines = ["Pink solve_ik against mmqp's QP tick, same backend and settings [µs, median]"]
    w = max(len("backend"), *(len(backend) for _, backend, _ in rows))  # "clarabel (qpsolvers)"
    head = (
        f"{'robot':<6} {'backend':<{w}} {'pink tick':>10} {'mmqp tick':>10} {'ratio':>7} "
        f"{'pink solve':>11} {'mmqp solve':>11} {'ratio':>7}"
    )
    lines += [head, "-" * len(head)]
    for robot, backend, r in rows:
        lines.append(
            f"{robot:<6} {backend:<{w}} {_f(r['pink_tick']['median_us']):>10} "
            f"{_f(r['mmqp_tick']['median_us']):>10} {_f(r['tick_ratio'], '.2f'):>7} "
            f"{_f(r['pink_solve']['median_us']):>11} {_f(r['mmqp_solve']['median_us']):>11} "
            f"{_f(r['solve_ratio'], '.2f'):>7}"
        )
    return lines


def _throughput_table(report: dict) -> list[str]:
    lines = []
    th = report.get("throughput")
    if th:
        lines.append("Throughput, the paper's experiment 1 (paper robot)")
        head = (
            f"{'simulation':<12} {'metres':>7} {'sim s':>8} {'wall s':>8} "
            f"{'x real time':>12} {'µs/tick':>9}"
        )
        lines += [head, "-" * len(head)]
        for plant in ("kinematic", "dynamic"):
            r = th[plant]
            lines.append(
                f"{plant:<12} {r['distance_m']:>7.1f} {r['simulated_s']:>8.1f} {r['wall_s']:>8.2f} "
                f"{r['real_time_factor']:>12.1f} {r['us_per_tick']:>9.0f}"
            )
        t = th["target"]
        lines.append(f"  dynamic {t['value']:.1f}x real time (target {t['target']}: "
                     f"{'met' if t['met'] else 'NOT met'})")  # fmt: skip
    cmp = report.get("compare")
    if cmp:
        lines.append(
            f"mmqp compare{' --quick' if cmp['quick'] else ''}: {cmp['cells']} cells in "
            f"{cmp['wall_s']:.1f} s on {cmp['workers']} ({cmp['real_time_factor']:.1f}x real time "
            f"over {cmp['simulated_s']:.0f} simulated s)"
        )
    return lines


def _fmt_value(row: dict) -> str:
    if row["value"] is None:
        return "not measured"
    unit = row["unit"]
    return f"{row['value']:.2f}{unit if unit == '×' else ' ' + unit}"


def _fmt_target(row: dict) -> str:
    """The target with its unit: ``<= 12×``, ``<= 200 µs``."""
    unit = row.get("unit") or ""
    return f"{row['target']}{unit if unit in ('×', '') else ' ' + unit}"


def load_warning(report: dict) -> str | None:
    """A warning line when the 1-minute load exceeded the CPUs (the timings then mislead)."""
    m = report["machine"]
    loads, cpus = m.get("load_average"), m.get("cpus")
    if not loads or not cpus or loads[0] <= cpus:
        return None
    return (
        f"WARNING: load {loads[0]:.2f} on {cpus} CPUs: the timings, ratios and verdicts "
        "below are unreliable (measure on an idle machine)"
    )


def _verdict(row: dict) -> str:
    return "-" if row["met"] is None else "met" if row["met"] else "NOT met"


def _targets_table(report: dict) -> list[str]:
    rows = report.get("targets", [])
    if not rows:
        return []
    m = report["machine"]
    after = report.get("machine_after", {}).get("load_average")
    lines = [
        "Targets (ratios of medians within this run; machine load (1 / 5 / 15 min) "
        f"{_loads(m['load_average'])} before, {_loads(after)} after)",
    ]
    head = f"{'target':<40} {'robot':<6} {'value':>16} {'target':>12}  verdict"
    lines += [head, "-" * len(head)]
    for r in rows:
        lines.append(
            f"{r['name']:<40} {r['robot'] or '-':<6} {_fmt_value(r):>16} {_fmt_target(r):>12}  "
            f"{_verdict(r)}"
        )
    return lines


def _memory_table(report: dict) -> list[str]:
    rows = [
        (robot, name, e["memory"][name], e["memory"]["ticks"])
        for robot, e in report.get("robots", {}).items()
        if "memory" in e
        for name in ("pinv", "qp")
    ]
    if not rows:
        return []
    lines = ["Memory per controller tick (tracemalloc)"]
    head = (
        f"{'robot':<6} {'controller':<10} {'ticks':>6} {'peak KiB':>9} {'max KiB':>8} "
        f"{'kept B/tick':>12}"
    )
    lines += [head, "-" * len(head)]
    for robot, name, m, ticks in rows:
        lines.append(
            f"{robot:<6} {name:<10} {ticks:>6} {m['peak_bytes'] / 1024:>9.1f} "
            f"{m['max_peak_bytes'] / 1024:>8.1f} {m['retained_bytes_per_tick']:>12.1f}"
        )
    return lines


def format_bench(report: dict) -> str:
    """Return the report as the terminal table."""
    m = report["machine"]
    lines = [
        f"mmqp bench{' --quick' if report['settings']['quick'] else ''}: {m['cpu']} "
        f"({m['cpus']} CPUs), {m['date']}, load (1 / 5 / 15 min) {_loads(m['load_average'])}",
    ]
    warning = load_warning(report)
    lines += [warning, ""] if warning else [""]
    parts = (_stage_table, _memory_table, _backend_table, _pink_table, _throughput_table,
             rss_table, _targets_table)  # fmt: skip
    for part in parts:
        block = part(report)
        if block:
            lines += [*block, ""]
    lines += report.get("notes", [])
    bad = incorrect_backends(report)
    if bad:
        lines.append("NOT correct: " + "; ".join(bad))
    lines.append(f"wall time {report['wall_time_s']:.1f} s")
    return "\n".join(lines)


def bench_rows(report: dict) -> list[list[Any]]:
    """Return the report flattened to the rows of ``bench.csv`` (:data:`CSV_FIELDS`)."""
    rows: list[dict[str, Any]] = []
    for robot, entry in report.get("robots", {}).items():
        for name, s in entry.get("stages", {}).get("stages", {}).items():
            rows.append({"section": "stages", "robot": robot, "name": name, **s})
        for name, t in entry.get("stages", {}).get("targets", {}).items():
            rows.append({"section": "stages-ratio", "robot": robot, "name": name,
                         "value": t["value"], "unit": t["target"]})  # fmt: skip
        for name, value in entry.get("stages", {}).get("ratios", {}).items():
            rows.append({"section": "stages-ratio", "robot": robot, "name": name,
                         "value": value, "unit": "ratio"})  # fmt: skip
        for row in entry.get("backends", {}).get("results", {}).values():
            rows.append({"section": "backends", "robot": robot, "name": "solve", **row})
        for backend, r in entry.get("pink", {}).items():
            for kind in ("pink_tick", "pink_solve", "mmqp_tick", "mmqp_solve"):
                rows.append({"section": "pink", "robot": robot, "name": kind,
                             "backend": backend, **r[kind]})  # fmt: skip
            for kind in ("tick_ratio", "solve_ratio"):
                rows.append({"section": "pink-ratio", "robot": robot, "name": kind,
                             "backend": backend, "value": r[kind],
                             "unit": "pink / mmqp"})  # fmt: skip
    for plant, r in report.get("throughput", {}).items():
        if plant != "target":
            rows.append({"section": "throughput", "robot": r["robot"], "name": plant,
                         "value": r["real_time_factor"], "unit": "x real time"})  # fmt: skip
    rows += rss_rows(report)
    if "compare" in report:
        rows.append({"section": "compare", "robot": "paper", "name": "wall_s",
                     "value": report["compare"]["wall_s"], "unit": "s"})  # fmt: skip
    for robot, entry in report.get("robots", {}).items():
        for name in ("pinv", "qp") if "memory" in entry else ():
            for key, value in entry["memory"][name].items():
                rows.append({"section": "memory", "robot": robot, "name": f"{name} {key}",
                             "value": value, "unit": "bytes"})  # fmt: skip
    for t in report.get("targets", []):
        rows.append({"section": "target", "robot": t["robot"] or "", "name": t["name"],
                     "value": "" if t["value"] is None else t["value"],
                     "unit": f"{t['unit']} {t['target']}: {_verdict(t)}"})  # fmt: skip
    machine_rows = {
        "date": report["machine"]["date"],
        "cpu": report["machine"]["cpu"],
        "cpus": report["machine"]["cpus"],
        "platform": report["machine"]["platform"],
        **{f"version {k}": v for k, v in report["machine"]["versions"].items()},
        **{f"setting {k}": v for k, v in report["settings"].items()},
    }
    for name, value in machine_rows.items():
        if isinstance(value, (list, tuple)):
            value = " ".join(str(v) for v in value)
        rows.append({"section": "machine", "name": name, "value": value})
    return [[row.get(field, "") for field in CSV_FIELDS] for row in rows]


def _md_table(head: list[str], rows: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    return lines + ["| " + " | ".join(row) + " |" for row in rows]


def _md_stages(robots: dict) -> list[str]:
    """The stage table and the ratio table, Markdown (none without stages)."""
    staged = {r: e["stages"] for r, e in robots.items() if "stages" in e}
    if not staged:
        return []
    head = ["stage", *(f"{r} median / p99 [µs]" for r in staged)]
    names = next(iter(staged.values()))["stages"]
    rows = [
        [f"`{name}`"]
        + [
            f"{_f(s['stages'][name]['median_us'])} / {_f(s['stages'][name]['p99_us'])}"
            for s in staged.values()
        ]
        for name in names
    ]
    lines = [*_md_table(head, rows), ""]
    head = ["ratio", *staged, "target"]
    first = next(iter(staged.values()))
    rows = [
        [name, *(f"{s['targets'][name]['value']:.2f}" for s in staged.values()),
         first["targets"][name]["target"]]
        for name in first["targets"]
    ] + [
        [name, *(f"{s['ratios'][name]:.2f}" for s in staged.values()), "-"]
        for name in first["ratios"]
    ]  # fmt: skip
    return [*lines, *_md_table(head, rows), ""]


def _md_backends(robots: dict) -> list[str]:
    """The backend table, Markdown: µs per API and problem set, worst errors, failures."""
    rows = []
    for robot, entry in robots.items():
        results = entry.get("backends", {}).get("results", {})
        for backend in entry.get("backends", {}).get("backends", []):
            cell = {
                (api, problems): results.get(f"{backend}/{api}/{problems}")
                for api in ("native", "qpsolvers")
                for problems in ("free", "bound")
            }
            present = [r for r in cell.values() if r is not None]
            worst = {
                key: max((r[key] for r in present if r[key] is not None), default=None)
                for key in ("max_err", "max_eq_residual", "max_bound_violation")
            }
            rows.append([
                robot, backend,
                *(_f(cell[k]["median_us"]) if cell[k] else "-" for k in
                  (("native", "free"), ("native", "bound"), ("qpsolvers", "free"),
                   ("qpsolvers", "bound"))),
                _f(worst["max_err"], ".0e"), _f(worst["max_eq_residual"], ".0e"),
                _f(worst["max_bound_violation"], ".0e"),
                str(sum(r["failures"] for r in present)),
            ])  # fmt: skip
    if not rows:
        return []
    head = ["robot", "backend", "native µs (free)", "native µs (bound)",
            "qpsolvers µs (free)", "qpsolvers µs (bound)", "max err",
            "eq. residual", "bound violation", "failures"]  # fmt: skip
    notes = _thin_notes(robots)
    return [*_md_table(head, rows), "", *([*notes, ""] if notes else [])]


def _md_pink(robots: dict) -> list[str]:
    """The Pink table, Markdown: both ticks, both solves and their ratios."""
    rows = [
        [robot, backend, _f(r["pink_tick"]["median_us"]), _f(r["mmqp_tick"]["median_us"]),
         f"{r['tick_ratio']:.2f}", _f(r["pink_solve"]["median_us"]),
         _f(r["mmqp_solve"]["median_us"]), f"{r['solve_ratio']:.2f}"]
        for robot, entry in robots.items()
        for backend, r in entry.get("pink", {}).items()
    ]  # fmt: skip
    if not rows:
        return []
    head = ["robot", "backend", "Pink tick µs", "mmqp tick µs", "ratio",
            "Pink solve µs", "mmqp solve µs", "ratio"]  # fmt: skip
    return [*_md_table(head, rows), ""]


def _md_throughput(report: dict) -> list[str]:
    """The simulation throughput table, Markdown (with ``mmqp compare`` if it was timed)."""
    th = report.get("throughput")
    if not th:
        return []
    rows = [
        [plant, f"{th[plant]['distance_m']:.0f} m", f"{th[plant]['simulated_s']:.1f} s",
         f"{th[plant]['wall_s']:.2f} s", f"{th[plant]['real_time_factor']:.0f}×"]
        for plant in ("kinematic", "dynamic")
    ]  # fmt: skip
    cmp = report.get("compare")
    if cmp:
        rows.append([f"`mmqp compare{' --quick' if cmp['quick'] else ''}` "
                     f"({cmp['cells']} cells)", "-", f"{cmp['simulated_s']:.0f} s",
                     f"{cmp['wall_s']:.1f} s", f"{cmp['real_time_factor']:.0f}×"])  # fmt: skip
    head = ["simulation", "distance", "simulated", "wall", "real time"]
    return _md_table(head, rows)


def _loads(values: list[float] | None) -> str:
    return "unknown" if values is None else " / ".join(f"{v:.2f}" for v in values)


def _md_targets(report: dict) -> list[str]:
    """The targets table, Markdown: value, target, met / not met, with the load."""
    rows = [
        [t["name"], t["robot"] or "-", _fmt_value(t), t["target"], _verdict(t)]
        for t in report.get("targets", [])
    ]
    if not rows:
        return []
    m = report["machine"]
    after = report.get("machine_after", {}).get("load_average")
    return [
        *_md_table(["target", "robot", "value", "target", "verdict"], rows),
        "",
        f"Load average (1, 5, 15 min) {_loads(m['load_average'])} before the run, "
        f"{_loads(after)} after, on {m['cpus']} CPUs.",
        "",
    ]


def _md_memory(robots: dict) -> list[str]:
    """The memory-per-tick table, Markdown."""
    rows = [
        [robot, name, str(e["memory"]["ticks"]), f"{e['memory'][name]['peak_bytes'] / 1024:.1f}",
         f"{e['memory'][name]['retained_bytes_per_tick']:.1f}"]
        for robot, e in robots.items()
        if "memory" in e
        for name in ("pinv", "qp")
    ]  # fmt: skip
    if not rows:
        return []
    head = ["robot", "controller", "ticks", "peak per tick KiB", "kept per tick B"]
    return [*_md_table(head, rows), ""]


def format_markdown(report: dict) -> str:
    """Return the report's tables as Markdown (what the README shows)."""
    m = report["machine"]
    robots = report.get("robots", {})
    lines = [f"`mmqp bench` on {m['cpu']} ({m['cpus']} CPUs), {m['date'][:10]}.", ""]
    for title, block in (
        ("Targets", _md_targets(report)),
        ("Tick stages", _md_stages(robots)),
        ("Memory per controller tick", _md_memory(robots)),
        ("QP backends", _md_backends(robots)),
        ("Pink's `solve_ik` against mmqp's QP tick", _md_pink(robots)),
        ("Throughput", _md_throughput(report)),
        ("Peak memory (RSS)", md_rss(report)),
    ):
        if block:
            lines += [f"### {title}", "", *block, ""]
    return "\n".join(lines).rstrip() + "\n"


def write_bench(report: dict, out: Path) -> dict[str, Path]:
    """Write ``bench.json``, ``.csv``, ``.txt`` (the table) and ``.md`` in ``out``, atomically."""
    from mmqp.files.atomic import atomic_write

    write_results(out, "bench", report, list(CSV_FIELDS), bench_rows(report))
    with atomic_write(out / "bench.txt") as f:
        f.write(format_bench(report) + "\n")
    with atomic_write(out / "bench.md") as f:
        f.write(format_markdown(report))
    return {name: out / f"bench.{name}" for name in ("json", "csv", "txt", "md")}
