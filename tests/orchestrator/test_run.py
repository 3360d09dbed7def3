import io

import numpy as np
import pytest
import yaml

from orchestrator import budget, driver, progress
from orchestrator.run import EXIT_BAD_INPUT, add_run_arguments, run_command
from scenarios.loader import load_scenario

TINY = "scenarios/tiny.yaml"


def test_budget_presets():
    sc = load_scenario(TINY)
    q = budget.apply_budget(sc, "quick", seed=7)
    assert q.planner.seed == 7
    assert q.planner.seed_path.population == 16  # the file's 16 is below the cap of 20
    assert q.planner.seed_path.max_generations == 20
    assert q.planner.mtsp.max_generations == 300
    p = budget.apply_budget(sc, "paper")
    assert p.planner.seed_path.population == 50 and p.planner.seed_path.max_generations == 100
    assert budget.apply_budget(sc, None) == sc
    assert q.sha256 == sc.sha256
    with pytest.raises(ValueError, match="unknown budget"):
        budget.apply_budget(sc, "huge")


def test_a_budget_keeps_dependent_counts_valid(tmp_path):
    data = yaml.safe_load(open(TINY).read())
    data["planner"]["seed_path"].update(population=60, max_generations=100)
    data["planner"]["final"].update(population=60, max_generations=100)
    data["planner"]["islands"].update(per_uav=3, topology="full", migrants=12,
                                      migration_interval=30)
    data["planner"]["weights"]["adapt_every"] = 50
    path = tmp_path / "big.yaml"
    path.write_text(yaml.safe_dump(data))
    sc = load_scenario(path)  # valid as written
    q = budget.apply_budget(sc, "quick").planner  # population 20, 20 generations
    assert q.seed_path.population == 20 and q.final.max_generations == 20
    # 2 senders x 8 migrants = 16 <= 20 - 3; adaptation and migration still happen
    assert q.islands.migrants == 8 and q.islands.immigrants == 16
    assert q.islands.migration_interval == 5 and q.weights.adapt_every == 20
    p = budget.apply_budget(sc, "paper").planner  # population 50: 12 x 2 = 24 fits
    assert p.islands.migrants == 12 and p.weights.adapt_every == 50


def test_islands_count_their_immigrants():
    from planning.world.scenario import IslandSettings

    assert IslandSettings(per_uav=1, migrants=5).immigrants == 0
    assert IslandSettings(per_uav=4, migrants=5, topology="ring").immigrants == 5
    assert IslandSettings(per_uav=4, migrants=5, topology="full").immigrants == 15


def test_counts_that_do_nothing_are_fine_when_switched_off():
    from planning.world.scenario import (
        FinalSettings,
        IslandSettings,
        PlannerSettings,
        ScenarioError,
        SeedPathSettings,
        WeightSettings,
    )

    short, long = SeedPathSettings(max_generations=4), FinalSettings(max_generations=30)
    # adapts and migrates in the longer stage only: valid
    PlannerSettings(seed_path=short, final=long, weights=WeightSettings(adapt_every=30),
                    islands=IslandSettings(migration_interval=10))
    # no migrants: the interval only sets the epochs (and checkpoints)
    PlannerSettings(seed_path=short, islands=IslandSettings(migrants=0, migration_interval=500))
    PlannerSettings(islands=IslandSettings(per_uav=1, migrants=100))
    with pytest.raises(ScenarioError) as info:
        PlannerSettings(seed_path=short, final=FinalSettings(max_generations=4, population=4,
                                                             elites=3),
                        weights=WeightSettings(adapt_every=5),
                        islands=IslandSettings(migrants=2, migration_interval=4))
    assert [p.split(":")[0] for p in info.value.problems] == [
        "islands.migrants", "weights.adapt_every", "islands.migration_interval"]


def test_streams_are_fixed_and_distinct():
    a = driver.stage_streams(3, 1, 2, 2)
    b = driver.stage_streams(3, 1, 2, 2)
    draws = [[g.random() for g in row] for row in a]
    assert draws == [[g.random() for g in row] for row in b]
    flat = [x for row in draws for x in row]
    assert len(set(flat)) == 4
    assert driver.stage_streams(3, 2, 2, 2)[0][0].random() != draws[0][0]


def test_topologies():
    assert driver.migration_sources("ring", 3) == [[2], [0], [1]]
    assert driver.migration_sources("full", 3) == [[1, 2], [0, 2], [0, 1]]
    assert driver.migration_sources("ring", 1) == [[]]
    with pytest.raises(ValueError):
        driver.migration_sources("star", 3)


def test_progress_log_and_tty():
    out = io.StringIO()
    p = progress.Progress(out, tty=False)
    rows = [{"uav_id": "U1", "island": 0, "generation": 5, "max_generations": 10,
             "best_fitness_ref": 1.5, "best_feasible": False, "info": 812.4,
             "forbidden_s": 3.0, "final_error_ft": 640.2, "dr_visited": 2, "dr_assigned": 3,
             "stopped": False},
            {"uav_id": "U1", "island": 1, "generation": 5, "max_generations": 10,
             "best_fitness_ref": 0.5, "best_feasible": True, "info": 700.0,
             "forbidden_s": 0.0, "final_error_ft": 90.0, "dr_visited": 3, "dr_assigned": 3,
             "stopped": True}]
    p.epoch("seed", rows, 12.0, 30.0)
    text = out.getvalue()
    assert ("seed U1 island 0 generation 5/10 ref 1.5 infeasible: info 812, 3.0 s in FRs, "
            "end 640 ft, DRs 2/3") in text and "12.0 eval/s" in text
    assert "island 1 generation 5/10 ref 0.5 feasible" in text and "stopped" in text
    out = io.StringIO()
    p = progress.Progress(out, tty=True)
    p.epoch("seed", rows, 12.0, 30.0)
    p.close()
    # the terminal line shows the UAV's reference best: the feasible island, not the higher
    assert out.getvalue().startswith("\r\x1b[2Kseed: U1 g5/10 0.5 info 700 FR 0s end 90ft DR 3/3")
    assert out.getvalue().endswith("\n")
    assert progress.format_duration(3725) == "1:02:05"
    assert progress.format_duration(float("nan")) == "--"


def test_the_summary_line_shows_the_seconds_ledger_shares():
    out = io.StringIO()
    row = {"uav_id": "team", "info": 900.0, "info_bound": 1800.0, "dr_visited": 3,
           "dr_assigned": 3, "forbidden_s": 0.0, "outside_roi_s": 0.0, "final_error_ft": 50.0,
           "final_alt_error_ft": 10.0, "min_agl_ft": 320.0, "fitness_ref": 0.5,
           "ledger_new_dr_s": 24.0, "ledger_reimaged_dr_s": 22.0, "ledger_turn_s": 18.0,
           "ledger_transit_s": 20.0, "ledger_other_s": 16.0}
    progress.Progress(out, tty=False).summary("survey", [row, {**row, "ledger_new_dr_s": np.nan}])
    first, second = out.getvalue().splitlines()
    assert first.endswith("; seconds: new DR 24% · re-imaged 22% · turns 18% · transit 20% · "
                          "other 16%")
    assert "seconds:" not in second  # no ledger, no shares


def test_arguments():
    import argparse

    p = argparse.ArgumentParser()
    add_run_arguments(p)
    ns = p.parse_args([TINY, "--budget", "quick", "--cpus", "2", "--seed", "4"])
    assert (ns.budget, ns.cpus, ns.seed, ns.address) == ("quick", 2, 4, None)


def test_invalid_scenario_exits_2_before_ray_and_writes_nothing(tmp_path, monkeypatch, capsys):
    data = yaml.safe_load(open(TINY))
    data["uavs"][0]["min_drs"] = 5
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(data))

    def no_ray(*a, **k):
        raise AssertionError("Ray must not start for a bad scenario")

    monkeypatch.setattr(driver.RaySession, "__enter__", no_ray)
    out = tmp_path / "run"
    assert run_command([str(bad), "--out", str(out)]) == EXIT_BAD_INPUT
    assert not out.exists()
    assert "min_drs" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml"]


def test_existing_run_dir_exits_2(tmp_path):
    (tmp_path / "run.json").write_text("{}")
    assert run_command([TINY, "--out", str(tmp_path)]) == EXIT_BAD_INPUT


def test_bad_cpus_exits_2(tmp_path):
    assert run_command([TINY, "--out", str(tmp_path / "x"), "--cpus", "0"]) == EXIT_BAD_INPUT
    assert not (tmp_path / "x").exists()


def test_numpy_only_in_planning():
    import subprocess
    import sys

    code = ("import sys, planning.ga.engine, planning.paths.seed_path; "
            "sys.exit(1 if 'ray' in sys.modules else 0)")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0
    assert np.__name__ == "numpy"


def test_a_run_directory_is_claimed_by_one_run_only(tmp_path):
    from types import SimpleNamespace

    from orchestrator.rundir import create_run_dir, default_run_dir

    prep = SimpleNamespace(options=SimpleNamespace(out=str(tmp_path / "r")),
                           scenario=SimpleNamespace(name="tiny"))
    assert create_run_dir(prep) == tmp_path / "r"
    with pytest.raises(FileExistsError, match="is in use: another run is writing there"):
        create_run_dir(prep)  # a second run on the same --out, before run.json exists
    names = {default_run_dir(prep.scenario).name for _ in range(20)}
    assert len(names) == 20  # same second, different folders
