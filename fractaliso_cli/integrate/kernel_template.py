"""Compiled batch kernels: the control loops, written once for any lane count.

This file is a template: :func:`fractaliso_cli.integrate.codegen.kernels_for` writes a module
made of this text followed by the generated definitions of one model, one method and one lane
count (:mod:`.unrolled`): the model's ``rhs``/``jac`` and the observable ``_observe``
imported, the constants ``LANES``, ``METHOD``, ``N_STAGES``, ``STRIDE``, ``ERROR_EXPONENT``,
``START_EXPONENT``, ``EXPRESSION_OBSERVABLE``, ``COMPLEX_OBSERVABLE``, ``N_OBS`` (how many
observables the Fourier kernel accumulates: 1, or the n + 1 of a gradient), and the functions
``_lane_attempt``, ``_lane_attempt_var``, ``_lane_error``, ``_lane_quad``, ``_quad_direct``.
numba's on-disk cache then holds one compiled module per (model, method, lanes, observable),
and a run compiles only the kernels it calls.

LANES trajectories of a batch advance in lockstep, stored as structure of arrays (the lane is
the last axis: state ``Y[k, l]``, stages ``K[i, k, l]``); LANES = 1 is the scalar kernel.  The
stage combinations, error norm and quadrature are straight-line code per lane that LLVM's SLP
vectorizer packs into vector registers; the model's ``rhs`` is called on each lane's column.
Every lane has its own t, step proposal and error estimate; accept/reject is a per-lane blend.
A lane whose trajectory finishes (horizon, settled phase, escape, step underflow, max steps)
is refilled with the next row of the batch; a lane with no row left mirrors a running one
(harmless arithmetic) and writes nothing.  Every lane performs the same floating-point
operations in the same order whatever LANES is, so results are bitwise the same for every
lane count (no fastmath; libm calls are scalar calls).

The functions called at every step (or row, or period) that allocate nothing and call no
model function take ``_nrt=False``: without it numba updates the reference count of every
array argument on each call, atomic operations that took 11% of a one-lane Lorenz run.  Those
that call ``rhs``, ``jac`` or ``_observe`` keep it, since numba compiles a callee with its
caller's setting and a model may build arrays (the variational model's Jacobian on the stack).

Step control follows scipy's ``RK45``/``DOP853`` (Hairer's rules): weighted RMS error with
scale atol + rtol max(|y|, |y_new|) over the *state only*; the Fourier quadrature is carried by
the same stages but never enters the error norm, so pure relative control (atol = 1e-300) cannot
stall on a quadrature component that starts at zero.  Statuses: :mod:`.status`.

Kernels: ``fourier_batch`` (fixed horizon, also continued), ``adaptive_batch`` (horizon chosen
per trajectory), ``sample_batch`` (states at given times), ``ftle_batch`` (variational system),
``section_crossings`` (one trajectory), ``map_fourier_batch``, ``map_ftle_batch``,
``map_orbit`` and ``map_rotation_number`` (maps).
"""
# ruff: noqa: F821  (LANES, rhs, _lane_attempt, ...: defined by the generated definitions)

import math

import numpy as np
from numba import njit

from fractaliso_cli.integrate.status import ESCAPED, MAX_STEPS, OK, STEP_UNDERFLOW

SAFETY = 0.9  # margin on the optimal step factor, as in scipy and Hairer
MIN_FACTOR = 0.2  # a rejected step shrinks by at most 5x
MAX_FACTOR = 10.0  # an accepted step grows by at most 10x
EPS = 2.220446049250313e-16
SMALL_ANGLE = 0.3  # |ω h| below which the quadrature uses _cis_small

# Per-lane solver state S[slot, l] (float64): the integration (T .. CLAMPED) and the
# adaptive horizon's period index, last estimate, calm count and verdict; FTLE's log scale.
T, HPROP, REJ, NFEV_L, NSTEPS_L, TSTOP, QUAD, HH, CLAMPED = range(9)
PERIOD, PREV, CALM, CONV, LOGSCALE = range(9, 14)
N_SLOTS = 14
IDLE = -1  # row index of a lane with no trajectory
DONE = -1  # status of a trajectory finished without failure (reported as OK)

RESCALE_ABOVE = 1e32  # M is divided by its norm when it exceeds this (scalar: keeps directions)
JACOBI_MAX_SWEEPS = 60  # cyclic Jacobi converges quadratically: a few sweeps for n <= 10
JACOBI_TOL = 1e-32  # stop when the off-diagonal mass is below (1e-16)^2 of the diagonal


@njit(cache=True, nogil=True, _nrt=False)
def _observe_variable(y, p, obs, g, k):
    """g = x[obs] (real): the default observable, a state variable."""
    g[k] = y[obs]


@njit(cache=True, nogil=True, _nrt=False)
def _cis_small(a):
    """(cos a, sin a) by Taylor series for |a| <= SMALL_ANGLE (truncation error < 1e-21)."""
    a2 = a * a
    c = 1.0 + a2 * (-1.0 / 2 + a2 * (1.0 / 24 + a2 * (-1.0 / 720 + a2 * (1.0 / 40320 + a2 * (
        -1.0 / 3628800 + a2 * (1.0 / 479001600 + a2 * (-1.0 / 87178291200)))))))
    s = a * (1.0 + a2 * (-1.0 / 6 + a2 * (1.0 / 120 + a2 * (-1.0 / 5040 + a2 * (
        1.0 / 362880 + a2 * (-1.0 / 39916800 + a2 * (1.0 / 6227020800 + a2 * (
            -1.0 / 1307674368000))))))))
    return c, s


@njit(cache=True, nogil=True)
def _variational(u, p, du, JW):
    """x' = F(x), M' = J(x) M for u = (x, M row-major), n + n^2 components; the Jacobian is
    written to the scratch JW (n, n)."""
    n = JW.shape[0]
    rhs(u[:n], p, du[:n])
    jac(u[:n], p, JW)
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += JW[i, k] * u[n + k * n + j]
            du[n + i * n + j] = acc


@njit(cache=True, nogil=True)
def _f(y, p, out, sysid, JW):
    """The integrated vector field: the model (sysid 0) or its variational system (1)."""
    if sysid == 0:
        rhs(y, p, out)
    else:
        _variational(y, p, out, JW)


@njit(cache=True, nogil=True, _nrt=False)
def _controlled(n):
    """How many leading components of an n-vector the step control weighs: ERROR_DIM, or
    all of them (ERROR_DIM = 0).  A variational model controls its state x only, so that
    its steps, and x, are bitwise those of the model integrated alone."""
    return n if ERROR_DIM == 0 else ERROR_DIM


@njit(cache=True, nogil=True, _nrt=False)
def _rms_scaled(v, scale):
    acc = 0.0
    for k in range(v.shape[0]):
        q = v[k] / scale[k]
        acc += q * q
    return math.sqrt(acc / v.shape[0])


@njit(cache=True, nogil=True)
def _initial_step(y, f0, p, rtol, atol, span, ytmp, ftmp, sysid, JW):
    """Hairer's starting-step heuristic (scipy ``select_initial_step``).

    The scale is floored at rtol * 1e-3 max|y| so that pure relative control with a zero
    state component does not give an infinite derivative norm and a zero step.
    """
    n = y.shape[0]
    ne = n if sysid == 1 else _controlled(n)
    ymax = 0.0
    for k in range(ne):
        ymax = max(ymax, abs(y[k]))
    floor = rtol * 1e-3 * (ymax if ymax > 0.0 else 1.0)
    scale = np.empty(ne)
    for k in range(ne):
        scale[k] = max(atol + rtol * abs(y[k]), floor)
    d0 = _rms_scaled(y[:ne], scale)
    d1 = _rms_scaled(f0[:ne], scale)
    if d0 < 1e-5 or d1 < 1e-5 or not math.isfinite(d1):
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, span)
    for k in range(n):
        ytmp[k] = y[k] + h0 * f0[k]
    _f(ytmp, p, ftmp, sysid, JW)
    for k in range(n):
        ftmp[k] = ftmp[k] - f0[k]
    d2 = _rms_scaled(ftmp[:ne], scale) / h0
    if not math.isfinite(d2):
        h1 = 1e-6 * span
    elif d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** START_EXPONENT
    return min(100.0 * h0, h1, span)


@njit(cache=True, nogil=True, _nrt=False)
def _escaped(y, radius):
    for k in range(y.shape[0]):
        v = y[k]
        if not math.isfinite(v) or abs(v) > radius:
            return True
    return False


@njit(cache=True, nogil=True, _nrt=False)
def _circle_distance(a, b):
    d = abs(a - b) % (2.0 * math.pi)
    return min(d, 2.0 * math.pi - d)


# ---- one step in every lane ------------------------------------------------------------------


@njit(cache=True, nogil=True, error_model="numpy", _nrt=False)
def _lane_control(S, err, acc_mask):
    """Per-lane accept/reject (acc_mask[l] = 1.0 or 0.0) and the next step proposal, by
    blends: an accepted step grows by SAFETY err**ERROR_EXPONENT (at most MAX_FACTOR, not at
    all after a rejection), a rejected one shrinks by the same (at least MIN_FACTOR)."""
    for l in range(LANES):
        e = err[l]
        h = S[HPROP, l]
        hh = S[HH, l]
        q = SAFETY * e**ERROR_EXPONENT
        fa = MAX_FACTOR if e == 0.0 else min(MAX_FACTOR, q)
        fa = min(1.0, fa) if S[REJ, l] != 0.0 else fa
        ha = max(h, hh * fa) if S[CLAMPED, l] != 0.0 else hh * fa
        hr = hh * (max(MIN_FACTOR, q) if math.isfinite(e) else MIN_FACTOR)
        ok = e < 1.0
        S[HPROP, l] = ha if ok else hr
        S[REJ, l] = 0.0 if ok else 1.0
        acc_mask[l] = 1.0 if ok else 0.0


@njit(cache=True, nogil=True, error_model="numpy", _nrt=False)
def _lane_accept(Y, Yn, K, S, acc_mask, radius, esc, ns):
    """Accepted lanes: t advances, Y <- Yn, K[0] <- K[s]; esc[l] = 1.0 where the first ns
    components of the new state of an accepted lane are non-finite or beyond the radius."""
    n = Y.shape[0]
    for l in range(LANES):
        t = S[T, l]
        hh = S[HH, l]
        stop = S[TSTOP, l]
        tn = stop if hh == stop - t else t + hh
        S[T, l] = tn if acc_mask[l] != 0.0 else t
        esc[l] = 0.0
    for k in range(n):
        checked = k < ns
        for l in range(LANES):
            a = acc_mask[l] != 0.0
            v = Yn[k, l]
            Y[k, l] = v if a else Y[k, l]
            K[0, k, l] = K[N_STAGES, k, l] if a else K[0, k, l]
            bad = not (abs(v) < math.inf and abs(v) <= radius)  # as _escaped
            esc[l] = 1.0 if (a and bad and checked) else esc[l]


@njit(cache=True, nogil=True, error_model="numpy", _nrt=False)
def _lane_settle(Y, Yn, K, S, G, ACC, rows, rtol, atol, ns, omega, radius, err, acc_mask,
                 quad_mask, esc, ct, st, QW):
    """After an attempt in every lane: error norms over the first ns components (the
    variational part M of (x, M) is carried by the state's steps, not error-controlled),
    accept/reject, the quadrature of the accepted lanes with S[QUAD] set, the accepted states
    and escapes, the step counts."""
    _lane_error(Y, Yn, K, S, rtol, atol, err, ns)
    _lane_control(S, err, acc_mask)
    any_quad = False
    for l in range(LANES):
        on = acc_mask[l] != 0.0 and S[QUAD, l] != 0.0 and rows[l] != IDLE
        quad_mask[l] = 1.0 if on else 0.0
        any_quad = any_quad or on
    if any_quad:
        _lane_quad(G, S, omega, ACC, quad_mask, ct, st, QW)
    _lane_accept(Y, Yn, K, S, acc_mask, radius, esc, ns)
    for l in range(LANES):
        if rows[l] != IDLE:
            S[NFEV_L, l] += N_STAGES
            S[NSTEPS_L, l] += 1.0


@njit(cache=True, nogil=True, _nrt=False)
def _lane_prepare(S, l, max_steps, max_step):
    """Status before lane l's next attempt (OK, MAX_STEPS or STEP_UNDERFLOW); sets its
    attempt size S[HH, l] = min(proposal, distance to S[TSTOP, l], max_step) and whether it
    was clamped.  Never steps past S[TSTOP, l]."""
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


@njit(cache=True, nogil=True, _nrt=False)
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


# ---- starting a row in a lane ---------------------------------------------------------------


@njit(cache=True, nogil=True, _nrt=False)
def _lane_take_row(l, y1, t, a0, a1, Y, S, ACC):
    """Lane l starts afresh at state y1 and time t, with (a0, a1) accumulated: the one row
    loader of every family."""
    for k in range(y1.shape[0]):
        Y[k, l] = y1[k]
    for q in range(N_SLOTS):
        S[q, l] = 0.0
    S[T, l] = t
    S[PREV, l] = np.nan
    ACC[0, l] = a0
    ACC[1, l] = a1


@njit(cache=True, nogil=True)
def _lane_begin(l, y1, span, first_step, p, rtol, atol, K, S, f1, w1, w2, sysid, JW):
    """K[0] = F(y1) and the first step proposal of lane l (``first_step`` if > 0, else
    Hairer's heuristic over ``span``)."""
    _f(y1, p, f1, sysid, JW)
    for k in range(y1.shape[0]):
        K[0, k, l] = f1[k]
    S[NFEV_L, l] = 1.0
    if first_step > 0.0:
        S[HPROP, l] = first_step
    else:
        S[HPROP, l] = _initial_step(y1, f1, p, rtol, atol, span, w1, w2, sysid, JW)
        S[NFEV_L, l] = 2.0


@njit(cache=True, nogil=True)
def _lane_scratch(n):
    """Lane arrays of an n-vector: stages K, states Y, Yt, Yn, the observables per stage G
    (observable j: Re g in G[2 j STRIDE + i], Im g in G[(2 j + 1) STRIDE + i]), the solver
    state S and the quadrature sums ACC (observable j's in ACC[2 j], ACC[2 j + 1])."""
    return (np.zeros((N_STAGES + 1, n, LANES)), np.zeros((n, LANES)), np.zeros((n, LANES)),
            np.zeros((n, LANES)), np.zeros((2 * STRIDE * N_OBS, LANES)),
            np.zeros((N_SLOTS, LANES)), np.zeros((2 * N_OBS, LANES)))


@njit(cache=True, nogil=True)
def _lane_step_scratch():
    """Per-lane step arrays: error norms, cos/sin of ωt, quadrature weights QW, the accept,
    quadrature and escape masks, and the row each lane holds (IDLE: none)."""
    return (np.zeros(LANES), np.zeros(LANES), np.zeros(LANES),
            np.zeros((1 + 2 * N_OBS, LANES)),
            np.zeros(LANES), np.zeros(LANES), np.zeros(LANES),
            np.full(LANES, IDLE, dtype=np.int64))


@njit(cache=True, nogil=True)
def _start_scratch(size, n):
    """Vectors of one start (the initial step heuristic) of a ``size``-vector, and a Jacobian
    (n, n) per lane for the variational system."""
    return (np.empty(size), np.empty(size), np.empty(size), np.empty(size),
            np.empty((LANES, n, n)))


# ---- fixed horizon --------------------------------------------------------------------------


@njit(cache=True, nogil=True)
def _load_fourier(i, l, x0s, t0s, h0s, acc0s, p, rtol, atol, t_end, t_window, radius,
                  max_steps, max_step, Y, K, S, ACC, y1, f1, w1, w2, JW):
    """Start row i in lane l; returns the status, OK meaning that the lane is ready for an
    attempt (DONE: finished already)."""
    for k in range(y1.shape[0]):
        y1[k] = x0s[i, k]
    t = t0s[i]
    _lane_take_row(l, y1, t, acc0s[i, 0], acc0s[i, 1], Y, S, ACC)
    for q in range(2, 2 * N_OBS):
        ACC[q, l] = acc0s[i, q]
    if _escaped(y1, radius):
        return ESCAPED
    if not t < t_end:
        return DONE
    _lane_begin(l, y1, t_end - t, h0s[i], p, rtol, atol, K, S, f1, w1, w2, 0, JW[l])
    if t < t_window:
        S[TSTOP, l] = t_window
        S[QUAD, l] = 0.0
    else:
        S[TSTOP, l] = t_end
        S[QUAD, l] = 1.0
    return _lane_prepare(S, l, max_steps, max_step)


@njit(cache=True, nogil=True)
def _finish_fourier(i, l, status, h0, Y, S, ACC, out_acc, out_status, out_nfev, out_state,
                    out_h):
    n = Y.shape[0]
    for q in range(2 * N_OBS):
        out_acc[i, q] = ACC[q, l]
    out_status[i] = status
    out_nfev[i] = int(S[NFEV_L, l])
    out_h[i] = S[HPROP, l] if S[HPROP, l] > 0.0 else h0
    for k in range(n):
        out_state[i, k] = Y[k, l]


@njit(cache=True, nogil=True)
def _next_fourier(l, nxt, x0s, t0s, h0s, acc0s, p, rtol, atol, t_end, t_window, radius,
                  max_steps, max_step, Y, K, S, ACC, rows, y1, f1, w1, w2, JW, out_acc,
                  out_status, out_nfev, out_state, out_h):
    """Give lane l the next rows from ``nxt`` until one needs stepping (rows finished at
    their start are written); returns the new ``nxt``.  rows[l] = IDLE when none is left."""
    m = x0s.shape[0]
    rows[l] = IDLE
    while nxt < m:
        i = nxt
        nxt += 1
        status = _load_fourier(i, l, x0s, t0s, h0s, acc0s, p, rtol, atol, t_end, t_window,
                               radius, max_steps, max_step, Y, K, S, ACC, y1, f1, w1, w2, JW)
        if status == OK:
            rows[l] = i
            return nxt
        _finish_fourier(i, l, OK if status == DONE else status, h0s[i], Y, S, ACC, out_acc,
                        out_status, out_nfev, out_state, out_h)
    return nxt


@njit(cache=True, nogil=True, error_model="numpy")
def fourier_batch(x0s, t0s, h0s, acc0s, p, rtol, atol, t_end, t_window, omega, obs, radius,
                  max_steps, max_step, out_acc, out_status, out_nfev, out_state, out_h):
    """∫ g(x(t)) e^{-i omega t} dt over [max(t0, t_window), t_end] for every row of x0s.

    Row i starts at time t0s[i] from state x0s[i] with step proposal h0s[i] (0: Hairer's
    heuristic chooses it) and the quadrature acc0s[i] already accumulated (all zero: a fresh
    start); g = x[obs] or the expression observable, which may write N_OBS values (the sums
    of each accumulated together, on the same steps).

    out_acc (m, 2 N_OBS): real and imaginary part of each; out_status, out_nfev (m,) int64
    (RHS evaluations); out_state (m, n): the state at t_end (or where the trajectory stopped);
    out_h (m,): the step proposal at t_end, so that a later call can continue.
    """
    m, n = x0s.shape
    ne = _controlled(n)  # the components the step control weighs
    K, Y, Yt, Yn, G, S, ACC = _lane_scratch(n)
    err, ct, st, QW, acc_mask, quad_mask, esc, rows = _lane_step_scratch()
    y1, f1, w1, w2, JW = _start_scratch(n, n)
    nxt = 0
    for l in range(LANES):
        nxt = _next_fourier(l, nxt, x0s, t0s, h0s, acc0s, p, rtol, atol, t_end, t_window,
                            radius, max_steps, max_step, Y, K, S, ACC, rows, y1, f1, w1, w2,
                            JW, out_acc, out_status, out_nfev, out_state, out_h)
    while _lane_mirror(Y, K, S, rows):
        _lane_attempt(Y, S, p, K, Yt, Yn, G, obs)
        _lane_settle(Y, Yn, K, S, G, ACC, rows, rtol, atol, ne, omega, radius, err, acc_mask,
                     quad_mask, esc, ct, st, QW)
        for l in range(LANES):
            i = rows[l]
            if i == IDLE:
                continue
            status = OK
            if esc[l] != 0.0:
                status = ESCAPED
            elif not S[T, l] < S[TSTOP, l] and S[QUAD, l] == 0.0:
                S[TSTOP, l] = t_end  # the window starts: integrate on with the quadrature
                S[QUAD, l] = 1.0
            if status == OK and not S[T, l] < S[TSTOP, l]:
                status = DONE  # reached t_end
            if status == OK:
                status = _lane_prepare(S, l, max_steps, max_step)
            if status != OK:
                _finish_fourier(i, l, OK if status == DONE else status, h0s[i], Y, S, ACC,
                                out_acc, out_status, out_nfev, out_state, out_h)
                nxt = _next_fourier(l, nxt, x0s, t0s, h0s, acc0s, p, rtol, atol, t_end,
                                    t_window, radius, max_steps, max_step, Y, K, S, ACC, rows,
                                    y1, f1, w1, w2, JW, out_acc, out_status, out_nfev,
                                    out_state, out_h)


# ---- sampling --------------------------------------------------------------------------------


@njit(cache=True, nogil=True, _nrt=False)
def _sample_outputs(i, l, times, Y, S, J, out_states):
    """Write lane l's state for every output time it has reached (times[J[l]] <= t), then
    stop at the next one; returns DONE when all are written, else OK."""
    nt = times.shape[0]
    n = Y.shape[0]
    while J[l] < nt and not times[J[l]] > S[T, l]:
        for k in range(n):
            out_states[i, J[l], k] = Y[k, l]
        J[l] += 1
    if J[l] == nt:
        return DONE
    S[TSTOP, l] = times[J[l]]
    return OK


@njit(cache=True, nogil=True, _nrt=False)
def _finish_sample(i, l, status, J, times, out_states, out_status):
    """Row i ends: NaN for the output times a failed trajectory did not reach."""
    for j in range(J[l], times.shape[0]):
        for k in range(out_states.shape[2]):
            out_states[i, j, k] = np.nan
    out_status[i] = OK if status == DONE else status


@njit(cache=True, nogil=True)
def _next_sample(l, nxt, x0s, p, rtol, atol, times, max_steps, first_step, max_step, Y, K, S,
                 ACC, rows, J, y1, f1, w1, w2, JW, out_states, out_status):
    """_next_fourier for sampling: row i starts at t = 0 (no domain check before the first
    step)."""
    m, n = x0s.shape
    span = max(times[times.shape[0] - 1], 1e-300)
    rows[l] = IDLE
    while nxt < m:
        i = nxt
        nxt += 1
        for k in range(n):
            y1[k] = x0s[i, k]
        _lane_take_row(l, y1, 0.0, 0.0, 0.0, Y, S, ACC)
        _lane_begin(l, y1, span, first_step, p, rtol, atol, K, S, f1, w1, w2, 0, JW[l])
        J[l] = 0
        status = _sample_outputs(i, l, times, Y, S, J, out_states)
        if status == OK:
            status = _lane_prepare(S, l, max_steps, max_step)
        if status == OK:
            rows[l] = i
            return nxt
        _finish_sample(i, l, status, J, times, out_states, out_status)
    return nxt


@njit(cache=True, nogil=True, error_model="numpy")
def sample_batch(x0s, p, rtol, atol, times, radius, max_steps, first_step, max_step,
                 out_states, out_status):
    """States at the increasing ``times`` (>= 0) of the trajectory from each row of x0s.

    Each output time is a stop of the integration.  out_states (m, len(times), n) written
    (NaN after a failure); out_status (m,) written.
    """
    m, n = x0s.shape
    ne = _controlled(n)  # the components the step control weighs
    K, Y, Yt, Yn, G, S, ACC = _lane_scratch(n)
    err, ct, st, QW, acc_mask, quad_mask, esc, rows = _lane_step_scratch()
    y1, f1, w1, w2, JW = _start_scratch(n, n)
    J = np.zeros(LANES, dtype=np.int64)  # the next output time of each lane
    nxt = 0
    for l in range(LANES):
        nxt = _next_sample(l, nxt, x0s, p, rtol, atol, times, max_steps, first_step,
                           max_step, Y, K, S, ACC, rows, J, y1, f1, w1, w2, JW, out_states,
                           out_status)
    while _lane_mirror(Y, K, S, rows):
        _lane_attempt(Y, S, p, K, Yt, Yn, G, 0)
        _lane_settle(Y, Yn, K, S, G, ACC, rows, rtol, atol, ne, 0.0, radius, err, acc_mask,
                     quad_mask, esc, ct, st, QW)
        for l in range(LANES):
            i = rows[l]
            if i == IDLE:
                continue
            status = ESCAPED if esc[l] != 0.0 else OK
            if status == OK and not S[T, l] < S[TSTOP, l]:
                status = _sample_outputs(i, l, times, Y, S, J, out_states)
            if status == OK:
                status = _lane_prepare(S, l, max_steps, max_step)
            if status != OK:
                _finish_sample(i, l, status, J, times, out_states, out_status)
                nxt = _next_sample(l, nxt, x0s, p, rtol, atol, times, max_steps, first_step,
                                   max_step, Y, K, S, ACC, rows, J, y1, f1, w1, w2, JW,
                                   out_states, out_status)


@njit(cache=True, nogil=True, error_model="numpy")
def section_crossings(x0, p, rtol, atol, t_end, var, level, radius, max_steps, out_t,
                      out_states):
    """Upward crossings of x[var] = level along the trajectory from x0, over [0, t_end].

    Each crossing is located to round-off by the Illinois method on the step size of one RK
    step from the last accepted point (the step polynomial is accurate to the method's order).
    One trajectory, in lane 0 (other lanes mirror it).  Fills out_t (k,) and out_states (k, n)
    up to their length; returns (count, status).
    """
    n = x0.shape[0]
    ne = _controlled(n)  # the components the step control weighs
    K, Y, Yt, Yn, G, S, ACC = _lane_scratch(n)
    err, ct, st, QW, acc_mask, quad_mask, esc, rows = _lane_step_scratch()
    y1, f1, w1, w2, JW = _start_scratch(n, n)
    Kc = np.zeros_like(K)
    Y0 = np.zeros((n, LANES))
    Yc = np.zeros((n, LANES))
    Sc = np.zeros((N_SLOTS, LANES))
    for k in range(n):
        y1[k] = x0[k]
    _lane_take_row(0, y1, 0.0, 0.0, 0.0, Y, S, ACC)
    _lane_begin(0, y1, t_end, 0.0, p, rtol, atol, K, S, f1, w1, w2, 0, JW[0])
    S[TSTOP, 0] = t_end
    rows[0] = 0
    cap = out_t.shape[0]
    count = 0
    status = _lane_prepare(S, 0, max_steps, np.inf) if (0.0 < t_end and cap > 0) else DONE
    while status == OK:
        _lane_mirror(Y, K, S, rows)
        t = S[T, 0]
        for k in range(n):
            for l in range(LANES):
                Y0[k, l] = Y[k, l]
                Kc[0, k, l] = K[0, k, l]
        _lane_attempt(Y, S, p, K, Yt, Yn, G, var)
        _lane_settle(Y, Yn, K, S, G, ACC, rows, rtol, atol, ne, 0.0, radius, err, acc_mask,
                     quad_mask, esc, ct, st, QW)
        if acc_mask[0] != 0.0:
            hh = S[HH, 0]
            f0 = Y0[var, 0] - level
            fn = Y[var, 0] - level
            if f0 < 0.0 <= fn:
                # Illinois (modified regula falsi) on h in [0, hh]; Kc[0] = F(y) is reused.
                lo, hi, flo, fhi = 0.0, hh, f0, fn
                side = 0
                hc = hh
                for _ in range(60):
                    hc = (lo * fhi - hi * flo) / (fhi - flo)
                    for l in range(LANES):
                        Sc[HH, l] = hc
                    _lane_attempt(Y0, Sc, p, Kc, Yt, Yc, G, var)
                    fc = Yc[var, 0] - level
                    if fc == 0.0 or hi - lo <= 4.0 * EPS * max(abs(t), 1.0):
                        break
                    if (fc < 0.0) == (flo < 0.0):
                        lo, flo = hc, fc
                        if side == -1:
                            fhi *= 0.5
                        side = -1
                    else:
                        hi, fhi = hc, fc
                        if side == 1:
                            flo *= 0.5
                        side = 1
                out_t[count] = t + hc
                for k in range(n):
                    out_states[count, k] = Yc[k, 0]
                count += 1
        if esc[0] != 0.0:
            status = ESCAPED
        elif not S[T, 0] < S[TSTOP, 0] or count >= cap:
            status = DONE
        else:
            status = _lane_prepare(S, 0, max_steps, np.inf)
    return count, (OK if status == DONE else status)


# ---- adaptive horizon -----------------------------------------------------------------------


@njit(cache=True, nogil=True, _nrt=False)
def _period_end(l, status, period, n_max, t_min, tol, settle, max_steps, max_step, S, ACC):
    """After integrating lane l's current period (to its end, or stopped with ``status``):
    the period's estimate Θ_k = ∠ACC updates the calm count; returns OK when the lane starts
    the next period (ready for an attempt), else the trajectory's final status (DONE: settled
    or at the last period, without failure)."""
    while True:
        theta = math.atan2(ACC[1, l], ACC[0, l])
        previous = S[PREV, l]
        if previous == previous and _circle_distance(theta, previous) < tol:
            S[CALM, l] += 1.0
        else:
            S[CALM, l] = 0.0
        S[PREV, l] = theta
        if S[CALM, l] >= settle and S[T, l] >= t_min:
            S[CONV, l] = 1.0
            return DONE if status == OK else status
        if status != OK:
            return status
        j = S[PERIOD, l]
        if j >= n_max:
            return DONE
        j += 1.0
        S[PERIOD, l] = j
        ACC[0, l] = 0.0
        ACC[1, l] = 0.0
        S[TSTOP, l] = j * period
        status = _lane_prepare(S, l, max_steps, max_step)
        if status == OK:
            return OK


@njit(cache=True, nogil=True)
def _finish_adaptive(i, l, status, Y, S, ACC, out_acc, out_status, out_nfev, out_state,
                     out_horizon, out_converged):
    n = Y.shape[0]
    out_acc[i, 0] = ACC[0, l]
    out_acc[i, 1] = ACC[1, l]
    out_status[i] = OK if status == DONE else status
    out_nfev[i] = int(S[NFEV_L, l])
    out_horizon[i] = S[T, l]
    out_converged[i] = int(S[CONV, l])
    for k in range(n):
        out_state[i, k] = Y[k, l]


@njit(cache=True, nogil=True)
def _next_adaptive(l, nxt, x0s, p, rtol, atol, period, n_max, t_min, tol, settle, radius,
                   max_steps, first_step, max_step, Y, K, S, ACC, rows, y1, f1, w1, w2, JW,
                   out_acc, out_status, out_nfev, out_state, out_horizon, out_converged):
    """_next_fourier for the adaptive horizon: row i starts at t = 0 in its first period."""
    m, n = x0s.shape
    rows[l] = IDLE
    while nxt < m:
        i = nxt
        nxt += 1
        for k in range(n):
            y1[k] = x0s[i, k]
        _lane_take_row(l, y1, 0.0, 0.0, 0.0, Y, S, ACC)
        S[PERIOD, l] = 1.0
        S[TSTOP, l] = period
        S[QUAD, l] = 1.0
        if _escaped(y1, radius):
            status = ESCAPED
        else:
            _lane_begin(l, y1, period, first_step, p, rtol, atol, K, S, f1, w1, w2, 0, JW[l])
            status = _lane_prepare(S, l, max_steps, max_step)
            if status != OK:
                status = _period_end(l, status, period, n_max, t_min, tol, settle, max_steps,
                                     max_step, S, ACC)
        if status == OK:
            rows[l] = i
            return nxt
        _finish_adaptive(i, l, status, Y, S, ACC, out_acc, out_status, out_nfev, out_state,
                         out_horizon, out_converged)
    return nxt


@njit(cache=True, nogil=True, error_model="numpy")
def adaptive_batch(x0s, p, rtol, atol, period, t_min, t_max, tol, settle, omega, obs, radius,
                   max_steps, first_step, max_step, out_acc, out_status, out_nfev, out_state,
                   out_horizon, out_converged):
    """Last-period Fourier averages with a horizon chosen per trajectory.

    The per-period estimate Θ_k = ∠∫_{(k−1)T0}^{k T0} g e^{-iωt} dt converges exponentially
    once the transient has died.  Each trajectory stops at the first k T0 >= t_min at which
    ``settle`` successive estimates differ by less than ``tol`` rad, at the last whole period
    before t_max, or on failure.  out_acc (m, 2) holds the last period's integral (0 for a
    row that starts outside the domain); out_horizon (m,) the horizon used; out_converged (m,)
    1 where the estimate settled.
    """
    m, n = x0s.shape
    ne = _controlled(n)  # the components the step control weighs
    n_max = max(1, int(math.floor(t_max / period + 1e-9)))
    K, Y, Yt, Yn, G, S, ACC = _lane_scratch(n)
    err, ct, st, QW, acc_mask, quad_mask, esc, rows = _lane_step_scratch()
    y1, f1, w1, w2, JW = _start_scratch(n, n)
    nxt = 0
    for l in range(LANES):
        nxt = _next_adaptive(l, nxt, x0s, p, rtol, atol, period, n_max, t_min, tol, settle,
                             radius, max_steps, first_step, max_step, Y, K, S, ACC, rows, y1,
                             f1, w1, w2, JW, out_acc, out_status, out_nfev, out_state,
                             out_horizon, out_converged)
    while _lane_mirror(Y, K, S, rows):
        _lane_attempt(Y, S, p, K, Yt, Yn, G, obs)
        _lane_settle(Y, Yn, K, S, G, ACC, rows, rtol, atol, ne, omega, radius, err, acc_mask,
                     quad_mask, esc, ct, st, QW)
        for l in range(LANES):
            i = rows[l]
            if i == IDLE:
                continue
            status = ESCAPED if esc[l] != 0.0 else OK
            boundary = status == OK and not S[T, l] < S[TSTOP, l]
            if status == OK and not boundary:
                status = _lane_prepare(S, l, max_steps, max_step)
            if status != OK or boundary:
                status = _period_end(l, status, period, n_max, t_min, tol, settle, max_steps,
                                     max_step, S, ACC)
                if status != OK:
                    _finish_adaptive(i, l, status, Y, S, ACC, out_acc, out_status, out_nfev,
                                     out_state, out_horizon, out_converged)
                    nxt = _next_adaptive(l, nxt, x0s, p, rtol, atol, period, n_max, t_min,
                                         tol, settle, radius, max_steps, first_step, max_step,
                                         Y, K, S, ACC, rows, y1, f1, w1, w2, JW, out_acc,
                                         out_status, out_nfev, out_state, out_horizon,
                                         out_converged)


# ---- finite-time Lyapunov exponents ---------------------------------------------------------


@njit(cache=True, nogil=True, _nrt=False)
def _rescale_matrix(M):
    """Divide M by its largest |entry|; returns the log of the factor."""
    big = 0.0
    for v in M.flat:
        big = max(big, abs(v))
    if big > RESCALE_ABOVE or (0.0 < big < 1.0 / RESCALE_ABOVE):
        for i in range(M.shape[0]):
            for j in range(M.shape[1]):
                M[i, j] /= big
        return math.log(big)
    return 0.0


@njit(cache=True, nogil=True)
def _log_largest_singular_value(M):
    """log σ_max(M) = ½ log λ_max(MᵀM), λ_max by cyclic Jacobi rotations of MᵀM.

    Loops in a fixed order instead of LAPACK's SVD, whose BLAS kernels (and so the last bits)
    depend on the CPU; λ_max of MᵀM is as well conditioned as σ_max of M."""
    n = M.shape[1]
    S = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(M.shape[0]):
                acc += M[k, i] * M[k, j]
            S[i, j] = acc
    for _sweep in range(JACOBI_MAX_SWEEPS):
        off = 0.0
        diag = 0.0
        for i in range(n):
            diag += S[i, i] * S[i, i]
            for j in range(i + 1, n):
                off += S[i, j] * S[i, j]
        if off <= JACOBI_TOL * diag:
            break
        for p in range(n - 1):
            for q in range(p + 1, n):
                apq = S[p, q]
                if apq == 0.0:
                    continue
                theta = (S[q, q] - S[p, p]) / (2.0 * apq)
                if abs(theta) > 1e150:
                    t = 0.5 / theta
                else:
                    t = 1.0 / (abs(theta) + math.sqrt(theta * theta + 1.0))
                    if theta < 0.0:
                        t = -t
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(n):
                    skp = S[k, p]
                    skq = S[k, q]
                    S[k, p] = c * skp - s * skq
                    S[k, q] = s * skp + c * skq
                for k in range(n):
                    spk = S[p, k]
                    sqk = S[q, k]
                    S[p, k] = c * spk - s * sqk
                    S[q, k] = s * spk + c * sqk
    lam = 0.0
    for i in range(n):
        lam = max(lam, S[i, i])
    return 0.5 * math.log(lam) if lam > 0.0 else -np.inf


@njit(cache=True, nogil=True, _nrt=False)
def _rescale_lane(l, Y, K, S, Mv):
    """Lane l's M divided by its largest |entry| when that passes RESCALE_ABOVE (or its
    inverse) after an accepted step, and the FSAL stage with it (F is linear in M); the log
    of the factor goes to S[LOGSCALE, l]."""
    n = Mv.shape[0]
    size = Y.shape[0]
    for a in range(n):
        for b in range(n):
            Mv[a, b] = Y[n + a * n + b, l]
    shift = _rescale_matrix(Mv)
    if shift != 0.0:
        S[LOGSCALE, l] += shift
        for a in range(n):
            for b in range(n):
                Y[n + a * n + b, l] = Mv[a, b]
        for c in range(n, size):
            K[0, c, l] /= math.exp(shift)


@njit(cache=True, nogil=True)
def _finish_ftle(i, l, status, t_end, Y, S, Mv, out_ftle, out_status, out_nfev, out_state,
                 out_matrix, out_log_scale):
    n = Mv.shape[0]
    for a in range(n):
        for b in range(n):
            Mv[a, b] = Y[n + a * n + b, l]
    out_ftle[i] = (S[LOGSCALE, l] + _log_largest_singular_value(Mv)) / t_end \
        if status == DONE else np.nan
    out_status[i] = OK if status == DONE else status
    out_nfev[i] = int(S[NFEV_L, l])
    for k in range(n):
        out_state[i, k] = Y[k, l]
    if i < out_matrix.shape[0]:  # M(t_end) = out_matrix * exp(out_log_scale) when asked
        for a in range(n):
            for b in range(n):
                out_matrix[i, a, b] = Mv[a, b]
        out_log_scale[i] = S[LOGSCALE, l]


@njit(cache=True, nogil=True)
def _next_ftle(l, nxt, x0s, p, rtol, atol, t_end, radius, max_steps, first_step, max_step, Y,
               K, S, ACC, rows, Mv, y1, f1, w1, w2, JW, out_ftle, out_status, out_nfev,
               out_state, out_matrix, out_log_scale):
    """_next_fourier for the variational system: u = (x0, I) at t = 0."""
    m, n = x0s.shape
    size = Y.shape[0]
    rows[l] = IDLE
    while nxt < m:
        i = nxt
        nxt += 1
        for k in range(size):
            y1[k] = 0.0
        for k in range(n):
            y1[k] = x0s[i, k]
            y1[n + k * n + k] = 1.0
        _lane_take_row(l, y1, 0.0, 0.0, 0.0, Y, S, ACC)
        S[TSTOP, l] = t_end
        if _escaped(y1[:n], radius):
            status = ESCAPED
        else:
            _lane_begin(l, y1, t_end, first_step, p, rtol, atol, K, S, f1, w1, w2, 1, JW[l])
            status = _lane_prepare(S, l, max_steps, max_step) if 0.0 < t_end else DONE
        if status == OK:
            rows[l] = i
            return nxt
        _finish_ftle(i, l, status, t_end, Y, S, Mv, out_ftle, out_status, out_nfev, out_state,
                     out_matrix, out_log_scale)
    return nxt


@njit(cache=True, nogil=True, error_model="numpy")
def ftle_batch(x0s, p, rtol, atol, t_end, radius, max_steps, first_step, max_step, out_ftle,
               out_status, out_nfev, out_state, out_matrix, out_log_scale):
    """Largest finite-time Lyapunov exponent log σ_max(M(T)) / T (Sec. III.A).

    M solves M' = J(φ(t, x)) M, M(0) = I, integrated with the state (steps controlled on the
    state).  M is rescaled by a scalar whenever it grows past RESCALE_ABOVE, so long horizons
    neither overflow nor lose the leading direction; the scale is added back in the log.
    out_ftle (m,), out_status (m,), out_nfev (m,), out_state (m, n) are written; so are
    out_matrix (m, n, n) and out_log_scale (m,), M(T) = out_matrix e^{out_log_scale}, when
    they have m rows (none: not asked for).
    """
    m, n = x0s.shape
    size = n + n * n
    K, Y, Yt, Yn, G, S, ACC = _lane_scratch(size)
    err, ct, st, QW, acc_mask, quad_mask, esc, rows = _lane_step_scratch()
    Mv = np.empty((n, n))
    y1, f1, w1, w2, JW = _start_scratch(size, n)  # a Jacobian per lane: evaluations apart
    nxt = 0
    for l in range(LANES):
        nxt = _next_ftle(l, nxt, x0s, p, rtol, atol, t_end, radius, max_steps, first_step,
                         max_step, Y, K, S, ACC, rows, Mv, y1, f1, w1, w2, JW, out_ftle,
                         out_status, out_nfev, out_state, out_matrix, out_log_scale)
    while _lane_mirror(Y, K, S, rows):
        _lane_attempt_var(Y, S, p, K, Yt, Yn, G, JW)
        _lane_settle(Y, Yn, K, S, G, ACC, rows, rtol, atol, n, 0.0, radius, err, acc_mask,
                     quad_mask, esc, ct, st, QW)
        for l in range(LANES):
            i = rows[l]
            if i == IDLE:
                continue
            status = ESCAPED if esc[l] != 0.0 else OK
            if status == OK and acc_mask[l] != 0.0:
                _rescale_lane(l, Y, K, S, Mv)
            if status == OK and not S[T, l] < S[TSTOP, l]:
                status = DONE
            if status == OK:
                status = _lane_prepare(S, l, max_steps, max_step)
            if status != OK:
                _finish_ftle(i, l, status, t_end, Y, S, Mv, out_ftle, out_status, out_nfev,
                             out_state, out_matrix, out_log_scale)
                nxt = _next_ftle(l, nxt, x0s, p, rtol, atol, t_end, radius, max_steps,
                                 first_step, max_step, Y, K, S, ACC, rows, Mv, y1, f1, w1, w2,
                                 JW, out_ftle, out_status, out_nfev, out_state, out_matrix,
                                 out_log_scale)


# ---- maps -----------------------------------------------------------------------------------


@njit(cache=True, nogil=True)
def _map_step(y, p, moduli, ynew):
    rhs(y, p, ynew)
    for k in range(y.shape[0]):
        mod = moduli[k]
        if mod > 0.0:
            ynew[k] = ynew[k] - mod * math.floor(ynew[k] / mod)


@njit(cache=True, nogil=True, error_model="numpy")
def _map_step_lanes(Y, p, moduli, Yn):
    """_map_step in every lane, then Y <- Yn."""
    n = Y.shape[0]
    for l in range(LANES):
        rhs(Y[:, l], p, Yn[:, l])
    for k in range(n):
        mod = moduli[k]
        for l in range(LANES):
            v = Yn[k, l]
            Y[k, l] = v - mod * math.floor(v / mod) if mod > 0.0 else v


@njit(cache=True, nogil=True)
def _map_load(x0s, g, Y, live):
    """Orbits g .. g + LANES - 1 of the batch into the lanes (a lane past its end repeats the
    last row and is not live); returns the number of live lanes."""
    m, n = x0s.shape
    for l in range(LANES):
        i = min(g + l, m - 1)
        for k in range(n):
            Y[k, l] = x0s[i, k]
        live[l] = 1 if g + l < m else 0
    return min(LANES, m - g)


@njit(cache=True, nogil=True, _nrt=False)
def _map_escapes(g, Y, live, radius, out_status, out_state, left):
    """Live lanes outside the domain (checked before each iteration): their status ESCAPED
    and state are written, left[l] = 1 (the caller writes its own output), and they stop
    being live; returns how many."""
    n = Y.shape[0]
    count = 0
    for l in range(LANES):
        left[l] = 0
        if live[l] != 0 and _escaped(Y[:, l], radius):
            out_status[g + l] = ESCAPED
            for k in range(n):
                out_state[g + l, k] = Y[k, l]
            live[l] = 0
            left[l] = 1
            count += 1
    return count


@njit(cache=True, nogil=True, _nrt=False)
def _map_follow(Y, live):
    """Lanes that are not live take the state of the first live one, so that their
    (discarded) arithmetic stays on an orbit of the map; returns that lane."""
    ref = 0
    for l in range(LANES):
        if live[l] != 0:
            ref = l
            break
    for l in range(LANES):
        if live[l] == 0:
            for k in range(Y.shape[0]):
                Y[k, l] = Y[k, ref]
    return ref


@njit(cache=True, nogil=True, error_model="numpy")
def map_fourier_batch(x0s, p, moduli, n_iter, n_window, omega, obs, radius, out_acc,
                      out_status, out_state):
    """Sums of g(x_t) exp(-i omega t) for t = n_window, ..., n_iter (eq. Fourier_av2).

    x0s (m, n); out_acc (m, 2), out_status (m,), out_state (m, n) written.  ``moduli[k]`` > 0
    reduces variable k modulo that period after every iteration.  The orbits of a group of
    LANES share each e^{-iωt}; an orbit that leaves the domain is written and then follows a
    live one (its sums are discarded).
    """
    m, n = x0s.shape
    Y = np.zeros((n, LANES))
    Yn = np.zeros((n, LANES))
    RE = np.zeros(LANES)
    IM = np.zeros(LANES)
    GL = np.zeros((2 * STRIDE, LANES))
    live = np.zeros(LANES, dtype=np.int64)
    left = np.zeros(LANES, dtype=np.int64)
    for g in range(0, m, LANES):
        n_live = _map_load(x0s, g, Y, live)
        for l in range(LANES):
            RE[l] = 0.0
            IM[l] = 0.0
        for it in range(n_iter + 1):
            gone = _map_escapes(g, Y, live, radius, out_status, out_state, left)
            for l in range(LANES):
                if left[l] != 0:
                    out_acc[g + l, 0] = RE[l]
                    out_acc[g + l, 1] = IM[l]
            n_live -= gone
            if n_live == 0:
                break
            _map_follow(Y, live)
            if it >= n_window:
                ang = omega * it
                c = math.cos(ang)
                sn = math.sin(ang)
                if not EXPRESSION_OBSERVABLE:
                    for l in range(LANES):
                        RE[l] += Y[obs, l] * c
                    for l in range(LANES):
                        IM[l] -= Y[obs, l] * sn
                else:
                    for l in range(LANES):
                        _observe(Y[:, l], p, obs, GL[:, l], 0)
                    if COMPLEX_OBSERVABLE:  # (u cos θ + v sin θ) + i (v cos θ - u sin θ)
                        for l in range(LANES):
                            RE[l] += GL[0, l] * c + GL[STRIDE, l] * sn
                        for l in range(LANES):
                            IM[l] += GL[STRIDE, l] * c - GL[0, l] * sn
                    else:
                        for l in range(LANES):
                            RE[l] += GL[0, l] * c
                        for l in range(LANES):
                            IM[l] -= GL[0, l] * sn
            if it < n_iter:
                _map_step_lanes(Y, p, moduli, Yn)
        for l in range(LANES):
            if live[l] != 0:
                i = g + l
                out_acc[i, 0] = RE[l]
                out_acc[i, 1] = IM[l]
                out_status[i] = OK
                for k in range(n):
                    out_state[i, k] = Y[k, l]


@njit(cache=True, nogil=True, error_model="numpy", _nrt=False)
def _rescale_products(Mn, M, LS, BIG):
    """M[:, :, l] <- Mn[:, :, l] rescaled as ``_rescale_matrix`` does (divided by its
    largest |entry| when that is beyond RESCALE_ABOVE or below its inverse), by blends;
    LS[l] += the log of the factor (0.0 when not rescaled)."""
    n = M.shape[0]
    for l in range(LANES):
        BIG[l] = 0.0
    for a in range(n):
        for b in range(n):
            for l in range(LANES):
                BIG[l] = max(BIG[l], abs(Mn[a, b, l]))
    for a in range(n):
        for b in range(n):
            for l in range(LANES):
                big = BIG[l]
                scaled = big > RESCALE_ABOVE or (0.0 < big < 1.0 / RESCALE_ABOVE)
                M[a, b, l] = Mn[a, b, l] / big if scaled else Mn[a, b, l]
    for l in range(LANES):
        big = BIG[l]
        if big > RESCALE_ABOVE or (0.0 < big < 1.0 / RESCALE_ABOVE):
            LS[l] += math.log(big)
        else:
            LS[l] += 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def map_ftle_batch(x0s, p, moduli, n_iter, radius, out_ftle, out_status, out_state):
    """Largest FTLE of a map: log σ_max(Π_{t<T} J(x_t)) / T, with scalar rescaling.  The
    products M <- J(x_t) M are summed lane by lane in the innermost loop; an orbit that
    leaves the domain is written and then follows a live one."""
    m, n = x0s.shape
    Y = np.zeros((n, LANES))
    Yn = np.zeros((n, LANES))
    M = np.zeros((n, n, LANES))
    Mn = np.zeros((n, n, LANES))
    JW = np.empty((LANES, n, n))
    Mv = np.empty((n, n))
    LS = np.zeros(LANES)
    BIG = np.zeros(LANES)
    live = np.zeros(LANES, dtype=np.int64)
    left = np.zeros(LANES, dtype=np.int64)
    for g in range(0, m, LANES):
        n_live = _map_load(x0s, g, Y, live)
        for l in range(LANES):
            for a in range(n):
                for b in range(n):
                    M[a, b, l] = 1.0 if a == b else 0.0
            LS[l] = 0.0
        for _ in range(n_iter):
            gone = _map_escapes(g, Y, live, radius, out_status, out_state, left)
            for l in range(LANES):
                if left[l] != 0:
                    out_ftle[g + l] = np.nan
            n_live -= gone
            if n_live == 0:
                break
            ref = _map_follow(Y, live)
            for l in range(LANES):
                if live[l] == 0:
                    for a in range(n):
                        for b in range(n):
                            M[a, b, l] = M[a, b, ref]
            for l in range(LANES):
                jac(Y[:, l], p, JW[l])
            for a in range(n):
                for b in range(n):
                    for l in range(LANES):
                        Mn[a, b, l] = 0.0
                    for c in range(n):
                        for l in range(LANES):
                            Mn[a, b, l] += JW[l, a, c] * M[c, b, l]
            _rescale_products(Mn, M, LS, BIG)
            _map_step_lanes(Y, p, moduli, Yn)
        for l in range(LANES):
            if live[l] != 0:
                i = g + l
                for a in range(n):
                    for b in range(n):
                        Mv[a, b] = M[a, b, l]
                out_ftle[i] = (LS[l] + _log_largest_singular_value(Mv)) / n_iter
                out_status[i] = OK
                for k in range(n):
                    out_state[i, k] = Y[k, l]


@njit(cache=True, nogil=True)
def map_orbit(x0, p, moduli, n_iter, out):
    """out[t] = x_t for t = 0..n_iter-1 (out shape (n_iter, n), written)."""
    y = x0.copy()
    ynew = np.empty_like(y)
    for it in range(n_iter):
        for k in range(y.shape[0]):
            out[it, k] = y[k]
        _map_step(y, p, moduli, ynew)
        for k in range(y.shape[0]):
            y[k] = ynew[k]


@njit(cache=True, nogil=True)
def map_rotation_number(x0, p, moduli, var, n_transient, n_avg):
    """Rotation number of x[var] by a weighted Birkhoff average of its lifted increments.

    The weight w(s) = exp(-1/(s(1-s))) on s = t/n_avg makes the average converge faster than
    any power of 1/n_avg on a quasi-periodic orbit (Das, Sander & Yorke, Nonlinearity 2017),
    instead of the 1/n_avg of a plain average.  Returns (nu, x after the transient).
    """
    n = x0.shape[0]
    y = x0.copy()
    ynew = np.empty(n)
    for _ in range(n_transient):
        _map_step(y, p, moduli, ynew)
        for k in range(n):
            y[k] = ynew[k]
    start = y.copy()
    num = 0.0
    den = 0.0
    for it in range(1, n_avg):
        rhs(y, p, ynew)
        inc = ynew[var] - y[var]
        s = it / n_avg
        w = math.exp(-1.0 / (s * (1.0 - s)))
        num += w * inc
        den += w
        for k in range(n):
            mod = moduli[k]
            y[k] = ynew[k] - mod * math.floor(ynew[k] / mod) if mod > 0.0 else ynew[k]
    return num / den, start


# The generated definitions of one model, method and lane count follow here.
