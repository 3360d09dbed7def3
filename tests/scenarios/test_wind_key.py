"""The scenario key ``wind`` (SPEC §13): defaults, validation, the wind-aware mission time."""

import math
import re

import pytest
import yaml

from planning.world.scenario import WindSpec
from scenarios import load_scenario, shipped
from scenarios.loader import ScenarioError, parse_scenario


def _tiny(**wind):
    data = yaml.safe_load(shipped("tiny").read_text())
    if wind:
        data["wind"] = wind
    return data


def _problems(data) -> list[str]:
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(yaml.safe_dump(data))
    return exc.value.problems


def test_default_is_still_air():
    s = load_scenario(shipped("tiny"))
    assert s.wind == WindSpec() and s.wind.speed_fps == 0.0 and s.wind.gusts == "none"
    assert s.to_dict()["wind"] == {"east_fps": 0.0, "north_fps": 0.0, "gusts": "none", "seed": 0}


def test_wind_is_read_and_round_trips():
    s = parse_scenario(yaml.safe_dump(_tiny(east_fps=20, north_fps=-5, gusts="moderate",
                                            seed=3)))
    assert (s.wind.east_fps, s.wind.north_fps, s.wind.gusts, s.wind.seed) == (20, -5,
                                                                             "moderate", 3)
    assert parse_scenario(yaml.safe_dump(s.to_dict())) == s


@pytest.mark.parametrize(("wind", "match"), [
    (dict(gusts="severe"), r"wind\.gusts: must be one of none, light, moderate, got 'severe'"),
    (dict(seed=-1), r"wind\.seed: must be in \[0, 2\*\*63\)"),
    (dict(east_fps=".nan"), r"wind\.east_fps: must be a finite number"),
    (dict(north_fps="fast"), r"wind\.north_fps: expected a number"),
    (dict(up_fps=3), r"wind\.up_fps: unknown key"),
    (dict(east_fps=40, north_fps=40), r"wind: mean wind 56\.57 ft/s must be slower than the "
                                      r"lowest commandable airspeed"),
])
def test_bad_wind_is_named(wind, match):
    data = _tiny(**wind)
    if wind.get("east_fps") == ".nan":
        data["wind"]["east_fps"] = math.nan
    problems = _problems(data)
    assert any(re.search(match, p) for p in problems), problems


def test_mission_time_counts_the_head_wind():
    data = _tiny()
    data["uavs"] = [{"id": "U", "start": [0, 0, 1200], "final": [5900, 0, 1200],
                     "mission_time_s": 66, "start_airspeed_fps": 70}]
    data["regions"]["desired"] = data["regions"]["desired"][:1]
    parse_scenario(yaml.safe_dump(data))  # 5900 ft at 95 ft/s: 62 s
    data["wind"] = {"east_fps": -20}  # a head wind: 75 ft/s over the ground, 79 s
    (problem,) = _problems(data)
    assert problem == ("uavs[0].mission_time_s: 66 s is too short to fly 5900 ft from start to "
                       "final at 75 ft/s over the ground (95 ft/s in the mean wind)")
    data["wind"] = {"east_fps": 20}  # a tail wind helps
    parse_scenario(yaml.safe_dump(data))


def test_ground_speed_is_the_wind_triangle():
    w = WindSpec(east_fps=20.0)
    assert w.ground_speed_fps(70.0, 1.0, 0.0) == pytest.approx(90.0)
    assert w.ground_speed_fps(70.0, -1.0, 0.0) == pytest.approx(50.0)
    assert w.ground_speed_fps(70.0, 0.0, 1.0) == pytest.approx(math.sqrt(70.0**2 - 20.0**2))
    assert WindSpec().ground_speed_fps(70.0, 3.0, 4.0) == 70.0
    assert WindSpec(east_fps=80.0).ground_speed_fps(70.0, 0.0, 1.0) == 0.0
