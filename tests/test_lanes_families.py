"""Lane kernels of the adaptive horizon, the FTLE (variational system), sampling and maps
(averages and FTLE) against the scalar kernels: bitwise equal, whatever the grouping into
lanes."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from fractaliso_cli.analysis.phase import PhaseProblem, compute_phases
from fractaliso_cli.config import load_config
from fractaliso_cli.experiments.common import resolve_model
from fractaliso_cli.integrate.api import (
    Integrator,
    ftle,
    map_fourier_averages,
    ode_adaptive_averages,
    sample_trajectories,
)
from fractaliso_cli.models import all_models, get_model

CONFIGS = Path(__file__).resolve().parent.parent / "configs"
ODE_MODELS = [m.name for m in all_models() if m.kind == "ode"]
MAP_MODELS = [m.name for m in all_models() if m.kind == "map"]
ADAPTIVE_FIELDS = ("average", "status", "nfev", "final_state", "horizon", "converged")
FTLE_FIELDS = ("ftle", "status", "nfev", "final_state")


def _points(model, rng, m, spread):
    x = np.array(model.reference.point) if model.reference else np.ones(model.dim)
    return x + spread * np.maximum(np.abs(x), 1.0) * rng.standard_normal((m, model.dim))


def _adaptive(model, x0, params, omega, integ, lanes, *, periods=6, tol=1e-3, settle=2,
              radius=None):
    period = 2.0 * np.pi / omega
    return ode_adaptive_averages(model, x0, params, omega=omega,
                                 observable=model.index(model.observable), t_min=2.0 * period,
                                 t_max=periods * period, tol=tol, settle=settle,
                                 integrator=integ, radius=radius, lanes=lanes)


def _assert_same(a, b, fields, rows=slice(None)):
    for f in fields:
        np.testing.assert_array_equal(getattr(a, f)[rows], getattr(b, f)[rows], err_msg=f)


@pytest.mark.parametrize("name", ODE_MODELS)
def test_adaptive_lanes_equal_scalar_on_every_builtin_ode(name, rng):
    """Both methods, 8 lanes: trajectories that settle early, late or not at all."""
    model = get_model(name)
    x0 = _points(model, rng, 11, 0.05)
    params = model.parameter_vector()
    omega = model.omega0_paper or 1.0
    for method in ("RK45", "DOP853"):
        integ = Integrator(method, model.rtol, model.atol)
        ref = _adaptive(model, x0, params, omega, integ, 1)
        got = _adaptive(model, x0, params, omega, integ, 8)
        assert ref.lanes == 1 and got.lanes == 8
        assert np.all(ref.status == 0), (name, method)
        _assert_same(got, ref, ADAPTIVE_FIELDS)


def test_adaptive_grouping_chunking_and_lane_count_do_not_matter(rng):
    model = get_model("vdp")
    x0 = _points(model, rng, 23, 0.5)
    x0[[3, 10, 17]] = [[1e-6, 0.0], [1e-3, 0.0], [1e-2, 0.0]]  # slow, from the fixed point
    params, omega = model.parameter_vector(), model.omega0_paper
    integ = Integrator("DOP853", 1e-8, 1e-50)
    ref = _adaptive(model, x0, params, omega, integ, 1, periods=8, tol=1e-4)
    assert 0 < np.count_nonzero(ref.converged) < len(x0)  # a mix of horizons in each group
    assert len(set(ref.horizon.tolist())) >= 4
    perm = rng.permutation(len(x0))
    got = _adaptive(model, x0[perm], params, omega, integ, 8, periods=8, tol=1e-4)
    for f in ADAPTIVE_FIELDS:
        np.testing.assert_array_equal(getattr(got, f), getattr(ref, f)[perm], err_msg=f)
    for size in (1, 5, 8, 9):
        parts = [_adaptive(model, x0[i:i + size], params, omega, integ, 4, periods=8,
                           tol=1e-4) for i in range(0, len(x0), size)]
        for f in ADAPTIVE_FIELDS:
            np.testing.assert_array_equal(np.concatenate([getattr(p, f) for p in parts]),
                                          getattr(ref, f), err_msg=f)


def test_adaptive_mixed_group_with_escapes_failures_and_early_finishers():
    """Escapes at the start and on the way, steps running out, and settling after 2 or 12
    periods, in one lane group; every output is the same (a point outside the domain at the
    start reports a zero average on both paths)."""
    model = get_model("vdp")
    params, omega = model.parameter_vector(), model.omega0_paper
    x0 = np.array([[0.0, 2.17], [1e-9, 0.0], [50.0, 50.0], [np.nan, 0.0], [3.0, -3.0],
                   [9.5, 0.0], [0.1, 0.1], [-2.0, 4.0], [0.0, 2.0], [2.5, 2.5], [1e3, 0.0]])
    outside = ~(np.isfinite(x0).all(axis=1) & (np.abs(x0) <= 10.0).all(axis=1))
    for method in ("RK45", "DOP853"):
        for max_steps, settle in ((0, 0), (0, 2), (150, 2), (100_000, 2), (100_000, 0)):
            integ = Integrator(method, 1e-8, 1e-50, max_steps=max_steps)
            ref = _adaptive(model, x0, params, omega, integ, 1, periods=12, tol=1e-5,
                            settle=settle, radius=10.0)
            for lanes in (4, 8):
                got = _adaptive(model, x0, params, omega, integ, lanes, periods=12, tol=1e-5,
                                settle=settle, radius=10.0)
                _assert_same(got, ref, ADAPTIVE_FIELDS)
                assert np.all(got.average[outside] == 0)
            assert 1 in ref.status
            if max_steps == 150:
                assert 3 in ref.status


def test_adaptive_lanes_through_compute_phases_and_a_user_model(rng):
    cfg, _ = load_config(CONFIGS / "user_vdp.toml")
    model, params = resolve_model(cfg)
    omega = 0.942958
    problem = PhaseProblem(model, tuple(float(v) for v in params), omega, 1, 12 * 2 * np.pi /
                           omega, "last_period", Integrator("DOP853", 1e-8, 1e-50),
                           model.domain_radius, adaptive=True, settle_tol=1e-6,
                           min_horizon=2 * 2 * np.pi / omega, lanes=1)
    x0 = rng.uniform(-3, 3, (13, 2))
    ref = compute_phases(problem, x0)
    got = compute_phases(dataclasses.replace(problem, lanes=8), x0)
    for f in ("phase", "status", "nfev", "horizon", "converged"):
        np.testing.assert_array_equal(getattr(got, f), getattr(ref, f), err_msg=f)


@pytest.mark.parametrize("name", ["lorenz", "vdp", "fitzhugh_rinzel", "ml_parabolic"])
def test_ftle_lanes_equal_scalar(name, rng):
    model = get_model(name)
    x0 = _points(model, rng, 11, 0.1)
    horizon = 3.0 * 2.0 * np.pi / model.omega0_paper
    for method in ("RK45", "DOP853"):
        integ = Integrator(method, model.rtol, model.atol)
        ref = ftle(model, x0, model.parameter_vector(), horizon=horizon, integrator=integ,
                   lanes=1)
        assert np.all(ref.status == 0) and np.all(np.isfinite(ref.ftle))
        for lanes in (4, 8):
            got = ftle(model, x0, model.parameter_vector(), horizon=horizon, integrator=integ,
                       lanes=lanes)
            _assert_same(got, ref, FTLE_FIELDS)


def test_ftle_lanes_mixed_group_rescaling_and_user_model(rng):
    """Escapes, steps running out, M rescaled many times (Lorenz over 40 time units), a
    permuted batch, and a user-defined model."""
    model = get_model("lorenz")
    params = model.parameter_vector()
    x0 = _points(model, rng, 13, 0.2)
    x0[3] = [np.nan, 0.0, 0.0]
    x0[7] = [1e9, 1e9, 1e9]
    for max_steps in (40, 1_000_000):
        integ = Integrator("DOP853", 1e-9, 1e-300, max_steps=max_steps)
        ref = ftle(model, x0, params, horizon=40.0, integrator=integ, lanes=1)
        assert {1, 3 if max_steps == 40 else 0} <= set(ref.status.tolist())
        perm = rng.permutation(len(x0))
        got = ftle(model, x0[perm], params, horizon=40.0, integrator=integ, lanes=8)
        for f in FTLE_FIELDS:
            np.testing.assert_array_equal(getattr(got, f), getattr(ref, f)[perm], err_msg=f)
    cfg, _ = load_config(CONFIGS / "user_vdp.toml")
    user, uparams = resolve_model(cfg)
    ux0 = rng.uniform(-3, 3, (9, 2))
    integ = Integrator("RK45", 1e-8, 1e-50)
    ref = ftle(user, ux0, uparams, horizon=20.0, integrator=integ, lanes=1)
    _assert_same(ftle(user, ux0, uparams, horizon=20.0, integrator=integ, lanes=8), ref,
                 FTLE_FIELDS)


@pytest.mark.parametrize("name", MAP_MODELS)
def test_map_lanes_equal_scalar_on_every_builtin_map(name, rng):
    model = get_model(name)
    x0 = _points(model, rng, 21, 0.3)
    x0[4] = [np.nan, 0.0]
    x0[9] = [2e8, 0.5]
    params = model.parameter_vector()
    obs = model.index(model.observable)
    for n_window in (0, 150):
        ref = map_fourier_averages(model, x0, params, omega=model.omega0_paper,
                                   observable=obs, n_iter=400, n_window=n_window, lanes=1)
        assert 1 in ref.status
        for lanes in (4, 8):
            got = map_fourier_averages(model, x0, params, omega=model.omega0_paper,
                                       observable=obs, n_iter=400, n_window=n_window,
                                       lanes=lanes)
            assert got.lanes == lanes
            _assert_same(got, ref, ("average", "status", "final_state"))


def _doubling_user_map(rng):
    """The user map with gamma = -1, which makes x double per iteration, and 19 points: the
    orbits leave a radius of 1e30 at different iterations, except the fixed point (0, 0)
    at rows 5 and 13.  Returns (model, params, x0)."""
    cfg, _ = load_config(CONFIGS / "user_map.toml")
    model, params = resolve_model(cfg)
    params = np.array(params, dtype=np.float64)
    params[1] = -1.0
    x0 = rng.uniform(0.0, 1.0, (19, 2)) ** 8
    x0[[5, 13]] = 0.0
    return model, params, x0


def test_map_lanes_on_a_user_map_with_escapes_on_the_way(rng):
    model, params, x0 = _doubling_user_map(rng)
    omega, obs = 1.53828241, model.index("y")
    ref = map_fourier_averages(model, x0, params, omega=omega, observable=obs, n_iter=300,
                               n_window=20, radius=1e30, lanes=1)
    assert ref.status.tolist().count(0) == 2 and 1 in ref.status
    perm = rng.permutation(len(x0))
    got = map_fourier_averages(model, x0[perm], params, omega=omega, observable=obs,
                               n_iter=300, n_window=20, radius=1e30, lanes=8)
    for f in ("average", "status", "final_state"):
        np.testing.assert_array_equal(getattr(got, f), getattr(ref, f)[perm], err_msg=f)


@pytest.mark.parametrize("name", MAP_MODELS)
def test_map_ftle_lanes_equal_scalar(name, rng):
    """The Jacobian products of a map in lanes: bitwise the scalar kernel's, with an orbit
    outside the domain at the start, one that leaves it on the way (a user map whose x
    doubles per iteration) and a permuted batch; M is rescaled many times over 3000
    iterations."""
    model = get_model(name)
    x0 = _points(model, rng, 21, 0.3)
    x0[4] = [np.nan, 0.0]
    params = model.parameter_vector()
    ref = ftle(model, x0, params, horizon=3000, lanes=1)
    assert ref.status[4] == 1 and np.isfinite(ref.ftle[0])
    for lanes in (4, 8):
        perm = rng.permutation(len(x0))
        got = ftle(model, x0[perm], params, horizon=3000, lanes=lanes)
        for f in FTLE_FIELDS:
            np.testing.assert_array_equal(getattr(got, f), getattr(ref, f)[perm], err_msg=f)


def test_map_ftle_lanes_with_escapes_on_the_way(rng):
    model, params, x0 = _doubling_user_map(rng)
    ref = ftle(model, x0, params, horizon=300, radius=1e30, lanes=1)
    assert ref.status.tolist().count(0) == 2 and 1 in ref.status
    got = ftle(model, x0, params, horizon=300, radius=1e30, lanes=8)
    _assert_same(got, ref, FTLE_FIELDS)


@pytest.mark.parametrize("name", ["lorenz", "vdp"])
def test_sampling_lanes_equal_scalar(name, rng):
    """States at given times in lanes: output times that repeat and start at 0, a point
    outside the domain, one whose steps run out, NaN written after each failure."""
    model = get_model(name)
    params = model.parameter_vector()
    x0 = _points(model, rng, 13, 0.2)
    x0[5] = 1e9
    times = np.array([0.0, 0.0, 0.3, 0.7, 0.7, 1.1, 2.5, 4.0])
    for method, max_steps in (("DOP853", 1_000_000), ("RK45", 60)):
        integ = Integrator(method, 1e-9, 1e-12, max_steps=max_steps)
        ref, ref_status = sample_trajectories(model, x0, params, times, integrator=integ,
                                              radius=1e6, lanes=1)
        assert 1 in ref_status and (max_steps > 100 or 3 in ref_status)
        perm = rng.permutation(len(x0))
        for lanes in (4, 8):
            got, status = sample_trajectories(model, x0[perm], params, times,
                                              integrator=integ, radius=1e6, lanes=lanes)
            np.testing.assert_array_equal(status, ref_status[perm])
            np.testing.assert_array_equal(got, ref[perm])
