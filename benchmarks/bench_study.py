"""FitzHugh–Rinzel horizon study: continuing stored trajectories against recomputing each
horizon from scratch (issue 10).

Both arms compute Θ for the same batch (the paper's segment with its ± ε neighbours) at every
horizon of the study, through the same execution layer on all cores.  The scratch arm runs
each T from t = 0; the continuation arm carries the end states (time, state, step size,
quadrature) of one horizon into the next.  Printed: wall time and RHS evaluations of each arm,
their ratio, and the largest phase difference between the arms at each T (tolerance level).

Usage: python benchmarks/bench_study.py [--n 40] [--horizons 4000,8000,12000,24000]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from fractaliso_cli.analysis.cycle import ode_cycle
from fractaliso_cli.analysis.phase import PhaseProblem, geodesic_distance
from fractaliso_cli.execution.phases import continuation_of, run_continued, run_phases
from fractaliso_cli.experiments.psc import neighbour_batch
from fractaliso_cli.integrate.api import FourierContinuation, Integrator
from fractaliso_cli.models import get_model


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=40, help="sample points on the segment")
    ap.add_argument("--horizons", default="4000,8000,12000,24000")
    ap.add_argument("--rtol", type=float, default=1e-8)
    args = ap.parse_args()
    horizons = [float(h) for h in args.horizons.split(",")]
    m = get_model("fitzhugh_rinzel")
    p = m.parameter_vector()
    integ = Integrator("DOP853", args.rtol, 1e-300)
    omega0 = ode_cycle(m, p, np.array(m.reference.point), period_guess=2 * np.pi /
                       m.omega0_paper, observable=m.index(m.observable),
                       integrator=Integrator("DOP853", 1e-11, 1e-300)).omega0
    x = np.column_stack([np.full(args.n, -1.0), np.linspace(-0.5, 0.5, args.n),
                         np.full(args.n, 0.01)])
    batch = neighbour_batch(x, np.array([1.0, 0.0, 0.0]), np.geomspace(1e-8, 1e-1, 6))
    base = PhaseProblem(m, tuple(p), omega0, m.index(m.observable), horizons[0], "last_period",
                        integ, m.domain_radius)
    # compile both kernels outside the timings
    run_phases(base, batch[:2], progress=False)
    run_continued(base, FourierContinuation.start(batch[:2]), 1.0, 0.0, progress=False)

    t0 = time.perf_counter()
    scratch, scratch_nfev = {}, 0
    for T in horizons:
        res, _ = run_phases(dataclasses.replace(base, horizon=T), batch, progress=False)
        scratch[T] = res.phase
        scratch_nfev += int(res.nfev.sum())
    scratch_s = time.perf_counter() - t0

    t0 = time.perf_counter()
    state, prev_t, cont = FourierContinuation.start(batch), 0.0, {}
    for T in horizons:
        pb = dataclasses.replace(base, horizon=T)
        if pb.window_start < prev_t:
            raise SystemExit(f"T = {T:g}: the window starts before {prev_t:g}; space the "
                             "horizons at least one period apart")
        state.acc[:] = 0.0
        out, _ = run_continued(pb, state, T, pb.window_start, progress=False)
        state, prev_t, cont[T] = continuation_of(out), T, out["phase"]
    cont_s = time.perf_counter() - t0
    cont_nfev = int(state.nfev.sum())

    print(f"FitzHugh-Rinzel horizon study: {len(batch)} trajectories, rtol {args.rtol:g}, "
          f"T = {', '.join(f'{h:g}' for h in horizons)}")
    print(f"{'arm':<14}{'wall s':>9}{'RHS evals':>14}")
    print(f"{'from scratch':<14}{scratch_s:>9.2f}{scratch_nfev:>14,}")
    print(f"{'continued':<14}{cont_s:>9.2f}{cont_nfev:>14,}")
    print(f"speed-up {scratch_s / cont_s:.2f}x in wall time, "
          f"{scratch_nfev / cont_nfev:.2f}x in RHS evaluations "
          f"(ideal sum(T)/max(T) = {sum(horizons) / max(horizons):.2f}x)")
    for T in horizons:
        d = geodesic_distance(scratch[T], cont[T])
        print(f"  T = {T:>7g}: |Theta_continued - Theta_scratch| median {np.nanmedian(d):.1e}, "
              f"max {np.nanmax(d):.1e} rad; {100 * np.mean(d > 1e-3):.1f}% above 1e-3 rad")
    # The tolerance level itself: the scratch run against one at rtol / 10, at the largest T.
    T = horizons[-1]
    tight = dataclasses.replace(base, horizon=T, integrator=dataclasses.replace(
        integ, rtol=args.rtol / 10))
    res, _ = run_phases(tight, batch, progress=False)
    d = geodesic_distance(scratch[T], res.phase)
    print(f"  reference, T = {T:g}: |Theta(rtol) - Theta(rtol/10)| median "
          f"{np.nanmedian(d):.1e}, max {np.nanmax(d):.1e} rad; {100 * np.mean(d > 1e-3):.1f}% "
          "above 1e-3 rad (points whose phase the tolerance does not fix)")


if __name__ == "__main__":
    main()
