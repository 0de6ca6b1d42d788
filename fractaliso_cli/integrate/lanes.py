"""Lane kernels per model: generation, loading, and the choice of the lane count.

The lane module of a model is its scalar kernel module (:func:`.codegen.module_source`)
followed by :mod:`.lane_template` with the lane count and unrolled lane stages filled in.  It
is written to the same cache folder as the scalar modules and imported the same way, one
module per (model, lane count) and, for an expression observable, per observable: the lanes
then call the scalar module's ``_observe`` on each lane's state, as the scalar kernels do.
"""

from __future__ import annotations

import functools
import hashlib
import os
import threading
from contextlib import contextmanager
from pathlib import Path
from types import ModuleType

from ..models.generated import load_generated
from ..models.observable import Observable
from . import codegen, lane_template

LANE_CHOICES = (1, 4, 8)
"""Allowed lane counts; 1 is the scalar kernels."""

ENV_VAR = "FRACTALISO_LANES"
"""Environment override of ``lanes="auto"``: auto, 1, 4 or 8."""

AVX512_LANES = 8  # float64 per 512-bit register
AVX2_LANES = 4  # float64 per 256-bit register; also the default without either
SLP_GROUP = 4  # lanes written out together in the quadrature (one 256-bit vector)

_BEGIN = "# CODEGEN-BEGIN scalar kernels"
_END = "# CODEGEN-END scalar kernels"
_LANES_LINE = "LANES = 8  # CODEGEN: lane count"
_STAGES_LINE = "_lane_attempt_rk45 = _lane_attempt_dop853 = None  # CODEGEN: unrolled lane stages"
_TERMS_LINE = "_lane_error_rk45 = _lane_error_dop853 = None  # CODEGEN: with the stages"
_VAR_LINE = ("_lane_attempt_var_rk45 = _lane_attempt_var_dop853 = None  "
             "# CODEGEN: with the stages")
_QUAD_LINE = "_lane_quad_rk45 = _lane_quad_dop853 = None  # CODEGEN: with the stages"
_EXPRESSION_LINE = ("EXPRESSION_OBSERVABLE = False  # CODEGEN: g is an expression (_observe), "
                    "not x[obs]")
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


@functools.cache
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


def _per_lane(lanes: int, template: str, indent: str = "    ") -> list[str]:
    """``template`` written out once per lane, ``{l}`` replaced by the lane index."""
    return [indent + template.replace("{l}", str(l)) for l in range(lanes)]


def _attempt_lines(tab, lanes: int, name: str, call: str, last: str,
                   observe: str) -> list[str]:
    """``name(Y, S, p, K, Yt, Yn, G, <last>)``: one RK attempt of every lane, the vector
    field evaluated lane by lane by ``call`` (``{y}``, ``{k}``: the lane's state and stage
    columns).  ``observe`` "variable": G[i, l] is the state variable ``obs`` at stage i;
    "expression": the scalar kernels' ``_observe`` writes Re g to G[i, l] and Im g to
    G[STRIDE + i, l]; "": no observable."""
    s = tab.n_stages
    lines = ['@njit(cache=True, nogil=True, error_model="numpy")',
             f"def {name}(Y, S, p, K, Yt, Yn, G, {last}):",
             "    n = Y.shape[0]",
             *_per_lane(lanes, "h{l} = S[HH, {l}]")]
    stage_g = {"variable": "G[{i}, l] = {y}[obs, l]",
               "expression": "_observe({y}[:, l], p, obs, G[:, l], {i})"}.get(observe, "")
    if stage_g:
        lines += ["    for l in range(LANES):",
                  "        " + stage_g.format(i=0, y="Y")]

    def combo_block(target, coeffs):
        out = ["    for k in range(n):"]
        for l in range(lanes):
            combo = _lin([(c, f"K[{j}, k, {l}]") for j, c in enumerate(coeffs)])
            out.append(f"        r{l} = Y[k, {l}] + h{l} * ({combo})")
        out += _per_lane(lanes, f"{target}[k, {{l}}] = r{{l}}", "        ")
        return out

    for i in range(1, s):
        lines += combo_block("Yt", [float(tab.A[i, j]) for j in range(i)])
        lines += ["    for l in range(LANES):"]
        if stage_g:
            lines += ["        " + stage_g.format(i=i, y="Yt")]
        lines += ["        " + call.format(y="Yt[:, l]", k=f"K[{i}, :, l]")]
    lines += combo_block("Yn", [float(tab.B[j]) for j in range(s)])
    lines += ["    for l in range(LANES):",
              "        " + call.format(y="Yn[:, l]", k=f"K[{s}, :, l]"), "", ""]
    return lines


def unrolled_lane_source(tab, lanes: int, observe: str = "variable",
                         complex_observable: bool = False) -> str:
    """``_lane_attempt_<m>`` (the model), ``_lane_attempt_var_<m>`` (its variational system,
    Sec. III.A), ``_lane_error_<m>`` (norm over the first n components) and ``_lane_quad_<m>``
    for ``tab``; ``observe`` as in :func:`_attempt_lines`, and the quadrature of a complex g
    (Im g in G[STRIDE + i]) with ``complex_observable``.

    The arithmetic of :func:`.tableaus.unrolled_source` and of the scalar error norm and
    quadrature, operation for operation, written out per lane as straight-line code that
    loads every lane's operands before it stores any result, so that LLVM's SLP vectorizer
    can pack the lanes into vector registers (it may not reorder a load past a store to an
    array it cannot prove distinct).  The model's rhs is still called lane by lane.
    """
    m = tab.name.lower()
    s = tab.n_stages
    deco = '@njit(cache=True, nogil=True, error_model="numpy")'
    lines = _attempt_lines(tab, lanes, f"_lane_attempt_{m}", "rhs({y}, p, {k})", "obs", observe)
    lines += _attempt_lines(tab, lanes, f"_lane_attempt_var_{m}",
                            "_lane_variational({y}, p, {k}, JW[l])", "JW", "")

    e5 = [float(c) for c in tab.E]
    e3 = [float(c) for c in tab.E3]
    lines += [deco,
              f"def _lane_error_{m}(Y, Yn, K, S, rtol, atol, err, n):",
              *_per_lane(lanes, "s5_{l} = 0.0"),
              *_per_lane(lanes, "s3_{l} = 0.0"),
              "    for k in range(n):"]
    for l in range(lanes):
        lines.append(f"        sc{l} = atol + rtol * max(abs(Y[k, {l}]), abs(Yn[k, {l}]))")
        lines.append(f"        a{l} = {_lin([(c, f'K[{j}, k, {l}]') for j, c in enumerate(e5)])}")
        if m == "dop853":
            lines.append(
                f"        b{l} = {_lin([(c, f'K[{j}, k, {l}]') for j, c in enumerate(e3)])}")
    if m == "dop853":  # scalar: e5 /= sc; e3 /= sc; sums of squares; Hairer's blend
        lines += _per_lane(lanes, "a{l} /= sc{l}", "        ")
        lines += _per_lane(lanes, "b{l} /= sc{l}", "        ")
        lines += _per_lane(lanes, "s5_{l} += a{l} * a{l}", "        ")
        lines += _per_lane(lanes, "s3_{l} += b{l} * b{l}", "        ")
        lines += _per_lane(lanes, "v{l} = abs(S[HH, {l}]) * s5_{l} / "
                                  "math.sqrt((s5_{l} + 0.01 * s3_{l}) * n)")
        lines += _per_lane(lanes, "err[{l}] = 0.0 if (s5_{l} == 0.0 and s3_{l} == 0.0) "
                                  "else v{l}")
    else:  # scalar: e = h * e / sc; RMS
        lines += _per_lane(lanes, "a{l} = S[HH, {l}] * a{l} / sc{l}", "        ")
        lines += _per_lane(lanes, "s5_{l} += a{l} * a{l}", "        ")
        lines += _per_lane(lanes, "err[{l}] = math.sqrt(s5_{l} / n)")
    lines += ["", ""]

    # Quadrature: the scalar fast path (one cos/sin per step, _cis_small per stage) for
    # lanes with |omega h| <= SMALL_ANGLE, the direct sum for the others.  The sums live in
    # W[0] (real), W[1] (imaginary), omega h in W[2]; each stage is written out in groups of
    # SLP_GROUP lanes so that its loads and stores stay close enough for the vectorizer.
    # cos and sin of every lane's ωt in one loop without branches (LLVM fuses each pair into
    # one sincos call, the same values); lanes with nothing to add compute them unused.
    lines += [deco,
              f"def _lane_quad_{m}(G, S, omega, ACC, mask, ct, st, W):",
              "    for l in range(LANES):",
              "        W[0, l] = omega * S[T, l]",
              "        W[2, l] = omega * S[HH, l]",
              "    for l in range(LANES):",
              "        a = W[0, l]",
              "        ct[l] = math.cos(a)",
              "        st[l] = math.sin(a)",
              "    for l in range(LANES):",
              "        W[0, l] = 0.0",
              "        W[1, l] = 0.0",
              "    for l in range(LANES):",
              "        if mask[l] != 0.0 and abs(W[2, l]) > SMALL_ANGLE:",
              f"            _quad_direct_{m}(G[:, l], S[T, l], S[HH, l], omega, ACC[:, l])",
              "            mask[l] = 0.0"]
    groups = [range(g, min(g + SLP_GROUP, lanes)) for g in range(0, lanes, SLP_GROUP)]
    for i in range(s):
        b, c = float(tab.B[i]), float(tab.C[i])
        if b == 0.0:
            continue
        for grp in groups:
            lines += [f"    cs{l}, sn{l} = _cis_small({c!r} * W[2, {l}])" for l in grp]
            if complex_observable:  # tableaus._term: b(u cos + v sin), b(v cos - u sin)
                lines += [f"    c{l} = ct[{l}] * cs{l} - st[{l}] * sn{l}" for l in grp]
                lines += [f"    s{l} = st[{l}] * cs{l} + ct[{l}] * sn{l}" for l in grp]
                lines += [f"    re{l} = W[0, {l}] + {b!r} * (G[{i}, {l}] * c{l} + "
                          f"G[STRIDE + {i}, {l}] * s{l})" for l in grp]
                lines += [f"    im{l} = W[1, {l}] + {b!r} * (G[STRIDE + {i}, {l}] * c{l} - "
                          f"G[{i}, {l}] * s{l})" for l in grp]
            else:
                lines += [f"    re{l} = W[0, {l}] + {b!r} * G[{i}, {l}] * "
                          f"(ct[{l}] * cs{l} - st[{l}] * sn{l})" for l in grp]
                lines += [f"    im{l} = W[1, {l}] - {b!r} * G[{i}, {l}] * "
                          f"(st[{l}] * cs{l} + ct[{l}] * sn{l})" for l in grp]
            lines += [f"    W[0, {l}] = re{l}" for l in grp]
            lines += [f"    W[1, {l}] = im{l}" for l in grp]
    for grp in groups:
        lines += [f"    a0_{l} = ACC[0, {l}] + S[HH, {l}] * W[0, {l}]" for l in grp]
        lines += [f"    a1_{l} = ACC[1, {l}] + S[HH, {l}] * W[1, {l}]" for l in grp]
        lines += [f"    on{l} = mask[{l}] != 0.0" for l in grp]
        lines += [f"    ACC[0, {l}] = a0_{l} if on{l} else ACC[0, {l}]" for l in grp]
        lines += [f"    ACC[1, {l}] = a1_{l} if on{l} else ACC[1, {l}]" for l in grp]
    return "\n".join(lines) + "\n"


def lane_source(rhs_module: str, rhs_name: str, jac_name: str, lanes: int,
                observable: Observable | None = None) -> str:
    """Source text of the lane module of ``rhs_module.rhs_name`` with ``lanes`` lanes, for
    the observable (None or a state variable: g = x[obs])."""
    from .tableaus import TABLEAUS

    template = Path(lane_template.__file__).read_text()
    for line in (_BEGIN, _END, _LANES_LINE, _STAGES_LINE, _TERMS_LINE, _VAR_LINE, _QUAD_LINE,
                 _EXPRESSION_LINE):
        if line not in template:
            raise RuntimeError(f"lane template lost its CODEGEN line {line!r}")
    expression = observable is not None and not observable.is_variable
    is_complex = expression and observable.is_complex
    head, rest = template.split(_BEGIN, 1)
    _, tail = rest.split(_END, 1)
    stages = "\n\n".join(
        unrolled_lane_source(TABLEAUS[k], lanes, "expression" if expression else "variable",
                             is_complex) for k in ("RK45", "DOP853"))
    tail = tail.replace(_LANES_LINE, f"LANES = {int(lanes)}")
    tail = tail.replace(_EXPRESSION_LINE, f"EXPRESSION_OBSERVABLE = {expression}")
    tail = tail.replace(_STAGES_LINE, "\n" + stages).replace(_TERMS_LINE, "")
    tail = tail.replace(_QUAD_LINE, "").replace(_VAR_LINE, "")
    scalar = codegen.module_source(rhs_module, rhs_name, jac_name,
                                   observable if expression else None)
    return scalar + "\n\n# ---- lane kernels (lane_template.py) ----\n" + head + tail


def lane_kernels_for(rhs_module: str, rhs_name: str, jac_name: str, lanes: int,
                     extra_key: str = "", observable: Observable | None = None) -> ModuleType:
    """Import (writing it first if needed) the lane module of one model's functions, keyed
    like the scalar kernels (generators, the model's source, versions, an expression
    observable's module) plus the lane template and the lane count, and loaded by the one
    loader of generated modules."""
    expression = observable is not None and not observable.is_variable
    if expression:
        observable.load()
        extra_key = f"{extra_key}+{observable.module}"
    here = Path(__file__)
    own = "\n".join(Path(f).read_text() for f in (lane_template.__file__, here))
    key = hashlib.sha256("\n".join(
        [codegen.kernel_key(rhs_module, rhs_name, jac_name, extra_key), own,
         str(int(lanes))]).encode()).hexdigest()[:16]
    label = f"{rhs_module.rsplit('.', 1)[-1]}.{rhs_name} ({int(lanes)} lanes)"
    return load_generated(f"_fractaliso_lanes{int(lanes)}_{rhs_name}_{key}",
                          lambda: lane_source(rhs_module, rhs_name, jac_name, lanes,
                                              observable if expression else None),
                          label=label + (f" with g = {observable.text}" if expression else ""))
