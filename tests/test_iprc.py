"""The infinitesimal PRC Z(θ) = ∇Θ on the cycle (prc.kind = "infinitesimal"): the Stuart–Landau
closed form, Van der Pol against an independent scipy adjoint, the finite PRC's O(|e|)
approach to Z · ê, the command end to end, and its bad input."""

import math
import textwrap

import h5py
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from typer.testing import CliRunner

import fractaliso_cli as fi
from fractaliso_cli.cli import app
from fractaliso_cli.config import validate_config
from fractaliso_cli.experiments import prc

from .closed_forms import MU, OMEGA, B, number_after, stuart_landau
from .naive import vdp_adjoint, vdp_period

runner = CliRunner()
TWO_PI = 2 * math.pi

# On r = √μ the phase is Θ = arg z − b ln(r/√μ) + const, so ∇Θ = (−y − b x, x − b y) / r²
# there, and ω0 = ω − bμ.
STUART_LANDAU = stuart_landau("t_iprc_sl") + '[prc]\nkind = "infinitesimal"\npoints = 96\n'


def test_stuart_landau_matches_the_closed_form_end_to_end(tmp_path):
    cfg = tmp_path / "sl.toml"
    cfg.write_text(textwrap.dedent(STUART_LANDAU))
    out = tmp_path / "out"
    r = runner.invoke(app, ["prc", str(cfg), "--out", str(out), "--no-progress"])
    assert r.exit_code == 0, r.output
    path = out / "t_iprc_sl.prc.h5"
    with h5py.File(path) as f:
        theta, states = f["theta"][()], f["states"][()]
        za, zb = f["iprc_adjoint"][()], f["iprc_gradient"][()]
        a = dict(f.attrs)
    assert theta.shape == (96,) and states.shape == za.shape == zb.shape == (96, 2)
    np.testing.assert_allclose(theta, TWO_PI * np.arange(96) / 96, rtol=0, atol=1e-15)
    x, y = states.T
    r2 = x * x + y * y
    np.testing.assert_allclose(r2, MU, rtol=0, atol=1e-9)  # the cycle r = √μ
    exact = np.column_stack([(-y - B * x) / r2, (x - B * y) / r2])
    assert np.abs(za - exact).max() <= 1e-8, np.abs(za - exact).max()
    assert np.abs(zb - exact).max() <= 1e-8, np.abs(zb - exact).max()
    assert a["omega0"] == pytest.approx(OMEGA - B * MU, rel=1e-10)
    # the figures the summary prints, and the file's, against the datasets and the closed form
    assert a["max_difference"] == pytest.approx(np.abs(za - zb).max(), rel=1e-12)
    assert number_after(r.output, "max |Z_adjoint - Z_gradient| =") == pytest.approx(
        a["max_difference"], rel=0.01)
    assert number_after(r.output, "(omega0 =") == pytest.approx(OMEGA - B * MU, rel=1e-9)
    assert number_after(r.output, "cycle period") == pytest.approx(TWO_PI / (OMEGA - B * MU),
                                                              rel=1e-9)
    correction = number_after(r.output, "|omega0 / (Z . F) - 1| =")
    assert correction == pytest.approx(a["adjoint_correction"], rel=0.01) and correction < 1e-8
    assert "96/96 phases" in r.output
    assert (out / "t_iprc_sl.prc.png").stat().st_size > 1000

    # `fractaliso plot` redraws it; the Python API reads it back with units and long names
    png = tmp_path / "again.png"
    r = runner.invoke(app, ["plot", str(path), "-o", str(png)])
    assert r.exit_code == 0, r.output
    assert png.stat().st_size > 1000
    ds = fi.prc(cfg, out=out)
    assert ds.iprc_adjoint.dims == ("theta", "variable")
    assert ds.iprc_adjoint.attrs["units"] == "rad / model units"
    assert "adjoint" in ds.iprc_adjoint.attrs["long_name"]
    assert "Fourier average" in ds.iprc_gradient.attrs["long_name"]
    assert ds.theta.attrs["units"] == "rad"
    np.testing.assert_array_equal(ds.iprc_gradient.values, zb)


def test_an_expression_observable_gives_the_same_gradient_in_closed_form(tmp_path):
    """Any g with a first harmonic gives the same isochrons, so ∇Θ does not depend on it: with
    the complex expression g = x³ + iy (its derivatives by sympy, averaged against Φ) both the
    infinitesimal PRC and the phase-gradient field equal the Stuart–Landau closed form
    ∇Θ = (−y − b x, x − b y) / r², on the cycle and off it."""
    text = stuart_landau("t_iprc_expr") + 'observable = "x**3 + 1j*y"\n'
    cfg = tmp_path / "sl.toml"
    cfg.write_text(text + '[prc]\nkind = "infinitesimal"\npoints = 32\n')
    ds = fi.prc(cfg, out=tmp_path, progress=False)
    x, y = ds.states.values.T
    r2 = x * x + y * y
    exact = np.column_stack([(-y - B * x) / r2, (x - B * y) / r2])
    assert np.abs(ds.iprc_adjoint.values - exact).max() <= 1e-8
    assert np.abs(ds.iprc_gradient.values - exact).max() <= 1e-8

    grid = {"axes": {"x": {"start": 0.4, "stop": 1.6, "num": 3},
                     "y": {"start": -0.8, "stop": 0.9, "num": 2}}}
    cfg.write_text(text.replace("[phase]\n", "[phase]\ngradient = true\n"))
    field = fi.phase(cfg, out=tmp_path, workers=1, progress=False, grid=grid)
    xx, yy = np.meshgrid(field.x.values, field.y.values, indexing="xy")
    r2 = xx * xx + yy * yy
    exact = np.stack([(-yy - B * xx) / r2, (xx - B * yy) / r2], axis=-1)
    assert np.abs(field.gradient.values - exact).max() <= 1e-8


def _vdp_cycle_and_adjoint(mu, x0, n, periods=8):
    """Independent reference: the Van der Pol cycle through x0 (its period from scipy), and Z
    at t_k = k T0/n from x0 by the adjoint equation (tests/naive.py)."""
    period = vdp_period(mu, x0)
    states, z = vdp_adjoint(mu, x0, period, period * np.arange(n) / n, periods)
    return period, states, z


VDP_PHASE = {"omega0": "computed", "window": "last_period", "horizon": 60.0, "rtol": 1e-10}


def test_vdp_adjoint_matches_scipy_and_the_gradient():
    cfg = validate_config({"name": "t_iprc_vdp", "model": {"name": "vdp"}, "phase": VDP_PHASE,
                           "prc": {"kind": "infinitesimal", "points": 200}})
    res = prc.run(cfg, progress=False)
    period, states, z_ref = _vdp_cycle_and_adjoint(1.0, res.states[0], 200)
    assert res.cycle.period == pytest.approx(period, rel=1e-10)
    np.testing.assert_allclose(res.states, states, rtol=0, atol=1e-8)
    assert np.abs(z_ref).max() > 1.0
    assert np.abs(res.adjoint.z - z_ref).max() <= 1e-7, np.abs(res.adjoint.z - z_ref).max()
    assert np.abs(res.adjoint.z - res.gradient.z).max() <= 1e-6
    assert res.max_difference == pytest.approx(np.abs(res.adjoint.z - res.gradient.z).max())
    assert res.adjoint.correction < 1e-9 and res.adjoint.closure < 1e-9
    assert not res.warnings


def test_finite_prc_error_against_z_dot_e_falls_like_the_amplitude():
    amps = [2e-3, 6e-3, 2e-2]
    cfg = validate_config({"name": "t_iprc_fin", "model": {"name": "vdp"}, "phase": VDP_PHASE,
                           "prc": {"direction": "x", "amplitude": amps, "points": 64,
                                   "check_points": 4}})
    res = prc.run(cfg, workers=2, progress=False)
    _, _, z_ref = _vdp_cycle_and_adjoint(1.0, res.full.states[0], 64)
    z_e = z_ref[:, 0]  # Z · ê, ê along x
    errors = [np.abs(res.full.z[k] / a - z_e).max() for k, a in enumerate(amps)]
    slope = np.polyfit(np.log(amps), np.log(errors), 1)[0]
    assert abs(slope - 1.0) <= 0.1, (slope, errors)



def test_the_finite_prc_approach_matches_the_stuart_landau_closed_form(tmp_path):
    """With a direction, Z_e/|e| at each amplitude: Θ = arg z − b ln r is known everywhere, so
    each scaled finite PRC and its error against Z · ê are known in closed form."""
    amps = [1e-3, 1e-2, 1e-1]
    cfg = tmp_path / "sl.toml"
    cfg.write_text(textwrap.dedent(STUART_LANDAU) + f'direction = "x"\namplitude = {amps}\n')
    out = tmp_path / "out"
    r = runner.invoke(app, ["prc", str(cfg), "--out", str(out), "--no-progress"])
    assert r.exit_code == 0, r.output
    with h5py.File(out / "t_iprc_sl.prc.h5") as f:
        scaled, errors, states = f["finite_scaled"][()], f["finite_errors"][()], f["states"][()]
        za, order = f["iprc_adjoint"][()], float(f.attrs["finite_order"])
        np.testing.assert_array_equal(f["amplitude"][()], amps)

    def theta(x, y):
        return np.arctan2(y, x) - B * 0.5 * np.log((x * x + y * y) / MU)

    x, y = states.T
    for k, a in enumerate(amps):
        exact = np.angle(np.exp(1j * (theta(x + a, y) - theta(x, y)))) / a
        assert np.abs(scaled[k] - exact).max() <= 1e-9 / a, (a, np.abs(scaled[k] - exact).max())
        assert errors[k] == pytest.approx(np.abs(exact - za[:, 0]).max(), rel=1e-4, abs=1e-8)
    assert order == pytest.approx(1.0, abs=0.05)
    assert "order of the approach" in r.output
    png = tmp_path / "again.png"
    r = runner.invoke(app, ["plot", str(out / "t_iprc_sl.prc.h5"), "-o", str(png)])
    assert r.exit_code == 0 and png.stat().st_size > 1000, r.output


BAD = {
    "map": ('[model]\nname = "mezic_map"\n[prc]\nkind = "infinitesimal"\npoints = 32\n',
            "prc.kind", "map"),
    "no cycle": ('[model]\nname = "t_decay"\nkind = "ode"\nvariables = ["x", "y"]\n'
                 '[model.equations]\nx = "-x"\ny = "-y"\n'
                 '[prc]\nkind = "infinitesimal"\npoints = 32\n', "cycle.start", "cycle"),
    "expression": ('[model]\nname = "vdp"\n[phase]\nobservable = "x / 0 + y"\n'
                   '[prc]\nkind = "infinitesimal"\npoints = 32\n', "phase.observable",
                   "divides by zero"),
    "finite without direction": ('[model]\nname = "vdp"\n[prc]\npoints = 32\n',
                                 "prc.direction", "direction"),
    "one amplitude to approach": ('[model]\nname = "vdp"\n[prc]\nkind = "infinitesimal"\n'
                                  'points = 32\ndirection = "x"\n', "prc.amplitude",
                                  "at least two"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_infinitesimal_input_exits_2_naming_the_field(case, tmp_path):
    text, field, words = BAD[case]
    cfg = tmp_path / "bad.toml"
    cfg.write_text(f'name = "t_bad"\n{text}')
    r = runner.invoke(app, ["prc", str(cfg), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2, r.output
    assert field in r.output and words in r.output, r.output
    assert "Traceback" not in r.output
    assert not (tmp_path / "o").exists()


def test_a_full_window_biases_the_gradient_by_order_one_over_t():
    """Over [0, T] the non-trivial Floquet part of Φ adds O(1/T) to ∇A / A: the difference
    halves when T doubles, and the run warns."""
    diffs = []
    for horizon in (30.0, 60.0):
        cfg = validate_config({"name": "t_iprc_full", "model": {"name": "vdp"},
                               "phase": {**VDP_PHASE, "window": "full", "horizon": horizon},
                               "prc": {"kind": "infinitesimal", "points": 64}})
        res = prc.run(cfg, progress=False)
        assert any("O(1/T)" in w for w in res.warnings)
        diffs.append(res.max_difference)
    assert 0.01 < diffs[1] < 0.1
    assert 1.7 < diffs[0] / diffs[1] < 2.3, diffs


def test_a_short_horizon_is_warned_with_the_floquet_factor_left():
    """With the last-period window the gradient's error is the slowest Floquet mode left at
    T − T0: |μ_2|^((T − T0)/T0), μ_2 = exp(∫ div F dt) over a period for a planar cycle
    (Liouville; the trivial multiplier is 1)."""
    horizon = 12.0
    cfg = validate_config({"name": "t_iprc_short", "model": {"name": "vdp"},
                           "phase": {**VDP_PHASE, "horizon": horizon},
                           "prc": {"kind": "infinitesimal", "points": 64}})
    res = prc.run(cfg, progress=False)
    period, _, _ = _vdp_cycle_and_adjoint(1.0, res.states[0], 4, periods=1)
    div = solve_ivp(lambda t, u: [u[1], (1 - u[0] ** 2) * u[1] - u[0], 1 - u[0] ** 2],
                    (0.0, period), [*res.states[0], 0.0], method="DOP853", rtol=1e-12,
                    atol=1e-14).y[2, -1]
    mu2 = math.exp(div)
    factor = mu2 ** ((horizon - period) / period)
    (warning,) = res.warnings
    assert number_after(warning, "|mu_2| =") == pytest.approx(mu2, rel=1e-5)
    assert number_after(warning, "|mu_2|^((T - T0)/T0) =") == pytest.approx(factor, rel=1e-3)
    assert res.transient == pytest.approx(factor, rel=1e-6)
    scale = np.abs(res.adjoint.z).max()
    assert 0.01 * factor < res.max_difference / scale < factor
