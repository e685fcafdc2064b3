"""Who saves energy in `mmqp compare`: baselines, fairness, breakdown, bounds, intervals.

One small real matrix (the dynamic plant, the energy meter, every law of the default
matrix, two variants, 1 m) is run once; each test checks one definition against the
numbers of its Runs.
"""

import csv
import json
from dataclasses import replace

import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from mmqp.cli import main
from mmqp.energy.scopes import BUS, SCOPES
from mmqp.energy.terms import ENERGY_TERMS
from mmqp.errors import ConfigError
from mmqp.experiments.compare import (
    CONSTANT_SPEED_LAWS,
    PAPER_LAW,
    REFERENCE_VARIANT,
    SPEED_LAWS,
    compare,
    compare_plan,
    load_bounds,
)
from mmqp.experiments.compare_run import annotate
from mmqp.experiments.compare_savings import (
    FAIR_MAX_RATIO,
    FAIR_RMS_RATIO,
    MECHANICAL,
    SAVING_GROUPS,
    TERM_GROUPS,
    group_energies,
    headline_cells,
    saving_breakdown,
)
from mmqp.results.io import load_run, save_run
from mmqp.results.report_html import PNG_SIGNATURE
from mmqp.speed.energy.ident import cache_key
from mmqp.speed.energy.model import SpeedPowerModel

PATH = "circle"
DISTANCE = 1.0
VARIANTS = ("pinv", "qp-energy")


#: The energy law's power model for these tests: the fit quoted in issue 12
#: (P = 44.9 + 122.4 v + 90.5 v² W), cached so that no identification runs here.
MODEL = SpeedPowerModel(p0=44.9, c1=122.4, c2=90.5, mass=60.0)


@pytest.fixture(scope="module")
def matrix(tmp_path_factory, robots, posture_cache):
    out = tmp_path_factory.mktemp("cmp")
    folder = posture_cache / "energy-law"
    folder.mkdir(exist_ok=True)
    record = {"model": MODEL.to_dict(), "rms_residual": 0.0, "max_residual": 0.0, "samples": 0}
    for cell in compare_plan(None, paths=(PATH,), variants=VARIANTS, distance=DISTANCE):
        key = cache_key(cell.scenario, robots["paper"])
        (folder / f"{key}.json").write_text(json.dumps(record))
    result = compare(
        None, out, paths=(PATH,), variants=VARIANTS, distance=DISTANCE, workers=1, plots=True
    )
    return result


@pytest.fixture(scope="module")
def bound_dir(matrix, tmp_path_factory):
    """A real short Run (the paper law's cell) relabelled as a bound."""
    folder = tmp_path_factory.mktemp("bounds")
    paper = next(r for r in matrix.rows if r.cell.id == f"{PATH}-{PAPER_LAW}-{REFERENCE_VARIANT}")
    run = load_run(paper.run_dir)
    save_run(replace(run, meta={**run.meta, "kind": "bound"}), folder / PATH)
    return folder


def by_id(result):
    return {r.cell.id: r for r in result.rows}


def test_the_matrix_has_every_law_and_variant(matrix):
    assert SPEED_LAWS == ("constant", "roc", "energy")
    assert len(matrix.rows) == len(SPEED_LAWS) * len(VARIANTS)
    assert all(r.status == "completed" for r in matrix.rows)


def test_savings_against_the_paper_law_and_the_best_constant_cell(matrix):
    rows = by_id(matrix)
    paper = rows[f"{PATH}-{PAPER_LAW}-{REFERENCE_VARIANT}"]
    constants = [
        r
        for r in matrix.rows
        if r.cell.variant == REFERENCE_VARIANT and r.cell.speed_law in CONSTANT_SPEED_LAWS
    ]
    best = min(constants, key=lambda r: r.scope_energy(BUS))
    assert matrix.baselines[PATH] == {"paper": paper.cell.id, "constant": best.cell.id}
    for row in matrix.rows:
        for scope in SCOPES:
            for base, saving in ((paper, row.vs_paper), (best, row.vs_constant)):
                if row is base:
                    assert saving[scope] is None  # no saving against itself
                    continue
                expected = 1.0 - row.scope_energy(scope) / base.scope_energy(scope)
                assert saving[scope] == pytest.approx(expected, rel=1e-12, abs=1e-15)


def test_fairness_flags_follow_the_rule(matrix):
    paper = by_id(matrix)[f"{PATH}-{PAPER_LAW}-{REFERENCE_VARIANT}"]
    for row in matrix.rows:
        rms = row.value("rms_error") / paper.value("rms_error")
        worst = row.value("max_error") / paper.value("max_error")
        assert any("RMS" in f for f in row.fairness) == (rms > FAIR_RMS_RATIO)
        assert any("max" in f for f in row.fairness) == (worst > FAIR_MAX_RATIO)
    assert paper.fairness == ()


def test_every_meter_term_has_a_group():
    assert set(TERM_GROUPS) | {MECHANICAL} == set(ENERGY_TERMS)
    assert set(TERM_GROUPS.values()) <= set(SAVING_GROUPS)


def test_the_breakdown_adds_up_to_the_saving(matrix):
    drives = frozenset(("left", "right"))
    checked = 0
    for row in matrix.rows:
        energy = row.summary["energy"]
        groups = group_energies(energy, drives)
        assert sum(groups.values()) == pytest.approx(energy["energy"], rel=1e-9)
        for basis, saving in (("paper", row.vs_paper), ("constant", row.vs_constant)):
            shares = row.breakdown.get(basis)
            if saving[BUS] is None:
                assert shares is None
                continue
            assert set(shares) == set(SAVING_GROUPS)
            assert sum(shares.values()) == pytest.approx(saving[BUS], rel=1e-9, abs=1e-12)
            checked += 1
    assert checked >= len(matrix.rows)


def test_the_outputs_name_the_scope_and_hold_the_new_columns(matrix):
    folder = matrix.folder
    text = (folder / "compare.txt").read_text()
    assert "headline scope bus" in text and "paper bus" in text and "const bus" in text
    assert "intervals: none computed" in text and "E/bound" not in text
    with open(folder / "compare.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert "saving_bus_vs_paper_law" in rows[0] and "saving_bus_vs_best_constant" in rows[0]
    assert "saving_vs_paper_law_ground" in rows[0]
    assert not any("over_bound" in key for key in rows[0])  # no --bounds, no column
    doc = json.loads((folder / "compare.json").read_text())
    assert doc["baselines"]["cells"][PATH]["paper"] == f"{PATH}-{PAPER_LAW}-{REFERENCE_VARIANT}"
    kinds = (
        "tradeoff",
        "energy",
        "breakdown_term",
        "breakdown_actuator",
        "speed",
        "platform",
        "power",
        "error",
    )
    for name in (f"{kind}-{PATH}.png" for kind in kinds):
        assert (folder / "plots" / name).read_bytes().startswith(PNG_SIGNATURE), name


def test_bound_ratio_from_a_relabelled_run(matrix, bound_dir):
    (bound,) = load_bounds(bound_dir)
    assert (bound.path, bound.v_max) == (PATH, matrix.rows[0].cell.scenario.v_max)
    rows, _, notes = annotate(list(matrix.rows), (bound,), frozenset(("left", "right")))
    for row in rows:
        for scope in SCOPES:
            per_metre = row.scope_energy(scope) / row.value("distance")
            expected = per_metre / (bound.scopes[scope] / bound.distance)
            assert row.bound_ratio[scope] == pytest.approx(expected, rel=1e-12)
    paper = next(r for r in rows if r.cell.id == f"{PATH}-{PAPER_LAW}-{REFERENCE_VARIANT}")
    assert paper.bound_ratio[BUS] == pytest.approx(1.0, rel=1e-12)  # the bound is that Run
    below = [r.cell.id for r in rows if r.bound_ratio[BUS] < 1.0]
    assert [n for n in notes if "less bus energy per metre than" in n] == [
        n for n in notes if any(cell in n for cell in below)
    ]
    assert len(notes) == len(below)  # one note per cell below the bound, nothing else


def test_bad_bounds_are_one_line_errors(matrix, tmp_path):
    run = load_run(matrix.rows[0].run_dir)
    save_run(run, tmp_path / "plain")  # a Run, but not a bound
    with pytest.raises(ConfigError, match=r"kind = 'dynamic' is not accepted; accepted: 'bound'"):
        load_bounds(tmp_path / "plain")
    with pytest.raises(ConfigError, match=r"--bounds = .* is not accepted; accepted: a bound Run"):
        load_bounds(tmp_path / "empty-or-missing")
    meta = {k: v for k, v in run.meta.items() if k != "path"}
    scenario = {k: v for k, v in run.scenario.items() if k != "path"}
    save_run(replace(run, meta={**meta, "kind": "bound"}, scenario=scenario), tmp_path / "np")
    with pytest.raises(ConfigError, match=r"no path in its meta, summary or scenario"):
        load_bounds(tmp_path / "np")
    argv = ["compare", "--paths", PATH, "--bounds", str(tmp_path / "plain"), "--out",
            str(tmp_path / "o"), "--no-progress"]  # fmt: skip
    assert main(argv) == 2


def test_headline_cells_hold_the_baselines_and_the_best_saver(matrix):
    cells = {c.id for c in headline_cells(matrix.rows)}
    for ids in matrix.baselines.values():
        assert set(ids.values()) <= cells
    savers = [r for r in matrix.rows if r.cell.id not in set(matrix.baselines[PATH].values())
              and r.vs_paper[BUS] is not None and abs(r.vs_paper[BUS]) > 1e-9]  # fmt: skip
    assert savers, "the fixture matrix has cells besides its baselines that save or spend"
    best = max(savers, key=lambda r: r.vs_paper[BUS])
    assert best.cell.id in cells


def test_with_bounds_the_table_and_csv_gain_the_ratio(matrix, bound_dir):
    from mmqp.experiments.compare_output import compare_csv, format_compare_table

    bounds = load_bounds(bound_dir)
    rows, _, _ = annotate(list(matrix.rows), bounds, frozenset(("left", "right")))
    result = replace(matrix, rows=tuple(rows), bounds=bounds)
    assert "E/bound" in format_compare_table(result)
    table = list(csv.DictReader(compare_csv(result).splitlines()))
    for line, row in zip(table, rows, strict=True):
        assert float(line["energy_bus_over_bound"]) == row.bound_ratio[BUS]


_TERM_ENERGY = st.floats(min_value=0.0, max_value=1e5, allow_nan=False)


@given(
    st.lists(st.tuples(*[_TERM_ENERGY] * len(ENERGY_TERMS)), min_size=2, max_size=2),
)
def test_breakdown_shares_add_up_for_any_terms(pair):
    """Property: for any term energies the group shares sum to the bus saving."""
    actuator_terms = [t for t in ENERGY_TERMS if t != "electronics"]

    def summary(values):
        terms = dict(zip(ENERGY_TERMS, values, strict=True))
        breakdown = {
            "left": {t: terms[t] / 2 for t in actuator_terms},
            "joint1": {t: terms[t] / 2 for t in actuator_terms},
        }
        return {"breakdown": breakdown, "by_term": {"electronics": terms["electronics"]}}

    mine, base = summary(pair[0]), summary(pair[1])
    total_base = sum(pair[1])
    assume(total_base > 1.0)
    shares = saving_breakdown(mine, base, frozenset(("left",)))
    saving = (total_base - sum(pair[0])) / total_base
    assert sum(shares.values()) == pytest.approx(saving, rel=1e-9, abs=1e-9)
