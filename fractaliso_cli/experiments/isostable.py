"""`fractaliso isostable`: the slowest isostable coordinate ψ on the grid, beside Θ
(:mod:`fractaliso_cli.analysis.isostable`).

Before the first grid trajectory: the cycle, its N points (the cycle search's tight
integrator), the variational propagators between them, the Floquet multipliers (refused
unless the slowest non-trivial one is real, 0 < μ < 1), Z and w(θ).  Then Θ on the grid (the
phase command's run, checkpointed) and each point followed in steps of k T0 until it is
close enough to the cycle (the tight integrator, chunked and checkpointed beside the result
as <name>.isostable.h5.psi).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np

from .. import portable
from ..analysis.cycle import CycleResult
from ..analysis.floquet import floquet_of
from ..analysis.iprc import adjoint_prc, vector_field
from ..analysis.isostable import (
    MAX_SUBSTEPS,
    Ladder,
    NoIsostable,
    PeriodicInterpolant,
    SlowMode,
    interpolation_error,
    ladder,
    left_floquet_vectors,
    projection,
    richardson,
    slow_mode,
)
from ..analysis.prc import cycle_states
from ..config import Config, ConfigError, IsostableSpec, resolved_json
from ..config.checks import has_cycle_start
from ..execution.engine import run_chunked
from ..integrate import api
from ..integrate.api import Integrator
from ..models.base import Model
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
RATIO_TOL = 0.1
"""A point's two samples count when P decayed by r between them to within this (relative):
far from the cycle, P = w · (x − γ) can pass near 0 by chance."""
CLOSURE_TOL = 1e-6
INTERPOLATION_TOL = 1e-6
"""Above these, the summary warns: w(θ) did not close after a period / the cycle points do
not resolve the cycle (raise isostable.points)."""


def psi_path(result_path: Path) -> Path:
    """Where ψ's chunks are checkpointed: as the checkpoint of <name>.isostable.h5.psi."""
    return result_path.with_name(f"{result_path.name}.psi")


def _psi_rows(model, params, integrator: Integrator, lad: Ladder, exponent: float,
              omega0: float, interpolant: PeriodicInterpolant, lanes, rows: np.ndarray) -> dict:
    """ψ at the rows [x, Θ(x), status of Θ] (one chunk): each point followed in sub-steps
    until |P| ≤ ``lad.distance`` (or :data:`MAX_SUBSTEPS`), then ``lad.step`` further, and one
    Richardson step over the two samples (:mod:`fractaliso_cli.analysis.isostable`), taken
    again later where P did not decay by r between them (:data:`RATIO_TOL`)."""
    n = model.dim
    x0, theta, phase_status = rows[:, :n], rows[:, n], rows[:, n + 1].astype(np.int64)
    m = len(rows)
    out = {k: np.full(m, np.nan) for k in ("psi", "psi_early", "psi_error", "psi_time",
                                           "rate")}
    out["status"] = np.where(phase_status != 0, phase_status, 0)
    out["unreached"] = np.zeros(m, dtype=np.int64)
    rows_ok = np.flatnonzero(np.isfinite(theta) & (phase_status == 0))
    count = len(rows_ok)
    state, th = x0[rows_ok].copy(), theta[rows_ok]
    p_now, w_now = projection(state, th, interpolant, n)
    noise_now = _noise(integrator, state, w_now)
    found = np.full(count, -1)  # the sub-step of the first sample, once |P| <= distance
    first_p, first_noise = np.zeros(count), np.zeros(count)
    sub = lad.step / lad.substeps
    pending = np.arange(count)
    for j in range(MAX_SUBSTEPS + lad.substeps + 1):
        start = (found[pending] < 0) & ((np.abs(p_now[pending]) <= lad.distance)
                                        | (j >= MAX_SUBSTEPS))
        at = pending[start]
        found[at], first_p[at], first_noise[at] = j, p_now[at], noise_now[at]
        out["unreached"][rows_ok[at]] = (np.abs(p_now[at]) > lad.distance).astype(np.int64)
        last = pending[(found[pending] >= 0) & (j - found[pending] == lad.substeps)]
        with np.errstate(invalid="ignore", divide="ignore"):
            decayed = np.abs(p_now[last] / (lad.ratio * first_p[last]) - 1.0) <= RATIO_TOL
        found[last[~decayed & (j < MAX_SUBSTEPS)]] = -1  # P near 0 by chance: go on
        last = last[decayed | (j >= MAX_SUBSTEPS)]
        _finish(out, rows_ok, last, found, first_p, first_noise, p_now, noise_now, 0,
                exponent, sub, lad)
        pending = pending[~np.isin(pending, last)]
        if not len(pending):
            break
        moved, status = api.sample_trajectories(model, state[pending], params, [sub],
                                                integrator=integrator, lanes=lanes)
        moved = moved[:, 0]
        p_next, w_next = projection(moved, th[pending] + omega0 * (j + 1) * sub, interpolant,
                                    n)
        failed = pending[status != 0]
        _finish(out, rows_ok, failed, found, first_p, first_noise, p_now, noise_now,
                status[status != 0], exponent, sub, lad)
        ok = status == 0
        pending, moved, p_next, w_next = pending[ok], moved[ok], p_next[ok], w_next[ok]
        state[pending], p_now[pending] = moved, p_next
        noise_now[pending] = _noise(integrator, moved, w_next)
    return out


def _finish(out, rows_ok, which, found, first_p, first_noise, p_now, noise_now, status,
            exponent: float, sub: float, lad: Ladder) -> None:
    """Write ψ of the points ``which`` (positions among ``rows_ok``): the Richardson step over
    their first sample and the current one, or NaN with ``status`` where one failed."""
    if not len(which):
        return
    at = rows_ok[which]
    out["status"][at] = status
    if np.any(np.asarray(status) != 0):
        return
    t1 = found[which] * sub
    t2 = t1 + lad.step
    early = portable.exp(-exponent * t1) * first_p[which]
    late = portable.exp(-exponent * t2) * p_now[which]
    psi = richardson(early, late, lad.ratio)
    amplified = (noise_now[which] * portable.exp(-exponent * t2)
                 + lad.ratio * first_noise[which] * portable.exp(-exponent * t1)) \
        / (1.0 - lad.ratio)
    with np.errstate(invalid="ignore", divide="ignore"):
        bias = (early - psi) ** 2 / np.abs(psi)
        rate = portable.log(np.abs(p_now[which] / first_p[which])) / lad.step
    rate[(np.abs(p_now[which]) < NOISE_FACTOR * noise_now[which])
         | (np.sign(first_p[which]) != np.sign(p_now[which]))] = np.nan
    out["psi"][at], out["psi_early"][at], out["rate"][at] = psi, early, rate
    out["psi_error"][at] = np.where(np.isfinite(bias), bias, 0.0) + amplified
    out["psi_time"][at] = t1


def _noise(integrator: Integrator, states: np.ndarray, w_norm: np.ndarray) -> np.ndarray:
    """The integration error of P at ``states``: (rtol |y| + atol) |w|."""
    return (integrator.rtol * np.sqrt(np.sum(states * states, axis=1)) + integrator.atol) * w_norm


@dataclass
class Prepared:
    """What ψ needs before the grid: the cycle and its N points ``nodes`` at phases
    ``theta``, the slow ``mode``, w at the points (``left``) with its ``closure``, the
    interpolant of [γ, w], the ``ladder`` and the tight integrator."""

    model: Model
    params: np.ndarray
    cycle: CycleResult
    theta: np.ndarray
    nodes: np.ndarray
    mode: SlowMode
    left: np.ndarray
    closure: float
    interpolant: PeriodicInterpolant
    ladder: Ladder
    integrator: Integrator

    def rows_function(self, lanes):
        """ψ of the rows [x, Θ(x), status of Θ] (picklable, for the execution layer)."""
        return partial(_psi_rows, self.model, self.params, self.integrator, self.ladder,
                       self.mode.exponent, self.cycle.omega0, self.interpolant, lanes)


def prepare(cfg: Config) -> Prepared:
    """The checks and the cycle's part of the run, before any grid trajectory (ConfigError
    for a map, a model without a cycle start, or no real slowest multiplier 0 < μ < 1)."""
    spec = cfg.isostable or IsostableSpec()
    model, params = resolve_model(cfg)
    if model.kind != "ode":
        raise ConfigError("model", f"the isostable coordinate is computed for ODEs; model "
                          f"'{model.name}' is a map")
    if not has_cycle_start(cfg, model):
        raise ConfigError("cycle.start", "the isostable coordinate needs the limit cycle: give "
                          "cycle.start (a point in its basin)")
    check_observable(cfg, model, params)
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
    lad = ladder(mode, cycle.period, cy.rtol,
                 None if spec.distance == "auto" else float(spec.distance))
    return Prepared(model, params, cycle, theta, nodes, mode, left, closure,
                    PeriodicInterpolant(np.hstack([nodes, left])), lad, tight)


def run(cfg: Config, *, workers: int | None = None, scheduler: str | None = None,
        checkpoint_for: Path | None = None, fresh: bool = False,
        progress: bool = True) -> IsostableResult:
    """ψ and Θ on cfg's grid (see the module docstring)."""
    if cfg.grid is None:
        raise ValueError("the isostable command needs a [grid] table")
    spec = cfg.isostable or IsostableSpec()
    t0 = time.perf_counter()
    pre = prepare(cfg)
    model, cycle, mode, lad = pre.model, pre.cycle, pre.mode, pre.ladder
    t1 = time.perf_counter()

    phase = run_phase(cfg, workers=workers, scheduler=scheduler, checkpoint_for=checkpoint_for,
                      fresh=fresh, progress=progress, cycle=cycle)
    t2 = time.perf_counter()
    x0 = grid_points(cfg, model)[1]  # in the order of the phase's flattened arrays
    rows = np.column_stack([x0, phase.phase.ravel(), phase.status.ravel()])
    fields = {k: (np.float64, np.nan) for k in ("psi", "psi_early", "psi_error", "psi_time",
                                                 "rate")}
    fields["status"] = fields["unreached"] = (np.int64, 0)
    ex = execution_of(cfg.execution, workers, scheduler, progress)
    out, _ = run_chunked(
        pre.rows_function(cfg.execution.lanes), rows, fields, **ex.chunked(), label="isostable",
        checkpoint_for=None if checkpoint_for is None else psi_path(checkpoint_for),
        resolved=json.loads(resolved_json(cfg)), fresh=fresh)
    t3 = time.perf_counter()

    rates = out["rate"][np.isfinite(out["rate"])]
    shape = phase.phase.shape
    notes = omega0_notes(phase.problem, phase.omega0_source, cycle,
                          "the phase of φ(t, x) is off by (δω0) t, a second-order error of ψ")
    spread = interpolation_error(pre.nodes)
    if pre.closure > CLOSURE_TOL:
        notes.append(f"w(θ) changed by {pre.closure:.2e} (relative) over one period: raise "
                     "isostable.points or tighten cycle.rtol")
    if spread > INTERPOLATION_TOL:
        notes.append(f"the {spec.points} cycle points resolve the cycle to {spread:.2e} "
                     "(relative): raise isostable.points")
    unreached = int(out["unreached"].sum())
    if unreached:
        notes.append(f"{unreached} points were still farther than {lad.distance:.3g} from the "
                     f"cycle after {MAX_SUBSTEPS} steps of {lad.step / lad.substeps:.6g}: "
                     "their ψ is taken there, with the larger error psi_error says")
    return IsostableResult(
        phase, mode, lad, out["psi"].reshape(shape), out["psi_early"].reshape(shape),
        out["psi_error"].reshape(shape), out["psi_time"].reshape(shape),
        out["status"].reshape(shape), pre.theta, pre.nodes, pre.left,
        float(np.median(rates)) if rates.size else math.nan, int(rates.size), pre.closure,
        spread,
        notes, {"cycle": t1 - t0, "phase": t2 - t1, "isostable": t3 - t2})
