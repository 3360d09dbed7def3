"""``uavplan resume RUN_DIR``: continue a killed run from its checkpoint (SPEC §8, §10).

A run directory is resumable when its ``run.json`` is a uavplan run's that did not finish
(``running`` — the driver was killed — or ``failed``), it holds a checkpoint of plain data
only (every file is checked before anything starts: a pickle, an object array or a type
outside the allow-list refuses the whole directory, :mod:`orchestrator.checkpoint`), and its
scenario is the one the run started with: the source file if it still exists (its SHA-256
must equal ``run.json``'s), else the copy in the run directory. The budget and seed come from
``run.json``; the distances and the mTSP result from the checkpoint. The stages then continue
from the checkpoint (:func:`orchestrator.driver.execute` with ``resume``), and the result —
tables included — is the one an uninterrupted run would have written.

Exit status: 0 done, 2 a directory that cannot be resumed (complete, foreign, without
checkpoint, a checkpoint refused, scenario changed: the reason is printed), 1 failure.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from pathlib import Path

from orchestrator.options import add_ray_arguments, command_args
from orchestrator.run import EXIT_BAD_INPUT, execute_and_report
from results.runinfo import resolve_run_dir

__all__ = ["NotResumable", "add_resume_arguments", "check_resumable", "resume_command"]

_RUN_KEYS = ("scenario", "settings", "status", "seed", "created_utc")


class NotResumable(ValueError):
    """The run directory cannot be resumed (the message says why)."""


def add_resume_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``resume`` arguments to ``parser``."""
    parser.add_argument("run_dir", help="run directory of the run to continue (runs/latest: "
                                        "the newest run started without --out)")
    add_ray_arguments(parser)
    parser.add_argument("--quiet", action="store_true", help="no progress output")


def check_resumable(run_dir) -> tuple[dict, Path]:
    """``(run.json, scenario file to load)`` of a resumable run directory.

    Raises
    ------
    NotResumable
        With the reason (module docstring).
    """
    from orchestrator.checkpoint import Checkpoint, CheckpointError, CheckpointRefused
    from orchestrator.rundir import read_run

    run_dir, info = read_run(run_dir, NotResumable)
    if not isinstance(info, dict) or any(k not in info for k in _RUN_KEYS):
        raise NotResumable(f"{run_dir}: run.json is not a uavplan run's")
    if info["status"] == "done":
        raise NotResumable(f"{run_dir}: the run is complete; nothing to resume")
    checkpoint = Checkpoint(run_dir)
    try:
        checkpoint.audit()
    except CheckpointRefused as exc:
        raise NotResumable(f"{exc}; nothing was resumed") from None
    try:
        checkpoint.load_prepared()
    except CheckpointError as exc:
        raise NotResumable(f"{run_dir}: no usable checkpoint ({exc})") from None
    want = (info.get("scenario") or {}).get("sha256")
    source = (info.get("scenario") or {}).get("source")
    copy = run_dir / "scenario.yaml"
    if source and Path(source).is_file():
        path = Path(source)
    elif copy.is_file():
        path = copy
    else:
        raise NotResumable(f"{run_dir}: the scenario file is gone ({source}) and the run "
                           "directory holds no copy")
    got = hashlib.sha256(path.read_bytes()).hexdigest()
    if got != want:
        raise NotResumable(f"{path}: the scenario file changed since the run started "
                           f"(sha256 {got[:12]}... != {str(want)[:12]}...); start a new run")
    return info, path


def resume_command(args) -> int:
    """Run ``uavplan resume`` with parsed arguments; return the exit code."""
    from orchestrator.checkpoint import Checkpoint
    from orchestrator.driver import RunOptions
    from orchestrator.progress import Progress
    from orchestrator.run import problems_to_stderr
    from planning.world.scenario import ScenarioError

    args = command_args(args, "uavplan resume", add_resume_arguments)
    args.run_dir = str(resolve_run_dir(args.run_dir))  # runs/latest: the run it names now
    try:
        info, scenario_file = check_resumable(args.run_dir)
    except NotResumable as exc:
        problems_to_stderr(args.run_dir, [str(exc)])
        return EXIT_BAD_INPUT
    progress = Progress(quiet=args.quiet)
    options = RunOptions(scenario=scenario_file, out=args.run_dir, seed=info["seed"],
                         budget=info.get("budget"), address=args.address, cpus=args.cpus,
                         planner=info.get("planner", "ga"))
    try:
        prep = _prepare(options, Checkpoint(args.run_dir))
    except ScenarioError as exc:
        problems_to_stderr(str(scenario_file), exc.problems)
        return EXIT_BAD_INPUT
    progress.log(f"resuming {args.run_dir}")
    return execute_and_report(prep, progress, args.run_dir, resume=True,
                              run_dir=Path(args.run_dir))


def _prepare(options, checkpoint):
    """:func:`orchestrator.driver.prepare` for a resume: the scenario, the checkpoint's mTSP."""
    from orchestrator.driver import Prepared, configure
    from planning.warmup import start_warm_up
    from scenarios.loader import load_scenario

    scenario, shares = configure(load_scenario(options.scenario), options)
    table, mtsp = checkpoint.load_prepared()
    return Prepared(options, scenario, table, mtsp, {},
                    start_warm_up(wind=scenario.wind.speed_fps > 0.0, skip_warmed=True),
                    shares=shares)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(resume_command(sys.argv[1:]))
