"""The objective in wind (SPEC §13): flights in the scenario's mean wind, footprint on the air
course."""

from dataclasses import replace

import numpy as np
import pytest

from planning.objective import Weights, evaluate, objective_from_trajectory
from planning.objective.evaluator import Evaluator, mean_wind
from planning.objective.task import Commands, UavTask


@pytest.fixture(scope="module")
def arrays():
    from planning.warmup import _tiny_arrays

    return _tiny_arrays()


def _task():
    return UavTask(uav_id="U", start=(100.0, 100.0, 900.0), start_heading_rad=0.8,
                   start_airspeed_fps=60.0, final=(700.0, 700.0, 900.0), mission_time_s=30,
                   dr_order=(0,))


def test_every_flight_is_flown_in_the_scenarios_mean_wind(arrays):
    windy = replace(arrays, wind_east_fps=-15.0, wind_north_fps=5.0)
    assert mean_wind(arrays).still and mean_wind(windy).speed_fps == pytest.approx(
        np.hypot(15, 5))
    task = _task()
    cmd = Commands(np.full(30, 0.8), np.full(6, 60.0), np.full(6, 900.0))
    w = Weights(final_point=arrays.mean_dr_area_ft2, final_unit=arrays.final_unit)
    still = Evaluator(arrays).fly(task, cmd)
    wind = Evaluator(windy).fly(task, cmd)
    np.testing.assert_allclose(wind["wind_east_fps"], -15.0, rtol=1e-12)
    np.testing.assert_array_equal(still["wind_east_fps"], 0.0)
    # the course is held: the wind changes the speed over the ground, not the track's course
    assert np.median(wind["heading_rad"][100:]) == pytest.approx(
        np.median(still["heading_rad"][100:]), abs=0.01)
    assert np.median(wind["ground_speed_fps"][100:]) < np.median(still["ground_speed_fps"][100:])
    # the module-level evaluate and the hot-loop evaluator agree, in wind too
    a = evaluate(windy, task, cmd, w)
    b = Evaluator(windy).evaluate(task, cmd, w)
    assert a.components == b.components


def test_footprint_follows_the_air_course(arrays):
    n = 30
    t = np.arange(n, dtype=float)
    east = 150.0 + 10.0 * t
    north = 150.0 + 5.0 * t
    base = {"t_s": t, "east_ft": east, "north_ft": north, "alt_ft": np.full(n, 900.0),
            "airspeed_fps": np.full(n, 60.0)}
    task = _task()
    w = Weights(final_point=arrays.mean_dr_area_ft2, final_unit=arrays.final_unit)
    crabbed = objective_from_trajectory(
        arrays, task, w, {**base, "heading_rad": np.zeros(n), "air_course_rad": np.full(n, 0.6)},
        keep_coverage=True)
    aligned = objective_from_trajectory(arrays, task, w, {**base, "heading_rad": np.full(n, 0.6)},
                                        keep_coverage=True)
    along_course = objective_from_trajectory(arrays, task, w,
                                             {**base, "heading_rad": np.zeros(n)},
                                             keep_coverage=True)
    np.testing.assert_array_equal(crabbed.coverage, aligned.coverage)
    assert not np.array_equal(crabbed.coverage, along_course.coverage)
