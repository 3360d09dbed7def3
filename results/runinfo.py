"""``run.json``: what a run was and how it went (SPEC §9).

Keys: ``scenario`` (name, sha256, source path), ``settings`` (the resolved planner settings
after the budget preset), ``seed``, ``budget``, ``versions``, ``status`` (``running``,
``done``, ``failed``), ``timings`` (wall seconds per stage), ``runtime`` (Ray address, CPUs,
evaluators), ``created_utc`` and ``finished_utc``, ``default_dir`` (whether uavplan chose the
directory: no ``--out``). Always written atomically.

:func:`resolve_run_dir` turns what a user typed as a run directory (``runs/latest`` included,
the link :func:`orchestrator.rundir.point_latest` keeps) into the directory itself.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import platform
from importlib import metadata
from pathlib import Path
from typing import TypeAlias

import numpy as np

from results.writer import atomic_write_bytes

__all__ = ["LATEST", "LATEST_FILE", "RUN_JSON", "JsonValue", "fly_events_path", "read_run_json",
           "resolve_run_dir", "utc_now", "versions", "write_run_json"]

#: A value JSON can hold (what ``json.loads`` returns; the type of ``run.json``'s entries).
JsonValue: TypeAlias = (
    str | int | float | bool | list["JsonValue"] | dict[str, "JsonValue"] | None
)

RUN_JSON = "run.json"
#: The symbolic link, beside the run directories, to the newest run started without ``--out``.
LATEST = "latest"
#: Its stand-in where symbolic links cannot be made: a text file holding the directory's name.
LATEST_FILE = "LATEST"

#: Folder of a run directory holding each ``uavplan fly`` study's events document.
FLY_DIR = "fly"


def fly_events_path(run_dir, study: str) -> Path:
    """Where ``uavplan fly`` keeps a study's events: ``RUN_DIR/fly/<study>.events.yaml``."""
    return Path(run_dir) / FLY_DIR / f"{study}.events.yaml"


_PACKAGES = ("uavplan", "numpy", "scipy", "numba", "pyarrow", "ray", "control", "pandas")


def utc_now(timespec: str = "seconds") -> str:
    """Return the current UTC time, ISO 8601 (``timespec`` as :meth:`datetime.isoformat`)."""
    return _dt.datetime.now(_dt.UTC).isoformat(timespec=timespec)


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


def resolve_run_dir(path) -> Path:
    """The run directory ``path`` names, pinned for the command that reads it.

    A symbolic link (``runs/latest``) becomes the directory it points at now, so a command
    keeps reading and writing that run even if a new run re-points the link meanwhile.
    Where symbolic links could not be made, ``runs/latest`` (or ``runs/LATEST``) is the
    text file :func:`orchestrator.rundir.point_latest` wrote instead, or is missing beside
    ``runs/LATEST``: either way the directory that file names, beside it. Every other path is
    returned as given (a missing one too: the command says what is wrong with it).

    Parameters
    ----------
    path : path-like
        What the user gave as ``RUN_DIR``.

    Returns
    -------
    pathlib.Path
    """
    path = Path(path)
    if path.is_symlink():
        return Path(os.path.realpath(path))
    if path.name.lower() == LATEST.lower() and not path.is_dir():
        for stand_in in (path, path.parent / LATEST_FILE):
            named = _named_by(stand_in)
            if named is not None:
                return named
    return path


def _named_by(stand_in: Path) -> Path | None:
    """The directory a ``LATEST`` file names (a bare name beside it), or ``None``."""
    try:
        name = stand_in.read_text(encoding="utf-8").strip()
    except (OSError, UnicodeDecodeError):
        return None
    if not name or Path(name).name != name or name in (".", ".."):
        return None
    target = stand_in.parent / name
    return target if target.is_dir() else None
