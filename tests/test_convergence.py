"""Adaptive horizons and the convergence check."""

import dataclasses

import numpy as np
import pytest
from typer.testing import CliRunner

from fractaliso_cli.analysis.phase import PhaseProblem, compute_phases, geodesic_distance
from fractaliso_cli.cli import app
from fractaliso_cli.config import CheckSpec
from fractaliso_cli.experiments.check import convergence_check
from fractaliso_cli.integrate.api import Integrator
from fractaliso_cli.models import get_model

runner = CliRunner()


def _problem(name, horizon, rtol, omega0=None, **kw):
    m = get_model(name)
    return PhaseProblem(m, tuple(m.parameter_vector()), omega0 or m.reference.omega0,
                        m.index(m.observable), horizon, "last_period",
                        Integrator("DOP853", rtol), m.domain_radius, **kw)


@pytest.mark.parametrize("name,t_max", [("vdp", 400.0), ("radial_clock", 200.0)])
def test_adaptive_horizon_matches_long_fixed_horizon_with_fewer_evaluations(name, t_max, rng):
    fixed = _problem(name, t_max, 1e-11)
    adaptive = dataclasses.replace(fixed, adaptive=True, settle_tol=1e-9)
    x0 = rng.uniform(-2.5, 2.5, size=(12, 2))
    a = compute_phases(fixed, x0)
    b = compute_phases(adaptive, x0)
    assert np.all(b.converged == 1)
    # ω0 is known to ~1e-10 relative, so estimates from different horizons drift apart by
    # δω ΔT ≈ 2e-8 rad over ΔT = 360: the requested 1e-9 plus that drift.
    assert np.max(geodesic_distance(a.phase, b.phase)) < 1e-7
    assert b.nfev.sum() < 0.5 * a.nfev.sum()
    assert np.all(b.horizon < t_max)
    if name == "radial_clock":  # closed form Θ = atan2(y, x)
        exact = np.mod(np.arctan2(x0[:, 1], x0[:, 0]), 2 * np.pi)
        assert np.max(geodesic_distance(b.phase, exact)) < 1e-7


def test_adaptive_horizon_reports_unsettled_points():
    pb = _problem("vdp", 20.0, 1e-10, adaptive=True, settle_tol=1e-12, settle_periods=3)
    res = compute_phases(pb, np.array([[0.01, 0.0]]))  # starts next to the unstable focus
    assert res.converged[0] == 0
    assert res.horizon[0] <= 20.0


def test_check_flags_a_loose_fitzhugh_rinzel_run_and_passes_a_converged_vdp():
    fr = _problem("fitzhugh_rinzel", 2000.0, 1e-4, omega0=0.008218037381)
    x0 = np.column_stack([np.full(40, -1.0), np.linspace(-0.5, 0.5, 40), np.full(40, 0.01)])
    loose = compute_phases(fr, x0).phase
    spec = CheckSpec(sample=10, rtol_factor=1e-7, horizon_factor=6.0, threshold=1e-3)
    check = convergence_check(fr, x0, loose, spec, seed=1)
    assert not check.passed and check.fraction_failed > 0.5

    vdp = _problem("vdp", 100.0, 1e-10)
    x1 = np.column_stack([np.linspace(-2, 2, 30), np.full(30, 0.5)])
    good = compute_phases(vdp, x1).phase
    check = convergence_check(vdp, x1, good, CheckSpec(sample=10), seed=1)
    assert check.passed and check.max_change < 1e-6


def test_phase_command_records_check_and_horizon_map(tmp_path):
    cfg = tmp_path / "a.toml"
    cfg.write_text("""
name = "t_adapt"
[model]
name = "vdp"
[phase]
window = "last_period"
horizon = 200.0
rtol = 1e-10
omega0 = "computed"
adaptive = true
settle_tol = 1e-8
[check]
sample = 5
[grid]
fixed = { y = 0.0 }
[grid.axes.x]
start = -2.0
stop = 2.0
num = 8
""")
    r = runner.invoke(app, ["phase", str(cfg), "--out", str(tmp_path), "--no-progress"])
    assert r.exit_code == 0, r.output
    assert "convergence check passed" in r.output
    assert "adaptive horizon: 8/8 phases settled" in r.output
    import h5py

    assert (tmp_path / "t_adapt.horizon.png").exists()
    with h5py.File(tmp_path / "t_adapt.h5") as f:
        assert f["converged"][()].tolist() == [1] * 8
        assert np.all(f["horizon_used"][()] < 200.0)
        assert f["convergence_check"].attrs["passed"] == 1


def test_adaptive_needs_last_period_window(tmp_path):
    cfg = tmp_path / "b.toml"
    cfg.write_text("""
name = "t_bad"
[model]
name = "vdp"
[phase]
adaptive = true
[grid]
fixed = { y = 0.0 }
[grid.axes.x]
start = -2.0
stop = 2.0
num = 8
""")
    r = runner.invoke(app, ["phase", str(cfg), "--out", str(tmp_path)])
    assert r.exit_code == 2 and "field 'phase.adaptive'" in r.output
