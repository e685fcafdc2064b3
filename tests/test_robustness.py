"""Robustness: hostile and broken files fed to every loader and to the CLI.

Seeded, bounded hypothesis mutations of scenario TOML files, sweep specs, path
CSV/NPY files, Run files (their JSON header and their arrays) and URDFs. A
loader may accept a mutant or refuse it with an ``MmqpError`` subclass (one
line); the CLI may succeed or exit 2 with one line on stderr; nothing may raise
anything else or print a traceback.
"""

import io
import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from mmqp.cli import main
from mmqp.cli.run import format_summary
from mmqp.config import load_scenario
from mmqp.errors import MmqpError, RunFileError
from mmqp.experiments.sweep_spec import load_sweep_spec
from mmqp.path import Path as MmqpPath
from mmqp.results.io import load_run, save_run
from mmqp.robot import load_robot, paper_robot_spec
from mmqp.scenario import Scenario
from mmqp.sim import simulate

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"

#: Bounded and seeded: the whole suite stays well under a minute.
FAST = settings(
    max_examples=40,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
SLOWER = settings(FAST, max_examples=12)

#: Fragments that break parsers and validators in interesting ways.
TOKENS = ['"', "'", "[", "]", "[[", "]]", "{", "}", "=", ",", "\n", "#", "\\", "\x00", "-",
          "nan", "inf", "-inf", "1e309", "-1e300", "1e-320", "0", "-1", "true", "[]", "{}",
          '"x"', "é", "\ufeff", "<", ">", "/>", "</", "&", ";", "0x10", "1_0", " ", "\t",
          "\r\n", "../", "/etc/passwd", "9" * 40]  # fmt: skip

#: TOML values of every kind, valid and not, for a key's value.
TOML_VALUES = ["nan", "inf", "-inf", "1e309", "-0.0", "0", "-1", "1e-12", "1e12", "true",
               '""', '"nan"', '"../../x"', "[]", "[1, 2]", '["a", 1]', "{}", "{ a = 1 }",
               "[[1], [2]]", "1979-05-27", '"ellipse"', '"C:\\\\x"', "9" * 30, "0.5"]  # fmt: skip


@st.composite
def mutated(draw, text, tokens=TOKENS):
    """``text`` with a few random edits: cuts, insertions, replacements, truncation."""
    for _ in range(draw(st.integers(1, 4))):
        at = draw(st.integers(0, len(text)))
        kind = draw(st.sampled_from(["insert", "delete", "replace", "truncate", "duplicate"]))
        piece = draw(st.sampled_from(tokens) | st.text(max_size=6))
        end = min(len(text), at + draw(st.integers(1, 12)))
        if kind == "insert":
            text = text[:at] + piece + text[at:]
        elif kind == "delete":
            text = text[:at] + text[end:]
        elif kind == "replace":
            text = text[:at] + piece + text[end:]
        elif kind == "truncate":
            text = text[:at]
        else:
            text = text[:end] + text[at:]
    return text


@st.composite
def revalued(draw, text):
    """``text`` (TOML) with the value of one ``key = value`` line replaced."""
    lines = text.splitlines()
    keyed = [i for i, line in enumerate(lines) if "=" in line and not line.startswith("#")]
    i = draw(st.sampled_from(keyed))
    key = lines[i].split("=", 1)[0]
    lines[i] = f"{key}= {draw(st.sampled_from(TOML_VALUES))}"
    return "\n".join(lines) + "\n"


def assert_refused_cleanly(call):
    """Run ``call``; accept success or an MmqpError with a one-line message."""
    try:
        call()
    except MmqpError as exc:
        message = str(exc)
        assert message and "\n" not in message.strip(), message
        assert "np.float64" not in message and "Traceback" not in message, message


def assert_cli_clean(argv, capsys):
    """Run the CLI in-process: exit 0, 1 or 2, and a refusal is one line without traceback."""
    code = main(argv)
    err = capsys.readouterr().err
    assert code in (0, 1, 2, 3), (code, err)
    if code == 2:
        lines = [line for line in err.splitlines() if line.strip()]
        assert len(lines) == 1 and "error" in lines[0], err
    assert "Traceback" not in err, err


# --------------------------------------------------------------------------- scenarios

SCENARIO_TEXTS = [p.read_text(encoding="utf-8") for p in sorted(EXAMPLES.glob("*.toml"))
                  if "[sweep]" not in p.read_text(encoding="utf-8")]  # fmt: skip


@FAST
@given(data=st.data())
def test_mutated_scenario_files_load_or_are_refused(tmp_path, data):
    base = data.draw(st.sampled_from(SCENARIO_TEXTS))
    text = data.draw(mutated(base) | revalued(base))
    file = tmp_path / "scenario.toml"
    file.write_text(text, encoding="utf-8", errors="surrogatepass")
    assert_refused_cleanly(lambda: load_scenario(file))


@SLOWER
@given(data=st.data())
def test_mutated_scenario_files_given_to_the_cli(tmp_path, data, capsys):
    base = data.draw(st.sampled_from(SCENARIO_TEXTS))
    file = tmp_path / "scenario.toml"
    file.write_text(data.draw(revalued(base)), encoding="utf-8")
    out = tmp_path / "out"
    argv = ["run", "--config", str(file), "--plant", "kinematic", "--distance", "0.05",
            "--no-progress", "--out", str(out)]  # fmt: skip
    assert_cli_clean(argv, capsys)


# --------------------------------------------------------------------------- sweep specs

SWEEP_TEXT = (EXAMPLES / "sweep_gains.toml").read_text(encoding="utf-8")


@FAST
@given(data=st.data())
def test_mutated_sweep_specs_load_or_are_refused(tmp_path, data):
    text = data.draw(mutated(SWEEP_TEXT) | revalued(SWEEP_TEXT))
    file = tmp_path / "spec.toml"
    file.write_text(text, encoding="utf-8", errors="surrogatepass")

    def load_and_expand():
        spec = load_sweep_spec(file)
        for _, _cell in zip(range(50), spec.iter_cells(), strict=False):
            pass

    assert_refused_cleanly(load_and_expand)


# --------------------------------------------------------------------------- path files

CSV_TEXT = "x,y,z\n" + "".join(
    f"{np.cos(a):.6f},{np.sin(a):.6f},0.8\n" for a in np.linspace(0, 6, 25)
)


@FAST
@given(text=mutated(CSV_TEXT, [*TOKENS, "1,2,3", "1 2 3", "1,2", ",,", "e", "1e"]))
def test_mutated_path_csv_files_load_or_are_refused(tmp_path, text):
    file = tmp_path / "path.csv"
    file.write_text(text, encoding="utf-8", errors="surrogatepass")
    assert_refused_cleanly(lambda: MmqpPath.from_file(file))


NPY_DTYPES = st.sampled_from([np.float64, np.float32, np.float16, np.int64, np.int8, np.bool_,
                              np.complex128, np.uint64, "U3", "S2", "M8[s]"])  # fmt: skip


@FAST
@given(array=hnp.arrays(NPY_DTYPES, hnp.array_shapes(min_dims=0, max_dims=3, max_side=12)))
def test_any_npy_array_as_a_path_loads_or_is_refused(tmp_path, array):
    file = tmp_path / "path.npy"
    np.save(file, array)
    assert_refused_cleanly(lambda: MmqpPath.from_file(file))


@FAST
@given(cut=st.integers(0, 400), junk=st.binary(max_size=40))
def test_corrupt_npy_bytes_as_a_path_are_refused(tmp_path, cut, junk):
    buffer = io.BytesIO()
    np.save(buffer, np.random.default_rng(0).normal(size=(20, 3)))
    raw = buffer.getvalue()
    file = tmp_path / "path.npy"
    file.write_bytes(raw[:cut] + junk + raw[cut + len(junk) :])
    assert_refused_cleanly(lambda: MmqpPath.from_file(file))


# --------------------------------------------------------------------------- Run files


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    folder = tmp_path_factory.mktemp("robust") / "run"
    save_run(simulate(Scenario(distance=0.3, plant="kinematic")), folder)
    with np.load(folder / "run.npz", allow_pickle=False) as data:
        header = json.loads(str(data["__meta__"]))
        arrays = {k: data[k] for k in data.files if k != "__meta__"}
    return folder, header, arrays


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=5),
    lambda inner: (
        st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner, max_size=3)
    ),
    max_leaves=6,
)


@st.composite
def header_edit(draw, header):
    """The header with one field of it (or of one of its objects) deleted, added or changed."""
    header = json.loads(json.dumps(header))
    target = header
    part = draw(st.sampled_from([None, "scenario", "summary", "meta"]))
    if part is not None:
        target = header[part]
    key = draw(st.sampled_from(sorted(target)) | st.text(max_size=5))
    if draw(st.booleans()) and key in target:
        del target[key]
    else:
        target[key] = draw(JSON_VALUES)
    return header


@st.composite
def array_edit(draw, arrays):
    arrays = dict(arrays)
    key = draw(st.sampled_from(sorted(arrays)))
    kind = draw(st.sampled_from(["drop", "shape", "dtype", "extra", "nan"]))
    a = arrays[key]
    if kind == "drop":
        del arrays[key]
    elif kind == "shape":
        arrays[key] = a.reshape(-1)[: draw(st.integers(0, a.size))]
    elif kind == "dtype":
        arrays[key] = a.astype(draw(st.sampled_from(["U4", "complex128", "int8", "bool", "f2"])))
    elif kind == "extra":
        arrays[draw(st.text("abcxyz_", min_size=1, max_size=6))] = np.zeros(3)
    else:
        arrays[key] = np.full(a.shape, np.nan) if a.dtype.kind == "f" else a
    return arrays


def write_run(file, header, arrays):
    payload = json.dumps(header, allow_nan=True)
    np.savez(file, __meta__=np.array(payload), **arrays)


@FAST
@given(data=st.data())
def test_mutated_run_files_load_or_are_refused(saved, tmp_path, data):
    _, header, arrays = saved
    if data.draw(st.booleans()):
        header = data.draw(header_edit(header))
    else:
        arrays = data.draw(array_edit(arrays))
    file = tmp_path / "run.npz"
    write_run(file, header, arrays)

    def load_and_report():
        run = load_run(file)  # a Run that loads can be reported
        assert "distance along path" in format_summary(run.summary.to_dict(), "run")

    assert_refused_cleanly(load_and_report)


@FAST
@given(cut=st.integers(0, 5000), junk=st.binary(min_size=1, max_size=64))
def test_corrupt_run_file_bytes_are_refused(saved, tmp_path, cut, junk):
    raw = (saved[0] / "run.npz").read_bytes()
    file = tmp_path / "run.npz"
    file.write_bytes(raw[:cut] + junk + raw[cut + len(junk) :])
    assert_refused_cleanly(lambda: load_run(file))


@SLOWER
@given(data=st.data())
def test_mutated_run_files_given_to_mmqp_view(saved, tmp_path, data, capsys):
    pytest.importorskip("meshcat")
    header = data.draw(header_edit(saved[1]))
    folder = tmp_path / "run"
    folder.mkdir(exist_ok=True)
    write_run(folder / "run.npz", header, saved[2])
    argv = ["view", str(folder), "--strobe", "0", "--boxes", "--html", str(tmp_path / "v.html")]
    assert_cli_clean(argv, capsys)


# --------------------------------------------------------------------------- URDFs

URDF_TEXT = Path(paper_robot_spec().urdf).read_text(encoding="utf-8")


@SLOWER
@given(text=mutated(URDF_TEXT))
def test_mutated_urdfs_load_or_are_refused(tmp_path, text):
    file = tmp_path / "robot.urdf"
    file.write_text(text, encoding="utf-8", errors="surrogatepass")
    spec = paper_robot_spec()
    fields = {**spec.__dict__, "urdf": str(file)}
    assert_refused_cleanly(lambda: load_robot(type(spec)(**fields)))


# --------------------------------------------------------------------------- subprocess


@pytest.mark.parametrize(
    ("content", "argv"),
    [
        ("path = 'ellipse'\n[plant\nkind = 1", ["run", "--config", "{file}"]),
        ("[sweep]\nname = '../x'\nsamples = 1e8\n", ["sweep", "{file}"]),
        ("x,y,z\n1,2\n", ["run", "--path", "{file}", "--plant", "kinematic"]),
        ("PK\x03\x04 not a zip", ["view", "{file}", "--html", "{file}.html"]),
    ],
)
def test_broken_files_exit_2_with_one_line_from_a_real_process(tmp_path, content, argv):
    suffix = {"view": ".npz", "sweep": ".toml"}.get(
        argv[0], ".toml" if "config" in argv else ".csv"
    )
    file = tmp_path / f"input{suffix}"
    file.write_text(content, encoding="utf-8")
    cmd = [sys.executable, "-m", "mmqp.cli", *(a.format(file=file) for a in argv)]
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=120)
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert done.returncode == 2, done.stderr
    assert len(lines) == 1 and "error" in lines[0] and "Traceback" not in done.stderr, lines


def test_a_zip_that_is_not_a_run_is_refused(tmp_path):
    file = tmp_path / "run.npz"
    with zipfile.ZipFile(file, "w") as zf:
        zf.writestr("__meta__.npy", b"\x93NUMPY garbage")
    assert_refused_cleanly(lambda: load_run(file))


@pytest.mark.parametrize(
    ("part", "key", "value", "message"),
    [
        ("summary", "distance", "abc", "summary field 'distance' is \"abc\"; accepted: a number"),
        ("summary", "rms_error", None, "summary field 'rms_error' is null; accepted: a number"),
        ("summary", "ticks", 1.5, "summary field 'ticks' is 1.5; accepted: an integer"),
        ("summary", "status", True, "summary field 'status' is true; accepted: a string"),
        ("summary", "energy", [1], "summary field 'energy' is [1]; accepted: an object or null"),
        ("summary", "energy", {"energy": 1.0}, "the energy summary has no 'energy_regen_bound'"),
    ],
)
def test_summary_fields_of_the_wrong_type_are_refused_by_name(
    saved, tmp_path, part, key, value, message
):
    header = json.loads(json.dumps(saved[1]))
    header[part][key] = value
    write_run(tmp_path / "run.npz", header, saved[2])
    with pytest.raises(RunFileError) as caught:
        load_run(tmp_path / "run.npz")
    assert message in str(caught.value)
