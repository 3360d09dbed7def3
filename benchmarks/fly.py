"""``uavplan bench fly {robustness,replan,events,clairvoyant,all}``: missions as flown (SPEC §14).

Prints one JSON object (and writes it to ``--out`` if given). Every figure is read back from
the run directories' tables (``robustness``, ``replans``, ``summary``), never from a command's
output. Runs are reused when given (``--run-dir``, matched by the scenario name in their
``run.json``) or found finished under ``--work`` (``<scenario>-<budget>-s<seed>``); the others
are planned there with ``uavplan run SCENARIO --budget B --seed S --cpus C`` (a subprocess,
Ray local on 127.0.0.1). Robustness studies run as ``uavplan robustness`` subprocesses; the
``fly`` studies run in this process (``orchestrator.fly.fly_command``, its output sent to
stderr), so the numba kernels stay warm from one study to the next.

``robustness``
    A run of ``--robustness-scenario`` (default ``scenarios/paper-s1-wind.yaml``) re-flown
    through the waypoint follower (``uavplan robustness RUN --gusts light --draws N``, the
    follower being that command's default) and again in moderate gusts: per level the team's
    share of draws keeping every tolerance (``team_share_ok``), each UAV's (``uav_share_ok``)
    and the team's share per tolerance, read from the study's part of the ``robustness`` table
    (``part-follower-<gusts>-<draws>-*``, the rows flown in the scenario's own mean wind).
``replan``
    ``uavplan fly RUN --events FILE`` on a run of ``--popup-scenario`` (default paper-s1)
    with ``--popup-events`` (default ``scenarios/paper-s1-popup.yaml``), ``--replan-draws``
    draws of ``--gusts``, the default latency (the re-plan's own wall time). One draw is
    flown first, untimed, so the kernels are warm; the study's draws then run in this process
    (``--fly-cpus 1``, the default: one warm process, no pool of workers loading kernels).
    From the ``replans`` table: the re-plan wall time (one value per draw and event time)
    p50, p95 and max, overall and per event time, the latency used, and the share of draws in
    which every UAV keeps every tolerance after every event. The fly studies run with the GA
    after each re-plan (``--replan-s``, default ``uavplan fly``'s 10 s); with it on, the same
    draws are flown again with ``--replan-s 0`` (the route engine alone, a few seconds) and
    ``ga`` compares the two (:func:`ga_summary`): the team information with and without the
    GA, the share of draws keeping every tolerance, the GA's runs, generations and kept share.
``events``
    The share of draws in which every UAV keeps every tolerance after every event (per draw
    every ``replans`` row ``ok``), per events file: the shipped events (``--shipped
    SCENARIO=EVENTS``, default paper-s1 with ``scenarios/paper-s1-popup.yaml``) and events
    drawn across the planned paths of other scenarios' runs (``--generate SCENARIO ...``,
    default paper-s2, paper-s3, paper-s1-wind: :func:`scenarios.drawn_events.random_events` with
    ``--n-frs`` pop-up FRs, ``--n-drs`` pop-up DRs and ``--n-removals`` removals, the rng
    ``numpy.random.default_rng(seed)``, written under ``--work``/events). ``--seeds K`` seeds
    ``0 .. K-1`` each: the seed is the fly study's gust seed (``--seed``) and, for a drawn
    file, the events' rng. A SCENARIO may also be a finished run directory. Giving
    ``--shipped`` or ``--generate`` replaces both defaults. ``--events-latency-s L`` flies
    these studies at a fixed latency: with the default (the re-plan's own wall time) a loaded
    machine switches later (on two cores at a load of 50, paper-s1-wind's re-plans took up
    to 8.5 s and switched 10-15 s after the event), so the share depends on the load.
``clairvoyant``
    The plan made from the start knowing every event: the popup run's scenario with every
    event applied at t = 0 (:meth:`scenarios.events.EventSchedule.regions_at` at ``inf``:
    pop-up regions present, removed ones absent, no ``events:`` key), written next to the run
    (``<run>-clairvoyant.yaml``, loaded and checked like any scenario) and planned with
    ``uavplan run`` at the run's budget and seed (``<run>-clairvoyant/``). Its final plan's
    team information (``summary`` table, ``team`` row of its last stage; its regions are the
    final regions) against the median executed team information of the ``replan`` study
    (``replans.team_info``, one per draw): ``ratio`` = executed / clairvoyant, target >= 0.9.
``all``
    The four, the ``replan`` study shared by ``clairvoyant``.

``--reuse`` takes a study already in a run's tables (same settings) instead of flying it
again (robustness: a part of the same gust level and draws; fly: the same study name).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import hashlib
import json
import math
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from benchmarks.machine import ROOT, load_average

__all__ = [
    "clairvoyant_document",
    "ga_summary",
    "kept_summary",
    "main",
    "robustness_summary",
    "team_info_summary",
    "wall_summary",
    "write_clairvoyant",
]

#: The issue's scenarios and events files.
ROBUSTNESS_SCENARIO = str(ROOT / "scenarios" / "paper-s1-wind.yaml")
POPUP_SCENARIO = str(ROOT / "scenarios" / "paper-s1.yaml")
POPUP_EVENTS = str(ROOT / "scenarios" / "paper-s1-popup.yaml")
GENERATE_SCENARIOS = tuple(str(ROOT / "scenarios" / f"{name}.yaml")
                           for name in ("paper-s2", "paper-s3", "paper-s1-wind"))
#: The clairvoyant plan's executed information must reach this share of its own.
CLAIRVOYANT_TARGET = 0.9
#: The robustness table's tolerance shares, reported for the team.
SHARES = ("share_ok", "share_fr_free", "share_final_ok", "share_dr_visited", "share_agl_ok")


# --------------------------------------------------------------------------- pure pieces


def _num(x: float) -> float | None:
    """A JSON number: ``None`` for NaN and infinities (strict JSON has none)."""
    x = float(x)
    return x if math.isfinite(x) else None


def _plain(x: float) -> int | float:
    """A YAML number as a scenario file writes it: an int when integral."""
    x = float(x)
    return int(x) if x.is_integer() else x


def _percentiles(values: Sequence[float]) -> dict:
    """``n``, ``p50``, ``p95``, ``max`` (linear interpolation, as ``uavplan fly`` prints)."""
    v = np.asarray(values, dtype=np.float64)
    if not v.size:
        return {"n": 0, "p50": None, "p95": None, "max": None}
    return {"n": int(v.size), "p50": _num(np.percentile(v, 50)),
            "p95": _num(np.percentile(v, 95)), "max": _num(v.max())}


def wall_summary(replans: pd.DataFrame) -> dict:
    """Re-plan wall time of a ``replans`` study: one value per draw and event time.

    Parameters
    ----------
    replans : pandas.DataFrame
        One study's rows of the ``replans`` table (columns ``draw``, ``event``, ``at_s``,
        ``events``, ``wall_s``, ``latency_s``).

    Returns
    -------
    dict
        ``wall_s`` (``n``, ``p50``, ``p95``, ``max`` over every draw and event time),
        ``latency_s`` (the same of the latency used) and ``per_event``: per event time
        ``event``, ``at_s``, ``events`` and its ``wall_s`` percentiles.
    """
    per = replans.groupby(["event", "draw"], sort=True).agg(
        at_s=("at_s", "first"), events=("events", "first"), wall_s=("wall_s", "first"),
        latency_s=("latency_s", "first")).reset_index()
    events = []
    for k, g in per.groupby("event", sort=True):
        events.append({"event": int(k), "at_s": _num(g["at_s"].iloc[0]),
                       "events": str(g["events"].iloc[0]), "wall_s": _percentiles(g["wall_s"]),
                       "latency_s": _percentiles(g["latency_s"])})
    return {"wall_s": _percentiles(per["wall_s"]), "latency_s": _percentiles(per["latency_s"]),
            "per_event": events}


def kept_summary(replans: pd.DataFrame) -> dict:
    """Draws in which every UAV keeps every tolerance after every event (all rows ``ok``).

    Parameters
    ----------
    replans : pandas.DataFrame
        Rows of the ``replans`` table (columns ``draw``, ``event``, ``ok``; a ``seed`` column,
        if present, tells the studies apart: a draw is a ``(seed, draw)`` pair).

    Returns
    -------
    dict
        ``draws``, ``draws_ok``, ``share_ok``, ``rows``, ``rows_ok`` and ``per_event`` (per
        event time: ``event`` and ``share_ok``, the share of draws keeping every tolerance
        after it).
    """
    key = ["seed", "draw"] if "seed" in replans.columns else ["draw"]
    ok = replans["ok"].astype(bool)
    by_draw = ok.groupby([replans[c] for c in key]).all()
    per_event = []
    for k, g in replans.assign(ok=ok).groupby("event", sort=True):
        share = g.groupby(key)["ok"].all()
        per_event.append({"event": int(k), "draws": int(share.size),
                          "share_ok": _num(share.mean())})
    return {"draws": int(by_draw.size), "draws_ok": int(by_draw.sum()),
            "share_ok": _num(by_draw.mean()) if by_draw.size else None,
            "rows": len(replans), "rows_ok": int(ok.sum()), "per_event": per_event}


def team_info_summary(replans: pd.DataFrame) -> dict:
    """The team's executed information per draw (``team_info``, final regions): median, p05."""
    per = replans.groupby("draw")["team_info"].first()
    return {"draws": int(per.size), "median": _num(per.median()) if per.size else None,
            "p05": _num(np.percentile(per, 5)) if per.size else None,
            "min": _num(per.min()) if per.size else None}


def ga_summary(with_ga: pd.DataFrame, without: pd.DataFrame) -> dict:
    """The GA's effect: one study's ``replans`` rows with the GA and the same draws without.

    Returns
    -------
    dict
        ``team_info`` (``with_ga``, ``without``: :func:`team_info_summary`, and ``gain`` the
        ratio of the medians), ``share_ok`` (with, without: :func:`kept_summary`), ``runs``
        (rows where the GA ran: ``ga_info_before`` not NaN), ``kept`` and ``kept_share``,
        ``generations`` (percentiles over the runs) and ``wall_s`` (the GA's, per run).
    """
    ran = with_ga[with_ga["ga_info_before"].notna()] if len(with_ga) else with_ga
    a, b = team_info_summary(with_ga), team_info_summary(without)
    gain = (a["median"] / b["median"] if a["median"] is not None and b["median"] else None)
    kept = int(ran["ga_kept"].astype(bool).sum()) if len(ran) else 0
    return {"team_info": {"with_ga": a, "without": b, "gain": _num(gain) if gain else None},
            "share_ok": {"with_ga": kept_summary(with_ga)["share_ok"],
                         "without": kept_summary(without)["share_ok"]},
            "runs": len(ran), "kept": kept, "kept_share": kept / len(ran) if len(ran) else None,
            "generations": _percentiles(ran["ga_generations"] if len(ran) else []),
            "wall_s": _percentiles(ran["ga_wall_s"] if len(ran) else [])}


def robustness_summary(rows: pd.DataFrame) -> dict:
    """The figures of one ``robustness`` study (its rows: one per UAV and ``team``).

    Returns
    -------
    dict
        ``draws``, ``team_share_ok``, ``uav_share_ok`` (per UAV id), ``team`` (the team row's
        tolerance shares, ``info_p05``, ``info_median``, ``fr_clearance_min_ft``) and
        ``wall_s`` (the study's).
    """
    from results.schemas import TEAM_ID

    team = rows[rows["uav_id"] == TEAM_ID]
    if len(team) != 1:
        raise ValueError(f"robustness study: expected one {TEAM_ID} row, got {len(team)}")
    t = team.iloc[0]
    uavs = rows[rows["uav_id"] != TEAM_ID]
    return {"draws": int(t["draws"]), "team_share_ok": _num(t["share_ok"]),
            "uav_share_ok": {str(r["uav_id"]): _num(r["share_ok"])
                             for r in uavs.to_dict("records")},
            "team": {k: _num(t[k]) for k in (*SHARES, "info_p05", "info_median",
                                              "fr_clearance_min_ft")},
            "wall_s": _num(t["wall_s"])}


def clairvoyant_document(doc: Mapping, desired: Sequence, forbidden: Sequence) -> dict:
    """A scenario document with the given regions, every event applied, and no events.

    Parameters
    ----------
    doc : mapping
        The scenario document (YAML as read).
    desired, forbidden : sequence of planning.world.scenario.Region
        The regions present at the end (:meth:`~scenarios.events.EventSchedule.regions_at`
        at ``inf``): the scenario's own keep their entries as written, the pop-ups are
        ``{id, polygon}``.

    Returns
    -------
    dict
        A new document: ``name`` ``<name>-clairvoyant``, the ``regions`` lists replaced, the
        ``events`` key dropped; every other key as it was.
    """
    out = {k: v for k, v in doc.items() if k != "events"}
    regions = dict(out.get("regions") or {})
    for kind, present in (("desired", desired), ("forbidden", forbidden)):
        own = {str(e.get("id")): e for e in regions.get(kind) or [] if isinstance(e, Mapping)}
        regions[kind] = [dict(own[r.id]) if r.id in own else
                         {"id": r.id, "polygon": [[_plain(v) for v in p] for p in r.polygon]}
                         for r in present]
    out["regions"] = regions
    out["name"] = f"{doc.get('name', 'scenario')}-clairvoyant"
    return out


def write_clairvoyant(scenario_path, events_path, dest) -> dict:
    """Write the clairvoyant scenario of ``scenario_path`` and its events to ``dest``.

    The scenario with every event of ``events_path`` applied at t = 0
    (:func:`clairvoyant_document`), files it names (a terrain file) copied beside it, then
    loaded and checked like any scenario (:func:`scenarios.loader.load_scenario`).

    Returns
    -------
    dict
        ``path``, ``sha256`` of the file, ``desired`` and ``forbidden`` (the region ids),
        ``added`` (the pop-ups) and ``removed``.

    Raises
    ------
    planning.world.scenario.ScenarioError
        If the events do not fit the scenario, or the written scenario is not valid.
    """
    from planning.world.files import copy_named_files
    from scenarios.events import load_events
    from scenarios.loader import load_scenario
    from scenarios.yaml_guard import safe_load

    scenario_path, dest = Path(scenario_path), Path(dest)
    scenario = load_scenario(scenario_path, check_environment=False)
    schedule = load_events(events_path, scenario)
    desired, forbidden = schedule.regions_at(scenario, math.inf)
    doc = safe_load(scenario_path.read_text())
    out = clairvoyant_document(doc, desired, forbidden)
    dest.parent.mkdir(parents=True, exist_ok=True)
    copy_named_files(scenario_path.parent, out, dest.parent)
    head = (f"# {scenario.name} with every event of {events_path} applied at t = 0 (the "
            f"clairvoyant plan's scenario):\n# written by `uavplan bench fly clairvoyant` from "
            f"{scenario_path}.\n")
    dest.write_text(head + yaml.safe_dump(out, sort_keys=False, default_flow_style=None,
                                          width=100))
    load_scenario(dest)  # checked like any scenario (raises ScenarioError)
    return {"path": str(dest), "sha256": hashlib.sha256(dest.read_bytes()).hexdigest(),
            "desired": [r.id for r in desired], "forbidden": [r.id for r in forbidden],
            "added": [e.id for e in schedule if e.kind == "add"],
            "removed": [e.id for e in schedule if e.kind == "remove"]}


# --------------------------------------------------------------------------- runs


def _run_info(run_dir: Path) -> dict | None:
    try:
        return json.loads((Path(run_dir) / "run.json").read_text())
    except (OSError, ValueError):
        return None


def _scenario_name(path: Path) -> str:
    from scenarios.yaml_guard import safe_load

    doc = safe_load(Path(path).read_text())
    return str(doc.get("name") or Path(path).stem)


def _subprocess(cmd: list[str], log: Path) -> float:
    """Run ``python -m orchestrator CMD...`` from the repository, output to ``log``; seconds."""
    log.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    with open(log, "ab") as f:
        f.write(f"$ {' '.join(cmd)}\n".encode())
        f.flush()
        subprocess.run([sys.executable, "-m", "orchestrator", *cmd], cwd=ROOT, check=True,
                       stdout=f, stderr=subprocess.STDOUT)
    return time.perf_counter() - t0


def _plan(scenario: Path, out: Path, budget: str | None, seed: int | None, cpus: int,
          log: Path) -> float:
    """``uavplan run`` into ``out`` (a folder the bench owns: an unfinished one is replaced)."""
    if out.exists():
        shutil.rmtree(out)
    cmd = ["run", str(scenario), "--out", str(out), "--cpus", str(cpus), "--quiet"]
    if budget:
        cmd += ["--budget", budget]
    if seed is not None:
        cmd += ["--seed", str(seed)]
    return _subprocess(cmd, log)


@dataclasses.dataclass
class Runs:
    """Where the bench's runs come from: given, found under ``work``, or planned there."""

    given: dict
    work: Path
    budget: str | None
    seed: int
    cpus: int
    planned_s: dict = dataclasses.field(default_factory=dict)
    used: dict = dataclasses.field(default_factory=dict)

    @classmethod
    def from_args(cls, args) -> Runs:
        """The runs of ``--run-dir`` (by scenario name) and the planning settings."""
        given = {}
        for r in args.run_dir or []:
            info = _run_info(Path(r))
            if info is None or info.get("status") != "done":
                raise SystemExit(f"uavplan bench fly: --run-dir {r}: not a finished run")
            given[str((info.get("scenario") or {}).get("name"))] = Path(r).resolve()
        return cls(given, Path(args.work).resolve(), args.budget or None, args.plan_seed, args.cpus)

    def get(self, source) -> Path:
        """The finished run of ``source``: a run directory, or a scenario file's run."""
        run = self._get(Path(source).resolve())
        self.used[str(source)] = str(run)
        return run

    def _get(self, source: Path) -> Path:
        if source.is_dir():
            info = _run_info(source)
            if info is None or info.get("status") != "done":
                raise SystemExit(f"uavplan bench fly: {source}: not a finished run")
            return source
        name = _scenario_name(source)
        if name in self.given:
            return self.given[name]
        out = self.work / f"{name}-{self.budget or 'file'}-s{self.seed}"
        info = _run_info(out)
        if info is None or info.get("status") != "done":
            print(f"bench fly: planning {source} into {out}", file=sys.stderr)
            self.planned_s[name] = round(_plan(source, out, self.budget, self.seed, self.cpus,
                                               self.work / f"{name}.log"), 1)
        self.given[name] = out
        return out


# --------------------------------------------------------------------------- studies


def _robustness_rows(run: Path, gusts: str, draws: int) -> pd.DataFrame | None:
    """The follower study's rows of ``gusts`` and ``draws`` flown in the plan's own wind."""
    files = sorted((run / "tables" / "robustness").glob(f"part-follower-{gusts}-{draws}-*.parquet"))
    if not files:
        return None
    df = pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)
    df = df[(df["gusts"].astype(str) == gusts) & (df["draws"] == draws)
            & (df["wind_east_fps"] == df["plan_wind_east_fps"])
            & (df["wind_north_fps"] == df["plan_wind_north_fps"])]
    return df if len(df) else None


def bench_robustness(args, runs: Runs) -> dict:
    """``robustness``: the run's plan through the follower in light and moderate gusts."""
    run = runs.get(args.robustness_scenario)
    out: dict = {"run": str(run), "follower": "waypoint follower (the robustness default)"}
    for gusts, draws in (("light", args.draws), ("moderate", args.moderate_draws or args.draws)):
        rows = _robustness_rows(run, gusts, draws) if args.reuse else None
        study_s = None
        if rows is None:
            study_s = _subprocess(["robustness", str(run), "--gusts", gusts, "--draws",
                                   str(draws), "--cpus", str(args.cpus), "--quiet"],
                                  runs.work / "robustness.log")
            rows = _robustness_rows(run, gusts, draws)
        if rows is None:
            raise RuntimeError(f"{run}: no robustness part of {gusts} gusts, {draws} draws")
        out[gusts] = {**robustness_summary(rows),
                      "study_s": None if study_s is None else round(study_s, 1)}
    out["team_share_ok_light"] = out["light"]["team_share_ok"]
    out["uav_share_ok_light"] = out["light"]["uav_share_ok"]
    out["team_share_ok_moderate"] = out["moderate"]["team_share_ok"]
    return out


def _replans(run: Path) -> pd.DataFrame:
    import results

    try:
        return results.load(run, "replans")
    except FileNotFoundError:
        return pd.DataFrame(columns=["study"])


def _study(run: Path, events: Path, gusts: str, draws: int, seed: int,
           replan_s: float, latency_s: float | None = None) -> str:
    """The name ``uavplan fly`` gives the study (``latency_s`` None: the default latency)."""
    from orchestrator.fly import study_name
    from scenarios.events import load_events
    from scenarios.loader import load_scenario

    scenario = load_scenario(run / "scenario.yaml", check_environment=False)
    return study_name(gusts, draws, latency_s, seed, load_events(events, scenario), replan_s)


def fly_study(run: Path, events: Path, *, gusts: str, draws: int, seed: int, cpus: int,
              replan_s: float, reuse: bool = False,
              latency_s: float | None = None) -> tuple[pd.DataFrame, float | None]:
    """``uavplan fly RUN --events FILE`` in this process; the study's ``replans`` rows, seconds.

    The fly command's output goes to stderr (the bench prints one JSON object); no tracks
    are kept (``--tracks 0``). ``latency_s``: ``--latency-s`` (None: the re-plan's own wall
    time, which depends on the machine's load).
    """
    from orchestrator.fly import fly_command
    from orchestrator.run import EXIT_OK

    study = _study(run, events, gusts, draws, seed, replan_s, latency_s)
    if reuse:
        df = _replans(run)
        df = df[df["study"] == study]
        if len(df):
            return df, None
    argv = [str(run), "--events", str(events), "--gusts", gusts, "--draws", str(draws),
            "--seed", str(seed), "--tracks", "0", "--cpus", str(cpus), "--replan-s",
            repr(float(replan_s)), "--quiet"]
    if latency_s is not None:
        argv += ["--latency-s", repr(float(latency_s))]
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(sys.stderr):
        code = fly_command(argv)
    wall = time.perf_counter() - t0
    if code != EXIT_OK:
        raise RuntimeError(f"uavplan fly {' '.join(argv)}: exit {code}")
    df = _replans(run)
    return df[df["study"] == study], wall


def bench_replan(args, runs: Runs, shared: dict) -> dict:
    """``replan``: re-plan wall time per event time on the popup run, warm kernels."""
    run = runs.get(args.popup_scenario)
    events = Path(args.popup_events)
    # one untimed draw first: every kernel of the re-plan compiled or loaded in this process
    fly_study(run, events, gusts=args.gusts, draws=1, seed=args.fly_seed, cpus=1,
              reuse=args.reuse, replan_s=args.replan_s)
    df, wall = fly_study(run, events, gusts=args.gusts, draws=args.replan_draws,
                         seed=args.fly_seed, cpus=args.fly_cpus, reuse=args.reuse,
                         replan_s=args.replan_s)
    if not len(df):
        raise RuntimeError(f"{run}: the fly study wrote no replans rows (every event after "
                           "the missions' end?)")
    shared["replan"] = (run, events, df)
    kept = kept_summary(df)
    shared["replan_figures"] = {
        "run": str(run), "events_file": str(events), "study": str(df["study"].iloc[0]),
        "gusts": args.gusts, "draws": args.replan_draws, "seed": args.fly_seed,
        "latency": "auto (the re-plan's own wall time)", "fly_cpus": args.fly_cpus,
        **wall_summary(df), "share_ok_after_every_event": kept["share_ok"],
        "study_s": None if wall is None else round(wall, 1), "replan_s": args.replan_s}
    if args.replan_s > 0:  # the same draws by the route engine alone
        df0, wall0 = fly_study(run, events, gusts=args.gusts, draws=args.replan_draws,
                               seed=args.fly_seed, cpus=args.fly_cpus, reuse=args.reuse,
                               replan_s=0.0)
        shared["replan_figures"]["ga"] = {
            **ga_summary(df, df0), "study_without": str(df0["study"].iloc[0]),
            "study_without_s": None if wall0 is None else round(wall0, 1)}
    return shared["replan_figures"]


def _generated_events(run: Path, seed: int, args, dest: Path) -> Path:
    """Draw an events file across the run's planned paths (rng ``default_rng(seed)``)."""
    import results
    from scenarios.drawn_events import paths_from_table, random_events
    from scenarios.loader import load_scenario

    scenario = load_scenario(run / "scenario.yaml", check_environment=False)
    paths = paths_from_table(results.load(run, "paths"))
    schedule = random_events(scenario, paths, np.random.default_rng(seed), args.n_frs,
                             args.n_drs, n_removals=args.n_removals)
    dest.parent.mkdir(parents=True, exist_ok=True)
    head = (f"# Drawn by `uavplan bench fly events` across the planned paths of {run}:\n"
            f"# scenarios.drawn_events.random_events(scenario, paths, "
            f"numpy.random.default_rng({seed}), {args.n_frs}, {args.n_drs}, "
            f"n_removals={args.n_removals})\n")
    dest.write_text(head + yaml.safe_dump(schedule.to_dict(), sort_keys=False,
                                          default_flow_style=None, width=100))
    return dest


def _sources(args) -> list[tuple[str, str | None]]:
    """``(scenario or run, shipped events file or None to draw)`` of the events part."""
    if args.shipped is None and args.generate is None:
        return [(POPUP_SCENARIO, POPUP_EVENTS), *((s, None) for s in GENERATE_SCENARIOS)]
    out = []
    for spec in args.shipped or []:
        scenario, sep, events = spec.partition("=")
        if not sep or not events:
            raise SystemExit(f"uavplan bench fly: --shipped {spec!r}: expected SCENARIO=EVENTS")
        out.append((scenario, events))
    return out + [(s, None) for s in args.generate or []]


def bench_events(args, runs: Runs) -> dict:
    """``events``: the share of draws keeping every tolerance after every event, per file."""
    files: dict = {}
    seeds = list(range(args.seeds))
    for source, shipped in _sources(args):
        run = runs.get(source)
        name = ((_run_info(run) or {}).get("scenario") or {}).get("name", run.name)
        label = Path(shipped).stem if shipped else f"{name}-random"
        per_seed, frames = [], []
        for seed in seeds:
            events = (Path(shipped) if shipped else _generated_events(
                run, seed, args, runs.work / "events" / f"{name}-s{seed}.yaml"))
            df, wall = fly_study(run, events, gusts=args.gusts, draws=args.events_draws,
                                 seed=seed, cpus=args.fly_cpus, reuse=args.reuse,
                                 replan_s=args.replan_s, latency_s=args.events_latency_s)
            kept = kept_summary(df)
            per_seed.append({"seed": seed, "events_file": str(events),
                             "study": str(df["study"].iloc[0]) if len(df) else None,
                             "draws": kept["draws"], "draws_ok": kept["draws_ok"],
                             "rows": kept["rows"], "rows_ok": kept["rows_ok"],
                             "study_s": None if wall is None else round(wall, 1)})
            frames.append(df)
        both = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
        kept = kept_summary(both) if len(both) else {"draws": 0, "draws_ok": 0,
                                                     "share_ok": None}
        files[label] = {"run": str(run), "shipped": shipped is not None,
                        "share_ok": kept["share_ok"], "draws": kept["draws"],
                        "draws_ok": kept["draws_ok"], "per_seed": per_seed}
    total = sum(f["draws"] for f in files.values())
    ok = sum(f["draws_ok"] for f in files.values())
    return {"gusts": args.gusts, "draws_per_seed": args.events_draws, "seeds": seeds,
            "latency_s": args.events_latency_s,
            "random_events": {"n_frs": args.n_frs, "n_drs": args.n_drs,
                              "n_removals": args.n_removals},
            "files": files, "share_ok": {k: f["share_ok"] for k, f in files.items()},
            "share_ok_all": ok / total if total else None}


def _team_info(run: Path) -> float:
    """The final plan's team information: the ``summary`` table's team row, last stage."""
    import results
    from results.schemas import TEAM_ID

    info = _run_info(run) or {}
    stage = (info.get("result") or {}).get("stage", "final")
    s = results.load(run, "summary")
    row = s[(s["stage"] == stage) & (s["uav_id"] == TEAM_ID)]
    return float(row["info"].iloc[0])


def bench_clairvoyant(args, runs: Runs, shared: dict) -> dict:
    """``clairvoyant``: the executed team information against the plan knowing every event."""
    if "replan" not in shared:
        bench_replan(args, runs, shared)
    run, events, df = shared["replan"]
    info = _run_info(run) or {}
    dest = run.parent / f"{run.name}-clairvoyant.yaml"
    written = write_clairvoyant(run / "scenario.yaml", events, dest)
    clair = run.parent / f"{run.name}-clairvoyant"
    cinfo = _run_info(clair)
    planned_s = None
    if (cinfo is None or cinfo.get("status") != "done"
            or (cinfo.get("scenario") or {}).get("sha256") != written["sha256"]):
        print(f"bench fly: planning the clairvoyant scenario {dest} into {clair}",
              file=sys.stderr)
        planned_s = round(_plan(dest, clair, info.get("budget"), info.get("seed"), args.cpus,
                                runs.work / "clairvoyant.log"), 1)
    clair_info = _team_info(clair)
    executed = team_info_summary(df)
    ratio = executed["median"] / clair_info if clair_info > 0 else None
    return {"run": str(run), "events_file": str(events), "scenario_file": written["path"],
            "added": written["added"], "removed": written["removed"],
            "clairvoyant_run": str(clair), "budget": info.get("budget"), "seed": info.get("seed"),
            "planned_s": planned_s, "clairvoyant_team_info": clair_info,
            "plan_team_info": _team_info(run), "executed_team_info": executed,
            "study": str(df["study"].iloc[0]), "ratio": _num(ratio) if ratio is not None else None,
            "target": CLAIRVOYANT_TARGET,
            "meets": bool(ratio is not None and ratio >= CLAIRVOYANT_TARGET)}


# --------------------------------------------------------------------------- the command


def build_parser() -> argparse.ArgumentParser:
    """The bench's arguments."""
    from orchestrator.fly import DEFAULT_REPLAN_S

    p = argparse.ArgumentParser(prog="uavplan bench fly", description=__doc__.split("\n")[0])
    p.add_argument("what", choices=("robustness", "replan", "events", "clairvoyant", "all"))
    p.add_argument("--run-dir", action="append", metavar="RUN",
                   help="a finished run to reuse, matched by its scenario's name (repeatable)")
    p.add_argument("--work", default="runs/bench-fly",
                   help="folder of the runs the bench plans and the events it draws "
                        "(default runs/bench-fly)")
    p.add_argument("--budget", default="quick", help="budget of the runs it plans (quick)")
    p.add_argument("--plan-seed", type=int, default=3, help="seed of the runs it plans (3)")
    p.add_argument("--cpus", type=int, default=2,
                   help="CPUs of uavplan run and uavplan robustness (2)")
    p.add_argument("--out", help="also write the JSON here (a .json file, or a folder)")
    p.add_argument("--reuse", action="store_true",
                   help="take studies already in the runs' tables instead of flying them again")
    g = p.add_argument_group("robustness")
    g.add_argument("--robustness-scenario", default=ROBUSTNESS_SCENARIO, metavar="SCENARIO")
    g.add_argument("--draws", type=int, default=200, help="light gust draws (200)")
    g.add_argument("--moderate-draws", type=int, help="moderate gust draws (default --draws)")
    g = p.add_argument_group("fly studies (replan, events, clairvoyant)")
    g.add_argument("--gusts", choices=("none", "light", "moderate"), default="light",
                   help="Dryden level of the fly studies (light)")
    g.add_argument("--fly-cpus", type=int, default=1,
                   help="worker processes of a fly study (1: this process, warm kernels)")
    g.add_argument("--popup-scenario", default=POPUP_SCENARIO, metavar="SCENARIO")
    g.add_argument("--popup-events", default=POPUP_EVENTS, metavar="FILE")
    g.add_argument("--replan-draws", type=int, default=10, help="draws of the replan study (10)")
    g.add_argument("--replan-s", type=float, default=DEFAULT_REPLAN_S,
                   help=f"the fly studies' GA budget per event time, s ({DEFAULT_REPLAN_S:g}, "
                        f"uavplan fly's default; 0: the route engine alone)")
    g.add_argument("--fly-seed", type=int, default=0, help="gust seed of the replan study (0)")
    g.add_argument("--shipped", action="append", metavar="SCENARIO=EVENTS",
                   help="an events file and the scenario (or run) it is for (repeatable)")
    g.add_argument("--generate", nargs="+", metavar="SCENARIO",
                   help="scenarios (or runs) whose planned paths events are drawn across")
    g.add_argument("--seeds", type=int, default=10, help="seeds per events file (10)")
    g.add_argument("--events-draws", type=int, default=1, help="draws per seed (1)")
    g.add_argument("--n-frs", type=int, default=2, help="pop-up FRs drawn (2)")
    g.add_argument("--n-drs", type=int, default=1, help="pop-up DRs drawn (1)")
    g.add_argument("--n-removals", type=int, default=0, help="removals drawn (0)")
    g.add_argument("--events-latency-s", type=float, metavar="L",
                   help="fixed re-plan latency of the events studies, s (default: the "
                        "re-plan's own wall time, which depends on the machine's load)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Print the chosen measurement as one JSON object on stdout (and to ``--out``)."""
    args = build_parser().parse_args(argv)
    for name in ("draws", "replan_draws", "seeds", "events_draws", "cpus", "fly_cpus"):
        if getattr(args, name) < 1:
            raise SystemExit(f"uavplan bench fly: --{name.replace('_', '-')} must be >= 1")
    if not (math.isfinite(args.replan_s) and args.replan_s >= 0):
        raise SystemExit("uavplan bench fly: --replan-s must be a finite number >= 0")
    t0 = time.perf_counter()
    load_before = load_average()
    runs = Runs.from_args(args)
    runs.work.mkdir(parents=True, exist_ok=True)
    shared: dict = {}
    figures: dict = {"benchmark": "fly", "what": args.what}
    if args.what in ("robustness", "all"):
        figures["robustness"] = bench_robustness(args, runs)
    if args.what in ("replan", "all"):
        figures["replan"] = bench_replan(args, runs, shared)
    if args.what in ("events", "all"):
        figures["events"] = bench_events(args, runs)
    if args.what in ("clairvoyant", "all"):
        figures["clairvoyant"] = bench_clairvoyant(args, runs, shared)
        figures.setdefault("replan", shared["replan_figures"])  # the study it compares
    figures["machine"] = {"cpu_count": os.cpu_count(), "load_before": load_before,
                          "load_after": load_average(), "budget": runs.budget,
                          "plan_seed": runs.seed, "runs": runs.used,
                          "planned_s": runs.planned_s,
                          "total_wall_s": round(time.perf_counter() - t0, 1)}
    text = json.dumps(figures, allow_nan=False)
    if args.out:
        out = Path(args.out)
        if out.suffix != ".json":
            out = out / f"bench-fly-{args.what}.json"
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text + "\n")
    sys.stdout.write(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
