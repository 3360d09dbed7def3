"""GeoTIFF DEM terrain (SPEC §12): reprojection onto the cell grid, units, confinement."""

import shutil
from pathlib import Path

import numpy as np
import pytest
import rasterio
from rasterio.transform import from_origin

from planning.world.geo import FT_PER_M, LocalFrame
from planning.world.scenario import ScenarioError
from planning.world.terrain import make_terrain
from scenarios import shipped
from scenarios.loader import load_scenario

ROOT = Path(__file__).resolve().parents[3]
TINY_DEM = shipped("tiny-dem")
LAT0, LON0, DATUM = 36.538, -84.1446, 950.0


def _write_tif(path, data, *, west=LON0 - 0.01, north=LAT0 + 0.03, step=0.0005, crs="EPSG:4326",
               unit="m", nodata=None):
    kw = {"crs": crs} if crs else {}
    with rasterio.open(path, "w", driver="GTiff", width=data.shape[1], height=data.shape[0],
                       count=1, dtype=data.dtype, transform=from_origin(west, north, step, step),
                       nodata=nodata, **kw) as dst:
        dst.write(data, 1)
        if unit:
            dst.set_band_unit(1, unit)
    return (west, north, step)


def _scenario(folder: Path, tif_name="dem.tif", origin=True):
    text = TINY_DEM.read_text().replace("file: tiny-dem.tif", f"file: {tif_name}")
    if not origin:
        text = "\n".join(line for line in text.splitlines() if not line.startswith("origin:"))
    path = folder / "s.yaml"
    path.write_text(text)
    return path


def test_shipped_dem_scenario_loads_real_heights():
    s = load_scenario(TINY_DEM)
    t = make_terrain(s)
    assert t.heights_ft.shape == (300, 300)
    # the tile's real heights (298..440 m) less the 950 ft datum
    assert 0 < t.min_ft and t.max_ft < 440 * FT_PER_M - DATUM
    assert t.max_ft - t.min_ft > 200  # real relief, not flat


def test_linear_field_is_reproduced_on_the_grid(tmp_path):
    """Bilinear resampling of a field linear in lon/lat is exact: every cell checks."""
    west, north, step = LON0 - 0.01, LAT0 + 0.03, 0.0005
    rows, cols = 80, 80
    lon_c = west + (np.arange(cols) + 0.5) * step
    lat_c = north - (np.arange(rows) + 0.5) * step
    h = 300.0 + 4000.0 * (lon_c[None, :] - LON0) + 9000.0 * (lat_c[:, None] - LAT0)
    _write_tif(tmp_path / "dem.tif", h.astype(np.float32))
    s = load_scenario(_scenario(tmp_path))
    heights = make_terrain(s).heights_ft
    frame = LocalFrame(s.origin)
    c = s.roi.cell_ft
    j, i = np.meshgrid(np.arange(0, 300, 7), np.arange(0, 300, 7))
    lon, lat = frame.lonlat((j + 0.5) * c, (i + 0.5) * c)
    expect = (300.0 + 4000.0 * (lon - LON0) + 9000.0 * (lat - LAT0)) * FT_PER_M - DATUM
    np.testing.assert_allclose(heights[i, j], expect, atol=0.05)
    # row 0 is south: the field grows to the north
    assert heights[-1].mean() > heights[0].mean()


def test_feet_unit_and_a_projected_crs(tmp_path):
    frame = LocalFrame(load_scenario(TINY_DEM).origin)
    # a UTM zone 16N DEM in feet, constant 1500 ft
    import pyproj

    x, y = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:32616", always_xy=True).transform(
        *frame.lonlat(-500.0, 7000.0))
    _write_tif(tmp_path / "dem.tif", np.full((40, 40), 1500.0, dtype=np.float32), west=x,
               north=y, step=60.0, crs="EPSG:32616", unit="ft")
    heights = make_terrain(load_scenario(_scenario(tmp_path))).heights_ft
    np.testing.assert_allclose(heights, 1500.0 - DATUM, atol=1e-6)


def test_refusals(tmp_path):
    data = np.full((80, 80), 320, dtype=np.int16)
    _write_tif(tmp_path / "dem.tif", data)
    with pytest.raises(ScenarioError) as exc:
        load_scenario(_scenario(tmp_path, origin=False))
    assert exc.value.problems[0].startswith("terrain.file: dem.tif is a GeoTIFF DEM")
    assert "origin" in exc.value.problems[0]

    _write_tif(tmp_path / "small.tif", data[:10, :10])  # covers a corner only
    with pytest.raises(ScenarioError, match=r"terrain.file: small.tif does not cover the ROI"):
        load_scenario(_scenario(tmp_path, "small.tif"))

    _write_tif(tmp_path / "far.tif", data, west=10.0, north=50.0)  # another continent
    with pytest.raises(ScenarioError, match=r"terrain.file: far.tif does not cover the ROI"):
        load_scenario(_scenario(tmp_path, "far.tif"))

    _write_tif(tmp_path / "nocrs.tif", data, crs=None)
    with pytest.raises(ScenarioError) as exc:
        load_scenario(_scenario(tmp_path, "nocrs.tif"))
    assert exc.value.problems == [
        "terrain.file: nocrs.tif has no coordinate reference system; a DEM must say where it "
        "lies (a GeoTIFF with its CRS)"]

    _write_tif(tmp_path / "holes.tif", np.full((80, 80), -9999, dtype=np.int16), nodata=-9999)
    with pytest.raises(ScenarioError, match=r"holes.tif does not cover the ROI: 90,000 of"):
        load_scenario(_scenario(tmp_path, "holes.tif"))

    _write_tif(tmp_path / "furlong.tif", data, unit="furlong")
    with pytest.raises(ScenarioError, match=r"vertical unit 'furlong'"):
        load_scenario(_scenario(tmp_path, "furlong.tif"))


def test_confinement_and_other_gdal_formats_are_refused(tmp_path):
    inner = tmp_path / "scn"
    inner.mkdir()
    _write_tif(tmp_path / "outside.tif", np.full((80, 80), 320, dtype=np.int16))
    with pytest.raises(ScenarioError, match=r"leads outside the scenario file's folder"):
        load_scenario(_scenario(inner, "../outside.tif"))
    # a VRT pointing at the file outside: not a TIFF, so read as .npy and refused
    (inner / "dem.tif").write_text(f'<VRTDataset rasterXSize="80" rasterYSize="80">'
                                   f'<SourceFilename>{tmp_path / "outside.tif"}</SourceFilename>'
                                   "</VRTDataset>")
    with pytest.raises(ScenarioError, match=r"terrain.file: dem.tif is not a readable .npy"):
        load_scenario(_scenario(inner))


def test_missing_geo_extra_is_a_scenario_error(tmp_path, monkeypatch):
    import planning.world.dem as dem
    from planning.world.geo import GeoUnavailable

    def missing(package, what):
        raise GeoUnavailable(what, package)

    monkeypatch.setattr(dem, "require", missing)
    shutil.copy(ROOT / "scenarios" / "tiny-dem.tif", tmp_path / "dem.tif")
    with pytest.raises(ScenarioError) as exc:
        load_scenario(_scenario(tmp_path))
    assert exc.value.problems == [
        "terrain.file: a GeoTIFF terrain needs rasterio, which comes with the geo extra: "
        "pip install 'uavplan[geo]'"]


def test_run_directory_copy_takes_the_dem_along(tmp_path):
    import yaml

    from planning.world.files import copy_named_files, named_files

    doc = yaml.safe_load(TINY_DEM.read_text())
    assert named_files(doc) == [("terrain.file", "tiny-dem.tif")]
    copies = copy_named_files(TINY_DEM.parent, doc, tmp_path)
    assert [p.name for p in copies] == ["tiny-dem.tif"]
    shutil.copy(TINY_DEM, tmp_path / "scenario.yaml")
    copied = make_terrain(load_scenario(tmp_path / "scenario.yaml")).heights_ft
    np.testing.assert_array_equal(copied, make_terrain(load_scenario(TINY_DEM)).heights_ft)
