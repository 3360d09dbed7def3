"""The seconds ledger in the report (SPEC §15): where each UAV's mission time goes.

A stacked horizontal bar per UAV (and the team) of every stage, from the ``summary`` table's
``ledger_*_s`` columns (:mod:`planning.objective.ledger`): over new DR area, over DR area
already imaged, turning, transit between DRs, other; labelled with each class's share. The
note lists per DR the information gathered against its cap (``dr_ledger``).
"""

from __future__ import annotations

import numpy as np

from results.report.data import RunData, Unavailable, ordered_stages
from results.report.plotting import new_figure
from results.schemas import LEDGER_COLUMNS, TEAM_ID

__all__ = ["LEDGER_LABELS", "ledger_figure"]

#: Label and colour of each class, in :data:`results.schemas.LEDGER_COLUMNS` order.
LEDGER_LABELS: tuple[tuple[str, str], ...] = (
    ("over new DR area", "#2ca02c"),
    ("over DR area already imaged", "#98df8a"),
    ("turning", "#ff7f0e"),
    ("transit between DRs", "#1f77b4"),
    ("other", "#c7c7c7"),
)


def _bars(summary, stage: str, uav_ids) -> tuple[list[str], np.ndarray]:
    """``(labels, (n, 5) seconds)`` of one stage's UAVs then the team."""
    rows = summary[summary["stage"] == stage].set_index("uav_id")
    ids = [u for u in [*uav_ids, TEAM_ID] if u in rows.index]
    return ids, rows.loc[ids, list(LEDGER_COLUMNS)].to_numpy(dtype=float)


def _draw_stage(ax, stage: str, ids: list[str], seconds: np.ndarray) -> None:
    """One stage's stacked bars; shares of 6 % and more written on their segment."""
    left = np.zeros(len(ids))
    total = seconds.sum(axis=1)
    y = np.arange(len(ids))
    for k, (label, color) in enumerate(LEDGER_LABELS):
        ax.barh(y, seconds[:, k], left=left, color=color, label=label, edgecolor="white")
        for j, (x0, w) in enumerate(zip(left, seconds[:, k], strict=True)):
            if total[j] > 0 and w / total[j] >= 0.06:
                ax.text(x0 + w / 2, y[j], f"{w / total[j]:.0%}", ha="center", va="center",
                        fontsize=7)
        left += seconds[:, k]
    ax.set_yticks(y, ids)
    ax.invert_yaxis()
    ax.set_title(stage, fontsize=9, loc="left")
    ax.set_xlabel("seconds (team: all UAVs added)", fontsize=8)
    ax.tick_params(labelsize=7)


def _dr_note(data: RunData, stage: str) -> str:
    """``DR1 812 / 1,430 (57 %); …`` from the ``dr_ledger`` rows of ``stage``, or ``""``."""
    dr = data.table("dr_ledger")
    if dr is None:
        return ""
    rows = dr[dr["stage"] == stage]
    parts = [f"{r.dr_id} {r.info:,.0f} / {r.cap:,.0f} ({r.share:.0%})"
             for r in rows.itertuples(index=False)]
    return f"Information against its cap per DR ({stage}): " + "; ".join(parts) + "." if parts \
        else ""


def ledger_figure(data: RunData):
    """The seconds ledger: a stacked bar per UAV and stage, and the per-DR caps as the note.

    Raises
    ------
    Unavailable
        Without a ``summary`` table, or one written before the ledger existed.
    """
    (summary,) = data.require("summary")
    if summary[list(LEDGER_COLUMNS)].isna().all().all():
        raise Unavailable("the `summary` table has no seconds ledger (a run from before it)")
    stages = ordered_stages(summary["stage"].unique())
    per_stage = [(stage, *_bars(summary, stage, data.uav_ids)) for stage in stages]
    height = sum(0.35 * len(ids) + 0.6 for _, ids, _ in per_stage) + 0.8
    fig = new_figure(8.0, height)
    axes = fig.subplots(len(stages), 1, squeeze=False,
                        height_ratios=[len(ids) for _, ids, _ in per_stage])[:, 0]
    for ax, (stage, ids, seconds) in zip(axes, per_stage, strict=True):
        _draw_stage(ax, stage, ids, seconds)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=7)
    fig.suptitle(f"{data.name}: where the mission's seconds go", fontsize=10)
    return fig, _dr_note(data, data.plan_stage or stages[-1])
