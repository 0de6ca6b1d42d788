"""Where the first run of a model spends its time: numba's compile events, per function.

Runs ``fractaliso_cli.phase(CONFIG, profile="quick", workers=1)`` in a fresh process with
empty kernel caches (``FRACTALISO_CACHE_DIR`` and ``NUMBA_CACHE_DIR`` new temporary folders),
records every ``numba:compile`` event (numba.core.event) and prints the compile time of each
function (its own time: nested compilations are counted once, in the function that compiled
them), the total compile time and the wall time of the whole run, then the same run warm on
those caches.

Usage: python benchmarks/bench_compile.py [--configs vdp user_lorenz] [--top 15]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_CHILD = r"""
import json, sys, time
from collections import defaultdict
from numba.core import event

totals, stack, starts = defaultdict(float), [], {}


class Listener(event.Listener):
    def on_start(self, ev):
        stack.append([ev.data["dispatcher"].py_func.__qualname__, time.perf_counter(), 0.0])

    def on_end(self, ev):
        name, t0, nested = stack.pop()
        took = time.perf_counter() - t0
        totals[name] += took - nested
        if stack:
            stack[-1][2] += took


import fractaliso_cli

t0 = time.perf_counter()
with event.install_listener("numba:compile", Listener()):
    fractaliso_cli.phase(sys.argv[1], profile="quick", workers=1, out=sys.argv[2])
wall = time.perf_counter() - t0
print(json.dumps({"wall_s": wall, "compile": dict(totals)}))
"""


def _run(config: str, out: str, env: dict) -> dict:
    r = subprocess.run([sys.executable, "-c", _CHILD, f"configs/{config}.toml", out], cwd=ROOT,
                       env=env, check=True, capture_output=True, text=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", nargs="+", default=["vdp"])
    ap.add_argument("--top", type=int, default=15)
    args = ap.parse_args()
    for config in args.configs:
        with tempfile.TemporaryDirectory() as kernels, tempfile.TemporaryDirectory() as nb, \
                tempfile.TemporaryDirectory() as out1, tempfile.TemporaryDirectory() as out2:
            env = {**os.environ, "FRACTALISO_CACHE_DIR": kernels, "NUMBA_CACHE_DIR": nb}
            cold = _run(config, out1, env)
            warm = _run(config, out2, env)
        comp = sorted(cold["compile"].items(), key=lambda kv: -kv[1])
        total = sum(cold["compile"].values())
        print(f"{config}: first run {cold['wall_s']:.1f} s, of which compiling {total:.1f} s "
              f"({len(comp)} functions); warm {warm['wall_s']:.1f} s")
        for name, s in comp[:args.top]:
            print(f"  {s:6.1f} s  {name}")


if __name__ == "__main__":
    main()
