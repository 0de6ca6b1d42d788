"""Adaptive horizon against the fixed horizon that reaches the same accuracy (issue 5).

For each workload, a reference phase is computed at a long fixed horizon and tight rtol; the
adaptive run (settle_tol) and fixed horizons T are compared with it, and the cheapest fixed T
that reaches the adaptive run's accuracy is reported with its RHS evaluations and wall time.
Every number is measured in this run; ω0 is the cycle's (computed), since an adaptive horizon
needs an accurate ω0.

Usage: python benchmarks/bench_adaptive.py [--n 40] [--workloads vdp,lorenz,fr,mle]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from fractaliso_cli.analysis.cycle import ode_cycle
from fractaliso_cli.analysis.phase import PhaseProblem, geodesic_distance
from fractaliso_cli.execution.phases import run_phases
from fractaliso_cli.integrate.api import Integrator
from fractaliso_cli.models import get_model

# name: (model, segment builder, rtol, candidate fixed horizons, T_max, reference T)
WORKLOADS = {
    "vdp": ("vdp", lambda n: np.column_stack([np.linspace(-0.5, 0.5, n), np.zeros(n)]),
            1e-10, [25, 50, 100, 200], 200.0, 400.0),
    "lorenz": ("lorenz", lambda n: np.column_stack([np.linspace(-48.8, -48.75, n),
                                                    np.full(n, 100.0), np.full(n, 319.0)]),
               1e-10, [10, 20, 50, 100], 100.0, 200.0),
    "fr": ("fitzhugh_rinzel", lambda n: np.column_stack([np.full(n, -1.0),
                                                         np.linspace(-0.5, 0.5, n),
                                                         np.full(n, 0.01)]),
           1e-11, [4000, 8000, 12000, 24000], 24000.0, 48000.0),
    "mle": ("ml_elliptic", lambda n: np.column_stack([np.full(n, 30.0), np.linspace(0, 0.5, n),
                                                      np.full(n, 16.0)]),
            1e-10, [8500, 17000, 25500, 34000], 34000.0, 68000.0),
}


def timed(problem, x0):
    t0 = time.perf_counter()
    res, _ = run_phases(problem, x0, workers=0, progress=False)
    return res, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=40)
    ap.add_argument("--workloads", default="vdp,lorenz,fr,mle")
    ap.add_argument("--settle-tol", type=float, default=1e-8)
    args = ap.parse_args()
    print(f"{'workload':<9}{'setting':<36}{'max |dTheta|':>13}{'p99 |dTheta|':>13}"
          f"{'RHS evals':>13}{'wall s':>9}")
    for key in args.workloads.split(","):
        name, seg, rtol, horizons, t_max, t_ref = WORKLOADS[key]
        m = get_model(name)
        p = m.parameter_vector()
        integ = Integrator("DOP853", rtol)
        cyc = ode_cycle(m, p, np.array(m.reference.point), period_guess=2 * np.pi /
                        m.omega0_paper, observable=m.index(m.observable),
                        integrator=Integrator("DOP853", 1e-11, 1e-12), n_points=10,
                        range_samples=1000)
        base = PhaseProblem(m, tuple(p), cyc.omega0, m.index(m.observable), t_ref,
                            "last_period", integ, m.domain_radius)
        x0 = seg(args.n)
        run_phases(base, x0[:2], workers=1, progress=False)  # compile
        ref, _ = timed(base, x0)
        rows = []
        ad = dataclasses.replace(base, horizon=t_max, adaptive=True,
                                 settle_tol=args.settle_tol)
        run_phases(ad, x0[:2], workers=1, progress=False)  # compile the adaptive kernel
        res, wall = timed(ad, x0)
        err = geodesic_distance(res.phase, ref.phase)
        settled = int(np.count_nonzero(res.converged == 1))
        rows.append((f"adaptive (<= {t_max:g}), {settled}/{len(x0)} settled", err,
                     res.nfev.sum(), wall))
        target = np.nanpercentile(err, 99)
        best = None
        for T in horizons:
            res_t, wall_t = timed(dataclasses.replace(base, horizon=float(T)), x0)
            e = geodesic_distance(res_t.phase, ref.phase)
            rows.append((f"fixed T = {T:g}", e, res_t.nfev.sum(), wall_t))
            if best is None and np.nanpercentile(e, 99) <= max(target, 1e-12) * 1.5:
                best = rows[-1]
        for label, e, nfev, w in rows:
            print(f"{key:<9}{label:<36}{np.nanmax(e):>13.2e}{np.nanpercentile(e, 99):>13.2e}"
                  f"{nfev:>13,}{w:>9.2f}")
        if best is not None:
            print(f"{key:<9}adaptive vs {best[0]}: RHS evals x{rows[0][2] / best[2]:.2f}, "
                  f"wall x{rows[0][3] / best[3]:.2f} (same p99 accuracy)")
        else:
            print(f"{key:<9}no fixed horizon in {horizons} reaches the adaptive accuracy")


if __name__ == "__main__":
    main()
