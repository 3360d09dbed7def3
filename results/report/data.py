"""What a run directory holds, loaded once for every part of the report.

A report must work on a *partial* run (a run killed early, a run that only reached the seed
stage): :func:`load_run` reads ``run.json`` (the one file a run directory must have), the
scenario copy and every result table that exists, and records what is missing and why in
:attr:`RunData.missing`. Figures and tables then ask for what they need and are skipped, with
a note on the page, when it is not there.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from results.loader import load
from results.runinfo import RUN_JSON, resolve_run_dir
from results.schemas import TABLES

__all__ = [
    "STAGE_ORDER",
    "ReportError",
    "RunData",
    "Unavailable",
    "load_run",
    "ordered_stages",
    "uav_colors",
]

#: Stages in the order a run produces them.
STAGE_ORDER: tuple[str, ...] = ("seed", "survey", "final")

#: UAV colours: no blue or red (the DRs and FRs), readable on grey terrain.
_PALETTE: tuple[str, ...] = (
    "#ff7f0e",  # orange
    "#2ca02c",  # green
    "#9467bd",  # purple
    "#e377c2",  # pink
    "#8c564b",  # brown
    "#17becf",  # cyan
    "#bcbd22",  # olive
    "#000000",  # black
)


class ReportError(ValueError):
    """The folder is not a run directory (no readable ``run.json``): bad input, exit 2."""


class Unavailable(Exception):
    """A figure or table cannot be drawn from this run; the message says what is missing."""


def ordered_stages(stages) -> list[str]:
    """Stage names in run order (``seed``, ``survey``, ``final``, then any other, sorted)."""
    present = {str(s) for s in stages}
    known = [s for s in STAGE_ORDER if s in present]
    return known + sorted(present - set(STAGE_ORDER))


def uav_colors(uav_ids) -> dict[str, str]:
    """One colour per UAV id, in the given order (the palette repeats after eight)."""
    return {u: _PALETTE[k % len(_PALETTE)] for k, u in enumerate(uav_ids)}


@dataclass(eq=False)
class RunData:
    """Everything the report reads from one run directory.

    Attributes
    ----------
    run_dir : pathlib.Path
    info : dict
        ``run.json``.
    scenario : planning.world.scenario.Scenario or None
        The run's scenario copy (``scenario.yaml``), ``None`` if it cannot be loaded.
    terrain : planning.world.terrain.Terrain or None
    rasters : planning.world.regions.RegionRasters or None
        DR/FR label grids of the scenario.
    tables : dict of str to pandas.DataFrame
        Every result table that could be read (possibly with zero rows).
    missing : dict of str to str
        What could not be read (a table name, ``scenario`` or ``terrain``) and why.
    """

    run_dir: Path
    info: dict
    scenario: object | None = None
    terrain: object | None = None
    rasters: object | None = None
    tables: dict = field(default_factory=dict)
    missing: dict = field(default_factory=dict)
    _paths: dict = field(default_factory=dict, repr=False)

    def table(self, name: str):
        """Table ``name`` if it was read and has rows, else ``None``."""
        df = self.tables.get(name)
        return None if df is None or df.empty else df

    def require(self, *names: str) -> list:
        """The tables ``names`` (with rows).

        Raises
        ------
        Unavailable
            Naming the first table that is missing or empty.
        """
        out = []
        for name in names:
            df = self.table(name)
            if df is None:
                why = self.missing.get(name, "it has no rows yet")
                raise Unavailable(f"no `{name}` table ({why})")
            out.append(df)
        return out

    @property
    def name(self) -> str:
        """Scenario name (from ``run.json``, else the scenario, else the folder)."""
        sc = self.info.get("scenario") or {}
        if isinstance(sc, dict) and sc.get("name"):
            return str(sc["name"])
        if self.scenario is not None:
            return self.scenario.name
        return self.run_dir.name

    @cached_property
    def uav_ids(self) -> list[str]:
        """UAV ids: scenario order, then any other id found in the tables."""
        ids = [u.id for u in self.scenario.uavs] if self.scenario is not None else []
        for name in ("assignment", "paths", "summary", "generations"):
            df = self.table(name)
            if df is not None:
                ids += [u for u in dict.fromkeys(df["uav_id"].astype(str)) if u != "team"]
        return list(dict.fromkeys(ids))

    @property
    def colors(self) -> dict[str, str]:
        """Colour of each UAV (:func:`uav_colors` over :attr:`uav_ids`)."""
        return uav_colors(self.uav_ids)

    @property
    def path_stages(self) -> list[str]:
        """Stages present in the ``paths`` table, in run order."""
        df = self.table("paths")
        return [] if df is None else ordered_stages(df["stage"].unique())

    @property
    def plan_stage(self) -> str | None:
        """The stage whose paths are *the plan*: ``final`` if present, else the last one."""
        stages = self.path_stages
        if not stages:
            return None
        return "final" if "final" in stages else stages[-1]

    def path(self, stage: str, uav_id: str):
        """Samples of one UAV's path of one stage, sorted by time (``None`` if absent)."""
        key = (stage, uav_id)
        if key not in self._paths:
            df = self.table("paths")
            sub = None
            if df is not None:
                sub = df[(df["stage"] == stage) & (df["uav_id"] == uav_id)]
                sub = sub.sort_values("t_s").reset_index(drop=True) if len(sub) else None
            self._paths[key] = sub
        return self._paths[key]

    def plan_paths(self) -> dict:
        """``{uav_id: samples}`` of the plan stage (raises :class:`Unavailable` if none)."""
        stage = self.plan_stage
        if stage is None:
            self.require("paths")
            raise Unavailable("the `paths` table holds no stage")
        out = {u: p for u in self.uav_ids if (p := self.path(stage, u)) is not None}
        if not out:
            raise Unavailable(f"no path samples in stage {stage!r}")
        return out

    def dr_orders(self) -> dict[str, list[str]]:
        """``{uav_id: [DR ids in visiting order]}`` from ``assignment`` (empty if absent)."""
        df = self.table("assignment")
        if df is None:
            return {}
        return {str(r.uav_id): [str(d) for d in (r.dr_order if r.dr_order is not None else [])]
                for r in df.itertuples()}

    def dr_centers(self) -> dict[str, np.ndarray]:
        """``{DR id: (east, north)}`` polygon centroids (empty without a scenario)."""
        if self.scenario is None:
            return {}
        return {r.id: np.asarray(r.center, dtype=float) for r in self.scenario.regions.desired}

    def setting(self, *keys, default=None):
        """A resolved planner setting from ``run.json`` (``settings.islands.migrants``...)."""
        node = self.info.get("settings") or {}
        for k in keys:
            if not isinstance(node, dict) or k not in node:
                return default
            node = node[k]
        return node


def _read_info(run_dir: Path) -> dict:
    path = run_dir / RUN_JSON
    if not run_dir.is_dir():
        raise ReportError(f"{run_dir}: no such directory")
    if not path.is_file():
        raise ReportError(f"{run_dir}: not a run directory (no {RUN_JSON})")
    try:
        info = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ReportError(f"{path}: cannot read ({exc})") from None
    if not isinstance(info, dict):
        raise ReportError(f"{path}: expected a JSON object")
    return info


def _load_world(data: RunData) -> None:
    from planning.world.regions import rasterize
    from planning.world.scenario import ScenarioError
    from planning.world.terrain import make_terrain
    from scenarios.loader import load_scenario

    path = data.run_dir / "scenario.yaml"
    if not path.is_file():
        data.missing["scenario"] = "the run directory has no scenario.yaml"
        return
    try:
        data.scenario = load_scenario(path, check_environment=False)
    except ScenarioError as exc:
        data.missing["scenario"] = "scenario.yaml does not load: " + "; ".join(exc.problems[:3])
        return
    data.rasters = rasterize(data.scenario)
    try:
        data.terrain = make_terrain(data.scenario)
    except (ScenarioError, OSError, ValueError) as exc:
        problems = getattr(exc, "problems", None)
        data.missing["terrain"] = "; ".join(problems[:3]) if problems else str(exc)


def load_run(run_dir) -> RunData:
    """Read what exists of a run directory.

    Parameters
    ----------
    run_dir : path-like
        A run directory (the one ``uavplan run`` printed).

    Returns
    -------
    RunData
        With every readable table; :attr:`RunData.missing` says what is not there.

    Raises
    ------
    ReportError
        If the folder does not exist or holds no readable ``run.json``.
    """
    run_dir = resolve_run_dir(run_dir)
    data = RunData(run_dir=run_dir, info=_read_info(run_dir))
    _load_world(data)
    for name in TABLES:
        try:
            data.tables[name] = load(run_dir, name)
        except FileNotFoundError:
            data.missing[name] = "not written yet"
        except Exception as exc:  # a half-written or foreign file: report it, draw the rest
            data.missing[name] = f"cannot be read: {type(exc).__name__}: {exc}"
    return data
