import csv
import json
import zipfile

import numpy as np
import pytest

from mmqp.errors import RunFileError
from mmqp.files.atomic import atomic_write
from mmqp.results.io import load_run, save_run
from mmqp.scenario import Scenario
from mmqp.sim import simulate


@pytest.fixture(scope="module")
def short_run():
    return simulate(Scenario(distance=2.0))


@pytest.mark.slow
def test_round_trip(tmp_path, short_run):
    save_run(short_run, tmp_path / "r")
    back = load_run(tmp_path / "r")
    assert back.summary == short_run.summary
    assert back.scenario == short_run.scenario
    for key, array in short_run.arrays.items():
        assert np.array_equal(back[key], array), key
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["summary"]["ticks"] == short_run.ticks
    with open(tmp_path / "r" / "run.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert len(rows) == short_run.ticks + 1
    assert rows[0][:3] == ["t_s", "s_d_m", "h_x_m"]
    err = np.linalg.norm(short_run["h_d"] - short_run["h"], axis=1)
    col = rows[0].index("error_m")
    assert float(rows[-1][col]) == pytest.approx(err[-1])


def test_missing_file(tmp_path):
    with pytest.raises(RunFileError, match=r"does not exist"):
        load_run(tmp_path / "nothing.npz")


@pytest.mark.slow
def test_truncated_file(tmp_path, short_run):
    save_run(short_run, tmp_path)
    data = (tmp_path / "run.npz").read_bytes()
    (tmp_path / "run.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(RunFileError, match=r"truncated or corrupt"):
        load_run(tmp_path)


@pytest.mark.slow
def test_other_version(tmp_path, short_run):
    save_run(short_run, tmp_path)
    with np.load(tmp_path / "run.npz") as d:
        arrays = {k: d[k] for k in d.files}
    header = json.loads(str(arrays["__meta__"]))
    header["version"] = 99
    arrays["__meta__"] = np.array(json.dumps(header))
    np.savez(tmp_path / "run.npz", **arrays)
    with pytest.raises(RunFileError, match=r"format version 99; this mmqp reads version 1"):
        load_run(tmp_path)


def test_not_a_run(tmp_path):
    np.savez(tmp_path / "x.npz", a=np.zeros(3))
    with pytest.raises(RunFileError, match=r"is not an mmqp Run"):
        load_run(tmp_path / "x.npz")


def test_atomic_write_keeps_the_old_file_when_writing_fails(tmp_path):
    target = tmp_path / "f.txt"
    target.write_text("old")

    def failing_write():
        with atomic_write(target) as f:
            f.write("new, half written")
            raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        failing_write()
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["f.txt"]


@pytest.mark.slow
def test_npz_is_a_plain_zip(tmp_path, short_run):
    save_run(short_run, tmp_path)
    with zipfile.ZipFile(tmp_path / "run.npz") as z:
        assert "__meta__.npy" in z.namelist()


def test_new_files_are_readable_by_others(tmp_path):
    with atomic_write(tmp_path / "a.txt") as f:
        f.write("x")
    assert (tmp_path / "a.txt").stat().st_mode & 0o777 == 0o644
