"""The β estimators: synthetic phase functions with known answers, then real models."""

import math
import textwrap

import numpy as np
import pytest
from typer.testing import CliRunner

from fractaliso_cli.analysis.sensitivity import (
    LargestLinearRegion,
    estimate_sensitivity,
    fit_power_law,
    two_point_sensitivity,
)
from fractaliso_cli.cli import app

CANTOR_D = math.log(2) / math.log(3)  # capacity dimension of the middle-thirds Cantor set


def cantor_parity_phase(x, digits=30):
    """π on the removed middle-third intervals of odd level, 0 elsewhere: a phase function
    whose jumps accumulate on the Cantor set (its discontinuities are dense in it)."""
    x = np.asarray(x, dtype=float).copy()
    level = np.zeros(x.shape, dtype=int)
    for k in range(1, digits + 1):
        x *= 3.0
        d = np.floor(x)
        x -= d
        hit = (d == 1) & (level == 0)
        level[hit] = k
    return np.where(level % 2 == 1, np.pi, 0.0)


def _estimate(theta, xs, eps, n_boot=100):
    center = theta(xs)
    minus = theta(xs[:, None] - eps[None, :])
    plus = theta(xs[:, None] + eps[None, :])
    return estimate_sensitivity(center, minus, plus, eps, n_boot=n_boot,
                                rng=np.random.default_rng(1))


def test_smooth_phase_gives_alpha_one():
    xs = np.linspace(0.0, 1.0, 2000)
    eps = np.geomspace(1e-7, 1e-2, 11)
    res = _estimate(lambda x: np.mod(3.0 * x + 0.4 * np.sin(7 * x), 2 * np.pi), xs, eps)
    assert abs(res.alpha - 1.0) < 0.02
    assert abs(res.beta) < 0.02


def test_cantor_jumps_give_alpha_one_minus_capacity_dimension():
    rng = np.random.default_rng(7)
    xs = np.sort(rng.uniform(0.0, 1.0, 40_000))
    eps = np.geomspace(1e-6, 1e-2, 13)
    res = _estimate(cantor_parity_phase, xs, eps)
    expected = 1.0 - CANTOR_D
    assert abs(res.alpha - expected) < max(3 * res.fit.stderr, 0.03), (res.alpha, expected)
    assert res.fit.decades >= 2.0
    # The second estimator (fraction of points moving by more than δθ) agrees.
    fm = res.fits_mdelta[0]
    assert abs(fm.slope - expected) < max(3 * fm.stderr, 0.04)


def test_two_point_approximation_matches_ball_sampling_in_2d():
    """Sec. IV.C: two points x ± εe on the ball's boundary give the same α as many points."""
    def theta(x, y):
        return cantor_parity_phase((x + 0.3 * y) / 1.3)

    rng = np.random.default_rng(3)
    n = 20_000
    x, y = rng.uniform(0, 1, n), rng.uniform(0, 1, n)
    eps = np.geomspace(1e-5, 1e-2, 10)
    center = theta(x, y)
    two = estimate_sensitivity(center, theta(x[:, None] - eps, y[:, None]),
                               theta(x[:, None] + eps, y[:, None]), eps, n_boot=50,
                               fit_range=(1e-5, 1e-2))
    angles = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    f_ball = np.zeros((n, len(eps)))
    for a in angles:
        th = theta(x[:, None] + eps * np.cos(a), y[:, None] + eps * np.sin(a))
        d = np.abs(center[:, None] - th) % (2 * np.pi)
        f_ball = np.maximum(f_ball, np.minimum(d, 2 * np.pi - d))
    ball = fit_power_law(eps, f_ball.mean(axis=0), lo=0, hi=len(eps) - 1)
    err = 3 * two.fit.stderr + 0.02
    assert abs(two.alpha - ball.slope) < err, (two.alpha, ball.slope)


def test_nan_neighbours_and_centres_are_handled():
    c = np.array([0.1, np.nan, 6.2])
    m = np.array([[0.2], [0.1], [np.nan]])
    p = np.array([[np.nan], [0.1], [0.1]])
    f = two_point_sensitivity(c, m, p)
    assert f[0, 0] == pytest.approx(0.1)
    assert np.isnan(f[1, 0])
    assert f[2, 0] == pytest.approx(2 * np.pi - 6.1)  # geodesic, across 0


def test_linear_region_finds_the_straight_part():
    eps = np.geomspace(1e-9, 1e-1, 17)
    vals = np.where(eps < 1e-6, 1e-6, eps)  # a noise floor below 1e-6, slope 1 above
    lo, hi = LargestLinearRegion(0.1).find(eps, vals)
    assert eps[lo] >= 1e-6 * 0.99 and hi == len(eps) - 1


runner = CliRunner()

PSC = """
name = "t_psc"
[model]
name = "{model}"
[phase]
horizon = 60.0
rtol = 1e-10
{extra}
[psc]
direction = {direction}
epsilon = {epsilon}
[psc.segment]
variable = "x"
start = {start}
stop = {stop}
num = {num}
fixed = {{ y = 0.0 }}
"""


def _cfg(tmp_path, **kw):
    args = dict(model="vdp", direction='"x"', epsilon="{ start = 1e-7, stop = 1e-3, num = 9 }",
                start=-0.5, stop=0.5, num=200, extra="")
    args.update(kw)
    p = tmp_path / "psc.toml"
    p.write_text(textwrap.dedent(PSC.format(**args)))
    return p


@pytest.mark.parametrize("model,start,stop,direction", [
    ("vdp", -0.5, 0.5, '"x"'),
    ("radial_clock", 0.3, 1.5, '"y"'),  # across the ray isochrons: Θ(x ± ε e_y) = ±atan(ε/x)
])
def test_non_fractal_systems_give_beta_zero(model, start, stop, direction, tmp_path):
    import h5py

    cfg = _cfg(tmp_path, model=model, start=start, stop=stop, direction=direction)
    r = runner.invoke(app, ["psc", str(cfg), "--out", str(tmp_path), "--no-progress"])
    assert r.exit_code == 0, r.output
    with h5py.File(tmp_path / "t_psc.psc.h5") as f:
        assert abs(f.attrs["beta"]) < 0.03
        for key in ("alpha", "alpha_stderr", "fit_range", "alpha_mdelta", "n_valid", "n_total"):
            assert key in f.attrs
        for key in ("epsilon", "mean_f", "frac_above", "phase_center", "valid"):
            assert key in f
        assert f["frac_above"].shape == (1, 9)
        assert f.attrs["n_total"] == 200


@pytest.mark.parametrize("kw,field,words", [
    (dict(epsilon="[1e-3, 1e-4, 1e-5]"), "psc.epsilon", "at least 4"),
    (dict(epsilon="[1e-3, -1e-4, 1e-5, 1e-6]"), "psc.epsilon.1", "greater than 0"),
    (dict(direction="[0.0, 0.0]"), "psc.direction", "zero length"),
    (dict(direction="[1.0, 0.0, 0.0]"), "psc.direction", "needs 2 components"),
    # A domain of radius 10 around the origin: every sample point starts outside it.
    (dict(start=50.0, stop=60.0, num=4, extra="domain_radius = 10.0"), "psc.segment",
     "outside the basin"),
])
def test_bad_psc_input_exits_2(kw, field, words, tmp_path):
    cfg = _cfg(tmp_path, **kw)
    r = runner.invoke(app, ["psc", str(cfg), "--out", str(tmp_path / "o"), "--no-progress"])
    assert r.exit_code == 2, r.output
    assert field in r.output and words in r.output
    assert "Traceback" not in r.output


def test_integration_noise_floor_is_left_out_of_the_fit():
    """Noise of 1e-6 rad on a smooth phase: the plateau is not mistaken for β ≈ 1."""
    rng = np.random.default_rng(5)
    xs = np.linspace(0, 1, 3000)
    eps = np.geomspace(1e-9, 1e-2, 15)

    def noisy(x):
        return np.mod(2.0 * x + 1e-6 * rng.standard_normal(np.shape(x)), 2 * np.pi)

    res = _estimate(noisy, xs, eps, n_boot=20)
    assert res.noise_floor > 0
    assert abs(res.alpha - 1.0) < 0.05
    assert any("integration noise" in w for w in res.fit.warnings)
