"""Observables as expressions, complex allowed: compiled into the kernels, checked against
independent references (a NumPy iteration of the map, scipy's solve_ivp for an ODE)."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fractaliso_cli.integrate import api
from fractaliso_cli.integrate.api import Integrator
from fractaliso_cli.models import get_model
from fractaliso_cli.models.observable import observable_of
from fractaliso_cli.models.user import UserModelError

TWO_PI = 2.0 * math.pi


def _mezic_orbit(x0, a, gamma, n):
    """The map of Sec. III.B iterated in NumPy, y reduced mod 1 (independent of the kernels)."""
    x, y = np.array(x0[:, 0]), np.array(x0[:, 1])
    out = [(x.copy(), y.copy())]
    for _ in range(n):
        s = np.sin(TWO_PI * y)
        x, y = (1.0 - gamma) * x + a * s * s, x + y + a * s
        y = y - np.floor(y)
        out.append((x.copy(), y.copy()))
    return out


def test_map_complex_observable_matches_numpy_sum():
    m = get_model("mezic_map")
    p = m.parameter_vector()
    x0 = np.column_stack([np.full(7, 2.0), np.linspace(0.0, 1.0, 7, endpoint=False)])
    n = 300
    g = observable_of(m, "exp(2j*pi*y)")
    got = api.map_fourier_averages(m, x0, p, omega=m.omega0_paper, observable=g, n_iter=n)
    orbit = _mezic_orbit(x0, *p, n)
    ref = sum(np.exp(2j * np.pi * y) * np.exp(-1j * m.omega0_paper * t)
              for t, (_, y) in enumerate(orbit)) / (n + 1)
    np.testing.assert_allclose(got.average, ref, rtol=1e-10, atol=1e-12)


def test_pair_and_complex_string_agree():
    m = get_model("mezic_map")
    p = m.parameter_vector()
    x0 = np.column_stack([np.full(5, 10.0), np.linspace(0.0, 1.0, 5, endpoint=False)])
    one = api.map_fourier_averages(m, x0, p, omega=m.omega0_paper, n_iter=500,
                                   observable=observable_of(m, "exp(2j*pi*y)"))
    two = api.map_fourier_averages(m, x0, p, omega=m.omega0_paper, n_iter=500,
                                   observable=observable_of(m, ["cos(2*pi*y)", "sin(2*pi*y)"]))
    np.testing.assert_allclose(one.average, two.average, rtol=1e-14, atol=0)


def test_real_expression_is_bitwise_the_variable():
    """g = x + 0 through the expression path gives the variable path's bits (same sums)."""
    m = get_model("vdp")
    p = m.parameter_vector()
    x0 = np.array([[0.5, 0.1], [3.0, -2.0], [-1.0, 1.5]])
    integ = Integrator("DOP853", 1e-9)
    kw = dict(omega=m.omega0_paper, t_end=30.0, t_window=0.0, integrator=integ, lanes=1)
    expr = api.ode_fourier_averages(m, x0, p, observable=observable_of(m, "x + 0.0"), **kw)
    var = api.ode_fourier_averages(m, x0, p, observable=m.index("x"), **kw)
    assert np.array_equal(expr.average, var.average)
    assert np.array_equal(expr.nfev, var.nfev)


def test_ode_complex_observable_matches_solve_ivp():
    """∫ (x + i y) e^{-iωt} dt for Van der Pol against solve_ivp (DOP853, rtol 1e-12)."""
    m = get_model("vdp")
    p = m.parameter_vector()
    mu = float(p[0])
    omega = m.omega0_paper
    x0 = np.array([[0.5, 0.1], [2.5, -1.0]])
    T = 20.0
    got = api.ode_fourier_averages(m, x0, p, omega=omega, t_end=T, t_window=0.0,
                                   observable=observable_of(m, ["x", "y"]),
                                   integrator=Integrator("DOP853", 1e-11), lanes=8)
    assert got.lanes == 1  # an expression observable runs on the scalar kernels

    def f(t, u):
        x, y, _, _ = u
        w = (x + 1j * y) * np.exp(-1j * omega * t)
        return [y, mu * (1 - x * x) * y - x, w.real, w.imag]

    for row, avg in zip(x0, got.average):
        sol = solve_ivp(f, (0.0, T), [*row, 0.0, 0.0], method="DOP853", rtol=1e-12,
                        atol=1e-12)
        ref = (sol.y[2, -1] + 1j * sol.y[3, -1]) / T
        assert abs(avg - ref) < 1e-9 * max(1.0, abs(ref))


def test_lanes_fall_back_to_scalar_for_expressions():
    m = get_model("lorenz")
    p = m.parameter_vector()
    x0 = np.random.default_rng(3).normal(0.0, 5.0, size=(9, 3)) + [0.0, 0.0, 25.0]
    g = observable_of(m, "exp(1j*x/10)")
    kw = dict(omega=m.omega0_paper, t_end=5.0, t_window=0.0,
              integrator=Integrator("DOP853", 1e-9), observable=g)
    a = api.ode_fourier_averages(m, x0, p, lanes=8, **kw)
    b = api.ode_fourier_averages(m, x0, p, lanes=1, **kw)
    assert a.lanes == b.lanes == 1
    assert np.array_equal(a.average, b.average)


def test_observable_survives_pickling():
    """A worker process gets the observable by pickle and loads its module from the text."""
    m = get_model("vdp")
    g = observable_of(m, "x*x - y")
    h = pickle.loads(pickle.dumps(g))
    assert h == g and h.source == g.source and h.is_complex is False


@pytest.mark.parametrize("spec, words", [
    ("exp(2j*pi*q)", "unknown name"),
    (["cos(y)"], "two expressions"),
    ("y[0]", "not allowed"),
])
def test_bad_observables_name_the_field(spec, words):
    m = get_model("mezic_map")
    with pytest.raises(UserModelError) as info:
        observable_of(m, spec, "phase.observable")
    assert info.value.field.startswith("phase.observable")
    assert words in info.value.message


def test_imaginary_literal_refused_in_equations():
    from fractaliso_cli.models.user import user_model

    with pytest.raises(UserModelError, match="only in an observable"):
        user_model({"name": "cplx", "kind": "ode", "variables": ["x"],
                    "equations": {"x": "-x + 1j"}, "start": [1.0]})
