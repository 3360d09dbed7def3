"""The events file of SPEC §14: pop-up and removed regions, read and validated like a scenario.

Every rule is refused with a message naming its entry (``events[i]...``), every problem of a
file is reported at once, the CLI exits 2 without a traceback or a file written, and the
random schedules of studies always pass the same rules.
"""

import copy
import math
import os

import numpy as np
import pytest
import yaml

from orchestrator.cli import main
from scenarios import SHIPPED_EVENTS, load_scenario, shipped, shipped_names
from scenarios.drawn_events import random_events
from scenarios.events import (
    MAX_EVENTS,
    Event,
    EventSchedule,
    load_events,
    scenario_events,
    schedule_problems,
)
from scenarios.loader import ScenarioError

POPUP = shipped("paper-s1-popup")
SQUARE = [[10000, 9000], [10400, 9000], [10400, 9400], [10000, 9400]]  # free area of paper-s1


@pytest.fixture(scope="module")
def s1():
    return load_scenario(shipped("paper-s1"))


def _problems(entries, scenario) -> list[str]:
    with pytest.raises(ScenarioError) as info:
        load_events({"events": entries}, scenario)
    return info.value.problems


def _add(at_s, kind, ident, polygon=SQUARE):
    return {"at_s": at_s, "add": {kind: {"id": ident, "polygon": polygon}}}


def _square(e, n, side=400):
    return [[e, n], [e + side, n], [e + side, n + side], [e, n + side]]


# --------------------------------------------------------------------------- the shipped file


def test_shipped_example_validates(s1):
    schedule = load_events(POPUP, s1)
    assert [(e.at_s, e.kind, e.region_kind, e.id) for e in schedule] == [
        (450.0, "add", "desired", "PDR1"), (600.0, "add", "forbidden", "PFR1"),
        (900.0, "add", "forbidden", "PFR2"), (1000.0, "remove", None, "FR13")]
    assert [e.index for e in schedule] == [0, 1, 2, 3]
    desired, forbidden = schedule.regions_at(s1, 1000.0)
    ids = {r.id for r in desired + forbidden}
    assert {"PDR1", "PFR1", "PFR2"} <= ids and "FR13" not in ids
    assert len(forbidden) == len(s1.regions.forbidden) + 1
    desired, forbidden = schedule.regions_at(s1, 599.0)
    assert "PDR1" in {r.id for r in desired} and "PFR1" not in {r.id for r in forbidden}
    assert schedule.times_s == (450.0, 600.0, 900.0, 1000.0)


def test_shipped_example_fits_the_wind_variant_and_ships():
    wind = load_scenario(shipped("paper-s1-wind"))
    assert len(load_events(POPUP, wind)) == 4
    assert "paper-s1-popup" in SHIPPED_EVENTS and "paper-s1-popup" not in shipped_names()
    assert "paper-s1" in shipped_names()


def test_shipped_example_fr_lies_across_a_path_flown_after_it_pops_up(s1):
    # the comment's survey samples: UAV2 at t = 1290 s, UAV3 at t = 1620 s (SPEC §14 example)
    from planning.world.geometry import point_in_polygon

    schedule = load_events(POPUP, s1)
    frs = {e.id: e for e in schedule if e.region_kind == "forbidden"}
    assert point_in_polygon((8088, 4910), frs["PFR1"].polygon) and frs["PFR1"].at_s < 1290
    assert point_in_polygon((1056, 9029), frs["PFR2"].polygon) and frs["PFR2"].at_s < 1620


# --------------------------------------------------------------------------- each rule


RULES = [
    # (entries, the problem expected, an entry of it)
    ([{"at_s": 10, "remove": "FR1", "when": 3}], "events[0].when: unknown key"),
    ([{"at_s": 10, "add": {"forbidden": {"id": "P", "polygon": SQUARE}, "colour": 1}}],
     "events[0].add.colour: unknown key"),
    ([{"at_s": 10, "add": {"forbidden": {"id": "P", "polygon": SQUARE, "alt_ft": 3}}}],
     "events[0].add.forbidden.alt_ft: unknown key"),
    ([{"at_s": -1, "remove": "FR1"}], "events[0].at_s: must be a finite number of seconds >= 0"),
    ([{"at_s": ".nan", "remove": "FR1"}], "events[0].at_s: expected a number of seconds"),
    ([{"at_s": math.nan, "remove": "FR1"}], "events[0].at_s: must be a finite number"),
    ([{"at_s": math.inf, "remove": "FR1"}], "events[0].at_s: must be a finite number"),
    ([{"at_s": True, "remove": "FR1"}], "events[0].at_s: expected a number of seconds"),
    ([{"remove": "FR1"}], "events[0].at_s: required"),
    ([{"at_s": 1800, "remove": "FR1"}],
     "events[0].at_s: 1800 s is at or after the end of every UAV's mission"),
    ([{"at_s": 5000, "remove": "FR1"}], "events[0].at_s: 5000 s is at or after the end"),
    ([_add(10, "forbidden", "P", [[19800, 100], [20300, 100], [20000, 600]])],
     "events[0].add.forbidden.polygon: vertex 1 (20300, 100) outside the ROI"),
    ([_add(10, "desired", "P", [[-5, 9000], [300, 9000], [300, 9300]])],
     "events[0].add.desired.polygon: vertex 0 (-5, 9000) outside the ROI"),
    ([_add(10, "forbidden", "P", [[10000, 9000], [10400, 9400], [10400, 9000], [10000, 9400]])],
     "events[0].add.forbidden.polygon: self-intersecting"),
    ([_add(10, "desired", "P", [[10000, 9000], [10400, 9400]])],
     "events[0].add.desired.polygon: needs at least 3 vertices, got 2"),
    ([_add(10, "desired", "P", [[10000, 9000], [10400, 9400], [10400, 9400], [10000, 9000]])],
     "events[0].add.desired.polygon"),
    ([_add(10, "forbidden", "P", [[10000, 9000], [math.inf, 9000], [10400, 9400]])],
     "events[0].add.forbidden.polygon[1]: must be finite numbers"),
    ([_add(10, "forbidden", "P", [[10000, 9000], [10400], [10400, 9400]])],
     "events[0].add.forbidden.polygon: expected a list of [east, north] number pairs"),
    ([_add(10, "forbidden", "P", [[1e4, 9e3], [1.04e4, 9e3], [1.04e4, 9.4e3], [1e4, 9.4e3]] * 2)],
     "events[0].add.forbidden.polygon: self-intersecting"),
    ([_add(10, "forbidden", "P", _square(-100, -100, 300))],
     "events[0].add.forbidden.polygon: covers uavs[0].start, uavs[0].final"),
    ([_add(10, "forbidden", "P", _square(50, 50, 300))],
     "events[0].add.forbidden.polygon: 71 ft from uavs[0].start"),
    ([_add(10, "forbidden", "P", _square(50, 50, 300))], "inside the FR margin"),
    ([_add(10, "desired", "P", _square(-100, -100, 300))],
     "events[0].add.desired.polygon: covers uavs[0].start"),
    ([_add(10, "forbidden", "FR1")], "events[0].add.forbidden.id: duplicate id 'FR1' "
                                     "(also regions.forbidden[0])"),
    ([_add(10, "desired", "DR3")], "events[0].add.desired.id: duplicate id 'DR3' "
                                   "(also regions.desired[2])"),
    ([_add(10, "desired", "P"), _add(20, "forbidden", "P", _square(12500, 9000))],
     "events[1].add.forbidden.id: duplicate id 'P' (also events[0], at 10 s)"),
    ([_add(10, "desired", "P"), {"at_s": 20, "remove": "P"}, _add(30, "desired", "P")],
     "events[2].add.desired.id: duplicate id 'P' (also events[0], at 10 s)"),
    ([_add(10, "desired", "UAV2.final")], "is also the name of uavs[1].final"),
    ([{"at_s": 10, "remove": "NOPE"}], "events[0].remove: unknown id 'NOPE'"),
    ([{"at_s": 10, "remove": "FR2"}, {"at_s": 20, "remove": "FR2"}],
     "events[1].remove: 'FR2' is already removed at 20 s (events[0], at 10 s)"),
    ([{"at_s": 20, "remove": "FR2"}, {"at_s": 10, "remove": "FR2"}],  # by time, not file order
     "events[0].remove: 'FR2' is already removed at 20 s (events[1], at 10 s)"),
    ([{"at_s": 10, "remove": "P"}, _add(20, "desired", "P")],
     "events[0].remove: 'P' does not exist yet at 10 s (it pops up at 20 s, events[1])"),
    ([{"at_s": 10, "remove": "P"}, _add(10, "desired", "P")],  # a tie: file order
     "events[0].remove: 'P' does not exist yet at 10 s"),
    ([{"at_s": 10, "remove": ["FR1"]}], "events[0].remove: expected the id of a region"),
    ([{"at_s": 10, "add": {"desired": {"id": "A", "polygon": SQUARE},
                           "forbidden": {"id": "B", "polygon": _square(12500, 9000)}}}],
     "events[0].add: both desired and forbidden"),
    ([{"at_s": 10, "add": {}}], "events[0].add: needs desired or forbidden"),
    ([{"at_s": 10, "add": [1, 2]}], "events[0].add: expected a mapping"),
    ([{"at_s": 10, "add": {"forbidden": {"polygon": SQUARE}}}],
     "events[0].add.forbidden.id: required"),
    ([{"at_s": 10, "add": {"forbidden": {"id": "P"}}}],
     "events[0].add.forbidden.polygon: required"),
    ([{"at_s": 10, "add": {"forbidden": {"id": "", "polygon": SQUARE}}}],
     "events[0].add.forbidden.id: must not be empty"),
    ([{**_add(10, "desired", "P"), "remove": "FR1"}], "events[0]: both add and remove"),
    ([{"at_s": 10}], "events[0]: needs add (a region) or remove (an id)"),
    ([5], "events[0]: expected a mapping"),
    # the scenario's region rules (SPEC §14: pop-ups obey them)
    ([_add(10, "forbidden", "P", _square(11000, 14000, 800))],
     "events[0].add.forbidden.polygon: overlaps forbidden region FR1, present at 10 s"),
    ([_add(10, "desired", "P"), _add(20, "forbidden", "Q", _square(10200, 9200))],
     "events[1].add.forbidden.polygon: overlaps desired region P, present at 20 s"),
    ([_add(10, "desired", "P", _square(5000, 13300, 300))],  # inside FR6, edges apart
     "events[0].add.desired.polygon: overlaps forbidden region FR6"),
]


@pytest.mark.parametrize(("entries", "expected"), RULES, ids=[r[1][:60] for r in RULES])
def test_rule_refused_naming_its_entry(s1, entries, expected):
    problems = _problems(entries, s1)
    assert any(expected in p for p in problems), (expected, problems)


def test_dr_centre_inside_a_popup_fr_refused(s1):
    # a C-shaped pop-up DR around a pop-up FR: no overlap, but the DR's centroid is in the FR
    ring = [[9000, 8900], [11400, 8900], [11400, 9100], [9200, 9100], [9200, 10300],
            [11400, 10300], [11400, 10500], [9000, 10500]]
    fr = _add(10, "forbidden", "F", _square(9900, 9300, 500))
    problems = _problems([fr, _add(20, "desired", "C", ring)], s1)
    assert any(p.startswith("events[1].add.desired.polygon: centre") and "forbidden region F"
               in p for p in problems), problems
    problems = _problems([_add(10, "desired", "C", ring), {**fr, "at_s": 20}], s1)
    assert any(p.startswith("events[1].add.forbidden.polygon: holds the centre of desired "
                            "region C") for p in problems), problems


def test_what_is_allowed(s1):
    entries = [
        {"at_s": 0, "remove": "FR1"},  # at the start, a scenario region
        _add(10, "forbidden", "P", _square(11000, 14000, 800)),  # where FR1 was
        {"at_s": 20, "remove": "P"},  # a pop-up
        _add(20, "desired", "Q", _square(11000, 14000, 800)),  # same time, after the removal
        {"at_s": 1799.5, "remove": "DR1"},  # just before the end; a DR of the scenario
        _add(30, "forbidden", 7, _square(12500, 9000)),  # an integer id is a string
        _add(30, "forbidden", "M", _square(150, 150, 300)),  # 212 ft from (0, 0): margin 100
    ]
    schedule = load_events({"events": entries}, s1)
    assert [e.id for e in schedule] == ["FR1", "P", "P", "Q", "7", "M", "DR1"]
    assert [e.index for e in schedule] == [0, 1, 2, 3, 5, 6, 4]


def test_several_errors_reported_together_in_entry_order(s1):
    entries = [
        {"at_s": 10, "remove": "NOPE"},
        _add(20, "desired", "DR1"),
        {"at_s": -3, "remove": "FR1"},
        _add(40, "forbidden", "P", [[10000, 9000], [10400, 9400], [10400, 9000], [10000, 9400]]),
        {"at_s": 50, "add": {}, "extra": 1},
        _add(60, "forbidden", "Q", _square(-100, -100, 300)),
    ]
    problems = _problems(entries, s1)
    assert [p.split(":")[0].split(".")[0] for p in problems] == [
        "events[0]", "events[1]", "events[2]", "events[3]", "events[4]", "events[4]",
        "events[5]", "events[5]"], problems  # [5]: outside the ROI and over (0, 0)


def test_invalid_entries_cause_no_cascade(s1):
    # the add of P is refused (bad polygon): its later removal is not reported again
    entries = [_add(10, "desired", "P", [[1, 2]]), {"at_s": 20, "remove": "P"}]
    assert len(_problems(entries, s1)) == 1


def test_limits(s1):
    entries = [{"at_s": 1, "remove": "FR1"}] * (MAX_EVENTS + 1)
    assert _problems(entries, s1) == [f"events: {MAX_EVENTS + 1:,} events, more than the limit "
                                      f"of {MAX_EVENTS:,}"]
    many = [_add(1, "desired", f"P{i}", _square(200 + 200 * (i % 90), 19000 - 200 * (i // 90),
                                               100)) for i in range(480)]
    problems = _problems(many, s1)
    assert any(p.startswith("events: 480 pop-up regions bring the regions to 507, more than "
                            "the limit of 500") for p in problems), problems[-3:]


# --------------------------------------------------------------------------- documents and files


def test_document_forms_agree(s1, tmp_path):
    entries = [_add(10, "desired", "P"), {"at_s": 5, "remove": "FR1"}]
    path = tmp_path / "ev.yaml"
    path.write_text(yaml.safe_dump({"version": 1, "events": entries}))
    by_file = load_events(path, s1)
    assert by_file == load_events(str(path), s1) == load_events({"events": entries}, s1)
    assert by_file == load_events(entries, s1)
    assert [e.id for e in by_file] == ["FR1", "P"]
    again = tmp_path / "again.yaml"
    again.write_text(yaml.safe_dump(by_file.to_dict()))
    assert load_events(again, s1) == by_file


@pytest.mark.parametrize(("text", "expected"), [
    ("events: []\nname: x\n", "name: unknown key (expected events, and optionally version)"),
    ("version: 2\nevents: []\n", "version: unsupported version 2 (only 1)"),
    ("version: 1\n", "events: required"),
    ("- 1\n- 2\n", "events[0]: expected a mapping"),
    ("events: {at_s: 1}\n", "events: expected a list of events, got a mapping"),
    ("just text\n", "(top level): expected a mapping with an events list"),
    ("events: [\n", "not valid YAML"),
    ("events: [{at_s: 1, remove: !!python/object/apply:os.system [true]}]\n",
     "YAML tag !!python/object/apply:os.system is not allowed"),
])
def test_bad_documents(s1, tmp_path, text, expected):
    path = tmp_path / "ev.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_events(path, s1)
    assert any(expected in p for p in info.value.problems), info.value.problems


def test_missing_file(s1, tmp_path):
    with pytest.raises(ScenarioError, match="cannot read"):
        load_events(tmp_path / "nope.yaml", s1)


def test_empty_events_list_is_no_events(s1):
    assert len(load_events({"events": []}, s1)) == 0


# --------------------------------------------------------------------------- a scenario's own key


def _tiny_with(tmp_path, events) -> str:
    data = yaml.safe_load(shipped("tiny").read_text())
    data["events"] = events
    path = tmp_path / "tiny-events.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return str(path)


TINY_EVENT = {"at_s": 100, "add": {"forbidden": {"id": "PFR", "polygon": [
    [2900, 600], [3300, 600], [3300, 1000], [2900, 1000]]}}}


def test_scenario_events_key(tmp_path):
    path = _tiny_with(tmp_path, [TINY_EVENT, {"at_s": 150, "remove": "FR1"}])
    scenario = load_scenario(path)
    assert scenario == load_scenario(shipped("tiny"))  # the scenario itself is unchanged
    schedule = scenario_events(scenario)
    assert [(e.id, e.kind) for e in schedule] == [("PFR", "add"), ("FR1", "remove")]
    assert load_events(path, scenario) == schedule  # the same, read as a document
    assert len(scenario_events(load_scenario(shipped("tiny")))) == 0
    assert len(load_events(shipped("tiny"), scenario)) == 0  # a scenario without the key


def test_scenario_events_key_is_validated_with_the_scenario(tmp_path, capsys):
    path = _tiny_with(tmp_path, [TINY_EVENT, {"at_s": 9999, "remove": "FR9"}])
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.problems == [
        "events[1].at_s: 9999 s is at or after the end of every UAV's mission (the longest, "
        "UAV1's, ends at 300 s)",
        "events[1].remove: unknown id 'FR9' (no region of the scenario or of an earlier event "
        "has it)"]
    assert main(["validate", path]) == 2
    err = capsys.readouterr().err
    assert "events[1].remove: unknown id 'FR9'" in err and "Traceback" not in err


def test_scenario_events_and_environment_problems_together(tmp_path):
    data = yaml.safe_load(shipped("tiny").read_text())
    data["events"] = [{"at_s": 1, "remove": "NOPE"}]
    data["uavs"][0]["start"][2] = 1  # below the terrain: an environment check
    path = tmp_path / "both.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    text = "\n".join(info.value.problems)
    assert "events[0].remove: unknown id 'NOPE'" in text and "uavs[0].start: altitude" in text


def test_scenario_events_refuses_a_changed_file(tmp_path):
    path = _tiny_with(tmp_path, [TINY_EVENT])
    scenario = load_scenario(path)
    with open(path, "a") as f:
        f.write("# edited\n")
    with pytest.raises(ScenarioError, match="changed since the scenario was loaded"):
        scenario_events(scenario)


# --------------------------------------------------------------------------- the records


def test_event_records():
    e = Event(at_s=5, kind="add", id="P", region_kind="desired", polygon=[*SQUARE, SQUARE[0]])
    assert e.at_s == 5.0 and e.polygon.shape == (4, 2) and not e.polygon.flags.writeable
    assert e.region.id == "P" and e == Event(at_s=5.0, kind="add", id="P",
                                             region_kind="desired", polygon=SQUARE)
    with pytest.raises(ScenarioError, match="at_s: must be a finite number"):
        Event(at_s=-1, kind="remove", id="FR1")
    with pytest.raises(ScenarioError, match="kind: must be add or remove"):
        Event(at_s=1, kind="move", id="FR1")
    with pytest.raises(ScenarioError, match="remove: takes only the id"):
        Event(at_s=1, kind="remove", id="FR1", polygon=SQUARE)
    late = Event(at_s=9, kind="remove", id="X", index=0)
    early = [Event(at_s=3, kind="remove", id=f"Y{i}", index=i + 1) for i in range(3)]
    schedule = EventSchedule((late, *early))
    assert [x.id for x in schedule] == ["Y0", "Y1", "Y2", "X"]  # stable on ties


def test_schedule_problems_of_records(s1):
    events = [Event(at_s=5, kind="remove", id="FR1"), Event(at_s=6, kind="remove", id="FR1")]
    assert schedule_problems(events, s1) == [
        "events[1].remove: 'FR1' is already removed at 6 s (events[0], at 5 s)"]


# --------------------------------------------------------------------------- the CLI


def _listing(*folders) -> dict:
    return {str(f): sorted(os.listdir(f)) for f in folders}


def test_cli_validate_events_ok(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["validate", str(shipped("paper-s1")), "--events", str(POPUP)]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert f"events    4 events from {POPUP}" in lines
    events = [line for line in lines if line.startswith("  events[")]
    assert len(events) == 4
    assert "add forbidden PFR1: 6 vertices" in events[1]
    assert events[3].endswith("remove FR13 (forbidden, regions.forbidden[12])")
    assert os.listdir(tmp_path) == []


def test_cli_validate_without_events_prints_no_event_lines(capsys):
    assert main(["validate", str(shipped("tiny"))]) == 0
    assert "events" not in capsys.readouterr().out


def test_cli_validate_scenario_with_own_events(capsys, tmp_path):
    path = _tiny_with(tmp_path, [TINY_EVENT])
    assert main(["validate", path]) == 0
    out = capsys.readouterr().out
    assert "events    1 event from the scenario's events: key" in out
    # --events replaces them for the listing
    ev = tmp_path / "ev.yaml"
    ev.write_text(yaml.safe_dump({"events": [{"at_s": 5, "remove": "FR2"}]}))
    assert main(["validate", path, "--events", str(ev)]) == 0
    out = capsys.readouterr().out
    assert "(the scenario's own 1 are not used with --events)" in out and "remove FR2" in out


def test_cli_validate_events_bad(capsys, tmp_path, monkeypatch):
    bad = tmp_path / "in" / "bad-events.yaml"
    bad.parent.mkdir()
    data = yaml.safe_load(POPUP.read_text())
    broken = copy.deepcopy(data)
    broken["events"][1]["add"]["forbidden"]["polygon"].append([20500, 100])
    broken["events"][3]["remove"] = "FR99"
    broken["events"].append(_add(500, "forbidden", "PDR1", _square(12500, 9000)))
    bad.write_text(yaml.safe_dump(broken))
    work = tmp_path / "cwd"
    work.mkdir()
    monkeypatch.chdir(work)
    before = _listing(tmp_path, bad.parent, work, POPUP.parent)
    assert main(["validate", str(shipped("paper-s1")), "--events", str(bad)]) == 2
    out = capsys.readouterr()
    assert out.out == ""
    assert "Traceback" not in out.err
    assert f"{bad}: 3 problems" in out.err
    assert "events[1].add.forbidden.polygon: self-intersecting" in out.err
    assert "events[3].remove: unknown id 'FR99'" in out.err
    assert "events[4].add.forbidden.id: duplicate id 'PDR1' (also events[0], at 450 s)" in out.err
    assert _listing(tmp_path, bad.parent, work, POPUP.parent) == before  # nothing written


def test_cli_validate_events_missing_file(capsys, tmp_path):
    assert main(["validate", str(shipped("tiny")), "--events", str(tmp_path / "no.yaml")]) == 2
    err = capsys.readouterr().err
    assert "cannot read" in err and "Traceback" not in err
    assert os.listdir(tmp_path) == []


def test_cli_validate_events_against_a_bad_scenario(capsys, tmp_path):
    # the scenario's problems come first; the events are not read
    scenario = tmp_path / "s.yaml"
    scenario.write_text("version: 1\nname: x\n")
    assert main(["validate", str(scenario), "--events", str(POPUP)]) == 2
    err = capsys.readouterr().err
    assert "roi: required" in err and "events[" not in err


# --------------------------------------------------------------------------- random events


def _synthetic_paths(scenario, legs) -> dict[str, np.ndarray]:
    """Straight legs start -> DR centres -> final, flown in the mission time, 1 s samples."""
    drs = {r.id: r.center for r in scenario.regions.desired}
    paths = {}
    for uav, ids in zip(scenario.uavs, legs, strict=True):
        pts = np.array([uav.start[:2], *[drs[i] for i in ids], uav.final[:2]])
        seg = np.hypot(*np.diff(pts, axis=0).T)
        s = np.r_[0, np.cumsum(seg)]
        t = np.arange(0.0, uav.mission_time_s + 1.0)
        along = t / t[-1] * s[-1]
        paths[uav.id] = np.c_[t, np.interp(along, s, pts[:, 0]), np.interp(along, s, pts[:, 1])]
    return paths


S1_LEGS = [("DR4", "DR10", "DR1", "DR3"), ("DR8", "DR11", "DR13", "DR12"),
           ("DR2", "DR6", "DR7", "DR14")]


def test_random_events_always_validate(s1):
    from planning.world.geometry import distance_to_polygon, points_in_polygon

    paths = _synthetic_paths(s1, S1_LEGS)
    for seed in range(50):
        schedule = random_events(s1, paths, np.random.default_rng(seed), n_frs=2, n_drs=2,
                                 n_removals=1)
        assert len(schedule) == 5
        assert schedule_problems(schedule.events, s1) == []
        assert load_events(schedule.to_dict(), s1) == schedule  # as a file would be read
        for e in schedule:
            if e.region_kind != "forbidden":
                continue
            crossed = [a[(a[:, 0] > e.at_s)
                         & points_in_polygon(a[:, 1], a[:, 2], e.polygon)] for a in paths.values()]
            assert any(len(c) for c in crossed), (seed, e.id)  # across a path, after at_s
            # and not across a climb-out or a final approach: 2,000 ft on paper-s1's ROI
            for u in s1.uavs:
                for end in (u.start, u.final):
                    assert distance_to_polygon(np.asarray(end[:2]), e.polygon) >= 2000.0


def test_random_events_are_reproducible_and_fit_tiny():
    tiny = load_scenario(shipped("tiny"))
    paths = _synthetic_paths(tiny, [("DR1", "DR2"), ("DR3", "DR4")])
    a = random_events(tiny, paths, np.random.default_rng(3), n_frs=1, n_drs=1)
    b = random_events(tiny, paths, np.random.default_rng(3), n_frs=1, n_drs=1)
    assert a == b and len(a) == 2
    assert {e.id for e in a} == {"PFR1", "PDR1"}


def test_random_events_give_up_clearly(s1):
    parked = {u.id: np.c_[np.arange(1800.0), np.zeros(1800), np.zeros(1800)] for u in s1.uavs}
    with pytest.raises(ValueError, match="could not place a pop-up FR in 50 draws"):
        random_events(s1, parked, np.random.default_rng(0), n_frs=1, n_drs=0, max_tries=50)
    with pytest.raises(ValueError, match=r"expected \(N, 3\)"):
        random_events(s1, {"UAV1": np.zeros((5, 2))}, np.random.default_rng(0), 1, 0)
