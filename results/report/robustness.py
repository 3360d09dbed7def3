"""The report's robustness table: the plan re-flown in gusts (``uavplan robustness``, SPEC §13).

One block of rows per study (gust level, draws, mean wind), one row per UAV and the team, from
the ``robustness`` table. Shares below 95 % of draws keeping every tolerance get the class
``bad``; numbers carry their exact value in ``data-value`` as in the other tables.
"""

from __future__ import annotations

from html import escape

from results.report.data import RunData, Unavailable
from results.report.tables import _cell

__all__ = ["ROBUSTNESS_COLUMNS", "ROBUST_SHARE", "robustness_table_html"]

#: A plan counts as robust when at least this share of the draws keeps every tolerance.
ROBUST_SHARE = 0.95

#: ``(column, heading, format)`` after the study and UAV columns.
ROBUSTNESS_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("share_ok", "every tolerance kept", "{:.1%}"),
    ("share_fr_free", "no FR / ROI exit", "{:.1%}"),
    ("share_final_ok", "final point within tolerance", "{:.1%}"),
    ("share_dr_visited", "every DR visited", "{:.1%}"),
    ("share_agl_ok", "above min AGL", "{:.1%}"),
    ("info_p05", "info CI, 5th percentile (ft)", "{:,.1f}"),
    ("info_median", "info CI, median (ft)", "{:,.1f}"),
    ("fr_clearance_min_ft", "FR clearance, worst (ft)", "{:,.0f}"),
    ("final_error_p95_ft", "final error, 95th pct (ft)", "{:,.0f}"),
    ("final_alt_error_p95_ft", "final alt error, 95th pct (ft)", "{:,.0f}"),
)


def robustness_table_html(data: RunData) -> str:
    """The ``robustness`` table, studies in key order, UAVs in scenario order, team last."""
    try:
        (rob,) = data.require("robustness")
    except Unavailable:
        raise Unavailable("no `robustness` table: run `uavplan robustness RUN_DIR` "
                          "to re-fly the plan in gusts") from None
    order = {u: k for k, u in enumerate([*data.uav_ids, "team"])}
    rob = rob.assign(_uav=rob["uav_id"].map(lambda u: order.get(u, len(order))))
    rob = rob.sort_values(["gusts", "draws", "wind_east_fps", "wind_north_fps", "_uav"])
    head = "".join(f"<th>{escape(h)}</th>" for _, h, _ in ROBUSTNESS_COLUMNS)
    rows = []
    for r in rob.itertuples(index=False):
        study = (f"{r.draws} × {escape(str(r.gusts))}, wind ({r.wind_east_fps:g}, "
                 f"{r.wind_north_fps:g}) ft/s")
        if (r.wind_east_fps, r.wind_north_fps) != (r.plan_wind_east_fps, r.plan_wind_north_fps):
            study += f"; planned for ({r.plan_wind_east_fps:g}, {r.plan_wind_north_fps:g})"
        cells = [f"<td>{study}</td>", f"<th>{escape(str(r.uav_id))}</th>"]
        for col, _, fmt in ROBUSTNESS_COLUMNS:
            value = getattr(r, col)
            bad = (f"fewer than {ROBUST_SHARE:.0%} of the draws"
                   if col == "share_ok" and value < ROBUST_SHARE else
                   "the track entered an FR" if col == "fr_clearance_min_ft" and value < 0
                   else None)
            cells.append(_cell(col, value, fmt, bad))
        team = ' class="team"' if r.uav_id == "team" else ""
        rows.append(f'<tr data-gusts="{escape(str(r.gusts))}" data-draws="{int(r.draws)}" '
                    f'data-uav="{escape(str(r.uav_id))}"{team}>{"".join(cells)}</tr>')
    return (f'<table class="robustness"><thead><tr><th>study</th><th>UAV</th>{head}</tr>'
            f'</thead><tbody>{"".join(rows)}</tbody></table>')
