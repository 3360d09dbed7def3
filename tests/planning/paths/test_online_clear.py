"""Re-planned routes keep a slack beyond the objective's margins (drawn events, SPEC §14).

On paper-s3 (drawn events seed 4) a re-planned lane's turn about beside FR3 swung 400 ft wide:
the route kept 314 ft from the FR, its flight in the mean wind went 110 ft inside it, and nothing
looked. :meth:`planning.objective.replan.FlyTask._clear_route` flies each route-engine route
and, where it keeps less than ``CLEAR_SLACK_FT`` beyond the margins, makes it again in a world
with a wider keep-out margin (:func:`planning.paths.online.wider`). Hand-made geometry.
"""

import math
from types import SimpleNamespace

import numpy as np
from shapely.geometry import Point

import planning.objective.replan as replan
from planning.paths.online import World, wider
from planning.paths.survey_area import build_survey_area

FR = np.array([[1000.0, 1000.0], [2000.0, 1000.0], [2000.0, 2000.0], [1000.0, 2000.0]])
ROI = (5000.0, 5000.0)


def _world(margin_ft: float = 200.0) -> World:
    region = SimpleNamespace(polygon=FR)
    scenario = SimpleNamespace(regions=SimpleNamespace(desired=(), forbidden=(region,)),
                               roi=SimpleNamespace(width_ft=ROI[0], height_ft=ROI[1]))
    arrays = SimpleNamespace(fr_margin_ft=100.0, edge_margin_ft=100.0, cell_ft=50.0)
    area = build_survey_area([], [FR], ROI, margin_ft, 50.0)
    return World(0.0, scenario, arrays, area, (), ("FR1",))


class _Track(dict):
    diverged = False


def _track(east, north) -> _Track:
    return _Track(east_ft=np.asarray(east, dtype=float), north_ft=np.asarray(north, dtype=float),
                  t_s=np.arange(len(east), dtype=float))


TASK = SimpleNamespace(start=(2500.0, 2500.0, 0.0), final=(2500.0, 2600.0, 0.0), uav_id="UAV1",
                       min_agl_ft=300.0)


def test_slack_is_the_least_clearance_beyond_the_fr_and_roi_edge_margins():
    world = _world()
    # 150 ft east of the FR: 50 ft beyond its 100 ft margin
    assert replan._slack(world, TASK, _track([2150.0, 2150.0], [1200.0, 1800.0])) == 50.0
    # 130 ft from the ROI's north edge, far from the FR: 30 ft beyond the edge margin
    assert replan._slack(world, TASK, _track([3500.0, 3600.0], [4870.0, 4870.0])) == 30.0
    # inside the FR by 100 ft: -200
    assert math.isclose(replan._slack(world, TASK, _track([1900.0, 1900.0], [1500.0, 1500.0])),
                        -200.0)
    # the final point's disc (three edge margins) is not the edge strip
    corner = SimpleNamespace(**{**vars(TASK), "final": (4950.0, 4950.0, 0.0)})
    assert replan._slack(world, corner, _track([4940.0, 2150.0], [4960.0, 1500.0])) == 50.0


def test_wider_grows_the_keep_out_and_the_detours_by_the_extra():
    world = _world(200.0)
    w = wider(world, 150.0)
    assert w.area.margin_ft == 350.0 and w.arrays is world.arrays and w.fr_ids == world.fr_ids
    p = Point(2300.0, 1500.0)  # 300 ft east of the FR
    assert world.area.free(p) and not w.area.free(p)
    # the detour graph keeps the wider margin too: a path around the FR stays 350 ft off
    path = w.area.detours.path(np.array([1500.0, 400.0]), np.array([1500.0, 2600.0]))
    from shapely.geometry import LineString, Polygon

    assert path is not None and LineString(path).distance(Polygon(FR)) >= 349.0


def test_a_route_flying_too_close_is_made_again_in_a_wider_world(monkeypatch):
    made = []

    def fake_replan_route(w, *args, **kw):
        # the route engine's route, flown, keeps its margin less 80 ft from the FR (the
        # follower's turns eat into it: on paper-s3, 314 ft planned, -110 ft flown)
        clear = w.area.margin_ft - 80.0
        made.append(w.area.margin_ft)
        return SimpleNamespace(clear=clear, floor_ft=kw["agl_floor_ft"]), False

    monkeypatch.setattr(replan, "replan_route", fake_replan_route)
    task = replan.FlyTask(SimpleNamespace(turn_model=None, agl_guard_ft=100.0), (_world(),), ())
    flown = {}

    def check(r):
        flown[id(r)] = (r, (0.0, 0.0, False), _track([2000.0 + r.clear] * 2, [1200.0, 1800.0]))
        return 0.0, False

    resources = SimpleNamespace(flight_model=None, terrain=None)
    fit = (TASK, None, np.array([3000.0, 3000.0]), 0.0)
    world = task.worlds[0]
    route, escaping = task._clear_route(world, resources, None, 100, TASK, fit, [], check,
                                        flown)
    # slack 20 at the scenario's margin, 170 at +150 (>= CLEAR_SLACK_FT, 100): taken
    assert replan.CLEAR_SLACK_FT == 100.0 and replan.WIDER_FT == (150.0, 300.0)
    assert made == [200.0, 350.0] and not escaping and route.clear == 270.0
    assert route.floor_ft == 400.0  # made with the autopilot's floor over the lowest AGL
    # where no width keeps the slack, the route keeping the most is taken
    made.clear()
    monkeypatch.setattr(replan, "CLEAR_SLACK_FT", 1000.0)
    route, _ = task._clear_route(world, resources, None, 100, TASK, fit, [], check, flown)
    assert made == [200.0, 350.0, 500.0] and route.clear == 420.0
    # a UAV inside the wider margin gets no wider world (it would be escaping)
    made.clear()
    near = (TASK, None, np.array([2300.0, 1500.0]), 0.0)
    route, _ = task._clear_route(world, resources, None, 100, TASK, near, [], check, flown)
    assert made == [200.0] and route.clear == 120.0

