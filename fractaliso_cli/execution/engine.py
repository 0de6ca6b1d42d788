"""One execution layer for every command: chunks on local cores or a Dask cluster,
checkpointed as they finish, resumable.

``run_chunked(compute, x0, fields, ...)`` calls ``compute(x0[start:stop])`` for every chunk
(``compute`` returns a dict of arrays whose first axis is the chunk's rows) and assembles the
full arrays.  Because every chunk is a pure function of the problem and its rows, the result is
the same whatever the chunk sizes, the number of workers, the backend, or the completion order.
Chunks are sized by time (``chunk_seconds``) unless ``chunk_size`` fixes them
(:class:`chunks.ChunkPlan`), on local cores and on Dask alike.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np

from .checkpoint import Checkpoint
from .chunks import (
    CHUNK_SECONDS,
    Chunk,
    ChunkPlan,
    call_interruptibly,
    resolve_workers,
    run_local,
    timed,
)
from .progress import Progress
from .scheduler import CONNECT_TIMEOUT_S, handshake

# Tasks kept submitted per Dask worker thread: one running and one waiting, so a worker does
# not idle while a finished chunk travels back and the next one is sized and sent.
DASK_IN_FLIGHT_PER_WORKER = 2


@dataclass
class RunStats:
    n_items: int
    chunks_total: int
    chunks_computed: int
    chunks_resumed: int
    wall_s: float
    workers: int
    backend: str
    summary: str
    lanes: tuple[int, ...] = ()  # lane counts of the kernels that ran the rows (field "lanes")


def _say_abandoned(chunks: list[Chunk], seconds: float) -> None:
    rows = sum(c.rows for c in chunks)
    print(f"\nfractaliso: stopping: {len(chunks)} running chunk{'s' if len(chunks) > 1 else ''}"
          f" ({rows} trajectories, {seconds:.1f} s of work) abandoned unfinished; they are "
          "recomputed on resume", file=sys.stderr, flush=True)


def status_summary(status) -> str:
    """"; status: 3 escaped, 1 zero_average" for the non-zero statuses (empty if none)."""
    if status is None:
        return ""
    from ..integrate.api import STATUS_NAMES, failures

    parts = failures(status, STATUS_NAMES, "status {}")
    return f"; status: {parts}" if parts else ""


def _dask_client(scheduler: str | None, cluster: dict | None):
    try:
        from distributed import Client
    except ImportError as exc:  # pragma: no cover (dask[distributed] is a dependency)
        raise RuntimeError("the Dask backend needs dask[distributed] installed") from exc
    if scheduler:
        _require_answer(scheduler)
        return Client(scheduler, timeout=CONNECT_TIMEOUT_S), None
    kind = cluster["kind"]
    try:
        import dask_jobqueue
    except ImportError:
        raise RuntimeError(f"execution.cluster.kind = {kind!r} needs dask-jobqueue "
                           "(pip install dask-jobqueue)") from None
    classes = {"slurm": "SLURMCluster", "pbs": "PBSCluster", "sge": "SGECluster",
               "lsf": "LSFCluster"}
    options = {k: v for k, v in cluster.items() if k not in ("kind", "jobs")}
    job_cluster = getattr(dask_jobqueue, classes[kind])(**options)
    job_cluster.scale(jobs=cluster.get("jobs", 1))
    return Client(job_cluster), job_cluster


def _require_answer(scheduler: str) -> None:
    """Fail within the connect timeout where the scheduler does not answer (the commands
    check it before they start; it may have stopped since)."""
    try:
        handshake(scheduler, CONNECT_TIMEOUT_S)
    except OSError as exc:
        raise ConnectionError(f"no Dask scheduler answers at {scheduler} (--scheduler or "
                              f"execution.scheduler): {exc}") from None


def _run_dask(plan: ChunkPlan, x0: np.ndarray, compute, on_done, client, key_prefix: str,
              in_flight: int) -> None:
    """Run the chunks of ``plan`` on the Dask ``client``, ``in_flight`` tasks at a time: each
    finished chunk reports its time to the plan, which sizes the chunk submitted next."""
    from distributed import as_completed

    task = partial(timed, compute)
    by_key: dict = {}
    arrivals = as_completed()

    def submit_next() -> None:
        chunk = plan.take()
        if chunk is not None:
            fut = client.submit(task, x0[chunk.start:chunk.stop],
                                key=f"{key_prefix}-{chunk.start}-{chunk.stop}", pure=False,
                                retries=3)
            by_key[fut.key] = (chunk, fut)
            arrivals.add(fut)

    for _ in range(in_flight):
        submit_next()
    try:
        for fut in arrivals:
            result, seconds = fut.result()
            chunk, _ = by_key.pop(fut.key)
            plan.finished(chunk, seconds)
            submit_next()
            on_done(chunk, result)
    except BaseException:
        client.cancel([f for _, f in by_key.values()])
        raise


def run_chunked(compute: Callable[[np.ndarray], dict], x0: np.ndarray,
                fields: dict[str, tuple], *, workers: int = 0, chunk_size: int = 0,
                chunk_seconds: float = CHUNK_SECONDS, scheduler: str | None = None,
                cluster: dict | None = None, checkpoint_for: Path | None = None,
                resolved: dict | None = None, fresh: bool = False, progress: bool = True,
                label: str = "run") -> tuple[dict[str, np.ndarray], RunStats]:
    """Compute every chunk of ``x0``; see the module docstring.

    ``fields``: name → (dtype, fill value[, width...]) of each output: per row a scalar, or an
    array of shape (width, ...).  ``chunk_size`` rows per chunk, or 0: chunks sized so that
    one takes about ``chunk_seconds`` of a worker's time.  With ``checkpoint_for`` (the
    result file's path) and ``resolved`` (the config as a dict), finished chunks are saved
    beside the result and a re-run computes only the missing rows.
    """
    t0 = time.perf_counter()
    n = x0.shape[0]
    ckpt = None
    if checkpoint_for is not None:
        ckpt = Checkpoint.open(Path(checkpoint_for), resolved or {}, n_items=n, fresh=fresh)
    try:
        run = _Run(compute, x0, fields, ckpt, label, progress)
        run.compute_missing(resolve_workers(workers), chunk_size, chunk_seconds, scheduler,
                            cluster)
        return run.out, run.stats(time.perf_counter() - t0)
    finally:
        if ckpt is not None:
            ckpt.close()


class _Run:
    """The output arrays of one run, filled from the checkpoint's finished chunks, then by
    computing the rows between them (``gaps``)."""

    def __init__(self, compute, x0: np.ndarray, fields: dict, ckpt: Checkpoint | None,
                 label: str, progress: bool):
        self.compute = compute
        self.x0 = x0
        self.fields = fields
        self.ckpt = ckpt
        n = x0.shape[0]
        self.out = {name: np.full((n, *spec[2:]), spec[1], dtype=spec[0])
                    for name, spec in fields.items()}
        finished = ckpt.load_finished(fields) if ckpt is not None else []
        for start, stop, arrays in finished:
            for name in fields:
                self.out[name][start:stop] = arrays[name]
        self.gaps = missing_rows(n, [(start, stop) for start, stop, _ in finished])
        self.resumed, self.computed = len(finished), 0
        self.workers, self.backend = 1, "local"
        self.bar = Progress(n, label, enabled=progress,
                            already_done=n - sum(b - a for a, b in self.gaps))
        self.label = label

    def on_done(self, chunk: Chunk, result: dict) -> None:
        for name in self.fields:
            self.out[name][chunk.start:chunk.stop] = result[name]
        if self.ckpt is not None:
            self.ckpt.save(chunk.start, chunk.stop, {name: result[name] for name in self.fields})
        self.computed += 1
        self.bar.update(chunk.rows)

    def compute_missing(self, workers: int, chunk_size: int, chunk_seconds: float,
                        scheduler: str | None, cluster: dict | None) -> None:
        self.workers = workers
        if not self.gaps:
            return
        if scheduler or cluster:
            self._on_dask(chunk_size, chunk_seconds, scheduler, cluster)
            return
        plan = ChunkPlan(self.gaps, workers, chunk_size, chunk_seconds)
        first = self.gaps[0][0]
        # compile before the threads start (in a thread: a signal must not wait for it)
        call_interruptibly(lambda: self.compute(self.x0[first:first + 1]))
        run_local(plan, lambda c: self.compute(self.x0[c.start:c.stop]), self.on_done, workers,
                  on_abandon=_say_abandoned)

    def _on_dask(self, chunk_size, chunk_seconds, scheduler, cluster) -> None:
        client, job_cluster = _dask_client(scheduler, cluster)
        try:
            self.workers = max(1, sum(w.get("nthreads", 1) for w in
                                      client.scheduler_info()["workers"].values()))
            self.backend = f"dask ({client.scheduler.address})"
            plan = ChunkPlan(self.gaps, self.workers, chunk_size, chunk_seconds)
            tag = self.ckpt.fingerprint[:10] if self.ckpt is not None else id(self.out)
            _run_dask(plan, self.x0, self.compute, self.on_done, client,
                      f"{self.label}-{tag}", DASK_IN_FLIGHT_PER_WORKER * self.workers)
        finally:
            client.close()
            if job_cluster is not None:
                job_cluster.close()

    def stats(self, wall_s: float) -> RunStats:
        summary = self.bar.close(self.workers)
        total = self.computed + self.resumed
        summary += f"; chunks: {self.computed} computed, {self.resumed} from checkpoint, of {total}"
        summary += status_summary(self.out.get("status"))
        lanes = (tuple(int(v) for v in np.unique(self.out["lanes"]) if v > 0)
                 if "lanes" in self.out else ())
        return RunStats(self.x0.shape[0], total, self.computed, self.resumed, wall_s,
                        self.workers, self.backend, summary, lanes)


def missing_rows(n_items: int, finished: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """The [start, stop) ranges of rows 0..n_items not covered by the sorted, disjoint
    ``finished`` ranges."""
    gaps, at = [], 0
    for start, stop in finished:
        if start > at:
            gaps.append((at, start))
        at = max(at, stop)
    if at < n_items:
        gaps.append((at, n_items))
    return gaps
