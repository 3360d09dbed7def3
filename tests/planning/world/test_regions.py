import dataclasses

import numpy as np
import pytest

from planning.world.regions import rasterize, taxicab_depth
from planning.world.scenario import Region, Regions, Roi, Scenario, Uav


def _scenario(desired, forbidden=(), fr_margin_ft=0.0):
    return Scenario(
        name="t",
        roi=Roi(2000.0, 2000.0, 20.0),
        regions=Regions(tuple(desired), tuple(forbidden), fr_margin_ft=fr_margin_ft),
        uavs=(Uav("U", (0.0, 0.0, 1500.0), (0.0, 0.0, 1500.0), 100.0),),
    )


def _rect(rid, e0, n0, e1, n1):
    return Region(rid, np.array([[e0, n0], [e1, n0], [e1, n1], [e0, n1]], dtype=float))


def test_rectangle_cell_count_and_area():
    # 400 ft x 200 ft on cell edges: exactly 20 x 10 cells.
    s = _scenario([_rect("DR1", 200, 300, 600, 500)])
    r = rasterize(s)
    assert r.dr_cell_counts.tolist() == [200]
    assert r.dr_areas_ft2.tolist() == [80000.0]
    rows, cols = np.nonzero(r.dr_labels == 0)
    assert (rows.min(), rows.max(), cols.min(), cols.max()) == (15, 24, 10, 29)
    np.testing.assert_allclose(r.dr_centers[0], [400.0, 400.0])


def test_rectangle_off_grid_uses_cell_centres():
    # East 205..395 holds centres 210..390 (10 columns), north 100..155 centres 110..150 (3 rows).
    r = rasterize(_scenario([_rect("DR1", 205, 100, 395, 155)]))
    assert r.dr_cell_counts.tolist() == [10 * 3]


def test_labels_follow_file_order_and_are_disjoint():
    s = _scenario(
        [_rect("DR1", 100, 100, 300, 300), _rect("DR2", 500, 500, 700, 700)],
        [_rect("FR1", 1000, 1000, 1400, 1400)],
    )
    r = rasterize(s)
    assert r.dr_ids == ("DR1", "DR2") and r.fr_ids == ("FR1",)
    assert set(np.unique(r.dr_labels)) == {-1, 0, 1}
    assert not ((r.dr_labels >= 0) & (r.fr_labels >= 0)).any()
    assert r.fr_areas_ft2.tolist() == [160000.0]


def test_fr_penalty_is_taxicab_depth_of_square():
    # 9 x 9 cell square FR: border 1, centre 5.
    s = _scenario([_rect("DR1", 100, 100, 300, 300)], [_rect("FR1", 1000, 1000, 1180, 1180)])
    base = rasterize(s).fr_penalty_base
    inside = base > 0
    assert inside.sum() == 81
    rows, cols = np.nonzero(inside)
    border = (
        (rows == rows.min()) | (rows == rows.max()) | (cols == cols.min()) | (cols == cols.max())
    )
    assert (base[rows[border], cols[border]] == 1).all()
    assert base.max() == 5 and base[rows.min() + 4, cols.min() + 4] == 5
    assert base[~inside].sum() == 0


def test_taxicab_depth_is_four_connected():
    mask = np.zeros((7, 7), bool)
    mask[1:6, 1:6] = True
    d = taxicab_depth(mask)
    assert d[3, 3] == 3 and d[1, 1] == 1 and d[2, 2] == 2
    # A region touching the grid edge has depth 1 on the edge.
    full = taxicab_depth(np.ones((3, 3), bool))
    assert full[0, 1] == 1 and full[1, 1] == 2


def test_adjacent_frs_keep_their_own_borders():
    a = _rect("FR1", 1000, 1000, 1100, 1100)
    b = _rect("FR2", 1105, 1000, 1200, 1100)  # polygons 5 ft apart, cells side by side
    s = dataclasses.replace(_scenario([_rect("DR1", 100, 100, 300, 300)], [a, b]))
    r = rasterize(s)
    assert r.fr_penalty_base[r.fr_labels >= 0].max() == pytest.approx(3.0)


def test_fr_raster_grows_each_fr_by_its_margin_and_half_a_cell():
    from planning.world.geometry import distance_to_polygon, point_in_polygon

    fr = _rect("FR1", 1000, 1000, 1400, 1400)
    s = _scenario([_rect("DR1", 100, 100, 300, 300)], [fr], fr_margin_ft=100.0)
    labels = rasterize(s).fr_labels
    rows, cols = np.indices(labels.shape)
    east, north = (cols + 0.5) * 20.0, (rows + 0.5) * 20.0
    poly = fr.polygon
    near = np.zeros(labels.shape, dtype=bool)
    for i, j in zip(*np.nonzero((abs(east - 1200) < 700) & (abs(north - 1200) < 700)),
                    strict=True):
        p = (east[i, j], north[i, j])
        near[i, j] = point_in_polygon(p, poly) or distance_to_polygon(p, poly) <= 100.0
    assert (labels[near] == 0).all()  # every cell centre within the margin is forbidden
    # and a cell left outside holds no point within the margin (half a diagonal more)
    out = (labels < 0) & (abs(east - 1200) < 700) & (abs(north - 1200) < 700)
    d = np.array([distance_to_polygon((east[i, j], north[i, j]), poly)
                  for i, j in zip(*np.nonzero(out), strict=True)])
    assert d.min() >= 100.0 + 10.0 * np.sqrt(2.0) - 1e-6
    assert rasterize(s).fr_areas_ft2[0] > 400.0 * 400.0 + 4 * 400.0 * 100.0
