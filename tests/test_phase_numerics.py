"""Θ from the compiled kernels against independent references."""

import numpy as np
import pytest

from fractaliso_cli.analysis.phase import PhaseProblem, compute_phases, geodesic_distance
from fractaliso_cli.execution.phases import run_phases
from fractaliso_cli.integrate.api import Integrator, ode_fourier_averages
from fractaliso_cli.models import all_models, get_model

from . import naive

# (model, horizon used in the test, points): shorter horizons than the paper's keep the scipy
# reference affordable; the kernels' correctness does not depend on T.
ODE_CASES = {
    "vdp": 100.0, "lorenz": 20.0, "ml_square_wave": 1500.0, "ml_elliptic": 2500.0,
    "ml_parabolic": 300.0, "hindmarsh_rose": 900.0, "fitzhugh_rinzel": 1600.0, "plant": 12000.0,
    "radial_clock": 30.0,
}
SLOW = {"plant", "hindmarsh_rose", "ml_parabolic"}


def _problem(m, horizon, rtol, window=None, method="DOP853"):
    return PhaseProblem(m, tuple(m.parameter_vector()), m.omega0_paper, m.index(m.observable),
                        horizon, window or m.window, Integrator(method, rtol, 1e-300),
                        m.domain_radius)


def _points_near_cycle(m, rng, k):
    base = np.array(m.reference.point)
    return base + 0.02 * np.maximum(np.abs(base), 0.1) * rng.standard_normal((k, m.dim))


@pytest.mark.parametrize("name", [
    pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n for n in ODE_CASES])
def test_phase_matches_solve_ivp(name, rng):
    """Geodesic distance below 1e-6 rad from scipy DOP853 at rtol 1e-12 (issue 2)."""
    m = get_model(name)
    horizon = ODE_CASES[name]
    pb = _problem(m, horizon, 1e-11)
    x0 = _points_near_cycle(m, rng, 3)
    ours = compute_phases(pb, x0).phase
    ref = [naive.ode_phase(m, x, np.array(pb.params), omega=pb.omega0,
                           observable=pb.observable.index, t_end=horizon, t_window=pb.window_start)
           for x in x0]
    assert np.max(geodesic_distance(ours, ref)) < 1e-6


@pytest.mark.parametrize("method", ["RK45", "DOP853"])
def test_both_methods_converge_to_the_reference(method, rng):
    m = get_model("vdp")
    x0 = rng.uniform(-2, 2, size=(4, 2))
    ref = [naive.ode_phase(m, x, m.parameter_vector(), omega=m.omega0_paper, observable=1,
                           t_end=60.0, t_window=0.0) for x in x0]
    errs = []
    for rtol in (1e-6, 1e-8, 1e-10):
        ours = compute_phases(_problem(m, 60.0, rtol, "full", method), x0).phase
        errs.append(np.max(geodesic_distance(ours, ref)))
    assert errs[-1] < 1e-7
    assert errs[0] > errs[-1]  # tighter tolerance, smaller error


def test_radial_clock_phase_is_atan2_on_a_grid():
    """Closed form: for r' = r(1 - r^2), θ' = ω, Θ(x, y) = atan2(y, x) (g = x)."""
    m = get_model("radial_clock")
    xs = np.linspace(-2, 2, 21)
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    x0 = np.column_stack([X.ravel(), Y.ravel()])
    keep = np.hypot(x0[:, 0], x0[:, 1]) > 0.05
    pb = _problem(m, 40.0, 1e-11)
    theta = compute_phases(pb, x0[keep]).phase
    exact = np.mod(np.arctan2(x0[keep, 1], x0[keep, 0]), 2 * np.pi)
    assert np.max(geodesic_distance(theta, exact)) < 1e-6


def test_origin_of_radial_clock_is_phaseless():
    m = get_model("radial_clock")
    res = compute_phases(_problem(m, 40.0, 1e-10), np.zeros((1, 2)))
    assert np.isnan(res.phase[0])  # the average vanishes at the fixed point


def test_pure_relative_tolerance_with_zero_states_runs(rng):
    """atol 1e-300 with state components exactly 0 must not break step control."""
    m = get_model("vdp")
    x0 = np.array([[0.5, 0.0], [0.0, 0.0001], [-0.25, 0.0]])
    res = ode_fourier_averages(m, x0, m.parameter_vector(), omega=m.omega0_paper, observable=1,
                               t_end=100.0, t_window=0.0, integrator=Integrator("RK45", 1e-6,
                                                                                1e-300))
    assert np.all(res.status == 0)
    assert np.all(res.nfev < 20_000)


@pytest.mark.parametrize("name", [m.name for m in all_models() if m.kind == "map"])
def test_map_phase_matches_plain_loop(name, rng):
    m = get_model(name)
    x0 = np.column_stack([rng.uniform(0, 1, 4), rng.uniform(0, 1, 4)])
    pb = PhaseProblem(m, tuple(m.parameter_vector()), m.omega0_paper, 1, 300, "full",
                      Integrator(), m.domain_radius)
    ours = compute_phases(pb, x0).phase
    ref = [naive.map_phase(m, x, m.parameter_vector(), omega=m.omega0_paper, observable=1,
                           n_iter=300) for x in x0]
    assert np.max(geodesic_distance(ours, ref)) < 1e-11


def test_escaping_trajectory_gets_nan_and_does_not_stop_the_batch():
    m = get_model("vdp")
    pb = PhaseProblem(m, tuple(m.parameter_vector()), m.omega0_paper, 1, 50.0, "full",
                      Integrator("DOP853", 1e-8), 5.0)
    res = compute_phases(pb, np.array([[1.0, 0.0], [10.0, 0.0], [-1.0, 0.5]]))
    assert res.status.tolist() == [0, 1, 0]
    assert np.isnan(res.phase[1]) and np.all(np.isfinite(res.phase[[0, 2]]))


def test_batch_equals_one_trajectory_at_a_time_and_duplicates_agree(rng):
    m = get_model("lorenz")
    x0 = np.column_stack([rng.uniform(-48.8, -48.75, 6), np.full(6, 100.0), np.full(6, 319.0)])
    x0 = np.vstack([x0, x0[:2]])
    pb = _problem(m, 5.0, 1e-9, "full")
    batch = compute_phases(pb, x0).phase
    single = np.array([compute_phases(pb, x[None, :]).phase[0] for x in x0])
    assert np.array_equal(batch, single)
    assert np.array_equal(batch[:2], batch[-2:])


def test_result_independent_of_chunking_and_workers(rng):
    m = get_model("vdp")
    x0 = rng.uniform(-2, 2, size=(101, 2))
    pb = _problem(m, 30.0, 1e-8, "full")
    ref, _ = run_phases(pb, x0, workers=1, chunk_size=101, progress=False)
    for workers, chunk in ((2, 7), (2, 1), (1, 13)):
        res, _ = run_phases(pb, x0, workers=workers, chunk_size=chunk, progress=False)
        assert np.array_equal(res.phase, ref.phase)
        assert np.array_equal(res.nfev, ref.nfev)
