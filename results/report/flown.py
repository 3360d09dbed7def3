"""The mission as flown in the report (``uavplan fly``, SPEC §14): tracks, events, re-plans.

Drawn only when the run has the ``executed`` / ``replans`` tables; without them the parts
are absent from the page (``Part.needs``). Per study, latest first (by the time its
``replans`` part was written):

- :func:`flown_map`: the run's final plan per UAV (faint, wide), the executed tracks of the
  kept draws over it (thin), a marker on each track at each event time's switch ``t0_s``
  (filled: the UAV re-planned there; hollow: it kept its plan), and the regions as they are
  at the end of the mission: pop-up DRs and FRs outlined in their colours and labelled with
  their ``at_s``, removed regions dashed. The pop-up outlines come from the study's events
  document, kept by ``uavplan fly`` as ``fly/<study>.events.yaml``
  (:func:`results.runinfo.fly_events_path`); a study flown before it was kept is drawn without
  them (the note says so).
- :func:`flown_events_table_html`: per event time, from the ``replans`` rows of every draw
  (:func:`event_rows`): when, what, the latency and switch, the team's re-plan wall time,
  which UAVs re-planned, the escape seconds, the share of draws keeping every tolerance after
  it (and each on its own), the team's information with the old plan's rest → the new plan.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from html import escape

import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Polygon

from results.report.data import RunData, Unavailable
from results.report.plotting import (
    DR_COLOR,
    FR_COLOR,
    draw_background,
    map_limits,
    new_figure,
)
from results.report.robustness import ROBUST_SHARE
from results.report.tables import _cell

__all__ = [
    "EVENT_COLUMNS",
    "MAX_MAPS",
    "FlownStudy",
    "event_rows",
    "flown_events_table_html",
    "flown_map",
    "flown_studies",
]

#: Studies drawn as maps, latest first (the table lists every study).
MAX_MAPS = 3
#: How the planned path is drawn under the tracks.
PLAN_ALPHA, PLAN_WIDTH = 0.35, 3.2
#: Width of an executed track.
TRACK_WIDTH = 0.8

#: ``(column, heading, format)`` of the per-event table, after the event and what happens.
EVENT_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("at_s", "at (s)", "{:,.0f}"),
    ("latency_s", "latency (s)", "{:g}"),
    ("t0_s", "switch t0 (s)", "{:,.0f}"),
    ("wall_p50_s", "re-plan wall p50 (s)", "{:.2f}"),
    ("wall_max_s", "re-plan wall max (s)", "{:.2f}"),
    ("replanned", "re-planned (draws)", "{}"),
    ("escape_max_s", "escape, most (s)", "{:.1f}"),
    ("share_ok", "every tolerance kept", "{:.0%}"),
    ("share_fr_free", "no FR / ROI exit", "{:.0%}"),
    ("share_dr_ok", "its DRs imaged", "{:.0%}"),
    ("share_final_ok", "final point", "{:.0%}"),
    ("share_agl_ok", "above min AGL", "{:.0%}"),
    ("team_info_old", "team info, old plan (median)", "{:,.0f}"),
    ("team_info_new", "team info, new plan (median)", "{:,.0f}"),
    ("team_info_change", "old → new", "{:+.1%}"),
)
_SHARES = {"share_ok": "ok", "share_fr_free": "fr_free", "share_dr_ok": "dr_ok",
           "share_final_ok": "final_ok", "share_agl_ok": "agl_ok"}


# --------------------------------------------------------------------------- data


@dataclass
class FlownStudy:
    """One ``fly`` study of a run, as the report reads it.

    Attributes
    ----------
    name : str
        The ``study`` column (``<gusts>-<draws>-L<latency>-s<seed>-<digest>``).
    gusts : str
    draws, seed : int
    replans : pandas.DataFrame
        Its ``replans`` rows.
    tracks : pandas.DataFrame or None
        Its ``executed`` rows (the kept draws), ``None`` if none were kept.
    schedule : scenarios.events.EventSchedule or None
        Its events, read from ``fly/<study>.events.yaml``; ``None`` if not kept.
    why_no_events : str
        Why :attr:`schedule` is ``None``.
    """

    name: str
    gusts: str
    draws: int
    seed: int
    replans: object
    tracks: object | None
    schedule: object | None
    why_no_events: str = ""

    @property
    def latency(self) -> str:
        """``auto`` or the fixed latency in seconds, from the study's name."""
        part = next((p for p in self.name.split("-") if p.startswith("L")), "L?")
        return "auto" if part == "Lauto" else f"{part[1:]} s"

    @property
    def kept_draws(self) -> list[int]:
        """Draws whose tracks are in ``executed``."""
        return [] if self.tracks is None else sorted(int(d) for d in self.tracks["draw"].unique())

    def what(self) -> dict[int, str]:
        """``{event: what happens}`` (the ``events`` column)."""
        first = self.replans.drop_duplicates("event")
        return {int(r.event): str(r.events) for r in first.itertuples(index=False)}

    def changes(self, scenario) -> tuple[list[tuple], list[tuple]]:
        """``(pop-ups, removals)``: ``(region, kind, at_s)`` and ``(id, kind, at_s, region)``.

        Pop-ups only with the events document; removals also from the ``events`` column
        (the removed region is then the scenario's, if it is one).
        """
        popups, removals = [], []
        if self.schedule is not None:
            known = {r.id: (kind, r) for kind, _i, r in scenario.regions.all()}
            for e in self.schedule:
                if e.kind == "add":
                    popups.append((e.region, e.region_kind, e.at_s))
                    known[e.id] = (e.region_kind, e.region)
                else:
                    kind, region = known.get(e.id, (None, None))
                    removals.append((e.id, kind, e.at_s, region))
            return popups, removals
        known = {r.id: (kind, r) for kind, _i, r in scenario.regions.all()}
        at = self.replans.drop_duplicates("event").set_index("event")["at_s"]
        for k, what in self.what().items():
            for item in what.split("; "):
                words = item.split()
                if len(words) == 2 and words[0] == "remove":
                    kind, region = known.get(words[1], (None, None))
                    removals.append((words[1], kind, float(at[k]), region))
        return popups, removals


def _written_at(data: RunData, study: str) -> float:
    path = data.run_dir / "tables" / "replans" / f"part-{study}.parquet"
    try:
        return path.stat().st_mtime
    except OSError:
        return -math.inf


def _schedule(data: RunData, study: str):
    """``(schedule, why not)`` of a study's kept events document."""
    from planning.world.scenario import ScenarioError
    from results.runinfo import fly_events_path
    from scenarios.events import load_events

    path = fly_events_path(data.run_dir, study)
    if not path.is_file():
        return None, (f"its events document is not in the run directory (no "
                      f"fly/{path.name}: flown before `uavplan fly` kept it)")
    if data.scenario is None:
        return None, "no scenario to read its events document against"
    try:
        return load_events(path, data.scenario), ""
    except ScenarioError as exc:
        return None, f"fly/{path.name} does not load: " + "; ".join(exc.problems[:2])


def flown_studies(data: RunData) -> list[FlownStudy]:
    """Every ``fly`` study of the run, latest first (ties: by name).

    Raises
    ------
    Unavailable
        Without a ``replans`` table.
    """
    (replans,) = data.require("replans")
    executed = data.table("executed")
    names = sorted({str(s) for s in replans["study"].unique()})
    names.sort(key=lambda s: _written_at(data, s), reverse=True)
    out = []
    for name in names:
        rows = replans[replans["study"] == name]
        tracks = None
        if executed is not None:
            tracks = executed[executed["study"] == name]
            tracks = tracks if len(tracks) else None
        schedule, why = _schedule(data, name)
        r0 = rows.iloc[0]
        out.append(FlownStudy(name, str(r0["gusts"]), int(r0["draws"]), int(r0["seed"]),
                              rows, tracks, schedule, why))
    return out


def _span(values, fmt: str = "{:,.0f}") -> tuple[float, str]:
    """``(largest, text)``: one value, or the range over the draws."""
    v = np.asarray(values, dtype=float)
    lo, hi = float(v.min()), float(v.max())
    return hi, fmt.format(lo) if lo == hi else f"{fmt.format(lo)}–{fmt.format(hi)}"


def event_rows(study: FlownStudy, uav_ids=()) -> list[dict]:
    """Per event time of a study, its figures over the draws (the table's rows).

    Keys: ``event``, ``events`` and the :data:`EVENT_COLUMNS` (``latency_s`` / ``t0_s`` the
    largest over the draws, with ``latency_text`` / ``t0_text`` giving the range;
    ``replanned`` the text ``UAV1 3/3, UAV2 1/3``, ``replanned_counts`` the counts;
    ``escape_uav`` the UAV of the longest escape; shares over the draws, a draw counted when
    every one of its UAVs keeps the tolerance).
    """
    order = {u: k for k, u in enumerate(uav_ids)}
    r = study.replans.assign(fr_free=(study.replans["forbidden_s"] == 0)
                             & (study.replans["outside_roi_s"] == 0))
    out = []
    for k, ev in r.groupby("event", sort=True):
        per_draw = ev.groupby("draw")
        n = per_draw.ngroups
        walls = per_draw["wall_s"].first()
        latency, latency_text = _span(ev["latency_s"], "{:g}")
        t0, t0_text = _span(ev["t0_s"])
        counts = ev[ev["replanned"].astype(bool)].groupby("uav_id")["draw"].nunique()
        counts = {str(u): int(c) for u, c in counts.items()}
        counts = dict(sorted(counts.items(), key=lambda kv: order.get(kv[0], len(order))))
        text = ", ".join(f"{u} {c}/{n}" for u, c in counts.items()) or "none"
        worst = ev.loc[ev["escape_s"].idxmax()]
        old = float(per_draw["team_info_old"].first().median())
        new = float(per_draw["team_info_new"].first().median())
        row = {"event": int(k), "events": str(ev["events"].iloc[0]),
               "at_s": float(ev["at_s"].iloc[0]), "latency_s": latency,
               "latency_text": latency_text, "t0_s": t0, "t0_text": t0_text,
               "wall_p50_s": float(walls.median()), "wall_max_s": float(walls.max()),
               "replanned": text, "replanned_counts": counts,
               "escape_max_s": float(worst["escape_s"]),
               "escape_uav": str(worst["uav_id"]) if worst["escape_s"] > 0 else "",
               "team_info_old": old, "team_info_new": new,
               "team_info_change": (new - old) / old if old else float("nan")}
        for col, src in _SHARES.items():
            row[col] = float(per_draw[src].all().mean())
        out.append(row)
    return out


# --------------------------------------------------------------------------- the table


def _event_cells(row: dict) -> list[str]:
    cells = []
    for col, _head, fmt in EVENT_COLUMNS:
        value = row[col]
        if col in ("latency_s", "t0_s"):
            text = row[col.replace("_s", "_text")]
            cells.append(f'<td data-col="{col}" data-value="{value!r}">{escape(text)}</td>')
        elif col == "replanned":
            cells.append(f'<td data-col="{col}" data-value="{escape(value)}">'
                         f"{escape(value)}</td>")
        elif col == "escape_max_s" and row["escape_uav"]:
            cells.append(_cell(col, value, fmt + f" ({escape(row['escape_uav'])})"))
        else:
            bad = (f"fewer than {ROBUST_SHARE:.0%} of the draws"
                   if col in _SHARES and value < ROBUST_SHARE else None)
            cells.append(_cell(col, value, fmt, bad))
    return cells


def flown_events_table_html(data: RunData) -> str:
    """One block per study (latest first): a heading row, then one row per event time."""
    studies = flown_studies(data)
    head = "".join(f"<th>{escape(h)}</th>" for _c, h, _f in EVENT_COLUMNS)
    width = len(EVENT_COLUMNS) + 2
    rows = []
    for s in studies:
        kept = s.kept_draws
        tracks = (f"tracks of {len(kept)} draw{'s' * (len(kept) != 1)} kept" if kept
                  else "no tracks kept")
        events = ("events: " + f"fly/{s.name}.events.yaml" if s.schedule is not None
                  else "events document not kept")
        rows.append(f'<tr class="study" data-study="{escape(s.name)}"><th colspan="{width}">'
                    f"{escape(s.name)}: {escape(s.gusts)} gusts, {s.draws} draw"
                    f"{'s' * (s.draws != 1)}, seed {s.seed}, latency {escape(s.latency)}; "
                    f"{tracks}; {escape(events)}"
                    f"</th></tr>")
        for row in event_rows(s, data.uav_ids):
            cells = [f'<td data-col="event" data-value="{row["event"]}">{row["event"]}</td>',
                     f'<td data-col="events" data-value="{escape(row["events"])}">'
                     f'{escape(row["events"])}</td>', *_event_cells(row)]
            rows.append(f'<tr data-study="{escape(s.name)}" data-event="{row["event"]}">'
                        f'{"".join(cells)}</tr>')
    return (f'<table class="flown"><thead><tr><th>event</th><th>what happens</th>{head}'
            f'</tr></thead><tbody>{"".join(rows)}</tbody></table>')


# --------------------------------------------------------------------------- the map


def _regions_at_end(study: FlownStudy, scenario, popup_ids, removed_ids):
    """``(desired, forbidden)`` of the scenario present at the end, pop-ups apart."""
    if study.schedule is not None:
        desired, forbidden = study.schedule.regions_at(scenario, math.inf)
    else:
        desired, forbidden = scenario.regions.desired, scenario.regions.forbidden
    skip = set(popup_ids) | set(removed_ids)
    return (tuple(r for r in desired if r.id not in skip),
            tuple(r for r in forbidden if r.id not in skip))


def _label(ax, region, text, color) -> None:
    """``text`` just under the region's outline."""
    poly = np.asarray(region.polygon)
    ax.annotate(text, (float(region.center[0]), float(poly[:, 1].min())), xytext=(0, -3),
                textcoords="offset points", ha="center", va="top", fontsize=7, color=color,
                weight="bold", zorder=7, bbox={"boxstyle": "round,pad=0.15", "facecolor": "white",
                                "edgecolor": color, "linewidth": 0.6, "alpha": 0.85})


def _draw_changes(ax, popups, removals) -> None:
    for region, kind, at_s in popups:
        color = DR_COLOR if kind == "desired" else FR_COLOR
        ax.add_patch(Polygon(np.asarray(region.polygon), closed=True, facecolor=color,
                             edgecolor=color, alpha=0.5, linewidth=1.8, zorder=1.5))
        _label(ax, region, f"{region.id} +{at_s:g} s", color)
    for ident, kind, at_s, region in removals:
        if region is None:
            continue
        color = DR_COLOR if kind == "desired" else FR_COLOR
        ax.add_patch(Polygon(np.asarray(region.polygon), closed=True, fill=False,
                             edgecolor=color, linestyle=(0, (4, 2)), linewidth=1.4, zorder=1.5))
        _label(ax, region, f"{ident} removed {at_s:g} s", color)


def _draw_study(ax, data: RunData, study: FlownStudy) -> tuple[list, str]:
    """One study's map; returns the plotted point sets (for the limits) and its note."""
    sc = data.scenario
    popups, removals = study.changes(sc)
    base = _regions_at_end(study, sc, [p[0].id for p in popups], [r[0] for r in removals])
    draw_background(ax, data, regions=base)
    _draw_changes(ax, popups, removals)
    colors = data.colors
    shown = []
    for uav_id, p in data.plan_paths().items():
        ax.plot(p["east_ft"], p["north_ft"], color=colors[uav_id], linewidth=PLAN_WIDTH,
                alpha=PLAN_ALPHA, solid_capstyle="round", zorder=2)
        ax.plot(p["east_ft"].iloc[0], p["north_ft"].iloc[0], marker="^", markersize=10,
                color=colors[uav_id], markeredgecolor="black", markeredgewidth=0.7,
                linestyle="none", zorder=6)
        shown.append(p)
    for u in sc.uavs:
        ax.plot(u.final[0], u.final[1], marker="s", markersize=12, markerfacecolor="none",
                markeredgecolor="black", markeredgewidth=1.0, linestyle="none", zorder=6)
    kept = study.kept_draws
    tracks = {}
    if study.tracks is not None:
        for (draw, uav_id), g in study.tracks.groupby(["draw", "uav_id"], observed=True):
            g = g.sort_values("t_s")
            tracks[int(draw), str(uav_id)] = g
            color = colors.get(str(uav_id), "black")
            e, n = g["east_ft"].to_numpy(), g["north_ft"].to_numpy()
            ax.plot(e, n, color=color, linewidth=TRACK_WIDTH, alpha=0.9, zorder=4)
            ax.plot(e[-1], n[-1], marker="s", markersize=5, color=color,
                    markeredgecolor="black", markeredgewidth=0.5, linestyle="none", zorder=6)
            shown.append(g)
    for r in study.replans.itertuples(index=False):
        g = tracks.get((int(r.draw), str(r.uav_id)))
        if g is None:
            continue
        t = g["t_s"].to_numpy()
        if r.t0_s > t[-1] + 1e-6:  # the UAV's mission ended before the switch
            continue
        i = min(int(np.searchsorted(t, r.t0_s - 1e-6)), len(t) - 1)
        e, n = float(g["east_ft"].iloc[i]), float(g["north_ft"].iloc[i])
        color = colors.get(str(r.uav_id), "black")
        ax.plot(e, n, marker="o", markersize=6, linestyle="none", zorder=7,
                markerfacecolor=color if r.replanned else "white", markeredgecolor="black",
                markeredgewidth=0.7)
        if int(r.draw) == kept[0]:
            ax.annotate(str(int(r.event)), (e, n), xytext=(5, 5), textcoords="offset points",
                        fontsize=7, weight="bold", zorder=8)
    map_limits(ax, data, shown)
    drawn = (f"tracks of draw {kept[0]}" if len(kept) == 1 else
             f"tracks of {len(kept)} draws") if kept else "no tracks kept"
    ax.set_title(f"{data.name} as flown: study {study.name}\n{study.gusts} gusts, {drawn} of "
                 f"{study.draws}; numbers: event at its switch t0", fontsize=9)
    note = f"study {study.name}: pop-up outlines not drawn, {study.why_no_events}." \
        if study.schedule is None and any("add " in w for w in study.what().values()) else ""
    return shown, note


def _legend(fig, data: RunData) -> None:
    handles = [Line2D([], [], color=c, linewidth=2, label=u) for u, c in data.colors.items()]
    handles += [
        Line2D([], [], color="grey", linewidth=PLAN_WIDTH, alpha=PLAN_ALPHA,
               label="planned (final plan)"),
        Line2D([], [], color="grey", linewidth=TRACK_WIDTH, label="flown (each kept draw)"),
        Line2D([], [], color="grey", marker="o", markeredgecolor="black", linestyle="none",
               label="switch t0: re-planned"),
        Line2D([], [], color="white", marker="o", markeredgecolor="black", linestyle="none",
               label="switch t0: plan kept"),
        Line2D([], [], color="grey", marker="^", markeredgecolor="black", linestyle="none",
               label="start"),
        Line2D([], [], color="grey", marker="s", markeredgecolor="black", markersize=5,
               linestyle="none", label="end of track"),
        Line2D([], [], color="black", marker="s", markerfacecolor="none", linestyle="none",
               label="final point"),
        Patch(facecolor=FR_COLOR, alpha=0.5, edgecolor=FR_COLOR, label="pop-up FR (+at_s)"),
        Patch(facecolor=DR_COLOR, alpha=0.5, edgecolor=DR_COLOR, label="pop-up DR (+at_s)"),
        Patch(fill=False, edgecolor="dimgrey", linestyle=(0, (4, 2)), label="removed"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=5, fontsize=7)


def flown_map(data: RunData):
    """The mission as flown: per study (latest first, at most :data:`MAX_MAPS`), one map.

    Raises
    ------
    Unavailable
        Without a scenario, or without a study whose tracks were kept.
    """
    if data.scenario is None:
        raise Unavailable("no scenario to draw the regions")
    studies = [s for s in flown_studies(data) if s.tracks is not None]
    if not studies:
        raise Unavailable("no study kept its tracks (`uavplan fly --tracks 0`)")
    drawn = studies[:MAX_MAPS]
    fig = new_figure(8.2, 7.9 * len(drawn) + 0.8)
    fig.get_layout_engine().set(w_pad=0.1)  # stacked equal-aspect maps: keep the y labels in
    axes = fig.subplots(len(drawn), 1, squeeze=False)[:, 0]
    notes = []
    for ax, study in zip(axes, drawn, strict=True):
        _shown, note = _draw_study(ax, data, study)
        if note:
            notes.append(note)
    _legend(fig, data)
    if len(studies) > len(drawn):
        rest = ", ".join(s.name for s in studies[len(drawn):])
        notes.append(f"Not drawn (older studies with tracks): {rest}; their events are in the "
                     "table below.")
    return fig, " ".join(notes)
