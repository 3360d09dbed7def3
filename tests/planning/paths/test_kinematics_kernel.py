"""The numba kernels of ``planning.paths.final.kinematics`` against the old pure-Python code.

The ``_reference_*`` functions and class below are the pure-Python ``steer``/``fly`` (with
``_advance``, ``_integrate``, ``_Track``, ``TurnModel.at`` and the calibration's ``_response``)
as they were before the port, copied verbatim but for the names.
"""

import math

import numpy as np
import pytest

from planning.flight import pursuit
from planning.paths.final import kinematics
from planning.paths.final.kinematics import (
    LOOKAHEAD_S,
    KinState,
    Steering,
    TurnModel,
    fly,
    steer,
)

TOL = 1e-6

# --------------------------------------------------------------------------- reference (old)

_reference_DT = 0.25
_reference_STEPS = round(1.0 / _reference_DT)
_reference_TWO_PI = 2.0 * math.pi


_reference_tables = {}  # the old TurnModel._table cache, by model


def _reference_at(model, speed_fps):
    v = float(speed_fps)
    if id(model) not in _reference_tables:
        _reference_tables[id(model)] = (
            model, model.speeds_fps.tolist(),
            [tuple(float(x) for x in row) for row in
             np.stack([model.gain, model.rate_max, model.tau_s], axis=1)])
    _, sp, table = _reference_tables[id(model)]
    if len(sp) == 1 or v <= sp[0]:
        return table[0]
    if v >= sp[-1]:
        return table[-1]
    k = 0
    while sp[k + 1] < v:
        k += 1
    u = (v - sp[k]) / (sp[k + 1] - sp[k])
    a, b = table[k], table[k + 1]
    return a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1]), a[2] + u * (b[2] - a[2])


def _reference_advance(model, s, heading_cmd, speed_cmd):
    gain, rate_max, tau = _reference_at(model, s.speed)
    _reference_integrate(s, heading_cmd, speed_cmd, gain, rate_max,
                         min(1.0, _reference_DT / tau), model.speed_gain, model.accel_fps2)


def _reference_integrate(s, heading_cmd, speed_cmd, gain, rate_max, lag, speed_gain, accel):
    for _ in range(_reference_STEPS):
        want = min(rate_max, max(-rate_max, gain * math.remainder(heading_cmd - s.course,
                                                                   _reference_TWO_PI)))
        s.rate += (want - s.rate) * lag
        s.speed += min(accel, max(-accel, speed_gain * (speed_cmd - s.speed))) * _reference_DT
        s.course += s.rate * _reference_DT
        s.east += s.speed * math.sin(s.course) * _reference_DT
        s.north += s.speed * math.cos(s.course) * _reference_DT


def _reference_fly(model, state, headings, speeds):
    s = state.copy()
    out = np.empty((len(headings) + 1, 2))
    out[0] = s.east, s.north
    for k, (h, v) in enumerate(zip(headings, speeds, strict=True)):
        _reference_advance(model, s, float(h), float(v))
        out[k + 1] = s.east, s.north
    return out, s


class _reference_Track:
    def __init__(self, poly):
        self.x = poly[:, 0].tolist()
        self.y = poly[:, 1].tolist()
        cum = [0.0]
        for k in range(len(self.x) - 1):
            cum.append(cum[-1] + math.hypot(self.x[k + 1] - self.x[k], self.y[k + 1] - self.y[k]))
        self.cum = cum
        self.total = cum[-1]
        self.seg = 0

    def project(self, px, py, s_min, reach):
        best_d, best_s = math.inf, s_min
        k = self.seg
        last = len(self.x) - 1
        while k < last and self.cum[k] <= s_min + reach:
            ax, ay = self.x[k], self.y[k]
            dx, dy = self.x[k + 1] - ax, self.y[k + 1] - ay
            seg2 = dx * dx + dy * dy
            u = 0.0 if seg2 <= 1e-12 else min(1.0, max(0.0, ((px - ax) * dx + (py - ay) * dy)
                                                       / seg2))
            s = self.cum[k] + u * math.sqrt(seg2)
            if s >= s_min - 1.0:
                d = math.hypot(ax + u * dx - px, ay + u * dy - py)
                if d < best_d:
                    best_d, best_s, best_k = d, max(s, s_min), k
            k += 1
        if best_d < math.inf:
            self.seg = best_k
        return best_s

    def point_at(self, s):
        s = min(max(s, 0.0), self.total)
        k = self.seg
        while k < len(self.x) - 2 and self.cum[k + 1] < s:
            k += 1
        seg = self.cum[k + 1] - self.cum[k]
        u = 0.0 if seg <= 0 else (s - self.cum[k]) / seg
        return (self.x[k] + u * (self.x[k + 1] - self.x[k]),
                self.y[k] + u * (self.y[k + 1] - self.y[k]))


def _reference_steer(model, state, polyline, speeds, max_s, capture_ft=None):
    poly = np.asarray(polyline, dtype=np.float64).reshape(-1, 2)
    if len(poly) == 1:
        poly = np.vstack([[state.east, state.north], poly])
    track = _reference_Track(poly)
    end_x, end_y = track.x[-1], track.y[-1]
    constant = np.ndim(speeds) == 0
    speed_list = None if constant else np.asarray(speeds, dtype=np.float64).tolist()
    s = state.copy()
    heads, pts, progress = [], [(s.east, s.north)], []
    s_proj = 0.0
    arrived = False
    for k in range(int(max_s)):
        capture = s.speed if capture_ft is None else capture_ft
        s_proj = track.project(s.east, s.north, s_proj, 3.0 * max(s.speed, 1.0) + capture)
        progress.append(s_proj)
        if track.total - s_proj <= capture:
            arrived = math.hypot(end_x - s.east, end_y - s.north) <= 2.0 * capture
            break
        cx, cy = track.point_at(s_proj + LOOKAHEAD_S * max(s.speed, 1.0))
        bearing = math.atan2(cx - s.east, cy - s.north)
        cmd = s.course + math.remainder(bearing - s.course, _reference_TWO_PI)
        heads.append(cmd)
        v = float(speeds) if constant else speed_list[min(k, len(speed_list) - 1)]
        _reference_advance(model, s, cmd, v)
        pts.append((s.east, s.north))
    miss = math.hypot(end_x - s.east, end_y - s.north)
    return Steering(np.asarray(heads, dtype=np.float64), np.asarray(pts, dtype=np.float64),
                    arrived, s, miss, np.asarray(progress), np.asarray(track.cum))


def _reference_response(params, commands, v0, duration_s):
    gain, rate_max, tau = params
    s = KinState(0.0, 0.0, 0.0, 0.0, v0)
    out = [0.0]
    lag = min(1.0, _reference_DT / tau)
    for k in range(int(duration_s)):
        _reference_integrate(s, float(commands[min(k, len(commands) - 1)]), v0, gain,
                             rate_max, lag, 0.0, 0.0)
        out.append(s.course)
    return np.asarray(out)


# --------------------------------------------------------------------------- fixtures

MODEL = TurnModel(np.array([55.0, 70.0, 85.0]), np.array([0.9, 0.8, 0.65]),
                  np.array([0.26, 0.21, 0.17]), np.array([0.45, 0.55, 0.7]),
                  speed_gain=0.4, accel_fps2=3.0, climb_fps=15.0)
SINGLE = TurnModel(np.array([70.0]), np.array([0.8]), np.array([0.2]), np.array([0.2]),
                   speed_gain=0.5, accel_fps2=2.0, climb_fps=10.0)


def _lawn_mower(lanes=6, length=3000.0, spacing=300.0):
    pts = []
    for i in range(lanes):
        a, b = (0.0, length) if i % 2 == 0 else (length, 0.0)
        pts += [(a, spacing * i), (b, spacing * i)]
    return np.array(pts)


def _random_state(rng, at=(0.0, 0.0), spread=200.0):
    return KinState(float(at[0] + rng.uniform(-spread, spread)),
                    float(at[1] + rng.uniform(-spread, spread)),
                    float(rng.uniform(-4 * math.pi, 4 * math.pi)),
                    float(rng.uniform(-0.2, 0.2)), float(rng.uniform(45.0, 95.0)))


def _random_polyline(rng):
    k = int(rng.integers(2, 13))
    steps = rng.normal(0.0, 1500.0, size=(k - 1, 2))
    return np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)])


def _doubling_back(rng):
    pts = [(0.0, 0.0)]
    heading = rng.uniform(0.0, 2 * math.pi)
    for _ in range(int(rng.integers(3, 8))):
        heading += math.pi + rng.uniform(-0.4, 0.4)  # 155°..180° turns
        length = rng.uniform(300.0, 3000.0)
        pts.append((pts[-1][0] + length * math.sin(heading),
                    pts[-1][1] + length * math.cos(heading)))
    return np.array(pts)


def _speeds(rng, kind):
    if kind == "scalar":
        return float(rng.uniform(50.0, 90.0))
    if kind == "short":  # shorter than the manoeuvre: the last holds
        return rng.uniform(45.0, 95.0, size=int(rng.integers(1, 12)))
    return rng.uniform(45.0, 95.0, size=400)


def _assert_same_steering(new, ref):
    assert isinstance(new, Steering)
    assert new.arrived == ref.arrived
    assert new.seconds == ref.seconds
    assert len(new.progress) == len(ref.progress)
    assert new.positions.shape == ref.positions.shape == (ref.seconds + 1, 2)
    np.testing.assert_allclose(new.headings, ref.headings, rtol=0, atol=TOL)
    np.testing.assert_allclose(new.positions, ref.positions, rtol=0, atol=TOL)
    np.testing.assert_allclose(new.progress, ref.progress, rtol=0, atol=TOL)
    np.testing.assert_allclose(new.vertex_s, ref.vertex_s, rtol=0, atol=TOL)
    assert new.miss_ft == pytest.approx(ref.miss_ft, abs=TOL)
    _assert_same_state(new.end, ref.end)


def _assert_same_state(new, ref):
    assert isinstance(new, KinState)
    for name in ("east", "north", "course", "rate", "speed"):
        assert getattr(new, name) == pytest.approx(getattr(ref, name), abs=TOL), name


def _steer_both(model, state, poly, speeds, max_s, capture_ft):
    new = steer(model, state, poly, speeds, max_s, capture_ft=capture_ft)
    ref = _reference_steer(model, state, poly, speeds, max_s, capture_ft=capture_ft)
    _assert_same_steering(new, ref)
    return new


# --------------------------------------------------------------------------- helpers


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
def test_turn_params_is_turn_model_at(model):
    args = model._kernel_args()
    for v in [*np.linspace(30.0, 110.0, 161), 55.0, 70.0, 85.0]:
        got = kinematics._turn_params(args[0], args[1], args[2], args[3], float(v))
        assert got == pytest.approx(model.at(v), abs=1e-12)
        assert got == pytest.approx(_reference_at(model, v), abs=1e-12)


def test_response_matches_reference():
    rng = np.random.default_rng(2)
    for _ in range(20):
        params = (rng.uniform(0.05, 5.0), rng.uniform(0.02, 1.0), rng.uniform(0.05, 5.0))
        commands = rng.uniform(-3.0, 3.0, size=int(rng.integers(1, 45)))
        v0, duration = rng.uniform(50.0, 90.0), int(rng.integers(0, 45))
        np.testing.assert_allclose(kinematics._response(params, commands, v0, duration),
                                   _reference_response(params, commands, v0, duration),
                                   rtol=0, atol=TOL)


# --------------------------------------------------------------------------- fly


@pytest.mark.parametrize("model", [MODEL, SINGLE])
def test_fly_matches_reference(model):
    rng = np.random.default_rng(3)
    for _ in range(40):
        m = int(rng.integers(0, 120))
        state = _random_state(rng)
        headings = state.course + np.cumsum(rng.normal(0.0, 0.6, m))
        speeds = rng.uniform(40.0, 100.0, m)
        pos, end = fly(model, state, headings, speeds)
        ref_pos, ref_end = _reference_fly(model, state, headings, speeds)
        assert pos.shape == ref_pos.shape == (m + 1, 2)
        np.testing.assert_allclose(pos, ref_pos, rtol=0, atol=TOL)
        _assert_same_state(end, ref_end)
    # lists in, the start state untouched
    state = KinState(10.0, 20.0, 0.3, 0.0, 70.0)
    pos, end = fly(model, state, [0.3, 1.0, 2.0], [70, 75, 80])
    ref_pos, ref_end = _reference_fly(model, state, [0.3, 1.0, 2.0], [70, 75, 80])
    np.testing.assert_allclose(pos, ref_pos, rtol=0, atol=TOL)
    _assert_same_state(end, ref_end)
    assert (state.east, state.north, state.course, state.rate, state.speed) == (
        10.0, 20.0, 0.3, 0.0, 70.0)


def test_fly_rejects_mismatched_lengths_like_before():
    state = KinState(0.0, 0.0, 0.0, 0.0, 70.0)
    with pytest.raises(ValueError):
        _reference_fly(MODEL, state, np.zeros(3), np.full(2, 70.0))
    with pytest.raises(ValueError):
        fly(MODEL, state, np.zeros(3), np.full(2, 70.0))


# --------------------------------------------------------------------------- steer


@pytest.mark.parametrize("speed_kind", ["scalar", "short", "long"])
@pytest.mark.parametrize("capture_ft", [None, 40.0, 150.0])
def test_steer_straight_line(speed_kind, capture_ft):
    rng = np.random.default_rng(4)
    for _ in range(6):
        state = _random_state(rng)
        angle = rng.uniform(0.0, 2 * math.pi)
        length = rng.uniform(500.0, 9000.0)
        poly = [[state.east, state.north],
                [state.east + length * math.sin(angle), state.north + length * math.cos(angle)]]
        _steer_both(MODEL, state, poly, _speeds(rng, speed_kind), int(rng.integers(20, 250)),
                    capture_ft)


@pytest.mark.parametrize("speed_kind", ["scalar", "short", "long"])
@pytest.mark.parametrize("capture_ft", [None, 60.0])
def test_steer_sharp_turns_doubling_back(speed_kind, capture_ft):
    rng = np.random.default_rng(5)
    for _ in range(8):
        state = _random_state(rng, spread=50.0)
        _steer_both(MODEL, state, _doubling_back(rng), _speeds(rng, speed_kind),
                    int(rng.integers(50, 300)), capture_ft)
    # a hairpin back along itself, and a zero-length segment in the middle
    state = KinState(0.0, 0.0, 0.0, 0.0, 70.0)
    for poly in ([[0, 0], [0, 3000], [0, 0]], [[0, 0], [0, 2000], [0, 2000], [300, 0]]):
        _steer_both(MODEL, state, poly, _speeds(rng, speed_kind), 250, capture_ft)


@pytest.mark.parametrize("speed_kind", ["scalar", "short", "long"])
@pytest.mark.parametrize("capture_ft", [None, 100.0])
def test_steer_lawn_mower_lanes_300_ft_apart(speed_kind, capture_ft):
    rng = np.random.default_rng(6)
    poly = _lawn_mower()
    for max_s in (60, 150, 400):
        state = _random_state(rng, at=(0.0, 0.0), spread=30.0)
        st = _steer_both(MODEL, state, poly, _speeds(rng, speed_kind), max_s, capture_ft)
        # progress is forward only: the next lane, 300 ft away, is not taken for this one
        assert np.all(np.diff(st.progress) >= 0.0)


@pytest.mark.parametrize("capture_ft", [None, 25.0, 200.0])
def test_steer_single_point_polyline(capture_ft):
    rng = np.random.default_rng(7)
    for speed_kind in ("scalar", "short", "long"):
        for _ in range(5):
            state = _random_state(rng)
            target = rng.uniform(-5000.0, 5000.0, size=2)
            _steer_both(MODEL, state, target, _speeds(rng, speed_kind), 200, capture_ft)
            _steer_both(MODEL, state, [target.tolist()], _speeds(rng, speed_kind), 200,
                        capture_ft)


@pytest.mark.parametrize("model", [MODEL, SINGLE])
def test_steer_random_polylines(model):
    rng = np.random.default_rng(8)
    for i in range(60):
        state = _random_state(rng, spread=100.0)
        capture = None if i % 3 == 0 else float(rng.uniform(10.0, 200.0))
        _steer_both(model, state, _random_polyline(rng), _speeds(rng, ("scalar", "short",
                                                                        "long")[i % 3]),
                    int(rng.integers(1, 300)), capture)


def test_steer_edge_cases_like_before():
    state = KinState(0.0, 0.0, 0.0, 0.0, 70.0)
    poly = [[0.0, 0.0], [0.0, 4000.0]]
    for max_s in (0, -3, 1):
        _steer_both(MODEL, state, poly, 70.0, max_s, None)
    # already at the end: arrived at once, no commands
    st = _steer_both(MODEL, state, [[0.0, 0.0], [0.0, 30.0]], 70.0, 50, None)
    assert st.arrived and st.seconds == 0 and len(st.progress) == 1
    # an empty speed array fails only when a command is needed
    _steer_both(MODEL, state, [[0.0, 0.0], [0.0, 30.0]], np.empty(0), 50, None)
    for fn in (steer, _reference_steer):
        with pytest.raises(IndexError):
            fn(MODEL, state, poly, np.empty(0), 50)
    # the start state is not changed
    assert (state.east, state.north, state.course, state.rate, state.speed) == (
        0.0, 0.0, 0.0, 0.0, 70.0)


def test_one_compiled_signature_whatever_the_input_types():
    # (float64 and int state fields: with np.float32 ones the old code computed in float32)
    state = KinState(np.float64(1.0), 2, np.float64(0.1), 0, 70)
    ro = _lawn_mower(3).astype(np.float32)
    ro.flags.writeable = False
    speeds = np.full(5, 70, dtype=np.int64)
    speeds.flags.writeable = False
    for poly in (ro, ro.tolist(), np.asfortranarray(ro.astype(np.float64))[::1]):
        _steer_both(MODEL, state, poly, speeds, 80, None)
        _steer_both(MODEL, state, poly, np.float32(65.0), 80, 50)
    fly(MODEL, state, speeds.astype(np.float32) * 0.01, speeds)
    assert len(kinematics._steer.signatures) == 1
    assert len(kinematics._fly.signatures) == 1
