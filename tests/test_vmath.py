"""fractaliso_cli.integrate.vmath: ulp errors against mpmath, special values against libm
(math.* compiled by numba), and the same bits scalar and vectorized."""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest
from numba import njit

from fractaliso_cli.integrate import vmath
from fractaliso_cli.integrate.lanes import slp_vectorized

PREC = 120  # bits of the mpmath references (set per test: mp.workprec)
RNG_SEED = 20240611
CW = vmath.CW_RANGE

# the measured maxima, as documented in the docstrings (ulp)
BOUND = {"exp": 0.53, "expm1": 0.56, "log": 0.52, "sin": 0.60, "cos": 0.62, "sin_cw": 0.60,
         "cos_cw": 0.60, "tanh": 0.55, "cosh": 0.51, "sinh": 0.53, "pow": 0.52}
# results below 2^-1022, in units of 2^-1074: rounded twice, < 0.75 by construction
SUBNORMAL_BOUND = {"exp": 0.75, "pow": 0.75}


@njit(inline="always")
def _sin_cw(x):
    return vmath.sincos_cw(x)[0]


@njit(inline="always")
def _cos_cw(x):
    return vmath.sincos_cw(x)[1]


FUNCS = {"exp": vmath.exp, "expm1": vmath.expm1, "log": vmath.log, "sin": vmath.sin,
         "cos": vmath.cos, "sin_cw": _sin_cw, "cos_cw": _cos_cw, "tanh": vmath.tanh,
         "cosh": vmath.cosh, "sinh": vmath.sinh}
REFS = {"exp": mp.exp, "expm1": mp.expm1, "log": mp.log, "sin": mp.sin, "cos": mp.cos,
        "sin_cw": mp.sin, "cos_cw": mp.cos, "tanh": mp.tanh, "cosh": mp.cosh, "sinh": mp.sinh}


def _array_loop(f):
    """out[i] = f(x[i]) over an array: the loop vectorizer's form."""
    @njit(nogil=True, error_model="numpy")
    def run(x):
        out = np.empty_like(x)
        for i in range(x.size):
            out[i] = f(x[i])
        return out
    return run


def _lane_loop(f):
    """Eight lanes in place, as the lane kernels: the SLP vectorizer's form."""
    @njit(nogil=True, error_model="numpy")
    def run(x):
        out = x.copy()
        for j in range(out.size // 8):
            for l in range(8):
                k = 8 * j + l
                out[k] = f(out[k])
        return out
    return run


_LOOPS: dict = {}


def vectorized(name, x):
    if name not in _LOOPS:
        _LOOPS[name] = _array_loop(FUNCS[name])
    return _LOOPS[name](np.ascontiguousarray(x, dtype=np.float64))


def ulp_errors(y, refs):
    """|y - ref| in ulps of ref (the spacing of the doubles at ref, 2^-1074 at least), computed
    in mpmath: mpmath's own float() rounds subnormals twice."""
    out = np.empty(len(y))
    tiny = mp.mpf(2) ** -1074
    for i, (yi, r) in enumerate(zip(y, refs)):
        yi = float(yi)
        if not math.isfinite(float(r)) or r == 0 or not math.isfinite(yi):  # beyond the doubles
            out[i] = 0.0 if _same(yi, float(r)) else math.inf
            continue
        _, e = mp.frexp(r)
        u = max(mp.ldexp(mp.mpf(1), int(e) - 53), tiny)
        out[i] = float(abs(mp.mpf(yi) - r) / u)
    return out


def references(name, x):
    f = REFS[name]
    return [f(mp.mpf(float(v))) for v in x]


def _logu(rng, lo, hi, n, signed=False):
    x = np.exp(rng.uniform(math.log(lo), math.log(hi), n))
    return x * rng.choice([-1.0, 1.0], n) if signed else x


def _near_pio2_multiples(rng, kmax, n):
    """The doubles nearest to k pi/2 and a few ulps around them, for random k <= kmax, plus
    the integers closest to multiples of pi/2 (continued-fraction convergents of pi/2)."""
    k = np.unique(rng.integers(1, kmax, n))
    base = np.array([float(mp.mpf(int(j)) * mp.pi / 2) for j in k])
    steps = rng.integers(-3, 4, base.size)
    x = np.array([b + s * np.spacing(b) for b, s in zip(base, steps)])
    conv = []
    h0, h1, k0, k1 = 0, 1, 1, 0
    v = mp.pi / 2
    for _ in range(40):
        a = int(mp.floor(v))
        h0, h1 = h1, a * h1 + h0
        k0, k1 = k1, a * k1 + k0
        if h1 > min(2**53, kmax * 1.5707963267948966):
            break
        conv.append(float(h1))
        v = 1 / (v - a)
    return np.concatenate([x, np.array(conv)])


def _sets(name, rng):
    """Named argument sets of a function (about 25k points in all)."""
    u = rng.uniform
    if name == "exp":
        j = rng.integers(-1070, 1020, 3000)
        return {"uniform [-708, 709.78]": u(-708.0, 709.78, 10000),
                "uniform [-1, 1]": u(-1.0, 1.0, 5000),
                "reduction boundaries (k + 1/2) ln2": (j + 0.5) * math.log(2.0)
                + u(-1e-12, 1e-12, 3000),
                "tiny": _logu(rng, 1e-300, 1e-3, 4000, signed=True),
                "subnormal results": u(-745.13, -708.4, 3000)}
    if name == "expm1":
        return {"uniform [-40, 709.78]": u(-40.0, 709.78, 8000),
                "uniform [-1, 1]": u(-1.0, 1.0, 6000),
                "[0.3, 1.1] (k = 1)": u(0.3, 1.1, 4000),
                "tiny": _logu(rng, 1e-300, 1e-2, 5000, signed=True),
                "[-40, -0.3]": u(-40.0, -0.3, 2000)}
    if name == "log":
        e = rng.integers(-1020, 1020, 3000).astype(float)
        return {"log-uniform, all positive doubles": _logu(rng, 5e-324, 1.7e308, 10000),
                "[0.5, 2]": u(0.5, 2.0, 5000),
                "1 +- 1e-3": 1.0 + u(-1e-3, 1e-3, 4000),
                "subnormal": _logu(rng, 5e-324, 2.2e-308, 2000),
                "near sqrt(2) 2^k (m boundary)":
                    np.sqrt(2.0) * 2.0**e * (1.0 + u(-1e-15, 1e-15, 3000))}
    if name in ("sin", "cos"):
        return {"uniform [-10, 10]": u(-10.0, 10.0, 6000),
                "uniform [-1e4, 1e4]": u(-1e4, 1e4, 5000),
                "log-uniform 1e-30..1e308": _logu(rng, 1e-30, 1.7e308, 8000, signed=True),
                "near multiples of pi/2": _near_pio2_multiples(rng, 10**6, 2500),
                "worst case of the reduction and huge": np.array(
                    [6381956970095103.0 * 2.0**797, -6381956970095103.0 * 2.0**797, 1e22,
                     1.7976931348623157e308, -1.7976931348623157e308, 2.0**1023, 2.0**62,
                     2.0**62 - 2**10, 3.0 * 2.0**61])}
    if name in ("sin_cw", "cos_cw"):
        return {"uniform [-10, 10]": u(-10.0, 10.0, 6000),
                "uniform [-1e4, 1e4]": u(-1e4, 1e4, 5000),
                "log-uniform 1e-30..CW_RANGE": _logu(rng, 1e-30, CW, 8000, signed=True),
                "near multiples of pi/2": _near_pio2_multiples(rng, 2**27 - 8, 2500)}
    if name == "tanh":
        return {"uniform [-20, 20]": u(-20.0, 20.0, 8000),
                "uniform [-1, 1]": u(-1.0, 1.0, 6000),
                "[0.15, 0.2] (k = 0/1 of 2x)": u(0.15, 0.2, 3000),
                "log-uniform": _logu(rng, 1e-300, 20.0, 8000, signed=True)}
    if name in ("cosh", "sinh"):
        return {"uniform [-710.47, 710.47]": u(-710.47, 710.47, 8000),
                "uniform [-3, 3]": u(-3.0, 3.0, 6000),
                "log-uniform": _logu(rng, 1e-300, 710.47, 8000, signed=True),
                "[0.2, 1.2]": u(0.2, 1.2, 3000)}
    raise KeyError(name)


@pytest.mark.parametrize("name", list(FUNCS))
@mp.workprec(PREC)
def test_ulp_error(name):
    rng = np.random.default_rng(RNG_SEED + len(name))
    report = []
    for label, x in _sets(name, rng).items():
        y = vectorized(name, x)
        refs = references(name, x)
        err = ulp_errors(y, refs)
        sub = np.array([abs(r) < mp.mpf(2) ** -1022 and r != 0 for r in refs])
        if sub.any():
            report.append(f"{label} (subnormal results): {err[sub].max():.3f}")
            assert err[sub].max() <= SUBNORMAL_BOUND[name], (label, x[sub][np.argmax(err[sub])])
        i = int(np.argmax(np.where(sub, 0.0, err)))
        report.append(f"{label}: {err[i]:.3f} at {x[i]!r}")
        assert err[i] <= BOUND[name], (name, label, x[i], y[i], float(refs[i]), err[i])
    print("\nulp", name, "; ".join(report))


def _pow_sets(rng):
    u = rng.uniform
    n = 5000
    x = _logu(rng, 1e-300, 1e300, n)
    x1 = 1.0 + u(-1e-6, 1e-6, n)
    xn = -np.exp(u(-5.0, 5.0, n))
    xs = _logu(rng, 1e-300, 1e300, n)
    return {
        "x log-uniform, |y log x| < 709": (x, u(-1, 1, n) * 709.0 / np.abs(np.log(x))),
        "x near 1, large y": (x1, u(-1, 1, n) * 709.0 / np.abs(np.log(x1))),
        "x < 0, integer y": (xn, np.round(u(-1, 1, n) * 700.0 / np.maximum(np.abs(np.log(-xn)),
                                                                            1e-3))),
        "x in [0, 10], y in [-10, 10]": (u(0.0, 10.0, n), u(-10.0, 10.0, n)),
        "subnormal and overflow edges": (xs, u(-1, 1, n) * 745.0 / np.abs(np.log(xs))),
    }


@njit(nogil=True, error_model="numpy")
def _pow_loop(x, y):
    out = np.empty_like(x)
    for i in range(x.size):
        out[i] = vmath.pow(x[i], y[i])
    return out


@mp.workprec(PREC)
def test_ulp_error_pow():
    rng = np.random.default_rng(RNG_SEED)
    report = []
    for label, (x, y) in _pow_sets(rng).items():
        out = _pow_loop(x, y)
        refs = [mp.power(mp.mpf(float(a)), mp.mpf(float(b))) for a, b in zip(x, y)]
        err = ulp_errors(out, refs)
        sub = np.array([abs(r) < mp.mpf(2) ** -1022 and r != 0 for r in refs])
        if sub.any():
            report.append(f"{label} (subnormal results): {err[sub].max():.3f}")
            assert err[sub].max() <= SUBNORMAL_BOUND["pow"], label
        i = int(np.argmax(np.where(sub, 0.0, err)))
        report.append(f"{label}: {err[i]:.3f} at ({x[i]!r}, {y[i]!r})")
        assert err[i] <= BOUND["pow"], (label, x[i], y[i], out[i], float(refs[i]), err[i])
    print("\nulp pow", "; ".join(report))


def test_reduction_table_is_2_over_pi():
    """Every Payne-Hanek table entry sums to frac(2^(8i) 2/pi) to 2^-200."""
    with mp.workprec(1400):
        for i, row in enumerate(vmath._PH.reshape(-1, 4)):
            want = mp.frac(mp.mpf(2) ** (vmath._PH_STEP * i) * 2 / mp.pi)
            got = sum(mp.mpf(float(v)) for v in row)
            assert abs(got - want) < mp.mpf(2) ** -200, i
            for j, v in enumerate(row[:3]):  # 52-bit chunks: integers < 2^52 times 2^-52(j+1)
                c = math.ldexp(float(v), 52 * (j + 1))
                assert c == int(c) and c < 2.0**52, (i, j)


# ---- special values against libm -----------------------------------------------------------

_MATH = {"exp": njit(lambda x: math.exp(x)), "expm1": njit(lambda x: math.expm1(x)),
         "log": njit(lambda x: math.log(x)), "sin": njit(lambda x: math.sin(x)),
         "cos": njit(lambda x: math.cos(x)), "tanh": njit(lambda x: math.tanh(x)),
         "cosh": njit(lambda x: math.cosh(x)), "sinh": njit(lambda x: math.sinh(x))}
_MATH_POW = njit(lambda x, y: math.pow(x, y))

_COMMON = [0.0, -0.0, math.inf, -math.inf, math.nan, -math.nan, 1.0, -1.0, 5e-324, -5e-324,
           1e-310, -1e-310, 2.2250738585072014e-308, 1.7976931348623157e308,
           -1.7976931348623157e308, 1e-300, -1e-300, 1e300, -1e300]
_EDGES = {
    "exp": [709.782712893384, 709.7827128933841, 710.0, -745.1332191019411,
            -745.1332191019412, -740.0, -708.3964185322641, -708.4, -1e-17, 1e-17],
    "expm1": [709.782712893384, 709.7827128933841, -40.0, -37.0, -1e-17, 5.551115123125783e-17,
              1e-320],
    "log": [4.9e-324, 1e-320, 2.225073858507201e-308, 0.9999999999999999, 1.0000000000000002],
    "sin": [math.pi, -math.pi, math.pi / 2, 1e-8, 1.4901161193847656e-08, 0.7853981633974483,
            0.7853981633974484, 1e15, 2.0**60],
    "cos": [math.pi, math.pi / 2, -math.pi / 2, 1e-8, 0.7853981633974483, 1e15, 2.0**60],
    "tanh": [19.0615, 19.07, 22.0, -22.0, 7.450580596923828e-09, 1e-8, 0.5],
    "cosh": [710.4758600739439, 710.475860073944, -710.4758600739439, -710.475860073944, 711.0,
             1e-8],
    "sinh": [710.4758600739439, 710.475860073944, -710.4758600739439, -710.475860073944,
             1.4901161193847656e-08, 1.5e-8, -1e-8],
}


def _same(a, b):
    """Equal including the sign of zeros and infinities, nan == nan."""
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)


def _close(a, b):
    """Equal as _same, or finite, nonzero and within 1 ulp of each other."""
    if _same(a, b):
        return True
    if not (math.isfinite(a) and math.isfinite(b)) or a == 0.0 or b == 0.0:
        return False
    return abs(a - b) <= np.spacing(max(abs(a), abs(b)))


@pytest.mark.parametrize("name", list(_MATH))
def test_special_values(name):
    f = getattr(vmath, name)
    for x in _COMMON + _EDGES[name]:
        got, want = f(x), _MATH[name](x)
        exact = not math.isfinite(want) or want == 0.0 or not math.isfinite(x) or x == 0.0
        ok = _same(got, want) if exact else _close(got, want)
        assert ok, (name, x, got, want)


def test_special_values_sincos_cw():
    for x in [0.0, -0.0, 1e-310, -1e-310, 1.0, -1.0, CW, -CW]:
        s, c = vmath.sincos_cw(x)
        assert _close(s, math.sin(x)) and _close(c, math.cos(x)), x
        assert math.copysign(1.0, s) == math.copysign(1.0, x) or s != 0.0
    for x in [math.inf, -math.inf, math.nan, CW * (1 + 1e-15), -np.nextafter(CW, np.inf), 1e300]:
        s, c = vmath.sincos_cw(x)
        assert math.isnan(s) and math.isnan(c), x


def test_special_values_pow():
    xs = [0.0, -0.0, 1.0, -1.0, 0.5, -0.5, 2.0, -2.0, 3.0, -3.0, math.inf, -math.inf, math.nan,
          5e-324, -5e-324, 1.7976931348623157e308, 10.0, 0.9999999999999999]
    ys = [0.0, -0.0, 1.0, -1.0, 0.5, -0.5, 2.0, 3.0, -3.0, 7.0, -7.0, 1.5, math.inf, -math.inf,
          math.nan, 1e300, -1e300, 2.0**53, 2.0**53 + 2.0, 2.0**52 + 1.0, -(2.0**52 + 1.0),
          1024.0, -1074.0, -1075.0, 308.25, -323.3, 0.1]
    for x in xs:
        for y in ys:
            got, want = vmath.pow(x, y), _MATH_POW(x, y)
            exact = not math.isfinite(want) or want == 0.0 or x in (0.0, 1.0, -1.0) \
                or not math.isfinite(x) or not math.isfinite(y) or y == 0.0
            ok = _same(got, want) if exact else _close(got, want)
            assert ok, (x, y, got, want)
    assert vmath.pow(2.0, 10.0) == 1024.0 and vmath.pow(-2.0, 3.0) == -8.0
    assert vmath.pow(10.0, -2.0) == 0.01 and vmath.pow(9.0, 0.5) == 3.0


# ---- the same bits scalar and vectorized ---------------------------------------------------

def _bitwise_inputs(rng):
    u = rng.uniform
    return np.concatenate([u(-750.0, 750.0, 2000), u(-3.0, 3.0, 2000),
                           _logu(rng, 1e-320, 1e308, 2000, signed=True),
                           np.array(_COMMON), u(-CW, CW, 400)])


@pytest.mark.parametrize("name", list(FUNCS))
def test_scalar_and_vectorized_bits_agree(name):
    rng = np.random.default_rng(RNG_SEED + 7)
    x = _bitwise_inputs(rng)
    x = x[: x.size - x.size % 8]
    f = FUNCS[name]
    scalar_f = njit(nogil=True, error_model="numpy")(lambda v: f(v))
    scalar = np.array([scalar_f(v) for v in x])  # one compiled call per value
    with slp_vectorized():
        lanes = _lane_loop(f)(x)
    array = vectorized(name, x)
    assert np.array_equal(scalar.view(np.int64), array.view(np.int64)), name
    assert np.array_equal(scalar.view(np.int64), lanes.view(np.int64)), name


def test_pow_scalar_and_vectorized_bits_agree():
    rng = np.random.default_rng(RNG_SEED + 8)
    x = np.concatenate([_logu(rng, 1e-300, 1e300, 2000), -rng.uniform(0.0, 5.0, 500),
                        np.array(_COMMON)])
    y = np.concatenate([rng.uniform(-5.0, 5.0, 2000), np.round(rng.uniform(-50, 50, 500)),
                        np.array(_COMMON[::-1])])
    scalar = np.array([vmath.pow(a, b) for a, b in zip(x, y)])
    assert np.array_equal(scalar.view(np.int64), _pow_loop(x, y).view(np.int64))


_CHILD = """
import hashlib, sys
import numpy as np
from numba import njit
from fractaliso_cli.integrate import vmath
from fractaliso_cli.integrate.lanes import slp_vectorized
rng = np.random.default_rng(5)
x = np.concatenate([rng.uniform(-750, 750, 4000), rng.uniform(-3, 3, 4000),
                    np.exp(rng.uniform(-700, 700, 4000)) * rng.choice([-1, 1], 4000)])
out = []
for name in ["exp", "expm1", "log", "sin", "cos", "tanh", "cosh", "sinh"]:
    f = getattr(vmath, name)
    @njit(nogil=True, error_model="numpy")
    def run(a):
        o = a.copy()
        for j in range(o.size // 8):
            for l in range(8):
                k = 8 * j + l
                o[k] = f(o[k])
        return o
    with slp_vectorized():
        out.append(run(x))
print(hashlib.sha256(np.concatenate(out).view(np.int64).tobytes()).hexdigest())
"""

_TARGETS = {
    "avx2 (haswell)": ("haswell", "+64bit,+avx,+avx2,+bmi,+bmi2,+cmov,+cx16,+f16c,+fma,+fxsr,"
                       "+lzcnt,+mmx,+movbe,+popcnt,+sse,+sse2,+sse3,+sse4.1,+sse4.2,+ssse3,"
                       "-avx512f,-avx512dq,-avx512vl,-avx512bw,-avx512cd"),
    "sse2 (x86-64)": ("x86-64", "+64bit,+sse,+sse2,+cx8,+fxsr,+mmx,-avx,-avx2,-avx512f"),
}


@pytest.mark.slow
def test_same_bits_on_other_instruction_sets():
    """The lane loops compiled for this CPU, for AVX2 and for plain SSE2 give the same bits."""
    import os
    import subprocess
    import sys

    def digest(env_extra):
        env = {**os.environ, **env_extra}
        r = subprocess.run([sys.executable, "-c", _CHILD], env=env, check=True,
                           capture_output=True, text=True)
        return r.stdout.strip().splitlines()[-1]

    here = digest({})
    for label, (name, features) in _TARGETS.items():
        assert digest({"NUMBA_CPU_NAME": name, "NUMBA_CPU_FEATURES": features}) == here, label


def test_the_neuron_models_name_this_vmath():
    """numba keys a cached function on its own file only: the neuron models inline vmath, so
    their file names the vmath.py they were written against, and an edit of vmath.py must edit
    models/neurons.py too (which recompiles them).  A generated module (a user model, an
    observable) names it in its text, whose hash names the file."""
    from fractaliso_cli.models import neurons
    from fractaliso_cli.models.user.source import HELPERS

    assert neurons.VMATH_DIGEST == vmath.SOURCE_DIGEST, (
        f"vmath.py changed: set VMATH_DIGEST = {vmath.SOURCE_DIGEST!r} in models/neurons.py")
    assert vmath.SOURCE_DIGEST in HELPERS  # a user model's or observable's module names it
