"""Terrain heights on the ROI's cell grid (§6): diamond-square, a ``.npy`` file or a DEM.

Heights are in feet above the datum, one value per cell centre: ``heights_ft[i, j]`` is the
height at ``(east, north) = ((j + 0.5) c, (i + 0.5) c)`` (SPEC §2). Between centres the
height is bilinear; beyond the outer centres it is held constant.

A terrain file is untrusted input: it must lie in the scenario file's folder (or below it,
symlinks followed), is read with ``allow_pickle=False`` after its header has been checked
(shape, a plain real dtype), and must hold finite heights. A file that starts like a TIFF is a
GeoTIFF DEM instead, resampled to the cell grid around the scenario's ``origin``
(:mod:`planning.world.dem`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np

from planning.world.files import scenario_file
from planning.world.scenario import Scenario, ScenarioError

__all__ = [
    "Terrain",
    "bilinear_height",
    "diamond_square",
    "load_terrain_file",
    "make_terrain",
    "terrain_file_path",
]

_WHERE = "terrain.file"
# A .npy header is a short dict literal; numpy's own default cap.
_MAX_NPY_HEADER = 10_000


@dataclass(frozen=True, eq=False)
class Terrain:
    """Heights on the cell grid.

    Parameters
    ----------
    heights_ft : numpy.ndarray
        ``(rows, cols)`` float64, height at each cell centre (read-only).
    cell_ft : float
        Cell edge.

    Raises
    ------
    ValueError
        If the heights are not a finite 2-D array or the cell is not positive.
    """

    heights_ft: np.ndarray
    cell_ft: float

    def __post_init__(self):
        h = np.ascontiguousarray(self.heights_ft, dtype=np.float64)
        if h.ndim != 2 or min(h.shape) < 2 or not np.isfinite(h).all():
            raise ValueError("terrain heights must be a finite 2-D array of at least 2 x 2")
        if not self.cell_ft > 0:
            raise ValueError("cell_ft must be > 0")
        h.setflags(write=False)
        object.__setattr__(self, "heights_ft", h)

    @property
    def min_ft(self) -> float:
        """Lowest height."""
        return float(self.heights_ft.min())

    @property
    def max_ft(self) -> float:
        """Highest height."""
        return float(self.heights_ft.max())

    def height_at(self, east, north) -> np.ndarray | float:
        """Bilinear height at ``(east, north)`` (scalars or equal-shape arrays), in ft."""
        e = np.asarray(east, dtype=np.float64)
        n = np.asarray(north, dtype=np.float64)
        out = _bilinear_many(self.heights_ft, self.cell_ft, e.ravel(), n.ravel()).reshape(e.shape)
        return float(out) if out.ndim == 0 else out


@numba.njit(cache=True, nogil=True)
def bilinear_height(heights, cell_ft, east, north):
    """Bilinear height at one point; numba-compiled, callable from other kernels.

    Parameters
    ----------
    heights : numpy.ndarray
        ``(rows, cols)`` float64 heights at cell centres.
    cell_ft : float
        Cell edge.
    east, north : float
        Query point in ft.
    """
    rows, cols = heights.shape
    x = east / cell_ft - 0.5
    y = north / cell_ft - 0.5
    x = min(max(x, 0.0), cols - 1.0)
    y = min(max(y, 0.0), rows - 1.0)
    j = min(int(x), cols - 2)
    i = min(int(y), rows - 2)
    fx = x - j
    fy = y - i
    h00 = heights[i, j]
    h01 = heights[i, j + 1]
    h10 = heights[i + 1, j]
    h11 = heights[i + 1, j + 1]
    return (h00 * (1.0 - fx) + h01 * fx) * (1.0 - fy) + (h10 * (1.0 - fx) + h11 * fx) * fy


@numba.njit(cache=True, nogil=True)
def _bilinear_many(heights, cell_ft, east, north):
    out = np.empty(east.shape[0])
    for k in range(east.shape[0]):
        out[k] = bilinear_height(heights, cell_ft, east[k], north[k])
    return out


def diamond_square(n: int, roughness: float, rng: np.random.Generator) -> np.ndarray:
    """Random midpoint displacement on a ``(2**n + 1)``-point square grid (§6).

    Four random corner seeds; at each level the diamond step sets square centres to the mean
    of their corners and the square step sets edge midpoints to the mean of their (3 or 4)
    diamond neighbours, each plus a uniform displacement whose amplitude is multiplied by
    ``roughness`` from one level to the next.

    Parameters
    ----------
    n : int
        Grid exponent, ``n >= 1``.
    roughness : float
        Amplitude ratio between successive levels, in (0, 1]; larger is rougher.
    rng : numpy.random.Generator
        The only source of randomness.

    Returns
    -------
    numpy.ndarray
        ``(2**n + 1, 2**n + 1)`` float64 heights with arbitrary scale.
    """
    size = 2**n + 1
    g = np.zeros((size, size))
    g[:: size - 1, :: size - 1] = rng.uniform(-1.0, 1.0, (2, 2))
    step, amp = size - 1, 1.0
    while step > 1:
        half = step // 2
        # Diamond step: centres of all squares of this level.
        corners = (
            g[0:-1:step, 0:-1:step]
            + g[0:-1:step, step::step]
            + g[step::step, 0:-1:step]
            + g[step::step, step::step]
        )
        shape = corners.shape
        g[half::step, half::step] = corners / 4.0 + amp * rng.uniform(-1.0, 1.0, shape)
        # Square step: edge midpoints; rows of kind A (i % step == 0, j odd multiple of half)
        # and kind B (i odd multiple of half, j % step == 0).
        for i0, j0 in ((0, half), (half, 0)):
            ii, jj = np.meshgrid(
                np.arange(i0, size, step), np.arange(j0, size, step), indexing="ij"
            )
            total = np.zeros(ii.shape)
            count = np.zeros(ii.shape)
            for di, dj in ((-half, 0), (half, 0), (0, -half), (0, half)):
                ni, nj = ii + di, jj + dj
                ok = (ni >= 0) & (ni < size) & (nj >= 0) & (nj < size)
                total[ok] += g[ni[ok], nj[ok]]
                count[ok] += 1
            g[ii, jj] = total / count + amp * rng.uniform(-1.0, 1.0, ii.shape)
        step = half
        amp *= roughness
    return g


def terrain_file_path(base_dir: Path, name: str) -> Path:
    """Resolve ``terrain.file`` against the scenario's folder, refusing paths that leave it.

    :func:`planning.world.files.scenario_file` for ``terrain.file``.

    Raises
    ------
    ScenarioError
        If the path cannot be resolved or ends outside ``base_dir``.
    """
    return scenario_file(base_dir, name, _WHERE)


def load_terrain_file(path: Path, shape: tuple[int, int]) -> np.ndarray:
    """Read heights from a ``.npy`` file and check them against the cell grid.

    The header is read and checked first (format, shape, a plain integer or float dtype), so
    a pickled or oversized file is refused before any data is read; the data are then read
    with ``allow_pickle=False``.

    Raises
    ------
    ScenarioError
        If the file is missing, unreadable, not a ``.npy`` array of plain numbers, of the
        wrong shape or not finite (problems under ``terrain.file``).
    """
    if not path.is_file():
        raise ScenarioError([f"{_WHERE}: {path} does not exist"])
    file_shape, dtype = _npy_header(path)
    if dtype.hasobject:
        raise ScenarioError(
            [
                f"{_WHERE}: {path.name} holds Python objects (dtype {dtype}), which would need "
                "unpickling: refused; save plain float heights with numpy.save"
            ]
        )
    if dtype.kind not in "fiu" or dtype.fields is not None:
        raise ScenarioError([f"{_WHERE}: {path.name} has dtype {dtype}; heights must be "
                             "plain real numbers (float or integer)"])
    if file_shape != shape:
        raise ScenarioError(
            [
                f"{_WHERE}: shape {file_shape} does not match the ROI cell grid {shape} "
                "(rows=north, cols=east)"
            ]
        )
    try:
        heights = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise ScenarioError(
            [f"{_WHERE}: {path.name} is not a readable .npy array ({exc})"]
        ) from None
    return _finite_heights(path, heights)


def _npy_header(path: Path) -> tuple[tuple[int, ...], np.dtype]:
    """Shape and dtype from a ``.npy`` header, without reading the data.

    Raises
    ------
    ScenarioError
        If the file is not a ``.npy`` array (a pickle, an ``.npz``, anything else).
    """
    fmt = np.lib.format
    try:
        with open(path, "rb") as f:
            version = fmt.read_magic(f)
            if version == (1, 0):
                file_shape, _, dtype = fmt.read_array_header_1_0(f, _MAX_NPY_HEADER)
            elif version == (2, 0):
                file_shape, _, dtype = fmt.read_array_header_2_0(f, _MAX_NPY_HEADER)
            else:
                raise ValueError(f"unsupported .npy format version {version}")
    except (OSError, ValueError, SyntaxError) as exc:
        raise ScenarioError(
            [f"{_WHERE}: {path.name} is not a readable .npy array ({exc})"]
        ) from None
    return tuple(file_shape), dtype


def _finite_heights(path: Path, heights: np.ndarray) -> np.ndarray:
    """``heights`` as float64, refusing NaN and infinities (with the first bad cell)."""
    heights = heights.astype(np.float64)
    bad = ~np.isfinite(heights)
    if bad.any():
        row, col = (int(v) for v in np.argwhere(bad)[0])
        raise ScenarioError(
            [
                f"{_WHERE}: {path.name} has {int(bad.sum()):,} heights that are NaN or "
                f"infinite (first at row {row}, col {col}); heights must be finite numbers"
            ]
        )
    return heights


def make_terrain(scenario: Scenario) -> Terrain:
    """The scenario's terrain on its cell grid, deterministic for the terrain seed.

    Diamond-square runs on the smallest ``(2**n + 1)`` grid covering the cell grid, is cropped to
    it and scaled to ``[min_ft, max_ft]``.

    Raises
    ------
    ScenarioError
        If a terrain file is outside the scenario's folder, missing, or does not fit the grid
    (a DEM: see :func:`planning.world.dem.load_dem`).
    """
    spec, roi = scenario.terrain, scenario.roi
    rows, cols = roi.shape
    if spec.method == "file":
        path = terrain_file_path(scenario.base_dir, spec.file)
        from planning.world.dem import is_geotiff, load_dem

        if is_geotiff(path):
            heights = load_dem(path, roi, scenario.origin)
        else:
            heights = load_terrain_file(path, (rows, cols))
    else:
        n = max(1, int(np.ceil(np.log2(max(rows, cols, 2) - 1))))
        rng = np.random.default_rng(spec.seed)
        raw = diamond_square(n, spec.roughness, rng)[:rows, :cols]
        lo, hi = raw.min(), raw.max()
        heights = spec.min_ft + (raw - lo) * ((spec.max_ft - spec.min_ft) / (hi - lo))
    return Terrain(heights, roi.cell_ft)
