"""`fractaliso isostable`: the slowest isostable coordinate ψ on the grid, beside Θ
(:mod:`fractaliso_cli.analysis.isostable`).

Before the first grid trajectory: the cycle, its N points (the cycle search's tight
integrator), the variational propagators between them, the Floquet multipliers (refused
unless the slowest non-trivial one is real, 0 < μ < 1), Z and w(θ).  Then Θ on the grid (the
phase command's run, checkpointed) and φ(t/2, x), φ(t, x) from every point (the tight
integrator, chunked and checkpointed beside the result as <name>.isostable.h5.psi).
"""

from __future__ import annotations

import json
import math
import time
from functools import partial
from pathlib import Path

import numpy as np

from .. import portable
from ..analysis.floquet import floquet_of
from ..analysis.iprc import adjoint_prc, vector_field
from ..analysis.isostable import (
    NoIsostable,
    PeriodicInterpolant,
    interpolation_error,
    left_floquet_vectors,
    projection,
    sample_time,
    slow_mode,
)
from ..analysis.prc import cycle_states
from ..config import Config, ConfigError, IsostableSpec, resolved_json
from ..config.checks import has_cycle_start
from ..execution.engine import run_chunked
from ..integrate import api
from ..integrate.api import Integrator
from ..results import IsostableResult
from .common import execution_of, grid_points, resolve_model
from .cycles import find_cycle
from .observable_check import check_observable
from .phase import run as run_phase
from .prc import omega0_notes

TWO_PI = 2.0 * math.pi
NOISE_FACTOR = 100.0
"""A point's decay rate counts toward λ from the trajectories when |P(t)| exceeds its
integration error this many times."""
CLOSURE_TOL = 1e-6
INTERPOLATION_TOL = 1e-6
"""Above these, the summary warns: w(θ) did not close after a period / the cycle points do
not resolve the cycle (raise isostable.points)."""


def psi_path(result_path: Path) -> Path:
    """Where ψ's chunks are checkpointed: as the checkpoint of <name>.isostable.h5.psi."""
    return result_path.with_name(f"{result_path.name}.psi")


def _psi_rows(model, params, integrator: Integrator, times, exponent: float, omega0: float,
              interpolant: PeriodicInterpolant, lanes, rows: np.ndarray) -> dict:
    """ψ at the rows [x, Θ(x), status of Θ] (one chunk): e^{−λt} P(φ(t, x)) at both times."""
    n = model.dim
    x0, theta, phase_status = rows[:, :n], rows[:, n], rows[:, n + 1].astype(np.int64)
    m = len(rows)
    out = {k: np.full(m, np.nan) for k in ("psi", "psi_early", "psi_error", "rate")}
    out["status"] = np.where(phase_status != 0, phase_status, 0)
    ok = np.isfinite(theta) & (phase_status == 0)
    if not ok.any():
        return out
    states, status = api.sample_trajectories(model, x0[ok], params, np.asarray(times),
                                             integrator=integrator, lanes=lanes)
    (t1, t2), lam = times, exponent
    p1, _ = projection(states[:, 0], theta[ok] + omega0 * t1, interpolant, n)
    p2, w_norm = projection(states[:, 1], theta[ok] + omega0 * t2, interpolant, n)
    early, late = portable.exp(-lam * t1) * p1, portable.exp(-lam * t2) * p2
    ratio = portable.exp(lam * (t2 - t1))
    size = np.sqrt(np.sum(states[:, 1] ** 2, axis=1))
    noise = (integrator.rtol * size + integrator.atol) * w_norm
    bias = np.abs(late - early) * ratio / (1.0 - ratio)
    good = status == 0
    with np.errstate(invalid="ignore", divide="ignore"):
        rate = portable.log(np.abs(p2 / p1)) / (t2 - t1)
    rate[(np.abs(p2) < NOISE_FACTOR * noise) | (np.sign(p1) != np.sign(p2))] = np.nan
    for name, values in (("psi", late), ("psi_early", early), ("rate", rate),
                         ("psi_error", bias + noise * portable.exp(-lam * t2))):
        out[name][ok] = np.where(good, values, np.nan)
    out["status"][ok] = status
    return out


def run(cfg: Config, *, workers: int | None = None, scheduler: str | None = None,
        checkpoint_for: Path | None = None, fresh: bool = False,
        progress: bool = True) -> IsostableResult:
    """ψ and Θ on cfg's grid (see the module docstring)."""
    if cfg.grid is None:
        raise ValueError("the isostable command needs a [grid] table")
    spec = cfg.isostable or IsostableSpec()
    model, params = resolve_model(cfg)
    if model.kind != "ode":
        raise ConfigError("model", f"the isostable coordinate is computed for ODEs; model "
                          f"'{model.name}' is a map")
    if not has_cycle_start(cfg, model):
        raise ConfigError("cycle.start", "the isostable coordinate needs the limit cycle: give "
                          "cycle.start (a point in its basin)")
    check_observable(cfg, model, params)
    t0 = time.perf_counter()
    cycle = find_cycle(cfg, model, params)
    cy = cfg.cycle
    tight = Integrator(cy.method, cy.rtol, cy.atol)
    theta, nodes = cycle_states(model, params, cycle, TWO_PI * np.arange(spec.points) /
                                spec.points, tight)
    adjoint = adjoint_prc(model, params, nodes, cycle.period, tight, lanes=cfg.execution.lanes)
    try:
        mode = slow_mode(floquet_of(adjoint.monodromy, cycle.period), cycle.period)
    except NoIsostable as exc:
        raise ConfigError("model", f"{exc}; `fractaliso cycle` prints the multipliers") from None
    left, closure = left_floquet_vectors(mode, adjoint.propagators,
                                         vector_field(model, params, nodes), adjoint.z,
                                         cycle.omega0)
    interpolant = PeriodicInterpolant(np.hstack([nodes, left]))
    t = sample_time(mode.exponent, cy.rtol) if spec.time == "auto" else float(spec.time)
    times = (0.5 * t, t)
    t1 = time.perf_counter()

    phase = run_phase(cfg, workers=workers, scheduler=scheduler, checkpoint_for=checkpoint_for,
                      fresh=fresh, progress=progress, cycle=cycle)
    t2 = time.perf_counter()
    x0 = grid_points(cfg, model)[1]  # in the order of the phase's flattened arrays
    rows = np.column_stack([x0, phase.phase.ravel(), phase.status.ravel()])
    fields = {k: (np.float64, np.nan) for k in ("psi", "psi_early", "psi_error", "rate")}
    fields["status"] = (np.int64, 0)
    ex = execution_of(cfg.execution, workers, scheduler, progress)
    compute = partial(_psi_rows, model, params, tight, times, mode.exponent, cycle.omega0,
                      interpolant, cfg.execution.lanes)
    out, _ = run_chunked(
        compute, rows, fields, **ex.chunked(), label="isostable",
        checkpoint_for=None if checkpoint_for is None else psi_path(checkpoint_for),
        resolved=json.loads(resolved_json(cfg)), fresh=fresh)
    t3 = time.perf_counter()

    rates = out["rate"][np.isfinite(out["rate"])]
    shape = phase.phase.shape
    notes = omega0_notes(phase.problem, phase.omega0_source, cycle,
                          "the phase of φ(t, x) is off by (δω0) t, a second-order error of ψ")
    spread = interpolation_error(nodes)
    if closure > CLOSURE_TOL:
        notes.append(f"w(θ) changed by {closure:.2e} (relative) over one period: raise "
                     "isostable.points or tighten cycle.rtol")
    if spread > INTERPOLATION_TOL:
        notes.append(f"the {spec.points} cycle points resolve the cycle to {spread:.2e} "
                     "(relative): raise isostable.points")
    return IsostableResult(
        phase, mode, times, out["psi"].reshape(shape), out["psi_early"].reshape(shape),
        out["psi_error"].reshape(shape), out["status"].reshape(shape), theta, nodes, left,
        float(np.median(rates)) if rates.size else math.nan, int(rates.size), closure, spread,
        notes, {"cycle": t1 - t0, "phase": t2 - t1, "isostable": t3 - t2})
