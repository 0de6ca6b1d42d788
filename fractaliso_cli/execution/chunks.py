"""Cutting a batch of initial conditions into chunks, and running the chunks on local cores.

A chunk is a pure function of the problem and its index (rows [start, stop)), so the result
does not depend on chunk size, worker count or completion order.  Kernels release the GIL,
so threads share one compiled copy of them and run truly in parallel; dynamic hand-out of
chunks balances trajectories of very different cost.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from dataclasses import dataclass

# Chunks per worker when sizing automatically: enough for load balance and frequent progress,
# few enough that per-chunk Python overhead stays negligible.
CHUNKS_PER_WORKER = 16
MIN_AUTO_CHUNK = 8
MAX_AUTO_CHUNK = 4096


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
              cancel: threading.Event | None = None) -> None:
    """Run ``compute(chunk)`` for every chunk on ``workers`` threads.

    ``on_done(chunk, result)`` is called in the calling thread as chunks finish (in any
    order), so checkpoint writes and progress updates need no locking.  Once ``cancel`` is
    set no new chunk starts.  If ``on_done`` raises (KeyboardInterrupt included), queued
    chunks are dropped, running ones are left to finish, and the exception propagates.
    """
    if not chunks:
        return
    if workers <= 1:
        for chunk in chunks:
            if cancel is not None and cancel.is_set():
                return
            on_done(chunk, compute(chunk))
        return
    pending = iter(chunks)
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="fractaliso") as pool:
        running = {}
        for chunk in pending:
            running[pool.submit(compute, chunk)] = chunk
            if len(running) >= workers:
                break
        try:
            while running:
                done, _ = wait(running, timeout=0.5, return_when=FIRST_COMPLETED)
                for fut in done:
                    chunk = running.pop(fut)
                    on_done(chunk, fut.result())
                    if cancel is None or not cancel.is_set():
                        nxt = next(pending, None)
                        if nxt is not None:
                            running[pool.submit(compute, nxt)] = nxt
        except BaseException:
            for fut in running:
                fut.cancel()
            raise
