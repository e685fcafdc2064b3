"""The online energy law: its recursive fit, its prior, its re-planning and a dynamic run."""

from __future__ import annotations

import logging

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mmqp.actuators.param_sets import parameter_table
from mmqp.cli import main
from mmqp.errors import ConfigError, ParameterError
from mmqp.path import Path
from mmqp.scenario import Scenario
from mmqp.speed import SPEED_LAWS
from mmqp.speed.energy.law import energy_law
from mmqp.speed.energy.model import FIT_TERMS, SpeedPowerModel
from mmqp.speed.energy.online import OnlineEnergySpeed, prior_std, regressors
from mmqp.speed.energy.prior import Prior, table_model
from mmqp.speed.energy.profile import optimal_profile
from mmqp.speed.energy.rls import RecursiveFit

KNOWN = SpeedPowerModel(p0=44.9, c1=122.4, c2=90.5, d1=30.0, d2=15.0)


def _theta(model: SpeedPowerModel) -> np.ndarray:
    return np.array([getattr(model, name) for name in FIT_TERMS])


def _excited(rng: np.random.Generator, n: int) -> np.ndarray:
    """(n, 5) regressors at random speeds 0.1-0.7 m/s and curvatures 0, 0.5, 1 1/m."""
    v = rng.uniform(0.1, 0.7, n)
    g = rng.choice([0.0, 0.5, 1.0], n)
    return regressors(v, g)


def _fit(prior: np.ndarray, forgetting: float, noise: float = 0.5) -> RecursiveFit:
    return RecursiveFit(
        prior, prior_std(SpeedPowerModel(*prior)), forgetting=forgetting, noise=noise
    )


def test_rls_converges_to_the_true_coefficients():
    rng = np.random.default_rng(1)
    truth = _theta(KNOWN)
    fit = _fit(0.6 * truth, forgetting=1.0)
    phi = _excited(rng, 3000)
    y = phi @ truth + 0.5 * rng.standard_normal(phi.shape[0])
    for row, value in zip(phi, y, strict=True):
        fit.update(row, value)
    # The batch least-squares answer on the same data is within the noise of the truth.
    batch = np.linalg.lstsq(phi, y, rcond=None)[0]
    assert np.allclose(fit.theta, batch, rtol=0.0, atol=0.05 * np.abs(truth).max())
    assert np.allclose(fit.theta, truth, rtol=0.05, atol=1.0)


def test_forgetting_tracks_a_step_in_p0():
    rng = np.random.default_rng(2)
    truth = _theta(KNOWN)
    stepped = truth + np.array([20.0, 0.0, 0.0, 0.0, 0.0])
    forgetful, stubborn = _fit(truth, 0.95), _fit(truth, 1.0)
    for model, n in ((truth, 600), (stepped, 300)):
        phi = _excited(rng, n)
        y = phi @ model + 0.5 * rng.standard_normal(n)
        for row, value in zip(phi, y, strict=True):
            forgetful.update(row, value)
            stubborn.update(row, value)
    assert abs(forgetful.theta[0] - stepped[0]) < 1.5
    # Without forgetting the old data hold the estimate well short of the step.
    assert abs(stubborn.theta[0] - stepped[0]) > 4.0


def test_unexcited_directions_keep_the_prior_and_the_covariance_stays_bounded():
    """A constant speed on a straight line, forgetting 0.9 for 5000 windows: no wind-up."""
    rng = np.random.default_rng(3)
    prior = _theta(KNOWN)
    fit = _fit(prior, forgetting=0.9)
    phi = regressors(np.array([0.5]), np.array([0.0]))[0]
    truth = prior + np.array([8.0, -10.0, 12.0, 5.0, 5.0])
    for _ in range(5000):
        fit.update(phi, float(phi @ truth) + 0.5 * rng.standard_normal())
    theta = fit.theta
    assert np.all(np.isfinite(theta))
    # The one excited direction matches the data ...
    assert abs(phi @ theta - phi @ truth) < 1.0
    # ... and the covariance never exceeds the prior's (S + R0 >= R0).
    std = prior_std(KNOWN)
    scaled = fit.covariance / np.outer(std, std)
    assert np.linalg.eigvalsh(scaled).max() <= 1.0 + 1e-9
    # The turning terms, never excited, stay exactly at the prior.
    assert np.allclose(theta[3:], prior[3:], atol=1e-9)
    assert fit.unexcited() == 4


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    n=st.integers(1, 40),
    forgetting=st.floats(0.5, 1.0),
    rank=st.integers(1, 4),
)
def test_estimate_moves_only_in_excited_directions(seed, n, forgetting, rank):
    """For u with S u = 0: uᵀ R0 (θ − θ0) = 0, and the covariance stays below R0⁻¹."""
    rng = np.random.default_rng(seed)
    prior = _theta(KNOWN)
    std = prior_std(KNOWN)
    fit = RecursiveFit(prior, std, forgetting=forgetting, noise=1.0)
    basis = rng.standard_normal((rank, 5))
    for _ in range(n):
        fit.update(rng.standard_normal(rank) @ basis, float(rng.normal(100.0, 30.0)))
    null = np.linalg.svd(basis)[2][rank:]  # directions the data never touched
    info0 = np.diag(1.0 / std**2)
    assert np.allclose(null @ info0 @ (fit.theta - prior), 0.0, atol=1e-6)
    scaled = fit.covariance / np.outer(std, std)
    assert np.linalg.eigvalsh(scaled).max() <= 1.0 + 1e-9


def test_rls_rejects_bad_settings_in_one_line():
    prior = _theta(KNOWN)
    with pytest.raises(ParameterError, match=r"forgetting = 1.5 is not accepted"):
        RecursiveFit(prior, prior_std(KNOWN), forgetting=1.5, noise=1.0)
    with pytest.raises(ParameterError, match="prior_std"):
        RecursiveFit(prior, np.zeros(5), forgetting=0.9, noise=1.0)
    fit = RecursiveFit(prior, prior_std(KNOWN), forgetting=0.9, noise=1.0)
    assert np.array_equal(fit.update(np.full(5, np.nan), 1.0), prior)  # skipped


def test_profile_can_start_at_a_given_speed():
    model = SpeedPowerModel(p0=44.9, c1=122.4, c2=90.5)
    s = np.array([0.0, 6.0])
    profile = optimal_profile(model, s, np.zeros(2), np.full(2, 1.0), a_max=0.25, v_start=0.2)
    assert abs(profile.v[0] - 0.2) < 0.01
    assert abs(profile.v[-1] - model.cruise_speed()) < 0.02  # then it speeds up to cruise


def test_table_estimate_is_the_drive_motors_power_on_a_line(paper):
    table = parameter_table(paper.actuators(), "default")
    mass = 30.0
    model = table_model(table, mass)
    v = 0.4
    kappa = 1.0 / (table.wheel_radius * table.chain_ratio)
    want = table.electronics_power + table.bus_voltage * sum(
        a.standby_current for a in table.actuators
    )
    for role in ("drive-left", "drive-right"):
        m = table.by_role(role)
        omega = kappa * v
        load = 0.5 * table.rolling_resistance * mass * 9.80665 * table.wheel_radius
        torque = load * table.chain_ratio + m.coulomb_friction + m.viscous_friction * omega
        current = torque / m.k_t
        want += (m.resistance * current**2 + m.k_e * omega * current) / table.drive_efficiency
    assert float(model.power(v, 0.0)) == pytest.approx(want, rel=1e-12)
    assert model.d1 == model.d2 == 0.0 and model.mass == mass


def _line(length: float) -> Path:
    x = np.linspace(0.0, length, 200)
    return Path(np.column_stack((3.0 + x, np.full_like(x, 3.0), np.full_like(x, 0.6))))


def test_law_on_a_straight_line_logs_the_missing_excitation_once(paper, caplog):
    """Fed a constant speed on a line by a plant of another p0: it adapts, re-plans, logs once."""
    path = _line(40.0)
    base = energy_law(KNOWN, paper, path, 0.73)
    law = OnlineEnergySpeed(base, Prior(KNOWN, "table", "default"), paper, path, 0.95)
    plant = SpeedPowerModel(KNOWN.p0 - 25.0, KNOWN.c1, KNOWN.c2)
    rng = np.random.default_rng(4)
    s, v = 0.0, 0.45
    with caplog.at_level(logging.INFO, logger="mmqp.speed.energy.online"):
        while s < 30.0:
            law.observe(s, v, 0.0, float(plant.power(v, 0.0)) + 0.5 * rng.standard_normal())
            s += v * 0.05
    notes = [r for r in caplog.records if "not excited" in r.getMessage()]
    assert len(notes) == 1
    assert np.all(np.isfinite(_theta(law.model)))
    assert float(law.model.power(v, 0.0)) == pytest.approx(float(plant.power(v, 0.0)), abs=1.0)
    assert law.replans >= 1
    # The plan ahead cruises at the new model's optimum, no longer at the prior's (capped).
    ahead = law.at(s + 2.0, 0.0)
    assert ahead == pytest.approx(min(law.model.cruise_speed(), 0.73), abs=0.01)
    assert abs(ahead - base.at(s + 2.0, 0.0)) > 0.02


def test_energy_online_is_registered():
    assert "energy-online" in SPEED_LAWS.names()


@pytest.mark.slow
def test_energy_online_runs_from_the_cli(tmp_path):
    out = tmp_path / "run"
    argv = ["run", "--speed-law", "energy-online", "--online-prior", "table", "--distance", "2"]
    assert main([*argv, "--forgetting", "0.95", "--out", str(out), "--no-progress"]) == 0
    assert (out / "summary.json").exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--forgetting", "1.5"], "forgetting = 1.5 is not accepted; accepted:"),
        (["--forgetting", "0.1"], "forgetting = 0.1 is not accepted; accepted:"),
        (["--online-prior", "guess"], "online_prior = 'guess' is not accepted; accepted:"),
        (["--prior-params", "nope"], "is not accepted; accepted:"),
    ],
)
def test_bad_option_values_exit_2_in_one_line(argv, message, capsys, tmp_path):
    code = main(["run", "--speed-law", "energy-online", *argv, "--out", str(tmp_path / "x")])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert message in err
    assert "Traceback" not in err and len(err.splitlines()) == 1


def test_bad_option_values_from_python_are_config_errors():
    with pytest.raises(ConfigError, match="forgetting"):
        Scenario(forgetting=2.0)
    with pytest.raises(ConfigError, match="online_prior"):
        Scenario(online_prior="best")


@pytest.mark.slow
def test_run_adapts_toward_the_plants_own_identification(paper):
    """Prior: the `default` set's identification; plant: `paper-fit`. 15 m of the flower."""
    from mmqp.build import build
    from mmqp.sim import simulate
    from mmqp.speed.energy.ident import identify

    scenario = Scenario(
        path="flower", speed_law="energy-online", v_max=0.7, distance=15.0,
        params="paper-fit", prior_params="default", online_prior="ident",
    )  # fmt: skip
    own = _theta(identify(scenario, paper).model)
    sim = build(scenario)
    law = sim.controller.speed_law
    assert law.prior.source == "ident" and law.prior.params == "default"
    run = simulate(sim)
    assert run.summary.status == "completed"
    prior, final = _theta(law.prior.model), _theta(law.model)
    std = prior_std(law.prior.model)  # the fit's own metric (the prior's deviations)
    assert np.linalg.norm((final - own) / std) < np.linalg.norm((prior - own) / std)
    # Along the directions the run excited, a third of the gap is gone: the ratio is 0.635
    # on every machine variant of tests/test_golden.py (it ranged from 0.50 to 0.88
    # between machines while the start posture depended on round-off).
    excited = law.fit.excited_directions()
    assert excited.shape[0] >= 1
    gap_before = np.linalg.norm(excited @ ((prior - own) / std))
    assert np.linalg.norm(excited @ ((final - own) / std)) < 0.7 * gap_before
    # Where the run drove (0.5-0.6 m/s), the modelled power moved to the plant's.
    truth = SpeedPowerModel(*own)
    v = np.linspace(0.5, 0.6, 5)
    before = np.abs(law.prior.model.power(v, 0.3) - truth.power(v, 0.3)).max()
    after = np.abs(law.model.power(v, 0.3) - truth.power(v, 0.3)).max()
    assert after < 0.5 * before
