"""``uavplan run``: arguments and the command (SPEC §10).

``orchestrator.cli`` calls :func:`add_run_arguments` on its ``run`` sub-parser and
:func:`run_command` with the parsed arguments. Exit status: 0 done, 2 bad input (scenario
problems, bad budget or seed, infeasible assignment, an existing run directory — all found
before Ray starts or anything is written), 1 failure.
"""

from __future__ import annotations

import argparse
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path

__all__ = ["EXIT_BAD_INPUT", "EXIT_FAILURE", "EXIT_OK", "add_run_arguments", "execute_and_report",
           "problems_to_stderr", "run_command"]

EXIT_OK, EXIT_FAILURE, EXIT_BAD_INPUT = 0, 1, 2


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``run`` arguments to ``parser``."""
    from orchestrator.budget import BUDGETS
    from orchestrator.options import add_ray_arguments

    parser.add_argument("scenario", help="scenario YAML file")
    parser.add_argument("--out", metavar="DIR",
                        help="run directory (default: runs/<scenario>-<UTC time>-<8 hex>)")
    parser.add_argument("--seed", type=int, metavar="N", help="override planner.seed")
    parser.add_argument("--budget", choices=BUDGETS,
                        help="preset of GA sizes (default: the scenario file's settings)")
    add_ray_arguments(parser)
    parser.add_argument("--planner", choices=("ga", "survey"), default="ga",
                        help="ga: the GA stages, the survey grid in the final stage's initial "
                             "population (default); survey: the survey grid alone (seconds)")
    parser.add_argument("--quiet", action="store_true", help="no progress output")


def problems_to_stderr(source: str, problems: Sequence[str]) -> None:
    """Print ``source: N problems`` and one indented line per problem on stderr."""
    n = len(problems)
    print(f"{source}: {n} problem{'s' if n != 1 else ''}", file=sys.stderr)
    for p in problems:
        print(f"  {p}", file=sys.stderr)


def run_command(args) -> int:
    """Run ``uavplan run`` with parsed arguments (or an argv-like list); return the exit code."""
    from orchestrator.driver import RunOptions, prepare
    from orchestrator.options import command_args
    from orchestrator.progress import Progress
    from planning.assignment.problem import InfeasibleAssignmentError
    from planning.world.scenario import ScenarioError

    ns = command_args(args, "uavplan run", add_run_arguments)
    if ns.cpus is not None and ns.cpus < 1:
        problems_to_stderr(ns.scenario, [f"--cpus: must be >= 1, got {ns.cpus}"])
        return EXIT_BAD_INPUT
    options = RunOptions(scenario=ns.scenario, out=ns.out, seed=ns.seed, budget=ns.budget,
                         address=ns.address, cpus=ns.cpus,
                         planner=getattr(ns, "planner", None) or "ga")
    progress = Progress(quiet=getattr(ns, "quiet", False))
    if ns.out and (Path(ns.out) / "run.json").exists():
        problems_to_stderr(ns.scenario, [f"--out: {ns.out} already holds a run (run.json)"])
        return EXIT_BAD_INPUT
    try:
        prep = prepare(options, progress, warm=True)
    except ScenarioError as exc:
        problems_to_stderr(ns.scenario, exc.problems)
        return EXIT_BAD_INPUT
    except InfeasibleAssignmentError as exc:
        problems_to_stderr(ns.scenario, [f"assignment: {exc}"])
        return EXIT_BAD_INPUT
    except ValueError as exc:
        problems_to_stderr(ns.scenario, [str(exc)])
        return EXIT_BAD_INPUT
    return execute_and_report(prep, progress, ns.scenario)


def execute_and_report(prep, progress, where: str, **kwargs) -> int:
    """:func:`orchestrator.driver.execute`, its outcome as an exit status (run and resume).

    Prints the run directory when done. A run directory taken by another run, or a checkpoint
    whose content is refused, is bad input (named after ``where``); any other error is printed
    with its traceback (``run.json`` records it too) and is a failure.
    """
    from orchestrator.checkpoint import CheckpointRefused
    from orchestrator.driver import execute
    from orchestrator.faults import Injector

    try:
        outcome = execute(prep, progress, injector=Injector.from_env(), **kwargs)
    except (FileExistsError, CheckpointRefused) as exc:
        problems_to_stderr(where, [str(exc)])
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        raise
    except Exception:  # reported, recorded in run.json: exit 1
        traceback.print_exc()
        return EXIT_FAILURE
    print(outcome.run_dir)
    return EXIT_OK
