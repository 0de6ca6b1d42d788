"""The slowest isostable coordinate ψ (`fractaliso isostable`): the Stuart–Landau closed form end
to end, a three-variable model whose slowest mode is not the cycle's own plane (closed form
ψ = z r^c), the trigonometric interpolant, and refused input."""

import math
import textwrap

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

import fractaliso_cli as fi
from fractaliso_cli.analysis.floquet import Floquet
from fractaliso_cli.analysis.isostable import (
    NoIsostable,
    PeriodicInterpolant,
    interpolation_error,
    slow_mode,
)
from fractaliso_cli.cli import app
from fractaliso_cli.config import ConfigError, validate_config

from .closed_forms import MU, OMEGA, B, number_after, stuart_landau

runner = CliRunner()
TWO_PI = 2 * math.pi

# ż = (μ + iω) z − (1 + ib)|z|² z: r' = μr − r³, so u = 1/r² − 1/μ obeys u' = −2μ u and the
# isostable coordinate is a function of r alone, ψ = c (1 − μ/r²), with λ = −2μ.  Its scale:
# ψ(x_c + s v) ≈ s for the unit slow Floquet vector v, tangent to the isochron through x_c,
# at the angle atan(b) to the radius (r dθ = b dr along an isochron, μ = 1): c = √(1+b²)/2.
GRID = """[grid.axes.x]
start = -1.9
stop = 1.9
num = 11
[grid.axes.y]
start = -1.7
stop = 1.7
num = 9
"""
STUART_LANDAU = stuart_landau("t_iso_sl") + GRID + """[cycle]
rtol = 1e-13
atol = 1e-15
[isostable]
points = 256
"""


def test_stuart_landau_matches_the_closed_form_end_to_end(tmp_path):
    cfg = tmp_path / "sl.toml"
    cfg.write_text(textwrap.dedent(STUART_LANDAU))
    out = tmp_path / "out"
    r = runner.invoke(app, ["isostable", str(cfg), "--out", str(out), "--no-progress"])
    assert r.exit_code == 0, r.output
    path = out / "t_iso_sl.isostable.h5"
    with h5py.File(path) as f:
        psi, err, phase = f["psi"][()], f["psi_error"][()], f["phase"][()]
        x, y = f["x"][()], f["y"][()]
        w, states = f["isostable_response"][()], f["cycle_states"][()]
        a = dict(f.attrs)
    assert psi.shape == phase.shape == (11, 9)
    r2 = x[:, None] ** 2 + y[None, :] ** 2
    with np.errstate(divide="ignore"):
        exact = math.sqrt(1 + B * B) / 2 * (1 - MU / r2)
    ok = np.isfinite(psi)
    assert ok.sum() == psi.size - 1  # all but the unstable focus at the origin
    actual = np.abs(psi - exact)[ok]
    relative = actual / np.abs(exact[ok])
    # the extrapolated error ε^(2/3) r^(−1/3) at cycle.rtol 1e-13: 4.5e-9 at worst here
    assert np.max(relative) < 1e-8 and np.median(relative) < 5e-9, relative
    assert np.all(actual <= err[ok])  # the estimated error bounds the actual one here
    assert a["eigenvalue"] == pytest.approx(-2 * MU, rel=1e-9)
    assert a["multiplier"] == pytest.approx(math.exp(-2 * MU * TWO_PI / (OMEGA - B * MU)),
                                            rel=1e-8)
    assert a["eigenvalue_trajectories"] == pytest.approx(-2 * MU, rel=1e-3)
    assert a["closure"] < 1e-9 and a["interpolation_error"] < 1e-9
    # ∇ψ on the cycle: ψ = c (1 − 1/r²) gives ∇ψ = 2c x / r⁴ = 2c (x, y) on r = 1
    np.testing.assert_allclose(w, 2 * math.sqrt(1 + B * B) / 2 * states, rtol=0, atol=1e-8)
    # the summary prints the file's numbers
    assert number_after(r.output, "log(mu)/T0 =") == pytest.approx(a["eigenvalue"], rel=1e-9)
    assert number_after(r.output, "from the trajectories") == pytest.approx(
        a["eigenvalue_trajectories"], rel=1e-8)
    assert f"{psi.size - 1}/{psi.size} points" in r.output
    assert (out / "t_iso_sl.isostable.png").stat().st_size > 1000

    png = tmp_path / "again.png"
    r = runner.invoke(app, ["plot", str(path), "-o", str(png)])
    assert r.exit_code == 0, r.output
    assert png.stat().st_size > 1000
    ds = fi.isostable(cfg, out=out)  # reused, read back with units and long names
    assert ds.psi.dims == ("y", "x") and ds.psi.attrs["units"] == "model units"
    assert "isostable" in ds.psi.attrs["long_name"]
    np.testing.assert_array_equal(ds.psi.values, psi.T)


# z' = −k z + c z (r² − 1) beside the Stuart–Landau plane: the slowest mode (λ = −k, k < 2μ)
# is z, the cycle's radial mode (λ = −2) decays faster and w must carry none of the trivial
# one.  Along r' = r − r³, ∫_0^∞ (r² − 1) dt = ln r0, so ψ = z0 e^{c ln r0} = z0 r0^c exactly.
K, C = 0.5, 0.3
THREE = stuart_landau("t_iso_sl3", variables=("x", "y", "z"),
                      parameters=f"k = {K!r}, c = {C!r}",
                      equations='z = "-k*z + c*z*(x**2 + y**2 - 1)"\n') + """[grid.axes.x]
start = -1.9
stop = 1.9
num = 6
[grid.axes.y]
start = 0.3
stop = 1.7
num = 5
[grid.fixed]
z = 0.4
[isostable]
points = 128
[execution]
lanes = 1
"""


def test_a_slow_mode_off_the_cycle_plane_matches_the_closed_form(tmp_path):
    cfg = tmp_path / "sl3.toml"
    cfg.write_text(textwrap.dedent(THREE))
    ds = fi.isostable(cfg, out=tmp_path, progress=False)
    psi = ds.psi.transpose("x", "y").values
    r = np.hypot(ds.x.values[:, None], ds.y.values[None, :])
    np.testing.assert_allclose(psi, 0.4 * r ** C, rtol=1e-6)
    assert ds.attrs["eigenvalue"] == pytest.approx(-K, rel=1e-9)
    assert ds.attrs["eigenvalue_trajectories"] == pytest.approx(-K, rel=1e-6)
    np.testing.assert_allclose(ds.slow_vector.values, [0.0, 0.0, 1.0], atol=1e-9)
    # ∇ψ on the cycle (r = 1): ∂ψ/∂z = 1, and no component in the plane (z = 0 there)
    np.testing.assert_allclose(ds.isostable_response.values,
                               np.tile([0.0, 0.0, 1.0], (128, 1)), atol=1e-8)


def test_the_periodic_interpolant_is_exact_for_trigonometric_polynomials():
    n = 64
    theta = TWO_PI * np.arange(n) / n
    f = lambda t: np.column_stack([1.5 + np.cos(3 * t) - 0.25 * np.sin(31 * t),  # noqa: E731
                                   np.cos(32 * t)])
    at = np.linspace(-1.0, 7.0, 101)
    got = PeriodicInterpolant(f(theta))(at)
    np.testing.assert_allclose(got[:, 0], f(at)[:, 0], rtol=0, atol=1e-13)
    # the Nyquist term is the one cosine through the samples
    np.testing.assert_allclose(got[:, 1], np.cos(32 * at), rtol=0, atol=1e-13)
    assert interpolation_error(f(theta)[:, :1]) > 0.1  # 32 of the points do not resolve sin 31θ
    assert interpolation_error(np.column_stack([np.cos(theta)])) < 1e-14


def _floquet(multipliers, matrix):
    mu = np.asarray(multipliers, dtype=complex)
    return Floquet(mu, np.log(mu), abs(mu[0] - 1), np.asarray(matrix, dtype=float))


def test_cycles_without_a_real_slowest_mode_are_refused():
    rot = np.array([[1.0, 0.0, 0.0], [0.0, 0.3, -0.4], [0.0, 0.4, 0.3]])
    with pytest.raises(NoIsostable, match="complex pair"):
        slow_mode(_floquet([1.0, 0.3 + 0.4j, 0.3 - 0.4j], rot), 1.0)
    with pytest.raises(NoIsostable, match="0 < mu < 1"):
        slow_mode(_floquet([1.0, -0.5], np.diag([1.0, -0.5])), 1.0)
    with pytest.raises(NoIsostable, match="0 < mu < 1"):
        slow_mode(_floquet([1.0, 1.5], np.diag([1.0, 1.5])), 1.0)
    mode = slow_mode(_floquet([1.0, 0.5], np.diag([1.0, 0.5])), 2.0)
    assert mode.exponent == pytest.approx(math.log(0.5) / 2.0)
    np.testing.assert_array_equal(mode.right, [0.0, 1.0])
    assert float(mode.left @ mode.right) == pytest.approx(1.0)


def test_bad_input_is_refused_before_any_trajectory(tmp_path):
    from .test_circle_isostable import skew_map

    cfg = tmp_path / "map.toml"  # a circle whose normal direction flips each iteration
    cfg.write_text(skew_map("t_iso_map", g=-0.5))
    r = runner.invoke(app, ["isostable", str(cfg), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2, r.output
    assert "model" in r.output and "0 < mu < 1" in r.output and "Traceback" not in r.output
    assert not (tmp_path / "o" / "t_iso_map.isostable.h5").exists()

    text = textwrap.dedent(STUART_LANDAU)
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("points = 256", "points = 8"))
    r = runner.invoke(app, ["isostable", str(bad), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "isostable.points" in r.output, r.output
    nogrid = tmp_path / "nogrid.toml"
    nogrid.write_text(text.split("[grid.axes.x]")[0])
    r = runner.invoke(app, ["isostable", str(nogrid), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "grid" in r.output, r.output
    with pytest.raises(ConfigError, match="isostable.distance"):
        validate_config({"name": "t", "model": {"name": "vdp"},
                         "isostable": {"distance": -1.0}})


def test_van_der_pol_psi_is_an_eigenfunction_of_the_flow(tmp_path):
    """ψ(φ(s, x)) = e^{λs} ψ(x), with φ(s, x) from scipy's solve_ivp (rtol 1e-12), and λ equal
    to the cycle's mean divergence (1/T0) ∫ μ(1 − x²) dt (Liouville, in two dimensions)."""
    from scipy.integrate import solve_ivp

    def vdp(t, u, mu=1.0):
        return [u[1], mu * (1 - u[0] ** 2) * u[1] - u[0]]

    starts = np.array([[0.5, 0.2], [-2.5, 1.0], [2.8, -2.0], [1.0, 2.6], [-0.3, -0.4]])
    s = 1.3
    moved = np.array([solve_ivp(vdp, (0.0, s), x, method="DOP853", rtol=1e-12,
                                atol=1e-14).y[:, -1] for x in starts])
    ds = fi.isostable({"name": "t_iso_vdp", "model": {"name": "vdp"},
                       "phase": {"omega0": "computed", "window": "last_period",
                                 "horizon": 60.0, "rtol": 1e-10},
                       "grid": {"points": np.vstack([starts, moved]).tolist()},
                       "isostable": {"points": 512}}, out=tmp_path, progress=False)
    psi, err, lam = ds.psi.values, ds.psi_error.values, ds.attrs["eigenvalue"]
    decay = math.exp(lam * s)
    np.testing.assert_allclose(psi[5:], decay * psi[:5], rtol=5e-6)
    # within the stated errors
    assert np.all(np.abs(psi[5:] - decay * psi[:5]) <= err[5:] + decay * err[:5])
    cycle = ds["cycle.points"].values  # uniform in phase, so in time
    assert lam == pytest.approx(np.mean(1.0 - cycle[:, 0] ** 2), rel=1e-6)
    assert ds.attrs["eigenvalue_trajectories"] == pytest.approx(lam, rel=1e-3)
