"""`mmqp compare`: the outputs exist, parse and agree with the Runs they came from."""

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from mmqp.cli import main
from mmqp.errors import ConfigError
from mmqp.experiments.compare import (
    DEFAULT_DISTANCE,
    PAPER_LAW,
    PATHS,
    QUICK_PATHS,
    SPEED_LAWS,
    VARIANT_NAMES,
    compare_plan,
    run_compare,
)
from mmqp.experiments.sweep import cell_key
from mmqp.results.io import load_run
from mmqp.results.report_html import PNG_SIGNATURE
from mmqp.scenario import Scenario

PATH_PLOTS = (
    "tradeoff", "energy", "breakdown_actuator", "breakdown_term", "speed", "platform", "power",
    "error",
)  # fmt: skip


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.slow
def test_quick_compare_writes_every_output_and_they_agree_with_the_runs(tmp_path, capsys):
    out = tmp_path / "cmp"
    code = main(["compare", "--quick", "--out", str(out), "--workers", "2", "--no-progress"])
    assert code == 0
    printed = capsys.readouterr().out
    assert "saving" in printed and "wall time" in printed
    cells = len(QUICK_PATHS) * len(SPEED_LAWS) * len(VARIANT_NAMES)
    # the verdict first, in 100 columns; then the default table, in 120
    lines = printed.splitlines()
    assert lines[0].startswith("verdict:")
    assert max(len(line) for line in lines[:25]) <= 100, "\n".join(lines[:25])
    rules = [k for k, line in enumerate(lines) if line and set(line) == {"-"}]
    table = lines[rules[0] - 1 : rules[-1] + 3]  # its title to its legend
    assert max(len(line) for line in table) <= 120, "\n".join(table)
    for path in QUICK_PATHS:
        assert any(line.startswith(f"{path}: paper law pinv + roc") for line in lines[:20])

    rows = read_csv(out / "compare.csv")
    report = json.loads((out / "compare.json").read_text())
    text = (out / "compare.txt").read_text()
    verdict = lines[: lines.index("")]
    assert text.splitlines()[: len(verdict)] == verdict  # the same verdict at the top of the file
    assert "lim worst" in text and "lim worst" not in printed  # the file keeps every column
    assert report["verdict"]["text"][0] == lines[0]
    assert set(report["verdict"]["paths"]) == set(QUICK_PATHS)
    assert "<h2>Verdict</h2>" in (out / "report.html").read_text()
    assert len(rows) == len(report["cells"]) == cells
    assert report["format"] == "mmqp-compare" and report["wall_time_s"] > 0
    for package in ("mmqp", "pin", "numpy", "qpsolvers", "python"):
        assert report["versions"][package]
    assert set(report["machine"]) == {"cpu_count", "processor", "platform"}
    assert report["workers"] == "2 local processes"
    plots = [f"{kind}-{p}.png" for p in QUICK_PATHS for kind in PATH_PLOTS]
    for name in plots:
        assert (out / "plots" / name).read_bytes().startswith(PNG_SIGNATURE), name
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") == len(plots)
    for external in ("<script", "<link", 'src="http', "url("):
        assert external not in html  # opens offline

    by_id = {c["id"]: c for c in report["cells"]}
    energy = {}
    for row in rows:
        assert row["status"] == "completed", row
        run = load_run(out / row["run"])
        cell = by_id[row["id"]]
        # the CSV's energy is the Run's integral of its bus power
        integral = float(np.sum(run["bus_power"]) * run.scenario["T0"])
        assert float(row["energy_J"]) == pytest.approx(integral, rel=1e-9)
        assert float(row["energy_J"]) == pytest.approx(run["energy"][-1], rel=1e-12)
        summary = run.summary
        assert float(row["energy_J"]) == summary.energy["energy"]
        assert float(row["charge_A_s"]) == summary.energy["charge"]
        assert float(row["rms_error_m"]) == summary.rms_error
        assert float(row["max_error_m"]) == summary.max_error
        assert float(row["platform_distance_m"]) == summary.platform_distance
        assert float(row["arm_joint_travel_rad"]) == summary.arm_joint_travel
        assert int(row["limit_violations"]) == summary.limit_violations
        assert float(row["solve_time_p99_s"]) == summary.solve_time_p99
        assert float(row["distance_m"]) == pytest.approx(4.0, abs=0.05)
        # JSON: the same cell, with its scenario (= the Run's) and its key
        assert cell["scenario"] == run.scenario
        assert cell["key"] == row["key"] == cell_key(run.scenario)
        assert cell["metrics"]["energy"] == summary.energy["energy"]
        assert (row["path"], row["speed_law"]) == (cell["path"], cell["speed_law"])
        assert f"{float(row['energy_J']):.1f}" in text
        energy[(row["path"], row["speed_law"], row["variant"])] = float(row["energy_J"])

    # savings against the paper's law on the same path and speed law
    for row in rows:
        ref = energy[(row["path"], row["speed_law"], "pinv")]
        expected = (ref - float(row["energy_J"])) / ref
        assert float(row["saving_vs_pinv"]) == pytest.approx(expected, rel=1e-12, abs=1e-15)

    # the QP mirror is the paper's law where no bound is active: the same energy
    agree = 0
    for row in rows:
        if row["variant"] != "qp":
            continue
        ref = next(
            r
            for r in rows
            if (r["path"], r["speed_law"], r["variant"]) == (row["path"], row["speed_law"], "pinv")
        )
        if int(row["saturated_ticks"]) == 0 and int(ref["saturated_ticks"]) == 0:
            e_qp, e_pinv = float(row["energy_J"]), float(ref["energy_J"])
            assert abs(e_qp - e_pinv) <= 1e-6 * abs(e_pinv), (row["id"], e_qp, e_pinv)
            agree += 1
    assert agree >= 1


@pytest.mark.slow
def test_pinv_and_qp_mirror_agree_where_no_limit_is_active(tmp_path):
    cells = compare_plan(
        Scenario(), paths=("chair",), speed_laws=("roc",), variants=("pinv", "qp"), distance=3.0
    )
    result = run_compare(cells, tmp_path, workers=2)
    pinv, qp = result.rows
    for row in (pinv, qp):
        assert row.status == "completed"
        assert row.value("saturated_ticks") == 0  # no bound limited a command
    assert math.isclose(qp.value("energy"), pinv.value("energy"), rel_tol=1e-6)
    assert math.isclose(qp.value("rms_error"), pinv.value("rms_error"), rel_tol=1e-6)
    assert qp.saving == pytest.approx(0.0, abs=1e-6) and pinv.saving == 0.0
    assert any("pinv vs QP mirror with no active bound" in note for note in result.notes)


@pytest.mark.slow
def test_compare_on_tiago_runs_the_dynamic_plant_and_every_weighting(tmp_path):
    out = tmp_path / "tiago"
    code = main(
        [
            "compare",
            "--robot",
            "tiago",
            "--paths",
            "circle",
            "--speed-laws",
            "roc",
            "--distance",
            "1.5",
            "--out",
            str(out),
            "--workers",
            "2",
            "--no-progress",
            "--no-plots",
        ]
    )
    assert code == 0
    rows = read_csv(out / "compare.csv")
    assert [r["variant"] for r in rows] == list(VARIANT_NAMES)
    for row in rows:
        assert row["robot"] == "tiago" and row["plant"] == "dynamic"
        assert float(row["energy_J"]) > 0  # metered with urdf/tiago_actuators.toml
    summary = json.loads((out / "compare.json").read_text())["cells"][0]["summary"]
    assert "torso_lift_joint" in summary["energy"]["by_actuator"]


@pytest.mark.slow
def test_compare_config_is_the_base_and_flags_override_it(tmp_path):
    config = tmp_path / "base.toml"
    config.write_text('v_max = 0.3\ndistance = 2.5\n[plant]\nkind = "kinematic"\n')
    out = tmp_path / "c"
    argv = [
        "compare",
        "--config",
        str(config),
        "--paths",
        "circle",
        "--speed-laws",
        "constant",
        "--resolvers",
        "pinv,qp-platform",
        "--out",
        str(out),
        "--workers",
        "2",
        "--no-progress",
    ]
    assert main(argv) == 0
    rows = read_csv(out / "compare.csv")
    assert [r["variant"] for r in rows] == ["pinv", "qp-platform"]
    for row in rows:
        assert row["plant"] == "kinematic" and row["energy_J"] == ""  # not metered
        assert float(row["distance_m"]) == pytest.approx(2.5, abs=0.05)  # the config's
    cells = json.loads((out / "compare.json").read_text())["cells"]
    assert all(c["scenario"]["v_max"] == 0.3 for c in cells)
    assert (out / "plots" / "error-circle.png").is_file()  # the error plot needs no energy
    out2 = tmp_path / "d"
    assert (
        main(
            [
                *argv[:-5],
                "--distance",
                "1.5",
                "--out",
                str(out2),
                "--workers",
                "2",
                "--no-progress",
                "--no-plots",
            ]
        )
        == 0
    )
    assert float(read_csv(out2 / "compare.csv")[0]["distance_m"]) == pytest.approx(1.5, abs=0.05)


def test_the_default_matrix_is_the_issues(tmp_path):
    cells = compare_plan()
    assert len(cells) == len(PATHS) * len(SPEED_LAWS) * len(VARIANT_NAMES)
    assert {"constant", PAPER_LAW, "energy"} <= set(SPEED_LAWS)
    assert {c.scenario.distance for c in cells} == {DEFAULT_DISTANCE}
    assert {c.scenario.plant for c in cells} == {"dynamic"}
    by_variant = {
        c.variant: c.scenario for c in cells if c.path == "ellipse" and c.speed_law == "roc"
    }
    assert (by_variant["pinv"].resolver, by_variant["pinv"].weights) == ("pinv", "identity")
    assert (by_variant["qp"].resolver, by_variant["qp"].limits) == ("qp", ("velocity", "position"))
    assert by_variant["qp-platform"].weights == "platform"
    assert by_variant["qp-energy"].weights == "energy"
    assert len({c.id for c in cells}) == len(cells)


def test_compare_plan_errors_name_what_is_accepted():
    with pytest.raises(
        ConfigError,
        match=r"resolver variant = 'lsq' is not accepted; accepted: one of pinv, qp, qp-platform",
    ):
        compare_plan(variants=("pinv", "lsq"))
    with pytest.raises(
        ConfigError,
        match=r"distance = 40.0 is not accepted; accepted: a number <= 32.7\d \[m\] "
        r"\(path 'sine' is open and 33.2\d m long\)",
    ):
        compare_plan(paths=("sine",), distance=40.0)
    with pytest.raises(
        ConfigError, match=r"speed law = 'fast' is not accepted; accepted: one of constant, roc"
    ):
        compare_plan(speed_laws=("fast",))
    with pytest.raises(
        ConfigError,
        match=r"resolver variants = \('qp', 'qp'\) is not accepted; accepted: each resolver",
    ):
        compare_plan(variants=("qp", "qp"))
    with pytest.raises(ConfigError, match=r"paths = \(\) is not accepted; accepted: one or more"):
        compare_plan(paths=())
    assert Path(__file__).name == "test_compare.py"
