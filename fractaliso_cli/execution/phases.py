"""Phase problems through the execution layer."""

from __future__ import annotations

from functools import partial

import numpy as np

from ..analysis.phase import (
    ZERO_AVERAGE,
    PhaseChunk,
    PhaseProblem,
    compute_phases,
    phase_from_average,
    phase_status,
)
from ..integrate.api import FourierContinuation, ode_fourier_continue
from .engine import RunStats, run_chunked

PHASE_FIELDS = {"phase": (np.float64, np.nan), "status": (np.int8, 0), "nfev": (np.int64, 0),
                "horizon": (np.float64, np.nan), "converged": (np.int8, -1),
                "lanes": (np.int8, 0)}  # the lane count of the kernel that ran the row


def phase_arrays(problem: PhaseProblem, x0: np.ndarray) -> dict[str, np.ndarray]:
    """One chunk: Θ, status and RHS evaluations of the rows of x0 (picklable for Dask)."""
    res = compute_phases(problem, x0)
    return {"phase": res.phase, "status": res.status, "nfev": res.nfev, "horizon": res.horizon,
            "converged": res.converged, "lanes": res.lanes}


def run_phases(problem: PhaseProblem, x0: np.ndarray, *, label: str = "phase",
               **run_options) -> tuple[PhaseChunk, RunStats]:
    """Θ for every row of x0, chunk by chunk; ``run_options`` are those of
    :func:`engine.run_chunked` (workers, chunk_size, chunk_seconds, scheduler, checkpoint)."""
    out, stats = run_chunked(partial(phase_arrays, problem), x0, PHASE_FIELDS, label=label,
                             **run_options)
    return PhaseChunk(out["phase"], out["status"], out["nfev"], out["horizon"],
                      out["converged"], out["lanes"]), stats


def continuation_fields(dim: int) -> dict:
    return {"phase": (np.float64, np.nan), "status": (np.int64, 0), "nfev": (np.int64, 0),
            "t": (np.float64, np.nan), "h": (np.float64, 0.0), "acc": (np.float64, 0.0, 2),
            "state": (np.float64, np.nan, dim), "lanes": (np.int8, 0)}


def pack(cont: FourierContinuation) -> np.ndarray:
    """One row per trajectory: state, t, h, acc (2), status, nfev (as float64)."""
    return np.column_stack([cont.state, cont.t, cont.h, cont.acc, cont.status, cont.nfev])


def unpack(rows: np.ndarray, dim: int) -> FourierContinuation:
    return FourierContinuation(
        rows[:, dim].copy(), np.ascontiguousarray(rows[:, :dim]), rows[:, dim + 1].copy(),
        np.ascontiguousarray(rows[:, dim + 2:dim + 4]), rows[:, dim + 4].astype(np.int64),
        rows[:, dim + 5].astype(np.int64))


def continuation_of(arrays: dict[str, np.ndarray]) -> FourierContinuation:
    """The end states in the arrays of :func:`run_continued`, ready to continue again."""
    return FourierContinuation(arrays["t"], arrays["state"], arrays["h"], arrays["acc"],
                               arrays["status"], arrays["nfev"])


def continued_arrays(problem: PhaseProblem, t_end: float, t_window: float,
                     rows: np.ndarray) -> dict[str, np.ndarray]:
    """One chunk of a continuation: the packed trajectories carried on to t_end (picklable)."""
    model = problem.model
    prev = unpack(rows, model.dim)
    # Statuses 4-6 (a zero or non-finite average) are set after the kernel: such rows are
    # continued like OK ones, and get their status again from the new average.
    prev.status[prev.status >= ZERO_AVERAGE] = 0
    nxt = ode_fourier_continue(model, prev,
                               np.asarray(problem.params, dtype=np.float64),
                               omega=problem.omega0, observable=problem.observable,
                               t_end=t_end, t_window=t_window, integrator=problem.integrator,
                               radius=problem.radius, lanes=problem.lanes)
    average = (nxt.acc[:, 0] + 1j * nxt.acc[:, 1]) / (t_end - t_window)
    status = phase_status(average, nxt.status, nxt.state)
    return {"phase": phase_from_average(average, status), "status": status,
            "nfev": nxt.nfev, "t": nxt.t, "h": nxt.h, "acc": nxt.acc, "state": nxt.state,
            "lanes": np.full(len(status), nxt.lanes, dtype=np.int8)}


def run_continued(problem: PhaseProblem, start: FourierContinuation, t_end: float,
                  t_window: float, **run_options) -> tuple[dict[str, np.ndarray], RunStats]:
    """Θ at horizon t_end for trajectories continued from ``start`` (ODEs), chunk by chunk
    like :func:`run_phases`; the arrays include the new end states for a further call."""
    return run_chunked(partial(continued_arrays, problem, float(t_end), float(t_window)),
                       pack(start), continuation_fields(problem.model.dim), **run_options)
