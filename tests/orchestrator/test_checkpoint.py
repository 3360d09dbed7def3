"""The checkpoint files: sealed, kept two deep, and the resume point's choice of epoch."""

import numpy as np
import pytest

from orchestrator.checkpoint import Checkpoint, CheckpointError, resume_point
from planning.paths import ga
from results.writer import ResultsWriter


def _state(generation):
    rng = np.random.default_rng(generation)
    s = ga.new_state("seed", "U1", 0, rng.normal(size=(4, 3)), (1.0, 0.0), rng)
    s.generation = generation
    return s


def _gen_row(epoch):
    from results.schemas import COMPONENTS, WEIGHTS

    row = {"stage": "seed", "uav_id": "U1", "island": 0, "generation": epoch,
           "best_fitness": 1.0, "mean_fitness": 1.0, "std_fitness": 0.0, "worst_fitness": 1.0,
           "best_fitness_ref": 1.0, "best_feasible": False, "evaluations": 4, "immigrants": 0,
           "wall_s": 0.1}
    row.update({c: 0.0 for c in COMPONENTS})
    row.update({"w_" + w: 1.0 for w in WEIGHTS})
    return row


def test_sealed_files_round_trip_and_damage_is_caught(tmp_path):
    ck = Checkpoint(tmp_path)
    ck.save_prepared({"d": 1}, [1, 2, 3])
    assert ck.load_prepared() == ({"d": 1}, [1, 2, 3])
    path = tmp_path / "checkpoint" / "prepared.ckpt"
    data = path.read_bytes()
    path.write_bytes(data[:-5])  # truncated
    with pytest.raises(CheckpointError, match="damaged"):
        ck.load_prepared()
    path.write_bytes(b"garbage")
    with pytest.raises(CheckpointError, match="not a uavplan checkpoint"):
        ck.load_prepared()
    assert ck.seconds > 0


def test_two_epochs_are_kept_and_states_come_back_equal(tmp_path):
    ck = Checkpoint(tmp_path)
    for e in range(4):
        ck.save_epoch("seed", "U1", e, [_state(e)], stopped=e == 3)
    assert ck.epochs("seed", "U1") == [2, 3]
    got = ck.load_epoch("seed", "U1", 3)
    assert got.epoch == 3 and got.stopped and got.states[0].generation == 3
    np.testing.assert_array_equal(got.states[0].genomes, _state(3).genomes)
    assert got.states[0].rng().random() == _state(3).rng().random()


def test_resume_point_skips_a_damaged_part_and_removes_later_parts(tmp_path):
    ck, writer = Checkpoint(tmp_path), ResultsWriter(tmp_path)
    for e in range(3):
        writer.write("generations", [_gen_row(e)], part=f"e{e:05d}")
        ck.save_epoch("seed", "U1", e, [_state(e)], stopped=False)
    writer.write("generations", [_gen_row(3)], part="e00003")  # written, no checkpoint yet
    parts = sorted((tmp_path / "tables" / "generations").rglob("part-*.parquet"))
    assert [p.name for p in parts][-1] == "part-e00003.parquet"
    # the newest checkpointed epoch's part is torn: fall back one epoch
    torn = parts[2]
    torn.write_bytes(torn.read_bytes()[:40])
    point = resume_point(ck, "seed", "U1")
    assert point.checkpoint.epoch == 1 and point.skipped
    left = sorted(p.name for p in (tmp_path / "tables" / "generations").rglob("part-*.parquet"))
    assert left == ["part-e00000.parquet", "part-e00001.parquet"]
    assert {p.name for p in point.removed} == {"part-e00002.parquet", "part-e00003.parquet"}


def test_resume_point_without_checkpoint_starts_the_stage_afresh(tmp_path):
    ck, writer = Checkpoint(tmp_path), ResultsWriter(tmp_path)
    writer.write("generations", [_gen_row(0)], part="e00000")
    point = resume_point(ck, "seed", "U1")
    assert point.checkpoint is None and len(point.removed) == 1
    assert not list((tmp_path / "tables").rglob("part-*.parquet"))
