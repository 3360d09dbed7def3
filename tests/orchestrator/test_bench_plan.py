"""``uavplan bench plan`` on hand-made run directories: no Ray, no real runs."""

import json
from pathlib import Path

import pytest
import yaml

import results
from benchmarks import plan
from results.writer import ResultsWriter

TINY = Path(__file__).resolve().parents[2] / "scenarios" / "tiny.yaml"

GOOD = {"forbidden_s": 0.0, "outside_roi_s": 0.0, "final_error_ft": 50.0,
        "final_alt_error_ft": 20.0, "dr_visited": 2, "dr_assigned": 2, "min_agl_ft": 400.0,
        "info": 1000.0, "fitness_ref": 900.0, "info_bound": 4000.0, "over_dr_s": 120.0,
        "over_new_dr_s": 80.0, "fr_clearance_ft": 500.0, "edge_clearance_ft": 400.0}


def _row(stage, uav, **over):
    row = {"stage": stage, "uav_id": uav, **GOOD, "energy_ft_lbf": 1e4,
           "path_length_ft": 2e4, "mission_time_s": 300.0}
    row.update(over)
    return row


def _settings(population=30, elites=3, per_uav=2):
    return {"seed": 1, "final": {"population": population, "elites": elites,
                                 "max_generations": 80, "same_result_limit": 15,
                                 "operators": ["PFFR", "PTDR", "crossover", "mutation"]},
            "islands": {"per_uav": per_uav}}


def make_run(out, name, *, status="done", final=None, seed=None, team=None, wall=None,
             evaluations=(500, 2000), settings=None, min_agl=None):
    """A run directory: ``run.json``, a ``summary`` table, optionally ``bench.json``."""
    run_dir = Path(out) / name
    info = {"status": status, "settings": settings or _settings(),
            "runtime": {"seed": {"evaluations": evaluations[0]},
                        "final": {"evaluations": evaluations[1]}}}
    results.write_run_json(run_dir, info)
    if status == "done":
        final = final or {"UAV1": {}, "UAV2": {}}
        seed = seed or {u: {"info": 800.0, "final_error_ft": 500.0} for u in final}
        team = team or {"seed": {"info": 1500.0, "fitness_ref": 100.0},
                        "final": {"info": 1800.0, "fitness_ref": 1700.0}}
        team = {"survey": {"info": 1600.0, "fitness_ref": 1500.0}, **team}
        rows = [_row("seed", u, **o) for u, o in seed.items()]
        rows += [_row("survey", u) for u in final]
        rows += [_row("final", u, **o) for u, o in final.items()]
        rows += [_row(st, "team", **team[st]) for st in ("seed", "survey", "final")]
        ResultsWriter(run_dir).write("summary", rows, part="0")
    if wall is not None:
        (run_dir / plan.BENCH_JSON).write_text(json.dumps({"wall_s": wall}))
    if min_agl is not None:
        (run_dir / "scenario.resolved.yaml").write_text(
            yaml.safe_dump({"aircraft": {"min_agl_ft": min_agl}}))
    return run_dir


# --------------------------------------------------------------------------- tolerances


def test_uav_failures_each_tolerance():
    assert plan.uav_failures(GOOD) == []
    edge = {**GOOD, "final_error_ft": 200.0, "final_alt_error_ft": 100.0, "min_agl_ft": 300.0}
    assert plan.uav_failures(edge, 300.0) == []
    bad = {**GOOD, "forbidden_s": 0.1, "outside_roi_s": 2.0, "final_error_ft": 200.5,
           "final_alt_error_ft": 101.0, "dr_visited": 1, "min_agl_ft": 250.0}
    names = [f["tolerance"] for f in plan.uav_failures(bad, 300.0)]
    assert names == ["forbidden_s", "outside_roi_s", "final_error_ft", "final_alt_error_ft",
                     "dr_visited", "min_agl_ft"]
    assert plan.uav_failures({**GOOD, "final_error_ft": float("nan")})[0]["tolerance"] == (
        "final_error_ft")


def test_read_run_figures_ratio_and_failures(tmp_path):
    d = make_run(tmp_path, "tiny-quick-s1", wall=42.5, min_agl=450.0,
                 final={"UAV1": {}, "UAV2": {"forbidden_s": 1.5, "dr_visited": 1}})
    e = plan.read_run(d)
    assert (e["scenario"], e["budget"], e["seed"], e["variant"]) == ("tiny", "quick", 1,
                                                                     "proposed")
    assert e["status"] == "done" and e["wall_s"] == 42.5
    assert e["evaluations"] == {"seed": 500, "final": 2000}
    assert e["final_settings"]["proposed_operators"] == 2
    assert set(e["uavs"]) == {"UAV1", "UAV2"}
    assert e["uavs"]["UAV1"]["seed"]["final_error_ft"] == 500.0
    assert set(e["uavs"]["UAV1"]["final"]) == set(plan.QUALITY)
    assert e["team"]["final"]["info"] == 1800.0 and e["team"]["final"]["fitness_ref"] == 1700.0
    assert e["info_ratio"] == pytest.approx(1.2)
    assert e["survey_ratio"] == pytest.approx(1800.0 / 1600.0)
    assert e["bound_share"] == pytest.approx(1800.0 / 4000.0)
    assert e["over_dr_share"] == pytest.approx(120.0 / 600.0)  # team 120 s of 2 x 300 s
    assert not e["meets_tolerances"]
    # min AGL 400 < the scenario's 450: a clearance violation for both UAVs
    got = {(f["uav"], f["tolerance"]) for f in e["failures"]}
    assert got == {("UAV1", "min_agl_ft"), ("UAV2", "min_agl_ft"), ("UAV2", "forbidden_s"),
                   ("UAV2", "dr_visited")}
    assert json.dumps(e)  # plain JSON


def test_read_run_not_done_and_classical_name(tmp_path):
    e = plan.read_run(make_run(tmp_path, "paper-s1-standard-s3-classical", status="failed"))
    assert (e["scenario"], e["budget"], e["seed"], e["variant"]) == ("paper-s1", "standard",
                                                                     3, "classical")
    assert e["status"] == "failed" and not e["meets_tolerances"]
    assert e["failures"][0]["tolerance"] == "run" and e["uavs"] == {}


def test_targets(tmp_path):
    make_run(tmp_path, "paper-s1-quick-s1", wall=250.0)
    make_run(tmp_path, "paper-s1-quick-s2", wall=310.0)
    make_run(tmp_path, "paper-s1-standard-s1",
             team={"seed": {"info": 1000.0, "fitness_ref": 0.0},
                   "final": {"info": 1050.0, "fitness_ref": 1.0}})
    make_run(tmp_path, "paper-s2-standard-s1", final={"UAV1": {"final_alt_error_ft": 150.0}})
    make_run(tmp_path, "paper-s2-standard-s1-classical", final={"UAV1": {"forbidden_s": 9.0}})
    t = plan.collect(tmp_path)["targets"]
    assert t["tolerances"] == {"runs": 4, "met": 3, "fraction": 0.75, "target": 1.0,
                               "ok": False}
    assert t["info_ratio_standard"]["min"] == pytest.approx(1.05)
    assert t["info_ratio_standard"]["ok"] is False
    assert t["paper_s1_quick_wall"] == {"runs": 2, "max_s": 310.0, "target_s": 300.0,
                                        "ok": False}
    assert plan.targets([])["tolerances"]["ok"] is None
    survey = t["final_over_survey"]
    assert survey["never_below"]["min"] == pytest.approx(1050.0 / 1600.0)
    assert survey["never_below"]["ok"] is False
    assert survey["quick"]["min"] == pytest.approx(1800.0 / 1600.0)
    assert survey["quick"]["ok"] is True and survey["standard"]["ok"] is False


def test_collect_orders_runs_and_ablation(tmp_path):
    make_run(tmp_path, "tiny-standard-s1-classical", evaluations=(500, 2100),
             team={"seed": {"info": 1.0, "fitness_ref": 0.0},
                   "final": {"info": 2.0, "fitness_ref": 1200.0}},
             settings={**_settings(), "final": {**_settings()["final"], "operators": [],
                                                "max_generations": 77}})
    make_run(tmp_path, "tiny-standard-s1", evaluations=(500, 2000))
    make_run(tmp_path, "tiny-quick-s1")
    make_run(tmp_path, "tiny-standard-s2")
    make_run(tmp_path, "tiny-standard-s2-classical", final={"UAV1": {"outside_roi_s": 1.0}},
             team={"seed": {"info": 1.0, "fitness_ref": 0.0},
                   "final": {"info": 2.0, "fitness_ref": 1900.0}})
    (tmp_path / "tiny-standard-s1-classical.yaml").write_text("x: 1\n")  # not a run
    report = plan.collect(tmp_path)
    assert [e["name"] for e in report["runs"]] == [
        "tiny-quick-s1", "tiny-standard-s1", "tiny-standard-s1-classical",
        "tiny-standard-s2", "tiny-standard-s2-classical"]
    ab = report["ablation"]
    assert [(p["seed"], p["higher"]) for p in ab["pairs"]] == [(1, "proposed"),
                                                                (2, "classical")]
    first = ab["pairs"][0]
    assert first["evaluations_proposed"] == 2000 and first["evaluations_classical"] == 2100
    assert first["max_generations_classical"] == 77
    assert first["fitness_ref_proposed"] == 1700.0 and first["fitness_ref_classical"] == 1200.0
    assert ab["proposed_higher_text"] == "proposed higher on 1 of 2 runs"
    assert ab["tolerances_met"] == {"proposed": 2, "classical": 1, "of": 2}
    assert ab["tolerances_met_text"] == "tolerances met: proposed 2, classical 1 (of 2)"
    assert plan.ablation_summary([e for e in report["runs"]
                                  if e["variant"] == "proposed"]) is None


# --------------------------------------------------------------------------- the ablation


@pytest.mark.parametrize(("evaluations", "population", "elites", "islands"), [
    (2000, 30, 3, 6), (120, 30, 3, 4), (1170, 16, 3, 4), (999_999, 50, 3, 6), (10, 2, 1, 1),
])
def test_classical_generations_reach_the_count(evaluations, population, elites, islands):
    g = plan.classical_generations(evaluations, population, elites, islands)
    assert g >= 1
    fewest = islands * (population + g * max(1, population - elites - 1))
    assert fewest >= evaluations  # even if every island keeps its reference best too
    if g > 1:  # and one generation fewer would not be enough
        assert islands * (population + (g - 1) * max(1, population - elites - 1)) < evaluations


def test_classical_generations_arithmetic():
    # 6 islands: 180 initial, then >= 6 x 26 = 156 per generation; 2000 - 180 = 1820 -> 12
    assert plan.classical_generations(2000, 30, 3, 6) == 12
    assert plan.classical_generations(100, 30, 3, 6) == 1


def test_classical_scenario():
    doc = yaml.safe_load(TINY.read_text())
    settings = {**_settings(population=30, elites=3, per_uav=2),
                "mtsp": {"population": 40}, "weights": {"final_point": "auto"}}
    info = {"settings": settings, "runtime": {"final": {"evaluations": 2000}}}
    out = plan.classical_scenario(doc, info)
    assert out["uavs"] == doc["uavs"] and out["regions"] == doc["regions"]
    assert out["planner"]["mtsp"] == {"population": 40}
    final = out["planner"]["final"]
    # 2 UAVs x 2 islands: 120 initial, >= 4 x 26 per generation; 1880 / 104 -> 19
    assert final["operators"] == [] and final["max_generations"] == 19
    assert final["same_result_limit"] == 19 and final["population"] == 30
    assert info["settings"]["final"]["operators"] == ["PFFR", "PTDR", "crossover", "mutation"]
    assert doc["planner"]["final"]["max_generations"] == 20  # inputs untouched


def test_classical_scenario_copy_loads(tmp_path):
    from scenarios.loader import load_scenario

    proposed = make_run(tmp_path, "tiny-standard-s1")
    resolved = load_scenario(TINY).to_dict()["planner"]
    results.write_run_json(proposed, {"status": "done", "settings": resolved,
                                      "runtime": {"final": {"evaluations": 1170}}})
    spec = plan.RunSpec(TINY, "standard", 1, "classical")
    path = plan._write_classical_scenario(spec, proposed, tmp_path / f"{spec.name}.yaml")
    sc = load_scenario(path)
    assert sc.planner.final.operators == ()
    assert sc.planner.final.max_generations == 24 == sc.planner.final.same_result_limit
    assert sc.planner.seed_path == load_scenario(TINY).planner.seed_path


def test_classical_scenario_copy_takes_its_terrain_file_along(tmp_path):
    import numpy as np

    from scenarios.loader import load_scenario

    src = tmp_path / "src"
    (src / "maps").mkdir(parents=True)
    doc = yaml.safe_load(TINY.read_text())
    tiny = load_scenario(TINY)
    rows = round(tiny.roi.height_ft / tiny.roi.cell_ft)
    cols = round(tiny.roi.width_ft / tiny.roi.cell_ft)
    np.save(src / "maps" / "flat.npy", np.full((rows, cols), 100.0))
    doc["terrain"] = {"method": "file", "file": "maps/flat.npy"}
    scenario = src / "flat.yaml"
    scenario.write_text(yaml.safe_dump(doc, sort_keys=False))
    proposed = make_run(tmp_path, "flat-standard-s1")
    results.write_run_json(proposed, {"status": "done", "settings": tiny.to_dict()["planner"],
                                      "runtime": {"final": {"evaluations": 1170}}})
    spec = plan.RunSpec(scenario, "standard", 1, "classical")
    out = tmp_path / "bench"
    out.mkdir()
    path = plan._write_classical_scenario(spec, proposed, out / f"{spec.name}.yaml")
    assert (out / "maps" / "flat.npy").is_file()
    assert load_scenario(path).terrain.file == "maps/flat.npy"


# --------------------------------------------------------------------------- running


def test_plan_matrix_names_and_order():
    specs = plan.plan_matrix([str(TINY)], [1, 2], ["quick"], ablation=True)
    assert [s.name for s in specs] == [
        "tiny-quick-s1", "tiny-standard-s1", "tiny-standard-s1-classical",
        "tiny-quick-s2", "tiny-standard-s2", "tiny-standard-s2-classical"]
    assert specs[0].scenario.is_absolute()
    assert [s.name for s in plan.plan_matrix(["scenarios/tiny.yaml"], [3], ["standard"])] == [
        "tiny-standard-s3"]


class FakeRuns:
    """Stands in for the subprocess: writes a finished run where ``--out`` points."""

    def __init__(self):
        self.calls = []

    def __call__(self, cmd, code):
        assert Path(code, "orchestrator", "__main__.py").is_file()  # the snapshot it runs
        self.calls.append(cmd)
        out = Path(cmd[cmd.index("--out") + 1])
        make_run(out.parent, out.name, evaluations=(300, 1170),
                 settings=load_tiny_settings())
        return 0, ""


def load_tiny_settings():
    from scenarios.loader import load_scenario

    return load_scenario(TINY).to_dict()["planner"]


def test_resume_skips_done_runs(tmp_path, monkeypatch):
    fake = FakeRuns()
    monkeypatch.setattr(plan, "_call", fake)
    out = tmp_path / "bench"
    done = make_run(out, "tiny-quick-s1", wall=12.0)
    partial = make_run(out, "tiny-quick-s2", status="running")
    (partial / "leftover.txt").write_text("old")
    with pytest.raises(FileExistsError, match="--resume"):
        plan.run([str(TINY)], [1, 2], ["quick"], out, log=lambda m: None)
    assert fake.calls == []
    report = plan.run([str(TINY)], [1, 2, 3], ["quick"], out, resume=True, log=lambda m: None)
    ran = [Path(c[c.index("--out") + 1]).name for c in fake.calls]
    assert ran == ["tiny-quick-s2", "tiny-quick-s3"]
    assert not (partial / "leftover.txt").exists()
    cmd = fake.calls[0]
    assert cmd[cmd.index("--budget") + 1] == "quick" and cmd[cmd.index("--seed") + 1] == "2"
    assert "--quiet" in cmd and cmd[cmd.index("--cpus") + 1].isdigit()
    bench = json.loads((partial / plan.BENCH_JSON).read_text())
    assert bench["wall_s"] >= 0 and bench["returncode"] == 0 and bench["variant"] == "proposed"
    walls = {e["name"]: e["wall_s"] for e in report["runs"]}
    assert walls["tiny-quick-s1"] == 12.0  # kept from the first bench.json
    assert json.loads((done / plan.BENCH_JSON).read_text()) == {"wall_s": 12.0}
    assert report["machine"]["cpu_count"] >= 1 and "load_before" in report["machine"]


def test_ablation_runs_classical_without_budget(tmp_path, monkeypatch):
    fake = FakeRuns()
    monkeypatch.setattr(plan, "_call", fake)
    out = tmp_path / "bench"
    report = plan.run([str(TINY)], [1], ["standard"], out, ablation=True, cpus=2,
                      log=lambda m: None)
    assert len(fake.calls) == 2
    classical = fake.calls[1]
    assert "--budget" not in classical
    copy = out / "tiny-standard-s1-classical.yaml"
    assert classical[4] == str(copy)
    final = yaml.safe_load(copy.read_text())["planner"]["final"]
    assert final["operators"] == [] and final["max_generations"] == 24
    assert report["ablation"]["pairs"][0]["evaluations_proposed"] == 1170


def test_failed_run_recorded(tmp_path, monkeypatch):
    monkeypatch.setattr(plan, "_call", lambda cmd, code: (2, "tiny.yaml: 1 problem\n"))
    report = plan.run([str(TINY)], [1], ["quick"], tmp_path / "b", ablation=True,
                      log=lambda m: None)
    names = [e["name"] for e in report["runs"]]
    assert names == ["tiny-quick-s1", "tiny-standard-s1"]  # the classical run was skipped
    e = report["runs"][0]
    assert e["status"] == "missing" and e["returncode"] == 2 and "1 problem" in e["error"]
    assert report["targets"]["tolerances"]["met"] == 0


# --------------------------------------------------------------------------- output


def test_markdown(tmp_path):
    make_run(tmp_path, "tiny-standard-s1", wall=61.26,
             seed={"UAV1": {"forbidden_s": 3.24, "final_error_ft": 640.4,
                            "final_alt_error_ft": 120.6, "dr_visited": 1, "info": 812.4,
                            "min_agl_ft": 310.2}},
             final={"UAV1": {"forbidden_s": 0.0, "final_error_ft": 150.2}})
    make_run(tmp_path, "tiny-standard-s1-classical", final={"UAV1": {"dr_visited": 0}},
             seed={"UAV1": {}})
    make_run(tmp_path, "tiny-quick-s1", status="failed")
    text = plan.markdown(plan.collect(tmp_path))
    lines = text.splitlines()
    runs = lines[:lines.index("")]  # one row per run: team info by stage and the ratios
    assert len(runs) == 2 + 3 and all(line.count("|") == 13 for line in runs)
    proposed = next(line for line in runs if "| standard | 1 | proposed |" in line)
    assert "| 1500 / 1600 / 1800 | 1.12 | 0.45 | 40% | yes | 61 |" in proposed
    assert proposed.endswith("| -600 / -800 |")  # counted twice: UAVs' own sum less the team's
    rest = lines[lines.index("") + 1:]
    table = rest[:rest.index("")]
    assert len(table) == 2 + 1 + 2 + 2  # header, rule, failed run, two runs of UAV1 + team
    assert all(line.count("|") == 14 for line in table)
    row = next(line for line in lines if "| standard | 1 | proposed | UAV1 |" in line)
    assert ("| 3.2 → 0.0 | 0.0 → 0.0 | 640 / 121 → 150 / 20 | 1/2 → 2/2 | 310 → 400 | "
            "812 → 1000 | yes | 61.3 |") in row
    team = next(line for line in lines if "| proposed | team |" in line and "standard" in line)
    assert "1500 → 1800 (× 1.20)" in team
    assert "no: dr_visited" in next(line for line in lines if "classical | UAV1" in line)
    assert "run failed" in next(line for line in table if "| quick |" in line)
    assert "| tiny | 1 | 2000 / 2000 | 1700.0 | 1700.0 | tie | met | missed |" in text
    assert "Proposed higher on 0 of 1 runs; tolerances met: proposed 1, classical 0" in text


def test_main_collect_only_and_markdown(tmp_path, capsys):
    make_run(tmp_path, "tiny-quick-s1", wall=20.0)
    md = tmp_path / "out.md"
    assert plan.main(["--collect-only", "--out", str(tmp_path), "--markdown", str(md)]) == 0
    report = json.loads(capsys.readouterr().out)
    assert [e["name"] for e in report["runs"]] == ["tiny-quick-s1"]
    assert report["ablation"] is None and "load_now" in report["machine"]
    assert md.read_text().startswith("| scenario | budget |")
    assert plan.main(["--collect-only", "--out", str(tmp_path / "nope")]) == 2


def test_cli_knows_the_bench():
    from orchestrator import cli

    assert cli._BENCHES["plan"] == "benchmarks.plan"


def test_time_to_quality_starts_at_the_survey_and_keeps_one_point_per_turn():
    import pandas as pd

    gens = pd.DataFrame({
        "stage": ["seed", "final", "final", "final", "final", "final"],
        "uav_id": ["team", "UAV1", "team", "team", "team", "team"],
        "wall_s": [5.0, 1.0, 2.0, 2.0, 4.5, 7.25],
        "info": [100.0, 50.0, 210.0, 220.0, 230.0, 260.0],
    })
    info = {"created_utc": "2026-12-23T10:00:00+00:00",
            "runtime": {"final": {"started_utc": "2026-12-23T10:01:00.500+00:00"}}}
    points = plan.time_to_quality(gens, info, {"info": 200.0})
    # the survey at the stage's start, then the team rows; one turn's rows share a time
    assert points == [[60.5, 200.0], [62.5, 220.0], [65.0, 230.0], [67.8, 260.0]]
    assert plan.time_to_quality(gens, {"created_utc": info["created_utc"]}, None) is None
    assert plan.time_to_quality(gens[gens["uav_id"] != "team"], info, None) is None
