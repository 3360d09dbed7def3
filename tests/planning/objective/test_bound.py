"""The information bound (SPEC §11): its tour, its time side and its cap."""

from dataclasses import replace

import numpy as np
import pytest

from planning.objective import Tolerances, UavTask, Weights
from planning.objective.bound import info_bound, team_info_bound, time_bound, touring_length
from planning.objective.evaluator import Evaluator
from planning.objective.task import Commands
from planning.world.arrays import ScenarioArrays

SQUARE_A = np.array([[0.0, 0.0], [200.0, 0.0], [200.0, 200.0], [0.0, 200.0]])
SQUARE_B = np.array([[400.0, 400.0], [800.0, 400.0], [800.0, 600.0], [400.0, 600.0]])


@pytest.fixture(scope="module")
def arrays():
    labels = np.full((50, 50), -1, dtype=np.int32)
    labels[0:10, 0:10] = 0  # 100 cells of 400 ft²: SQUARE_A
    labels[20:30, 20:40] = 1  # 200 cells: SQUARE_B
    return ScenarioArrays.from_grids(heights_ft=np.zeros((50, 50)), cell_ft=20.0, dr_labels=labels)


def task(order, mission_time_s, start=(0.0, 900.0), final=(900.0, 900.0)):
    return UavTask("U", (*start, 1000.0), 0.0, 70.0, (*final, 1000.0), mission_time_s, order,
                   tolerances=Tolerances(200.0, 100.0))


def test_touring_length_through_two_squares_in_order():
    # start above A's top-left corner, final right of B: A's corner (0, 200) is on the way down
    length = touring_length((0.0, 900.0), [SQUARE_A], (0.0, 900.0))
    assert length == pytest.approx(2 * 700.0, rel=1e-6)
    straight = touring_length((0.0, 500.0), [SQUARE_B], (1000.0, 500.0))
    assert straight == pytest.approx(1000.0)  # the line already crosses B
    assert touring_length((0.0, 0.0), [], (300.0, 400.0)) == pytest.approx(500.0)


def test_time_side_subtracts_the_tour_at_top_speed(arrays):
    t = task((0,), 100.0)
    tour = touring_length(t.start, [SQUARE_A], t.final)
    expected = (100.0 - tour / 100.0) * arrays.ci_per_ft * 100.0
    assert time_bound(arrays, t, [SQUARE_A, SQUARE_B], 100.0) == pytest.approx(expected)
    assert time_bound(arrays, task((0,), 1.0), [SQUARE_A, SQUARE_B], 100.0) == 0.0


def test_cap_counts_every_dr_cell_not_only_the_assigned_ones(arrays):
    # a long mission: the time side is far above the cap, so the bound is the cap of all
    # 300 cells, though only A (100 cells) is assigned: a UAV's information counts any DR
    t = task((0,), 1e5)
    cap = 300 * 400.0 * arrays.ring_weights[0] / arrays.min_agl_ft
    assert arrays.max_info == pytest.approx(cap)
    assert info_bound(arrays, t, [SQUARE_A, SQUARE_B], 100.0) == pytest.approx(cap)
    short = task((0,), 20.0)
    assert info_bound(arrays, short, [SQUARE_A, SQUARE_B], 100.0) == pytest.approx(
        time_bound(arrays, short, [SQUARE_A, SQUARE_B], 100.0))
    both = [task((0,), 20.0), task((1,), 40.0)]
    total = sum(time_bound(arrays, x, [SQUARE_A, SQUARE_B], 100.0) for x in both)
    assert team_info_bound(arrays, both, [SQUARE_A, SQUARE_B], 100.0) == pytest.approx(
        min(total, cap))


def test_in_a_mean_wind_the_time_side_counts_the_top_ground_speed(arrays):
    t = task((0,), 100.0)
    windy = replace(arrays, wind_east_fps=16.0, wind_north_fps=12.0)  # |w| = 20 ft/s
    tour = touring_length(t.start, [SQUARE_A], t.final)
    expected = (100.0 - tour / 120.0) * arrays.ci_per_ft * 120.0
    assert time_bound(windy, t, [SQUARE_A, SQUARE_B], 100.0) == pytest.approx(expected)
    # still air: V_max itself, bit for bit
    assert time_bound(replace(arrays, wind_east_fps=0.0), t, [SQUARE_A, SQUARE_B], 100.0) == (
        time_bound(arrays, t, [SQUARE_A, SQUARE_B], 100.0))


def test_a_downwind_flight_images_faster_than_the_still_air_rate_but_within_the_wind_bound():
    # a DR strip 10,000 x 2,000 ft; the UAV flies east along it at the top airspeed, 95 ft/s,
    # with 20 ft/s of wind from the west: 115 ft/s over the ground
    labels = np.full((120, 600), -1, dtype=np.int32)
    labels[10:110, 0:600] = 0
    still = ScenarioArrays.from_grids(heights_ft=np.zeros((120, 600)), cell_ft=20.0,
                                      dr_labels=labels)
    windy = replace(still, wind_east_fps=20.0)
    w = Weights(final_point=still.mean_dr_area_ft2, final_unit=still.final_unit)

    def info(n):
        uav = UavTask("U", (200.0, 1200.0, 800.0), np.pi / 2, 95.0, (9000.0, 1200.0, 800.0), n,
                      (0,), tolerances=Tolerances(200.0, 100.0))
        cmd = Commands(np.full(n, np.pi / 2), np.full(n // 5, 95.0), np.full(n // 5, 800.0))
        return Evaluator(windy).evaluate(uav, cmd, w).components.info

    rate = (info(80) - info(40)) / 40.0  # the footprints at the ends cancel
    assert rate > 1.1 * still.ci_per_ft * 95.0  # the still-air rate would not bound it
    assert rate <= 1.01 * still.ci_per_ft * 115.0  # the top ground speed's does
    assert rate == pytest.approx(still.ci_per_ft * 115.0, rel=0.03)
