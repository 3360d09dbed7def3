"""End-to-end runs on a shrunken tiny.yaml (``small_scenario``, ``tests/conftest.py``), on the
shared 2-CPU Ray."""

import itertools

import numpy as np
import pandas as pd
import pytest

import results
from orchestrator.run import EXIT_OK, run_command
from results.schemas import COMPONENTS, LATER_TABLES, LEDGER_COLUMNS, TABLES

pytestmark = [pytest.mark.ray, pytest.mark.slow]


def _run(scenario, out, cpus):
    args = [str(scenario), "--out", str(out), "--cpus", str(cpus), "--quiet"]
    assert run_command(args) == EXIT_OK
    return out


@pytest.fixture(scope="module")
def run2(small_run):
    """The run on 2 CPUs of ``small_scenario``: the session's shared run (``tests/conftest.py``,
    read only)."""
    return small_run


@pytest.fixture(scope="module")
def survey_run(ray_session, small_scenario, tmp_path_factory):
    out = tmp_path_factory.mktemp("r") / "survey"
    args = [str(small_scenario), "--out", str(out), "--planner", "survey", "--quiet"]
    assert run_command(args) == EXIT_OK
    return out


@pytest.fixture(scope="module")
def run1(ray_session, small_scenario, tmp_path_factory):
    return _run(small_scenario, tmp_path_factory.mktemp("r") / "cpus1", 1)


def test_every_table_with_documented_columns(run2):
    for name, spec in TABLES.items():
        if name in LATER_TABLES:  # written by later commands (test_robustness_command.py)
            continue
        df = results.load(run2, name)
        assert list(df.columns) == spec.schema.names, name
        assert len(df) > 0, name
        raw = pd.read_parquet(run2 / "tables" / name)
        assert set(raw.columns) == set(spec.schema.names)
    info = results.read_run_json(run2)
    assert info["status"] == "done" and info["scenario"]["name"] == "tiny"
    assert (run2 / "scenario.yaml").exists() and (run2 / "checkpoint").is_dir()
    assert not list(run2.rglob("*.tmp"))


def _uav_rows(g: pd.DataFrame) -> pd.DataFrame:
    """The islands' rows (the final stage's team rows aside)."""
    return g[g.uav_id != "team"]


def test_generations_have_no_gaps(run2):
    g = results.load(run2, "generations")
    assert not g.duplicated(["stage", "uav_id", "island", "generation"]).any()
    assert set(g[g.uav_id == "team"].stage) == {"final"}
    g = _uav_rows(g)
    for _, grp in g.groupby(["stage", "uav_id", "island"]):
        assert grp.generation.tolist() == list(range(grp.generation.max() + 1))
    assert set(g.uav_id) == {"UAV1", "UAV2"} and set(g.island) == {0, 1}
    assert g.immigrants.max() == 2  # ring migration of two migrants


def _same_objective(stage: str, generations: np.ndarray, interval: int) -> np.ndarray:
    """Whether each generation after the first was scored on the same objective as the one
    before it: the team-aware final stage gets a new team map at every epoch (SPEC §11) and
    evaluates its population again, so its best may fall across an epoch boundary."""
    if stage != "final":
        return np.ones(len(generations) - 1, dtype=bool)
    return (generations[1:] - 1) % interval != 0


def test_elitism_never_lowers_best_under_fixed_weights(run2, small_scenario):
    # the final stage ranks feasible paths first: its best may lose fitness once, when it
    # becomes feasible (then best_feasible, which is the best's own feasibility there, rises)
    interval = results.read_run_json(run2)["settings"]["islands"]["migration_interval"]
    g = _uav_rows(results.load(run2, "generations"))
    wcols = [c for c in g.columns if c.startswith("w_")]
    for (stage, _, _), grp in g.groupby(["stage", "uav_id", "island"]):
        grp = grp.sort_values("generation")
        same_w = (grp[wcols].diff().abs().sum(axis=1) == 0).to_numpy()[1:]
        same_w = same_w & _same_objective(stage, grp.generation.to_numpy(), interval)
        feasible = grp.best_feasible.to_numpy() if stage == "final" else np.zeros(len(grp))
        keys = list(zip(feasible, grp.best_fitness, strict=True))
        assert all(b >= a for (a, b), same in zip(itertools.pairwise(keys), same_w,
                                                  strict=True) if same), keys


def test_reference_best_never_gets_worse(run2):
    interval = results.read_run_json(run2)["settings"]["islands"]["migration_interval"]
    g = _uav_rows(results.load(run2, "generations"))
    for (stage, _, _), grp in g.groupby(["stage", "uav_id", "island"]):
        grp = grp.sort_values("generation")
        same = _same_objective(stage, grp.generation.to_numpy(), interval)
        keys = list(zip(grp.best_feasible, grp.best_fitness_ref, strict=True))
        assert all(b >= a for (a, b), ok in zip(itertools.pairwise(keys), same, strict=True)
                   if ok), keys


def test_the_teams_information_and_reference_never_fall(run2):
    """SPEC §15: the final stage's team rows, in turn order, never fall in CI or in the
    reference rule's order; the last one is the team the summary reports."""
    g = results.load(run2, "generations")
    t = g[(g.stage == "final") & (g.uav_id == "team")].sort_values("generation")
    assert len(t) >= 2 and t.generation.is_unique
    info = t["info"].to_numpy()
    keys = list(zip(t.best_feasible, t.best_fitness_ref, strict=True))
    assert np.all(np.diff(info) >= -1e-9 * np.abs(info[1:]))
    assert all(b >= a for a, b in itertools.pairwise(keys)), keys
    team = results.load(run2, "summary").query("stage == 'final' and uav_id == 'team'")
    assert team["info"].iloc[0] == pytest.approx(info[-1], rel=1e-9)
    runtime = results.read_run_json(run2)["runtime"]["final"]
    assert runtime["team_turns"] >= 2 and runtime["team_info_mismatch"] < 1e-6 * info[-1]


def test_best_elite_reflown_gives_recorded_components(run2, small_scenario):
    from orchestrator.driver import RunOptions, prepare
    from orchestrator.setups import seed_setups
    from planning.paths.tasks import build_resources, refine_seed_task
    from planning.world.arrays import build_scenario_arrays

    el = results.load(run2, "elites")
    el = el[el.stage == "seed"]
    prep = prepare(RunOptions(small_scenario))
    arrays = build_scenario_arrays(prep.scenario)
    res = build_resources(arrays)
    for s in seed_setups(prep.scenario, prep.table, prep.mtsp, arrays, res.terrain):
        task = refine_seed_task(s.task, res)
        e = el[(el.uav_id == s.uav_id) & (el["rank"] == 0)]
        e = e[e.generation == e.generation.max()].iloc[0]
        ev = task.fly(res, np.asarray(e.genome, dtype=np.float32))
        got = ev.components.as_dict()
        assert [got[c] for c in COMPONENTS] == [e[c] for c in COMPONENTS]


def test_one_cpu_and_two_cpus_give_identical_results(run1, run2):
    for name in ("elites", "assignment"):
        a, b = results.load(run1, name), results.load(run2, name)
        pd.testing.assert_frame_equal(a, b)
    drop = ["wall_s"]
    a = results.load(run1, "generations").drop(columns=drop)
    b = results.load(run2, "generations").drop(columns=drop)
    pd.testing.assert_frame_equal(a, b)
    pd.testing.assert_frame_equal(results.load(run1, "summary"), results.load(run2, "summary"))


def _feasible(rows: pd.DataFrame) -> pd.Series:
    """The reference rule's feasibility (SPEC §5, §7) from summary rows."""
    return ((rows.forbidden_s == 0) & (rows.outside_roi_s == 0) & (rows.final_error_ft <= 200)
            & (rows.final_alt_error_ft <= 100) & (rows.dr_visited == rows.dr_assigned)
            & (rows.min_agl_ft >= 300))


def test_the_plan_is_the_final_stage_with_the_seed_and_the_survey_beside_it(run2):
    paths = results.load(run2, "paths")
    assert set(paths.stage) == {"seed", "survey", "final"}
    summary = results.load(run2, "summary")
    assert set(summary.stage) == {"seed", "survey", "final"}
    assert set(summary[summary.stage == "final"].uav_id) == {"UAV1", "UAV2", "team"}
    ops = results.load(run2, "operators")
    final_ops = set(ops[ops.stage == "final"].operator)
    assert {"crossover", "mutation"} & final_ops and final_ops & {"PFFR", "PTDR", "PTFP", "CALT"}
    assert (ops.improved <= ops.applications).all()
    info = results.read_run_json(run2)
    assert info["result"]["stage"] == "final"
    team = summary[(summary.stage == "final") & (summary.uav_id == "team")].iloc[0]
    assert info["result"]["team_info"] == pytest.approx(team["info"])
    # the final stage starts from the best seed path, so its plan is no worse by the rule
    seed = summary[(summary.stage == "seed") & (summary.uav_id != "team")].set_index("uav_id")
    final = summary[(summary.stage == "final") & (summary.uav_id != "team")].set_index("uav_id")
    assert (final.forbidden_s <= seed.forbidden_s + 1e-9).all() or (
        final.fitness_ref >= seed.fitness_ref).all()


def test_the_final_plan_is_never_below_the_survey_by_the_reference_rule(run2):
    summary = results.load(run2, "summary")
    uavs = summary[summary.uav_id != "team"]
    survey = uavs[uavs.stage == "survey"].set_index("uav_id")
    final = uavs[uavs.stage == "final"].set_index("uav_id")
    for uav in survey.index:
        s_key = (bool(_feasible(survey.loc[[uav]]).iloc[0]), survey.loc[uav, "fitness_ref"])
        f_key = (bool(_feasible(final.loc[[uav]]).iloc[0]), final.loc[uav, "fitness_ref"])
        assert f_key >= s_key, uav
    for stage in ("seed", "survey", "final"):
        rows = summary[summary.stage == stage]
        assert (rows["info"] <= rows.info_bound + 1e-6).all()  # the bound is an upper bound
        assert (rows.over_new_dr_s <= rows.over_dr_s + 1e-9).all()
        assert (rows.over_dr_s <= rows.mission_time_s).all()


def test_the_seconds_ledger_adds_up_per_uav_and_per_dr(run2):
    """SPEC §15: the five classes fill each UAV's mission; the DRs' info is the team CI."""
    summary = results.load(run2, "summary")
    dr = results.load(run2, "dr_ledger")
    paths = results.load(run2, "paths")
    assert set(dr.stage) == set(summary.stage) == {"seed", "survey", "final"}
    for stage, rows in summary.groupby("stage"):
        uavs = rows[rows.uav_id != "team"].set_index("uav_id")
        flown = paths[paths.stage == stage].groupby("uav_id").t_s.agg(lambda t: t.max() - t.min())
        mission = np.maximum(uavs.mission_time_s, flown.loc[uavs.index])
        np.testing.assert_allclose(uavs[list(LEDGER_COLUMNS)].sum(axis=1), mission, atol=1e-6)
        assert (uavs[list(LEDGER_COLUMNS)] >= 0).all().all()
        assert (uavs.ledger_new_dr_s <= uavs.over_new_dr_s + 1e-9).all()  # team map: at most
        team = rows[rows.uav_id == "team"].iloc[0]
        for c in LEDGER_COLUMNS:
            assert team[c] == pytest.approx(uavs[c].sum()), c
        per_dr = dr[dr.stage == stage]
        assert per_dr["info"].sum() == pytest.approx(team["info"], rel=1e-9)
        assert (per_dr["info"] <= per_dr["cap"] * (1 + 1e-9)).all()
        assert per_dr.new_s.sum() == pytest.approx(team.ledger_new_dr_s, abs=1e-6)
        assert (per_dr.new_s <= per_dr.over_s + 1e-9).all()


def test_planner_survey_writes_the_tables_of_a_ga_run(survey_run, run2):
    tables = sorted(p.name for p in (survey_run / "tables").iterdir())
    run_tables = sorted(set(TABLES) - set(LATER_TABLES))  # robustness: a later command's
    assert tables == sorted(p.name for p in (run2 / "tables").iterdir()) == run_tables
    for name, spec in TABLES.items():
        if name in LATER_TABLES:
            continue
        assert list(results.load(survey_run, name).columns) == spec.schema.names, name
    summary = results.load(survey_run, "summary")
    assert set(summary.stage) == {"survey"}
    assert set(results.load(survey_run, "paths").stage) == {"survey"}
    gens = results.load(survey_run, "generations")
    assert set(gens.stage) == {"survey"} and len(gens) == 2 and (gens.generation == 0).all()
    assert len(results.load(survey_run, "operators")) == 0
    info = results.read_run_json(survey_run)
    assert info["planner"] == "survey" and info["result"]["stage"] == "survey"
    # the same survey as the GA run's (the plan depends on the geometry alone)
    ga = results.load(run2, "summary")
    pd.testing.assert_frame_equal(summary.reset_index(drop=True),
                                  ga[ga.stage == "survey"].reset_index(drop=True))
    elite = results.load(survey_run, "elites")
    assert len(elite) == 2 and (elite["rank"] == 0).all()
