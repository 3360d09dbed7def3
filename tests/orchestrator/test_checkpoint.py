"""The checkpoint files: plain data, sealed, kept two deep, the resume point's choice of epoch,
and planted checkpoints that would run a command if unpickled: refused, nothing run."""

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from planted import PLANTS

from orchestrator.checkpoint import Checkpoint, CheckpointError, CheckpointRefused
from orchestrator.resume import resume_command
from orchestrator.resume_point import common_epoch, resume_point
from orchestrator.run import EXIT_BAD_INPUT
from planning.ga import engine as ga
from results.writer import ResultsWriter
from scenarios import shipped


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
    manifest = tmp_path / "checkpoint" / "prepared.json"
    arrays = tmp_path / "checkpoint" / "prepared.npz"
    assert json.loads(manifest.read_text())["manifest"]["format"] == "uavplan-checkpoint 2"
    good_arrays, good_manifest = arrays.read_bytes(), manifest.read_bytes()
    arrays.write_bytes(good_arrays[:-5])  # truncated
    with pytest.raises(CheckpointError, match="damaged") as info:
        ck.load_prepared()
    assert not isinstance(info.value, CheckpointRefused)
    arrays.write_bytes(good_arrays)
    manifest.write_bytes(good_manifest.replace(b"[1,2,3]", b"[1,2,4]"))  # one digit changed
    with pytest.raises(CheckpointError, match="damaged"):
        ck.load_prepared()
    manifest.write_bytes(b"garbage")
    with pytest.raises(CheckpointError, match="not a uavplan checkpoint"):
        ck.load_prepared()
    arrays.unlink()
    manifest.write_bytes(good_manifest)
    with pytest.raises(CheckpointError, match=r"prepared\.npz: missing"):
        ck.load_prepared()
    assert ck.seconds > 0


def test_two_epochs_are_kept_and_states_come_back_equal(tmp_path):
    ck = Checkpoint(tmp_path)
    for e in range(4):
        ck.save_epoch("seed", "U1", e, [_state(e)], stopped=e == 3)
    assert ck.epochs("seed", "U1") == [2, 3]
    assert sorted(p.name for p in (tmp_path / "checkpoint" / "seed" / "U1").iterdir()) == [
        "e00002.json", "e00002.npz", "e00003.json", "e00003.npz"]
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


# --------------------------------------------------------------------------- planted files


def _resumable_run(tmp_path: Path) -> Path:
    """A killed run's directory as ``uavplan resume`` checks it (no GA needed to refuse)."""
    run = tmp_path / "run"
    ck = Checkpoint(run)
    ck.save_prepared({"distances": np.zeros((2, 2))}, {"cost": 1.0})
    for e in (1, 2):
        ck.save_epoch("final", "UAV1", e, [_state(e)], stopped=False)
    scenario = shipped("tiny").read_bytes()
    (run / "scenario.yaml").write_bytes(scenario)
    (run / "run.json").write_text(json.dumps({
        "scenario": {"sha256": hashlib.sha256(scenario).hexdigest(), "source": None},
        "settings": {}, "status": "running", "seed": 1, "created_utc": "now", "budget": None}))
    return run


@pytest.mark.parametrize("plant", sorted(PLANTS))
def test_resume_refuses_a_planted_checkpoint_and_runs_nothing(tmp_path, plant, monkeypatch,
                                                              capsys):
    import orchestrator.resume

    def never(*args, **kwargs):
        raise AssertionError("resume went on past its checks")

    monkeypatch.setattr(orchestrator.resume, "execute_and_report", never)
    monkeypatch.setattr(orchestrator.resume, "_prepare", never)
    run = _resumable_run(tmp_path)
    marker = tmp_path / "ran"
    PLANTS[plant](run / "checkpoint" / "final" / "UAV1", marker)
    before = (run / "run.json").read_bytes()
    assert resume_command([str(run), "--quiet"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "nothing was resumed" in err and "Traceback" not in err
    assert ("pickle checkpoint" if plant == "pickle_checkpoint" else "refused") in err
    assert not marker.exists()
    assert (run / "run.json").read_bytes() == before
    if plant != "pickle_checkpoint":  # the driver's own reading refuses it too
        with pytest.raises(CheckpointRefused):
            resume_point(Checkpoint(run), "final", "UAV1")
        assert not marker.exists()


def test_audit_passes_over_damage_but_not_over_refusals(tmp_path):
    run = _resumable_run(tmp_path)
    ck = Checkpoint(run)
    assert ck.audit() == []
    torn = run / "checkpoint" / "final" / "UAV1" / "e00002.npz"
    torn.write_bytes(torn.read_bytes()[:30])
    (run / "checkpoint" / ".prepared.json.0123.tmp").write_bytes(b"half a write")
    damaged = ck.audit()
    assert len(damaged) == 1 and "e00002.json: damaged" in damaged[0]
    point = resume_point(ck, "final", "UAV1")  # falls back one epoch
    assert point.checkpoint.epoch == 1 and point.skipped


def test_uavs_in_step_resume_from_one_epoch(tmp_path):
    ck = Checkpoint(tmp_path)
    for uav, epochs in (("U1", (0, 1, 2, 3)), ("U2", (0, 1, 2))):
        for e in epochs:
            ck.save_epoch("final", uav, e, [_state(e)], stopped=False)
    assert ck.epochs("final", "U1") == [2, 3] and ck.epochs("final", "U2") == [1, 2]
    assert common_epoch(ck, "final", ["U1", "U2"]) == 2
    point = resume_point(ck, "final", "U1", at_most=2)
    assert point.checkpoint.epoch == 2 and "after epoch 2" in point.skipped[0]
    torn = tmp_path / "checkpoint" / "final" / "U2" / "e00002.npz"
    torn.write_bytes(torn.read_bytes()[:30])  # U2 can only go back to 1, U1 keeps 2 and 3
    assert common_epoch(ck, "final", ["U1", "U2"]) == -1  # the stage starts afresh
