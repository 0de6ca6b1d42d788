"""Lane kernels against the scalar kernels, per core, in one run.

For each workload the same small batch is integrated by ``ode_fourier_averages`` with
``lanes=1`` (the scalar kernels) and ``lanes=L`` (L trajectories in lockstep), alternately,
``--repeat`` times on one thread; the best CPU time of each is kept (thread CPU time, robust
to other load on the machine).  It prints trajectories/s per core, ns per RHS evaluation, the
scalar floor of ``bench_phase.py`` (one compiled rhs + g cos/sin per evaluation), the ratios,
and whether the two paths gave bitwise-equal results.

Usage::

    python benchmarks/bench_lanes.py                     # all workloads, < 5 min
    python benchmarks/bench_lanes.py --workloads lorenz,vdp --lanes 4 --repeat 5
"""

from __future__ import annotations

import argparse
import math
import platform
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_phase import _floor_loop  # noqa: E402

from fractaliso_cli.analysis.phase import PhaseProblem  # noqa: E402
from fractaliso_cli.integrate.api import Integrator, ode_fourier_averages  # noqa: E402
from fractaliso_cli.integrate.lanes import host_lanes  # noqa: E402
from fractaliso_cli.models import get_model  # noqa: E402

TARGET = 2.0  # lanes speed-up per core over the scalar kernels
FLOOR_EVALS = 1_000_000


@dataclass(frozen=True)
class Workload:
    key: str
    model: str
    horizon: float
    rtol: float
    window: str  # "full" or "last_period"
    n: int
    spread: float  # relative spread of the points around the reference cycle
    note: str = ""


WORKLOADS = {w.key: w for w in [
    Workload("lorenz", "lorenz", 50.0, 1e-9, "full", 16, 0.02),
    Workload("fr", "fitzhugh_rinzel", 4000.0, 1e-6, "last_period", 16, 0.3),
    Workload("vdp", "vdp", 100.0, 1e-6, "full", 64, 0.5),
    Workload("ml_e", "ml_elliptic", 5200.0, 1e-10, "last_period", 16, 0.1,
             "rtol of the converged runs, ~3 periods (they use up to 25500, adaptive)"),
    Workload("plant", "plant", 22000.0, 1e-10, "last_period", 8, 0.02,
             "rtol of the converged runs, ~2 periods (they use up to 60000, adaptive)"),
]}


def problem_of(w: Workload) -> PhaseProblem:
    model = get_model(w.model)
    return PhaseProblem(model, tuple(float(v) for v in model.parameter_vector()),
                        model.omega0_paper, model.index(model.observable), w.horizon,
                        w.window, Integrator("DOP853", w.rtol, model.atol),
                        model.domain_radius)


def points(w: Workload, model) -> np.ndarray:
    rng = np.random.default_rng(7)
    x = np.array(model.reference.point)
    return x * (1.0 + w.spread * rng.uniform(-1.0, 1.0, (w.n, model.dim)))


def floor_ns(problem: PhaseProblem, repeat: int = 3) -> float:
    """bench_phase's floor (one compiled rhs + g cos/sin per evaluation) in thread CPU ns."""
    model = problem.model
    rhs, _ = model.compiled()
    x0, period = np.array(model.reference.point), model.reference.period
    p = np.asarray(problem.params, dtype=np.float64)
    h = period / FLOOR_EVALS
    _floor_loop(rhs, x0, p, problem.observable, problem.omega0, h, 10, True)
    best = math.inf
    for _ in range(repeat):
        t0 = time.thread_time()
        _floor_loop(rhs, x0, p, problem.observable, problem.omega0, h, FLOOR_EVALS, True)
        best = min(best, time.thread_time() - t0)
    return best / FLOOR_EVALS * 1e9


def run_once(problem: PhaseProblem, x0, lanes: int):
    t0 = time.thread_time()
    res = ode_fourier_averages(problem.model, x0, np.asarray(problem.params),
                               omega=problem.omega0, observable=problem.observable,
                               t_end=problem.horizon, t_window=problem.window_start,
                               integrator=problem.integrator, radius=problem.radius,
                               lanes=lanes)
    return time.thread_time() - t0, res


def run_workload(w: Workload, lanes: int, repeat: int, log) -> dict:
    problem = problem_of(w)
    x0 = points(w, problem.model)
    for nl in (1, lanes):  # compile or load outside the timings
        run_once(problem, x0[:2], nl)
    best = {1: math.inf, lanes: math.inf}
    res = {}
    for _ in range(repeat):
        for nl in (1, lanes):
            secs, res[nl] = run_once(problem, x0, nl)
            best[nl] = min(best[nl], secs)
    same = all(np.array_equal(getattr(res[1], f), getattr(res[lanes], f), equal_nan=True)
               for f in ("average", "status", "nfev", "final_state"))
    nfev = float(res[1].nfev.sum())
    log(f"[{w.key}] scalar {best[1]:.3f} s, lanes {best[lanes]:.3f} s")
    return {"w": w, "scalar_rate": w.n / best[1], "lane_rate": w.n / best[lanes],
            "ns_scalar": best[1] / nfev * 1e9, "ns_lanes": best[lanes] / nfev * 1e9,
            "ns_floor": floor_ns(problem), "speedup": best[1] / best[lanes],
            "nfev": nfev / w.n, "failed": int(np.count_nonzero(res[1].status)), "same": same}


def _table(headers, rows) -> str:
    cells = [list(map(str, headers))] + [list(map(str, r)) for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    lines = ["  ".join(c.rjust(wd) if i else c.ljust(wd) for i, (c, wd) in
                       enumerate(zip(r, widths, strict=True))) for r in cells]
    lines.insert(1, "  ".join("-" * wd for wd in widths))
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workloads", default=",".join(WORKLOADS))
    ap.add_argument("--lanes", type=int, default=0, help="lane count (default: this CPU's)")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    lanes = args.lanes or host_lanes()
    t_start = time.perf_counter()

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    results = [run_workload(WORKLOADS[k.strip()], lanes, max(1, args.repeat), log)
               for k in args.workloads.split(",") if k.strip()]
    print(f"fractaliso lane benchmark: python {platform.python_version()}, numba "
          f"{numba.__version__}, {lanes} lanes, DOP853, one thread (thread CPU time, best of "
          f"{args.repeat}); total {time.perf_counter() - t_start:.0f} s")
    print(f"command: python benchmarks/bench_lanes.py {' '.join(argv or sys.argv[1:])}")
    print(_table(
        ["workload", "T", "rtol", "N", "nfev/traj", "scalar traj/s", "lanes traj/s",
         "scalar ns/eval", "lanes ns/eval", "floor ns/eval", "scalar/floor", "lanes/floor",
         "speed-up", "bitwise"],
        [[r["w"].key, f"{r['w'].horizon:g}", f"{r['w'].rtol:g}", r["w"].n,
          f"{r['nfev']:,.0f}", f"{r['scalar_rate']:,.1f}", f"{r['lane_rate']:,.1f}",
          f"{r['ns_scalar']:.1f}", f"{r['ns_lanes']:.1f}", f"{r['ns_floor']:.1f}",
          f"{r['ns_scalar'] / r['ns_floor']:.2f}x", f"{r['ns_lanes'] / r['ns_floor']:.2f}x",
          f"{r['speedup']:.2f}x", "yes" if r["same"] else "NO"] for r in results]))
    for r in results:
        if r["w"].note:
            print(f"  {r['w'].key}: {r['w'].note}")
    print("target >= {:.0f}x per core: {}".format(TARGET, ", ".join(
        f"{r['w'].key} {'PASS' if r['speedup'] >= TARGET else 'FAIL'}" for r in results)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
