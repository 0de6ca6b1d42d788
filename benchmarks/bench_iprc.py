"""Cost of the infinitesimal PRC Z(θ) = ∇Θ on the cycle (`prc` with kind = "infinitesimal"):
the wall time of (a) the adjoint method (monodromy matrix, N short propagators in one batch,
the backward sweep) and of (b) the gradient of the Fourier average (n + 1 averages over one
integration of the variational system per phase), with warm kernels (a first run compiles
them and is not timed), on this machine, with the CPU flags.  Target: (a) within 1 s at 1000 phases.

    python benchmarks/bench_iprc.py                  # VdP and Lorenz, 1000 phases
    python benchmarks/bench_iprc.py --points 200 --repeats 1
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_estimate import cpu_flags  # noqa: E402

# VdP as configs/prc_vdp.toml computes phases; Lorenz with configs/lorenz.toml's model and
# phase settings (g = x, T = 50, rtol 1e-9) and the last-period window.
CASES = {
    "vdp": {"model": {"name": "vdp"},
            "phase": {"omega0": "computed", "window": "last_period", "horizon": 60.0,
                      "rtol": 1e-10}},
    "lorenz": "configs/lorenz.toml",
}


def _config(case, points: int):
    from fractaliso_cli.config import read_config_text, validate_config

    if isinstance(case, str):
        raw = read_config_text(ROOT / case)[1]
        raw = {"model": raw["model"], "phase": {**raw.get("phase", {}), "omega0": "computed",
                                                "window": "last_period"}}
    else:
        raw = dict(case)
    raw.update(name="bench_iprc", prc={"kind": "infinitesimal", "points": points})
    return validate_config(raw)


def measure(name: str, points: int, repeats: int) -> dict:
    from fractaliso_cli.experiments.prc import run_infinitesimal

    cfg = _config(CASES[name], points)
    t0 = time.perf_counter()
    run_infinitesimal(cfg)  # compiles what is not cached yet
    first = time.perf_counter() - t0
    best = {"adjoint": float("inf"), "gradient": float("inf")}
    for _ in range(repeats):
        res = run_infinitesimal(cfg)
        best = {k: min(best[k], res.seconds[k]) for k in best}
    return {"model": name, "dim": res.problem.model.dim, "period": res.cycle.period,
            "first_run": first, **best, "max_difference": res.max_difference,
            "correction": res.adjoint.correction, "transient": res.transient,
            "failed": int((res.gradient.status != 0).sum())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--points", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=3, help="timed warm runs (the best shown)")
    ap.add_argument("--models", nargs="+", default=list(CASES), choices=list(CASES))
    args = ap.parse_args()
    print(f"CPU flags: {cpu_flags()}; {args.points} phases; best of {args.repeats} warm runs")
    print(f"{'model':8} {'n':>2} {'T0':>9} {'(a) adjoint s':>14} {'(b) gradient s':>15} "
          f"{'max |a-b|':>10} {'norm. corr.':>11} {'|mu2|^k':>9} {'failed':>6} "
          f"{'first run s':>11}")
    for name in args.models:
        r = measure(name, args.points, args.repeats)
        print(f"{r['model']:8} {r['dim']:>2} {r['period']:>9.5g} {r['adjoint']:>14.3f} "
              f"{r['gradient']:>15.3f} {r['max_difference']:>10.2e} {r['correction']:>11.2e} "
              f"{r['transient']:>9.1e} {r['failed']:>6} {r['first_run']:>11.1f}")


if __name__ == "__main__":
    main()
