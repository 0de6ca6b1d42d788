"""`fractaliso phase`: Θ on a uniform 1-D line or 2-D cross-section (Figs. 1, 2, 5, 6)."""

from __future__ import annotations

import json
from pathlib import Path

from ..config import Config, resolved_json
from ..execution.phases import run_phases
from ..results import PhaseResult
from .check import convergence_check
from .common import execution_of, grid_points, phase_problem, resolve_model
from .cycles import find_cycle, has_cycle_start
from .observable_check import check_observable


def run(cfg: Config, *, workers: int | None = None, scheduler: str | None = None,
        checkpoint_for: Path | None = None, fresh: bool = False,
        progress: bool = True) -> PhaseResult:
    """Θ on cfg's grid.  With ``checkpoint_for`` (the result path) finished chunks are kept
    beside it and a re-run resumes (CheckpointMismatch if the config changed)."""
    if cfg.grid is None:
        raise ValueError("the phase command needs a [grid] table")
    model, params = resolve_model(cfg)
    check_observable(cfg, model, params)
    cycle = None
    # plot.show_cycle (on by default) draws the cycle only where a search can start
    if cfg.phase.omega0 == "computed" or (cfg.plot.show_cycle and has_cycle_start(cfg, model)):
        cycle = find_cycle(cfg, model, params)
    problem, source = phase_problem(cfg, model, params, cycle)
    coords, x0 = grid_points(cfg, model)
    shape = tuple(len(c) for c in coords.values())
    ex = execution_of(cfg.execution, workers, scheduler, progress)
    res, stats = run_phases(problem, x0, **ex.chunked(),
                            checkpoint_for=checkpoint_for,
                            resolved=json.loads(resolved_json(cfg)), fresh=fresh,
                             label=cfg.name)
    check = None
    if cfg.check.sample:
        check = convergence_check(problem, x0, res.phase, cfg.check, cfg.seed,
                                  workers=ex.workers)
    return PhaseResult(problem, source, coords, dict(cfg.grid.fixed), res.phase.reshape(shape),
                       res.status.reshape(shape), res.nfev.reshape(shape),
                       res.horizon.reshape(shape), res.converged.reshape(shape), cycle, stats,
                       check, initial=None if cfg.grid.axes else x0)
