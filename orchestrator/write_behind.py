"""A GA stage's table parts and checkpoints, written behind the driver's back (SPEC §8, §16).

The driver of a GA stage is on every epoch's critical path: while it builds rows, encodes
island states and ``fsync``-s files, the next epoch (or the next class's turn) has not
started. :class:`WriteBehind` moves those writes to one thread of their own. They stay in the
order they were handed over — an epoch's table parts before its checkpoint, a turn's team
rows before its UAVs' checkpoints — so what is on disk at any moment is a prefix of what an
uninterrupted driver would have written: a run killed meanwhile resumes from its last
checkpoint exactly as before (:mod:`orchestrator.resume_point`), only later.

A write that fails is raised in the driver at its next hand-over or at :meth:`WriteBehind.drain`,
and nothing handed over after it is written (a checkpoint never follows a lost table part).
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor

__all__ = ["WriteBehind"]


class WriteBehind:
    """One writer thread, fed in order (module docstring).

    Attributes
    ----------
    busy_s : float
        The thread's seconds spent writing (off the driver's critical path).
    """

    def __init__(self):
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="uavplan-writes")
        self._error: BaseException | None = None
        self.busy_s = 0.0

    def submit(self, fn, /, *args, **kwargs) -> None:
        """Hand ``fn(*args, **kwargs)`` to the writer thread (after every earlier write).

        The arguments must not change afterwards (the driver hands over rows and states it
        no longer mutates).

        Raises
        ------
        Exception
            The failure of an earlier write, if there was one (then nothing more is written).
        """
        if self._error is not None:
            raise self._error
        self._pool.submit(self._run, fn, args, kwargs)

    def drain(self) -> None:
        """Wait for every write handed over so far; raise the failed one, if one failed."""
        self._pool.submit(lambda: None).result()  # one thread, in order: a barrier
        if self._error is not None:
            raise self._error

    def __enter__(self) -> WriteBehind:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        """Drain and end the thread; a write's failure is raised unless the block raised.

        When the block raised, what was handed over is still written (it is a consistent
        prefix) and the block's exception is the one that propagates.
        """
        try:
            self.drain()
        except Exception:
            if exc_type is None:
                raise
        finally:
            self._pool.shutdown(wait=True)

    def _run(self, fn, args, kwargs) -> None:
        if self._error is not None:  # never write past a failed write
            return
        t0 = time.perf_counter()
        try:
            fn(*args, **kwargs)
        except BaseException as exc:  # kept for the driver: raised at its next call
            self._error = exc
        finally:
            self.busy_s += time.perf_counter() - t0
