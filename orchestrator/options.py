"""What a run is asked to do, what is decided before Ray starts, and what it reports.

:class:`RunOptions` (the ``uavplan run`` arguments) goes into
:func:`orchestrator.prepare.prepare`, which returns a :class:`Prepared`;
:func:`orchestrator.driver.execute` turns that into a :class:`RunOutcome`.

The commands' argument helpers live here too: :func:`add_ray_arguments` (``--address`` and
``--cpus`` of every command that starts Ray) and :func:`command_args` (a command called with
an argv list parses it with its own arguments).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # annotations only: importing the options stays light (no numba)
    from collections.abc import Callable
    from concurrent.futures import Future

    from planning.assignment.distances import DistanceTable
    from planning.assignment.mtsp import MtspResult
    from planning.world.scenario import Scenario

__all__ = ["PLANNERS", "STAGE_FINAL", "STAGE_SEED", "Prepared", "RunOptions", "RunOutcome",
           "add_ray_arguments", "command_args"]

STAGE_SEED = "seed"
STAGE_FINAL = "final"
#: What ``uavplan run --planner`` may run.
PLANNERS = ("ga", "survey")


@dataclass(frozen=True)
class RunOptions:
    """What ``uavplan run`` was asked to do.

    Parameters
    ----------
    scenario : str or pathlib.Path
        Scenario YAML file.
    out : str or pathlib.Path, optional
        Run directory (default ``runs/<name>-<UTC time>-<8 hex>``); must not hold a run already.
    seed : int, optional
        Overrides ``planner.seed``.
    budget : {"quick", "standard", "paper"}, optional
        Preset (:mod:`orchestrator.budget`); default: the file's settings.
    address : str, optional
        Ray cluster address; default: ``RAY_ADDRESS`` if set (``ray job submit``), else a
        local instance on 127.0.0.1.
    cpus : int, optional
        Evaluators (and, locally, Ray's CPUs); default: every CPU of the cluster.
    planner : {"ga", "survey"}
        ``ga`` (default): the paper's GA stages, the survey grid in the final stage's initial
        population; ``survey``: the survey grid alone (SPEC §11).

    Raises
    ------
    ValueError
        If ``planner`` is not one of :data:`PLANNERS`.
    """

    scenario: str | Path
    out: str | Path | None = None
    seed: int | None = None
    budget: str | None = None
    address: str | None = None
    cpus: int | None = None
    planner: str = "ga"

    def __post_init__(self):
        if self.planner not in PLANNERS:
            raise ValueError(f"--planner: must be one of {', '.join(PLANNERS)}, "
                             f"got {self.planner!r}")


@dataclass
class Prepared:
    """Everything decided before Ray starts.

    Parameters
    ----------
    options : RunOptions
    scenario : planning.world.scenario.Scenario
        As the run plans it (budget and seed applied, shared DRs split).
    table : planning.assignment.distances.DistanceTable
        FR-aware distances (§5.3.1).
    mtsp : planning.assignment.mtsp.MtspResult
        The assignment (§5.3.2-5.3.7).
    timings : dict
        Seconds per step so far (``load_s``, ``distances_s``, ``mtsp_s``).
    warm_up : concurrent.futures.Future, optional
        The kernel warm-up running in a child process (:func:`planning.warmup.start_warm_up`).
    workload : str
        What the mTSP weighed: the imaging workload, or distance alone.
    shares : dict
        Each split DR's id -> its parts' ids.
    """

    options: RunOptions
    scenario: Scenario
    table: DistanceTable
    mtsp: MtspResult
    timings: dict[str, float] = field(default_factory=dict)
    warm_up: Future | None = None
    workload: str = "imaging"
    shares: dict[str, list[str]] = field(default_factory=dict)


@dataclass
class RunOutcome:
    """What a finished run reports.

    Parameters
    ----------
    run_dir : pathlib.Path
    best : dict
        ``uav_id ->`` the final plan's pick (:func:`orchestrator.stage.best_of`).
    runtime : dict
        ``stage ->`` runtime figures.
    """

    run_dir: Path
    best: dict[str, dict]
    runtime: dict[str, dict]


# --------------------------------------------------------------------------- command arguments


def add_ray_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--address`` and ``--cpus``: Ray's arguments of ``run``, ``resume``, ``robustness``."""
    parser.add_argument("--address", metavar="ADDR",
                        help="Ray cluster address (default: RAY_ADDRESS, else a local "
                             "instance on 127.0.0.1)")
    parser.add_argument("--cpus", type=int, metavar="N",
                        help="evaluator actors, and CPUs of a local Ray (default: all)")


def command_args(args: argparse.Namespace | list[str] | tuple[str, ...], prog: str,
                 add_arguments: Callable[[argparse.ArgumentParser], None]) -> argparse.Namespace:
    """A command's parsed arguments: ``args`` as they are, or an argv list parsed.

    An argv list (or tuple) is parsed by a parser named ``prog`` (``uavplan robustness``) to
    which ``add_arguments`` added the command's arguments; anything else is taken to be
    parsed already (``orchestrator.cli`` hands its sub-command's namespace).
    """
    if not isinstance(args, list | tuple):
        return args
    parser = argparse.ArgumentParser(prog=prog)
    add_arguments(parser)
    return parser.parse_args(list(args))
