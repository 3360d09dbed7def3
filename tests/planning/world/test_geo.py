"""The ROI's frame on WGS84 (SPEC §12): origin validation, the tangent plane, corners."""

import math

import numpy as np
import pyproj
import pytest

from planning.world.geo import M_PER_FT, LocalFrame
from planning.world.scenario import Origin, Roi, ScenarioError
from scenarios import shipped
from scenarios.loader import parse_scenario

ORIGIN = Origin(36.538, -84.1446, 950.0)


def test_origin_bounds_and_finiteness():
    for bad, where in (({"lat_deg": 85.5, "lon_deg": 0}, "lat_deg"),
                       ({"lat_deg": -90, "lon_deg": 0}, "lat_deg"),
                       ({"lat_deg": 10, "lon_deg": 181}, "lon_deg"),
                       ({"lat_deg": math.nan, "lon_deg": 0}, "lat_deg"),
                       ({"lat_deg": 10, "lon_deg": 0, "alt_amsl_ft": math.inf}, "alt_amsl_ft")):
        with pytest.raises(ScenarioError) as exc:
            Origin(**bad)
        assert exc.value.problems[0].startswith(where), exc.value.problems
    assert Origin(85, -180).alt_amsl_ft == 0.0


def test_origin_key_in_a_scenario_file():
    text = shipped("tiny").read_text()
    s = parse_scenario(text + "origin: {lat_deg: 47.4, lon_deg: 8.55, alt_amsl_ft: 1400}\n")
    assert s.origin == Origin(47.4, 8.55, 1400.0)
    assert s.to_dict()["origin"] == {"lat_deg": 47.4, "lon_deg": 8.55, "alt_amsl_ft": 1400.0}
    assert parse_scenario(text).origin is None
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(text + "origin: {lat_deg: 89, lon_deg: 8}\n")
    assert exc.value.problems == ["origin.lat_deg: must be in [-85, 85] deg, got 89"]
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(text + "origin: {lat: 47, lon_deg: 8}\n")
    assert any(p.startswith("origin.lat:") for p in exc.value.problems)


def test_frame_is_the_topocentric_tangent_plane():
    """East/North of a ground point = PROJ's topocentric E, N of its foot on the ellipsoid."""
    frame = LocalFrame(ORIGIN)
    rng = np.random.default_rng(3)
    e, n = rng.uniform(-30000, 30000, 20), rng.uniform(-30000, 30000, 20)
    lon, lat = frame.lonlat(e, n)
    topo = pyproj.Transformer.from_pipeline(
        "+proj=pipeline +step +proj=axisswap +order=2,1 +step +proj=unitconvert +xy_in=deg "
        "+xy_out=rad +step +proj=cart +ellps=WGS84 +step +proj=topocentric +ellps=WGS84 "
        f"+lat_0={ORIGIN.lat_deg} +lon_0={ORIGIN.lon_deg} +h_0=0")
    te, tn, _ = topo.transform(lat, lon, np.zeros_like(lat))
    np.testing.assert_allclose(te / M_PER_FT, e, atol=1e-6)
    np.testing.assert_allclose(tn / M_PER_FT, n, atol=1e-6)
    back_e, back_n = frame.local(lon, lat)
    np.testing.assert_allclose(back_e, e, atol=1e-6)
    np.testing.assert_allclose(back_n, n, atol=1e-6)


def test_corners_and_distances_match_the_geodesic():
    frame = LocalFrame(ORIGIN)
    roi = Roi(20000, 20000)
    corners = frame.corners(roi)
    assert [c[0] for c in corners] == ["SW", "SE", "NE", "NW"]
    assert corners[0][1:] == pytest.approx((ORIGIN.lat_deg, ORIGIN.lon_deg), abs=1e-12)
    geod = pyproj.Geod(ellps="WGS84")
    _, _, se = geod.inv(ORIGIN.lon_deg, ORIGIN.lat_deg, corners[1][2], corners[1][1])
    _, _, nw = geod.inv(ORIGIN.lon_deg, ORIGIN.lat_deg, corners[3][2], corners[3][1])
    # 20,000 ft along the tangent plane is 20,000 ft on the ellipsoid within 0.1 ft
    assert se / M_PER_FT == pytest.approx(20000, abs=0.1)
    assert nw / M_PER_FT == pytest.approx(20000, abs=0.1)
    assert corners[3][2] == pytest.approx(ORIGIN.lon_deg, abs=1e-12)  # north is north
    assert frame.amsl_ft(1000.0) == pytest.approx(1950.0)


def test_validate_prints_the_corners(capsys):
    from orchestrator.cli import main

    assert main(["validate", str(shipped("tiny-dem"))]) == 0
    out = capsys.readouterr().out
    assert "origin    ROI (0, 0) at 36.538000, -84.144600" in out
    assert "corners   SW 36.538000, -84.144600  SE 36.53" in out
    assert main(["validate", str(shipped("tiny"))]) == 0
    assert "origin    none" in capsys.readouterr().out
