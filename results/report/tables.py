"""The report's tables: summary per UAV and team, seed → final changes, operator use, run facts.

Tables are HTML fragments. Every number cell carries its exact value in ``data-value`` (the
text is rounded for reading), its column in ``data-col``, and every row its ``data-stage``
and ``data-uav``, so a test or a script can read the page back without parsing the text.
Cells that fail a tolerance of a good plan (SPEC §7: 0 s in FRs and outside the ROI, final
error within 200 ft horizontally and 100 ft in altitude, every assigned DR visited, never
below the minimum AGL) get the class ``bad``.
"""

from __future__ import annotations

import math
from html import escape

import numpy as np
import pandas as pd

from results.report.data import RunData, Unavailable, ordered_stages
from results.report.plotting import new_figure

__all__ = [
    "SUMMARY_COLUMNS",
    "change_table_html",
    "operator_figure",
    "operator_use",
    "operators_table_html",
    "run_facts_html",
    "summary_table_html",
]

#: ``(column, heading, format)`` of the summary table, after stage and UAV.
SUMMARY_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("info", "info CI (ft)", "{:,.1f}"),
    ("info_bound", "info bound (ft)", "{:,.0f}"),
    ("over_dr_s", "over DRs (s)", "{:,.0f}"),
    ("over_new_dr_s", "over new DR area (s)", "{:,.0f}"),
    ("dr_visited", "DRs visited / assigned", "{:d}"),
    ("forbidden_s", "in FRs (s)", "{:.1f}"),
    ("outside_roi_s", "outside ROI (s)", "{:.1f}"),
    ("final_error_ft", "final error, horizontal (ft)", "{:,.1f}"),
    ("final_alt_error_ft", "final error, altitude (ft)", "{:,.1f}"),
    ("min_agl_ft", "min AGL (ft)", "{:,.1f}"),
    ("energy_ft_lbf", "energy (ft·lbf)", "{:,.0f}"),
    ("path_length_ft", "path length (ft)", "{:,.1f}"),
    ("mission_time_s", "mission time (s)", "{:,.1f}"),
    ("fitness_ref", "fitness, base weights", "{:,.1f}"),
)


def _fmt(value, fmt: str) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    try:
        return fmt.format(value)
    except (ValueError, TypeError):
        return escape(str(value))


def _cell(col: str, value, fmt: str, bad: str | None = None, extra: str = "") -> str:
    exact = "" if value is None else repr(float(value)) if isinstance(
        value, float | np.floating) else str(value)
    cls = ' class="bad"' if bad else ""
    title = f' title="{escape(bad)}"' if bad else ""
    return (f'<td data-col="{col}" data-value="{escape(exact)}"{extra}{cls}{title}>'
            f"{_fmt(value, fmt)}</td>")


def _tolerances():
    from planning.objective.task import Tolerances

    return Tolerances()


def _failures(row, min_agl_ft: float | None) -> dict[str, str]:
    """Which cells of a summary row fail a tolerance of a good plan, and why."""
    tol = _tolerances()
    out = {}
    if row.forbidden_s > 0:
        out["forbidden_s"] = "flies inside an FR"
    if row.outside_roi_s > 0:
        out["outside_roi_s"] = "flies outside the region of interest"
    if row.final_error_ft > tol.final_horizontal_ft:
        out["final_error_ft"] = f"more than {tol.final_horizontal_ft:g} ft from the final point"
    if row.final_alt_error_ft > tol.final_alt_ft:
        out["final_alt_error_ft"] = f"more than {tol.final_alt_ft:g} ft off the final altitude"
    if row.dr_visited < row.dr_assigned:
        out["dr_visited"] = "misses an assigned DR"
    if min_agl_ft is not None and row.min_agl_ft < min_agl_ft:
        out["min_agl_ft"] = f"below the minimum AGL ({min_agl_ft:g} ft)"
    return out


def _stage_sorted(df: pd.DataFrame, uav_order: list[str]) -> pd.DataFrame:
    stages = {s: k for k, s in enumerate(ordered_stages(df["stage"].unique()))}
    uavs = {u: k for k, u in enumerate([*uav_order, "team"])}
    key = df["stage"].map(stages) * 10_000 + df["uav_id"].map(
        lambda u: uavs.get(u, len(uavs)))
    return df.assign(_key=key.to_numpy()).sort_values(["_key", "uav_id"]).drop(columns="_key")


def summary_table_html(data: RunData) -> str:
    """The ``summary`` table, one row per stage and UAV plus the team rows."""
    (summary,) = data.require("summary")
    min_agl = data.scenario.aircraft.min_agl_ft if data.scenario is not None else None
    head = "".join(f"<th>{escape(h)}</th>" for _, h, _ in SUMMARY_COLUMNS)
    rows = []
    for r in _stage_sorted(summary, data.uav_ids).itertuples(index=False):
        bad = _failures(r, min_agl)
        cells = [f"<td>{escape(str(r.stage))}</td>", f"<th>{escape(str(r.uav_id))}</th>"]
        for col, _, fmt in SUMMARY_COLUMNS:
            if col == "dr_visited":
                text = f"{int(r.dr_visited)} / {int(r.dr_assigned)}"
                cls = ' class="bad"' if col in bad else ""
                title = f' title="{escape(bad[col])}"' if col in bad else ""
                cells.append(f'<td data-col="dr_visited" data-value="{int(r.dr_visited)}" '
                             f'data-assigned="{int(r.dr_assigned)}"{cls}{title}>{text}</td>')
            else:
                cells.append(_cell(col, getattr(r, col), fmt, bad.get(col)))
        team = ' class="team"' if r.uav_id == "team" else ""
        rows.append(f'<tr data-stage="{escape(str(r.stage))}" '
                    f'data-uav="{escape(str(r.uav_id))}"{team}>{"".join(cells)}</tr>')
    return (f'<table class="summary"><thead><tr><th>stage</th><th>UAV</th>{head}</tr></thead>'
            f'<tbody>{"".join(rows)}</tbody></table>')


#: Columns of the seed → final comparison and whether higher is better.
_CHANGES: tuple[tuple[str, str, bool], ...] = (
    ("info", "info CI (ft)", True),
    ("dr_visited", "DRs visited", True),
    ("forbidden_s", "in FRs (s)", False),
    ("outside_roi_s", "outside ROI (s)", False),
    ("final_error_ft", "final error, horizontal (ft)", False),
    ("final_alt_error_ft", "final error, altitude (ft)", False),
    ("energy_ft_lbf", "energy (ft·lbf)", False),
    ("fitness_ref", "fitness, base weights", True),
)


def change_table_html(data: RunData) -> str:
    """What the final stage changed: final minus seed and final minus survey, per UAV and team.

    The survey grid (SPEC §11) is what an operator would fly without the planner: the second
    block says what the plan adds to it.
    """
    (summary,) = data.require("summary")
    stages = set(summary["stage"])
    if "final" not in stages:
        raise Unavailable("no final stage yet" if stages & {"seed", "survey"}
                          else "no seed stage")
    final = summary[summary["stage"] == "final"].set_index("uav_id")
    head = "".join(f"<th>{escape(h)}</th>" for _, h, _ in _CHANGES)
    rows = []
    for base_stage in ("seed", "survey"):
        if base_stage not in stages:
            continue
        base = summary[summary["stage"] == base_stage].set_index("uav_id")
        for uav_id in [u for u in [*data.uav_ids, "team"] if u in base.index
                       and u in final.index]:
            cells = [f"<td>final − {base_stage}</td>", f"<th>{escape(uav_id)}</th>"]
            for col, _, higher in _CHANGES:
                d = float(final.at[uav_id, col]) - float(base.at[uav_id, col])
                if abs(d) < 0.05:  # nothing that shows at the table's precision
                    cls, text = "", "0.0"
                else:
                    cls = ' class="better"' if (d > 0) == higher else ' class="worse"'
                    text = f"{d:+,.1f}"
                cells.append(f'<td data-col="{col}" data-value="{d!r}"{cls}>{text}</td>')
            rows.append(f'<tr data-base="{base_stage}" data-uav="{escape(uav_id)}">'
                        f'{"".join(cells)}</tr>')
    return (f'<table class="changes"><thead><tr><th>against</th><th>UAV</th>{head}</tr>'
            f'</thead><tbody>{"".join(rows)}</tbody></table>')


def operator_use(data: RunData) -> pd.DataFrame:
    """Operator use per stage and operator: applications, improved and the improved fraction.

    Returns
    -------
    pandas.DataFrame
        Columns ``stage``, ``operator``, ``applications``, ``improved``, ``improved_fraction``
        (NaN for an operator never applied); stages in run order, then by applications.
    """
    (ops,) = data.require("operators")
    agg = (ops.groupby(["stage", "operator"], observed=True)[["applications", "improved"]]
           .sum().reset_index())
    apps = agg["applications"].to_numpy(dtype=float)
    agg["improved_fraction"] = np.divide(agg["improved"].to_numpy(dtype=float), apps,
                                         out=np.full(len(agg), np.nan), where=apps > 0)
    order = {s: k for k, s in enumerate(ordered_stages(agg["stage"].unique()))}
    agg = agg.assign(_s=agg["stage"].map(order)).sort_values(
        ["_s", "applications", "operator"], ascending=[True, False, True])
    return agg.drop(columns="_s").reset_index(drop=True)


def operators_table_html(data: RunData) -> str:
    """:func:`operator_use` as an HTML table."""
    use = operator_use(data)
    rows = []
    for r in use.itertuples(index=False):
        frac = r.improved_fraction
        cells = [f"<td>{escape(str(r.stage))}</td>", f"<th>{escape(str(r.operator))}</th>",
                 _cell("applications", int(r.applications), "{:,d}"),
                 _cell("improved", int(r.improved), "{:,d}"),
                 _cell("improved_fraction", None if np.isnan(frac) else float(frac),
                       "{:.1%}")]
        rows.append(f'<tr data-stage="{escape(str(r.stage))}" '
                    f'data-operator="{escape(str(r.operator))}">{"".join(cells)}</tr>')
    return ('<table class="operators"><thead><tr><th>stage</th><th>operator</th>'
            "<th>applications</th><th>improved</th><th>improved fraction</th></tr></thead>"
            f'<tbody>{"".join(rows)}</tbody></table>')


def operator_figure(data: RunData):
    """Bar chart of :func:`operator_use`: applications and improved children per operator."""
    use = operator_use(data)
    stages = ordered_stages(use["stage"].unique())
    height = max(2.8, 0.32 * use.groupby("stage").size().max() + 1.8)
    fig = new_figure(5.0 * len(stages) + 1.0, height)
    axes = fig.subplots(1, len(stages), squeeze=False)[0]
    for stage, ax in zip(stages, axes, strict=True):
        u = use[use["stage"] == stage].iloc[::-1]
        y = np.arange(len(u))
        ax.barh(y, u["applications"], color="#c6dbef", edgecolor="#6baed6",
                label="applications")
        ax.barh(y, u["improved"], height=0.5, color="#2171b5", label="improved the child")
        for k, (a, f) in enumerate(zip(u["applications"], u["improved_fraction"],
                                       strict=True)):
            if np.isfinite(f):
                ax.annotate(f" {f:.0%}", (a, k), va="center", fontsize=7)
        ax.set_yticks(y, u["operator"], fontsize=8)
        ax.set_xlabel("children (all UAVs, islands, generations)")
        ax.set_title(f"{stage} stage", fontsize=9, loc="left")
        ax.margins(x=0.15)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=2, fontsize=7)
    fig.suptitle(f"{data.name}: operator use (label: improved fraction)", fontsize=10)
    return fig, ""


def run_facts_html(data: RunData) -> str:
    """A key–value table of ``run.json``: status, seed, budget, times, timings, runtime."""
    info = data.info
    sc = info.get("scenario") or {}
    facts: list[tuple[str, str]] = [
        ("scenario", f"{sc.get('name', '?')} (sha256 {str(sc.get('sha256', '?'))[:12]}…)"),
        ("status", str(info.get("status", "?"))),
        ("seed", str(info.get("seed", "?"))),
        ("budget", str(info.get("budget") or "file settings")),
        ("created (UTC)", str(info.get("created_utc", "?"))),
        ("finished (UTC)", str(info.get("finished_utc") or "not finished")),
        ("run directory", str(data.run_dir)),
    ]
    if info.get("error"):
        facts.append(("error", str(info["error"])))
    timings = info.get("timings") or {}
    if timings:
        facts.append(("timings", ", ".join(
            f"{k.removesuffix('_s')} {v:.1f} s" for k, v in timings.items()
            if isinstance(v, int | float))))
    runtime = info.get("runtime") or {}
    if runtime.get("evaluators"):
        facts.append(("evaluators", str(runtime["evaluators"])))
    for stage in ordered_stages(k for k, v in runtime.items() if isinstance(v, dict)):
        r = runtime[stage]
        if "evaluations" in r:
            facts.append((f"{stage} stage", f"{int(r['evaluations']):,d} evaluations in "
                          f"{float(r.get('wall_s', 0.0)):.1f} s "
                          f"({float(r.get('evals_per_s', 0.0)):.1f}/s)"))
    rows = "".join(f"<tr><th>{escape(k)}</th><td>{escape(v)}</td></tr>" for k, v in facts)
    return f'<table class="facts"><tbody>{rows}</tbody></table>'
