"""Sweeps: expansion, stable keys, SIGKILL + resume, Dask = local, the report."""

import csv
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from mmqp.cli import main
from mmqp.errors import ConfigError, UnreachablePathError
from mmqp.experiments.runner import Task, run_cells
from mmqp.experiments.sweep import (
    TIMING_COLUMNS,
    ResultsTable,
    SweepError,
    canonical_json,
    cell_key,
    load_sweep_spec,
    pareto_front,
    run_sweep,
    sweep_report,
    write_sweep_report,
)
from mmqp.experiments.tabular import csv_text, format_row, markdown_table, text_table
from mmqp.results.report_html import PNG_SIGNATURE
from mmqp.scenario import Scenario

#: A sweep of 12 short kinematic cells (the point is the machinery, not the physics).
GRID_SPEC = """\
[sweep]
name = "machinery"

[base]
plant = "kinematic"
path = "circle"
distance = 2.5

[grid]
k = [0.25, 0.5, 1.0, 2.0]
v_max = [0.3, 0.4, 0.5]
"""

#: Seeded random samples crossed with a grid: 3 x 2 = 6 cells.
RANDOM_SPEC = """\
[sweep]
samples = 3
seed = 11

[base]
plant = "kinematic"
distance = 2.0
[base.path]
preset = "circle"

[grid]
weights = ["identity", "platform"]

[random]
v_max = { uniform = [0.3, 0.5] }
k = { loguniform = [0.2, 3.0] }
"""


def spec_file(tmp_path, text, name="spec.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def csv_rows(path, drop=TIMING_COLUMNS):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for row in rows:
        for key in drop:
            row.pop(key)
    return rows


def jsonl(path):
    return path.read_text().splitlines()


# ---------------------------------------------------------------- keys and expansion


def test_cell_keys_are_stable_hashes_of_the_whole_scenario():
    base = Scenario(plant="kinematic")
    assert cell_key(base) == cell_key(base.to_dict()) == cell_key(Scenario(plant="kinematic"))
    assert len(cell_key(base)) == 16
    assert cell_key(base) != cell_key(base.replace(seed=1))
    assert cell_key(base) != cell_key(base.replace(v_max=0.5000000001))
    # the same key in another process (no dependence on hash seeds or dict order)
    code = (
        "from mmqp.experiments.sweep import cell_key; from mmqp.scenario import Scenario;"
        "print(cell_key(Scenario(plant='kinematic')))"
    )
    env = {**os.environ, "PYTHONHASHSEED": "12345"}
    other = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert other.stdout.strip() == cell_key(base)
    assert canonical_json({"b": 1, "a": [0.1]}) == '{"a":[0.1],"b":1}'


def test_grid_expands_to_the_product_in_spec_order(tmp_path):
    cells = load_sweep_spec(spec_file(tmp_path, GRID_SPEC)).cells()
    assert len(cells) == 12
    assert [dict(c.values) for c in cells[:4]] == [
        {"k": 0.25, "v_max": 0.3}, {"k": 0.25, "v_max": 0.4},
        {"k": 0.25, "v_max": 0.5}, {"k": 0.5, "v_max": 0.3},
    ]  # fmt: skip
    assert all(c.scenario.plant == "kinematic" and c.scenario.distance == 2.5 for c in cells)
    assert len({c.key for c in cells}) == 12
    assert [c.index for c in cells] == list(range(12))


def test_random_samples_are_seeded_and_crossed_with_the_grid(tmp_path):
    spec = load_sweep_spec(spec_file(tmp_path, RANDOM_SPEC))
    cells = spec.cells()
    assert len(cells) == 6
    assert [c.key for c in cells] == [c.key for c in spec.cells()]  # reproducible
    v = [c.scenario.v_max for c in cells]
    assert v[0] == v[1] and v[2] == v[3] and len(set(v)) == 3  # one sample per grid pair
    assert all(0.3 <= x <= 0.5 for x in v)
    assert all(0.2 <= c.scenario.k <= 3.0 for c in cells)
    other = load_sweep_spec(
        spec_file(tmp_path, RANDOM_SPEC.replace("seed = 11", "seed = 12"), "b.toml")
    )
    assert [c.key for c in other.cells()] != [c.key for c in cells]


def test_spec_errors_name_the_key_and_what_is_accepted(tmp_path):
    cases = [
        ("[grid]\nkk = [1.0]\n", "[grid] scenario key 'kk' is not accepted; accepted: robot, path"),
        (
            "[grid]\nk = 1.0\n",
            "[grid] k = 1.0 is not accepted; accepted: a non-empty list of values of k",
        ),
        ("[grid]\nk = [-1.0]\n", "[grid] k = -1.0 is not accepted; accepted: a number >= 0"),
        (
            '[grid]\nweights = ["heavy"]\n',
            "weights = 'heavy' is not accepted; accepted: one of identity",
        ),
        (
            "[random]\nk = { normal = [0, 1] }\n",
            "[random] k = {'normal': [0, 1]} is not accepted; accepted: an inline table with "
            "one of uniform, loguniform, integers, choice",
        ),
        (
            "[sweep]\nsamples = 2\n[random]\nk = { uniform = [2, 1] }\n",
            "k.uniform = [2, 1] is not accepted; accepted: [low, high]",
        ),
        (
            "[random]\nk = { uniform = [0, 1] }\n",
            "[sweep] samples = 0 is not accepted; accepted: an integer >= 1 with a [random] table",
        ),
        (
            "[sweep]\nsamples = -1\n[grid]\nk = [1.0]\n",
            "[sweep] samples = -1 is not accepted; accepted: an integer >= 0",
        ),
        (
            "[base]\nv_max = -1\n[grid]\nk = [1]\n",
            "[base] v_max = -1 is not accepted; accepted: a number > 0 [m/s]",
        ),
        ('[base]\nplant = "kinematic"\n', "the spec varies nothing"),
        ("[sweeep]\n", "table or key 'sweeep' is not accepted"),
    ]
    for n, (text, expected) in enumerate(cases):
        path = spec_file(tmp_path, text, f"bad{n}.toml")
        with pytest.raises(ConfigError) as info:
            load_sweep_spec(path).cells()
        assert expected in str(info.value), (text, str(info.value))
        assert str(path) in str(info.value)


# ---------------------------------------------------------------- the runner


def short_tasks(count, distance=0.5):
    return [
        Task(Scenario(plant="kinematic", path="circle", distance=distance, v_max=0.3 + 0.05 * i))
        for i in range(count)
    ]


@pytest.mark.slow
def test_runner_in_this_process_keeps_order_runs_and_reports_progress():
    tasks = short_tasks(2)
    started, progress = [], []
    outcomes = list(
        run_cells(
            tasks,
            workers=1,
            keep_runs=True,
            on_start=started.append,
            on_distance=lambda i, s: progress.append((i, s)),
        )
    )
    assert [o.index for o in outcomes] == started == [0, 1]
    for outcome, task in zip(outcomes, tasks, strict=True):
        assert outcome.row["key"] == cell_key(task.scenario)
        assert outcome.row["status"] == "completed" and outcome.error is None
        assert outcome.run.summary.to_dict() == outcome.row["summary"]
    for index in (0, 1):
        seen = [s for i, s in progress if i == index]
        assert seen == sorted(seen) and seen[-1] == pytest.approx(0.5, abs=0.05)


@pytest.mark.slow
def test_runner_on_worker_processes_maps_each_outcome_to_its_task():
    tasks = short_tasks(3)
    outcomes = list(run_cells(tasks, workers=2, keep_runs=True))
    assert sorted(o.index for o in outcomes) == [0, 1, 2]
    for outcome in outcomes:
        assert outcome.row["key"] == cell_key(tasks[outcome.index].scenario)
        assert outcome.run is not None and outcome.run.summary.status == "completed"
    assert all(o.run is None for o in run_cells(tasks[:2], workers=2))


def test_runner_records_a_failed_cell_and_keeps_its_error_here(tmp_path):
    high = np.column_stack([np.linspace(0, 5, 50), np.zeros(50), np.full(50, 3.0)])
    np.savetxt(tmp_path / "high.csv", high, delimiter=",")
    task = Task(
        {**Scenario(plant="kinematic", distance=1.0).to_dict(), "path": str(tmp_path / "high.csv")}
    )
    (outcome,) = run_cells([task], workers=1)
    assert outcome.row["status"] == "failed"
    assert isinstance(outcome.error, UnreachablePathError)
    assert outcome.row["error"].startswith("UnreachablePathError: ")


def test_runner_rejects_a_worker_count_below_one():
    with pytest.raises(
        ConfigError, match=r"workers = 0 is not accepted; accepted: an integer >= 1"
    ):
        list(run_cells(short_tasks(1), workers=0))
    assert list(run_cells([], workers=0)) == []  # nothing to run, nothing checked


def test_text_table_markdown_and_csv_writers():
    rows = [["name", "value"], ["a", "1.5"], ["longer", "10"]]
    assert text_table(rows, rule=True) == [
        "name    value",
        "------  -----",
        "a         1.5",
        "longer     10",
    ]
    assert format_row(["x", "y", "z"], [2, 3, 1], gaps=[4, 1], align="lcr") == "x      y  z"
    assert markdown_table(["k", "v"], [["a|b", "1"]]) == "| k | v |\n|---|---:|\n| a\\|b | 1 |"
    text = csv_text(["a", "b", "c", "d"], [[None, 0.1, [1, 2], "x,y"]])
    assert text == 'a,b,c,d\n,0.1,"[1,2]","x,y"\n'


# ---------------------------------------------------------------- the table on disk


def test_a_cut_last_line_is_dropped_and_a_damaged_table_refused(tmp_path, caplog):
    table = ResultsTable(tmp_path)
    table.append({"key": "a", "status": "completed"})
    table.append({"key": "b", "status": "completed"})
    good = table.path.read_bytes()
    with open(table.path, "ab") as f:
        f.write(b'{"key": "c", "sta')  # a write cut by a kill
    assert list(table.load()) == ["a", "b"]
    assert table.path.read_bytes() == good  # repaired, the finished rows untouched
    table.path.write_bytes(good.replace(b'"b"', b'"b'))  # damage in a middle line
    table.append({"key": "d"})
    with pytest.raises(SweepError, match=r"results.jsonl:2: not a JSON row"):
        table.load()


def test_a_second_sweep_on_the_same_folder_is_refused(tmp_path):
    spec = load_sweep_spec(spec_file(tmp_path, GRID_SPEC))
    with ResultsTable(tmp_path / "out").lock(), pytest.raises(SweepError, match="another sweep"):
        run_sweep(spec, tmp_path / "out", workers=1)


@pytest.mark.slow
def test_sigkilled_sweep_resumes_without_recomputing_or_losing_a_cell(tmp_path):
    spec = spec_file(tmp_path, GRID_SPEC)
    out = tmp_path / "out"
    command = [sys.executable, "-m", "mmqp.cli", "sweep", str(spec), "--out", str(out),
               "--workers", "2", "--no-progress"]  # fmt: skip
    proc = subprocess.Popen(
        command, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    results = out / "results.jsonl"
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline:
            if results.is_file() and results.read_bytes().count(b"\n") >= 3:
                break
            assert proc.poll() is None, "the sweep ended before it could be killed"
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its workers (its own group)
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    before = jsonl(results)
    assert 3 <= len(before) < 12
    resumed = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    assert f"({12 - len(before)} run now, {len(before)} already on disk" in resumed.stdout
    after = jsonl(results)
    assert after[: len(before)] == before  # finished rows unchanged, byte for byte
    keys = [json.loads(line)["key"] for line in after]
    cells = load_sweep_spec(spec).cells()
    assert sorted(keys) == sorted(c.key for c in cells)  # exactly one row per cell
    table = csv_rows(out / "results.csv", drop=())
    assert [r["key"] for r in table] == [c.key for c in cells]
    for row in map(json.loads, after):
        assert row["status"] == "completed" and row["scenario"]["plant"] == "kinematic"
        assert cell_key(row["scenario"]) == row["key"]


@pytest.mark.slow
def test_failed_cells_are_recorded_and_not_retried(tmp_path):
    high = np.column_stack([np.linspace(0, 5, 50), np.zeros(50), np.full(50, 3.0)])
    np.savetxt(tmp_path / "high.csv", high, delimiter=",")
    spec = spec_file(
        tmp_path,
        '[base]\nplant = "kinematic"\ndistance = 1.0\n[grid]\npath = ["circle", "high.csv"]\n',
    )
    first = run_sweep(load_sweep_spec(spec), tmp_path / "out", workers=1)
    statuses = {r["scenario"]["path"].rsplit("/", 1)[-1]: r for r in first.rows.values()}
    assert statuses["circle"]["status"] == "completed"
    assert statuses["high.csv"]["status"] == "failed"
    assert "UnreachablePathError" in statuses["high.csv"]["error"]
    again = run_sweep(load_sweep_spec(spec), tmp_path / "out", workers=1)
    assert (again.computed, again.skipped, again.failed) == (0, 2, 1)


# ---------------------------------------------------------------- Dask


@pytest.mark.slow
def test_dask_cluster_gives_the_same_table_as_local_processes(tmp_path):
    distributed = pytest.importorskip("distributed")
    spec = spec_file(tmp_path, RANDOM_SPEC)
    local = run_sweep(load_sweep_spec(spec), tmp_path / "local", workers=2)
    assert local.computed == 6
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        code = main(
            [
                "sweep",
                str(spec),
                "--out",
                str(tmp_path / "dask"),
                "--no-progress",
                "--scheduler",
                cluster.scheduler_address,
            ]
        )
    assert code == 0
    a = csv_rows(tmp_path / "local" / "results.csv")
    b = csv_rows(tmp_path / "dask" / "results.csv")
    assert len(a) == 6 and a == b
    rows = [json.loads(line) for line in jsonl(tmp_path / "dask" / "results.jsonl")]
    assert len({r["pid"] for r in rows}) == 2  # both Dask workers ran cells


# ---------------------------------------------------------------- the report


def test_pareto_front_keeps_exactly_the_non_dominated_rows():
    rng = np.random.default_rng(5)
    rows = [{"key": str(i), "metrics": {"energy": float(e), "rms_error": float(r)}}
            for i, (e, r) in enumerate(rng.uniform(0, 1, size=(60, 2)))]  # fmt: skip
    rows.append({"key": "none", "metrics": {"energy": None, "rms_error": 0.0}})
    front = pareto_front(rows)
    inside = {r["key"] for r in front}

    def dominates(a, b):
        ma, mb = a["metrics"], b["metrics"]
        return ma["energy"] <= mb["energy"] and ma["rms_error"] <= mb["rms_error"] and a is not b

    valid = rows[:-1]
    for row in valid:
        dominated = any(dominates(o, row) for o in valid)
        assert (row["key"] in inside) == (not dominated)
    energies = [r["metrics"]["energy"] for r in front]
    assert energies == sorted(energies)


@pytest.mark.slow
def test_report_lists_best_cells_and_the_pareto_front(tmp_path, capsys):
    spec = spec_file(tmp_path, GRID_SPEC)
    run_sweep(load_sweep_spec(spec), tmp_path / "out", workers=2)
    report = sweep_report(tmp_path / "out")
    assert report.x == "platform_distance"  # kinematic cells: no energy
    assert len(report.rows) == 12 and report.front
    files = write_sweep_report(report)
    assert files["pareto.png"].read_bytes().startswith(PNG_SIGNATURE)
    html = files["report.html"].read_text()
    assert "data:image/png;base64," in html and "<script" not in html and 'src="http' not in html
    with open(files["pareto.csv"], newline="") as f:
        assert len(list(csv.DictReader(f))) == len(report.front)
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out"), "--report"]) == 0
    out = capsys.readouterr().out
    assert "12 of 12 cells finished" in out and "Pareto front" in out
    with pytest.raises(SweepError, match="holds no sweep"):
        sweep_report(tmp_path / "nothing")
