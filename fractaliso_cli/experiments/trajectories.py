"""`fractaliso trajectories`: a few trajectories and their asymptotic phases (Fig. 3)."""

from __future__ import annotations

import numpy as np

from ..analysis.phase import compute_phases
from ..config import Config
from ..integrate import api
from ..results import TrajectoriesResult
from .common import phase_problem, resolve_model


def run(cfg: Config) -> TrajectoriesResult:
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
                                            integrator=problem.integrator,
                                            lanes=cfg.execution.lanes)
    phase = compute_phases(problem, x0).phase
    labels = tr.labels or [f"x0 = ({', '.join(f'{v:.6g}' for v in x)})" for x in x0]
    return TrajectoriesResult(problem, source, labels, x0, times, states, phase,
                              tr.variable or model.variables[0])
