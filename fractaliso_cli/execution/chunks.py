"""Cutting a batch of initial conditions into chunks, and running the chunks on local cores.

A chunk is a pure function of the problem and its rows [start, stop), so the result does not
depend on chunk size, worker count or completion order.  Kernels release the GIL, so threads
share one compiled copy of them and run truly in parallel; chunks are handed out one at a time
as workers become free, which balances trajectories of very different cost.

Chunks are sized by time unless a fixed size is given (:class:`ChunkPlan`): the first ones are
small, each later one holds as many rows as the measured rate says fit in ``chunk_seconds``,
so an interruption, which abandons the running chunks, loses about that much work per worker.
"""

from __future__ import annotations

import collections
import os
import queue
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass

CHUNK_SECONDS = 20.0  # the wall time of one time-sized chunk unless execution.chunk_seconds says
MIN_AUTO_CHUNK = 8  # the first chunks of a time-sized run, the smallest later one, its step
MAX_AUTO_CHUNK = 65536  # bounds a chunk's memory, and the rows lost if the rate misleads
# Finished chunks the rate is measured over: recent enough to follow a batch whose cost per
# row drifts along its rows, enough to smooth one chunk's noise.
RATE_WINDOW = 8
# A new chunk holds at most this many times the rows of the largest finished one, so a rate
# measured on cheap rows cannot hand out one huge chunk of expensive ones.
GROWTH = 4
POLL_S = 0.1  # how often a waiting thread looks up from a running kernel (signals)


@dataclass(frozen=True)
class Chunk:
    index: int  # the order it was handed out in (a task key); its identity is its rows
    start: int
    stop: int

    @property
    def rows(self) -> int:
        return self.stop - self.start


def available_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover (macOS)
        return os.cpu_count() or 1


def resolve_workers(workers: int) -> int:
    """0 means every available core."""
    return workers if workers > 0 else available_cores()


def timed_chunk_size(rate: float | None, chunk_seconds: float, largest: int, remaining: int,
                     workers: int) -> int:
    """Rows of the next time-sized chunk.

    ``rate``: rows per second of one worker over the recent chunks (None before any has
    finished); ``largest``: the most rows of a finished chunk.  The size fills
    ``chunk_seconds``, within [MIN_AUTO_CHUNK, MAX_AUTO_CHUNK] and GROWTH × ``largest``, and
    at most the remaining rows' share per worker, so the batch ends with every worker busy.
    It is a multiple of MIN_AUTO_CHUNK (the widest kernel's lane count: no lane idles) but
    where fewer rows remain.
    """
    step = MIN_AUTO_CHUNK
    size = step
    if rate is not None:
        fill = min(rate * chunk_seconds, GROWTH * max(largest, step), MAX_AUTO_CHUNK)
        size = max(step, round(fill / step) * step)
    share = -(-remaining // max(1, workers))
    return min(remaining, size, max(step, share // step * step))


class ChunkPlan:
    """The rows still to compute, handed out as chunks; safe to call from several threads.

    ``gaps``: the [start, stop) ranges to compute (a resumed run's missing rows).  With
    ``chunk_size`` > 0 each gap is cut into chunks of that many rows; with 0 chunks are sized
    by :func:`timed_chunk_size` from the chunks reported through :meth:`finished`.
    """

    def __init__(self, gaps: Iterable[tuple[int, int]], workers: int, chunk_size: int = 0,
                 chunk_seconds: float = CHUNK_SECONDS):
        self._gaps = collections.deque((a, b) for a, b in gaps if b > a)
        self.remaining = sum(b - a for a, b in self._gaps)
        self.workers = max(1, workers)
        self.chunk_size = chunk_size
        self.chunk_seconds = chunk_seconds
        self._recent: collections.deque = collections.deque(maxlen=RATE_WINDOW)
        self._largest = 0
        self._handed = 0
        self._lock = threading.Lock()

    def take(self) -> Chunk | None:
        """The next chunk, or None once every row is handed out."""
        with self._lock:
            if not self._gaps:
                return None
            start, stop = self._gaps.popleft()
            rows = min(stop - start, self._next_size())
            if start + rows < stop:
                self._gaps.appendleft((start + rows, stop))
            self.remaining -= rows
            self._handed += 1
            return Chunk(self._handed - 1, start, start + rows)

    def finished(self, chunk: Chunk, seconds: float) -> None:
        """Report that ``chunk`` took ``seconds`` of one worker's wall time."""
        with self._lock:
            self._recent.append((chunk.rows, seconds))
            self._largest = max(self._largest, chunk.rows)

    def _next_size(self) -> int:
        if self.chunk_size > 0:
            return self.chunk_size
        return timed_chunk_size(self._rate(), self.chunk_seconds, self._largest,
                                self.remaining, self.workers)

    def _rate(self) -> float | None:
        rows = sum(r for r, _ in self._recent)
        seconds = sum(s for _, s in self._recent)
        if not rows:
            return None
        return rows / seconds if seconds > 0 else float("inf")


def timed(compute: Callable, rows) -> tuple[object, float]:
    """``(compute(rows), the seconds it took)``; a module function, so Dask can pickle it."""
    t0 = time.perf_counter()
    result = compute(rows)
    return result, time.perf_counter() - t0


def run_local(plan: ChunkPlan, compute: Callable[[Chunk], object],
              on_done: Callable[[Chunk, object], None], workers: int,
              cancel: threading.Event | None = None,
              on_abandon: Callable[[list[Chunk], float], None] | None = None) -> None:
    """Run ``compute(chunk)`` for every chunk of ``plan`` on ``workers`` threads.

    Each worker takes its next chunk from ``plan`` as it becomes free and reports the
    chunk's time to it.  ``on_done(chunk, result)`` is called in the calling thread as chunks
    finish (in any order), so checkpoint writes and progress updates need no locking.  Once
    ``cancel`` is set no new chunk starts.  The kernels run in daemon threads while the
    calling thread only waits (in short timeouts), so a signal (SIGINT, SIGTERM) is handled
    within a fraction of a second even when one chunk takes minutes: if ``on_done`` or the
    wait raises (KeyboardInterrupt included), no further chunk starts, running ones are
    abandoned (their threads do not keep the process alive; ``on_abandon(chunks, seconds)``
    hears which, and how many seconds of work they had done together), and the exception
    propagates.
    """
    results: queue.Queue = queue.Queue()
    running: dict[int, tuple[Chunk, float]] = {}  # index → (chunk, when it started)
    stop = threading.Event()

    def stopped() -> bool:
        return stop.is_set() or (cancel is not None and cancel.is_set())

    def worker() -> None:
        while not stopped():
            chunk = plan.take()
            if chunk is None:
                return
            running[chunk.index] = (chunk, time.perf_counter())
            try:
                result, seconds = timed(compute, chunk)
            except BaseException as exc:  # re-raised in the calling thread
                results.put((chunk, None, exc))
                return
            plan.finished(chunk, seconds)
            results.put((chunk, result, None))

    threads = [threading.Thread(target=worker, name=f"fractaliso-{i}", daemon=True)
               for i in range(max(1, workers))]
    for t in threads:
        t.start()
    try:
        for chunk, result, exc in _arrivals(results, threads):
            running.pop(chunk.index, None)
            if exc is not None:
                raise exc
            on_done(chunk, result)
    except BaseException:
        stop.set()
        now = time.perf_counter()
        left = sorted(running.values(), key=lambda r: r[0].start)
        _ABANDONED.extend(c for c, _ in left)
        if left and on_abandon is not None:
            on_abandon([c for c, _ in left], sum(now - t for _, t in left))
        raise


def _arrivals(results: queue.Queue, threads: list[threading.Thread]):
    """The workers' (chunk, result, exception) as they arrive, until every worker is done."""
    while True:
        alive = any(t.is_alive() for t in threads)
        try:
            arrival = results.get(timeout=POLL_S)
        except queue.Empty:
            if not alive:  # every put happened before its thread ended
                return
            continue
        yield arrival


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
