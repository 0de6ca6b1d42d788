"""`fractaliso isostable`: the slowest isostable coordinate ψ on the grid, beside Θ
(:mod:`fractaliso_cli.analysis.isostable`).

Before the first grid trajectory: the cycle, its N points (the cycle search's tight
integrator), the variational propagators between them, the Floquet multipliers (refused
unless the slowest non-trivial one is real, 0 < μ < 1), Z and w(θ).  Then Θ on the grid (the
phase command's run, checkpointed) and each point followed in steps of k T0 until it is
close enough to the cycle (the tight integrator, chunked and checkpointed beside the result
as <name>.isostable.h5.psi).

A two-dimensional map's invariant circle instead: the circle, its normal multiplier per
iteration (refused unless 0 < μ < 1), its Fourier series γ(θ), w(θ) from the cohomological
equation and the slow vectors v(θ) (:mod:`fractaliso_cli.analysis.circle_isostable`); then
each grid point iterated k at a time (μ^k ≤ 1/2), its phase near the circle corrected along
v, to the distance where the first-order bias and the amplified error balance.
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
from ..analysis.circle_isostable import (
    CircleProjector,
    NoCircleIsostable,
    circle_curve,
    circle_size,
    fit_residual,
    normal_left_field,
    require_plane,
    slow_vectors,
)
from ..analysis.cycle import CycleResult
from ..analysis.floquet import floquet_of
from ..analysis.iprc import adjoint_prc, vector_field
from ..analysis.isostable import (
    MAX_SUBSTEPS,
    SEPARATION,
    CycleProjector,
    Ladder,
    NoIsostable,
    PeriodicInterpolant,
    SlowMode,
    interpolation_error,
    ladder,
    left_floquet_vectors,
    richardson,
    scale_of,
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
"""Above these, the summary warns: w(θ) did not close after a period (a map: the normal
exponent of the cohomological equation differs from the circle's) / the cycle points do not
resolve the cycle (raise isostable.points; a map: its circle series does not fit the orbit)."""
MAP_ROUNDOFF = 1e-15
"""The relative error of a map's iterate, for the extrapolation distance and psi_error."""
CIRCLE_ORBIT = 20_000
"""Iterates on a map's circle from which its Fourier series is taken."""


def psi_path(result_path: Path) -> Path:
    """Where ψ's chunks are checkpointed: as the checkpoint of <name>.isostable.h5.psi."""
    return result_path.with_name(f"{result_path.name}.psi")


def _advance_flow(model, params, integrator: Integrator, lanes, states, duration: float):
    """(φ(duration, x) at each row of ``states``, status)."""
    moved, status = api.sample_trajectories(model, states, params, [duration],
                                            integrator=integrator, lanes=lanes)
    return moved[:, 0], status


def _advance_map(model, params, lanes, states, iterations: float):
    """(T^iterations(x) at each row of ``states``, status)."""
    res = api.map_fourier_averages(model, states, params, omega=0.0, observable=0,
                                   n_iter=int(round(iterations)), lanes=lanes)
    return res.final_state, res.status


def _psi_rows(advance, noise: tuple[float, float], lad: Ladder, exponent: float,
              omega0: float, projector, rows: np.ndarray) -> dict:
    """ψ at the rows [x, Θ(x), status of Θ] (one chunk): each point followed (``advance``: the
    flow or the map's iterates) in sub-steps until |P| ≤ ``lad.distance`` (or
    :data:`MAX_SUBSTEPS`), then ``lad.step`` further, and one Richardson step over the two
    samples (:mod:`fractaliso_cli.analysis.isostable`), taken again later where P did not
    decay by r between them (:data:`RATIO_TOL`).  ``noise`` (rtol, atol): the error of a
    state; ``projector.project(states, θ)``: (P, |w|)."""
    n = rows.shape[1] - 2
    x0, theta, phase_status = rows[:, :n], rows[:, n], rows[:, n + 1].astype(np.int64)
    m = len(rows)
    out = {k: np.full(m, np.nan) for k in ("psi", "psi_early", "psi_error", "psi_time",
                                           "rate")}
    out["status"] = np.where(phase_status != 0, phase_status, 0)
    out["unreached"] = np.zeros(m, dtype=np.int64)
    rows_ok = np.flatnonzero(np.isfinite(theta) & (phase_status == 0))
    count = len(rows_ok)
    state, th = x0[rows_ok].copy(), theta[rows_ok]
    p_now, w_now = projector.project(state, th)
    noise_now = _noise(noise, state, w_now)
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
        # P at the noise from the start (a point on the cycle, ψ ≈ 0) cannot decay: taken
        decayed |= np.abs(first_p[last]) < NOISE_FACTOR * first_noise[last]
        found[last[~decayed & (j < MAX_SUBSTEPS)]] = -1  # P near 0 by chance: go on
        last = last[decayed | (j >= MAX_SUBSTEPS)]
        _finish(out, rows_ok, last, found, first_p, first_noise, p_now, noise_now, 0,
                exponent, sub, lad)
        pending = pending[~np.isin(pending, last)]
        if not len(pending):
            break
        moved, status = advance(state[pending], sub)
        p_next, w_next = projector.project(moved, th[pending] + omega0 * (j + 1) * sub)
        failed = pending[status != 0]
        _finish(out, rows_ok, failed, found, first_p, first_noise, p_now, noise_now,
                status[status != 0], exponent, sub, lad)
        ok = status == 0
        pending, moved, p_next, w_next = pending[ok], moved[ok], p_next[ok], w_next[ok]
        state[pending], p_now[pending] = moved, p_next
        noise_now[pending] = _noise(noise, moved, w_next)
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
        bias = (early - psi) ** 2 / np.abs(psi) if lad.shared_phase else np.abs(early - psi)
        rate = portable.log(np.abs(p_now[which] / first_p[which])) / lad.step
    rate[(np.abs(p_now[which]) < NOISE_FACTOR * noise_now[which])
         | (np.sign(first_p[which]) != np.sign(p_now[which]))] = np.nan
    out["psi"][at], out["psi_early"][at], out["rate"][at] = psi, early, rate
    out["psi_error"][at] = np.where(np.isfinite(bias), bias, 0.0) + amplified
    out["psi_time"][at] = t1


def _noise(noise: tuple[float, float], states: np.ndarray, w_norm: np.ndarray) -> np.ndarray:
    """The error of P at ``states``: (rtol |y| + atol) |w|."""
    rtol, atol = noise
    return (rtol * np.sqrt(np.sum(states * states, axis=1)) + atol) * w_norm


@dataclass
class Prepared:
    """What ψ needs before the grid: the cycle and its N points ``nodes`` at phases
    ``theta``, the slow ``mode``, w at the points (``left``) with its ``closure``, the
    ``projector`` giving P (:class:`~fractaliso_cli.analysis.isostable.CycleProjector`, a
    map's :class:`~fractaliso_cli.analysis.circle_isostable.CircleProjector`), the ``ladder``
    and the tight integrator (None for a map), and ``spread``: how well the N points (a map's
    circle series) represent the cycle; ``noise`` (rtol, atol) the error of a state and of γ
    (the integrator's tolerances; a map's roundoff and its circle series' fit)."""

    model: Model
    params: np.ndarray
    cycle: CycleResult
    theta: np.ndarray
    nodes: np.ndarray
    mode: SlowMode
    left: np.ndarray
    closure: float
    projector: object
    ladder: Ladder
    integrator: Integrator | None
    spread: float
    noise: tuple[float, float]

    def rows_function(self, lanes):
        """ψ of the rows [x, Θ(x), status of Θ] (picklable, for the execution layer)."""
        if self.integrator is None:
            advance = partial(_advance_map, self.model, self.params, lanes)
        else:
            advance = partial(_advance_flow, self.model, self.params, self.integrator, lanes)
        return partial(_psi_rows, advance, self.noise, self.ladder, self.mode.exponent,
                       self.cycle.omega0, self.projector)


def prepare(cfg: Config) -> Prepared:
    """The checks and the cycle's part of the run, before any grid trajectory (ConfigError
    for a map, a model without a cycle start, or no real slowest multiplier 0 < μ < 1)."""
    spec = cfg.isostable or IsostableSpec()
    model, params = resolve_model(cfg)
    if model.kind == "map":
        return _prepare_map(cfg, model, params, spec)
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
                    CycleProjector(PeriodicInterpolant(np.hstack([nodes, left])), model.dim),
                    lad, tight, interpolation_error(nodes), (tight.rtol, tight.atol))


def _prepare_map(cfg: Config, model: Model, params: np.ndarray, spec) -> Prepared:
    """:func:`prepare` for a map's invariant circle (two variables; the circle series, w(θ)
    from the cohomological equation, :mod:`fractaliso_cli.analysis.circle_isostable`)."""
    try:
        require_plane(model)
    except NoCircleIsostable as exc:
        raise ConfigError("model", str(exc)) from None
    check_observable(cfg, model, params)
    cycle = find_cycle(cfg, model, params, with_floquet=True)
    mu = complex(cycle.floquet.multipliers[1])
    if not 0.0 < mu.real < 1.0:
        raise ConfigError("model", f"the circle's normal multiplier per iteration is "
                          f"{mu.real:.6g}: an isostable coordinate needs 0 < mu < 1 (an "
                          "attracting circle whose normal direction does not flip); "
                          "`fractaliso cycle` prints it")
    orbit = api.map_orbit(model, cycle.point, params, CIRCLE_ORBIT)
    curve = circle_curve(orbit, cycle.phase_of_point, cycle.omega0, model.modulus_vector())
    try:
        field = normal_left_field(model, params, curve, curve.omega, spec.points)
    except NoCircleIsostable as exc:
        raise ConfigError("model", str(exc)) from None
    left_of = PeriodicInterpolant(field.left)
    right = slow_vectors(model, params, curve, field.theta, curve.omega, mu.real)
    right_of = PeriodicInterpolant(right)
    at = np.array([cycle.phase_of_point])
    w_at = left_of(at)[0]
    v, pairing = scale_of(right_of(at)[0], w_at)
    left = field.left / pairing
    exponent = portable.log(mu.real)
    mode = SlowMode(mu.real, exponent, v, w_at / pairing)
    closure = abs(field.log_mu - exponent) / abs(exponent)
    residual = fit_residual(curve, orbit, cycle.phase_of_point)
    size = circle_size(orbit)
    noise = (MAP_ROUNDOFF, residual * size)
    # the samples' phases differ (no period): the bias b P stays, balanced with noise / P
    k = max(1, math.ceil(portable.log(SEPARATION) / portable.log(mu.real)))
    distance = float(spec.distance) if spec.distance != "auto" else \
        math.sqrt((MAP_ROUNDOFF * size + noise[1]) * size)
    lad = Ladder(float(k), 1, mu.real ** k, distance, shared_phase=False)
    return Prepared(model, params, cycle, field.theta, curve(field.theta), mode, left, closure,
                    CircleProjector(curve, PeriodicInterpolant(left), right_of), lad, None,
                    residual, noise)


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
    spread = pre.spread
    circle = model.kind == "map"
    if pre.closure > CLOSURE_TOL:
        notes.append(f"the circle's normal exponent from w(θ) differs from its Lyapunov "
                     f"exponent by {pre.closure:.2e} (relative): raise isostable.points"
                     if circle else f"w(θ) changed by {pre.closure:.2e} (relative) over one "
                     "period: raise isostable.points or tighten cycle.rtol")
    if spread > INTERPOLATION_TOL:
        notes.append(f"the circle's Fourier series fits its orbit to {spread:.2e} (relative)"
                     if circle else f"the {spec.points} cycle points resolve the cycle to "
                     f"{spread:.2e} (relative): raise isostable.points")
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
