"""Behaviour unchanged, on any machine: the quick matrices give the recorded numbers.

``tests/data/golden_quick.json`` was recorded with ``tools/record_golden.py``
(``mmqp compare --quick`` and ``mmqp paper --quick``). Every summary field of
every Run must equal it (solve times, which measure the machine, excepted):

* to :data:`RELATIVE` (1e-9) of its value, or, for a field of a Run's energy
  summary, to :data:`ENERGY_FLOOR` (1e-9) of the Run's total energy: a term of
  a few 1e-14 J (a joint's unrecovered braking) is the round-off residue of a
  budget of 900 J, and its relative change says nothing;
* for the receding-horizon cells (``…-mpc``), to :data:`MPC_RELATIVE` (1e-7) of
  its value or of the Run's energy: their horizon QP has a condition number of
  about 1e7 (its slack weight ρ = 1e6 against the energy weighting), so a
  rounding difference of 1e-16 in its data is a few 1e-9 in its answer, which
  the closed loop carries to 3e-8 of some figures (measured across the
  variants below).

The same figures must come out on another machine. This one imitates others
(:data:`MACHINE_VARIANTS`): other OpenBLAS kernels (older instruction sets
than any x86-64 machine that runs the default one has), one and two BLAS
threads, and numba compiling for a generic x86-64 CPU instead of this one.
Each variant runs with an empty cache, so that it searches its own postures
and identifies its own models. The largest change measured across them,
before the q_dm search was polished (docs/reproducibility.md), was 53 % of a
cell's energy; after, 6e-11 of it outside the mpc cells and 1.4e-9 inside.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from helpers.tools import load_tool

ROOT = Path(__file__).resolve().parents[1]
RELATIVE = 1e-9
#: Floor of an energy-summary field, as a fraction of its Run's total energy.
ENERGY_FLOOR = 1e-9
#: Tolerance of the receding-horizon cells (module docstring).
MPC_RELATIVE = 1e-7
#: The floor under which a field counts as zero [in its own unit].
ABSOLUTE = 1e-15

#: Environments that imitate other machines: name -> variables set over this one's.
MACHINE_VARIANTS = {
    "as-is": {},
    "sandybridge-2-threads": {
        "OPENBLAS_CORETYPE": "Sandybridge", "OPENBLAS_NUM_THREADS": "2", "OMP_NUM_THREADS": "2",
    },
    "nehalem-generic-numba": {"OPENBLAS_CORETYPE": "Nehalem", "NUMBA_CPU_NAME": "generic"},
    "prescott-1-thread": {"OPENBLAS_CORETYPE": "Prescott", "OPENBLAS_NUM_THREADS": "1"},
}  # fmt: skip


def _recorder():
    return load_tool("record_golden")


def _close(expected: float, actual: float, relative: float, floor: float) -> bool:
    return math.isclose(expected, actual, rel_tol=relative, abs_tol=max(ABSOLUTE, floor))


def _differences(expected, actual, where: str, relative: float, floor: float) -> list[str]:
    if isinstance(expected, dict) and isinstance(actual, dict):
        out = []
        for key in sorted(set(expected) | set(actual)):
            if key not in actual or key not in expected:
                out.append(f"{where}.{key}: only in {'golden' if key in expected else 'new'}")
                continue
            out += _differences(expected[key], actual[key], f"{where}.{key}", relative, floor)
        return out
    if isinstance(expected, list) and isinstance(actual, list) and len(expected) == len(actual):
        out = []
        for i, (e, a) in enumerate(zip(expected, actual, strict=True)):
            out += _differences(e, a, f"{where}[{i}]", relative, floor)
        return out
    if isinstance(expected, float) and isinstance(actual, (int, float)):
        if _close(expected, actual, relative, floor):
            return []
        return [f"{where}: golden {expected!r}, now {actual!r}"]
    return [] if expected == actual else [f"{where}: golden {expected!r}, now {actual!r}"]


def differences(golden: dict, actual: dict) -> list[str]:
    """Every field of ``actual`` that is not ``golden``'s within the module's tolerances."""
    out = []
    for command in sorted(set(golden) | set(actual)):
        runs, now = golden.get(command, {}), actual.get(command, {})
        for run in sorted(set(runs) | set(now)):
            if run not in runs or run not in now:
                out.append(f"{command}/{run}: only in {'golden' if run in runs else 'new'}")
                continue
            relative = MPC_RELATIVE if run.endswith("-mpc") else RELATIVE
            expected, got = runs[run], now[run]
            energy = (expected.get("energy") or {}).get("energy") or 0.0
            for key in sorted(set(expected) | set(got)):
                floor = relative * abs(energy) if key == "energy" else 0.0
                where = f"{command}/{run}.{key}"
                if key not in expected or key not in got:
                    out.append(f"{where}: only in {'golden' if key in expected else 'new'}")
                    continue
                out += _differences(expected[key], got[key], where, relative, floor)
    return out


def _kernel_runs_here(env: dict[str, str]) -> bool:
    """Whether this CPU runs the variant's BLAS kernel (a probe process survives it)."""
    probe = "import numpy as np; a = np.ones((64, 64)); print(float((a @ a).sum()))"
    proc = subprocess.run(
        [sys.executable, "-c", probe], env={**os.environ, **env}, capture_output=True, text=True
    )
    return proc.returncode == 0 and proc.stdout.strip() == str(64.0**3)


@pytest.mark.slow
@pytest.mark.parametrize("variant", list(MACHINE_VARIANTS))
def test_quick_matrices_unchanged(variant, tmp_path):
    env = {**MACHINE_VARIANTS[variant], "MMQP_CACHE_DIR": str(tmp_path / "cache")}
    if not _kernel_runs_here(env):
        pytest.skip(f"this CPU does not run the BLAS kernel of variant {variant!r}")
    recorder = _recorder()
    golden = json.loads(recorder.GOLDEN.read_text())
    actual = recorder.run_all(str(Path(sys.executable).with_name("mmqp")), env)
    diffs = differences(golden, actual)
    assert not diffs, f"{len(diffs)} fields differ:\n" + "\n".join(diffs[:20])


def test_a_changed_figure_is_caught():
    golden = {"compare": {"runs/a-pinv": {"rms_error": 1.0, "energy": {"energy": 900.0,
              "by_term": {"braking": 3e-14, "copper": 10.0}}}}}  # fmt: skip
    same = json.loads(json.dumps(golden))
    same["compare"]["runs/a-pinv"]["energy"]["by_term"]["braking"] = 6e-14  # round-off of 900 J
    assert differences(golden, same) == []
    moved = json.loads(json.dumps(golden))
    moved["compare"]["runs/a-pinv"]["energy"]["by_term"]["copper"] = 10.0 + 1e-5
    assert differences(golden, moved) == [
        "compare/runs/a-pinv.energy.by_term.copper: golden 10.0, now 10.00001"
    ]
    moved["compare"]["runs/a-pinv"]["rms_error"] = 1.0 + 1e-8
    assert len(differences(golden, moved)) == 2
