"""What a run will cost, before it runs: the trajectories it integrates (from the config
alone) times the seconds one trajectory takes at the config's settings on this machine
(measured on a small random sample of those very trajectories).

    wall ≈ N · t₁ / W,   CPU-hours = N · t₁ / 3600,

with N the run's trajectories plus its convergence check's, t₁ the CPU seconds one trajectory
took in the sample (CPU time, so that other work on the machine does not inflate it) and W the
workers (the wall time assumes each has a core of its own).  The check re-runs its points at
``rtol · rtol_factor`` and twice the horizon: 2 · rtol_factor^(−1/(q+1)) times a trajectory's
cost, for a method whose error estimate has order q (steps scale as rtol^(−1/(q+1))).  With
``phase.gradient`` each grid point adds t_∇, the CPU seconds of its gradient, timed the same
way.
"""

from __future__ import annotations

import resource
import time
from dataclasses import dataclass, replace

import numpy as np

from ..analysis.phase import PhaseProblem, compute_phases
from ..config import Config
from ..execution.chunks import resolve_workers
from ..execution.phases import run_phases
from ..integrate.tableaus import TABLEAUS

# The calibration times at least this many seconds of trajectories (or all of them).
CALIBRATION_S = 2.0
MIN_SAMPLE = 16  # per worker: two lane groups of 8


@dataclass(frozen=True)
class CostEstimate:
    """A run's predicted cost on this machine."""

    trajectories: int  # the run's own (phases, or phase evaluations of a stratified run)
    check_trajectories: float  # the convergence check's, in trajectories of the run's cost
    core_s_per_trajectory: float  # measured: CPU seconds / trajectories timed
    workers: int
    sample: int  # trajectories timed
    compile_s: float  # first call (compiling kernels not yet cached, and one trajectory)
    peak_memory_mb: float  # of this process after the calibration (one worker's need)
    extras: tuple[tuple[str, float, int], ...] = ()
    """(what, CPU s per point, points timed) of each further stage per point (∇Θ, ψ)."""

    @property
    def core_seconds(self) -> float:
        return ((self.trajectories + self.check_trajectories) * self.core_s_per_trajectory
                + self.trajectories * sum(per_point for _, per_point, _ in self.extras))

    @property
    def wall_s(self) -> float:
        return self.core_seconds / self.workers

    @property
    def cpu_hours(self) -> float:
        return self.core_seconds / 3600.0

    def wall_on(self, workers: int) -> float:
        """The wall time on ``workers`` cores of this machine's speed (a cluster)."""
        return self.core_seconds / workers

    def lines(self) -> list[str]:
        check = f" + {self.check_trajectories:.0f} for the convergence check" \
            if self.check_trajectories else ""
        extras = [f"{what}: {per_point * 1e3:.3g} ms per point per core ({sample} points "
                  "timed)" for what, per_point, sample in self.extras]
        return [
            f"trajectories: {self.trajectories}{check}",
            f"measured: {self.core_s_per_trajectory * 1e3:.3g} ms per trajectory per core "
            f"({self.sample} trajectories of this run timed on {self.workers} "
            f"worker{'s' if self.workers > 1 else ''}; first call {self.compile_s:.1f} s, "
            "compiling included)",
            *extras,
            f"estimated: {_duration(self.wall_s)} wall on {self.workers} "
            f"core{'s' if self.workers > 1 else ''} here, {self.cpu_hours:.3g} CPU-hours; "
            f"on 64 such cores {_duration(self.wall_on(64))}",
            f"memory: about {self.peak_memory_mb:.0f} MB per worker process (this process "
            "after the calibration)",
        ]


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def check_cost_factor(cfg: Config, problem: PhaseProblem) -> float:
    """One convergence-check trajectory in trajectories of the run's cost (module docstring);
    a map's check iterates twice as long."""
    if problem.model.kind == "map":
        return 2.0
    q = TABLEAUS[problem.integrator.method].error_order
    return 2.0 * cfg.check.rtol_factor ** (-1.0 / (q + 1))


def _timed(run, rows: np.ndarray, order: np.ndarray, workers: int) -> tuple[float, int]:
    """(CPU seconds per row, rows timed): ``run`` on the first rows of ``order``, more of them
    until :data:`CALIBRATION_S` are timed (or all).  CPU time, not wall: what the rows cost,
    whatever else shares the cores."""
    k = min(len(rows), MIN_SAMPLE * workers)
    while True:
        c0 = time.process_time()
        run(rows[order[:k]])
        cpu = time.process_time() - c0
        if cpu >= CALIBRATION_S or k == len(rows):
            return cpu / k, k
        k = min(len(rows), int(k * max(2.0, 1.2 * CALIBRATION_S / max(cpu, 1e-3))))


def calibrate(problem: PhaseProblem, rows: np.ndarray, n_total: int, check_points: int,
              check_factor: float, workers: int, seed: int,
              gradient: bool = False) -> CostEstimate:
    """Time random rows of ``rows`` (the run's initial conditions, or a representative set)
    until :data:`CALIBRATION_S` of trajectories are timed, and scale to ``n_total``; with
    ``gradient``, time the phase gradient ∇Θ of random rows the same way."""
    workers = resolve_workers(workers)
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(rows))
    t0 = time.perf_counter()
    compute_phases(problem, rows[order[:1]])
    compile_s = time.perf_counter() - t0
    per_row, k = _timed(lambda x: run_phases(problem, x, workers=workers, progress=False),
                        rows, order, workers)
    extras = []
    if gradient:
        from .phase import phase_gradient

        def run(x):
            return phase_gradient(problem, x, workers=workers, progress=False)

        t0 = time.perf_counter()
        run(rows[order[:1]])
        compile_s += time.perf_counter() - t0
        extras.append(("phase gradient (n + 1 averages, one run of the variational system)",
                       *_timed(run, rows, order, workers)))
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB on Linux
    return CostEstimate(n_total, check_points * check_factor, per_row, workers, k, compile_s,
                        peak, tuple(extras))


def phase_cost(cfg: Config, workers: int | None = None, cycle=None) -> CostEstimate:
    """The cost of `fractaliso phase` on cfg: its grid's trajectories (and with
    ``phase.gradient`` the gradient at each point); ``cycle``: the config's cycle when the
    caller has found it already."""
    from .common import execution_of, grid_points, phase_problem, resolve_model

    model, params = resolve_model(cfg)
    problem, _ = phase_problem(cfg, model, params, cycle)
    _, x0 = grid_points(cfg, model)
    ex = execution_of(cfg.execution, workers)
    return calibrate(problem, x0, len(x0), cfg.check.sample, check_cost_factor(cfg, problem),
                     ex.workers, cfg.seed, gradient=cfg.phase.gradient)


def psc_cost(cfg: Config, workers: int | None = None) -> CostEstimate:
    """The cost of `fractaliso psc` on cfg: the n_pt (1 + 2m) phases of its set A (a stratified
    run: its budget of phase evaluations, timed on the uniform grid's)."""
    from ..config import ConfigError
    from .common import execution_of, phase_problem, resolve_model
    from .psc import direction_vector, neighbour_batch, segment_points

    ps = cfg.psc
    if ps.segment == "auto":
        raise ConfigError("psc.segment", "the cost of an automatically placed set A is known "
                          "once it is placed: run `fractaliso place` on this config and give "
                          "the proposal it prints as [psc.segment]")
    model, params = resolve_model(cfg)
    problem, _ = phase_problem(cfg, model, params)
    eps = np.asarray(ps.epsilons, dtype=float)
    _, x = segment_points(ps.segment, model)
    rows = neighbour_batch(x, direction_vector(model, ps.direction), eps)
    stratified = ps.sampling == "stratified"
    n_total = (ps.budget or len(rows)) if stratified else len(rows)
    check = 0 if stratified else cfg.check.sample  # the stratified path runs no check
    ex = execution_of(cfg.execution, workers)
    return calibrate(problem, rows, n_total, check, check_cost_factor(cfg, problem),
                     ex.workers, cfg.seed)


def isostable_cost(cfg: Config, workers: int | None = None) -> CostEstimate:
    """The cost of `fractaliso isostable` on cfg: its grid's phases, and each point's ψ (the
    point followed until it is close to the cycle), timed on random points of the grid whose
    phases are computed first (after the cycle's part of the run, which it does in full)."""
    from .common import grid_points, phase_problem
    from .isostable import prepare

    pre = prepare(cfg)
    cost = phase_cost(cfg, workers, pre.cycle)
    problem, _ = phase_problem(cfg, pre.model, pre.params, pre.cycle)
    _, x0 = grid_points(cfg, pre.model)
    order = np.random.default_rng(cfg.seed + 1).permutation(len(x0))
    sample = x0[order[:min(len(x0), 4 * MIN_SAMPLE * cost.workers)]]
    phases = compute_phases(problem, sample)
    rows = np.column_stack([sample, phases.phase, phases.status])
    psi = pre.rows_function(cfg.execution.lanes)
    psi(rows[:1])  # compiling
    per_point, k = _timed(psi, rows, np.arange(len(rows)), cost.workers)
    return replace(cost, extras=(*cost.extras, (
        "isostable coordinate (each point followed until close to the cycle)", per_point, k)))
