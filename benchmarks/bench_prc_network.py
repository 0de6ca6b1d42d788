"""Benchmark of issue 8: the six-model network experiment (Fig. 13, Appendix D) and a
10^5-point finite PRC of ML (E) (Fig. 12), wall time on this machine.

* network: configs/network_bursting.toml (converged settings by default, ``--profile paper``
  for the paper's), 100 neurons x 6 pulse sizes x 2 phases per model, cycles and the
  convergence check included; ``--network-scale 0.1`` runs 10 neurons and extrapolates the
  phase stage linearly.
* prc: configs/prc_ml_elliptic.toml with ``points`` = 10^5 and no close-up or check;
  ``--prc-points 10000`` runs fewer phases and extrapolates the phase stage to 10^5.

Each line gives the total wall time, the phase stage (the execution layer) and the rest
(cycle search, cycle points, tables, checks), and the extrapolation where the run was scaled.

Usage: python benchmarks/bench_prc_network.py [--profile paper] [--network-scale 1]
       [--prc-points 100000] [--workers 0] [--skip-network] [--skip-prc]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from fractaliso_cli.config import load_config
from fractaliso_cli.config.network import NetworkRun, load_network
from fractaliso_cli.execution.chunks import resolve_workers
from fractaliso_cli.experiments import network, prc

ROOT = Path(__file__).resolve().parents[1]


def _line(what: str, total: float, phase_s: float, n: int, scale: float) -> str:
    out = (f"{what}: {total:.1f} s wall ({phase_s:.1f} s in the phase stage, {n} trajectories, "
           f"{n / max(phase_s, 1e-9):.0f} traj/s; {total - phase_s:.1f} s cycle search, setup "
           f"and checks)")
    if scale != 1.0:
        est = (total - phase_s) + phase_s / scale
        out += f"; extrapolated to full size: {est:.0f} s ({est / 60:.1f} min)"
    return out


def bench_network(profile: str | None, scale: float, workers: int) -> str:
    spec, _ = load_network(ROOT / "configs/network_bursting.toml", profile)
    if scale != 1.0:
        members = []
        for c in spec.members:
            n = max(1, round(c.network.neurons * scale))
            members.append(c.model_copy(update={"network": c.network.model_copy(
                update={"neurons": n})}))
        spec = NetworkRun(spec.name, spec.description, spec.seed, members, spec.plot,
                          spec.execution)
    t0 = time.perf_counter()
    res = network.run(spec, workers=workers, progress=False)
    total = time.perf_counter() - t0
    n = res.stats.n_items
    return _line(f"network, 6 models, {res.neurons} neurons, profile {profile or 'default'}",
                 total, res.stats.wall_s, n, scale)


def bench_prc(profile: str | None, points: int, workers: int) -> str:
    cfg, _ = load_config(ROOT / "configs/prc_ml_elliptic.toml", profile)
    cfg = cfg.model_copy(update={
        "prc": cfg.prc.model_copy(update={"points": points, "closeup": None,
                                          "psc_result": None}),
        "check": cfg.check.model_copy(update={"sample": 0})})
    t0 = time.perf_counter()
    res = prc.run(cfg, workers=workers, progress=False)
    total = time.perf_counter() - t0
    return _line(f"PRC of ML (E), {points} phases, profile {profile or 'default'}", total,
                 res.stats.wall_s, res.stats.n_items, points / 100_000)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--profile", default=None, help="config profile (e.g. paper)")
    ap.add_argument("--network-scale", type=float, default=1.0,
                    help="fraction of the 100 neurons to run (extrapolated to 100)")
    ap.add_argument("--prc-points", type=int, default=100_000,
                    help="PRC phases to run (extrapolated to 10^5)")
    ap.add_argument("--workers", type=int, default=0, help="threads (default: all cores)")
    ap.add_argument("--skip-network", action="store_true")
    ap.add_argument("--skip-prc", action="store_true")
    args = ap.parse_args()
    print(f"{resolve_workers(args.workers)} worker threads")
    if not args.skip_network:
        print(bench_network(args.profile, args.network_scale, args.workers), flush=True)
    if not args.skip_prc:
        print(bench_prc(args.profile, args.prc_points, args.workers), flush=True)


if __name__ == "__main__":
    main()
