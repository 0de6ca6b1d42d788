"""The lane count of a batch and the vectorizer switch its kernels compile under.

Every kernel advances LANES trajectories in lockstep (:mod:`.kernel_template`); one lane is the
scalar kernel, and the results are bitwise the same for every count.
"""

from __future__ import annotations

import functools
import os
import re
import threading
from contextlib import contextmanager

LANE_CHOICES = (1, 4, 8, 16)
"""Allowed lane counts; 1 is the scalar kernels."""

ENV_VAR = "FRACTALISO_LANES"
"""Environment override of ``lanes="auto"``: auto, 1, 4, 8 or 16."""

AUTO_LANES = (("avx512f", 8), ("avx2", 8))
"""``lanes = "auto"`` by the widest vector extension of the CPU, as measured per core
(``benchmarks/bench_lane_count.py``, one thread, best of 3; every count gives the same bits):

- AVX2 (AMD EPYC znver3): 8 lanes, two vectors a step, run the fixed-horizon phase of VdP,
  Lorenz and FR 1.20x, 1.28x, 1.17x faster than 4 (haswell code on an AVX-512 machine: 1.22x,
  1.25x, 1.16x).  The other families: sampling 1.30x, maps 1.28x (1.18x with an expression
  observable), the adaptive horizon of ML (E) 1.01x; the FTLE kernels run 5-6% slower on 8
  than on 4 (Lorenz 0.95x, the map 0.94x): one table serves every family, at that cost.
  16 lanes run 1.10x, 1.11x, 1.16x faster than 8 on the phase, 0.90x on ML (E)'s adaptive
  horizon.
- AVX-512 (znver4): 16 lanes run the phase 1.11x, 1.39x, 1.13x faster than 8.
- 16 is not the default on either: every kernel module takes about twice as long to compile,
  and a first run compiles several (``lanes = 16`` in a config for long runs)."""
FALLBACK_LANES = 4
"""Without AVX2: two 128-bit vectors."""
_LOCK = threading.Lock()


_SLP = {"depth": 0, "saved": 0}


@contextmanager
def slp_vectorized():
    """numba's SLP vectorizer switched on (it is off by default) for the lane kernels that
    compile inside this block; it packs the lanes' straight-line arithmetic into vector
    registers and changes no result (no reassociation or contraction without fastmath)."""
    from numba.core import config

    with _LOCK:
        if _SLP["depth"] == 0:
            _SLP["saved"] = config.SLP_VECTORIZE
            config.SLP_VECTORIZE = 1
        _SLP["depth"] += 1
    try:
        yield
    finally:
        with _LOCK:
            _SLP["depth"] -= 1
            if _SLP["depth"] == 0:
                config.SLP_VECTORIZE = _SLP["saved"]


def vector_ops(dispatcher) -> tuple[int, int]:
    """(packed, scalar) double add/sub/mul/div instructions in the machine code of a compiled
    numba ``dispatcher`` (its first signature): whether LLVM packed its lanes."""
    asm = dispatcher.inspect_asm(dispatcher.signatures[0])
    return (len(re.findall(r"\bv?(?:add|sub|mul|div)pd\b", asm)),
            len(re.findall(r"\bv?(?:add|sub|mul|div)sd\b", asm)))


@functools.cache
def host_lanes() -> int:
    """Lane count of ``lanes = "auto"`` on this CPU (:data:`AUTO_LANES`)."""
    import llvmlite.binding as llvm

    features = llvm.get_host_cpu_features()
    return next((n for flag, n in AUTO_LANES if features.get(flag, False)), FALLBACK_LANES)


def _parse(value) -> int | str:
    if isinstance(value, str):
        v = value.strip().lower()
        if v == "auto":
            return "auto"
        value = int(v)
    value = int(value)
    if value not in LANE_CHOICES:
        raise ValueError(f"lanes must be 'auto' or one of {LANE_CHOICES}, not {value!r}")
    return value


def resolve_lanes(lanes="auto", batch_size: int | None = None) -> int:
    """The lane count to use: an explicit 1/4/8 as given; "auto": $FRACTALISO_LANES if set,
    else :func:`host_lanes`, except 1 for a batch of a single trajectory."""
    choice = _parse(lanes)
    if choice == "auto":
        env = os.environ.get(ENV_VAR, "").strip()
        choice = _parse(env) if env else "auto"
    if choice == "auto":
        choice = 1 if batch_size is not None and batch_size < 2 else host_lanes()
    return int(choice)


def auto_lanes(lanes="auto") -> bool:
    """Whether :func:`resolve_lanes` picks the count itself: ``lanes`` and $FRACTALISO_LANES
    are "auto" (or the latter unset).  Only then may a batch run on one lane while its lane
    kernels compile (:mod:`.warmup`)."""
    env = os.environ.get(ENV_VAR, "").strip()
    return _parse(lanes) == "auto" and (not env or _parse(env) == "auto")
