"""`fractaliso ftle` and `fractaliso trajectories` (Sec. III: Figs. 3, 4 and 7)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np

from ..analysis.phase import PhaseProblem, compute_phases
from ..config import Config, resolved_json
from ..execution.engine import RunStats, run_chunked
from ..integrate import api
from ..integrate.api import Integrator
from ..models import Model
from .common import grid_points, phase_integrator, phase_problem, resolve_model

FTLE_FIELDS = {"ftle": (np.float64, np.nan), "status": (np.int8, 0), "nfev": (np.int64, 0)}


def ftle_arrays(model: Model, params: tuple, horizon: float, integrator: Integrator,
                radius: float, x0: np.ndarray) -> dict[str, np.ndarray]:
    """One chunk of FTLEs (picklable for Dask)."""
    res = api.ftle(model, x0, np.asarray(params), horizon=horizon, integrator=integrator,
                   radius=radius)
    return {"ftle": res.ftle, "status": res.status.astype(np.int8), "nfev": res.nfev}


@dataclass
class FtleResult:
    model: Model
    horizon: float
    threshold: float | None
    coords: dict[str, np.ndarray]
    fixed: dict[str, float]
    ftle: np.ndarray
    status: np.ndarray
    nfev: np.ndarray
    integrator: Integrator
    stats: RunStats


def run(cfg: Config, *, workers: int | None = None, scheduler: str | None = None,
        checkpoint_for: Path | None = None, fresh: bool = False,
        progress: bool = True) -> FtleResult:
    model, params = resolve_model(cfg)
    fs = cfg.ftle
    integ = phase_integrator(cfg, model)
    if fs.rtol is not None:
        integ = Integrator(integ.method, fs.rtol, integ.atol, integ.max_steps, integ.first_step,
                           integ.max_step)
    radius = float(cfg.phase.domain_radius or model.domain_radius)
    coords, x0 = grid_points(cfg, model)
    ex = cfg.execution
    compute = partial(ftle_arrays, model, tuple(float(v) for v in params), float(fs.horizon),
                      integ, radius)
    out, stats = run_chunked(compute, x0, FTLE_FIELDS,
                             workers=ex.workers if workers is None else workers,
                             chunk_size=ex.chunk_size, scheduler=scheduler or ex.scheduler,
                             cluster=ex.cluster.model_dump() if ex.cluster else None,
                             checkpoint_for=checkpoint_for,
                             resolved=json.loads(resolved_json(cfg)), fresh=fresh,
                             progress=progress and ex.progress, label=f"{cfg.name} ftle")
    shape = tuple(len(c) for c in coords.values())
    return FtleResult(model, float(fs.horizon), fs.threshold, coords, dict(cfg.grid.fixed),
                      out["ftle"].reshape(shape), out["status"].reshape(shape),
                      out["nfev"].reshape(shape), integ, stats)


@dataclass
class TrajectoriesResult:
    problem: PhaseProblem
    omega0_source: str
    labels: list[str]
    initial: np.ndarray  # (k, n)
    time: np.ndarray  # (nt,)
    states: np.ndarray  # (k, nt, n)
    phase: np.ndarray  # (k,) asymptotic phases (the phase settings of cfg)
    variable: str


def run_trajectories(cfg: Config) -> TrajectoriesResult:
    """Integrate cfg.trajectories' initial conditions and compute their asymptotic phases."""
    model, params = resolve_model(cfg)
    tr = cfg.trajectories
    problem, source = phase_problem(cfg, model, params)
    x0 = np.array(tr.initial, dtype=float)
    times = np.linspace(0.0, tr.t_end, tr.samples)
    if model.kind == "map":
        states = np.stack([api.map_orbit(model, x, params, tr.samples) for x in x0])
        times = np.arange(tr.samples, dtype=float)
    else:
        states, _ = api.sample_trajectories(model, x0, params, times,
                                            integrator=problem.integrator)
    phase = compute_phases(problem, x0).phase
    labels = tr.labels or [f"x0 = ({', '.join(f'{v:.6g}' for v in x)})" for x in x0]
    return TrajectoriesResult(problem, source, labels, x0, times, states, phase,
                              tr.variable or model.variables[0])
