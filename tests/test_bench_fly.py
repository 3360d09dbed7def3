"""``uavplan bench fly``: the clairvoyant scenario, the summaries of the tables, the events part."""

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from benchmarks.fly import (
    clairvoyant_document,
    ga_summary,
    kept_summary,
    main,
    robustness_summary,
    team_info_summary,
    wall_summary,
    write_clairvoyant,
)
from planning.world.scenario import Region

ROOT = Path(__file__).resolve().parents[1]
S1 = ROOT / "scenarios" / "paper-s1.yaml"
POPUP = ROOT / "scenarios" / "paper-s1-popup.yaml"


def test_the_clairvoyant_scenario_holds_the_popups_and_not_the_removed(tmp_path):
    from scenarios.events import load_events, scenario_events
    from scenarios.loader import load_scenario

    dest = tmp_path / "s1-clairvoyant.yaml"
    written = write_clairvoyant(S1, POPUP, dest)
    sc = load_scenario(dest)  # valid like any scenario
    original = load_scenario(S1, check_environment=False)
    schedule = load_events(POPUP, original)
    desired = [r.id for r in sc.regions.desired]
    forbidden = [r.id for r in sc.regions.forbidden]
    assert written["added"] == ["PDR1", "PFR1", "PFR2"] and written["removed"] == ["FR13"]
    assert "PDR1" in desired and {"PFR1", "PFR2"} <= set(forbidden)
    assert "FR13" not in forbidden and "FR13" not in desired
    assert desired == [r.id for r in original.regions.desired] + ["PDR1"]
    assert forbidden == [r.id for r in original.regions.forbidden if r.id != "FR13"] + [
        "PFR1", "PFR2"]
    pop = {e.id: e for e in schedule if e.kind == "add"}
    by_id = {r.id: r for r in (*sc.regions.desired, *sc.regions.forbidden)}
    for ident, e in pop.items():
        np.testing.assert_array_equal(by_id[ident].polygon, e.polygon)
    for r in original.regions.desired:
        np.testing.assert_array_equal(by_id[r.id].polygon, r.polygon)
    assert sc.name == "paper-s1-clairvoyant" and not len(scenario_events(sc))
    assert (sc.uavs, sc.roi, sc.planner) == (original.uavs, original.roi, original.planner)


def test_the_clairvoyant_document_keeps_every_other_key():
    doc = {"version": 1, "name": "x", "roi": {"width_ft": 10},
           "regions": {"desired": [{"id": "DR1", "polygon": [[0, 0], [1, 0], [1, 1]]}],
                       "forbidden": [{"id": "FR1", "polygon": [[5, 5], [6, 5], [6, 6]]}],
                       "fr_margin_ft": 50},
           "events": [{"at_s": 1, "remove": "FR1"}]}
    pdr = Region("PDR1", np.array([[2.0, 2.0], [3.5, 2.0], [3.0, 3.0]]))
    out = clairvoyant_document(doc, [Region("DR1", np.array([[0.0, 0], [1, 0], [1, 1]])), pdr],
                               [])
    assert "events" not in out and out["name"] == "x-clairvoyant" and out["roi"] == doc["roi"]
    assert out["regions"] == {"desired": [doc["regions"]["desired"][0],
                                          {"id": "PDR1", "polygon": [[2, 2], [3.5, 2], [3, 3]]}],
                              "forbidden": [], "fr_margin_ft": 50}
    assert doc["regions"]["forbidden"]  # the input is left as it was
    yaml.safe_dump(out)  # plain data


def _replans() -> pd.DataFrame:
    """Two seeds' studies: 2 draws each, 2 event times, 2 UAVs."""
    rows = []
    wall = {(0, 0, 1): 1.0, (0, 0, 2): 3.0, (0, 1, 1): 2.0, (0, 1, 2): 4.0,
            (1, 0, 1): 5.0, (1, 0, 2): 6.0, (1, 1, 1): 7.0, (1, 1, 2): 8.0}
    bad = {(0, 1, 2, "UAV2"), (1, 0, 1, "UAV1")}  # a miss after event 2 / event 1
    for (seed, draw, event), w in wall.items():
        for uav in ("UAV1", "UAV2"):
            rows.append({"study": f"s{seed}", "seed": seed, "draw": draw, "event": event,
                         "uav_id": uav, "at_s": 100.0 * event,
                         "events": f"add forbidden PFR{event}", "wall_s": w,
                         "latency_s": 5.0 * event, "ok": (seed, draw, event, uav) not in bad,
                         "team_info": 1000.0 * (1 + seed) + draw})
    return pd.DataFrame(rows)


def test_kept_summary_counts_a_draw_only_when_every_row_is_ok():
    df = _replans()
    out = kept_summary(df)
    assert (out["draws"], out["draws_ok"], out["share_ok"]) == (4, 2, 0.5)
    assert (out["rows"], out["rows_ok"]) == (16, 14)
    assert out["per_event"] == [{"event": 1, "draws": 4, "share_ok": 0.75},
                                {"event": 2, "draws": 4, "share_ok": 0.75}]
    one = kept_summary(df[df.seed == 0].drop(columns="seed"))  # one study: draws alone
    assert (one["draws"], one["draws_ok"], one["share_ok"]) == (2, 1, 0.5)


def test_wall_summary_takes_one_value_per_draw_and_event_time():
    df = _replans()
    df = df[df.seed == 0]
    out = wall_summary(df)
    assert out["wall_s"] == {"n": 4, "p50": 2.5, "p95": pytest.approx(3.85), "max": 4.0}
    assert [e["event"] for e in out["per_event"]] == [1, 2]
    e1, e2 = out["per_event"]
    assert e1["at_s"] == 100.0 and e1["events"] == "add forbidden PFR1"
    assert e1["wall_s"] == {"n": 2, "p50": 1.5, "p95": pytest.approx(1.95), "max": 2.0}
    assert e2["wall_s"]["p50"] == 3.5 and e2["latency_s"]["max"] == 10.0
    assert out["latency_s"]["p50"] == 7.5


def test_team_info_summary_is_per_draw():
    df = _replans()
    out = team_info_summary(df[df.seed == 1])
    assert out == {"draws": 2, "median": 2000.5, "p05": pytest.approx(2000.05), "min": 2000.0}


def test_ga_summary_compares_the_study_with_and_without_the_ga():
    df = _replans()
    df = df[df.seed == 1].assign(ga_info_before=np.nan, ga_kept=False, ga_generations=0,
                                 ga_wall_s=0.0)
    ran = (df.event == 1) & (df.uav_id == "UAV1")  # the GA ran on UAV1 at event 1, kept once
    df.loc[ran, "ga_info_before"] = 10.0
    df.loc[ran, "ga_generations"] = [3, 5]
    df.loc[ran, "ga_wall_s"] = [8.0, 9.0]
    df.loc[ran & (df.draw == 1), "ga_kept"] = True
    without = df.assign(team_info=df.team_info - 500.0, ok=True)
    out = ga_summary(df, without)
    assert out["runs"] == 2 and out["kept"] == 1 and out["kept_share"] == 0.5
    assert out["generations"]["p50"] == 4.0 and out["wall_s"]["max"] == 9.0
    assert out["team_info"]["with_ga"]["median"] == 2000.5
    assert out["team_info"]["gain"] == pytest.approx(2000.5 / 1500.5)
    assert out["share_ok"] == {"with_ga": 0.5, "without": 1.0}
    json.dumps(out, allow_nan=False)


def test_robustness_summary_reads_the_team_and_uav_rows():
    base = {"gusts": "light", "draws": 200, "share_fr_free": 1.0, "share_final_ok": 1.0,
            "share_dr_visited": 1.0, "share_agl_ok": 1.0, "info_p05": 10.0, "info_median": 11.0,
            "fr_clearance_min_ft": np.inf, "wall_s": 9.0}
    df = pd.DataFrame([{**base, "uav_id": "UAV1", "share_ok": 0.99},
                       {**base, "uav_id": "UAV2", "share_ok": 1.0},
                       {**base, "uav_id": "team", "share_ok": 0.99}])
    out = robustness_summary(df)
    assert out["draws"] == 200 and out["team_share_ok"] == 0.99
    assert out["uav_share_ok"] == {"UAV1": 0.99, "UAV2": 1.0}
    assert out["team"]["fr_clearance_min_ft"] is None  # inf: not a JSON number
    json.dumps(out, allow_nan=False)
    with pytest.raises(ValueError, match="team"):
        robustness_summary(df[df.uav_id != "team"])


@pytest.mark.ray
@pytest.mark.slow
def test_the_events_part_on_the_small_run(small_run, tmp_path, capsys):
    import results

    run = tmp_path / "run"
    shutil.copytree(small_run, run)
    out = tmp_path / "fly.json"
    assert main(["events", "--generate", str(run), "--seeds", "2", "--events-draws", "1",
                 "--n-frs", "1", "--n-drs", "1", "--work", str(tmp_path / "work"),
                 "--replan-s", "0", "--out", str(out)]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert json.loads(out.read_text()) == doc
    ev = doc["events"]
    assert ev["seeds"] == [0, 1] and list(ev["files"]) == ["tiny-random"]
    f = ev["files"]["tiny-random"]
    assert f["draws"] == 2 and len(f["per_seed"]) == 2 and not f["shipped"]
    replans = results.load(run, "replans")
    studies = [s["study"] for s in f["per_seed"]]
    assert set(replans.study) == set(studies)  # one study per seed, both in the table
    kept = [bool(replans[replans.study == s].ok.all()) for s in studies]
    assert f["draws_ok"] == sum(kept) and f["share_ok"] == sum(kept) / 2
    assert ev["share_ok"] == {"tiny-random": f["share_ok"]}
    for s in f["per_seed"]:  # each seed drew its own events file, valid for the scenario
        assert Path(s["events_file"]).is_file() and s["rows"] == len(
            replans[replans.study == s["study"]])
    assert doc["machine"]["runs"] == {str(run): str(run.resolve())}
