"""The public API: every module's ``__all__`` resolves, and light modules stay light."""

import importlib
import pkgutil
import subprocess
import sys

import pytest

import mmqp

#: Modules not imported by this test: ``__main__`` runs the CLI when imported.
SKIPPED = {"mmqp.cli.__main__"}


def _modules(package):
    names = [package.__name__]
    for info in pkgutil.walk_packages(package.__path__, prefix=f"{package.__name__}."):
        if info.name not in SKIPPED:
            names.append(info.name)
    return sorted(names)


MODULES = _modules(mmqp)

#: Modules that must not pull in Pinocchio, SciPy or a QP backend when imported.
LIGHT = (
    "mmqp", "mmqp.scenario", "mmqp.config", "mmqp.options", "mmqp.checks", "mmqp.registry",
    "mmqp.speed.base", "mmqp.secondary.base", "mmqp.resolve", "mmqp.plant.base",
    "mmqp.plant.tracking", "mmqp.results.columns",
)  # fmt: skip

#: The packages' lazy faces: importing one imports none of its modules.
FACES = (
    "mmqp.files", "mmqp.actuators", "mmqp.energy", "mmqp.path", "mmqp.robot", "mmqp.plant",
    "mmqp.limits", "mmqp.secondary", "mmqp.speed", "mmqp.speed.energy", "mmqp.results",
)  # fmt: skip

#: What "heavy" means for them.
HEAVY = (
    "pinocchio", "scipy", "numba", "daqp", "qpsolvers", "osqp", "matplotlib", "meshcat", "dask",
)  # fmt: skip


def isort_key(name):
    """isort's order (ruff RUF022): CONSTANTS, then Classes, then functions."""
    kind = 0 if name.isupper() else 1 if name[0].isupper() else 2
    return kind, name


def test_the_module_list_is_derived_from_the_package():
    assert "mmqp.sim" in MODULES and "mmqp.build" in MODULES
    assert "mmqp.resolve.qp" in MODULES and "mmqp.experiments" in MODULES
    assert len(MODULES) > 30


@pytest.mark.parametrize("name", MODULES)
def test_every_public_name_resolves_and_all_is_sorted(name):
    module = importlib.import_module(name)
    assert hasattr(module, "__all__"), f"{name} has no __all__"
    assert module.__all__ == sorted(module.__all__, key=isort_key), name
    assert len(set(module.__all__)) == len(module.__all__), name
    for attr in module.__all__:
        assert hasattr(module, attr), f"{name}.{attr}"


def test_import_pulls_in_no_heavy_optional_dependency():
    code = (
        "import sys, mmqp, mmqp.sim, mmqp.cli;"
        "print(sorted(m for m in ('matplotlib', 'meshcat', 'dask') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_scenario_and_registries_import_nothing_heavy():
    code = (
        f"import sys; import {', '.join(LIGHT)};"
        "mmqp.scenario.Scenario(); mmqp.RESOLVERS.names();"
        f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_import_mmqp_is_light():
    code = (
        "import sys, mmqp;"
        f"print(sorted(m for m in {HEAVY!r} if m in sys.modules));"
        "print(sorted(m for m in sys.modules if m.startswith('mmqp')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    heavy, loaded = out.stdout.strip().splitlines()
    assert heavy == "[]"
    assert loaded == str(["mmqp", "mmqp._version", "mmqp.errors"])


@pytest.mark.parametrize("name", FACES)
def test_a_face_imports_none_of_its_modules_and_lists_them_all(name):
    code = f"import sys, {name};print(sorted(m for m in sys.modules if m.startswith('{name}.')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", f"{name} imports {out.stdout.strip()}"
    face = importlib.import_module(name)
    modules = [info.name for info in pkgutil.iter_modules(face.__path__)]
    for module in modules:
        assert f"* ``{module}`` — " in face.__doc__, f"{name}'s docstring does not list {module}"
    sources = getattr(face, "_SOURCES", {})
    assert sorted(sources) == sorted(face.__all__), name
    assert set(sources.values()) <= set(modules), name


def test_the_package_offers_the_entry_points_a_user_needs():
    for name in ("Scenario", "simulate", "load_robot", "Path", "PseudoInverse", "WeightedQP",
                 "load_run", "save_run", "build", "RESOLVERS", "SPEED_LAWS"):  # fmt: skip
        assert name in mmqp.__all__
        assert getattr(mmqp, name) is not None
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        mmqp.nothing  # noqa: B018
