"""How robust a plan is: re-flown under gust realisations, which tolerances it keeps (SPEC §13).

A plan is made for the mean wind; the aircraft meets turbulence. :func:`draw_row` scores one
realisation of it — every UAV's commands flown through its own Dryden gusts
(:mod:`planning.flight.dryden`) — and :func:`summarize_draws` turns the rows of many
realisations into, per UAV and for the team, the share of draws that keep every tolerance of
a good plan (SPEC §7, :func:`planning.objective.reference.feasible_rows`; for the team: every
UAV in the same draw), the 5th-percentile information, and the worst FR clearance.

FR clearance is the summary's (:func:`planning.objective.clearance.fr_clearance_ft`, on the
exact polygons): the least horizontal distance of the flown ground track to any forbidden
region, or minus the deepest incursion when it enters one.
"""

from __future__ import annotations

import numpy as np

from planning.objective.evaluation import Evaluation
from planning.objective.reference import feasible_rows
from planning.objective.rows import evaluation_row
from planning.objective.task import UavTask

__all__ = ["METRICS", "draw_row", "gust_generator", "score_draw", "summarize_draws"]

#: Per-UAV figures of one draw, in row order (then the same for the team). The first five are
#: 1/0 flags: every tolerance kept, and each on its own: 0 s inside FRs and outside the ROI,
#: the final point within its tolerances, every assigned DR visited, never below the minimum
#: AGL (and no crash). ``early_s``: how long before its mission time the flight ended at its
#: final point (:func:`planning.objective.executed.ended_at_final`; 0 when flown to the end).
METRICS = ("ok", "fr_free", "final_ok", "dr_visited", "agl_ok", "info", "fr_clearance_ft",
           "final_error_ft", "final_alt_error_ft", "min_agl_ft", "early_s")
_FLAGS = METRICS[:5]
_M = {m: i for i, m in enumerate(METRICS)}


def _uav_figures(ev: Evaluation, task: UavTask, min_agl_ft: float, clearance: float,
                 early_s: float) -> list:
    row = evaluation_row(ev, task.dr_order)
    ok = bool(feasible_rows(row, task.tolerances, min_agl_ft)[0])
    fr_free = ev.forbidden_s <= 0.0 and ev.outside_roi_s <= 0.0
    final_ok = bool(task.tolerances.final_ok(ev.final_horizontal_ft, ev.final_alt_error_ft))
    visited = all(bool(ev.dr_visited[k]) for k in task.dr_order)
    agl_ok = ev.min_agl_ft >= min_agl_ft and not ev.crashed
    return [float(ok), float(fr_free), float(final_ok), float(visited), float(agl_ok),
            ev.components.info, clearance, ev.final_horizontal_ft, ev.final_alt_error_ft,
            ev.min_agl_ft, early_s]


def draw_row(evaluations, tasks, clearances, team_info: float, min_agl_ft: float,
             early_s=None) -> np.ndarray:
    """One draw's row: :data:`METRICS` per UAV (scenario order), then the team's.

    The team keeps a tolerance when every UAV does (in the same draw); its information is
    ``team_info``, its clearance and AGL the smallest, its final errors and ``early_s`` the
    largest.

    Parameters
    ----------
    evaluations : sequence of Evaluation
        Each UAV's flight in this draw.
    tasks : sequence of UavTask
    clearances : sequence of float
        Each flight's FR clearance (:func:`planning.objective.clearance.fr_clearance_ft`).
    team_info : float
        Team information of the draw (shared coverage counted once).
    min_agl_ft : float
        The scenario's minimum AGL (a tolerance).
    early_s : sequence of float, optional
        Seconds each flight ended before its mission time (default none).
    """
    early = [0.0] * len(tasks) if early_s is None else early_s
    per = [_uav_figures(ev, t, min_agl_ft, c, float(e))
           for ev, t, c, e in zip(evaluations, tasks, clearances, early, strict=True)]
    arr = np.array(per, dtype=np.float64)
    team = [*arr[:, :len(_FLAGS)].min(axis=0), team_info,
            arr[:, _M["fr_clearance_ft"]].min(), arr[:, _M["final_error_ft"]].max(),
            arr[:, _M["final_alt_error_ft"]].max(), arr[:, _M["min_agl_ft"]].min(),
            arr[:, _M["early_s"]].max()]
    return np.concatenate([arr.ravel(), np.asarray(team, dtype=np.float64)])


def gust_generator(entropy, spawn_key: tuple, draw: int, uav: int) -> np.random.Generator:
    """The white-noise Generator of UAV ``uav`` in draw ``draw`` (spawned from the run seed)."""
    seq = np.random.SeedSequence(entropy, spawn_key=(*spawn_key, int(draw), int(uav)))
    return np.random.Generator(np.random.PCG64(seq))


def score_draw(arrays, tasks, flown, forbidden, weights) -> np.ndarray:
    """One draw's row (:func:`draw_row`) from each UAV's ``(evaluation, trajectory)``.

    The FR clearance counts the track up to a crash; the team's information is the shared
    map's (:func:`planning.objective.team.combine_team`, every cell once); a flight that ends
    before its mission time without a crash ended at its final point (``early_s``).
    """
    from planning.objective.clearance import fr_clearance_ft
    from planning.objective.team import combine_team

    evals, clearances, early = [], [], []
    for (ev, traj), task in zip(flown, tasks, strict=True):
        end = len(traj) if not ev.crashed else int(np.searchsorted(
            traj["t_s"], ev.crash_t_s, side="right"))
        clearances.append(fr_clearance_ft(traj["east_ft"][:end], traj["north_ft"][:end],
                                          forbidden))
        evals.append(ev)
        last = float(traj["t_s"][-1]) if len(traj["t_s"]) else task.mission_time_s
        early.append(0.0 if ev.crashed or getattr(traj, "diverged", False)
                     else max(0.0, task.mission_time_s - last))
    team = combine_team(arrays, evals, weights)
    return draw_row(evals, tasks, clearances, team.info, arrays.min_agl_ft, early)


def summarize_draws(rows: np.ndarray, uav_ids) -> list[dict]:
    """Per UAV and ``team``: shares, percentiles and worst cases over the draws' rows.

    Returns one dict per UAV (then ``team``) with ``uav_id``, ``draws``, ``share_ok`` (every
    tolerance kept), the share of draws keeping each tolerance on its own (``share_fr_free``,
    ``share_final_ok``, ``share_dr_visited``, ``share_agl_ok``, see :data:`METRICS`),
    ``info_p05`` and ``info_median``, ``fr_clearance_min_ft`` (the worst draw) and
    ``fr_clearance_p05_ft``, ``final_error_p95_ft``, ``final_alt_error_p95_ft`` and
    ``min_agl_ft`` (the lowest of all draws).
    """
    r = np.atleast_2d(np.asarray(rows, dtype=np.float64))
    ids = [*uav_ids, "team"]
    k = len(METRICS)
    if r.shape[1] != k * len(ids):
        raise ValueError(f"rows have {r.shape[1]} columns, expected {k * len(ids)}")
    out = []
    for j, uav in enumerate(ids):
        m = r[:, j * k:(j + 1) * k]
        col = {name: m[:, i] for i, name in enumerate(METRICS)}
        entry = {"uav_id": uav, "draws": len(m)}
        for flag in _FLAGS:
            entry[f"share_{flag}"] = float(np.mean(col[flag] > 0.5))
        entry.update(
            info_p05=float(np.percentile(col["info"], 5)),
            info_median=float(np.median(col["info"])),
            fr_clearance_min_ft=float(col["fr_clearance_ft"].min()),
            fr_clearance_p05_ft=float(np.percentile(col["fr_clearance_ft"], 5)),
            final_error_p95_ft=float(np.percentile(col["final_error_ft"], 95)),
            final_alt_error_p95_ft=float(np.percentile(col["final_alt_error_ft"], 95)),
            min_agl_ft=float(col["min_agl_ft"].min()),
            share_early=float(np.mean(col["early_s"] > 0.0)),
            early_s_max=float(col["early_s"].max()),
        )
        out.append(entry)
    return out
