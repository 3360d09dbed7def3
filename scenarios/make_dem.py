"""Build ``scenarios/tiny-dem.tif``, the small real DEM of ``scenarios/tiny-dem.yaml``.

Source: ``jacksboro_fault_dem.npz``, the sample elevation model matplotlib ships in
``matplotlib/mpl-data/sample_data`` (``matplotlib.cbook.get_sample_data``), distributed under
matplotlib's licence. It is a real 3 arc-second (about 90 m) grid of heights in metres above
sea level over the Jacksboro fault, Tennessee, USA (344 x 403 pixels, 36.446-36.733 N,
84.414-84.078 W); its ``xmin``/``ymax`` fields (which matplotlib's examples read as the grid's
extent) are the outer pixel edges, and row 0 is the north edge. matplotlib does not document
where it took the grid from; its 3 arc-second spacing on whole multiples of 3" is that of the
USGS / SRTM 3" products.

This script crops a 32 x 40-pixel tile (about 3.0 x 3.0 km) of moderate relief (about
130 m under the ROI) and writes it as a GeoTIFF in EPSG:4326, int16 metres, with the source
named in its description tag. Run it from the repository root with the ``geo`` and ``plot``
extras installed::

    python -m scenarios.make_dem
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["COL0", "COLS", "ROW0", "ROWS", "build"]

#: The tile in the source grid (rows from the north edge, columns from the west edge).
ROW0, COL0, ROWS, COLS = 208, 316, 32, 40
OUT = Path(__file__).resolve().parent / "tiny-dem.tif"


def build(out: Path = OUT) -> Path:
    """Write the tile to ``out``; return the path."""
    import matplotlib.cbook as cbook
    import rasterio
    from rasterio.transform import from_origin

    with np.load(cbook.get_sample_data("jacksboro_fault_dem.npz", asfileobj=False)) as dem:
        z = dem["elevation"]
        dx, dy = float(dem["dx"]), float(dem["dy"])
        west0, north0 = float(dem["xmin"]), float(dem["ymin"])  # "ymin" is the north edge
    tile = np.ascontiguousarray(z[ROW0:ROW0 + ROWS, COL0:COL0 + COLS], dtype=np.int16)
    transform = from_origin(west0 + COL0 * dx, north0 - ROW0 * dy, dx, dy)
    with rasterio.open(out, "w", driver="GTiff", width=COLS, height=ROWS, count=1,
                       dtype="int16", crs="EPSG:4326", transform=transform) as dst:
        dst.write(tile, 1)
        dst.set_band_unit(1, "m")
        dst.update_tags(TIFFTAG_IMAGEDESCRIPTION=(
            "Heights (m above sea level) cropped from matplotlib's sample DEM "
            f"jacksboro_fault_dem.npz, rows {ROW0}-{ROW0 + ROWS - 1}, "
            f"cols {COL0}-{COL0 + COLS - 1} (Jacksboro fault, Tennessee, USA)"))
    return out


if __name__ == "__main__":
    print(build())
