"""Compiled batch kernels, specialised per model by :mod:`.codegen`.

This file is a template: :func:`fractaliso_cli.integrate.codegen.kernels_for` writes a copy in
which the placeholder line below imports one model's ``rhs``/``jac`` as the globals ``rhs`` and
``jac``, so numba's on-disk cache holds one compiled set of kernels per model and a new process
does not recompile them.  Every kernel is serial over its batch and releases the GIL; the
execution layer runs chunks of a batch on several threads.

Step control follows scipy's ``RK45``/``DOP853`` (Hairer's rules): weighted RMS error with
scale atol + rtol max(|y|, |y_new|) over the *state only*; the Fourier quadrature is carried by
the same stages but never enters the error norm, so pure relative control (atol = 1e-300) cannot
stall on a quadrature component that starts at zero.

Status codes (per trajectory; the phase is NaN unless OK):
    0 OK, 1 ESCAPED (non-finite or beyond the domain radius), 2 STEP_UNDERFLOW, 3 MAX_STEPS.
"""

import math

import numpy as np
from numba import njit

rhs = jac = None  # CODEGEN: model functions are imported here
_attempt_rk45 = _error_terms_rk45 = _quad_rk45 = None  # CODEGEN: unrolled RK45
_attempt_dop853 = _error_terms_dop853 = _quad_dop853 = None  # CODEGEN: unrolled DOP853

OK, ESCAPED, STEP_UNDERFLOW, MAX_STEPS = 0, 1, 2, 3

SAFETY = 0.9  # margin on the optimal step factor, as in scipy and Hairer
MIN_FACTOR = 0.2  # a rejected step shrinks by at most 5x
MAX_FACTOR = 10.0  # an accepted step grows by at most 10x
EPS = 2.220446049250313e-16

N_STAGES_MAX = 12
STRIDE = N_STAGES_MAX  # gst[STRIDE + i]: Im g at stage i (models/observable.py writes it)

# Solver state carried between calls (float64 vector): step proposal, last-step-rejected flag,
# RHS evaluations, accepted+rejected steps.
H, REJECTED, NFEV, NSTEPS = 0, 1, 2, 3


SMALL_ANGLE = 0.3  # |ω h| below which the quadrature uses _cis_small


@njit(cache=True, nogil=True)
def _observe_variable(y, p, obs, g, k):
    """g = x[obs] (real): the default observable, a state variable."""
    g[k] = y[obs]


_observe = _observe_variable  # CODEGEN: the observable
COMPLEX_OBSERVABLE = False  # CODEGEN: whether g has an imaginary part


@njit(cache=True, nogil=True)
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
def _variational(u, p, du):
    """x' = F(x), M' = J(x) M for u = (x, M row-major), n + n^2 components."""
    n = _state_dim(u.shape[0], 1)
    rhs(u[:n], p, du[:n])
    J = np.empty((n, n))
    jac(u[:n], p, J)
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += J[i, k] * u[n + k * n + j]
            du[n + i * n + j] = acc


@njit(cache=True, nogil=True)
def _state_dim(size, sysid):
    """Model dimension n of an integrated vector: size (sysid 0) or n + n^2 = size (1)."""
    if sysid == 0:
        return size
    return int((math.sqrt(1.0 + 4.0 * size) - 1.0) / 2.0 + 0.5)


@njit(cache=True, nogil=True)
def _f(y, p, out, sysid):
    """The integrated vector field: the model (sysid 0) or its variational system (1)."""
    if sysid == 0:
        rhs(y, p, out)
    else:
        _variational(y, p, out)


@njit(cache=True, nogil=True)
def _stages(meth):
    if meth == 1:
        return 12
    return 6


@njit(cache=True, nogil=True)
def _attempt(y, h, p, meth, K, ytmp, ynew, gst, obs, sysid):
    """One RK attempt of size h from y (K[0] = F(y) on entry); fills K, ynew and gst.

    K[s] = F(ynew) (first-same-as-last); gst[i] is the observable at stage i, for the
    Fourier quadrature.
    """
    if meth == 1:
        _attempt_dop853(y, h, p, K, ytmp, ynew, gst, obs, sysid)
    else:
        _attempt_rk45(y, h, p, K, ytmp, ynew, gst, obs, sysid)


@njit(cache=True, nogil=True)
def _error_norm(y, ynew, K, h, meth, rtol, atol, n):
    """scipy's error norms over the first n components: RMS of h E·K / scale (RK45);
    Hairer's blend of the 5th- and 3rd-order estimates (DOP853)."""
    if meth == 1:
        e5sum = 0.0
        e3sum = 0.0
        for k in range(n):
            sc = atol + rtol * max(abs(y[k]), abs(ynew[k]))
            e5, e3 = _error_terms_dop853(K, k)
            e5 /= sc
            e3 /= sc
            e5sum += e5 * e5
            e3sum += e3 * e3
        if e5sum == 0.0 and e3sum == 0.0:
            return 0.0
        return abs(h) * e5sum / math.sqrt((e5sum + 0.01 * e3sum) * n)
    esum = 0.0
    for k in range(n):
        sc = atol + rtol * max(abs(y[k]), abs(ynew[k]))
        e, _ = _error_terms_rk45(K, k)
        e = h * e / sc
        esum += e * e
    return math.sqrt(esum / n)


@njit(cache=True, nogil=True)
def _rms_scaled(v, scale):
    acc = 0.0
    for k in range(v.shape[0]):
        q = v[k] / scale[k]
        acc += q * q
    return math.sqrt(acc / v.shape[0])


@njit(cache=True, nogil=True)
def _initial_step(y, f0, p, meth, rtol, atol, span, ytmp, ftmp, sysid):
    """Hairer's starting-step heuristic (scipy ``select_initial_step``).

    The scale is floored at rtol * 1e-3 max|y| so that pure relative control with a zero
    state component does not give an infinite derivative norm and a zero step.
    """
    n = y.shape[0]
    ymax = 0.0
    for k in range(n):
        ymax = max(ymax, abs(y[k]))
    floor = rtol * 1e-3 * (ymax if ymax > 0.0 else 1.0)
    scale = np.empty(n)
    for k in range(n):
        scale[k] = max(atol + rtol * abs(y[k]), floor)
    d0 = _rms_scaled(y, scale)
    d1 = _rms_scaled(f0, scale)
    if d0 < 1e-5 or d1 < 1e-5 or not math.isfinite(d1):
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, span)
    for k in range(n):
        ytmp[k] = y[k] + h0 * f0[k]
    _f(ytmp, p, ftmp, sysid)
    for k in range(n):
        ftmp[k] = ftmp[k] - f0[k]
    d2 = _rms_scaled(ftmp, scale) / h0
    order = 8.0 if meth == 1 else 5.0
    if not math.isfinite(d2):
        h1 = 1e-6 * span
    elif d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / order)
    return min(100.0 * h0, h1, span)


@njit(cache=True, nogil=True)
def _escaped(y, radius):
    for k in range(y.shape[0]):
        v = y[k]
        if not math.isfinite(v) or abs(v) > radius:
            return True
    return False


@njit(cache=True, nogil=True)
def _start(y, t, t_end, p, meth, rtol, atol, first_step, st, K, ytmp, ynew, sysid=0):
    """Evaluate K[0] = F(y) and choose the first step (unless ``first_step`` > 0)."""
    _f(y, p, K[0], sysid)
    st[NFEV] += 1.0
    if first_step > 0.0:
        st[H] = first_step
    else:
        st[H] = _initial_step(y, K[0], p, meth, rtol, atol, t_end - t, ytmp, ynew, sysid)
        st[NFEV] += 1.0
    st[REJECTED] = 0.0


@njit(cache=True, nogil=True)
def _step(y, t, t_stop, p, meth, rtol, atol, max_step, st, K, ytmp, ynew, gst, obs, sysid=0):
    """Attempt one step towards t_stop; returns (status, accepted, h_used).

    On acceptance ynew holds the new state and K[s] = F(ynew); y is left unchanged so that
    the caller can use both ends of the step.  Never steps past t_stop.
    """
    s = _stages(meth)
    h = st[H]
    hh = min(h, t_stop - t, max_step)
    clamped = hh < h
    if hh <= 10.0 * EPS * max(abs(t), 1e-300):
        return STEP_UNDERFLOW, False, hh
    _attempt(y, hh, p, meth, K, ytmp, ynew, gst, obs, sysid)
    st[NFEV] += s
    st[NSTEPS] += 1.0
    # The variational part M of (x, M) is carried by the state's steps, not error-controlled.
    err = _error_norm(y, ynew, K, hh, meth, rtol, atol, _state_dim(y.shape[0], sysid))
    expo = -1.0 / 8.0 if meth == 1 else -1.0 / 5.0
    if err < 1.0:
        if err == 0.0:
            factor = MAX_FACTOR
        else:
            factor = min(MAX_FACTOR, SAFETY * err**expo)
        if st[REJECTED] != 0.0:
            factor = min(1.0, factor)
        st[H] = max(h, hh * factor) if clamped else hh * factor
        st[REJECTED] = 0.0
        return OK, True, hh
    if math.isfinite(err):
        st[H] = hh * max(MIN_FACTOR, SAFETY * err**expo)
    else:
        st[H] = hh * MIN_FACTOR
    st[REJECTED] = 1.0
    return OK, False, hh


@njit(cache=True, nogil=True)
def _workspace(size):
    """Scratch of one integration of a ``size``-vector: stages K, two stage states, the
    observable at each stage (real parts, then imaginary parts) and the solver state (H,
    REJECTED, NFEV, NSTEPS)."""
    return (np.empty((N_STAGES_MAX + 1, size)), np.empty(size), np.empty(size),
            np.zeros(2 * N_STAGES_MAX), np.zeros(4))


@njit(cache=True, nogil=True)
def _accept(y, ynew, K, meth):
    s = _stages(meth)
    for k in range(y.shape[0]):
        y[k] = ynew[k]
        K[0, k] = K[s, k]


@njit(cache=True, nogil=True)
def _advance(y, t, t_stop, p, meth, rtol, atol, max_step, max_steps, radius, st, K, ytmp,
             ynew, gst, obs, quad, omega, acc):
    """Integrate y from t to t_stop in place; if ``quad``, add the Fourier quadrature
    ∫ g(x(t)) exp(-i omega t) dt to acc[0] (real) and acc[1] (imaginary).

    Returns (status, t).
    """
    while t < t_stop:
        if st[NSTEPS] >= max_steps:
            return MAX_STEPS, t
        status, accepted, hh = _step(y, t, t_stop, p, meth, rtol, atol, max_step, st, K,
                                     ytmp, ynew, gst, obs)
        if status != OK:
            return status, t
        if not accepted:
            continue
        if quad:
            if meth == 1:
                _quad_dop853(gst, t, hh, omega, acc)
            else:
                _quad_rk45(gst, t, hh, omega, acc)
        t = t_stop if hh == t_stop - t else t + hh
        _accept(y, ynew, K, meth)
        if _escaped(y, radius):
            return ESCAPED, t
    return OK, t


@njit(cache=True, nogil=True)
def _fourier_trajectory(y, t, t_end, t_window, p, meth, rtol, atol, first_step, max_step,
                        max_steps, radius, st, K, ytmp, ynew, gst, obs, omega, acc):
    """Integrate y in place from t to t_end, adding ∫ g exp(-i omega t) dt over
    [max(t, t_window), t_end] to acc; st is reset first.  Returns the status."""
    st[:] = 0.0
    status = ESCAPED if _escaped(y, radius) else OK
    if status == OK and t < t_end:
        _start(y, t, t_end, p, meth, rtol, atol, first_step, st, K, ytmp, ynew)
        if t < t_window:
            status, t = _advance(y, t, t_window, p, meth, rtol, atol, max_step, max_steps,
                                 radius, st, K, ytmp, ynew, gst, obs, False, omega, acc)
        if status == OK:
            status, t = _advance(y, t, t_end, p, meth, rtol, atol, max_step, max_steps,
                                 radius, st, K, ytmp, ynew, gst, obs, True, omega, acc)
    return status


@njit(cache=True, nogil=True)
def ode_fourier_batch(x0s, p, meth, rtol, atol, t_end, t_window, omega, obs, radius,
                      max_steps, first_step, max_step, out_acc, out_status, out_nfev,
                      out_state):
    """Fourier averages of g = x[obs] over [t_window, t_end] for every row of x0s.

    Parameters
    ----------
    x0s : (m, n) initial conditions at t = 0.
    out_acc : (m, 2) written: real and imaginary part of ∫ g exp(-i omega t) dt.
    out_status : (m,) int64 written; out_nfev : (m,) int64 written (RHS evaluations).
    out_state : (m, n) written: the state at t_end (or where the trajectory stopped).
    """
    m, n = x0s.shape
    K, ytmp, ynew, gst, st = _workspace(n)
    acc = np.zeros(2)
    y = np.empty(n)
    for i in range(m):
        for k in range(n):
            y[k] = x0s[i, k]
        acc[:] = 0.0
        out_status[i] = _fourier_trajectory(y, 0.0, t_end, t_window, p, meth, rtol, atol,
                                            first_step, max_step, max_steps, radius, st, K,
                                            ytmp, ynew, gst, obs, omega, acc)
        out_acc[i, 0] = acc[0]
        out_acc[i, 1] = acc[1]
        out_nfev[i] = int(st[NFEV])
        for k in range(n):
            out_state[i, k] = y[k]


@njit(cache=True, nogil=True)
def ode_fourier_resume_batch(x0s, t0s, h0s, acc0s, p, meth, rtol, atol, t_end, t_window, omega,
                             obs, radius, max_steps, max_step, out_acc, out_status, out_nfev,
                             out_state, out_h):
    """ode_fourier_batch continued: row i starts at time t0s[i] from state x0s[i] with step
    proposal h0s[i] (0: choose one) and the quadrature acc0s[i] already accumulated, and is
    integrated to t_end, adding ∫ g exp(-i omega t) dt over [max(t0, t_window), t_end].

    out_h : (m,) written: the step proposal at t_end, so that a later call can continue again.
    """
    m, n = x0s.shape
    K, ytmp, ynew, gst, st = _workspace(n)
    acc = np.zeros(2)
    y = np.empty(n)
    for i in range(m):
        for k in range(n):
            y[k] = x0s[i, k]
        acc[0] = acc0s[i, 0]
        acc[1] = acc0s[i, 1]
        out_status[i] = _fourier_trajectory(y, t0s[i], t_end, t_window, p, meth, rtol, atol,
                                            h0s[i], max_step, max_steps, radius, st, K, ytmp,
                                            ynew, gst, obs, omega, acc)
        out_acc[i, 0] = acc[0]
        out_acc[i, 1] = acc[1]
        out_nfev[i] = int(st[NFEV])
        out_h[i] = st[H] if st[H] > 0.0 else h0s[i]
        for k in range(n):
            out_state[i, k] = y[k]


@njit(cache=True, nogil=True)
def _circle_distance(a, b):
    d = abs(a - b) % (2.0 * math.pi)
    return min(d, 2.0 * math.pi - d)


@njit(cache=True, nogil=True)
def ode_adaptive_batch(x0s, p, meth, rtol, atol, period, t_min, t_max, tol, settle, omega, obs,
                       radius, max_steps, first_step, max_step, out_acc, out_status, out_nfev,
                       out_state, out_horizon, out_converged):
    """Last-period Fourier averages with an adaptive horizon (issue: stop when settled).

    The per-period estimate Θ_k = ∠∫_{(k−1)T0}^{k T0} g e^{-iωt} dt converges exponentially
    once the transient has died.  Each trajectory stops at the first k T0 >= t_min at which
    ``settle`` successive estimates differ by less than ``tol`` rad, or at the last whole
    period before t_max.  out_acc (m, 2) holds the last period's integral; out_horizon (m,)
    the horizon used; out_converged (m,) 1 where the estimate settled.
    """
    m, n = x0s.shape
    K, ytmp, ynew, gst, st = _workspace(n)
    acc = np.zeros(2)
    y = np.empty(n)
    n_max = max(1, int(math.floor(t_max / period + 1e-9)))
    for i in range(m):
        for k in range(n):
            y[k] = x0s[i, k]
        st[:] = 0.0
        acc[:] = 0.0  # a row that starts outside the domain reports 0, not the last row's
        status = ESCAPED if _escaped(y, radius) else OK
        t = 0.0
        previous = np.nan
        calm = 0
        converged = 0
        if status == OK:
            _start(y, 0.0, period, p, meth, rtol, atol, first_step, st, K, ytmp, ynew)
        for j in range(1, n_max + 1):
            if status != OK:
                break
            acc[:] = 0.0
            status, t = _advance(y, t, j * period, p, meth, rtol, atol, max_step, max_steps,
                                 radius, st, K, ytmp, ynew, gst, obs, True, omega, acc)
            theta = math.atan2(acc[1], acc[0])
            if previous == previous and _circle_distance(theta, previous) < tol:
                calm += 1
            else:
                calm = 0
            previous = theta
            if calm >= settle and t >= t_min:
                converged = 1
                break
        out_acc[i, 0] = acc[0]
        out_acc[i, 1] = acc[1]
        out_status[i] = status
        out_nfev[i] = int(st[NFEV])
        out_horizon[i] = t
        out_converged[i] = converged
        for k in range(n):
            out_state[i, k] = y[k]


@njit(cache=True, nogil=True)
def ode_sample_batch(x0s, p, meth, rtol, atol, times, radius, max_steps, first_step, max_step,
                     out_states, out_status):
    """States at the increasing ``times`` (>= 0) of the trajectory from each row of x0s.

    out_states : (m, len(times), n) written (NaN after a failure); out_status : (m,) written.
    """
    m, n = x0s.shape
    nt = times.shape[0]
    K, ytmp, ynew, gst, st = _workspace(n)
    acc = np.zeros(2)
    y = np.empty(n)
    for i in range(m):
        for k in range(n):
            y[k] = x0s[i, k]
        st[:] = 0.0
        status = OK
        t = 0.0
        _start(y, 0.0, max(times[nt - 1], 1e-300), p, meth, rtol, atol, first_step, st, K,
               ytmp, ynew)
        for j in range(nt):
            if status == OK and times[j] > t:
                status, t = _advance(y, t, times[j], p, meth, rtol, atol, max_step, max_steps,
                                     radius, st, K, ytmp, ynew, gst, 0, False, 0.0, acc)
            for k in range(n):
                out_states[i, j, k] = y[k] if status == OK else np.nan
        out_status[i] = status


@njit(cache=True, nogil=True)
def ode_section_crossings(x0, p, meth, rtol, atol, t_end, var, level, radius, max_steps,
                          out_t, out_states):
    """Upward crossings of x[var] = level along the trajectory from x0, over [0, t_end].

    Each crossing is located to round-off by the Illinois method on the step size of one RK
    step from the last accepted point (the step polynomial is accurate to the method's order).
    Fills out_t (k,) and out_states (k, n) up to their length; returns (count, status).
    """
    n = x0.shape[0]
    K, ytmp, ynew, gst, st = _workspace(n)
    Kc = np.empty((N_STAGES_MAX + 1, n))
    yc = np.empty(n)
    y = x0.copy()
    cap = out_t.shape[0]
    count = 0
    t = 0.0
    _start(y, t, t_end, p, meth, rtol, atol, 0.0, st, K, ytmp, ynew)
    while t < t_end and count < cap:
        if st[NSTEPS] >= max_steps:
            return count, MAX_STEPS
        status, accepted, hh = _step(y, t, t_end, p, meth, rtol, atol, np.inf, st, K, ytmp,
                                     ynew, gst, var)
        if status != OK:
            return count, status
        if not accepted:
            continue
        f0 = y[var] - level
        f1 = ynew[var] - level
        if f0 < 0.0 <= f1:
            # Illinois (modified regula falsi) on h in [0, hh]; Kc[0] = F(y) is reused.
            for k in range(n):
                Kc[0, k] = K[0, k]
            lo, hi, flo, fhi = 0.0, hh, f0, f1
            side = 0
            hc = hh
            for _ in range(60):
                hc = (lo * fhi - hi * flo) / (fhi - flo)
                _attempt(y, hc, p, meth, Kc, ytmp, yc, gst, var, 0)
                fc = yc[var] - level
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
                out_states[count, k] = yc[k]
            count += 1
        t = t_end if hh == t_end - t else t + hh
        _accept(y, ynew, K, meth)
        if _escaped(y, radius):
            return count, ESCAPED
    return count, OK


RESCALE_ABOVE = 1e32  # M is divided by its norm when it exceeds this (scalar: keeps directions)
JACOBI_MAX_SWEEPS = 60  # cyclic Jacobi converges quadratically: a few sweeps for n <= 10
JACOBI_TOL = 1e-32  # stop when the off-diagonal mass is below (1e-16)^2 of the diagonal


@njit(cache=True, nogil=True)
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


@njit(cache=True, nogil=True)
def ode_ftle_batch(x0s, p, meth, rtol, atol, t_end, radius, max_steps, first_step, max_step,
                   out_ftle, out_status, out_nfev, out_state):
    """Largest finite-time Lyapunov exponent log σ_max(M(T)) / T (Sec. III.A).

    M solves M' = J(φ(t, x)) M, M(0) = I, integrated with the state (steps controlled on the
    state).  M is rescaled by a scalar whenever it grows past RESCALE_ABOVE, so long horizons
    neither overflow nor lose the leading direction; the scale is added back in the log.
    out_ftle (m,), out_status (m,), out_nfev (m,), out_state (m, n) are written.
    """
    m, n = x0s.shape
    size = n + n * n
    K, ytmp, ynew, gst, st = _workspace(size)
    u = np.empty(size)
    Mv = np.empty((n, n))
    for i in range(m):
        u[:] = 0.0
        for k in range(n):
            u[k] = x0s[i, k]
            u[n + k * n + k] = 1.0
        st[:] = 0.0
        log_scale = 0.0
        t = 0.0
        status = ESCAPED if _escaped(u[:n], radius) else OK
        if status == OK:
            _start(u, 0.0, t_end, p, meth, rtol, atol, first_step, st, K, ytmp, ynew, 1)
        while status == OK and t < t_end:
            if st[NSTEPS] >= max_steps:
                status = MAX_STEPS
                break
            status, accepted, hh = _step(u, t, t_end, p, meth, rtol, atol, max_step, st, K,
                                         ytmp, ynew, gst, 0, 1)
            if status != OK or not accepted:
                continue
            t = t_end if hh == t_end - t else t + hh
            _accept(u, ynew, K, meth)
            if _escaped(u[:n], radius):
                status = ESCAPED
                break
            for a in range(n):
                for b in range(n):
                    Mv[a, b] = u[n + a * n + b]
            shift = _rescale_matrix(Mv)
            if shift != 0.0:
                log_scale += shift
                for a in range(n):
                    for b in range(n):
                        u[n + a * n + b] = Mv[a, b]
                # F(u) at the new point is linear in M: rescale the stored FSAL stage too.
                for c in range(n, size):
                    K[0, c] /= math.exp(shift)
        for a in range(n):
            for b in range(n):
                Mv[a, b] = u[n + a * n + b]
        out_ftle[i] = (log_scale + _log_largest_singular_value(Mv)) / t_end \
            if status == OK else np.nan
        out_status[i] = status
        out_nfev[i] = int(st[NFEV])
        for k in range(n):
            out_state[i, k] = u[k]


@njit(cache=True, nogil=True)
def map_ftle_batch(x0s, p, moduli, n_iter, radius, out_ftle, out_status, out_state):
    """Largest FTLE of a map: log σ_max(Π_{t<T} J(x_t)) / T, with scalar rescaling."""
    m, n = x0s.shape
    y = np.empty(n)
    ynew = np.empty(n)
    M = np.empty((n, n))
    Mn = np.empty((n, n))
    J = np.empty((n, n))
    for i in range(m):
        for k in range(n):
            y[k] = x0s[i, k]
        M[:, :] = 0.0
        for k in range(n):
            M[k, k] = 1.0
        log_scale = 0.0
        status = OK
        for _ in range(n_iter):
            if _escaped(y, radius):
                status = ESCAPED
                break
            jac(y, p, J)
            for a in range(n):
                for b in range(n):
                    acc = 0.0
                    for c in range(n):
                        acc += J[a, c] * M[c, b]
                    Mn[a, b] = acc
            M[:, :] = Mn
            log_scale += _rescale_matrix(M)
            _map_step(y, p, moduli, ynew)
            for k in range(n):
                y[k] = ynew[k]
        out_ftle[i] = (log_scale + _log_largest_singular_value(M)) / n_iter \
            if status == OK else np.nan
        out_status[i] = status
        for k in range(n):
            out_state[i, k] = y[k]


@njit(cache=True, nogil=True)
def _map_step(y, p, moduli, ynew):
    rhs(y, p, ynew)
    for k in range(y.shape[0]):
        mod = moduli[k]
        if mod > 0.0:
            ynew[k] = ynew[k] - mod * math.floor(ynew[k] / mod)


@njit(cache=True, nogil=True)
def map_fourier_batch(x0s, p, moduli, n_iter, n_window, omega, obs, radius, out_acc,
                      out_status, out_state):
    """Sums of g(x_t) exp(-i omega t) for t = n_window, ..., n_iter (eq. Fourier_av2).

    x0s (m, n); out_acc (m, 2), out_status (m,), out_state (m, n) written.  ``moduli[k]`` > 0
    reduces variable k modulo that period after every iteration.
    """
    m, n = x0s.shape
    y = np.empty(n)
    ynew = np.empty(n)
    g = np.zeros(2 * N_STAGES_MAX)
    for i in range(m):
        for k in range(n):
            y[k] = x0s[i, k]
        re = 0.0
        im = 0.0
        status = OK
        for it in range(n_iter + 1):
            if _escaped(y, radius):
                status = ESCAPED
                break
            if it >= n_window:
                ang = omega * it
                _observe(y, p, obs, g, 0)
                if COMPLEX_OBSERVABLE:  # g e^{-iθ} = (u cos θ + v sin θ) + i (v cos θ - u sin θ)
                    c = math.cos(ang)
                    s = math.sin(ang)
                    re += g[0] * c + g[STRIDE] * s
                    im += g[STRIDE] * c - g[0] * s
                else:
                    re += g[0] * math.cos(ang)
                    im -= g[0] * math.sin(ang)
            if it < n_iter:
                _map_step(y, p, moduli, ynew)
                for k in range(n):
                    y[k] = ynew[k]
        out_acc[i, 0] = re
        out_acc[i, 1] = im
        out_status[i] = status
        for k in range(n):
            out_state[i, k] = y[k]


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
