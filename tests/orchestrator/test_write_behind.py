"""The GA stage's write-behind thread: order kept, failures raised, nothing written past one."""

from __future__ import annotations

import threading

import pytest

from orchestrator.write_behind import WriteBehind


def test_writes_run_in_order_off_the_calling_thread():
    seen, threads = [], set()

    def write(k):
        threads.add(threading.get_ident())
        seen.append(k)

    with WriteBehind() as behind:
        for k in range(200):
            behind.submit(write, k)
        behind.drain()
        assert seen == list(range(200))  # drained: everything handed over is written
    assert threads and threading.get_ident() not in threads
    assert behind.busy_s >= 0.0


def test_a_failed_write_is_raised_and_nothing_after_it_is_written():
    gate, seen = threading.Event(), []

    def fail():
        gate.wait(5)
        raise OSError("disk full")

    behind = WriteBehind()
    behind.submit(seen.append, 1)
    behind.submit(fail)
    behind.submit(seen.append, 3)  # a checkpoint after a lost table part: never written
    gate.set()
    with pytest.raises(OSError, match="disk full"):
        behind.drain()
    assert seen == [1]
    with pytest.raises(OSError, match="disk full"):  # and every later hand-over is refused
        behind.submit(seen.append, 4)
    with pytest.raises(OSError, match="disk full"):
        behind.drain()
    assert seen == [1]


def test_leaving_the_block_on_an_error_writes_what_was_handed_over():
    seen = []
    with pytest.raises(KeyError), WriteBehind() as behind:  # the block's error propagates
        behind.submit(seen.append, "part")
        behind.submit(seen.append, "checkpoint")
        raise KeyError("an actor's error")
    assert seen == ["part", "checkpoint"]


def test_a_write_failing_at_the_blocks_end_is_raised():
    with pytest.raises(ValueError, match="bad rows"), WriteBehind() as behind:
        behind.submit(lambda: (_ for _ in ()).throw(ValueError("bad rows")))
