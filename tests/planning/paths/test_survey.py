"""The survey grid (SPEC §11): lanes, their order, a plan that covers a DR and keeps out of FRs."""

import math

import numpy as np
import pytest
from shapely.geometry import LineString, Polygon

from planning.flight.autopilot import closed_loop_model
from planning.objective import Tolerances, UavTask, Weights
from planning.objective.reference import feasible_rows
from planning.objective.rows import ROW
from planning.paths.final import FinalLayout
from planning.paths.final.chromosome import decode
from planning.paths.final.kinematics import calibrate_turn_model
from planning.paths.lanes import lane_lines, skip_order, sweep_direction
from planning.paths.survey import build_survey_area, plan_survey
from planning.paths.tasks import FinalPathTask, build_resources
from planning.world.arrays import ScenarioArrays
from planning.world.scenario import SurveySettings

CELL = 20.0
SIDE = 10_000.0
DR = np.array([[3000.0, 4000.0], [5600.0, 4000.0], [5600.0, 5500.0], [3000.0, 5500.0]])
FR = np.array([[5900.0, 3800.0], [6800.0, 3800.0], [6800.0, 5700.0], [5900.0, 5700.0]])


def _labels(square, n):
    lab = np.full((n, n), -1, dtype=np.int32)
    (e0, n0), (e1, n1) = square.min(axis=0), square.max(axis=0)
    lab[int(n0 / CELL):int(n1 / CELL), int(e0 / CELL):int(e1 / CELL)] = 0
    return lab


@pytest.fixture(scope="module")
def world():
    n = int(SIDE / CELL)
    arrays = ScenarioArrays.from_grids(heights_ft=np.zeros((n, n)), cell_ft=CELL,
                                       dr_labels=_labels(DR, n), fr_labels=_labels(FR, n),
                                       name="survey-world")
    resources = build_resources(arrays)
    turn = calibrate_turn_model(closed_loop_model("aerosonde"), (55.0, 75.0, 95.0))
    return arrays, resources, turn


def _plan(world, mission_s=900, start=(1000.0, 1000.0, 1000.0), final=(1000.0, 1500.0, 1100.0),
          settings=None):
    arrays, resources, turn = world
    task = UavTask("U1", start, math.pi / 4, 75.0, final, mission_s, (0,), min_agl_ft=300.0,
                   tolerances=Tolerances())
    layout = FinalLayout(uav_id="U1", n_steps=task.n_heading_commands, start=task.start,
                         start_heading_rad=task.start_heading_rad, start_airspeed_fps=75.0,
                         final=final, airspeed_fps=(55.0, 95.0), min_alt_ft=300.0,
                         min_agl_ft=300.0, roi_ft=(SIDE, SIDE))
    weights = Weights(final_point=arrays.mean_dr_area_ft2, final_unit=arrays.final_unit)
    area = build_survey_area([DR], [FR], (SIDE, SIDE), 160.0, CELL)
    final_task = FinalPathTask(layout, task, weights)
    plan = plan_survey(final_task, area, turn, resources, settings or SurveySettings())
    ev = final_task.fly(resources, plan.genome, keep=True)
    return plan, ev, task, area


def test_lanes_run_along_the_longest_extent_and_cover_the_polygon():
    d = sweep_direction(DR)
    assert abs(d @ np.array([1.0, 0.0])) == pytest.approx(1.0)  # 2600 ft east, 1500 ft north
    lanes = lane_lines(DR, d, 200.0)
    assert len(lanes) == math.ceil(1500.0 / 200.0)
    offsets = np.array([ln.offset_ft for ln in lanes])
    np.testing.assert_allclose(np.diff(offsets), 200.0)
    assert offsets[0] == pytest.approx(100.0)  # half a spacing from the edge
    for ln in lanes:
        assert ln.length_ft == pytest.approx(2600.0, abs=2.5)


def test_lanes_keep_out_of_the_keep_out_area_and_turns_have_room():
    keep_out = Polygon(FR).buffer(160.0, join_style="mitre")
    lanes = lane_lines(DR + np.array([400.0, 0.0]), np.array([1.0, 0.0]), 200.0, keep_out=keep_out,
                       turn_reach_ft=500.0)
    assert lanes
    for ln in lanes:
        for p, q in ln.pieces:
            assert not keep_out.intersects(LineString([p, q]))
            reach = LineString([q, q + np.array([500.0, 0.0])])  # the turn beyond the end
            assert not keep_out.intersects(reach)


def test_skip_order_keeps_consecutive_lanes_a_turn_apart():
    order = skip_order(12, 3)
    assert sorted(order) == list(range(12))
    gaps = np.abs(np.diff(order))
    assert (gaps[:-1] >= 3).all()  # every turn a turn diameter wide but the very last
    assert np.median(gaps) == 3
    order = skip_order(20, 5)
    assert sorted(order) == list(range(20))
    assert np.count_nonzero(np.abs(np.diff(order)) < 5) <= 2
    assert skip_order(5, 1) == [0, 1, 2, 3, 4]


def test_survey_of_one_rectangle_covers_it_and_meets_the_tolerances(world):
    arrays = world[0]
    plan, ev, task, _area = _plan(world)
    covered = ev.dr_collected_ft2[0] / arrays.dr_areas_ft2[0]
    assert covered >= 0.95
    row = plan.row[None]
    assert feasible_rows(row, task.tolerances, task.min_agl_ft)[0]
    assert ev.forbidden_s == 0.0 and ev.outside_roi_s == 0.0
    assert ev.final_horizontal_ft <= 200.0 and ev.final_alt_error_ft <= 100.0
    assert plan.row[ROW["info"]] == pytest.approx(ev.components.info)
    # the plan's genome decodes to itself: the decoder keeps its altitudes
    layout = FinalLayout(uav_id="U1", n_steps=task.n_heading_commands, start=task.start,
                         start_heading_rad=task.start_heading_rad, start_airspeed_fps=75.0,
                         final=task.final, airspeed_fps=(55.0, 95.0), min_alt_ft=300.0,
                         min_agl_ft=300.0, roi_ft=(SIDE, SIDE))
    np.testing.assert_array_equal(decode(plan.genome, layout, world[1].terrain).alt_cmd_ft,
                                  layout.altitude(plan.genome))


def test_survey_lanes_beside_an_fr_never_enter_it(world):
    plan, ev, _task, area = _plan(world)
    fr = Polygon(FR)
    track = LineString(np.stack([ev.trajectory["east_ft"], ev.trajectory["north_ft"]], axis=1))
    assert not track.intersects(fr)
    assert track.distance(fr) > 0.5 * area.margin_ft  # the flown track keeps its distance
    route = LineString(plan.route_ft)
    assert not route.intersects(fr.buffer(area.margin_ft - 1.0))


def test_short_mission_drops_lanes_fairly_and_still_ends_on_the_final_point(world):
    plan, ev, task, _area = _plan(world, mission_s=420)
    assert plan.lanes_kept[0] >= 1
    assert ev.dr_visited[0]
    assert ev.final_horizontal_ft <= 200.0 and ev.final_alt_error_ft <= 100.0
    assert feasible_rows(plan.row[None], task.tolerances, task.min_agl_ft)[0]


def test_a_dr_at_the_roi_edge_and_a_final_point_on_its_corner_keep_the_edge_margin():
    n = int(SIDE / CELL)
    edge_dr = np.array([[200.0, 3000.0], [2200.0, 3000.0], [2200.0, 5000.0], [200.0, 5000.0]])
    arrays = ScenarioArrays.from_grids(heights_ft=np.zeros((n, n)), cell_ft=CELL,
                                       dr_labels=_labels(edge_dr, n), name="edge-world",
                                       edge_margin_ft=100.0)
    resources = build_resources(arrays)
    turn = calibrate_turn_model(closed_loop_model("aerosonde"), (55.0, 75.0, 95.0))
    task = UavTask("U1", (3000.0, 1000.0, 1000.0), 0.0, 75.0, (0.0, 0.0, 1100.0), 600.0, (0,),
                   min_agl_ft=300.0, tolerances=Tolerances())
    layout = FinalLayout(uav_id="U1", n_steps=task.n_heading_commands, start=task.start,
                         start_heading_rad=task.start_heading_rad, start_airspeed_fps=75.0,
                         final=task.final, airspeed_fps=(55.0, 95.0), min_alt_ft=300.0,
                         min_agl_ft=300.0, roi_ft=(SIDE, SIDE))
    weights = Weights(final_point=arrays.mean_dr_area_ft2, final_unit=arrays.final_unit)
    area = build_survey_area([edge_dr], [], (SIDE, SIDE), 260.0, CELL)
    final_task = FinalPathTask(layout, task, weights)
    plan = plan_survey(final_task, area, turn, resources, SurveySettings())
    ev = final_task.fly(resources, plan.genome, keep=True)
    assert ev.outside_roi_s == 0.0  # the edge strip is crossed only near the final point
    from planning.objective.clearance import edge_clearance_ft

    e, nn = ev.trajectory["east_ft"], ev.trajectory["north_ft"]
    assert edge_clearance_ft(e, nn, (SIDE, SIDE), task.start, task.final, 100.0) >= 100.0
    assert ev.dr_collected_ft2[0] / arrays.dr_areas_ft2[0] > 0.8  # still images the edge DR
    assert ev.final_horizontal_ft <= 200.0


def test_time_to_spare_goes_into_denser_passes_beyond_the_halfway_lanes(world):
    # one DR and a long mission: after the first pass and the lanes halfway between its
    # lanes, the quarter lanes (routes._DENSER_PHASES) take the time loiter loops would
    # (the slow airspeeds the survey picks here, and the full grid: a few candidates)
    few = SurveySettings(speed_fractions=(0.3, 0.0), spacing_factors=(1.0,))
    plan, ev, task, _area = _plan(world, mission_s=2400, settings=few)
    assert plan.densify and plan.lanes_kept[0] > 2 * plan.lanes_total[0]
    assert feasible_rows(plan.row[None], task.tolerances, task.min_agl_ft)[0]
    assert ev.final_horizontal_ft <= 200.0 and ev.final_alt_error_ft <= 100.0
    _shorter, ev_short, _task, _area = _plan(world, mission_s=1500, settings=few)
    assert ev.components.info > 1.02 * ev_short.components.info
