"""Planning for the mean wind (SPEC §13): ground speeds, drifting predictions, a survey in wind."""

import math

import numpy as np
import pytest

from planning.flight.autopilot import closed_loop_model
from planning.flight.wind import Wind, ground_speed
from planning.objective import Tolerances, UavTask, Weights
from planning.objective.reference import feasible_rows
from planning.paths.final import FinalLayout
from planning.paths.final.kinematics import KinState, calibrate_turn_model, fly
from planning.paths.routes import RouteSpec, _directions, _grid, _lane_s, _route_time
from planning.paths.survey import build_survey_area, plan_survey, survey_context
from planning.paths.tasks import FinalPathTask, build_resources
from planning.world.arrays import ScenarioArrays
from planning.world.scenario import SurveySettings, WindSpec

CELL = 20.0
SIDE = 10_000.0
DR = np.array([[3000.0, 4000.0], [5600.0, 4000.0], [5600.0, 5500.0], [3000.0, 5500.0]])
FR = np.array([[5900.0, 3800.0], [6800.0, 3800.0], [6800.0, 5700.0], [5900.0, 5700.0]])
WIND = (20.0, 0.0)  # from the west


@pytest.fixture(scope="module")
def turn():
    return calibrate_turn_model(closed_loop_model("aerosonde"), (55.0, 75.0, 95.0))


def _world(wind):
    n = int(SIDE / CELL)
    lab = np.full((n, n), -1, dtype=np.int32)
    fr = lab.copy()
    for grid, sq in ((lab, DR), (fr, FR)):
        (e0, n0), (e1, n1) = sq.min(axis=0), sq.max(axis=0)
        grid[int(n0 / CELL):int(n1 / CELL), int(e0 / CELL):int(e1 / CELL)] = 0
    arrays = ScenarioArrays.from_grids(heights_ft=np.zeros((n, n)), cell_ft=CELL, dr_labels=lab,
                                       fr_labels=fr, name="wind-world", wind_fps=wind)
    return arrays, build_resources(arrays)


@pytest.fixture(scope="module")
def windy():
    return _world(WIND)


def _final_task(arrays, mission_s=900, start=(1000.0, 1000.0, 1000.0),
                final=(1000.0, 1500.0, 1100.0)):
    task = UavTask("U1", start, math.pi / 4, 75.0, final, mission_s, (0,), min_agl_ft=300.0,
                   tolerances=Tolerances())
    layout = FinalLayout(uav_id="U1", n_steps=task.n_heading_commands, start=task.start,
                         start_heading_rad=task.start_heading_rad, start_airspeed_fps=75.0,
                         final=final, airspeed_fps=(55.0, 95.0), min_alt_ft=300.0,
                         min_agl_ft=300.0, roi_ft=(SIDE, SIDE))
    weights = Weights(final_point=arrays.mean_dr_area_ft2, final_unit=arrays.final_unit)
    return FinalPathTask(layout, task, weights)


def test_ground_speed_is_the_wind_triangle_everywhere_it_is_computed():
    assert ground_speed(70.0, 20.0, 0.0, 1.0, 0.0) == 90.0  # downwind
    assert ground_speed(70.0, 20.0, 0.0, -3.0, 0.0) == 50.0  # upwind (any length)
    assert ground_speed(70.0, 20.0, 0.0, 0.0, 1.0) == pytest.approx(math.sqrt(70**2 - 20**2))
    assert ground_speed(70.0, 0.0, 0.0, 0.3, 0.4) == 70.0  # still air: V itself
    assert ground_speed(10.0, 20.0, 0.0, 0.0, 1.0) == 0.0  # cannot hold the course
    np.testing.assert_allclose(ground_speed(70.0, 20.0, 0.0, [1.0, -1.0], [0.0, 0.0]),
                               [90.0, 50.0])
    # the scenario check and the flight's wind use the one function
    spec = WindSpec(east_fps=12.0, north_fps=-16.0)
    assert spec.ground_speed_fps(80.0, 1.0, 2.0) == Wind(12.0, -16.0).ground_speed_fps(
        80.0, 1.0, 2.0)


def test_kinematic_model_makes_good_its_course_and_drifts_with_the_wind(turn):
    n = 80
    still, _ = fly(turn, KinState(0.0, 0.0, 0.0, 0.0, 70.0), np.zeros(n), np.full(n, 70.0))
    track, end = fly(turn, KinState(0.0, 0.0, 0.0, 0.0, 70.0), np.zeros(n), np.full(n, 70.0),
                     wind_fps=WIND)
    # held course north in a 20 ft/s cross wind: crabbed, the track stays on the line ...
    assert abs(track[-1, 0] - track[20, 0]) < 1.0
    assert end.course == pytest.approx(0.0, abs=1e-6)
    # ... at the wind triangle's ground speed
    assert (track[-1, 1] - track[20, 1]) / (n - 20) == pytest.approx(math.sqrt(70**2 - 20**2),
                                                                     rel=1e-6)
    # uncommanded: the same air track, moved by wind x t
    drift, _ = fly(turn, KinState(0.0, 0.0, 0.0, 0.0, 70.0), np.zeros(n), np.full(n, 70.0),
                   wind_fps=(0.0, -15.0))
    np.testing.assert_allclose(drift[:, 1] - still[:, 1], -15.0 * np.arange(n + 1), atol=1e-6)
    # still air is the plain model, bit for bit
    again, _ = fly(turn, KinState(0.0, 0.0, 0.0, 0.0, 70.0), np.zeros(n), np.full(n, 70.0),
                   wind_fps=(0.0, 0.0))
    np.testing.assert_array_equal(again, still)


def test_lanes_are_timed_by_ground_speed_and_the_wind_is_a_candidate_direction(windy, turn):
    arrays, resources = windy
    ctx = survey_context(_final_task(arrays), build_survey_area([DR], [FR], (SIDE, SIDE),
                                                                160.0, CELL), turn, resources,
                         SurveySettings())
    along, across = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    r = ctx.radius(70.0)
    t_along = _lane_s(ctx, 1000.0, 1, along, 70.0)
    t_across = _lane_s(ctx, 1000.0, 1, across, 70.0)
    turn_s = math.pi * r / 70.0
    # along the wind: half the lanes at 90, half at 50 ft/s, and the turns' drift to make good
    drift = 20.0 * turn_s
    assert t_along == pytest.approx(500.0 / 90 + 500.0 / 50 + turn_s
                                    + 0.5 * drift * (1 / 50 - 1 / 90))
    # across it: crabbed at sqrt(70² - 20²) both ways; the faster for straight lanes
    assert t_across == pytest.approx(1000.0 / math.sqrt(70**2 - 20**2) + turn_s)
    assert t_across < t_along
    tilted = np.array([math.cos(0.3), math.sin(0.3)])
    dirs = _directions(ctx, tilted)
    assert len(dirs) == 4 and any(np.allclose(d, along) for d in dirs)


def test_kinematic_route_timing_matches_the_6dof_in_wind(windy, turn):
    arrays, resources = windy
    ctx = survey_context(_final_task(arrays), build_survey_area([DR], [FR], (SIDE, SIDE),
                                                                160.0, CELL), turn, resources,
                         SurveySettings())
    spec = RouteSpec(75.0, 600.0, 0.0)
    grids = [_grid(ctx, 0, spec)]
    end6, leg6 = _route_time(ctx, grids, spec, kinematic=False)
    endk, legk = _route_time(ctx, grids, spec, kinematic=True)
    assert math.isfinite(end6) and math.isfinite(endk)
    assert endk == pytest.approx(end6, rel=0.03)
    assert legk == pytest.approx(leg6, rel=0.03)
    # the same grid in still air is timed differently: the wind is counted
    still_arrays, still_res = _world((0.0, 0.0))
    still = survey_context(_final_task(still_arrays), ctx.area, turn, still_res,
                           SurveySettings())
    end0, _ = _route_time(still, [_grid(still, 0, spec)], spec, kinematic=False)
    assert abs(end0 - end6) > 0.03 * end6


def test_a_survey_in_wind_arrives_when_planned_and_meets_the_tolerances(windy, turn):
    arrays, resources = windy
    final_task = _final_task(arrays)
    area = build_survey_area([DR], [FR], (SIDE, SIDE), 160.0, CELL)
    plan = plan_survey(final_task, area, turn, resources, SurveySettings())
    task = final_task.uav_task
    ev = final_task.fly(resources, plan.genome, keep=True)
    assert feasible_rows(plan.row[None], task.tolerances, task.min_agl_ft)[0]
    assert ev.forbidden_s == 0.0 and ev.outside_roi_s == 0.0
    assert ev.dr_collected_ft2[0] / arrays.dr_areas_ft2[0] >= 0.9
    # planned to end on the final point at the mission's end: flown in the wind, it does
    tr = ev.trajectory
    near = np.hypot(tr["east_ft"] - task.final[0], tr["north_ft"] - task.final[1]) <= 200.0
    arrival = float(tr["t_s"][np.flatnonzero(near)[-1]])
    assert ev.final_horizontal_ft <= 200.0
    assert arrival == pytest.approx(task.mission_time_s, rel=0.03)
    # the mean wind at every sample (stored in m/s, so 20 ft/s to the last bits of a round trip)
    np.testing.assert_allclose(tr["wind_east_fps"], 20.0, rtol=1e-12)
