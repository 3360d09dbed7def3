"""benchmarks/plain_survey.py: the plain lane-by-lane survey of issue [16/18].

The fast tests plan the shipped tiny scenario's UAV1 over a hand-picked assignment (no Ray,
no run); the last one compares the shared session run (``small_run``) end to end.
"""

import math

import numpy as np
import pytest
from shapely.geometry import LineString, Polygon

from benchmarks import plain_survey as ps

ORDERS = {"UAV1": ["DR1", "DR3"], "UAV2": ["DR2", "DR4"]}


@pytest.fixture(scope="module")
def tiny_ctx():
    from scenarios import load_scenario, shipped

    return ps.build_context(load_scenario(shipped("tiny")), ORDERS)


def test_lanes_cover_the_polygon_along_its_long_side():
    rect = np.array([[0.0, 0.0], [1000.0, 0.0], [1000.0, 400.0], [0.0, 400.0]])
    lanes = ps.dr_lanes(rect, 100.0)
    assert len(lanes) == 4
    for a, b in lanes:
        assert abs(b[1] - a[1]) < 1e-6  # east-west: along the 1000 ft side
        assert np.hypot(*(b - a)) == pytest.approx(1000.0, abs=1e-6)
    np.testing.assert_allclose(sorted(a[1] for a, _ in lanes), [50.0, 150.0, 250.0, 350.0])


def test_transit_goes_around_a_grown_fr():
    fr = np.array([[400.0, -200.0], [600.0, -200.0], [600.0, 200.0], [400.0, 200.0]])
    obstacles = ps._obstacles([fr], 100.0)
    path = ps.transit((0.0, 0.0), (1000.0, 0.0), obstacles)
    assert len(path) > 2
    assert not Polygon(fr).buffer(99.0).intersects(LineString(path))


def test_plain_survey_of_a_tiny_uav_is_feasible_and_ends_on_its_final_point(tiny_ctx):
    plan = ps.plan_uav(tiny_ctx, 0)
    ev = plan.evaluation
    task = tiny_ctx.tasks[0].uav_task
    assert plan.feasible
    assert ev.forbidden_s == 0.0 and ev.outside_roi_s == 0.0
    assert ev.final_horizontal_ft <= task.tolerances.final_horizontal_ft
    assert ev.min_agl_ft >= task.min_agl_ft
    assert all(ev.dr_visited[k] for k in task.dr_order)
    assert ev.components.info > 0.0
    e, n = ev.trajectory["east_ft"][-1], ev.trajectory["north_ft"][-1]
    assert math.hypot(e - task.final[0], n - task.final[1]) <= 200.0
    assert len(plan.lanes_kept) == len(task.dr_order)
    assert all(1 <= k <= t for k, t in zip(plan.lanes_kept, plan.lanes_total, strict=True))


@pytest.mark.ray
@pytest.mark.slow
def test_compare_run_reports_every_uav_and_the_team(small_run):
    out = ps.compare_run(small_run)
    assert set(out["uavs"]) == {"UAV1", "UAV2"}
    for r in out["uavs"].values():
        assert r["plain"]["info"] > 0.0 and math.isfinite(r["ratio"])
    assert out["team"]["ratio"] > 0.0
