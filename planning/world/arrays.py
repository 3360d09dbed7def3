"""Everything the objective kernels read, as plain read-only arrays (§3, SPEC §5).

:class:`ScenarioArrays` bundles the terrain heights, region rasters, the compact DR-cell
index used by the information map, sensor geometry, and the scale constants that put every
objective component in the same currency as the collected information (CI, in ft). It is
built once per scenario (:func:`build_scenario_arrays`), pickles cheaply, and is meant to be
``ray.put`` once and shared by every evaluator.

Scale constants (all documented in ``docs/decisions.md`` (Objective)):

``ci_per_ft``
    CI collected per foot of straight flight over a DR,
    ``2 * sum_k alpha_k * (tan(a_k/2) - tan(a_{k-1}/2))``. It does not depend on AGL: a
    lower pass sees a narrower swath at a proportionally better resolution.
``ci_rate_fps``
    ``ci_per_ft`` at the mid-range airspeed: CI per second while imaging.
``force_scale``
    Converts the paper's "area / distance" forces (§3.2) into CI per second:
    ``ci_rate_fps / sqrt(pi * mean DR area)``. At the border of a mean-sized DR the
    attraction equals the imaging rate, so with the default ``w_force = 0.1`` a UAV always
    gains ten times more by entering than by loitering outside.
``final_unit``
    Multiplies ``w_final * distance``: ``10 * ci_per_ft / mean DR area``. With the paper's
    initial weight (mean DR area, §3.3) one foot of final-point error costs as much as the
    information from ten feet of imaging flight.
``clearance_rate``
    Penalty per ft·s below ``min_agl_ft``: ``100 * ci_rate_fps / min_agl_ft``.
``crash_penalty`` and ``crash_rate``
    A crash (AGL < 0) costs ten times the best possible CI of all DRs, plus
    ``100 * ci_rate_fps`` per second of mission left, so a later crash is less bad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from planning.flight.aircraft import load_aircraft
from planning.world.files import aircraft_source
from planning.world.regions import penalty_base, rasterize
from planning.world.terrain import make_terrain

__all__ = ["EDGE_EXEMPT_MARGINS", "FT_PER_M", "G_FPS2", "LBF_PER_N", "ScenarioArrays",
           "build_scenario_arrays"]

#: Paths may cross the ROI's edge margin within this many margins of their start and final
#: points (which may lie on the edge), [13/14].
EDGE_EXEMPT_MARGINS = 3.0
FT_PER_M = 1.0 / 0.3048
LBF_PER_N = 1.0 / 4.4482216152605
G_FPS2 = 9.80665 * FT_PER_M

_ARRAY_FIELDS = (
    "heights_ft", "dr_labels", "fr_labels", "dr_cell_index", "dr_cell_region", "dr_row_lo",
    "dr_row_hi", "dr_boxes", "dr_centers", "dr_areas_ft2", "dr_cell_counts", "dr_radius_ft",
    "fr_centers", "fr_areas_ft2", "fr_radius_ft", "fr_penalty_base", "view_angles_rad",
    "ring_weights", "tan_half",
)
_DEFAULT_VIEW_ANGLES_RAD = (math.radians(10), math.radians(20), math.radians(30))


@dataclass(frozen=True, eq=False)
class ScenarioArrays:
    """Read-only arrays and constants of one scenario for the objective kernels.

    Build with :func:`build_scenario_arrays` (from a :class:`~planning.world.scenario.Scenario`) or
    :meth:`from_grids` (from raw grids, as the tests do).

    Attributes
    ----------
    name : str
        Scenario name.
    cell_ft : float
        Cell edge; cell ``(i, j)`` covers north ``[i c, (i+1) c)``, east ``[j c, (j+1) c)``.
    heights_ft : numpy.ndarray
        ``(rows, cols)`` terrain height at each cell centre (bilinear in between).
    dr_labels, fr_labels : numpy.ndarray
        ``(rows, cols)`` int32 region index containing the cell centre, ``-1`` if none.
    dr_cell_index : numpy.ndarray
        ``(rows, cols)`` int32 index of the cell in the compact DR-cell map, ``-1`` outside DRs.
    dr_cell_region : numpy.ndarray
        ``(M,)`` int32 DR index of each compact DR cell.
    dr_row_lo, dr_row_hi : numpy.ndarray
        ``(rows,)`` int32 first and last column holding a DR cell in each row (``lo > hi``
        when the row has none); lets the footprint loop skip non-DR cells cheaply.
    dr_boxes : numpy.ndarray
        ``(K, 4)`` float64 ``(east_lo, east_hi, north_lo, north_hi)`` of each DR's cell
        centres; a footprint whose bounding box misses all of them is skipped at once.
    dr_ids, fr_ids : tuple of str
    dr_centers, fr_centers : numpy.ndarray
        ``(K, 2)`` region centroids (east, north).
    dr_areas_ft2, fr_areas_ft2 : numpy.ndarray
        ``(K,)`` rasterized areas.
    dr_cell_counts : numpy.ndarray
        ``(K,)`` int64 cells per DR.
    dr_radius_ft, fr_radius_ft : numpy.ndarray
        ``(K,)`` equivalent radius ``sqrt(area / pi)``; the force distance is clamped to it.
    fr_penalty_base : numpy.ndarray
        ``(rows, cols)`` taxicab depth in cells inside FRs (1 on the border), 0 outside.
    view_angles_rad, ring_weights, tan_half : numpy.ndarray
        ``(3,)`` sensor view angles, eq. 5 weights alpha_k, and ``tan(angle_k / 2)``.
    min_agl_ft : float
    airspeed_range_fps : tuple of float
    aircraft_model : str
    weight_lbf, propulsive_efficiency : float
        For the §3.4 energy when a trajectory lacks an ``energy_ft_lbf`` column.
    ci_per_ft, ci_rate_fps, force_scale, final_unit : float
        Scale constants, see the module docstring.
    clearance_rate, crash_penalty, crash_rate : float
        Scale constants, see the module docstring.
    fr_margin_ft : float
        How far the FR raster grows each FR ([13/14]; the FR cells may then cover DR cells).
    edge_margin_ft : float
        Width of the strip along the ROI's edge that counts as outside (SPEC §5, [13/14]).
    wind_east_fps, wind_north_fps : float
        Mean wind (scenario key ``wind``, SPEC §13): every path is flown in it.

    Raises
    ------
    ValueError
        If grid shapes disagree or a constant is out of range.
    """

    name: str
    cell_ft: float
    heights_ft: np.ndarray
    dr_labels: np.ndarray
    fr_labels: np.ndarray
    dr_cell_index: np.ndarray
    dr_cell_region: np.ndarray
    dr_row_lo: np.ndarray
    dr_row_hi: np.ndarray
    dr_boxes: np.ndarray
    dr_ids: tuple[str, ...]
    fr_ids: tuple[str, ...]
    dr_centers: np.ndarray
    dr_areas_ft2: np.ndarray
    dr_cell_counts: np.ndarray
    dr_radius_ft: np.ndarray
    fr_centers: np.ndarray
    fr_areas_ft2: np.ndarray
    fr_radius_ft: np.ndarray
    fr_penalty_base: np.ndarray
    view_angles_rad: np.ndarray
    ring_weights: np.ndarray
    tan_half: np.ndarray
    min_agl_ft: float
    airspeed_range_fps: tuple[float, float]
    aircraft_model: str
    weight_lbf: float
    propulsive_efficiency: float
    ci_per_ft: float
    ci_rate_fps: float
    force_scale: float
    final_unit: float
    clearance_rate: float
    crash_penalty: float
    crash_rate: float
    fr_margin_ft: float = 0.0
    edge_margin_ft: float = 0.0
    wind_east_fps: float = 0.0
    wind_north_fps: float = 0.0

    def __post_init__(self):
        shape = self.heights_ft.shape
        for name in ("dr_labels", "fr_labels", "dr_cell_index", "fr_penalty_base"):
            if getattr(self, name).shape != shape:
                raise ValueError(f"{name}: shape {getattr(self, name).shape} != terrain {shape}")
        if len(self.dr_ids) != len(self.dr_areas_ft2) or len(self.fr_ids) != len(self.fr_areas_ft2):
            raise ValueError("region ids and region arrays disagree in length")
        if not self.cell_ft > 0 or not self.min_agl_ft >= 0:
            raise ValueError("cell_ft must be > 0 and min_agl_ft >= 0")
        if not 0 < self.propulsive_efficiency <= 1 or not self.weight_lbf > 0:
            raise ValueError("weight_lbf must be > 0 and propulsive_efficiency in (0, 1]")
        if not (math.isfinite(self.wind_east_fps) and math.isfinite(self.wind_north_fps)):
            raise ValueError("wind_east_fps and wind_north_fps must be finite")
        self._freeze()

    def _freeze(self) -> None:
        for name in _ARRAY_FIELDS:
            getattr(self, name).setflags(write=False)

    def __setstate__(self, state: dict) -> None:
        # Unpickled arrays come back writeable; keep them read-only so the numba kernels
        # see one array type (and compile once) whether the bundle came from Ray or not.
        self.__dict__.update(state)
        for name in _ARRAY_FIELDS:
            arr = getattr(self, name)
            if arr.flags.writeable:
                arr.setflags(write=False)

    # ------------------------------------------------------------------ shape helpers
    @property
    def shape(self) -> tuple[int, int]:
        """Grid shape ``(rows, cols)``."""
        return self.heights_ft.shape

    @property
    def n_dr(self) -> int:
        """Number of DRs."""
        return len(self.dr_ids)

    @property
    def n_dr_cells(self) -> int:
        """Number of cells in the compact DR-cell map."""
        return len(self.dr_cell_region)

    @property
    def cell_area_ft2(self) -> float:
        """Area of one cell."""
        return self.cell_ft * self.cell_ft

    @property
    def mean_dr_area_ft2(self) -> float:
        """Mean rasterized DR area (the paper's initial final-point weight, §3.3)."""
        return float(self.dr_areas_ft2.mean()) if self.n_dr else 0.0

    @property
    def max_info(self) -> float:
        """Upper bound of CI: every DR cell seen in the inner ring at ``min_agl_ft``."""
        agl = max(self.min_agl_ft, 1.0)
        return float(self.dr_areas_ft2.sum() * self.ring_weights[0] / agl)

    def energy_per_climb_ft(self) -> float:
        """Dissipated energy (ft·lbf) of one foot of climb: ``weight / efficiency`` (§3.4)."""
        return self.weight_lbf / self.propulsive_efficiency

    def kinetic_energy_ft_lbf(self, airspeed_fps: float) -> float:
        """Kinetic energy ``W V² / (2 g)`` at an airspeed."""
        return 0.5 * self.weight_lbf / G_FPS2 * airspeed_fps**2

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_grids(
        cls,
        *,
        heights_ft: np.ndarray,
        cell_ft: float,
        dr_labels: np.ndarray,
        fr_labels: np.ndarray | None = None,
        fr_penalty_base: np.ndarray | None = None,
        dr_centers: np.ndarray | None = None,
        fr_centers: np.ndarray | None = None,
        dr_ids: tuple[str, ...] | None = None,
        fr_ids: tuple[str, ...] | None = None,
        view_angles_rad=_DEFAULT_VIEW_ANGLES_RAD,
        ring_weights=(1.0, 0.6, 0.3),
        min_agl_ft: float = 300.0,
        airspeed_range_fps: tuple[float, float] = (55.0, 95.0),
        aircraft_model: str = "aerosonde",
        weight_lbf: float = 11.0 * 9.80665 * LBF_PER_N,
        propulsive_efficiency: float = 0.6,
        name: str = "grids",
        fr_margin_ft: float = 0.0,
        edge_margin_ft: float = 0.0,
        wind_fps: tuple[float, float] = (0.0, 0.0),
    ) -> ScenarioArrays:
        """Build from raw grids; region figures not given are derived from the labels.

        Parameters
        ----------
        heights_ft : numpy.ndarray
            ``(rows, cols)`` terrain heights at cell centres.
        cell_ft : float
            Cell edge.
        dr_labels, fr_labels : numpy.ndarray
            ``(rows, cols)`` int region labels, ``-1`` outside (``fr_labels`` default: none).
        fr_penalty_base : numpy.ndarray, optional
            Taxicab depth map; computed from ``fr_labels`` if omitted.
        dr_centers, fr_centers : numpy.ndarray, optional
            ``(K, 2)`` centres; default the mean of each region's cell centres.
        dr_ids, fr_ids : tuple of str, optional
            Default ``DR1..``, ``FR1..``.
        view_angles_rad, ring_weights : sequence of 3 floats
            Sensor (§3.1): increasing angles, non-increasing weights.
        min_agl_ft : float
        airspeed_range_fps : (float, float)
        aircraft_model : str
        weight_lbf, propulsive_efficiency : float
            Aircraft weight and the §3.4 efficiency (default Aerosonde, 11 kg, 0.6).
        name : str
        fr_margin_ft : float
            The margin ``fr_labels`` grew the FRs by (> 0: FR cells may cover DR cells).
        edge_margin_ft : float
            The ROI's edge strip that counts as outside.
        wind_fps : (float, float)
            Mean wind ``(east, north)`` the paths are flown in (default still air).

        Returns
        -------
        ScenarioArrays

        Raises
        ------
        ValueError
            If shapes disagree or the sensor description is invalid.
        """
        heights = np.ascontiguousarray(heights_ft, dtype=np.float64)
        if heights.ndim != 2 or min(heights.shape) < 2 or not np.isfinite(heights).all():
            raise ValueError("heights_ft must be a finite 2-D array of at least 2 x 2")
        rows, cols = heights.shape
        drl = np.ascontiguousarray(dr_labels, dtype=np.int32)
        frl = (np.full((rows, cols), -1, np.int32) if fr_labels is None
               else np.ascontiguousarray(fr_labels, dtype=np.int32))
        if drl.shape != heights.shape or frl.shape != heights.shape:
            raise ValueError("label grids must have the terrain's shape")
        if fr_margin_ft <= 0 and np.any((drl >= 0) & (frl >= 0)):
            raise ValueError("a cell is in both a DR and an FR (regions must not overlap)")
        n_dr = int(drl.max()) + 1 if drl.size and drl.max() >= 0 else 0
        n_fr = int(frl.max()) + 1 if frl.size and frl.max() >= 0 else 0
        if dr_centers is not None:
            n_dr = max(n_dr, len(dr_centers))
        if fr_centers is not None:
            n_fr = max(n_fr, len(fr_centers))
        cell_area = float(cell_ft) ** 2
        dr_counts = np.bincount(drl[drl >= 0], minlength=n_dr).astype(np.int64)
        fr_counts = np.bincount(frl[frl >= 0], minlength=n_fr).astype(np.int64)
        if dr_centers is None:
            dr_centers = _label_centres(drl, n_dr, cell_ft)
        if fr_centers is None:
            fr_centers = _label_centres(frl, n_fr, cell_ft)
        if fr_penalty_base is None:
            fr_penalty_base = penalty_base(frl, n_fr)
        angles = np.asarray(view_angles_rad, dtype=np.float64)
        weights = np.asarray(ring_weights, dtype=np.float64)
        if angles.shape != (3,) or not (0 < angles[0] < angles[1] < angles[2] < math.pi):
            raise ValueError("view_angles_rad must be three increasing angles in (0, pi)")
        if weights.shape != (3,) or not (weights[0] >= weights[1] >= weights[2] > 0):
            raise ValueError("ring_weights must be positive and non-increasing (eq. 5)")

        # Compact DR-cell map: resetting it costs #DR cells, not the whole grid.
        flat = np.flatnonzero(drl.ravel() >= 0)
        index = np.full(rows * cols, -1, dtype=np.int32)
        index[flat] = np.arange(flat.size, dtype=np.int32)
        index = index.reshape(rows, cols)
        cell_region = drl.ravel()[flat].astype(np.int32)
        has = drl >= 0
        any_row = has.any(axis=1)
        row_lo = np.where(any_row, has.argmax(axis=1), cols).astype(np.int32)
        row_hi = np.where(any_row, cols - 1 - has[:, ::-1].argmax(axis=1), -1).astype(np.int32)

        boxes = np.zeros((n_dr, 4))
        for k in range(n_dr):
            ii, jj = np.nonzero(drl == k)
            if ii.size:
                boxes[k] = ((jj.min() + 0.5) * cell_ft, (jj.max() + 0.5) * cell_ft,
                            (ii.min() + 0.5) * cell_ft, (ii.max() + 0.5) * cell_ft)
            else:
                boxes[k] = (np.inf, -np.inf, np.inf, -np.inf)
        tan_half = np.tan(angles / 2.0)
        edges = np.concatenate(([0.0], tan_half))
        ci_per_ft = float(2.0 * np.sum(weights * np.diff(edges)))
        cruise = 0.5 * (airspeed_range_fps[0] + airspeed_range_fps[1])
        ci_rate = ci_per_ft * cruise
        dr_areas = dr_counts * cell_area
        fr_areas = fr_counts * cell_area
        mean_area = float(dr_areas.mean()) if n_dr and dr_areas.sum() > 0 else cell_area
        agl_floor = max(float(min_agl_ft), 1.0)
        max_info = float(dr_areas.sum() * weights[0] / agl_floor)
        return cls(
            name=name,
            cell_ft=float(cell_ft),
            heights_ft=heights,
            dr_labels=drl,
            fr_labels=frl,
            dr_cell_index=index,
            dr_cell_region=cell_region,
            dr_row_lo=row_lo,
            dr_row_hi=row_hi,
            dr_boxes=boxes,
            dr_ids=tuple(f"DR{k + 1}" for k in range(n_dr)) if dr_ids is None else tuple(dr_ids),
            fr_ids=tuple(f"FR{k + 1}" for k in range(n_fr)) if fr_ids is None else tuple(fr_ids),
            dr_centers=np.asarray(dr_centers, dtype=np.float64).reshape(-1, 2).copy(),
            dr_areas_ft2=dr_areas.astype(np.float64),
            dr_cell_counts=dr_counts,
            dr_radius_ft=np.sqrt(dr_areas / math.pi).astype(np.float64),
            fr_centers=np.asarray(fr_centers, dtype=np.float64).reshape(-1, 2).copy(),
            fr_areas_ft2=fr_areas.astype(np.float64),
            fr_radius_ft=np.sqrt(fr_areas / math.pi).astype(np.float64),
            fr_penalty_base=np.ascontiguousarray(fr_penalty_base, dtype=np.float64),
            view_angles_rad=angles.copy(),
            ring_weights=weights.copy(),
            tan_half=tan_half,
            min_agl_ft=float(min_agl_ft),
            airspeed_range_fps=(float(airspeed_range_fps[0]), float(airspeed_range_fps[1])),
            aircraft_model=str(aircraft_model),
            weight_lbf=float(weight_lbf),
            propulsive_efficiency=float(propulsive_efficiency),
            ci_per_ft=ci_per_ft,
            ci_rate_fps=ci_rate,
            force_scale=ci_rate / math.sqrt(math.pi * mean_area),
            final_unit=10.0 * ci_per_ft / mean_area,
            clearance_rate=100.0 * ci_rate / agl_floor,
            crash_penalty=10.0 * max(max_info, ci_rate),
            crash_rate=100.0 * ci_rate,
            fr_margin_ft=float(fr_margin_ft),
            edge_margin_ft=float(edge_margin_ft),
            wind_east_fps=float(wind_fps[0]),
            wind_north_fps=float(wind_fps[1]),
        )

    def describe(self) -> dict:
        """Scalars of the bundle (for ``run.json`` and the decisions note)."""
        out = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, (int, float, str)):
                out[f.name] = v
        out["shape"] = list(self.shape)
        out["n_dr_cells"] = self.n_dr_cells
        return out


def _label_centres(labels: np.ndarray, count: int, cell_ft: float) -> np.ndarray:
    """Mean of each label's cell centres, ``(count, 2)`` (east, north)."""
    out = np.zeros((count, 2))
    if count == 0:
        return out
    ii, jj = np.nonzero(labels >= 0)
    lab = labels[ii, jj]
    n = np.bincount(lab, minlength=count).astype(np.float64)
    n[n == 0] = 1.0
    out[:, 0] = np.bincount(lab, weights=(jj + 0.5) * cell_ft, minlength=count) / n
    out[:, 1] = np.bincount(lab, weights=(ii + 0.5) * cell_ft, minlength=count) / n
    return out


def build_scenario_arrays(scenario) -> ScenarioArrays:
    """Terrain, rasters, sensor and aircraft constants of a scenario, in one bundle.

    Parameters
    ----------
    scenario : planning.world.scenario.Scenario

    Returns
    -------
    ScenarioArrays
    """
    terrain = make_terrain(scenario)
    rasters = rasterize(scenario)
    model = aircraft_source(scenario.aircraft.model, scenario.base_dir)
    params = load_aircraft(model)
    return ScenarioArrays.from_grids(
        heights_ft=terrain.heights_ft,
        cell_ft=scenario.roi.cell_ft,
        dr_labels=rasters.dr_labels,
        fr_labels=rasters.fr_labels,
        fr_penalty_base=rasters.fr_penalty_base,
        dr_centers=rasters.dr_centers,
        fr_centers=rasters.fr_centers,
        dr_ids=rasters.dr_ids,
        fr_ids=rasters.fr_ids,
        view_angles_rad=scenario.sensor.view_angles_rad,
        ring_weights=scenario.sensor.ring_weights,
        min_agl_ft=scenario.aircraft.min_agl_ft,
        airspeed_range_fps=tuple(scenario.aircraft.airspeed_fps),
        aircraft_model=model,
        weight_lbf=params.mass * 9.80665 * LBF_PER_N,
        propulsive_efficiency=params.propulsive_efficiency,
        name=scenario.name,
        fr_margin_ft=scenario.regions.fr_margin_ft,
        edge_margin_ft=scenario.roi.edge_margin_ft,
        wind_fps=(scenario.wind.east_fps, scenario.wind.north_fps),
    )
