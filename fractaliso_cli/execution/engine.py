"""One execution layer for every command: chunks on local cores or a Dask cluster,
checkpointed as they finish, resumable.

``run_chunked(compute, x0, fields, ...)`` calls ``compute(x0[start:stop])`` for every chunk
(``compute`` returns a dict of arrays whose first axis is the chunk's rows) and assembles the
full arrays.  Because every chunk is a pure function of the problem and its rows, the result is
the same whatever the chunk size, the number of workers, the backend, or the completion order.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .checkpoint import Checkpoint
from .chunks import (
    CHUNKS_PER_WORKER,
    Chunk,
    auto_chunk_size,
    call_interruptibly,
    make_chunks,
    resolve_workers,
    run_local,
)
from .progress import Progress

# A Dask task costs milliseconds of scheduling and transfer, a local chunk microseconds: fewer,
# larger chunks per worker on a cluster (still several, so a lost worker costs little).
DASK_CHUNKS_PER_WORKER = 4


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


def _say_abandoned(chunks: list[Chunk]) -> None:
    rows = sum(c.stop - c.start for c in chunks)
    print(f"\nfractaliso: stopping: {len(chunks)} running chunk{'s' if len(chunks) > 1 else ''}"
          f" ({rows} trajectories) abandoned unfinished; they are recomputed on resume",
          file=sys.stderr, flush=True)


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
        return Client(scheduler), None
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


def _run_dask(todo: list[Chunk], x0: np.ndarray, compute, on_done, client, key_prefix: str):
    from distributed import as_completed

    by_key = {}
    futures = []
    for chunk in todo:
        key = f"{key_prefix}-{chunk.index}"
        fut = client.submit(compute, x0[chunk.start:chunk.stop], key=key, pure=False, retries=3)
        by_key[fut.key] = chunk
        futures.append(fut)
    try:
        for fut, result in as_completed(futures, with_results=True):
            on_done(by_key[fut.key], result)
    except BaseException:
        client.cancel(futures)
        raise


def run_chunked(compute: Callable[[np.ndarray], dict], x0: np.ndarray,
                fields: dict[str, tuple], *, workers: int = 0,
                chunk_size: int = 0, scheduler: str | None = None, cluster: dict | None = None,
                checkpoint_for: Path | None = None, resolved: dict | None = None,
                fresh: bool = False, progress: bool = True,
                label: str = "run") -> tuple[dict[str, np.ndarray], RunStats]:
    """Compute every chunk of ``x0``; see the module docstring.

    ``fields``: name → (dtype, fill value[, width...]) of each output: per row a scalar, or an
    array of shape (width, ...).  With ``checkpoint_for`` (the result
    file's path) and ``resolved`` (the config as a dict), finished chunks are saved beside the
    result and a re-run computes only the missing ones.
    """
    t0 = time.perf_counter()
    n = x0.shape[0]
    distributed = bool(scheduler or cluster)
    workers = resolve_workers(workers)
    size = chunk_size or auto_chunk_size(n, workers, per_worker=DASK_CHUNKS_PER_WORKER
                                         if distributed else CHUNKS_PER_WORKER)
    ckpt = None
    if checkpoint_for is not None:
        ckpt = Checkpoint.open(Path(checkpoint_for), resolved or {}, n_items=n,
                               chunk_size=size, fresh=fresh)
        size = ckpt.chunk_size
    try:
        return _run(compute, x0, fields, n, size, workers, distributed, scheduler, cluster,
                    ckpt, progress, label, t0)
    finally:
        if ckpt is not None:
            ckpt.close()


def _run(compute, x0, fields, n, size, workers, distributed, scheduler, cluster, ckpt,
         progress, label, t0):
    chunks = make_chunks(n, size)
    out = {name: np.full((n, *spec[2:]), spec[1], dtype=spec[0]) for name, spec in fields.items()}
    done, on_disk = set(), (ckpt.done() if ckpt is not None else set())
    resumed = 0
    for chunk in chunks:
        if chunk.index in on_disk:
            arrays = ckpt.load_valid(chunk.index, chunk.stop - chunk.start, fields)
            if arrays is None:
                continue
            for name in fields:
                out[name][chunk.start:chunk.stop] = arrays[name]
            done.add(chunk.index)
            resumed += 1
    todo = [c for c in chunks if c.index not in done]
    bar = Progress(n, label, enabled=progress,
                   already_done=sum(c.stop - c.start for c in chunks if c.index in done))
    computed = 0

    def on_done(chunk: Chunk, result: dict) -> None:
        nonlocal computed
        for name in fields:
            out[name][chunk.start:chunk.stop] = result[name]
        if ckpt is not None:
            ckpt.save(chunk.index, {name: result[name] for name in fields})
        computed += 1
        bar.update(chunk.stop - chunk.start)

    backend = "local"
    if todo:
        if distributed:
            client, job_cluster = _dask_client(scheduler, cluster)
            try:
                workers = max(1, sum(w.get("nthreads", 1) for w in
                                     client.scheduler_info()["workers"].values()))
                backend = f"dask ({client.scheduler.address})"
                prefix = f"{label}-{(ckpt.manifest['fingerprint'][:10] if ckpt else id(out))}"
                _run_dask(todo, x0, compute, on_done, client, prefix)
            finally:
                client.close()
                if job_cluster is not None:
                    job_cluster.close()
        else:
            # compile before the threads start (in a thread: a signal must not wait for it)
            call_interruptibly(lambda: compute(x0[todo[0].start:todo[0].start + 1]))
            run_local(todo, lambda c: compute(x0[c.start:c.stop]), on_done, workers,
                      on_abandon=_say_abandoned)
    summary = bar.close(workers)
    summary += f"; chunks: {computed} computed, {resumed} from checkpoint, of {len(chunks)}"
    summary += status_summary(out.get("status"))
    lanes = tuple(int(v) for v in np.unique(out["lanes"]) if v > 0) if "lanes" in out else ()
    stats = RunStats(n, len(chunks), computed, resumed, time.perf_counter() - t0, workers,
                     backend, summary, lanes)
    return out, stats
