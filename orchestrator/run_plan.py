"""A finished run's final plan, read back to be flown again (``robustness``, ``fly``, the bench).

:func:`load_plan` reads a run directory's scenario copy, checkpoint and plan genomes: the final
stage's best path of every UAV, or for a ``--planner survey`` run the survey grid, decoded by
the final stage's layout as the run decoded it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["Plan", "RobustnessError", "load_plan"]


class RobustnessError(ValueError):
    """The run directory or the arguments do not allow the study (the message says why)."""


@dataclass
class Plan:
    """A finished run's final plan, ready to re-fly.

    Attributes
    ----------
    run_dir : pathlib.Path
    info : dict
        ``run.json``.
    scenario : planning.world.scenario.Scenario
        After the run's budget and seed.
    arrays : planning.world.arrays.ScenarioArrays
    tasks : list of planning.objective.task.UavTask
    commands : list of planning.objective.task.Commands
    weights : planning.objective.weights.Weights
        The scenario's base weights.
    """

    run_dir: Path
    info: dict
    scenario: object
    arrays: object
    tasks: list
    commands: list
    weights: object


def load_plan(run_dir) -> Plan:
    """The plan of a finished run: its scenario copy, checkpoint and plan genomes.

    The plan is the final stage's best path of every UAV (the checkpoint's), or for a
    ``--planner survey`` run the survey grid (the ``elites`` table's survey row), decoded by
    the final stage's layout as the run decoded it.

    Raises
    ------
    RobustnessError
        If the folder is not a finished run or its checkpoint is gone.
    """
    import results
    from orchestrator.checkpoint import Checkpoint, CheckpointError
    from orchestrator.options import STAGE_FINAL, STAGE_SEED, RunOptions
    from orchestrator.prepare import configure
    from orchestrator.rundir import read_run
    from orchestrator.setups import DecoderTerrain, final_tasks, seed_setup, seed_setups
    from planning.objective import Weights
    from planning.world.arrays import build_scenario_arrays
    from planning.world.terrain import Terrain
    from scenarios.loader import ScenarioError, load_scenario

    run_dir, info = read_run(run_dir, RobustnessError)
    if info.get("status") != "done":
        raise RobustnessError(f"{run_dir}: the run is not finished (status "
                              f"{info.get('status')!r}); there is no plan to re-fly")
    ckpt = Checkpoint(run_dir)
    try:
        table, mtsp = ckpt.load_prepared()
    except CheckpointError as exc:
        raise RobustnessError(f"{run_dir}: no usable checkpoint ({exc})") from None
    stage = (info.get("result") or {}).get("stage", STAGE_FINAL)
    if stage == STAGE_FINAL:
        done = ckpt.load_done(STAGE_FINAL)
        if done is None:
            raise RobustnessError(f"{run_dir}: the checkpoint holds no finished final stage")
        genomes = {u: b["genome"] for u, b in done[0].items()}
    else:  # a survey-only run: its one plan per UAV is in the elites table
        try:
            el = results.load(run_dir, "elites")
        except FileNotFoundError:
            raise RobustnessError(f"{run_dir}: no elites table") from None
        el = el[(el.stage == stage) & (el["rank"] == 0)]
        genomes = {r.uav_id: np.asarray(r.genome, dtype=np.float32)
                   for r in el.itertuples(index=False)}
    options = RunOptions(run_dir / "scenario.yaml", budget=info.get("budget"),
                         seed=info.get("seed"), planner=info.get("planner", "ga"))
    try:
        scenario, _shares = configure(load_scenario(options.scenario), options)
    except ScenarioError as exc:
        raise RobustnessError(f"{run_dir}/scenario.yaml: " + "; ".join(exc.problems)) from None
    arrays = build_scenario_arrays(scenario)
    terrain = Terrain(arrays.heights_ft, arrays.cell_ft)
    weights0 = Weights.from_settings(scenario.planner.weights, arrays)
    setups = seed_setups(scenario, table, mtsp, arrays, terrain)
    refined = ckpt.load_setups(STAGE_SEED)
    if refined is not None:  # the plans the run re-aimed (layouts are the same either way)
        setups = [seed_setup(t, s.model, weights0, 1) for t, s in zip(refined, setups,
                                                                      strict=True)]
    tasks, commands = [], []
    for final in final_tasks(scenario, setups, weights0):
        uav = final.uav_task
        if uav.uav_id not in genomes:
            raise RobustnessError(f"{run_dir}: no {stage} plan of {uav.uav_id}")
        tasks.append(uav)
        commands.append(final.commands(DecoderTerrain(terrain), genomes[uav.uav_id]))
    return Plan(run_dir, info, scenario, arrays, tasks, commands, weights0)
