"""The energy speed law: power-model fit, optimal profile, caps, cache and a dynamic run."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mmqp.cli import main
from mmqp.errors import MmqpError, ParameterError
from mmqp.path import Path
from mmqp.path.presets import preset
from mmqp.scenario import Scenario
from mmqp.speed import SPEED_LAWS
from mmqp.speed.energy.ident import cache_key
from mmqp.speed.energy.law import curve_caps, energy_law, platform_curvature
from mmqp.speed.energy.model import (
    IdentificationError,
    PowerSample,
    SpeedPowerModel,
    fit_power_model,
)
from mmqp.speed.energy.profile import DEFAULT_SPEED_STEPS, MIN_SPEED, optimal_profile

# The coefficients measured on the paper robot (issue 12), before the new ground default.
KNOWN = SpeedPowerModel(p0=44.9, c1=122.4, c2=90.5, d1=30.0, d2=15.0)


def _samples(model: SpeedPowerModel, noise: float, seed: int) -> list[PowerSample]:
    rng = np.random.default_rng(seed)
    out = []
    for g in (0.0, 0.5, 0.8):
        for v in (0.2, 0.35, 0.5, 0.65):
            p = float(model.power(v, g)) + noise * rng.standard_normal()
            out.append(PowerSample(v, g, p))
    return out


def test_fit_recovers_known_coefficients():
    fit = fit_power_model(_samples(KNOWN, 0.0, 0), mass=12.0)
    got = fit.model.to_dict()
    for key, want in KNOWN.to_dict().items():
        if key != "mass":
            assert got[key] == pytest.approx(want, rel=1e-8, abs=1e-8)
    assert fit.model.mass == 12.0
    assert fit.rms_residual < 1e-9


def test_fit_with_noise_reports_its_residual():
    fit = fit_power_model(_samples(KNOWN, 0.5, 1))
    assert 0.2 < fit.rms_residual < 1.0
    assert fit.model.p0 == pytest.approx(KNOWN.p0, abs=3.0)
    assert fit.model.cruise_speed() == pytest.approx(KNOWN.cruise_speed(), rel=0.1)


def test_fit_without_excitation_is_one_clear_error():
    flat = [PowerSample(0.5, g, 100.0) for g in (0.0, 0.5, 0.8)]
    with pytest.raises(IdentificationError, match="too little excitation"):
        fit_power_model(flat)
    with pytest.raises(IdentificationError, match="is not accepted"):
        fit_power_model([PowerSample(0.0, 0.0, 1.0)] * 6)


def _straight(length: float, cap: float, model: SpeedPowerModel, a_max: float = 0.5):
    s = np.array([0.0, length])
    return optimal_profile(model, s, np.zeros(2), np.full(2, cap), a_max=a_max)


@pytest.mark.parametrize("cap", [1.5, 0.5])
def test_straight_line_reaches_the_analytic_optimum(cap):
    model = SpeedPowerModel(p0=44.9, c1=122.4, c2=90.5)
    best = math.sqrt(model.p0 / model.c2)  # 0.704 m/s
    profile = _straight(20.0, cap, model)
    grid_step = (cap - MIN_SPEED) / (DEFAULT_SPEED_STEPS - 1)
    want = min(best, cap)
    assert np.all(np.abs(profile.v - want) <= grid_step + 1e-12)
    assert np.all(profile.v <= cap + 1e-12)


def test_turning_loss_lowers_the_cruise_speed():
    model = SpeedPowerModel(p0=40.0, c1=100.0, c2=80.0, d2=60.0)
    assert model.cruise_speed(1.0) == pytest.approx(math.sqrt(40.0 / 140.0))
    s = np.array([0.0, 30.0])
    profile = optimal_profile(model, s, np.full(2, 1.0), np.full(2, 2.0), a_max=1.0)
    grid_step = (2.0 - MIN_SPEED) / (DEFAULT_SPEED_STEPS - 1)
    assert np.all(np.abs(profile.v - model.cruise_speed(1.0)) <= grid_step)


@given(st.integers(0, 10_000), st.floats(0.05, 1.0))
def test_profile_obeys_caps_and_acceleration_and_beats_constant(seed, a_max):
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 6.0, 25)
    curvature = np.abs(rng.normal(0.0, 1.0, s.size))
    cap = rng.uniform(0.2, 0.9, s.size)
    model = SpeedPowerModel(p0=45.0, c1=120.0, c2=90.0, d1=20.0, d2=30.0, mass=60.0)
    p = optimal_profile(model, s, curvature, cap, a_max=a_max, step=0.1, speed_steps=24)
    assert np.all(p.v <= p.cap + 1e-12)
    ds = p.s[1] - p.s[0]
    accel = np.diff(p.v**2) / (2.0 * ds)
    assert np.all(np.abs(accel) <= a_max * (1 + 1e-9))
    # Any feasible constant speed (the slowest grid speed below every cap) costs more.
    grid = np.linspace(MIN_SPEED, p.cap.max(), 24)
    v_const = grid[grid <= p.cap.min()].max()
    g_mid = 0.5 * (np.interp(p.s, s, curvature)[1:] + np.interp(p.s, s, curvature)[:-1])
    const_energy = float(np.sum(model.power(v_const, g_mid) / v_const * ds))
    assert p.energy <= const_energy + 1e-9


def test_closed_profile_is_continuous_round_the_lap():
    model = SpeedPowerModel(p0=45.0, c1=120.0, c2=90.0, d2=200.0, mass=60.0)
    s = np.linspace(0.0, 10.0, 101)
    curvature = np.where((s > 4.0) & (s < 5.0), 2.0, 0.0)
    p = optimal_profile(model, s, curvature, np.full(s.size, 1.0), a_max=0.2, closed=True)
    ds = p.s[1] - p.s[0]
    wrap = (p.v[0] ** 2 - p.v[-1] ** 2) / (2 * ds)
    assert abs(wrap) <= 0.2 * (1 + 1e-9)
    assert p.v[np.searchsorted(p.s, 4.5)] < p.v[0] - 0.3  # slower in the tight curve


def test_infeasible_profile_is_a_parameter_error():
    model = SpeedPowerModel(p0=45.0, c1=120.0, c2=90.0)
    with pytest.raises(ParameterError, match="is not accepted"):
        optimal_profile(model, np.array([0.0, 1.0]), np.zeros(2), np.full(2, 0.001), a_max=1.0)


def test_curve_caps_follow_the_outer_wheel(paper, caplog):
    u_max, w_max = paper.velocity_limit[:2]
    caps = curve_caps(paper, np.array([0.0, 1.0]), 10.0)
    assert caps[0] == pytest.approx(u_max)
    # At the cap the outer wheel turns at its limit: u + ω·t/2 = u_max with ω = Γ·u.
    assert caps[1] + caps[1] * 1.0 * (u_max / w_max) == pytest.approx(u_max)
    assert "caps it there" in caplog.text


def test_law_reads_the_profile_at_progress(paper):
    model = SpeedPowerModel(p0=45.0, c1=120.0, c2=90.0, d2=100.0, mass=60.0)
    circle = np.linspace(0, 2 * np.pi, 300, endpoint=False)
    pts = np.column_stack((3 + 2 * np.cos(circle), 3 + np.sin(circle), np.full(300, 0.6)))
    path = Path(pts, closed=True)
    law = energy_law(model, paper, path, 0.6)
    assert law.at(0.3, 0.0) == pytest.approx(law.at(0.3 + path.length, 0.0))
    assert max(law.profile.v) <= 0.6 + 1e-12


def test_platform_curvature_averages_tight_bends():
    circle = preset("circle")
    _, g = platform_curvature(circle)
    assert np.allclose(g, 0.5, rtol=1e-3)  # constant curvature is unchanged
    chair = preset("chair")  # fillets of 0.25 m: the path's curvature reaches 4 1/m
    s, g = platform_curvature(chair)
    assert np.max(np.abs(chair.curvature_xy)) > 3.5
    assert np.max(g) < 2.5
    # The average keeps the total turning: six 90° corners (five convex, one reflex).
    assert np.trapezoid(g, s) == pytest.approx(3 * np.pi, rel=0.02)


def test_cache_key_follows_the_ground_model(paper):
    a = Scenario(speed_law="energy")
    assert cache_key(a, paper) == cache_key(a.replace(v_max=0.3, path="flower"), paper)
    assert cache_key(a, paper) != cache_key(a.replace(ground="slip"), paper)


def test_energy_is_registered():
    assert "energy" in SPEED_LAWS.names()


@pytest.mark.slow
def test_dynamic_run_with_a_cached_model_completes(tmp_path, monkeypatch, paper):
    """`mmqp run --speed-law energy` on the ellipse, the model read from its cache."""
    monkeypatch.setenv("MMQP_CACHE_DIR", str(tmp_path / "cache"))
    scenario = Scenario(speed_law="energy", distance=3.0, v_max=0.5)
    folder = tmp_path / "cache" / "energy-law"
    folder.mkdir(parents=True)
    model = SpeedPowerModel(p0=10.0, c1=120.0, c2=90.0, mass=60.0)  # cruise at 1/3 m/s
    still = {"e0": 0.0, "e1": 0.0, "e2": 0.0, "e3": 0.0}  # no error: the budget never binds
    error = {"rms": still, "max": still, "rms_residual": 0.0, "max_residual": 0.0, "samples": 0}
    record = {
        "model": model.to_dict(),
        "rms_residual": 0.0,
        "max_residual": 0.0,
        "samples": 0,
        "error": error,
    }
    (folder / f"{cache_key(scenario, paper)}.json").write_text(json.dumps(record))
    out = tmp_path / "run"
    code = main(
        ["run", "--speed-law", "energy", "--distance", "3", "--out", str(out), "--no-progress"]
    )
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())["summary"]
    assert summary["status"] == "completed"
    assert summary["distance"] >= 2.9
    # The run moved at the cached model's cruise speed, not at v_max.
    mean_speed = summary["distance"] / summary["duration"]
    assert abs(mean_speed - model.cruise_speed()) < 0.03


def test_identification_failure_is_an_mmqp_error():
    assert issubclass(IdentificationError, MmqpError)


def test_a_kinematic_scenario_is_identified_on_the_metered_plant():
    """The power model needs the meter: `--plant kinematic --speed-law energy` used to fail."""
    from mmqp.robot import load_robot
    from mmqp.scenario import Scenario
    from mmqp.speed.energy.ident import cache_key, identification_scenario

    robot = load_robot("paper")
    kinematic = Scenario(plant="kinematic", resolver="mpc", mpc_speed="vmax")
    trial = identification_scenario(kinematic)
    assert (trial.plant, trial.mpc_speed) == ("dynamic", "law")
    assert cache_key(kinematic, robot) == cache_key(Scenario(resolver="mpc"), robot)
    assert cache_key(kinematic, robot) != cache_key(Scenario(resolver="qp"), robot)
