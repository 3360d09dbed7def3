"""Team evaluation: all UAVs' paths on one shared coverage map (SPEC §1 step 4, §5).

The team map is the element-wise maximum of the UAVs' maps, so a cell seen by several UAVs
counts once, at its best resolution.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from planning.objective.evaluation import Evaluation, TeamEvaluation
from planning.objective.evaluator import evaluate
from planning.objective.information import coverage_info, team_shares
from planning.objective.task import UavTask
from planning.objective.weights import Weights
from planning.world.arrays import ScenarioArrays

__all__ = ["combine_team", "evaluate_team"]


def combine_team(arrays: ScenarioArrays, evaluations: Sequence[Evaluation],
                 weights: Weights | Sequence[Weights]) -> TeamEvaluation:
    """Merge per-UAV evaluations (made with ``keep_coverage=True``) on one shared map.

    Parameters
    ----------
    arrays : ScenarioArrays
    evaluations : sequence of Evaluation
        One per UAV, each with its coverage map.
    weights : Weights or sequence of Weights
        One for all UAVs or one per UAV.

    Returns
    -------
    TeamEvaluation

    Raises
    ------
    ValueError
        If an evaluation has no coverage map.
    """
    evals = tuple(evaluations)
    if not evals or any(ev.coverage is None for ev in evals):
        raise ValueError("team evaluation needs each UAV's coverage map (keep_coverage=True)")
    ws = [weights] * len(evals) if isinstance(weights, Weights) else list(weights)
    if len(ws) != len(evals):
        raise ValueError("one Weights for all UAVs or one per UAV")
    team, share = team_shares(arrays, [ev.coverage for ev in evals])
    info, dr_info, collected = coverage_info(arrays, team)
    fitness = 0.0
    for ev, w, s in zip(evals, ws, share, strict=True):
        fitness += w.fitness(replace(ev.components, info=float(s)))
    visited = np.logical_or.reduce([ev.dr_visited for ev in evals])
    return TeamEvaluation(fitness=float(fitness), info=info, dr_info=dr_info,
                          dr_collected_ft2=collected, dr_visited=visited, info_share=share,
                          members=tuple(ev.lean() for ev in evals), coverage=team)


def evaluate_team(arrays: ScenarioArrays, tasks: Sequence[UavTask], commands: Sequence,
                  weights: Weights | Sequence[Weights], *, model=None,
                  info_dt_s: float = 1.0) -> TeamEvaluation:
    """Fly every UAV's commands and evaluate the team on one shared coverage map.

    Parameters
    ----------
    arrays : ScenarioArrays
    tasks : sequence of UavTask
    commands : sequence
        One command set per task.
    weights : Weights or sequence of Weights
    model : ClosedLoopModel, optional
    info_dt_s : float

    Returns
    -------
    TeamEvaluation
    """
    if len(tasks) != len(commands):
        raise ValueError("one command set per task")
    ws = [weights] * len(tasks) if isinstance(weights, Weights) else list(weights)
    evals = [evaluate(arrays, t, c, w, model=model, info_dt_s=info_dt_s, keep_coverage=True)
             for t, c, w in zip(tasks, commands, ws, strict=True)]
    return combine_team(arrays, evals, ws)
