"""The verdict of `mmqp compare` and its narrow table, on a matrix of made-up rows.

No cell runs here: the rows carry chosen energies and errors, go through the same
savings and annotation as a real matrix (:func:`savings_of`, :func:`annotate`), and the
verdict must name the cells the definitions pick.
"""

import html as html_lib
import json
import os
import re
from dataclasses import replace
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from mmqp.experiments.compare import compare_plan
from mmqp.experiments.compare_figures import pareto_front, plot_tradeoff
from mmqp.experiments.compare_output import compare_document, format_compare_table, write_compare
from mmqp.experiments.compare_run import CompareResult, CompareRow, annotate, savings_of
from mmqp.experiments.compare_savings import FAIR_RMS_RATIO, best_savers, fair_ratio_text
from mmqp.experiments.compare_verdict import MARKS, VERDICT_WIDTH, format_verdict, lost_cells

DISTANCE = 4.0

#: (variant, law) → (bus energy [J], RMS error [m], max error [m]) of the made-up cells.
CELLS = {
    ("pinv", "roc"): (100.0, 1.0e-3, 2.0e-3),  # the paper's law
    ("qp", "roc"): (100.0, 1.0e-3, 2.0e-3),  # its exact mirror: not a saver
    ("qp-energy", "roc"): (95.0, 1.05e-3, 2.2e-3),  # fair, saves 5 %
    ("mpc", "roc"): (90.0, 1.104e-3, 2.0e-3),  # saves 10 %, RMS 1.104× paper: unfair
    ("pinv", "constant"): (110.0, 0.9e-3, 1.5e-3),  # the best constant-speed pinv cell
    ("qp-power", "roc"): (97.0, 0.8e-3, 1.0e-3),  # fair, saves 3 %: not the best fair
}


def _row(cell, energy, rms, peak, *, status="completed", run_status="completed", error=None):
    metrics = {
        "status_run": run_status,
        "energy": energy,
        "energy_per_metre": energy / DISTANCE,
        "rms_error": rms,
        "max_error": peak,
        "duration": 20.0,
        "distance": DISTANCE if run_status == "completed" else 2.5,
        "saturated_ticks": 0,
    }
    summary = {
        "energy": {
            "scopes": {"bus": energy, "servos": energy * 0.8},
            "breakdown": {"joint1": {"copper": energy * 0.8}},
            "by_term": {"electronics": energy * 0.2},
        }
    }
    return CompareRow(
        cell=cell,
        status=status,
        error=error,
        summary=summary if status == "completed" else None,
        metrics=metrics if status == "completed" else {},
        saving=None,
        run_dir=None,
        wall_time=1.0,
    )


def _matrix(paths=("ellipse",), extra=()):
    """A result with CELLS on every path, plus ``extra`` (variant, law, row keywords)."""
    variants = sorted({v for v, _ in CELLS} | {v for v, _, _ in extra})
    laws = sorted({law for _, law in CELLS} | {law for _, law, _ in extra})
    plan = compare_plan(None, paths=paths, speed_laws=laws, variants=variants, distance=DISTANCE)
    rows = []
    options = {(v, law): kw for v, law, kw in extra}
    for cell in plan:
        key = (cell.variant, cell.speed_law)
        if key in options:
            rows.append(_row(cell, 105.0, 1e-3, 2e-3, **options[key]))
        elif key in CELLS:
            rows.append(_row(cell, *CELLS[key]))
    rows, baselines, notes = annotate(savings_of(rows))
    settings = {"variants": variants, "speed_laws": laws, "paths": list(paths)}
    return CompareResult(
        rows=tuple(rows), folder=Path("out"), settings=settings, versions={"mmqp": "x"}, machine={},
        workers="1 local process", wall_time=1.0, notes=tuple(notes), baselines=baselines,
    )  # fmt: skip


def _cell_id(result, variant, law):
    return next(
        r.cell.id for r in result.rows if (r.cell.variant, r.cell.speed_law) == (variant, law)
    )


def test_the_verdict_names_the_best_fair_saver_and_the_best_of_all():
    result = _matrix()
    savers = best_savers(result.rows)["ellipse"]
    assert savers.fair.cell.id == _cell_id(result, "qp-energy", "roc")
    assert savers.any.cell.id == _cell_id(result, "mpc", "roc")
    text = format_verdict(result)
    assert "paper law pinv + roc 100.0 J (25.00 J/m), RMS 1.000 mm, max 2.000 mm" in text
    assert "best fair saver: qp-energy + roc saves 5.00 %, RMS 1.05×, max 1.10×" in text
    assert "best of all:     mpc + roc saves 10.00 %, RMS 1.104×, max 1.00× (unfair)" in text
    assert "agrees with pinv to 0.0e+00 in energy (1 law, no bound active)" in text
    assert "lost the path: none" in text


def test_the_fairness_flag_never_rounds_onto_its_threshold():
    result = _matrix()
    mpc = next(r for r in result.rows if r.cell.id == _cell_id(result, "mpc", "roc"))
    assert mpc.fairness == ("RMS 1.104× paper",)
    narrow = format_compare_table(result, layout="narrow")
    assert "RMS 1.104×" in narrow and "RMS 1.10× " not in narrow
    assert fair_ratio_text(1.104, FAIR_RMS_RATIO) == "1.104"
    assert fair_ratio_text(1.1, FAIR_RMS_RATIO) == "1.10"
    assert fair_ratio_text(1.0999, FAIR_RMS_RATIO) == "1.10"  # fair: "1.10" is on its side


@given(st.floats(min_value=0.5, max_value=3.0), st.floats(min_value=1.0, max_value=2.5))
def test_a_ratio_prints_on_its_own_side_of_the_limit(ratio, limit):
    text = fair_ratio_text(ratio, limit)
    if abs(ratio - limit) > 1e-6:
        assert (float(text) > limit) == (ratio > limit), (ratio, limit, text)


def test_a_lost_cell_is_named_with_its_reason():
    extra = (
        ("qp-platform", "roc", {"status": "failed", "error": "NoSolutionFound: daqp exitflag -1"}),
        ("qp-platform", "constant", {"run_status": "stalled"}),
    )
    result = _matrix(extra=extra)
    lost = {r.cell.id: why for r, why in lost_cells(result)}
    failed, stalled = (
        _cell_id(result, "qp-platform", "roc"),
        _cell_id(result, "qp-platform", "constant"),
    )
    assert lost == {
        failed: "failed: NoSolutionFound: daqp exitflag -1",
        stalled: f"stalled at 2.50 of {DISTANCE:g} m",
    }
    text = format_verdict(result)
    assert f"lost the path (2): {stalled} stalled at 2.50 of 4 m\n  {failed} failed: No" in text
    doc = compare_document(result)["verdict"]
    assert {c["id"]: c["reason"] for c in doc["lost"]} == lost


def test_the_interval_goes_beside_the_saving_it_bounds():
    result = _matrix()
    fair = _cell_id(result, "qp-energy", "roc")
    text = format_verdict(result, {fair: (0.01, 0.09)})
    assert "saves 5.00 % [+1.00, +9.00], RMS 1.05×" in text
    assert "[a, b]: the saving's 5-95 % interval" in text
    doc = compare_document(result, {fair: (0.01, 0.09)})["verdict"]
    assert doc["paths"]["ellipse"]["best_fair_saver"]["saving_interval_5_95"] == [0.01, 0.09]
    assert doc["paths"]["ellipse"]["best_saver"]["saving_interval_5_95"] is None
    assert doc["paths"]["ellipse"]["best_saver"]["saving_vs_paper_law"] == pytest.approx(0.1)


def test_four_paths_fit_twenty_lines_of_a_hundred_columns():
    result = _matrix(paths=("ellipse", "flower", "chair", "sine"))
    lines = format_verdict(result).splitlines()
    assert len(lines) <= 20
    assert max(len(line) for line in lines) <= VERDICT_WIDTH
    # the longest names, an interval on each saver and a bound active: nothing is clipped
    extra = (("qp-platform", "constant", {}),)
    result = _matrix(paths=("ellipse", "flower", "chair", "sine"), extra=extra)
    bands = {r.cell.id: (-0.1234, 0.5678) for r in result.rows}
    rows = [replace(r, metrics={**r.metrics, "saturated_ticks": 312}) for r in result.rows]
    result = replace(result, rows=tuple(rows))
    lines = format_verdict(result, bands).splitlines()
    assert len(lines) <= 20 and "…" not in "".join(lines)
    assert max(len(line) for line in lines) <= VERDICT_WIDTH


def test_the_narrow_table_fits_and_marks_the_reference_and_the_savers():
    result = _matrix(paths=("ellipse", "flower"))
    text = format_compare_table(result, layout="narrow")
    lines = text.splitlines()
    rules = [k for k, line in enumerate(lines) if set(line) == {"-"}]
    table = "\n".join(lines[rules[0] - 1 : rules[-1] + 3])  # title to the legend
    assert max(len(line) for line in table.splitlines()) <= 120
    marked = {
        line.split()[1] + "-" + line.split()[2] + "-" + line.split()[3]: line[0]
        for line in table.splitlines()
        if line[:1] in MARKS.values()
    }
    for path in ("ellipse", "flower"):
        assert marked[f"{path}-roc-pinv"] == MARKS["paper"]
        assert marked[f"{path}-roc-qp-energy"] == MARKS["fair"]
        assert marked[f"{path}-roc-mpc"] == MARKS["any"]
    wide = format_compare_table(result)
    assert "lim worst" in wide and "lim worst" not in text


def test_the_pareto_front_keeps_the_cells_nothing_beats():
    points = [(1.0, 0.0), (0.8, -0.2), (1.2, 0.8), (1.3, 0.5), (1.35, 12.8), (1.8, 13.1)]
    assert pareto_front(points) == [1, 0, 2, 4, 5]  # (1.3, 0.5): (1.2, 0.8) beats it
    assert pareto_front([(1.0, 1.0), (1.0, 1.0)]) == [0]


def _report(tmp_path):
    result = _matrix(paths=("ellipse", "flower", "chair", "sine"))
    result = replace(result, folder=tmp_path)
    figures = [
        (
            f"tradeoff-{p}.png",
            f"{p}: trade-off",
            plot_tradeoff(p, [r for r in result.rows if r.cell.path == p]),
        )
        for p in ("ellipse", "sine")
    ]
    write_compare(result, figures=figures)
    return result


def test_the_report_leads_with_the_verdict_and_the_trade_off(tmp_path):
    _report(tmp_path)
    html = (tmp_path / "report.html").read_text()
    headings = re.findall(r"<h2>(.*?)</h2>", html)
    assert headings[:3] == ["Verdict", "Energy against tracking error", "The matrix"]
    assert headings[-1] == "Provenance"
    assert html.count('class="mark-best"') == 4 and html.count('class="mark-ref"') == 4
    assert '<th colspan="4">saving vs the paper law</th>' in html


#: Reports the laid-out widths into the DOM (added to a copy: the report has no script).
_PROBE = (
    "<script>var t = document.querySelector('.wide table'), b = document.querySelector('.wide');"
    "document.body.setAttribute('data-widths', JSON.stringify({table: t.scrollWidth, "
    "box: b.clientWidth, page: document.documentElement.scrollWidth, "
    "verdict: document.querySelector('pre.lead').textContent.split('\\n')[0]}));</script>"
)


def test_the_report_fits_1280_pixels_in_chromium(tmp_path):
    from helpers.browser import BrowserError, capture, find_chromium

    if find_chromium() is None:
        if os.environ.get("CI"):
            pytest.fail("Chromium is missing")
        pytest.skip("no Chromium")
    _report(tmp_path)
    probe = tmp_path / "probe.html"
    probe.write_text((tmp_path / "report.html").read_text().replace("</body>", _PROBE + "</body>"))
    try:
        dom = capture(probe, tmp_path / "report.png")
    except BrowserError as exc:
        pytest.skip(f"Chromium did not render: {exc}")
    widths = json.loads(html_lib.unescape(re.search(r'data-widths="([^"]*)"', dom).group(1)))
    assert widths["page"] <= 1280, widths  # the page never scrolls sideways
    assert widths["table"] <= widths["box"], widths  # the whole table in view, no cut-off
    assert widths["verdict"].startswith("verdict: bus energy against the paper's law")
