"""Floquet multipliers of a cycle: closed form on the radial clock, scipy's variational
integration on Van der Pol, and the cycle command's result file and summary."""

from __future__ import annotations

import h5py
import numpy as np
from scipy.integrate import solve_ivp
from typer.testing import CliRunner

from fractaliso_cli.analysis.floquet import floquet, floquet_of
from fractaliso_cli.cli import app
from fractaliso_cli.integrate.api import Integrator
from fractaliso_cli.models import get_model

from .test_circle_isostable import skew_map

TIGHT = Integrator("DOP853", 1e-12, 1e-14)


def test_radial_clock_multipliers_are_one_and_exp_minus_two_period():
    """r' = r(1 - r²), θ' = ω: the radial direction decays at rate 2 on r = 1, so the
    multipliers are 1 and e^{-2 T0}, T0 = 2π/ω, and the exponents 0 and -2."""
    m = get_model("radial_clock")
    for omega in (1.0, 2.5):
        period = 2 * np.pi / omega
        fl = floquet(m, np.array([omega]), np.array([np.cos(0.3), np.sin(0.3)]), period, TIGHT)
        assert fl.trivial_error < 1e-10
        np.testing.assert_allclose(fl.multipliers[1].real, np.exp(-2 * period), rtol=1e-9)
        assert abs(fl.multipliers[1].imag) < 1e-14
        np.testing.assert_allclose(fl.exponents.real, [0.0, -2.0], atol=1e-9)
        assert fl.stable


def _scipy_monodromy(model, params, point, period):
    n = model.dim
    rhs, jac = model.compiled()
    dx, J = np.empty(n), np.empty((n, n))

    def f(t, u):
        rhs(u[:n], params, dx)
        jac(u[:n], params, J)
        return np.concatenate([dx, (J @ u[n:].reshape(n, n)).ravel()])

    u0 = np.concatenate([point, np.eye(n).ravel()])
    sol = solve_ivp(f, (0.0, period), u0, method="DOP853", rtol=1e-12, atol=1e-14)
    return sol.y[n:, -1].reshape(n, n)


def test_van_der_pol_multipliers_match_scipy():
    """The cycle's own point and period (the cycle command's), against scipy's DOP853 on the
    variational system at rtol 1e-12; the nontrivial multiplier also equals
    exp(∫ div F dt) / 1 (Liouville: the product of the multipliers is exp(∮ tr J))."""
    from fractaliso_cli.analysis.cycle import ode_cycle

    m = get_model("vdp")
    p = m.parameter_vector()
    cyc = ode_cycle(m, p, np.array(m.reference.point), period_guess=2 * np.pi / 0.943,
                    observable=1, integrator=Integrator("DOP853", 1e-11, 1e-12),
                    with_floquet=True)
    fl = cyc.floquet
    ref = floquet_of(_scipy_monodromy(m, p, cyc.point, cyc.period), cyc.period)
    assert fl.trivial_error < 1e-7
    np.testing.assert_allclose(fl.multipliers[1].real, ref.multipliers[1].real, rtol=1e-7)
    # Liouville: μ0 μ1 = exp(∫_0^T0 tr J(γ(t)) dt), tr J = μ(1 − x²) − 0 for Van der Pol
    x = cyc.points[:, 0]
    trace_integral = np.mean(p[0] * (1.0 - x * x)) * cyc.period  # uniform in phase = in time
    np.testing.assert_allclose(np.prod(fl.multipliers).real, np.exp(trace_integral), rtol=1e-6)
    assert fl.stable and 0.0 < fl.multipliers[1].real < 1.0


def test_cycle_command_stores_and_prints_the_multipliers(tmp_path):
    cfg = tmp_path / "rc.toml"
    cfg.write_text('name = "rc"\n[model]\nname = "radial_clock"\n')
    r = CliRunner().invoke(app, ["cycle", str(cfg), "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    assert "Floquet multipliers (stable cycle" in r.output
    with h5py.File(tmp_path / "rc.cycle.h5", "r") as f:
        mu = f["floquet_multipliers"][()]
        lam = f["floquet_exponents"][()]
        assert mu.dtype.kind == "c" and mu.shape == (2,)
        np.testing.assert_allclose(mu.real, [1.0, np.exp(-4 * np.pi)], atol=1e-9)
        np.testing.assert_allclose(lam.real, [0.0, -2.0], atol=1e-8)
        assert f.attrs["floquet_stable"] == 1


def test_a_sweep_names_where_the_cycle_changes_stability():
    from fractaliso_cli.commands.sweep import stability_changes
    from fractaliso_cli.results.sweep import SweepResult

    values = np.array([0.1, 0.2, 0.3, 0.4])
    res = SweepResult("cycle", "a", "m", values,
                      {"period": np.ones(4), "omega0": np.ones(4),
                       "floquet_modulus": np.array([0.5, 0.9, 1.2, np.nan])}, np.zeros(4))
    assert stability_changes(res) == [(0.2, 0.3, "loses")]


def test_the_cycle_sweep_figure_draws_the_floquet_modulus(tmp_path):
    from fractaliso_cli.plots.figure import save
    from fractaliso_cli.plots.sweep import plot_sweep
    from fractaliso_cli.results.sweep import SweepResult

    values = np.array([0.1, 0.2, 0.3, 0.4])
    data = {"period": np.ones(4), "omega0": np.ones(4),
            "floquet_modulus": np.array([0.5, 0.9, 1.2, np.nan])}
    fig = plot_sweep(SweepResult("cycle", "a", "m", values, data, np.zeros(4)))
    panel = fig.axes[2]
    assert panel.get_yscale() == "log" and "Floquet" in panel.get_ylabel()
    np.testing.assert_array_equal(panel.lines[0].get_ydata(), data["floquet_modulus"])
    assert list(panel.lines[1].get_ydata()) == [1.0, 1.0]  # the stability boundary
    save(fig, tmp_path / "s.png")
    assert (tmp_path / "s.png").stat().st_size > 1000
    without = dict(data, floquet_modulus=np.full(4, np.nan))  # maps: no multipliers
    assert len(plot_sweep(SweepResult("cycle", "a", "m", values, without,
                                      np.zeros(4))).axes) == 2


# A map's invariant circle: multipliers per iteration from the Lyapunov exponents.


def test_a_conjugated_skew_map_has_its_normal_multiplier_and_a_neutral_tangent(tmp_path):
    """x' = g (x − h(y)) + h(y'), y' = y + Ω + b sin 2πy with h(y) = 0.3 + c cos 2πy: in
    u = x − h(y) the map is u' = g u over a circle diffeomorphism conjugate to a rotation, so
    the circle x = h(y) has the normal multiplier g exactly (its sign: that of det J) and the
    tangent one 1 (a circle map conjugate to an irrational rotation has exponent 0)."""
    for g in (0.5, -0.5):
        cfg = tmp_path / f"skew{g}.toml"
        cfg.write_text(skew_map("skew", g=g))
        r = CliRunner().invoke(app, ["cycle", str(cfg), "--out", str(tmp_path)])
        assert r.exit_code == 0, r.output
        assert "multipliers per iteration (Lyapunov; stable circle" in r.output
        with h5py.File(tmp_path / "skew.cycle.h5", "r") as f:
            mu = f["floquet_multipliers"][()]
            assert "monodromy" not in f
            assert f.attrs["floquet_trivial_error"] < 1e-12
        np.testing.assert_allclose(mu.real, [1.0, g], atol=1e-12)
        assert np.all(mu.imag == 0.0)


def test_the_linear_circle_map_has_multiplier_gamma():
    """Fig. 1(b)'s map x' = γ(x − ν0) + ν0, y' = y + x: J = [[γ, 0], [1, 1]] on x = ν0, so the
    multipliers are exactly 1 and γ."""
    from fractaliso_cli.analysis.cycle import map_circle

    m = get_model("fig1b_map")
    p = m.parameter_vector()
    cyc = map_circle(m, p, np.array(m.reference.point), observable=1, angle_variable=1,
                     n_transient=1000, n_average=100_000, with_floquet=True)
    np.testing.assert_allclose(cyc.floquet.multipliers.real, [1.0, p[1]], rtol=1e-13)
    assert cyc.floquet.stable and cyc.floquet.monodromy is None


def test_the_mezic_map_multipliers_multiply_to_the_average_jacobian_determinant():
    """The sum of the Lyapunov exponents is ⟨log |det J|⟩ along the orbit (det of the product
    is the product of dets), here from the map's Jacobian written out again with numpy; the
    tangent exponent is 0 on the circle."""
    from fractaliso_cli.analysis.cycle import birkhoff_weights, map_circle
    from fractaliso_cli.integrate import api

    m = get_model("mezic_map")
    p = m.parameter_vector()
    a, gamma = p
    cyc = map_circle(m, p, np.array(m.reference.point), observable=1, angle_variable=1,
                     with_floquet=True)
    fl = cyc.floquet
    assert fl.trivial_error < 1e-12
    y = api.map_orbit(m, cyc.point, p, 20_000)[:, 1]
    s, c = np.sin(2 * np.pi * y), np.cos(2 * np.pi * y)
    det = (1 - gamma) * (1 + 2 * np.pi * a * c) - 4 * np.pi * a * s * c
    np.testing.assert_allclose(np.sum(fl.exponents.real),
                               birkhoff_weights(len(y)) @ np.log(np.abs(det)), atol=1e-13)
    assert fl.stable and 0.9 < fl.multipliers[1].real < 0.95
