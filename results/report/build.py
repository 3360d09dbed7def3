"""Assembling a report: every part in page order, each drawn if the run allows it.

:data:`PARTS` lists the page: tables (HTML fragments from :mod:`results.report.tables`) and
figures (saved as ``<key>.png`` and embedded). A part whose inputs are missing raises
:class:`~results.report.data.Unavailable`; the page then says why instead of showing it, and
the missing pieces are listed at the top.
"""

from __future__ import annotations

import importlib
import logging
import time
from pathlib import Path

from results.report.data import RunData, Unavailable, load_run
from results.schemas import LATER_TABLES

__all__ = ["PARTS", "Part", "build"]

_log = logging.getLogger(__name__)
#: Tables a finished run need not have (written by later commands): no note when missing.
_OPTIONAL = LATER_TABLES


class Part:
    """One part of the page.

    Parameters
    ----------
    key : str
        Anchor on the page; a figure is saved as ``<key>.png``.
    title, caption : str
    ref : str
        ``"module:function"`` in :mod:`results.report`; the function takes a
        :class:`~results.report.data.RunData` and returns an HTML table (``kind == "table"``)
        or ``(figure, note)`` (``kind == "figure"``).
    kind : str
        ``"table"`` or ``"figure"``.
    needs : tuple of str
        Tables written by a later command (:data:`results.schemas.LATER_TABLES`) without
        which the part is left off the page altogether (no section, no note).
    """

    def __init__(self, key: str, title: str, caption: str, ref: str, kind: str,
                 needs: tuple[str, ...] = ()):
        self.key, self.title, self.caption, self.ref, self.kind = key, title, caption, ref, kind
        self.needs = tuple(needs)

    def function(self):
        """The function drawing the part."""
        module, name = self.ref.split(":")
        return getattr(importlib.import_module(f"results.report.{module}"), name)


PARTS: tuple[Part, ...] = (
    Part("summary", "Summary per UAV and team",
         "From the `summary` table: stages seed, survey (the survey grid, SPEC §11) and "
         "final; info bound = the most the UAV could image in its time (SPEC §11). Red cells "
         "fail a tolerance of a good plan (0 s in FRs and "
         "outside the ROI, final error ≤ 200 ft horizontally and ≤ 100 ft in altitude, every "
         "assigned DR visited, never below the minimum AGL); hover for the reason.",
         "tables:summary_table_html", "table"),
    Part("changes", "What the final stage changed",
         "Final minus seed, and final minus the survey grid (what an operator would fly "
         "without the planner, SPEC §11), per UAV and team; green is better, red worse.",
         "tables:change_table_html", "table"),
    Part("map2d", "Plan map",
         "The plan of every UAV over the terrain (hillshade): DRs blue, FRs red, start ▲, "
         "end of path ■, final point □, numbers = DR visiting order from the mTSP; the faint "
         "dashed line of the same colour is the UAV's seed path, so what the final stage "
         "changed shows (paper Figs. 19, 23, 26, 29, 31).",
         "maps:plan_map", "figure"),
    Part("assignment", "DR assignment (mTSP)",
         "Each UAV's route start → DRs → final along the FR-avoiding polylines of the "
         "`distances` table; legend: DR count and route length (paper Figs. 28, 35).",
         "maps:assignment_map", "figure"),
    Part("map3d", "3D view",
         "The plan over the terrain (subsampled), region outlines on the ground datum "
         "(paper Figs. 21, 27, 37).",
         "maps:plan_map_3d", "figure"),
    Part("time_profiles", "Altitude and airspeed",
         "Altitude, its command, the terrain under the UAV and the minimum AGL; airspeed and "
         "its command; time inside DRs shaded blue and inside FRs red (paper Fig. 22).",
         "profiles:time_profiles", "figure"),
    Part("east_altitude", "East–altitude profile",
         "Altitude and the terrain under the path against east; samples inside an FR in red "
         "(paper Fig. 21).",
         "profiles:east_altitude_profiles", "figure"),
    Part("coverage", "Collected resolution",
         "Team map of the best resolution value (ring weight / AGL) of every DR cell, "
         "rasterized from the path samples once per second with the sensor's three nested "
         "heading-aligned footprints (no re-flight).",
         "coverage:coverage_figure", "figure"),
    Part("ledger", "Seconds ledger",
         "From the `summary` table's `ledger_*_s` columns (SPEC §15): each second of each "
         "UAV's mission in one class — over DR area nobody had imaged yet at that value, over "
         "DR area already imaged (by itself or a team-mate), turning faster than half the "
         "maximum turn rate, transit toward the next DR or the final point, other (away from "
         "the goal, near the final point, after the path's end); labels are shares of the "
         "mission.",
         "ledger:ledger_figure", "figure"),
    Part("robustness", "Robustness in gusts",
         "From the `robustness` table (`uavplan robustness`): the final plan re-flown under "
         "Dryden gust realisations (MIL-F-8785C) in a mean wind; per UAV and team, the share "
         "of draws keeping every tolerance (red below 95 %) and each on its own, the 5th "
         "percentile and median of the information, the worst signed FR clearance (< 0: "
         "inside an FR) and the 95th percentiles of the final errors.",
         "robustness:robustness_table_html", "table"),
    Part("flown", "Mission as flown",
         "From the `executed` and `replans` tables (`uavplan fly`), per study, latest first: "
         "each UAV's planned path (the final plan, faint and wide) and its executed tracks "
         "of the kept draws over it (thin); on each track a dot at every event time's switch "
         "t0 (the executed state the new plan is flown from; filled: the UAV re-planned, "
         "hollow: it kept its plan), numbered by event; the regions as they are at the end "
         "of the mission, pop-up DRs and FRs with their at_s, removed ones dashed.",
         "flown:flown_map", "figure", needs=("executed", "replans")),
    Part("flown_events", "Mission as flown: the events",
         "From the `replans` table, per study (latest first) and event time, over the "
         "draws: the switch t0 = at_s + latency; the team's re-plan wall time; the UAVs "
         "re-planned (in how many draws); the longest escape from a pop-up FR; the share of "
         "draws whose every UAV keeps every tolerance from at_s on against the regions "
         "then (red below 95 %), and each tolerance on its own; the team's information "
         "(median) flying the old plan's rest against the new plan.",
         "flown:flown_events_table_html", "table", needs=("replans",)),
    Part("convergence", "Convergence",
         "Best (solid) and mean (dashed) fitness per island under the island's own weights, "
         "and the reference best (base weights, comparable across islands); stages end to "
         "end, dotted lines at migration epochs.",
         "convergence:convergence_figure", "figure"),
    Part("operator_table", "Operator use",
         "From the `operators` table: applications (children the operator changed) and "
         "improved (of those, children that beat their parent), summed over UAVs, islands "
         "and generations.",
         "tables:operators_table_html", "table"),
    Part("operators", "Operator use (chart)",
         "The table above as bars; label: improved fraction.",
         "tables:operator_figure", "figure"),
)


def _attempt(part: Part, data: RunData):
    """``(result, why)``: the part's output, or ``None`` and why it is not there."""
    try:
        return part.function()(data), ""
    except Unavailable as exc:
        return None, str(exc)
    except Exception as exc:  # one broken part must not cost the whole page
        _log.exception("report part %s failed", part.key)
        return None, f"failed ({type(exc).__name__}: {exc})"


def _missing_note(what: str, why: str) -> str:
    return f"{what}: {why}" if what in ("scenario", "terrain") else f"table `{what}`: {why}"


def build(run_dir, out=None) -> Path:
    """:func:`results.report.build_report` (see there)."""
    import matplotlib

    matplotlib.use("Agg")
    from results.report.html import Section, render_page
    from results.report.plotting import save_png
    from results.report.tables import run_facts_html
    from results.writer import atomic_write_bytes

    t0 = time.perf_counter()
    data = load_run(run_dir)
    out = Path(out) if out is not None else data.run_dir / "report"
    out.mkdir(parents=True, exist_ok=True)
    notes = []
    status = data.info.get("status", "unknown")
    if status != "done":
        notes.append(f"run status is {status!r}: the run has not finished, or it failed.")
    stages = data.path_stages
    if "final" not in stages:
        notes.append(f"no final stage yet: the maps and profiles show the {data.plan_stage} "
                     "paths." if stages else "no final stage yet, and no paths of any stage.")
    notes += [_missing_note(k, v) for k, v in data.missing.items() if k not in _OPTIONAL]
    sections = []
    for part in PARTS:
        png = out / f"{part.key}.png"
        if any(data.table(t) is None for t in part.needs):  # left off the page
            png.unlink(missing_ok=True)
            continue
        result, why = _attempt(part, data)
        if result is None:
            if part.kind == "figure":
                png.unlink(missing_ok=True)  # no stale figure from an earlier report
            if part.key not in ("changes", *_OPTIONAL):  # said above, or optional
                notes.append(f"{part.title}: not shown, {why}.")
            sections.append(Section(part.key, part.title, part.caption, skipped=why))
        elif part.kind == "table":
            sections.append(Section(part.key, part.title, part.caption,
                                         table_html=result))
        else:
            fig, note = result
            save_png(fig, png)
            sections.append(Section(part.key, part.title, part.caption, png=png,
                                         note=note))
    sections.append(Section("run", "Run", "", table_html=run_facts_html(data)))
    meta = (f"{data.run_dir} · status {status} · seed {data.info.get('seed', '?')} · "
            f"budget {data.info.get('budget') or 'file settings'} · stages with paths: "
            f"{', '.join(stages) or 'none'} · built in {time.perf_counter() - t0:.1f} s")
    page = render_page(f"uavplan report: {data.name}", meta, list(dict.fromkeys(notes)),
                            sections)
    path = out / "report.html"
    atomic_write_bytes(path, page.encode("utf-8"))
    return path
