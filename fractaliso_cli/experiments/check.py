"""Convergence check: is a computed phase converged?

A seeded random sample of the run's initial conditions is recomputed at a tighter tolerance
(rtol × rtol_factor) and a longer horizon (T × horizon_factor, fixed, not adaptive); the check
reports the share of points whose phase moved by more than ``threshold`` rad, with the largest
and median change.  A common shift of every phase is removed first: with an inexact ω0 the
Fourier-average phase turns by δω·T as the horizon grows (errata: up to 0.13 rad for the
paper's ML square-wave ω0), which moves no isochron and no sensitivity coefficient.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import portable
from ..analysis.phase import PhaseProblem, geodesic_distance
from ..config import CheckSpec
from ..execution.phases import run_phases
from ..integrate.api import Integrator
from ..results import ConvergenceCheck


def tightened(problem: PhaseProblem, spec: CheckSpec) -> PhaseProblem:
    integ = problem.integrator
    tighter = Integrator(integ.method, integ.rtol * spec.rtol_factor,
                         min(integ.atol, integ.atol * spec.rtol_factor), integ.max_steps,
                         integ.first_step, integ.max_step)
    horizon = problem.horizon * spec.horizon_factor
    if problem.model.kind == "map":
        horizon = float(round(horizon))
    return dataclasses.replace(problem, integrator=tighter, horizon=horizon, adaptive=False)


def convergence_check(problem: PhaseProblem, x0: np.ndarray, phase: np.ndarray,
                      spec: CheckSpec, seed: int, *, workers: int = 0) -> ConvergenceCheck:
    """Re-run ``spec.sample`` rows of x0 (seeded) and compare with their computed ``phase``."""
    rng = np.random.default_rng([seed, 0x636865636B])  # keyed: independent of other draws
    k = min(spec.sample, len(x0))
    idx = np.sort(rng.choice(len(x0), size=k, replace=False))
    ref_problem = tightened(problem, spec)
    ref, _ = run_phases(ref_problem, x0[idx], workers=workers, progress=False, label="check")
    diff = portable.wrap_angle(ref.phase - phase[idx])
    ok = np.isfinite(diff)
    # The median, not the circular mean: a few O(1) changes near the phaseless set must not
    # pull the common shift (which is small: δω·T) away from the bulk.
    shift = float(np.median(diff[ok])) if ok.any() else 0.0
    change = geodesic_distance(diff, shift)
    both_nan = np.isnan(phase[idx]) & np.isnan(ref.phase)
    change[both_nan] = 0.0  # outside the basin at both settings: agreed
    finite = change[np.isfinite(change)]
    failed = np.mean(~(change <= spec.threshold)) if k else 0.0
    return ConvergenceCheck(idx, ref.phase, change, shift, ref_problem.integrator.rtol,
                            ref_problem.horizon, spec.threshold, float(failed),
                            float(finite.max()) if finite.size else np.nan,
                            float(np.median(finite)) if finite.size else np.nan,
                            spec.max_fraction)
