"""A finished run, read back for the export: scenario, world, final paths, summary rows.

:func:`read_plan` is what every export format and the check start from. It reads the run
directory (``run.json``, the run's scenario copy, ``tables/paths``, ``tables/summary``,
``tables/assignment``; docs/tables.md) and rebuilds the scenario's arrays, so the export works
in the local frame of the plan and the check scores a flight exactly as the planner does
(:mod:`results.export.check`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import pandas as pd

__all__ = ["ExportError", "RunPlan", "read_plan"]

#: The stages whose paths are a plan, in order of preference: the final GA's (SPEC §9), else
#: the survey grid's of a ``uavplan run --planner survey`` run (SPEC §11).
PLAN_STAGES = ("final", "survey")


class ExportError(ValueError):
    """A run cannot be exported as asked (bad input: exit status 2)."""


@dataclass(frozen=True, eq=False)
class RunPlan:
    """What the export needs of a run.

    Attributes
    ----------
    run_dir : pathlib.Path
    info : dict
        ``run.json``.
    scenario : planning.world.scenario.Scenario
        The run's scenario (the resolved copy: the run's budget and seed applied).
    paths : dict of str to pandas.DataFrame
        The planned path of each UAV (0.1 s samples, ``tables/paths`` columns), scenario order.
    summary : dict of str to dict
        The plan stage's ``summary`` row of each UAV.
    dr_orders : dict of str to list of str
        Each UAV's assigned DRs in visiting order (``tables/assignment``).
    stage : str
        The stage the plan comes from: ``final``, or ``survey`` for a survey-only run.
    """

    run_dir: Path
    info: dict
    scenario: object
    paths: dict
    summary: dict
    dr_orders: dict
    stage: str = "final"

    @cached_property
    def arrays(self):
        """The scenario's :class:`~planning.world.arrays.ScenarioArrays` (built on first use)."""
        from planning.world.arrays import build_scenario_arrays

        return build_scenario_arrays(self.scenario)

    @cached_property
    def terrain(self):
        """The scenario's :class:`~planning.world.terrain.Terrain` (the arrays' heights)."""
        from planning.world.terrain import Terrain

        return Terrain(self.arrays.heights_ft, self.arrays.cell_ft)

    @property
    def uav_ids(self) -> list[str]:
        """UAVs with a final path, in scenario order."""
        return list(self.paths)


def read_plan(run_dir) -> RunPlan:
    """Read a finished run for the export (module docstring).

    Raises
    ------
    ExportError
        If the folder is not a run directory, the run has no plan yet (no ``final`` or
        ``survey`` paths), or its scenario copy no longer loads.
    """
    from planning.world.scenario import ScenarioError
    from results.loader import load
    from results.runinfo import read_run_json, resolve_run_dir
    from scenarios.loader import load_scenario

    run_dir = resolve_run_dir(run_dir)
    if not (run_dir / "run.json").is_file():
        raise ExportError(f"{run_dir}: not a run directory (no run.json)")
    info = read_run_json(run_dir)
    source = run_dir / "scenario.resolved.yaml"
    if not source.is_file():
        source = run_dir / "scenario.yaml"
    try:
        scenario = load_scenario(source, check_environment=False)
    except ScenarioError as exc:
        raise ExportError(f"{source}: the run's scenario does not load: "
                          + "; ".join(exc.problems[:3])) from None
    try:
        paths = load(run_dir, "paths")
        summary = load(run_dir, "summary")
        assignment = load(run_dir, "assignment")
    except FileNotFoundError as exc:
        raise ExportError(f"{run_dir}: the run has no plan to export yet ({exc})") from None
    present = set(paths["stage"].astype(str))
    stage = next((s for s in PLAN_STAGES if s in present), None)
    if stage is None:
        raise ExportError(f"{run_dir}: no final paths in tables/paths (is the run finished?)")
    final = paths[paths["stage"] == stage]
    by_uav = {}
    for u in scenario.uavs:
        p = final[final["uav_id"] == u.id].sort_values("t_s").reset_index(drop=True)
        if len(p) >= 2:
            by_uav[u.id] = p
    if not by_uav:
        raise ExportError(f"{run_dir}: no final paths in tables/paths (is the run finished?)")
    rows = summary[summary["stage"] == stage].set_index("uav_id")
    orders = {r.uav_id: [str(d) for d in np.asarray(r.dr_order)]
              for r in assignment.itertuples()}
    return RunPlan(run_dir=run_dir, info=info, scenario=scenario, paths=by_uav,
                   summary={u: _plain_row(rows.loc[u]) for u in by_uav if u in rows.index},
                   dr_orders={u: orders.get(u, []) for u in by_uav}, stage=stage)


def _plain_row(row: pd.Series) -> dict:
    return {k: (v.item() if hasattr(v, "item") else v) for k, v in row.items()}
