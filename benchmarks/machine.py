"""What every benchmark needs around its measurement: a frozen copy of the code, the load.

:func:`snapshot` copies the project's packages, so a benchmark that runs ``uavplan run`` in
subprocesses measures one version of the code even if files are edited meanwhile (the numba
caches are copied with their modification times, so the copy loads them instead of
compiling). :func:`load_average` is the 1-minute load average every benchmark records: on a
shared machine other processes take CPU from the one measured.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

__all__ = ["PACKAGES", "ROOT", "load_average", "snapshot"]

#: The project's root folder (the one holding ``pyproject.toml``).
ROOT = Path(__file__).resolve().parents[1]
#: The packages a run imports.
PACKAGES = ("orchestrator", "workers", "planning", "scenarios", "results")


def snapshot(dest: Path) -> Path:
    """Copy :data:`PACKAGES` to ``dest``; return ``dest`` (put it first on ``PYTHONPATH``)."""
    ignore = shutil.ignore_patterns("*.pyc")  # keep numba caches (copy2 keeps mtimes)
    for name in PACKAGES:
        shutil.copytree(ROOT / name, dest / name, ignore=ignore)
    return dest


def load_average() -> float | None:
    """The 1-minute load average, or ``None`` where the platform has none."""
    return os.getloadavg()[0] if hasattr(os, "getloadavg") else None
