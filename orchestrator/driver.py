"""The Ray driver: the whole planning pipeline of one run (SPEC §1, §8, §9).

1. Load and validate the scenario, apply ``--budget`` and ``--seed`` (no Ray, nothing
   written; a bad scenario or an infeasible assignment stops here). Meanwhile a child process
   compiles the flight and objective kernels into numba's cache (:mod:`planning.warmup`).
2. FR-aware distances (§5.3.1) and the mTSP (§5.3.2-5.3.7), in this process.
3. Create the run directory: ``run.json``, the scenario copy, ``tables/``, ``checkpoint/``.
4. Start (or join) Ray, put the scenario arrays in the object store once, start one evaluator
   actor per CPU (they load the compiled kernels from the cache); re-aim each UAV's
   straight-leg plan by flying it (:func:`planning.paths.seed_path.refine_plan`, kept if it
   raises the plan's fitness).
5. Seed-path stage (§5.4), decomposed by UAV, on islands with migration
   (:mod:`orchestrator.stage`).
6. Final stage (§5.5), seeded from each UAV's best seed path: the paper's proposed operators
   beside classical crossover and mutation, on islands with migration.
7. Each UAV's best path of both stages (by the reference rule, SPEC §5) is re-flown: the
   ``paths`` and ``summary`` tables of both stages; ``run.json``'s result is the final plan's.

Every random stream is spawned from the run seed (:mod:`orchestrator.streams`), so a run's
result depends only on its seed and settings — not on the number of CPUs or on scheduling.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from orchestrator.stage import UavSetup, UavStage, best_of, run_stage, start_stage
from orchestrator.streams import (
    STREAM_FINAL,
    STREAM_SEED,
    STREAMS_NOTE,
    migration_sources,
    mtsp_stream,
    stage_streams,
)
from orchestrator.survey_stage import STAGE_SURVEY, plan_surveys, survey_ga_rows, survey_picks
from planning.paths import ga

__all__ = [
    "PLANNERS",
    "STAGE_FINAL",
    "STAGE_SEED",
    "Prepared",
    "RunOptions",
    "RunOutcome",
    "execute",
    "migration_sources",
    "prepare",
    "stage_streams",
]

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
    """Everything decided before Ray starts."""

    options: RunOptions
    scenario: Any
    table: Any  # planning.assignment.distances.DistanceTable
    mtsp: Any  # planning.assignment.mtsp.MtspResult
    timings: dict[str, float] = field(default_factory=dict)
    warm_up: Any = None  # concurrent.futures.Future of planning.warmup.warm_kernels
    workload: str = "imaging"  # what the mTSP weighed: imaging workload, or distance alone
    shares: dict[str, list[str]] = field(default_factory=dict)  # split DR -> its parts


@dataclass
class RunOutcome:
    """What a finished run reports."""

    run_dir: Path
    best: dict[str, dict]  # uav_id -> the final plan's pick (stage.best_of)
    runtime: dict[str, dict]  # stage -> runtime figures


# --------------------------------------------------------------------------- preparation


def prepare(options: RunOptions, progress=None, *, warm: bool = False) -> Prepared:
    """Load, validate, configure, compute distances and solve the mTSP (no Ray, no files).

    With ``warm``, once the scenario is valid a child process starts compiling the flight and
    objective kernels into numba's cache (:func:`planning.warmup.start_warm_up`), in parallel
    with the distances and the mTSP; :func:`execute` waits for it before the evaluators start.

    Raises
    ------
    scenarios.loader.ScenarioError
        If the scenario is invalid.
    ValueError
        If the budget or seed is invalid.
    planning.assignment.problem.InfeasibleAssignmentError
        If no assignment satisfies the constraints.
    """
    from planning.assignment.assign import assign
    from scenarios.loader import load_scenario

    t0 = time.perf_counter()
    scenario, shares = configure(load_scenario(options.scenario), options)
    future = None
    if warm:
        from planning.warmup import start_warm_up

        future = start_warm_up(wind=scenario.wind.speed_fps > 0.0)
    t1 = time.perf_counter()
    a = assign(scenario, lambda: mtsp_stream(scenario.planner.seed))
    table, result = a.table, a.result
    if progress:
        progress.log(f"distances: {len(table.ids)} points ({table.method}) in "
                     f"{a.distances_s:.1f} s")
        progress.log(f"mtsp: cost {result.cost:.0f} after {len(result.generations)} generations "
                     f"in {a.mtsp_s:.1f} s ({a.workload} workload): " + "; ".join(
                         f"{u.uav_id} {'-'.join(u.dr_ids)}" for u in result.uavs))
    return Prepared(options, scenario, table, result,
                    {"load_s": t1 - t0, "distances_s": a.distances_s, "mtsp_s": a.mtsp_s},
                    future, a.workload, shares)


def configure(scenario, options: RunOptions):
    """The scenario as the run plans it: ``--budget`` and ``--seed`` applied, shared DRs split.

    Returns ``(scenario, shares)``, ``shares`` mapping each split DR's id to its parts' ids
    (:func:`planning.assignment.shares.split_large_drs`). Deterministic: a resume configures
    the file again and gets the same scenario.
    """
    from orchestrator.budget import apply_budget
    from planning.assignment.shares import split_large_drs

    return split_large_drs(apply_budget(scenario, options.budget, options.seed))


def _default_run_dir(scenario) -> Path:
    """``runs/<name>-<UTC time>-<8 hex>``: two runs started in the same second differ."""
    import secrets

    stamp = time.strftime("%Y%m%d-%H%M%S", time.gmtime())
    return Path("runs") / f"{scenario.name}-{stamp}-{secrets.token_hex(4)}"


def _create_run_dir(prep: Prepared) -> Path:
    """Claim a run directory: its ``tables/`` folder is made by this run or the run is refused.

    ``mkdir`` is atomic, so of two runs started on the same ``--out`` at once (two jobs on one
    cluster, two terminals) exactly one gets it; the other stops before writing anything.
    """
    out = Path(prep.options.out) if prep.options.out else _default_run_dir(prep.scenario)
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


def _assignment_rows(prep: Prepared) -> list[dict]:
    """The ``assignment`` table: the mTSP's rows, with each DR's (or share's) polygon."""
    polygon = {r.id: np.asarray(r.polygon).tolist() for r in prep.scenario.regions.desired}
    return [{**row, "dr_polygons": [polygon[k] for k in row["dr_order"]]}
            for row in prep.mtsp.assignment_rows()]


def _write_scenario_copy(run_dir: Path, scenario) -> None:
    import yaml

    from results.writer import atomic_write_bytes

    if scenario.source_path is not None and Path(scenario.source_path).is_file():
        src = Path(scenario.source_path)
        atomic_write_bytes(run_dir / "scenario.yaml", src.read_bytes())
        from planning.world.files import copy_named_files

        copy_named_files(scenario.base_dir, scenario.to_dict(), run_dir)
    resolved = yaml.safe_dump(scenario.to_dict(), sort_keys=False)
    atomic_write_bytes(run_dir / "scenario.resolved.yaml", resolved.encode())


def _run_info(prep: Prepared, run_dir: Path) -> dict:
    from results.runinfo import utc_now, versions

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
    }


# --------------------------------------------------------------------------- Ray session


class _RaySession:
    """Starts a local loopback Ray (or joins a cluster) and shuts down only what it started."""

    def __init__(self, address: str | None, cpus: int | None):
        self.address = address
        self.cpus = cpus
        self.started = False

    def __enter__(self):
        import ray

        if ray.is_initialized():
            return self
        address = self.address or os.environ.get("RAY_ADDRESS")
        if address:
            ray.init(address=address, log_to_driver=True)
        else:
            from orchestrator.local_ray import start_local_ray

            start_local_ray(self.cpus or os.cpu_count() or 1)
        self.started = True
        return self

    def __exit__(self, *exc):
        if self.started:
            import ray

            ray.shutdown()
        return False

    @staticmethod
    def n_cpus() -> int:
        import ray

        return max(1, int(ray.cluster_resources().get("CPU", 1)))


# --------------------------------------------------------------------------- stages


def _params(settings, operations) -> ga.GaParams:
    return ga.GaParams(population=settings.population, elites=settings.elites,
                       max_generations=settings.max_generations,
                       same_result_limit=settings.same_result_limit, operations=operations)


def _seed_setups(scenario, table, mtsp_result, arrays, terrain) -> list[UavSetup]:
    """Per UAV: the seed-path stage's task, layout, fitness model and initial population."""
    from planning.objective import ObjectiveFitness, Weights, task_from_scenario
    from planning.paths import seed_path
    from planning.paths.tasks import SeedPathTask

    weights0 = Weights.from_settings(scenario.planner.weights, arrays)
    dr_ids = {u.uav_id: list(u.dr_ids) for u in mtsp_result.uavs}
    population = scenario.planner.seed_path.population
    out = []
    for j, uav in enumerate(scenario.uavs):
        order = dr_ids[uav.id]
        legs = seed_path.route_legs(table, [f"{uav.id}.start", *order, f"{uav.id}.final"])
        task = task_from_scenario(scenario, j, order, arrays=arrays)
        layout = seed_path.build_layout(
            uav, scenario.aircraft, legs, roi_ft=(scenario.roi.width_ft, scenario.roi.height_ft),
            mutation_rate=scenario.planner.seed_path.mutation_rate, terrain=terrain,
            dr_areas_ft2=[float(arrays.dr_areas_ft2[k]) for k in task.dr_order])
        model = ObjectiveFitness(task, scenario.planner.weights, arrays.n_dr, weights0)
        out.append(_seed_setup(SeedPathTask(layout, task, weights0), model, weights0,
                               population))
    return out


def _seed_setup(task, model, weights0, population: int) -> UavSetup:
    from planning.paths.seed_path import initial_population

    layout = task.layout
    return UavSetup(layout.uav_id, task, layout, model, weights0,
                    lambda rng: initial_population(layout, population, rng),
                    len(task.uav_task.dr_order))


def _final_layout(seed_setup: UavSetup, cfg):
    """The final stage's genome layout of a UAV (the seed stage's bounds, §5.5)."""
    from planning.paths.final import FinalLayout

    seed_layout, task = seed_setup.problem, seed_setup.task.uav_task
    return FinalLayout(
        uav_id=seed_setup.uav_id, n_steps=seed_layout.n_steps, start=task.start,
        start_heading_rad=task.start_heading_rad, start_airspeed_fps=task.start_airspeed_fps,
        final=task.final, airspeed_fps=seed_layout.airspeed_fps,
        min_alt_ft=seed_layout.min_alt_ft, min_agl_ft=seed_layout.min_agl_ft,
        roi_ft=seed_layout.roi_ft, mutation_rate=cfg.mutation_rate)


def _final_tasks(scenario, seed_setups: list[UavSetup], weights0) -> list:
    """Per UAV: the final stage's evaluation task (its layout, the UAV's task)."""
    from planning.paths.tasks import FinalPathTask

    cfg = scenario.planner.final
    return [FinalPathTask(_final_layout(s, cfg), s.task.uav_task, weights0) for s in seed_setups]


def _final_setups(scenario, arrays, seed_setups: list[UavSetup], seed_best: dict,
                  seed_flights, weights0, terrain, *, turn=None, surveys=None,
                  survey_flights=None) -> tuple[list[UavSetup], list]:
    """Per UAV: the final stage's task, problem, model and population from its best seed path.

    With ``surveys`` (one :class:`~planning.paths.survey.SurveyPlan` per UAV, flown in
    ``survey_flights``) the survey grid joins the initial population unperturbed (SPEC §11);
    the perturbed copies are made of whichever of the two starting paths ranks first under the
    reference rule, and the operators' schedule comes from that one's flight.

    Returns the setups and the operators' problems (put in the object store by the caller).
    """
    import numpy as np

    from planning.flight.autopilot import closed_loop_model
    from planning.paths.final import build_problem, seed_genome
    from planning.paths.final.summary import summarize

    cfg = scenario.planner.final
    flight_model = closed_loop_model(arrays.aircraft_model)
    forbidden = [r.polygon for r in scenario.regions.forbidden]
    final_tasks = _final_tasks(scenario, seed_setups, weights0)
    setups, problems = [], []
    for j, (s, flight) in enumerate(zip(seed_setups, seed_flights, strict=True)):
        ftask = final_tasks[j]
        layout, task = ftask.layout, ftask.uav_task
        commands = s.task.commands(_Terrain(terrain), seed_best[s.uav_id]["genome"])
        starts = [(seed_genome(commands, layout), flight)]
        model = replace(s.model, feasible_first=True)
        if surveys is not None:
            starts.append((np.asarray(surveys[j].genome), survey_flights[j]))
            rows = np.stack([seed_best[s.uav_id]["components"], surveys[j].row])
            ok, ref = model.reference(rows)
            if int(np.lexsort((np.arange(2), -ref, ~np.asarray(ok, dtype=bool)))[0]) == 1:
                starts.reverse()
        (g0, first_flight), others = starts[0], [g for g, _ in starts[1:]]
        problem = build_problem(layout=layout, task=task, arrays=arrays, forbidden=forbidden,
                                flight_model=flight_model,
                                seed_summary=summarize(first_flight, first_flight.trajectory,
                                                       arrays),
                                base_weights=weights0, proposed=cfg.operators,
                                operator_repeats=cfg.operator_repeats, turn=turn,
                                desired=[r.polygon for r in scenario.regions.desired],
                                survey_settings=scenario.planner.survey)
        setups.append(UavSetup(s.uav_id, ftask, problem, model, weights0,
                               _population(g0, layout, cfg.population, others),
                               s.n_assigned, s.references))
        problems.append(problem)
    return setups, problems


@dataclass(frozen=True)
class _Terrain:
    """The one field of :class:`planning.paths.tasks.EvalResources` a decoder reads."""

    terrain: Any


def _population(g0, layout, size: int, others=()):
    from planning.paths.final import initial_population

    return lambda rng: initial_population(g0, layout, size, rng, others)


# --------------------------------------------------------------------------- the run


def _wait_for_kernels(prep: Prepared, progress) -> dict:
    """Wait for the kernel warm-up (or warm the kernels here); its timings."""
    t0 = time.perf_counter()
    if prep.warm_up is not None:
        timings = prep.warm_up.result()
    else:
        from planning.warmup import warm_kernels

        timings = warm_kernels(wind=prep.scenario.wind.speed_fps > 0.0)
    waited = time.perf_counter() - t0
    progress and progress.log(f"kernels: compiled or loaded in {timings['total_s']:.1f} s "
                              f"(waited {waited:.1f} s)")
    return {**timings, "waited_s": waited}


def _reflown(evaluators, task_refs, genomes, faults=None) -> list:
    """Re-fly each UAV's genome on the evaluators, trajectory and coverage kept.

    ``evaluators`` is the run's :class:`~orchestrator.recovery.EvaluatorSet`: a flight whose
    evaluator was lost is flown again on a live one (the dead replaced first).
    """
    from orchestrator.recovery import retry_lost

    def launch(j):
        handles = evaluators.handles
        return handles[j % len(handles)].fly.remote(task_refs[j], genomes[j])

    flights = retry_lost(range(len(genomes)), launch, lambda failed: evaluators.check(faults))
    return [flights[j] for j in range(len(genomes))]


def _genomes(setups: list[UavSetup], best: dict) -> list:
    return [best[s.uav_id]["genome"] for s in setups]


def _write_plan(writer, stage: str, uav_tasks, flights, arrays, terrain, weights0, bounds,
                fr_polygons):
    from orchestrator.plan_tables import path_columns, summary_rows

    for task, ev in zip(uav_tasks, flights, strict=True):
        writer.write("paths", path_columns(stage, task.uav_id, ev, arrays, terrain), part="0")
    rows = summary_rows(stage, uav_tasks, flights, arrays, weights0, bounds, fr_polygons)
    writer.write("summary", rows, part="0")
    return rows


def _info_bounds(scenario, arrays, uav_tasks) -> tuple[list[float], float]:
    """Each UAV's information bound and the team's (SPEC §11)."""
    from planning.objective.bound import info_bound, team_info_bound

    polygons = [r.polygon for r in scenario.regions.desired]
    v_max = float(scenario.aircraft.airspeed_fps[1])
    return ([info_bound(arrays, t, polygons, v_max) for t in uav_tasks],
            team_info_bound(arrays, uav_tasks, polygons, v_max))


def _turn_model(arrays):
    """The aircraft's kinematic response, calibrated on the 6-DOF once per run."""
    from planning.flight.autopilot import closed_loop_model
    from planning.paths.final.kinematics import calibrate_turn_model

    lo, hi = arrays.airspeed_range_fps
    return calibrate_turn_model(closed_loop_model(arrays.aircraft_model),
                                (lo, 0.5 * (lo + hi), hi))


def _survey_area(scenario, arrays, turn):
    """The survey grid's view of the regions, with the final stage's detour margin."""
    from planning.paths.final.problem import detour_margin_ft
    from planning.paths.survey import build_survey_area

    lo, hi = arrays.airspeed_range_fps
    margin = detour_margin_ft(turn, arrays, 0.5 * (lo + hi))
    return build_survey_area([r.polygon for r in scenario.regions.desired],
                             [r.polygon for r in scenario.regions.forbidden],
                             (scenario.roi.width_ft, scenario.roi.height_ft), margin,
                             arrays.cell_ft)


@dataclass
class _Session:
    """What both stages share inside one Ray session."""

    prep: Prepared
    evaluators: Any  # orchestrator.recovery.EvaluatorSet
    writer: Any
    progress: Any
    info: dict
    checkpoint: Any  # orchestrator.checkpoint.Checkpoint
    faults: Any  # orchestrator.recovery.FaultLog
    island_cls: Any
    injector: Any = None
    resume: bool = False


def _run_one_stage(stage: str, setups: list[UavSetup], params: ga.GaParams, sess: _Session,
                   stream: int, breeder=ga.classical_breeder, problem_refs=None, reuse=None,
                   team_aware: bool = False):
    """Start (or load) a stage's islands, run them to the end, pick each UAV's best.

    A stage the checkpoint says finished is not run again (its best paths come from there);
    on a resume the others continue from each UAV's newest usable epoch checkpoint. Returns
    ``(best, task refs, island handles per UAV)``; the islands keep running, for the next
    stage to load (``reuse``).
    """
    import ray

    from orchestrator.checkpoint import common_epoch, resume_point

    cfg = sess.prep.scenario.planner
    task_refs = [ray.put(s.task) for s in setups]
    done = sess.checkpoint.load_done(stage) if sess.resume else None
    if done is not None:
        best, stats = done
        sess.info["runtime"][stage] = {**stats, "resumed": "stage already done"}
        sess.progress and sess.progress.log(f"{stage}: done before the resume")
        return best, task_refs, reuse
    restored = None
    if sess.resume:
        restored = {}
        lockstep = team_aware and len(setups) > 1  # the UAVs resume from one epoch together
        at_most = (common_epoch(sess.checkpoint, stage, [s.uav_id for s in setups])
                   if lockstep else None)
        for s in setups:
            point = resume_point(sess.checkpoint, stage, s.uav_id, at_most)
            if point.checkpoint is not None:
                restored[s.uav_id] = point.checkpoint
            sess.faults.add("resumed", stage=stage, uav=s.uav_id,
                            epoch=None if point.checkpoint is None else point.checkpoint.epoch,
                            parts_removed=len(point.removed), skipped=point.skipped)
    t0 = time.perf_counter()
    streams = stage_streams(cfg.seed, stream, len(setups), cfg.islands.per_uav)
    uavs: list[UavStage] = start_stage(stage, setups, params, cfg, sess.evaluators.client(),
                                       task_refs, streams, sess.island_cls, breeder,
                                       problem_refs, reuse, restored, sess.faults)
    ray.get([h.ping.remote() for u in uavs for h in u.islands])
    sess.info["timings"][f"{stage}_islands_s"] = time.perf_counter() - t0
    sess.progress and sess.progress.log(
        f"{stage}: {len(uavs)} UAVs x {cfg.islands.per_uav} islands, population "
        f"{params.population}, up to {params.max_generations} generations")
    team_maps = None
    if team_aware and len(setups) > 1:
        def team_maps(stages):
            return _team_maps(stages, sess.evaluators, task_refs, sess.faults)

    stats = run_stage(stage, uavs, cfg.islands, sess.writer, sess.progress, sess.evaluators,
                      checkpoint=sess.checkpoint, faults=sess.faults,
                      island_cls=sess.island_cls, injector=sess.injector, team_maps=team_maps)
    sess.progress and sess.progress.close()
    sess.info["timings"][f"{stage}_s"] = stats["wall_s"]
    sess.info["runtime"][stage] = stats
    best = {u.uav_id: best_of(u) for u in uavs}
    sess.checkpoint.save_done(stage, best, stats)
    return best, task_refs, [u.islands for u in uavs]


def _team_maps(uavs: list[UavStage], evaluators, task_refs, faults=None) -> list:
    """Per UAV: the team map of the other UAVs' best plans now (team-aware, SPEC §11).

    A UAV's best plan is its reference best over its islands' states (:func:`best_of`), or,
    before its first generation, its first starting path; each is flown once on the
    evaluators for its DR-cell map, and UAV ``j``'s team map is the cell-wise best of the
    others'.
    """
    import numpy as np

    from orchestrator.recovery import retry_lost

    genomes = [best_of(u)["genome"] if u.states[0].generation >= 0 else u.states[0].genomes[0]
               for u in uavs]

    def launch(j):
        handles = evaluators.handles
        return handles[j % len(handles)].coverage.remote(task_refs[j], genomes[j])

    maps = retry_lost(range(len(uavs)), launch, lambda failed: evaluators.check(faults))
    out = []
    for j in range(len(uavs)):
        others = [maps[i] for i in range(len(uavs)) if i != j]
        out.append(np.maximum.reduce(others) if others else None)
    return out


def execute(prep: Prepared, progress=None, *, resume: bool = False,
            run_dir: Path | None = None, injector=None) -> RunOutcome:
    """Run everything after :func:`prepare`: run directory, Ray, GA stages, tables.

    ``run.json`` says ``running`` while the run goes, ``done`` at the end and ``failed`` (with
    the error) if an exception escapes; the exception is re-raised. Every UAV epoch is
    checkpointed (:mod:`orchestrator.checkpoint`). With ``resume``, ``run_dir`` is an existing
    run directory whose checkpoint the run continues from (:mod:`orchestrator.resume`).
    ``injector`` is a fault injector for tests (:mod:`orchestrator.faults`).
    """
    from orchestrator.checkpoint import Checkpoint
    from orchestrator.recovery import EvaluatorSet, FaultLog, owned
    from planning.objective import Weights
    from planning.world.arrays import build_scenario_arrays
    from planning.world.terrain import Terrain
    from results.runinfo import read_run_json, utc_now, write_run_json
    from results.writer import ResultsWriter
    from workers.evaluator import PoolClient, evaluator_actor_class

    scenario = prep.scenario
    if resume:
        info = read_run_json(run_dir)
        info.update(status="running", finished_utc=None, error=None)
        info.setdefault("resumed_utc", []).append(utc_now())
        info["timings"].update(prep.timings)
    else:
        run_dir = _create_run_dir(prep)
        info = _run_info(prep, run_dir)
    write_run_json(run_dir, info)
    writer = ResultsWriter(run_dir)
    checkpoint = Checkpoint(run_dir)
    faults = FaultLog(list(info.get("faults", [])))
    try:
        if not resume:
            _write_scenario_copy(run_dir, scenario)
            writer.write("distances", prep.table.rows(), part="0")
            writer.write("assignment", _assignment_rows(prep), part="0")
            writer.write("mtsp_generations", prep.mtsp.generation_rows(), part="0")
            checkpoint.save_prepared(prep.table, prep.mtsp)

        t0 = time.perf_counter()
        arrays = build_scenario_arrays(scenario)
        terrain = Terrain(arrays.heights_ft, arrays.cell_ft)
        weights0 = Weights.from_settings(scenario.planner.weights, arrays)
        seed_setups = _seed_setups(scenario, prep.table, prep.mtsp, arrays, terrain)
        info["timings"]["arrays_s"] = time.perf_counter() - t0
        info["kernels"] = _wait_for_kernels(prep, progress)

        t1 = time.perf_counter()
        with _RaySession(prep.options.address, prep.options.cpus) as session:
            import ray

            from workers.island import island_actor_class

            info["timings"]["ray_init_s"] = time.perf_counter() - t1
            t1 = time.perf_counter()
            n_eval = prep.options.cpus or session.n_cpus()
            arrays_ref = ray.put(arrays)
            evaluator_cls = evaluator_actor_class()
            warm_task = ray.put(seed_setups[0].task)

            def evaluator():
                h = evaluator_cls.remote(arrays_ref)
                return h, h.warm_up.remote(warm_task)

            evaluators = EvaluatorSet.start(n_eval, evaluator, PoolClient)
            # the islands' processes start while the evaluators warm up; stages load into them
            island_cls = island_actor_class()
            islands = [[island_cls.remote() for _ in range(scenario.planner.islands.per_uav)]
                       for _ in seed_setups]
            evaluators.wait_for_one(faults)  # on a shared cluster the others may come later
            handles, warm = evaluators.handles, evaluators.warm_up_s
            refined = checkpoint.load_setups(STAGE_SEED) if resume else None
            if refined is None:  # re-aim each UAV's plan on the evaluators: refine_plan
                refined = owned(ray.get([handles[j % len(handles)].refine.remote(s.task)
                                         for j, s in enumerate(seed_setups)]))
                checkpoint.save_setups(STAGE_SEED, refined)
            seed_setups = [_seed_setup(t, s.model, weights0, scenario.planner.seed_path
                                       .population) for t, s in zip(refined, seed_setups,
                                                                   strict=True)]
            info["timings"]["ray_start_s"] = time.perf_counter() - t1
            info["runtime"].update({"evaluators": n_eval, "evaluators_at_start": len(handles),
                                    "address": prep.options.address
                                    or os.environ.get("RAY_ADDRESS") or "local",
                                    "evaluator_warm_up_s": max(warm),
                                    "nodes": sorted({n["NodeManagerAddress"] for n in
                                                     ray.nodes() if n["Alive"]})})
            progress and progress.log(f"ray: {len(handles)} of {n_eval} evaluators ready in "
                                      f"{info['timings']['ray_start_s']:.1f} s")
            sess = _Session(prep, evaluators, writer, progress, info, checkpoint, faults,
                            island_cls, injector, resume)

            uav_tasks = [st.task.uav_task for st in seed_setups]
            bounds = _info_bounds(scenario, arrays, uav_tasks)
            t2 = time.perf_counter()
            turn = _turn_model(arrays)
            final_tasks = _final_tasks(scenario, seed_setups, weights0)
            final_refs = [ray.put(t) for t in final_tasks]
            surveys = plan_surveys(evaluators, final_tasks, _survey_area(scenario, arrays, turn),
                                   turn, scenario.planner.survey, faults)
            survey_flights = _reflown(evaluators, final_refs, [p.genome for p in surveys],
                                      faults)
            info["timings"]["survey_s"] = time.perf_counter() - t2
            picks = survey_picks(surveys, weights0, uav_tasks[0].tolerances,
                                 scenario.aircraft.min_agl_ft)
            stages = [(STAGE_SURVEY, uav_tasks, survey_flights, picks)]
            progress and progress.log(
                f"survey: planned in {info['timings']['survey_s']:.1f} s: " + "; ".join(
                    f"{p.uav_id} info {p.row[0]:.0f} ({p.airspeed_fps:.0f} ft/s, "
                    f"{p.agl_ft:.0f} ft AGL, lanes {sum(p.lanes_kept)}/{sum(p.lanes_total)})"
                    for p in surveys))
            refs = {p.uav_id: {"survey_info": float(p.row[0]), "info_bound": b}
                    for p, b in zip(surveys, bounds[0], strict=True)}
            seed_setups = [replace(st, references=refs[st.uav_id]) for st in seed_setups]
            if prep.options.planner == "survey":
                gens, elites = survey_ga_rows(surveys, picks, weights0,
                                              info["timings"]["survey_s"])
                writer.write("generations", gens, part="e00000")
                writer.write("elites", elites, part="e00000")
                writer.ensure("operators")
            else:
                seed_params = _params(scenario.planner.seed_path, _seed_operations())
                seed_best, seed_refs, islands = _run_one_stage(
                    STAGE_SEED, seed_setups, seed_params, sess, STREAM_SEED, reuse=islands)
                seed_flights = _reflown(evaluators, seed_refs, _genomes(seed_setups, seed_best),
                                        faults)
                stages.insert(0, (STAGE_SEED, uav_tasks, seed_flights, seed_best))

                t2 = time.perf_counter()
                final_setups, problems = _final_setups(
                    scenario, arrays, seed_setups, seed_best, seed_flights, weights0, terrain,
                    turn=turn, surveys=surveys, survey_flights=survey_flights)
                info["timings"]["final_setup_s"] = time.perf_counter() - t2
                final_params = _params(scenario.planner.final, _final_operations())
                final_best, final_refs, islands = _run_one_stage(
                    STAGE_FINAL, final_setups, final_params, sess, STREAM_FINAL,
                    breeder=_final_breeder(), problem_refs=[ray.put(p) for p in problems],
                    reuse=islands, team_aware=scenario.planner.final.team_aware)
                final_flights = _reflown(evaluators, final_refs,
                                         _genomes(final_setups, final_best), faults)
                stages.append((STAGE_FINAL, uav_tasks, final_flights, final_best))
            t2 = time.perf_counter()
            evaluators.kill()
            for h in (h for row in islands for h in row):
                ray.kill(h)

        summaries = {}
        for stage, tasks, flights, _best in stages:
            summaries[stage] = _write_plan(writer, stage, tasks, flights, arrays, terrain,
                                           weights0, bounds,
                                           [r.polygon for r in scenario.regions.forbidden])
        info["timings"]["tables_s"] = time.perf_counter() - t2
        stage, _tasks, _flights, best = stages[-1]
        team = summaries[stage][-1]
        info["result"] = {
            "stage": stage, "team_info": team["info"], "team_fitness_ref": team["fitness_ref"],
            "team_info_bound": team["info_bound"],
            "best": {k: {"island": v["island"], "fitness_ref": v["fitness_ref"],
                         "feasible": v["feasible"], "generation": v["generation"]}
                     for k, v in best.items()},
            "summary": {st: rows for st, rows in summaries.items()},
        }
        info["faults"] = faults.events
        info["status"] = "done"
        info["finished_utc"] = utc_now()
        write_run_json(run_dir, info)
        if progress:
            for st, rows in summaries.items():
                progress.summary(st, rows)
            progress.log(f"done -> {run_dir}")
        return RunOutcome(run_dir, best, {k: v for k, v in info["runtime"].items()
                                          if isinstance(v, dict)})
    except BaseException as exc:
        info["faults"] = faults.events
        info["status"] = "failed"
        info["error"] = f"{type(exc).__name__}: {exc}"
        info["finished_utc"] = utc_now()
        write_run_json(run_dir, info)
        raise


def _seed_operations():
    from planning.paths.seed_path import seed_operations

    return seed_operations()


def _final_operations():
    """The final stage's classical operations (its breeder adds the proposed ones)."""
    import planning.paths.final.operators  # noqa: F401  (registers final_crossover/-mutation)

    return (ga.Operation(("final_crossover",)), ga.Operation(("final_mutation",)))


def _final_breeder():
    from planning.paths.final import final_breeder

    return final_breeder
