"""Where the first run of a model spends its time: numba's compile events, per function.

Runs ``fractaliso_cli.phase(CONFIG, profile="quick", workers=1)`` in a fresh process with
empty kernel caches (``FRACTALISO_CACHE_DIR`` and ``NUMBA_CACHE_DIR`` new temporary folders),
records every ``numba:compile`` event (numba.core.event) and prints the compile time of each
function (its own time: nested compilations are counted once, in the function that compiled
them), the total compile time and the wall time of the whole run, then the same run warm on
those caches; per run also when its first and last phase chunks finished, how many rows
ran on which lane count, and when the process ended; before the warm run it waits for the
background process compiling the lane kernels (:mod:`fractaliso_cli.integrate.warmup`), which
outlives the cold run, and says how long that took after the cold run's exit.  ``--edit``
then changes one term of a user model's equations (a coefficient of its first equation) and
times the rerun on the same caches: what a researcher pays per edit.
``--baseline DIR`` runs the same measurements first with the package of another checkout
(``PYTHONPATH=DIR``), side by side on this machine, and prints the ratios.

Usage: python benchmarks/bench_compile.py [--configs vdp user_lorenz] [--top 15]
                                          [--edit user_lorenz] [--baseline /path/to/checkout]
                                          [--profile ""]  (the config without a profile)
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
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
from fractaliso_cli.execution import phases

chunks, chunk_of = [], phases.phase_arrays


def timed_chunk(problem, x0):
    out = chunk_of(problem, x0)
    chunks.append([time.perf_counter() - t0, len(x0), sorted(set(out["lanes"].tolist()))])
    return out


phases.phase_arrays = timed_chunk
t0 = time.perf_counter()
with event.install_listener("numba:compile", Listener()):
    fractaliso_cli.phase(sys.argv[1], profile=sys.argv[3] or None, workers=1, out=sys.argv[2])
wall = time.perf_counter() - t0
print(json.dumps({"wall_s": wall, "compile": dict(totals), "chunks": chunks}), flush=True)
"""


def _run(config: str, out: str, env: dict, profile: str = "quick") -> dict:
    """One run in a child process; it imports the package from $PYTHONPATH when set (run
    there, so that this checkout's folder does not come first on sys.path).  ``exit_s``:
    the child's whole life, imports and any wait at exit included."""
    path = config if config.endswith(".toml") else str(ROOT / "configs" / f"{config}.toml")
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-c", _CHILD, path, out, profile],
                       cwd=env.get("PYTHONPATH") or ROOT,
                       env=env, check=True, capture_output=True, text=True)
    return {**json.loads(r.stdout.strip().splitlines()[-1]),
            "exit_s": time.perf_counter() - t0}


def _wait_for_children() -> float:
    """Wait until no background compile process (``fractaliso_cli.integrate.warmup``) is
    left on this machine; the seconds waited."""
    t0 = time.perf_counter()
    while any(b"fractaliso_cli.integrate.warmup" in _cmdline(p)
              for p in Path("/proc").glob("[0-9]*/cmdline")):
        time.sleep(0.2)
    return time.perf_counter() - t0


def _cmdline(path: Path) -> bytes:
    """A process's command line (empty once it has gone)."""
    try:
        return path.read_bytes()
    except OSError:
        return b""


def cpu_flags() -> str:
    import llvmlite.binding as llvm

    features = llvm.get_host_cpu_features()
    return f"{llvm.get_host_cpu_name()}, " + ", ".join(
        f"{f} {'yes' if features.get(f, False) else 'no'}" for f in ("avx2", "fma", "avx512f"))


def measure(config: str, pythonpath: str | None, edit: bool = False,
            profile: str = "quick") -> dict:
    """Cold first run, warm rerun and (``edit``) a rerun after editing one term, in fresh
    caches; with ``pythonpath``, of the package found there; ``profile`` "" runs the config
    without one."""
    with tempfile.TemporaryDirectory() as kernels, tempfile.TemporaryDirectory() as nb, \
            tempfile.TemporaryDirectory() as outs:
        env = {**os.environ, "FRACTALISO_CACHE_DIR": kernels, "NUMBA_CACHE_DIR": nb}
        if pythonpath:
            env["PYTHONPATH"] = pythonpath
        cold = _run(config, f"{outs}/1", env, profile)
        cold["children_s"] = _wait_for_children()
        result = {"cold": cold, "warm": _run(config, f"{outs}/2", env, profile)}
        if edit:
            text = (ROOT / "configs" / f"{config}.toml").read_text()
            head, eqs = text.split("[model.equations]", 1)
            line = next(ln for ln in eqs.splitlines() if "=" in ln)
            key, rhs = line.split("=", 1)
            edited = f'{key}= "1.0000001 * ({rhs.strip().strip(chr(34))})"'
            path = Path(outs) / f"{config}_edited.toml"
            path.write_text(head + "[model.equations]" + eqs.replace(line, edited, 1))
            result["edit"] = _run(str(path), f"{outs}/3", env, profile)
    return result


def _report(label: str, config: str, res: dict, top: int) -> None:
    cold, warm = res["cold"], res["warm"]
    comp = sorted(cold["compile"].items(), key=lambda kv: -kv[1])
    total = sum(cold["compile"].values())
    line = (f"{label} {config}: first run {cold['wall_s']:.1f} s, of which compiling "
            f"{total:.1f} s ({len(comp)} functions); warm {warm['wall_s']:.1f} s")
    if "edit" in res:
        line += f"; after an edit {res['edit']['wall_s']:.1f} s"
    print(line)
    for kind, r in res.items():
        chunks = r.get("chunks") or [[float("nan"), 0, []]]
        runs = [f"{n} ({rows} rows) on {lanes}" for lanes, n, rows in _runs(chunks)]
        print(f"  {kind}: first chunk done at {chunks[0][0]:.1f} s, last at {chunks[-1][0]:.1f}"
              f" s, process exit {r.get('exit_s', float('nan')):.1f} s"
              + (f", background compile done {r['children_s']:.1f} s after"
                 if "children_s" in r else "")
              + "; chunks by lanes: " + " ".join(runs))
    for name, s in comp[:top]:
        print(f"  {s:6.1f} s  {name}")


def _runs(chunks: list) -> list[tuple]:
    """(lane counts, chunks, rows) for each run of chunks on the same lane counts."""
    out: list[list] = []
    for _, rows, lanes in chunks:
        if out and out[-1][0] == lanes:
            out[-1][1:] = [out[-1][1] + 1, out[-1][2] + rows]
        else:
            out.append([lanes, 1, rows])
    return [(",".join(map(str, lanes)), n, rows) for lanes, n, rows in out]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", nargs="+", default=["vdp"])
    ap.add_argument("--edit", nargs="*", default=[], help="user-model configs to edit")
    ap.add_argument("--top", type=int, default=15)
    ap.add_argument("--baseline", help="a checkout of the revision to compare with")
    ap.add_argument("--profile", default="quick", help='the config\'s profile ("": none)')
    args = ap.parse_args()
    print(f"CPU: {cpu_flags()}")
    for config in args.configs:
        edit = config in args.edit
        base = measure(config, args.baseline, edit, args.profile) if args.baseline else None
        this = measure(config, None, edit, args.profile)
        if base:
            _report("baseline", config, base, args.top)
        _report("this", config, this, args.top)
        if base:
            ratios = {k: base[k]["wall_s"] / this[k]["wall_s"] for k in this}
            print(f"{config}: baseline / this = " + ", ".join(
                f"{k} {v:.2f}x" for k, v in ratios.items()))


if __name__ == "__main__":
    main()
