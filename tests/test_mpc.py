"""The receding-horizon resolver ``mpc``: its one-tick limit, its prediction, its runs."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mmqp.build import build
from mmqp.cli import main
from mmqp.controller import KinematicController
from mmqp.errors import ConfigError, ParameterError
from mmqp.path.presets import load_path
from mmqp.resolve import Bounds, PseudoInverse
from mmqp.resolve.mpc import RecedingHorizon, step_lengths
from mmqp.resolve.mpc_model import config_of, predict, state_of, step
from mmqp.resolve.weights import weights
from mmqp.scenario import Scenario
from mmqp.secondary import SECONDARIES
from mmqp.sim import simulate
from mmqp.speed import make_speed_law

#: How far the MPC's first move may be from eq. (11) (OSQP polished, eps 1e-8).
SOLVER_TOLERANCE = 1e-6


def _controller(robot, resolver, path="flower"):
    """A controller on a real path and law, v0 = 0 (tests give their own v0)."""
    scenario = Scenario(path=path, secondary="none")
    track = load_path(path)
    secondary = SECONDARIES.create("none", scenario, robot, track)
    return KinematicController(robot, track, make_speed_law("roc", 0.5), secondary, resolver)


def _states(robot, count, seed):
    """Seeded configurations near the path's start (arm within its ranges)."""
    rng = np.random.default_rng(seed)
    lo, hi = robot.arm_lower, robot.arm_upper
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    for _ in range(count):
        qa = mid + 0.4 * half * rng.uniform(-1, 1, robot.arm_dofs)
        x, y, th = rng.normal(0.0, 0.05, 3)
        yield robot.configuration(x, y, th, qa)


def test_one_tick_horizon_with_identity_weights_is_eq_11(robot):
    """N = 1, W = I: the first move is J⁺b + (I − J⁺J) v0 (no bound active)."""
    mpc = RecedingHorizon(horizon=0.05, steps=1)
    ctrl = _controller(robot, mpc)
    pinv = PseudoInverse(saturate=False)
    rng = np.random.default_rng(17)
    for q in _states(robot, 6, seed=3):
        tick = ctrl.step(q, 0.0)  # a real tick: J, b of eq. (7) at q
        v0 = rng.normal(0.0, 0.3, robot.n)
        mpc.observe(q, tick.s_d, tick.sample)
        v = mpc.solve(tick.J, tick.b, v0).v
        expected = pinv.solve(tick.J, tick.b, v0).v
        assert np.abs(v - expected).max() < SOLVER_TOLERANCE
        assert np.abs(tick.J @ v - tick.b).max() < SOLVER_TOLERANCE


def test_one_tick_horizon_with_energy_weights_is_the_weighted_mirror(paper):
    """N = 1, W = diag(w): the first move is the weighted pseudo-inverse (the qp mirror)."""
    w = weights("energy", paper, paper.actuators())
    mpc = RecedingHorizon(weights=w, horizon=0.05, steps=1)
    ctrl = _controller(paper, mpc)
    rng = np.random.default_rng(23)
    for q in _states(paper, 4, seed=8):
        tick = ctrl.step(q, 0.0)
        v0 = rng.normal(0.0, 0.3, paper.n)
        mpc.observe(q, tick.s_d, tick.sample)
        v = mpc.solve(tick.J, tick.b, v0).v
        expected = PseudoInverse(weights=w, saturate=False).solve(tick.J, tick.b, v0).v
        assert np.abs(v - expected).max() < SOLVER_TOLERANCE


def test_prediction_is_the_linearisation_of_the_real_kinematics(paper):
    """A, B, H, D against the nonlinear step and Pinocchio's h, J: the error is second order."""
    rng = np.random.default_rng(7)
    q = next(_states(paper, 1, seed=11))
    N, n = 6, paper.n
    nominal = rng.normal(0.0, 0.3, (N, n))
    dts = np.full(N, 0.1)
    pred = predict(paper, q, nominal, dts)
    dv = rng.normal(0.0, 1.0, (N, n))
    errors = []
    for eps in (1e-2, 5e-3):
        inputs = nominal + eps * dv
        s, ds = state_of(paper, q), np.zeros(3 + paper.arm_dofs)
        worst = 0.0
        for k in range(N):
            qk = config_of(paper, s)
            h, J = paper.kinematics(qk)
            h_lin = pred.h[k] + pred.H[k] @ ds
            ee_lin = pred.J[k] @ inputs[k] + pred.D[k] @ ds
            worst = max(worst, np.abs(h - h_lin).max(), np.abs(J @ inputs[k] - ee_lin).max())
            worst = max(worst, np.abs(s - pred.states[k] - ds).max())
            ds = pred.A[k] @ ds + pred.B[k] @ (inputs[k] - nominal[k])
            s = step(s, inputs[k], dts[k])
        errors.append(worst)
    assert errors[0] > 1e-9  # the perturbation moved the robot off the nominal
    assert errors[1] < 0.3 * errors[0]  # halving eps quarters a second-order error


def test_step_is_the_exact_arc_to_third_order(paper):
    """The midpoint-heading step agrees with pin.integrate's exact arc to O(dt³)."""
    q = next(_states(paper, 1, seed=5))
    v = np.array([0.5, 0.8, *np.full(paper.arm_dofs, 0.1)])
    gaps = []
    for dt in (0.1, 0.05):
        exact = state_of(paper, paper.integrate(q, v, dt))
        gaps.append(np.abs(step(state_of(paper, q), v, dt) - exact).max())
    assert gaps[1] < gaps[0] / 6


def test_long_horizon_on_a_curved_path_tracks_and_plans_within_the_bounds():
    scenario = Scenario(
        path="flower", resolver="mpc", plant="kinematic", distance=2.5, mpc_horizon=1.5,
        mpc_steps=8, limits=("velocity", "position"),
    )  # fmt: skip
    sim = build(scenario)
    run = simulate(sim)
    pinv = simulate(scenario.replace(resolver="pinv"))
    assert run.summary.status == "completed"
    assert run.summary.max_error < 1e-3 and run.summary.max_error < 2 * pinv.summary.max_error
    mpc = sim.controller.resolver
    pred, plan, robot = mpc.last_prediction, mpc.last_plan, sim.robot
    tol = 1e-6
    assert np.all(np.abs(plan[1:]) <= robot.velocity_limit + tol)
    rollout = pred.states[0].copy()
    for k in range(mpc.steps):
        rollout = step(rollout, plan[k], mpc.dts[k])
        arm = rollout[3:]
        assert np.all(arm >= robot.arm_lower - 1e-3) and np.all(arm <= robot.arm_upper + 1e-3)


def test_first_move_stays_within_this_ticks_bounds():
    """A box that cuts the free first move: the plan's first move keeps it and the task."""
    sim = build(Scenario(path="flower", resolver="mpc", plant="kinematic", mpc_horizon=0.5,
                         mpc_steps=5, limits=("velocity", "position")))  # fmt: skip
    ctrl, q = sim.controller, sim.q0
    free = ctrl.step(q, 0.0).resolution.v
    mpc = ctrl.resolver
    h = sim.robot.fk(q)
    sample = sim.path.nearest_sample(h, 0.0)
    tick = ctrl.step(q, 0.0)
    upper = np.full(sim.robot.n, np.inf)
    upper[2] = free[2] - 0.5 * abs(free[2]) - 1e-3  # joint 1 held below its free value
    bounds = Bounds(np.full(sim.robot.n, -np.inf), upper)
    mpc.observe(q, sample.s, sample)
    v = mpc.solve(tick.J, tick.b, tick.v0, bounds).v
    assert bounds.violation(v) < 1e-7
    assert np.abs(tick.J @ v - tick.b).max() < SOLVER_TOLERANCE
    assert np.abs(v - free).max() > 1e-3  # the box changed the move


def test_mpc_run_from_the_command_line(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["run", "--resolver", "mpc", "--plant", "kinematic", "--distance", "1",
                 "--mpc-horizon", "1", "--mpc-steps", "4", "--out", str(out)])  # fmt: skip
    assert code == 0, capsys.readouterr().err


def test_mpc_from_a_scenario_file(tmp_path, capsys):
    config = tmp_path / "mpc.toml"
    config.write_text(
        '[run]\ndistance = 0.5\n[plant]\nkind = "kinematic"\n'
        '[resolver]\nkind = "mpc"\nmpc_horizon = 1.0\nmpc_steps = 4\nmpc_proximal = 0.0\n'
    )
    code = main(["run", "--config", str(config), "--out", str(tmp_path / "run")])
    assert code == 0, capsys.readouterr().err
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["scenario"]["mpc_steps"] == 4 and summary["scenario"]["mpc_proximal"] == 0.0


@pytest.mark.parametrize(
    ("flags", "word"),
    [
        (["--mpc-steps", "0"], "mpc_steps"),
        (["--mpc-steps", "41"], "mpc_steps"),
        (["--mpc-horizon", "-1"], "mpc_horizon"),
        (["--mpc-horizon", "0.2", "--mpc-steps", "10"], "mpc_horizon"),
        (["--mpc-proximal", "-0.5"], "mpc_proximal"),
    ],
)
def test_bad_mpc_options_give_one_line(flags, word, tmp_path, capsys):
    code = main(["run", "--resolver", "mpc", "--plant", "kinematic", "--distance", "1",
                 "--out", str(tmp_path / "r"), *flags])  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and word in err and "Traceback" not in err


def test_bad_values_in_python():
    with pytest.raises(ConfigError, match="mpc_steps"):
        Scenario(mpc_steps=2.5)
    with pytest.raises(ParameterError, match=r"mpc_horizon = 0\.1 is not accepted"):
        step_lengths(0.1, 4, 0.05)
    assert step_lengths(1.0, 1, 0.05).tolist() == [0.05]
    with pytest.raises(ParameterError, match="needs its controller"):
        RecedingHorizon().solve(np.eye(3, 8), np.zeros(3), np.zeros(8))


def test_bench_section_times_every_tick():
    from mmqp.benchmarks.mpc import measure_mpc
    from mmqp.benchmarks.targets import evaluate_targets

    report = {"mpc": measure_mpc(0.4, paths=("ellipse",))}
    row = report["mpc"]["paths"]["ellipse"]
    assert row["ticks"] >= 10 and 0 < row["median_us"] <= row["p99_us"] <= row["max_us"]
    target = [r for r in evaluate_targets(report) if r["name"].startswith("mpc")]
    assert len(target) == 1 and target[0]["value"] == report["mpc"]["worst_p99_ms"]


@pytest.mark.slow
def test_energy_weighted_plan_does_not_chatter():
    """The proximal term: first moves change tick to tick no more than the per-tick QP's (×2)."""
    base = Scenario(path="flower", speed_law="constant", weights="energy", plant="kinematic",
                    distance=3.0, limits=("velocity", "position"))  # fmt: skip
    change = {}
    for resolver in ("qp", "mpc"):
        run = simulate(base.replace(resolver=resolver))
        change[resolver] = np.abs(np.diff(run["v_c"], axis=0)).mean(axis=0)
    assert np.all(change["mpc"] <= 2 * change["qp"] + 1e-3)
