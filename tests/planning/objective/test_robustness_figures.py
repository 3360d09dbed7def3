"""Robustness figures (SPEC §13): a draw's row, the summary, the re-flight task."""


import numpy as np
import pytest

from planning.flight.wind import Wind
from planning.objective import Weights
from planning.objective.clearance import fr_clearance_ft
from planning.objective.executed import RobustnessTask
from planning.objective.robustness import METRICS, summarize_draws
from planning.objective.task import Commands, UavTask
from planning.paths.tasks import build_resources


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
