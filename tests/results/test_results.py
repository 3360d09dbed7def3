import json
import os

import numpy as np
import pandas as pd
import pyarrow as pa
import pytest

import results
from results.schemas import COMPONENTS, TABLES, WEIGHTS, file_schema
from results.writer import ResultsWriter, to_arrow


def _gen_rows(stage, uav, island, generations):
    rows = []
    for g in generations:
        row = {"stage": stage, "uav_id": uav, "island": island, "generation": g,
               "best_fitness": float(g), "mean_fitness": 0.5, "std_fitness": 0.1,
               "worst_fitness": -1.0, "best_fitness_ref": float(g), "best_feasible": g > 1,
               "evaluations": 10 * g, "immigrants": 0, "wall_s": 0.1 * g}
        row.update({c: 1.0 for c in COMPONENTS})
        row.update({"w_" + w: 1.0 for w in WEIGHTS})
        rows.append(row)
    return rows


def test_partitioned_write_and_load(tmp_path):
    w = ResultsWriter(tmp_path)
    rows = _gen_rows("seed", "UAV1", 0, [0, 1]) + _gen_rows("seed", "UAV 2", 1, [0])
    w.write("generations", rows, part="e00000")
    w.write("generations", _gen_rows("seed", "UAV1", 0, [2, 3]), part="e00001")
    files = sorted(p.relative_to(tmp_path).as_posix() for p in w.existing_parts("generations"))
    assert files == [
        "tables/generations/stage=seed/uav_id=UAV%202/part-e00000.parquet",
        "tables/generations/stage=seed/uav_id=UAV1/part-e00000.parquet",
        "tables/generations/stage=seed/uav_id=UAV1/part-e00001.parquet",
    ]
    df = results.load(tmp_path, "generations")
    assert list(df.columns) == TABLES["generations"].schema.names
    assert len(df) == 5
    assert set(df.uav_id) == {"UAV1", "UAV 2"}
    assert df[df.uav_id == "UAV1"].generation.tolist() == [0, 1, 2, 3]
    assert df[df.uav_id == "UAV1"].best_feasible.tolist() == [False, False, True, True]
    # plain pandas works too (partition columns come back as categoricals)
    raw = pd.read_parquet(tmp_path / "tables" / "generations")
    assert len(raw) == 5 and set(raw.columns) == set(df.columns)


def test_rewriting_a_part_replaces_it(tmp_path):
    w = ResultsWriter(tmp_path)
    w.write("generations", _gen_rows("seed", "U", 0, [0]), part="e00000")
    w.write("generations", _gen_rows("seed", "U", 0, [0]), part="e00000")
    assert len(results.load(tmp_path, "generations")) == 1


def test_no_temp_files_left_and_hidden_temps_ignored(tmp_path):
    w = ResultsWriter(tmp_path)
    w.write("summary", [{"stage": "final", "uav_id": "team", "info": 1.0, "dr_visited": 1,
                         "dr_assigned": 1, "forbidden_s": 0.0, "outside_roi_s": 0.0,
                         "final_error_ft": 2.0, "final_alt_error_ft": 1.0, "min_agl_ft": 300.0,
                         "energy_ft_lbf": 3.0, "path_length_ft": 4.0, "mission_time_s": 5.0,
                         "fitness_ref": 6.0}], part="0")
    folder = tmp_path / "tables" / "summary" / "stage=final"
    assert [p.name for p in folder.iterdir()] == ["part-0.parquet"]
    (folder / ".part-1.parquet.abc.tmp").write_bytes(b"garbage")  # a crash mid-write
    assert len(results.load(tmp_path, "summary")) == 1
    assert len(pd.read_parquet(folder)) == 1


def test_elites_genome_float32_roundtrip(tmp_path):
    genome = np.array([0.1, 1 / 3, 1e6 + 0.5], dtype=np.float32)
    row = {"stage": "seed", "uav_id": "U", "island": 0, "generation": 0, "rank": 0,
           "fitness": 1.0, "genome": genome}
    row.update({c: 0.0 for c in COMPONENTS})
    ResultsWriter(tmp_path).write("elites", [row], part="e0")
    back = np.asarray(results.load(tmp_path, "elites").genome[0], dtype=np.float32)
    np.testing.assert_array_equal(back, genome)


def test_schema_errors():
    with pytest.raises(KeyError):
        results.load("/nonexistent", "nope")
    with pytest.raises(KeyError):
        to_arrow("summary", [{"uav_id": "x", "bogus": 1}])
    with pytest.raises(FileNotFoundError):
        results.load("/nonexistent", "summary")


def test_file_schema_drops_partitions():
    assert "stage" not in file_schema("generations").names
    assert "uav_id" not in file_schema("paths").names
    assert "stage" not in file_schema("paths").names and "stage" not in file_schema("summary").names
    assert "stage" not in file_schema("operators").names
    assert file_schema("distances") == TABLES["distances"].schema
    assert isinstance(TABLES["elites"].schema.field("genome").type, pa.ListType)


def test_run_json_roundtrip(tmp_path):
    info = {"status": "running", "seed": np.int64(3), "x": float("inf"), "p": tmp_path}
    path = results.write_run_json(tmp_path, info)
    assert path.name == "run.json"
    back = results.read_run_json(tmp_path)
    assert back == {"status": "running", "seed": 3, "x": None, "p": str(tmp_path)}
    json.loads(path.read_text())
    assert [p for p in os.listdir(tmp_path) if p.endswith(".tmp")] == []
