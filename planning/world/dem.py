"""Real terrain: a GeoTIFF digital elevation model resampled to the ROI's cell grid (SPEC §12).

``terrain.file`` may name a GeoTIFF DEM instead of a ``.npy`` array (told apart by the file's
first bytes, not its name). The scenario must then have ``origin``: the DEM is warped by
rasterio (GDAL) from its own CRS into the ROI's tangent plane (:mod:`planning.world.geo`) on
the cell grid, one height per cell centre, bilinear where the DEM is coarser than two cells
and the average of the DEM pixels under a cell where it is finer. Heights become feet above the
terrain datum: ``DEM height (m or ft, from the band's unit) - origin.alt_amsl_ft``. A DEM's
heights are taken as heights above mean sea level (orthometric), as SRTM's, NED's and
Copernicus's are.

The file is untrusted input, with the same confinement as a ``.npy`` terrain
(:func:`planning.world.files.scenario_file`): inside the scenario's folder, opened with the
GTiff driver only (a VRT or any other GDAL format that could point at other files is refused),
only the window under the ROI is read (at most :data:`MAX_WINDOW_PIXELS`), nodata and
non-finite pixels take no part, and every cell must get a height from valid pixels around it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from planning.world.geo import FT_PER_M, M_PER_FT, GeoUnavailable, LocalFrame, require
from planning.world.scenario import Origin, Roi, ScenarioError

__all__ = ["MAX_WINDOW_PIXELS", "is_geotiff", "load_dem"]

_WHERE = "terrain.file"
#: DEM pixels read under the ROI (float64 after reading: 512 MiB at the limit).
MAX_WINDOW_PIXELS = 64_000_000
# Classic TIFF (little, big endian) and BigTIFF.
_TIFF_MAGIC = (b"II*\x00", b"MM\x00*", b"II+\x00", b"MM\x00+")
# Vertical units a band may declare, to feet.
_UNITS_FT = {"": FT_PER_M, "m": FT_PER_M, "metre": FT_PER_M, "meter": FT_PER_M,
             "metres": FT_PER_M, "meters": FT_PER_M, "ft": 1.0, "foot": 1.0, "feet": 1.0,
             "international foot": 1.0, "us survey foot": 1200.0 / 3937.0 * FT_PER_M,
             "ftus": 1200.0 / 3937.0 * FT_PER_M}


def is_geotiff(path: Path) -> bool:
    """Whether ``path`` starts like a TIFF file (False if it cannot be read)."""
    try:
        with open(path, "rb") as f:
            return f.read(4) in _TIFF_MAGIC
    except OSError:
        return False


def load_dem(path: Path, roi: Roi, origin: Origin | None) -> np.ndarray:
    """Heights in ft above the terrain datum on the ROI's cell grid, from a GeoTIFF DEM.

    Parameters
    ----------
    path : pathlib.Path
        The DEM, already resolved inside the scenario's folder.
    roi : Roi
        The cell grid: ``heights[i, j]`` is the height at ``((j + 0.5) c, (i + 0.5) c)``.
    origin : Origin or None
        Where the ROI lies; required.

    Returns
    -------
    numpy.ndarray
        ``(rows, cols)`` float64 heights.

    Raises
    ------
    ScenarioError
        Under ``terrain.file``: no ``origin``, rasterio or pyproj missing (the ``geo`` extra),
        not a readable GeoTIFF, no CRS, an unknown vertical unit, a window under the ROI of
        more than :data:`MAX_WINDOW_PIXELS` pixels, nodata or non-finite heights under the ROI,
        or cells the DEM does not cover.
    """
    name = path.name
    if origin is None:
        raise ScenarioError([f"{_WHERE}: {name} is a GeoTIFF DEM, which lies on the Earth: "
                             "the scenario needs `origin: {lat_deg, lon_deg, alt_amsl_ft}` to "
                             "place the ROI on it"])
    try:
        rasterio = require("rasterio", "a GeoTIFF terrain")
        warp = require("rasterio.warp", "a GeoTIFF terrain")
        frame = LocalFrame(origin)
        dst_crs = frame.crs
    except GeoUnavailable as exc:
        raise ScenarioError([f"{_WHERE}: {exc}"]) from None
    rows, cols = roi.shape
    cell_m = roi.cell_ft * M_PER_FT
    dst = np.full((rows, cols), np.nan)
    try:
        with rasterio.open(path, driver="GTiff") as src:
            _check_source(src, name)
            unit_ft = _unit_to_ft(src, name)
            window, src_transform, data = _read_window(rasterio, warp, src, frame, roi, name)
            src_crs = src.crs
        # finer DEM than the cells: average the pixels under each cell; else interpolate
        fine = min(window.width / cols, window.height / rows) > 2
        warp.reproject(source=data, destination=dst, src_transform=src_transform,
                       src_crs=src_crs, src_nodata=np.nan,
                       dst_transform=rasterio.Affine(cell_m, 0.0, 0.0, 0.0, -cell_m,
                                                     rows * cell_m),
                       dst_crs=dst_crs, dst_nodata=np.nan,
                       resampling=warp.Resampling.average if fine else warp.Resampling.bilinear)
    except ScenarioError:
        raise
    except (rasterio.errors.RasterioError, ValueError) as exc:  # CRSError is a ValueError
        raise ScenarioError([f"{_WHERE}: {name} is not a readable GeoTIFF ({exc})"]) from None
    heights = dst[::-1] * unit_ft - origin.alt_amsl_ft  # row 0 south (SPEC §2)
    bad = ~np.isfinite(heights)
    if bad.any():
        i, j = (int(v) for v in np.argwhere(bad)[0])
        lon, lat = frame.lonlat((j + 0.5) * roi.cell_ft, (i + 0.5) * roi.cell_ft)
        raise ScenarioError([f"{_WHERE}: {name} does not cover the ROI: {int(bad.sum()):,} of "
                             f"{bad.size:,} cells have no DEM height (first at row {i}, col {j},"
                             f" lat {float(lat):.6f}, lon {float(lon):.6f})"])
    return np.ascontiguousarray(heights)


def _check_source(src, name: str) -> None:
    if src.count < 1:
        raise ScenarioError([f"{_WHERE}: {name} has no raster band"])
    if src.crs is None:
        raise ScenarioError([f"{_WHERE}: {name} has no coordinate reference system; a DEM "
                             "must say where it lies (a GeoTIFF with its CRS)"])
    if np.dtype(src.dtypes[0]).kind not in "fiu":
        raise ScenarioError([f"{_WHERE}: {name} band 1 has dtype {src.dtypes[0]}; heights must "
                             "be plain real numbers"])


def _unit_to_ft(src, name: str) -> float:
    unit = (src.units[0] or "").strip().lower() if src.units else ""
    if unit not in _UNITS_FT:
        raise ScenarioError([f"{_WHERE}: {name} band 1 declares the vertical unit {unit!r}; "
                             "known: metres (or none) and feet"])
    return _UNITS_FT[unit]


def _read_window(rasterio, warp, src, frame: LocalFrame, roi: Roi, name: str):
    """The DEM pixels under the ROI (two pixels of margin) as float64, nodata as NaN."""
    k = np.linspace(0.0, 1.0, 33)
    e = np.concatenate([k * roi.width_ft, np.full_like(k, roi.width_ft),
                        k[::-1] * roi.width_ft, np.zeros_like(k)])
    n = np.concatenate([np.zeros_like(k), k * roi.height_ft, np.full_like(k, roi.height_ft),
                        k[::-1] * roi.height_ft])
    lon, lat = frame.lonlat(e, n)
    xs, ys = warp.transform("EPSG:4326", src.crs, lon.tolist(), lat.tolist())
    win = rasterio.windows.from_bounds(min(xs), min(ys), max(xs), max(ys), src.transform)
    full = rasterio.windows.Window(0, 0, src.width, src.height)
    col0, row0 = math.floor(win.col_off) - 2, math.floor(win.row_off) - 2
    col1 = math.ceil(win.col_off + win.width) + 2
    row1 = math.ceil(win.row_off + win.height) + 2
    win = rasterio.windows.Window(col0, row0, col1 - col0, row1 - row0)
    try:
        win = win.intersection(full)
    except rasterio.errors.WindowError:
        raise ScenarioError([f"{_WHERE}: {name} does not cover the ROI (its extent "
                             f"{tuple(round(b, 6) for b in src.bounds)} in {src.crs} misses "
                             "it)"]) from None
    if win.width * win.height > MAX_WINDOW_PIXELS:
        raise ScenarioError([f"{_WHERE}: {name} has {int(win.width * win.height):,} pixels under "
                             f"the ROI, more than the limit of {MAX_WINDOW_PIXELS:,}; resample "
                             "it coarser"])
    band = src.read(1, window=win, masked=True)
    # nodata (and non-finite) pixels take no part in the warp; a cell left without a valid
    # pixel around it is refused by the caller
    data = np.ma.filled(band.astype(np.float64), np.nan)
    data[~np.isfinite(data)] = np.nan
    return win, src.window_transform(win), data
