"""β∞ from β(T) = β∞ − c T^(−p) and the still-moving fraction, on synthetic data."""

import numpy as np
import pytest

from fractaliso_cli.analysis.horizon import extrapolate_beta, moving_fraction, moving_fractions

T = np.array([4000.0, 8000.0, 12000.0, 24000.0, 48000.0, 96000.0])


@pytest.mark.parametrize("p", [0.5, 1.0, 1.7])
def test_recovers_beta_inf_from_noisy_data(p):
    """Over 100 noisy replicas, |β̂∞ − β∞| < stated error in at least ~68 % of them, and the
    mean is unbiased within its error."""
    rng = np.random.default_rng(int(10 * p))
    beta_inf, c = 0.85, 0.23 * 4000 ** p
    sig = np.full(len(T), 0.01)
    est, cover = [], 0
    for _ in range(100):
        b = beta_inf - c * T ** (-p) + sig * rng.standard_normal(len(T))
        ex = extrapolate_beta(T, b, sig)
        est.append(ex.beta_inf)
        cover += abs(ex.beta_inf - beta_inf) <= ex.stderr
        assert ex.interval[0] <= ex.beta_inf <= ex.interval[1]
        assert ex.stat_stderr <= ex.stderr + 1e-12
    est = np.array(est)
    assert cover / 100 >= 0.6, cover
    assert abs(np.median(est) - beta_inf) < 3 * est.std() / np.sqrt(100) + 0.01


def test_exact_data_give_the_exact_limit():
    b = 0.8 - 3.0 * T ** -0.7
    ex = extrapolate_beta(T, b, np.full(len(T), 1e-4))
    assert ex.beta_inf == pytest.approx(0.8, abs=1e-4)
    assert ex.p == pytest.approx(0.7, abs=0.02)
    # a slower approach (smaller p) extrapolates further
    assert ex.fixed_p[1.0][0] < ex.beta_inf < ex.fixed_p[0.5][0]


def test_too_few_horizons_raise():
    with pytest.raises(ValueError, match="three"):
        extrapolate_beta(T[:2], [0.6, 0.7], [0.01, 0.01])


def test_moving_fraction_is_geodesic():
    a = np.array([0.0, 6.28, 1.0, np.nan, 2.0])
    b = np.array([0.05, 0.01, 1.5, 1.0, 2.0])
    assert moving_fraction(a, b, 0.1) == pytest.approx(1 / 4)  # 6.28 -> 0.01 is 0.013 rad
    np.testing.assert_allclose(moving_fractions([a, b, b], 0.1), [0.25, 0.0])


def test_horizon_study_stores_the_extrapolation_and_moving_fractions(tmp_path):
    """Van der Pol (β = 0): β∞ ≈ 0; a few phases still move by 1e-3 rad from T = 20 to 40,
    none from 40 to 80, none ever by 0.1 rad."""
    import json

    import h5py
    from typer.testing import CliRunner

    from fractaliso_cli.cli import app

    from .test_study import _study_cfg

    cfg = _study_cfg(tmp_path, 'kind = "horizon"\nhorizons = [20.0, 40.0, 80.0]')
    r = CliRunner().invoke(app, ["study", str(cfg), "--out", str(tmp_path), "--no-progress"])
    assert r.exit_code == 0, r.output
    with h5py.File(tmp_path / "st.study.h5") as f:
        summary = json.loads(f.attrs["horizon_summary"])
    ex = summary["extrapolation"]
    assert abs(ex["beta_inf"]) < 0.05 + 2 * ex["stderr"]
    assert summary["moving_tol"] == [1e-3, 1e-1]
    fine, coarse = (np.array(v) for v in summary["moving_fraction"])
    assert fine[0] < 0.1 and fine[1] == 0.0 and np.all(coarse == 0.0)

    # The report reads the same levels back; one more period moves nothing by 0.1 rad.
    from fractaliso_cli.experiments.horizon_report import report

    d = report(cfg, tmp_path, per_period=True, n_boot=20)
    assert [r["T"] for r in d["levels"]] == [20.0, 40.0, 80.0]
    assert d["extrapolation"]["beta_inf"] == pytest.approx(ex["beta_inf"], abs=1e-9)
    assert all(r["moving_per_period"][1] == 0.0 for r in d["levels"])
    assert d["levels"][0]["moving_to_next"][0] == pytest.approx(fine[0])
    assert d["joint_bootstrap"]["n"] > 10
