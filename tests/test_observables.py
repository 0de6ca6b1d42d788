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
from fractaliso_cli.integrate.lanes import host_lanes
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
    assert got.lanes == 8  # an expression observable runs on the lane kernels too

    def f(t, u):
        x, y, _, _ = u
        w = (x + 1j * y) * np.exp(-1j * omega * t)
        return [y, mu * (1 - x * x) * y - x, w.real, w.imag]

    for row, avg in zip(x0, got.average):
        sol = solve_ivp(f, (0.0, T), [*row, 0.0, 0.0], method="DOP853", rtol=1e-12,
                        atol=1e-12)
        ref = (sol.y[2, -1] + 1j * sol.y[3, -1]) / T
        assert abs(avg - ref) < 1e-9 * max(1.0, abs(ref))


def test_lanes_match_scalar_for_expressions():
    """Lane kernels call the observable's compiled function on each lane: the fixed horizon
    (with a trajectory that escapes among ones that run to the end), its continuation and the
    adaptive horizon give the scalar kernels' bits for a complex and a real expression."""
    m = get_model("vdp")
    p = m.parameter_vector()
    rng = np.random.default_rng(3)
    x0 = np.vstack([rng.normal(0.0, 2.0, size=(9, 2)), [[40.0, 40.0]]])
    integ = Integrator("DOP853", 1e-9)
    for text in ("exp(1j*x/3)", "x*x - y"):
        g = observable_of(m, text)
        kw = dict(omega=m.omega0_paper, t_end=15.0, t_window=5.0, integrator=integ,
                  observable=g, radius=30.0)
        a = api.ode_fourier_averages(m, x0, p, lanes=4, **kw)
        b = api.ode_fourier_averages(m, x0, p, lanes=1, **kw)
        assert (a.lanes, b.lanes) == (4, 1)
        assert list(b.status).count(1) == 1  # the point outside the radius escaped
        for f in ("average", "status", "nfev", "final_state"):
            assert np.array_equal(getattr(a, f), getattr(b, f), equal_nan=True), (text, f)
        start = api.FourierContinuation.start(x0[:9])
        kw.pop("radius")
        a = api.ode_fourier_continue(m, start, p, lanes=4, **kw)
        b = api.ode_fourier_continue(m, start, p, lanes=1, **kw)
        for f in ("acc", "state", "h", "nfev"):
            assert np.array_equal(getattr(a, f), getattr(b, f), equal_nan=True), (text, f)
        kw = dict(omega=m.omega0_paper, t_min=0.0, t_max=40.0, tol=1e-4, settle=2,
                  integrator=integ, observable=g)
        a = api.ode_adaptive_averages(m, x0[:9], p, lanes=4, **kw)
        b = api.ode_adaptive_averages(m, x0[:9], p, lanes=1, **kw)
        for f in ("average", "status", "nfev", "horizon", "converged"):
            assert np.array_equal(getattr(a, f), getattr(b, f), equal_nan=True), (text, f)


def test_several_observables_in_one_integration_equal_each_one_alone():
    """An observable of several values (the gradient's n + 1) is accumulated on the steps of
    one integration: each value's average has the bits of that value integrated alone as a
    complex observable (the steps follow the state only, the quadrature does the same
    operations), on 1, 4 and 8 lanes, a trajectory that escapes included; other kernels
    refuse it."""
    from fractaliso_cli.models.observable import compiled_observable, compiled_observables

    m = get_model("vdp")
    p = m.parameter_vector()
    rng = np.random.default_rng(5)
    x0 = np.vstack([rng.normal(0.0, 2.0, size=(11, 2)), [[40.0, 40.0]]])
    # numba source as the expression lowering writes it
    parts = [("x", "0.0"), observable_of(m, "x*y + 1j*sin(y)").parts,
             observable_of(m, "exp(1j*x/3)").parts]
    several = compiled_observables(m, "three", parts)
    assert several.count == 3
    # a large ω makes some steps take the direct sums (|ω h| > 0.3)
    kw = dict(omega=3.0, t_end=12.0, t_window=4.0, integrator=Integrator("DOP853", 1e-9),
              radius=30.0)
    runs = {lanes: api.ode_fourier_averages(m, x0, p, observable=several, lanes=lanes, **kw)
            for lanes in (1, 4, 8)}
    assert runs[1].average.shape == (12, 3) and list(runs[1].status).count(1) == 1
    for lanes in (4, 8):
        for f in ("average", "status", "nfev", "final_state"):
            assert np.array_equal(getattr(runs[lanes], f), getattr(runs[1], f),
                                  equal_nan=True), (lanes, f)
    for j, pair in enumerate(parts):
        alone = api.ode_fourier_averages(
            m, x0, p, observable=compiled_observable(m, f"part {j}", pair, is_complex=True),
            lanes=8, **kw)
        assert np.array_equal(runs[8].average[:, j], alone.average, equal_nan=True), j
        assert np.array_equal(runs[8].nfev, alone.nfev)
    with pytest.raises(ValueError, match="only for ode_fourier_averages"):
        api.ode_adaptive_averages(m, x0[:3], p, omega=1.0, t_min=0.0, t_max=10.0, tol=1e-4,
                                  settle=2, integrator=Integrator("DOP853", 1e-9),
                                  observable=several)


def test_real_values_in_one_integration_equal_each_one_alone_as_real():
    """Several real values take the real quadrature: each value's average has the bits of
    that value integrated alone as a real observable (its Im not computed)."""
    from fractaliso_cli.models.observable import compiled_observables

    m = get_model("vdp")
    p = m.parameter_vector()
    x0 = np.random.default_rng(6).normal(0.0, 2.0, size=(9, 2))
    texts = ["x*y", "sin(y) + x"]
    several = compiled_observables(m, "two", [(observable_of(m, t).parts[0], "0.0")
                                              for t in texts])
    assert several.count == 2 and not several.is_complex
    kw = dict(omega=3.0, t_end=12.0, t_window=4.0, integrator=Integrator("DOP853", 1e-9))
    runs = {lanes: api.ode_fourier_averages(m, x0, p, observable=several, lanes=lanes, **kw)
            for lanes in (1, 8)}
    assert np.array_equal(runs[1].average, runs[8].average)
    for j, text in enumerate(texts):
        alone = api.ode_fourier_averages(m, x0, p, observable=observable_of(m, text), lanes=8,
                                         **kw)
        assert not observable_of(m, text).is_complex
        assert np.array_equal(runs[8].average[:, j], alone.average), j


def test_map_lanes_match_scalar_for_expressions():
    m = get_model("mezic_map")
    p = m.parameter_vector()
    x0 = np.column_stack([np.linspace(-3.0, 3.0, 11), np.linspace(0.0, 1.0, 11)])
    for text in ("exp(2j*pi*y)", "x + y*y"):
        kw = dict(omega=m.omega0_paper, n_iter=300, n_window=10,
                  observable=observable_of(m, text))
        a = api.map_fourier_averages(m, x0, p, lanes=8, **kw)
        b = api.map_fourier_averages(m, x0, p, lanes=1, **kw)
        assert (a.lanes, b.lanes) == (8, 1)
        assert np.array_equal(a.average, b.average) and np.array_equal(a.status, b.status)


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


def test_resolvable_epsilon_at_x_1000():
    from fractaliso_cli.analysis.sensitivity import resolvable_epsilon

    assert resolvable_epsilon(np.array([[1000.0, 0.5]])) == pytest.approx(
        1e3 * np.spacing(1000.0))
    assert 1.1e-10 < resolvable_epsilon(np.array([[1000.0, 0.9]])) < 1.2e-10
    assert resolvable_epsilon(np.array([[np.nan, np.inf]])) == 0.0


def _synthetic(eps, n=400, seed=0):
    """Phases whose differences grow like ε (slope 1) above 1e-9 and sit on a floor below."""
    rng = np.random.default_rng(seed)
    center = rng.uniform(0.0, 1.0, n)
    d = np.maximum(eps, 1e-9)[None, :] * rng.uniform(0.5, 1.5, (n, len(eps)))
    return center, center[:, None] - d, center[:, None] + d


def test_unresolved_epsilon_stays_out_of_automatic_fits():
    from fractaliso_cli.analysis.sensitivity import estimate_sensitivity

    eps = np.logspace(-11, -5, 13)
    center, minus, plus = _synthetic(eps)
    free = estimate_sensitivity(center, minus, plus, eps, n_boot=0)
    kept = estimate_sensitivity(center, minus, plus, eps, n_boot=0, resolvable=2e-9)
    assert kept.fit.eps_range[0] >= 2e-9
    assert kept.fit.slope == pytest.approx(1.0, abs=0.02)
    assert any("double precision" in w for w in kept.fit.warnings)
    assert kept.resolvable == 2e-9 and free.resolvable == 0.0
    fixed = estimate_sensitivity(center, minus, plus, eps, n_boot=0, fit_range=(1e-11, 1e-5),
                                 resolvable=2e-9)
    assert any("are in the fit" in w for w in fixed.fit.warnings)


def test_psc_file_records_observable_and_resolution(tmp_path, lanes_compiled_first):
    import h5py
    from typer.testing import CliRunner

    from fractaliso_cli.cli import app

    cfg = tmp_path / "m.toml"
    cfg.write_text(
        'name = "m1000"\n[model]\nname = "mezic_map"\n[phase]\nobservable = "exp(2j*pi*y)"\n'
        'horizon = 300\n[psc]\ndirection = "y"\n'
        'epsilon = { start = 1e-10, stop = 1e-4, num = 7 }\nfit_range = "auto"\n'
        '[psc.segment]\nvariable = "y"\nstart = 0.0\nstop = 1.0\nnum = 40\n'
        'fixed = { x = 1000.0 }\n')
    r = CliRunner().invoke(app, ["psc", str(cfg), "--out", str(tmp_path), "--no-progress"])
    assert r.exit_code == 0, r.output
    with h5py.File(tmp_path / "m1000.psc.h5") as f:
        assert f.attrs["observable"] == "exp(2j*pi*y)" and f.attrs["observable_complex"] == 1
        assert f.attrs["lanes"] == str(host_lanes())  # expressions run on the lane kernels
        assert f.attrs["epsilon_resolvable"] == pytest.approx(1e3 * np.spacing(1000.0), rel=0.01)
        assert list(f["resolved"][:]) == [0, 1, 1, 1, 1, 1, 1]
        assert f.attrs["fit_range"][0] > 1.1e-10
    again = tmp_path / "again.png"  # the redrawn figure shades the unresolved epsilon too
    r = CliRunner().invoke(app, ["plot", str(tmp_path / "m1000.psc.h5"), "-o", str(again)])
    assert r.exit_code == 0, r.output
    assert again.read_bytes() == (tmp_path / "m1000.psc.png").read_bytes()


def test_bad_observable_refused_by_the_cli(tmp_path):
    from typer.testing import CliRunner

    from fractaliso_cli.cli import app

    cfg = tmp_path / "bad.toml"
    cfg.write_text('name = "bad"\n[model]\nname = "vdp"\n[phase]\nobservable = "x + q"\n'
                   '[grid.axes]\nx = { start = -1, stop = 1, num = 3 }\n'
                   'y = { start = -1, stop = 1, num = 3 }\n')
    r = CliRunner().invoke(app, ["phase", str(cfg), "--out", str(tmp_path)])
    assert r.exit_code == 2, r.output
    assert "phase.observable" in r.output and "unknown name" in r.output
    assert "Traceback" not in r.output


def test_user_model_with_expression_observable(tmp_path):
    """A user-defined map whose model.observable is complex: x' = x/2, y' = y + w + x/10
    (mod 1) has the analytic phase Θ = 2π (y + x/5) + const (y_∞ = y + x/5 + w t)."""
    import h5py
    from typer.testing import CliRunner

    from fractaliso_cli.cli import app

    w = 0.1234
    cfg = tmp_path / "u.toml"
    cfg.write_text(
        f'name = "rot"\n[model]\nname = "my_rot"\nkind = "map"\nvariables = ["x", "y"]\n'
        f'parameters = {{ w = {w} }}\nequations = {{ x = "0.5*x", y = "y + w + 0.1*x" }}\n'
        f'moduli = {{ y = 1.0 }}\nobservable = "exp(2j*pi*y)"\nomega0 = {TWO_PI * w!r}\n'
        'start = [0.0, 0.0]\nhorizon = 2000\n[phase]\nomega0 = "paper"\n'
        '[grid.axes]\nx = { start = 0.0, stop = 1.0, num = 3 }\n'
        'y = { start = 0.0, stop = 0.9, num = 4 }\n')
    r = CliRunner().invoke(app, ["phase", str(cfg), "--out", str(tmp_path), "--no-progress"])
    assert r.exit_code == 0, r.output
    with h5py.File(tmp_path / "rot.h5") as f:
        phase = f["phase"][:]
        x, y = f["x"][:], f["y"][:]
    X, Y = np.meshgrid(x, y, indexing="ij") if phase.shape == (len(x), len(y)) else \
        np.meshgrid(x, y)
    d = np.angle(np.exp(1j * (phase - TWO_PI * (Y + X / 5))))
    assert np.max(np.abs(np.angle(np.exp(1j * (d - d.flat[0]))))) < 2e-3
