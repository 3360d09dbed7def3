"""The scenario's geometry as coverage routes see it: DRs, the keep-out area, FR-free transits.

One :class:`SurveyArea` per scenario (or per world of an online re-plan) is shared by every
UAV's routes (:mod:`planning.paths.routes`): the survey grid, the route search, the final
stage's information operators and the re-plans at pop-up events.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import Polygon, box

from planning.paths.final.detours import DetourGraph, build_detour_graph

__all__ = ["SurveyArea", "build_survey_area"]


@dataclass(frozen=True, eq=False)
class SurveyArea:
    """The scenario's geometry as coverage routes see it (shared by every UAV).

    Attributes
    ----------
    dr_polygons : tuple of numpy.ndarray
        DR polygons, scenario order.
    roi_ft : tuple of float
        ``(width, height)``.
    margin_ft : float
        How far lanes, turns and transits keep from FRs and the ROI's edge.
    keep_out : shapely geometry
        FRs grown by the margin and the strip of the ROI within the margin of its edge (and
        everything outside it).
    detours : DetourGraph
        FR-free transits with the same margin.
    """

    dr_polygons: tuple[np.ndarray, ...]
    roi_ft: tuple[float, float]
    margin_ft: float
    keep_out: object = field(repr=False)
    detours: DetourGraph = field(repr=False)

    def free(self, geometry) -> bool:
        """Whether a shapely geometry stays out of the keep-out area."""
        return not self.keep_out.intersects(geometry)


def build_survey_area(dr_polygons, fr_polygons, roi_ft: tuple[float, float], margin_ft: float,
                      cell_ft: float, detours: DetourGraph | None = None) -> SurveyArea:
    """The :class:`SurveyArea` of a scenario's regions.

    Parameters
    ----------
    dr_polygons, fr_polygons : sequence of array_like
        ``(k, 2)`` polygons, scenario order.
    roi_ft : tuple of float
        ``(width, height)`` of the region of interest.
    margin_ft : float
        Clearance from FRs and the ROI's edge (the final stage's detour margin).
    cell_ft : float
        Raster cell (the detour graph's sight-line raster).
    detours : DetourGraph, optional
        The detour graph of the same FRs and margin, if built already.
    """
    w, h = float(roi_ft[0]), float(roi_ft[1])
    m = float(margin_ft)
    grown = [Polygon(np.asarray(p, dtype=np.float64)).buffer(m, join_style="mitre",
                                                              mitre_limit=4.0)
             for p in fr_polygons]
    outside = box(-1e6, -1e6, w + 1e6, h + 1e6).difference(box(m, m, w - m, h - m))
    keep_out = shapely.union_all([outside, *grown])
    if detours is None:
        detours = build_detour_graph([np.asarray(p, dtype=np.float64) for p in fr_polygons],
                                     (w, h), m, cell_ft)
    return SurveyArea(tuple(np.asarray(p, dtype=np.float64) for p in dr_polygons), (w, h), m,
                      keep_out, detours)
