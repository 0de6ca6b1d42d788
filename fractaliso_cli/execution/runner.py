"""Run a phase problem over many initial conditions: chunks on local cores, with progress."""

from __future__ import annotations

import numpy as np

from ..analysis.phase import PhaseChunk, PhaseProblem, compute_phases
from .chunks import Chunk, auto_chunk_size, make_chunks, resolve_workers, run_local
from .progress import Progress


def run_phases(problem: PhaseProblem, x0: np.ndarray, *, workers: int = 0, chunk_size: int = 0,
               progress: bool = True, label: str = "phase") -> tuple[PhaseChunk, str]:
    """Θ for every row of x0, computed chunk by chunk; returns (result, summary line)."""
    n = x0.shape[0]
    workers = resolve_workers(workers)
    size = chunk_size or auto_chunk_size(n, workers)
    chunks = make_chunks(n, size)
    out = PhaseChunk(np.full(n, np.nan), np.zeros(n, dtype=np.int8), np.zeros(n, dtype=np.int64))
    # Compile (or load from cache) before the threads start, so they share one copy.
    compute_phases(problem, x0[:1])
    bar = Progress(n, label, enabled=progress)

    def compute(chunk: Chunk) -> PhaseChunk:
        return compute_phases(problem, x0[chunk.start:chunk.stop])

    def on_done(chunk: Chunk, res: PhaseChunk) -> None:
        sl = slice(chunk.start, chunk.stop)
        out.phase[sl] = res.phase
        out.status[sl] = res.status
        out.nfev[sl] = res.nfev
        bar.update(chunk.stop - chunk.start)

    run_local(chunks, compute, on_done, workers)
    return out, bar.close(workers)
