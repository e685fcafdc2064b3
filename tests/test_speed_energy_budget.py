"""The energy law's tracking-error budget: the error model's fit, the cap, the option, a run."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mmqp.build import build
from mmqp.cli import main
from mmqp.config import load_scenario
from mmqp.errors import ConfigError
from mmqp.path.presets import load_path
from mmqp.scenario import Scenario
from mmqp.sim import simulate
from mmqp.speed.energy.budget import BudgetError, budget_cap, paper_error, predicted_rms
from mmqp.speed.energy.error import (
    ErrorFit,
    ErrorModel,
    ErrorSample,
    error_features,
    fit_error_model,
)
from mmqp.speed.energy.ident import cache_key, identify_all
from mmqp.speed.energy.law import energy_law, platform_curvature
from mmqp.speed.energy.model import IdentificationError, SpeedPowerModel

# Coefficients of the order identified on the paper robot (docs/energy-law.md).
KNOWN = ErrorModel(e0=2e-5, e1=1e-4, e2=3e-3, e3=6e-5)
FIT = ErrorFit(KNOWN, KNOWN, 5e-5, 1e-4, 20)
POWER = SpeedPowerModel(p0=43.7, c1=64.6, c2=134.7, d1=10.3, d2=-5.6, mass=23.4)


def _samples(model: ErrorModel, noise: float, seed: int) -> list[ErrorSample]:
    rng = np.random.default_rng(seed)
    out = []
    for g, dg in ((0.0, 0.0), (0.5, 0.0), (0.8, 0.0), (0.85, 1.55), (1.45, 4.5)):
        for v in (0.2, 0.35, 0.5, 0.65):
            e = float(model.error(v, g, dg))
            out.append(ErrorSample(v, g, dg, e + noise * rng.standard_normal(), 2.0 * e))
    return out


def test_fit_recovers_known_coefficients():
    fit = fit_error_model(_samples(KNOWN, 0.0, 0))
    for key, want in KNOWN.to_dict().items():
        assert fit.rms.to_dict()[key] == pytest.approx(want, rel=1e-8, abs=1e-12)
        assert fit.max.to_dict()[key] == pytest.approx(2.0 * want, rel=1e-8, abs=1e-12)
    assert fit.rms_residual < 1e-12
    assert fit.samples == 20


def test_fit_with_noise_reports_its_residual():
    fit = fit_error_model(_samples(KNOWN, 5e-5, 1))
    assert 2e-5 < fit.rms_residual < 1e-4
    assert fit.max_residual >= fit.rms_residual


def test_fit_without_excitation_is_one_clear_error():
    line = [s for s in _samples(KNOWN, 0.0, 0) if s.curvature == 0.0]
    with pytest.raises(IdentificationError) as info:
        fit_error_model(line)
    assert "\n" not in str(info.value)
    assert "is not accepted; accepted:" in str(info.value)


@given(
    st.floats(1e-5, 5e-3),
    st.floats(0.0, 4.0),
    st.floats(0.0, 20.0),
)
def test_speed_cap_meets_the_budget(budget, g, dg):
    cap = KNOWN.speed_cap(budget, np.array([g]), np.array([dg]), 0.7)[0]
    if KNOWN.error(0.0, g, dg) > budget:
        assert cap == 0.0
    elif cap < 0.7:
        assert float(KNOWN.error(cap, g, dg)) == pytest.approx(budget, rel=1e-6)
    else:
        assert float(KNOWN.error(0.7, g, dg)) <= budget


def test_features_of_a_circle_are_its_curvature_and_zero_rate():
    t = np.linspace(0.0, 2.0 * np.pi, 400, endpoint=False)
    s = 2.0 * t
    grid, g, dg = error_features(s, np.full_like(s, 0.5), closed=True)
    assert grid[-1] == pytest.approx(4.0 * np.pi, rel=1e-12)
    assert np.allclose(g, 0.5) and np.allclose(dg, 0.0, atol=1e-12)


@pytest.fixture
def flower():
    return load_path("flower")


def _profiles(paper, path, budget):
    free = energy_law(POWER, paper, path, 0.5)
    law = energy_law(POWER, paper, path, 0.5, error=FIT, budget=budget, k=1.0)
    return free, law


def test_no_budget_leaves_the_law_unchanged(paper, flower):
    free, none = _profiles(paper, flower, None)
    _, loose = _profiles(paper, flower, 1.0)  # a metre: never binds
    for law in (none, loose):
        np.testing.assert_allclose(law.profile.v, free.profile.v, rtol=0, atol=1e-12)


def test_the_profile_respects_the_budget_cap(paper, flower):
    budget = 3e-4
    free, law = _profiles(paper, flower, budget)
    s, _ = platform_curvature(flower)
    cap = budget_cap(FIT, flower, s, np.interp(s, free.profile.s, free.profile.v), budget,
                     v_max=0.5, k=1.0)  # fmt: skip
    assert cap.min() < 0.45  # the budget binds somewhere on the flower
    assert np.all(law.profile.v <= np.interp(law.profile.s, s, cap) + 1e-9)
    assert np.all(law.profile.v <= law.profile.cap + 1e-12)
    assert law.profile.energy > free.profile.energy  # slower costs energy here


def test_paper_budget_holds_the_paper_laws_predicted_rms(paper, flower):
    free, law = _profiles(paper, flower, "paper")
    s, g, dg = error_features(flower.s, flower.curvature, flower.closed)
    target = paper_error(KNOWN, flower, 0.5, 1.0)
    v_free, v_law = (np.interp(s, p.profile.s, p.profile.v) for p in (free, law))
    assert predicted_rms(KNOWN, s, v_free, g, dg) > target  # unbudgeted: above the paper law's
    assert predicted_rms(KNOWN, s, v_law, g, dg) <= target * (1.0 + 1e-3)


@pytest.mark.parametrize("budget", [1e-6, 4e-5])  # below e(MIN_SPEED); below the residual
def test_an_impossible_budget_is_one_line(paper, flower, budget):
    with pytest.raises(BudgetError) as info:
        _profiles(paper, flower, budget)
    assert "\n" not in str(info.value)
    assert str(info.value).startswith(f"error_budget = {budget:g} is not accepted; accepted:")


def test_an_impossible_budget_exits_2(capsys, tmp_path, monkeypatch, paper):
    """From the CLI, with the models read from a cache written here (nothing identified)."""
    monkeypatch.setenv("MMQP_CACHE_DIR", str(tmp_path / "cache"))
    folder = tmp_path / "cache" / "energy-law"
    folder.mkdir(parents=True)
    error = {"rms": KNOWN.to_dict(), "max": KNOWN.to_dict(), "rms_residual": 5e-5,
             "max_residual": 1e-4, "samples": 20}  # fmt: skip
    record = {"model": POWER.to_dict(), "rms_residual": 0.0, "max_residual": 0.0,
              "samples": 12, "error": error}  # fmt: skip
    (folder / f"{cache_key(Scenario(), paper)}.json").write_text(json.dumps(record))
    code = main(["run", "--path", "flower", "--speed-law", "energy", "--error-budget", "1e-9",
                 "--distance", "1", "--no-progress"])  # fmt: skip
    assert code == 2
    err = capsys.readouterr().err
    assert "error_budget = 1e-09 is not accepted; accepted: at least 5e-05 m" in err


@pytest.mark.parametrize("value", [-1.0, 0.0, "roc", True])
def test_bad_option_values_are_one_line(value):
    with pytest.raises(ConfigError) as info:
        Scenario(error_budget=value)
    assert "\n" not in str(info.value)
    assert 'or "paper"' in str(info.value)


def test_option_words_and_numbers():
    assert Scenario().error_budget == "paper"
    assert Scenario(error_budget="none").error_budget is None
    assert Scenario(error_budget=0.001).error_budget == 0.001


@pytest.mark.parametrize(
    ("text", "want"), [('"paper"', "paper"), ('"none"', None), ("0.0004", 0.0004)]
)
def test_toml_takes_the_budget_in_the_speed_table(tmp_path, text, want):
    file = tmp_path / "run.toml"
    file.write_text(f'[speed]\nlaw = "energy"\nerror_budget = {text}\n')
    assert load_scenario(file).error_budget == want


def test_toml_rejects_a_bad_budget_in_one_line(tmp_path):
    file = tmp_path / "run.toml"
    file.write_text('[speed]\nerror_budget = "roc"\n')
    with pytest.raises(ConfigError) as info:
        load_scenario(file)
    assert "\n" not in str(info.value) and "error_budget" in str(info.value)


def test_cli_rejects_a_bad_budget(capsys):
    with pytest.raises(SystemExit) as info:
        main(["run", "--speed-law", "energy", "--error-budget", "tight", "--distance", "1"])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].endswith("a number, none or paper")


@pytest.mark.slow
def test_a_run_keeps_within_its_budget(tmp_path, monkeypatch, paper):
    """Identify, run the flower with a budget, measure the error against it."""
    monkeypatch.setenv("MMQP_CACHE_DIR", str(tmp_path / "cache"))
    budget = 4e-4
    base = Scenario(path="flower", speed_law="energy", v_max=0.5, distance=8.0)
    fit = identify_all(base, paper)
    runs = {b: simulate(build(base.replace(error_budget=b), robot=paper)) for b in (None, budget)}
    errors = {}
    for b, run in runs.items():
        keep = np.asarray(run["s_d"]) >= 2.0  # after the start from rest (not in the model)
        err = np.linalg.norm(np.asarray(run["h_d"]) - np.asarray(run["h"]), axis=1)[keep]
        errors[b] = float(np.sqrt(np.mean(err**2)))
    assert errors[None] > budget  # the budget binds
    assert errors[budget] <= budget + 2.0 * fit.error.rms_residual
