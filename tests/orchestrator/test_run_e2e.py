"""End-to-end runs on a shrunken tiny.yaml, on the shared 2-CPU Ray."""

import itertools

import numpy as np
import pandas as pd
import pytest

import results
from orchestrator.run import EXIT_OK, run_command
from results.schemas import COMPONENTS, LATER_TABLES, TABLES
from scenarios import small_tiny

pytestmark = [pytest.mark.ray, pytest.mark.slow]


@pytest.fixture(scope="module")
def small_scenario(tmp_path_factory):
    return small_tiny(tmp_path_factory.mktemp("scn") / "small.yaml")


def _run(scenario, out, cpus):
    args = [str(scenario), "--out", str(out), "--cpus", str(cpus), "--quiet"]
    assert run_command(args) == EXIT_OK
    return out


@pytest.fixture(scope="module")
def run2(ray_session, small_scenario, tmp_path_factory):
    return _run(small_scenario, tmp_path_factory.mktemp("r") / "cpus2", 2)


@pytest.fixture(scope="module")
def run1(ray_session, small_scenario, tmp_path_factory):
    return _run(small_scenario, tmp_path_factory.mktemp("r") / "cpus1", 1)


def test_every_table_with_documented_columns(run2):
    for name, spec in TABLES.items():
        if name in LATER_TABLES:  # written by later commands (tests/orchestrator/test_robustness)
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


def test_generations_have_no_gaps(run2):
    g = results.load(run2, "generations")
    assert not g.duplicated(["stage", "uav_id", "island", "generation"]).any()
    for _, grp in g.groupby(["stage", "uav_id", "island"]):
        assert grp.generation.tolist() == list(range(grp.generation.max() + 1))
    assert set(g.uav_id) == {"UAV1", "UAV2"} and set(g.island) == {0, 1}
    assert g.immigrants.max() == 2  # ring migration of two migrants


def test_elitism_never_lowers_best_under_fixed_weights(run2):
    # the final stage ranks feasible paths first: its best may lose fitness once, when it
    # becomes feasible (then best_feasible, which is the best's own feasibility there, rises)
    g = results.load(run2, "generations")
    wcols = [c for c in g.columns if c.startswith("w_")]
    for (stage, _, _), grp in g.groupby(["stage", "uav_id", "island"]):
        grp = grp.sort_values("generation")
        same_w = (grp[wcols].diff().abs().sum(axis=1) == 0).to_numpy()[1:]
        feasible = grp.best_feasible.to_numpy() if stage == "final" else np.zeros(len(grp))
        keys = list(zip(feasible, grp.best_fitness, strict=True))
        assert all(b >= a for (a, b), same in zip(itertools.pairwise(keys), same_w,
                                                  strict=True) if same), keys


def test_reference_best_never_gets_worse(run2):
    g = results.load(run2, "generations")
    for _, grp in g.groupby(["stage", "uav_id", "island"]):
        keys = list(zip(grp.best_feasible, grp.best_fitness_ref, strict=True))
        assert all(b >= a for a, b in itertools.pairwise(keys)), keys


def test_best_elite_reflown_gives_recorded_components(run2, small_scenario):
    from orchestrator.driver import RunOptions, _seed_setups, prepare
    from planning.paths.tasks import build_resources, refine_seed_task
    from planning.world.arrays import build_scenario_arrays

    el = results.load(run2, "elites")
    el = el[el.stage == "seed"]
    prep = prepare(RunOptions(small_scenario))
    arrays = build_scenario_arrays(prep.scenario)
    res = build_resources(arrays)
    for s in _seed_setups(prep.scenario, prep.table, prep.mtsp, arrays, res.terrain):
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


def test_the_plan_is_the_final_stage_with_the_seed_beside_it(run2):
    paths = results.load(run2, "paths")
    assert set(paths.stage) == {"seed", "final"}
    summary = results.load(run2, "summary")
    assert set(summary.stage) == {"seed", "final"}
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
