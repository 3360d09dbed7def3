"""Robustness figures (SPEC §13): FR clearance, a draw's row, the summary, the re-flight task."""

import math

import numpy as np
import pytest

from planning.assignment.distances import _boundary_distance
from planning.flight.wind import Wind
from planning.objective import Weights
from planning.objective.robustness import METRICS, fr_clearance_ft, summarize_draws
from planning.objective.task import Commands, UavTask
from planning.paths.tasks import RobustnessTask, build_resources
from planning.world.geometry import points_in_polygon

SQUARE = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 100.0], [0.0, 100.0]])


def test_fr_clearance_is_the_signed_distance_to_the_nearest_fr():
    assert fr_clearance_ft([150.0], [50.0], [SQUARE]) == pytest.approx(50.0)
    assert fr_clearance_ft([50.0], [40.0], [SQUARE]) == pytest.approx(-40.0)  # inside: depth
    assert fr_clearance_ft([110.0], [110.0], [SQUARE]) == pytest.approx(math.sqrt(200.0))
    assert fr_clearance_ft([150.0, 104.0], [50.0, 50.0], [SQUARE]) == pytest.approx(4.0)
    far = SQUARE + 1000.0
    assert fr_clearance_ft([150.0], [50.0], [far, SQUARE]) == pytest.approx(50.0)
    assert fr_clearance_ft([1.0], [2.0], []) == math.inf


def test_fr_clearance_matches_brute_force():
    rng = np.random.default_rng(3)
    polys = []
    for c in rng.uniform(1000, 9000, (6, 2)):
        k = int(rng.integers(5, 11))
        ang = (np.arange(k) + rng.uniform(0.1, 0.9, k)) * 2 * np.pi / k
        r = rng.uniform(300, 900, k)
        polys.append(np.column_stack([c[0] + r * np.sin(ang), c[1] + r * np.cos(ang)]))
    pts = rng.uniform(0, 10000, (4000, 2))
    best = np.inf
    for p in polys:
        d = _boundary_distance(pts, p, np.roll(p, -1, axis=0) - p)
        inside = points_in_polygon(pts[:, 0], pts[:, 1], p)
        best = min(best, float(np.min(np.where(inside, -d, d))))
    assert fr_clearance_ft(pts[:, 0], pts[:, 1], polys) == pytest.approx(best, abs=1e-9)
    for sub in (pts[:10], pts[2000:2100]):  # and on short tracks (other pruning paths)
        ref = min(float(np.min(np.where(points_in_polygon(sub[:, 0], sub[:, 1], p),
                                        -_boundary_distance(sub, p, np.roll(p, -1, 0) - p),
                                        _boundary_distance(sub, p, np.roll(p, -1, 0) - p))))
                  for p in polys)
        assert fr_clearance_ft(sub[:, 0], sub[:, 1], polys) == pytest.approx(ref, abs=1e-9)


def test_summarize_draws_shares_percentiles_and_worst():
    k = len(METRICS)
    rows = np.zeros((20, 3 * k))
    idx = {m: i for i, m in enumerate(METRICS)}
    for d in range(20):
        for j in range(3):
            rows[d, j * k + idx["ok"]] = float(d % (j + 2) != 0)
            rows[d, j * k + idx["info"]] = 100.0 * (j + 1) + d
            rows[d, j * k + idx["fr_clearance_ft"]] = 50.0 - d
    out = summarize_draws(rows, ["U1", "U2"])
    assert [r["uav_id"] for r in out] == ["U1", "U2", "team"]
    assert out[0]["share_ok"] == 0.5 and out[1]["share_ok"] == pytest.approx(13 / 20)
    assert out[0]["info_p05"] == pytest.approx(np.percentile(100.0 + np.arange(20), 5))
    assert out[1]["fr_clearance_min_ft"] == 50.0 - 19
    assert all(r["draws"] == 20 for r in out)
    with pytest.raises(ValueError, match="columns"):
        summarize_draws(rows[:, :-1], ["U1", "U2"])


@pytest.fixture(scope="module")
def world():
    from planning.warmup import _tiny_arrays

    arrays = _tiny_arrays()
    res = build_resources(arrays)
    n = 40
    task = UavTask(uav_id="U", start=(100.0, 100.0, 900.0), start_heading_rad=0.8,
                   start_airspeed_fps=60.0, final=(700.0, 700.0, 900.0), mission_time_s=n,
                   dr_order=(0,))
    cmd = Commands(np.full(n, 0.8), np.full(n // 5, 60.0), np.full(n // 5, 900.0))
    weights = Weights(final_point=arrays.mean_dr_area_ft2, final_unit=arrays.final_unit)
    fr = (np.array([[500.0, 500.0], [700.0, 500.0], [700.0, 700.0], [500.0, 700.0]]),)
    return arrays, res, task, cmd, weights, fr


def _task(world, wind, uavs=1):
    _arrays, _res, task, cmd, weights, fr = world
    entropy, key = 12345, (3, 0)
    return RobustnessTask((task,) * uavs, (cmd,) * uavs, wind, entropy, key, fr, weights)


def test_draws_are_reproducible_and_independent_of_chunking(world):
    res = world[1]
    t = _task(world, Wind(8.0, -3.0, "moderate"), uavs=2)
    all3 = t.evaluate(res, np.array([[0.0], [1.0], [2.0]])).components
    again = t.evaluate(res, np.array([[0.0], [1.0], [2.0]])).components
    np.testing.assert_array_equal(all3, again)
    np.testing.assert_array_equal(t.evaluate(res, np.array([[2.0]])).components[0], all3[2])
    assert not np.array_equal(all3[0], all3[1])  # another realisation
    k = len(METRICS)
    assert all3.shape == (3, 3 * k)
    # the two UAVs fly the same commands in different gusts
    assert all3[0, METRICS.index("info")] != all3[0, k + METRICS.index("info")]


def test_a_draw_without_gusts_is_the_plan_flown_in_the_mean_wind(world):
    from dataclasses import replace

    arrays, res, task, cmd, weights, fr = world
    wind = Wind(8.0, -3.0)
    row = _task(world, wind).evaluate(res, np.array([[0.0], [7.0]])).components
    np.testing.assert_array_equal(row[0], row[1])
    windy = build_resources(replace(arrays, wind_east_fps=8.0, wind_north_fps=-3.0))
    ev = windy.objective.evaluate(task, cmd, weights, keep_trajectory=True)
    assert row[0, METRICS.index("info")] == ev.components.info
    assert row[0, METRICS.index("final_error_ft")] == ev.final_horizontal_ft
    traj = ev.trajectory
    assert row[0, METRICS.index("fr_clearance_ft")] == fr_clearance_ft(
        traj["east_ft"], traj["north_ft"], fr)
