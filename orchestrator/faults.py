"""Fault injection for the reliability tests and ``bench faults`` (never set in normal use).

``UAVPLAN_FAULTS`` lists faults as ``kind@stage:epoch`` separated by commas, for instance
``island@seed:1,evaluator@final:0,driver@seed:2``. Each fires once, right after the first UAV
launches that epoch of that stage:

``island``
    ``ray.kill`` the host of the UAV's island 0 (:mod:`orchestrator.island_hosts`): every
    island on it is lost; each UAV with one restores and re-runs its epoch.
``evaluator``
    ``ray.kill`` the first evaluator of the pool (its chunks are retried, it is replaced).
``driver``
    ``SIGKILL`` the driver itself (``uavplan resume`` continues the run); epoch ``e`` means
    after the checkpoint of epoch ``e - 1`` was written.
"""

from __future__ import annotations

import os
import re
import signal
from dataclasses import dataclass

__all__ = ["ENV", "Fault", "Injector", "parse_faults"]

ENV = "UAVPLAN_FAULTS"
_ITEM = re.compile(r"^(island|evaluator|driver)@(seed|final):(\d+)$")


@dataclass
class Fault:
    """One fault to inject."""

    kind: str
    stage: str
    epoch: int
    fired: bool = False


def parse_faults(spec: str) -> list[Fault]:
    """The faults of a ``UAVPLAN_FAULTS`` value (module docstring).

    Raises
    ------
    ValueError
        On an item that is not ``kind@stage:epoch``.
    """
    out = []
    for item in filter(None, (x.strip() for x in spec.split(","))):
        m = _ITEM.match(item)
        if m is None:
            raise ValueError(f"{ENV}: {item!r} is not kind@stage:epoch "
                             "(kind island, evaluator or driver; stage seed or final)")
        out.append(Fault(m.group(1), m.group(2), int(m.group(3))))
    return out


class Injector:
    """Fires the faults (the ``injector`` of :func:`orchestrator.epoch_loop.run_stage`)."""

    def __init__(self, faults: list[Fault]):
        self.faults = faults

    @classmethod
    def from_env(cls) -> Injector | None:
        """The injector ``UAVPLAN_FAULTS`` asks for, or ``None``."""
        spec = os.environ.get(ENV, "")
        return cls(parse_faults(spec)) if spec.strip() else None

    def __call__(self, stage: str, uav, evaluators) -> None:
        """Fire the faults due now: ``uav`` (an ``UavStage``) just launched its epoch."""
        import ray

        for f in self.faults:
            if f.fired or f.stage != stage or f.epoch != uav.epoch:
                continue
            f.fired = True
            if f.kind == "island":
                uav.islands[0].kill()
            elif f.kind == "evaluator" and evaluators.handles:
                ray.kill(evaluators.handles[0], no_restart=True)
            elif f.kind == "driver":
                os.kill(os.getpid(), signal.SIGKILL)
