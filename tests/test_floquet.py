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
