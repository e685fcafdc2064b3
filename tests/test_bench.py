"""``mmqp bench``: the quick benchmark as CI's smoke test, and its parts.

Nothing here asserts a timing: the figures are checked for presence and
consistency, the solutions for correctness.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import qpsolvers
from mmqp.benchmarks import backends as bench_backends
from mmqp.benchmarks.backends import (
    FEASIBILITY_MARGIN,
    TOLERANCES,
    _accuracy,
    backend_names,
    well_posed,
)
from mmqp.benchmarks.common import interleaved, quiet_stdout, timing_stats
from mmqp.benchmarks.stages import RATIOS, TARGETS, _count_fallbacks, stage_controllers
from mmqp.benchmarks.states import real_run_states, require_completed
from mmqp.benchmarks.suite import QUICK, BenchSettings, incorrect_backends, run_bench
from mmqp.benchmarks.tables import CSV_FIELDS, write_bench

from mmqp.cli import main
from mmqp.errors import ConfigError
from mmqp.resolve import Bounds, PseudoInverse
from mmqp.resolve.qp import NATIVE_BACKENDS as QP_NATIVE
from mmqp.resolve.qp import WeightedQP
from mmqp.scenario import Scenario
from mmqp.sim import simulate

ROOT = Path(__file__).resolve().parents[1]

STAGES = (
    "fk_J", "fk_J_frames", "kinematics", "v0", "eq11", "eq11_naive", "limits", "qp_build",
    "qp_solve", "eq11_tick", "eq11_tick_naive", "qp_tick", "eq11_limits_tick", "control_tick_pinv",
    "control_tick_qp", "compensation", "plant_step", "meter_step",
)  # fmt: skip


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """Run ``mmqp bench --quick`` once; return (exit code, output folder, report)."""
    out = tmp_path_factory.mktemp("bench")
    code = main(["bench", "--quick", "--out", str(out), "--no-progress"])
    report = json.loads((out / "bench.json").read_text())
    return code, out, report


# ---------------------------------------------------------------------- the smoke test
@pytest.mark.slow
def test_quick_bench_passes_and_writes_its_files(quick):
    code, out, report = quick
    assert code == 0
    assert report["correct"] is True
    assert report["settings"]["quick"] is True
    assert {"cpu", "cpus", "versions", "date"} <= set(report["machine"])
    assert report["machine"]["versions"]["pin"] != "not installed"
    text = (out / "bench.txt").read_text()
    for heading in ("Tick stages", "QP backends", "Pink solve_ik", "Throughput"):
        assert heading in text
    assert "NOT correct" not in text
    markdown = (out / "bench.md").read_text()
    assert markdown.count("|---|") >= 4  # stages, ratios, backends, Pink, throughput tables
    for name in STAGES:
        assert f"| `{name}` |" in markdown


@pytest.mark.slow
def test_every_backend_returns_a_correct_solution(quick):
    _code, _out, report = quick
    names = backend_names()
    assert {"daqp", "osqp", "quadprog", "proxqp", "piqp", "clarabel"} <= set(names)
    for robot in ("paper", "tiago"):
        section = report["robots"][robot]["backends"]
        assert section["sets"]["free"] == QUICK.backend_problems
        assert section["sets"]["bound"] >= QUICK.backend_problems // 2
        results = section["results"]
        for name in names:
            for api in ("qpsolvers", "native"):
                for problems in ("free", "bound"):
                    row = results[f"{name}/{api}/{problems}"]
                    assert row["failures"] == 0, (robot, name, api, problems)
                    assert row["correct"], (robot, name, api, problems, row)
                    tol = TOLERANCES.get(name, 1e-8) if problems == "free" else 1e-6
                    assert row["max_err"] <= tol
                    assert row["max_eq_residual"] <= tol
                    assert row["max_bound_violation"] <= tol
                    assert row["n"] == section["sets"][problems]


@pytest.mark.slow
def test_stage_figures_are_complete_and_consistent(quick):
    _code, _out, report = quick
    for robot in ("paper", "tiago"):
        st = report["robots"][robot]["stages"]
        assert st["states"] >= QUICK.states
        assert st["qp_fallback_states"] == 0  # the states meet their own bounds
        assert tuple(st["stages"]) == STAGES
        for stats in st["stages"].values():
            assert stats["n"] == st["states"]
            assert 0 < stats["median_us"] <= stats["p99_us"]
        for name, (num, den, _sense, _bound) in TARGETS.items():
            value = st["targets"][name]["value"]
            expected = st["stages"][num]["median_us"] / st["stages"][den]["median_us"]
            assert math.isclose(value, expected)
            assert isinstance(st["targets"][name]["met"], bool)
        assert set(st["ratios"]) == set(RATIOS)


@pytest.mark.slow
def test_pink_and_throughput_sections(quick):
    _code, _out, report = quick
    for robot in ("paper", "tiago"):
        pink = report["robots"][robot]["pink"]
        natives = [b for b in backend_names() if b in QP_NATIVE]
        assert set(pink) == {*backend_names(), *(f"{b} (qpsolvers)" for b in natives)}
        for b in natives:
            assert pink[b]["mmqp_api"] == "native"
            assert pink[f"{b} (qpsolvers)"]["mmqp_api"] == "qpsolvers"
        for row in pink.values():
            assert row["pink_failures"] == 0
            assert row["pink_tick"]["n"] == row["mmqp_tick"]["n"] == QUICK.pink_states
            assert row["pink_solve"]["median_us"] < row["pink_tick"]["median_us"]
            assert math.isclose(
                row["tick_ratio"], row["pink_tick"]["median_us"] / row["mmqp_tick"]["median_us"]
            )
    th = report["throughput"]
    for plant in ("kinematic", "dynamic"):
        assert th[plant]["status"] == "completed"
        assert th[plant]["distance_m"] >= QUICK.sim_distance
        assert math.isclose(
            th[plant]["real_time_factor"], th[plant]["simulated_s"] / th[plant]["wall_s"]
        )
    assert "compare" not in report  # the quick settings leave the matrix out


@pytest.mark.slow
def test_csv_agrees_with_json(quick):
    _code, out, report = quick
    with open(out / "bench.csv", newline="") as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames) == CSV_FIELDS
        rows = list(reader)
    stages = [r for r in rows if r["section"] == "stages"]
    assert len(stages) == 2 * len(STAGES)
    for r in stages:
        expected = report["robots"][r["robot"]]["stages"]["stages"][r["name"]]["median_us"]
        assert math.isclose(float(r["median_us"]), expected)
    machine = {r["name"]: r["value"] for r in rows if r["section"] == "machine"}
    assert machine["cpu"] == report["machine"]["cpu"]
    assert machine["version pin"] == report["machine"]["versions"]["pin"]
    assert machine["setting states"] == str(QUICK.states)
    backend_rows = [r for r in rows if r["section"] == "backends"]
    assert len(backend_rows) == 2 * 2 * 2 * len(backend_names())
    assert all(r["correct"] == "True" for r in backend_rows)


@pytest.mark.slow
def test_a_solution_off_its_bounds_fails_the_bench(monkeypatch):
    # with bounds active proxqp stops ~1e-10 inside: held to 1e-14 it is flagged there too
    monkeypatch.setattr(bench_backends, "BOUND_TOLERANCE", 1e-14)
    monkeypatch.setattr(bench_backends, "DEFAULT_TOLERANCE", 1e-14)
    settings = dataclasses.replace(QUICK, sections=("backends",), robots=("paper",))
    report = run_bench(settings)
    bad = incorrect_backends(report)
    assert "paper proxqp/native/bound" in bad and "paper proxqp/qpsolvers/bound" in bad
    assert "paper daqp/native/bound" not in bad  # daqp's residuals are ~1e-15


@pytest.mark.slow
def test_a_wrong_solution_fails_the_bench(tmp_path, monkeypatch):
    # proxqp stops ~1e-10 from eq. (11): held to 1e-14 it is "wrong", and the bench says so
    monkeypatch.setattr(bench_backends, "DEFAULT_TOLERANCE", 1e-14)
    args = ["bench", "--quick", "--sections", "backends", "--robots", "paper"]
    code = main([*args, "--out", str(tmp_path), "--no-progress"])
    assert code == 1
    report = json.loads((tmp_path / "bench.json").read_text())
    bad = incorrect_backends(report)
    assert any("proxqp" in key for key in bad)
    assert report["correct"] is False
    assert "NOT correct" in (tmp_path / "bench.txt").read_text()


@pytest.mark.slow
def test_an_interrupted_bench_keeps_the_finished_sections(tmp_path):
    def progress(step):
        if step.startswith("tiago"):
            raise KeyboardInterrupt  # Ctrl-C as TIAGo's part begins

    settings = dataclasses.replace(QUICK, sections=("stages",), states=40)
    report = run_bench(settings, progress=progress)
    assert report["interrupted"] is True
    assert set(report["robots"]) == {"paper"}
    assert report["robots"]["paper"]["stages"]["states"] >= 40
    files = write_bench(report, tmp_path)
    saved = json.loads(files["json"].read_text())
    assert saved["interrupted"] is True and "paper" in saved["robots"]
    assert "interrupted" in files["txt"].read_text()


@pytest.mark.slow
def test_the_plain_script_runs(tmp_path):
    cmd = [sys.executable, str(ROOT / "benchmarks" / "bench.py"), "--quick", "--sections",
           "stages", "--robots", "paper", "--states", "40", "--out", str(tmp_path),
           "--no-progress"]  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "Tick stages" in done.stdout
    report = json.loads((tmp_path / "bench.json").read_text())
    assert set(report["robots"]) == {"paper"}
    assert set(report["robots"]["paper"]) == {"stages"}


# ---------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"robots": ("rover",)}, r"robots = \['rover'\] is not accepted; accepted: one or more"),
        ({"robots": ()}, r"robots = \[\] is not accepted; accepted: one or more of paper, tiago"),
        ({"sections": ("stages", "speed")}, r"sections = \['stages', 'speed'\] is not accepted"),
        ({"states": 1}, r"states = 1 is not accepted; accepted: an integer >= 2"),
        (
            {"backend_problems": 2.5},
            r"backend_problems = 2.5 is not accepted; accepted: an integer",
        ),
        (
            {"run_distance": -1.0},
            r"run_distance = -1.0 is not accepted; accepted: a number > 0 \[m\]",
        ),
        ({"sim_distance": math.inf}, r"sim_distance = inf is not accepted; accepted: a number > 0"),
    ],
)
def test_settings_reject_bad_values(changes, message):
    with pytest.raises(ConfigError, match=message):
        BenchSettings(**changes)


def test_cli_names_a_bad_robot(capsys, tmp_path):
    code = main(["bench", "--robots", "rover", "--out", str(tmp_path), "--no-progress"])
    assert code == 2
    err = capsys.readouterr().err
    assert "rover" in err and "paper, tiago" in err
    assert not (tmp_path / "bench.json").exists()


# ---------------------------------------------------------------------- the parts
def test_interleaved_runs_each_method_once_per_state_in_seeded_orders():
    calls = []
    methods = {name: (lambda k, name=name: calls.append((k, name))) for name in "abcd"}
    times = interleaved(methods, 50, before=lambda k: calls.append((k, "before")))
    assert [len(t) for t in times.values()] == [50] * 4
    orders = [[n for kk, n in calls if kk == k] for k in range(50)]
    assert all(order[0] == "before" and sorted(order[1:]) == list("abcd") for order in orders)
    assert len({tuple(order) for order in orders}) > 5  # the order changes from state to state
    firsts = {order[1] for order in orders}
    assert firsts == set("abcd")  # and every method is sometimes first
    again = []
    interleaved({n: (lambda k, n=n: again.append((k, n))) for n in "abcd"}, 50)
    assert again == [c for c in calls if c[1] != "before"]  # the same seed, the same orders


def test_timing_stats_of_durations():
    s = timing_stats([1e-6, 2e-6, 3e-6, 4e-6])
    assert math.isclose(s["median_us"], 2.5) and math.isclose(s["mean_us"], 2.5)
    assert s["n"] == 4 and 3.9 < s["p99_us"] <= 4.0
    empty = timing_stats([])
    assert empty["n"] == 0 and math.isnan(empty["median_us"])


@pytest.mark.slow
def test_states_come_from_a_run_and_meet_their_bounds():
    states = real_run_states("paper", 300, distance=2.0)
    assert states.count >= 300
    model = states.sim.robot.model
    for q in states.q[:: max(1, states.count // 20)]:
        assert np.allclose(q, pin.normalize(model, q.copy()), atol=1e-9)
    # the logged ticks are states themselves (j = 0 of each subdivision)
    r = states.subdivision
    assert np.allclose(states.q[::r], states.run["q"][:-1])
    assert np.allclose(states.v_c[::r], states.run["v_c"][:-1])
    assert np.allclose(states.v_prev[r::r], states.run["v_c"][:-2])
    # between ticks: progress and the path sample move linearly from one tick to the next
    s_run = states.run["s_d"]
    s_d = np.array([sample.s for sample in states.samples])
    for j in range(r):
        a = j / r
        assert np.allclose(s_d[j::r], (1 - a) * s_run[:-1] + a * s_run[1:])
        assert np.allclose(states.s_prev[r + j :: r], (1 - a) * s_run[:-2] + a * s_run[1:-1])
    assert np.all(states.s_prev <= s_d + 1e-12)
    assert _count_fallbacks(states) == 0
    controllers = stage_controllers(states)
    assert isinstance(controllers["pinv"].resolver, PseudoInverse)
    assert isinstance(controllers["qp"].resolver, WeightedQP)
    assert controllers["qp"].limits.acceleration and not controllers["pinv"].limits.acceleration


@pytest.mark.slow
def test_a_run_that_did_not_complete_stops_the_bench():
    pressed = []

    def interrupt(_progress):  # Ctrl-C once, during the run
        if not pressed:
            pressed.append(True)
            raise KeyboardInterrupt

    run = simulate(Scenario(plant="kinematic", distance=2.0), progress=interrupt)
    assert run.summary.status == "interrupted"
    with pytest.raises(KeyboardInterrupt):
        require_completed(run, "the test run")
    short = simulate(Scenario(path="line", plant="kinematic", distance=50.0))
    with pytest.raises(RuntimeError, match="the line run ended 'end-of-path'"):
        require_completed(short, "the line run")


def test_accuracy_measures_error_residual_and_violation():
    problem = qpsolvers.Problem(
        np.eye(2), np.zeros(2), None, None, np.array([[1.0, 1.0]]), np.array([1.0]),
        np.array([0.0, 0.0]), np.array([0.6, 0.6]),
    )  # fmt: skip
    ref = np.array([0.5, 0.5])
    assert _accuracy(problem, ref, ref) == (0.0, 0.0, 0.0)
    err, residual, violation = _accuracy(problem, np.array([0.8, 0.1]), ref)
    assert math.isclose(err, 0.4) and math.isclose(residual, 0.1)
    assert math.isclose(violation, 0.2)
    assert _accuracy(problem, None, ref) is None
    assert _accuracy(problem, np.array([np.nan, 0.0]), ref) is None


@pytest.mark.slow
def test_an_error_keeps_the_finished_sections(monkeypatch):
    from mmqp.benchmarks import throughput

    def broken(*_args, **_kwargs):
        raise RuntimeError("the simulation broke")

    monkeypatch.setattr(throughput, "measure_simulation", broken)
    settings = dataclasses.replace(
        QUICK, sections=("stages", "throughput"), robots=("paper",), states=40
    )
    report = run_bench(settings)
    assert report["error"] == "RuntimeError: the simulation broke"
    assert report["robots"]["paper"]["stages"]["states"] >= 40
    assert "throughput" not in report


def test_quiet_stdout_silences_file_descriptor_one(capfd):
    with quiet_stdout():
        os.write(1, b"from C code\n")
    os.write(1, b"after\n")
    out = capfd.readouterr().out
    assert "from C code" not in out and "after" in out


@pytest.mark.slow
def test_every_target_and_the_memory_figures_are_reported(quick):
    _code, out, report = quick
    from mmqp.benchmarks.targets import TARGETS

    rows = report["targets"]
    per_run = [t for t in TARGETS if t.run_value is not None]
    per_robot = [t for t in TARGETS if t.value is not None]
    assert len(rows) == len(per_run) + 2 * len(per_robot)
    for row in rows:
        if row["name"] == "mmqp compare, default matrix":
            assert row["value"] is None and row["met"] is None  # not in --quick
        else:
            assert row["value"] > 0 and isinstance(row["met"], bool)
    stages = report["robots"]["paper"]["stages"]["stages"]
    qp = next(r for r in rows if r["name"] == "qp_tick / eq11_tick" and r["robot"] == "paper")
    assert math.isclose(
        qp["value"], stages["qp_tick"]["median_us"] / stages["eq11_tick"]["median_us"]
    )
    for robot in ("paper", "tiago"):
        memory = report["robots"][robot]["memory"]
        assert memory["ticks"] == QUICK.memory_ticks
        for name in ("pinv", "qp"):
            assert 0 < memory[name]["peak_bytes"] <= memory[name]["max_peak_bytes"]
    assert load_in(report)
    text = (out / "bench.txt").read_text()
    assert "qp_tick / eq11_tick" in text and ("NOT met" in text or " met" in text)
    assert "### Targets" in (out / "bench.md").read_text()


def load_in(report):
    """The machine record holds the CPU, the core count and the load before and after."""
    m = report["machine"]
    return (
        m["cpu"]
        and m["cpus"] >= 1
        and len(m["load_average"]) == 3
        and (len(report["machine_after"]["load_average"]) == 3)
    )


def test_targets_read_their_figures_and_say_met_or_not():
    from mmqp.benchmarks.targets import evaluate_targets

    stage = {name: {"median_us": us} for name, us in (
        ("eq11_tick", 10.0), ("qp_tick", 14.0), ("eq11_limits_tick", 12.0),
        ("control_tick_pinv", 16.0), ("control_tick_qp", 17.0),
    )}  # fmt: skip
    pink = {"daqp": {"tick_ratio": 6.0}, "osqp": {"tick_ratio": 1.2}}
    report = {"robots": {"paper": {"stages": {"stages": stage}, "pink": pink}},
              "throughput": {"dynamic": {"real_time_factor": 250.0}}}  # fmt: skip
    rows = {(r["name"], r["robot"]): r for r in evaluate_targets(report)}
    assert rows[("qp_tick / eq11_tick", "paper")]["value"] == pytest.approx(1.4)
    assert rows[("qp_tick / eq11_tick", "paper")]["met"] is True
    assert rows[("control_tick_qp / qp_tick", "paper")]["met"] is True  # 17/14 = 1.21
    assert rows[("control_tick_pinv / eq11_limits_tick", "paper")]["met"] is False  # 1.33
    assert rows[("Pink tick / mmqp tick, daqp", "paper")]["met"] is True
    assert rows[("Pink tick / mmqp tick, osqp", "paper")]["met"] is False
    assert rows[("Pink tick / mmqp tick, piqp", "paper")]["value"] is None  # not measured
    assert rows[("dynamic simulation, experiment 1", None)]["met"] is True
    assert rows[("mmqp compare, default matrix", None)]["met"] is None


def test_the_docs_generator_fills_its_block():
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "gen_bench_docs", ROOT / "tools/gen_bench_docs.py"
    )
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    report = {"machine": {"cpu": "X", "cpus": 2, "date": "2026-01-01", "load_average": [1, 2, 3]},
              "machine_after": {"load_average": [1, 2, 3]}, "targets": [],
              "robots": {}}  # fmt: skip
    text = "# B\n\n<!-- bench: tables -->\nold\n<!-- end bench -->\nafter\n"
    new = gen.render(text, report)
    assert "old" not in new and "`mmqp bench` on X (2 CPUs), 2026-01-01." in new
    assert new.endswith("<!-- end bench -->\nafter\n") and gen.render(new, report) == new


# ---------------------------------------------------------------------- the bound set
def _thin_problem():
    """The TIAGo bound-active problem (task ×2) whose feasible set is 3.2e-5 thin."""
    data = json.loads((ROOT / "tests" / "data" / "thin_qp.json").read_text())
    J, b = np.array(data["A"]), np.array(data["b"])
    v0 = -np.array(data["q"])  # W = I: ½‖v − v0‖² has q = −v0
    return J, b, v0, np.array(data["lb"]), np.array(data["ub"]), np.array(data["daqp"])


def test_bound_set_leaves_out_problems_thinner_than_the_margin():

    J, b, v0, lb, ub, ref = _thin_problem()
    qp = WeightedQP()
    v = qp.solve(J, b, v0, Bounds(lb, ub)).v  # feasible, and daqp solves it
    assert np.abs(v - ref).max() < 1e-12
    assert np.abs(J @ v - b).max() < 1e-12
    assert not well_posed(qp, J, b, v0, Bounds(lb, ub))
    # the same problem with its box widened by the margin on every side is kept
    wide = Bounds(lb - FEASIBILITY_MARGIN, ub + FEASIBILITY_MARGIN)
    assert well_posed(qp, J, b, v0, wide)
    # and OSQP solves that one, natively and through qpsolvers, within the README's 1e-7
    ref = qp.solve(J, b, v0, wide).v
    for native in (True, False):
        v = WeightedQP(backend="osqp", native=native).solve(J, b, v0, wide).v
        assert np.abs(v - ref).max() < 1e-7


def test_the_terminal_table_warns_under_load_and_gives_targets_their_unit():
    from mmqp.benchmarks.tables import format_bench, load_warning

    machine = {"cpu": "X", "cpus": 2, "date": "2026-01-01", "load_average": [7.30419921875, 6, 5]}
    target = {"name": "qp_tick / eq11_tick", "robot": "paper", "value": 3.2, "unit": "×",
              "target": "<= 12", "met": True}  # fmt: skip
    report = {"machine": machine, "machine_after": {"load_average": [7.0, 6.0, 5.0]},
              "targets": [target], "settings": {"quick": True}, "wall_time_s": 1.0}  # fmt: skip
    text = format_bench(report)
    assert "load (1 / 5 / 15 min) 7.30 / 6.00 / 5.00" in text and "7.30419921875" not in text
    assert text.splitlines()[1].startswith("WARNING: load 7.30 on 2 CPUs")
    assert "<= 12×" in text
    machine["load_average"] = [1.5, 1.0, 1.0]
    assert load_warning(report) is None
