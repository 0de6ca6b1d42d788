"""`fractaliso phase`: Θ on a uniform 1-D line or 2-D cross-section (Figs. 1, 2, 5, 6)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..analysis.cycle import CycleResult
from ..analysis.phase import PhaseProblem
from ..config import Config, resolved_json
from ..execution.engine import RunStats
from ..execution.runner import run_phases
from .check import ConvergenceCheck, convergence_check
from .common import find_cycle, grid_points, phase_problem, resolve_model


@dataclass
class PhaseResult:
    """Θ on a grid: ``phase`` has shape (num of axis 1[, num of axis 2]), NaN off the basin."""

    problem: PhaseProblem
    omega0_source: str
    coords: dict[str, np.ndarray]
    fixed: dict[str, float]
    phase: np.ndarray
    status: np.ndarray
    nfev: np.ndarray
    horizon: np.ndarray  # horizon used per point (the adaptive horizon map)
    converged: np.ndarray  # 1 settled, 0 not by T_max, -1 fixed horizon
    cycle: CycleResult | None
    stats: RunStats
    check: ConvergenceCheck | None = None

    @property
    def summary(self) -> str:
        return self.stats.summary

    @property
    def n_failed(self) -> int:
        return int(np.count_nonzero(self.status))


def run(cfg: Config, *, workers: int | None = None, scheduler: str | None = None,
        checkpoint_for: Path | None = None, fresh: bool = False,
        progress: bool = True) -> PhaseResult:
    """Θ on cfg's grid.  With ``checkpoint_for`` (the result path) finished chunks are kept
    beside it and a re-run resumes (CheckpointMismatch if the config changed)."""
    if cfg.grid is None:
        raise ValueError("the phase command needs a [grid] table")
    model, params = resolve_model(cfg)
    cycle = None
    if cfg.plot.show_cycle or cfg.phase.omega0 == "computed":
        cycle = find_cycle(cfg, model, params)
    problem, source = phase_problem(cfg, model, params, cycle)
    coords, x0 = grid_points(cfg, model)
    shape = tuple(len(c) for c in coords.values())
    ex = cfg.execution
    res, stats = run_phases(problem, x0, workers=ex.workers if workers is None else workers,
                            chunk_size=ex.chunk_size, scheduler=scheduler or ex.scheduler,
                            cluster=ex.cluster.model_dump() if ex.cluster else None,
                            checkpoint_for=checkpoint_for,
                            resolved=json.loads(resolved_json(cfg)), fresh=fresh,
                            progress=progress and ex.progress, label=cfg.name)
    check = None
    if cfg.check.sample:
        check = convergence_check(problem, x0, res.phase, cfg.check, cfg.seed,
                                  workers=ex.workers if workers is None else workers)
    return PhaseResult(problem, source, coords, dict(cfg.grid.fixed), res.phase.reshape(shape),
                       res.status.reshape(shape), res.nfev.reshape(shape),
                       res.horizon.reshape(shape), res.converged.reshape(shape), cycle, stats,
                       check)
