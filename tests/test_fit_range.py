"""`psc.fit_range = "small_epsilon"`: β as the limit ε → 0 (Sec. IV, eq. phase_uncert_coeff)
where the local slope of ln⟨f⟩ changes with ε (the smooth maps of Fig. 10), the local slopes
reported beside β, and the psc figure's second panel when no point moved by more than δθ."""

import re
import textwrap

import numpy as np
import pytest
from typer.testing import CliRunner

from fractaliso_cli.analysis.sensitivity import (
    LargestLinearRegion,
    SmallestEpsilonRegion,
    estimate_sensitivity,
    two_point_sensitivity,
)
from fractaliso_cli.analysis.stratified import as_sensitivity, stratified_sensitivity
from fractaliso_cli.cli import app
from fractaliso_cli.experiments.psc import slope_summary

from .test_sensitivity import CANTOR_D, cantor_parity_phase

# ε in half decades; the local slope of ⟨f⟩ is 1 over the five smallest intervals, bumps to
# 1.6 over one (as ⟨f⟩ of the map of Sec. III.B on x = 10 does near ε = 1e-7) and is 0.85
# over the twelve largest, the longest flat run: the largest linear region.
EPS = np.geomspace(1e-10, 1e-1, 19)
SLOPES = np.array([1.0] * 5 + [1.6] + [0.85] * 12)
SMALL = 5  # the small-ε run: EPS[0:6]


def bumped_curve(eps=EPS, slopes=SLOPES):
    """g(ε) with d ln g / d ln ε = slopes between successive ε, g(EPS[0]) = 1e-9."""
    return 1e-9 * np.exp(np.concatenate([[0.0], np.cumsum(slopes * np.diff(np.log(eps)))]))


def bumped_phases(n=3000, seed=4):
    """Phases whose two-point sensitivity is f̃_kj = u_k g(ε_j) (1 + 0.05 ξ_kj): ⟨f⟩ follows
    g up to sampling noise, which gives the bootstrap its spread."""
    rng = np.random.default_rng(seed)
    f = rng.uniform(0.5, 1.5, n)[:, None] * bumped_curve()[None, :] * \
        (1 + 0.05 * rng.standard_normal((n, len(EPS))))
    zero = np.zeros((n, len(EPS)))
    return np.zeros(n), zero, f


def reference_slope(eps, values, lo, hi):
    """The least-squares slope of ln(values) against ln ε over [lo, hi] (numpy's polyfit)."""
    return np.polyfit(np.log(eps[lo:hi + 1]), np.log(values[lo:hi + 1]), 1)[0]


def test_small_epsilon_region_stops_at_the_bump():
    g = bumped_curve()
    assert SmallestEpsilonRegion(0.15).find(EPS, g) == (0, SMALL)
    assert LargestLinearRegion(0.15).find(EPS, g) == (SMALL + 1, len(EPS) - 1)
    # From a later first ε (unresolved or noise floor below it) the run starts there.
    assert SmallestEpsilonRegion(0.15).find(EPS, g, start=2) == (2, SMALL)
    # Fewer than two flat intervals from the start: the first run that has them.
    assert SmallestEpsilonRegion(0.15).find(EPS, g, start=4) == (SMALL + 1, len(EPS) - 1)


def test_small_epsilon_fit_gives_the_small_epsilon_slope_where_auto_does_not():
    center, minus, plus = bumped_phases()
    kw = dict(n_boot=100, delta_theta=(0.5,))
    auto = estimate_sensitivity(center, minus, plus, EPS, region=LargestLinearRegion(0.15),
                                rng=np.random.default_rng(1), **kw)
    small = estimate_sensitivity(center, minus, plus, EPS, region=SmallestEpsilonRegion(0.15),
                                 rng=np.random.default_rng(1), **kw)
    assert (small.fit.lo, small.fit.hi) == (0, SMALL)
    assert 0 < small.fit.stderr < 0.01
    assert abs(small.alpha - 1.0) < 3 * small.fit.stderr
    assert abs(auto.alpha - 1.0) > 10 * auto.fit.stderr
    np.testing.assert_allclose(small.alpha, reference_slope(EPS, small.mean_f, 0, SMALL),
                               rtol=1e-12)
    # The auto fit names the small-ε alternative: the same fit as fit_range = "small_epsilon".
    alt = auto.small_epsilon
    assert alt is not None and (alt.lo, alt.hi) == (0, SMALL)
    assert alt.slope == small.alpha and 0 < alt.stderr < 0.01
    assert small.small_epsilon is None


def test_the_alternative_draws_after_the_fit_it_stands_beside():
    """The auto fit's bootstrap takes the first draws of the generator, as before the
    small-ε alternative existed: its error is that of a bootstrap on a fresh generator."""
    from fractaliso_cli.analysis.sensitivity import bootstrap_slope, mean_sensitivity

    center, minus, plus = bumped_phases()
    auto = estimate_sensitivity(center, minus, plus, EPS, region=LargestLinearRegion(0.15),
                                n_boot=50, rng=np.random.default_rng(3))
    assert auto.small_epsilon is not None
    boots = bootstrap_slope(auto.f, EPS, auto.fit.lo, auto.fit.hi, mean_sensitivity, 50,
                            np.random.default_rng(3))
    assert auto.fit.stderr == float(np.nanstd(boots, ddof=1))


def _printed_numbers(text):
    return [float(v) for v in re.findall(r"-?\d+\.\d+(?:e[-+]\d+)?", text)]


def test_summary_lists_the_local_slopes_and_names_the_small_epsilon_beta():
    center, minus, plus = bumped_phases()
    auto = estimate_sensitivity(center, minus, plus, EPS, region=LargestLinearRegion(0.15),
                                n_boot=100, rng=np.random.default_rng(1))
    slopes_line, alt_line = slope_summary(auto)
    # Independent reference: numpy's log and diff on the curve.
    expected = np.diff(np.log(auto.mean_f)) / np.diff(np.log(EPS))
    printed = _printed_numbers(slopes_line.split(":", 1)[1])
    np.testing.assert_allclose(printed, np.round(expected, 3), atol=1.5e-3)
    fitted = re.search(r"\[(.*)\]", slopes_line).group(1).split()
    assert len(fitted) == auto.fit.hi - auto.fit.lo
    np.testing.assert_allclose([float(v) for v in fitted],
                               expected[auto.fit.lo:auto.fit.hi], atol=1.5e-3)
    assert "not constant" in alt_line and 'small_epsilon' in alt_line
    beta = float(re.search(r"beta = (-?\d+\.\d+)", alt_line).group(1))
    assert beta == pytest.approx(1 - reference_slope(EPS, auto.mean_f, 0, SMALL), abs=6e-5)
    lo, hi = (float(v) for v in re.findall(r"\[([\d.e+-]+), ([\d.e+-]+)\]", alt_line)[1])
    assert lo == pytest.approx(EPS[0], rel=1e-2) and hi == pytest.approx(EPS[SMALL], rel=1e-2)
    small = estimate_sensitivity(center, minus, plus, EPS, region=SmallestEpsilonRegion(0.15),
                                 n_boot=0, resolvable=EPS[2] * 0.99)
    line, = slope_summary(small)
    words = line.split(": ", 1)[1].split()
    assert "unresolved in parentheses" in line and small.fit.lo == 2
    assert [w[0] for w in words[:3]] == ["(", "(", "["]


def test_cantor_small_epsilon_slope_is_one_minus_the_capacity_dimension():
    """The middle-thirds Cantor phase: α = 1 − ln2/ln3 at every scale."""
    rng = np.random.default_rng(7)
    xs = np.sort(rng.uniform(0.0, 1.0, 40_000))
    eps = np.geomspace(1e-6, 1e-2, 13)
    th = cantor_parity_phase
    res = estimate_sensitivity(th(xs), th(xs[:, None] - eps), th(xs[:, None] + eps), eps,
                               region=SmallestEpsilonRegion(0.15), n_boot=100,
                               rng=np.random.default_rng(1))
    assert res.fit.lo == 0 and res.fit.hi - res.fit.lo >= 2
    assert abs(res.alpha - (1 - CANTOR_D)) < max(3 * res.fit.stderr, 0.03)


def _pairs(theta, eps):
    def f(x):
        return two_point_sensitivity(theta(x), theta(x[:, None] - eps), theta(x[:, None] + eps))
    return f


def test_stratified_path_fits_the_small_epsilon_region():
    """The stratified sample with the same region: on the Cantor phase its small-ε slope
    is 1 − ln2/ln3; on the bumped curve (f̃ = g(ε) everywhere) the small-ε run."""
    eps = np.geomspace(1e-6, 1e-2, 13)
    res = stratified_sensitivity(_pairs(cantor_parity_phase, eps), (0.0, 1.0), eps, 3000 * 27,
                                 seed=1, center_phase=cantor_parity_phase,
                                 region=SmallestEpsilonRegion(0.15), n_boot=40)
    assert res.fit.lo == 0 and res.small_epsilon is None
    assert abs(res.beta - CANTOR_D) < max(4 * res.fit.stderr, 0.03)
    g = bumped_curve()

    def flat(x):
        x = np.asarray(x, dtype=float)
        return (1 + 0.5 * np.sin(7 * x))[:, None] * g[None, :]

    kw = dict(seed=2, n_boot=30)
    small = stratified_sensitivity(flat, (0.0, 1.0), EPS, 400 * 39,
                                   region=SmallestEpsilonRegion(0.15), **kw)
    auto = stratified_sensitivity(flat, (0.0, 1.0), EPS, 400 * 39,
                                  region=LargestLinearRegion(0.15), **kw)
    assert (small.fit.lo, small.fit.hi) == (0, SMALL)
    np.testing.assert_allclose(small.fit.slope, 1.0, atol=1e-9)
    assert (auto.fit.lo, auto.fit.hi) == (SMALL + 1, len(EPS) - 1)
    assert auto.small_epsilon.slope == small.fit.slope
    sens = as_sensitivity(auto, region=LargestLinearRegion(0.15))
    assert sens.small_epsilon is auto.small_epsilon and "small_epsilon" in slope_summary(sens)[1]


runner = CliRunner()

MAP_PSC = """
name = "t_small"
[model]
name = "mezic_map"
[phase]
observable = "exp(2j*pi*y)"
horizon = 2000
[psc]
direction = "y"
epsilon = {{ start = 1e-10, stop = 1e-2, num = 9 }}
fit_range = "{fit_range}"
bootstrap = 20
sampling = "{sampling}"
[psc.segment]
variable = "y"
start = 0.0
stop = 1.0
num = 150
fixed = {{ x = 10.0 }}
"""


@pytest.mark.parametrize("sampling", ["uniform", "stratified"])
def test_small_epsilon_config_runs_through_the_cli(sampling, tmp_path):
    """The map of Sec. III.B on x = 10 (Fig. 10), small: the file holds the local slopes
    (infinitesimal_coefficient = 1 − slope) and the fit range is the smallest-ε flat run of
    the stored ⟨f⟩, β its slope."""
    import h5py

    cfg = tmp_path / "small.toml"
    cfg.write_text(textwrap.dedent(MAP_PSC.format(fit_range="small_epsilon",
                                                  sampling=sampling)))
    r = runner.invoke(app, ["psc", str(cfg), "--out", str(tmp_path), "--no-progress"])
    assert r.exit_code == 0, r.output
    with h5py.File(tmp_path / "t_small.psc.h5") as f:
        eps, mf = f["epsilon"][()], f["mean_f"][()]
        slopes = 1 - f["infinitesimal_coefficient"][()]
        np.testing.assert_allclose(slopes, np.diff(np.log(mf)) / np.diff(np.log(eps)),
                                   atol=1e-12)
        first = int(np.searchsorted(eps, f.attrs["epsilon_resolvable"]))
        lo, hi = SmallestEpsilonRegion(0.15).find(eps, mf, first)
        np.testing.assert_allclose(f.attrs["fit_range"], [eps[lo], eps[hi]])
        assert f.attrs["beta"] == pytest.approx(1 - reference_slope(eps, mf, lo, hi),
                                                abs=1e-9)
        assert "beta_small_epsilon" not in f.attrs


def test_unknown_fit_range_word_exits_2(tmp_path):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(textwrap.dedent(MAP_PSC.format(fit_range="smallest", sampling="uniform")))
    r = runner.invoke(app, ["psc", str(cfg), "--out", str(tmp_path), "--no-progress"])
    assert r.exit_code == 2, r.output
    assert "psc.fit_range" in r.output and "small_epsilon" in r.output


def test_psc_figure_says_when_no_point_moved_by_more_than_delta_theta():
    """A smooth phase at small ε: μ(M_δθ) = 0 everywhere, and the panel says so."""
    from types import SimpleNamespace

    import matplotlib.pyplot as plt

    from fractaliso_cli.plots.psc import plot_psc

    xs = np.linspace(0.0, 1.0, 200)
    eps = np.geomspace(1e-9, 1e-5, 5)
    th = lambda x: 3.0 * x  # noqa: E731
    s = estimate_sensitivity(th(xs), th(xs[:, None] - eps), th(xs[:, None] + eps), eps,
                             n_boot=0)
    assert not np.any(s.frac_above > 0)
    res = SimpleNamespace(sensitivity=s, reference_beta=None,
                          problem=SimpleNamespace(model=SimpleNamespace(title="linear")))
    fig = plot_psc(res)
    texts = [t.get_text() for t in fig.axes[1].texts]
    assert any("no point moved by more than δθ = 0.5 rad" in t for t in texts), texts
    assert fig.axes[1].get_xlim() == pytest.approx((eps[0], eps[-1]))
    plt.close(fig)


def test_result_file_names_the_small_epsilon_alternative(tmp_path):
    """An automatic fit that leaves out smaller ε: the file holds β over the smallest-ε flat
    run beside the fitted one (write_psc on the bumped curve)."""
    from types import SimpleNamespace

    import h5py

    from fractaliso_cli.io.results import write_psc

    center, minus, plus = bumped_phases(n=400)
    s = estimate_sensitivity(center, minus, plus, EPS, region=LargestLinearRegion(0.15),
                             n_boot=20, rng=np.random.default_rng(1))
    n = len(center)
    problem = SimpleNamespace(
        model=SimpleNamespace(name="synthetic", kind="map"), omega0=1.0, horizon=1.0,
        window="full", integrator=SimpleNamespace(method="map", rtol=0.0, atol=0.0),
        observable=SimpleNamespace(text="y", is_complex=False))
    res = SimpleNamespace(problem=problem, sensitivity=s, omega0_source="paper",
                          direction=np.array([1.0]), reference_beta=None, phase_center=center,
                          samples=np.linspace(0, 1, n), variable="y", phase_minus=minus,
                          phase_plus=plus, segment=None, placement=None, check=None,
                          stats=SimpleNamespace(lanes=(1,), summary=""))
    path = write_psc(tmp_path / "t.psc.h5", res, config_text="", config_json="{}",
                     profile=None)
    with h5py.File(path) as f:
        assert f.attrs["beta_small_epsilon"] == 1 - s.small_epsilon.slope
        assert f.attrs["alpha_small_epsilon_stderr"] == s.small_epsilon.stderr
        np.testing.assert_allclose(f.attrs["fit_range_small_epsilon"], [EPS[0], EPS[SMALL]])
        assert f.attrs["beta_small_epsilon"] == pytest.approx(
            1 - reference_slope(EPS, f["mean_f"][()], 0, SMALL), abs=1e-12)
        np.testing.assert_allclose(f.attrs["fit_range"], [EPS[SMALL + 1], EPS[-1]])
