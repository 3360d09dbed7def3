"""The Ray driver: the whole planning pipeline of one run (SPEC §1, §8, §9).

1. Load and validate the scenario, apply ``--budget`` and ``--seed`` (no Ray, nothing
   written; a bad scenario or an infeasible assignment stops here).
2. FR-aware distances (§5.3.1) and the mTSP (§5.3.2-5.3.7), in this process.
3. Create the run directory: ``run.json``, the scenario copy, ``tables/``, ``checkpoint/``.
4. Start (or join) Ray, put the scenario arrays in the object store once, start one evaluator
   actor per CPU and warm their kernels up; re-aim each UAV's straight-leg plan by flying it
   (:func:`planning.seed_path.refine_plan`, kept if it raises the plan's fitness).
5. Seed-path stage (§5.4), decomposed by UAV: ``islands.per_uav`` island actors per UAV run
   epochs of ``migration_interval`` generations; after each epoch of a UAV the driver writes
   its islands' generation rows and elites, then migrates each island's best ``migrants`` to
   its neighbours (ring or fully connected), which replace their worst. UAVs advance
   independently. A UAV stops when all its islands met the SameResult rule or
   ``max_generations``.
6. Team evaluation of the best paths; ``paths`` and ``summary`` tables (from the seed paths
   until the final GA of [6/8] exists).

Determinism
-----------
Every random stream is spawned from ``numpy.random.SeedSequence(planner.seed)`` in a fixed
order (:func:`stage_streams`): child 0 feeds the mTSP, child 1 the seed-path stage, child 2
is reserved for the final stage, child 3 for anything later. A stage's sequence is spawned
into one child per UAV (scenario order) and each of those into one per island (island
order). Migration is epoch-synchronous and evaluation results do not depend on the
evaluator, so a run's result depends only on its seed and settings — not on the number of
CPUs or on scheduling.
"""

from __future__ import annotations

import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planning import ga

__all__ = [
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
STAGE_FINAL = "final"  # [6/8]
_STREAM_MTSP, _STREAM_SEED, _STREAM_FINAL, _N_STREAMS = 0, 1, 2, 4


@dataclass(frozen=True)
class RunOptions:
    """What ``uavplan run`` was asked to do.

    Parameters
    ----------
    scenario : str or pathlib.Path
        Scenario YAML file.
    out : str or pathlib.Path, optional
        Run directory (default ``runs/<name>-<UTC time>``); must not hold a run already.
    seed : int, optional
        Overrides ``planner.seed``.
    budget : {"quick", "standard", "paper"}, optional
        Preset (:mod:`orchestrator.budget`); default: the file's settings.
    address : str, optional
        Ray cluster address; default: ``RAY_ADDRESS`` if set (``ray job submit``), else a
        local instance on 127.0.0.1.
    cpus : int, optional
        Evaluators (and, locally, Ray's CPUs); default: every CPU of the cluster.
    """

    scenario: str | Path
    out: str | Path | None = None
    seed: int | None = None
    budget: str | None = None
    address: str | None = None
    cpus: int | None = None


@dataclass
class Prepared:
    """Everything decided before Ray starts."""

    options: RunOptions
    scenario: Any
    table: Any  # planning.distances.DistanceTable
    mtsp: Any  # planning.mtsp.MtspResult
    timings: dict[str, float] = field(default_factory=dict)


@dataclass
class RunOutcome:
    """What a finished run reports."""

    run_dir: Path
    best: dict[str, dict]  # uav_id -> {island, fitness, genome, components}
    runtime: dict[str, float]


# --------------------------------------------------------------------------- streams


def stage_streams(seed: int, stage: int, n_uavs: int,
                  per_uav: int) -> list[list[np.random.Generator]]:
    """Per-island Generators ``[uav][island]`` of stage ``stage`` (see module docstring)."""
    stage_seq = np.random.SeedSequence(seed).spawn(_N_STREAMS)[stage]
    return [[np.random.Generator(np.random.PCG64(s)) for s in uav_seq.spawn(per_uav)]
            for uav_seq in stage_seq.spawn(n_uavs)]


def mtsp_stream(seed: int) -> np.random.Generator:
    """The mTSP's Generator."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed).spawn(_N_STREAMS)[
        _STREAM_MTSP]))


def migration_sources(topology: str, n: int) -> list[list[int]]:
    """``sources[j]``: the islands whose migrants island ``j`` receives, in order.

    Ring: island ``i`` sends to ``(i + 1) % n``. Fully connected: every island sends to every
    other. One island: no migration.
    """
    if n < 2:
        return [[] for _ in range(n)]
    if topology == "ring":
        return [[(j - 1) % n] for j in range(n)]
    if topology == "full":
        return [[i for i in range(n) if i != j] for j in range(n)]
    raise ValueError(f"unknown topology {topology!r} (ring or full)")


# --------------------------------------------------------------------------- preparation


def prepare(options: RunOptions, progress=None) -> Prepared:
    """Load, validate, configure, compute distances and solve the mTSP (no Ray, no files).

    Raises
    ------
    scenarios.loader.ScenarioError
        If the scenario is invalid.
    ValueError
        If the budget or seed is invalid.
    planning.mtsp.InfeasibleAssignmentError
        If no assignment satisfies the constraints.
    """
    from orchestrator.budget import apply_budget
    from planning import distances, mtsp
    from scenarios.loader import load_scenario

    t0 = time.perf_counter()
    scenario = apply_budget(load_scenario(options.scenario), options.budget, options.seed)
    t1 = time.perf_counter()
    pts, ids = mtsp.scenario_points(scenario)
    forbidden = [r.polygon for r in scenario.regions.forbidden]
    table = distances.distance_matrix(pts, ids, forbidden, scenario.planner.distance_method)
    t2 = time.perf_counter()
    if progress:
        progress.log(f"distances: {len(ids)} points ({table.method}) in {t2 - t1:.1f} s")
    problem = mtsp.problem_from_scenario(scenario, table)
    mtsp.check_feasibility(problem)
    # no wall-clock limit: it would make the assignment depend on the machine's speed
    settings = mtsp.settings_from_scenario(scenario)
    result = mtsp.solve_mtsp(problem, settings, mtsp_stream(scenario.planner.seed))
    t3 = time.perf_counter()
    if progress:
        progress.log(f"mtsp: cost {result.cost:.0f} after {len(result.generations)} generations "
                     f"in {t3 - t2:.1f} s: " + "; ".join(
                         f"{u.uav_id} {'-'.join(u.dr_ids)}" for u in result.uavs))
    return Prepared(options, scenario, table, result,
                    {"load_s": t1 - t0, "distances_s": t2 - t1, "mtsp_s": t3 - t2})


def _default_run_dir(scenario) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S", time.gmtime())
    return Path("runs") / f"{scenario.name}-{stamp}"


def _create_run_dir(prep: Prepared) -> Path:
    out = Path(prep.options.out) if prep.options.out else _default_run_dir(prep.scenario)
    if (out / "run.json").exists():
        raise FileExistsError(f"{out} already holds a run (run.json); choose another --out")
    out.mkdir(parents=True, exist_ok=True)
    (out / "tables").mkdir(exist_ok=True)
    (out / "checkpoint").mkdir(exist_ok=True)
    return out


def _write_scenario_copy(run_dir: Path, scenario) -> None:
    import yaml

    from results.writer import atomic_write_bytes

    if scenario.source_path is not None and Path(scenario.source_path).is_file():
        src = Path(scenario.source_path)
        atomic_write_bytes(run_dir / "scenario.yaml", src.read_bytes())
        if scenario.terrain.method == "file" and scenario.terrain.file:
            terrain = scenario.base_dir / scenario.terrain.file
            if terrain.is_file():
                shutil.copyfile(terrain, run_dir / Path(scenario.terrain.file).name)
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
        "settings": sc.to_dict()["planner"],
        "versions": versions(),
        "status": "running",
        "created_utc": utc_now(),
        "finished_utc": None,
        "timings": dict(prep.timings),
        "runtime": {},
        "streams": "SeedSequence(seed).spawn(4): 0 mtsp, 1 seed stage, 2 final stage; "
                   "stage -> spawn(#uav) -> spawn(islands.per_uav)",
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


# --------------------------------------------------------------------------- seed stage


def _seed_params(settings) -> ga.GaParams:
    from planning.seed_path import seed_operations

    sp = settings.seed_path
    return ga.GaParams(population=sp.population, elites=sp.elites,
                       max_generations=sp.max_generations,
                       same_result_limit=sp.same_result_limit, operations=seed_operations())


@dataclass
class _UavStage:
    """One UAV's GA stage on the driver side."""

    uav_id: str
    params: ga.GaParams
    islands: list  # actor handles
    task: Any  # the task object (kept for the final re-flight)
    model: Any
    stopped: bool = False
    generation: int = -1
    reports: list = field(default_factory=list)


def _seed_stage_inputs(scenario, table, mtsp_result, arrays, terrain):
    """Per UAV: (layout, uav_task, weights, model) of the seed-path stage."""
    from planning import objective, seed_path
    from planning.weights import Weights
    from workers.evaluator import ObjectiveFitness, SeedPathTask

    weights0 = Weights.from_settings(scenario.planner.weights, arrays)
    dr_ids = {u.uav_id: list(u.dr_ids) for u in mtsp_result.uavs}
    out = []
    for j, uav in enumerate(scenario.uavs):
        order = dr_ids[uav.id]
        legs = seed_path.route_legs(table, [f"{uav.id}.start", *order, f"{uav.id}.final"])
        task = objective.task_from_scenario(scenario, j, order, arrays=arrays)
        layout = seed_path.build_layout(
            uav, scenario.aircraft, legs, roi_ft=(scenario.roi.width_ft, scenario.roi.height_ft),
            mutation_rate=scenario.planner.seed_path.mutation_rate, terrain=terrain,
            dr_areas_ft2=[float(arrays.dr_areas_ft2[k]) for k in task.dr_order])
        model = ObjectiveFitness(task, scenario.planner.weights, arrays.n_dr)
        out.append((layout, SeedPathTask(layout, task, weights0), weights0, model))
    return out


def _generation_rows(stage: str, uav_id: str, records: list[dict]) -> list[dict]:
    from results.schemas import COMPONENTS, WEIGHTS

    rows = []
    for r in records:
        row = {"stage": stage, "uav_id": uav_id, "island": r["island"],
               "generation": r["generation"], "best_fitness": r["best_fitness"],
               "mean_fitness": r["mean_fitness"], "std_fitness": r["std_fitness"],
               "worst_fitness": r["worst_fitness"], "evaluations": r["evaluations"],
               "immigrants": r["immigrants"], "wall_s": r["wall_s"]}
        row.update({c: float(r["components"][k]) for k, c in enumerate(COMPONENTS)})
        row.update({"w_" + w: float(r["weights"][w]) for w in WEIGHTS})
        rows.append(row)
    return rows


def _elite_rows(stage: str, uav_id: str, elites: list[dict]) -> list[dict]:
    from results.schemas import COMPONENTS

    rows = []
    for e in elites:
        row = {"stage": stage, "uav_id": uav_id, "island": e["island"],
               "generation": e["generation"], "rank": e["rank"], "fitness": e["fitness"],
               "genome": np.asarray(e["genome"], dtype=np.float32)}
        row.update({c: float(e["components"][k]) for k, c in enumerate(COMPONENTS)})
        rows.append(row)
    return rows


def _run_stage(stage: str, uavs: list[_UavStage], islands_cfg, writer, progress,
               n_evaluators: int) -> dict[str, float]:
    """Epoch loop of one GA stage over every UAV; returns runtime figures.

    UAVs are independent, so each advances at its own pace: as soon as all islands of a UAV
    have finished epoch ``e``, its rows are written (part ``e<e>``), its islands exchange
    migrants and start epoch ``e + 1`` while other UAVs' islands keep the evaluators busy.
    Within a UAV, migration is epoch-synchronous, so the result does not depend on timing.
    """
    import ray

    t0 = time.perf_counter()
    busy, evals = 0.0, 0
    sources = {u.uav_id: migration_sources(islands_cfg.topology, len(u.islands)) for u in uavs}
    gens_per_epoch = islands_cfg.migration_interval
    epoch = {u.uav_id: 0 for u in uavs}
    latest: dict[tuple[str, int], dict] = {}
    pending = {u.uav_id: [h.run_epoch.remote(gens_per_epoch) for h in u.islands] for u in uavs}
    by_id = {u.uav_id: u for u in uavs}
    ready: set = set()
    while pending:
        waiting = [r for refs in pending.values() for r in refs if r not in ready]
        if waiting:  # block (no polling) until at least one more island finishes its epoch
            done, _ = ray.wait(waiting, num_returns=1)
            ready.update(done)
            done, _ = ray.wait(waiting, num_returns=len(waiting), timeout=0)
            ready.update(done)
        for uav_id in [k for k, refs in pending.items() if all(r in ready for r in refs)]:
            ready.difference_update(pending[uav_id])
            u = by_id[uav_id]
            reports = ray.get(pending.pop(uav_id))
            rows, elite_rows, shown = [], [], []
            for rep in reports:
                rows += _generation_rows(stage, uav_id, rep.records)
                elite_rows += _elite_rows(stage, uav_id, rep.elites)
                busy += rep.eval_s
                evals += rep.evaluations
                row = {"uav_id": uav_id, "island": rep.island, "generation": rep.generation,
                       "max_generations": u.params.max_generations,
                       "best_fitness": rep.best_fitness, "stopped": rep.stopped}
                latest[(uav_id, rep.island)] = row
                shown.append(row)
            u.generation = min(rep.generation for rep in reports)
            u.reports = reports
            u.stopped = all(rep.stopped for rep in reports)
            if not u.stopped:  # keep the islands busy first, write afterwards
                if islands_cfg.migrants > 0 and len(u.islands) > 1:
                    out = [h.emigrants.remote(islands_cfg.migrants) for h in u.islands]
                    ray.get([h.immigrate.remote(*[out[i] for i in sources[uav_id][j]])
                             for j, h in enumerate(u.islands)])
                pending[uav_id] = [h.run_epoch.remote(gens_per_epoch) for h in u.islands]
            part = f"e{epoch[uav_id]:05d}"
            writer.write("generations", rows, part=part)
            writer.write("elites", elite_rows, part=part)
            epoch[uav_id] += 1
            if progress:
                wall = time.perf_counter() - t0
                left = sum(v.params.max_generations - max(v.generation, 0)
                           for v in uavs if not v.stopped)
                done = sum(max(v.generation, 0) for v in uavs)
                eta = wall / max(done, 1) * left
                progress.epoch(stage, list(latest.values()) if progress.tty else shown,
                               evals / max(wall, 1e-9), eta)
    wall = time.perf_counter() - t0
    return {"wall_s": wall, "eval_busy_s": busy, "evaluations": evals,
            "epochs": max(epoch.values()), "evals_per_s": evals / max(wall, 1e-9),
            "utilization": busy / max(wall * n_evaluators, 1e-9)}


def _best_of(u: _UavStage) -> dict:
    import ray

    states = ray.get([h.get_state.remote() for h in u.islands])
    k = int(np.argmax([s.fitness[0] for s in states]))  # ties: lowest island index
    s = states[k]
    return {"island": k, "fitness": float(s.fitness[0]), "genome": s.genomes[0].copy(),
            "components": s.components[0].copy(), "weights": s.weights,
            "generation": s.generation, "states": states}


# --------------------------------------------------------------------------- final tables


def _paths_and_summary(scenario, arrays, terrain, flights, uav_stages, best, writer):
    """Write ``paths`` and ``summary`` (team last) from the re-flown best paths.

    ``flights`` are the :class:`planning.objective.Evaluation` of each UAV's best genome with
    trajectory (0.1 s samples) and coverage kept.
    """
    from planning.objective import combine_team
    from results.schemas import PATH_COLUMNS

    evals, weights = [], []
    region_ids = np.array(list(arrays.dr_ids) + list(arrays.fr_ids) + [None], dtype=object)
    n_dr = len(arrays.dr_ids)
    for u, ev in zip(uav_stages, flights, strict=True):
        b = best[u.uav_id]
        evals.append(ev)
        weights.append(b["weights"])
        traj = ev.trajectory
        cols = {"uav_id": [u.uav_id] * len(traj)}
        for c in PATH_COLUMNS:
            if c == "terrain_ft":
                cols[c] = np.asarray(terrain.height_at(
                    np.clip(traj["east_ft"], 0, scenario.roi.width_ft),
                    np.clip(traj["north_ft"], 0, scenario.roi.height_ft)), dtype=np.float64)
            else:
                cols[c] = np.asarray(traj[c], dtype=np.float64)
        idx = np.where(ev.sample_dr >= 0, ev.sample_dr,
                       np.where(ev.sample_fr >= 0, n_dr + ev.sample_fr, len(region_ids) - 1))
        cols["region_id"] = region_ids[idx].tolist()
        writer.write("paths", cols, part="seed")
    team = combine_team(arrays, evals, weights)
    rows = []
    for u, ev in zip(uav_stages, evals, strict=True):
        assigned = list(u.task.uav_task.dr_order)
        rows.append({
            "uav_id": u.uav_id, "info": ev.components.info,
            "dr_visited": int(sum(bool(ev.dr_entered[k]) for k in assigned)),
            "dr_assigned": len(assigned), "forbidden_s": ev.forbidden_s,
            "final_error_ft": ev.components.final_dist_ft,
            "energy_ft_lbf": ev.components.energy_ft_lbf,
            "path_length_ft": ev.path_length_ft,
            "mission_time_s": float(u.task.layout.n_steps),
        })
    rows.append({
        "uav_id": "team", "info": team.info, "dr_visited": int(np.sum(team.dr_entered)),
        "dr_assigned": sum(r["dr_assigned"] for r in rows),
        "forbidden_s": sum(r["forbidden_s"] for r in rows),
        "final_error_ft": max(r["final_error_ft"] for r in rows),
        "energy_ft_lbf": sum(r["energy_ft_lbf"] for r in rows),
        "path_length_ft": sum(r["path_length_ft"] for r in rows),
        "mission_time_s": max(r["mission_time_s"] for r in rows),
    })
    writer.write("summary", rows, part="seed")
    return team, evals


# --------------------------------------------------------------------------- the run


def execute(prep: Prepared, progress=None) -> RunOutcome:
    """Run everything after :func:`prepare`: run directory, Ray, GA stages, tables.

    ``run.json`` says ``running`` while the run goes, ``done`` at the end and ``failed`` (with
    the error) if an exception escapes; the exception is re-raised.
    """
    from planning.scenario_arrays import build_scenario_arrays
    from planning.terrain import Terrain
    from results.runinfo import utc_now, write_run_json
    from results.writer import ResultsWriter
    from workers.evaluator import PoolClient, TaskHandle, evaluator_actor_class
    from workers.island import island_actor_class

    scenario = prep.scenario
    run_dir = _create_run_dir(prep)
    info = _run_info(prep, run_dir)
    write_run_json(run_dir, info)
    writer = ResultsWriter(run_dir)
    try:
        _write_scenario_copy(run_dir, scenario)
        writer.write("distances", prep.table.rows(), part="0")
        writer.write("assignment", prep.mtsp.assignment_rows(), part="0")
        writer.write("mtsp_generations", prep.mtsp.generation_rows(), part="0")

        t0 = time.perf_counter()
        arrays = build_scenario_arrays(scenario)
        terrain = Terrain(arrays.heights_ft, arrays.cell_ft)
        inputs = _seed_stage_inputs(scenario, prep.table, prep.mtsp, arrays, terrain)
        info["timings"]["arrays_s"] = time.perf_counter() - t0

        with _RaySession(prep.options.address, prep.options.cpus) as session:
            import ray

            t1 = time.perf_counter()
            n_eval = prep.options.cpus or session.n_cpus()
            arrays_ref = ray.put(arrays)
            evaluator_cls = evaluator_actor_class()
            evaluators = [evaluator_cls.remote(arrays_ref) for _ in range(n_eval)]
            task_refs = [ray.put(task) for _, task, _, _ in inputs]
            warm = [e.warm_up.remote(task_refs[0]) for e in evaluators]
            # re-aim each UAV's plan on the (warming) evaluators: seed_path.refine_plan
            refined = ray.get([evaluators[j % n_eval].refine.remote(task_refs[j])
                               for j in range(len(inputs))])
            inputs = [(t.layout, t, w, m) for t, (_, _, w, m) in zip(refined, inputs,
                                                                    strict=True)]
            task_refs = [ray.put(t) for t in refined]
            pool = PoolClient(evaluators)

            # seed-path stage: islands start while the evaluators compile their kernels
            cfg = scenario.planner
            params = _seed_params(cfg)
            streams = stage_streams(cfg.seed, _STREAM_SEED, len(scenario.uavs),
                                    cfg.islands.per_uav)
            island_cls = island_actor_class()
            from planning.seed_path import initial_population

            uav_stages = []
            for j, (layout, task, weights0, model) in enumerate(inputs):
                handles = []
                for i in range(cfg.islands.per_uav):
                    rng = streams[j][i]
                    genomes = initial_population(layout, params.population, rng)
                    state = ga.new_state(STAGE_SEED, layout.uav_id, i, genomes, weights0, rng)
                    handles.append(island_cls.remote(
                        state, params, model, layout, pool, TaskHandle(task_refs[j]),
                        cfg.weights.adapt_every, params.elites))
                uav_stages.append(_UavStage(layout.uav_id, params, handles, task, model))
            ray.get(warm + [h.ping.remote() for u in uav_stages for h in u.islands])
            info["timings"]["ray_start_s"] = time.perf_counter() - t1
            info["runtime"].update({"evaluators": n_eval, "address": prep.options.address
                                    or os.environ.get("RAY_ADDRESS") or "local"})
            progress and progress.log(f"ray: {n_eval} evaluators and "
                                      f"{sum(len(u.islands) for u in uav_stages)} islands ready "
                                      f"in {info['timings']['ray_start_s']:.1f} s")
            progress and progress.log(
                f"seed: {len(uav_stages)} UAVs x {cfg.islands.per_uav} islands, population "
                f"{params.population}, up to {params.max_generations} generations")
            stats = _run_stage(STAGE_SEED, uav_stages, cfg.islands, writer, progress, n_eval)
            progress and progress.close()
            info["timings"]["seed_s"] = stats["wall_s"]
            info["runtime"]["seed"] = stats
            best = {u.uav_id: _best_of(u) for u in uav_stages}
            for h in [h for u in uav_stages for h in u.islands]:
                ray.kill(h)
            t2 = time.perf_counter()
            # re-fly the best paths on the (warm) evaluators, one UAV each
            flights = ray.get([evaluators[j % n_eval].fly.remote(task_refs[j],
                                                                 best[u.uav_id]["genome"])
                               for j, u in enumerate(uav_stages)])
            for h in evaluators:
                ray.kill(h)

        team, _ = _paths_and_summary(scenario, arrays, terrain, flights, uav_stages, best,
                                     writer)
        info["timings"]["team_s"] = time.perf_counter() - t2
        info["result"] = {
            "team_info": team.info, "team_fitness": team.fitness,
            "best": {k: {"island": v["island"], "fitness": v["fitness"],
                         "generation": v["generation"]} for k, v in best.items()},
        }
        info["status"] = "done"
        info["finished_utc"] = utc_now()
        write_run_json(run_dir, info)
        progress and progress.log(
            f"done: team info {team.info:.4g}; " + "; ".join(
                f"{k} fitness {v['fitness']:.4g}" for k, v in best.items()) + f" -> {run_dir}")
        for v in best.values():
            v.pop("states", None)
        return RunOutcome(run_dir, best, info["runtime"].get("seed", {}))
    except BaseException as exc:
        info["status"] = "failed"
        info["error"] = f"{type(exc).__name__}: {exc}"
        info["finished_utc"] = utc_now()
        write_run_json(run_dir, info)
        raise

