"""Start-up cost: a warm quick run, the package import, and the first run of a model.

* warm start: ``python -m fractaliso_cli phase configs/vdp.toml --quick --workers 1
  --no-progress --out TMP`` with the kernels already compiled, a new TMP each time (so the run
  computes, not "up to date"); median of ``--repeat`` runs, against the previous measurement;
* import: ``python -c "import fractaliso_cli"``, median of ``--repeat`` runs;
* first run per model: the same quick ``phase`` run of a shipped config with empty kernel
  caches (``FRACTALISO_CACHE_DIR`` for the generated model kernels and ``NUMBA_CACHE_DIR`` for
  every other compiled function, both new temporary folders), then again warm on those caches;
  the difference is the compile time.  Only the models named by ``--models`` (each costs a
  full compilation, tens of seconds).

Usage: python benchmarks/bench_startup.py [--repeat 5] [--models vdp lorenz_z319 mezic_map]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PREVIOUS_WARM_S = 2.15  # warm start of the quick vdp phase run before this benchmark existed


def _timed(args: list[str], env: dict | None = None) -> float:
    t0 = time.perf_counter()
    subprocess.run(args, cwd=ROOT, env=env, check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def _phase(config: str, out: str) -> list[str]:
    return [sys.executable, "-m", "fractaliso_cli", "phase", f"configs/{config}.toml",
            "--quick", "--workers", "1", "--no-progress", "--out", out]


def warm_start(repeat: int) -> list[float]:
    with tempfile.TemporaryDirectory() as tmp:
        _timed(_phase("vdp", f"{tmp}/warmup"))  # compiles if the cache is cold
        return [_timed(_phase("vdp", f"{tmp}/run{k}")) for k in range(repeat)]


def first_run(config: str) -> tuple[float, float]:
    """(seconds with empty caches, seconds warm on the caches it filled)."""
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "FRACTALISO_CACHE_DIR": f"{tmp}/kernels",
               "NUMBA_CACHE_DIR": f"{tmp}/numba"}
        cold = _timed(_phase(config, f"{tmp}/cold"), env)
        warm = _timed(_phase(config, f"{tmp}/warm"), env)
    return cold, warm


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--models", nargs="*", default=["vdp", "lorenz_z319", "mezic_map"],
                    help="shipped configs (without .toml) whose first run is timed")
    a = ap.parse_args()
    warm = warm_start(a.repeat)
    imports = [_timed([sys.executable, "-c", "import fractaliso_cli"]) for _ in range(a.repeat)]
    med = statistics.median(warm)
    print(f"warm start, quick vdp phase run: median {med:.2f} s over {a.repeat} runs "
          f"(min {min(warm):.2f}, max {max(warm):.2f}); previously {PREVIOUS_WARM_S:.2f} s "
          f"({med / PREVIOUS_WARM_S:.2f}x)")
    print(f"import fractaliso_cli: median {statistics.median(imports):.3f} s over {a.repeat} "
          "runs")
    for config in a.models:
        cold, warm_s = first_run(config)
        print(f"first run, quick phase of configs/{config}.toml: {cold:.1f} s with empty "
              f"caches, {warm_s:.1f} s warm: compiling took about {cold - warm_s:.1f} s")


if __name__ == "__main__":
    main()
