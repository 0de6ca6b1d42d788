"""Slow, obviously correct references: scipy's solve_ivp at tight tolerance, plain loops."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp


def ode_phase(model, x0, params, *, omega, observable, t_end, t_window, rtol=1e-12,
              atol=1e-14):
    """Θ by DOP853 with the quadrature ∫ g e^{-iωt} dt carried as two extra states."""
    rhs, _ = model.compiled()
    n = model.dim
    dx = np.empty(n)

    def f(t, u):
        rhs(u[:n], params, dx)
        g = u[observable]
        return np.concatenate([dx, [g * np.cos(omega * t), -g * np.sin(omega * t)]])

    u0 = np.asarray(x0, dtype=float)
    if t_window > 0:
        pre = solve_ivp(lambda t, u: f(t, u)[:n], (0.0, t_window), u0, method="DOP853",
                        rtol=rtol, atol=atol)
        u0 = pre.y[:, -1]
    sol = solve_ivp(f, (t_window, t_end), np.concatenate([u0, [0.0, 0.0]]), method="DOP853",
                    rtol=rtol, atol=atol)
    return np.mod(np.angle(sol.y[n, -1] + 1j * sol.y[n + 1, -1]), 2 * np.pi)


def map_phase(model, x0, params, *, omega, observable, n_iter):
    """Θ of eq. (Fourier_av2) by a plain Python loop."""
    rhs, _ = model.compiled()
    mod = model.modulus_vector()
    x = np.array(x0, dtype=float)
    nxt = np.empty_like(x)
    acc = 0j
    for t in range(n_iter + 1):
        acc += x[observable] * np.exp(-1j * omega * t)
        rhs(x, params, nxt)
        x = np.where(mod > 0, np.mod(nxt, np.where(mod > 0, mod, 1.0)), nxt)
    return np.mod(np.angle(acc), 2 * np.pi)
