"""`fractaliso phase`: Θ on a uniform 1-D line or 2-D cross-section (Figs. 1, 2, 5, 6), and with
``phase.gradient`` ∇Θ at every point (:func:`phase_gradient`)."""

from __future__ import annotations

import json
import time
from functools import partial
from pathlib import Path

import numpy as np

from ..analysis.cycle import CycleResult
from ..analysis.iprc import GradientPrc, gradient_prc
from ..analysis.phase import PhaseProblem, phase_status
from ..config import Config, resolved_json
from ..config.checks import has_cycle_start
from ..execution.engine import run_chunked
from ..execution.phases import run_phases
from ..integrate.status import NONFINITE_AVERAGE
from ..results import PhaseResult
from .check import convergence_check
from .common import execution_of, grid_points, phase_problem, resolve_model
from .cycles import find_cycle
from .observable_check import check_observable


def gradient_path(result_path: Path) -> Path:
    """Where the gradient's chunks are checkpointed: beside the result, as the checkpoint of a
    result named <name>.h5.gradient (the phases keep the result's own)."""
    return result_path.with_name(f"{result_path.name}.gradient")


def _gradient_rows(problem: PhaseProblem, state_control: bool,
                   rows: np.ndarray) -> dict[str, np.ndarray]:
    """One chunk of :func:`gradient_prc` as the execution layer's arrays (picklable), with
    the reasons of a NaN gradient that the kernels leave at status 0 (a zero or non-finite
    A, a non-finite derivative) set as a phase's."""
    g = gradient_prc(problem.model, np.asarray(problem.params), rows, omega=problem.omega0,
                     observable=problem.observable, t_end=problem.horizon,
                     t_window=problem.window_start, integrator=problem.integrator,
                     lanes=problem.lanes, state_control=state_control)
    status = phase_status(g.average, g.status, rows)
    status[(status == 0) & ~np.isfinite(g.z).all(axis=1)] = NONFINITE_AVERAGE
    return {"z": g.z, "status": status}


def phase_gradient(problem: PhaseProblem, x0: np.ndarray, state_control: bool = True,
                   **run_options) -> GradientPrc:
    """∇Θ = Im(∇A / A) at every row of ``x0`` (N, n), A the Fourier average of g over the
    problem's fixed window and ∂A/∂x_k that of Σ_j ∂g/∂x_j Φ_jk (n + 1 averages over one
    integration of the variational system per point), chunked like the phases;
    ``state_control``: the steps those of the phases (the default) or also controlling Φ
    (:func:`~fractaliso_cli.analysis.variational.variational_model`); ``run_options`` those
    of :func:`~fractaliso_cli.execution.engine.run_chunked`.  ``average`` is left NaN."""
    fields = {"z": (np.float64, np.nan, problem.model.dim), "status": (np.int64, 0)}
    out, _ = run_chunked(partial(_gradient_rows, problem, state_control),
                         np.ascontiguousarray(x0), fields, label="gradient", **run_options)
    return GradientPrc(out["z"], np.full(len(x0), np.nan + 0j), out["status"])


def run(cfg: Config, *, workers: int | None = None, scheduler: str | None = None,
        checkpoint_for: Path | None = None, fresh: bool = False,
        progress: bool = True, cycle: CycleResult | None = None) -> PhaseResult:
    """Θ on cfg's grid.  With ``checkpoint_for`` (the result path) finished chunks are kept
    beside it and a re-run resumes (CheckpointMismatch if the config changed).  ``cycle``:
    the config's cycle when the caller has found it already."""
    if cfg.grid is None:
        raise ValueError("the phase command needs a [grid] table")
    model, params = resolve_model(cfg)
    check_observable(cfg, model, params)
    # plot.show_cycle (on by default) draws the cycle only where a search can start
    if cycle is None and (cfg.phase.omega0 == "computed"
                          or (cfg.plot.show_cycle and has_cycle_start(cfg, model))):
        cycle = find_cycle(cfg, model, params)
    problem, source = phase_problem(cfg, model, params, cycle)
    coords, x0 = grid_points(cfg, model)
    shape = tuple(len(c) for c in coords.values())
    ex = execution_of(cfg.execution, workers, scheduler, progress)
    resolved = json.loads(resolved_json(cfg))
    res, stats = run_phases(problem, x0, **ex.chunked(), checkpoint_for=checkpoint_for,
                            resolved=resolved, fresh=fresh, label=cfg.name)
    gradient = None
    if cfg.phase.gradient:  # an ODE, g differentiable (config.checks)
        t0 = time.perf_counter()
        gradient = phase_gradient(
            problem, x0, **ex.chunked(),
            checkpoint_for=None if checkpoint_for is None else gradient_path(checkpoint_for),
            resolved=resolved, fresh=fresh)
        seconds = time.perf_counter() - t0
    check = None
    if cfg.check.sample:
        check = convergence_check(problem, x0, res.phase, cfg.check, cfg.seed,
                                  workers=ex.workers)
    out = PhaseResult(problem, source, coords, dict(cfg.grid.fixed), res.phase.reshape(shape),
                      res.status.reshape(shape), res.nfev.reshape(shape),
                      res.horizon.reshape(shape), res.converged.reshape(shape), cycle, stats,
                      check, initial=None if cfg.grid.axes else x0)
    if gradient is not None:
        out.gradient = gradient.z.reshape(*shape, model.dim)
        out.gradient_status = gradient.status.reshape(shape)
        out.gradient_seconds = seconds
    return out
