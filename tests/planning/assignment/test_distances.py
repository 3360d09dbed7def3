"""FR-aware distances (§5.3.1): visibility graph and the paper's pattern search."""

import itertools
import pickle
from pathlib import Path

import numpy as np
import pytest

from planning.assignment.distances import (
    DistanceTable,
    distance_matrix,
    generalized_pattern_search,
    inflate_polygon,
    inside_length,
)
from planning.world.geometry import polygon_area, segment_crosses_polygon

ROOT = Path(__file__).resolve().parents[3]
SQUARE = np.array([[4000.0, -1000.0], [6000.0, -1000.0], [6000.0, 1000.0], [4000.0, 1000.0]])
PAPER = ("paper-s1", "paper-s2", "paper-s3")


def _ids(n):
    return [f"P{i}" for i in range(n)]


def _euclid(pts):
    return np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=-1)


def _blocked_pairs(pts, polys):
    """Pairs whose straight segment enters some (original) FR."""
    out = np.zeros((len(pts), len(pts)), dtype=bool)
    for i in range(len(pts)):
        for j in range(i + 1, len(pts)):
            out[i, j] = out[j, i] = any(
                segment_crosses_polygon(pts[i], pts[j], p) for p in polys)
    return out


@pytest.fixture(scope="module")
def paper_tables():
    from planning.assignment.problem import scenario_points
    from scenarios.loader import load_scenario

    tables = {}
    for name in PAPER:
        sc = load_scenario(ROOT / "scenarios" / f"{name}.yaml", check_environment=False)
        pts, ids = scenario_points(sc)
        frs = [r.polygon for r in sc.regions.forbidden]
        tables[name] = (
            pts, frs,
            distance_matrix(pts, ids, frs, method="visibility"),
            distance_matrix(pts, ids, frs, method="pattern-search"),
        )
    return tables


@pytest.mark.parametrize("method", ["visibility", "pattern-search"])
def test_straight_distance_without_forbidden_regions(method):
    rng = np.random.default_rng(3)
    pts = rng.uniform(0, 20000, size=(7, 2))
    table = distance_matrix(pts, _ids(7), [], method=method)
    np.testing.assert_allclose(table.distance_ft, _euclid(pts), rtol=1e-12, atol=1e-9)
    assert all(len(table.waypoints[i][j]) == 2 for i in range(7) for j in range(7) if i != j)


@pytest.mark.parametrize("method", ["visibility", "pattern-search"])
def test_straight_distance_when_the_fr_is_not_in_the_way(method):
    pts = np.array([[0.0, 5000.0], [10000.0, 5000.0], [0.0, 8000.0]])
    table = distance_matrix(pts, _ids(3), [SQUARE], method=method)
    np.testing.assert_allclose(table.distance_ft, _euclid(pts), rtol=1e-12)


def test_visibility_is_exact_around_a_square():
    pts = np.array([[0.0, 0.0], [10000.0, 0.0]])
    exact = 2 * np.hypot(4000.0, 1000.0) + 2000.0  # around two corners, along one edge
    table = distance_matrix(pts, ["a", "b"], [SQUARE], inflate_ft=0.0)
    assert table.distance_ft[0, 1] == pytest.approx(exact, rel=1e-12)
    inflated = distance_matrix(pts, ["a", "b"], [SQUARE], inflate_ft=10.0)
    assert exact < inflated.distance_ft[0, 1] < exact + 40.0
    np.testing.assert_allclose(inflated.waypoints[0][1][[0, -1]], pts)
    np.testing.assert_allclose(inflated.waypoints[1][0], inflated.waypoints[0][1][::-1])


def test_pattern_search_detours_with_one_joint():
    pts = np.array([[0.0, 0.0], [10000.0, 0.0]])
    vis = distance_matrix(pts, ["a", "b"], [SQUARE])
    ps = distance_matrix(pts, ["a", "b"], [SQUARE], method="pattern-search")
    assert len(ps.waypoints[0][1]) == 3  # fewest segments first: one joint suffices
    assert vis.distance_ft[0, 1] <= ps.distance_ft[0, 1] < 1.05 * vis.distance_ft[0, 1]
    assert not any(segment_crosses_polygon(a, b, SQUARE)
                   for a, b in zip(ps.waypoints[0][1][:-1], ps.waypoints[0][1][1:], strict=True))


@pytest.mark.parametrize("name", PAPER)
def test_visibility_never_longer_than_pattern_search(paper_tables, name):
    _, _, vis, ps = paper_tables[name]
    assert np.all(vis.distance_ft <= ps.distance_ft * (1 + 1e-9) + 1e-6)


@pytest.mark.parametrize("name", PAPER)
def test_both_methods_straight_where_nothing_blocks(paper_tables, name):
    pts, frs, vis, ps = paper_tables[name]
    clear = ~_blocked_pairs(pts, [inflate_polygon(f, 10.0) for f in frs])
    straight = _euclid(pts)
    np.testing.assert_allclose(vis.distance_ft[clear], straight[clear], rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(ps.distance_ft[clear], straight[clear], rtol=1e-9, atol=1e-6)
    assert (~clear).any()  # the scenarios do have FRs in the way


@pytest.mark.parametrize("name", PAPER)
def test_polylines_avoid_every_fr_and_match_lengths(paper_tables, name):
    pts, frs, vis, ps = paper_tables[name]
    for table in (vis, ps):
        d = table.distance_ft
        np.testing.assert_allclose(d, d.T)
        assert np.all(d >= _euclid(pts) - 1e-6)
        for i in range(len(pts)):
            for j in range(len(pts)):
                w = table.waypoints[i][j]
                np.testing.assert_allclose(w[0], pts[i])
                np.testing.assert_allclose(w[-1], pts[j])
                length = np.linalg.norm(np.diff(w, axis=0), axis=1).sum()
                assert length == pytest.approx(d[i, j], rel=1e-9, abs=1e-6)
                for a, b in itertools.pairwise(w):
                    assert not any(segment_crosses_polygon(a, b, f) for f in frs)


def test_inside_length_of_a_chord_and_an_edge():
    a = np.array([[0.0, 0.0], [4000.0, -2000.0], [4000.0, -1000.0]])
    b = np.array([[10000.0, 0.0], [6000.0, 2000.0], [6000.0, -1000.0]])
    got = inside_length(a, b, SQUARE)
    np.testing.assert_allclose(got, [2000.0, np.hypot(1000, 2000), 0.0], atol=1e-6)


def test_inflate_polygon_grows_the_area():
    grown = inflate_polygon(SQUARE, 10.0)
    assert polygon_area(grown) == pytest.approx((2020.0) ** 2)
    np.testing.assert_allclose(inflate_polygon(SQUARE[::-1], 10.0), grown)


def test_generalized_pattern_search_minimizes_a_quadratic():
    x = generalized_pattern_search(lambda xs: ((xs - [3.0, -2.0]) ** 2).sum(axis=1),
                                   np.zeros(2), delta0=4.0, delta_min=1e-8)
    np.testing.assert_allclose(x, [3.0, -2.0], atol=1e-6)


def test_bad_input_is_rejected():
    pts = np.array([[5000.0, 0.0], [0.0, 0.0]])
    with pytest.raises(ValueError, match="P0 lies inside forbidden region"):
        distance_matrix(pts, _ids(2), [SQUARE])
    with pytest.raises(ValueError, match="unknown distance method"):
        distance_matrix(pts[1:], _ids(1), [], method="dijkstra")
    with pytest.raises(ValueError, match="unique"):
        distance_matrix(np.zeros((2, 2)), ["a", "a"], [])


def test_table_rows_and_pickle_round_trip():
    pts = np.array([[0.0, 0.0], [10000.0, 0.0], [0.0, 3000.0]])
    table = distance_matrix(pts, ["a", "b", "c"], [SQUARE])
    rows = table.rows()
    assert len(rows) == 6
    assert {"from_id", "to_id", "distance_ft", "method", "waypoints"} <= set(rows[0])
    assert rows[0]["waypoints"][0] == [0.0, 0.0]
    back = pickle.loads(pickle.dumps(table))
    assert isinstance(back, DistanceTable)
    np.testing.assert_array_equal(back.distance_ft, table.distance_ft)
    assert table.index("c") == 2
    with pytest.raises(ValueError):
        table.distance_ft[0, 1] = 0.0
