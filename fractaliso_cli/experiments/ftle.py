"""`fractaliso ftle`: the largest finite-time Lyapunov exponent on a grid (Sec. III: Figs. 4, 7)."""

from __future__ import annotations

import json
from functools import partial
from pathlib import Path

import numpy as np

from ..config import Config, resolved_json
from ..execution.engine import run_chunked
from ..integrate import api
from ..integrate.api import Integrator
from ..models import Model
from ..results import FtleResult
from .common import execution_of, grid_points, phase_integrator, resolve_model

FTLE_FIELDS = {"ftle": (np.float64, np.nan), "status": (np.int8, 0), "nfev": (np.int64, 0),
               "lanes": (np.int8, 0)}  # the lane count of the kernel that ran the row


def ftle_arrays(model: Model, params: tuple, horizon: float, integrator: Integrator,
                radius: float, x0: np.ndarray, lanes="auto") -> dict[str, np.ndarray]:
    """One chunk of FTLEs (picklable for Dask)."""
    res = api.ftle(model, x0, np.asarray(params), horizon=horizon, integrator=integrator,
                   radius=radius, lanes=lanes)
    return {"ftle": res.ftle, "status": res.status.astype(np.int8), "nfev": res.nfev,
            "lanes": np.full(len(res.ftle), res.lanes, dtype=np.int8)}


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
    ex = execution_of(cfg.execution, workers, scheduler, progress)
    compute = partial(ftle_arrays, model, tuple(float(v) for v in params), float(fs.horizon),
                      integ, radius, lanes=cfg.execution.lanes)
    out, stats = run_chunked(compute, x0, FTLE_FIELDS,
                             **ex.chunked(),
                             checkpoint_for=checkpoint_for,
                             resolved=json.loads(resolved_json(cfg)), fresh=fresh,
                              label=f"{cfg.name} ftle")
    shape = tuple(len(c) for c in coords.values())
    return FtleResult(model, float(fs.horizon), fs.threshold, coords, dict(cfg.grid.fixed),
                      out["ftle"].reshape(shape), out["status"].reshape(shape),
                      out["nfev"].reshape(shape), integ, stats, lanes=cfg.execution.lanes)
