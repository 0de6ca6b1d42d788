"""Lane kernels per model: generation, loading, and the choice of the lane count.

The lane module of a model is its scalar kernel module (:func:`.codegen.module_source`)
followed by :mod:`.lane_template` with the lane count and unrolled lane stages filled in.  It
is written to the same cache folder as the scalar modules and imported the same way, one
module per (model, lane count).
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import threading
from pathlib import Path
from types import ModuleType

import numba

from . import codegen, lane_template

LANE_CHOICES = (1, 4, 8)
"""Allowed lane counts; 1 is the scalar kernels."""

ENV_VAR = "FRACTALISO_LANES"
"""Environment override of ``lanes="auto"``: auto, 1, 4 or 8."""

AVX512_LANES = 8  # float64 per 512-bit register
AVX2_LANES = 4  # float64 per 256-bit register; also the default without either

_BEGIN = "# CODEGEN-BEGIN scalar kernels"
_END = "# CODEGEN-END scalar kernels"
_LANES_LINE = "LANES = 8  # CODEGEN: lane count"
_STAGES_LINE = "_lane_attempt_rk45 = _lane_attempt_dop853 = None  # CODEGEN: unrolled lane stages"
_TERMS_LINE = "_lane_error_terms_rk45 = _lane_error_terms_dop853 = None  # CODEGEN: with the stages"
_LOCK = threading.Lock()
_LOADED: dict[str, ModuleType] = {}


def host_lanes() -> int:
    """Lane count for this CPU: 8 with AVX-512F, else 4."""
    import llvmlite.binding as llvm

    features = llvm.get_host_cpu_features()
    return AVX512_LANES if features.get("avx512f", False) else AVX2_LANES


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


def _lin(terms: list[tuple[float, str]]) -> str:
    parts = [f"{c!r} * {x}" for c, x in terms if c != 0.0]
    return " + ".join(parts) if parts else "0.0"


def unrolled_lane_source(tab) -> str:
    """``_lane_attempt_<m>`` and ``_lane_error_terms_<m>`` for the tableau ``tab``: the
    scalar unrolled stages of :func:`.tableaus.unrolled_source` with a lane index added and
    the same literal coefficients in the same order."""
    m = tab.name.lower()
    s = tab.n_stages
    deco = '@njit(cache=True, nogil=True, error_model="numpy")'
    lines = [deco,
             f"def _lane_attempt_{m}(Y, S, p, K, Yt, Yn, G, obs):",
             "    n = Y.shape[0]",
             "    for l in range(LANES):",
             "        G[0, l] = Y[obs, l]"]
    for i in range(1, s):
        combo = _lin([(float(tab.A[i, j]), f"K[{j}, k, l]") for j in range(i)])
        lines += ["    for k in range(n):",
                  "        for l in range(LANES):",
                  f"            Yt[k, l] = Y[k, l] + S[HH, l] * ({combo})",
                  "    for l in range(LANES):",
                  f"        G[{i}, l] = Yt[obs, l]",
                  f"        rhs(Yt[:, l], p, K[{i}, :, l])"]
    combo = _lin([(float(tab.B[j]), f"K[{j}, k, l]") for j in range(s)])
    lines += ["    for k in range(n):",
              "        for l in range(LANES):",
              f"            Yn[k, l] = Y[k, l] + S[HH, l] * ({combo})",
              "    for l in range(LANES):",
              f"        rhs(Yn[:, l], p, K[{s}, :, l])",
              "", "",
              deco,
              f"def _lane_error_terms_{m}(K, k, l):",
              f"    return ({_lin([(float(tab.E[j]), f'K[{j}, k, l]') for j in range(s + 1)])}, "
              f"{_lin([(float(tab.E3[j]), f'K[{j}, k, l]') for j in range(s + 1)])})",
              ""]
    return "\n".join(lines) + "\n"


def lane_source(rhs_module: str, rhs_name: str, jac_name: str, lanes: int) -> str:
    """Source text of the lane module of ``rhs_module.rhs_name`` with ``lanes`` lanes."""
    from .tableaus import TABLEAUS

    template = Path(lane_template.__file__).read_text()
    for line in (_BEGIN, _END, _LANES_LINE, _STAGES_LINE, _TERMS_LINE):
        if line not in template:
            raise RuntimeError(f"lane template lost its CODEGEN line {line!r}")
    head, rest = template.split(_BEGIN, 1)
    _, tail = rest.split(_END, 1)
    stages = "\n".join(unrolled_lane_source(TABLEAUS[k]) for k in ("RK45", "DOP853"))
    tail = tail.replace(_LANES_LINE, f"LANES = {int(lanes)}")
    tail = tail.replace(_STAGES_LINE, "\n" + stages).replace(_TERMS_LINE, "")
    scalar = codegen.module_source(rhs_module, rhs_name, jac_name)
    return scalar + "\n\n# ---- lane kernels (lane_template.py) ----\n" + head + tail


def lane_kernels_for(rhs_module: str, rhs_name: str, jac_name: str, lanes: int,
                     extra_key: str = "") -> ModuleType:
    """Import (writing it first if needed) the lane module of one model's functions."""
    here = Path(__file__)
    files = (lane_template.__file__, here, here.with_name("kernel_template.py"),
             here.with_name("tableaus.py"), here.with_name("codegen.py"))
    key = hashlib.sha256("\n".join(
        [*(Path(f).read_text() for f in files), rhs_module, rhs_name, jac_name, str(lanes),
         numba.__version__, extra_key]).encode()).hexdigest()[:16]
    mod_name = f"_fractaliso_lanes{int(lanes)}_{rhs_name}_{key}"
    with _LOCK:
        if mod_name in _LOADED:
            return _LOADED[mod_name]
        path = codegen.cache_dir() / f"{mod_name}.py"
        if not path.exists():
            tmp = path.with_suffix(f".{os.getpid()}.tmp")
            tmp.write_text(lane_source(rhs_module, rhs_name, jac_name, lanes))
            os.replace(tmp, path)
        spec = importlib.util.spec_from_file_location(mod_name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[mod_name] = module
        spec.loader.exec_module(module)
        _LOADED[mod_name] = module
        return module
