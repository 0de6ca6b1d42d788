"""How close `--estimate` comes to the run it estimates: for each config, the estimated CPU
seconds and wall time beside those of the real run (`--force`, into a temporary folder), on
this machine, with the CPU flags.

    python benchmarks/bench_estimate.py                       # three psc configs, --quick
    python benchmarks/bench_estimate.py --configs configs/psc_ml_elliptic.toml --full

The estimate's CPU time is the run's trajectories (and convergence check) only; the real run
adds the cycle search, the bootstrap and the figure, so small runs come out above it.
"""

from __future__ import annotations

import argparse
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ("configs/psc_ml_elliptic.toml", "configs/psc_fitzhugh_rinzel.toml",
           "configs/psc_mezic_map_x10.toml")


def cpu_flags() -> str:
    try:
        flags = next(line for line in Path("/proc/cpuinfo").read_text().splitlines()
                     if line.startswith("flags")).split()
    except (OSError, StopIteration):
        return "unknown"
    return " ".join(f for f in ("sse4_2", "avx", "avx2", "fma", "avx512f") if f in flags)


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def measure(config: str, quick: bool, workers: int) -> dict:
    size = ["--quick"] if quick else []
    base = [sys.executable, "-m", "fractaliso_cli", "psc", config, *size,
            "--workers", str(workers)]
    est = subprocess.run([*base, "--estimate"], cwd=ROOT, capture_output=True, text=True,
                         check=True).stdout
    hours = float(re.search(r"here, ([0-9.e+-]+) CPU-hours", est).group(1))
    wall_est = est.split("estimated: ")[1].split(" wall")[0]
    with tempfile.TemporaryDirectory() as out:
        c0, t0 = _children_cpu(), time.perf_counter()
        subprocess.run([*base, "--out", out, "--force", "--no-progress"], cwd=ROOT,
                       capture_output=True, text=True, check=True)
        wall, cpu = time.perf_counter() - t0, _children_cpu() - c0
    return {"config": config, "cpu_est": hours * 3600, "cpu": cpu, "wall_est": wall_est,
            "wall": wall}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--configs", nargs="+", default=list(DEFAULT))
    ap.add_argument("--full", action="store_true", help="full size instead of --quick")
    ap.add_argument("--workers", type=int, default=1)
    args = ap.parse_args()
    print(f"CPU flags: {cpu_flags()}; workers {args.workers}; "
          f"{'full size' if args.full else '--quick'}")
    print(f"{'config':<40} {'CPU est (s)':>12} {'CPU run (s)':>12} {'ratio':>7} "
          f"{'wall est':>9} {'wall run (s)':>12}")
    for config in args.configs:
        m = measure(config, not args.full, args.workers)
        print(f"{m['config']:<40} {m['cpu_est']:>12.1f} {m['cpu']:>12.1f} "
              f"{m['cpu_est'] / m['cpu']:>7.2f} {m['wall_est']:>9} {m['wall']:>12.1f}")


if __name__ == "__main__":
    main()
