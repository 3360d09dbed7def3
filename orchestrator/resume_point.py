"""Where a resumed run continues: per UAV, the newest usable epoch checkpoint (SPEC §8).

The table writer names part files by epoch and rewrites a part in place, and a UAV's islands
are deterministic given their states, so resuming from epoch ``e`` rewrites parts ``> e``
bit-for-bit: no generation row is missing or doubled. :func:`resume_point` picks, per UAV, the
newest checkpoint (:class:`orchestrator.checkpoint.Checkpoint`) whose epoch's table parts are
all readable and deletes the parts after it; :func:`common_epoch` is the epoch every UAV of a
team-aware stage can resume from, :func:`drop_parts` deletes the parts after it of the rows
that have no checkpoint of their own (the stage's ``team`` rows).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import pyarrow.parquet as pq

from orchestrator.checkpoint import Checkpoint, CheckpointError, CheckpointRefused, EpochCheckpoint

__all__ = ["EPOCH_TABLES", "ResumePoint", "common_epoch", "drop_parts", "resume_point"]

_PART = re.compile(r"^part-(?:.+-)?e(\d{5})\.parquet$")
#: Tables written once per UAV epoch (their part names end in the epoch).
EPOCH_TABLES = ("generations", "elites", "operators")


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


def _usable(ckpt: Checkpoint, stage: str, uav_id: str, parts, at_most: int | None):
    """``(checkpoint or None, skipped)``: the newest usable epoch <= ``at_most``."""
    bad = {e for e, p in parts if not _readable(p)}
    skipped = []
    for epoch in reversed(ckpt.epochs(stage, uav_id)):
        if at_most is not None and epoch > at_most:
            skipped.append(f"e{epoch:05d}: after epoch {at_most}, where every UAV can resume")
            continue
        if any(b <= epoch for b in bad):
            skipped.append(f"e{epoch:05d}: a table part of epoch {min(bad)} is damaged")
            continue
        try:
            return ckpt.load_epoch(stage, uav_id, epoch), skipped
        except CheckpointRefused:
            raise
        except CheckpointError as exc:
            skipped.append(str(exc))
    return None, skipped


def common_epoch(ckpt: Checkpoint, stage: str, uav_ids: list[str],
                 at_most: int | None = None) -> int:
    """The newest epoch (``<= at_most``) from which every UAV of ``stage`` can resume.

    ``-1``: none. A team-aware stage runs its UAVs' epochs in turns, each under the team map
    of the others' kept plans, so its UAVs resume from one epoch together. Nothing is deleted
    here.
    """
    limit = at_most
    while True:
        epochs = []
        for uav_id in uav_ids:
            got, _ = _usable(ckpt, stage, uav_id, _uav_parts(ckpt.run_dir / "tables", stage,
                                                             uav_id), limit)
            epochs.append(-1 if got is None else got.epoch)
        low = min(epochs, default=-1)
        if low == -1 or all(e == low for e in epochs):
            return low
        limit = low  # some UAV is ahead: every UAV back to the others' epoch, or earlier


def drop_parts(ckpt: Checkpoint, stage: str, uav_id: str, after: int) -> list[Path]:
    """Delete the epoch parts of ``stage``/``uav_id`` of epochs after ``after``; those paths.

    A team-aware stage's ``team`` rows (:mod:`orchestrator.teamwork`) have no checkpoint of
    their own: they follow the UAVs' common epoch.
    """
    removed = [p for e, p in _uav_parts(ckpt.run_dir / "tables", stage, uav_id) if e > after]
    for p in removed:
        p.unlink(missing_ok=True)
    return removed


def resume_point(ckpt: Checkpoint, stage: str, uav_id: str,
                 at_most: int | None = None) -> ResumePoint:
    """The newest epoch checkpoint of a UAV whose table parts are intact; tidy the parts.

    A checkpoint of epoch ``e`` is usable when it loads (checksum) and every part of the
    epoch tables up to ``e`` reads; with ``at_most`` (:func:`common_epoch`) it is also no
    later than that. Parts of epochs after the chosen one are deleted (the resumed run writes
    them again). Without a usable checkpoint every part of the UAV's stage is deleted and the
    stage starts afresh for it.
    """
    parts = _uav_parts(ckpt.run_dir / "tables", stage, uav_id)
    chosen, skipped = _usable(ckpt, stage, uav_id, parts, at_most)
    last = chosen.epoch if chosen is not None else -1
    removed = [p for e, p in parts if e > last]
    for p in removed:
        p.unlink(missing_ok=True)
    return ResumePoint(chosen, removed, skipped)
