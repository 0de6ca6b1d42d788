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


def vdp_period(mu, x0) -> float:
    """The period of the Van der Pol cycle through x0: its first return to x = x0[0] going
    the same way (scipy DOP853, rtol 1e-12)."""
    def f(t, u):
        return [u[1], mu * (1 - u[0] ** 2) * u[1] - u[0]]

    def back(t, u):
        return u[0] - x0[0]

    back.direction = 1.0 if f(0, x0)[0] > 0 else -1.0
    probe = solve_ivp(f, (0.0, 20.0), x0, method="DOP853", rtol=1e-12, atol=1e-12,
                      events=back)
    t_ret = probe.t_events[0]
    return float(t_ret[t_ret > 1.0][0])


def vdp_adjoint(mu, x0, period, times, periods=8) -> tuple[np.ndarray, np.ndarray]:
    """(x, Z) at ``times`` (m,) on the Van der Pol cycle through x0 of ``period``: Z = ∇Θ by the
    adjoint equation Z' = −J(x)ᵀ Z integrated backward over ``periods`` periods (scipy DOP853,
    rtol 1e-12), normalised by Z · F = 2π / period; each (m, 2)."""
    def f(t, u):
        return [u[1], mu * (1 - u[0] ** 2) * u[1] - u[0]]

    cyc = solve_ivp(f, (0.0, period), x0, method="DOP853", rtol=1e-12, atol=1e-14,
                    dense_output=True)

    def x_at(t):
        return cyc.sol(np.mod(t, period))

    def adj(t, z):
        x, y = x_at(t)
        j = np.array([[0.0, 1.0], [-2 * mu * x * y - 1.0, mu * (1 - x * x)]])
        return -j.T @ z

    sol = solve_ivp(adj, (periods * period, 0.0), [1.0, 0.0], method="DOP853", rtol=1e-12,
                    atol=1e-14, dense_output=True)
    t = np.asarray(times, dtype=float)
    z, x = sol.sol(t), x_at(t)
    fx = np.array([x[1], mu * (1 - x[0] ** 2) * x[1] - x[0]])
    return x.T, (z * (2 * np.pi / period / np.sum(z * fx, axis=0))).T
