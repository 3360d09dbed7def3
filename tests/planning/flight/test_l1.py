"""The L1 waypoint follower: captures a line with its damping, anticipates corners, arrives,
and flies gusts reproducibly (the figures are measured on the aerosonde and its autopilot)."""

import math

import numpy as np
import pytest

from planning.flight import closed_loop_model, load_aircraft, simulate
from planning.flight.guidance import Route, _Grid, fly_route
from planning.flight.l1 import L1Gains, fly_l1
from planning.flight.wind import Wind
from planning.paths.final.kinematics import calibrate_turn_model

HEIGHTS = np.full((400, 400), 100.0)


@pytest.fixture(scope="module")
def model():
    return closed_loop_model(load_aircraft("aerosonde"))


@pytest.fixture(scope="module")
def turn(model):
    return calibrate_turn_model(model, (55.0, 75.0, 95.0))


def _route(pts, speed):
    pts = np.asarray(pts, dtype=np.float64)
    return Route(pts, np.full(len(pts) - 1, speed), np.nan, 400.0)


def _fly(model, turn, pts, speed, duration, **kw):
    return fly_l1(model, _route(pts, speed), turn, east_ft=0.0, north_ft=0.0, alt_ft=400.0,
                  heading_rad=0.0, airspeed_fps=speed, duration_s=duration,
                  heights_ft=HEIGHTS, cell_ft=20.0, airspeed_range_fps=(55.0, 95.0), **kw)


def _at(tr, t):
    return int(np.searchsorted(tr["t_s"], t))


@pytest.mark.parametrize("speed", [60.0, 95.0])
def test_a_cross_track_offset_is_captured_with_the_loops_damping(model, turn, speed):
    # parallel to the line, 200 ft left of it; damping 0.75 allows exp(-pi z / sqrt(1 - z^2))
    # = 2.8 % of overshoot (6 ft); measured < 0.5 ft (the rate limit smooths the capture)
    gains = L1Gains()
    assert gains.damping == 0.75
    flight = _fly(model, turn, [[200.0, 0.0], [200.0, 30000.0]], speed, 150)
    tr = flight.trajectory
    err = tr["east_ft"] - 200.0
    assert err.max() < 0.03 * 200.0  # overshoot within the damping's bound
    assert abs(err[_at(tr, 20.0)]) < 15.0  # more than 92 % captured in 20 s (measured 2-8 ft)
    assert np.abs(err[_at(tr, 60.0):]).max() < 1.0  # settled on the line
    # a period of 12 s: not slower than the pursuit follower's capture by much either
    assert abs(err[_at(tr, 40.0)]) < 2.0


@pytest.mark.parametrize("speed", [60.0, 95.0])
def test_a_right_angle_is_anticipated_inside_the_turn_without_overshoot(model, turn, speed):
    pts = [[0.0, 0.0], [0.0, 4000.0], [4000.0, 4000.0]]
    flight = _fly(model, turn, pts, speed, int(8000.0 / speed) + 20)
    assert flight.arrived
    tr = flight.trajectory
    before = tr["t_s"] < flight.vertex_s[2]  # the corner, not the circle after arrival
    e, n = tr["east_ft"][before], tr["north_ft"][before]
    # beyond the second leg: at most 40 ft (measured 11 ft at 60 ft/s, 18 ft at 95 ft/s)
    assert n.max() - 4000.0 < 40.0
    assert -e[n > 1000.0].min() < 2.0  # never outside the corner's first leg either
    r = turn.turn_radius_ft(speed)
    # inside the turn: the corner is cut at least as much as an arc of the tightest radius
    # (0.41 R from the corner), by at most 0.75 R
    cut = float(np.hypot(e, n - 4000.0).min())
    assert (math.sqrt(2.0) - 1.0) * r < cut < 0.75 * r
    assert np.abs(n[e > 2000.0] - 4000.0).max() < 5.0  # settled on the second leg
    # the pursuit follower of the export check at the same corner overshoots by 1.5-2.5 s
    pursuit = fly_route(model, _route(pts, speed), east_ft=0.0, north_ft=0.0, alt_ft=400.0,
                        heading_rad=0.0, airspeed_fps=speed, duration_s=int(8000.0 / speed) + 20,
                        heights_ft=HEIGHTS, cell_ft=20.0, airspeed_range_fps=(55.0, 95.0),
                        lookahead_s=2.0, lead_s=2.0, loiter_radius_ft=600.0)
    ptr = pursuit.trajectory
    p_before = ptr["t_s"] < pursuit.vertex_s[2]
    assert ptr["north_ft"][p_before].max() - 4000.0 > 90.0


def test_every_waypoint_is_passed_in_order_and_the_last_is_circled(model, turn):
    pts = [[0.0, 0.0], [0.0, 3000.0], [2500.0, 4500.0], [5000.0, 3000.0], [5000.0, 500.0]]
    flight = _fly(model, turn, pts, 80.0, 260)
    assert flight.arrived
    assert np.isfinite(flight.vertex_s).all() and (np.diff(flight.vertex_s) > 0).all()
    length = _route(pts, 80.0).length_ft
    assert flight.vertex_s[-1] == pytest.approx(length / 80.0, abs=6.0)  # at the airspeed
    tr = flight.trajectory
    circling = tr["t_s"] > flight.vertex_s[-1] + 60.0
    d = np.hypot(tr["east_ft"][circling] - 5000.0, tr["north_ft"][circling] - 500.0)
    loiter = 1.2 * turn.turn_radius_ft(95.0)  # LOITER_TURNS tightest turns at the top speed
    assert np.abs(d - loiter).max() < 0.1 * loiter
    stopped = _fly(model, turn, pts, 80.0, 260, stop_at_end=True)
    end = stopped.trajectory
    # stopped at the capture (1 s at the top speed) from the position 1 s ahead (the lead)
    assert math.hypot(end["east_ft"][-1] - 5000.0, end["north_ft"][-1] - 500.0) < 95.0 + 80.0


def test_gusts_are_deterministic_for_a_seed_and_the_commands_replay(model, turn):
    wind = Wind(20.0, 0.0, "light")
    pts = [[0.0, 0.0], [0.0, 4000.0], [4000.0, 4000.0]]

    def gusty(seed):
        noise = wind.noise(np.random.default_rng(seed), 90, 50)
        return _fly(model, turn, pts, 75.0, 90, wind=wind, gust_noise=noise), noise

    a, noise = gusty(7)
    b, _ = gusty(7)
    c, _ = gusty(8)
    np.testing.assert_array_equal(a.trajectory.data, b.trajectory.data)
    assert not np.array_equal(a.trajectory.data, c.trajectory.data)
    # the gusts move the aircraft but the follower still holds the line (cross-track < 30 ft)
    tr = a.trajectory
    leg1 = (tr["north_ft"] > 1000.0) & (tr["north_ft"] < 3000.0)
    assert 0.5 < np.abs(tr["east_ft"][leg1]).max() < 30.0
    again = simulate(model, east_ft=0.0, north_ft=0.0, alt_ft=400.0, heading_rad=0.0,
                     airspeed_fps=75.0, heading_cmd_rad=a.heading_cmd_rad,
                     airspeed_cmd_fps=a.airspeed_cmd_fps, alt_cmd_ft=a.alt_cmd_ft, wind=wind,
                     gust_noise=noise, terrain=_Grid(HEIGHTS, 20.0))
    np.testing.assert_array_equal(again.data, a.trajectory.data)


def test_bad_gains_and_turn_models_are_refused(model, turn):
    for bad in ({"period_s": 0.0}, {"damping": 0.0}, {"damping": 2.5}, {"lead_s": -1.0},
                {"turn_margin": 0.0}, {"min_l1_ft": math.nan}, {"turn_lag_s": -0.5}):
        with pytest.raises(ValueError, match="L1Gains"):
            L1Gains(**bad)
    assert L1Gains().l1_ft(60.0) == pytest.approx(0.75 * 12.0 * 60.0 / math.pi)
    assert L1Gains().l1_ft(1.0) == 50.0

    class Broken:
        speeds_fps = np.array([55.0, 95.0])
        gain = np.array([0.8, 0.7])
        rate_max = np.array([0.2, -0.1])

    with pytest.raises(ValueError, match="turn_model"):
        _fly(model, Broken(), [[0.0, 0.0], [0.0, 1000.0]], 60.0, 10)
    with pytest.raises(TypeError, match="L1Gains"):
        _fly(model, turn, [[0.0, 0.0], [0.0, 1000.0]], 60.0, 10, gains={"period_s": 10})
