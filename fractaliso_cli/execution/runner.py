"""Phase problems through the execution layer."""

from __future__ import annotations

from functools import partial
from pathlib import Path

import numpy as np

from ..analysis.phase import PhaseChunk, PhaseProblem, compute_phases
from .engine import RunStats, run_chunked

PHASE_FIELDS = {"phase": (np.float64, np.nan), "status": (np.int8, 0), "nfev": (np.int64, 0),
                "horizon": (np.float64, np.nan), "converged": (np.int8, -1)}


def phase_arrays(problem: PhaseProblem, x0: np.ndarray) -> dict[str, np.ndarray]:
    """One chunk: Θ, status and RHS evaluations of the rows of x0 (picklable for Dask)."""
    res = compute_phases(problem, x0)
    return {"phase": res.phase, "status": res.status, "nfev": res.nfev, "horizon": res.horizon,
            "converged": res.converged}


def run_phases(problem: PhaseProblem, x0: np.ndarray, *, workers: int = 0, chunk_size: int = 0,
               scheduler: str | None = None, cluster: dict | None = None,
               checkpoint_for: Path | None = None, resolved: dict | None = None,
               fresh: bool = False, progress: bool = True,
               label: str = "phase") -> tuple[PhaseChunk, RunStats]:
    """Θ for every row of x0, chunk by chunk (see :func:`engine.run_chunked`)."""
    out, stats = run_chunked(partial(phase_arrays, problem), x0, PHASE_FIELDS, workers=workers,
                             chunk_size=chunk_size, scheduler=scheduler, cluster=cluster,
                             checkpoint_for=checkpoint_for, resolved=resolved, fresh=fresh,
                             progress=progress, label=label)
    return PhaseChunk(out["phase"], out["status"], out["nfev"], out["horizon"],
                      out["converged"]), stats
