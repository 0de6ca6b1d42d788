"""fractaliso_cli.integrate.vmath against math.* (libm) in a lane loop, in one run.

Each function runs in the loop the lane kernels use: an outer loop over steps, an inner
``for l in range(8)`` over lanes, compiled with the SLP vectorizer on (``slp_vectorized``) and
the lanes' arguments advancing through the function's range; the vmath and the math version
are timed alternately, best of ``--repeat`` (thread CPU time of a warm compiled function).  It
prints ns per evaluation, the ratio math/vmath, and whether the vmath loop was vectorized
(packed double operations in its machine code, no scalar ones).  The "model" line is a
Morris-Lecar right-hand side with one exponential synapse, 8 lanes, explicit Euler steps.

Usage::

    python benchmarks/bench_vmath.py                 # ~1 min on 2 cores
    python benchmarks/bench_vmath.py --steps 200000 --repeat 9 --functions exp,log,model
"""

from __future__ import annotations

import argparse
import math
import platform
import sys
import time
from pathlib import Path

import numba
import numpy as np
from numba import njit

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_compile import cpu_flags  # noqa: E402

from fractaliso_cli.integrate import vmath  # noqa: E402
from fractaliso_cli.integrate.lanes import slp_vectorized, vector_ops  # noqa: E402

LANES = 8


def _unary(f):
    @njit(nogil=True, error_model="numpy")
    def run(s, n, dx):
        # s[:8] the arguments, s[8:16] the sums of the results (so nothing is dead code)
        for _ in range(n):
            for l in range(LANES):
                s[LANES + l] += f(s[l])
                s[l] += dx
    return run


def _binary(f):
    @njit(nogil=True, error_model="numpy")
    def run(s, n, dx):
        # s[16:24] the second arguments
        for _ in range(n):
            for l in range(LANES):
                s[LANES + l] += f(s[l], s[2 * LANES + l])
                s[l] += dx
    return run


@njit(inline="always")
def _vm_sincos(x):
    s, c = vmath.sincos(x)
    return s + c


@njit(inline="always")
def _math_sincos(x):
    return math.sin(x) + math.cos(x)


@njit(inline="always")
def _vm_sincos_cw(x):
    s, c = vmath.sincos_cw(x)
    return s + c


@njit(inline="always")
def _math_pow(x, y):
    return math.pow(x, y)


def _model(tanh, cosh, exp):
    """Morris-Lecar (Rinzel-Ermentrout) plus an exponential synapse, explicit Euler."""
    @njit(nogil=True, error_model="numpy")
    def run(s, n, h):
        # s[0:8] V, s[8:16] w, s[16:24] the synaptic gate
        for _ in range(n):
            for l in range(LANES):
                v = s[l]
                w = s[LANES + l]
                g = s[2 * LANES + l]
                m_inf = 0.5 * (1.0 + tanh((v + 1.2) / 18.0))
                w_inf = 0.5 * (1.0 + tanh((v - 12.0) / 17.4))
                rate = 0.067 * cosh((v - 12.0) / 34.8)
                s_inf = 1.0 / (1.0 + exp(-(v + 10.0) / 5.0))
                dv = (90.0 - 2.0 * (v + 60.0) - 4.0 * m_inf * (v - 120.0) - 8.0 * w * (v + 84.0)
                      - 0.5 * g * v) / 20.0
                s[l] = v + h * dv
                s[LANES + l] = w + h * rate * (w_inf - w)
                s[2 * LANES + l] = g + h * (s_inf - g) * 0.1
    return run


@njit(inline="always")
def _m_tanh(x):
    return math.tanh(x)


@njit(inline="always")
def _m_cosh(x):
    return math.cosh(x)


@njit(inline="always")
def _m_exp(x):
    return math.exp(x)


# name: (vmath version, math version, argument range, second argument range or None)
CASES = {
    "exp": (vmath.exp, _m_exp, (-5.0, 5.0), None),
    "expm1": (vmath.expm1, njit(inline="always")(lambda x: math.expm1(x)), (-1.0, 1.0), None),
    "log": (vmath.log, njit(inline="always")(lambda x: math.log(x)), (0.1, 100.0), None),
    "sin": (vmath.sin, njit(inline="always")(lambda x: math.sin(x)), (-10.0, 10.0), None),
    "cos": (vmath.cos, njit(inline="always")(lambda x: math.cos(x)), (-10.0, 10.0), None),
    "sincos": (_vm_sincos, _math_sincos, (-10.0, 10.0), None),
    "sincos_cw": (_vm_sincos_cw, _math_sincos, (-10.0, 10.0), None),
    "tanh": (vmath.tanh, _m_tanh, (-3.0, 3.0), None),
    "cosh": (vmath.cosh, _m_cosh, (-3.0, 3.0), None),
    "sinh": (vmath.sinh, njit(inline="always")(lambda x: math.sinh(x)), (-3.0, 3.0), None),
    "pow": (vmath.pow, _math_pow, (0.1, 10.0), (0.5, 3.0)),
}


def _state(lo, hi, second, steps):
    """Arguments spread over the first half of [lo, hi], advancing by dx to its end."""
    s = np.zeros(3 * LANES)
    s[:LANES] = np.linspace(lo, lo + 0.5 * (hi - lo), LANES)
    if second is not None:
        s[2 * LANES:] = np.linspace(second[0], second[1], LANES)
    return s, 0.5 * (hi - lo) / steps


def best_pair(runs, states, args, repeat):
    """Best thread CPU time of each run over ``repeat`` alternating rounds."""
    best = [math.inf] * len(runs)
    for _ in range(repeat):
        for i, run in enumerate(runs):
            s = states[i].copy()
            t0 = time.thread_time()
            run(s, *args)
            best[i] = min(best[i], time.thread_time() - t0)
    return best


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--functions", default=",".join([*CASES, "model"]))
    ap.add_argument("--steps", type=int, default=100_000, help="outer steps per timed run")
    ap.add_argument("--repeat", type=int, default=7, help="best of this many (>= 5)")
    args = ap.parse_args(argv)
    repeat = max(5, args.repeat)
    names = [k.strip() for k in args.functions.split(",") if k.strip()]
    unknown = [k for k in names if k not in CASES and k != "model"]
    if unknown:
        ap.error(f"unknown function(s) {', '.join(unknown)}")
    t_start = time.perf_counter()
    n = args.steps
    rows = []
    for name in [k for k in names if k in CASES]:
        vf, mf, (lo, hi), second = CASES[name]
        make = _binary if second is not None else _unary
        state, dx = _state(lo, hi, second, n)
        runs = [make(vf), make(mf)]
        with slp_vectorized():
            for run in runs:
                run(state.copy(), 10, dx)  # compile
        tv, tm = best_pair(runs, [state, state], (n, dx), repeat)
        packed, scalar = vector_ops(runs[0])
        rows.append((name, f"[{lo:g}, {hi:g}]", tv, tm, packed, scalar))
    if "model" in names:
        state = np.zeros(3 * LANES)
        state[:LANES] = np.linspace(-60.0, 20.0, LANES)
        state[LANES:2 * LANES] = np.linspace(0.0, 0.4, LANES)
        runs = [_model(vmath.tanh, vmath.cosh, vmath.exp), _model(_m_tanh, _m_cosh, _m_exp)]
        with slp_vectorized():
            for run in runs:
                run(state.copy(), 10, 0.01)
        tv, tm = best_pair(runs, [state, state], (n, 0.01), repeat)
        packed, scalar = vector_ops(runs[0])
        rows.append(("model", "ML rhs: 2 tanh, cosh, exp", tv, tm, packed, scalar))

    evals = n * LANES
    print(f"fractaliso vmath benchmark: python {platform.python_version()}, numba "
          f"{numba.__version__}, {LANES} lanes, {n} steps, best of {repeat} (thread CPU time); "
          f"total {time.perf_counter() - t_start:.0f} s")
    print(f"cpu: {cpu_flags()}")
    print(f"{'function':10s} {'arguments':26s} {'vmath ns':>9s} {'math ns':>9s} {'math/vmath':>10s}"
          f"  vectorized (packed/scalar FP ops)")
    for name, rng, tv, tm, packed, scalar in rows:
        vec = "yes" if packed and not scalar else "NO"
        print(f"{name:10s} {rng:26s} {tv / evals * 1e9:9.2f} {tm / evals * 1e9:9.2f} "
              f"{tm / tv:9.2f}x  {vec} ({packed}/{scalar})")
    print("ns per evaluation per lane (model: per right-hand side); sincos rows: sin + cos of "
          "one argument, math's fused by LLVM into one sincos call")


if __name__ == "__main__":
    main()
