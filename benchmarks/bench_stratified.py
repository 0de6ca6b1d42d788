"""Phase evaluations and wall time to reach a standard error of 0.02 on β: uniform sampling of
A against adaptive stratified sampling (analysis.stratified), on the Cantor parity phase
(β = ln2/ln3, tests/test_sensitivity.py).

For each ε range and each sampler, β is computed for ``--seeds`` seeds at a ladder of sample
sizes; the standard error is the spread over seeds, and the cost to reach the target comes from
a power law SE = a N^b fitted over the ladder (a target below the ladder's smallest SE is
an extrapolation; the variance ratio at equal evaluations is printed per size, measured).
Every number is measured in this run.

Usage: python benchmarks/bench_stratified.py [--seeds 12] [--target 0.02]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from fractaliso_cli.analysis.sensitivity import (
    fit_power_law,
    mean_sensitivity,
    two_point_sensitivity,
)
from fractaliso_cli.analysis.stratified import stratified_sensitivity

LN2_LN3 = np.log(2) / np.log(3)
RANGES = {"1e-6..1e-2": (1e-6, 1e-2), "1e-8..1e-2": (1e-8, 1e-2), "1e-7..1e-4": (1e-7, 1e-4)}
SIZES = [500, 1000, 2000, 4000, 8000, 16000]


def cantor_parity_phase(x, digits=30):
    """π on the removed middle thirds of odd level, 0 elsewhere (as in the tests)."""
    x = np.asarray(x, dtype=float).copy()
    level = np.zeros(x.shape, dtype=int)
    for k in range(1, digits + 1):
        x *= 3.0
        d = np.floor(x)
        x -= d
        level[(d == 1) & (level == 0)] = k
    return np.where(level % 2 == 1, np.pi, 0.0)


def _pairs(eps):
    def f(x):
        th = cantor_parity_phase
        return two_point_sensitivity(th(x), th(x[:, None] - eps), th(x[:, None] + eps))
    return f


def _uniform(eps, n, seed):
    x = np.random.default_rng(10_000 + seed).uniform(0.0, 1.0, n)
    return 1.0 - fit_power_law(eps, mean_sensitivity(_pairs(eps)(x)), lo=0,
                               hi=len(eps) - 1).slope


def _stratified(eps, n, seed):
    res = stratified_sensitivity(_pairs(eps), (0.0, 1.0), eps, n * (1 + 2 * len(eps)),
                                 seed=seed, center_phase=cantor_parity_phase,
                                 fit_range=(eps[0], eps[-1]), n_boot=0)
    return res.beta


def _cost_to(target, sizes, ses):
    """Points needed for SE = target from a least-squares power law SE = a N^b over the
    ladder (b ≈ −1/2 for uniform sampling; steeper for the stratified sampler, whose strata
    get finer as the budget grows); returns (points, b)."""
    b, loga = np.polyfit(np.log(sizes), np.log(ses), 1)
    return float(np.exp((np.log(target) - loga) / b)), float(b)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=12)
    ap.add_argument("--target", type=float, default=0.02)
    ap.add_argument("--also", type=float, default=0.005, help="a second, smaller target SE")
    ap.add_argument("--m", type=int, default=13, help="values of epsilon")
    a = ap.parse_args()
    print(f"Cantor parity phase, beta = ln2/ln3 = {LN2_LN3:.4f}; target SE(beta) = "
          f"{a.target}; {a.seeds} seeds per size; {a.m} epsilon, 1 + 2m phase evaluations "
          "per point")
    for name, (lo, hi) in RANGES.items():
        eps = np.geomspace(lo, hi, a.m)
        epp = 1 + 2 * a.m
        out = {}
        for label, fn in (("uniform", _uniform), ("stratified", _stratified)):
            ses, walls, means = [], [], []
            for n in SIZES:
                t0 = time.perf_counter()
                b = [fn(eps, n, s) for s in range(a.seeds)]
                walls.append((time.perf_counter() - t0) / a.seeds)
                ses.append(float(np.std(b, ddof=1)))
                means.append(float(np.mean(b)))
            slope = _cost_to(a.target, SIZES, ses)[1]
            wall_per_point = np.median(np.array(walls) / np.array(SIZES))
            out[label] = [_cost_to(t, SIZES, ses)[0] for t in (a.target, a.also)]
            out[label + "_se"] = np.array(ses)
            print(f"[{name}] {label:>10}: SE(beta) at n = {SIZES}: "
                  + ", ".join(f"{s:.4f}" for s in ses)
                  + f"; SE ~ n^{slope:.2f}; mean beta at the largest n {means[-1]:.4f}")
            for t, need in zip((a.target, a.also), out[label]):
                print(f"[{name}] {label:>10}: {need:8.0f} points = {need * epp:10.0f} phase "
                      f"evaluations, {need * wall_per_point:6.2f} s (this phase function) to "
                      f"SE {t}")
        ratio = (out["uniform_se"] / out["stratified_se"]) ** 2
        print(f"[{name}] variance ratio at equal evaluations, n = {SIZES}: "
              + ", ".join(f"{r:.1f}" for r in ratio) + " (measured, no extrapolation)")
        for k, t in enumerate((a.target, a.also)):
            print(f"[{name}] saving (uniform / stratified evaluations): "
                  f"{out['uniform'][k] / out['stratified'][k]:.1f}x at SE {t}")


if __name__ == "__main__":
    main()
