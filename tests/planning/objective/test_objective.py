"""The objective (§3, SPEC §5): components with hand-computable answers, team, pickling."""

import math
import pickle
from pathlib import Path

import numpy as np
import pytest

from planning.objective import (
    COMPONENT_NAMES,
    REPEL_RANGE,
    VISIT_S,
    Commands,
    Components,
    Evaluation,
    Evaluator,
    Tolerances,
    UavTask,
    combine_team,
    evaluate,
    evaluate_team,
    fitness_of,
    objective_from_trajectory,
    task_from_scenario,
)
from planning.objective.information import footprint_samples, reference_coverage
from planning.objective.weights import Weights
from planning.world.arrays import G_FPS2, ScenarioArrays

CELL = 20.0
ROWS = COLS = 200  # 4000 ft square
SCENARIOS = Path(__file__).resolve().parents[3] / "scenarios"


def make_arrays(drs=((50, 100, 50, 150),), frs=(), heights=None, **kw) -> ScenarioArrays:
    """Rectangular DRs / FRs as (row0, row1, col0, col1) on flat (or given) terrain."""
    dr = np.full((ROWS, COLS), -1, dtype=np.int32)
    fr = np.full((ROWS, COLS), -1, dtype=np.int32)
    for k, (r0, r1, c0, c1) in enumerate(drs):
        dr[r0:r1, c0:c1] = k
    for k, (r0, r1, c0, c1) in enumerate(frs):
        fr[r0:r1, c0:c1] = k
    h = np.zeros((ROWS, COLS)) if heights is None else heights
    return ScenarioArrays.from_grids(heights_ft=h, cell_ft=CELL, dr_labels=dr, fr_labels=fr, **kw)


def task(order=(0,), final=(0.0, 0.0, 1000.0), mission=60.0, **kw):
    return UavTask("U1", (0.0, 0.0, 1000.0), 0.0, 75.0, final, mission, order, **kw)


def weights(arrays, **kw):
    base = dict(final_point=arrays.mean_dr_area_ft2, final_unit=arrays.final_unit)
    base.update(kw)
    return Weights(**base)


def traj(t, e, n, alt, heading=None, airspeed=None, energy=None):
    t = np.asarray(t, dtype=float)
    full = lambda x: np.broadcast_to(np.asarray(x, dtype=float), t.shape).copy()  # noqa: E731
    out = {"t_s": t, "east_ft": full(e), "north_ft": full(n), "alt_ft": full(alt),
           "heading_rad": full(0.0 if heading is None else heading)}
    if energy is not None:
        out["energy_ft_lbf"] = full(energy)
    else:
        out["airspeed_fps"] = full(75.0 if airspeed is None else airspeed)
    return out


def hover(e, n, alt, duration=10.0, dt=0.1):
    return traj(np.arange(0.0, duration + 1e-9, dt), e, n, alt)


def line(north, alt, heading=math.pi / 2, speed=75.0, e0=0.0, duration=4000.0 / 75.0, dt=0.1):
    t = np.arange(0.0, duration + 1e-9, dt)
    return traj(t, e0 + speed * t * math.sin(heading), north + speed * t * math.cos(heading),
                alt, heading=heading)


def run(arrays, tr, tk=None, w=None, **kw) -> Evaluation:
    tk = task() if tk is None else tk
    return objective_from_trajectory(arrays, tk, weights(arrays) if w is None else w, tr, **kw)


# ----------------------------------------------------------------------------- information


def test_pass_over_dr_collects_the_cell_rule_swath_and_visits_it():
    arrays = make_arrays()
    ev = run(arrays, line(1500.0, 1000.0))
    th, w = arrays.tan_half, arrays.ring_weights
    expected = 0.0
    for i in range(50, 100):
        off = abs((i + 0.5) * CELL - 1500.0)
        k = next((k for k in range(3) if off <= 1000.0 * th[k]), None)
        expected += 0.0 if k is None else w[k] / 1000.0
    expected *= 100 * CELL * CELL
    assert ev.components.info == pytest.approx(expected, rel=1e-12)
    assert ev.dr_visited.tolist() == [True]
    assert ev.dr_info.sum() == pytest.approx(ev.components.info)
    continuous = 2000.0 * 2 * float(np.sum(w * np.diff(np.concatenate(([0.0], th)))))
    assert abs(ev.components.info - continuous) <= 2 * 2000.0 * CELL * w[0] / 1000.0


def test_path_that_never_touches_a_dr_collects_zero():
    arrays = make_arrays()
    ev = run(arrays, line(2400.0, 1000.0))
    assert ev.components.info == 0.0
    assert not ev.dr_visited.any() and not ev.dr_collected_ft2.any()


@pytest.mark.parametrize("seed", range(4))
def test_objective_information_agrees_with_pure_python_reference(seed):
    rng = np.random.default_rng(seed)
    heights = rng.uniform(0, 300, (ROWS, COLS))
    arrays = make_arrays(((10, 80, 10, 70), (90, 190, 60, 120), (30, 60, 150, 199)),
                         heights=heights)
    n_s = 2400
    t = np.arange(n_s) * 0.1
    turn = np.repeat(rng.uniform(-0.1, 0.1, 13), 200)[:n_s]
    heading = np.mod(rng.uniform(0, 6.3) + np.cumsum(turn) * 0.1, 2 * math.pi)
    e = 2000 + np.cumsum(70 * np.sin(heading)) * 0.1
    n = 2000 + np.cumsum(70 * np.cos(heading)) * 0.1
    alt = 1200 + 300 * np.sin(t / 30)
    ev = run(arrays, traj(t, e, n, alt, heading=heading), keep_coverage=True)
    from planning.world.terrain import Terrain

    agl = alt - Terrain(heights, CELL).height_at(e, n)
    idx = footprint_samples(arrays, t, e, n, agl)
    ref = reference_coverage(arrays, e[idx], n[idx], agl[idx], heading[idx])
    assert ref.max() > 0
    np.testing.assert_array_equal(ev.coverage, ref)
    assert ev.n_footprints == len(idx)


# ----------------------------------------------------------------------------- FR penalty


def test_fr_penalty_zero_outside_larger_at_centre_and_lower():
    arrays = make_arrays(drs=((0, 5, 0, 5),), frs=((100, 141, 100, 141),))  # 41 x 41 cells
    centre = (120.5 * CELL, 120.5 * CELL)  # depth 21
    border = (100.5 * CELL, 120.5 * CELL)  # depth 1
    outside = (90.5 * CELL, 120.5 * CELL)
    assert arrays.fr_penalty_base[120, 120] == 21 and arrays.fr_penalty_base[120, 100] == 1
    ev_out = run(arrays, hover(*outside, 1000.0))
    ev_border = run(arrays, hover(*border, 1000.0))
    ev_centre = run(arrays, hover(*centre, 1000.0))
    ev_low = run(arrays, hover(*centre, 500.0))
    assert ev_out.components.forbidden == 0.0 and ev_out.forbidden_s == 0.0
    assert 0 < ev_border.components.forbidden < ev_centre.components.forbidden
    assert ev_low.components.forbidden > ev_centre.components.forbidden
    # Exactly: depth * cell * (1 + min_agl / agl) per second, for 10 s.
    assert ev_centre.components.forbidden == pytest.approx(21 * CELL * (1 + 300 / 1000) * 10)
    assert ev_low.components.forbidden == pytest.approx(21 * CELL * (1 + 300 / 500) * 10)
    assert ev_centre.forbidden_s == pytest.approx(10.0)


def test_fr_penalty_does_not_depend_on_the_sampling_rate():
    arrays = make_arrays(drs=((0, 5, 0, 5),), frs=((50, 150, 80, 120),))
    coarse = run(arrays, line(2000.0, 800.0, dt=0.1)).components.forbidden
    fine = run(arrays, line(2000.0, 800.0, dt=0.05)).components.forbidden
    assert coarse > 0
    assert fine == pytest.approx(coarse, rel=0.01)


# ----------------------------------------------------------------------------- forces


def test_attraction_toward_next_dr_grows_as_the_uav_gets_closer():
    arrays = make_arrays(drs=((150, 190, 150, 190),))  # centre (3400, 3400)
    a = arrays.dr_areas_ft2[0]
    near = run(arrays, hover(2400.0, 2400.0, 400.0))
    far = run(arrays, hover(400.0, 400.0, 400.0))
    assert near.components.forces > far.components.forces > 0
    d = math.hypot(1000.0, 1000.0)
    assert near.components.forces == pytest.approx(arrays.force_scale * a / d * 10.0)


def test_attraction_shrinks_as_the_dr_is_collected_and_moves_on_after_a_visit():
    arrays = make_arrays(drs=((100, 140, 20, 60), (100, 140, 150, 190)))
    c0 = arrays.dr_centers[0]
    # Hovering 400 ft west of DR1's west edge: at 300 ft AGL the footprint misses it, at
    # 2500 ft it images part of it, so less area is left to attract.
    e0 = 20 * CELL - 100.0
    low = run(arrays, hover(e0, c0[1], 300.0), tk=task(order=(0, 1)))
    high = run(arrays, hover(e0, c0[1], 2500.0), tk=task(order=(0, 1)))
    assert low.dr_collected_ft2[0] == 0 and high.dr_collected_ft2[0] > 0
    assert 0 < high.components.forces < low.components.forces
    # After entering DR1 the pull is toward DR2 (order (0, 1)), never back to DR1.
    t = np.arange(0.0, 20.0 + 1e-9, 0.1)
    e = np.where(t < 10.0, c0[0], 2000.0)
    n = np.full_like(t, c0[1])
    ev = run(arrays, traj(t, e, n, 300.0), tk=task(order=(0, 1)))
    d2 = math.hypot(2000.0 - arrays.dr_centers[1][0], c0[1] - arrays.dr_centers[1][1])
    assert ev.dr_visited.tolist() == [True, False]
    assert ev.components.forces == pytest.approx(
        arrays.force_scale * arrays.dr_areas_ft2[1] / d2 * 10.0, rel=0.02)


def test_no_forces_inside_regions_and_fr_repulsion_is_negative_and_local():
    arrays = make_arrays(drs=((0, 5, 0, 5),), frs=((90, 110, 90, 110),))
    inside_dr = run(arrays, hover(2.5 * CELL, 2.5 * CELL, 500.0), tk=task(order=()))
    assert inside_dr.components.forces == 0.0
    rho = arrays.fr_radius_ft[0]
    near = run(arrays, hover(2000.0, 2000.0 + 1.5 * rho, 500.0), tk=task(order=()))
    far = run(arrays, hover(2000.0, 2000.0 + REPEL_RANGE * rho + 50.0, 500.0), tk=task(order=()))
    assert near.components.forces < 0.0
    assert far.components.forces == 0.0


def _clip_then_stay(arrays, clip_s):
    """A UAV that clips DR1's corner for ``clip_s`` seconds, then hovers west of it."""
    c = arrays.dr_centers[0]
    t = np.arange(0.0, 30.0 + 1e-9, 0.1)
    inside = (t >= 5.0) & (t < 5.0 + clip_s)
    e = np.where(inside, 50 * CELL + 5.0, 50 * CELL - 400.0)
    n = np.full_like(t, c[1])
    return traj(t, e, n, 300.0)


def test_a_corner_clip_is_not_a_visit_and_the_dr_keeps_pulling():
    arrays = make_arrays()
    clip = run(arrays, _clip_then_stay(arrays, 1.0))
    stay = run(arrays, _clip_then_stay(arrays, VISIT_S))
    assert VISIT_S == 2.0
    assert not clip.dr_visited[0] and clip.dr_inside_s[0] == pytest.approx(1.0)
    assert stay.dr_visited[0] and stay.dr_inside_s[0] == pytest.approx(2.0)
    # After a visit the assigned order is done: no attraction; a clip keeps the pull.
    assert clip.components.forces > 0.0 and stay.components.forces < clip.components.forces
    # Two separate 1.5 s clips are two corner clips, not a visit.
    t = np.arange(0.0, 20.0 + 1e-9, 0.1)
    inside = ((t >= 2.0) & (t < 3.5)) | ((t >= 8.0) & (t < 9.5))
    e = np.where(inside, 50 * CELL + 5.0, 50 * CELL - 400.0)
    twice = run(arrays, traj(t, e, np.full_like(t, 1500.0), 300.0))
    assert twice.dr_inside_s[0] == pytest.approx(3.0) and not twice.dr_visited[0]


def test_flight_outside_the_roi_is_penalised_like_an_fr():
    arrays = make_arrays(drs=(), frs=((100, 110, 100, 110),))
    edge = 20 * CELL + 0.0
    inside = run(arrays, hover(edge, 1000.0, 600.0), tk=task(order=()))
    assert inside.outside_roi_s == 0.0 and inside.components.forbidden == 0.0
    # 10 ft west of the ROI: in the first cell beyond the edge, depth 1, like an FR's border.
    west = run(arrays, hover(-10.0, 1000.0, 600.0), tk=task(order=()))
    factor = 1.0 + arrays.min_agl_ft / 600.0
    assert west.outside_roi_s == pytest.approx(10.0) and west.forbidden_s == 0.0
    assert west.components.forbidden == pytest.approx(1 * CELL * factor * 10.0)
    # 30 ft west and 50 ft south of the corner: 2 + 3 cells beyond (taxicab).
    corner = run(arrays, hover(-30.0, -50.0, 600.0), tk=task(order=()))
    assert corner.components.forbidden == pytest.approx(5 * CELL * factor * 10.0)
    north = run(arrays, hover(1000.0, ROWS * CELL + 10.0, 600.0), tk=task(order=()))
    assert north.components.forbidden == pytest.approx(1 * CELL * factor * 10.0)
    w = weights(arrays)
    settings_like = type("S", (), {"adapt_factor": 2.0})()
    from planning.objective import adapt_weights

    assert adapt_weights(w, west, settings_like, task(order=())).forbidden == 2 * w.forbidden


def test_final_error_is_split_into_horizontal_and_altitude():
    arrays = make_arrays()
    tr = line(1500.0, 1000.0, duration=20.0)
    end = (tr["east_ft"][-1], tr["north_ft"][-1])
    ev = run(arrays, tr, tk=task(final=(end[0] - 30.0, end[1] + 40.0, 1120.0)))
    assert ev.final_horizontal_ft == pytest.approx(50.0)
    assert ev.final_alt_error_ft == pytest.approx(120.0)
    assert ev.components.final_dist_ft == pytest.approx(130.0)
    assert not Tolerances().final_ok(ev.final_horizontal_ft, ev.final_alt_error_ft)
    assert Tolerances().final_ok(50.0, 99.0)


# ----------------------------------------------------------------------------- final, energy


def test_final_penalty_zero_when_path_ends_on_final_point():
    arrays = make_arrays()
    tr = line(1500.0, 1000.0, duration=20.0)
    end = (tr["east_ft"][-1], tr["north_ft"][-1], 1000.0)
    ev = run(arrays, tr, tk=task(final=end))
    assert ev.components.final_dist_ft == 0.0
    off = run(arrays, tr, tk=task(final=(end[0] - 30.0, end[1] + 40.0, 1120.0)))
    assert off.components.final_dist_ft == pytest.approx(130.0)
    w = weights(arrays)
    assert ev.fitness - off.fitness == pytest.approx(w.final_point * w.final_unit * 130.0)


def test_climbing_costs_energy_and_descending_costs_none():
    arrays = make_arrays()
    t = np.arange(0.0, 20.0 + 1e-9, 0.1)
    climb = run(arrays, traj(t, 0.0, 0.0, 1000.0 + 5.0 * t))
    descend = run(arrays, traj(t, 0.0, 0.0, 1100.0 - 5.0 * t))
    level = run(arrays, traj(t, 0.0, 0.0, 1000.0))
    per_ft = arrays.weight_lbf / arrays.propulsive_efficiency
    assert climb.components.energy_ft_lbf == pytest.approx(100.0 * per_ft)
    assert descend.components.energy_ft_lbf == 0.0 and level.components.energy_ft_lbf == 0.0
    faster = run(arrays, traj(t, 0.0, 0.0, 1000.0, airspeed=60.0 + t))
    ke = 0.5 * arrays.weight_lbf / G_FPS2 * (80.0**2 - 60.0**2) / arrays.propulsive_efficiency
    assert faster.components.energy_ft_lbf == pytest.approx(ke)
    # A cumulative energy column (the simulator's) is used as is.
    col = run(arrays, traj(t, 0.0, 0.0, 1000.0, energy=3.0 * t))
    assert col.components.energy_ft_lbf == pytest.approx(60.0)


# ----------------------------------------------------------------------------- clearance


def test_clearance_penalty_below_min_agl_and_crash():
    heights = np.zeros((ROWS, COLS))
    heights[:, 120:] = 900.0  # a cliff at east = 2400 ft
    arrays = make_arrays(heights=heights)
    ok = run(arrays, hover(1000.0, 1000.0, 400.0))
    low = run(arrays, hover(1000.0, 1000.0, 200.0))
    assert ok.components.clearance == 0.0
    assert low.components.clearance == pytest.approx(arrays.clearance_rate * 100.0 * 10.0)
    assert not low.crashed
    tr = line(1500.0, 800.0, duration=50.0)  # flies into the cliff
    crash = run(arrays, tr, tk=task(mission=50.0))
    assert crash.crashed and crash.min_agl_ft < 0
    assert 2300.0 / 75.0 < crash.crash_t_s < 2450.0 / 75.0
    assert crash.components.clearance >= arrays.crash_penalty
    left = 50.0 - crash.crash_t_s
    crash_part = arrays.crash_penalty + arrays.crash_rate * left
    # plus the few samples on the 20 ft bilinear ramp up the cliff below min AGL
    ramp = arrays.clearance_rate * 300 * 0.2
    assert crash_part <= crash.components.clearance <= crash_part + ramp
    # Accumulation stops at the crash: the end point is the crash point.
    assert crash.components.final_dist_ft == pytest.approx(
        math.hypot(75.0 * crash.crash_t_s, 1500.0, 800.0 - 1000.0), rel=1e-9)
    assert crash.fitness < ok.fitness - arrays.crash_penalty / 2


# ----------------------------------------------------------------------------- fitness, team


def test_fitness_is_the_weighted_sum_of_components():
    arrays = make_arrays(frs=((120, 160, 60, 100),))
    ev = run(arrays, line(1500.0, 1000.0))
    w = weights(arrays, info=2.0, force=0.3, forbidden=4.0, energy=0.5)
    c = ev.components
    expected = (2.0 * c.info + 0.3 * c.forces - 4.0 * c.forbidden
                - w.final_point * w.final_unit * c.final_dist_ft - 0.5 * c.energy_ft_lbf
                - c.clearance)
    assert fitness_of(c, w) == pytest.approx(expected)
    assert ev.reweighted(w).fitness == pytest.approx(expected)
    assert set(c.as_dict()) == set(COMPONENT_NAMES)


def test_two_uav_team_over_the_same_line_equals_the_single_better_pass():
    arrays = make_arrays()
    w = weights(arrays)
    one = run(arrays, line(1500.0, 1000.0), keep_coverage=True)
    twin = run(arrays, line(1500.0, 1000.0), keep_coverage=True)
    team = combine_team(arrays, [one, twin], w)
    assert team.info == pytest.approx(one.components.info, rel=1e-12)
    assert team.info_share.tolist() == pytest.approx([one.components.info, 0.0])
    assert team.fitness == pytest.approx(one.fitness + twin.fitness - w.info * twin.components.info)
    # A lower second pass: the team map is the cell-wise best, i.e. both passes by one UAV.
    low = run(arrays, line(1500.0, 500.0), keep_coverage=True)
    team2 = combine_team(arrays, [one, low], w)
    both = line(1500.0, 1000.0)
    back = line(1500.0, 500.0)
    seq = {k: np.concatenate([both[k], back[k] + (both[k][-1] + 0.1 if k == "t_s" else 0)])
           for k in both}
    seq["east_ft"] = np.concatenate([both["east_ft"], back["east_ft"]])
    single = run(arrays, seq)
    assert team2.info == pytest.approx(single.components.info, rel=1e-12)
    assert team2.info > max(one.components.info, low.components.info)
    assert team2.info == pytest.approx(team2.info_share.sum())
    assert team2.dr_visited.tolist() == [True]
    with pytest.raises(ValueError):
        combine_team(arrays, [one.lean()], w)


def test_pickle_round_trips():
    arrays = make_arrays()
    ev = run(arrays, line(1500.0, 1000.0), keep_trajectory=True, keep_coverage=True)
    back = pickle.loads(pickle.dumps(ev))
    assert back.fitness == ev.fitness and back.components == ev.components
    np.testing.assert_array_equal(back.coverage, ev.coverage)
    np.testing.assert_array_equal(back.sample_dr, ev.sample_dr)
    lean = pickle.loads(pickle.dumps(ev.lean()))
    assert lean.trajectory is None and lean.coverage is None and lean.fitness == ev.fitness
    tk = task(order=(0, 2, 1))
    assert pickle.loads(pickle.dumps(tk)) == tk
    w = weights(arrays)
    assert pickle.loads(pickle.dumps(w)) == w
    team = combine_team(arrays, [ev, ev], w)
    assert pickle.loads(pickle.dumps(team)).info == team.info
    cmd = Commands(np.zeros(10), np.full(2, 70.0), np.full(2, 1000.0))
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(cmd)).alt_cmd_ft, cmd.alt_cmd_ft)
    ev_ = Evaluator(arrays)
    assert pickle.loads(pickle.dumps(ev_)).arrays.n_dr == 1


def test_sample_regions_and_validation():
    arrays = make_arrays(frs=((150, 160, 150, 160),))
    ev = run(arrays, line(1500.0, 1000.0), keep_trajectory=True)
    inside = ev.sample_dr == 0
    assert inside.any() and (ev.sample_fr == -1).all()
    assert ev.sample_dr.shape == ev.trajectory["t_s"].shape
    with pytest.raises(ValueError):
        run(arrays, {"t_s": np.zeros(3)})
    with pytest.raises(ValueError):
        run(arrays, line(1500.0, 1000.0), info_dt_s=2.0)
    with pytest.raises(ValueError):
        run(arrays, traj(np.zeros(0), 0.0, 0.0, 1000.0))
    with pytest.raises(ValueError, match="one sample per second"):
        run(arrays, traj([0.0, 1.0, 3.0], 0.0, 0.0, 1000.0))
    one = run(arrays, traj([0.0], 2000.0, 1500.0, 1000.0))  # a single sample still counts
    assert one.components.info > 0 and one.n_footprints == 1
    with pytest.raises(ValueError):
        UavTask("U", (0, 0, 0), 0.0, 70.0, (0, 0, 0), 10.0, (1, 1))
    with pytest.raises(ValueError):
        Commands(np.zeros(10), np.zeros(3), np.zeros(3))


# ----------------------------------------------------------------------------- with the simulator


@pytest.fixture(scope="module")
def tiny():
    from planning.world.arrays import build_scenario_arrays
    from scenarios.loader import load_scenario

    scenario = load_scenario(SCENARIOS / "tiny.yaml")
    return scenario, build_scenario_arrays(scenario)


def test_task_from_scenario(tiny):
    scenario, arrays = tiny
    tk = task_from_scenario(scenario, 1, ["DR3", "DR1"], arrays=arrays)
    assert tk.uav_id == "UAV2" and tk.dr_order == (2, 0)
    assert tk.start_heading_rad == pytest.approx(math.radians(70))
    assert tk.n_heading_commands == 300 and tk.n_block_commands == 60
    assert tk.min_agl_ft == 300.0 and tk.tolerances == Tolerances(200.0, 100.0)
    assert math.isfinite(tk.energy_budget_ft_lbf) and tk.energy_budget_ft_lbf > 0
    assert task_from_scenario(scenario, 1, [2, 0]).energy_budget_ft_lbf == pytest.approx(
        tk.energy_budget_ft_lbf, rel=0.05)
    with pytest.raises(ValueError):
        task_from_scenario(scenario, 0, ["DR9"])


def test_evaluate_flies_the_simulator(tiny):
    scenario, arrays = tiny
    tk = task_from_scenario(scenario, 0, [0], arrays=arrays)
    w = Weights.from_settings(scenario.planner.weights, arrays)
    c = arrays.dr_centers[0]
    head = math.atan2(c[0], c[1])  # straight at DR1, then on
    cmds = Commands(np.full(300, head), np.full(60, 75.0), np.full(60, 1200.0))
    ev = evaluate(arrays, tk, cmds, w, keep_trajectory=True)
    assert ev.dr_visited[0] and ev.components.info > 0 and not ev.crashed
    assert ev.components.energy_ft_lbf >= 0
    assert len(ev.trajectory) == 3001
    fast = Evaluator(arrays).evaluate(tk, cmds, w)
    assert fast.components == ev.components and fast.trajectory is None
    too_fast = Commands(np.full(300, head), np.full(60, 500.0), np.full(60, 1200.0))
    with pytest.raises(ValueError):
        evaluate(arrays, tk, too_fast, w)
    with pytest.raises(ValueError):
        Evaluator(arrays).evaluate(tk, too_fast, w)
    team = evaluate_team(arrays, [tk, tk], [cmds, cmds], w)
    assert team.info == pytest.approx(ev.components.info)


def test_components_dataclass_is_frozen():
    c = Components(1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    with pytest.raises(AttributeError):
        c.info = 0.0


def test_a_diverged_simulation_is_an_infeasible_crash_with_its_reason(tiny):
    import dataclasses

    from planning.flight.autopilot import S_KLAT, S_KLON, closed_loop_model
    from planning.objective.reference import reference_scores
    from planning.objective.rows import CRASH_DIVERGED, ROW, crash_counts, evaluation_row

    scenario, arrays = tiny
    tk = task_from_scenario(scenario, 0, [0], arrays=arrays)
    w = Weights.from_settings(scenario.planner.weights, arrays)
    cmds = Commands(np.full(300, 1.0), np.full(60, 80.0), np.full(60, 1200.0))
    good = closed_loop_model(arrays.aircraft_model)
    sched = good.schedule.copy()  # gains of the wrong sign: the closed loop blows up
    sched[:, S_KLON:S_KLON + 14] *= -3.0
    sched[:, S_KLAT:S_KLAT + 12] *= -3.0
    ev = Evaluator(arrays, dataclasses.replace(good, schedule=sched)).evaluate(tk, cmds, w)
    assert ev.crashed and ev.diverged and 0 < ev.crash_t_s < 300.0
    assert ev.components.clearance >= arrays.crash_penalty
    ok = Evaluator(arrays, good).evaluate(tk, cmds, w)
    rows = np.stack([evaluation_row(ev, tk.dr_order), evaluation_row(ok, tk.dr_order)])
    assert rows[0, ROW["crashed"]] == CRASH_DIVERGED and rows[1, ROW["crashed"]] == 0.0
    assert crash_counts(rows) == {"crashed_terrain": 0, "diverged": 1}
    feasible, _ = reference_scores(rows, w, tk.tolerances, tk.min_agl_ft)
    assert not feasible[0]


# --------------------------------------------------------------------------- team-aware

def _strip(alt, north=1500.0):
    """A straight pass east over the DR (rows 50-100 = north 1000-2000 ft) at one altitude."""
    t = np.arange(0.0, 41.0)
    return traj(t, 500.0 + 75.0 * t, np.full_like(t, north), alt, heading=math.pi / 2,
                airspeed=75.0)


def test_team_aware_info_gives_zero_for_cells_another_uav_imaged_better():
    arrays = make_arrays()
    w = weights(arrays)
    t = task(mission=40.0)
    area = arrays.cell_area_ft2
    first = objective_from_trajectory(arrays, t, w, _strip(400.0), keep_coverage=True)
    # the same strip at the same height again: every cell imaged as well already, worth 0
    again = objective_from_trajectory(arrays, t, w, _strip(400.0), base_coverage=first.coverage)
    assert again.components.info == pytest.approx(0.0, abs=1e-9)
    assert again.dr_visited[0]  # visits are the UAV's own
    assert again.over_new_dr_s == 0.0  # no second over cells it could still improve
    # higher: a wider swath at a worse value; only the cells the first did not image better
    high = objective_from_trajectory(arrays, t, w, _strip(800.0), keep_coverage=True)
    aware = objective_from_trajectory(arrays, t, w, _strip(800.0), base_coverage=first.coverage)
    better_first = first.coverage >= high.coverage
    assert better_first.sum() > 0
    want = np.maximum(high.coverage - first.coverage, 0.0).sum() * area
    assert aware.components.info == pytest.approx(want, rel=1e-9)
    assert np.maximum(high.coverage - first.coverage, 0.0)[better_first].sum() == 0.0
    assert 0 < aware.components.info < high.components.info
    # lower: the same strip is worth the improvement, cell by cell
    low = objective_from_trajectory(arrays, t, w, _strip(300.0), keep_coverage=True)
    gain = objective_from_trajectory(arrays, t, w, _strip(300.0), base_coverage=first.coverage)
    want = (np.maximum(first.coverage, low.coverage) - first.coverage).sum() * area
    assert gain.components.info == pytest.approx(want, rel=1e-9)
    assert 0 < gain.components.info < low.components.info
