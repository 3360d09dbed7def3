"""``uavplan fly`` on the session's small run: a pop-up FR across a planned path and a pop-up DR."""

import shutil

import numpy as np
import pandas as pd
import pytest
import yaml

import results
from orchestrator.fly import fly_command
from orchestrator.run import EXIT_BAD_INPUT, EXIT_OK
from orchestrator.run_plan import load_plan
from planning.paths.online import reassign, splice_route
from results.schemas import TABLES
from scenarios.drawn_events import paths_from_table, random_events

SLOW = (pytest.mark.ray, pytest.mark.slow)


def slow(f):
    """Mark a test that plans (the session's small run on Ray) and flies."""
    for mark in SLOW:
        f = mark(f)
    return f
LATENCY = ["--latency-s", "5", "--cpus", "1", "--quiet"]
NO_GA = ["--replan-s", "0"]  # the tests of the route engine's re-plan alone
#: The GA after the re-plan, reproducible: a generation cap and no wall budget.
GA = ["--replan-s", "10", "--replan-generations", "2"]


@pytest.fixture(scope="module")
def fly_run(small_run, tmp_path_factory):
    """A copy of the session's small run and an events file drawn across its planned paths."""
    run = tmp_path_factory.mktemp("fly") / "run"
    shutil.copytree(small_run, run)
    plan = load_plan(run)
    paths = paths_from_table(results.load(run, "paths"))
    schedule = random_events(plan.scenario, paths, np.random.default_rng(5), 1, 1)
    events = run.parent / "events.yaml"
    events.write_text(yaml.safe_dump(schedule.to_dict(), sort_keys=False))
    return run, events, schedule


@pytest.fixture(scope="module")
def flown(fly_run):
    run, events, schedule = fly_run
    assert fly_command([str(run), "--events", str(events), "--gusts", "none", "--draws", "1",
                        *LATENCY, *NO_GA]) == EXIT_OK
    return run, schedule, results.load(run, "replans"), results.load(run, "executed")


@slow
def test_after_the_event_every_uav_keeps_out_and_the_popup_dr_is_imaged(flown):
    run, schedule, replans, executed = flown
    plan = load_plan(run)
    fr_event = next(e for e in schedule if e.region_kind == "forbidden")
    rows = replans[replans.at_s == fr_event.at_s]
    assert len(rows) == len(plan.tasks)
    # nobody enters the pop-up FR after the event, but for its escape (reported apart)
    for uav, g in executed.groupby("uav_id"):
        inside = g[(g.region_id == fr_event.id) & (g.t_s >= fr_event.at_s)]
        escape = rows[rows.uav_id == uav].escape_s.iloc[0]
        assert len(inside) * 0.1 <= escape + 1e-6
    assert (rows.fr_clearance_ft > 0.0).all() and (rows.agl_ok).all()
    assert (rows.t0_s == 5 * np.ceil((fr_event.at_s + 5) / 5)).all()
    assert (rows.final_alt_error_ft >= 0).all() and np.isfinite(rows.final_error_ft).all()
    # the pop-up DR: given to one UAV (and imaged), unless imaged already, or given up where
    # no UAV's route could take it and still end on its final point
    dr_event = next(e for e in schedule if e.region_kind == "desired")
    over = executed[executed.region_id == dr_event.id]
    assert len(over)  # the team flew over it
    if not (over.t_s < dr_event.at_s).any():  # not imaged before it popped up
        given = replans[replans.at_s == dr_event.at_s]
        holders = given[given.drs.str.split(",").apply(lambda d: dr_event.id in d)]
        assert len(holders) <= 1 and holders.dr_ok.all()
        if not len(holders):
            assert given.final_ok.all()
    # the tracks switch plans at the switch times
    for _uav, g in executed.groupby("uav_id"):
        assert g.plan_id.min() == 0 and np.all(np.diff(g.sort_values("t_s").plan_id) >= 0)


@slow
def test_every_uav_keeps_every_tolerance_after_every_event(flown):
    run, _schedule, replans, _executed = flown
    tol = load_plan(run).tasks[0].tolerances
    assert (replans.forbidden_s == 0.0).all()  # every FR, the margin strip included
    assert (replans.outside_roi_s == 0.0).all() and replans.dr_ok.all()
    assert (replans.final_error_ft <= tol.final_horizontal_ft).all()
    assert (replans.final_alt_error_ft <= tol.final_alt_ft).all() and replans.agl_ok.all()
    assert replans.ok.all()


@slow
def test_the_tables_have_the_documented_columns(flown):
    _run, _schedule, replans, executed = flown
    assert list(replans.columns) == TABLES["replans"].schema.names
    assert sorted(executed.columns) == sorted(TABLES["executed"].schema.names)
    assert (executed.draw == 0).all()


@slow
def test_reproducible_for_a_seed_with_a_fixed_latency(fly_run, tmp_path):
    run, events, _schedule = fly_run
    copies = []
    for name in ("a", "b"):
        dst = tmp_path / name
        shutil.copytree(run, dst)
        assert fly_command([str(dst), "--events", str(events), "--gusts", "light", "--draws",
                            "1", "--seed", "11", *LATENCY, *NO_GA]) == EXIT_OK
        copies.append(dst)
    a, b = (results.load(c, "replans").drop(columns=["wall_s"]) for c in copies)
    assert a.equals(b)
    ea, eb = (results.load(c, "executed").sort_values(["uav_id", "t_s"]) for c in copies)
    np.testing.assert_array_equal(ea.east_ft.to_numpy(), eb.east_ft.to_numpy())


@slow
def test_a_bad_events_file_exits_2_and_writes_nothing(fly_run, tmp_path, capsys):
    run, _events, _schedule = fly_run
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"events": [
        {"at_s": 10, "add": {"forbidden": {"id": "X1", "polygon": [[-50, 0], [100, 0],
                                                                    [100, 100]]}}},
        {"at_s": 20, "remove": "NOPE"}]}))
    before = sorted(p.relative_to(run) for p in run.rglob("*"))
    assert fly_command([str(run), "--events", str(bad), *LATENCY, *NO_GA]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "events[0]" in err and "events[1]" in err
    assert sorted(p.relative_to(run) for p in run.rglob("*")) == before


# ------------------------------------------------------------------ the GA after the re-plan


def _fly_ga(run, events, dst, *extra):
    """A copy of ``run`` flown with the GA (fixed latency, no gusts); its two tables."""
    shutil.copytree(run, dst)
    assert fly_command([str(dst), "--events", str(events), "--gusts", "none", "--draws", "1",
                        *LATENCY, *GA, *extra]) == EXIT_OK
    replans, executed = results.load(dst, "replans"), results.load(dst, "executed")
    study = replans.study.str.contains("-G10g2-")  # this study's, not those of the copied run
    assert replans[study].study.nunique() == 1
    return (replans[study].reset_index(drop=True),
            executed[executed.study.isin(replans[study].study)].sort_values(["uav_id", "t_s"]))


@pytest.fixture(scope="module")
def ga_flown(fly_run, tmp_path_factory):
    run, events, _schedule = fly_run
    return _fly_ga(run, events, tmp_path_factory.mktemp("ga") / "run")


@slow
def test_the_ga_runs_on_each_replanned_uav_and_a_kept_result_is_safe_and_better(ga_flown,
                                                                                 fly_run):
    replans, _executed = ga_flown
    tol = load_plan(fly_run[0]).tasks[0].tolerances
    ran = replans[replans.ga_info_before.notna()]
    assert len(ran) and (ran.replanned & ~ran.escaping).all()  # only where the route is new
    assert (ran.ga_generations >= 0).all() and (ran.ga_generations <= 2).all()
    assert (ran.ga_wall_s > 0).all()
    idle = replans[replans.ga_info_before.isna()]
    assert (idle.ga_generations == 0).all() and not idle.ga_kept.any()
    kept = ran[ran.ga_kept]
    assert len(kept)  # on this run the GA's route is kept at the pop-up FR's event time
    assert (kept.ga_info_after > kept.ga_info_before).all()
    # the safety net: whatever the GA gave, every tolerance after every event
    assert replans.ok.all() and (replans.forbidden_s == 0.0).all()
    assert (replans.final_error_ft <= tol.final_horizontal_ft).all()


@slow
def test_the_ga_with_a_generation_cap_is_reproducible(ga_flown, fly_run, tmp_path):
    run, events, _schedule = fly_run
    again, executed = _fly_ga(run, events, tmp_path / "again")
    a, b = (r.drop(columns=["wall_s", "ga_wall_s"]) for r in (ga_flown[0], again))
    pd.testing.assert_frame_equal(a, b)
    np.testing.assert_array_equal(ga_flown[1].east_ft.to_numpy(), executed.east_ft.to_numpy())


@slow
def test_a_rejected_ga_leaves_the_flight_as_replan_s_0_flies_it(flown, fly_run, tmp_path,
                                                              monkeypatch):
    import planning.objective.replan_ga as replan_ga

    # --replan-s 0 never reaches the GA (the flown fixture ran before the patch below)
    _run, _schedule, replans0, executed0 = flown
    replans0 = replans0[~replans0.study.str.contains("-G")].reset_index(drop=True)
    assert replans0.ga_info_before.isna().all() and (replans0.ga_generations == 0).all()
    # the GA run to the end but never kept: everything else is the route engine's, bit for bit
    monkeypatch.setattr(replan_ga, "accepted", lambda *a: False)
    run, events, _schedule = fly_run
    replans, executed = _fly_ga(run, events, tmp_path / "rejected")
    assert replans.ga_info_before.notna().any() and not replans.ga_kept.any()
    same = [c for c in replans.columns if not c.startswith("ga_") and c not in ("study",
                                                                              "wall_s")]
    pd.testing.assert_frame_equal(replans[same], replans0[same])
    for c in ("east_ft", "north_ft", "alt_ft"):
        np.testing.assert_array_equal(executed[c].to_numpy(),
                                      executed0.sort_values(["uav_id", "t_s"])[c].to_numpy())


def test_a_negative_replan_budget_exits_2_naming_the_option(tmp_path, capsys):
    assert fly_command([str(tmp_path), "--replan-s", "-1", "--quiet"]) == EXIT_BAD_INPUT
    assert fly_command([str(tmp_path), "--replan-generations", "-2", "--quiet"]) == (
        EXIT_BAD_INPUT)
    err = capsys.readouterr().err
    assert "--replan-s: must be a finite number >= 0, got -1" in err
    assert "--replan-generations: must be >= 0, got -2" in err


def test_reassign_gives_a_popup_to_the_uav_with_the_most_slack():
    from planning.paths.online import UavNow

    now = [UavNow(np.array([0.0, 0.0]), np.array([0.0, 0.0]), 100.0, ("A",)),
           UavNow(np.array([900.0, 0.0]), np.array([0.0, 0.0]), 300.0, ("B",))]
    centres = {"A": np.array([100.0, 0.0]), "B": np.array([800.0, 0.0]),
               "P": np.array([1000.0, 0.0])}
    out = reassign(now, ["P"], centres, {"A": 10.0, "B": 10.0, "P": 10.0}, 50.0)
    assert out == [("A",), ("P", "B")]


def test_splice_keeps_the_passed_waypoints_then_the_new_route():
    from planning.flight.guidance import Route

    old = Route(np.array([[0.0, 0], [1000, 0], [2000, 0], [3000, 0]]), 80.0, 1000.0, np.nan)
    new = Route(np.array([[1500.0, 10], [1500, 900]]), np.nan, np.nan, 400.0, arrive_s=300.0)
    r = splice_route(old, np.array([0.0, 12, 25, np.nan]), 18.0, (1500.0, 10.0), new)
    # the old segment up to the position's projection on it (1500, 0), then the position:
    # the follower flies the old line up to the switch, not a chord from (1000, 0)
    np.testing.assert_array_equal(r.points_ft, [[0, 0], [1000, 0], [1500, 0], [1500, 10],
                                                [1500, 900]])
    assert r.airspeed_fps[:3].tolist() == [80.0, 80.0, 80.0] and np.isnan(r.airspeed_fps[3])
    assert r.arrive_s == 300.0
