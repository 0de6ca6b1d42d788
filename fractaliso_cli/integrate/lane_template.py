"""Lane kernels: L trajectories of a batch advanced in lockstep, stored as structure of arrays.

This file is a template, completed by :mod:`.lanes`: the generated module is the scalar kernel
module of :mod:`.codegen` (the marked import block below is replaced by it), followed by this
text with the lane count and the unrolled lane stages filled in.  Arrays carry the lane as
their last axis (state ``Y[k, l]``, stages ``K[i, k, l]``).  The stage combinations, error
norms and quadrature polynomials are generated per lane as straight-line code that the SLP
vectorizer packs into vector registers; the model's scalar ``rhs`` is called on each lane's
column, inlined, and the L independent copies overlap in the CPU's pipelines.

Every lane has its own t, step proposal and error estimate; accept/reject is a per-lane blend.
A lane whose trajectory finishes (horizon, settled phase, escape, step underflow, max steps)
is refilled with the next row of the batch, so lanes stay busy until the batch runs out; a
lane with no row left mirrors a running one (harmless arithmetic) and writes nothing.  Each
lane performs exactly the floating-point operations of the scalar kernels, in the same order,
so results are bitwise equal to them (no fastmath; libm calls are the same scalar calls).  An
expression observable is evaluated by the scalar module's ``_observe`` on each lane's state.

Kernels: ``lane_fourier_batch`` (fixed horizon, also continued), ``lane_adaptive_batch``
(horizon chosen per trajectory), ``lane_sample_batch`` (states at given times),
``lane_ftle_batch`` (variational system), ``lane_map_fourier_batch`` and
``lane_map_ftle_batch`` (map iterations, L orbits per group).
"""

import math

import numpy as np
from numba import njit

# CODEGEN-BEGIN scalar kernels: the generated scalar kernel module replaces this block
from .kernel_template import (  # noqa: F401
    COMPLEX_OBSERVABLE,
    EPS,
    ESCAPED,
    MAX_FACTOR,
    MAX_STEPS,
    MIN_FACTOR,
    N_STAGES_MAX,
    OK,
    RESCALE_ABOVE,
    SAFETY,
    SMALL_ANGLE,
    STEP_UNDERFLOW,
    STRIDE,
    _circle_distance,
    _cis_small,
    _escaped,
    _f,
    _initial_step,
    _log_largest_singular_value,
    _observe,
    _rescale_matrix,
    jac,
    rhs,
)

# CODEGEN-END scalar kernels
LANES = 8  # CODEGEN: lane count
EXPRESSION_OBSERVABLE = False  # CODEGEN: g is an expression (_observe), not x[obs]
_lane_attempt_rk45 = _lane_attempt_dop853 = None  # CODEGEN: unrolled lane stages
_lane_error_rk45 = _lane_error_dop853 = None  # CODEGEN: with the stages
_lane_quad_rk45 = _lane_quad_dop853 = None  # CODEGEN: with the stages
_lane_attempt_var_rk45 = _lane_attempt_var_dop853 = None  # CODEGEN: with the stages

# Per-lane solver state S[slot, l] (float64): the integration (T .. CLAMPED) and the
# adaptive horizon's period index, last estimate, calm count and verdict; FTLE's log scale.
T, HPROP, REJ, NFEV_L, NSTEPS_L, TSTOP, QUAD, HH, CLAMPED = range(9)
PERIOD, PREV, CALM, CONV, LOGSCALE = range(9, 14)
N_SLOTS = 14
IDLE = -1  # row index of a lane with no trajectory
DONE = -1  # status of a trajectory finished without failure (reported as OK)


@njit(cache=True, nogil=True, error_model="numpy")
def _lane_attempt(Y, S, p, meth, K, Yt, Yn, G, obs):
    """One RK attempt of size S[HH, l] in every lane (K[0] = F(Y) on entry)."""
    if meth == 1:
        _lane_attempt_dop853(Y, S, p, K, Yt, Yn, G, obs)
    else:
        _lane_attempt_rk45(Y, S, p, K, Yt, Yn, G, obs)


@njit(cache=True, nogil=True)
def _lane_variational(u, p, du, JW):
    """The scalar ``_variational`` (x' = F(x), M' = J(x) M, same operations) with the
    Jacobian written to the lane's scratch JW (n, n) instead of a new array per evaluation."""
    n = JW.shape[0]
    rhs(u[:n], p, du[:n])
    jac(u[:n], p, JW)
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += JW[i, k] * u[n + k * n + j]
            du[n + i * n + j] = acc


@njit(cache=True, nogil=True, error_model="numpy")
def _lane_attempt_var(Y, S, p, meth, K, Yt, Yn, G, JW):
    """_lane_attempt for the variational system u = (x, M), u' = (F(x), J(x) M)."""
    if meth == 1:
        _lane_attempt_var_dop853(Y, S, p, K, Yt, Yn, G, JW)
    else:
        _lane_attempt_var_rk45(Y, S, p, K, Yt, Yn, G, JW)


@njit(cache=True, nogil=True, error_model="numpy")
def _lane_error(Y, Yn, K, S, meth, rtol, atol, err, n):
    """err[l]: the scalar kernels' error norm (RK45 or DOP853) over the first n components
    of every lane."""
    if meth == 1:
        _lane_error_dop853(Y, Yn, K, S, rtol, atol, err, n)
    else:
        _lane_error_rk45(Y, Yn, K, S, rtol, atol, err, n)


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
def _lane_accept(Y, Yn, K, S, s, acc_mask, radius, esc, ns):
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
            K[0, k, l] = K[s, k, l] if a else K[0, k, l]
            bad = not (abs(v) < math.inf and abs(v) <= radius)  # as the scalar _escaped
            esc[l] = 1.0 if (a and bad and checked) else esc[l]


@njit(cache=True, nogil=True, error_model="numpy")
def _lane_settle(Y, Yn, K, S, G, ACC, rows, meth, rtol, atol, ns, omega, radius, err,
                 acc_mask, quad_mask, esc, ct, st, QW):
    """After an attempt in every lane: error norms, accept/reject, the quadrature of the
    accepted lanes with S[QUAD] set, the accepted states and escapes, the step counts."""
    s = 12 if meth == 1 else 6
    _lane_error(Y, Yn, K, S, meth, rtol, atol, err, ns)
    _lane_control(S, err, meth, acc_mask)
    any_quad = False
    for l in range(LANES):
        on = acc_mask[l] != 0.0 and S[QUAD, l] != 0.0 and rows[l] != IDLE
        quad_mask[l] = 1.0 if on else 0.0
        any_quad = any_quad or on
    if any_quad:
        _lane_quad(G, S, meth, omega, ACC, quad_mask, ct, st, QW)
    _lane_accept(Y, Yn, K, S, s, acc_mask, radius, esc, ns)
    for l in range(LANES):
        if rows[l] != IDLE:
            S[NFEV_L, l] += s
            S[NSTEPS_L, l] += 1.0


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
def _lane_reset(l, t, S, ACC, a0, a1):
    for q in range(N_SLOTS):
        S[q, l] = 0.0
    S[T, l] = t
    S[PREV, l] = np.nan
    ACC[0, l] = a0
    ACC[1, l] = a1


@njit(cache=True, nogil=True)
def _lane_begin(l, y1, span, first_step, p, meth, rtol, atol, K, S, f1, w1, w2, sysid):
    """The scalar ``_start`` for lane l at state y1: K[0] = F(y1) and the first step
    proposal (``first_step`` if > 0, else Hairer's heuristic over ``span``)."""
    _f(y1, p, f1, sysid)
    for k in range(y1.shape[0]):
        K[0, k, l] = f1[k]
    S[NFEV_L, l] = 1.0
    if first_step > 0.0:
        S[HPROP, l] = first_step
    else:
        S[HPROP, l] = _initial_step(y1, f1, p, meth, rtol, atol, span, w1, w2, sysid)
        S[NFEV_L, l] = 2.0


@njit(cache=True, nogil=True)
def _lane_load(i, l, x0s, t0s, h0s, acc0s, p, meth, rtol, atol, t_end, t_window, radius,
               max_steps, max_step, Y, K, S, ACC, y1, f1, w1, w2):
    """Start row i in lane l as the scalar ``_fourier_trajectory`` does; returns the
    status, OK meaning that the lane is ready for an attempt (DONE: finished already)."""
    n = Y.shape[0]
    for k in range(n):
        Y[k, l] = x0s[i, k]
        y1[k] = x0s[i, k]
    t = t0s[i]
    _lane_reset(l, t, S, ACC, acc0s[i, 0], acc0s[i, 1])
    if _escaped(y1, radius):
        return ESCAPED
    if not t < t_end:
        return DONE
    _lane_begin(l, y1, t_end - t, h0s[i], p, meth, rtol, atol, K, S, f1, w1, w2, 0)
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
        _lane_finish(i, l, OK if status == DONE else status, h0s[i], Y, S, ACC, out_acc,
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


@njit(cache=True, nogil=True)
def _lane_scratch(n, s):
    """Lane arrays of an n-vector: stages K, states Y, Yt, Yn, the observable per stage G
    (Re g in G[i], Im g in G[STRIDE + i]), the solver state S and the quadrature sums ACC."""
    return (np.zeros((s + 1, n, LANES)), np.zeros((n, LANES)), np.zeros((n, LANES)),
            np.zeros((n, LANES)), np.zeros((2 * N_STAGES_MAX, LANES)),
            np.zeros((N_SLOTS, LANES)), np.zeros((2, LANES)))


@njit(cache=True, nogil=True)
def _lane_step_scratch():
    """Per-lane step arrays: error norms, cos/sin of ωt, quadrature weights QW, the accept,
    quadrature and escape masks, and the row each lane holds (IDLE: none)."""
    return (np.zeros(LANES), np.zeros(LANES), np.zeros(LANES), np.zeros((3, LANES)),
            np.zeros(LANES), np.zeros(LANES), np.zeros(LANES),
            np.full(LANES, IDLE, dtype=np.int64))


@njit(cache=True, nogil=True)
def _start_scratch(size):
    """Vectors of one scalar start (the initial step heuristic) of a ``size``-vector."""
    return np.empty(size), np.empty(size), np.empty(size), np.empty(size)


@njit(cache=True, nogil=True, error_model="numpy")
def lane_fourier_batch(x0s, t0s, h0s, acc0s, p, meth, rtol, atol, t_end, t_window, omega, obs,
                       radius, max_steps, max_step, out_acc, out_status, out_nfev, out_state,
                       out_h):
    """The scalar ``ode_fourier_resume_batch`` (``ode_fourier_batch`` with t0s = 0,
    acc0s = 0, h0s = first_step), LANES rows at a time; same arguments and outputs."""
    m, n = x0s.shape
    s = 12 if meth == 1 else 6
    K, Y, Yt, Yn, G, S, ACC = _lane_scratch(n, s)
    err, ct, st, QW, acc_mask, quad_mask, esc, rows = _lane_step_scratch()
    y1, f1, w1, w2 = _start_scratch(n)
    nxt = 0
    for l in range(LANES):
        nxt = _lane_next(l, nxt, x0s, t0s, h0s, acc0s, p, meth, rtol, atol, t_end, t_window,
                         radius, max_steps, max_step, Y, K, S, ACC, rows, y1, f1, w1, w2,
                         out_acc, out_status, out_nfev, out_state, out_h)
    while _lane_mirror(Y, K, S, rows):
        _lane_attempt(Y, S, p, meth, K, Yt, Yn, G, obs)
        _lane_settle(Y, Yn, K, S, G, ACC, rows, meth, rtol, atol, n, omega, radius, err,
                     acc_mask, quad_mask, esc, ct, st, QW)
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
                _lane_finish(i, l, OK if status == DONE else status, h0s[i], Y, S, ACC,
                             out_acc, out_status, out_nfev, out_state, out_h)
                nxt = _lane_next(l, nxt, x0s, t0s, h0s, acc0s, p, meth, rtol, atol, t_end,
                                 t_window, radius, max_steps, max_step, Y, K, S, ACC, rows,
                                 y1, f1, w1, w2, out_acc, out_status, out_nfev, out_state,
                                 out_h)


# ---- sampling --------------------------------------------------------------------------------


@njit(cache=True, nogil=True)
def _lane_sample_outputs(i, l, times, Y, S, J, out_states):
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


@njit(cache=True, nogil=True)
def _lane_finish_sample(i, l, status, J, times, out_states, out_status):
    """Row i ends: NaN for the output times a failed trajectory did not reach."""
    for j in range(J[l], times.shape[0]):
        for k in range(out_states.shape[2]):
            out_states[i, j, k] = np.nan
    out_status[i] = OK if status == DONE else status


@njit(cache=True, nogil=True)
def _lane_next_sample(l, nxt, x0s, p, meth, rtol, atol, times, max_steps, first_step,
                      max_step, Y, K, S, ACC, rows, J, y1, f1, w1, w2, out_states,
                      out_status):
    """_lane_next for sampling: row i starts at t = 0 as the scalar ``ode_sample_batch``
    starts it (no domain check before the first step)."""
    m, n = x0s.shape
    span = max(times[times.shape[0] - 1], 1e-300)
    rows[l] = IDLE
    while nxt < m:
        i = nxt
        nxt += 1
        for k in range(n):
            Y[k, l] = x0s[i, k]
            y1[k] = x0s[i, k]
        _lane_reset(l, 0.0, S, ACC, 0.0, 0.0)
        _lane_begin(l, y1, span, first_step, p, meth, rtol, atol, K, S, f1, w1, w2, 0)
        J[l] = 0
        status = _lane_sample_outputs(i, l, times, Y, S, J, out_states)
        if status == OK:
            status = _lane_prepare(S, l, max_steps, max_step)
        if status == OK:
            rows[l] = i
            return nxt
        _lane_finish_sample(i, l, status, J, times, out_states, out_status)
    return nxt


@njit(cache=True, nogil=True, error_model="numpy")
def lane_sample_batch(x0s, p, meth, rtol, atol, times, radius, max_steps, first_step, max_step,
                      out_states, out_status):
    """The scalar ``ode_sample_batch`` (states at the increasing ``times``), LANES rows at a
    time; same arguments and outputs.  Each output time is a stop of the lane's integration,
    as the scalar kernel's successive ``_advance`` calls are."""
    m, n = x0s.shape
    s = 12 if meth == 1 else 6
    K, Y, Yt, Yn, G, S, ACC = _lane_scratch(n, s)
    err, ct, st, QW, acc_mask, quad_mask, esc, rows = _lane_step_scratch()
    y1, f1, w1, w2 = _start_scratch(n)
    J = np.zeros(LANES, dtype=np.int64)  # the next output time of each lane
    nxt = 0
    for l in range(LANES):
        nxt = _lane_next_sample(l, nxt, x0s, p, meth, rtol, atol, times, max_steps,
                                first_step, max_step, Y, K, S, ACC, rows, J, y1, f1, w1, w2,
                                out_states, out_status)
    while _lane_mirror(Y, K, S, rows):
        _lane_attempt(Y, S, p, meth, K, Yt, Yn, G, 0)
        _lane_settle(Y, Yn, K, S, G, ACC, rows, meth, rtol, atol, n, 0.0, radius, err,
                     acc_mask, quad_mask, esc, ct, st, QW)
        for l in range(LANES):
            i = rows[l]
            if i == IDLE:
                continue
            status = ESCAPED if esc[l] != 0.0 else OK
            if status == OK and not S[T, l] < S[TSTOP, l]:
                status = _lane_sample_outputs(i, l, times, Y, S, J, out_states)
            if status == OK:
                status = _lane_prepare(S, l, max_steps, max_step)
            if status != OK:
                _lane_finish_sample(i, l, status, J, times, out_states, out_status)
                nxt = _lane_next_sample(l, nxt, x0s, p, meth, rtol, atol, times, max_steps,
                                        first_step, max_step, Y, K, S, ACC, rows, J, y1, f1,
                                        w1, w2, out_states, out_status)


# ---- adaptive horizon -----------------------------------------------------------------------


@njit(cache=True, nogil=True)
def _lane_period_end(l, status, period, n_max, t_min, tol, settle, max_steps, max_step, S,
                     ACC):
    """The scalar ``ode_adaptive_batch`` after integrating lane l's current period (to its
    end, or stopped with ``status``): the period's estimate Θ_k = ∠ACC updates the calm count;
    returns OK when the lane starts the next period (ready for an attempt), else the
    trajectory's final status (DONE: settled or at the last period, without failure)."""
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
def _lane_finish_adaptive(i, l, status, Y, S, ACC, out_acc, out_status, out_nfev, out_state,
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
def _lane_next_adaptive(l, nxt, x0s, p, meth, rtol, atol, period, n_max, t_min, tol, settle,
                        radius, max_steps, first_step, max_step, Y, K, S, ACC, rows, y1, f1,
                        w1, w2, out_acc, out_status, out_nfev, out_state, out_horizon,
                        out_converged):
    """_lane_next for the adaptive horizon: row i starts at t = 0 in its first period."""
    m, n = x0s.shape
    rows[l] = IDLE
    while nxt < m:
        i = nxt
        nxt += 1
        for k in range(n):
            Y[k, l] = x0s[i, k]
            y1[k] = x0s[i, k]
        _lane_reset(l, 0.0, S, ACC, 0.0, 0.0)
        S[PERIOD, l] = 1.0
        S[TSTOP, l] = period
        S[QUAD, l] = 1.0
        if _escaped(y1, radius):
            status = ESCAPED
        else:
            _lane_begin(l, y1, period, first_step, p, meth, rtol, atol, K, S, f1, w1, w2, 0)
            status = _lane_prepare(S, l, max_steps, max_step)
            if status != OK:
                status = _lane_period_end(l, status, period, n_max, t_min, tol, settle,
                                          max_steps, max_step, S, ACC)
        if status == OK:
            rows[l] = i
            return nxt
        _lane_finish_adaptive(i, l, status, Y, S, ACC, out_acc, out_status, out_nfev,
                              out_state, out_horizon, out_converged)
    return nxt


@njit(cache=True, nogil=True, error_model="numpy")
def lane_adaptive_batch(x0s, p, meth, rtol, atol, period, t_min, t_max, tol, settle, omega,
                        obs, radius, max_steps, first_step, max_step, out_acc, out_status,
                        out_nfev, out_state, out_horizon, out_converged):
    """The scalar ``ode_adaptive_batch``, LANES rows at a time; same arguments and outputs.

    Each lane integrates its trajectory period by period, Θ_k = ∠∫_{(k−1)T0}^{kT0}
    g e^{-iωt} dt, and is refilled once ``settle`` successive estimates agree within ``tol``
    (and t >= t_min), at the last whole period before t_max, or on failure.  A row that
    starts outside the domain gets out_acc = 0.
    """
    m, n = x0s.shape
    s = 12 if meth == 1 else 6
    n_max = max(1, int(math.floor(t_max / period + 1e-9)))
    K, Y, Yt, Yn, G, S, ACC = _lane_scratch(n, s)
    err, ct, st, QW, acc_mask, quad_mask, esc, rows = _lane_step_scratch()
    y1, f1, w1, w2 = _start_scratch(n)
    nxt = 0
    for l in range(LANES):
        nxt = _lane_next_adaptive(l, nxt, x0s, p, meth, rtol, atol, period, n_max, t_min, tol,
                                  settle, radius, max_steps, first_step, max_step, Y, K, S,
                                  ACC, rows, y1, f1, w1, w2, out_acc, out_status, out_nfev,
                                  out_state, out_horizon, out_converged)
    while _lane_mirror(Y, K, S, rows):
        _lane_attempt(Y, S, p, meth, K, Yt, Yn, G, obs)
        _lane_settle(Y, Yn, K, S, G, ACC, rows, meth, rtol, atol, n, omega, radius, err,
                     acc_mask, quad_mask, esc, ct, st, QW)
        for l in range(LANES):
            i = rows[l]
            if i == IDLE:
                continue
            status = ESCAPED if esc[l] != 0.0 else OK
            boundary = status == OK and not S[T, l] < S[TSTOP, l]
            if status == OK and not boundary:
                status = _lane_prepare(S, l, max_steps, max_step)
            if status != OK or boundary:
                status = _lane_period_end(l, status, period, n_max, t_min, tol, settle,
                                          max_steps, max_step, S, ACC)
                if status != OK:
                    _lane_finish_adaptive(i, l, status, Y, S, ACC, out_acc, out_status,
                                          out_nfev, out_state, out_horizon, out_converged)
                    nxt = _lane_next_adaptive(l, nxt, x0s, p, meth, rtol, atol, period, n_max,
                                              t_min, tol, settle, radius, max_steps,
                                              first_step, max_step, Y, K, S, ACC, rows, y1,
                                              f1, w1, w2, out_acc, out_status, out_nfev,
                                              out_state, out_horizon, out_converged)


# ---- finite-time Lyapunov exponents ---------------------------------------------------------


@njit(cache=True, nogil=True)
def _lane_rescale(l, Y, K, S, Mv):
    """The scalar FTLE rescaling of lane l's M after an accepted step (and of the FSAL stage,
    which is linear in M)."""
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
def _lane_finish_ftle(i, l, status, t_end, Y, S, Mv, out_ftle, out_status, out_nfev,
                      out_state):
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


@njit(cache=True, nogil=True)
def _lane_next_ftle(l, nxt, x0s, p, meth, rtol, atol, t_end, radius, max_steps, first_step,
                    max_step, Y, K, S, ACC, rows, Mv, y1, f1, w1, w2, out_ftle, out_status,
                    out_nfev, out_state):
    """_lane_next for the variational system: u = (x0, I) at t = 0."""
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
        for k in range(size):
            Y[k, l] = y1[k]
        _lane_reset(l, 0.0, S, ACC, 0.0, 0.0)
        S[TSTOP, l] = t_end
        if _escaped(y1[:n], radius):
            status = ESCAPED
        else:
            _lane_begin(l, y1, t_end, first_step, p, meth, rtol, atol, K, S, f1, w1, w2, 1)
            status = _lane_prepare(S, l, max_steps, max_step) if 0.0 < t_end else DONE
        if status == OK:
            rows[l] = i
            return nxt
        _lane_finish_ftle(i, l, status, t_end, Y, S, Mv, out_ftle, out_status, out_nfev,
                          out_state)
    return nxt


@njit(cache=True, nogil=True, error_model="numpy")
def lane_ftle_batch(x0s, p, meth, rtol, atol, t_end, radius, max_steps, first_step, max_step,
                    out_ftle, out_status, out_nfev, out_state):
    """The scalar ``ode_ftle_batch`` (largest FTLE from M' = J M, Sec. III.A), LANES rows at
    a time; same arguments and outputs."""
    m, n = x0s.shape
    size = n + n * n
    s = 12 if meth == 1 else 6
    K, Y, Yt, Yn, G, S, ACC = _lane_scratch(size, s)
    err, ct, st, QW, acc_mask, quad_mask, esc, rows = _lane_step_scratch()
    Mv = np.empty((n, n))
    JW = np.empty((LANES, n, n))  # a Jacobian per lane: the lanes' evaluations stay apart
    y1, f1, w1, w2 = _start_scratch(size)
    nxt = 0
    for l in range(LANES):
        nxt = _lane_next_ftle(l, nxt, x0s, p, meth, rtol, atol, t_end, radius, max_steps,
                              first_step, max_step, Y, K, S, ACC, rows, Mv, y1, f1, w1, w2,
                              out_ftle, out_status, out_nfev, out_state)
    while _lane_mirror(Y, K, S, rows):
        _lane_attempt_var(Y, S, p, meth, K, Yt, Yn, G, JW)
        _lane_settle(Y, Yn, K, S, G, ACC, rows, meth, rtol, atol, n, 0.0, radius, err,
                     acc_mask, quad_mask, esc, ct, st, QW)
        for l in range(LANES):
            i = rows[l]
            if i == IDLE:
                continue
            status = ESCAPED if esc[l] != 0.0 else OK
            if status == OK and acc_mask[l] != 0.0:
                _lane_rescale(l, Y, K, S, Mv)
            if status == OK and not S[T, l] < S[TSTOP, l]:
                status = DONE
            if status == OK:
                status = _lane_prepare(S, l, max_steps, max_step)
            if status != OK:
                _lane_finish_ftle(i, l, status, t_end, Y, S, Mv, out_ftle, out_status,
                                  out_nfev, out_state)
                nxt = _lane_next_ftle(l, nxt, x0s, p, meth, rtol, atol, t_end, radius,
                                      max_steps, first_step, max_step, Y, K, S, ACC, rows, Mv,
                                      y1, f1, w1, w2, out_ftle, out_status, out_nfev,
                                      out_state)


# ---- maps -----------------------------------------------------------------------------------


@njit(cache=True, nogil=True, error_model="numpy")
def _lane_map_step(Y, p, moduli, Yn):
    """The scalar ``_map_step`` in every lane, then Y <- Yn."""
    n = Y.shape[0]
    for l in range(LANES):
        rhs(Y[:, l], p, Yn[:, l])
    for k in range(n):
        mod = moduli[k]
        for l in range(LANES):
            v = Yn[k, l]
            Y[k, l] = v - mod * math.floor(v / mod) if mod > 0.0 else v


@njit(cache=True, nogil=True)
def _lane_map_load(x0s, g, Y, live):
    """Orbits g .. g + LANES - 1 of the batch into the lanes (a lane past its end repeats the
    last row and is not live); returns the number of live lanes."""
    m, n = x0s.shape
    for l in range(LANES):
        i = min(g + l, m - 1)
        for k in range(n):
            Y[k, l] = x0s[i, k]
        live[l] = 1 if g + l < m else 0
    return min(LANES, m - g)


@njit(cache=True, nogil=True)
def _lane_map_escapes(g, Y, live, radius, out_status, out_state, left):
    """Live lanes outside the domain (the scalar check before an iteration): their status
    ESCAPED and state are written, left[l] = 1 (the caller writes its own output), and they
    stop being live; returns how many."""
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


@njit(cache=True, nogil=True)
def _lane_map_follow(Y, live):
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
def lane_map_fourier_batch(x0s, p, moduli, n_iter, n_window, omega, obs, radius, out_acc,
                           out_status, out_state):
    """The scalar ``map_fourier_batch`` (eq. Fourier_av2), LANES orbits iterated together;
    same arguments and outputs.  The orbits of a group share each e^{-iωt}; an orbit that
    leaves the domain is written and then follows a live one (its sums are discarded)."""
    m, n = x0s.shape
    Y = np.zeros((n, LANES))
    Yn = np.zeros((n, LANES))
    RE = np.zeros(LANES)
    IM = np.zeros(LANES)
    GL = np.zeros((2 * N_STAGES_MAX, LANES))
    live = np.zeros(LANES, dtype=np.int64)
    left = np.zeros(LANES, dtype=np.int64)
    for g in range(0, m, LANES):
        n_live = _lane_map_load(x0s, g, Y, live)
        for l in range(LANES):
            RE[l] = 0.0
            IM[l] = 0.0
        for it in range(n_iter + 1):
            gone = _lane_map_escapes(g, Y, live, radius, out_status, out_state, left)
            for l in range(LANES):
                if left[l] != 0:
                    out_acc[g + l, 0] = RE[l]
                    out_acc[g + l, 1] = IM[l]
            n_live -= gone
            if n_live == 0:
                break
            _lane_map_follow(Y, live)
            if it >= n_window:
                ang = omega * it
                c = math.cos(ang)
                sn = math.sin(ang)
                if not EXPRESSION_OBSERVABLE:
                    for l in range(LANES):
                        RE[l] += Y[obs, l] * c
                    for l in range(LANES):
                        IM[l] -= Y[obs, l] * sn
                else:  # as the scalar map_fourier_batch with _observe
                    for l in range(LANES):
                        _observe(Y[:, l], p, obs, GL[:, l], 0)
                    if COMPLEX_OBSERVABLE:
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
                _lane_map_step(Y, p, moduli, Yn)
        for l in range(LANES):
            if live[l] != 0:
                i = g + l
                out_acc[i, 0] = RE[l]
                out_acc[i, 1] = IM[l]
                out_status[i] = OK
                for k in range(n):
                    out_state[i, k] = Y[k, l]


@njit(cache=True, nogil=True, error_model="numpy")
def _lane_rescale_products(Mn, M, LS, BIG):
    """M[:, :, l] <- Mn[:, :, l] rescaled as the scalar ``_rescale_matrix`` does (divided by
    its largest |entry| when that is beyond RESCALE_ABOVE or below its inverse), by blends;
    LS[l] += the log of the factor (0.0 when not rescaled, as there)."""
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
def lane_map_ftle_batch(x0s, p, moduli, n_iter, radius, out_ftle, out_status, out_state):
    """The scalar ``map_ftle_batch`` (log σ_max(Π_{t<T} J(x_t)) / T), LANES orbits iterated
    together; same arguments and outputs.  The lanes' products M <- J(x_t) M are summed in
    the scalar order, lane by lane in the innermost loop; an orbit that leaves the domain is
    written and then follows a live one."""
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
        n_live = _lane_map_load(x0s, g, Y, live)
        for l in range(LANES):
            for a in range(n):
                for b in range(n):
                    M[a, b, l] = 1.0 if a == b else 0.0
            LS[l] = 0.0
        for _ in range(n_iter):
            gone = _lane_map_escapes(g, Y, live, radius, out_status, out_state, left)
            for l in range(LANES):
                if left[l] != 0:
                    out_ftle[g + l] = np.nan
            n_live -= gone
            if n_live == 0:
                break
            ref = _lane_map_follow(Y, live)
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
            _lane_rescale_products(Mn, M, LS, BIG)
            _lane_map_step(Y, p, moduli, Yn)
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
