"""`fractaliso sweep`: cycle, phase or psc at every value of one model parameter.

A cycle sweep goes through the execution layer as one batch (one row per value), so it is
chunked over cores or a Dask cluster and checkpointed; a phase or psc sweep runs its values
one after the other, each a full batch run, and keeps every finished value in
``.<name>.sweep.h5.levels/`` so that an interrupted sweep, or one given more values, computes
only what it lacks.
"""

from __future__ import annotations

import json
import math
import time
from functools import partial
from pathlib import Path

import numpy as np

from ..analysis.cycle import CycleNotFound
from ..config import Config, resolved_json
from ..execution.checkpoint import LevelStore
from ..execution.engine import run_chunked
from ..results.sweep import SweepResult
from .common import execution_of, resolve_model
from .cycles import find_cycle
from .observable_check import check_observable

CYCLE_FIELDS = {"period": (np.float64, np.nan), "omega0": (np.float64, np.nan),
                "floquet_modulus": (np.float64, np.nan), "floquet_exponent": (np.float64, np.nan),
                "status": (np.int8, 1)}
"""Per value: T0, ω0 and (ODEs) the largest non-trivial Floquet multiplier's modulus and the
real part of its exponent (the cycle is stable where the modulus is below 1)."""


def config_at(cfg: Config, value: float) -> Config:
    """``cfg`` with the swept parameter at ``value`` (and no sweep)."""
    params = {**cfg.model.parameters, cfg.sweep.parameter: float(value)}
    return cfg.model_copy(update={"model": cfg.model.model_copy(update={"parameters": params}),
                                  "sweep": None})


def cycle_arrays(config_json: str, rows: np.ndarray) -> dict[str, np.ndarray]:
    """One chunk of a cycle sweep: T0, ω0 and the leading Floquet multiplier at each value of
    ``rows[:, 0]`` (picklable)."""
    cfg = Config.model_validate_json(config_json)
    out = {k: np.full(len(rows), fill, dtype=dt) for k, (dt, fill) in CYCLE_FIELDS.items()}
    for i, value in enumerate(rows[:, 0]):
        at = config_at(cfg, value)
        model, params = resolve_model(at)
        try:
            cyc = find_cycle(at, model, params, with_floquet=True)
        except (CycleNotFound, ValueError):
            continue
        out["period"][i], out["omega0"][i], out["status"][i] = cyc.period, cyc.omega0, 0
        if cyc.floquet is not None and len(cyc.floquet.multipliers) > 1:
            out["floquet_modulus"][i] = abs(cyc.floquet.multipliers[1])
            out["floquet_exponent"][i] = cyc.floquet.exponents[1].real
    return out


def _identity(cfg: Config) -> dict:
    """What fixes one value's result: everything but the list of values and the plots."""
    resolved = json.loads(resolved_json(cfg))
    resolved["sweep"] = {k: resolved["sweep"][k] for k in ("of", "parameter")}
    resolved.pop("plot", None)
    resolved.pop("name", None)
    return resolved


def run(cfg: Config, *, result_path: Path, workers: int | None = None,
        scheduler: str | None = None, fresh: bool = False, progress: bool = True,
        checkpoint_for: Path | None = None) -> SweepResult:
    sw = cfg.sweep
    values = np.asarray(sw.grid, dtype=np.float64)
    ex = execution_of(cfg.execution, workers, scheduler, progress)
    model, _ = resolve_model(cfg)
    t0 = time.perf_counter()
    if sw.of == "cycle":
        out, _ = run_chunked(partial(cycle_arrays, cfg.model_dump_json()), values[:, None],
                             CYCLE_FIELDS, **ex.chunked(), checkpoint_for=result_path,
                             resolved=json.loads(resolved_json(cfg)), fresh=fresh,
                             label=f"{cfg.name} sweep")
        return SweepResult("cycle", sw.parameter, model.name, values,
                           {k: out[k] for k in CYCLE_FIELDS if k != "status"},
                           out["status"].astype(np.int8), variables=model.variables,
                           wall_s=time.perf_counter() - t0)
    for value in values:  # g on the cycle at every value, before anything is computed
        at = config_at(cfg, value)
        check_observable(at, *resolve_model(at))
    store = LevelStore.open(result_path, _identity(cfg), fresh=fresh)
    per_value, how = [], []
    for value in values:
        key = f"{sw.parameter}={value!r}"
        arrays = store.load(key)
        how.append("reused" if arrays is not None else "computed")
        if arrays is None:
            arrays = _one_value(config_at(cfg, value), sw.of, store.level_path(key), ex, fresh)
            store.save(key, arrays)
        per_value.append(arrays)
    coords = {}
    if sw.of == "phase":
        from .common import grid_points

        coords, _ = grid_points(cfg, model)
    names = [k for k in per_value[0] if k != "status"]
    data = {k: np.stack([a[k] for a in per_value]) for k in names}
    status = np.array([int(a["status"]) for a in per_value], dtype=np.int8)
    return SweepResult(sw.of, sw.parameter, model.name, values, data, status, coords,
                       model.variables, how, time.perf_counter() - t0)


def _one_value(cfg: Config, of: str, path: Path, ex, fresh: bool) -> dict[str, np.ndarray]:
    options = {"workers": ex.workers, "scheduler": ex.scheduler, "fresh": fresh,
               "progress": ex.progress, "checkpoint_for": path}
    if of == "phase":
        from . import phase

        res = phase.run(cfg, **options)
        return {"phase": res.phase, "omega0": np.array(res.problem.omega0),
                "status": np.array(0 if np.any(np.isfinite(res.phase)) else 1)}
    from . import psc

    try:
        res = psc.run(cfg, **options)
    except CycleNotFound:
        return {"beta": np.array(math.nan), "beta_stderr": np.array(math.nan),
                "status": np.array(1)}
    s = res.sensitivity
    return {"beta": np.array(s.beta), "beta_stderr": np.array(s.fit.stderr),
            "status": np.array(0)}
