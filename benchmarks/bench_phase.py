"""Throughput of the asymptotic phase Θ(x): fractaliso against a plain scipy baseline.

For three workloads (the paper's Lorenz, FitzHugh–Rinzel and Van der Pol settings) this
computes Θ(x) = ∠ ∫_{t_w}^{T} g(φ(t, x)) e^{-i ω0 t} dt for the same initial conditions

* (a) the way a Python user would: scipy ``solve_ivp(method="RK45")``, one trajectory at a
  time, the quadrature carried as two extra states (real and imaginary part of
  g e^{-i ω0 t}), the right-hand side in plain Python/numpy (not the numba function); for a
  last-period window the state is first integrated to T − T0 and then the augmented system
  over [T − T0, T].  Run on a small, evenly spread subset; its per-trajectory time is
  extrapolated.  scipy's atol is 1e-12 rather than fractaliso's 1e-300 (1e-50 for VdP):
  with 1e-300 the quadrature states, which start at 0, get an error scale of 1e-300, and
  scipy's ``select_initial_step`` overflows (d1 = inf, h0 = 0, d2 = 0/0 -> RuntimeWarnings);
  it limps on, but 1e-12 is what a user would pass (``--baseline-atol`` changes it).
* (b) fractaliso's ``run_phases`` (compiled DOP853 kernels, chunks on threads) on all N
  points, once with every core and once with ``workers=1``.

It prints trajectories/s, the speed-up ratios, RHS evaluations per trajectory, the largest
geodesic phase disagreement on the common points (excluding "sensitive" points, where a
fractaliso run at 1000x tighter rtol disagrees with the nominal one by more than 1e-3), and a
"floor": RHS evaluations × the cost of one compiled RHS-plus-integrand evaluation, measured by
a small numba loop over the model's own compiled ``rhs``.

``--startup`` also times ``fractaliso phase configs/vdp.toml --quick`` in a subprocess, cold
(fresh, empty NUMBA_CACHE_DIR and FRACTALISO_CACHE_DIR) and warm (again with the same folders),
and ``fractaliso --help``.

Usage::

    python benchmarks/bench_phase.py                 # defaults: N = 200 / 200 / 1000
    python benchmarks/bench_phase.py --n 50 --baseline-n 3 --repeat 1   # quicker
    python benchmarks/bench_phase.py --workloads lorenz --startup
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np
import scipy
from numba import njit
from scipy.integrate import solve_ivp

from fractaliso_cli.analysis.phase import PhaseProblem, compute_phases, geodesic_distance
from fractaliso_cli.execution.chunks import available_cores
from fractaliso_cli.execution.phases import run_phases
from fractaliso_cli.integrate.api import Integrator, sample_trajectories
from fractaliso_cli.models import get_model

TWO_PI = 2.0 * math.pi
REPO = Path(__file__).resolve().parent.parent

SENSITIVE_THRESHOLD = 1e-3  # rad: nominal vs 1000x tighter rtol
TARGET_SPEEDUP = 600.0  # x the scipy baseline, every workload
TARGET_FLOOR = 2.5  # per-core time per trajectory / floor
TARGET_LORENZ_RATE = 375.0  # Lorenz trajectories/s per core (Hairer's C DOP853, team measurement)


# --------------------------------------------------------------------------------------------
# The baseline right-hand sides, written as a Python user would (closures over the parameters,
# math.cos/sin on scalars, a fresh numpy array per call).
# --------------------------------------------------------------------------------------------


def lorenz_baseline(p: dict, omega: float):
    sigma, r, b = p["sigma"], p["r"], p["b"]

    def f(t, u):
        x, y, z = u[0], u[1], u[2]
        return np.array([sigma * (y - x), x * (r - z) - y, x * y - b * z,
                         x * math.cos(omega * t), -x * math.sin(omega * t)])

    return None, f


def fr_baseline(p: dict, omega: float):
    I, a, b, c, d, delta, mu = (p[k] for k in ("I", "a", "b", "c", "d", "delta", "mu"))

    def f(t, u):
        V, w, y = u[0], u[1], u[2]
        return np.array([V - V**3 / 3.0 - w + y + I, delta * (a + V - b * w),
                         mu * (c - V - d * y)])

    def f_aug(t, u):
        V, w, y = u[0], u[1], u[2]
        return np.array([V - V**3 / 3.0 - w + y + I, delta * (a + V - b * w),
                         mu * (c - V - d * y), y * math.cos(omega * t), -y * math.sin(omega * t)])

    return f, f_aug


def vdp_baseline(p: dict, omega: float):
    mu = p["mu"]

    def f(t, u):
        x, y = u[0], u[1]
        return np.array([y, mu * (1.0 - x * x) * y - x,
                         y * math.cos(omega * t), -y * math.sin(omega * t)])

    return None, f


@dataclass(frozen=True)
class Workload:
    key: str
    model: str
    label: str
    horizon: float
    rtol: float
    atol: float  # fractaliso's
    window: str
    observable: str
    line: tuple  # (variable index, start, stop) along which the points vary
    fixed: tuple  # the full state with the varying coordinate as a placeholder
    baseline: object  # (params dict, omega) -> (f_state or None, f_augmented)
    n_default: int
    nb_default: int

    def points(self, n: int) -> np.ndarray:
        idx, lo, hi = self.line
        x0 = np.tile(np.asarray(self.fixed, dtype=np.float64), (n, 1))
        x0[:, idx] = np.linspace(lo, hi, n)
        return x0


WORKLOADS = {
    w.key: w
    for w in [
        Workload("lorenz", "lorenz", "Lorenz r=320", 50.0, 1e-9, 1e-300, "full", "x",
                 (0, -48.8, -48.75), (0.0, 100.0, 319.0), lorenz_baseline, 200, 5),
        Workload("fr", "fitzhugh_rinzel", "FitzHugh-Rinzel", 4000.0, 1e-6, 1e-300,
                 "last_period", "y", (1, -0.5, 0.5), (-1.0, 0.0, 0.01), fr_baseline, 200, 10),
        Workload("vdp", "vdp", "Van der Pol", 100.0, 1e-6, 1e-50, "full", "y",
                 (0, -0.5, 0.5), (0.0, 0.0), vdp_baseline, 1000, 25),
    ]
}


def make_problem(w: Workload, rtol: float | None = None) -> PhaseProblem:
    model = get_model(w.model)
    return PhaseProblem(
        model=model,
        params=tuple(float(v) for v in model.parameter_vector()),
        omega0=model.omega0_paper,
        observable=model.index(w.observable),
        horizon=w.horizon,
        window=w.window,
        integrator=Integrator("DOP853", rtol if rtol is not None else w.rtol, w.atol),
        radius=model.domain_radius,
    )


# --------------------------------------------------------------------------------------------
# (a) baseline
# --------------------------------------------------------------------------------------------


def baseline_phases(w: Workload, problem: PhaseProblem, x0: np.ndarray, atol: float):
    """Θ, wall time and nfev per trajectory with scipy RK45, one trajectory at a time."""
    model = problem.model
    f_state, f_aug = w.baseline(dict(model.parameters), problem.omega0)
    t_w, t_end = problem.window_start, problem.horizon
    n = model.dim
    theta = np.full(len(x0), np.nan)
    secs = np.zeros(len(x0))
    cpu = np.zeros(len(x0))
    nfev = np.zeros(len(x0), dtype=np.int64)
    n_warn = 0
    failures = []
    for i, x in enumerate(x0):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            c0, t0 = time.process_time(), time.perf_counter()
            y = np.array(x, dtype=np.float64)
            ok = True
            if t_w > 0.0:
                pre = solve_ivp(f_state, (0.0, t_w), y, method="RK45", rtol=w.rtol, atol=atol)
                nfev[i] += pre.nfev
                ok = pre.status == 0
                if not ok:
                    failures.append(pre.message)
                y = pre.y[:, -1]
            if ok:
                sol = solve_ivp(f_aug, (t_w, t_end), np.concatenate([y, [0.0, 0.0]]),
                                method="RK45", rtol=w.rtol, atol=atol)
                nfev[i] += sol.nfev
                if sol.status == 0:
                    theta[i] = math.atan2(sol.y[n + 1, -1], sol.y[n, -1]) % TWO_PI
                else:
                    failures.append(sol.message)
            secs[i] = time.perf_counter() - t0
            cpu[i] = time.process_time() - c0
        n_warn += len(caught)
    return theta, secs, cpu, nfev, n_warn, failures


# --------------------------------------------------------------------------------------------
# (b) fractaliso
# --------------------------------------------------------------------------------------------


def time_run_phases(problem: PhaseProblem, x0: np.ndarray, workers: int, repeat: int):
    """(best wall seconds, process CPU seconds of that run, result)."""
    best, cpu, res = math.inf, math.inf, None
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        res, _ = run_phases(problem, x0, workers=workers, progress=False)
        wall, c = time.perf_counter() - t0, time.process_time() - c0
        if wall < best:
            best, cpu = wall, c
    return best, cpu, res


def time_no_quadrature(problem: PhaseProblem, x0: np.ndarray, repeat: int) -> float:
    """Diagnostic: the same kernel integrating to T without the Fourier quadrature (1 core)."""
    params = np.asarray(problem.params)
    sample_trajectories(problem.model, x0[:1], params, [problem.horizon],
                        integrator=problem.integrator, radius=problem.radius)  # load kernel
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        sample_trajectories(problem.model, x0, params, [problem.horizon],
                            integrator=problem.integrator, radius=problem.radius)
        best = min(best, time.perf_counter() - t0)
    return best


# --------------------------------------------------------------------------------------------
# The floor: one compiled RHS evaluation plus the integrand g cos / g sin
# --------------------------------------------------------------------------------------------


@njit(nogil=True)
def _floor_loop(rhs, x0, p, obs, omega, h, n, integrand):
    """n evaluations of rhs (plus g·cos, g·sin of ω t if ``integrand``) along an Euler path.

    Each evaluation depends on the previous one (x += h dx), as RK stages do, so nothing can
    be hoisted or skipped; with h = T0 / n the path follows the cycle for about one period.
    """
    x = x0.copy()
    dx = np.empty_like(x0)
    re = 0.0
    im = 0.0
    t = 0.0
    for _ in range(n):
        rhs(x, p, dx)
        if integrand:
            g = x[obs]
            re += g * math.cos(omega * t)
            im -= g * math.sin(omega * t)
        for k in range(x.shape[0]):
            x[k] += h * dx[k]
        t += h
    return re + im + x[0]


def floor_cost(problem: PhaseProblem, n_evals: int, repeat: int) -> tuple[float, float]:
    """Seconds per evaluation: (rhs + integrand, rhs only), best of ``repeat``."""
    model = problem.model
    rhs, _ = model.compiled()
    if model.reference is not None:
        x0, period = np.array(model.reference.point), model.reference.period
    else:
        x0, period = np.ones(model.dim), TWO_PI / problem.omega0
    p = np.asarray(problem.params, dtype=np.float64)
    h = period / n_evals
    out = []
    for integrand in (True, False):
        obs = problem.observable.index
        _floor_loop(rhs, x0, p, obs, problem.omega0, h, 10, integrand)  # compile
        best = math.inf
        for _ in range(repeat):
            t0 = time.perf_counter()
            v = _floor_loop(rhs, x0, p, obs, problem.omega0, h, n_evals,
                            integrand)
            best = min(best, time.perf_counter() - t0)
        if not math.isfinite(v):
            raise RuntimeError(f"floor loop left the domain for {model.name}")
        out.append(best / n_evals)
    return out[0], out[1]


# --------------------------------------------------------------------------------------------
# One workload
# --------------------------------------------------------------------------------------------


def run_workload(w: Workload, n: int, nb: int, repeat: int, baseline_atol: float,
                 floor_evals: int, log) -> dict:
    problem = make_problem(w)
    x0 = w.points(n)
    nb = max(1, min(nb, n))
    common = np.unique(np.linspace(0, n - 1, nb).round().astype(int))

    t0 = time.perf_counter()
    compute_phases(problem, x0[:1])  # compile or load from cache outside the timings
    first_call = time.perf_counter() - t0
    log(f"[{w.key}] kernels ready in {first_call:.2f} s; fractaliso N = {n} ...")

    t1, c1, r1 = time_run_phases(problem, x0, 1, repeat)
    log(f"[{w.key}]   1 core: {t1:.3f} s")
    cores = available_cores()
    tall, call, rall = time_run_phases(problem, x0, 0, repeat)
    log(f"[{w.key}]   {cores} cores: {tall:.3f} s")
    same = bool(np.array_equal(r1.phase, rall.phase, equal_nan=True))
    tnq = time_no_quadrature(problem, x0, repeat)

    tight_rtol = 1e-12 if w.key == "lorenz" else w.rtol * 1e-3
    _, _, rtight = time_run_phases(make_problem(w, tight_rtol), x0, 0, 1)
    d_tight = geodesic_distance(r1.phase, rtight.phase)
    sensitive = ~(d_tight <= SENSITIVE_THRESHOLD)  # NaN counts as sensitive
    log(f"[{w.key}]   sensitive (rtol {tight_rtol:g} vs {w.rtol:g}): "
        f"{int(sensitive.sum())}/{n}")

    log(f"[{w.key}] scipy RK45 baseline on {len(common)} trajectories ...")
    th_b, secs_b, cpu_b, nfev_b, n_warn, failures = baseline_phases(w, problem, x0[common],
                                                             baseline_atol)
    log(f"[{w.key}]   {secs_b.sum():.2f} s, {secs_b.mean() * 1e3:.1f} ms/trajectory")

    d = geodesic_distance(th_b, r1.phase[common])
    keep = ~sensitive[common] & np.isfinite(d)
    max_d = float(np.max(d[keep])) if keep.any() else float("nan")
    max_d_all = float(np.nanmax(d)) if np.isfinite(d).any() else float("nan")

    per_traj_1 = t1 / n
    eval_cost, rhs_cost = floor_cost(problem, floor_evals, max(7, repeat))
    nfev_fx = float(np.mean(r1.nfev))
    floor = nfev_fx * eval_cost
    base_rate = 1.0 / float(np.mean(secs_b))
    return {
        "workload": w.key, "label": w.label, "model": w.model, "N": n,
        "horizon": w.horizon, "rtol": w.rtol, "atol_fractaliso": w.atol,
        "atol_baseline": baseline_atol, "window": w.window, "observable": w.observable,
        "omega0": problem.omega0, "cores": cores, "first_call_s": first_call,
        "baseline_n": int(len(common)), "baseline_s_per_traj": float(np.mean(secs_b)),
        "baseline_rate": base_rate, "baseline_nfev": float(np.mean(nfev_b)),
        "baseline_warnings": n_warn, "baseline_failures": failures,
        "baseline_cpu_s_per_traj": float(np.mean(cpu_b)), "fx1_cpu_s": c1,
        "fxall_cpu_s": call, "cpu_util_all": call / tall,
        "speedup_1_cpu": float(np.mean(cpu_b)) * n / c1, "loadavg": os.getloadavg()[0],
        "fx1_s": t1, "fx1_rate": n / t1, "fxall_s": tall, "fxall_rate": n / tall,
        "speedup_1": (n / t1) / base_rate, "speedup_all": (n / tall) / base_rate,
        "parallel_efficiency": (t1 / tall) / cores, "identical_1_vs_all": same,
        "fx_nfev": nfev_fx, "fx_failed": int(np.count_nonzero(r1.status)),
        "ns_per_eval_fx": per_traj_1 / nfev_fx * 1e9,
        "ns_per_eval_fx_noquad": tnq / n / nfev_fx * 1e9,
        "ns_per_eval_floor": eval_cost * 1e9, "ns_per_eval_rhs_only": rhs_cost * 1e9,
        "floor_s_per_traj": floor, "floor_ratio": per_traj_1 / floor,
        "tight_rtol": tight_rtol, "sensitive_all": int(sensitive.sum()),
        "excluded": int((~keep).sum()), "max_dtheta": max_d, "max_dtheta_incl_sensitive":
            max_d_all, "max_dtheta_tight_vs_nominal_nonsensitive":
            float(np.nanmax(np.where(sensitive, np.nan, d_tight))) if (~sensitive).any()
            else float("nan"),
    }


# --------------------------------------------------------------------------------------------
# Start-up
# --------------------------------------------------------------------------------------------


def _cli() -> list[str]:
    script = Path(sys.executable).with_name("fractaliso")
    if script.exists():
        return [str(script)]
    found = shutil.which("fractaliso")
    return [found] if found else [sys.executable, "-m", "fractaliso_cli"]


def _timed(cmd, env) -> tuple[float, subprocess.CompletedProcess]:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, cwd=REPO, capture_output=True, text=True)
    return time.perf_counter() - t0, proc


def startup(log) -> list[tuple[str, float, str]]:
    cli = _cli()
    rows = []
    base_env = dict(os.environ, MPLBACKEND="Agg")
    with tempfile.TemporaryDirectory(prefix="fractaliso-bench-") as td:
        td = Path(td)
        env = dict(base_env, NUMBA_CACHE_DIR=str(td / "numba"),
                   FRACTALISO_CACHE_DIR=str(td / "fractaliso"))
        cmd = cli + ["phase", str(REPO / "configs" / "vdp.toml"), "--quick", "--out",
                     str(td / "out"), "--workers", "1", "--no-progress"]
        for name, e in [("cold (empty numba + fractaliso caches)", env),
                        ("warm (same caches, 2nd run)", env),
                        ("warm (same caches, 3rd run)", env),
                        ("user's default caches, 2nd run", None)]:
            if e is None:  # the caches a user normally has: run once to fill, then time
                _timed(cmd, base_env)
                e = base_env
            log(f"[startup] {name} ...")
            secs, proc = _timed(cmd, e)
            note = "ok" if proc.returncode == 0 else (
                f"rc={proc.returncode}: " + (proc.stderr.strip().splitlines() or ["?"])[-1])
            rows.append((name, secs, note))
    best, note = math.inf, "ok"
    for _ in range(3):
        secs, proc = _timed(cli + ["--help"], base_env)
        best = min(best, secs)
        if proc.returncode != 0:
            note = f"rc={proc.returncode}"
    rows.append(("fractaliso --help (best of 3)", best, note))
    return rows


# --------------------------------------------------------------------------------------------
# Report
# --------------------------------------------------------------------------------------------


def _table(headers, rows) -> str:
    cells = [[str(h) for h in headers]] + [[str(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    fmt = lambda r: "  ".join(c.rjust(wd) if i else c.ljust(wd)  # noqa: E731
                              for i, (c, wd) in enumerate(zip(r, widths, strict=True)))
    sep = "  ".join("-" * wd for wd in widths)
    return "\n".join([fmt(cells[0]), sep] + [fmt(r) for r in cells[1:]])


def _g(x, spec=".3g"):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return format(x, spec)


def report(results: list[dict], startup_rows, args) -> str:
    out = []
    if results:
        cores = results[0]["cores"]
        out.append("Throughput (trajectories/s; baseline = scipy solve_ivp RK45, one at a time, "
                   "extrapolated from its subset)")
        out.append(_table(
            ["workload", "N", "base n", "base traj/s", "fx 1 core", f"fx {cores} cores",
             "1core/base", "all/base", "1c/base cpu", "par.eff", "cpu util", "load",
             "1c==all"],
            [[r["label"], r["N"], r["baseline_n"], _g(r["baseline_rate"], ".3g"),
              _g(r["fx1_rate"], ",.0f"), _g(r["fxall_rate"], ",.0f"),
              _g(r["speedup_1"], ",.0f") + "x", _g(r["speedup_all"], ",.0f") + "x",
              _g(r["speedup_1_cpu"], ",.0f") + "x", _g(r["parallel_efficiency"], ".2f"),
              _g(r["cpu_util_all"], ".2f"), _g(r["loadavg"], ".2f"),
              "yes" if r["identical_1_vs_all"] else "NO"] for r in results]))
        out.append("  (wall-clock rates; '1c/base cpu' = the same ratio in process CPU time, "
                   "robust to other load; 'cpu util' = CPU s / wall s of the all-cores run; "
                   "'load' = 1-min load average after the workload)")
        out.append("")
        out.append("Work and floor (nfev = RHS evaluations per trajectory, mean; floor = fx nfev "
                   "x one compiled rhs + g cos/sin)")
        out.append(_table(
            ["workload", "nfev base", "nfev fx", "fx us/traj/core", "fx ns/eval",
             "no-quad ns/eval", "floor ns/eval", "rhs-only ns/eval", "floor us/traj",
             "fx/floor"],
            [[r["label"], _g(r["baseline_nfev"], ",.0f"), _g(r["fx_nfev"], ",.0f"),
              _g(1e6 * r["fx1_s"] / r["N"], ",.1f"), _g(r["ns_per_eval_fx"], ".1f"),
              _g(r["ns_per_eval_fx_noquad"], ".1f"), _g(r["ns_per_eval_floor"], ".1f"),
              _g(r["ns_per_eval_rhs_only"], ".1f"), _g(1e6 * r["floor_s_per_traj"], ",.1f"),
              _g(r["floor_ratio"], ".2f") + "x"] for r in results]))
        out.append("")
        out.append(f"Agreement (geodesic |ΔΘ| baseline vs fractaliso on the common points; "
                   f"sensitive = |Θ(rtol/1000) − Θ(rtol)| > {SENSITIVE_THRESHOLD:g} or NaN)")
        out.append(_table(
            ["workload", "rtol", "atol fx", "atol base", "tight rtol", "sensitive/N",
             "excluded/base n", "max |ΔΘ|", "max |ΔΘ| incl. sens.", "fx failed", "scipy warn"],
            [[r["label"], _g(r["rtol"], "g"), _g(r["atol_fractaliso"], "g"),
              _g(r["atol_baseline"], "g"), _g(r["tight_rtol"], "g"),
              f"{r['sensitive_all']}/{r['N']}", f"{r['excluded']}/{r['baseline_n']}",
              _g(r["max_dtheta"], ".2e"), _g(r["max_dtheta_incl_sensitive"], ".2e"),
              r["fx_failed"], r["baseline_warnings"]] for r in results]))
        fails = [(r["label"], m) for r in results for m in r["baseline_failures"]]
        for label, m in fails:
            out.append(f"  scipy failure ({label}): {m}")
    if startup_rows:
        out.append("")
        out.append("Start-up: fractaliso phase configs/vdp.toml --quick --workers 1 "
                   "(subprocess wall time)")
        out.append(_table(["run", "seconds", "note"],
                          [[n, f"{s:.2f}", note] for n, s, note in startup_rows]))
    if results:
        out.append("")
        parts = []
        for key in ("speedup_1", "speedup_all"):
            items = ", ".join(f"{r['workload']} {math.floor(r[key]):,d}x "
                              f"{'PASS' if r[key] >= TARGET_SPEEDUP else 'FAIL'}"
                              for r in results)
            parts.append(f"{'1 core' if key == 'speedup_1' else 'all cores'}: {items}")
        floor = ", ".join(f"{r['workload']} {r['floor_ratio']:.2f}x "
                          f"{'PASS' if r['floor_ratio'] <= TARGET_FLOOR else 'FAIL'}"
                          for r in results)
        lz = [r for r in results if r["workload"] == "lorenz"]
        lorenz = (f"{lz[0]['fx1_rate']:,.0f}/s "
                  f"{'PASS' if lz[0]['fx1_rate'] >= TARGET_LORENZ_RATE else 'FAIL'}"
                  if lz else "not run")
        out.append(f"targets: >={TARGET_SPEEDUP:.0f}x baseline [{parts[0]}] [{parts[1]}]; "
                   f"within {TARGET_FLOOR}x of floor [{floor}]; "
                   f">={TARGET_LORENZ_RATE:.0f} Lorenz traj/s per core [{lorenz}]")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--workloads", default="lorenz,fr,vdp",
                    help="comma-separated subset of lorenz,fr,vdp (default: all)")
    ap.add_argument("--n", type=int, default=0,
                    help="fractaliso trajectories per workload (default 200 Lorenz, 200 FR, "
                         "1000 VdP)")
    ap.add_argument("--baseline-n", type=int, default=0,
                    help="scipy trajectories per workload (default 5 Lorenz, 10 FR, 25 VdP)")
    ap.add_argument("--baseline-atol", type=float, default=1e-12,
                    help="scipy's atol (default 1e-12: 1e-300 makes scipy's initial-step "
                         "selection overflow)")
    ap.add_argument("--repeat", type=int, default=3,
                    help="timings of fractaliso are the best of this many runs (default 3)")
    ap.add_argument("--floor-evals", type=int, default=2_000_000,
                    help="evaluations per timing of the floor loop (default 2e6)")
    ap.add_argument("--startup", action="store_true",
                    help="also time cold/warm start-up of a quick run and --help")
    ap.add_argument("--only-startup", action="store_true", help="skip the workloads")
    ap.add_argument("--json", type=Path, help="also write the results as JSON here")
    ap.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    args = ap.parse_args(argv)

    def log(msg):
        if not args.quiet:
            print(msg, file=sys.stderr, flush=True)

    keys = [] if args.only_startup else [k.strip() for k in args.workloads.split(",") if k.strip()]
    unknown = [k for k in keys if k not in WORKLOADS]
    if unknown:
        ap.error(f"unknown workload(s) {', '.join(unknown)}; choose from {', '.join(WORKLOADS)}")

    t_start = time.perf_counter()
    load0 = os.getloadavg()
    results = []
    for k in keys:
        w = WORKLOADS[k]
        results.append(run_workload(w, args.n or w.n_default, args.baseline_n or w.nb_default,
                                    max(1, args.repeat), args.baseline_atol, args.floor_evals,
                                    log))
    rows = startup(log) if (args.startup or args.only_startup) else []
    load1 = os.getloadavg()

    print(f"fractaliso phase benchmark: python {platform.python_version()}, numpy "
          f"{np.__version__}, scipy {scipy.__version__}, numba {numba.__version__}; "
          f"{available_cores()} cores; load avg {load0[0]:.2f} -> {load1[0]:.2f}; "
          f"total {time.perf_counter() - t_start:.0f} s")
    shown = argv if argv is not None else sys.argv[1:]
    print(f"command: {' '.join(['python', 'benchmarks/bench_phase.py', *shown])}")
    print("settings: DOP853 in fractaliso, omega0 = model.omega0_paper; "
          + "; ".join(f"{WORKLOADS[k].label}: T={WORKLOADS[k].horizon:g}, "
                      f"g={WORKLOADS[k].observable}, window={WORKLOADS[k].window}"
                      for k in keys))
    print()
    print(report(results, rows, args), flush=True)
    if args.json:
        args.json.write_text(json.dumps({"results": results, "startup": rows}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
