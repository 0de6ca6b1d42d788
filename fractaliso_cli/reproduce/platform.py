"""The platform a quick expectation was recorded on: what decides the last bits of a run.

A quick run is deterministic on one platform.  Across machines the numbers are the same bits
where the tool chooses the code (``fractaliso_cli.portable``: the C library's functions, fits
without BLAS; kernels without fastmath), and what is left can differ: the C library's variant
for the CPU, the compiler's code for the host, numpy's and BLAS's CPU dispatch.  The platform
id hashes those inputs; the description beside it is for people.

:func:`perturbed_environment` is the environment of the spread run (``reproduce --quick
--measure-spread``): every such input moved at once on the same machine, and each phase moved
by one ulp, so that each row's cross-platform spread is measured rather than guessed.
"""

from __future__ import annotations

import hashlib
import json
import platform as _platform
from pathlib import Path

from ..portable import PERTURB_ULPS_ENV

# numpy's float64 loops whose implementation numpy picks by CPU (X86_V3 / X86_V4 / baseline)
_DISPATCHED = ("arctan2", "exp", "log", "sin", "cos", "tanh", "power", "log10")
_FEATURES = ("SSE42", "AVX", "AVX2", "FMA3", "AVX512F", "AVX512_SKX", "ASIMD", "SVE")


def _cpu_model() -> tuple[str, str]:
    vendor = model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            key = key.strip()
            if key == "vendor_id" and not vendor:
                vendor = value.strip()
            elif key == "model name" and not model:
                model = value.strip()
    except OSError:
        pass
    return vendor, model or _platform.processor()


def _numpy_cpu():
    try:
        from numpy._core import _multiarray_umath as m
    except ImportError:  # numpy < 2
        from numpy.core import _multiarray_umath as m
    features = getattr(m, "__cpu_features__", {})
    targets = getattr(m, "__cpu_targets_info__", {})
    return features, targets


def describe() -> dict:
    """What decides the last bits here: CPU features, C library, numpy, numba/LLVM, BLAS."""
    import llvmlite
    import llvmlite.binding as llvm
    import numba
    import numpy as np

    features, targets = _numpy_cpu()
    dispatch = {}
    for fn in _DISPATCHED:
        loops = targets.get(fn, {})
        loop = loops.get("dd") or loops.get("ddd")
        if loop:
            dispatch[fn] = loop.get("current", "")
    vendor, model = _cpu_model()
    try:
        blas = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        blas = f"{blas.get('name', '')} {blas.get('version', '')}".strip()
    except Exception:  # the layout of show_config is numpy's to change
        blas = ""
    return {
        "machine": _platform.machine(),
        "vendor": vendor,
        "cpu": model,
        "features": [f for f in _FEATURES if features.get(f)],
        "llvm_host_cpu": llvm.get_host_cpu_name(),
        "libc": " ".join(v for v in _platform.libc_ver() if v),
        "numpy": np.__version__,
        "numpy_dispatch": dispatch,
        "blas": blas,
        "numba": numba.__version__,
        "llvmlite": llvmlite.__version__,
    }


def platform_id(description: dict) -> str:
    """Twelve hex digits over the fields that can change a result's bits (not the model name
    of the CPU: two CPUs with the same features run the same code)."""
    keys = ("machine", "features", "libc", "numpy", "numpy_dispatch", "blas", "numba",
            "llvmlite")
    text = json.dumps({k: description.get(k) for k in keys}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def here() -> tuple[str, dict]:
    d = describe()
    return platform_id(d), d


def summary(description: dict) -> str:
    """One line for the report: CPU, features, libc, numpy."""
    return (f"{description.get('vendor') or '?'} {description.get('cpu') or '?'} "
            f"({' '.join(description.get('features', [])) or 'baseline'}; "
            f"{description.get('libc') or 'libc ?'}; numpy {description.get('numpy', '?')}, "
            f"numba {description.get('numba', '?')})")


def load_platforms(path: Path) -> dict:
    return json.loads(path.read_text()) if path.exists() else {}


def save_platform(pid: str, description: dict, path: Path, **extra) -> None:
    table = load_platforms(path)
    table[pid] = {**table.get(pid, {}), **description, **extra}
    path.write_text(json.dumps(table, indent=1, sort_keys=True) + "\n")


def perturbed_environment() -> dict[str, str]:
    """The settings of the spread run: kernels compiled for a generic CPU (the caller gives
    them a kernel cache of their own), numpy's CPU-dispatched loops at its baseline, OpenBLAS
    on an older core, and every phase moved by one ulp (``portable.angle``)."""
    features, _ = _numpy_cpu()
    env = {PERTURB_ULPS_ENV: "1", "NUMBA_CPU_NAME": "generic"}
    disable = [f for f in ("X86_V4", "X86_V3") if features.get(f)]
    if disable:
        env["NPY_DISABLE_CPU_FEATURES"] = " ".join(disable)
    if _platform.machine() in ("x86_64", "AMD64"):
        env["OPENBLAS_CORETYPE"] = "Prescott"
    return env
