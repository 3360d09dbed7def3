"""Surviving what clusters do: dead island and evaluator actors, lost nodes (SPEC §8).

Two layers, and a start that does not wait for every evaluator:

- **Start.** A run asks for one evaluator per CPU of the cluster and goes on as soon as one
  has warmed up; the others join the pool when they start (:meth:`EvaluatorSet.start`). On
  a cluster shared with other jobs, each of which asked for every CPU, no job then waits for
  a CPU another job holds while that one waits for its own.

- **Evaluators.** An island's :class:`~workers.evaluator.PoolClient` sends a chunk whose
  evaluator died to a live one, so a batch never fails while one evaluator is left. The
  islands report the dead ones with each epoch; :class:`EvaluatorSet` starts replacements
  (warming each up in the background — on a cluster that lost a node there may be no CPU
  for one, and the run goes on with fewer) and hands the islands the new pool once a
  replacement is ready.
- **Islands.** If anything of a UAV's epoch fails — an island's epoch, its migration, the
  checkpoint read — the driver restores every island of that UAV from the states it holds
  for the start of the epoch (the last checkpoint), in a fresh actor where the old one died,
  and runs the epoch again. Islands are deterministic given their states, so the repeated
  epoch is the one an uninterrupted run would have run, and its table rows are written once
  (only a completed epoch is written). A UAV whose epoch fails :data:`MAX_RETRIES` times in a
  row stops the run (``uavplan resume`` can continue it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from workers.evaluator import actor_id

if TYPE_CHECKING:
    from ray import ObjectRef
    from ray.actor import ActorHandle

    from results.runinfo import JsonValue
    from workers.evaluator import Evaluator

__all__ = ["MAX_RETRIES", "EvaluatorSet", "FaultLog", "get_owned", "is_fault", "owned",
           "retry_lost"]

#: Consecutive failed attempts of one UAV epoch before the run gives up.
MAX_RETRIES = 3


def owned(value):
    """``value`` with every array in the process's own memory (a deep copy).

    What ``ray.get`` returns reads numpy arrays in place from the node's shared object store.
    The driver keeps results (island states, re-flown paths) long after their references
    went, while other jobs on the node allocate in the same store; under the load test
    (four jobs on two CPUs) a re-flown path's small arrays changed under the driver in three
    runs of eight. Results the driver keeps are copied out while their reference lives.
    """
    import copy

    return copy.deepcopy(value)


def get_owned(ref):
    """``ray.get(ref)``, copied into the process's own memory (:func:`owned`)."""
    import ray

    return owned(ray.get(ref))


def retry_lost(todo, launch, recover) -> dict:
    """Run remote calls, again for those whose actor was lost; ``{key: result}``.

    ``launch(key)`` starts the call for ``key`` and returns its ref; after an attempt in
    which some calls failed with a fault (:func:`is_fault`), ``recover(failed_keys)`` repairs
    what they ran on and only those are launched again, up to :data:`MAX_RETRIES` times.
    Every other error, or a fault on the last attempt, is raised. Results are the process's
    own (:func:`owned`).
    """
    done, todo = {}, list(todo)
    for attempt in range(MAX_RETRIES + 1):
        refs = {k: launch(k) for k in todo}
        failed = []
        for k, ref in refs.items():
            try:
                done[k] = get_owned(ref)
            except Exception as exc:
                if not is_fault(exc) or attempt == MAX_RETRIES:
                    raise
                failed.append(k)
        if not failed:
            break
        recover(failed)
        todo = failed
    return done


def is_fault(exc: BaseException) -> bool:
    """Whether ``exc`` is a lost actor, worker, node or object (not a bug in a task)."""
    from ray import exceptions as rx

    lost = (rx.RayActorError, rx.WorkerCrashedError, rx.ObjectLostError, rx.NodeDiedError)
    if isinstance(exc, lost):
        return True
    if isinstance(exc, rx.RayTaskError):
        cause = getattr(exc, "cause", None)
        if isinstance(cause, lost):
            return True
        return isinstance(cause, RuntimeError) and "every evaluator" in str(cause)
    return False


@dataclass
class FaultLog:
    """What went wrong and what was done about it (``run.json``'s ``faults``)."""

    events: list = field(default_factory=list)

    def add(self, kind: str, **details: JsonValue) -> None:
        """Record one event (``kind``: ``epoch_retried``, ``evaluator_replaced``...)."""
        from results.runinfo import utc_now

        self.events.append({"event": kind, "utc": utc_now(), **details})

    def count(self, kind: str) -> int:
        """How many events of ``kind``."""
        return sum(e["event"] == kind for e in self.events)


class EvaluatorSet:
    """The driver's evaluator actors and their replacements.

    Parameters
    ----------
    handles : list
        The running evaluator actors.
    make : callable
        ``make() -> (handle, warm-up ref)``: start one replacement.
    pool_client : callable
        ``pool_client(handles) -> PoolClient``.
    """

    def __init__(self, handles: list, make, pool_client):
        self.handles = list(handles)
        self._make = make
        self._pool_client = pool_client
        # (handle, warm-up ref: the seconds it took)
        self._starting: list[tuple[ActorHandle[Evaluator], ObjectRef[float]]] = []
        self._dead: set[str] = set()
        self._late: set[str] = set()  # first evaluators still waiting for a CPU
        self.warm_up_s: list[float] = []

    @classmethod
    def start(cls, n: int, make, pool_client) -> EvaluatorSet:
        """Start ``n`` evaluators (``make() -> (handle, warm-up ref)``), none ready yet.

        :meth:`wait_for_one` waits for the first; the others join the pool when they have
        warmed up (:meth:`ready`, as replacements do). On a cluster that other jobs share some
        may wait for a CPU: jobs that each asked for every CPU of the cluster then never wait
        on each other half-started, each going on with what it got.
        """
        out = cls([], make, pool_client)
        out._starting = [make() for _ in range(n)]
        out._late = {actor_id(h) for h, _ in out._starting}
        return out

    def wait_for_one(self, log: FaultLog | None = None) -> None:
        """Wait until at least one evaluator has warmed up (take in all that have).

        Raises
        ------
        RuntimeError
            If every evaluator failed to start.
        """
        self.ready(log, wait_s=math.inf)
        if not self.handles:
            raise RuntimeError("no evaluator could be started")

    def kill(self) -> None:
        """End every evaluator, those still starting included."""
        import ray

        for h in [*self.handles, *(h for h, _ in self._starting)]:
            ray.kill(h)
        self.handles, self._starting = [], []

    def client(self):
        """A pool client over the live evaluators."""
        return self._pool_client(self.handles)

    def replace(self, dead_ids, log: FaultLog | None = None) -> None:
        """Drop the evaluators with ids ``dead_ids`` and start one replacement for each."""
        new = [i for i in dead_ids if i not in self._dead]
        for i in new:
            self._dead.add(i)
            self.handles = [h for h in self.handles if actor_id(h) != i]
            self._starting.append(self._make())
            if log is not None:
                log.add("evaluator_lost", actor=i)

    def check(self, log: FaultLog | None = None, timeout_s: float = 60.0) -> None:
        """Ping every evaluator; replace the dead; wait for a replacement if none is left.

        A busy evaluator answers after its current batches (a timeout counts as alive).
        """
        import ray
        from ray.exceptions import GetTimeoutError, RayActorError

        dead = []
        for h, ref in [(h, h.ping.remote()) for h in self.handles]:
            try:
                ray.get(ref, timeout=timeout_s)
            except GetTimeoutError:
                pass
            except RayActorError:
                dead.append(actor_id(h))
        self.replace(dead, log)
        if not self.handles:
            self.ready(log, wait_s=max(timeout_s, 300.0))
        if not self.handles:
            raise RuntimeError("every evaluator died and none could be started again")

    def ready(self, log: FaultLog | None = None, wait_s: float = 0.0) -> bool:
        """Take in the replacements that finished warming up; whether the pool changed.

        With ``wait_s`` > 0, wait up to that long for the first one.
        """
        import ray

        if not self._starting:
            return False
        refs = [r for _, r in self._starting]
        timeout = None if wait_s == math.inf else wait_s
        while True:
            done, _ = ray.wait(refs, num_returns=1 if wait_s > 0 else len(refs),
                               timeout=timeout)
            if wait_s > 0:
                done, _ = ray.wait(refs, num_returns=len(refs), timeout=0)
            changed = self._take(done, log)
            if changed or wait_s != math.inf or not self._starting:
                return changed
            refs = [r for _, r in self._starting]  # only failures so far: wait on

    def _take(self, done, log) -> bool:
        import ray

        changed = False
        for h, r in list(self._starting):
            if r not in done:
                continue
            self._starting.remove((h, r))
            i = actor_id(h)
            late = i in self._late
            self._late.discard(i)
            try:
                self.warm_up_s.append(float(ray.get(r)))
            except Exception as exc:  # a replacement that failed: drop it
                if log is not None:
                    log.add("evaluator_start_failed" if late else "evaluator_replacement_failed",
                            error=repr(exc))
                continue
            self.handles.append(h)
            changed = True
            if log is not None and not late:
                log.add("evaluator_replaced", actor=i)
        return changed

    def spread(self, keys, call, log: FaultLog | None = None) -> dict:
        """Run ``call(handle, key)`` for every key, one call at a time per evaluator.

        A call starts on the first free evaluator, and evaluators still warming up join as
        they come (a run goes on after the first: :meth:`start`), so the per-UAV work of the
        survey and the route search uses every CPU, not the one evaluator ready at the start.
        A call lost with its evaluator (:func:`is_fault`) is checked (:meth:`check`) and run
        again on a live one, up to :data:`MAX_RETRIES` times per key; any other error is
        raised. Results, ``{key: result}``, are the process's own (:func:`owned`); they do not
        depend on which evaluator ran them (the calls are deterministic).
        """
        import ray

        todo, tries, done = list(keys), {}, {}
        busy: dict = {}  # call ref -> (key, evaluator id)
        while todo or busy:
            self.ready(log)
            taken = {i for _, i in busy.values()}
            for h in [h for h in self.handles if actor_id(h) not in taken]:
                if not todo:
                    break
                k = todo.pop(0)
                busy[call(h, k)] = (k, actor_id(h))
            if not busy:  # none alive: wait for a replacement (or fail)
                self.check(log)
                continue
            ready, _ = ray.wait([*busy, *(r for _, r in self._starting)], num_returns=1)
            for ref in (r for r in ready if r in busy):
                k, _ = busy.pop(ref)
                try:
                    done[k] = get_owned(ref)
                except Exception as exc:
                    tries[k] = tries.get(k, 0) + 1
                    if not is_fault(exc) or tries[k] > MAX_RETRIES:
                        raise
                    todo.insert(0, k)
                    self.check(log)
        return done
