"""Lane kernels: L trajectories of a batch advanced in lockstep, stored as structure of arrays.

This file is a template, completed by :mod:`.lanes`: the generated module is the scalar kernel
module of :mod:`.codegen` (the marked import block below is replaced by it), followed by this
text with the lane count and the unrolled lane stages filled in.  Arrays carry the lane as
their last axis (state ``Y[k, l]``, stages ``K[i, k, l]``).  The stage combinations, error
norms and quadrature polynomials are generated per lane as straight-line code that the SLP
vectorizer packs into vector registers; the model's scalar ``rhs`` is called on each lane's
column, inlined, and the L independent copies overlap in the CPU's pipelines.

Every lane has its own t, step proposal and error estimate; accept/reject is a per-lane blend.
A lane whose trajectory finishes (horizon, escape, step underflow, max steps) is refilled
with the next row of the batch, so lanes stay busy until the batch runs out; a lane with no
row left mirrors a running one (harmless arithmetic) and writes nothing.  Each lane performs
exactly the floating-point operations of the scalar kernels, in the same order, so results
are bitwise equal to them (no fastmath; libm calls are the same scalar calls).
"""

import math

import numpy as np
from numba import njit

# CODEGEN-BEGIN scalar kernels: the generated scalar kernel module replaces this block
from .kernel_template import (  # noqa: F401
    EPS,
    ESCAPED,
    MAX_FACTOR,
    MAX_STEPS,
    MIN_FACTOR,
    OK,
    SAFETY,
    SMALL_ANGLE,
    STEP_UNDERFLOW,
    _cis_small,
    _escaped,
    _initial_step,
    rhs,
)

# CODEGEN-END scalar kernels
LANES = 8  # CODEGEN: lane count
_lane_attempt_rk45 = _lane_attempt_dop853 = None  # CODEGEN: unrolled lane stages
_lane_error_rk45 = _lane_error_dop853 = None  # CODEGEN: with the stages
_lane_quad_rk45 = _lane_quad_dop853 = None  # CODEGEN: with the stages

# Per-lane solver state S[slot, l] (float64).
T, HPROP, REJ, NFEV_L, NSTEPS_L, TSTOP, QUAD, HH, CLAMPED = range(9)
N_SLOTS = 9
IDLE = -1  # row index of a lane with no trajectory


@njit(cache=True, nogil=True, error_model="numpy")
def _lane_attempt(Y, S, p, meth, K, Yt, Yn, G, obs):
    """One RK attempt of size S[HH, l] in every lane (K[0] = F(Y) on entry)."""
    if meth == 1:
        _lane_attempt_dop853(Y, S, p, K, Yt, Yn, G, obs)
    else:
        _lane_attempt_rk45(Y, S, p, K, Yt, Yn, G, obs)


@njit(cache=True, nogil=True, error_model="numpy")
def _lane_error(Y, Yn, K, S, meth, rtol, atol, err):
    """err[l]: the scalar kernels' error norm (RK45 or DOP853) of every lane."""
    if meth == 1:
        _lane_error_dop853(Y, Yn, K, S, rtol, atol, err)
    else:
        _lane_error_rk45(Y, Yn, K, S, rtol, atol, err)


@njit(cache=True, nogil=True, error_model="numpy")
def _lane_quad(G, S, meth, omega, ACC, mask, ct, st, W):
    """Adds each masked lane's step quadrature to ACC[:, l] as the scalar ``_quad`` does
    (mask is consumed)."""
    if meth == 1:
        _lane_quad_dop853(G, S, omega, ACC, mask, ct, st, W)
    else:
        _lane_quad_rk45(G, S, omega, ACC, mask, ct, st, W)


@njit(cache=True, nogil=True, error_model="numpy")
def _lane_control(S, err, meth, acc_mask):
    """Per-lane accept/reject (acc_mask[l] = 1.0 or 0.0) and the next step proposal, as the
    scalar ``_step`` computes them, by blends."""
    expo = -1.0 / 8.0 if meth == 1 else -1.0 / 5.0
    for l in range(LANES):
        e = err[l]
        h = S[HPROP, l]
        hh = S[HH, l]
        q = SAFETY * e**expo
        fa = MAX_FACTOR if e == 0.0 else min(MAX_FACTOR, q)
        fa = min(1.0, fa) if S[REJ, l] != 0.0 else fa
        ha = max(h, hh * fa) if S[CLAMPED, l] != 0.0 else hh * fa
        hr = hh * (max(MIN_FACTOR, q) if math.isfinite(e) else MIN_FACTOR)
        ok = e < 1.0
        S[HPROP, l] = ha if ok else hr
        S[REJ, l] = 0.0 if ok else 1.0
        acc_mask[l] = 1.0 if ok else 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def _lane_accept(Y, Yn, K, S, s, acc_mask, radius, esc):
    """Accepted lanes: t advances, Y <- Yn, K[0] <- K[s]; esc[l] = 1.0 where the new state
    of an accepted lane is non-finite or beyond the radius."""
    n = Y.shape[0]
    for l in range(LANES):
        t = S[T, l]
        hh = S[HH, l]
        stop = S[TSTOP, l]
        tn = stop if hh == stop - t else t + hh
        S[T, l] = tn if acc_mask[l] != 0.0 else t
        esc[l] = 0.0
    for k in range(n):
        for l in range(LANES):
            a = acc_mask[l] != 0.0
            v = Yn[k, l]
            Y[k, l] = v if a else Y[k, l]
            K[0, k, l] = K[s, k, l] if a else K[0, k, l]
            bad = not (abs(v) < math.inf and abs(v) <= radius)  # as the scalar _escaped
            esc[l] = 1.0 if (a and bad) else esc[l]


@njit(cache=True, nogil=True)
def _lane_prepare(S, l, max_steps, max_step):
    """Status before lane l's next attempt (OK, MAX_STEPS or STEP_UNDERFLOW); sets its
    attempt size S[HH, l] and S[CLAMPED, l] as the scalar ``_advance``/``_step`` do."""
    if S[NSTEPS_L, l] >= max_steps:
        return MAX_STEPS
    t = S[T, l]
    h = S[HPROP, l]
    hh = min(h, S[TSTOP, l] - t, max_step)
    S[HH, l] = hh
    S[CLAMPED, l] = 1.0 if hh < h else 0.0
    if hh <= 10.0 * EPS * max(abs(t), 1e-300):
        return STEP_UNDERFLOW
    return OK


@njit(cache=True, nogil=True)
def _lane_load(i, l, x0s, t0s, h0s, acc0s, p, meth, rtol, atol, t_end, t_window, radius,
               max_steps, max_step, Y, K, S, ACC, y1, f1, w1, w2):
    """Start row i in lane l as the scalar ``_fourier_trajectory`` does; returns the
    status, OK meaning that the lane is ready for an attempt (-1: finished OK already)."""
    n = Y.shape[0]
    for k in range(n):
        Y[k, l] = x0s[i, k]
        y1[k] = x0s[i, k]
    t = t0s[i]
    S[T, l] = t
    S[HPROP, l] = 0.0
    S[REJ, l] = 0.0
    S[NFEV_L, l] = 0.0
    S[NSTEPS_L, l] = 0.0
    ACC[0, l] = acc0s[i, 0]
    ACC[1, l] = acc0s[i, 1]
    if _escaped(y1, radius):
        return ESCAPED
    if not t < t_end:
        return -1
    rhs(y1, p, f1)
    for k in range(n):
        K[0, k, l] = f1[k]
    S[NFEV_L, l] = 1.0
    if h0s[i] > 0.0:
        S[HPROP, l] = h0s[i]
    else:
        S[HPROP, l] = _initial_step(y1, f1, p, meth, rtol, atol, t_end - t, w1, w2, 0)
        S[NFEV_L, l] = 2.0
    if t < t_window:
        S[TSTOP, l] = t_window
        S[QUAD, l] = 0.0
    else:
        S[TSTOP, l] = t_end
        S[QUAD, l] = 1.0
    return _lane_prepare(S, l, max_steps, max_step)


@njit(cache=True, nogil=True)
def _lane_finish(i, l, status, h0, Y, S, ACC, out_acc, out_status, out_nfev, out_state,
                 out_h):
    n = Y.shape[0]
    out_acc[i, 0] = ACC[0, l]
    out_acc[i, 1] = ACC[1, l]
    out_status[i] = status
    out_nfev[i] = int(S[NFEV_L, l])
    out_h[i] = S[HPROP, l] if S[HPROP, l] > 0.0 else h0
    for k in range(n):
        out_state[i, k] = Y[k, l]


@njit(cache=True, nogil=True)
def _lane_next(l, nxt, x0s, t0s, h0s, acc0s, p, meth, rtol, atol, t_end, t_window, radius,
               max_steps, max_step, Y, K, S, ACC, rows, y1, f1, w1, w2, out_acc, out_status,
               out_nfev, out_state, out_h):
    """Give lane l the next rows from ``nxt`` until one needs stepping (rows finished at
    their start are written); returns the new ``nxt``.  rows[l] = IDLE when none is left."""
    m = x0s.shape[0]
    rows[l] = IDLE
    while nxt < m:
        i = nxt
        nxt += 1
        status = _lane_load(i, l, x0s, t0s, h0s, acc0s, p, meth, rtol, atol, t_end, t_window,
                            radius, max_steps, max_step, Y, K, S, ACC, y1, f1, w1, w2)
        if status == OK:
            rows[l] = i
            return nxt
        _lane_finish(i, l, OK if status == -1 else status, h0s[i], Y, S, ACC, out_acc,
                     out_status, out_nfev, out_state, out_h)
    return nxt


@njit(cache=True, nogil=True)
def _lane_mirror(Y, K, S, rows):
    """Idle lanes copy the state, FSAL stage and attempt size of a running lane, so that
    their (discarded) arithmetic stays on a valid trajectory; False when none is running."""
    ref = -1
    for l in range(LANES):
        if rows[l] != IDLE:
            ref = l
            break
    if ref < 0:
        return False
    n = Y.shape[0]
    for l in range(LANES):
        if rows[l] == IDLE:
            for k in range(n):
                Y[k, l] = Y[k, ref]
                K[0, k, l] = K[0, k, ref]
            S[HH, l] = S[HH, ref]
    return True


@njit(cache=True, nogil=True, error_model="numpy")
def lane_fourier_batch(x0s, t0s, h0s, acc0s, p, meth, rtol, atol, t_end, t_window, omega, obs,
                       radius, max_steps, max_step, out_acc, out_status, out_nfev, out_state,
                       out_h):
    """The scalar ``ode_fourier_resume_batch`` (``ode_fourier_batch`` with t0s = 0,
    acc0s = 0, h0s = first_step), LANES rows at a time; same arguments and outputs."""
    m, n = x0s.shape
    s = 12 if meth == 1 else 6
    K = np.zeros((s + 1, n, LANES))
    Y = np.zeros((n, LANES))
    Yt = np.zeros((n, LANES))
    Yn = np.zeros((n, LANES))
    G = np.zeros((s, LANES))
    S = np.zeros((N_SLOTS, LANES))
    ACC = np.zeros((2, LANES))
    err = np.zeros(LANES)
    ct = np.zeros(LANES)
    st = np.zeros(LANES)
    QW = np.zeros((3, LANES))
    acc_mask = np.zeros(LANES)
    quad_mask = np.zeros(LANES)
    esc = np.zeros(LANES)
    rows = np.full(LANES, IDLE, dtype=np.int64)
    y1 = np.empty(n)
    f1 = np.empty(n)
    w1 = np.empty(n)
    w2 = np.empty(n)
    nxt = 0
    for l in range(LANES):
        nxt = _lane_next(l, nxt, x0s, t0s, h0s, acc0s, p, meth, rtol, atol, t_end, t_window,
                         radius, max_steps, max_step, Y, K, S, ACC, rows, y1, f1, w1, w2,
                         out_acc, out_status, out_nfev, out_state, out_h)
    while _lane_mirror(Y, K, S, rows):
        _lane_attempt(Y, S, p, meth, K, Yt, Yn, G, obs)
        _lane_error(Y, Yn, K, S, meth, rtol, atol, err)
        _lane_control(S, err, meth, acc_mask)
        any_quad = False
        for l in range(LANES):
            on = acc_mask[l] != 0.0 and S[QUAD, l] != 0.0 and rows[l] != IDLE
            quad_mask[l] = 1.0 if on else 0.0
            any_quad = any_quad or on
        if any_quad:
            _lane_quad(G, S, meth, omega, ACC, quad_mask, ct, st, QW)
        _lane_accept(Y, Yn, K, S, s, acc_mask, radius, esc)
        for l in range(LANES):
            i = rows[l]
            if i == IDLE:
                continue
            S[NFEV_L, l] += s
            S[NSTEPS_L, l] += 1.0
            status = OK
            if esc[l] != 0.0:
                status = ESCAPED
            elif not S[T, l] < S[TSTOP, l] and S[QUAD, l] == 0.0:
                S[TSTOP, l] = t_end  # the window starts: integrate on with the quadrature
                S[QUAD, l] = 1.0
            if status == OK and not S[T, l] < S[TSTOP, l]:
                status = -1  # reached t_end
            if status == OK:
                status = _lane_prepare(S, l, max_steps, max_step)
            if status != OK:
                _lane_finish(i, l, OK if status == -1 else status, h0s[i], Y, S, ACC,
                             out_acc, out_status, out_nfev, out_state, out_h)
                nxt = _lane_next(l, nxt, x0s, t0s, h0s, acc0s, p, meth, rtol, atol, t_end,
                                 t_window, radius, max_steps, max_step, Y, K, S, ACC, rows,
                                 y1, f1, w1, w2, out_acc, out_status, out_nfev, out_state,
                                 out_h)
