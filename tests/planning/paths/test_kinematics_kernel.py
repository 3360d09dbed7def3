"""The kinematic model of ``planning.paths.final.kinematics`` against closed-form geometry.

The oracles are independent of the kernels: a straight leg at constant speed is a straight
line ``v t``; a turn at the saturated rate ``omega`` is, for the model's explicit Euler steps
of ``dt`` (course first, then position), a regular polygon of side ``v dt`` and exterior angle
``omega dt`` — its vertices lie on a circle of radius ``v dt / (2 sin(omega dt / 2))`` (within
0.05 % of ``v / omega``); a first-order speed loop reaches its
command; pursuit of a straight line or a point ends on it.
"""

import math

import numpy as np
import pytest

from planning.flight import pursuit
from planning.paths.final import kinematics
from planning.paths.final.kinematics import KinState, Steering, TurnModel, fly, steer

MODEL = TurnModel(np.array([55.0, 70.0, 85.0]), np.array([0.9, 0.8, 0.65]),
                  np.array([0.26, 0.21, 0.17]), np.array([0.45, 0.55, 0.7]),
                  speed_gain=0.4, accel_fps2=3.0, climb_fps=15.0)
SINGLE = TurnModel(np.array([70.0]), np.array([0.8]), np.array([0.2]), np.array([0.2]),
                   speed_gain=0.5, accel_fps2=2.0, climb_fps=10.0)
DT = kinematics._DT


@pytest.mark.parametrize("course", [0.0, 0.7, math.pi, -2.2])
@pytest.mark.parametrize("speed", [55.0, 80.0])
def test_a_straight_leg_is_the_line_v_t(course, speed):
    state = KinState(100.0, -50.0, course, 0.0, speed)
    n = 40
    pos, end = fly(MODEL, state, np.full(n, course), np.full(n, speed))
    t = np.arange(n + 1)
    want = np.stack([100.0 + speed * t * math.sin(course),
                     -50.0 + speed * t * math.cos(course)], axis=1)
    np.testing.assert_allclose(pos, want, rtol=0, atol=1e-9 * speed * n)
    assert (end.course, end.rate, end.speed) == pytest.approx((course, 0.0, speed))


@pytest.mark.parametrize("model, speed", [(MODEL, 55.0), (MODEL, 70.0), (MODEL, 85.0),
                                          (SINGLE, 70.0)])
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_a_saturated_turn_is_a_circle_of_radius_v_over_omega(model, speed, side):
    _gain, rate_max, _tau = model.at(speed)
    omega = side * rate_max
    state = KinState(0.0, 0.0, 0.3, omega, speed)  # already turning at the limit
    n = math.ceil(2 * math.pi / rate_max)  # a little more than a full turn
    # the command stays 90° ahead of the course: the rate stays saturated throughout
    headings = 0.3 + omega * np.arange(1, n + 1) + side * math.pi / 2
    pos, end = fly(model, state, headings, np.full(n, speed))
    radius = speed * DT / (2 * math.sin(rate_max * DT / 2))
    assert radius == pytest.approx(speed / rate_max, rel=5e-4)
    # the circumcentre: on the first chord's perpendicular bisector (the chord has the course
    # after the first step), R cos(omega dt / 2) to the side the aircraft turns to
    c1 = 0.3 + omega * DT
    chord = np.array([math.sin(c1), math.cos(c1)])
    right = np.array([math.cos(c1), -math.sin(c1)])
    centre = 0.5 * speed * DT * chord + side * radius * math.cos(rate_max * DT / 2) * right
    np.testing.assert_allclose(np.hypot(*(pos - centre).T), radius, rtol=1e-9)
    assert end.course == pytest.approx(0.3 + omega * n, abs=1e-9)
    assert abs(end.rate) == pytest.approx(rate_max)


def test_the_speed_loop_reaches_its_command_at_the_acceleration_limit_then_exponentially():
    state = KinState(0.0, 0.0, 0.0, 0.0, 55.0)
    n = 40
    _, end = fly(MODEL, state, np.zeros(n), np.full(n, 85.0))
    assert end.speed == pytest.approx(85.0, abs=0.05)
    _, one = fly(MODEL, state, np.zeros(1), [85.0])  # 30 ft/s off: accel-limited for 1 s
    assert one.speed == pytest.approx(55.0 + MODEL.accel_fps2, abs=1e-12)


def test_pursuit_of_a_straight_line_ends_on_it_heading_along_it():
    state = KinState(400.0, 0.0, 0.0, 0.0, 70.0)  # 400 ft east of a line running north
    st = steer(MODEL, state, [[0.0, 0.0], [0.0, 8000.0]], 70.0, 200)
    assert isinstance(st, Steering) and st.arrived
    assert np.abs(st.positions[-20:, 0]).max() < 15.0  # captured: cross-track < 15 ft
    assert st.miss_ft < 2 * 70.0
    assert math.remainder(st.end.course, 2 * math.pi) == pytest.approx(0.0, abs=0.05)
    assert np.all(np.diff(st.progress) >= 0.0)
    assert st.positions.shape == (st.seconds + 1, 2)


@pytest.mark.parametrize("capture_ft", [25.0, 200.0])
def test_pursuit_of_a_point_arrives_within_its_capture_distance(capture_ft):
    state = KinState(0.0, 0.0, math.pi, 0.0, 70.0)  # heading away from the point
    st = steer(MODEL, state, [3000.0, 2000.0], 70.0, 300, capture_ft=capture_ft)
    assert st.arrived
    assert st.miss_ft <= 2 * capture_ft + 70.0
    assert st.length_ft >= math.hypot(3000.0, 2000.0)  # never shorter than the straight line


def test_pursuit_follows_lawn_mower_lanes_in_order():
    lanes, length, spacing = 4, 3000.0, 300.0
    poly = []
    for i in range(lanes):
        a, b = (0.0, length) if i % 2 == 0 else (length, 0.0)
        poly += [(a, spacing * i), (b, spacing * i)]
    st = steer(MODEL, KinState(0.0, 0.0, math.pi / 2, 0.0, 60.0), np.array(poly), 60.0, 600,
               capture_ft=100.0)
    assert np.all(np.diff(st.progress) >= 0.0)
    passed = [int(np.argmax(st.progress >= s)) for s in st.vertex_s[1:] if st.progress[-1] >= s]
    assert passed == sorted(passed) and len(passed) >= 2 * lanes - 2


def test_wrap_is_math_remainder_exactly():
    rng = np.random.default_rng(1)
    xs = np.concatenate([rng.uniform(-50.0, 50.0, 2000), rng.normal(0.0, 1e4, 200),
                         [0.0, -0.0, math.pi, -math.pi, 3 * math.pi, -3 * math.pi,
                          pursuit._TWO_PI, 2 * pursuit._TWO_PI, 1e-300, 1e15]])
    for x in xs:
        want = math.remainder(float(x), pursuit._TWO_PI)
        got = pursuit._wrap(float(x))
        assert got == want and math.copysign(1.0, got) == math.copysign(1.0, want), x
    assert math.isnan(pursuit._wrap(math.nan))


@pytest.mark.parametrize("model", [MODEL, SINGLE])
def test_turn_params_interpolate_the_table_linearly(model):
    args = model._kernel_args()
    sp = model.speeds_fps
    for v in [*np.linspace(30.0, 110.0, 161), *sp]:
        got = kinematics._turn_params(args[0], args[1], args[2], args[3], float(v))
        want = [float(np.interp(v, sp, col)) for col in (model.gain, model.rate_max,
                                                         model.tau_s)]
        assert got == pytest.approx(want, abs=1e-12)
        assert got == pytest.approx(model.at(v), abs=1e-12)


def test_edge_cases():
    state = KinState(0.0, 0.0, 0.0, 0.0, 70.0)
    with pytest.raises(ValueError):
        fly(MODEL, state, np.zeros(3), np.full(2, 70.0))
    poly = [[0.0, 0.0], [0.0, 4000.0]]
    for max_s in (0, -3):
        assert steer(MODEL, state, poly, 70.0, max_s).seconds == 0
    assert steer(MODEL, state, poly, 70.0, 1).seconds == 1
    st = steer(MODEL, state, [[0.0, 0.0], [0.0, 30.0]], 70.0, 50)  # already at the end
    assert st.arrived and st.seconds == 0 and len(st.progress) == 1
    steer(MODEL, state, [[0.0, 0.0], [0.0, 30.0]], np.empty(0), 50)  # no command needed
    with pytest.raises(IndexError):
        steer(MODEL, state, poly, np.empty(0), 50)
    assert (state.east, state.north, state.course, state.rate, state.speed) == (
        0.0, 0.0, 0.0, 0.0, 70.0)  # the start state is not changed


def test_one_compiled_signature_whatever_the_input_types():
    state = KinState(np.float64(1.0), 2, np.float64(0.1), 0, 70)
    ro = np.array([[0.0, 0.0], [3000.0, 0.0], [3000.0, 300.0], [0.0, 300.0]],
                  dtype=np.float32)
    ro.flags.writeable = False
    speeds = np.full(5, 70, dtype=np.int64)
    speeds.flags.writeable = False
    for poly in (ro, ro.tolist(), np.asfortranarray(ro.astype(np.float64))[::1]):
        steer(MODEL, state, poly, speeds, 80)
        steer(MODEL, state, poly, np.float32(65.0), 80, 50)
    fly(MODEL, state, speeds.astype(np.float32) * 0.01, speeds)
    assert len(kinematics._steer.signatures) == 1
    assert len(kinematics._fly.signatures) == 1
