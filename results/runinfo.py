"""``run.json``: what a run was and how it went (SPEC §9).

Keys: ``scenario`` (name, sha256, source path), ``settings`` (the resolved planner settings
after the budget preset), ``seed``, ``budget``, ``versions``, ``status`` (``running``,
``done``, ``failed``), ``timings`` (wall seconds per stage), ``runtime`` (Ray address, CPUs,
evaluators), ``created_utc`` and ``finished_utc``. Always written atomically.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import platform
from importlib import metadata
from pathlib import Path

import numpy as np

from results.writer import atomic_write_bytes

__all__ = ["RUN_JSON", "read_run_json", "utc_now", "versions", "write_run_json"]

RUN_JSON = "run.json"

_PACKAGES = ("uavplan", "numpy", "scipy", "numba", "pyarrow", "ray", "control", "pandas")


def utc_now() -> str:
    """Return the current UTC time, ISO 8601 with seconds."""
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def versions() -> dict[str, str | None]:
    """Versions of Python and the packages a run depends on (``None`` if not installed)."""
    out: dict[str, str | None] = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def _plain(obj):
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, np.generic):
        return _plain(obj.item())
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def write_run_json(run_dir, info: dict) -> Path:
    """Write ``info`` as ``run_dir/run.json`` atomically and return the path."""
    path = Path(run_dir) / RUN_JSON
    text = json.dumps(_plain(info), indent=2, allow_nan=False) + "\n"
    atomic_write_bytes(path, text.encode())
    return path


def read_run_json(run_dir) -> dict:
    """Read the ``run.json`` of ``run_dir``.

    Raises
    ------
    FileNotFoundError
        If the folder holds no ``run.json``.
    """
    return json.loads((Path(run_dir) / RUN_JSON).read_text())
