"""A run's directory and its ``run.json`` (SPEC §9): claimed once, kept current, closed.

:func:`open_run` claims a new directory (or reopens a resumed one) and writes ``run.json``
with status ``running``; :func:`write_inputs` copies the scenario beside the tables;
:func:`close_run` records the end — ``done`` with the result, or ``failed`` with the error —
so ``run.json`` always says how the run went, whatever stopped it.

A run started without ``--out`` gets a directory under ``runs/`` (:func:`default_run_dir`)
and ``runs/latest`` is pointed at it (:func:`point_latest`) when it starts and again when it
is resumed, so ``runs/latest`` names the newest such run for every command that takes a run
directory. Where the platform has no symbolic links (Windows without the privilege to make
them) ``runs/LATEST`` holds the directory's name instead. Commands read either through
:func:`results.runinfo.resolve_run_dir` (re-exported here), which also pins the link to the
directory it names when the command starts.

:func:`read_run` is how a command that takes a run directory (``resume``, ``robustness``,
``fly``) opens it: the directory pinned, its ``run.json`` read, or the command's error.
"""

from __future__ import annotations

import os
import secrets
import sys
import time
from pathlib import Path

from orchestrator.options import Prepared
from orchestrator.streams import STREAMS_NOTE
from results.runinfo import (
    LATEST,
    LATEST_FILE,
    RUN_JSON,
    read_run_json,
    resolve_run_dir,
    utc_now,
    versions,
    write_run_json,
)
from results.writer import atomic_write_bytes

__all__ = ["LATEST", "LATEST_FILE", "close_run", "create_run_dir", "default_run_dir",
           "open_run", "point_latest", "read_run", "resolve_run_dir", "run_info",
           "write_inputs"]


def read_run(run_dir, error: type[Exception]) -> tuple[Path, dict]:
    """``(run directory, its run.json)`` of what a command was given as ``RUN_DIR``.

    The directory is pinned (:func:`resolve_run_dir`: ``runs/latest`` becomes the run it names
    now).

    Raises
    ------
    error
        With the message ``<dir>: not a run directory (no run.json)``, or
        ``<dir>/run.json: unreadable (<why>)``: the command's own bad-input error.
    """
    run_dir = resolve_run_dir(run_dir)
    if not (run_dir / RUN_JSON).is_file():
        raise error(f"{run_dir}: not a run directory (no run.json)")
    try:
        info = read_run_json(run_dir)
    except (OSError, ValueError) as exc:
        raise error(f"{run_dir}/run.json: unreadable ({exc})") from None
    return run_dir, info


def default_run_dir(scenario) -> Path:
    """``runs/<name>-<UTC time>-<8 hex>``: two runs started in the same second differ."""
    stamp = time.strftime("%Y%m%d-%H%M%S", time.gmtime())
    return Path("runs") / f"{scenario.name}-{stamp}-{secrets.token_hex(4)}"


def create_run_dir(prep: Prepared) -> Path:
    """Claim a run directory: its ``tables/`` folder is made by this run or the run is refused.

    ``mkdir`` is atomic, so of two runs started on the same ``--out`` at once (two jobs on one
    cluster, two terminals) exactly one gets it; the other stops before writing anything.

    Raises
    ------
    FileExistsError
        If the directory holds a run (``run.json``) or another run is writing there.
    """
    out = Path(prep.options.out) if prep.options.out else default_run_dir(prep.scenario)
    if (out / "run.json").exists():
        raise FileExistsError(f"{out} already holds a run (run.json); choose another --out")
    out.mkdir(parents=True, exist_ok=True)
    try:
        (out / "tables").mkdir()
    except FileExistsError:
        raise FileExistsError(
            f"{out} is in use: another run is writing there, or one stopped before it wrote "
            "run.json; choose another --out (or delete the folder)") from None
    (out / "checkpoint").mkdir(exist_ok=True)
    return out


def run_info(prep: Prepared, run_dir: Path) -> dict:
    """A new run's ``run.json``: what it is (scenario, seed, settings, versions), ``running``."""
    sc = prep.scenario
    return {
        "scenario": {"name": sc.name, "sha256": sc.sha256,
                     "source": str(sc.source_path) if sc.source_path else None},
        "seed": sc.planner.seed,
        "budget": prep.options.budget,
        "planner": prep.options.planner,
        "settings": sc.to_dict()["planner"],
        "assignment_workload": prep.workload,
        "shared_drs": prep.shares,
        "versions": versions(),
        "status": "running",
        "created_utc": utc_now(),
        "finished_utc": None,
        "timings": dict(prep.timings),
        "runtime": {},
        "streams": STREAMS_NOTE,
        "run_dir": str(run_dir),
        "default_dir": not prep.options.out,
    }


def open_run(prep: Prepared, run_dir: Path | None = None, *,
             resume: bool = False) -> tuple[Path, dict]:
    """Claim a new run directory (or reopen ``run_dir`` to resume it); ``(run_dir, info)``.

    ``run.json`` is written at once with status ``running`` (a resume keeps what was there and
    appends its start time to ``resumed_utc``). A run whose directory uavplan chose (no
    ``--out``: ``default_dir`` in ``run.json``) then becomes ``runs/latest``
    (:func:`point_latest`), started or resumed.

    Raises
    ------
    FileExistsError
        From :func:`create_run_dir`.
    """
    if resume:
        info = read_run_json(run_dir)
        info.update(status="running", finished_utc=None, error=None)
        info.setdefault("resumed_utc", []).append(utc_now())
        info["timings"].update(prep.timings)
    else:
        run_dir = create_run_dir(prep)
        info = run_info(prep, run_dir)
    write_run_json(run_dir, info)
    if info.get("default_dir"):
        point_latest(run_dir)
    return run_dir, info


def point_latest(run_dir) -> Path | None:
    """Point ``latest`` beside ``run_dir`` (``runs/latest``) at it; the link, or ``None``.

    The link is relative (the directory's name), so the ``runs/`` folder can be moved or
    copied whole. It is replaced atomically: a new link under a temporary name is renamed
    over the old one (``rename(2)``), so a reader sees the old run or the new one, never no
    link. Where symbolic links cannot be made (Windows without the privilege), the
    directory's name is written to ``LATEST`` beside it instead (atomically too) and that
    file is returned. A ``latest`` that is not a symbolic link (a folder or file someone
    made) is left alone with a note on stderr. Never raises over the link: a run does not
    fail for it.

    Parameters
    ----------
    run_dir : path-like
        The run directory ``latest`` should name.

    Returns
    -------
    pathlib.Path or None
        ``runs/latest``, ``runs/LATEST`` (the stand-in), or ``None`` if neither was written.
    """
    run_dir = Path(run_dir).resolve()
    link = run_dir.parent / LATEST
    tmp = run_dir.parent / f".{LATEST}.{secrets.token_hex(4)}.tmp"
    try:
        os.symlink(run_dir.name, tmp, target_is_directory=True)
    except (OSError, NotImplementedError):
        return _write_latest_file(run_dir)
    try:
        if os.path.lexists(link) and not link.is_symlink():
            raise FileExistsError(f"{link} exists and is not a symbolic link; left as it is")
        os.replace(tmp, link)
    except OSError as exc:
        print(f"note: {link} not updated: {exc}", file=sys.stderr)
        return None
    finally:
        if os.path.lexists(tmp):
            tmp.unlink()
    return link


def _write_latest_file(run_dir: Path) -> Path | None:
    """The no-symlink stand-in of :func:`point_latest`: ``LATEST`` holding the name."""
    path = run_dir.parent / LATEST_FILE
    try:
        atomic_write_bytes(path, f"{run_dir.name}\n".encode())
    except OSError as exc:
        print(f"note: could not record {run_dir} in {path}: {exc}", file=sys.stderr)
        return None
    return path


def write_inputs(run_dir: Path, scenario) -> None:
    """The scenario as given (with the files it names) and as resolved, beside the tables."""
    import yaml

    from planning.world.files import copy_named_files

    if scenario.source_path is not None and Path(scenario.source_path).is_file():
        src = Path(scenario.source_path)
        atomic_write_bytes(run_dir / "scenario.yaml", src.read_bytes())
        copy_named_files(scenario.base_dir, scenario.to_dict(), run_dir)
    resolved = yaml.safe_dump(scenario.to_dict(), sort_keys=False)
    atomic_write_bytes(run_dir / "scenario.resolved.yaml", resolved.encode())


def close_run(run_dir: Path, info: dict, faults, error: BaseException | None = None) -> None:
    """Write the end into ``run.json``: ``done``, or ``failed`` with ``error``."""
    info["faults"] = faults.events
    if error is None:
        info["status"] = "done"
    else:
        info["status"] = "failed"
        info["error"] = f"{type(error).__name__}: {error}"
    info["finished_utc"] = utc_now()
    write_run_json(run_dir, info)
