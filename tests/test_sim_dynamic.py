"""Runs on the dynamic plant: metered, bookkept, switchable, and failing loudly."""

import json

import numpy as np
import pytest

from mmqp.cli import main
from mmqp.errors import SimulationError
from mmqp.scenario import Scenario
from mmqp.sim import simulate


@pytest.fixture(scope="module")
def run():
    return simulate(Scenario(distance=6.0))


@pytest.mark.slow
def test_the_dynamic_run_is_metered_and_its_books_balance(run):
    energy = run.summary.energy
    T0 = run.scenario["T0"]
    # the tick means of the bus power add up to the meter's integral
    assert np.sum(run["bus_power"]) * T0 == pytest.approx(energy["energy"], rel=1e-9)
    assert run["energy"][-1] == pytest.approx(energy["energy"], rel=1e-12)
    assert np.all(np.diff(run["energy"]) >= 0)
    assert sum(energy["by_term"].values()) == pytest.approx(energy["energy"], rel=1e-9)
    assert energy["energy_regen_bound"] <= energy["energy"]
    assert energy["mean_current"] == pytest.approx(
        energy["charge"] / run.summary.duration, rel=1e-9
    )
    assert energy["energy_per_metre"] == pytest.approx(energy["energy"] / energy["distance"])
    assert run["bus_current"].shape == (run.ticks, len(run.meta["actuators"]))


@pytest.mark.slow
def test_the_dynamic_robot_still_follows_the_path(run):
    assert run.summary.rms_error < 5e-3
    assert run.summary.velocity_rms_error > 0  # the plant does not track perfectly
    assert run.meta["kind"] == "dynamic"


@pytest.mark.slow
def test_compensation_is_switchable(run):
    assert np.array_equal(run["v_ref"], run["v_c"])  # off by default: v_ref = v_c
    on = simulate(Scenario(distance=2.0, compensation=True))
    assert not np.allclose(on["v_ref"], on["v_c"])


@pytest.mark.slow
def test_a_diverging_plant_stops_naming_the_tick_and_keeps_the_run(tmp_path):
    with pytest.raises(
        SimulationError, match=r"tick \d+ \(t = .* s\): the plant state is not finite"
    ) as e:
        simulate(Scenario(distance=2.0, disturbance=1e9))
    assert e.value.run is not None and e.value.run.ticks >= 1
    assert e.value.run.summary.status == "failed"
    code = main(["run", "--distance", "2", "--disturbance", "1e9", "--out", str(tmp_path),
                 "--no-progress"])  # fmt: skip
    assert code == 1
    saved = json.loads((tmp_path / "summary.json").read_text())
    assert saved["summary"]["status"] == "failed"


@pytest.mark.slow
def test_regeneration_lowers_the_energy():
    plain = simulate(Scenario(distance=2.0))
    regen = simulate(Scenario(distance=2.0, regeneration=1.0))
    assert regen.summary.energy["energy"] <= plain.summary.energy["energy"]
    assert regen.summary.energy["energy"] == pytest.approx(
        plain.summary.energy["energy_regen_bound"], rel=1e-9
    )


@pytest.mark.slow
def test_cli_prints_the_energy(tmp_path, capsys):
    assert main(["run", "--distance", "2", "--out", str(tmp_path), "--no-progress"]) == 0
    out = capsys.readouterr().out
    for word in ("energy", "charge", "mean current", "mean power", "energy per metre"):
        assert word in out
