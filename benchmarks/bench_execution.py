"""Execution-layer benchmark (issue 3): core scaling and Dask overhead on the Lorenz workload.

Θ for N points of the paper's Lorenz segment x ∈ [−48.8, −48.75], y = 100, z = 319
(T = 50, rtol 1e-9, DOP853, g = x).  Prints, all measured in this run:

* speed-up from 1 to 2 local worker threads (target >= 1.8x);
* a 2-worker dask.distributed LocalCluster (processes, one thread each) against 2 local
  threads at the same core count: the overhead of the Dask path (target <= 10%), which also
  answers "threads or processes" for the local default.

Usage: python benchmarks/bench_execution.py [--n 400] [--repeat 2]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from fractaliso_cli.analysis.phase import PhaseProblem
from fractaliso_cli.execution.phases import run_phases
from fractaliso_cli.integrate.api import Integrator
from fractaliso_cli.models import get_model


def lorenz_workload(n: int):
    m = get_model("lorenz")
    problem = PhaseProblem(m, tuple(m.parameter_vector()), m.omega0_paper, 0, 50.0, "full",
                           Integrator("DOP853", 1e-9, 1e-300), m.domain_radius)
    x0 = np.column_stack([np.linspace(-48.8, -48.75, n), np.full(n, 100.0), np.full(n, 319.0)])
    return problem, x0


def best_time(fn, repeat: int) -> tuple[float, object]:
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=400, help="initial conditions (default 400)")
    ap.add_argument("--repeat", type=int, default=2, help="best of this many runs")
    args = ap.parse_args()
    problem, x0 = lorenz_workload(args.n)
    run_phases(problem, x0[:2], workers=1, progress=False)  # compile / load kernels

    t1, r1 = best_time(lambda: run_phases(problem, x0, workers=1, progress=False)[0],
                       args.repeat)
    t2, r2 = best_time(lambda: run_phases(problem, x0, workers=2, progress=False)[0],
                       args.repeat)
    assert np.array_equal(r1.phase, r2.phase, equal_nan=True)

    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        # Warm the workers (kernel import/compile once per worker), as a long run would.
        client.run(lambda: run_phases(problem, x0[:2], workers=1, progress=False))
        td, rd = best_time(lambda: run_phases(problem, x0, scheduler=cluster.scheduler_address,
                                              progress=False)[0], args.repeat)
    assert np.array_equal(r1.phase, rd.phase, equal_nan=True)

    n = args.n
    print(f"Lorenz phase workload, N = {n}, T = 50, rtol 1e-9 (best of {args.repeat})")
    print(f"{'setting':<36}{'wall s':>9}{'traj/s':>10}")
    for label, t in (("local, 1 thread", t1), ("local, 2 threads", t2),
                     ("dask LocalCluster, 2 processes", td)):
        print(f"{label:<36}{t:>9.3f}{n / t:>10.1f}")
    speedup = t1 / t2
    overhead = td / t2 - 1.0
    print(f"speed-up 1 -> 2 cores: {speedup:.2f}x  (target >= 1.8x: "
          f"{'met' if speedup >= 1.8 else 'NOT met'})")
    print(f"Dask overhead vs local at 2 cores: {100 * overhead:+.1f}%  (target <= 10%: "
          f"{'met' if overhead <= 0.10 else 'NOT met'})")
    print("results identical across the three settings: yes")


if __name__ == "__main__":
    main()
