"""The posture cache: a cached q_dm equals a fresh search bit for bit, keys separate searches."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mmqp.errors import UnreachablePathError
from mmqp.secondary import max_manipulability_posture, search_posture
from mmqp.secondary.posture_cache import CACHE_OFF, cache_folder, cached_posture, posture_key

SETTINGS = {"weight": 1.0}


def _height(robot):
    low, high = robot.height_range()
    return float(low + 0.5 * (high - low))


def _refuse():
    raise AssertionError("the search ran although its result was cached")


def test_cached_posture_equals_a_fresh_search_bit_for_bit(robot, tmp_path):
    environ = {"MMQP_CACHE_DIR": str(tmp_path)}
    height = _height(robot)
    fresh = search_posture(robot, height)
    stored = cached_posture(robot, height, 0, SETTINGS, lambda: fresh, environ)
    read = cached_posture(robot, height, 0, SETTINGS, _refuse, environ)
    assert read.tobytes() == fresh.tobytes() == stored.tobytes()
    assert len(list((tmp_path / "postures").glob("*.json"))) == 1


def test_max_manipulability_posture_reads_the_session_cache(paper, posture_cache):
    first = max_manipulability_posture(paper, 0.61)
    again = max_manipulability_posture(paper, 0.61)
    assert again.tobytes() == first.tobytes() == search_posture(paper, 0.61).tobytes()
    assert any((posture_cache / "postures").glob("*.json"))


def test_the_key_separates_robots_heights_seeds_and_settings(robots):
    paper, tiago = robots["paper"], robots["tiago"]
    base = posture_key(paper, 0.6, 0, SETTINGS)
    assert base == posture_key(paper.copy(), 0.6, 0, dict(SETTINGS))
    others = {
        posture_key(tiago, 0.6, 0, SETTINGS),
        posture_key(paper, float(np.nextafter(0.6, 1.0)), 0, SETTINGS),
        posture_key(paper, 0.6, 1, SETTINGS),
        posture_key(paper, 0.6, 0, {"weight": 1.0 + 1e-15}),
    }
    assert base not in others and len(others) == 4


def test_cache_off_always_searches(paper, tmp_path):
    calls = []

    def search():
        calls.append(1)
        return np.zeros(paper.arm_dofs)

    environ = {"MMQP_CACHE_DIR": CACHE_OFF}
    assert cache_folder(environ) is None
    for _ in range(2):
        cached_posture(paper, 0.6, 0, SETTINGS, search, environ)
    assert len(calls) == 2


def test_default_folder_follows_xdg(tmp_path):
    assert cache_folder({"XDG_CACHE_HOME": str(tmp_path)}) == tmp_path / "mmqp" / "postures"


def test_a_damaged_entry_is_searched_again_and_replaced(paper, tmp_path):
    environ = {"MMQP_CACHE_DIR": str(tmp_path)}
    entry = tmp_path / "postures" / f"{posture_key(paper, 0.6, 0, SETTINGS)}.json"
    entry.parent.mkdir(parents=True)
    entry.write_text("[1.0, 2.0")
    posture = np.linspace(0.1, 0.6, paper.arm_dofs)
    assert np.array_equal(
        cached_posture(paper, 0.6, 0, SETTINGS, lambda: posture, environ), posture
    )
    assert json.loads(entry.read_text()) == posture.tolist()


def test_an_unwritable_folder_only_costs_the_search(paper, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    environ = {"MMQP_CACHE_DIR": str(blocker)}
    posture = np.linspace(0.1, 0.6, paper.arm_dofs)
    assert np.array_equal(
        cached_posture(paper, 0.6, 0, SETTINGS, lambda: posture, environ), posture
    )


def test_an_unreachable_height_is_not_cached(paper, posture_cache):
    before = set((posture_cache / "postures").glob("*.json"))
    with pytest.raises(UnreachablePathError):
        max_manipulability_posture(paper, 5.0)
    assert set((posture_cache / "postures").glob("*.json")) == before
