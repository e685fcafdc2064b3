"""The paper's set-up, calibrated from its own tables: the ROC gain and Table 2's speeds.

The paper prints neither its ROC gain k nor the v_max of experiment 3. Both follow from
its tables by arithmetic on the path (no energy figure enters, so nothing here is tuned
to an energy result):

* **ROC gain.** With the end effector on the path at the desired speed
  v_d(s) = v_max / (1 + k·tanh κ(s)), a run over a distance D takes
  T = ∫₀ᴰ (1 + k·tanh κ(s)) ds / v_max, so the ROC run's time over the constant-speed
  run's is the **time factor** 1 + k·⟨tanh κ⟩ (⟨·⟩: the mean over arc length).
  Table 1 shows 325 s against 190 s (1.71×); :func:`paper_roc_gain` solves
  k = (1.71 − 1)/⟨tanh κ⟩ on Table 1's path and distance (k ≈ 1.63 on the ellipse,
  where k = 1 gives 1.44×).
* **Table 2's speeds.** Its energy over its mean power gives each run's duration
  (101, 140, 123 and 119 s for 32.7, 32.4, 31.9 and 34.1 m); :func:`table2_v_max` is
  the v_max that covers the printed distance in that time, D/T for the constant law
  and D/T times the time factor for the ROC law (with the calibrated k).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..checks import check_choice, check_number
from ..errors import ConfigError
from ..path.path import Path
from ..path.presets import load_path
from .paper_data import (
    PAPER_TABLE1,
    PAPER_TABLE2,
    TABLE1_DISTANCE,
    TABLE1_PATH,
    TABLE2_CONFIGS,
    TABLE2_PATH,
)

__all__ = [
    "ARC_SAMPLES",
    "paper_roc_gain",
    "roc_time_factor",
    "table1_time_ratio",
    "table2_v_max",
]

#: Arc-length samples of the mean ⟨tanh κ⟩ (trapezoid rule over the run's distance).
ARC_SAMPLES = 20001


def table1_time_ratio() -> float:
    """Return Table 1's ROC run time over the run without ROC (325 s / 190 s)."""
    without, with_roc = PAPER_TABLE1
    return float(with_roc["time_s"]) / float(without["time_s"])


def _mean_tanh_curvature(path: Path, distance: float) -> float:
    """⟨tanh κ⟩ over the first ``distance`` metres of the path (closed paths wrap)."""
    d = check_number("distance", distance, 0.0, low_open=True, unit="m", error=ConfigError)
    grid = np.linspace(0.0, d, ARC_SAMPLES)
    s = np.mod(grid, path.length) if path.closed else np.minimum(grid, path.length)
    values = np.tanh(np.interp(s, path.s, path.curvature))
    return float(np.trapezoid(values, grid) / d)


def roc_time_factor(path: Path, k: float, distance: float) -> float:
    """Return T_roc / T_constant = 1 + k·⟨tanh κ⟩ over ``distance`` metres of ``path``.

    Args:
        path: The path.
        k: ROC gain, ≥ 0.
        distance: Distance along the path [m], > 0.
    """
    gain = check_number("k", k, 0.0, error=ConfigError)
    return 1.0 + gain * _mean_tanh_curvature(path, distance)


def paper_roc_gain() -> float:
    """Return the ROC gain k that gives Table 1's time ratio on Table 1's path and distance."""
    mean = _mean_tanh_curvature(load_path(TABLE1_PATH), TABLE1_DISTANCE)
    return (table1_time_ratio() - 1.0) / mean


def table2_v_max(k: float) -> Mapping[str, float]:
    """Return Table 2's configuration key → the v_max its implied duration gives [m/s].

    Args:
        k: The ROC gain of the ROC configurations (:func:`paper_roc_gain`).
    """
    path = load_path(TABLE2_PATH)
    out = {}
    for (key, _, law, _), row in zip(TABLE2_CONFIGS, PAPER_TABLE2, strict=True):
        check_choice("speed law", law, ("constant", "roc"))
        distance, time = float(row["distance_m"]), float(row["time_s"])
        factor = roc_time_factor(path, k, distance) if law == "roc" else 1.0
        out[key] = distance / time * factor
    return out
