"""User-defined models against the built-in ones (issue 4): trajectories per second, one core.

Van der Pol and Lorenz written as config models (configs/user_vdp.toml, user_lorenz.toml)
against the built-in ``vdp`` and ``lorenz`` on the same workload, in the same run:

* vdp: Θ on an n-point grid of [-3, 3]^2, T = 100, rtol 1e-6, atol 1e-50 (Fig. 1(a));
* lorenz: Θ on n points of the paper's segment x ∈ [−48.8, −48.75], y = 100, z = 319,
  T = 50, rtol 1e-9, atol 1e-300 (the workload of bench_execution.py);

DOP853, g and ω0 as in the paper, serial (one thread).  Prints trajectories/s for both and the
ratio user/built-in (1.00 = the same speed), and checks that the phases agree.

Usage: python benchmarks/bench_user_models.py [--n 400] [--repeat 3]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from fractaliso_cli.analysis.phase import PhaseProblem, compute_phases, geodesic_distance
from fractaliso_cli.config import load_config
from fractaliso_cli.experiments.common import resolve_model
from fractaliso_cli.integrate.api import Integrator
from fractaliso_cli.models import get_model

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def workloads(n: int):
    side = max(2, int(round(np.sqrt(n))))
    g = np.linspace(-3, 3, side)
    X, Y = np.meshgrid(g, g, indexing="ij")
    vdp_x0 = np.column_stack([X.ravel(), Y.ravel()])
    lorenz_x0 = np.column_stack([np.linspace(-48.8, -48.75, n), np.full(n, 100.0),
                                 np.full(n, 319.0)])
    return {
        "vdp": ("user_vdp.toml", vdp_x0, 100.0, 1e-6, 1e-50),
        "lorenz": ("user_lorenz.toml", lorenz_x0, 50.0, 1e-9, 1e-300),
    }


def problem(model, params, omega0, horizon, rtol, atol):
    return PhaseProblem(model, tuple(float(v) for v in params), omega0,
                        model.index(model.observable), horizon, "full",
                        Integrator("DOP853", rtol, atol), model.domain_radius)


def timed(pb, x0):
    t0 = time.perf_counter()
    res = compute_phases(pb, x0)
    return time.perf_counter() - t0, res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=400, help="initial conditions per model")
    ap.add_argument("--repeat", type=int, default=3, help="best of this many runs")
    args = ap.parse_args()
    print(f"{'model':8} {'n':>6} {'built-in traj/s':>16} {'user traj/s':>12} {'ratio':>6} "
          f"{'max |dTheta|':>12}")
    for name, (config, x0, horizon, rtol, atol) in workloads(args.n).items():
        builtin = get_model(name)
        cfg, _ = load_config(CONFIGS / config)
        user, params = resolve_model(cfg)
        pb_b = problem(builtin, params, builtin.omega0_paper, horizon, rtol, atol)
        pb_u = problem(user, params, builtin.omega0_paper, horizon, rtol, atol)
        compute_phases(pb_b, x0[:2])  # compile or load the kernels
        compute_phases(pb_u, x0[:2])
        # best of --repeat, interleaved so that drifts of the machine affect both alike
        t_b, t_u, r_b, r_u = np.inf, np.inf, None, None
        for _ in range(args.repeat):
            tb, r_b = timed(pb_b, x0)
            tu, r_u = timed(pb_u, x0)
            t_b, t_u = min(t_b, tb), min(t_u, tu)
        ok = np.isfinite(r_b.phase) & np.isfinite(r_u.phase)
        diff = float(np.max(geodesic_distance(r_b.phase[ok], r_u.phase[ok]))) if ok.any() else 0
        m = len(x0)
        print(f"{name:8} {m:6d} {m / t_b:16.0f} {m / t_u:12.0f} {t_b / t_u:6.3f} {diff:12.1e}")


if __name__ == "__main__":
    main()
