"""A mission ends at the first pass of its final point within the tolerances (SPEC §7, §14)."""

from types import SimpleNamespace

import numpy as np
import pytest

from planning.flight.guidance import RouteFlight
from planning.flight.trajectory import COLUMNS, Trajectory
from planning.objective.executed import ended_at_final
from planning.objective.task import Tolerances

_C = {c: i for i, c in enumerate(COLUMNS)}
MISSION_S = 100.0
SPEED = 70.0


def _flight(offset_ft=0.0, alt_ft=1000.0, pass_s=90.0, arrived=True):
    """East at 70 ft/s past (0, offset) at ``pass_s``, then a 228 ft circle; 10 samples a second.

    The route's last waypoint is the final point at the origin; the follower marks it reached
    2 s before the aircraft passes it (its projection's lead).
    """
    t = np.arange(0.0, MISSION_S + 1e-9, 0.1)
    east = SPEED * (t - pass_s)
    north = np.full_like(t, offset_ft)
    after = t > pass_s
    r = 228.0
    theta = SPEED * (t[after] - pass_s) / r  # clockwise circle tangent at the pass
    east[after] = r * np.sin(theta)
    north[after] = offset_ft - r * (1.0 - np.cos(theta))
    data = np.zeros((len(t), len(COLUMNS)))
    data[:, _C["t_s"]] = t
    data[:, _C["east_ft"]] = east
    data[:, _C["north_ft"]] = north
    data[:, _C["alt_ft"]] = alt_ft
    vertex = np.array([0.0, pass_s - 2.0 if arrived else np.nan])
    n5 = int(MISSION_S) // 5
    return RouteFlight(np.zeros(int(MISSION_S)), np.zeros(n5), np.zeros(n5), Trajectory(data),
                       vertex, arrived)


TASK = SimpleNamespace(final=(0.0, 0.0, 1000.0), mission_time_s=MISSION_S,
                       tolerances=Tolerances(200.0, 100.0))


def _end(f):
    tr = f.trajectory
    return float(tr["t_s"][-1]), float(np.hypot(tr["east_ft"][-1], tr["north_ft"][-1]))


def test_an_early_arrival_ends_at_its_pass_of_the_final_point():
    f = _flight(offset_ft=40.0)
    t_end, err = _end(ended_at_final(f, TASK))
    assert t_end == pytest.approx(90.0, abs=0.05)
    assert err == pytest.approx(40.0, abs=1.0)
    # flown on, the same aircraft ends 10 s along its circle: 228 ft is wider than 200 ft
    t_on, err_on = _end(f)
    assert t_on == MISSION_S and err_on > 200.0


@pytest.mark.parametrize("flight", [
    _flight(offset_ft=250.0),        # passes outside the horizontal tolerance
    _flight(alt_ft=1150.0),          # 150 ft above the final altitude
    _flight(pass_s=101.0),           # passes after the mission time
    _flight(arrived=False),          # the follower never took the point as reached
], ids=["wide", "high", "late", "not-arrived"])
def test_no_pass_within_the_tolerances_flies_on_to_the_mission_time(flight):
    assert ended_at_final(flight, TASK) is flight


def test_a_pass_just_before_the_follower_marks_it_is_found():
    # the aircraft passes the point 1 s before the follower's mark (a gust carried it ahead)
    f = _flight(offset_ft=10.0)
    f = RouteFlight(f.heading_cmd_rad, f.airspeed_cmd_fps, f.alt_cmd_ft, f.trajectory,
                    np.array([0.0, 91.0]), True)
    t_end, err = _end(ended_at_final(f, TASK))
    assert t_end == pytest.approx(90.0, abs=0.05) and err == pytest.approx(10.0, abs=1.0)
