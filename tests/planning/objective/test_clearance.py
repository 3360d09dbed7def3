"""Clearances on the exact geometry ([13/14]): FR polygons and the ROI's edge."""

import math

import numpy as np
import pytest

from planning.objective.clearance import edge_clearance_ft, fr_clearance_ft, region_seconds
from planning.world.geometry import distance_to_polygon, point_in_polygon

FR = np.array([[1000.0, 1000.0], [1400.0, 1000.0], [1400.0, 1400.0], [1000.0, 1400.0]])


def _line(p, q, speed=75.0, dt=0.1):
    p, q = np.asarray(p, float), np.asarray(q, float)
    n = int(np.hypot(*(q - p)) / (speed * dt)) + 1
    u = np.linspace(0.0, 1.0, n)
    pts = p + u[:, None] * (q - p)
    return pts[:, 0], pts[:, 1]


def test_a_path_beside_an_fr_keeps_its_exact_distance():
    e, n = _line((0.0, 1500.0), (2500.0, 1500.0))  # 100 ft north of the FR's top edge
    assert fr_clearance_ft(e, n, [FR]) == pytest.approx(100.0)
    e, n = _line((0.0, 0.0), (2500.0, 2500.0 - 2 * 1400.0 + 100.0))
    # a straight line passing the FR's corner (1400, 1000) at its nearest: the polyline's
    # own distance, not the samples' (the brute force over fine points agrees)
    e2, n2 = _line((0.0, -1300.0), (2600.0, 1300.0), speed=1.0)
    brute = min(distance_to_polygon((a, b), FR) for a, b in zip(e2[::7], n2[::7], strict=True))
    got = fr_clearance_ft(*_line((0.0, -1300.0), (2600.0, 1300.0)), [FR])
    assert got == pytest.approx(brute, abs=0.5)
    assert fr_clearance_ft(e, n, []) == math.inf


def test_a_corner_clip_the_raster_misses_is_flagged_by_the_polygon():
    # 0.4 s at 75 ft/s through the FR's corner: 30 ft of track, at most 4 ft inside; the
    # corner lies 5 ft into a cell whose centre is outside the FR
    fr = FR + np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 5.0], [0.0, 5.0]])
    corner = np.array([1405.0, 1405.0])
    d = np.array([1.0, -1.0]) / math.sqrt(2.0)  # along the corner's diagonal cut
    depth = 4.0
    centre = corner - depth * np.array([1.0, 1.0]) / math.sqrt(2.0)
    e, n = _line(centre - 15.0 * d - 500.0 * d, centre + 15.0 * d + 500.0 * d)
    inside = np.array([point_in_polygon((a, b), fr) for a, b in zip(e, n, strict=True)])
    assert 0.2 <= inside.sum() * 0.1 <= 0.6  # about 0.4 s inside the polygon
    # on the 20 ft raster no sample's cell centre is inside the FR: the raster misses it
    cells = np.stack([(np.floor(e / 20.0) + 0.5) * 20.0, (np.floor(n / 20.0) + 0.5) * 20.0], 1)
    assert not any(point_in_polygon(c, fr) for c in cells)
    c = fr_clearance_ft(e, n, [fr])
    assert -depth / math.sqrt(2.0) - 1e-6 <= c < 0  # flagged: the deepest sample, negative


def test_edge_clearance_leaves_out_the_start_and_the_end():
    e, n = _line((0.0, 0.0), (3000.0, 150.0))  # from the ROI's corner, then 150 ft up
    e = np.concatenate([e, np.linspace(3000.0, 4000.0, 20)])
    n = np.concatenate([n, np.full(20, 150.0)])
    got = edge_clearance_ft(e, n, (5000.0, 5000.0), (0.0, 0.0, 0.0), (4000.0, 150.0, 0.0),
                            100.0)
    # the first 300 ft (3 margins) from the start and the last from the end are exempt
    keep = (np.hypot(e, n) > 300.0) & (np.hypot(e - 4000.0, n - 150.0) > 300.0)
    want = np.minimum(np.minimum(e, 5000.0 - e), np.minimum(n, 5000.0 - n))[keep].min()
    assert got == pytest.approx(want) and 0 < got < 150.0
    out = edge_clearance_ft(np.array([2000.0, 2500.0]), np.array([-40.0, 500.0]),
                            (5000.0, 5000.0), (0.0, 4000.0), (0.0, 4000.0), 100.0)
    assert out == pytest.approx(-40.0)  # outside the ROI: negative


def test_region_seconds_count_the_exact_fr_and_roi_not_the_margins():
    dt = 0.1
    # straight through the FR's middle at 75 ft/s: 400 ft inside it is 5.33 s
    e, n = _line((0.0, 1200.0), (2500.0, 1200.0), dt=dt)
    forbidden, outside = region_seconds(e, n, dt, [FR], (3000.0, 3000.0), (0.0, 1200.0),
                                        (2500.0, 1200.0), 100.0)
    assert forbidden == pytest.approx(400.0 / 75.0, abs=2 * dt) and outside == 0.0
    # 50 ft from the FR and the ROI's edge: inside both margins, outside neither region
    e, n = _line((1450.0, 500.0), (1450.0, 2950.0), dt=dt)
    assert region_seconds(e, n, dt, [FR], (3000.0, 3000.0), (0.0, 0.0), (0.0, 0.0),
                          100.0) == (0.0, 0.0)
    # 150 ft beyond the north edge and back, away from start and final: 4 s at 75 ft/s
    e, n = _line((1500.0, 2700.0), (1500.0, 3150.0), dt=dt)
    e, n = np.r_[e, e[::-1]], np.r_[n, n[::-1]]
    _, outside = region_seconds(e, n, dt, [], (3000.0, 3000.0), (0.0, 0.0), (0.0, 0.0), 100.0)
    assert outside == pytest.approx(2 * 150.0 / 75.0, abs=2 * dt)
    # the same near the final point (within its exemption disc) is not counted
    _, outside = region_seconds(e, n, dt, [], (3000.0, 3000.0), (0.0, 0.0), (1500.0, 3000.0),
                                100.0)
    assert outside == 0.0
