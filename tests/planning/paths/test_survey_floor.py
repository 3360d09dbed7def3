"""A faster survey floor (SPEC §15): entry corners for the whole route, lanes dropped by area
per second, the final climb over the last lanes, the survey's refinement of its best candidates."""

import itertools
import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from planning.flight.autopilot import closed_loop_model
from planning.objective import Tolerances, UavTask, Weights
from planning.objective.reference import feasible_rows
from planning.objective.rows import ROW
from planning.paths.entries import grid_pattern, grid_patterns, route_patterns
from planning.paths.final import FinalLayout
from planning.paths.final.kinematics import calibrate_turn_model
from planning.paths.lanes import Lane
from planning.paths.routes import RouteSpec, fit_grids
from planning.paths.survey import build_survey_area, plan_survey, survey_context
from planning.paths.tasks import FinalPathTask, build_resources
from planning.world.arrays import ScenarioArrays
from planning.world.scenario import SurveySettings

CELL = 20.0
SIDE = 10_000.0
# a right triangle: lanes along its hypotenuse, long beside it, short at the right angle
DR = np.array([[2000.0, 3000.0], [5000.0, 3000.0], [2000.0, 5200.0]])


def _kept_ft(grid):
    return sum(ln.length_ft for ln, k in zip(grid.lanes, grid.keep, strict=True) if k)


def _lanes(x0, x1, ys):
    return [Lane(float(y - ys[0]), np.array([[[x0, y], [x1, y]]], dtype=np.float64)) for y in ys]


def _cost(start, pats, final, radius):
    from planning.paths.entries import _leg_cost

    total, prev = 0.0, None
    pos = start
    for p in pats:
        total += _leg_cost(prev, pos, p[0], p[1], radius)
        prev, pos = p[-2], p[-1]
    return total + _leg_cost(prev, pos, final, None, radius)


def test_route_patterns_choose_every_grids_corner_for_the_shortest_route():
    a = grid_patterns(_lanes(1000.0, 3000.0, [1000.0, 1200.0, 1400.0]), 1)
    b = grid_patterns(_lanes(6000.0, 7000.0, [500.0, 700.0, 900.0, 1100.0]), 2)
    c = grid_patterns(_lanes(4000.0, 5000.0, [4000.0, 4200.0]), 1)
    assert len(a) == len(b) == len(c) == 4
    start, final, r = np.array([0.0, 0.0]), np.array([0.0, 5000.0]), 300.0
    picked = route_patterns(start, [a, b, c], final, r)
    best = min(_cost(start, combo, final, r) for combo in itertools.product(a, b, c))
    assert _cost(start, picked, final, r) == pytest.approx(best)
    # a grid without lanes is passed over
    picked = route_patterns(start, [a, [], c], final, r)
    assert len(picked[1]) == 0
    best = min(_cost(start, combo, final, r) for combo in itertools.product(a, c))
    assert _cost(start, [picked[0], picked[2]], final, r) == pytest.approx(best)
    # DR by DR (the engine's rule without RouteSpec.route_entries): the corner nearest the
    # way in and on to the next grid's centroid, not the route's best here
    local = grid_pattern(_lanes(1000.0, 3000.0, [1000.0, 1200.0, 1400.0]), 1, start,
                         np.array([6500.0, 800.0]))
    assert any(np.array_equal(local, p) for p in a)


@pytest.fixture(scope="module")
def world():
    n = int(SIDE / CELL)
    lab = np.full((n, n), -1, dtype=np.int32)
    yy, xx = np.mgrid[0:n, 0:n] * CELL + 0.5 * CELL
    lab[shapely.contains_xy(Polygon(DR), xx, yy)] = 0
    arrays = ScenarioArrays.from_grids(heights_ft=np.zeros((n, n)), cell_ft=CELL,
                                       dr_labels=lab, name="floor-world")
    resources = build_resources(arrays)
    turn = calibrate_turn_model(closed_loop_model("aerosonde"), (55.0, 75.0, 95.0))
    return arrays, resources, turn


def _task(world, mission_s, final_alt):
    arrays = world[0]
    final = (1000.0, 1500.0, final_alt)
    task = UavTask("U1", (1000.0, 1000.0, 1000.0), math.pi / 4, 75.0, final, mission_s, (0,),
                   min_agl_ft=300.0, tolerances=Tolerances())
    layout = FinalLayout(uav_id="U1", n_steps=task.n_heading_commands, start=task.start,
                         start_heading_rad=task.start_heading_rad, start_airspeed_fps=75.0,
                         final=final, airspeed_fps=(55.0, 95.0), min_alt_ft=300.0,
                         min_agl_ft=300.0, roi_ft=(SIDE, SIDE))
    weights = Weights(final_point=arrays.mean_dr_area_ft2, final_unit=arrays.final_unit)
    return FinalPathTask(layout, task, weights), build_survey_area([DR], [], (SIDE, SIDE),
                                                                   160.0, CELL)


def test_lanes_dropped_by_area_per_second_go_from_the_right_angle_first(world):
    _arrays, resources, turn = world
    final_task, area = _task(world, 480, 1100.0)
    ctx = survey_context(final_task, area, turn, resources, SurveySettings())
    fair, _ = fit_grids(ctx, (0,), RouteSpec(75.0, ctx.agl_min, 0.0, 95.0), densify=False)
    rate, _ = fit_grids(ctx, (0,), RouteSpec(75.0, ctx.agl_min, 0.0, 95.0, efficient_drop=True),
                        densify=False)
    (g_fair,), (g_rate,) = fair, rate
    assert len(g_rate.lanes) == 17 and sum(g_fair.keep) == 9 and sum(g_rate.keep) == 9
    lengths = np.array([ln.length_ft for ln in g_rate.lanes])
    # fairly: from both sides in turn, lanes longer than some it keeps (1,137 ft < 706 ft)
    kept = np.array(g_fair.keep)
    assert lengths[~kept].max() > lengths[kept].min() + 400.0
    # by area per second: every dropped lane shorter than every kept one (mostly its turn)
    kept = np.array(g_rate.keep)
    assert lengths[~kept].max() <= lengths[kept].min()
    assert _kept_ft(g_rate) == pytest.approx(11_811, abs=2)
    assert _kept_ft(g_fair) == pytest.approx(11_380, abs=2)


def test_the_survey_refines_its_best_candidates_with_the_climb_over_the_last_lanes(world):
    # a short mission ending 1,800 ft above the lanes: the final leg would circle to climb
    # (7 loops) and lanes are dropped; the refinement flies half the climb over the last lanes
    # and drops the lanes with the least area per second: 13 of 17 lanes instead of 8, 3 loops
    final_task, area = _task(world, 600, 2200.0)
    _arrays, resources, turn = world
    few = dict(speed_fractions=(1.0, 0.6, 0.3), spacing_factors=(1.0,))
    plan = plan_survey(final_task, area, turn, resources, SurveySettings(**few, refine=2))
    main = [c for c in plan.candidates if c["climb_share"] == 0.0 and not c["efficient_drop"]]
    refined = [c for c in plan.candidates if c not in main]
    assert len(main) == 6 and len(refined) == 10
    assert plan.spec.climb_share == 0.5 and plan.spec.efficient_drop
    assert plan.lanes_kept == (13,) and plan.loops == 3
    assert plan.row[ROW["info"]] == pytest.approx(4308, abs=1)
    assert feasible_rows(plan.row[None], final_task.uav_task.tolerances, 300.0)[0]
    none = plan_survey(final_task, area, turn, resources, SurveySettings(**few, refine=0))
    assert len(none.candidates) == 6
    assert none.lanes_kept == (8,) and none.loops == 7
    assert none.row[ROW["info"]] == pytest.approx(3564, abs=1)
    assert none.row[ROW["info"]] == pytest.approx(max(c["info"] for c in main if c["feasible"]))
