"""The paper's experiments (mmqp.experiments, `mmqp paper`): quick runs, files, tables."""

import contextlib
import csv
import importlib
import io
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mmqp.cli import main
from mmqp.errors import ConfigError
from mmqp.experiments import (
    PAPER_EXPERIMENT2,
    PAPER_TABLE1,
    PAPER_TABLE2,
    QUICK_SCALE,
    paper_plan,
    run_paper,
)
from mmqp.experiments.paper import (
    PAPER_BUDGET,
    PAPER_TABLE1_SAVING,
    QUANTITIES,
    saving,
    table2_saving,
)
from mmqp.experiments.report import format_table
from mmqp.results.io import load_run

PAPER_TEXT = (
    Path(__file__).resolve().parents[1].parent
    / "shared"
    / "paper"
    / "energy-saver-mobile-manipulator.txt"
)

TABLES = ("table1", "experiment2", "table2")


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """Run `mmqp paper --quick` once; return (output folder, exit code, stdout)."""
    out = tmp_path_factory.mktemp("paper") / "out"
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        code = main(["paper", "--quick", "--out", str(out), "--no-progress"])
    return out, code, buffer.getvalue()


def _json(out, name):
    return json.loads((out / f"{name}.json").read_text())


def _csv(out, name):
    with open(out / f"{name}.csv", newline="") as f:
        return list(csv.DictReader(f))


# --------------------------------------------------------------------------- the quick command


@pytest.mark.slow
def test_quick_command_writes_every_file(quick):
    out, code, _ = quick
    assert code == 0
    for name in TABLES:
        assert (out / f"{name}.csv").is_file()
        assert (out / f"{name}.json").is_file()
    report = (out / "report.md").read_text()
    for name in TABLES:
        doc = _json(out, name)
        for row in doc["rows"]:
            folder = out / "runs" / row["run"]
            for file in ("run.npz", "summary.json", "run.csv"):
                assert (folder / file).is_file(), folder / file
            assert f"runs/{row['run']}/" in report
    figures = sorted((out / "figures").glob("*.png"))
    assert len(figures) >= 12
    for png in figures:
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"(figures/{png.name})" in report
    # every figure the report links exists
    for link in re.findall(r"\((figures/[^)]+\.png)\)", report):
        assert (out / link).is_file(), link


@pytest.mark.slow
def test_quick_command_prints_the_tables_beside_the_paper(quick):
    out, _, stdout = quick
    for title in ("Table 1", "Experiment 2", "Table 2"):
        assert title in stdout
    for printed in ("493.273", "450.021", "8.76", "302464.0", "4245.4", "3976.1", "-6.34"):
        assert printed in stdout
    assert str(out) in stdout
    assert "mmqp" in stdout and "paper" in stdout


@pytest.mark.slow
def test_csv_and_json_parse_and_agree(quick):
    out, _, _ = quick
    for name in TABLES:
        doc = _json(out, name)
        assert doc["scale"] == QUICK_SCALE
        assert {"mmqp", "pin", "numpy", "python"} <= set(doc["versions"])
        records = _csv(out, name)
        ours = [r for r in records if r["source"] == "mmqp"]
        paper = [r for r in records if r["source"] == "paper"]
        assert len(ours) == len(doc["rows"]) == len(paper) == len(doc["paper"])
        keys = [q["key"] for q in doc["quantities"]]
        for rec, row in zip(ours, doc["rows"], strict=True):
            assert rec["key"] == row["key"]
            assert json.loads(rec["scenario"]) == row["scenario"]
            assert row["scenario"]["plant"] == "dynamic"
            for key in keys:
                if row.get(key) is None:
                    assert rec[key] == ""
                else:
                    assert float(rec[key]) == pytest.approx(row[key], rel=1e-12)


@pytest.mark.slow
def test_table_values_are_those_of_the_saved_runs(quick):
    out, _, _ = quick
    for name in TABLES:
        for row in _json(out, name)["rows"]:
            run = load_run(out / "runs" / row["run"])
            s, e = run.summary, run.summary.energy
            assert run.scenario == row["scenario"]
            assert row["energy_J"] == pytest.approx(e["energy"], rel=1e-12)
            assert row["time_s"] == pytest.approx(s.duration, rel=1e-12)
            assert row["distance_m"] == pytest.approx(s.distance, rel=1e-12)
            assert row["mean_power_W"] == pytest.approx(e["energy"] / s.duration, rel=1e-9)
            # the meter's definitions: Q = E / V_bus, mean current = Q / T
            assert row["charge_As"] * row["voltage_V"] == pytest.approx(row["energy_J"], rel=1e-12)
            assert row["voltage_V"] == pytest.approx(29.0)
            assert row["mean_current_A"] == pytest.approx(row["charge_As"] / s.duration, rel=1e-9)
            # the per-tick energy log ends at the total
            assert float(run["energy"][-1]) == pytest.approx(e["energy"], rel=1e-9)
            servo = e["energy"] - e["by_term"]["electronics"]
            assert row["servo_energy_J"] == pytest.approx(servo, rel=1e-12)
            assert row["rms_error_mm"] == pytest.approx(s.rms_error * 1e3, rel=1e-12)
            if name == "table1":
                current = np.asarray(run["bus_power"]) / e["bus_voltage"]
                assert row["max_current_A"] == pytest.approx(current.max(), rel=1e-12)
                assert row["min_current_A"] == pytest.approx(current.min(), rel=1e-12)
                # the tick-mean current averages to the mean current
                assert current.mean() == pytest.approx(row["mean_current_A"], rel=1e-9)
            if name == "experiment2":
                assert row["energy_per_metre_J_per_m"] == pytest.approx(
                    e["energy"] / s.distance, rel=1e-9
                )
                assert row["budget_distance_m"] == pytest.approx(
                    PAPER_BUDGET * s.distance / e["energy"], rel=1e-9
                )


@pytest.mark.slow
def test_savings_are_computed_as_defined(quick):
    out, _, _ = quick
    without, with_roc = _json(out, "table1")["rows"]
    expected = 100 * (without["energy_J"] - with_roc["energy_J"]) / without["energy_J"]
    assert with_roc["saving_percent"] == pytest.approx(expected, rel=1e-12)
    assert without["saving_percent"] is None
    without, with_roc = _json(out, "experiment2")["rows"]
    expected = 100 * (without["energy_J"] - with_roc["energy_J"]) / without["energy_J"]
    assert with_roc["saving_percent"] == pytest.approx(expected, rel=1e-12)
    rows = {r["key"]: r for r in _json(out, "table2")["rows"]}
    e_ref = rows["iv"]["energy_J"]
    for key, row in rows.items():
        expected = 100 * (e_ref - row["energy_J"]) / row["energy_J"]
        assert row["energy_saved_percent"] == pytest.approx(expected, rel=1e-12, abs=1e-12), key
    assert rows["iv"]["energy_saved_percent"] == 0.0


@pytest.mark.slow
def test_roc_runs_take_longer_on_the_same_distance(quick):
    out, _, _ = quick
    without, with_roc = _json(out, "table1")["rows"]
    assert with_roc["time_s"] > without["time_s"]
    assert with_roc["distance_m"] == pytest.approx(without["distance_m"], abs=0.05)
    # Table 2's v_max values come from the paper's implied durations (row iv, ROC, ran
    # faster than row iii there): each row's mean speed is the paper's
    from mmqp.experiments.paper_data import PAPER_TABLE2

    rows = {r["key"]: r for r in _json(out, "table2")["rows"]}
    for paper_row in PAPER_TABLE2:
        row = rows[paper_row["key"]]
        paper_speed = paper_row["distance_m"] / paper_row["time_s"]
        assert row["distance_m"] / row["time_s"] == pytest.approx(paper_speed, rel=0.1)


@pytest.mark.slow
def test_the_configurations_are_the_papers(quick):
    out, _, _ = quick
    t1 = {r["key"]: r["scenario"] for r in _json(out, "table1")["rows"]}
    assert t1["without_roc"]["speed_law"] == "constant"
    assert t1["with_roc"]["speed_law"] == "roc"
    assert {s["secondary"] for s in t1.values()} == {"paper"}
    assert {s["path"] for s in t1.values()} == {"ellipse"}
    e2 = {r["key"]: r["scenario"] for r in _json(out, "experiment2")["rows"]}
    assert (e2["without_roc"]["v_max"], e2["with_roc"]["v_max"]) == (0.25, 0.45)
    t2 = {r["key"]: r["scenario"] for r in _json(out, "table2")["rows"]}
    assert [(t2[k]["speed_law"], t2[k]["secondary"]) for k in ("i", "ii", "iii", "iv")] == [
        ("constant", "none"),
        ("roc", "none"),
        ("constant", "paper"),
        ("roc", "paper"),
    ]
    assert {s["path"] for s in t2.values()} == {"sine"}


@pytest.mark.slow
def test_report_explains_the_terms(quick):
    out, _, _ = quick
    report = (out / "report.md").read_text()
    for word in (
        "standby",
        "electronics",
        "copper",
        "viscous_friction",
        "platform (",
        "docs/model.md",
    ):
        assert word in report
    assert "Where the model agrees with the paper" in report


# --------------------------------------------------------------------------- the library


def test_plan_scales_distances_and_rejects_bad_input():
    full = paper_plan()
    quick = paper_plan(scale=QUICK_SCALE)
    assert [p.run_id for p in full] == [p.run_id for p in quick]
    assert len(full) == 8
    for a, b in zip(full, quick, strict=True):
        assert b.scenario.distance == pytest.approx(a.scenario.distance * QUICK_SCALE)
    assert {p.scenario.distance for p in full if p.table == "table1"} == {100.0}
    assert {p.scenario.distance for p in full if p.table == "experiment2"} == {70.0}
    assert paper_plan((3, 1))[0].run_id == "table1/without_roc"
    with pytest.raises(
        ConfigError, match=r"experiment = 4 is not accepted; accepted: one or more of 1, 2, 3"
    ):
        paper_plan((4,))
    with pytest.raises(
        ConfigError, match=r"experiments = \(\) is not accepted; accepted: one or more of 1"
    ):
        paper_plan(())
    with pytest.raises(
        ConfigError, match=r"scale = 0 is not accepted; accepted: a number in \(0, 1\]"
    ):
        paper_plan(scale=0)
    with pytest.raises(ConfigError, match=r"scale = 2 is not accepted; accepted: a number in"):
        paper_plan(scale=2)


@pytest.mark.slow
def test_library_reports_progress_and_prints_nothing(capsys):
    events = []
    results = run_paper((3,), scale=0.02, progress=events.append)
    assert capsys.readouterr().out == ""
    assert results.scale == 0.02
    (result,) = results.experiments
    assert [r["key"] for r in result.rows] == ["i", "ii", "iii", "iv"]
    assert {e.index for e in events} == {0, 1, 2, 3}
    assert all(e.runs == 4 for e in events)
    for index in range(4):
        seen = [e.distance for e in events if e.index == index]
        assert seen[0] == 0.0
        assert seen == sorted(seen)
        assert seen[-1] == pytest.approx(events[-1].target, abs=0.05)
    # the terminal table: every body line has the same width (aligned columns)
    text = format_table(result)
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("quantity"))
    body = lines[start : start + 2 + len(QUANTITIES["table2"])]
    del body[1]  # the rule
    assert len({len(line) for line in body}) == 1
    assert max(len(line) for line in lines) <= 120


def test_saving_definitions():
    assert saving(493.273, 450.021) == pytest.approx(100 * 43.252 / 493.273, rel=1e-12)
    assert math.floor(saving(493.273, 450.021) * 100) / 100 == PAPER_TABLE1_SAVING
    assert table2_saving(3976.05, 4245.36) == pytest.approx(-6.34, abs=0.005)
    assert table2_saving(1.0, 1.0) == 0.0
    with pytest.raises(
        ConfigError, match=r"e_without = 0.0 is not accepted; accepted: a number > 0"
    ):
        saving(0.0, 1.0)
    with pytest.raises(ConfigError, match=r"e_i = 0.0 is not accepted; accepted: a number > 0"):
        table2_saving(1.0, 0.0)


def test_papers_numbers_are_self_consistent_as_errata_says():
    for row in PAPER_TABLE1:
        # Table 1's "Energy consumed [J]" is charge: I·T ≈ Q (within 1.5 %: the printed
        # times are rounded to seconds)
        assert row["mean_current_A"] * row["time_s"] == pytest.approx(row["charge_As"], rel=0.015)
        assert row["energy_J"] == pytest.approx(row["charge_As"] * 29.0)
        # mean power × time ≈ charge × 29 V, likewise
        assert row["mean_power_W"] * row["time_s"] == pytest.approx(row["energy_J"], rel=0.015)
    # Table 2's "Energy saved" is (E_ref − E_i)/E_i with E_ref the fourth (to ±0.01 %)
    e_ref = PAPER_TABLE2[3]["energy_J"]
    for row in PAPER_TABLE2:
        assert table2_saving(e_ref, row["energy_J"]) == pytest.approx(
            row["energy_saved_percent"], abs=0.01
        )
        assert row["mean_current_A"] * row["voltage_V"] == pytest.approx(
            row["mean_power_W"], rel=0.01
        )
    # experiment 2: the first total matches its per-metre figure, the second does not
    e0, e1 = PAPER_EXPERIMENT2
    assert e0["energy_J"] / 70 == pytest.approx(e0["energy_per_metre_J_per_m"], rel=1e-3)
    assert e1["energy_J"] / 70 != pytest.approx(e1["energy_per_metre_J_per_m"], rel=0.1)
    assert 500e3 / e0["energy_per_metre_J_per_m"] == pytest.approx(e0["budget_distance_m"], abs=1)


# --------------------------------------------------------------------------- the paper's text


@pytest.fixture(scope="module")
def paper_text():
    if not PAPER_TEXT.is_file():
        pytest.skip(f"the paper's text is not at {PAPER_TEXT}")
    return PAPER_TEXT.read_text(encoding="utf-8")


def _table_lines(text, start, end):
    block = text[text.index(start) : text.index(end, text.index(start))]
    out = {}
    for line in block.splitlines():
        cells = [c.strip() for c in line.split("\t") if c.strip()]
        if len(cells) >= 3:
            out[cells[0]] = cells[1:]
    return out


def _number(cell):
    return float(cell.rstrip("%").replace(",", ""))


def test_table1_constants_are_the_printed_ones(paper_text):
    lines = _table_lines(paper_text, "Parameter\tWithout ROC", "Table 1.")
    labels = {
        "Distance [m]": "distance_m",
        "Vmax [m/s]": "v_max_m_per_s",
        "Total time elapsed [s]": "time_s",
        "Current average [A]": "mean_current_A",
        "Voltage [V]": "voltage_V",
        "Energy consumed [J]": "charge_As",
        "Maximun peak [A]": "max_current_A",
        "Minimun peak [A]": "min_current_A",
        "Power average [W]": "mean_power_W",
    }
    assert set(labels) <= set(lines)
    for label, key in labels.items():
        printed = [_number(c) for c in lines[label][:2]]
        assert printed == [row[key] for row in PAPER_TABLE1], label
    assert f"{PAPER_TABLE1_SAVING}% energy saving" in paper_text


def test_table2_constants_are_the_printed_ones(paper_text):
    lines = _table_lines(paper_text, "Configuration\tFirst", "Table 2.")
    labels = {
        "Distance [m]": "distance_m",
        "Current Average [A]": "mean_current_A",
        "Power average [W]": "mean_power_W",
        "Energy [J]": "energy_J",
        "Voltage [V]": "voltage_V",
        "Accumulated Error": "accumulated_error",
        "Energy saved [%]": "energy_saved_percent",
    }
    assert set(labels) <= set(lines)
    for label, key in labels.items():
        printed = [_number(c) for c in lines[label][:4]]
        assert printed == [row[key] for row in PAPER_TABLE2], label


def test_experiment2_constants_are_the_printed_ones(paper_text):
    text = " ".join(paper_text.split())
    for row in PAPER_EXPERIMENT2:
        assert f"{int(row['energy_J']):,} Joules" in text
        assert (
            f"{int(row['energy_per_metre_J_per_m'])} J/m ({row['metres_per_joule_m_per_J']} m/J)"
            in text
        )
        assert f"was {int(row['budget_distance_m'])} m" in text
        assert f"{row['v_max_m_per_s']} m/s" in text
    assert f"consumption of {int(PAPER_BUDGET)} Joules" in text
    assert "total distance of 70 m" in text


# --------------------------------------------------------------------------- the command's errors


def test_bad_flags_give_clear_errors(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["paper", "--experiments", "4"])
    assert e.value.code == 2
    assert (
        "experiment = '4' is not accepted; accepted: one or more of 1, 2, 3"
        in capsys.readouterr().err
    )
    with pytest.raises(SystemExit):
        main(["paper", "--experiments", "one"])
    assert "experiment = 'one' is not accepted" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["paper", "--quick", "--bogus"])
    assert "unrecognized arguments: --bogus" in capsys.readouterr().err
    file = tmp_path / "a_file"
    file.write_text("x")
    assert main(["paper", "--quick", "--out", str(file), "--no-progress"]) == 2
    assert (
        f"--out = {str(file)!r} is not accepted; accepted: a folder, not a file"
        in capsys.readouterr().err
    )


def test_help_reads_well(capsys):
    with pytest.raises(SystemExit) as e:
        main(["paper", "--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    for flag in ("--out", "--quick", "--experiments", "--no-figures", "Table 1", "Table 2"):
        assert flag in out
    with pytest.raises(SystemExit):
        main(["--help"])
    assert "paper" in capsys.readouterr().out


# --------------------------------------------------------------------------- the API


EXPERIMENT_MODULES = [
    "mmqp.experiments", "mmqp.experiments.paper", "mmqp.experiments.report",
    "mmqp.experiments.paper_data", "mmqp.experiments.paper_rows",
    "mmqp.experiments.paper_explain", "mmqp.experiments.runner", "mmqp.experiments.keys",
    "mmqp.experiments.tabular", "mmqp.experiments.compare", "mmqp.experiments.compare_plan",
    "mmqp.experiments.compare_run", "mmqp.experiments.compare_figures",
    "mmqp.experiments.compare_output", "mmqp.experiments.sweep", "mmqp.experiments.sweep_spec",
    "mmqp.experiments.sweep_table", "mmqp.experiments.sweep_report", "mmqp.results.plots",
    "mmqp.files.provenance", "mmqp.results.report_html",
]  # fmt: skip


@pytest.mark.parametrize("name", EXPERIMENT_MODULES)
def test_public_names_resolve_and_all_is_sorted(name):
    module = importlib.import_module(name)

    def isort_key(attr):
        return (0 if attr.isupper() else 1 if attr[0].isupper() else 2), attr

    assert module.__all__ == sorted(module.__all__, key=isort_key)
    for attr in module.__all__:
        assert hasattr(module, attr), f"{name}.{attr}"


def test_importing_the_experiments_pulls_in_no_matplotlib():
    code = (
        "import sys, mmqp.experiments, mmqp.experiments.compare, mmqp.experiments.sweep;"
        "print('matplotlib' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
