"""Turns of a team-aware GA stage: the conflict classes step in turn (SPEC §15).

:func:`orchestrator.epoch_loop.run_stage` runs a team-aware stage's epochs as *turns*: within an
epoch the classes of :func:`planning.objective.coordination.conflict_classes` run one after
another (Gauss–Seidel), the UAVs of one class in parallel. Before a turn each of its UAVs'
islands gets the team map of every other UAV's freshest best plan; after it, :class:`TeamTurns`
records the team's curve (``generations`` rows with ``uav_id = "team"``, one per generation
of the turn) and the team's standing under one consistent map, and keeps the best team.

A team row's figures: ``best_fitness_ref`` / ``best_feasible`` the team's reference fitness
and feasibility (:func:`planning.objective.coordination.team_standing`), ``info`` the team's
CI, the other components the sums of the UAVs' rows, ``island`` the turn's class,
``generation`` the team's generations so far less one (each UAV's generations, its generation
0 included, summed: unique and increasing in turn order), and
``evaluations`` the UAVs' evaluations so far. During a turn the others' plans are fixed, so the
team's figures at a generation are the others' standing plus what the class's best paths add
(exact: a class's UAVs cannot image a common cell).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from orchestrator.tables import generation_row
from planning.objective.coordination import TeamStanding, team_maps_without_each, team_standing
from planning.objective.reference import reference_best
from planning.objective.rows import ROW
from results.schemas import COMPONENTS, TEAM_ID

__all__ = ["TeamTurns"]


@dataclass
class _Member:
    """A UAV's plan as the team sees it: genome, components row, DR-cell map."""

    genome: np.ndarray
    row: np.ndarray
    coverage: np.ndarray


@dataclass
class TeamTurns:
    """The turn order of a team-aware stage and the team it keeps (module docstring).

    Parameters
    ----------
    stage : str
    arrays : planning.world.arrays.ScenarioArrays
    classes : list of list of int
        UAV indices per class, in turn order.
    evaluators : orchestrator.recovery.EvaluatorSet
    task_refs : list
        Per UAV (scenario order) the object-store ref of its evaluation task.
    weights : dict
        The base weights by name (the team rows' weight columns).
    faults : orchestrator.faults.FaultLog, optional
    """

    stage: str
    arrays: object
    classes: list[list[int]]
    evaluators: object
    task_refs: list
    weights: dict
    faults: object = None
    turn: int = 0
    members: dict = field(default_factory=dict)  # uav index -> _Member: the accepted team
    picks: dict = field(default_factory=dict)  # uav_id -> the accepted plan (best_of's keys)
    standing: TeamStanding | None = None  # the accepted team's, under one map
    turns_run: int = 0
    rejected: int = 0  # turns whose class's best paths were not kept (the team would fall)
    mismatch: float = 0.0  # largest |predicted - flown| team CI at a turn's end (exactness)
    serial_s: float = 0.0  # the driver's own seconds on maps, standings and rows
    _t0: float = field(default_factory=time.perf_counter)
    _genomes: dict = field(default_factory=dict)  # a resumed team's genomes, to fly again

    # ---------------------------------------------------------------- turn order

    def next_class(self, uavs: list) -> list:
        """The UAVs of the next class with a UAV still running (``[]``: all stopped)."""
        for _ in range(len(self.classes)):
            active = [uavs[j] for j in self.classes[self.turn] if not uavs[j].stopped]
            if active:
                return active
            self.turn = (self.turn + 1) % len(self.classes)
        return []

    # ---------------------------------------------------------------- the accepted team

    def restore(self, saved: dict | None) -> None:
        """Continue from a team saved by :meth:`saved` (``uavplan resume``).

        Its plans are flown again (for their maps) before the first turn.
        """
        if not saved:
            return
        self._genomes = {int(j): np.asarray(g) for j, g in saved["members"].items()}
        self.picks = dict(saved["picks"])

    def saved(self) -> dict:
        """The accepted team as plain data (a checkpoint's value: genomes, not maps)."""
        return {"members": {str(j): m.genome for j, m in self.members.items()},
                "picks": dict(self.picks)}  # a copy: later turns replace picks

    def _fly(self, plans: dict) -> dict:
        """``{uav index: _Member}`` of ``{uav index: genome}``, flown on the evaluators."""
        got = self.evaluators.spread(
            list(plans), lambda h, j: h.member.remote(self.task_refs[j], plans[j]), self.faults)
        return {j: _Member(np.asarray(plans[j]).copy(), np.asarray(got[j][0]),
                           np.asarray(got[j][1])) for j in plans}

    def _standing(self, uavs: list, which: list[int]) -> TeamStanding | None:
        if not which:
            return None
        return team_standing(self.arrays, [uavs[j].setup.model for j in which],
                             [self.members[j].row for j in which],
                             [self.members[j].coverage for j in which])

    def maps(self, uavs: list, active: list) -> list[np.ndarray]:
        """Per UAV of ``active``: the team map of every other UAV's accepted plan.

        Before a UAV's first turn its accepted plan is its first starting path.
        """
        t0 = time.perf_counter()
        missing = {j: self._genomes.get(j, np.asarray(u.states[0].genomes[0]))
                   for j, u in enumerate(uavs) if j not in self.members}
        if missing:
            self.members.update(self._fly(missing))
        if self.standing is None:
            self.standing = self._standing(uavs, list(range(len(uavs))))
        index = {u.uav_id: j for j, u in enumerate(uavs)}
        others = team_maps_without_each(self.members[i].coverage for i in range(len(uavs)))
        out = [others[index[u.uav_id]] for u in active]
        self.serial_s += time.perf_counter() - t0
        return out

    # ---------------------------------------------------------------- a turn's end

    def close_turn(self, uavs: list, reports: dict) -> list[dict]:
        """After the current class's epoch: the team rows of its generations; next class.

        ``reports[uav_id]`` are the epoch's island reports of each UAV of the class. At each
        generation the class's best paths (their islands' reference bests) are the team's
        candidate, kept when the team's information and reference both stay at or above the
        team kept so far; the rows show the team kept. The kept paths are flown again for the
        team's standing under one map.
        """
        t0 = time.perf_counter()
        index = {u.uav_id: j for j, u in enumerate(uavs)}
        in_class = sorted(index[k] for k in reports)
        rest = [j for j in range(len(uavs)) if j not in in_class]
        base = self._standing(uavs, rest)
        base_comps = self._components(rest)
        gen0 = sum(uavs[j].generation + 1 for j in rest) - 1  # generation -1: not started
        series = {j: _uav_series(reports[uavs[j].uav_id]) for j in in_class}
        kept_info, kept_key, kept = self.standing.info, self.standing.key(), None
        rows = []
        for k in range(max(len(v) for v in series.values())):
            picks = {j: series[j][min(k, len(series[j]) - 1)] for j in in_class}
            info = (base.info if base else 0.0) + sum(float(p["ref_components"][ROW["info"]])
                                                      for p in picks.values())
            key = ((base.feasible if base else True)
                   and all(p["best_feasible"] for p in picks.values()),
                   (base.fitness_ref if base else 0.0)
                   + sum(p["best_fitness_ref"] for p in picks.values()))
            comps = base_comps + sum(np.asarray(p["ref_components"][:len(COMPONENTS)],
                                                dtype=np.float64) for p in picks.values())
            if info >= kept_info and key >= kept_key:
                kept_info, kept_key, kept = info, key, (picks, comps)
            shown = kept[1].copy() if kept is not None else self._components(self.members)
            shown[ROW["info"]] = kept_info
            rows.append(generation_row(
                self.stage, TEAM_ID, self.turn,
                gen0 + sum(p["generation"] + 1 for p in picks.values()),
                best=kept_key[1], mean=math.nan, std=math.nan, worst=math.nan,
                best_ref=kept_key[1], best_feasible=bool(kept_key[0]),
                evaluations=sum(p["evaluations"] for p in picks.values())
                + _evaluations(uavs, rest),
                immigrants=0,
                crashes={"crashed_terrain": sum(p["crashed_terrain"] for p in picks.values()),
                         "diverged": sum(p["diverged"] for p in picks.values())},
                wall_s=time.perf_counter() - self._t0, components=shown,
                weights=self.weights))
        if kept is None:
            self.rejected += 1
        else:
            picks = kept[0]
            self.members.update(self._fly({j: picks[j]["ref_genome"] for j in in_class}))
            for j in in_class:
                self.picks[uavs[j].uav_id] = _pick(picks[j])
            self.standing = self._standing(uavs, list(range(len(uavs))))
            self.mismatch = max(self.mismatch, abs(self.standing.info - kept_info))
        self.turn = (self.turn + 1) % len(self.classes)
        self.turns_run += 1
        self.serial_s += time.perf_counter() - t0
        return rows

    def _components(self, which) -> np.ndarray:
        """Components of the accepted plans of UAVs ``which``, summed (CI set by callers)."""
        out = np.zeros(len(COMPONENTS))
        for j in which:
            out += np.asarray(self.members[j].row[:len(COMPONENTS)], dtype=np.float64)
        return out

    def best_team(self, uavs: list, best_of) -> dict:
        """Each UAV's plan in the team kept.

        A UAV none of whose turns was kept holds its starting plan in the team (the team's
        rows and standing count it), so that is its plan too; a UAV the team never flew
        (no turn ran) its reference best.
        """
        out = {}
        for j, u in enumerate(uavs):
            if u.uav_id in self.picks:
                out[u.uav_id] = self.picks[u.uav_id]
            elif j in self.members:
                out[u.uav_id] = _member_pick(u.setup.model, self.members[j])
            else:
                out[u.uav_id] = best_of(u)
        return out


def _member_pick(model, member: _Member) -> dict:
    """A team member's starting plan as :func:`orchestrator.stage.best_of` gives one."""
    ok, ref = model.reference(np.asarray(member.row, dtype=np.float64)[None, :])
    return {"island": 0, "index": -1, "fitness": float(ref[0]), "fitness_ref": float(ref[0]),
            "feasible": bool(ok[0]), "genome": member.genome.copy(),
            "components": np.asarray(member.row).copy(), "weights": None, "generation": 0}


def _pick(rec: dict) -> dict:
    """A kept path as :func:`orchestrator.stage.best_of` gives one (from its record).

    ``fitness`` is its fitness under the base weights (an island's own weights at that
    generation are not recorded with it), ``index`` is ``-1`` (it need not be in the
    population any more).
    """
    return {"island": int(rec["island"]), "index": -1,
            "fitness": float(rec["best_fitness_ref"]),
            "fitness_ref": float(rec["best_fitness_ref"]),
            "feasible": bool(rec["best_feasible"]),
            "genome": np.asarray(rec["ref_genome"]).copy(),
            "components": np.asarray(rec["ref_components"]).copy(),
            "weights": None, "generation": int(rec["generation"])}


def _uav_series(reports: list) -> list[dict]:
    """Per generation of a UAV's epoch: the record of its islands' reference best."""
    n = max(len(r.records) for r in reports)
    out = []
    for k in range(n):
        recs = [r.records[min(k, len(r.records) - 1)] for r in reports if r.records]
        feasible = np.array([bool(r["best_feasible"]) for r in recs])
        ref = np.array([float(r["best_fitness_ref"]) for r in recs])
        best = dict(recs[reference_best(feasible, ref)])
        best["evaluations"] = sum(int(r["evaluations"]) for r in recs)
        best["crashed_terrain"] = sum(int(r.get("crashed_terrain", 0)) for r in recs)
        best["diverged"] = sum(int(r.get("diverged", 0)) for r in recs)
        out.append(best)
    return out


def _evaluations(uavs: list, which: list[int]) -> int:
    """Evaluations so far of UAVs ``which`` (from their islands' states)."""
    return int(sum(st.evaluations for j in which for st in uavs[j].states))


