"""FTLE against phase on the same Lorenz grid (issue 7): trajectories per second of the
12-state variational system (T = 10) and of the phase (T = 50), measured in the same run.

Usage: python benchmarks/bench_ftle.py [--num 100]   (the issue's grid is --num 500)
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from fractaliso_cli.analysis.phase import PhaseProblem
from fractaliso_cli.execution.engine import run_chunked
from fractaliso_cli.execution.phases import run_phases
from fractaliso_cli.experiments.ftle import FTLE_FIELDS, ftle_arrays
from fractaliso_cli.integrate.api import Integrator
from fractaliso_cli.models import get_model


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--num", type=int, default=100, help="grid points per axis")
    args = ap.parse_args()
    m = get_model("lorenz")
    p = m.parameter_vector()
    xs, ys = np.linspace(-60, 60, args.num), np.linspace(-160, 160, args.num)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    x0 = np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, 319.0)])
    integ = Integrator("DOP853", 1e-9)
    from functools import partial

    compute = partial(ftle_arrays, m, tuple(p), 10.0, integ, m.domain_radius)
    run_chunked(compute, x0[:2], FTLE_FIELDS, workers=1, progress=False)
    problem = PhaseProblem(m, tuple(p), m.omega0_paper, 0, 50.0, "full", integ, m.domain_radius)
    run_phases(problem, x0[:2], workers=1, progress=False)
    t0 = time.perf_counter()
    out, _ = run_chunked(compute, x0, FTLE_FIELDS, progress=False)
    t_ftle = time.perf_counter() - t0
    t0 = time.perf_counter()
    res, _ = run_phases(problem, x0, progress=False)
    t_phase = time.perf_counter() - t0
    n = len(x0)
    print(f"Lorenz z = 319 grid {args.num} x {args.num} ({n} trajectories), all cores")
    print(f"ftle  (T = 10, 12 states): {n / t_ftle:8.1f} traj/s, {out['nfev'].mean():9.0f} "
          f"RHS evals/traj, {t_ftle:7.1f} s")
    print(f"phase (T = 50,  3 states): {n / t_phase:8.1f} traj/s, {res.nfev.mean():9.0f} "
          f"RHS evals/traj, {t_phase:7.1f} s")
    print(f"ftle is {t_ftle / t_phase:.2f}x the phase's wall time on the same grid; per RHS "
          f"evaluation {(t_ftle / out['nfev'].sum()) / (t_phase / res.nfev.sum()):.2f}x")
    print(f"extrapolated to 500 x 500: ftle {250000 / (n / t_ftle) / 60:.1f} min, phase "
          f"{250000 / (n / t_phase) / 60:.1f} min")


if __name__ == "__main__":
    main()
