import dataclasses
import math
import pickle
from types import SimpleNamespace

import numpy as np
import pytest

from planning.ga import engine as ga
from planning.ga.registry import OPERATORS
from planning.paths import seed_path
from planning.paths.seed_path import build_layout, decode, filter_5s, normalize

AIRCRAFT = SimpleNamespace(airspeed_fps=(55.0, 95.0), min_agl_ft=300.0)


def make_uav(**kw):
    base = dict(id="U1", start=(0.0, 0.0, 1200.0), final=(0.0, 0.0, 1300.0), mission_time_s=400,
                start_heading_rad=0.3, start_airspeed_fps=70.0)
    base.update(kw)
    return SimpleNamespace(**base)


# start (0,0) -> DR at (0, 7000) via a bend at (1000, 3500) -> final (0,0)
LEGS = [np.array([[0.0, 0.0], [1000.0, 3500.0], [0.0, 7000.0]]),
        np.array([[0.0, 7000.0], [0.0, 0.0]])]


@pytest.fixture(scope="module")
def layout():
    return build_layout(make_uav(), AIRCRAFT, LEGS, roi_ft=(8000, 8000))


def test_layout_four_subpaths_per_piece(layout):
    assert layout.n_segments == 12  # three straight pieces x 4
    assert layout.leg.tolist() == [0] * 8 + [1] * 4
    total = 2 * math.hypot(1000, 3500) + 7000
    assert layout.n_steps == round(2 * math.hypot(1000, 3500) / 70) + round(7000 / 70)
    assert abs(layout.n_steps - total / 70) <= 1
    h = layout.part(layout.plan, 0, 1)
    np.testing.assert_allclose(h[:4], math.atan2(1000, 3500), atol=1e-6)
    np.testing.assert_allclose(np.abs(h[8:]), math.pi, atol=1e-6)  # due South
    assert layout.plan.dtype == np.float32


def test_plan_fits_mission_time():
    short = build_layout(make_uav(mission_time_s=200, start_airspeed_fps=60), AIRCRAFT, LEGS)
    assert short.n_steps <= 200
    total = 2 * math.hypot(1000, 3500) + 7000
    np.testing.assert_allclose(short.part(short.plan, 1, 1), total / 200, rtol=1e-6)  # sped up


def test_normalize_invariants_and_idempotent(layout):
    rng = np.random.default_rng(0)
    g = layout.plan.astype(np.float64) + rng.normal(0, 30, layout.n_genes)
    n = normalize(g, layout)
    assert n.dtype == np.float32
    for b in range(3):
        steps = layout.part(n, b, 0)
        assert np.all(steps >= 1) and np.all(steps == np.round(steps))
        np.testing.assert_array_equal(np.bincount(layout.leg, weights=steps), layout.leg_steps)
        fr = layout.part(n, b, 2)
        assert np.all((fr >= 0) & (fr <= seed_path.FRACTION_MAX))
    assert np.all(np.abs(layout.part(n, 0, 1)) <= math.pi + 1e-6)
    v = layout.part(n, 1, 1)
    assert v.min() >= 55 and v.max() <= 95
    np.testing.assert_array_equal(normalize(n, layout), n)


def test_paper_fig14_turn_start():
    # 120 s at pi/2 with fraction 0.15 holds pi/2 for 102 s and turns from the 103rd second
    prof = seed_path._profile(np.array([120, 50]), np.array([math.pi / 2, math.pi / 4]),
                              np.array([0.15, 0.0]), 170, angular=True)
    assert np.all(prof[:102] == math.pi / 2)
    assert prof[102] < math.pi / 2 and prof[119] > math.pi / 4
    assert np.all(prof[120:] == math.pi / 4)
    assert np.all(np.diff(prof[101:121]) < 0)


def test_heading_turn_takes_short_way():
    prof = seed_path._profile(np.array([10, 10]), np.array([3.0, -3.0]), np.array([0.5, 0]),
                              20, angular=True)
    assert np.all(np.abs(np.diff(prof)) < 0.2)  # 3 -> -3 rad via pi, not via 0


def test_filter_5s():
    np.testing.assert_allclose(filter_5s(np.arange(12.0)), [2.0, 7.0, 10.5])


def test_decode_shapes_and_dead_reckoning(layout):
    c = decode(layout.plan, layout)
    n = layout.n_steps
    assert c.heading_cmd_rad.shape == (n,)
    assert c.airspeed_cmd_fps.shape == c.alt_cmd_ft.shape == (math.ceil(n / 5),)
    v = np.repeat(c.airspeed_cmd_fps, 5)[:n]
    east = np.cumsum(v * np.sin(c.heading_cmd_rad))
    north = np.cumsum(v * np.cos(c.heading_cmd_rad))
    assert north.max() > 6500  # reaches the DR at (0, 7000)
    assert math.hypot(east[-1], north[-1]) < 500  # and comes back near the final point


def test_decode_clips_to_terrain(layout):
    terrain = SimpleNamespace(height_at=lambda e, n: np.full(np.shape(e), 2000.0))
    c = decode(layout.plan, layout, terrain=terrain)
    assert c.alt_cmd_ft.min() >= 2000 + 300


def test_mutation_ranges(layout):
    rng = np.random.default_rng(3)
    plan = layout.plan.astype(np.float64)
    s = layout.n_segments
    for _ in range(50):
        (child,) = seed_path.seed_mutation([ga.Parent(layout.plan)], layout, rng)
        d = child.astype(np.float64) - plan
        dh = np.abs(np.angle(np.exp(1j * d[s:2 * s])))
        assert np.all((dh < 1e-5) | ((dh >= math.pi / 10 - 1e-5) & (dh <= math.pi / 5 + 1e-5)))
        assert np.abs(d[4 * s:5 * s]).max() <= 20 + 1e-3
        assert np.all(np.abs(d[7 * s:8 * s]) <= 200 + 1e-3)
        assert np.all(np.abs(d[2 * s:3 * s]) <= 0.1 + 1e-6)


def test_mutation_rate(layout):
    rng = np.random.default_rng(4)
    changed = []
    for _ in range(200):
        (child,) = seed_path.seed_mutation([ga.Parent(layout.plan)], layout, rng)
        s = layout.n_segments
        changed.append(np.mean(child[s:2 * s] != layout.plan[s:2 * s]))
    assert 0.02 < np.mean(changed) < 0.09


def test_crossover_exchanges_blocks_or_parts(layout):
    rng = np.random.default_rng(5)
    pop = seed_path.initial_population(layout, 2, rng)
    a, b = pop[0], seed_path.initial_population(layout, 3, np.random.default_rng(9))[2]
    for _ in range(20):
        c1, c2 = seed_path.seed_crossover([ga.Parent(a), ga.Parent(b)], layout, rng)
        s = layout.n_segments
        for k in range(9):  # every part of each child comes whole from one parent
            sl = slice(k * s, (k + 1) * s)
            assert (np.array_equal(c1[sl], a[sl]) and np.array_equal(c2[sl], b[sl])) or (
                np.array_equal(c1[sl], b[sl]) and np.array_equal(c2[sl], a[sl]))
        assert not (np.array_equal(c1, a) and np.array_equal(c2, b))


def test_initial_population_deterministic(layout):
    p1 = seed_path.initial_population(layout, 10, np.random.default_rng(1))
    p2 = seed_path.initial_population(layout, 10, np.random.default_rng(1))
    np.testing.assert_array_equal(p1, p2)
    np.testing.assert_array_equal(p1[0], layout.plan)
    assert len({row.tobytes() for row in p1}) == 10
    for row in p1:
        np.testing.assert_array_equal(normalize(row, layout), row)


def test_layout_pickles(layout):
    back = pickle.loads(pickle.dumps(layout))
    np.testing.assert_array_equal(back.plan, layout.plan)
    c1, c2 = decode(layout.plan, layout), decode(back.plan, back)
    np.testing.assert_array_equal(c1.heading_cmd_rad, c2.heading_cmd_rad)


def test_seed_operations_registered():
    ops = seed_path.seed_operations()
    ga.GaParams(10, 3, 5, 5, ops)
    assert OPERATORS.get("seed_crossover").arity == 2


def test_loiter_fills_mission_time():
    lay = build_layout(make_uav(mission_time_s=400), AIRCRAFT, LEGS, dr_areas_ft2=[800.0 ** 2])
    assert lay.n_steps == 400
    assert lay.n_segments > 12 and lay.leg.max() > 1  # laps are legs of their own
    c = decode(lay.plan, lay)
    v = np.repeat(c.airspeed_cmd_fps, 5)[:lay.n_steps]
    east = np.cumsum(v * np.sin(c.heading_cmd_rad))
    north = np.cumsum(v * np.cos(c.heading_cmd_rad))
    assert math.hypot(east[-1], north[-1]) < 800
    near_dr = np.hypot(east, north - 7000) < 1200
    assert near_dr.sum() > 150  # most of the spare time is spent around the DR


def _kinematic_positions(layout, turn_rate=0.05):
    """Test-only flight: heading follows the command at a limited rate (cuts corners)."""

    def positions(genome, seconds):
        c = decode(genome, layout)
        v = np.repeat(c.airspeed_cmd_fps, 5)
        psi, e, n = layout.start_heading_rad, 0.0, 0.0
        out = [(e, n)]
        for t in range(seconds):
            err = math.remainder(c.heading_cmd_rad[t] - psi, 2 * math.pi)
            psi += max(-turn_rate, min(turn_rate, err))
            e += v[t] * math.sin(psi)
            n += v[t] * math.cos(psi)
            out.append((e, n))
        return np.array(out)

    return positions


def test_refine_plan_reaims_toward_targets():
    lay = build_layout(make_uav(mission_time_s=400), AIRCRAFT, LEGS, dr_areas_ft2=[800.0 ** 2])
    fly = _kinematic_positions(lay)
    refined = seed_path.refine_plan(lay, fly)
    n = lay.n_steps
    before = np.hypot(*fly(lay.plan, n)[-1])
    after = np.hypot(*fly(refined.plan, n)[-1])
    assert after < before
    # only headings change, and the result is a normalized genome
    s = lay.n_segments
    np.testing.assert_array_equal(refined.plan[:s], lay.plan[:s])
    np.testing.assert_array_equal(refined.plan[2 * s:], lay.plan[2 * s:])
    np.testing.assert_array_equal(normalize(refined.plan, lay), refined.plan)
    no_targets = dataclasses.replace(lay, targets=None)
    assert seed_path.refine_plan(no_targets, fly) is no_targets
