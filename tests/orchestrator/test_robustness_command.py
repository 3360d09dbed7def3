"""``uavplan robustness`` end to end on a small tiny.yaml in wind, on the shared 2-CPU Ray."""

import numpy as np
import pytest
import yaml

import results
from orchestrator.robustness import robustness_command
from orchestrator.run import EXIT_BAD_INPUT, EXIT_OK, run_command
from orchestrator.run_plan import load_plan
from planning.objective.evaluator import Evaluator
from results.schemas import TABLES
from scenarios import small_tiny

pytestmark = [pytest.mark.ray, pytest.mark.slow]
WIND = {"east_fps": 12.0, "north_fps": -4.0, "gusts": "light", "seed": 2}


@pytest.fixture(scope="module")
def windy_run(ray_session, tmp_path_factory):
    # a final stage of 6 generations of 8 (not tiny.yaml's 20 of 16): what is checked below is
    # how the plan, whatever its GA budget, is flown and scored in wind
    path = small_tiny(tmp_path_factory.mktemp("scn") / "windy.yaml", final_generations=6)
    data = yaml.safe_load(path.read_text())
    data["wind"] = WIND
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    out = tmp_path_factory.mktemp("r") / "windy"
    assert run_command([str(path), "--out", str(out), "--cpus", "2", "--quiet"]) == EXIT_OK
    return out


def test_the_plan_is_flown_in_the_mean_wind(windy_run):
    paths = results.load(windy_run, "paths")
    np.testing.assert_allclose(paths["wind_east_fps"], 12.0, rtol=1e-12)
    np.testing.assert_allclose(paths["wind_north_fps"], -4.0, rtol=1e-12)
    assert (np.abs(paths["ground_speed_fps"] - paths["airspeed_fps"]) > 1.0).mean() > 0.5
    # the final plan, decoded from the checkpoint, re-flies into the paths table exactly
    plan = load_plan(windy_run)
    ev = Evaluator(plan.arrays)
    for task, cmd in zip(plan.tasks, plan.commands, strict=True):
        tr = ev.fly(task, cmd)
        p = paths[(paths.stage == "final") & (paths.uav_id == task.uav_id)]
        np.testing.assert_array_equal(tr["east_ft"], p["east_ft"].to_numpy())
        np.testing.assert_array_equal(tr["air_course_rad"], p["air_course_rad"].to_numpy())


def test_robustness_writes_its_table_and_is_reproducible(windy_run, capsys):
    assert robustness_command([str(windy_run), "--draws", "6", "--cpus", "2", "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "6 draws, light gusts" in printed and "team" in printed
    first = results.load(windy_run, "robustness")
    assert list(first.columns) == TABLES["robustness"].schema.names
    assert sorted(first.uav_id) == ["UAV1", "UAV2", "team"]
    assert (first.gusts == "light").all() and (first.draws == 6).all()
    assert (first.wind_east_fps == 12.0).all() and (first.plan_wind_north_fps == -4.0).all()
    for col in ("share_ok", "share_fr_free", "share_final_ok", "share_dr_visited",
                "share_agl_ok"):
        assert first[col].between(0.0, 1.0).all()
    team = first[first.uav_id == "team"].iloc[0]
    uavs = first[first.uav_id != "team"]
    assert team.share_ok <= uavs.share_ok.min() and team.fr_clearance_min_ft == (
        uavs.fr_clearance_min_ft.min())
    # again on one evaluator: the same study, the same figures, its rows replaced
    assert robustness_command([str(windy_run), "--draws", "6", "--cpus", "1", "--quiet"]) == 0
    again = results.load(windy_run, "robustness")
    assert len(again) == 3
    cols = [c for c in again.columns if c != "wall_s"]
    assert again[cols].equals(first[cols])
    # each mission ended at its final point's pass (or at its mission time): how often, how
    # early; flown on to the mission time, none ends early and it is a study of its own
    assert (first.ends == "final point").all() and first.share_early.between(0.0, 1.0).all()
    assert (first.early_s_max >= 0.0).all() and (first.early_s_max < 60.0).all()
    assert robustness_command([str(windy_run), "--draws", "6", "--cpus", "2", "--quiet",
                               "--to-mission-end"]) == 0
    both = results.load(windy_run, "robustness")
    on = both[both.ends == "mission time"]
    assert len(on) == 3 and (on.share_early == 0.0).all() and (on.early_s_max == 0.0).all()
    assert len(both) == 6
    # a mission ended at its pass ended within the tolerances; one not ended is flown as before
    ended = first.set_index("uav_id").share_final_ok
    assert (ended >= on.set_index("uav_id").share_final_ok.reindex(ended.index)).all()


def test_a_plan_in_another_wind_is_another_study(windy_run):
    args = [str(windy_run), "--draws", "4", "--gusts", "moderate", "--wind", "0", "0",
            "--cpus", "2", "--quiet"]
    assert robustness_command(args) == EXIT_OK
    rob = results.load(windy_run, "robustness")
    other = rob[(rob.gusts == "moderate") & (rob.wind_east_fps == 0.0)]
    assert len(other) == 3 and (other.plan_wind_east_fps == 12.0).all()


def test_report_shows_the_robustness_table(windy_run):
    from results.report import build_report

    page = build_report(windy_run, windy_run / "report").read_text()
    assert 'class="robustness"' in page and 'data-uav="team"' in page
    assert "Robustness in gusts" in page


def test_bad_input_exits_2(windy_run, tmp_path, capsys):
    assert robustness_command([str(tmp_path), "--quiet"]) == EXIT_BAD_INPUT
    assert "not a run directory" in capsys.readouterr().err
    assert robustness_command([str(windy_run), "--draws", "0"]) == EXIT_BAD_INPUT
    assert "--draws: must be >= 1" in capsys.readouterr().err
    assert robustness_command([str(windy_run), "--wind", "80", "0"]) == EXIT_BAD_INPUT
    assert "--wind: must be finite and slower than 55" in capsys.readouterr().err
