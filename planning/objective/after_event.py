"""Every tolerance after every event, against the regions as they are then (SPEC §14).

:func:`score_events` scores the executed flights of one draw (:mod:`planning.objective.replan`)
once per event time ``t_k`` and UAV, over the flight from ``t_k`` to its end:

- ``forbidden_s``: seconds inside an FR present at the time (the FRs grown by
  ``regions.fr_margin_ft``, the objective's raster; a sample between event times ``t_i`` and
  ``t_{i+1}`` is tested against the regions of ``t_i``), less the *escape*: a UAV inside a
  pop-up FR at any time from its ``at_s`` to the switch (it learnt of it at ``at_s``, its new
  plan holds from the switch) is excused its seconds inside that FR until it is first outside
  it after the switch; those seconds are ``escape_s``;
- ``outside_roi_s``: seconds outside the ROI shrunk by ``roi.edge_margin_ft`` (the start's
  and final point's discs excepted, as the objective has them);
- ``fr_clearance_ft``: the least distance of the track (escape excepted) to the FR polygons
  present (negative inside);
- ``dr_ok``: every DR the UAV was given at that event and still present at the end imaged by
  the team (the objective's visit flags on the final regions, whole mission);
- ``final_error_ft``, ``final_alt_error_ft``, ``final_ok``: the end against the tolerances;
- ``min_agl_ft``, ``agl_ok``: the lowest height above the terrain from ``t_k`` on (no crash;
  NaN and kept where the mission had ended at its final point before ``t_k``);
- ``ok``: all of them.

The draw's team information is the final regions' shared map
(:func:`planning.objective.team.combine_team`); the draw keeps every tolerance when every
row does and every DR present at the end was imaged.
"""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["score_events", "world_task"]


def world_task(task, world, drs):
    """``task`` with its DR order as indices into ``world``'s DRs (those present)."""
    ids = list(world.dr_ids)
    return dataclasses.replace(task, dr_order=tuple(ids.index(d) for d in drs if d in ids))


def _dt(t: np.ndarray) -> np.ndarray:
    """Seconds each sample stands for (left rectangle rule; the last none)."""
    return np.append(np.diff(t), 0.0)


def _outside_roi(world, task, east, north) -> np.ndarray:
    """Samples outside the ROI shrunk by the edge margin, the start's and final's discs aside."""
    from planning.world.arrays import EDGE_EXEMPT_MARGINS

    sc = world.scenario
    m = float(world.arrays.edge_margin_ft)
    out = ((east < m) | (east > sc.roi.width_ft - m) | (north < m)
           | (north > sc.roi.height_ft - m))
    r = EDGE_EXEMPT_MARGINS * m
    for p in (task.start, task.final):
        out &= np.hypot(east - p[0], north - p[1]) > r
    return out


def _escapes(history, t, east, north) -> list[np.ndarray]:
    """Per event time re-planned, the samples excused as the escape (module docstring)."""
    from planning.objective.kernel import sample_regions

    out = []
    for h in history:
        world = h["world"]
        excused = np.zeros(len(t), dtype=bool)
        pops = [world.fr_ids.index(p) for p in world.popups if p in world.fr_ids]
        if pops:
            _dr, fr = sample_regions(world.arrays, east, north)
        for k in pops:
            inside = fr == k
            caught = inside & (t >= world.t_s) & (t <= h["t_switch"])
            if not caught.any():
                continue
            after = np.flatnonzero((t >= h["t_switch"]) & ~inside)
            t_exit = t[after[0]] if len(after) else np.inf
            excused |= inside & (t >= world.t_s) & (t < t_exit)
        out.append(excused)
    return out


def score_events(worlds, tasks, flights, history, terrain):
    """Per event time and UAV, the tolerances after it (module docstring).

    Parameters
    ----------
    worlds : sequence of planning.paths.online.World
        ``worlds[0]`` at 0 s, then one per event time.
    tasks : sequence of planning.objective.task.UavTask
        The UAVs' original tasks (start, final point, tolerances).
    flights : sequence of planning.flight.guidance.RouteFlight
        Each UAV's executed flight.
    history : list of dict
        Per event time re-planned: ``k`` (index into ``worlds``), ``world``, ``t_switch``,
        ``assigned`` (per UAV, DR ids).
    terrain : planning.world.terrain.Terrain

    Returns
    -------
    (list of dict, float, bool)
        The rows (``event``, ``uav_id`` and the figures), the team information, and whether
        the draw kept every tolerance after every event.
    """
    from planning.objective.clearance import fr_clearance_ft
    from planning.objective.kernel import objective_from_trajectory, sample_regions
    from planning.objective.team import combine_team
    from planning.objective.weights import Weights

    final_world = history[-1]["world"] if history else worlds[0]
    last_assigned = history[-1]["assigned"] if history else None
    arrays = final_world.arrays
    w_final = Weights.from_settings(final_world.scenario.planner.weights, arrays)
    evals = []
    for j, (task, f) in enumerate(zip(tasks, flights, strict=True)):
        drs = (last_assigned[j] if last_assigned is not None
               else tuple(worlds[0].dr_ids[k] for k in task.dr_order))
        evals.append(objective_from_trajectory(arrays, world_task(task, final_world, drs),
                                               w_final, f.trajectory, keep_coverage=True))
    team_info = float(combine_team(arrays, evals, w_final).info)
    visited = np.zeros(arrays.n_dr, dtype=bool)
    for ev in evals:
        visited |= np.asarray(ev.dr_visited, dtype=bool)
    seen = {d for k, d in enumerate(final_world.dr_ids) if visited[k]}
    times = [h["world"].t_s for h in history]
    rows = []
    all_ok = bool(visited.all())
    for j, (task, f) in enumerate(zip(tasks, flights, strict=True)):
        traj = f.trajectory
        t, east, north = traj["t_s"], traj["east_ft"], traj["north_ft"]
        dt = _dt(t)
        escapes = _escapes(history, t, east, north)
        excused = np.zeros(len(t), dtype=bool)
        for e in escapes:
            excused |= e
        agl = traj["alt_ft"] - terrain.height_at(
            np.clip(east, 0, arrays.shape[1] * arrays.cell_ft),
            np.clip(north, 0, arrays.shape[0] * arrays.cell_ft))
        in_fr = np.zeros(len(t), dtype=bool)
        out_roi = np.zeros(len(t), dtype=bool)
        seg_of = np.searchsorted(np.asarray(times), t, side="right")  # history index + 1
        for i in range(len(history) + 1):
            world = worlds[0] if i == 0 else history[i - 1]["world"]
            sel = seg_of == i
            _dr, fr = sample_regions(world.arrays, east[sel], north[sel])
            in_fr[sel] = fr >= 0
            out_roi[sel] = _outside_roi(world, task, east[sel], north[sel])
        ev = evals[j]
        final_ok = bool(task.tolerances.final_ok(ev.final_horizontal_ft, ev.final_alt_error_ft))
        for h, escaped in zip(history, escapes, strict=True):
            after = (t >= h["world"].t_s) & ~excused
            clear = np.inf
            for i in range(len(history) + 1):
                world = worlds[0] if i == 0 else history[i - 1]["world"]
                sel = after & (seg_of == i)
                if sel.any() and world.fr_polygons:
                    clear = min(clear, fr_clearance_ft(east[sel], north[sel],
                                                       world.fr_polygons))
            fr_s = float(dt[after & in_fr].sum())
            roi_s = float(dt[after & out_roi].sum())
            flown = t >= h["world"].t_s  # none: the mission had ended at its final point
            low = float(agl[flown].min()) if flown.any() else float("nan")
            agl_ok = bool((not flown.any() or low >= arrays.min_agl_ft) and not ev.crashed)
            drs = [d for d in h["assigned"][j] if d in final_world.dr_ids]
            dr_ok = all(d in seen for d in drs)
            ok = fr_s <= 0.0 and roi_s <= 0.0 and final_ok and dr_ok and agl_ok
            all_ok &= ok
            rows.append({"event": h["k"], "uav_id": task.uav_id,
                         "escape_s": float(dt[escaped].sum()),
                         "forbidden_s": fr_s, "outside_roi_s": roi_s,
                         "fr_clearance_ft": float(clear), "dr_ok": dr_ok,
                         "final_error_ft": float(ev.final_horizontal_ft),
                         "final_alt_error_ft": float(ev.final_alt_error_ft),
                         "final_ok": final_ok, "min_agl_ft": low, "agl_ok": agl_ok,
                         "ok": bool(ok), "info": float(ev.components.info),
                         "team_info": team_info})
    return rows, team_info, bool(all_ok)
