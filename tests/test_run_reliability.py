"""Issue 14: nothing lost, nothing silent (outputs, Run files, loaders, nonsense values)."""

import dataclasses
import io as _io
import json
import logging

import numpy as np
import pytest

import mmqp.results.io
from mmqp._entry import main as script_main
from mmqp.build import build
from mmqp.checks import reject
from mmqp.cli import main
from mmqp.config import read_toml
from mmqp.errors import ConfigError, PathError, RunFileError
from mmqp.path.presets import load_path
from mmqp.results.io import load_run, save_run
from mmqp.sanity import MAX_T0, MAX_TICKS
from mmqp.scenario import Scenario
from mmqp.sim import simulate

QUICK = ["--plant", "kinematic", "--distance", "0.3", "--no-progress"]


@pytest.fixture(scope="module")
def run():
    return simulate(Scenario(plant="kinematic", distance=0.3))


def _rewrite(folder, edit_header=None, edit_arrays=None):
    """Rewrite folder/run.npz with its header or arrays changed by hand."""
    with np.load(folder / "run.npz", allow_pickle=False) as data:
        header = json.loads(str(data["__meta__"]))
        arrays = {k: data[k] for k in data.files if k != "__meta__"}
    if edit_header:
        header = edit_header(header)
    if edit_arrays:
        edit_arrays(arrays)
    buffer = _io.BytesIO()
    np.savez(buffer, __meta__=np.array(json.dumps(header)), **arrays)
    (folder / "run.npz").write_bytes(buffer.getvalue())


# 1. Work lost to a late check; Run folders written as a set


def test_out_under_a_file_stops_before_work(tmp_path, capsys, monkeypatch):
    (tmp_path / "file").write_text("x")
    monkeypatch.setattr("mmqp.sim.simulate", lambda *a, **k: pytest.fail("simulated"))
    assert main(["run", *QUICK, "--out", str(tmp_path / "file" / "sub")]) == 2
    err = capsys.readouterr().err
    assert "--out = " in err and "is a file" in err
    assert len(err.strip().splitlines()) == 1


def test_out_being_a_file_stops_before_work(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    assert main(["run", *QUICK, "--out", str(tmp_path / "file")]) == 2
    assert "accepted: a folder (this is a file)" in capsys.readouterr().err


def test_out_holding_other_files_is_refused(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("mine")
    assert main(["run", *QUICK, "--out", str(tmp_path)]) == 2
    assert "notes.txt" in capsys.readouterr().err
    assert (tmp_path / "notes.txt").read_text() == "mine"


def test_view_html_into_a_folder_stops_before_work(tmp_path, capsys):
    pytest.importorskip("viz")
    assert main(["view", str(tmp_path / "missing-run"), "--html", str(tmp_path)]) == 2
    assert "--html = " in capsys.readouterr().err


def test_a_failed_save_goes_to_a_fallback_folder(tmp_path, capsys, monkeypatch):
    real = mmqp.results.io.save_run
    calls = []

    def flaky(run, folder):
        calls.append(folder)
        if len(calls) == 1:
            raise OSError(28, "No space left on device")
        return real(run, folder)

    monkeypatch.setattr(mmqp.results.io, "save_run", flaky)
    assert main(["run", *QUICK, "--out", str(tmp_path / "r")]) == 1
    err = capsys.readouterr().err
    fallback = calls[1]
    assert str(fallback) in err and "No space left" in err
    assert load_run(fallback).ticks > 0


def test_a_crash_between_files_leaves_the_old_run(tmp_path, run, monkeypatch):
    folder = tmp_path / "r"
    save_run(run, folder)
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    shorter = simulate(Scenario(plant="kinematic", distance=0.1))

    def crash(*args, **kwargs):
        raise OSError("simulated crash after run.npz and summary.json")

    monkeypatch.setattr(mmqp.results.io, "_write_csv", crash)
    with pytest.raises(OSError, match="simulated crash"):
        save_run(shorter, folder)
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["r"]  # no stray temp folder
    assert load_run(folder).ticks == run.ticks


def test_saving_over_a_run_replaces_it_as_a_whole(tmp_path, run):
    folder = tmp_path / "r"
    save_run(run, folder)
    (folder / "top_view.png").write_bytes(b"old plot")
    shorter = simulate(Scenario(plant="kinematic", distance=0.1))
    save_run(shorter, folder)
    assert sorted(p.name for p in folder.iterdir()) == ["run.csv", "run.npz", "summary.json"]
    assert load_run(folder).ticks == shorter.ticks
    assert [p.name for p in tmp_path.iterdir()] == ["r"]


# 2. Loaders raise only MmqpError


def test_unknown_header_and_summary_fields_are_ignored_with_a_warning(tmp_path, run, caplog):
    save_run(run, tmp_path)

    def edit(h):
        h["from_the_future"] = 1
        h["summary"]["new_figure"] = 2.0
        return h

    _rewrite(tmp_path, edit)
    with caplog.at_level(logging.WARNING, logger="mmqp.results.io"):
        back = load_run(tmp_path)
    assert back.summary == run.summary
    assert "from_the_future" in caplog.text and "new_figure" in caplog.text


def test_missing_optional_summary_field_is_defaulted(tmp_path, run):
    save_run(run, tmp_path)

    def edit(h):
        del h["summary"]["fallback_ticks"]
        return h

    _rewrite(tmp_path, edit)
    assert load_run(tmp_path).summary.fallback_ticks == 0


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda h: {**h, "summary": {k: v for k, v in h["summary"].items() if k != "ticks"}},
         r"summary has no 'ticks' field"),
        (lambda h: {k: v for k, v in h.items() if k != "scenario"}, r"no 'scenario' field"),
        (lambda h: {**h, "summary": list(h["summary"].values())},
         r"'summary' is a JSON list; accepted: an object"),
        (lambda h: [h], r"header is a JSON list"),
        (lambda h: {**h, "meta": None}, r"'meta' is a JSON NoneType"),
    ],
)  # fmt: skip
def test_corrupt_header_raises_run_file_error_naming_the_field(tmp_path, run, edit, message):
    save_run(run, tmp_path)
    _rewrite(tmp_path, edit)
    with pytest.raises(RunFileError, match=message):
        load_run(tmp_path)


@pytest.mark.parametrize(
    ("key", "bad"),
    [("h", lambda a: a[:, :2]), ("q", lambda a: a[:-1]), ("t", lambda a: a[:, None]),
     ("active", lambda a: a[:, :3])],
)  # fmt: skip
def test_wrong_array_shapes_raise_run_file_error(tmp_path, run, key, bad):
    save_run(run, tmp_path)

    def edit(arrays):
        arrays[key] = bad(arrays[key])

    _rewrite(tmp_path, edit_arrays=edit)
    with pytest.raises(RunFileError, match=rf"array '{key}' has shape"):
        load_run(tmp_path)


def test_view_of_a_corrupt_run_exits_2(tmp_path, run, capsys):
    pytest.importorskip("viz")
    save_run(run, tmp_path)
    _rewrite(tmp_path, lambda h: {**h, "summary": []})
    assert main(["view", str(tmp_path), "--html", str(tmp_path.parent / "v.html")]) == 2
    assert "RunFileError" not in capsys.readouterr().err


def test_config_directory_says_is_a_directory(tmp_path, capsys):
    assert main(["run", "--config", str(tmp_path), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "is a directory" in err and "no such file" not in err
    with pytest.raises(ConfigError, match="is a directory"):
        read_toml(tmp_path)


def test_unknown_path_suffix_names_the_accepted_suffixes(tmp_path):
    with pytest.raises(PathError, match=r"\.csv, \.npy, \.txt") as info:
        load_path(str(tmp_path / "points.json"))
    assert "preset =" not in str(info.value)


def test_reject_formats_numpy_values_plainly():
    text = str(reject("T0", np.float64(0.5), "x"))
    assert text == "T0 = 0.5 is not accepted; accepted: x"
    assert "np." not in str(reject("v", np.array([1.0, 2.0]), "x"))
    assert "np." not in str(reject("k", (np.int64(3),), "x"))


def test_ctrl_c_anywhere_exits_130_in_one_line(monkeypatch, capsys, tmp_path):
    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("mmqp.build.build", interrupt)
    assert main(["run", *QUICK, "--out", str(tmp_path / "r")]) == 130
    assert capsys.readouterr().err.strip() == "mmqp run: interrupted"
    monkeypatch.setattr("mmqp.cli.build_parser", interrupt)
    assert script_main(["run"]) == 130
    assert "Traceback" not in capsys.readouterr().err


# 3. Nonsense refused at build time; a stalled run exits 3


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--T0", "100"], rf"T0 = 100.0 is not accepted; accepted: a number in \(0, {MAX_T0:g}\]"),
        (["--v-max", "1e9"], r"v_max = 1000000000.0 is not accepted; .*forward speed limit"),
        (["--plant", "kinematic", "--T0", "1e-9"], r"about 4e\+11 control ticks"),
        (["--k", "1e300"], rf"more than the {MAX_TICKS:,} accepted"),
        (["--T0", "0.0505"], r"whole number .* internal steps dt = 0.001 s"),
    ],
)
def test_nonsense_is_refused_before_the_run(argv, message, tmp_path, capsys):
    assert main(["run", "--no-progress", *argv, "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    import re

    assert re.search(message, err), err
    assert not (tmp_path / "r").exists()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ellipse", "flower", "sine", "chair", "circle", "line"])
@pytest.mark.parametrize("plant", ["dynamic", "kinematic"])
def test_sanity_limits_accept_the_defaults(name, plant):
    build(Scenario(path=name, plant=plant, distance=1.0))


@pytest.mark.slow
def test_sanity_limits_accept_every_example():
    import glob

    from mmqp.config import compose_scenario

    for file in sorted(glob.glob("examples/*.toml")):
        if "sweep" in file:
            continue
        build(compose_scenario(file, {}))


def test_a_stalled_run_exits_3_naming_the_cause(tmp_path, capsys, monkeypatch, run):
    stalled = dataclasses.replace(run, summary=dataclasses.replace(run.summary, status="stalled"))
    monkeypatch.setattr("mmqp.sim.simulate", lambda *a, **k: stalled)
    code = main(["run", *QUICK, "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert code == 3, err
    assert "stalled at s = " in err and "likely causes" in err
    assert load_run(tmp_path / "r").summary.status == "stalled"
    assert "3    the run stalled" in main_help()


def main_help():
    from mmqp.cli import build_parser

    return build_parser().format_help()
