"""Runge–Kutta methods side by side: evaluations and time per trajectory at the same settings.

For each workload (a model, its converged tolerance and horizon, points near its cycle) every
method of ``--methods`` computes the same phases with the same lane count, alternately,
``--repeat`` times on one thread; the best thread CPU time of each is kept.  It prints RHS
evaluations and microseconds per trajectory, the ratio to DOP853, and each method's largest
phase difference from DOP853 at rtol / 100 (the accuracy bought by those evaluations).

Usage: python benchmarks/bench_methods.py [--workloads vdp,lorenz,fr,ml_e] [--repeat 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from fractaliso_cli.analysis.phase import PhaseProblem, compute_phases, geodesic_distance
from fractaliso_cli.integrate.api import Integrator
from fractaliso_cli.integrate.lanes import host_lanes, resolve_lanes
from fractaliso_cli.integrate.tableaus import METHODS
from fractaliso_cli.models import get_model

# name: (model, rtol, horizon, window): the converged settings of the shipped configs
WORKLOADS = {
    "vdp": ("vdp", 1e-6, 100.0, "full"),
    "lorenz": ("lorenz", 1e-9, 50.0, "full"),
    "fr": ("fitzhugh_rinzel", 1e-10, 4000.0, "last_period"),
    "ml_e": ("ml_elliptic", 1e-10, 8500.0, "last_period"),
}


def _problem(model, rtol, horizon, window, method):
    return PhaseProblem(model, tuple(model.parameter_vector()), model.omega0_paper,
                        model.index(model.observable), horizon, window,
                        Integrator(method, rtol, 1e-300), model.domain_radius)


def _timed(pb, x0):
    """(the phases of x0, the thread CPU seconds they took)."""
    t0 = time.thread_time()
    res = compute_phases(pb, x0)
    return res, time.thread_time() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workloads", default=",".join(WORKLOADS))
    ap.add_argument("--methods", default=",".join(METHODS))
    ap.add_argument("--points", type=int, default=16)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    methods = args.methods.split(",")
    lanes = resolve_lanes("auto", args.points)
    print(f"lanes {lanes} (host {host_lanes()}), {args.points} points, best of {args.repeat}")
    rng = np.random.default_rng(1)
    for name in args.workloads.split(","):
        model_name, rtol, horizon, window = WORKLOADS[name]
        m = get_model(model_name)
        base = np.array(m.reference.point)
        x0 = base + 0.02 * np.maximum(np.abs(base), 0.1) * rng.standard_normal(
            (args.points, m.dim))
        ref = compute_phases(_problem(m, rtol / 100, horizon, window, "DOP853"), x0).phase
        best = {k: np.inf for k in methods}
        res = {}
        for _ in range(args.repeat):
            for k in methods:
                pb = _problem(m, rtol, horizon, window, k)
                compute_phases(pb, x0[:lanes])  # compiled before timing
                res[k], took = _timed(pb, x0)
                best[k] = min(best[k], took)
        print(f"{name} ({model_name}, rtol {rtol:g}, T {horizon:g}):")
        for k in methods:
            nfev = float(np.mean(res[k].nfev))
            us = 1e6 * best[k] / args.points
            err = float(np.nanmax(geodesic_distance(res[k].phase, ref)))
            ratio = best["DOP853"] / best[k] if "DOP853" in best else float("nan")
            print(f"  {k:7s} {nfev:10.0f} evaluations  {us:10.0f} us/trajectory  "
                  f"DOP853/this {ratio:5.2f}x  max |Δθ| vs DOP853 at rtol/100 {err:.1e}")


if __name__ == "__main__":
    main()
