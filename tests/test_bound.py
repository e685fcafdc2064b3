"""The optimal-control lower bound (mmqp.bound, `mmqp bound`): kinematics, model, solution.

One short bound (1.5 m of the ellipse, coarse grid) is solved once for the module; the
tests check that its solution satisfies the dynamics and the tolerance to the solver's
tolerance, that the reduced model is the meter's, that no controller beats it beyond the
model's stated tolerance, and the command's outputs and errors.
"""

import dataclasses
import sys

import numpy as np
import pinocchio as pin
import pytest

pytest.importorskip("casadi")

from mmqp.bound import (
    BOUND_KIND,
    MODEL_TOLERANCE,
    BoundSettings,
    compute_bound,
    replay_bound,
)
from mmqp.bound.compute import reduced_model
from mmqp.bound.kinematics import symbolic_kinematics
from mmqp.bound.problem import TRACKING_FRACTIONS
from mmqp.bound.to_run import motion_at
from mmqp.build import build
from mmqp.cli import main
from mmqp.plant.ground import yaw_factor
from mmqp.results.io import load_run, save_run
from mmqp.scenario import Scenario
from mmqp.sim import simulate

#: The short cell every solution test uses.
DISTANCE = 1.5
V_MAX = 0.5
INTERVALS = 30
SCENARIO = Scenario(path="ellipse", distance=DISTANCE, v_max=V_MAX)
SETTINGS = BoundSettings(distance=DISTANCE, v_max=V_MAX, intervals=INTERVALS)

#: Ipopt's constraint-violation tolerance is 1e-6 (scaled); what the tests allow.
FEASIBILITY = 1e-6


@pytest.fixture(scope="module")
def bound():
    return compute_bound(SCENARIO, SETTINGS)


@pytest.fixture(scope="module")
def model():
    return reduced_model(build(SCENARIO))


@pytest.mark.parametrize("name", ["paper", "tiago"])
def test_symbolic_kinematics_matches_pinocchio(robots, name):
    robot = robots[name]
    kin = symbolic_kinematics(robot)
    rng = np.random.default_rng(12)
    for _ in range(20):
        pose = rng.uniform([-5, -5, -np.pi], [5, 5, np.pi])
        q_arm = rng.uniform(robot.arm_lower, robot.arm_upper)
        q = robot.configuration(*pose, q_arm)
        h = np.asarray(kin.ee(pose, q_arm)).ravel()
        assert np.abs(h - robot.fk(q)).max() <= 1e-12
        g = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q)
        g_arm = np.asarray(kin.gravity(pose, q_arm)).ravel()
        assert np.abs(g_arm - (robot.S.T @ g)[2:]).max() <= 1e-9


def test_yaw_factor_is_the_ground_models(model):
    import casadi as ca

    u, w = ca.SX.sym("u"), ca.SX.sym("w")
    f = ca.Function("f", [u, w], [model.yaw_factor(ca, u, w)])
    rng = np.random.default_rng(3)
    us, ws = rng.uniform(-0.7, 0.7, 50), rng.uniform(-1.5, 1.5, 50)
    expected = yaw_factor(model.drive, model.ground, us, ws)
    got = np.array([float(f(a, b)) for a, b in zip(us, ws, strict=True)])
    assert np.abs(got - expected).max() <= 1e-6  # the √(ω² + 1e-12) of |ω| only


def test_solver_power_is_the_meters_away_from_the_smoothing(model):
    """At speeds far above the smoothing speeds, the solver's P is the meter's to 1e-4."""
    import casadi as ca

    robot = model.robot
    rng = np.random.default_rng(5)
    pose = np.array([0.3, -0.2, 0.4])
    q_arm = rng.uniform(robot.arm_lower, robot.arm_upper) * 0.5
    v = np.array([0.5, 0.4, *rng.choice([-1, 1], robot.arm_dofs) * 0.6])
    a = rng.uniform(-0.3, 0.3, robot.n)
    P = float(model.bus_power(ca, ca.DM(pose), ca.DM(q_arm), ca.DM(v), ca.DM(a)))
    tau, omega, alpha = model.actuator_samples(pose[None], q_arm[None], v[None], a[None])
    metered = float(model.energy.evaluate(tau, omega, alpha).bus_power[0])
    assert abs(P - metered) <= 1e-4 * abs(metered)


def test_solution_satisfies_the_dynamics(bound):
    assert bound.solution.success, bound.solution.status
    tr = bound.solution.trajectory
    dt = tr.t[1] - tr.t[0]
    assert np.abs(tr.v[1:] - tr.v[:-1] - dt * tr.a).max() <= FEASIBILITY
    mid = 0.5 * (tr.v[1:] + tr.v[:-1])
    assert np.abs(tr.q_arm[1:] - tr.q_arm[:-1] - dt * mid[:, 2:]).max() <= FEASIBILITY
    heading = 0.5 * (tr.pose[1:, 2] + tr.pose[:-1, 2])
    dx = tr.pose[1:, :2] - tr.pose[:-1, :2]
    step = dt * mid[:, :1] * np.column_stack([np.cos(heading), np.sin(heading)])
    assert np.abs(dx - step).max() <= FEASIBILITY
    assert np.abs(tr.v[0]).max() <= FEASIBILITY  # from rest
    ds = np.diff(tr.s)
    assert ds.min() >= -FEASIBILITY and (ds / dt).max() <= V_MAX + FEASIBILITY
    assert tr.s[-1] - tr.s[0] == pytest.approx(DISTANCE, abs=FEASIBILITY)


def test_solution_holds_the_tolerance(bound, model):
    tr = bound.solution.trajectory
    path = build(SCENARIO).path
    N = tr.a.shape[0]
    h = tr.t[-1] / N
    times = np.concatenate([tr.t, *[tr.t[:-1] + f * h for f in TRACKING_FRACTIONS]])
    m = motion_at(tr, times)
    for pose, q_arm, s in zip(m.pose, m.q_arm, m.s, strict=True):
        ee = np.asarray(model.kin.ee(pose, q_arm)).ravel()
        # The solver's path is a B-spline through samples 1 cm apart: within 0.1 mm.
        assert np.linalg.norm(ee - path.sample(s).point) <= SETTINGS.tolerance + 1e-4
    # The Run's error (nearest path point, every tick, between the constrained points).
    assert bound.run.summary.max_error <= SETTINGS.tolerance * 1.05


def test_bound_run_is_a_run(bound, tmp_path):
    run = load_run(save_run(bound.run, tmp_path / "bound"))
    assert run.meta["kind"] == BOUND_KIND
    info = run.meta["bound"]
    assert info["path"] == "ellipse" and info["distance"] == DISTANCE
    assert info["v_max"] == V_MAX and info["tolerance"] == SETTINGS.tolerance
    energy = run.summary.energy
    assert energy["scopes"]["bus"] == pytest.approx(energy["energy"])
    assert sum(energy["by_term"].values()) == pytest.approx(energy["energy"], rel=1e-9)
    assert run["energy"][-1] == pytest.approx(energy["energy"])
    assert run.summary.status == "completed"


def test_replay_on_the_plant_is_within_the_model_tolerance(bound, robots):
    replay = replay_bound(bound.run, SCENARIO, robots["paper"])
    assert abs(replay.relative_error) <= MODEL_TOLERANCE


@pytest.mark.parametrize(
    "cell",
    [
        {"resolver": "pinv", "speed_law": "constant"},
        {"resolver": "pinv", "speed_law": "roc"},
        {"resolver": "qp", "weights": "energy", "speed_law": "constant"},
        {"resolver": "qp", "weights": "energy", "speed_law": "roc"},
    ],
    ids=["pinv-constant", "pinv-roc", "qp-energy-constant", "qp-energy-roc"],
)
def test_no_controller_beats_the_bound(bound, cell):
    run = simulate(dataclasses.replace(SCENARIO, **cell))
    assert run.summary.distance >= DISTANCE - 0.05
    energy = run.summary.energy["energy"]
    assert energy >= bound.run.summary.energy["energy"] * (1.0 - MODEL_TOLERANCE)


@pytest.mark.slow
def test_cli_reports_and_saves_the_bound(tmp_path, capsys):
    out = tmp_path / "b"
    args = ["bound", "ellipse", "--distance", "1", "--intervals", "20", "--out", str(out)]
    assert main([*args, "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "energy (bus scope" in text and "mean speed" in text
    assert load_run(out).meta["kind"] == BOUND_KIND


def test_cli_saves_the_last_iterate_when_ipopt_stops(tmp_path, capsys):
    out = tmp_path / "b"
    args = ["bound", "ellipse", "--distance", "1", "--intervals", "20", "--max-iter", "2"]
    assert main([*args, "--out", str(out), "--no-progress"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("mmqp bound: error: the bound did not converge")
    assert "Maximum_Iterations_Exceeded" in err[-1]
    run = load_run(out)
    assert run.summary.status == "failed"
    assert run.meta["bound"]["ipopt_status"] == "Maximum_Iterations_Exceeded"


@pytest.mark.parametrize(
    ("flags", "word"),
    [
        (["--distance", "-1"], "--distance = -1"),
        (["--tolerance", "0"], "--tolerance = 0"),
        (["--distance", "40", "--v-max", "0.5"], "--distance = 40"),  # the open sine: 33 m
    ],
)
def test_cli_bad_input_is_one_line(tmp_path, capsys, flags, word):
    path = "sine" if "40" in flags else "ellipse"
    assert main(["bound", path, *flags, "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and word in err[0] and "accepted" in err[0]


def test_cli_without_casadi_names_the_extra(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "casadi", None)  # import casadi raises ImportError
    assert main(["bound", "ellipse", "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pip install mmqp[bound]" in err[0]


def test_view_overlays_the_bound_on_another_run(bound):
    viz = pytest.importorskip("viz")
    from viz.scene import SceneOptions, build_scene

    other = simulate(dataclasses.replace(SCENARIO, plant="kinematic"))
    runs = [other, bound.run]
    labels = viz.default_labels(runs)
    assert labels[1] == "bound" and labels[0] != "bound"
    scene = build_scene(list(zip(labels, runs, strict=True)), SceneOptions(strobe=2))
    assert [entry.label for entry in scene.legend] == labels
    assert len(scene.trace_ticks) == 2 and len(scene.trace_ticks[1]) > 1


def test_ctrl_c_keeps_the_last_iterate():
    import signal

    from mmqp.bound import BoundSolveError

    def interrupt(iteration):
        if iteration == 3:
            signal.raise_signal(signal.SIGINT)  # as Ctrl-C: through the SIGINT handler

    settings = BoundSettings(distance=1.0, v_max=V_MAX, intervals=20)
    with pytest.raises(BoundSolveError, match="interrupted") as caught:
        compute_bound(dataclasses.replace(SCENARIO, distance=1.0), settings, progress=interrupt)
    run = caught.value.run
    assert run.summary.status == "interrupted"
    assert run.meta["bound"]["ipopt_status"] == "interrupted"
    assert run.meta["bound"]["iterations"] >= 3 and run.summary.energy["energy"] > 0
