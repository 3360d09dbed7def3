"""Shared DRs and the imaging workload of the assignment (SPEC §11)."""

import numpy as np
import pytest
from shapely.geometry import Polygon
from shapely.ops import unary_union

from orchestrator.driver import RunOptions, prepare
from planning.assignment.shares import service_lengths, split_large_drs, with_service
from scenarios import load_scenario, shipped


def test_a_field_too_large_for_one_uav_is_split_into_equal_strips():
    scenario = load_scenario(shipped("field"))
    split, shares = split_large_drs(scenario)
    assert shares == {"F1": ["F1.1", "F1.2", "F1.3", "F1.4"]}  # at most one part per UAV
    parts = [Polygon(r.polygon) for r in split.regions.desired]
    whole = Polygon(scenario.regions.desired[0].polygon)
    areas = np.array([p.area for p in parts])
    np.testing.assert_allclose(areas, whole.area / 4, rtol=1e-3)
    assert unary_union(parts).area == pytest.approx(whole.area, rel=1e-5)
    for i, a in enumerate(parts):
        assert a.is_valid and a.geom_type == "Polygon"  # contiguous
        for b in parts[i + 1:]:
            assert a.intersection(b).area == pytest.approx(0.0, abs=1.0)
    # strips along the lanes: each part spans the field's long side (7000 ft east)
    for p in parts:
        e0, _n0, e1, _n1 = p.bounds
        assert e1 - e0 == pytest.approx(7000.0, abs=1.0)


def test_paper_scenarios_keep_their_drs():
    for name in ("paper-s1", "paper-s2", "paper-s3"):
        scenario = load_scenario(shipped(name))
        split, shares = split_large_drs(scenario)
        assert shares == {} and split is scenario


def test_service_lengths_fit_the_uavs_time_and_lengthen_every_tour_through_a_dr():
    prep = prepare(RunOptions(shipped("tiny"), budget="quick"))
    scenario = prep.scenario
    service = service_lengths(scenario)
    assert (service > 0).all()
    from planning.assignment.problem import problem_from_scenario

    problem = problem_from_scenario(scenario, prep.table)
    loaded = with_service(problem, service)
    for j in range(problem.n_uavs):
        for k, point in enumerate(problem.dr_indices):
            plain, _ = problem.tour(j, [point])
            more, _ = loaded.tour(j, [point])
            assert more - plain == pytest.approx(service[k])
        assert loaded.tour(j, [])[0] == pytest.approx(problem.tour(j, [])[0])  # no DR: same


def test_the_field_goes_to_all_four_uavs():
    prep = prepare(RunOptions(shipped("field"), budget="quick"))
    assert prep.workload == "imaging"
    parts = [u.dr_ids for u in prep.mtsp.uavs]
    assert sorted(k for p in parts for k in p) == ["F1.1", "F1.2", "F1.3", "F1.4"]
    assert all(len(p) == 1 for p in parts)  # no UAV idle, none with two shares
    # the reported lengths are the plain distances (start -> share centre -> final)
    d = prep.table
    for u in prep.mtsp.uavs:
        i = d.ids.index(f"{u.uav_id}.start")
        k = d.ids.index(u.dr_ids[0])
        f = d.ids.index(f"{u.uav_id}.final")
        assert u.path_length_ft == pytest.approx(d.distance_ft[i, k] + d.distance_ft[k, f])
