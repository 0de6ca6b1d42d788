"""The isostable coordinate of a two-dimensional map's invariant circle
(`fractaliso isostable` on a map, :mod:`fractaliso_cli.analysis.circle_isostable`), against
closed forms: maps that are u' = G(u) over a circle map conjugate to an irrational rotation,
in u = x − h(y), so that ψ is a function of u alone."""

import math

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from fractaliso_cli.analysis import circle_isostable as ci
from fractaliso_cli.analysis.floquet import jacobians
from fractaliso_cli.analysis.isostable import PeriodicInterpolant
from fractaliso_cli.cli import app

from .closed_forms import number_after

runner = CliRunner()
C = 0.05  # h(y) = 0.3 + C cos 2πy: the circle x = h(y)


def skew_map(name: str, *, g: float = 0.5, k: float = 0.0) -> str:
    """x' = h(y') + G(x − h(y)), y' = y + Ω + b sin 2πy (mod 1), with the Möbius map
    G(u) = g u / (1 + k (1 − g) u), which ψ = u / (1 + k u) conjugates to ψ' = g ψ; the grid
    avoids 1 + k u = 0."""
    return f'''name = "{name}"
[model]
name = "skew_map"
kind = "map"
variables = ["x", "y"]
parameters = {{ g = {g!r}, k = {k!r}, c = {C!r}, omega = 0.6180339887498949, b = 0.02 }}
moduli = {{ y = 1.0 }}
observable = "y"
start = [0.3, 0.1]
horizon = 100
[model.auxiliary]
yn = "y + omega + b * sin(2 * pi * y)"
u = "x - 0.3 - c * cos(2 * pi * y)"
[model.equations]
x = "0.3 + c * cos(2 * pi * yn) + g * u / (1 + k * (1 - g) * u)"
y = "yn"
[phase]
omega0 = "computed"
horizon = 2000
[grid.axes.x]
start = 0.1
stop = 0.5
num = 9
[grid.axes.y]
start = 0.0
stop = 1.0
num = 7
'''


def _run(tmp_path, name, **kw):
    cfg = tmp_path / f"{name}.toml"
    cfg.write_text(skew_map(name, **kw))
    r = runner.invoke(app, ["isostable", str(cfg), "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    with h5py.File(tmp_path / f"{name}.isostable.h5") as f:
        data = {key: f[key][()] for key in ("psi", "psi_error", "x", "y", "theta",
                                            "cycle_states", "isostable_response")}
        return r.output, data, dict(f.attrs)


def _u(d):
    return d["x"][:, None] - 0.3 - C * np.cos(2 * math.pi * d["y"][None, :])


@pytest.mark.parametrize("k", [0.0, 2.0])
def test_psi_of_a_skew_map_matches_the_closed_form(tmp_path, k):
    """ψ = u / (1 + k u) (k = 0: ψ = u), λ = log g per iteration, and w(θ) = ∇ψ on the
    circle = (1, 2πc sin 2πy), with the scale w · v = 1 for the slow vector v = (1, 0)."""
    out, d, a = _run(tmp_path, f"skew{int(k)}", k=k)
    u = _u(d)
    exact = u / (1 + k * u)
    ok = np.isfinite(d["psi"])
    assert ok.all()
    error = np.abs(d["psi"] - exact)
    assert error.max() < 1e-7, error.max()  # measured: 2.5e-8 (k = 0), 3.8e-8 (k = 2)
    assert np.all(error <= d["psi_error"])  # the estimate bounds it
    assert a["eigenvalue"] == pytest.approx(math.log(0.5), rel=1e-12)
    assert a["multiplier"] == pytest.approx(0.5, rel=1e-12)
    assert a["eigenvalue_trajectories"] == pytest.approx(math.log(0.5), rel=1e-6)
    y = d["cycle_states"][:, 1]
    np.testing.assert_allclose(d["cycle_states"][:, 0], 0.3 + C * np.cos(2 * math.pi * y),
                               rtol=0, atol=1e-12)  # γ(θ) on the circle x = h(y)
    np.testing.assert_allclose(d["isostable_response"],
                               np.column_stack([np.ones_like(y),
                                                2 * math.pi * C * np.sin(2 * math.pi * y)]),
                               rtol=0, atol=1e-9)
    assert a["closure"] < 1e-10 and a["interpolation_error"] < 1e-12
    assert "the circle's normal multiplier mu = 0.5 per iteration" in out
    assert number_after(out, "log(mu) =") == pytest.approx(math.log(0.5), rel=1e-9)
    assert "circle points: its normal exponent within" in out


def test_the_circle_series_fits_the_mezic_map_and_its_normal_exponent():
    """Fig. 5's map: the Fourier series of its circle (x and the wound y) fits an orbit to
    1e-12, its normal exponent ⟨log a⟩ equals the Lyapunov one of the cycle command, and the
    phases of a series orbit need no rounding of t ω."""
    from fractaliso_cli.analysis.cycle import map_circle
    from fractaliso_cli.integrate import api
    from fractaliso_cli.models import get_model

    m = get_model("mezic_map")
    p = m.parameter_vector()
    cyc = map_circle(m, p, np.array(m.reference.point), observable=1, angle_variable=1,
                     n_transient=1000, n_average=100_000, with_floquet=True)
    orbit = api.map_orbit(m, cyc.point, p, 20_000)
    curve = ci.circle_curve(orbit, cyc.phase_of_point, cyc.omega0, m.modulus_vector())
    assert list(curve.winding) == [0.0, 1.0]
    assert ci.fit_residual(curve, orbit, cyc.phase_of_point) < 1e-12
    field = ci.normal_left_field(m, p, curve, curve.omega, 512)
    assert field.log_mu == pytest.approx(math.log(cyc.floquet.multipliers[1].real), rel=1e-10)
    # w(θ + ω) J(γ(θ)) = μ w(θ) at the points (w interpolated at θ + ω)
    w_ahead = PeriodicInterpolant(field.left)(field.theta + curve.omega)
    pulled = np.einsum("ti,tij->tj", w_ahead, jacobians(m, p, curve(field.theta)))
    mu = math.exp(field.log_mu)
    np.testing.assert_allclose(pulled, mu * field.left, rtol=0,
                               atol=1e-10 * np.abs(field.left).max())
    phases = ci.orbit_phases(1.0, 2 * math.pi * 0.3, 5)
    np.testing.assert_allclose(phases, 1.0 + 2 * math.pi * np.mod(0.3 * np.arange(5), 1.0),
                               rtol=0, atol=1e-15)
