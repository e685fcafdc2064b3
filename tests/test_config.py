"""Scenario files: both layouts, every kind of bad input named clearly, `run --config`."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from mmqp.cli import main
from mmqp.config import (
    SCENARIO_KEYS,
    SECTIONS,
    load_scenario,
    load_scenario_fields,
    scenario_from_toml,
)
from mmqp.errors import ConfigError
from mmqp.experiments.sweep import load_sweep_spec
from mmqp.scenario import Scenario

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def write(tmp_path, text, name="scenario.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# ---------------------------------------------------------------- the four kinds of error


def test_malformed_toml_names_the_file_line_and_column(tmp_path):
    path = write(tmp_path, '# a scenario\n[speed]\nlaw = "roc\nv_max = 0.3\n')
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    message = str(info.value)
    assert message.startswith(f"{path}:3:")
    assert "malformed TOML" in message


def test_unknown_keys_are_named_with_the_accepted_ones(tmp_path):
    flat = write(tmp_path, "v_max = 0.3\nvmax = 0.4\n", "flat.toml")
    with pytest.raises(ConfigError) as info:
        load_scenario(flat)
    message = str(info.value)
    assert message.startswith(f"{flat}:2: key 'vmax' is not accepted; accepted: robot")
    for key in SCENARIO_KEYS:
        assert key in message
    table = write(tmp_path, '[speed]\nlaw = "roc"\nlaww = "constant"\n', "table.toml")
    with pytest.raises(
        ConfigError, match=re.escape(f"{table}:3: [speed] key 'laww' is not accepted")
    ) as info:
        load_scenario(table)
    assert "accepted in [speed]: law, v_max, k" in str(info.value)
    bad_table = write(tmp_path, '[sped]\nlaw = "roc"\n', "bad_table.toml")
    with pytest.raises(ConfigError, match=r":1: table \[sped\] is not accepted") as info:
        load_scenario(bad_table)
    for section in SECTIONS:
        assert section in str(info.value)


def test_wrong_types_name_the_key_the_value_and_what_is_accepted(tmp_path):
    cases = [
        ('v_max = "fast"\n', "1: v_max = 'fast' is not accepted; accepted: a number > 0 [m/s]"),
        (
            "[resolver]\nslack = 1\n",
            "2: [resolver] slack = 1 is not accepted; accepted: true or false",
        ),
        (
            "[controller]\ngains = [0.5, 0.5]\n",
            "2: [controller] gains = [0.5, 0.5] is not accepted; accepted: a list of 3 numbers",
        ),
        (
            "[plant]\nseed = 1.5\n",
            "2: [plant] seed = 1.5 is not accepted; accepted: an integer >= 0",
        ),
        (
            "[speed]\nlaw = 3\n",
            "2: [speed] law = 3 is not accepted; accepted: one of constant, roc",
        ),
        ("limits = 3\n", "1: limits = 3 is not accepted; accepted: a list of any of velocity"),
    ]
    for n, (text, expected) in enumerate(cases):
        path = write(tmp_path, text, f"case{n}.toml")
        with pytest.raises(ConfigError) as info:
            load_scenario(path)
        assert str(info.value).startswith(f"{path}:{expected}"), str(info.value)


def test_out_of_range_values_name_the_key_and_the_accepted_range(tmp_path):
    cases = [
        (
            "[speed]\nv_max = -0.3\n",
            "2: [speed] v_max = -0.3 is not accepted; accepted: a number > 0 [m/s]",
        ),
        (
            "regeneration = 1.5\n",
            "1: regeneration = 1.5 is not accepted; accepted: a number in [0, 1]",
        ),
        ('resolver = "lsq"\n', "1: resolver = 'lsq' is not accepted; accepted: one of pinv, qp"),
        (
            '[resolver]\nlimits = ["velocity", "speed"]\n',
            "2: [resolver] limits = ['velocity', 'speed'] is not accepted; accepted: a list of",
        ),
        (
            "[run]\ndistance = 0.0\n",
            "2: [run] distance = 0.0 is not accepted; accepted: a number > 0 [m] or",
        ),
        (
            "[controller]\ngains = [0.5, 1.2, 0.5]\n",
            "2: [controller] gains = [0.5, 1.2, 0.5] is not accepted; accepted: a list of 3",
        ),
    ]
    for n, (text, expected) in enumerate(cases):
        path = write(tmp_path, text, f"range{n}.toml")
        with pytest.raises(ConfigError) as info:
            load_scenario(path)
        assert str(info.value).startswith(f"{path}:{expected}"), str(info.value)


# ---------------------------------------------------------------- layouts and values


def test_flat_and_table_layouts_give_the_same_scenario(tmp_path):
    flat = write(
        tmp_path,
        'robot = "paper"\npath = "flower"\nspeed_law = "constant"\nv_max = 0.3\nk = 2.0\n'
        'distance = 12.0\nT0 = 0.04\ngains = [0.4, 0.5, 0.6]\nresolver = "qp"\n'
        'weights = "platform"\nlimits = ["velocity"]\nslack = true\nplant = "kinematic"\n'
        "seed = 3\n",
        "flat.toml",
    )
    table = write(
        tmp_path,
        '[robot]\nname = "paper"\n[path]\npreset = "flower"\n[run]\ndistance = 12.0\n'
        '[speed]\nlaw = "constant"\nv_max = 0.3\nk = 2.0\n[controller]\nT0 = 0.04\n'
        'gains = [0.4, 0.5, 0.6]\n[resolver]\nkind = "qp"\nweights = "platform"\n'
        'limits = ["velocity"]\nslack = true\n[plant]\nkind = "kinematic"\nseed = 3\n',
        "table.toml",
    )
    expected = Scenario(
        path="flower", speed_law="constant", v_max=0.3, k=2.0, distance=12.0, T0=0.04,
        gains=(0.4, 0.5, 0.6), resolver="qp", weights="platform", limits=("velocity",),
        slack=True, plant="kinematic", seed=3,
    )  # fmt: skip
    assert load_scenario(flat) == expected
    assert load_scenario(table) == expected
    mixed = scenario_from_toml('v_max = 0.3\n[resolver]\nkind = "qp"\n')
    assert (mixed.v_max, mixed.resolver) == (0.3, "qp")


def test_a_field_given_twice_is_refused(tmp_path):
    path = write(tmp_path, 'speed_law = "roc"\n[speed]\nlaw = "constant"\n')
    with pytest.raises(
        ConfigError, match=r":3: \[speed\] law sets 'speed_law', already set by speed_law"
    ):
        load_scenario(path)


def test_none_clears_distance_and_limits(tmp_path):
    path = write(
        tmp_path, '[run]\ndistance = "none"\nduration = 20.0\n[resolver]\nlimits = "none"\n'
    )
    scenario = load_scenario(path)
    assert scenario.distance is None and scenario.duration == 20.0 and scenario.limits == ()
    assert load_scenario_fields(path) == {"distance": None, "duration": 20.0, "limits": ()}


def test_a_path_file_is_found_beside_the_toml_file(tmp_path):
    t = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    points = np.column_stack([3 + 2 * np.cos(t), 3 + 2 * np.sin(t), np.full_like(t, 0.6)])
    np.savetxt(tmp_path / "ring.csv", points, delimiter=",")
    path = write(tmp_path, '[path]\nfile = "ring.csv"\n')
    assert load_scenario(path).path == str(tmp_path / "ring.csv")
    assert load_scenario(write(tmp_path, 'path = "circle"\n', "p.toml")).path == "circle"


def test_every_shipped_example_loads():
    files = sorted(EXAMPLES.glob("*.toml"))
    assert len(files) >= 5
    for file in files:
        if "[sweep]" in file.read_text():
            assert len(load_sweep_spec(file).cells()) > 1, file
        else:
            assert isinstance(load_scenario(file), Scenario), file


# ---------------------------------------------------------------- mmqp run --config


def test_run_config_typed_flags_override_the_file_and_only_those(tmp_path, capsys):
    config = write(
        tmp_path,
        'path = "circle"\nv_max = 0.3\nk = 2.0\ndistance = 1.0\n[plant]\nkind = "kinematic"\n',
    )
    out = tmp_path / "run"
    # --k 1.0 is the default value: typed, it still wins over the file's 2.0
    code = main(["run", "--config", str(config), "--k", "1.0", "--out", str(out), "--no-progress"])
    assert code == 0
    scenario = json.loads((out / "summary.json").read_text())["scenario"]
    assert scenario["k"] == 1.0  # typed
    assert scenario["v_max"] == 0.3  # from the file, not the default 0.5
    assert scenario["path"] == "circle" and scenario["plant"] == "kinematic"
    assert "circle" in capsys.readouterr().out


def test_run_config_errors_exit_with_the_message(tmp_path, capsys):
    config = write(tmp_path, "[speed]\nv_max = -1\n")
    assert main(["run", "--config", str(config), "--no-progress"]) == 2
    assert f"{config}:2: [speed] v_max = -1" in capsys.readouterr().err
