"""Where and with what a result was produced: package versions and the machine.

Every machine record the package writes beside a result comes from here: the
versions of the packages it depends on (:func:`versions`, :func:`package_versions`),
the machine it ran on (:func:`machine`: CPU count, processor, CPU model,
platform) and what ran its numerics (:func:`numerics`: the BLAS libraries
loaded, their kernel and threads, the environment variables that choose them,
and the CPU numba compiles for). Two machines whose figures differ can be told
apart by these records; ``mmqp --version --verbose`` prints them.
"""

from __future__ import annotations

import os
import platform
from collections.abc import Iterable
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any, NamedTuple

__all__ = [
    "CPUINFO",
    "NOT_INSTALLED",
    "NUMERIC_ENVIRONMENT",
    "RESULT_PACKAGES",
    "UNKNOWN_CPU",
    "Machine",
    "cpu_model",
    "machine",
    "numerics",
    "package_versions",
    "versions",
]

#: The version recorded for a package that is not installed.
NOT_INSTALLED = "not installed"

#: Packages whose versions the experiments' rows and manifests record.
RESULT_PACKAGES = ("mmqp", "pin", "numpy", "scipy", "qpsolvers", "daqp", "dask", "distributed")

#: Where Linux describes the CPU.
CPUINFO = Path("/proc/cpuinfo")

#: Environment variables that choose a BLAS kernel, thread counts or numba's target CPU.
NUMERIC_ENVIRONMENT = (
    "OPENBLAS_CORETYPE",
    "OPENBLAS_NUM_THREADS",
    "OMP_NUM_THREADS",
    "MKL_NUM_THREADS",
    "NUMBA_CPU_NAME",
    "NUMBA_CPU_FEATURES",
)

#: The CPU model recorded when neither /proc/cpuinfo nor the platform names one.
UNKNOWN_CPU = "unknown"


def package_versions(names: Iterable[str]) -> dict[str, str]:
    """Return name → installed version of each distribution (:data:`NOT_INSTALLED` if missing)."""
    out = {}
    for name in names:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = NOT_INSTALLED
    return out


def versions(names: Iterable[str] = RESULT_PACKAGES) -> dict[str, str]:
    """Return the versions of ``names`` (:func:`package_versions`), then Python's."""
    return {**package_versions(names), "python": platform.python_version()}


def cpu_model() -> str:
    """Return the CPU's model name (from /proc/cpuinfo where there is one)."""
    try:
        for line in CPUINFO.read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or UNKNOWN_CPU


class Machine(NamedTuple):
    """The machine a result was produced on.

    Attributes:
        cpu_count: Logical CPUs (``os.cpu_count()``; None if unknown).
        processor: The processor as the platform names it (else the machine type).
        cpu_model: The CPU's model name (:func:`cpu_model`).
        platform: The operating system and its release (``platform.platform()``).
    """

    cpu_count: int | None
    processor: str
    cpu_model: str
    platform: str

    def record(self) -> dict[str, Any]:
        """Return the record results carry: ``cpu_count``, ``processor`` and ``platform``."""
        return {"cpu_count": self.cpu_count, "processor": self.processor, "platform": self.platform}


def machine() -> Machine:
    """Return the machine this process runs on."""
    return Machine(
        cpu_count=os.cpu_count(),
        processor=platform.processor() or platform.machine(),
        cpu_model=cpu_model(),
        platform=platform.platform(),
    )


def _blas_libraries() -> list[dict[str, Any]]:
    """The BLAS and OpenMP libraries loaded in this process (threadpoolctl), kernel and threads."""
    try:
        from threadpoolctl import threadpool_info
    except ImportError:  # pragma: no cover - a dependency; kept optional for records
        return []
    keys = ("internal_api", "version", "architecture", "num_threads", "filepath")
    return [{k: lib.get(k) for k in keys} for lib in threadpool_info()]


def _numba_cpu() -> str | None:
    """The CPU numba compiles for: its ``NUMBA_CPU_NAME``, else the host's (llvmlite's name)."""
    named = os.environ.get("NUMBA_CPU_NAME")
    if named:
        return named
    try:
        import llvmlite.binding as llvm
    except ImportError:  # pragma: no cover - installed with numba
        return None
    return str(llvm.get_host_cpu_name())


def numerics() -> dict[str, Any]:
    """Return what runs this process's numerics: BLAS kernels, threads, numba's CPU, environment.

    Keys: ``cpu_model``, ``blas`` (one entry per loaded BLAS or OpenMP library:
    ``internal_api``, ``version``, ``architecture`` (the kernel), ``num_threads``,
    ``filepath``), ``numba_cpu`` and ``environment`` (the set ones of
    :data:`NUMERIC_ENVIRONMENT`).
    """
    return {
        "cpu_model": cpu_model(),
        "blas": _blas_libraries(),
        "numba_cpu": _numba_cpu(),
        "environment": {k: os.environ[k] for k in NUMERIC_ENVIRONMENT if k in os.environ},
    }
