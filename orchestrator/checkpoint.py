"""A run's checkpoint: what a killed run needs to continue as if it had never stopped (SPEC §8).

Everything lives under ``RUN_DIR/checkpoint/``, each file written atomically (temporary name,
``fsync``, rename) and sealed with the SHA-256 of its contents, so a torn or truncated file is
recognised and never loaded:

``prepared.ckpt``
    The distance table and the mTSP result (the run's first, island-free step).
``<stage>/setups.ckpt``
    What the stage's setups were built from that a resume cannot recompute without the
    evaluators (the seed stage: each UAV's re-aimed seed task).
``<stage>/<uav_id>/e<NNNNN>.ckpt``
    The UAV's island states after epoch ``NNNNN`` and its migration — the start of the next
    epoch — with the stopping state. Written *after* the epoch's table parts (``part-e<NNNNN>``),
    so a checkpoint never announces rows that are not on disk; the newest two are kept.
``<stage>/done.ckpt``
    The stage's result: each UAV's best path (the reference rule) and its runtime figures.

The table writer names part files by epoch and rewrites a part in place, and a UAV's islands
are deterministic given their states, so resuming from epoch ``e`` rewrites parts ``> e``
bit-for-bit: no generation row is missing or doubled. :func:`resume_point` picks, per UAV, the
newest checkpoint whose epoch's table parts are all readable and deletes the parts after it.

Checkpoints are pickles: load them only from run directories you made (``uavplan resume``
refuses a directory whose ``run.json`` is not a uavplan run's).
"""

from __future__ import annotations

import hashlib
import pickle
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq

from results.writer import atomic_write_bytes

__all__ = ["CHECKPOINT_DIR", "KEEP_EPOCHS", "Checkpoint", "CheckpointError", "ResumePoint",
           "resume_point"]

CHECKPOINT_DIR = "checkpoint"
#: Epoch checkpoints kept per UAV and stage: the newest, and one to fall back on when the
#: newest epoch's table parts are damaged.
KEEP_EPOCHS = 2
_MAGIC = b"uavplan-checkpoint 1\n"
_EPOCH = re.compile(r"^e(\d{5})\.ckpt$")
_PART = re.compile(r"^part-(?:.+-)?e(\d{5})\.parquet$")
#: Tables written once per UAV epoch (their part names end in the epoch).
EPOCH_TABLES = ("generations", "elites", "operators")


class CheckpointError(RuntimeError):
    """A checkpoint file is missing, damaged or not a uavplan checkpoint."""


def _seal(obj: Any) -> bytes:
    payload = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    return _MAGIC + hashlib.sha256(payload).hexdigest().encode() + b"\n" + payload


def _unseal(path: Path) -> Any:
    data = path.read_bytes()
    head = len(_MAGIC) + 65
    if not data.startswith(_MAGIC) or len(data) < head:
        raise CheckpointError(f"{path}: not a uavplan checkpoint")
    digest, payload = data[len(_MAGIC):head - 1].decode(), data[head:]
    if hashlib.sha256(payload).hexdigest() != digest:
        raise CheckpointError(f"{path}: damaged (checksum mismatch)")
    return pickle.loads(payload)  # our own file, checksum verified


@dataclass
class EpochCheckpoint:
    """One UAV's islands at the start of an epoch.

    Attributes
    ----------
    epoch : int
        The epoch that was completed (its table parts are on disk).
    states : list of planning.paths.ga.IslandState
        The islands' states after that epoch's migration.
    stopped : bool
        Whether the UAV met its stopping rule (no further epoch).
    """

    epoch: int
    states: list
    stopped: bool


class Checkpoint:
    """Reads and writes a run directory's checkpoint (module docstring).

    Parameters
    ----------
    run_dir : path-like
        The run directory.
    """

    def __init__(self, run_dir):
        self.run_dir = Path(run_dir)
        self.root = self.run_dir / CHECKPOINT_DIR
        self.seconds = 0.0  # time spent writing (the cost of checkpointing)

    # -- generic sealed files
    def _write(self, path: Path, obj: Any) -> None:
        import time

        t0 = time.perf_counter()
        atomic_write_bytes(path, _seal(obj))
        self.seconds += time.perf_counter() - t0

    def _read(self, path: Path) -> Any:
        if not path.is_file():
            raise CheckpointError(f"{path}: missing")
        return _unseal(path)

    # -- run level
    def save_prepared(self, table, mtsp) -> None:
        """The distance table and the mTSP result."""
        self._write(self.root / "prepared.ckpt", {"table": table, "mtsp": mtsp})

    def load_prepared(self) -> tuple[Any, Any]:
        """``(table, mtsp)`` (raises :class:`CheckpointError`)."""
        d = self._read(self.root / "prepared.ckpt")
        return d["table"], d["mtsp"]

    # -- stage level
    def save_setups(self, stage: str, data: Any) -> None:
        """What ``stage``'s setups were built from (module docstring)."""
        self._write(self.root / stage / "setups.ckpt", data)

    def load_setups(self, stage: str) -> Any | None:
        """The saved setups data of ``stage``, or ``None``."""
        try:
            return self._read(self.root / stage / "setups.ckpt")
        except CheckpointError:
            return None

    def save_done(self, stage: str, best: dict, runtime: dict) -> None:
        """``stage`` finished: each UAV's best path and the stage's runtime figures."""
        self._write(self.root / stage / "done.ckpt", {"best": best, "runtime": runtime})

    def load_done(self, stage: str) -> tuple[dict, dict] | None:
        """``(best, runtime)`` of a finished stage, or ``None``."""
        try:
            d = self._read(self.root / stage / "done.ckpt")
        except CheckpointError:
            return None
        return d["best"], d["runtime"]

    # -- UAV epochs
    def _uav_dir(self, stage: str, uav_id: str) -> Path:
        return self.root / stage / uav_id

    def save_epoch(self, stage: str, uav_id: str, epoch: int, states: list,
                   stopped: bool) -> None:
        """The UAV's island states after ``epoch`` (its parts already written)."""
        folder = self._uav_dir(stage, uav_id)
        self._write(folder / f"e{epoch:05d}.ckpt", EpochCheckpoint(epoch, list(states), stopped))
        for old in self.epochs(stage, uav_id)[:-KEEP_EPOCHS]:
            (folder / f"e{old:05d}.ckpt").unlink(missing_ok=True)

    def epochs(self, stage: str, uav_id: str) -> list[int]:
        """Epochs with a checkpoint file for the UAV, oldest first."""
        folder = self._uav_dir(stage, uav_id)
        if not folder.is_dir():
            return []
        return sorted(int(m.group(1)) for p in folder.iterdir() if (m := _EPOCH.match(p.name)))

    def load_epoch(self, stage: str, uav_id: str, epoch: int) -> EpochCheckpoint:
        """One epoch checkpoint (raises :class:`CheckpointError`)."""
        return self._read(self._uav_dir(stage, uav_id) / f"e{epoch:05d}.ckpt")

    def uavs(self, stage: str) -> list[str]:
        """UAVs with epoch checkpoints in ``stage``."""
        folder = self.root / stage
        return sorted(p.name for p in folder.iterdir() if p.is_dir()) if folder.is_dir() else []


@dataclass
class ResumePoint:
    """Where one UAV of one stage continues.

    Attributes
    ----------
    checkpoint : EpochCheckpoint or None
        The newest usable epoch checkpoint (``None``: start the stage afresh).
    removed : list of pathlib.Path
        Table parts of later epochs that were deleted (they will be written again).
    skipped : list of str
        Why newer checkpoints were not used.
    """

    checkpoint: EpochCheckpoint | None
    removed: list
    skipped: list


def _uav_parts(tables_dir: Path, stage: str, uav_id: str) -> list[tuple[int, Path]]:
    """``(epoch, path)`` of every epoch part of ``stage``/``uav_id`` in the epoch tables."""
    from urllib.parse import quote

    out = []
    s, u = quote(stage, safe=""), quote(uav_id, safe="")
    for table in EPOCH_TABLES:
        base = tables_dir / table / f"stage={s}"
        folder = base / f"uav_id={u}" if table != "operators" else base
        if not folder.is_dir():
            continue
        for p in folder.glob("part-*.parquet"):
            m = _PART.match(p.name)
            if m is None or (table == "operators" and not p.name.startswith(f"part-{uav_id}-e")):
                continue
            out.append((int(m.group(1)), p))
    return out


def _readable(path: Path) -> bool:
    try:
        pq.read_metadata(path)
        return True
    except Exception:  # any reading error: a damaged part
        return False


def resume_point(ckpt: Checkpoint, stage: str, uav_id: str) -> ResumePoint:
    """The newest epoch checkpoint of a UAV whose table parts are intact; tidy the parts.

    A checkpoint of epoch ``e`` is usable when it loads (checksum) and every part of the
    epoch tables up to ``e`` reads; parts of epochs after the chosen one are deleted (the
    resumed run writes them again). Without a usable checkpoint every part of the UAV's stage
    is deleted and the stage starts afresh for it.
    """
    parts = _uav_parts(ckpt.run_dir / "tables", stage, uav_id)
    bad = {e for e, p in parts if not _readable(p)}
    chosen, skipped = None, []
    for epoch in reversed(ckpt.epochs(stage, uav_id)):
        if any(b <= epoch for b in bad):
            skipped.append(f"e{epoch:05d}: a table part of epoch {min(bad)} is damaged")
            continue
        try:
            chosen = ckpt.load_epoch(stage, uav_id, epoch)
            break
        except CheckpointError as exc:
            skipped.append(str(exc))
    last = chosen.epoch if chosen is not None else -1
    removed = [p for e, p in parts if e > last]
    for p in removed:
        p.unlink(missing_ok=True)
    return ResumePoint(chosen, removed, skipped)
