"""The 6-DOF route follower: tracks lanes, holds altitude over terrain, ends on time, replays."""

import math

import numpy as np
import pytest

from planning.flight import closed_loop_model, load_aircraft, simulate
from planning.flight.guidance import Route, fly_route


@pytest.fixture(scope="module")
def model():
    return closed_loop_model(load_aircraft("aerosonde"))


def _lanes(n_lanes=4, spacing=1000.0, length=3000.0, x0=2000.0, y0=2000.0):
    pts = [(x0 - 1000.0, y0 - 1000.0)]
    for i in range(n_lanes):
        x = x0 + spacing * i
        ys = (y0, y0 + length) if i % 2 == 0 else (y0 + length, y0)
        pts += [(x, ys[0]), (x, ys[1])]
    return np.array(pts)


def _fly(model, route, duration, heights=None, **kw):
    heights = np.full((400, 400), 100.0) if heights is None else heights
    return fly_route(model, route, east_ft=0.0, north_ft=0.0, alt_ft=600.0, heading_rad=0.8,
                     airspeed_fps=70.0, duration_s=duration, heights_ft=heights, cell_ft=20.0,
                     airspeed_range_fps=(55.0, 95.0), loiter_radius_ft=600.0, **kw)


@pytest.mark.parametrize("speed", [60.0, 95.0])
def test_lanes_are_tracked_within_a_few_feet(model, speed):
    pts = _lanes()
    n = len(pts) - 1
    flight = _fly(model, Route(pts, np.full(n, speed), np.nan, 400.0), 400)
    east, north = flight.trajectory["east_ft"], flight.trajectory["north_ft"]
    for i in range(4):
        x = 2000.0 + 1000.0 * i
        mid = (north > 3000) & (north < 4000) & (np.abs(east - x) < 300)
        assert mid.sum() > 50
        assert np.abs(east[mid] - x).max() < 8.0  # settled on the lane 1000 ft in
    assert np.isfinite(flight.vertex_s).all()  # every waypoint passed, in order
    assert (np.diff(flight.vertex_s) >= 0).all()
    assert flight.arrived


def test_replay_of_the_commands_is_the_same_flight(model):
    pts = _lanes(3)
    n = len(pts) - 1
    flight = _fly(model, Route(pts, np.full(n, 90.0), np.nan, 400.0), 300)
    again = simulate(model, east_ft=0.0, north_ft=0.0, alt_ft=600.0, heading_rad=0.8,
                     airspeed_fps=70.0, heading_cmd_rad=flight.heading_cmd_rad,
                     airspeed_cmd_fps=flight.airspeed_cmd_fps, alt_cmd_ft=flight.alt_cmd_ft)
    np.testing.assert_array_equal(again.data, flight.trajectory.data)
    # the commands are what a float32 genome holds
    for c in (flight.heading_cmd_rad, flight.airspeed_cmd_fps, flight.alt_cmd_ft):
        np.testing.assert_array_equal(c, c.astype(np.float32))


def test_terrain_following_holds_the_agl_and_climbs_ahead_of_a_ridge(model):
    heights = np.full((400, 800), 100.0)
    east = (np.arange(800) + 0.5) * 20.0
    heights += 400.0 * np.exp(-((east - 10000.0) / 800.0) ** 2)[None, :]  # a ridge, 10 km east
    pts = np.array([[500.0, 3000.0], [15500.0, 3000.0]])
    flight = _fly(model, Route(pts, 80.0, np.nan, 400.0), 190, heights=heights)
    tr = flight.trajectory
    ground = heights[150, np.clip((tr["east_ft"] / 20.0).astype(int), 0, 799)]
    agl = tr["alt_ft"] - ground
    settled = tr["t_s"] > 40.0  # after the descent from 600 ft
    assert agl[settled].min() > 330.0  # it climbs early enough: the ridge is met at the AGL
    flat = settled & (tr["east_ft"] < 4000)  # the ridge is still beyond the look-ahead
    assert agl[flat].mean() == pytest.approx(400.0, abs=15.0)


def test_time_to_go_segments_arrive_on_time_and_then_circle(model):
    pts = np.array([[0.0, 0.0], [3000.0, 3000.0], [6000.0, 0.0]])
    length = 2 * math.hypot(3000.0, 3000.0)
    arrive = length / 70.0  # 70 ft/s on average: inside the range
    route = Route(pts, np.array([np.nan, np.nan]), np.array([600.0, 600.0]), np.nan,
                  arrive_s=arrive)
    flight = _fly(model, route, int(arrive) + 60)
    assert flight.arrived
    assert flight.vertex_s[-1] == pytest.approx(arrive, abs=4.0)
    tr = flight.trajectory
    after = tr["t_s"] > arrive + 20
    d = np.hypot(tr["east_ft"][after] - 6000.0, tr["north_ft"][after])
    assert d.max() < 900.0  # circling the last waypoint


def test_route_refuses_bad_input():
    pts = np.array([[0.0, 0.0], [1.0, 1.0]])
    with pytest.raises(ValueError, match="neither an altitude nor an AGL"):
        Route(pts, 70.0, np.nan, np.nan)
    with pytest.raises(ValueError, match="needs arrive_s"):
        Route(pts, np.nan, 500.0, np.nan)
    with pytest.raises(ValueError, match="k >= 2"):
        Route(pts[:1], 70.0, 500.0, np.nan)


def test_a_flight_continued_from_state_after_starts_where_the_flight_is(model):
    from planning.flight.simulator import state_after

    pts = _lanes(3)
    n = len(pts) - 1
    whole = _fly(model, Route(pts, np.full(n, 90.0), np.nan, 400.0), 300)
    x = state_after(model, east_ft=0.0, north_ft=0.0, alt_ft=600.0, heading_rad=0.8,
                    airspeed_fps=70.0, heading_cmd_rad=whole.heading_cmd_rad,
                    airspeed_cmd_fps=whole.airspeed_cmd_fps, alt_cmd_ft=whole.alt_cmd_ft,
                    t_s=150)
    t = whole.trajectory
    at = int(np.flatnonzero(np.isclose(t["t_s"], 150.0))[0])
    here = np.array([t["east_ft"][at], t["north_ft"][at]])
    passed = int(np.flatnonzero(whole.vertex_s <= 150.0)[-1])
    rest = np.vstack([here, pts[passed + 1:]])  # the rest of the route, planned from here
    tail = _fly(model, Route(rest, np.full(len(rest) - 1, 90.0), np.nan, 400.0), 150, state=x,
                t0_s=150, heading_cmd0_rad=float(whole.heading_cmd_rad[149]))
    tt = tail.trajectory
    np.testing.assert_allclose(tt["t_s"], t["t_s"][at:])
    for c in ("east_ft", "north_ft", "alt_ft", "airspeed_fps"):  # the same state at 150 s
        assert tt[c][0] == pytest.approx(t[c][at], abs=1e-9)
    d = np.hypot(tt["east_ft"] - t["east_ft"][at:], tt["north_ft"] - t["north_ft"][at:])
    assert d.max() < 30.0  # the same lanes, planned afresh from that state
    assert np.isclose(tail.vertex_s[-1], whole.vertex_s[-1], atol=3.0)
    assert abs(tail.heading_cmd_rad[0] - whole.heading_cmd_rad[149]) < np.pi  # continuous


def test_on_time_makes_the_last_segments_time_to_go_and_the_aircraft_is_there_on_time(model):
    pts = _lanes(3)
    n = len(pts) - 1
    route = Route(pts, np.full(n, 80.0), np.nan, 400.0)
    seg_s = np.hypot(*np.diff(pts, axis=0).T) / 80.0
    reached = _fly(model, route, 600).vertex_s[-1]  # at 80 ft/s all the way
    arrive = float(reached + 10.0)  # the last lane (37.5 s at 80 ft/s) flown 10 s slower
    timed = route.on_time(arrive_s=arrive, window_s=float(seg_s[-1]))
    assert np.isnan(timed.airspeed_fps[-1]) and np.isfinite(timed.airspeed_fps[:-1]).all()
    assert timed.arrive_s == arrive
    # time to go counts from the aircraft, not from its look-ahead point, and as flown: the
    # aircraft reaches the end when arrive_s says, not a look-ahead early or late
    flight = _fly(model, timed, int(timed.arrive_s))
    end = np.hypot(flight.trajectory["east_ft"][-1] - pts[-1, 0],
                   flight.trajectory["north_ft"][-1] - pts[-1, 1])
    assert end < 60.0


def test_above_is_a_floor_over_the_terrain_under_every_segment():
    pts = _lanes(2)
    n = len(pts) - 1
    agl = np.full(n, np.nan)
    agl[0] = 500.0
    route = Route(pts, 80.0, 900.0, agl).above(350.0)
    assert route.agl_ft[0] == 500.0 and (route.agl_ft[1:] == 350.0).all()
    np.testing.assert_array_equal(route.alt_ft, 900.0)


def test_time_to_go_in_gusts_flies_the_measured_wind_to_the_point_itself(model):
    # Into and across an 18 ft/s wind in light gusts, the last 300 s timed to a required time
    # of arrival: time to go makes its ground speed good in the wind the aircraft measures
    # (GPS less air data, low-passed), and with capture 0 the aircraft flies to the end itself
    # rather than turning onto its circle a capture early. Measured: at most 77 ft off in 12
    # draws (the mean wind's triangle with the default capture: up to 117 ft).
    from planning.flight.simulator import DEFAULT_STEPS_PER_SECOND
    from planning.flight.wind import Wind

    pts = np.array([(0.0, 0.0), (0.0, 4000.0), (6000.0, 4000.0), (6000.0, 8000.0)])
    n = 300
    timed = Route(pts, np.full(3, 72.0), 600.0, np.nan).on_time(arrive_s=float(n), window_s=1e9)
    wind = Wind(0.0, -18.0, "light")
    ends = []
    for draw in range(12):
        noise = wind.noise(np.random.default_rng(draw), n, DEFAULT_STEPS_PER_SECOND)
        tr = fly_route(model, timed, east_ft=0.0, north_ft=-200.0, alt_ft=600.0,
                       heading_rad=0.0, airspeed_fps=70.0, duration_s=n,
                       heights_ft=np.full((600, 600), 100.0), cell_ft=20.0,
                       airspeed_range_fps=(55.0, 95.0), loiter_radius_ft=600.0, wind=wind,
                       gust_noise=noise, capture_ft=0.0).trajectory
        ends.append(math.hypot(tr["east_ft"][-1] - pts[-1, 0], tr["north_ft"][-1] - pts[-1, 1]))
    assert max(ends) < 100.0
    assert np.median(ends) < 40.0
