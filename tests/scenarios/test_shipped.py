import math

import pytest

from scenarios import load_scenario, shipped, shipped_names

PAPER_COUNTS = {  # §6: (UAVs, DRs, FRs, min DRs per UAV)
    "paper-s1": (3, 14, 13, 3),
    "paper-s2": (2, 11, 10, 3),
    "paper-s3": (4, 24, 4, 5),
}


def test_shipped_names():
    assert set(shipped_names()) >= {"paper-s1", "paper-s2", "paper-s3", "tiny", "paper-s1-wind"}


@pytest.mark.parametrize("name", ["paper-s1", "paper-s2", "paper-s3", "tiny", "paper-s1-wind"])
def test_shipped_scenario_validates(name):
    scenario = load_scenario(shipped(name))
    assert scenario.name == name
    assert scenario.sha256 is not None and len(scenario.sha256) == 64


@pytest.mark.parametrize(("name", "counts"), PAPER_COUNTS.items())
def test_paper_counts(name, counts):
    s = load_scenario(shipped(name))
    n_uav, n_dr, n_fr, min_drs = counts
    assert len(s.uavs) == n_uav
    assert len(s.regions.desired) == n_dr
    assert len(s.regions.forbidden) == n_fr
    assert all(u.min_drs == min_drs for u in s.uavs)
    assert all(u.start == (0.0, 0.0, 2000.0) for u in s.uavs)
    assert s.roi.width_ft == s.roi.height_ft == 20000 and s.roi.cell_ft == 20


def test_paper_s1_finals_and_headings():
    s = load_scenario(shipped("paper-s1"))
    assert [u.final[2] for u in s.uavs][:2] == [2500.0, 2300.0]
    assert math.isclose(s.uavs[0].start_heading_rad, math.pi / 4)


def test_paper_s1_wind_is_paper_s1_in_a_west_wind():
    s, w = load_scenario(shipped("paper-s1")), load_scenario(shipped("paper-s1-wind"))
    assert (w.wind.east_fps, w.wind.north_fps, w.wind.gusts) == (20.0, 0.0, "light")
    assert s.wind.speed_fps == 0.0 and s.wind.gusts == "none"
    assert w.regions == s.regions and w.uavs == s.uavs and w.terrain == s.terrain
    assert w.planner == s.planner


def test_tiny_is_small():
    s = load_scenario(shipped("tiny"))
    assert 1 <= len(s.uavs) <= 2 and 3 <= len(s.regions.desired) <= 4
    assert 1 <= len(s.regions.forbidden) <= 2
    assert all(u.mission_time_s <= 600 for u in s.uavs)


def test_generator_reproduces_shipped_files(tmp_path):
    from scenarios.generate_paper import main

    main(["--out", str(tmp_path)])
    for name in (*PAPER_COUNTS, "paper-s1-wind"):
        assert (tmp_path / f"{name}.yaml").read_text() == shipped(name).read_text()


def test_to_dict_round_trips(tmp_path):
    import yaml

    from scenarios.loader import parse_scenario

    s = load_scenario(shipped("paper-s2"))
    again = parse_scenario(yaml.safe_dump(s.to_dict()), source_path=s.source_path)
    assert again == s


@pytest.mark.parametrize("name", [*PAPER_COUNTS, "paper-s1-wind", "field"])
def test_the_nominal_origin_leaves_the_planning_world_as_it_was(name):
    """The shipped origin places the ROI for exports only: every planning array is the same."""
    import dataclasses

    import numpy as np

    from planning.world.arrays import build_scenario_arrays
    from planning.world.scenario import Origin

    s = load_scenario(shipped(name))
    assert s.origin == Origin(39.8, 32.7, 3000.0)
    placed = build_scenario_arrays(s)
    local = build_scenario_arrays(dataclasses.replace(s, origin=None))
    for f in dataclasses.fields(placed):
        a, b = getattr(placed, f.name), getattr(local, f.name)
        if isinstance(a, np.ndarray):
            assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True), f.name
        else:
            assert a == b or (a != a and b != b), f.name
    assert s.to_dict()["planner"] == dataclasses.replace(s, origin=None).to_dict()["planner"]
