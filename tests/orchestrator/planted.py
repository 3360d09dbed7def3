"""Checkpoints planted in a run directory, each of which would run a command if unpickled.

``PLANTS[name](uav_folder, marker)`` writes one into ``uav_folder`` (a
``checkpoint/<stage>/<uav_id>/`` folder) as epoch 3, its payload a ``touch marker``: an old
pickle checkpoint with a valid SHA-256, and sealed plain-data manifests whose arrays are object
arrays (declared as such, or as floats) or whose type is ``posix.system``. The seals hold: the
author of a run directory can always compute them.
"""

import hashlib
import io
import json
import os
import pickle
from pathlib import Path

import numpy as np

from orchestrator.checkpoint import FORMAT
from orchestrator.plaindata import write_pools

__all__ = ["PLANTS"]


class _Payload:
    """Unpickling this runs ``touch marker``."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return os.system, (f"touch {self.marker}",)


def _plant_sealed(name: Path, value, pools: list, npz: bytes | None = None) -> None:
    """A manifest whose seal holds, as its author can always make it."""
    body = json.dumps({"format": FORMAT, "pools": pools, "value": value},
                      separators=(",", ":")).encode()
    arrays = write_pools([]) if npz is None else npz
    seal = hashlib.sha256(body + arrays).hexdigest().encode()
    name.parent.mkdir(parents=True, exist_ok=True)
    name.with_suffix(".npz").write_bytes(arrays)
    name.with_suffix(".json").write_bytes(b'{"seal":"' + seal + b'","manifest":' + body + b"}")


def _object_npz(marker: Path) -> bytes:
    payload = np.empty(1, dtype=object)
    payload[0] = _Payload(marker)
    buf = io.BytesIO()
    np.savez(buf, p0=payload)
    return buf.getvalue()


def _old_pickle(path: Path, marker: Path) -> None:
    payload = pickle.dumps(_Payload(marker))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"uavplan-checkpoint 1\n" + hashlib.sha256(payload).hexdigest().encode()
                     + b"\n" + payload)


PLANTS = {
    "pickle_checkpoint": lambda d, m: _old_pickle(d / "e00003.ckpt", m),
    "object_array": lambda d, m: _plant_sealed(d / "e00003", {"array": [0, 0, [1]]}, ["|O"],
                                               _object_npz(m)),
    "object_array_declared_float": lambda d, m: _plant_sealed(
        d / "e00003", {"array": [0, 0, [1]]}, ["<f8"], _object_npz(m)),
    "foreign_type": lambda d, m: _plant_sealed(
        d / "e00003", {"object": "posix.system", "fields": {"command": f"touch {m}"}}, []),
}
