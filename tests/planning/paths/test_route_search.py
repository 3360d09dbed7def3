"""The route search (SPEC §15): per-DR lane settings, DR order and climb, flown and scored."""

import math

import numpy as np
import pytest

from planning.flight.autopilot import closed_loop_model
from planning.objective import Tolerances, UavTask, Weights
from planning.objective.reference import reference_scores
from planning.objective.rows import ROW
from planning.paths.final import FinalLayout
from planning.paths.final.kinematics import calibrate_turn_model
from planning.paths.route_search import (
    SPACING_MIN,
    RouteChoice,
    _extras,
    _moves,
    _Neighbourhood,
    search_route,
)
from planning.paths.routes import DrSpec, RouteSpec, _climb_from, fit_grids, plan_genome, route_of
from planning.paths.survey import build_survey_area, plan_survey, survey_context
from planning.paths.tasks import FinalPathTask, build_resources
from planning.world.arrays import ScenarioArrays
from planning.world.scenario import SurveySettings

CELL = 20.0
SIDE = 10_000.0
DRS = [np.array([[2000.0, 3000.0], [4400.0, 3000.0], [4400.0, 4200.0], [2000.0, 4200.0]]),
       np.array([[5600.0, 5800.0], [7400.0, 5800.0], [7400.0, 7600.0], [5600.0, 7600.0]])]


@pytest.fixture(scope="module")
def world():
    n = int(SIDE / CELL)
    lab = np.full((n, n), -1, dtype=np.int32)
    for k, sq in enumerate(DRS):
        (e0, n0), (e1, n1) = sq.min(axis=0), sq.max(axis=0)
        lab[int(n0 / CELL):int(n1 / CELL), int(e0 / CELL):int(e1 / CELL)] = k
    arrays = ScenarioArrays.from_grids(heights_ft=np.zeros((n, n)), cell_ft=CELL,
                                       dr_labels=lab, fr_labels=np.full((n, n), -1, np.int32),
                                       name="route-search-world")
    resources = build_resources(arrays)
    turn = calibrate_turn_model(closed_loop_model("aerosonde"), (55.0, 75.0, 95.0))
    start, final = (1000.0, 1000.0, 1000.0), (1000.0, 1600.0, 1100.0)
    task = UavTask("U1", start, math.pi / 4, 75.0, final, 700, (0, 1), min_agl_ft=300.0,
                   tolerances=Tolerances())
    layout = FinalLayout(uav_id="U1", n_steps=task.n_heading_commands, start=task.start,
                         start_heading_rad=task.start_heading_rad, start_airspeed_fps=75.0,
                         final=final, airspeed_fps=(55.0, 95.0), min_alt_ft=300.0,
                         min_agl_ft=300.0, roi_ft=(SIDE, SIDE))
    weights = Weights(final_point=arrays.mean_dr_area_ft2, final_unit=arrays.final_unit)
    area = build_survey_area(DRS, [], (SIDE, SIDE), 160.0, CELL)
    final_task = FinalPathTask(layout, task, weights)
    settings = SurveySettings(speed_fractions=(1.0, 0.6), spacing_factors=(1.0, 0.8))
    survey = plan_survey(final_task, area, turn, resources, settings)
    ctx = survey_context(final_task, area, turn, resources, settings)
    return ctx, final_task, resources, survey


def test_own_lane_settings_equal_to_the_routes_change_nothing(world):
    ctx, _final_task, _res, survey = world
    spec = survey.spec
    same = {k: DrSpec(spec.speed, spec.spacing_factor) for k in (0, 1)}
    genomes = []
    for per_dr in (None, same):
        grids, loops = fit_grids(ctx, (0, 1), spec, densify=survey.densify, per_dr=per_dr)
        genomes.append(plan_genome(ctx, route_of(ctx, grids, spec, loops)[0]))
    np.testing.assert_array_equal(genomes[0], genomes[1])
    np.testing.assert_array_equal(genomes[0], survey.genome)  # the survey's own plan


def test_a_drs_own_airspeed_is_flown_on_its_lanes_only(world):
    ctx, _final_task, _res, survey = world
    spec = RouteSpec(75.0, survey.spec.agl, transit_speed=95.0)
    grids, loops = fit_grids(ctx, (0, 1), spec, densify=False,
                             per_dr={1: DrSpec(60.0, 1.0, 0)})
    route, _pts = route_of(ctx, grids, spec, loops)
    lanes = np.unique(route.airspeed_fps[np.isfinite(route.airspeed_fps)])
    assert set(lanes.tolist()) == {60.0, 75.0, 95.0}  # DR1 lanes, DR0 lanes, transits


def test_neighbours_stay_in_range_and_keep_every_dr(world):
    ctx, _final_task, _res, survey = world
    start = RouteChoice.uniform(survey.spec, (0, 1), survey.densify)
    moves = _moves(start, _Neighbourhood(ctx.layout.airspeed_fps, True, frozenset({0, 1})))
    assert len(set(moves)) == len(moves) and start not in moves
    for m in moves:
        assert sorted(m.order) == [0, 1] and len(m.drs) == 2
        assert all(55.0 <= d.speed <= 95.0 for d in m.drs)
        assert all(SPACING_MIN - 1e-9 <= d.spacing_factor <= 1.0 for d in m.drs)
    assert any(m.order == (1, 0) for m in moves)
    assert any(m.trim for m in moves)
    assert {m.route.climb_share for m in moves} == {0.0, 0.5, 1.0}


def test_the_search_never_loses_information_or_reference_and_is_reproducible(world):
    ctx, final_task, res, survey = world
    start = RouteChoice.uniform(survey.spec, (0, 1), survey.densify)
    runs = [search_route(ctx, final_task, res, start, 14, np.random.default_rng(5))
            for _ in range(2)]
    r = runs[0]
    np.testing.assert_array_equal(r.genome, runs[1].genome)
    assert r.choice == runs[1].choice
    assert 1 <= r.evaluations <= 14
    np.testing.assert_array_equal(r.start_row, survey.row)  # the start is the survey plan
    task = final_task.uav_task
    ok, ref = reference_scores(np.stack([r.start_row, r.row]), final_task.weights,
                               task.tolerances, task.min_agl_ft)
    assert ok.all() and ref[1] >= ref[0]
    assert r.row[ROW["info"]] >= r.start_row[ROW["info"]]
    if r.accepted:
        assert r.row[ROW["info"]] > r.start_row[ROW["info"]]
    flown = final_task.fly(res, r.genome)
    assert flown.components.info == pytest.approx(r.row[ROW["info"]])


def test_climb_starts_that_far_back_along_the_route():
    pts = np.array([[0.0, 0.0], [1000.0, 0.0], [1000.0, 1000.0], [0.0, 1000.0], [0.0, 0.0]])
    assert _climb_from(pts, 3, 500.0) == 2  # within the last segment: from its start
    assert _climb_from(pts, 3, 1500.0) == 1
    assert _climb_from(pts, 3, 1e9) == 0  # longer than the route: from the start


def test_a_dr_a_team_mate_leaves_unimaged_is_a_candidate_and_taken_on_trimmed(world):
    ctx, _final_task, _res, survey = world
    team = np.zeros(ctx.arrays.dr_cell_counts.sum())  # nobody images anything
    assert _extras(ctx, team, (0,), survey.spec.agl) == (1,)
    imaged = team.copy()
    imaged[ctx.arrays.dr_cell_region == 1] = 1.0  # DR1 imaged at its best by a team-mate
    assert _extras(ctx, imaged, (0,), survey.spec.agl) == ()
    hood = _Neighbourhood(ctx.layout.airspeed_fps, True, frozenset({0}), (1,),
                          ctx.arrays.dr_centers, (np.array([1000.0, 1000.0]),
                                                  np.array([1000.0, 1600.0])))
    start = RouteChoice.uniform(survey.spec, (0,), survey.densify)
    taken = [m for m in _moves(start, hood) if 1 in m.order]
    assert len(taken) == 1 and taken[0].trim and sorted(taken[0].order) == [0, 1]
    back = [m for m in _moves(taken[0], hood) if m.order == (0,)]
    assert back  # dropped again; an assigned DR never is
    assert not any(0 not in m.order for m in _moves(taken[0], hood))
