"""Which lane count is fastest: the workloads of ``bench_lanes.py`` (the fixed-horizon phase by
default; ``--workloads`` also takes those of the other kernel families) run with each lane count
of ``--counts``, alternately, on one thread (thread CPU time, best of ``--repeat``), with the
CPU flags; the ratios are against the count ``lanes = "auto"`` picks on this CPU
(:func:`fractaliso_cli.integrate.lanes.host_lanes`). Every count gives the same bits, which it
checks.

    python benchmarks/bench_lane_count.py --counts 4,8,16
    python benchmarks/bench_lane_count.py --counts 4,8 --workloads ml_e_adaptive,map,ftle,sample
    NUMBA_CPU_NAME=haswell python benchmarks/bench_lane_count.py --counts 4,8   # AVX2 code

With ``NUMBA_CPU_NAME`` the kernels are compiled for that CPU (haswell: AVX2 and FMA, no
AVX-512) and run on this one: the AVX2 code paths measured on an AVX-512 machine.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_estimate import cpu_flags  # noqa: E402
from bench_lanes import (  # noqa: E402
    OTHER,
    WORKLOADS,
    _same,
    other_workload,
    points,
    problem_of,
    run_once,
)

from fractaliso_cli.integrate.lanes import host_lanes  # noqa: E402


def workload(key: str):
    """(fn(lanes, warm=False), the result fields compared) of workload ``key``: a
    fixed-horizon phase of WORKLOADS or another family's of OTHER (warm: a short run that
    compiles or loads)."""
    if key in OTHER:
        fn, fields, _ = other_workload(key)
        return fn, fields
    w = WORKLOADS[key]
    problem = problem_of(w)
    x0 = points(w, problem.model)

    def fn(nl, warm=False):
        return run_once(problem, x0[:2] if warm else x0, nl)[1]
    return fn, ("average", "status", "nfev", "final_state")


def compare(key: str, counts: list[int], repeat: int) -> dict[int, float]:
    """Best thread CPU seconds per lane count for workload ``key``, the counts run
    alternately (asserting equal bits)."""
    fn, fields = workload(key)
    for nl in counts:  # compile or load outside the timings
        fn(nl, warm=True)
    best = dict.fromkeys(counts, math.inf)
    res = {}
    for _ in range(repeat):
        for nl in counts:
            t0 = time.thread_time()
            res[nl] = fn(nl)
            best[nl] = min(best[nl], time.thread_time() - t0)
    for nl in counts[1:]:
        if not _same(res[nl], res[counts[0]], fields):
            raise SystemExit(f"{key}: {nl} lanes differ from {counts[0]}")
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--counts", default="4,8,16")
    ap.add_argument("--workloads", default="vdp,lorenz,fr",
                    help="of bench_lanes' WORKLOADS (fixed horizon) or OTHER (the other "
                         "families: ml_e_adaptive, map, map_smooth, ftle, map_ftle, sample)")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    counts = [int(c) for c in args.counts.split(",")]
    auto = host_lanes()
    target = os.environ.get("NUMBA_CPU_NAME", "host")
    print(f"CPU flags: {cpu_flags()}; kernels compiled for: {target}; auto picks {auto} "
          f"lanes here; best of {args.repeat}, one thread")
    ref = auto if auto in counts else counts[0]
    print(f"{'workload':9}" + "".join(f"{f'{c} lanes s':>12}" for c in counts)
          + "".join(f"{f'speed {c}:{ref}':>12}" for c in counts if c != ref))
    for key in args.workloads.split(","):
        best = compare(key.strip(), counts, args.repeat)
        print(f"{key:9}" + "".join(f"{best[c]:12.4f}" for c in counts)
              + "".join(f"{best[ref] / best[c]:11.2f}x" for c in counts if c != ref))


if __name__ == "__main__":
    main()
