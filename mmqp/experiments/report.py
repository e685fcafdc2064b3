"""Writing the paper's experiments out: tables (CSV, JSON, text, Markdown), Runs, figures, report.

:func:`write_paper` puts the results of :func:`mmqp.experiments.paper.run_paper` in
one folder::

    table1.csv  table1.json  experiment2.csv  experiment2.json  table2.csv  table2.json
    runs/<table>/<configuration>/   run.npz, summary.json, run.csv (mmqp.results.io.save_run)
    figures/<table>_<kind>.png      errors, velocities, currents, power, top view
    report.md                       the tables beside the paper's, figures, explanation

Each CSV holds one line per (source, configuration), ``source`` being ``mmqp`` (ours)
or ``paper`` (as printed; derived values are listed in the JSON's
``paper_derived``), with the table's quantities as columns, then the run id, its
status and its scenario as JSON text. Each JSON holds the same rows with the full
scenario of every row, the notes, the energy breakdowns and the package versions.
Every file is written atomically (:func:`mmqp.files.atomic.atomic_write`).

:func:`format_table` renders one experiment as aligned text for a terminal, our
value beside the paper's for every configuration. The explanation of the energy
differences is :mod:`~mmqp.experiments.paper_explain`'s.
"""

from __future__ import annotations

import json
import logging
import os
import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path as FilePath
from types import MappingProxyType
from typing import Any

from ..files.atomic import atomic_write, write_json
from ..results.io import save_run
from .paper import QUICK_SCALE, ExperimentResult, PaperResults
from .paper_explain import PHYSICS, currents_note, explain, standby_power, verdicts
from .paper_rows import metered_energy
from .tabular import ALIGN_CENTRE, ALIGN_LEFT, format_row, markdown_table, write_csv

__all__ = [
    "DERIVED_MARK",
    "FIGURE_KINDS",
    "MAX_WIDTH",
    "REPORT_NAME",
    "explain",
    "format_markdown_table",
    "format_table",
    "table_records",
    "write_paper",
]

logger = logging.getLogger(__name__)

#: Suffix marking a paper value derived from its printed numbers (not printed).
DERIVED_MARK = "*"

#: Name of the Markdown report in the output folder.
REPORT_NAME = "report.md"

#: Figures drawn per table, with the paper's figures they mirror.
FIGURE_KINDS = MappingProxyType(
    {
        "table1": (
            ("errors", "errors per axis (Fig. 9)"),
            ("velocities", "control velocities of platform and arm (Fig. 11)"),
            ("top_view", "top view with arm strokes (Fig. 12)"),
            ("currents", "bus current per actuator and total (Fig. 14)"),
            ("power", "bus power"),
        ),
        "experiment2": (
            ("errors", "errors per axis (Fig. 16)"),
            ("top_view", "top view (Fig. 18)"),
            ("currents", "bus current (Fig. 19)"),
            ("power", "bus power (Fig. 19)"),
            ("velocities", "control velocities (Fig. 20)"),
        ),
        "table2": (
            ("power", "bus power of the four configurations (Fig. 23)"),
            ("top_view", "top views (Figs. 21, 22)"),
            ("errors", "errors per axis"),
            ("currents", "bus current"),
        ),
    }
)

#: Column gap of the terminal tables [characters].
GAP = 2

#: Widest line :func:`format_table` aims for [characters].
MAX_WIDTH = 110


# --------------------------------------------------------------------------- tables


def _value(result: ExperimentResult, row: Mapping[str, Any], key: str, paper: bool) -> str:
    quantity = next(q for q in result.quantities if q.key == key)
    text = quantity.format(row.get(key))
    if paper and key in result.derived and row.get(key) is not None:
        text += DERIVED_MARK
    return text


def _short(row: Mapping[str, Any]) -> str:
    """A configuration's short name: its leading ``(i)``-style tag, else its key."""
    first = str(row["configuration"]).split(" ", 1)[0]
    return first if first.startswith("(") and first.endswith(")") else str(row["key"])


def _legend(row: Mapping[str, Any]) -> str:
    short = _short(row)
    label = str(row["configuration"])
    return label if label.startswith(short) else f"{short} = {label}"


def _pair_widths(
    body: Sequence[tuple[str, Sequence[tuple[str, str]]]], names: Sequence[str]
) -> list[tuple[int, int]]:
    """Widths of each configuration's (mmqp, paper) columns, widened to fit its name."""
    widths = []
    for c, name in enumerate(names):
        w0 = max(len("mmqp"), *(len(cells[c][0]) for _, cells in body))
        w1 = max(len("paper"), *(len(cells[c][1]) for _, cells in body))
        extra = len(name) - (w0 + GAP + w1)
        if extra > 0:
            w0 += extra - extra // 2
            w1 += extra // 2
        widths.append((w0, w1))
    return widths


def format_table(result: ExperimentResult, max_width: int = MAX_WIDTH) -> str:
    """Return one experiment's table as aligned text: ours beside the paper's per configuration.

    Args:
        result: The experiment's result.
        max_width: Widest line wanted [characters]; when the configurations' full
            names would make the table wider, short names head the columns and a
            legend follows.
    """
    pairs = list(zip(result.rows, result.paper, strict=True))
    body = [
        (
            q.label,
            [
                (_value(result, row, q.key, False), _value(result, paper, q.key, True))
                for row, paper in pairs
            ],
        )
        for q in result.quantities
    ]
    label_width = max(len("quantity"), *(len(label) for label, _ in body))
    names = [str(row["configuration"]) for row, _ in pairs]
    widths = _pair_widths(body, names)
    total = label_width + sum(2 * GAP + w0 + GAP + w1 for w0, w1 in widths)
    legend = []
    if total > max_width:
        legend = textwrap.wrap(
            "configurations: " + "; ".join(_legend(row) for row, _ in pairs),
            width=max_width,
            subsequent_indent="  ",
        )
        names = [_short(row) for row, _ in pairs]
        widths = _pair_widths(body, names)
        total = label_width + sum(2 * GAP + w0 + GAP + w1 for w0, w1 in widths)
    columns = [label_width, *(w for pair in widths for w in pair)]
    gaps = [2 * GAP, GAP] * len(pairs)

    def line(label: str, cells: Sequence[tuple[str, str]]) -> str:
        return format_row([label, *(c for pair in cells for c in pair)], columns, gaps=gaps)

    header = format_row(
        ["", *names],
        [label_width, *(w0 + GAP + w1 for w0, w1 in widths)],
        gaps=2 * GAP,
        align=ALIGN_LEFT + ALIGN_CENTRE * len(names),
    )
    lines = [result.title, "=" * len(result.title), header]
    lines.append(line("quantity", [("mmqp", "paper")] * len(pairs)))
    lines.append("-" * total)
    lines += [line(label, cells) for label, cells in body]
    if result.derived:
        lines.append(f"{DERIVED_MARK} derived from the paper's printed numbers, not printed")
    lines += legend
    return "\n".join(lines)


def format_markdown_table(result: ExperimentResult) -> str:
    """Return one experiment's table in Markdown: ours beside the paper's per configuration."""
    head = ["quantity"]
    for row in result.rows:
        head += [f"{row['configuration']}: mmqp", "paper"]
    body = []
    for q in result.quantities:
        cells = [q.label]
        for row, paper in zip(result.rows, result.paper, strict=True):
            cells += [_value(result, row, q.key, False), _value(result, paper, q.key, True)]
        body.append(cells)
    return markdown_table(head, body)


def table_records(result: ExperimentResult) -> list[dict[str, Any]]:
    """Return the CSV lines of one experiment: ours (``source`` mmqp) then the paper's.

    Each record has ``source``, ``key``, ``configuration``, the table's quantity keys,
    then ``run``, ``status`` and ``scenario`` (JSON text; empty for the paper's).
    """
    keys = [q.key for q in result.quantities]
    records = []
    for source, rows in (("mmqp", result.rows), ("paper", result.paper)):
        for row in rows:
            rec: dict[str, Any] = {
                "source": source,
                "key": row["key"],
                "configuration": row["configuration"],
            }
            rec.update({k: row.get(k) for k in keys})
            rec["run"] = row.get("run", "")
            rec["status"] = row.get("status", "")
            scenario = row.get("scenario")
            rec["scenario"] = json.dumps(scenario, sort_keys=True) if scenario else ""
            records.append(rec)
    return records


def _write_csv(path: FilePath, records: Sequence[Mapping[str, Any]]) -> None:
    header = list(records[0])
    write_csv(path, header, ([rec.get(k) for k in header] for rec in records))


def _json_document(result: ExperimentResult, results: PaperResults) -> dict[str, Any]:
    return {
        "experiment": result.experiment,
        "name": result.name,
        "title": result.title,
        "scale": results.scale,
        "quantities": [{"key": q.key, "label": q.label} for q in result.quantities],
        "rows": [dict(row) for row in result.rows],
        "paper": [dict(row) for row in result.paper],
        "paper_derived": list(result.derived),
        "notes": list(result.notes),
        "energy_by_term": {rid: metered_energy(run)["by_term"] for rid, run in result.runs.items()},
        "energy_by_actuator": {
            rid: metered_energy(run)["by_actuator"] for rid, run in result.runs.items()
        },
        "versions": dict(results.versions),
    }


# --------------------------------------------------------------------------- figures


def _figures(result: ExperimentResult, folder: FilePath) -> list[FilePath]:
    from ..results.plots import (
        plot_currents,
        plot_errors,
        plot_power,
        plot_top_view,
        plot_velocities,
    )

    labelled = [(row["configuration"], result.runs[row["run"]]) for row in result.rows]
    names = labelled[0][1].meta["actuators"]
    draw = {
        "errors": lambda p: plot_errors(labelled, p),
        "velocities": lambda p: plot_velocities(labelled, p),
        "top_view": lambda p: plot_top_view(labelled, p),
        "currents": lambda p: plot_currents(labelled, p, names),
        "power": lambda p: plot_power(labelled, p),
    }
    out = []
    for kind, _ in FIGURE_KINDS[result.name]:
        path = folder / f"{result.name}_{kind}.png"
        logger.info("drawing %s", path)
        out.append(draw[kind](path))
    return out


def _report(results: PaperResults, figures: Mapping[str, list[FilePath]], out: FilePath) -> str:
    scale = results.scale
    mode = "the paper's distances" if scale == 1.0 else f"distances × {scale:g}"
    if scale == QUICK_SCALE:
        mode += " (quick mode)"
    lines = [
        "# The paper's experiments (§5.2) on the dynamic plant",
        "",
        "Acosta Núñez et al. (2019), *Energy-Saver Mobile Manipulator Based on Numerical "
        "Methods*, §5.2, reproduced with mmqp's dynamic plant (rigid-body dynamics, servo "
        "velocity loops, skid-steer ground forces) and its energy meter, with the "
        "corrections listed in docs/model.md. Our numbers are what the model gives; they were not "
        "tuned to match the paper's.",
        "",
        f"Run with {mode}; {sum(len(r.runs) for r in results.experiments)} runs in "
        f"{results.wall_time:.0f} s wall time. Versions: "
        + ", ".join(f"{k} {v}" for k, v in results.versions.items())
        + ".",
        "",
        "Units (docs/model.md): energy in J, charge in A·s, current in A, power in W. The "
        "paper's Table 1 column 'Energy consumed [J]' is a charge in A·s; its energy is "
        f"that charge × 29 V. Values marked {DERIVED_MARK} are derived from the paper's "
        "printed numbers. Mean current = charge / time; current peaks are the largest and "
        "smallest tick-mean bus current (servos + electronics)." + currents_note(results),
        "",
    ]
    for result in results.experiments:
        lines += [f"## {result.title}", "", format_markdown_table(result), ""]
        lines += [f"- {note}" for note in result.notes]
        lines += ["", "Runs: " + ", ".join(f"`runs/{rid}/`" for rid in result.runs), ""]
        if result.name in figures:
            lines.append("Figures:")
            lines.append("")
            kinds = dict(FIGURE_KINDS[result.name])
            for path in figures[result.name]:
                rel = path.relative_to(out).as_posix()
                kind = path.stem[len(result.name) + 1 :]
                lines.append(f"- [{kinds[kind]}]({rel})")
                lines.append("")
                lines.append(f"  ![{kinds[kind]}]({rel})")
            lines.append("")
        lines += [f"### What drives the differences ({result.name})", "", explain(result), ""]
    lines += ["## Where the model agrees with the paper, and where not", ""]
    lines += verdicts(results)
    lines += ["", "Why:", "", PHYSICS, ""]
    standby = standby_power(results)
    if standby is not None:
        lines += [
            f"Our eight servos' standby alone draws {standby:.1f} W "
            f"({standby / 29:.2f} A at 29 V); the paper's minimum current peak with ROC, "
            f"0.521 A ({0.521 * 29:.1f} W), is "
            f"{'below' if standby > 0.521 * 29 else 'above'} it.",
            "",
        ]
    return "\n".join(lines)


def write_paper(
    results: PaperResults, out: str | os.PathLike[str], *, figures: bool = True
) -> list[FilePath]:
    """Write the tables, Runs, figures and report of the paper's experiments.

    Args:
        results: What :func:`mmqp.experiments.paper.run_paper` returned.
        out: Output folder (created if needed).
        figures: Also draw the PNG figures (needs matplotlib).

    Returns:
        Every file written (tables, figures, report; the Runs' folders' ``run.npz``).
    """
    out = FilePath(out)
    written: list[FilePath] = []
    drawn: dict[str, list[FilePath]] = {}
    for result in results.experiments:
        for rid, run in result.runs.items():
            written.append(save_run(run, out / "runs" / rid))
        _write_csv(out / f"{result.name}.csv", table_records(result))
        write_json(out / f"{result.name}.json", _json_document(result, results))
        written += [out / f"{result.name}.csv", out / f"{result.name}.json"]
        if figures:
            drawn[result.name] = _figures(result, out / "figures")
            written += drawn[result.name]
    with atomic_write(out / REPORT_NAME) as f:
        f.write(_report(results, drawn, out))
    written.append(out / REPORT_NAME)
    return written
