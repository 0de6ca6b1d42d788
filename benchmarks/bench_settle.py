"""Adaptive horizons: how much a settle tolerance saves, and what it costs in phase.

For each converged bursting-neuron config, N random points of its set A (the psc segment)
are integrated with the config's adaptive horizon at several ``settle_tol`` (the per-period
change of the last-period phase estimate, ``settle_periods`` times in a row), and once with
no settling (the fixed horizon T_max).  Each is compared with the reference the convergence
check uses: the fixed horizon 2 T_max at rtol × ``check.rtol_factor``.  Printed per tolerance:
the fraction of points that settled, RHS evaluations and wall time as ratios to the fixed
horizon measured in the same run, and the largest and 99th-percentile phase distance from the
reference (the check fails a point beyond ``check.threshold``, 1e-3 rad).

Why the converged ML (E) points never settle at 1e-6: the per-period change of the phase
estimate shrinks like |μ|^k, with μ = −0.78 the cycle's slowest Floquet multiplier per
period (`fractaliso cycle`), so it reaches 1e-6 only after about 55 periods, and T_max =
25500 holds 15 periods of T0 = 1698.

Usage: python benchmarks/bench_settle.py [--configs psc_ml_elliptic psc_plant] [--points 256]
                                         [--tols 1e-6,1e-4,3e-4,1e-3]
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from fractaliso_cli import portable
from fractaliso_cli.config import load_config
from fractaliso_cli.experiments.common import resolve_model
from fractaliso_cli.experiments.phase import phase_problem
from fractaliso_cli.integrate.api import Integrator, ode_adaptive_averages

ROOT = Path(__file__).resolve().parents[1]
NEVER = 1e-300  # a settle tolerance no estimate meets: the fixed horizon T_max


def cpu_flags() -> str:
    import llvmlite.binding as llvm

    features = llvm.get_host_cpu_features()
    return f"{llvm.get_host_cpu_name()}, " + ", ".join(
        f"{f} {'yes' if features.get(f, False) else 'no'}" for f in ("avx2", "fma", "avx512f"))


def measure(config: str, n: int, tols: list[float]) -> None:
    cfg, _ = load_config(ROOT / "configs" / f"{config}.toml")
    model, params = resolve_model(cfg)
    problem, _ = phase_problem(cfg, model, params)
    seg = cfg.psc.segment
    x0 = np.tile([float(seg.fixed.get(v, 0.0)) for v in model.variables], (n, 1))
    x0[:, model.index(seg.variable)] = np.random.default_rng(1).uniform(seg.start, seg.stop, n)
    p = np.asarray(problem.params)
    integ = problem.integrator

    def run(tol, t_max, integrator):
        t = time.perf_counter()
        r = ode_adaptive_averages(model, x0, p, omega=problem.omega0,
                                  observable=problem.observable, t_min=problem.min_horizon,
                                  t_max=t_max, tol=tol, settle=problem.settle_periods,
                                  integrator=integrator, radius=problem.radius)
        return r, time.perf_counter() - t

    check = Integrator(integ.method, integ.rtol * cfg.check.rtol_factor, integ.atol)
    ref, _ = run(NEVER, 2 * problem.horizon, check)
    theta_ref = portable.angle(ref.average)

    def distance(r):
        return np.abs(np.angle(np.exp(1j * (portable.angle(r.average) - theta_ref))))

    period = 2 * math.pi / problem.omega0
    print(f"\n{model.name} ({config}): T0 = {period:.1f}, T_max = {problem.horizon:g} "
          f"({problem.horizon / period:.2f} periods), rtol {integ.rtol:g}, settle_periods "
          f"{problem.settle_periods}, {n} random points of A; the config's settle_tol "
          f"{problem.settle_tol:g}")
    fixed, t_fixed = run(NEVER, problem.horizon, integ)
    d = distance(fixed)
    print(f"  {'settle_tol':>10} {'settled':>8} {'evals':>7} {'time':>6} {'max dist':>9} "
          f"{'99%':>8} {'> thr':>6}")
    threshold = cfg.check.threshold
    print(f"  {'(fixed)':>10} {'-':>8} {1.0:7.3f} {1.0:6.2f} {d.max():9.2e} "
          f"{np.quantile(d, 0.99):8.1e} {np.mean(d > threshold):6.1%}")
    for tol in tols:
        r, t = run(tol, problem.horizon, integ)
        d = distance(r)
        print(f"  {tol:10.0e} {np.mean(r.converged):8.0%} "
              f"{r.nfev.sum() / fixed.nfev.sum():7.3f} {t / t_fixed:6.2f} {d.max():9.2e} "
              f"{np.quantile(d, 0.99):8.1e} {np.mean(d > threshold):6.1%}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", nargs="+", default=["psc_ml_elliptic", "psc_plant"])
    ap.add_argument("--points", type=int, default=256)
    ap.add_argument("--tols", default="1e-6,1e-4,3e-4,1e-3")
    args = ap.parse_args()
    print(f"CPU: {cpu_flags()}")
    print("evals and time: ratios to the fixed horizon T_max in the same run; distances in "
          "rad from the convergence check's reference (2 T_max, tighter rtol)")
    for config in args.configs:
        measure(config, args.points, [float(t) for t in args.tols.split(",")])


if __name__ == "__main__":
    main()
