"""``uavplan bench plan``: plan quality across scenarios, seeds and budgets (SPEC §7).

Runs ``python -m orchestrator run SCENARIO --budget B --seed S --out DIR --quiet --cpus C`` as
a subprocess for every scenario, seed and budget, each in its own run directory under
``--out``, named ``<scenario>-<budget>-s<seed>`` (``<scenario>`` is the file name without
``.yaml``). Each run's end-to-end wall time (``time.perf_counter`` around the subprocess) is
kept in the small ``bench.json`` of its run directory. With ``--resume`` a run directory whose
``run.json`` says ``done`` is not run again, any other is deleted and run again, so a long
matrix can be continued after an interruption. Every run uses one snapshot of the code, so
edits made meanwhile do not leak in.

``--ablation`` adds, for every scenario and seed at budget ``standard``, a run *classical
only* (``<scenario>-standard-s<seed>-classical``): a copy of the scenario written next to the
run directories, its ``planner`` section the proposed run's resolved settings (the standard
preset applied; the copy is run without ``--budget``, whose preset would cap the generations)
with ``final.operators: []`` and ``final.max_generations`` = ``final.same_result_limit`` =
:func:`classical_generations` of the proposed run's final-stage evaluations, so the classical
run simulates at least as many paths.

The printed JSON object:

``runs``
    One entry per run directory: ``name``, ``run_dir``, ``scenario``, ``budget``, ``seed``,
    ``variant`` (``proposed`` or ``classical``), ``status`` (of ``run.json``, ``missing``
    without one), ``wall_s``, ``evaluations`` (``seed``, ``final``: paths simulated by each GA
    stage), ``final_settings`` (population, elites, max_generations, same_result_limit and
    the number of proposed operators of the final stage), ``uavs`` (per UAV id, ``seed`` and
    ``final``: the figures of :data:`QUALITY` from the ``summary`` table), ``team`` (``seed``
    and ``final``: the team's ``info`` and ``fitness_ref``), ``info_ratio`` (final team info /
    seed team info), ``meets_tolerances`` (every UAV of the final plan within
    :data:`TOLERANCES`) and ``failures`` (``uav``, ``tolerance``, ``value``, ``limit`` of each
    miss).
``targets``
    Of the ``proposed`` runs: ``tolerances`` (runs, met, fraction; target 1.0),
    ``info_ratio_standard`` (the lowest ratio of the standard runs; target >= 1.10) and
    ``paper_s1_quick_wall`` (the longest paper-s1 quick run; target <= 300 s). Each has
    ``ok``: ``None`` when no run qualifies.
``ablation``
    ``None`` without classical runs; else ``pairs`` (per scenario and seed: evaluations and
    team final ``fitness_ref`` of both variants, which is ``higher``, the tolerance results of
    both), ``proposed_higher`` / ``compared`` with the sentence ``proposed higher on N of M
    runs``, and ``tolerances_met`` (``proposed``, ``classical``) with ``tolerances met:
    proposed k, classical j``.
``machine``
    ``cpu_count``, ``cpus`` (evaluators per run), ``load_before`` / ``load_after`` (1-minute
    load average around the whole benchmark), ``total_wall_s``, ``out``.

``--markdown FILE`` also writes the runs (one row per run and UAV, seed path → final plan)
and the ablation as Markdown tables; ``--collect-only`` reads the run directories already
under ``--out`` and runs nothing.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

from benchmarks.machine import ROOT, load_average, snapshot
from results.schemas import TEAM_ID

__all__ = [
    "QUALITY",
    "TOLERANCES",
    "RunSpec",
    "ablation_summary",
    "classical_generations",
    "classical_scenario",
    "collect",
    "main",
    "markdown",
    "plan_matrix",
    "read_run",
    "run",
    "targets",
    "uav_failures",
]


DEFAULT_SCENARIOS = ("scenarios/paper-s1.yaml", "scenarios/paper-s2.yaml",
                     "scenarios/paper-s3.yaml")
DEFAULT_SEEDS = (1, 2, 3)
DEFAULT_BUDGETS = ("quick", "standard")
_BUDGET_ORDER = ("quick", "standard", "paper")
ABLATION_BUDGET = "standard"
BENCH_JSON = "bench.json"

#: Plan-quality columns of the ``summary`` table reported per UAV and stage.
QUALITY: tuple[str, ...] = (
    "forbidden_s", "outside_roi_s", "final_error_ft", "final_alt_error_ft", "dr_visited",
    "dr_assigned", "min_agl_ft", "info", "fitness_ref", "info_bound", "over_dr_s",
    "over_new_dr_s", "mission_time_s", "fr_clearance_ft", "edge_clearance_ft",
)
#: The stages a run's ``summary`` holds, in run order.
STAGES: tuple[str, ...] = ("seed", "survey", "final")

#: Tolerances of a good plan (SPEC §7): upper limits of ``summary`` columns. Besides these,
#: every assigned DR visited and no clearance violation (min AGL >= ``aircraft.min_agl_ft``).
TOLERANCES: dict[str, float] = {
    "forbidden_s": 0.0,
    "outside_roi_s": 0.0,
    "final_error_ft": 200.0,
    "final_alt_error_ft": 100.0,
}

INFO_RATIO_TARGET = 1.10
#: Final team info over the survey grid's (SPEC §11): never below it; these at the budgets.
SURVEY_RATIO_TARGETS = {"quick": 1.10, "standard": 1.30}
S1_QUICK_TARGET_S = 300.0
_DEFAULT_MIN_AGL_FT = 300.0  # the scenario default (README, aircraft.min_agl_ft)

_NAME = re.compile(r"^(?P<scenario>.+)-(?P<budget>quick|standard|paper)-s(?P<seed>\d+)"
                   r"(?P<classical>-classical)?$")


# --------------------------------------------------------------------------- the matrix


@dataclass(frozen=True)
class RunSpec:
    """One run of the benchmark.

    Parameters
    ----------
    scenario : pathlib.Path
        The scenario file (absolute).
    budget : str
        Budget preset; for a classical run the budget of the proposed run it is compared with.
    seed : int
        Run seed (``--seed``).
    variant : {"proposed", "classical"}
        ``classical``: the ablation run with ``planner.final.operators: []``.
    """

    scenario: Path
    budget: str
    seed: int
    variant: str = "proposed"

    @property
    def stem(self) -> str:
        """The scenario's file name without ``.yaml``."""
        return self.scenario.stem

    @property
    def name(self) -> str:
        """Run directory name: ``<scenario>-<budget>-s<seed>[-classical]``."""
        return run_name(self.stem, self.budget, self.seed, self.variant)

    @property
    def proposed_name(self) -> str:
        """Name of the proposed-operator run this run is compared with (itself if proposed)."""
        return run_name(self.stem, self.budget, self.seed, "proposed")


def run_name(scenario: str, budget: str, seed: int, variant: str = "proposed") -> str:
    """Run directory name ``<scenario>-<budget>-s<seed>``, ``-classical`` for the ablation."""
    return f"{scenario}-{budget}-s{seed}" + ("-classical" if variant == "classical" else "")


def _scenario_path(name: str) -> Path:
    """``name`` as an absolute path: relative to the working directory, else to the repo."""
    p = Path(name)
    if not p.is_absolute() and not p.exists() and (ROOT / p).exists():
        p = ROOT / p
    return p.resolve()


def plan_matrix(scenarios: Iterable[str], seeds: Iterable[int], budgets: Iterable[str],
                ablation: bool = False) -> list[RunSpec]:
    """Every run of the benchmark, in the order they are run.

    Parameters
    ----------
    scenarios : iterable of str
        Scenario files.
    seeds : iterable of int
        Run seeds.
    budgets : iterable of str
        Budget presets.
    ablation : bool
        Add a classical run per scenario and seed (and the standard run it needs, if
        ``budgets`` lacks ``standard``), right after that run.

    Returns
    -------
    list of RunSpec
        Per scenario, per seed: the budgets in the given order, then the classical run.
    """
    budgets = list(dict.fromkeys(budgets))
    if ablation and ABLATION_BUDGET not in budgets:
        budgets.append(ABLATION_BUDGET)
    specs = []
    for scenario in scenarios:
        path = _scenario_path(scenario)
        for seed in seeds:
            specs += [RunSpec(path, b, int(seed)) for b in budgets]
            if ablation:
                specs.append(RunSpec(path, ABLATION_BUDGET, int(seed), "classical"))
    return specs


# --------------------------------------------------------------------------- the ablation


def classical_generations(evaluations: int, population: int, elites: int, islands: int) -> int:
    """Generations a classical final stage needs to simulate at least ``evaluations`` paths.

    Each island evaluates its initial population once, then per generation the children that
    replace all but the survivors: ``population - elites``, or one fewer when the island's
    best under the reference rule is not among the elites and survives too
    (:func:`planning.ga.engine.survivors`). The lower bound ``population - elites - 1`` is
    used, so the count is reached whatever survives.

    Parameters
    ----------
    evaluations : int
        Final-stage evaluations of the proposed run (``run.json`` ``runtime.final``).
    population, elites : int
        Final-stage population and elites (``settings.final``).
    islands : int
        Islands of the stage: ``planner.islands.per_uav`` x number of UAVs.

    Returns
    -------
    int
        ``max_generations`` (>= 1).
    """
    children = max(1, population - elites - 1)
    rest = evaluations - islands * population
    return max(1, math.ceil(rest / (islands * children)))


def classical_scenario(doc: Mapping, proposed_info: Mapping) -> dict:
    """The scenario of the classical run of an ablation pair (its ``terrain.file`` as written).

    Parameters
    ----------
    doc : mapping
        The scenario file's contents (``yaml.safe_load``).
    proposed_info : mapping
        ``run.json`` of the proposed run (same scenario, seed, budget ``standard``).

    Returns
    -------
    dict
        ``doc`` with ``planner`` = the proposed run's resolved settings, and in
        ``planner.final``: ``operators: []``, ``max_generations`` = ``same_result_limit`` =
        :func:`classical_generations` (SameResult then never stops it early).
    """
    out = copy.deepcopy(dict(doc))
    planner = copy.deepcopy(proposed_info["settings"])
    final = planner["final"]
    islands = int(planner["islands"]["per_uav"]) * len(out["uavs"])
    evaluations = int(proposed_info["runtime"]["final"]["evaluations"])
    g = classical_generations(evaluations, int(final["population"]), int(final["elites"]),
                              islands)
    final.update(operators=[], max_generations=g, same_result_limit=g)
    out["planner"] = planner
    return out


def _write_classical_scenario(spec: RunSpec, proposed_dir: Path, dest: Path) -> Path:
    """Write the classical run's scenario copy (:func:`classical_scenario`) to ``dest``."""
    import yaml

    from planning.world.files import copy_named_files
    from results.runinfo import read_run_json

    doc = yaml.safe_load(spec.scenario.read_text())
    data = classical_scenario(doc, read_run_json(proposed_dir))
    copy_named_files(spec.scenario.parent, data, dest.parent)  # the copy's own files
    header = (f"# {spec.name}: {spec.scenario.name} with the resolved settings of "
              f"{proposed_dir.name}, classical operators only (uavplan bench plan)\n")
    dest.write_text(header + yaml.safe_dump(data, sort_keys=False))
    return dest


# --------------------------------------------------------------------------- running


def _call(cmd: Sequence[str], code: Path) -> tuple[int, str]:
    """Run ``cmd`` with the snapshot ``code`` first on the path; return (exit code, stderr)."""
    env = dict(os.environ, PYTHONPATH=str(code))
    proc = subprocess.run(list(cmd), cwd=code, env=env, capture_output=True, text=True)
    return proc.returncode, proc.stderr


def _command(scenario: Path, budget: str | None, seed: int, run_dir: Path,
             cpus: int) -> list[str]:
    """The ``python -m orchestrator run`` command line of one run."""
    cmd = [sys.executable, "-m", "orchestrator", "run", str(scenario)]
    if budget is not None:
        cmd += ["--budget", budget]
    return [*cmd, "--seed", str(seed), "--out", str(run_dir), "--quiet", "--cpus", str(cpus)]


def _status(run_dir: Path) -> str:
    """``status`` of the run's ``run.json``; ``missing`` without one (or unreadable)."""
    try:
        return json.loads((run_dir / "run.json").read_text()).get("status", "missing")
    except (OSError, ValueError):
        return "missing"


def _is_done(run_dir: Path) -> bool:
    """Whether ``run_dir`` holds a finished run (``run.json`` status ``done``)."""
    return _status(run_dir) == "done"


def _write_json(path: Path, data: Mapping) -> None:
    """Write ``data`` as JSON to ``path`` atomically."""
    from results.writer import atomic_write_bytes

    atomic_write_bytes(path, (json.dumps(_plain(data), indent=2) + "\n").encode())


def _check_out(out: Path, specs: Sequence[RunSpec], resume: bool) -> None:
    """Refuse to overwrite run directories unless ``resume``.

    Raises
    ------
    FileExistsError
        If ``out`` already holds one of the runs and ``resume`` is false.
    """
    if resume:
        return
    taken = [s.name for s in specs if (out / s.name).exists()]
    if taken:
        raise FileExistsError(f"{out} already holds {', '.join(taken)}: pass --resume to "
                              "continue that matrix, or another --out")


def _run_one(spec: RunSpec, out: Path, code: Path, cpus: int, resume: bool, log) -> None:
    """Run ``spec`` into ``out/<name>`` unless done (``resume``); write its ``bench.json``."""
    run_dir = out / spec.name
    if resume and _is_done(run_dir):
        log(f"{spec.name}: done already, kept")
        return
    if run_dir.exists():
        shutil.rmtree(run_dir)
    scenario, budget = spec.scenario, spec.budget
    if spec.variant == "classical":
        proposed = out / spec.proposed_name
        if not _is_done(proposed):
            log(f"{spec.name}: skipped, {proposed.name} did not finish")
            return
        scenario = _write_classical_scenario(spec, proposed, out / f"{spec.name}.yaml")
        budget = None
    cmd = _command(scenario, budget, spec.seed, run_dir, cpus)
    log(f"{spec.name}: running")
    load = load_average()
    t0 = time.perf_counter()
    code_rc, stderr = _call(cmd, code)
    wall = time.perf_counter() - t0
    run_dir.mkdir(parents=True, exist_ok=True)  # a run refused as bad input made none
    bench = {"scenario": spec.stem, "budget": spec.budget, "seed": spec.seed,
             "variant": spec.variant, "wall_s": wall, "returncode": code_rc,
             "load_before": load, "load_after": load_average(), "command": cmd}
    if code_rc != 0:
        bench["stderr_tail"] = stderr[-3000:]
    _write_json(run_dir / BENCH_JSON, bench)
    log(f"{spec.name}: {_status(run_dir)} (exit {code_rc}) in {wall:.1f} s")


# --------------------------------------------------------------------------- reading


def _plain(obj):
    """``obj`` with numpy scalars as Python numbers and non-finite floats as ``None``."""
    if isinstance(obj, Mapping):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if hasattr(obj, "item") and not isinstance(obj, str | bytes):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _meta(run_dir: Path, info: Mapping) -> dict:
    """Scenario, budget, seed, variant and wall time of a run (``bench.json``, else its name)."""
    try:
        bench = json.loads((run_dir / BENCH_JSON).read_text())
    except (OSError, ValueError):
        bench = {}
    m = _NAME.match(run_dir.name)
    guess = {"scenario": run_dir.name, "budget": info.get("budget"), "seed": info.get("seed"),
             "variant": "proposed"}
    if m:
        guess = {"scenario": m["scenario"], "budget": m["budget"], "seed": int(m["seed"]),
                 "variant": "classical" if m["classical"] else "proposed"}
    meta = {k: bench.get(k, v) for k, v in guess.items()}
    meta["wall_s"] = bench.get("wall_s")
    meta["returncode"] = bench.get("returncode")
    if bench.get("stderr_tail"):
        meta["error"] = bench["stderr_tail"]
    return meta


def _min_agl(run_dir: Path) -> float:
    """``aircraft.min_agl_ft`` of the run's scenario copy (the scenario default without one)."""
    import yaml

    for name in ("scenario.resolved.yaml", "scenario.yaml"):
        try:
            doc = yaml.safe_load((run_dir / name).read_text())
            return float(doc["aircraft"]["min_agl_ft"])
        except (OSError, KeyError, TypeError, ValueError, yaml.YAMLError):
            continue
    return _DEFAULT_MIN_AGL_FT


def _margins(run_dir: Path) -> dict[str, float]:
    """The FR and edge margins of the run's scenario copy (none when it has none)."""
    import yaml

    for name in ("scenario.resolved.yaml", "scenario.yaml"):
        try:
            doc = yaml.safe_load((run_dir / name).read_text())
        except (OSError, yaml.YAMLError):
            continue
        if isinstance(doc, dict):
            return {"fr_clearance_ft": float((doc.get("regions") or {}).get("fr_margin_ft", 0)),
                    "edge_clearance_ft": float((doc.get("roi") or {}).get("edge_margin_ft", 0))}
    return {}


def uav_failures(row: Mapping, min_agl_ft: float = _DEFAULT_MIN_AGL_FT,
                 margins: Mapping[str, float] | None = None) -> list[dict]:
    """The tolerances of a good plan (SPEC §7) one UAV's ``summary`` row misses.

    Parameters
    ----------
    row : mapping
        One ``summary`` row (the columns of :data:`QUALITY`).
    min_agl_ft : float
        The scenario's lowest allowed height above ground.
    margins : mapping, optional
        Lowest ``fr_clearance_ft`` and ``edge_clearance_ft`` ([13/14]: the scenario's
        ``regions.fr_margin_ft`` and ``roi.edge_margin_ft``).

    Returns
    -------
    list of dict
        ``{"tolerance", "value", "limit"}`` per miss: a column of :data:`TOLERANCES` above its
        limit, ``dr_visited`` below ``dr_assigned``, ``min_agl_ft`` below ``min_agl_ft``, a
        clearance below its margin. A missing (NaN) value is a miss.
    """
    out = []
    for col, limit in TOLERANCES.items():
        value = row[col]
        if not value <= limit:
            out.append({"tolerance": col, "value": value, "limit": limit})
    if not row["dr_visited"] >= row["dr_assigned"]:
        out.append({"tolerance": "dr_visited", "value": row["dr_visited"],
                    "limit": row["dr_assigned"]})
    if not row["min_agl_ft"] >= min_agl_ft:
        out.append({"tolerance": "min_agl_ft", "value": row["min_agl_ft"], "limit": min_agl_ft})
    for col, limit in (margins or {}).items():
        value = row.get(col)
        if value is not None and not value >= limit:
            out.append({"tolerance": col, "value": value, "limit": limit})
    return out


def _settings_final(info: Mapping) -> dict | None:
    """The final stage's GA sizes from ``run.json`` ``settings.final``."""
    final = (info.get("settings") or {}).get("final")
    if not final:
        return None
    keys = ("population", "elites", "max_generations", "same_result_limit")
    proposed = [o for o in final.get("operators", ()) if o not in ("crossover", "mutation")]
    return {**{k: final.get(k) for k in keys}, "proposed_operators": len(proposed)}


def _stage_figures(summary, stage: str) -> dict[str, dict]:
    """``{uav_id: {column: value}}`` of one stage of a ``summary`` DataFrame."""
    rows = summary[summary["stage"] == stage]
    return {r["uav_id"]: {c: r[c] for c in QUALITY} for r in rows.to_dict("records")}


def read_run(run_dir) -> dict:
    """One ``runs`` entry (module docstring) from a run directory.

    Parameters
    ----------
    run_dir : path-like
        A run directory with ``run.json``, ``tables/summary`` and (from this benchmark)
        ``bench.json``.

    Returns
    -------
    dict
        A run not ``done`` has ``meets_tolerances`` false and one failure ``run``.
    """
    import results

    run_dir = Path(run_dir)
    try:
        info = json.loads((run_dir / "run.json").read_text())
    except (OSError, ValueError):
        info = {}
    entry = {"name": run_dir.name, "run_dir": str(run_dir), **_meta(run_dir, info),
             "status": info.get("status", "missing")}
    runtime = info.get("runtime") or {}
    entry["evaluations"] = {st: (runtime.get(st) or {}).get("evaluations")
                            for st in ("seed", "final")}
    entry["final_settings"] = _settings_final(info)
    entry.update(uavs={}, team={st: None for st in STAGES}, info_ratio=None,
                 survey_ratio=None, bound_share=None, over_dr_share=None, survey_passed_s=None,
                 counted_twice={st: None for st in STAGES}, time_to_quality=None)
    if entry["status"] != "done":
        entry.update(meets_tolerances=False, failures=[
            {"uav": None, "tolerance": "run", "value": entry["status"], "limit": "done"}])
        return _plain(entry)
    summary = results.load(run_dir, "summary")
    stages = {st: _stage_figures(summary, st) for st in STAGES}
    for st, figures in stages.items():
        team = figures.pop("team", None)
        entry["team"][st] = team and {k: team[k] for k in (
            "info", "fitness_ref", "info_bound", "over_dr_s", "over_new_dr_s")}
        for uav, fig in figures.items():
            entry["uavs"].setdefault(uav, {})[st] = fig
        if team and figures:  # the UAVs' own information less the team's (SPEC §15)
            entry["counted_twice"][st] = sum(f["info"] for f in figures.values()) - team["info"]
    seed_team, survey_team, final_team = (entry["team"][st] for st in STAGES)
    if seed_team and final_team and seed_team["info"] > 0:
        entry["info_ratio"] = final_team["info"] / seed_team["info"]
    plan = final_team or survey_team
    if survey_team and final_team and survey_team["info"] > 0:
        entry["survey_ratio"] = final_team["info"] / survey_team["info"]
    if plan and plan["info_bound"]:
        entry["bound_share"] = plan["info"] / plan["info_bound"]
    missions = sum(fig["final" if final_team else "survey"]["mission_time_s"]
                   for fig in entry["uavs"].values() if ("final" if final_team else "survey")
                   in fig)
    if plan and missions > 0:
        entry["over_dr_share"] = plan["over_dr_s"] / missions
    if final_team and (run_dir / "tables" / "generations").is_dir():
        gens = results.load(run_dir, "generations")
        entry["survey_passed_s"] = _passed_start_s(gens)
        entry["time_to_quality"] = time_to_quality(gens, info, survey_team)
    min_agl = _min_agl(run_dir)
    margins = _margins(run_dir)
    plan_stage = "final" if stages["final"] else "survey"
    failures = [{"uav": uav, **f} for uav, fig in entry["uavs"].items() if plan_stage in fig
                for f in uav_failures(fig[plan_stage], min_agl, margins)]
    if not stages["final"] and not stages["survey"]:
        failures.append({"uav": None, "tolerance": "summary", "value": "no final plan",
                         "limit": None})
    entry.update(meets_tolerances=not failures, failures=failures)
    return _plain(entry)


def _passed_start_s(gens) -> float | None:
    """Final-stage seconds until the plan's reference best beat its generation-0 best.

    The final stage starts from the better of the seed path and the survey grid (both are in
    its initial population), so this is when the GA's plan first passed the survey's. A
    team-aware run is judged on its team rows (``uav_id = "team"``, SPEC §15), any other on
    every UAV (the latest of the UAVs' first passes); ``None`` if it never improved on its
    start. Reference bests are compared as the reference rule ranks them (feasible first,
    then ``best_fitness_ref``).
    """
    g = gens[gens["stage"] == "final"]
    if g.empty:
        return None
    team = g[g["uav_id"] == TEAM_ID]
    groups = [team] if not team.empty else [grp for _u, grp in g.groupby("uav_id")]
    times = []
    for grp in groups:
        by_gen = grp.groupby("generation").agg(
            feasible=("best_feasible", "max"), ref=("best_fitness_ref", "max"),
            wall=("wall_s", "max")).sort_index()
        start = (bool(by_gen["feasible"].iloc[0]), float(by_gen["ref"].iloc[0]))
        later = [w for f, r, w in zip(by_gen["feasible"], by_gen["ref"], by_gen["wall"],
                                      strict=True) if (bool(f), float(r)) > start]
        if not later:
            return None
        times.append(float(later[0]))
    return max(times)


def time_to_quality(gens, info: Mapping, survey_team: Mapping | None) -> list | None:
    """The team's information against the run's wall seconds: ``[[s, info], ...]``.

    The survey's point is where the final stage starts (the survey is planned by then), then
    one point per team row of the final stage (``uav_id = "team"``: the team kept after each
    generation, SPEC §15) at the stage's start plus the row's ``wall_s``. Seconds count from
    the run's ``created_utc``; ``None`` without team rows or the stage's start time.
    """
    started = ((info.get("runtime") or {}).get("final") or {}).get("started_utc")
    created = info.get("created_utc")
    g = gens[(gens["stage"] == "final") & (gens["uav_id"] == TEAM_ID)]
    if g.empty or not started or not created:
        return None
    offset = (datetime.fromisoformat(started) - datetime.fromisoformat(created)).total_seconds()
    points = [[round(offset, 1), float(survey_team["info"])]] if survey_team else []
    for w, i in zip(g["wall_s"], g["info"], strict=True):
        point = [round(offset + float(w), 1), float(i)]
        if points and point[0] == points[-1][0]:
            points[-1] = point  # rows of one turn share its end time: its last row
        else:
            points.append(point)
    return points


def _sort_key(entry: Mapping):
    """Order of runs: scenario, seed, budget (quick, standard, paper), proposed first."""
    budget = entry.get("budget")
    b = _BUDGET_ORDER.index(budget) if budget in _BUDGET_ORDER else len(_BUDGET_ORDER)
    seed = entry.get("seed")
    return (str(entry.get("scenario")), seed if isinstance(seed, int) else -1, b,
            entry.get("variant") != "proposed", entry.get("name"))


def _run_dirs(out: Path) -> list[Path]:
    """Run directories under ``out``: folders holding ``run.json`` or ``bench.json``."""
    return [p for p in sorted(out.iterdir()) if p.is_dir()
            and ((p / "run.json").exists() or (p / BENCH_JSON).exists())]


def targets(entries: Sequence[Mapping]) -> dict:
    """The benchmark's targets over the ``proposed`` runs (module docstring).

    Parameters
    ----------
    entries : sequence of mapping
        ``runs`` entries (:func:`read_run`).

    Returns
    -------
    dict
        ``final_over_survey`` (the final plan's team info over the survey grid's: never below
        1, and :data:`SURVEY_RATIO_TARGETS` per budget), ``tolerances``,
        ``info_ratio_standard``, ``paper_s1_quick_wall``.
    """
    prop = [e for e in entries if e["variant"] == "proposed"]
    met = sum(bool(e["meets_tolerances"]) for e in prop)
    std = [e["info_ratio"] for e in prop if e["budget"] == "standard"]
    s1 = [e["wall_s"] for e in prop if e["scenario"] == "paper-s1" and e["budget"] == "quick"]
    known = [r for r in std if r is not None]
    walls = [w for w in s1 if w is not None]
    ratios = [e.get("survey_ratio") for e in prop]
    known_ratios = [r for r in ratios if r is not None]
    survey = {"never_below": {"runs": len(ratios), "min": min(known_ratios) if known_ratios
                              else None, "target": 1.0,
                              "ok": (len(known_ratios) == len(ratios)
                                     and all(r >= 1.0 for r in known_ratios)) if ratios
                              else None}}
    for budget, target in SURVEY_RATIO_TARGETS.items():
        rs = [e.get("survey_ratio") for e in prop if e["budget"] == budget]
        ks = [r for r in rs if r is not None]
        survey[budget] = {"runs": len(rs), "min": min(ks) if ks else None, "target": target,
                          "ok": (len(ks) == len(rs) and all(r >= target for r in ks))
                          if rs else None}
    return {
        "final_over_survey": survey,
        "tolerances": {"runs": len(prop), "met": met,
                       "fraction": met / len(prop) if prop else None, "target": 1.0,
                       "ok": met == len(prop) if prop else None},
        "info_ratio_standard": {"runs": len(std), "min": min(known) if known else None,
                                "target": INFO_RATIO_TARGET,
                                "ok": (len(known) == len(std)
                                       and all(r >= INFO_RATIO_TARGET for r in known))
                                if std else None},
        "paper_s1_quick_wall": {"runs": len(s1), "max_s": max(walls) if walls else None,
                                "target_s": S1_QUICK_TARGET_S,
                                "ok": (len(walls) == len(s1)
                                       and all(w <= S1_QUICK_TARGET_S for w in walls))
                                if s1 else None},
    }


def _team_fitness(entry: Mapping | None) -> float | None:
    """Team ``fitness_ref`` of a run's final plan (``None`` if unknown)."""
    team = entry and entry["team"]["final"]
    return team["fitness_ref"] if team else None


def _higher(proposed: float | None, classical: float | None) -> str | None:
    """Which variant's fitness is higher: ``proposed``, ``classical``, ``tie`` or ``None``."""
    if proposed is None or classical is None:
        return None
    if proposed == classical:
        return "tie"
    return "proposed" if proposed > classical else "classical"


def ablation_summary(entries: Sequence[Mapping]) -> dict | None:
    """The operator ablation: each classical run against its proposed run.

    Parameters
    ----------
    entries : sequence of mapping
        ``runs`` entries (:func:`read_run`).

    Returns
    -------
    dict or None
        ``None`` without classical runs, else ``pairs``, ``compared``, ``proposed_higher``,
        ``tolerances_met`` and the two sentences (module docstring).
    """
    by = {(e["scenario"], e["seed"], e["variant"]): e for e in entries
          if e["budget"] == ABLATION_BUDGET}
    keys = sorted({(s, seed) for s, seed, v in by if v == "classical"},
                  key=lambda k: (str(k[0]), k[1] if isinstance(k[1], int) else -1))
    if not keys:
        return None
    pairs = []
    for scenario, seed in keys:
        p, c = by.get((scenario, seed, "proposed")), by[(scenario, seed, "classical")]
        fp, fc = _team_fitness(p), _team_fitness(c)
        pairs.append({
            "scenario": scenario, "seed": seed,
            "evaluations_proposed": p and p["evaluations"]["final"],
            "evaluations_classical": c["evaluations"]["final"],
            "max_generations_classical": (c["final_settings"] or {}).get("max_generations"),
            "fitness_ref_proposed": fp, "fitness_ref_classical": fc,
            "higher": _higher(fp, fc),
            "tolerances_proposed": bool(p and p["meets_tolerances"]),
            "tolerances_classical": bool(c["meets_tolerances"]),
            "failures_proposed": p["failures"] if p else None,
            "failures_classical": c["failures"],
        })
    compared = sum(x["higher"] is not None for x in pairs)
    higher = sum(x["higher"] == "proposed" for x in pairs)
    k = sum(x["tolerances_proposed"] for x in pairs)
    j = sum(x["tolerances_classical"] for x in pairs)
    return {
        "pairs": pairs, "compared": compared, "proposed_higher": higher,
        "proposed_higher_text": f"proposed higher on {higher} of {compared} runs",
        "tolerances_met": {"proposed": k, "classical": j, "of": len(pairs)},
        "tolerances_met_text": f"tolerances met: proposed {k}, classical {j} (of {len(pairs)})",
    }


def collect(out) -> dict:
    """Read every run directory under ``out``: the benchmark's JSON object without timings.

    Parameters
    ----------
    out : path-like
        The benchmark's ``--out`` folder.

    Returns
    -------
    dict
        ``runs``, ``targets``, ``ablation`` and ``machine`` (``cpu_count``, ``out``).

    Raises
    ------
    FileNotFoundError
        If ``out`` is not a folder.
    """
    out = Path(out)
    if not out.is_dir():
        raise FileNotFoundError(f"{out}: no such folder")
    entries = sorted((read_run(d) for d in _run_dirs(out)), key=_sort_key)
    return {"runs": entries, "targets": targets(entries), "ablation": ablation_summary(entries),
            "machine": {"cpu_count": os.cpu_count(), "out": str(out.resolve())}}


# --------------------------------------------------------------------------- Markdown


def _num(x, digits: int) -> str:
    """``x`` rounded to ``digits`` decimals, ``–`` if unknown."""
    return "–" if x is None else f"{x:.{digits}f}"


def _pair(seed: Mapping | None, final: Mapping | None, fmt) -> str:
    """``seed → final`` of one figure, each formatted by ``fmt``."""
    return f"{fmt(seed) if seed else '–'} → {fmt(final) if final else '–'}"


_CELLS = (
    lambda f: _num(f["forbidden_s"], 1),
    lambda f: _num(f["outside_roi_s"], 1),
    lambda f: f"{_num(f['final_error_ft'], 0)} / {_num(f['final_alt_error_ft'], 0)}",
    lambda f: f"{f['dr_visited']}/{f['dr_assigned']}",
    lambda f: _num(f["min_agl_ft"], 0),
    lambda f: _num(f["info"], 0),
)


def _run_rows(e: Mapping) -> list[str]:
    """Markdown rows of one run: one per UAV, the wall time on the first."""
    head = f"| {e['scenario']} | {e['budget']} | {e['seed']} | {e['variant']} |"
    wall = _num(e["wall_s"], 1)
    if not e["uavs"]:
        return [f"{head} – | run {e['status']} |" + " |" * 5 + f" – | {wall} |"]
    bad: dict[str, list[str]] = {}
    for f in e["failures"]:
        bad.setdefault(f["uav"], []).append(f["tolerance"])
    rows = []
    for uav, fig in e["uavs"].items():
        cells = " | ".join(_pair(fig.get("seed"), fig.get("final"), c) for c in _CELLS)
        ok = "yes" if uav not in bad else "no: " + ", ".join(bad[uav])
        rows.append(f"{head} {uav} | {cells} | {ok} | {wall if not rows else ''} |")
    seed, final = e["team"]["seed"], e["team"]["final"]
    info = _pair(seed, final, lambda f: _num(f["info"], 0))
    ratio = _num(e["info_ratio"], 2)
    verdict = "yes" if e["meets_tolerances"] else "no"
    rows.append(f"{head} team | | | | | | {info} (× {ratio}) | {verdict} | |")
    return rows


def _team_row(e: Mapping) -> str:
    """One run's team figures: info by stage, the ratios, the share over DRs, the times."""
    info = " / ".join(_num((e["team"].get(st) or {}).get("info"), 0) for st in STAGES)
    share = e.get("over_dr_share")
    twice = e.get("counted_twice") or {}
    return (f"| {e['scenario']} | {e['budget']} | {e['seed']} | {e['variant']} | {info} | "
            f"{_num(e.get('survey_ratio'), 2)} | {_num(e.get('bound_share'), 2)} | "
            f"{'–' if share is None else f'{share:.0%}'} | "
            f"{'yes' if e['meets_tolerances'] else 'no'} | {_num(e['wall_s'], 0)} | "
            f"{_num(e.get('survey_passed_s'), 0)} | "
            f"{' / '.join(_num(twice.get(st), 0) for st in ('survey', 'final'))} |")


def _ablation_rows(ab: Mapping) -> list[str]:
    """The ablation table and its two sentences."""
    lines = ["| scenario | seed | evaluations proposed / classical | fitness_ref proposed | "
             "fitness_ref classical | higher | tolerances proposed | tolerances classical |",
             "|---|---|---|---|---|---|---|---|"]
    for p in ab["pairs"]:
        evals = f"{p['evaluations_proposed'] or '–'} / {p['evaluations_classical'] or '–'}"
        lines.append(
            f"| {p['scenario']} | {p['seed']} | {evals} | {_num(p['fitness_ref_proposed'], 1)}"
            f" | {_num(p['fitness_ref_classical'], 1)} | {p['higher'] or '–'} | "
            f"{'met' if p['tolerances_proposed'] else 'missed'} | "
            f"{'met' if p['tolerances_classical'] else 'missed'} |")
    return [*lines, "", f"{ab['proposed_higher_text'].capitalize()}; "
            f"{ab['tolerances_met_text']}."]


def markdown(report: Mapping) -> str:
    """The runs and the ablation of a benchmark report as Markdown tables.

    Parameters
    ----------
    report : mapping
        The benchmark's JSON object (:func:`run` or :func:`collect`).

    Returns
    -------
    str
        One row per run and UAV (each figure: seed path → final plan; seconds to 0.1, feet
        and info whole; wall time on a run's first row) and a ``team`` row (team info, its
        ratio, whether the whole plan meets the tolerances), then the ablation table if any.
    """
    lines = ["| scenario | budget | seed | variant | team info: seed / survey / final | "
             "final ÷ survey | info ÷ bound | over DRs (share of mission) | every UAV within "
             "tolerances | wall (s) | final stage s until it beat its start | counted twice: "
             "survey / final |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for e in report["runs"]:
        lines.append(_team_row(e))
    lines += ["", "| scenario | budget | seed | variant | UAV | s in FRs | s outside ROI | "
              "final error horiz. / alt. (ft) | DRs visited/assigned | min AGL (ft) | info | "
              "tolerances (final) | wall (s) |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for e in report["runs"]:
        lines += _run_rows(e)
    lines += ["", "Each figure: seed path → final plan."]
    if report.get("ablation"):
        lines += ["", *_ablation_rows(report["ablation"])]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- entry points


def _default_out() -> Path:
    """``runs/bench-plan-<UTC stamp>``."""
    return Path("runs") / f"bench-plan-{time.strftime('%Y%m%d-%H%M%S', time.gmtime())}"


def _stderr_log(msg: str) -> None:
    """One progress line on stderr (stdout holds only the JSON)."""
    print(f"bench plan: {msg}", file=sys.stderr, flush=True)


def run(scenarios: Sequence[str] = DEFAULT_SCENARIOS, seeds: Sequence[int] = DEFAULT_SEEDS,
        budgets: Sequence[str] = DEFAULT_BUDGETS, out=None, *, resume: bool = False,
        ablation: bool = False, cpus: int | None = None, log=_stderr_log) -> dict:
    """Run the benchmark and return its JSON object (see module docstring).

    Parameters
    ----------
    scenarios, seeds, budgets : sequence
        The matrix (:func:`plan_matrix`).
    out : path-like, optional
        Folder of the run directories (default ``runs/bench-plan-<UTC stamp>``).
    resume : bool
        Keep run directories whose run is done; run the others again.
    ablation : bool
        Add the classical-only runs.
    cpus : int, optional
        ``--cpus`` of each run (default: every CPU of the machine).
    log : callable
        Receives one progress line per run event.

    Returns
    -------
    dict

    Raises
    ------
    FileExistsError
        If ``out`` already holds one of the runs and ``resume`` is false.
    """
    out = Path(out or _default_out()).resolve()
    cpus = cpus or os.cpu_count() or 1
    specs = plan_matrix(scenarios, seeds, budgets, ablation)
    _check_out(out, specs, resume)
    out.mkdir(parents=True, exist_ok=True)
    load_before, t0 = load_average(), time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="bench-plan-") as tmp:
        code = snapshot(Path(tmp) / "code")
        for spec in specs:
            _run_one(spec, out, code, cpus, resume, log)
    report = collect(out)
    report["machine"].update(cpus=cpus, load_before=load_before, load_after=load_average(),
                             total_wall_s=time.perf_counter() - t0)
    return report


def _parser() -> argparse.ArgumentParser:
    """The benchmark's argument parser."""
    p = argparse.ArgumentParser(prog="uavplan bench plan", description=__doc__.split("\n")[0])
    p.add_argument("--scenarios", nargs="+", default=list(DEFAULT_SCENARIOS), metavar="FILE")
    p.add_argument("--seeds", nargs="+", type=int, default=list(DEFAULT_SEEDS), metavar="N")
    p.add_argument("--budgets", nargs="+", default=list(DEFAULT_BUDGETS),
                   choices=_BUDGET_ORDER, metavar="BUDGET")
    p.add_argument("--out", metavar="DIR", help="folder of the run directories "
                   "(default: runs/bench-plan-<UTC stamp>)")
    p.add_argument("--resume", action="store_true",
                   help="keep finished run directories, run the others again")
    p.add_argument("--ablation", action="store_true",
                   help="also classical-only runs at budget standard, same evaluations")
    p.add_argument("--cpus", type=int, metavar="N", help="--cpus of each run (default: all)")
    p.add_argument("--markdown", metavar="FILE", help="also write Markdown tables to FILE")
    p.add_argument("--collect-only", action="store_true",
                   help="only read the run directories under --out")
    return p


def main(argv=None) -> int:
    """Command-line entry: print the benchmark's JSON object (exit 2 on bad --out)."""
    args = _parser().parse_args(argv)
    try:
        if args.collect_only:
            if not args.out:
                raise FileNotFoundError("--collect-only needs --out")
            report = collect(args.out)
            report["machine"]["load_now"] = load_average()
        else:
            report = run(args.scenarios, args.seeds, args.budgets, args.out,
                         resume=args.resume, ablation=args.ablation, cpus=args.cpus)
    except (FileExistsError, FileNotFoundError) as exc:
        print(f"uavplan bench plan: {exc}", file=sys.stderr)
        return 2
    report = _plain(report)
    if args.markdown:
        Path(args.markdown).write_text(markdown(report))
    print(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
