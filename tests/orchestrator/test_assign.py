"""``uavplan assign`` (orchestrator.assign) and the OR-Tools comparison of the benchmark."""

import json
from pathlib import Path

import numpy as np
import pytest

from orchestrator.assign import assign_command
from planning.assignment.mtsp import MtspGaParams, solve_mtsp
from planning.assignment.problem import MtspProblem

ROOT = Path(__file__).resolve().parents[2]
TINY = ROOT / "scenarios" / "tiny.yaml"


def test_assign_prints_one_json_object(capsys):
    assert assign_command(str(TINY), as_json=True) == 0
    obj = json.loads(capsys.readouterr().out)
    assert [u["uav_id"] for u in obj["uavs"]] == ["UAV1", "UAV2"]
    assert sorted(d for u in obj["uavs"] for d in u["dr_order"]) == ["DR1", "DR2", "DR3", "DR4"]
    assert all(1 <= len(u["dr_order"]) <= 3 for u in obj["uavs"])
    assert obj["cost"] == pytest.approx(
        sum(u["path_length_ft"] + u["turn_cost"] for u in obj["uavs"]))


def test_assign_is_reproducible_and_prints_a_table(capsys):
    assign_command(str(TINY), as_json=True)
    first = capsys.readouterr().out
    assert assign_command(str(TINY), as_json=False) == 0
    table = capsys.readouterr().out
    assert table.splitlines()[0].split()[:3] == ["UAV", "DRs", "order"]
    for u in json.loads(first)["uavs"]:
        assert " ".join(u["dr_order"]) in table
    assign_command(str(TINY), as_json=True)
    assert capsys.readouterr().out == first


def test_assign_reports_an_infeasible_scenario(tmp_path, capsys):
    text = TINY.read_text().replace("max_path_length_ft: 21000", "max_path_length_ft: 3000")
    path = tmp_path / "short.yaml"
    path.write_text(text)
    assert assign_command(str(path), as_json=False) == 2
    err = capsys.readouterr().err
    assert "infeasible assignment" in err and "UAV1 can reach only 0 DRs" in err


def test_assign_reports_a_bad_file(tmp_path, capsys):
    assert assign_command(str(tmp_path / "missing.yaml"), as_json=True) == 2
    assert "cannot read" in capsys.readouterr().err


def test_ga_matches_ortools_on_a_small_instance():
    pytest.importorskip("ortools")
    from benchmarks.mtsp import ortools_routes, rescore

    rng = np.random.default_rng(8)
    coords = rng.uniform(0, 100, size=(21, 2))
    dist = np.linalg.norm(coords[:, None] - coords[None], axis=-1)
    problem = MtspProblem(dist, (0, 0, 0), (0, 0, 0), (2, 2, 2), (10, 10, 10),
                          (np.inf,) * 3, tuple(range(1, 21)), coords)
    ga = solve_mtsp(problem, MtspGaParams(population=30, same_result_limit=20),
                    np.random.default_rng(0))
    ort, _ = rescore(problem, ortools_routes(problem, 1.0))
    assert ga.cost <= ort * 1.01


def test_benchmark_rows_have_the_documented_keys():
    pytest.importorskip("ortools")
    from benchmarks.mtsp import eil51_problem, run

    rows = run(paper_s=0.3, instances=("paper-s2",))
    assert [r["instance"] for r in rows] == ["paper-s2", "paper-s2 alpha=0.1"]
    for row in rows:
        assert {"instance", "ga_cost", "ga_s", "ortools_cost", "gap_pct", "best_known"} <= set(row)
        assert row["best_known"] is None
    assert rows[1]["ga_turn_cost"] <= rows[1]["ortools_turn_cost"] + 1e-6
    eil = eil51_problem(3)
    assert (eil.n_drs, eil.n_uavs, eil.min_drs) == (50, 3, (1, 1, 1))
