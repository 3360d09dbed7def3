"""Rebuild a run's evaluation tasks in this process, without Ray: re-fly any path of a run.

Analysts re-fly an elite from its genome (SPEC §9: "any elite can be re-flown from its genome
and gives the same components"), benchmarks build final-stage situations from the shipped
scenarios, tests check determinism. All of them need what the driver builds before Ray
starts: the scenario after its budget preset, the assignment, the scenario arrays, each UAV's
seed-path task (its plan re-aimed as the driver does) and final-stage task.
:func:`replay` builds them from a run directory (its scenario copy, seed and budget) or from a
scenario file.

Example
-------
>>> rp = replay("runs/paper-s1-20261216-150000")  # doctest: +SKIP
>>> elites = results.load(rp.run_dir, "elites")  # doctest: +SKIP
>>> e = elites[(elites.stage == "final") & (elites["rank"] == 0)].iloc[-1]  # doctest: +SKIP
>>> ev = rp.fly("final", e.uav_id, e.genome)  # doctest: +SKIP
>>> ev.components  # the row's components, bit for bit  # doctest: +SKIP
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["Replay", "replay"]


@dataclass
class Replay:
    """A run's tasks, ready to fly genomes in this process.

    Attributes
    ----------
    scenario : planning.world.scenario.Scenario
        After the run's budget preset and seed.
    prepared : orchestrator.options.Prepared
        Distances and the mTSP assignment.
    arrays : planning.world.arrays.ScenarioArrays
    resources : planning.paths.tasks.EvalResources
    weights0 : planning.objective.weights.Weights
        The scenario's base weights.
    seed : list of orchestrator.islands.UavSetup
        The seed-path stage per UAV (plans re-aimed as the driver does).
    final : list of orchestrator.islands.UavSetup
        The final stage per UAV, seeded from each UAV's re-aimed plan (a run seeds it from
        its best seed path; the final task — how a genome is decoded and flown — is the same).
    problems : list of planning.paths.final.problem.FinalProblem
        The final stage's operator problems, built from the re-aimed plans.
    run_dir : pathlib.Path or None
    """

    scenario: object
    prepared: object
    arrays: object
    resources: object
    weights0: object
    seed: list
    final: list
    problems: list
    run_dir: Path | None = None

    def setup(self, stage: str, uav_id: str):
        """The :class:`~orchestrator.islands.UavSetup` of ``uav_id`` in ``stage``."""
        setups = {"seed": self.seed, "final": self.final}[stage]
        for s in setups:
            if s.uav_id == uav_id:
                return s
        raise KeyError(f"no UAV {uav_id!r} (UAVs: {', '.join(s.uav_id for s in setups)})")

    def fly(self, stage: str, uav_id: str, genome, *, keep: bool = True):
        """Fly one genome of ``stage`` for ``uav_id``; the :class:`Evaluation`."""
        task = self.setup(stage, uav_id).task
        return task.fly(self.resources, np.asarray(genome, dtype=np.float32), keep=keep)

    def evaluate(self, stage: str, uav_id: str, genomes):
        """Components rows (and, for the final stage, flight summaries) of ``genomes``."""
        task = self.setup(stage, uav_id).task
        return task.evaluate(self.resources, np.atleast_2d(np.asarray(genomes,
                                                                      dtype=np.float32)))


def replay(source, *, budget: str | None = None, seed: int | None = None) -> Replay:
    """Rebuild the tasks of a run directory or of a scenario file (module docstring).

    Parameters
    ----------
    source : path-like
        A run directory (with ``run.json`` and ``scenario.yaml``) or a scenario YAML file.
    budget, seed : optional
        For a scenario file, as ``uavplan run``'s ``--budget`` and ``--seed``; for a run
        directory they are read from its ``run.json``.

    Returns
    -------
    Replay
    """
    from orchestrator.options import RunOptions
    from orchestrator.prepare import prepare
    from orchestrator.setups import final_setups, seed_setup, seed_setups
    from planning.objective import Weights
    from planning.paths.tasks import build_resources, refine_seed_task
    from planning.world.arrays import build_scenario_arrays
    from results.runinfo import read_run_json, resolve_run_dir

    path, run_dir = Path(source), None
    if resolve_run_dir(path).is_dir():  # a run directory (runs/latest pinned); else a file
        path = resolve_run_dir(path)
        info = read_run_json(path)
        run_dir, budget, seed = path, info.get("budget"), info.get("seed")
        path = path / "scenario.yaml"
    prep = prepare(RunOptions(path, budget=budget, seed=seed))
    scenario = prep.scenario
    arrays = build_scenario_arrays(scenario)
    resources = build_resources(arrays)
    weights0 = Weights.from_settings(scenario.planner.weights, arrays)
    population = scenario.planner.seed_path.population
    seeds = [seed_setup(refine_seed_task(s.task, resources), s.model, weights0, population)
             for s in seed_setups(scenario, prep.table, prep.mtsp, arrays, resources.terrain)]
    plans = {s.uav_id: {"genome": s.task.layout.plan} for s in seeds}
    flights = [s.task.fly(resources, s.task.layout.plan, keep=True) for s in seeds]
    finals, problems = final_setups(scenario, arrays, seeds, plans, flights, weights0,
                                     resources.terrain)
    return Replay(scenario, prep, arrays, resources, weights0, seeds, finals, problems,
                  run_dir)
