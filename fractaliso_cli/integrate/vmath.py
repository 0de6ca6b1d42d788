"""Vectorizable transcendental functions: exp, expm1, log, sin, cos, sincos, tanh, cosh, sinh, pow.

numba lowers ``math.exp`` and friends to scalar libm calls, which keep LLVM from vectorizing a
loop over lanes (``for l in range(8): out[l] = exp(x[l])``), and numba's SVML is not available
in this llvmlite.  These are ``@njit`` functions (float64 in, float64 out) made only of
arithmetic, comparisons, selects, integer bit operations and, in sin/cos, table loads; numba
inlines them (``inline="always"``) so that LLVM packs the lanes of such a loop into vector
registers (the SLP vectorizer of ``lanes.slp_vectorized`` for a loop over 8 lanes, the loop
vectorizer for a long loop).  Inlined code is compiled with the caller's flags: a fastmath
caller would break the double-double arithmetic, and a caller cached with ``cache=True`` keeps
its inlined copy when this file changes (numba keys a cache on the caller's file only).

Method, in the style of SLEEF and CERN's VDT: range reduction, then a polynomial, and
double-double arithmetic (Knuth's two-sum, Dekker's two-product with the operands split by
masking bits, no FMA) wherever a rounding would cost more than a few hundredths of an ulp.
exp, expm1, cosh, sinh, tanh and pow share one kernel: x = k ln2 + r (ln2 in two parts, 42 + 53
bits), e^r = 1 + r + r^2/2 + r^3 Q(r) with r^2 exact, times 2^k built from k by an int64 ->
float64 bitcast.  log: x = 2^k m, m in [sqrt(1/2), sqrt(2)), log m = 2 atanh(s) with
s = (m - 1)/(m + 1) in double-double; pow = exp(y log x) with log x to ~2^-67.  sin/cos:
Payne-Hanek reduction of every finite |x| > pi/4 (x 2/pi mod 4 from 2/pi's bits at the exponent
of x, a table of 52-bit chunks, exact products), or the cheaper Cody-Waite one in sincos_cw,
then polynomials on [-pi/4, pi/4].  The polynomial coefficients are minimax (Remez exchange,
each error weighted by its term's share of the result) fitted by the author with mpmath at 256
bits and rounded to double; 2/pi is computed at import from Machin's formula in integers.

Errors, measured against mpmath at 120 bits (tests/test_vmath.py; each function's docstring
gives its maximum and the domain): 0.51 to 0.62 ulp, within SLEEF's u10 bound of 1 ulp.
Special values follow libm (C99 Annex F): signed zeros, infinities, nan, overflow to inf,
gradual underflow (a subnormal result of exp or pow is rounded twice: < 0.75 ulp of the
subnormal spacing), log of 0, negative and subnormal inputs.

No fastmath and no FMA (LLVM does not contract a*b + c without fast-math flags), so a call
gives the same bits compiled scalar or vectorized, on AVX2 or AVX-512.  The results are not
libm's bit for bit (libm is not correctly rounded either).

Used by the neuron models (models/neurons.py: tanh, cosh, sinh, exp, expm1) and by the
lowering of a user-defined model's exp, expm1, log, tanh, cosh, sinh.  sin and cos stay
libm's there (the Payne-Hanek reduction costs about what libm does), and so does ``**``.
numba keys a cached function on its own file only, so a file whose functions inline these
carries ``SOURCE_DIGEST`` (neurons.py checks it in a test; a user model's generated text
names it, which renames the file).
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np
from numba import njit, types
from numba.extending import intrinsic

SOURCE_DIGEST = hashlib.sha256(Path(__file__).read_bytes()).hexdigest()[:16]
"""The first 16 hex digits of this file's sha256: what callers' numba caches must follow."""

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}
# The public functions and the larger helpers are inlined by numba into the caller: LLVM's
# inliner leaves a call to a function this size, and a call in a lane loop keeps it scalar.
_JIT_INLINE = {**_JIT, "inline": "always"}

_INF = math.inf
_MAGIC = 6755399441055744.0  # 1.5 * 2^52: (v + _MAGIC) - _MAGIC rounds |v| < 2^51 to an integer
_TWO52 = 4503599627370496.0
_SPLIT_MASK = -134217728  # clears the low 27 of the 52 fraction bits
_LOG2E = 1.4426950408889634
_LN2_HI = 0.6931471805598903  # ln 2 to 42 bits: k * _LN2_HI is exact for |k| < 2^11
_LN2_LO = 5.497923018708371e-14  # ln 2 - _LN2_HI
_TINY_DOUBLE = 2.2250738585072014e-308  # smallest normal
_SQRT_HALF_BITS = 0x3FE6A09E667F3BCD
_PIO2_HI = 1.5707963267948966
_PIO2_LO = 6.123233995736766e-17
CW_RANGE = 210828714.0  # ~2^27 pi/2: the range of sincos_cw
_CW = (1.5707963109016418, 1.5893254712295857e-08, 6.123233932053594e-17,
       6.368317055225283e-25, 1.082856673921914e-32)  # pi/2: four 26-bit parts and the rest
_C23_HI = 0.6666666666666666  # 2/3 as a double-double
_C23_LO = 3.700743415417188e-17

# exp: e^r = 1 + r + r^2/2 + r^3 Q(r), |r| <= ln2/2; weighted error 2^-63.9
_Q = (0.1666666666666668, 0.04166666666666641, 0.008333333333318484, 0.0013888888889033693,
      0.00019841269893460434, 2.480158702500854e-05, 2.7557237327753268e-06,
      2.755752637436318e-07, 2.5111292797775595e-08, 2.0838495415926995e-09)
# sin r = r - r^3/6 + r^5 S(z), cos r = 1 - z/2 + z^2 C(z), z = r^2 <= (pi/4)^2; 2^-68.2, 2^-63.9
_S = (0.00833333333333333, -0.00019841269841260878, 2.75573192166941e-06,
      -2.5052105470752492e-08, 1.605842910417546e-10, -7.58146041236519e-13)
_SIXTH_HI = -0.16666666666666666  # -1/6 as a double-double
_SIXTH_LO = -9.25185853854297e-18
_C = (0.041666666666666595, -0.0013888888888872895, 2.4801587288748227e-05,
      -2.7557314148635487e-07, 2.0875696574278267e-09, -1.1358310580979204e-11)
# 2 atanh(s) = 2s + s^3 T3(z) = 2s + 2/3 s^3 + 2/5 s^5 + s^7 T7(z), z = s^2 <= 0.0295;
# 2^-59.5 and 2^-72.8
_T3 = (0.6666666666666735, 0.3999999999940748, 0.2857142874414269, 0.22222198378347444,
       0.1818357517212167, 0.1531375559135889, 0.14799067784337494)
_T7 = (0.2857142857143322, 0.2222222221998748, 0.18181818609432507, 0.15384572577617156,
       0.1333577698466959, 0.11684735313728341, 0.11913699956886453)
_C25_LO = -2.2204460492503132e-17  # 2/5 - 0.4


# ---- the table of 2/pi for the Payne-Hanek reduction ------------------------------------------

_PH_STEP = 8  # table entry i serves the exponents E (x = M 2^E, M < 2^53) with 8i <= E - 2
_PH_ENTRIES = 122  # up to the largest finite exponent (and inf/nan, whose result is NaN)
_PH_BITS = _PH_STEP * _PH_ENTRIES + 4 * 52 + 64


def _two_over_pi_bits(bits: int) -> int:
    """floor(2^bits 2/pi) (up to the last few bits), Machin: pi = 16 atan(1/5) - 4 atan(1/239)."""
    guard = bits + 64

    def atan_inv(n: int) -> int:  # atan(1/n) 2^guard
        x = (1 << guard) // n
        total, k, sign = 0, 1, 1
        while x:
            total += sign * (x // k)
            x //= n * n
            k += 2
            sign = -sign
        return total

    return (1 << (guard + bits + 1)) // (16 * atan_inv(5) - 4 * atan_inv(239))


def _ph_table() -> np.ndarray:
    """Entry i: W = frac(2^(8i) 2/pi) as w0 + w1 + w2 + w3, the first three its next 52-bit
    chunks (52 bits keep ``_two_prod`` exact), w3 the rest rounded; 4 floats per entry."""
    bits = _PH_BITS
    tpi = _two_over_pi_bits(bits)
    out = np.zeros((_PH_ENTRIES, 4))
    for i in range(_PH_ENTRIES):
        scale = bits - _PH_STEP * i  # W = frac 2^-scale
        frac = tpi & ((1 << scale) - 1)
        for j in range(3):
            chunk = (frac >> (scale - 52 * (j + 1))) & ((1 << 52) - 1)
            out[i, j] = math.ldexp(float(chunk), -52 * (j + 1))
        rest = frac & ((1 << (scale - 156)) - 1)
        drop = max(rest.bit_length() - 64, 0)
        out[i, 3] = math.ldexp(float(rest >> drop), drop - scale)
    return out.ravel()


_PH = _ph_table()


# ---- bit casts and double-double helpers ------------------------------------------------------

@intrinsic
def _i2d(typingctx, i):
    """The float64 whose bits are the int64 ``i``."""
    if i != types.int64:
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.float64))

    return types.float64(types.int64), codegen


@intrinsic
def _d2i(typingctx, d):
    """The bits of the float64 ``d`` as an int64."""
    if d != types.float64:
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.int64))

    return types.int64(types.float64), codegen


@intrinsic
def _sel(typingctx, c, a, b):
    """``a if c else b`` as one LLVM select (numba's conditional expression is a branch,
    which LLVM may thread instead of folding when a constant flows through it)."""
    if not isinstance(c, types.Boolean):
        return None
    if isinstance(a, types.Float) or isinstance(b, types.Float):
        ty = types.float64
    elif isinstance(a, types.Integer) and isinstance(b, types.Integer):
        ty = types.int64
    else:
        return None

    def codegen(context, builder, signature, args):
        sa, sb = signature.args[1:]
        va = context.cast(builder, args[1], sa, ty)
        vb = context.cast(builder, args[2], sb, ty)
        return builder.select(args[0], va, vb)

    return ty(c, a, b), codegen


@intrinsic
def _div(typingctx, a, b):
    """a / b as a plain IEEE division: no zero check whatever the caller's error model (the
    inlined code is compiled with the caller's)."""
    if not (isinstance(a, types.Float) and isinstance(b, types.Float)):
        return None

    def codegen(context, builder, signature, args):
        return builder.fdiv(args[0], args[1])

    return types.float64(types.float64, types.float64), codegen


@njit(**_JIT)
def _pow2(k):
    """2^k for an int64 -1022 <= k <= 1023."""
    return _i2d((k + 1023) << 52)


@njit(**_JIT)
def _scale(y, k):
    """y 2^k for -2044 <= k <= 2046, rounded once (overflow to inf, gradual underflow)."""
    k1 = k >> 1
    return (y * _pow2(k1)) * _pow2(k - k1)


@njit(**_JIT)
def _round_k(v):
    """(round(v) as float64, as int64) for |v| < 2^51, ties to even."""
    t = v + _MAGIC
    return t - _MAGIC, _d2i(t) - _d2i(_MAGIC)


@njit(**_JIT)
def _int_to_double(k):
    """float(k) for |k| < 2^51 (int64 -> float64 conversion has no AVX2 instruction)."""
    return _i2d(k + _d2i(_MAGIC)) - _MAGIC


@njit(**_JIT)
def _two_sum(a, b):
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


@njit(**_JIT)
def _fast_two_sum(a, b):
    """Exact when |a| >= |b| (or a's exponent is at least b's)."""
    s = a + b
    return s, b - (s - a)


@njit(**_JIT)
def _split(a):
    """a = hi + lo, hi with 26 significant bits, lo (of a's sign) with at most 27, by masking
    bits: one integer and, and no overflow for large |a| (unlike Dekker's splitter)."""
    hi = _i2d(_d2i(a) & _SPLIT_MASK)
    return hi, a - hi


@njit(**_JIT)
def _two_prod(a, b):
    """a b = p + e, exactly when a or b has at most 52 significant bits, else
    |error| < 2^-100 |p|."""
    p = a * b
    ah, al = _split(a)
    bh, bl = _split(b)
    return p, ((ah * bh - p) + ah * bl + al * bh) + al * bl


@njit(**_JIT)
def _two_sqr(a):
    """a^2 = p + e, |error| < 2^-100 p."""
    p = a * a
    ah, al = _split(a)
    return p, ((ah * ah - p) + 2.0 * (ah * al)) + al * al


# ---- exp kernel -------------------------------------------------------------------------------

@njit(**_JIT_INLINE)
def _exp_dd(x, xl):
    """e^(x + xl) = 2^k (yh + yl) to ~2^-62 relative, for -1100 < x < 1100, |xl| <= 2^-40;
    returns (k, yh, yl), |yl| < 0.01 (not normalized)."""
    kd, k = _round_k(x * _LOG2E)
    hi = x - kd * _LN2_HI  # exact
    lo = kd * _LN2_LO - xl  # r = hi - lo, |lo| < 2^-32
    z = hi * hi
    z2 = z * z
    q = ((_Q[0] + hi * _Q[1]) + z * (_Q[2] + hi * _Q[3])) \
        + z2 * ((_Q[4] + hi * _Q[5]) + z * (_Q[6] + hi * _Q[7]) + z2 * (_Q[8] + hi * _Q[9]))
    sq, sqe = _two_sqr(hi)
    h2 = 0.5 * sq
    q3 = (hi * sq) * q
    s1, e1 = _fast_two_sum(1.0, hi)
    s2, e2 = _fast_two_sum(s1, h2)
    # e^(hi - lo) = e^hi (1 - lo) + O(lo^2), e^hi - 1 ~ hi + h2 + q3
    corr = lo + lo * (hi + (h2 + q3))
    yl = (e1 + e2) + ((0.5 * sqe + q3) - corr)
    return k, s2, yl


@njit(**_JIT_INLINE)
def exp(x):
    """e^x.  Max error 0.53 ulp measured on [-708, 709.78], tiny |x| and next to the
    reduction's boundaries (k + 1/2) ln2; subnormal results (x < -708.39) < 0.75 ulp of the
    subnormal spacing (0.74 measured); exp(±0) = 1, exp(-inf) = 0, exp(inf) = inf, nan
    propagates; inf above 709.782712893384, 0 below -745.1332191019411."""
    xc = max(min(x, 710.0), -746.0)  # nan stays nan
    k, yh, yl = _exp_dd(xc, 0.0)
    return _scale(yh + yl, k)


@njit(**_JIT_INLINE)
def expm1(x):
    """e^x - 1, accurate near 0.  Max error 0.56 ulp measured on [-40, 709.78], [-1, 1] and
    tiny |x| (log-uniform down to 1e-300); x itself for |x| < 2^-54 (signed zeros and
    subnormals kept), -1 below -37.43, expm1(-inf) = -1, expm1(inf) = inf, nan propagates,
    inf above 709.782712893384."""
    xc = max(min(x, 710.0), -40.0)
    k, yh, yl = _exp_dd(xc, 0.0)
    u, eu = _two_sum(yh, -_pow2(-min(k, 60)))  # e^x - 1 = 2^k (y - 2^-k)
    r = _scale(u + (eu + yl), k)
    return _sel(abs(x) < 5.551115123125783e-17, x, r)


@njit(**_JIT_INLINE)
def _exp_pair(a):
    """e^a = 2^k (yh + yl) and e^-a = 2^-k (ih + il), both normalized, 0 <= a < 1100."""
    k, yh, yl = _exp_dd(a, 0.0)
    yh, yl = _fast_two_sum(yh, yl)
    ih = _div(1.0, yh)
    p, pe = _two_prod(yh, ih)
    il = ih * (((1.0 - p) - pe) - yl * ih)
    return k, yh, yl, ih, il


@njit(**_JIT_INLINE)
def cosh(x):
    """cosh x = (e^|x| + e^-|x|)/2, both in double-double.  Max error 0.51 ulp measured on
    [-710.47, 710.47], [-3, 3] and log-uniform |x| from 1e-300; cosh(±0) = 1,
    cosh(±inf) = inf, nan propagates, inf for |x| > 710.4758600739439."""
    a = min(abs(x), 711.5)
    k, yh, yl, ih, il = _exp_pair(a)
    sc = _pow2(-2 * min(k, 60))  # e^-a / 2^k = 2^-2k (ih + il)
    u, eu = _two_sum(yh, sc * ih)
    return _scale(u + (eu + (yl + sc * il)), k - 1)


@njit(**_JIT_INLINE)
def sinh(x):
    """sinh x = (e^|x| - e^-|x|)/2, both in double-double, with the sign of x.  Max error
    0.53 ulp measured on [-710.47, 710.47], [-3, 3] and log-uniform |x| from 1e-300; x itself
    for |x| < 2^-26 (signed zeros and subnormals kept), sinh(±inf) = ±inf, nan propagates,
    ±inf for |x| > 710.4758600739439."""
    a = min(abs(x), 711.5)
    k, yh, yl, ih, il = _exp_pair(a)
    sc = _pow2(-2 * min(k, 60))
    u, eu = _two_sum(yh, -(sc * ih))
    r = _scale(u + (eu + (yl - sc * il)), k - 1)
    r = _sel(x < 0.0, -r, r)
    return _sel(abs(x) < 1.4901161193847656e-08, x, r)


@njit(**_JIT_INLINE)
def tanh(x):
    """tanh x = e/(e + 2), e = expm1(2|x|) in double-double, with the sign of x.  Max error
    0.55 ulp measured on [-20, 20], [-1, 1] and log-uniform |x| from 1e-300; x itself for
    |x| < 2^-27 (signed zeros and subnormals kept), ±1 from |x| = 19.06 on and for ±inf, nan
    propagates."""
    a = min(abs(x), 22.0)
    k, yh, yl = _exp_dd(2.0 * a, 0.0)
    sc = _pow2(k)
    u, eu = _two_sum(yh, -_pow2(-k))  # e = 2^k (u + eu + yl)
    nh, nl = _fast_two_sum(u * sc, (eu + yl) * sc)
    dh, dl = _two_sum(nh, 2.0)
    dl = dl + nl
    th = _div(nh, dh)
    p, pe = _two_prod(th, dh)
    r = th + _div(((nh - p) - pe) + (nl - th * dl), dh)
    r = _sel(x < 0.0, -r, r)
    return _sel(abs(x) < 7.450580596923828e-09, x, r)


# ---- log ---------------------------------------------------------------------------------------

@njit(**_JIT_INLINE)
def _log_parts(x):
    """x = 2^k m, m in [sqrt(1/2), sqrt(2)); returns (k as float64, s = (m - 1)/(m + 1) as
    (sh, sl)) for x > 0 finite (subnormals included)."""
    sub = x < _TINY_DOUBLE
    xs = _sel(sub, x * 18014398509481984.0, x)  # 2^54
    ix = _d2i(xs)
    tmp = ix - _SQRT_HALF_BITS
    k = (tmp >> 52) - _sel(sub, 54, 0)
    m = _i2d(ix - (tmp & (-1 << 52)))
    f = m - 1.0  # exact
    dh, dl = _fast_two_sum(1.0, m)
    sh = _div(f, dh)
    p, pe = _two_prod(sh, dh)
    sl = _div(((f - p) - pe) - sh * dl, dh)
    return _int_to_double(k), sh, sl


@njit(**_JIT_INLINE)
def log(x):
    """Natural logarithm.  Max error 0.52 ulp measured over all positive doubles
    (log-uniform, subnormals included), [0.5, 2], 1 +- 1e-3 and next to sqrt(2) 2^k (where m
    changes binade); log(±0) = -inf, log(x < 0) = nan, log(inf) = inf, nan propagates."""
    kd, sh, sl = _log_parts(x)
    z = sh * sh
    z2 = z * z
    t = ((_T3[0] + z * _T3[1]) + z2 * (_T3[2] + z * _T3[3])) \
        + (z2 * z2) * ((_T3[4] + z * _T3[5]) + z2 * _T3[6])
    a, ea = _two_sum(kd * _LN2_HI, 2.0 * sh)
    r = a + (ea + ((2.0 * sl + kd * _LN2_LO) + (sh * z) * t))
    r = _sel(x == 0.0, -_INF, r)
    r = _sel(x < 0.0, math.nan, r)
    return _sel((x != x) | (x == _INF), x, r)


@njit(**_JIT_INLINE)
def _log_dd(x):
    """log x as (lh, ll) to ~2^-68 relative, x > 0 finite: 2s, 2/3 s^3 and 2/5 s^5 in
    double-double, s^7 T7(s^2) in double."""
    kd, sh, sl = _log_parts(x)
    zh, zl = _two_sqr(sh)
    zl = zl + 2.0 * (sh * sl)  # s^2
    ch, cl = _two_prod(sh, zh)
    cl = cl + (sh * zl + sl * zh)  # s^3
    fh, fl = _two_prod(ch, zh)
    fl = fl + (ch * zl + cl * zh)  # s^5
    mh, ml = _two_prod(ch, _C23_HI)
    ml = ml + (ch * _C23_LO + cl * _C23_HI)  # 2/3 s^3
    gh, gl = _two_prod(fh, 0.4)
    gl = gl + (fh * _C25_LO + fl * 0.4)  # 2/5 s^5
    z = zh
    z2 = z * z
    t = ((_T7[0] + z * _T7[1]) + z2 * (_T7[2] + z * _T7[3])) \
        + (z2 * z2) * ((_T7[4] + z * _T7[5]) + z2 * _T7[6])
    s1, e1 = _two_sum(kd * _LN2_HI, 2.0 * sh)
    s2, e2 = _two_sum(s1, mh)
    s3, e3 = _two_sum(s2, gh)
    low = ((e1 + e2) + e3) + ((2.0 * sl + kd * _LN2_LO) + ((ml + gl) + (fh * zh) * t))
    return _fast_two_sum(s3, low)


# ---- pow ---------------------------------------------------------------------------------------

@njit(**_JIT)
def _rint(v):
    """round(v) to an integer, ties to even, any finite v (v itself when |v| >= 2^52)."""
    a = abs(v)
    r = _sel(a >= _TWO52, a, (a + _TWO52) - _TWO52)
    return _sel(v < 0.0, -r, r)


@njit(**_JIT_INLINE)
def pow(x, y):
    """x**y with C99's special cases (those of math.pow in numba, i.e. libm's pow): for x > 0
    exp(y log x), log x in double-double; x < 0 with an integer y gives the sign (-1)^y, with
    a finite non-integer y nan; pow(x, ±0) = 1 and pow(1, y) = 1 even for nan; zeros and
    infinities of x or y as C99 (pow(-0, -3) = -inf, pow(-1, ±inf) = 1, pow(0.5, -inf) = inf,
    pow(-inf, 0.5) = inf, ...); exact results (2^10, (-2)^3, 9^0.5) are exact.  Max error
    0.52 ulp measured for x log-uniform over [1e-300, 1e300] with |y log x| < 709, x within
    1e-6 of 1 with |y| up to 1e9, x < 0 with integer y, and x in [0, 10], y in [-10, 10];
    overflow to inf, subnormal results as exp (< 0.75 ulp of their spacing)."""
    ax = abs(x)
    lh, ll = _log_dd(ax)
    zh = y * lh
    e = _two_prod(y, lh)[1] + y * ll
    zl = _sel(abs(zh) < 1000.0, e, 0.0)  # e is nan where y lh overflows; unused there
    zh, zl = _fast_two_sum(zh, zl)
    zc = max(min(zh, 710.0), -746.0)
    k, yh, yl = _exp_dd(zc, _sel(zc == zh, zl, 0.0))
    m = _scale(yh + yl, k)
    # zeros, infinities and y = ±inf: 0 or inf by the sign of y log|x|
    special = (ax == 0.0) | (ax == _INF) | (abs(y) == _INF)
    m = _sel(special, _sel((ax > 1.0) == (y > 0.0), _INF, 0.0), m)
    m = _sel(ax == 1.0, 1.0, m)
    y_int = _rint(y) == y  # true for ±inf
    hy = 0.5 * y
    y_odd = y_int & (abs(y) < 9007199254740992.0) & (_rint(hy) != hy)
    m = _sel((_d2i(x) < 0) & y_odd, -m, m)
    m = _sel((x < 0.0) & (x > -_INF) & (not y_int), math.nan, m)
    m = _sel((x != x) | (y != y), math.nan, m)
    return _sel((y == 0.0) | (x == 1.0), 1.0, m)


# ---- sin, cos ----------------------------------------------------------------------------------

@njit(**_JIT)
def _rint_pos(v):
    """round(v) to an integer for v >= 0 (v itself when v >= 2^52)."""
    return _sel(v >= _TWO52, v, (v + _TWO52) - _TWO52)


@njit(**_JIT_INLINE)
def _reduce_ph(x):
    """x = q pi/2 + (rh + rl), |rh + rl| <= pi/4 (1 + 2^-40), q mod 4 as an int64, for every
    finite x (Payne-Hanek: (x 2/pi) mod 4 exact to ~2^-140, from 2/pi's bits at the exponent
    of x); x itself and q = 0 for |x| <= pi/4."""
    ax = abs(x)
    i = max((_d2i(ax) >> 52) - 1077, 0) >> 3  # by the biased exponent; 2047 for inf and nan
    xs = ax * _pow2(-_PH_STEP * i)  # exact; xs < 2^62, and a multiple of 4 when i > 0
    b = 4 * i
    h0, l0 = _two_prod(xs, _PH[b])  # exact
    h1, l1 = _two_prod(xs, _PH[b + 1])
    h2, l2 = _two_prod(xs, _PH[b + 2])
    p3 = xs * _PH[b + 3]
    # the sum mod 4: integer parts of h0 (< 2^62), l0 (< 2^9), h1 (< 2^10) taken out exactly
    n0 = _rint_pos(h0)
    q = n0 - 4.0 * _rint_pos(0.25 * n0)
    m0 = (l0 + _MAGIC) - _MAGIC
    m1 = (h1 + _MAGIC) - _MAGIC
    a, ea = _two_sum(h0 - n0, l0 - m0)
    bb, eb = _two_sum(h1 - m1, l1)
    c, ec = _two_sum(a, bb)
    n = (c + _MAGIC) - _MAGIC
    q = q + ((m0 + m1) + n)
    d, ed = _two_sum(h2, ea)
    e, ee = _two_sum(eb, ec)
    f, ef = _two_sum(d, e)
    rh, rt = _two_sum(c - n, f)
    rh, rl = _fast_two_sum(rh, rt + (((ed + ee) + ef) + (l2 + p3)))
    ph, pe = _two_prod(rh, _PIO2_HI)  # times pi/2
    ah, al = _fast_two_sum(ph, pe + (rh * _PIO2_LO + rl * _PIO2_HI))
    qi = _d2i(q + _MAGIC) - _d2i(_MAGIC)
    neg = x < 0.0
    small = ax <= 0.7853981633974483
    ah = _sel(small, x, _sel(neg, -ah, ah))
    al = _sel(small, 0.0, _sel(neg, -al, al))
    qi = _sel(small, 0, _sel(neg, -qi, qi))
    return ah, al, qi & 3


@njit(**_JIT_INLINE)
def _reduce_cw(x):
    """x = q pi/2 + (rh + rl) by Cody-Waite, pi/2 in four 26-bit parts and a tail (k times a
    part is exact for |k| <= 2^27): exact to ~2^-100 relative for |x| <= CW_RANGE."""
    kd, k = _round_k(x * 0.6366197723675814)
    r1 = x - kd * _CW[0]
    r2, e2 = _two_sum(r1, -(kd * _CW[1]))
    r3, e3 = _two_sum(r2, -(kd * _CW[2]))
    r4, e4 = _two_sum(r3, -(kd * _CW[3]))
    rh, rl = _fast_two_sum(r4, ((e2 + e3) + e4) - kd * _CW[4])
    return rh, rl, k & 3


@njit(**_JIT_INLINE)
def _sincos_poly(rh, rl):
    """(sin, cos) of rh + rl, |rh| <= pi/4 (1 + 2^-40), |rl| <= ulp(rh); r^3 and 1 - r^2/2
    in double-double."""
    zh, z0 = _two_sqr(rh)  # rh^2 = zh + z0
    zl = z0 + 2.0 * (rh * rl)  # (rh + rl)^2 ~ zh + zl
    z = zh
    z2 = z * z
    s = (_S[0] + z * _S[1]) + z2 * ((_S[2] + z * _S[3]) + z2 * (_S[4] + z * _S[5]))
    c = (_C[0] + z * _C[1]) + z2 * ((_C[2] + z * _C[3]) + z2 * (_C[4] + z * _C[5]))
    t, te = _two_prod(rh, zh)  # rh^3 = t + te + rh z0
    tail = ((te + rh * z0) * _SIXTH_HI + t * _SIXTH_LO) + (t * z) * s
    sn = rh + (t * _SIXTH_HI + (tail + (rl - 0.5 * (z * rl))))
    h = 0.5 * zh
    w = 1.0 - h
    cs = w + ((((1.0 - w) - h) - 0.5 * zl) + z2 * c)
    return sn, cs


@njit(**_JIT_INLINE)
def _quadrant(s, c, q):
    """(sin, cos) of q pi/2 + r from s = sin r, c = cos r."""
    swap = (q & 1) != 0
    sn = _sel(swap, c, s)
    cs = _sel(swap, s, c)
    return _sel((q & 2) != 0, -sn, sn), _sel(((q + 1) & 2) != 0, -cs, cs)


@njit(**_JIT_INLINE)
def sincos(x):
    """(sin x, cos x) from one range reduction: see sin and cos."""
    rh, rl, q = _reduce_ph(x)
    s, c = _sincos_poly(rh, rl)
    sn, cs = _quadrant(s, c, q)
    sn = _sel(x == 0.0, x, sn)  # -0
    fin = abs(x) < _INF
    return _sel(fin, sn, x - x), _sel(fin, cs, x - x)  # x - x: nan for ±inf and nan


@njit(**_JIT_INLINE)
def sin(x):
    """sin x.  Max error 0.60 ulp measured on [-10, 10], [-1e4, 1e4], log-uniform |x| from
    1e-30 to the largest double, next to multiples of pi/2 and at the hardest case of the
    reduction (6381956970095103 2^797): every finite x is reduced exactly (Payne-Hanek), no
    fallback to libm; sin(±0) = ±0, sin(±inf) = nan, nan propagates.  In a lane loop this
    costs about as much as libm's sin; sincos_cw is ~2.5x cheaper for |x| <= CW_RANGE."""
    return sincos(x)[0]


@njit(**_JIT_INLINE)
def cos(x):
    """cos x.  Max error 0.62 ulp measured as for sin; cos(±0) = 1, cos(±inf) = nan, nan
    propagates."""
    return sincos(x)[1]


@njit(**_JIT_INLINE)
def sincos_cw(x):
    """(sin x, cos x) with the cheaper Cody-Waite reduction, for |x| <= CW_RANGE (2^27 pi/2,
    about 2.1e8), where it is exact to ~2^-100: max error 0.60 ulp measured on [-10, 10],
    [-1e4, 1e4], log-uniform |x| from 1e-30 to CW_RANGE and next to multiples of pi/2 (the
    same polynomials as sincos, whose last bits may differ); nan beyond, and for ±inf and nan
    (not libm's values there: the caller bounds its arguments)."""
    rh, rl, q = _reduce_cw(x)
    s, c = _sincos_poly(rh, rl)
    sn, cs = _quadrant(s, c, q)
    sn = _sel(x == 0.0, x, sn)  # -0
    ok = abs(x) <= CW_RANGE
    return _sel(ok, sn, math.nan), _sel(ok, cs, math.nan)
