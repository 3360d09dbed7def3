"""The GA after a re-plan (SPEC §14): its settings, streams, acceptance rule and lane height."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from planning.flight.guidance import Route
from planning.objective.replan_ga import (
    NO_GA,
    GaResult,
    ReplanGa,
    accepted,
    lane_height,
)


def test_the_settings_are_checked_and_the_ga_is_off_by_default():
    assert not NO_GA.on and NO_GA.timed
    assert ReplanGa(10.0, to_route=print).on
    assert not ReplanGa(10.0, 3, to_route=print).timed  # a cap: no wall budget
    for bad in ({"wall_s": -1.0}, {"wall_s": math.inf}, {"wall_s": 5.0, "generations": -1}):
        with pytest.raises(ValueError, match="replan GA"):
            ReplanGa(**{"to_route": print, **bad})
    with pytest.raises(ValueError, match="to_route"):
        ReplanGa(10.0)


def test_the_streams_depend_on_draw_event_and_uav_only():
    ga = ReplanGa(10.0, entropy=123, spawn_key=(5,), to_route=print)
    a = ga.generator(0, 1, 2).random(4)
    np.testing.assert_array_equal(a, ga.generator(0, 1, 2).random(4))
    for other in ((1, 1, 2), (0, 2, 2), (0, 1, 1)):
        assert not np.array_equal(a, ga.generator(*other).random(4))


def test_a_ga_route_is_kept_only_keeping_every_kept_tolerance_and_gaining():
    before = {"final": True, "fr": True, "roi": True, "agl": True, "dr:A": True, "dr:B": False}
    better = {**before, "dr:B": False}
    assert accepted(before, 100.0, better, 100.5)
    assert not accepted(before, 100.0, better, 100.0)  # strictly more information
    assert not accepted(before, 100.0, {**better, "fr": False}, 200.0)
    assert not accepted(before, 100.0, {k: v for k, v in better.items() if k != "dr:A"}, 200.0)
    # a tolerance the route missed need not be kept
    assert accepted({**before, "final": False}, 100.0, {**better, "final": False}, 101.0)


def test_the_rows_of_no_ga_are_zero_and_nan():
    row = GaResult().row()
    assert row["ga_generations"] == 0 and row["ga_wall_s"] == 0.0 and not row["ga_kept"]
    assert math.isnan(row["ga_info_before"]) and math.isnan(row["ga_info_after"])


def test_lane_height_holds_the_lane_agl_up_to_the_last_dr_then_the_path_altitudes():
    labels = np.full((10, 10), -1, dtype=np.int32)
    labels[2:5, 2:5] = 0  # a DR over cells 2..4 (100 ft cells)
    arrays = SimpleNamespace(dr_labels=labels, fr_labels=np.full((10, 10), -1),
                             shape=labels.shape, cell_ft=100.0, min_agl_ft=300.0)
    world = SimpleNamespace(arrays=arrays)
    pts = np.array([[50.0, 50], [250, 250], [450, 450], [650, 650], [850, 850]])
    route = Route(pts, 80.0, [1400.0, 1500, 1600, 1700], 400.0, arrive_s=500.0)
    out = lane_height(route, world)
    # segments 0-2 touch the DR (2 leaves it): lanes; 3 is the way home
    assert np.isnan(out.alt_ft[:3]).all() and out.alt_ft[3] == 1700.0
    assert out.agl_ft.tolist() == [420.0, 420.0, 420.0, 400.0]  # min AGL + 100 + 20
    assert out.arrive_s == 500.0 and np.array_equal(out.points_ft, pts)
    assert lane_height(Route(pts[3:], 80.0, 1000.0, np.nan), world) is None  # no DR
