"""What `phase.gradient = true` costs: a Van der Pol (or Lorenz) grid's phases with and
without ∇Θ (warm kernels, the best of a few runs each), their ratio beside the design target
n + 1 (one phase field's time per Fourier average of the variational system), with the CPU
flags.

    python benchmarks/bench_gradient.py                   # VdP 40 x 40, 1 worker
    python benchmarks/bench_gradient.py --num 80 --workers 2 --repeat 3
    python benchmarks/bench_gradient.py --model lorenz --num 20

The gradient integrates the variational system (n + n² components) once, at the phase's
tolerance with its error norm over x only (the phase run's own steps), accumulating the n + 1
Fourier averages on the same steps; the target n + 1 is what n + 1 separate phase-sized runs
would cost.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_estimate import cpu_flags  # noqa: E402

# model -> (horizon, rtol, x range, y range, fixed variables): VdP on [-3, 3]², Lorenz on the
# cross-section z = 319 of Fig. 2(c) with the paper's phase settings (g = x, T = 50, rtol 1e-9)
CASES = {"vdp": (60.0, 1e-10, (-3.0, 3.0), (-3.0, 3.0), {}),
         "lorenz": (50.0, 1e-9, (-60.0, 60.0), (-160.0, 160.0), {"z": 319.0})}


def config(num: int, gradient: bool, model: str = "vdp"):
    from fractaliso_cli.config import validate_config

    horizon, rtol, (x0, x1), (y0, y1), fixed = CASES[model]
    return validate_config({
        "name": "bench_gradient", "model": {"name": model},
        "phase": {"omega0": "computed", "window": "last_period", "horizon": horizon,
                  "rtol": rtol, "gradient": gradient},
        "plot": {"show_cycle": False},
        "grid": {"axes": {"x": {"start": x0, "stop": x1, "num": num},
                          "y": {"start": y0, "stop": y1, "num": num}}, "fixed": fixed}})


def best(num: int, gradient: bool, workers: int, repeat: int,
         model: str = "vdp") -> tuple[float, float, float]:
    """The best of ``repeat`` runs: (whole run, the phases' batch, the gradient's) seconds."""
    from fractaliso_cli.experiments import phase

    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = phase.run(config(num, gradient, model), workers=workers, progress=False)
        runs.append((time.perf_counter() - t0, res.stats.wall_s, res.gradient_seconds))
    return min(runs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--num", type=int, default=40, help="points per axis")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--model", choices=tuple(CASES), default="vdp")
    args = ap.parse_args()
    best(4, True, args.workers, 1, args.model)  # compile or load every kernel first
    plain, phases, _ = best(args.num, False, args.workers, args.repeat, args.model)
    both, _, grad = best(args.num, True, args.workers, args.repeat, args.model)
    from fractaliso_cli.models import get_model

    n = get_model(args.model).dim
    horizon, rtol, _, _, fixed = CASES[args.model]
    settings = "".join(f"{k} = {v:g}, " for k, v in fixed.items()) + \
        f"T = {horizon:g}, last-period window, rtol {rtol:g}"
    print(f"CPU flags: {cpu_flags()}; {args.workers} worker(s); {args.model} {args.num} x "
          f"{args.num}, {settings}")
    print(f"without gradient: {plain:8.3f} s (the phases' batch {phases:.3f} s)")
    print(f"with gradient:    {both:8.3f} s (the gradient's batch {grad:.3f} s)")
    print(f"gradient / phases: {grad / phases:.2f} phase fields' time (design target "
          f"<= n + 1 = {n + 1}); whole runs {both / plain:.2f}")


if __name__ == "__main__":
    main()
