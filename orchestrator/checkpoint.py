"""A run's checkpoint: what a killed run needs to continue as if it had never stopped (SPEC §8).

Everything lives under ``RUN_DIR/checkpoint/``. A checkpoint is plain data only — loading one
never runs code, whoever wrote it: each is a pair of files, ``NAME.npz`` (the arrays, read
with ``allow_pickle=False``) and ``NAME.json`` (the manifest: every other value, and the type
of every object, named from the allow-list :data:`CHECKPOINT_TYPES`), written by the codec of
:mod:`orchestrator.plaindata`. The ``.npz`` is written first and the ``.json`` last, each
atomically (temporary name, ``fsync``, rename); the manifest is sealed with the SHA-256 of its
own text and the ``.npz``'s bytes, so a torn, truncated or mismatched pair is recognised and
never used. ``NAME``:

``prepared``
    The distance table and the mTSP result (the run's first, island-free step).
``<stage>/setups``
    What the stage's setups were built from that a resume cannot recompute without the
    evaluators (the seed stage: each UAV's re-aimed seed task).
``<stage>/<uav_id>/e<NNNNN>``
    The UAV's island states after epoch ``NNNNN`` and its migration — the start of the next
    epoch — with the stopping state. Written *after* the epoch's table parts (``part-e<NNNNN>``),
    so a checkpoint never announces rows that are not on disk; the newest two are kept.
``<stage>/done``
    The stage's result: each UAV's best path (the reference rule) and its runtime figures.

Which epoch checkpoint a resumed run continues from, and the table parts after it that go, is
:mod:`orchestrator.resume_point`.

A damaged checkpoint (:class:`CheckpointError`) is passed over for an older one; one whose
seal holds but whose content is not plain data of the allow-list — or a pickle checkpoint
(``*.ckpt``) of earlier versions — is refused (:class:`CheckpointRefused`): ``uavplan resume``
checks every file of the checkpoint (:meth:`Checkpoint.audit`) before anything runs.
"""

from __future__ import annotations

import hashlib
import json
import re
import threading
import time
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

from orchestrator.plaindata import (
    PlainDataError,
    TypeRegistry,
    decode,
    encode,
    pool_dtypes,
    read_pools,
    write_pools,
)
from results.writer import atomic_write_bytes

if TYPE_CHECKING:
    from planning.assignment.distances import DistanceTable
    from planning.assignment.mtsp import MtspResult
    from planning.paths.tasks import SeedPathTask

__all__ = ["CHECKPOINT_DIR", "KEEP_EPOCHS", "Checkpoint", "CheckpointError", "CheckpointRefused",
           "EpochCheckpoint", "checkpoint_types"]

CHECKPOINT_DIR = "checkpoint"
#: Epoch checkpoints kept per UAV and stage: the newest, and one to fall back on when the
#: newest epoch's table parts are damaged.
KEEP_EPOCHS = 2
FORMAT = "uavplan-checkpoint 2"
_EPOCH = re.compile(r"^e(\d{5})\.json$")
# the manifest file: {"seal":"<64 hex>","manifest":<the manifest's JSON text>}
_HEAD, _MID = b'{"seal":"', b'","manifest":'
_BODY = len(_HEAD) + 64 + len(_MID)


class CheckpointError(RuntimeError):
    """A checkpoint file is missing, damaged or not a uavplan checkpoint."""


class CheckpointRefused(CheckpointError):
    """A checkpoint's seal holds but its content is not plain data of the allow-list.

    Never a damage: someone wrote it so (or it is a pickle checkpoint of an earlier version).
    Nothing in it is used.
    """


def _seal(body: bytes, arrays: bytes) -> str:
    return hashlib.sha256(body + arrays).hexdigest()


@dataclass
class EpochCheckpoint:
    """One UAV's islands at the start of an epoch.

    Attributes
    ----------
    epoch : int
        The epoch that was completed (its table parts are on disk).
    states : list of planning.ga.engine.IslandState
        The islands' states after that epoch's migration.
    stopped : bool
        Whether the UAV met its stopping rule (no further epoch).

    Raises
    ------
    ValueError
        If ``epoch`` is not a count, ``states`` not a non-empty list of island states or
        ``stopped`` not a bool.
    """

    epoch: int
    states: list
    stopped: bool

    def __post_init__(self):
        from planning.ga.engine import IslandState

        if type(self.epoch) is not int or self.epoch < 0:
            raise ValueError(f"epoch must be an int >= 0, got {self.epoch!r}")
        if not (isinstance(self.states, list) and self.states
                and all(isinstance(s, IslandState) for s in self.states)):
            raise ValueError("states must be a non-empty list of IslandState")
        if type(self.stopped) is not bool:
            raise ValueError(f"stopped must be a bool, got {self.stopped!r}")


@cache
def checkpoint_types() -> TypeRegistry:
    """The allow-list: every class a checkpoint may hold (a new kind of state adds its class).

    Checkpoints hold the prepared step (distances, mTSP), the seed stage's re-aimed tasks, the
    islands' states (with the final stage's per-individual flight summaries) and each stage's
    result; anything else in a manifest is refused.
    """
    from planning.assignment.distances import DistanceTable
    from planning.assignment.mtsp import GenerationStats, MtspResult, UavAssignment
    from planning.ga.engine import IslandState
    from planning.objective.task import Tolerances, UavTask
    from planning.objective.weights import Weights
    from planning.paths.final.summary import FlightSummary
    from planning.paths.seed_path import SeedLayout
    from planning.paths.tasks import SeedPathTask

    types = TypeRegistry([
        EpochCheckpoint, IslandState, Weights, FlightSummary,  # epochs
        DistanceTable, MtspResult, UavAssignment, GenerationStats,  # prepared
        SeedPathTask, SeedLayout, UavTask, Tolerances,  # the seed stage's setups
    ])
    types.alias("planning.paths.ga.IslandState", IslandState)  # before planning/ga/ [12/14]
    return types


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
        self._lock = threading.Lock()  # writes may run on a write-behind thread

    def add_seconds(self, dt: float) -> None:
        """Count ``dt`` seconds of checkpointing (from any thread)."""
        with self._lock:
            self.seconds += dt

    # -- generic sealed files
    def _write(self, name: Path, obj: object) -> None:
        """Write ``obj`` as ``name.npz`` and then ``name.json`` (module docstring)."""
        t0 = time.perf_counter()
        tree, pools = encode(obj, checkpoint_types())
        arrays = write_pools(pools)
        body = json.dumps({"format": FORMAT, "pools": pool_dtypes(pools), "value": tree},
                          separators=(",", ":"), allow_nan=False).encode()
        manifest = _HEAD + _seal(body, arrays).encode() + _MID + body + b"}"
        atomic_write_bytes(name.with_suffix(".npz"), arrays)
        atomic_write_bytes(name.with_suffix(".json"), manifest)
        self.add_seconds(time.perf_counter() - t0)

    def _read(self, name: Path, keys: tuple[str, ...] = ()) -> Any:
        """The value of checkpoint ``name`` (raises :class:`CheckpointError`).

        With ``keys`` the value must be a dict holding them (else it is refused). Typed as
        ``json.loads`` is: the value is whatever plain data of the allow-list the file holds,
        and each ``load_*`` method says what its file holds.
        """
        path = name.with_suffix(".json")
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            raise CheckpointError(f"{path}: missing") from None
        if not (data.startswith(_HEAD) and data[_BODY - len(_MID):_BODY] == _MID
                and data.endswith(b"}")):
            raise CheckpointError(f"{path}: not a uavplan checkpoint")
        seal, body = data[len(_HEAD):_BODY - len(_MID)].decode("ascii", "replace"), \
            data[_BODY:-1]
        try:
            arrays = name.with_suffix(".npz").read_bytes()
        except FileNotFoundError:
            raise CheckpointError(f"{name.with_suffix('.npz')}: missing") from None
        if _seal(body, arrays) != seal:
            raise CheckpointError(f"{path}: damaged (checksum mismatch with its .npz)")
        try:  # sealed: whoever wrote it meant it; from here a problem is a refusal
            manifest = json.loads(body)
            if type(manifest) is not dict or manifest.get("format") != FORMAT:
                raise PlainDataError(f"not a {FORMAT!r} manifest")
            value = decode(manifest.get("value"), read_pools(arrays, manifest.get("pools")),
                           checkpoint_types())
            if keys and not (type(value) is dict and all(k in value for k in keys)):
                raise PlainDataError(f"not a mapping of {', '.join(keys)}")
            return value
        except (PlainDataError, ValueError, RecursionError) as exc:
            raise CheckpointRefused(f"{path}: refused, not plain checkpoint data ({exc})") \
                from None

    def audit(self) -> list[str]:
        """Load every checkpoint file once; the damaged ones (resume passes over them).

        Raises
        ------
        CheckpointRefused
            At a pickle checkpoint of an earlier version (``*.ckpt``), or a file whose content
            is refused (:meth:`_read`). Nothing of it is used.
        """
        if not self.root.is_dir():
            return []
        old = sorted(self.root.rglob("*.ckpt"))
        if old:
            raise CheckpointRefused(
                f"{old[0]}: a pickle checkpoint (uavplan before checkpoint format 2); it is "
                "never loaded, loading a pickle can run code: start the run again")
        damaged = []
        for path in sorted(self.root.rglob("*.json")):
            if path.name.startswith("."):
                continue  # a temporary file of an interrupted write
            try:
                self._read(path.with_suffix(""))
            except CheckpointRefused:
                raise
            except CheckpointError as exc:
                damaged.append(str(exc))
        return damaged

    # -- run level
    def save_prepared(self, table: DistanceTable, mtsp: MtspResult) -> None:
        """The distance table and the mTSP result."""
        self._write(self.root / "prepared", {"table": table, "mtsp": mtsp})

    def load_prepared(self) -> tuple[DistanceTable, MtspResult]:
        """``(table, mtsp)`` (raises :class:`CheckpointError`)."""
        d = self._read(self.root / "prepared", ("table", "mtsp"))
        return d["table"], d["mtsp"]

    # -- stage level
    def save_setups(self, stage: str, data: list[SeedPathTask]) -> None:
        """What ``stage``'s setups were built from (module docstring)."""
        self._write(self.root / stage / "setups", data)

    def load_setups(self, stage: str) -> list[SeedPathTask] | None:
        """The saved setups data of ``stage``, or ``None`` (missing or damaged).

        Raises
        ------
        CheckpointRefused
            If the file's content is refused.
        """
        try:
            return self._read(self.root / stage / "setups")
        except CheckpointRefused:
            raise
        except CheckpointError:
            return None

    def save_done(self, stage: str, best: dict, runtime: dict) -> None:
        """``stage`` finished: each UAV's best path and the stage's runtime figures."""
        self._write(self.root / stage / "done", {"best": best, "runtime": runtime})

    def load_done(self, stage: str) -> tuple[dict, dict] | None:
        """``(best, runtime)`` of a finished stage, or ``None`` (missing or damaged).

        Raises
        ------
        CheckpointRefused
            If the file's content is refused.
        """
        try:
            d = self._read(self.root / stage / "done", ("best", "runtime"))
        except CheckpointRefused:
            raise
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
        self._write(folder / f"e{epoch:05d}", EpochCheckpoint(epoch, list(states), stopped))
        for old in self.epochs(stage, uav_id)[:-KEEP_EPOCHS]:
            for suffix in (".json", ".npz"):  # the manifest first: no pair is left half
                (folder / f"e{old:05d}{suffix}").unlink(missing_ok=True)

    def save_team(self, stage: str, epoch: int, team: dict) -> None:
        """A team-aware stage's team kept after ``epoch`` (:mod:`orchestrator.teamwork`)."""
        folder = self.root / stage / "team"
        folder.mkdir(parents=True, exist_ok=True)
        self._write(folder / f"e{epoch:05d}", team)  # every epoch kept (genomes only): a
        # UAV that stopped early takes the team's resume point back to its last epoch

    def load_team(self, stage: str, epoch: int) -> dict | None:
        """The accepted team saved after ``epoch``, or ``None`` (missing or damaged).

        Raises
        ------
        CheckpointRefused
            A sealed file that is not plain data (as :meth:`load_epoch`).
        """
        try:
            return self._read(self.root / stage / "team" / f"e{epoch:05d}",
                              ("members", "picks"))
        except CheckpointRefused:
            raise
        except CheckpointError:
            return None

    def epochs(self, stage: str, uav_id: str) -> list[int]:
        """Epochs with a checkpoint manifest for the UAV, oldest first."""
        folder = self._uav_dir(stage, uav_id)
        if not folder.is_dir():
            return []
        return sorted(int(m.group(1)) for p in folder.iterdir() if (m := _EPOCH.match(p.name)))

    def load_epoch(self, stage: str, uav_id: str, epoch: int) -> EpochCheckpoint:
        """One epoch checkpoint (raises :class:`CheckpointError`)."""
        got = self._read(self._uav_dir(stage, uav_id) / f"e{epoch:05d}")
        if not isinstance(got, EpochCheckpoint):
            raise CheckpointRefused(f"{self._uav_dir(stage, uav_id)}/e{epoch:05d}.json: "
                                    f"holds a {type(got).__name__}, not an epoch checkpoint")
        return got

    def uavs(self, stage: str) -> list[str]:
        """UAVs with epoch checkpoints in ``stage``."""
        folder = self.root / stage
        return sorted(p.name for p in folder.iterdir() if p.is_dir()) if folder.is_dir() else []
