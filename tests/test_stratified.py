"""Adaptive stratified ⟨f⟩: unbiased on phase functions with known ⟨f⟩, β of the Cantor
phase, and its standard error against uniform sampling at the same number of evaluations."""

import numpy as np
import pytest

from fractaliso_cli.analysis.sensitivity import (
    fit_power_law,
    mean_sensitivity,
    two_point_sensitivity,
)
from fractaliso_cli.analysis.stratified import stratified_sensitivity

from .test_sensitivity import CANTOR_D, cantor_parity_phase

EPS = np.geomspace(1e-6, 1e-2, 13)


def _pairs(theta, eps=EPS):
    def f(x):
        return two_point_sensitivity(theta(x), theta(x[:, None] - eps), theta(x[:, None] + eps))
    return f


def _step(x):
    """One jump of π at x0 = 0.37: f̃(x, ε) = π for |x − x0| < ε, so ⟨f⟩(ε) = 2πε on [0, 1]."""
    return np.where(np.asarray(x) > 0.37, np.pi, 0.0)


def test_unbiased_on_a_single_jump_over_many_seeds():
    eps = np.geomspace(1e-5, 1e-2, 7)
    exact = 2 * np.pi * eps
    est = np.array([stratified_sensitivity(_pairs(_step, eps), (0.0, 1.0), eps, 600 * 15,
                                           seed=s, center_phase=_step, n_boot=0).mean_f
                    for s in range(60)])
    mean, sem = est.mean(axis=0), est.std(axis=0, ddof=1) / np.sqrt(len(est))
    assert np.all(np.abs(mean - exact) < 4 * sem + 1e-12), ((mean - exact) / sem)


def test_exact_for_a_linear_phase():
    """Θ = 3x: f̃ = 3ε everywhere; the weights of the points sum to the measure of A."""
    res = stratified_sensitivity(_pairs(lambda x: 3.0 * np.asarray(x)), (0.0, 1.0), EPS,
                                 400 * 27, seed=3, n_boot=0)
    np.testing.assert_allclose(res.mean_f, 3 * EPS, rtol=1e-3)
    assert res.n_evaluations <= 400 * 27


def test_unresolved_epsilon_stay_out_of_the_automatic_fit():
    """ε below ``resolvable`` are not fitted (and a fixed range over them is warned), as on
    the uniform path; the slope over the resolved ε is still the exact one."""
    eps = np.geomspace(1e-10, 1e-4, 13)
    pairs = _pairs(lambda x: 3.0 * np.asarray(x), eps)
    res = stratified_sensitivity(pairs, (0.0, 1.0), eps, 200 * 27, seed=3, n_boot=0,
                                 resolvable=2e-9)
    first = int(np.searchsorted(eps, 2e-9))
    assert first == 3 and res.fit.lo >= first and res.resolvable == 2e-9
    assert any("left out of the fit" in w for w in res.fit.warnings)
    np.testing.assert_allclose(res.fit.slope, 1.0, atol=1e-3)
    fixed = stratified_sensitivity(pairs, (0.0, 1.0), eps, 200 * 27, seed=3, n_boot=0,
                                   resolvable=2e-9, fit_range=(1e-10, 1e-6))
    assert fixed.fit.lo == 0 and any("are in the fit" in w for w in fixed.fit.warnings)


def test_points_outside_the_basin_are_left_out():
    def theta(x):
        x = np.asarray(x, dtype=float)
        return np.where(x < 0.5, 3.0 * x, np.nan)
    res = stratified_sensitivity(_pairs(theta), (0.0, 1.0), EPS, 600 * 27, seed=1, n_boot=0)
    np.testing.assert_allclose(res.mean_f, 3 * EPS, rtol=5e-3)


def test_cantor_beta_and_error_calibration():
    """β = ln2/ln3 within error; the bootstrap-within-strata and delta-method errors match the
    spread over seeds."""
    betas, boot, delta = [], [], []
    for s in range(8):
        res = stratified_sensitivity(_pairs(cantor_parity_phase), (0.0, 1.0), EPS, 4000 * 27,
                                     seed=s, center_phase=cantor_parity_phase,
                                     fit_range=(EPS[0], EPS[-1]), n_boot=60)
        betas.append(res.beta)
        boot.append(res.fit.stderr)
        delta.append(res.delta_stderr)
        assert abs(res.beta - CANTOR_D) < 4 * res.fit.stderr + 0.005
    spread = np.std(betas, ddof=1)
    assert abs(np.mean(betas) - CANTOR_D) < 4 * spread / np.sqrt(len(betas)) + 0.003
    assert 0.4 < np.mean(boot) / spread < 2.5
    assert 0.4 < np.mean(delta) / spread < 2.5


@pytest.mark.slow
def test_cantor_saving_against_uniform_sampling():
    """Same number of phase evaluations (8000 points × 27): the variance of β over seeds is
    smaller than uniform sampling's by the saving factor, 10.2 with these 16 seeds (9.1 with
    the 24 of benchmarks/bench_stratified.py, which also shows it falling to ≈ 1 or below at
    ≤ 1000 points: the strata get finer with the budget).  Asserted with a margin for the
    spread of a variance ratio over 16 seeds."""
    n, seeds = 8000, 16
    pairs = _pairs(cantor_parity_phase)
    uni, strat = [], []
    for s in range(seeds):
        x = np.random.default_rng(100 + s).uniform(0.0, 1.0, n)
        uni.append(1 - fit_power_law(EPS, mean_sensitivity(pairs(x)), lo=0,
                                     hi=len(EPS) - 1).slope)
        strat.append(stratified_sensitivity(pairs, (0.0, 1.0), EPS, n * 27, seed=s,
                                            center_phase=cantor_parity_phase,
                                            fit_range=(EPS[0], EPS[-1]), n_boot=0).beta)
    saving = (np.std(uni, ddof=1) / np.std(strat, ddof=1)) ** 2
    assert saving > 4.0, saving
    assert abs(np.mean(strat) - CANTOR_D) < 4 * np.std(strat, ddof=1) / np.sqrt(seeds) + 0.003


def test_psc_stratified_sampling_on_a_smooth_system(tmp_path):
    """`[psc] sampling = "stratified"` through the CLI: VdP (smooth isochrons) keeps β ≈ 0 with
    the budget spent; the uniform default is unchanged (test_sensitivity)."""
    import h5py
    from typer.testing import CliRunner

    from fractaliso_cli.cli import app

    from .test_sensitivity import _cfg

    cfg = _cfg(tmp_path, num=120)
    cfg.write_text(cfg.read_text().replace("[psc]\n", "[psc]\nsampling = \"stratified\"\n"
                                                      "budget = 1900\n"))
    r = CliRunner().invoke(app, ["psc", str(cfg), "--out", str(tmp_path), "--no-progress"])
    assert r.exit_code == 0, r.output
    with h5py.File(tmp_path / "t_psc.psc.h5") as f:
        assert abs(f.attrs["beta"]) < 0.03
        assert f.attrs["n_total"] == 1900 // 19
        se, n_eff, mean_f = f["mean_f_stderr"][()], f["n_effective"][()], f["mean_f"][()]
        assert se.shape == n_eff.shape == mean_f.shape
        assert np.all(se > 0) and np.all(se < mean_f)  # a smooth system: small errors
        assert np.all((n_eff > 1) & (n_eff <= 1900 // 19))
