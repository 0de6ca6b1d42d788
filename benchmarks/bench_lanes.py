"""Lane kernels against the scalar kernels, per core, in one run.

For each workload the same small batch is computed with ``lanes=1`` (the scalar kernels) and
``lanes=L`` (L trajectories in lockstep), alternately, ``--repeat`` times on one thread; the
best CPU time of each is kept (thread CPU time, robust to other load on the machine).
Workloads: the fixed-horizon phase (``ode_fourier_averages``); the adaptive horizon of the
converged ML (E) and Plant runs (``ode_adaptive_averages`` with the settings of
configs/psc_ml_elliptic.toml and configs/psc_plant.toml, ω0 computed from the cycle, points of
their segments); the map of Sec. III.B (``map_fourier_averages``, T = 5000, g = y and the
Fig. 10 default g = e^{2πiy}, an expression observable); the Lorenz FTLE (``ftle``, the
variational system, T = 10 as configs/lorenz_z319.toml) and the map's FTLE.  It prints
trajectories/s per core, ns per RHS evaluation, the scalar floor of ``bench_phase.py`` (one
compiled rhs + g cos/sin per evaluation, phase workloads), the ratios, and whether the two
paths gave bitwise-equal results.

``--scipy`` also measures, in the same run, the ratio to the scipy ``solve_ivp`` baseline of
``bench_phase.py`` (RK45 one trajectory at a time, a Python rhs) for its Lorenz and FR
workloads, with ``run_phases`` on all cores, scalar and lanes (wall time, best of repeat).

Usage::

    python benchmarks/bench_lanes.py --scipy              # everything, ~15 min on 2 cores
    python benchmarks/bench_lanes.py --workloads lorenz,vdp --lanes 4 --repeat 5
    python benchmarks/bench_lanes.py --workloads ml_e_adaptive,map,ftle
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import platform
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_phase  # noqa: E402
from bench_phase import _floor_loop  # noqa: E402

from fractaliso_cli.analysis.phase import PhaseProblem  # noqa: E402
from fractaliso_cli.config import load_config  # noqa: E402
from fractaliso_cli.execution.chunks import available_cores  # noqa: E402
from fractaliso_cli.execution.phases import run_phases  # noqa: E402
from fractaliso_cli.experiments.common import phase_problem, resolve_model  # noqa: E402
from fractaliso_cli.integrate.api import (  # noqa: E402
    Integrator,
    ftle,
    map_fourier_averages,
    ode_adaptive_averages,
    ode_fourier_averages,
    sample_trajectories,
)
from fractaliso_cli.integrate.lanes import host_lanes  # noqa: E402
from fractaliso_cli.models import get_model  # noqa: E402
from fractaliso_cli.models.observable import observable_of  # noqa: E402

CONFIGS = Path(__file__).resolve().parent.parent / "configs"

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

# Workloads of the other kernel families: key -> (kind, source, N, note)
OTHER = {
    "ml_e_adaptive": ("adaptive", "psc_ml_elliptic.toml", 16,
                      "converged ML (E): rtol 1e-10, settle 1e-6 rad, T_max 25500"),
    "plant_adaptive": ("adaptive", "psc_plant.toml", 16,
                       "converged Plant: rtol 1e-10, settle 1e-6 rad, T_max 60000"),
    "map": ("map", "mezic_map", 256, "map of Sec. III.B, T = 5000 iterations"),
    "map_smooth": ("map", "mezic_map", 256,
                   "the same with g = exp(2j*pi*y), the Fig. 10 default (an expression)"),
    "ftle": ("ftle", "lorenz", 64, "Lorenz FTLE, T = 10, rtol 1e-9, 12-state variational"),
    "map_ftle": ("map_ftle", "mezic_map", 256, "FTLE of the map of Sec. III.B, T = 5000"),
    "sample": ("sample", "lorenz", 64, "Lorenz states at 200 times over T = 10, rtol 1e-9"),
}
MAP_OBSERVABLES = {"map_smooth": "exp(2j*pi*y)"}


@dataclass
class SampleRun:
    """sample_trajectories' outputs under the names the comparison reads; it does not count
    RHS evaluations, so nfev (and ns/eval) is NaN."""

    states: np.ndarray
    status: np.ndarray

    @property
    def nfev(self) -> np.ndarray:
        return np.full(len(self.status), np.nan)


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
    obs = problem.observable.index
    _floor_loop(rhs, x0, p, obs, problem.omega0, h, 10, True)
    best = math.inf
    for _ in range(repeat):
        t0 = time.thread_time()
        _floor_loop(rhs, x0, p, obs, problem.omega0, h, FLOOR_EVALS, True)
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


def _best(fn, lanes: int, repeat: int):
    """Best thread CPU seconds of fn(1) and fn(lanes), run alternately, and their results."""
    for nl in (1, lanes):  # compile or load outside the timings
        fn(nl, warm=True)
    best = {1: math.inf, lanes: math.inf}
    res = {}
    for _ in range(repeat):
        for nl in (1, lanes):
            t0 = time.thread_time()
            res[nl] = fn(nl)
            best[nl] = min(best[nl], time.thread_time() - t0)
    return best, res


def _same(a, b, fields) -> bool:
    return all(np.array_equal(getattr(a, f), getattr(b, f), equal_nan=True) for f in fields)


def other_workload(key: str):
    """(fn, the result fields compared, x0) of an adaptive-horizon, map, sampling or FTLE
    workload: fn(lanes, warm=False) runs it (warm: a short run that compiles or loads)."""
    kind, source, n, note = OTHER[key]
    if kind == "adaptive":
        cfg, _ = load_config(CONFIGS / source)
        model, params = resolve_model(cfg)
        problem, _ = phase_problem(cfg, model, params)  # ω0 from the cycle
        seg = cfg.psc.segment
        x0 = np.tile([float(seg.fixed.get(v, 0.0)) for v in model.variables], (n, 1))
        x0[:, model.index(seg.variable)] = np.linspace(seg.start, seg.stop, n)
        p = np.asarray(problem.params)

        def fn(nl, warm=False):
            return ode_adaptive_averages(
                model, x0[:2] if warm else x0, p, omega=problem.omega0,
                observable=problem.observable, t_min=problem.min_horizon,
                t_max=problem.horizon, tol=problem.settle_tol, settle=problem.settle_periods,
                integrator=problem.integrator, radius=problem.radius, lanes=nl)
        fields = ("average", "status", "nfev", "final_state", "horizon", "converged")
    elif kind == "map":
        model = get_model(source)
        g = np.linspace(0.0, 1.0, int(round(math.sqrt(n))), endpoint=False)
        x0 = np.array([[a, b] for a in g for b in g])
        p = model.parameter_vector()
        g_map = (observable_of(model, MAP_OBSERVABLES[key]) if key in MAP_OBSERVABLES
                 else model.index(model.observable))

        def fn(nl, warm=False):
            return map_fourier_averages(model, x0[:2] if warm else x0, p,
                                        omega=model.omega0_paper, observable=g_map,
                                        n_iter=model.horizon if not warm else 10, lanes=nl)
        fields = ("average", "status", "final_state")
    elif kind == "sample":
        model = get_model(source)
        rng = np.random.default_rng(7)
        x0 = np.column_stack([rng.uniform(-60, 60, n), rng.uniform(-160, 160, n),
                              np.full(n, 319.0)])
        p = model.parameter_vector()
        integ = Integrator("DOP853", 1e-9, model.atol)
        times = np.linspace(0.0, 10.0, 200)

        def fn(nl, warm=False):
            states, status = sample_trajectories(model, x0[:2] if warm else x0, p,
                                                 times[:3] if warm else times,
                                                 integrator=integ, lanes=nl)
            return SampleRun(states, status)
        fields = ("states", "status")
    elif kind == "map_ftle":
        model = get_model(source)
        g = np.linspace(0.0, 1.0, int(round(math.sqrt(n))), endpoint=False)
        x0 = np.array([[4.0 * a - 2.0, b] for a in g for b in g])
        p = model.parameter_vector()

        def fn(nl, warm=False):
            return ftle(model, x0[:2] if warm else x0, p,
                        horizon=10 if warm else model.horizon, lanes=nl)
        fields = ("ftle", "status", "final_state")
    else:
        model = get_model(source)
        rng = np.random.default_rng(7)
        x0 = np.column_stack([rng.uniform(-60, 60, n), rng.uniform(-160, 160, n),
                              np.full(n, 319.0)])
        p = model.parameter_vector()
        integ = Integrator("DOP853", 1e-9)

        def fn(nl, warm=False):
            return ftle(model, x0[:2] if warm else x0, p, horizon=1.0 if warm else 10.0,
                        integrator=integ, lanes=nl)
        fields = ("ftle", "status", "nfev", "final_state")
    return fn, fields, x0


def run_other(key: str, lanes: int, repeat: int, log) -> dict:
    """An adaptive-horizon, map or FTLE workload, scalar against lanes on one thread."""
    kind, _, _, note = OTHER[key]
    fn, fields, x0 = other_workload(key)
    best, res = _best(fn, lanes, repeat)
    nfev = float(res[1].nfev.sum())
    log(f"[{key}] scalar {best[1]:.3f} s, lanes {best[lanes]:.3f} s")
    out = {"key": key, "note": note, "n": len(x0), "nfev": nfev / len(x0),
           "scalar_rate": len(x0) / best[1], "lane_rate": len(x0) / best[lanes],
           "ns_scalar": best[1] / nfev * 1e9, "ns_lanes": best[lanes] / nfev * 1e9,
           "speedup": best[1] / best[lanes], "same": _same(res[1], res[lanes], fields),
           "failed": int(np.count_nonzero(res[1].status))}
    if kind == "adaptive":
        out["settled"] = int(np.count_nonzero(res[1].converged))
        out["horizon"] = float(np.mean(res[1].horizon))
    return out


def run_scipy(key: str, lanes: int, repeat: int, n: int, log) -> dict:
    """bench_phase's scipy baseline (its points and subset) and run_phases on all cores on
    n points of the same line, scalar and lanes."""
    w = bench_phase.WORKLOADS[key]
    problem = bench_phase.make_problem(w)
    x0 = w.points(w.n_default)
    common = np.unique(np.linspace(0, len(x0) - 1, w.nb_default).round().astype(int))
    log(f"[scipy {key}] solve_ivp on {len(common)} trajectories ...")
    _, secs_b, cpu_b, _, _, _ = bench_phase.baseline_phases(w, problem, x0[common], 1e-12)
    base_rate = 1.0 / float(np.mean(secs_b))
    cores = available_cores()
    x0 = w.points(n)
    out = {"key": key, "n": len(x0), "base_n": len(common), "base_rate": base_rate,
           "cores": cores}
    phases = {}
    for nl in (1, lanes):
        pb = dataclasses.replace(problem, lanes=nl)
        run_phases(pb, x0[:2], workers=1, progress=False)
        best, cpu = math.inf, math.inf
        for _ in range(repeat):
            c0, t0 = time.process_time(), time.perf_counter()
            res, _ = run_phases(pb, x0, workers=0, progress=False)
            best = min(best, time.perf_counter() - t0)
            cpu = min(cpu, time.process_time() - c0)
        phases[nl] = res.phase
        out[f"rate_{nl}"] = len(x0) / best
        out[f"ratio_{nl}"] = (len(x0) / best) / base_rate
        # CPU-time ratio: what the cores give without other load (perfect scaling assumed)
        out[f"cpu_ratio_{nl}"] = len(x0) * cores * float(np.mean(cpu_b)) / cpu
        log(f"[scipy {key}]   lanes={nl}: {best:.3f} s on all cores")
    out["same"] = bool(np.array_equal(phases[1], phases[lanes], equal_nan=True))
    return out


def _table(headers, rows) -> str:
    cells = [list(map(str, headers))] + [list(map(str, r)) for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    lines = ["  ".join(c.rjust(wd) if i else c.ljust(wd) for i, (c, wd) in
                       enumerate(zip(r, widths, strict=True))) for r in cells]
    lines.insert(1, "  ".join("-" * wd for wd in widths))
    return "\n".join(lines)


SCIPY_TARGETS = {"lorenz": 1000.0, "fr": 900.0}  # x scipy's solve_ivp, all cores


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workloads", default=",".join([*WORKLOADS, *OTHER]))
    ap.add_argument("--lanes", type=int, default=0, help="lane count (default: this CPU's)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--scipy", action="store_true",
                    help="also the ratio to scipy's solve_ivp for Lorenz and FR, all cores")
    ap.add_argument("--scipy-n", type=int, default=1000,
                    help="fractaliso trajectories of the scipy comparison (default 1000: the "
                         "run on all cores lasts long enough to amortise its start)")
    args = ap.parse_args(argv)
    lanes = args.lanes or host_lanes()
    repeat = max(1, args.repeat)
    t_start = time.perf_counter()

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    keys = [k.strip() for k in args.workloads.split(",") if k.strip()]
    unknown = [k for k in keys if k not in WORKLOADS and k not in OTHER]
    if unknown:
        ap.error(f"unknown workload(s) {', '.join(unknown)}")
    results = [run_workload(WORKLOADS[k], lanes, repeat, log) for k in keys if k in WORKLOADS]
    others = [run_other(k, lanes, repeat, log) for k in keys if k in OTHER]
    scipy_rows = [run_scipy(k, lanes, repeat, args.scipy_n, log) for k in SCIPY_TARGETS] \
        if args.scipy else []
    print(f"fractaliso lane benchmark: python {platform.python_version()}, numba "
          f"{numba.__version__}, {lanes} lanes, DOP853, one thread (thread CPU time, best of "
          f"{repeat}); total {time.perf_counter() - t_start:.0f} s")
    shown = argv if argv is not None else sys.argv[1:]
    print(f"command: python benchmarks/bench_lanes.py {' '.join(shown)}")
    if results:
        print()
        print("Fixed-horizon phase (ode_fourier_averages)")
        print(_table(
            ["workload", "T", "rtol", "N", "nfev/traj", "scalar traj/s", "lanes traj/s",
             "scalar ns/eval", "lanes ns/eval", "floor ns/eval", "scalar/floor",
             "lanes/floor", "speed-up", "bitwise"],
            [[r["w"].key, f"{r['w'].horizon:g}", f"{r['w'].rtol:g}", r["w"].n,
              f"{r['nfev']:,.0f}", f"{r['scalar_rate']:,.1f}", f"{r['lane_rate']:,.1f}",
              f"{r['ns_scalar']:.1f}", f"{r['ns_lanes']:.1f}", f"{r['ns_floor']:.1f}",
              f"{r['ns_scalar'] / r['ns_floor']:.2f}x", f"{r['ns_lanes'] / r['ns_floor']:.2f}x",
              f"{r['speedup']:.2f}x", "yes" if r["same"] else "NO"] for r in results]))
        for r in results:
            if r["w"].note:
                print(f"  {r['w'].key}: {r['w'].note}")
    if others:
        print()
        print("Adaptive horizon, map, FTLE (evals = RHS evaluations, map iterations)")
        print(_table(
            ["workload", "N", "evals/traj", "scalar traj/s", "lanes traj/s", "scalar ns/eval",
             "lanes ns/eval", "speed-up", "settled", "mean T", "failed", "bitwise"],
            [[r["key"], r["n"], f"{r['nfev']:,.0f}", f"{r['scalar_rate']:,.1f}",
              f"{r['lane_rate']:,.1f}", f"{r['ns_scalar']:.1f}", f"{r['ns_lanes']:.1f}",
              f"{r['speedup']:.2f}x", f"{r['settled']}/{r['n']}" if "settled" in r else "-",
              f"{r['horizon']:,.0f}" if "horizon" in r else "-", r["failed"],
              "yes" if r["same"] else "NO"] for r in others]))
        for r in others:
            print(f"  {r['key']}: {r['note']}")
    if scipy_rows:
        print()
        cores = scipy_rows[0]["cores"]
        print(f"Against scipy solve_ivp (bench_phase's baseline, one trajectory at a time), "
              f"run_phases on {cores} cores (wall time)")
        print(_table(
            ["workload", "N", "base n", "base traj/s", "scalar traj/s", "lanes traj/s",
             "scalar/base", "lanes/base", "scalar/base cpu", "lanes/base cpu", "target",
             "phases equal"],
            [[r["key"], r["n"], r["base_n"], f"{r['base_rate']:.3g}",
              f"{r['rate_1']:,.0f}", f"{r[f'rate_{lanes}']:,.0f}",
              f"{r['ratio_1']:,.0f}x", f"{r[f'ratio_{lanes}']:,.0f}x",
              f"{r['cpu_ratio_1']:,.0f}x", f"{r[f'cpu_ratio_{lanes}']:,.0f}x",
              f">={SCIPY_TARGETS[r['key']]:.0f}x "
              f"{'PASS' if r[f'ratio_{lanes}'] >= SCIPY_TARGETS[r['key']] else 'FAIL'}",
              "yes" if r["same"] else "NO"] for r in scipy_rows]))
        print(f"  (target on lanes/base, wall time; 'cpu' = the same ratio in process CPU "
              f"time times {cores} cores, robust to other load; 1-min load average "
              f"{os.getloadavg()[0]:.2f})")
    everything = [(r["w"].key, r["speedup"]) for r in results] + \
        [(r["key"], r["speedup"]) for r in others]
    print("target >= {:.0f}x per core: {}".format(TARGET, ", ".join(
        f"{k} {'PASS' if v >= TARGET else 'FAIL'}" for k, v in everything)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
