"""Cutting a batch of initial conditions into chunks, and running the chunks on local cores.

A chunk is a pure function of the problem and its index (rows [start, stop)), so the result
does not depend on chunk size, worker count or completion order.  Kernels release the GIL,
so threads share one compiled copy of them and run truly in parallel; dynamic hand-out of
chunks balances trajectories of very different cost.
"""

from __future__ import annotations

import collections
import os
import queue
import threading
from collections.abc import Callable
from dataclasses import dataclass

# Chunks per worker when sizing automatically: enough for load balance and frequent progress,
# few enough that per-chunk Python overhead stays negligible.
CHUNKS_PER_WORKER = 16
MIN_AUTO_CHUNK = 8
MAX_AUTO_CHUNK = 4096
POLL_S = 0.1  # how often a waiting thread looks up from a running kernel (signals)


@dataclass(frozen=True)
class Chunk:
    index: int
    start: int
    stop: int


def available_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover (macOS)
        return os.cpu_count() or 1


def resolve_workers(workers: int) -> int:
    """0 means every available core."""
    return workers if workers > 0 else available_cores()


def auto_chunk_size(n_items: int, workers: int, per_worker: int = CHUNKS_PER_WORKER) -> int:
    size = -(-n_items // (workers * per_worker))
    return max(MIN_AUTO_CHUNK, min(MAX_AUTO_CHUNK, size))


def make_chunks(n_items: int, chunk_size: int) -> list[Chunk]:
    if chunk_size <= 0:
        raise ValueError("chunk_size must be positive")
    return [Chunk(i, s, min(s + chunk_size, n_items))
            for i, s in enumerate(range(0, n_items, chunk_size))]


def run_local(chunks: list[Chunk], compute: Callable[[Chunk], object],
              on_done: Callable[[Chunk, object], None], workers: int,
              cancel: threading.Event | None = None,
              on_abandon: Callable[[list[Chunk]], None] | None = None) -> None:
    """Run ``compute(chunk)`` for every chunk on ``workers`` threads.

    ``on_done(chunk, result)`` is called in the calling thread as chunks finish (in any
    order), so checkpoint writes and progress updates need no locking.  Once ``cancel`` is
    set no new chunk starts.  The kernels run in daemon threads while the calling thread only
    waits (in short timeouts), so a signal (SIGINT, SIGTERM) is handled within a fraction of a
    second even when one chunk takes minutes: if ``on_done`` or the wait raises
    (KeyboardInterrupt included), queued chunks are dropped, running ones are abandoned (their
    threads do not keep the process alive; ``on_abandon(chunks)`` hears which), and the
    exception propagates.
    """
    if not chunks:
        return
    pending = collections.deque(chunks)
    results: queue.Queue = queue.Queue()
    running: dict[int, Chunk] = {}
    stop = threading.Event()

    def worker() -> None:
        while not stop.is_set() and not (cancel is not None and cancel.is_set()):
            try:
                chunk = pending.popleft()
            except IndexError:
                return
            running[chunk.index] = chunk
            try:
                results.put((chunk, compute(chunk), None))
            except BaseException as exc:  # re-raised in the calling thread
                results.put((chunk, None, exc))

    threads = [threading.Thread(target=worker, name=f"fractaliso-{i}", daemon=True)
               for i in range(max(1, min(workers, len(chunks))))]
    for t in threads:
        t.start()
    received = 0
    try:
        while received < len(chunks):
            try:
                chunk, result, exc = results.get(timeout=POLL_S)
            except queue.Empty:
                if results.empty() and not any(t.is_alive() for t in threads):
                    return  # cancelled: the workers stopped taking chunks
                continue
            received += 1
            running.pop(chunk.index, None)
            if exc is not None:
                raise exc
            on_done(chunk, result)
    except BaseException:
        stop.set()
        pending.clear()
        left = sorted(running.values(), key=lambda c: c.index)
        _ABANDONED.extend(left)
        if left and on_abandon is not None:
            on_abandon(left)
        raise


_ABANDONED: list[Chunk] = []


def abandoned() -> list[Chunk]:
    """Chunks whose kernels were left running in daemon threads by an interruption."""
    return list(_ABANDONED)


def exit_now(code: int) -> None:
    """End the process at once with ``code`` (after flushing stdout and stderr), skipping
    the interpreter's teardown, which takes a second or more once compiled kernels are loaded
    and would wait for abandoned kernels to reach a point where they hold the GIL.  For the
    command line, after an interruption, once finished chunks are saved."""
    import sys

    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


def call_interruptibly(fn: Callable[[], object]) -> object:
    """``fn()`` in a daemon thread while this thread waits in short timeouts, so that a
    signal handler can interrupt the wait however long ``fn`` (a compiled kernel) runs."""
    box: list = []
    t = threading.Thread(target=lambda: box.append(_capture(fn)), daemon=True,
                         name="fractaliso-call")
    t.start()
    while t.is_alive():
        t.join(POLL_S)
    ok, value = box[0]
    if not ok:
        raise value
    return value


def _capture(fn):
    try:
        return True, fn()
    except BaseException as exc:
        return False, exc
