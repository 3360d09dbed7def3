"""Evaluation tasks: how a stage's genomes become components rows (what evaluators run).

A *task* is a picklable object with ``evaluate(resources, genomes) -> Evaluations``: it
decodes each genome into autopilot commands, flies them and scores the flight, returning one
components row per genome (:mod:`planning.objective.rows`), never fitness. The evaluator
actors of :mod:`workers.evaluator` hold one :class:`EvalResources` per process (scenario
arrays, terrain view, flight model, objective evaluator with its reused trajectory buffer)
and call the task with it, so this module is the whole numerical content of an evaluator and
runs the same in-process (tests, benchmarks) as on Ray.

:class:`SeedPathTask` is the task of the seed-path stage (§5.4), :class:`FinalPathTask` the
final stage's (§5.5): it also returns each path's per-second flight summary, which the final
stage's operators read (:mod:`planning.paths.final.summary`). :class:`SurveyTask` plans one
UAV's survey grid (SPEC §11, :mod:`planning.paths.survey`) on an evaluator; its plan is a
final-stage genome, flown and scored as one. Every stage flies every path in the
scenario's mean wind (the objective evaluator's default, SPEC §13), so the GA plans for it.
The robustness studies' tasks, which re-fly a finished plan under gust draws, are in
:mod:`planning.objective.executed`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from planning.ga.engine import Evaluations
from planning.objective.evaluation import Evaluation
from planning.objective.evaluator import Evaluator as ObjectiveEvaluator
from planning.objective.rows import evaluation_row
from planning.objective.task import Commands, UavTask
from planning.objective.weights import Weights
from planning.paths.final import chromosome as final_chromosome
from planning.paths.final.summary import summarize
from planning.paths.route_search import RouteChoice, search_route
from planning.paths.seed_path import SeedLayout, decode, refine_plan
from planning.paths.survey import plan_survey, survey_context
from planning.world.arrays import ScenarioArrays
from planning.world.terrain import Terrain

if TYPE_CHECKING:
    from planning.flight.autopilot import ClosedLoopModel

__all__ = ["EvalResources", "FinalPathTask", "PathTask", "RouteSearchTask",
           "SeedPathTask", "SurveyTask", "build_resources", "refine_seed_task"]


@dataclass(frozen=True, eq=False)
class EvalResources:
    """What every evaluation in one process reads.

    Attributes
    ----------
    arrays : ScenarioArrays
        The scenario's kernel arrays.
    terrain : Terrain
        Terrain view over ``arrays.heights_ft`` (no copy).
    flight_model : planning.flight.autopilot.ClosedLoopModel
        The aircraft and its autopilot.
    objective : planning.objective.evaluator.Evaluator
        Fly-and-score with one reused trajectory buffer.
    """

    arrays: ScenarioArrays
    terrain: Terrain
    flight_model: ClosedLoopModel
    objective: ObjectiveEvaluator


def build_resources(arrays: ScenarioArrays) -> EvalResources:
    """Build the per-process evaluation resources from the scenario arrays (no copy)."""
    from planning.flight.autopilot import closed_loop_model

    terrain = Terrain(arrays.heights_ft, arrays.cell_ft)
    model = closed_loop_model(arrays.aircraft_model)
    return EvalResources(arrays, terrain, model, ObjectiveEvaluator(arrays, model))


@dataclass(frozen=True, eq=False)
class PathTask:
    """What an evaluator runs for one UAV in a GA stage: decode, fly, score.

    The stages' common base: a stage supplies its layout, :meth:`commands`, :meth:`evaluate`
    and :meth:`warm_up`; :meth:`fly` is shared.

    Parameters
    ----------
    layout : SeedLayout or planning.paths.final.chromosome.FinalLayout
        Genome layout (decoding).
    uav_task : UavTask
        Start, final point, DR order.
    weights : Weights
        Whatever weights: the objective needs some, but only the components are returned.
    """

    layout: SeedLayout | final_chromosome.FinalLayout
    uav_task: UavTask
    weights: Weights

    def commands(self, resources: EvalResources, genome: np.ndarray) -> Commands:
        """Decode ``genome`` into autopilot commands."""
        raise NotImplementedError

    def fly(self, resources: EvalResources, genome: np.ndarray, *,
            keep: bool = False) -> Evaluation:
        """Simulate and score one genome; ``keep`` keeps trajectory and coverage."""
        return resources.objective.evaluate(self.uav_task, self.commands(resources, genome),
                                            self.weights, keep_trajectory=keep,
                                            keep_coverage=keep)

    def evaluate(self, resources: EvalResources, genomes: np.ndarray) -> Evaluations:
        """Components rows of ``genomes`` (and, where the stage needs them, summaries)."""
        raise NotImplementedError

    def warm_up(self, resources: EvalResources) -> None:
        """Compile (or load) the simulator and objective kernels with one flight."""
        raise NotImplementedError


@dataclass(frozen=True, eq=False)
class SeedPathTask(PathTask):
    """Evaluation task of the seed-path stage for one UAV (fields: :class:`PathTask`)."""

    layout: SeedLayout

    def commands(self, resources: EvalResources, genome: np.ndarray) -> Commands:
        """Decode ``genome`` into autopilot commands."""
        c = decode(genome, self.layout, resources.terrain)
        return Commands(c.heading_cmd_rad, c.airspeed_cmd_fps, c.alt_cmd_ft)

    def evaluate(self, resources: EvalResources, genomes: np.ndarray) -> Evaluations:
        """Components rows ``(K, len(ROW_COLUMNS) + #assigned DRs)`` of ``genomes``."""
        order = self.uav_task.dr_order
        rows = [evaluation_row(self.fly(resources, g), order) for g in genomes]
        return Evaluations(np.stack(rows))

    def warm_up(self, resources: EvalResources) -> None:
        """Compile (or load) the simulator and objective kernels with one flight."""
        self.fly(resources, self.layout.plan)


@dataclass(frozen=True, eq=False)
class FinalPathTask(PathTask):
    """Evaluation task of the final stage for one UAV (fields: :class:`PathTask`)."""

    layout: final_chromosome.FinalLayout

    def commands(self, resources: EvalResources, genome: np.ndarray) -> Commands:
        """Decode ``genome`` into autopilot commands."""
        return final_chromosome.decode(genome, self.layout, resources.terrain)

    def evaluate(self, resources: EvalResources, genomes: np.ndarray,
                 team: np.ndarray | None = None) -> Evaluations:
        """Components rows and flight summaries of ``genomes``.

        ``team``: the other UAVs' team map; the rows' information is then what each path adds
        to it (team-aware, SPEC §11), and so is the summaries' collected share per DR.
        """
        order = self.uav_task.dr_order
        rows, summaries = [], []
        for g in genomes:
            ev, traj = resources.objective.evaluate_flight(
                self.uav_task, self.commands(resources, g), self.weights, base_coverage=team)
            rows.append(evaluation_row(ev, order))
            summaries.append(summarize(ev, traj, resources.arrays,
                                       resources.objective.sample_dt_s))
        return Evaluations(np.stack(rows), summaries)

    def warm_up(self, resources: EvalResources) -> None:
        """Compile (or load) the kernels with one flight."""
        g = np.zeros((1, self.layout.n_genes))
        self.layout.airspeed(g)[:] = self.uav_task.start_airspeed_fps
        self.layout.altitude(g)[:] = self.uav_task.start[2]
        self.evaluate(resources, g)


@dataclass(frozen=True, eq=False)
class SurveyTask:
    """Planning task of one UAV's survey grid (SPEC §11).

    Parameters
    ----------
    final : FinalPathTask
        The UAV's final-stage task: the survey plan is one of its genomes, flown and scored
        by it.
    area : planning.paths.survey.SurveyArea
        The scenario's regions, keep-out area and detour graph.
    turn : planning.paths.final.kinematics.TurnModel
        The aircraft's measured turning.
    settings : planning.paths.survey.SurveySettings
    """

    final: FinalPathTask
    area: object
    turn: object
    settings: object

    @property
    def uav_id(self) -> str:
        """The UAV."""
        return self.final.uav_task.uav_id

    def plan(self, resources: EvalResources):
        """The survey grid, flown and scored (:func:`planning.paths.survey.plan_survey`)."""
        return plan_survey(self.final, self.area, self.turn, resources, self.settings)


@dataclass(frozen=True, eq=False)
class RouteSearchTask:
    """Planning task of one UAV's route search (SPEC §15, :mod:`planning.paths.route_search`).

    Parameters
    ----------
    survey : SurveyTask
        The UAV's survey task (its final-stage task, regions, turning and settings).
    start : planning.paths.route_search.RouteChoice
        Where the search starts (the survey grid's choice).
    evaluations : int
        Candidates to fly at most.
    rng : numpy.random.Generator
        The UAV's route-search stream.
    team : numpy.ndarray or None
        The other UAVs' team map.
    """

    survey: SurveyTask
    start: RouteChoice
    evaluations: int
    rng: np.random.Generator
    team: np.ndarray | None = None

    @property
    def uav_id(self) -> str:
        """The UAV."""
        return self.survey.uav_id

    def plan(self, resources: EvalResources):
        """The best route found (:func:`planning.paths.route_search.search_route`)."""
        s = self.survey
        ctx = survey_context(s.final, s.area, s.turn, resources, s.settings)
        return search_route(ctx, s.final, resources, self.start, self.evaluations, self.rng,
                            team=self.team)


def refine_seed_task(task: SeedPathTask, resources: EvalResources) -> SeedPathTask:
    """Return ``task`` with its plan re-aimed by flying it, if that raises its fitness.

    See :func:`planning.paths.seed_path.refine_plan`; fitness under the task's weights.
    """
    every = round(1.0 / resources.objective.sample_dt_s)

    def positions(genome, seconds):
        c = task.commands(resources, genome)
        seconds = max(1, int(seconds))
        m = -(-seconds // 5)
        short = Commands(c.heading_cmd_rad[:seconds], c.airspeed_cmd_fps[:m], c.alt_cmd_ft[:m])
        traj = resources.objective.fly(task.uav_task, short, copy=False)
        pos = np.stack([traj["east_ft"][::every], traj["north_ft"][::every]], axis=1)
        if len(pos) < seconds + 1:  # diverged: hold the last position
            pos = np.concatenate([pos, np.repeat(pos[-1:], seconds + 1 - len(pos), axis=0)])
        return pos[:seconds + 1]

    refined = dataclasses.replace(task, layout=refine_plan(task.layout, positions))
    old = task.fly(resources, task.layout.plan).fitness
    new = refined.fly(resources, refined.layout.plan).fitness
    return refined if new > old else task
