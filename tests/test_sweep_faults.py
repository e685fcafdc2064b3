"""Faults of the sweep machinery: orphans after a kill, bad addresses, keys, limits."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from mmqp.experiments.sweep import load_sweep_spec

psutil = pytest.importorskip("psutil")

#: 12 short kinematic cells, slow enough to kill the sweep in the middle.
SPEC = """\
[sweep]
name = "faults"

[base]
plant = "kinematic"
path = "circle"
distance = 2.5

[grid]
k = [0.25, 0.5, 1.0, 2.0]
v_max = [0.3, 0.4, 0.5]
"""


def _alive(pids):
    alive = []
    for pid in pids:
        try:
            if psutil.Process(pid).status() != psutil.STATUS_ZOMBIE:
                alive.append(pid)
        except psutil.NoSuchProcess:
            pass
    return alive


@pytest.mark.slow
def test_sigkilled_coordinator_takes_its_workers_and_tracker_with_it(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC, encoding="utf-8")
    out = tmp_path / "out"
    command = [sys.executable, "-m", "mmqp.cli", "sweep", str(spec), "--out", str(out),
               "--workers", "2", "--no-progress"]  # fmt: skip
    proc = subprocess.Popen(
        command, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    results = out / "results.jsonl"
    coordinator = psutil.Process(proc.pid)
    children = []
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline:
            children = coordinator.children(recursive=True)
            if len(children) >= 2 and results.is_file() and results.read_bytes().count(b"\n"):
                break
            assert proc.poll() is None, "the sweep ended before it could be killed"
            time.sleep(0.02)
        else:
            pytest.fail("no row and no workers within 120 s")
        children = coordinator.children(recursive=True)
        os.kill(proc.pid, signal.SIGKILL)  # the coordinator only, not its group
        proc.wait()
        pids = [c.pid for c in children]
        stop = time.monotonic() + 5
        while _alive(pids) and time.monotonic() < stop:
            time.sleep(0.05)
        survivors = _alive(pids)
    finally:
        os.killpg(proc.pid, signal.SIGKILL) if _alive([proc.pid]) else None
        for pid in _alive([c.pid for c in children]):
            os.kill(pid, signal.SIGKILL)
    assert survivors == [], f"children outlived the coordinator: {survivors}"
    before = results.read_text().splitlines()
    assert 1 <= len(before) < 12
    resumed = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    assert f"({12 - len(before)} run now, {len(before)} already on disk" in resumed.stdout
    after = results.read_text().splitlines()
    assert after[: len(before)] == before  # kept byte for byte
    keys = [json.loads(line)["key"] for line in after]
    assert sorted(keys) == sorted(c.key for c in load_sweep_spec(spec).cells())


#: A middle process that starts a watched grandchild (polling only, no prctl), prints
#: its pid and waits to be killed.
_MIDDLE = """\
import os, subprocess, sys, time
child = subprocess.Popen([sys.executable, "-c", sys.argv[1], str(os.getpid())])
print(child.pid, flush=True)
time.sleep(60)
"""

_WATCHED = """\
import sys
from mmqp.experiments import lifeline
lifeline._poll(int(sys.argv[1]), 0.05)
"""


def test_the_polling_fallback_ends_a_worker_whose_parent_died():
    middle = subprocess.Popen(
        [sys.executable, "-c", _MIDDLE, _WATCHED], stdout=subprocess.PIPE, text=True
    )
    grandchild = int(middle.stdout.readline())
    try:
        assert _alive([grandchild])
        middle.kill()
        middle.wait()
        stop = time.monotonic() + 5
        while _alive([grandchild]) and time.monotonic() < stop:
            time.sleep(0.05)
        assert not _alive([grandchild])
    finally:
        for pid in _alive([grandchild]):
            os.kill(pid, signal.SIGKILL)
        middle.stdout.close()


def test_parent_death_signal_is_set_on_linux():
    from mmqp.experiments.lifeline import parent_death_signal

    code = "from mmqp.experiments.lifeline import parent_death_signal as p; print(p())"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.stdout.strip() == str(sys.platform.startswith("linux"))
    assert callable(parent_death_signal)


# ---------------------------------------------------------------- scheduler addresses


@pytest.mark.parametrize(
    "address",
    ["not-an-address", "tcp://127.0.0.1", "tcp://:8786", "http://h:1", "tcp://h:0", "tcp://h:x"],
)
def test_a_scheduler_that_is_no_address_is_refused_in_one_line(tmp_path, capsys, address):
    from mmqp.cli import main

    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC, encoding="utf-8")
    code = main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--scheduler", address])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1
    assert f"--scheduler = {address!r} is not accepted; accepted: a Dask scheduler" in err
    assert not (tmp_path / "o" / "results.jsonl").exists()
    assert main(["compare", "--quick", "--scheduler", address]) == 2


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:8786", "tls://[::1]:1", "inproc://x/1"])
def test_scheduler_addresses_that_are_accepted(address):
    from mmqp.experiments.runner import check_scheduler_address

    assert check_scheduler_address(address) == address


def test_a_scheduler_that_does_not_answer_times_out_in_one_line(monkeypatch):
    pytest.importorskip("distributed")
    from mmqp.experiments import runner

    monkeypatch.setattr(runner, "DASK_CONNECT_TIMEOUT", 1.0)
    start = time.monotonic()
    with pytest.raises(runner.SweepError, match="cannot reach the Dask scheduler") as info:
        list(runner.run_cells([({"plant": "kinematic"}, None)], scheduler="tcp://127.0.0.1:1"))
    assert time.monotonic() - start < 20
    assert "\n" not in str(info.value)


# ---------------------------------------------------------------- keys, names, limits

_CSV_SPEC = """\
[base]
plant = "kinematic"
distance = 1.0
[grid]
path = ["line.csv"]
k = [0.5, 1.0]
"""


def _line_csv(folder, length=3.0):
    import numpy as np

    folder.mkdir(parents=True, exist_ok=True)
    points = np.column_stack([np.linspace(0, length, 40), np.zeros(40), np.full(40, 0.8)])
    np.savetxt(folder / "line.csv", points, delimiter=",")


def test_cells_are_keyed_by_the_bytes_of_their_path_file(tmp_path):
    for name in ("a", "b"):
        _line_csv(tmp_path / name)
        (tmp_path / name / "spec.toml").write_text(_CSV_SPEC, encoding="utf-8")
    a = [c.key for c in load_sweep_spec(tmp_path / "a" / "spec.toml").cells()]
    b = [c.key for c in load_sweep_spec(tmp_path / "b" / "spec.toml").cells()]
    assert a == b  # the same file in another folder: the same cells
    _line_csv(tmp_path / "b", length=2.0)  # edited: other bytes, other cells
    os.utime(tmp_path / "b" / "line.csv", ns=(1, 1))
    edited = [c.key for c in load_sweep_spec(tmp_path / "b" / "spec.toml").cells()]
    assert not set(edited) & set(a)


def test_the_key_version_is_2():
    from mmqp.experiments.keys import KEY_VERSION

    assert KEY_VERSION == 2


@pytest.mark.parametrize("name", ["../escape", "/tmp/abs", "..", "a/b", ""])
def test_a_sweep_name_that_leaves_the_sweeps_folder_is_refused(tmp_path, capsys, name):
    from mmqp.cli import main

    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC.replace('name = "faults"', f"name = {name!r}"), encoding="utf-8")
    assert main(["sweep", str(spec)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert f"name = {name!r} is not accepted; accepted: a folder name inside sweeps/" in err


def test_a_missing_path_file_is_reported_before_any_cell_runs(tmp_path, capsys):
    from mmqp.cli import main

    spec = tmp_path / "spec.toml"
    spec.write_text(_CSV_SPEC.replace("line.csv", "missing.csv"), encoding="utf-8")
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "path = 'missing.csv' is not accepted; accepted: a path preset name" in err
    assert not out.exists()
    base = tmp_path / "base.toml"
    base.write_text('[base]\npath = "gone.npy"\n[grid]\nk = [1.0]\n', encoding="utf-8")
    assert main(["sweep", str(base), "--out", str(out)]) == 2
    assert "path = " in capsys.readouterr().err and not out.exists()


def test_a_spec_over_max_cells_is_refused_before_anything_is_built(tmp_path, monkeypatch):
    from mmqp.errors import ConfigError
    from mmqp.experiments import sweep_spec

    def no_expansion(*args, **kwargs):  # pragma: no cover - the point is it is not called
        raise AssertionError("expanded")

    monkeypatch.setattr(sweep_spec.SweepSpec, "iter_cells", no_expansion)
    spec = tmp_path / "big.toml"
    spec.write_text(
        "[sweep]\nsamples = 100000000\n[base]\nplant = 'kinematic'\n"
        "[grid]\nk = [0.5, 1.0]\n[random]\nv_max = { uniform = [0.3, 0.5] }\n",
        encoding="utf-8",
    )
    with pytest.raises(ConfigError) as info:
        load_sweep_spec(spec)
    message = str(info.value)
    assert "cells = 200000000 is not accepted; accepted: at most MAX_CELLS = 100000" in message
    assert sweep_spec.MAX_CELLS == 100_000


def test_cells_are_expanded_lazily(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC, encoding="utf-8")
    loaded = load_sweep_spec(spec)
    lazy = loaded.iter_cells()
    first = next(lazy)
    assert first.index == 0 and loaded.cell_count == 12
    assert [c.key for c in loaded.cells()] == [first.key] + [c.key for c in lazy]


@pytest.mark.slow
def test_mmqp_sweep_exits_1_when_a_cell_failed(tmp_path):
    import numpy as np

    from mmqp.cli import main

    high = np.column_stack([np.linspace(0, 5, 50), np.zeros(50), np.full(50, 3.0)])
    np.savetxt(tmp_path / "high.csv", high, delimiter=",")
    spec = tmp_path / "spec.toml"
    spec.write_text(
        '[base]\nplant = "kinematic"\ndistance = 1.0\n[grid]\npath = ["circle", "high.csv"]\n',
        encoding="utf-8",
    )
    args = ["sweep", str(spec), "--out", str(tmp_path / "out"), "--workers", "1", "--no-progress"]
    assert main(args) == 1
    assert main(args) == 1  # resumed: the failed cell is kept, still reported
