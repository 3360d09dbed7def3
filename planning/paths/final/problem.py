"""Everything the final stage's operators of one UAV read besides a parent (§5.5).

:class:`FinalProblem` is the ``problem`` the operators get: the genome layout, the UAV's task
(DR order, final point, tolerances), the scenario arrays (terrain, region rasters, centres,
areas), the FR detour graph, the kinematic model of the aircraft's response, the *schedule*
(when the seed path reached each assigned DR: the time budget of every leg, which SRDR's
thrDR reads), the base weights (for the choices CALT and ATES make "as the objective
prefers") and the proposed operators in use. It is built once per UAV by the driver
(:func:`build_problem`) and put in the object store once; islands map its arrays without
copying.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from planning.ga.registry import INFORMATION, OPERATORS, PROPOSED_ORDER
from planning.objective.task import UavTask
from planning.objective.weights import Weights
from planning.paths.final.chromosome import FinalLayout
from planning.paths.final.detours import DetourGraph, build_detour_graph
from planning.paths.final.kinematics import KinState, TurnModel, calibrate_turn_model
from planning.paths.final.summary import KIND_DR, FlightSummary
from planning.world.arrays import ScenarioArrays
from planning.world.terrain import Terrain

__all__ = ["CRITICAL_MARGIN_FT", "FinalProblem", "build_problem", "clearance_margin_ft",
           "detour_margin_ft", "principal_frame"]

#: ATES's critical level: this far above the minimum AGL (§5.5.5).
CRITICAL_MARGIN_FT = 150.0


def clearance_margin_ft(turn: TurnModel, cell_ft: float, speed_fps: float) -> float:
    """How far detours keep from FRs and the ROI edge: half a tight turn, at least 4 cells.

    A pursuit of a polyline cuts its corners by a fraction of the turn radius; half the
    radius at the planning speed covers the corners of FR polygons with a margin.
    """
    return max(4.0 * cell_ft, 0.5 * turn.turn_radius_ft(speed_fps))


def detour_margin_ft(turn: TurnModel, arrays: ScenarioArrays, speed_fps: float) -> float:
    """How far planned stretches keep from the FRs' polygons and the ROI's edge.

    The scenario's margins (``regions.fr_margin_ft``, ``roi.edge_margin_ft``: the objective
    counts those strips as forbidden, [13/14]) plus the :func:`clearance_margin_ft` a pursuit
    needs on top.
    """
    return (max(arrays.fr_margin_ft, arrays.edge_margin_ft)
            + clearance_margin_ft(turn, arrays.cell_ft, speed_fps))


@dataclass(frozen=True, eq=False)
class FinalProblem:
    """The final stage's ``problem`` for one UAV (module docstring).

    Attributes
    ----------
    layout : FinalLayout
    task : UavTask
    arrays : ScenarioArrays
    turn : TurnModel
    detours : DetourGraph
    schedule_s : numpy.ndarray
        ``(len(task.dr_order),)`` second at which the seed path reached each assigned DR
        (its closest approach if it never entered), non-decreasing.
    base_weights : Weights
    proposed : tuple of str
        The proposed operators in use, in the order of the paper's pseudo-code.
    operator_repeats : int
        Successive applications of the proposed operators, each re-simulated (§5.5.7).
    fr_diagonal_ft : numpy.ndarray
        ``(F,)`` bounding-box diagonal of each FR (PFFR's b, §5.5.2).
    flight_model : planning.flight.autopilot.ClosedLoopModel
        The 6-DOF and its autopilot (the information operators fly their re-plans with it).
    survey_area : planning.paths.survey_area.SurveyArea
        The regions as the route engine sees them (keep-out area, detours).
    survey_settings : planning.world.scenario.SurveySettings
        Lane overlap and the like, shared with the survey grid.
    information : tuple of str
        The information operators in use (:data:`~planning.ga.registry.INFORMATION`).
    team_coverage : numpy.ndarray or None
        ``(M,)`` the team map of the other UAVs' best plans (team-aware information); None
        for a UAV on its own.
    dr_cells : tuple of numpy.ndarray
        ``dr_cells[k]`` the ``(C_k, 2)`` cell centres (east, north) of DR ``k`` (derived).
    dr_cell_ids : tuple of numpy.ndarray
        ``dr_cell_ids[k]`` the ``(C_k,)`` indices of those cells in the compact DR-cell map
        (derived).
    dr_frames : tuple of tuple
        ``dr_frames[k]`` the centre and principal axes of DR ``k``'s cells (derived; RIDR's
        lanes run along the first axis).
    """

    layout: FinalLayout
    task: UavTask
    arrays: ScenarioArrays
    turn: TurnModel
    detours: DetourGraph
    schedule_s: np.ndarray
    base_weights: Weights
    proposed: tuple[str, ...]
    operator_repeats: int
    fr_diagonal_ft: np.ndarray
    flight_model: object = field(default=None, repr=False)
    survey_area: object = field(default=None, repr=False)
    survey_settings: object = None
    information: tuple[str, ...] = ()
    team_coverage: np.ndarray | None = field(default=None, repr=False)
    dr_cells: tuple[np.ndarray, ...] = field(default=(), repr=False)
    dr_cell_ids: tuple[np.ndarray, ...] = field(default=(), repr=False)
    dr_frames: tuple = field(default=(), repr=False)
    terrain: Terrain = field(init=False, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "terrain", Terrain(self.arrays.heights_ft, self.arrays.cell_ft))
        if not self.dr_cells:
            cells, ids = _dr_cells(self.arrays)
            object.__setattr__(self, "dr_cells", cells)
            object.__setattr__(self, "dr_cell_ids", ids)
        if not self.dr_frames:
            object.__setattr__(self, "dr_frames", tuple(principal_frame(c)
                                                        for c in self.dr_cells))

    def __getstate__(self):
        state = self.__dict__.copy()
        state.pop("terrain", None)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        object.__setattr__(self, "terrain", Terrain(self.arrays.heights_ft, self.arrays.cell_ft))

    @property
    def cruise_fps(self) -> float:
        """Middle of the commandable airspeed range (the planning speed)."""
        lo, hi = self.layout.airspeed_fps
        return 0.5 * (lo + hi)

    @property
    def critical_agl_ft(self) -> float:
        """ATES's critical level (§5.5.5)."""
        return self.layout.min_agl_ft + CRITICAL_MARGIN_FT

    def state_at(self, summary: FlightSummary, t: int) -> KinState:
        """The parent's flown state at second ``t`` (turn rate from its course)."""
        n = len(summary)
        t = int(min(max(t, 0), n - 1))
        rate = 0.0
        if 0 < t < n - 1:
            rate = 0.5 * math.remainder(float(summary.course[t + 1] - summary.course[t - 1]),
                                        2 * math.pi)
        return KinState(float(summary.east[t]), float(summary.north[t]),
                        float(summary.course[t]), rate, float(summary.airspeed[t]))

    @property
    def wind_fps(self) -> tuple[float, float]:
        """The scenario's mean wind ``(east, north)`` (the kinematic predictions drift in it)."""
        return (self.arrays.wind_east_fps, self.arrays.wind_north_fps)

    def turn_radius_ft(self, speed_fps: float | None = None) -> float:
        """Tightest turn radius (the paper's r_min) at an airspeed (default cruise)."""
        return self.turn.turn_radius_ft(self.cruise_fps if speed_fps is None else speed_fps)


def _dr_cells(arrays: ScenarioArrays) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    """Cell centres ``(C_k, 2)`` of every DR and their compact DR-cell map indices."""
    cells, ids = [], []
    for k in range(arrays.n_dr):
        ii, jj = np.nonzero(arrays.dr_labels == k)
        cells.append(np.stack([(jj + 0.5) * arrays.cell_ft, (ii + 0.5) * arrays.cell_ft], axis=1))
        ids.append(arrays.dr_cell_index[ii, jj].astype(np.int64))
    return tuple(cells), tuple(ids)


def principal_frame(cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centre and rotation (rows: long axis, short axis) of a set of points."""
    centre = cells.mean(axis=0)
    cov = np.cov((cells - centre).T) if len(cells) > 2 else np.eye(2)
    _vals, vecs = np.linalg.eigh(cov)
    return centre, vecs[:, ::-1].T  # long axis first


def _schedule(summary: FlightSummary, arrays: ScenarioArrays, order) -> np.ndarray:
    """When a flown path reached each DR of ``order``: first second inside, else closest."""
    out = []
    t_min = 0
    track = np.stack([summary.east, summary.north], axis=1).astype(np.float64)
    for k in order:
        seg = summary.segments_of(KIND_DR, int(k))
        seg = seg[seg[:, 2] >= t_min]
        if len(seg):
            t = int(seg[0, 2])
        else:
            d = np.hypot(*(track[t_min:] - arrays.dr_centers[k]).T)
            t = t_min + int(np.argmin(d)) if len(d) else t_min
        out.append(t)
        t_min = t
    return np.asarray(out, dtype=np.int64)


def build_problem(*, layout: FinalLayout, task: UavTask, arrays: ScenarioArrays,
                  forbidden, flight_model, seed_summary: FlightSummary, base_weights: Weights,
                  proposed, operator_repeats: int, turn: TurnModel | None = None,
                  desired=None, survey_settings=None) -> FinalProblem:
    """Build one UAV's :class:`FinalProblem`.

    Parameters
    ----------
    layout : FinalLayout
    task : UavTask
    arrays : ScenarioArrays
    forbidden : sequence of array_like
        The FR polygons (scenario order, as ``arrays.fr_ids``).
    flight_model : planning.flight.autopilot.ClosedLoopModel
        Calibrates the kinematic model (:func:`calibrate_turn_model`).
    seed_summary : FlightSummary
        The best seed path, flown: its DR arrival times are the schedule.
    base_weights : Weights
    proposed : sequence of str
        Proposed operators in use (any order; kept in the pseudo-code's).
    operator_repeats : int
    turn : TurnModel, optional
        The calibrated kinematic model, if the caller has it already (else calibrated here).
    desired : sequence of array_like, optional
        The DR polygons (scenario order): with them the information operators named in
        ``proposed`` are in use (they need the regions' geometry).
    survey_settings : planning.world.scenario.SurveySettings, optional
        The route engine's settings (default ones if omitted).
    """
    lo, hi = layout.airspeed_fps
    if turn is None:
        turn = calibrate_turn_model(flight_model, (lo, 0.5 * (lo + hi), hi))
    margin = detour_margin_ft(turn, arrays, 0.5 * (lo + hi))
    polys = [np.asarray(p, dtype=np.float64) for p in forbidden]
    detours = build_detour_graph(polys, layout.roi_ft, margin, arrays.cell_ft)
    diag = np.array([float(np.hypot(*(p.max(axis=0) - p.min(axis=0)))) for p in polys])
    use = {OPERATORS.label(name) for name in proposed if name in OPERATORS}  # names or aliases
    chosen = tuple(name for name in PROPOSED_ORDER if name in use)
    information, area = (), None
    if desired is not None:
        from planning.paths.survey_area import build_survey_area
        from planning.world.scenario import SurveySettings

        information = tuple(name for name in INFORMATION if name in use)
        area = build_survey_area(desired, polys, layout.roi_ft, margin, arrays.cell_ft,
                                 detours=detours)
        survey_settings = survey_settings or SurveySettings()
    return FinalProblem(layout=layout, task=task, arrays=arrays, turn=turn, detours=detours,
                        schedule_s=_schedule(seed_summary, arrays, task.dr_order),
                        base_weights=base_weights, proposed=chosen,
                        operator_repeats=int(operator_repeats), fr_diagonal_ft=diag,
                        flight_model=flight_model, survey_area=area,
                        survey_settings=survey_settings, information=information)
