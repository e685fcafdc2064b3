"""Shared fixtures: robots are loaded once per session (each test gets its own Data copy)."""

from __future__ import annotations

import os

import pytest
from hypothesis import HealthCheck, settings

from mmqp.robot import load_robot

settings.register_profile(
    "mmqp",
    derandomize=True,
    deadline=None,
    max_examples=60,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
settings.load_profile("mmqp")

ROBOTS = ("paper", "tiago")


@pytest.fixture(scope="session", autouse=True)
def posture_cache(tmp_path_factory):
    """A posture cache of the session's own (mmqp.secondary.posture_cache), never the user's."""
    folder = tmp_path_factory.mktemp("mmqp-cache")
    before = os.environ.get("MMQP_CACHE_DIR")
    os.environ["MMQP_CACHE_DIR"] = str(folder)
    yield folder
    if before is None:
        os.environ.pop("MMQP_CACHE_DIR", None)
    else:
        os.environ["MMQP_CACHE_DIR"] = before


@pytest.fixture(scope="session")
def robots():
    return {name: load_robot(name) for name in ROBOTS}


@pytest.fixture(params=ROBOTS)
def robot(request, robots):
    """Each robot in turn, with its own Pinocchio Data."""
    return robots[request.param].copy()


@pytest.fixture
def paper(robots):
    return robots["paper"].copy()


@pytest.fixture
def tiago(robots):
    return robots["tiago"].copy()
