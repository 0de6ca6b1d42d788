"""Lane kernels (L trajectories in lockstep) against the scalar kernels: bitwise equal."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fractaliso_cli.config import load_config
from fractaliso_cli.experiments.common import resolve_model
from fractaliso_cli.integrate import lanes as lanes_mod
from fractaliso_cli.integrate.api import (
    FourierContinuation,
    Integrator,
    ode_fourier_averages,
    ode_fourier_continue,
)
from fractaliso_cli.models import all_models, get_model

CONFIGS = Path(__file__).resolve().parent.parent / "configs"
ODE_MODELS = [m.name for m in all_models() if m.kind == "ode"]
METHODS = ("RK45", "DOP853")


def _setup(model, rng, m=13, spread=0.05):
    """m points around the model's reference cycle, its parameters and a short run."""
    x = np.array(model.reference.point) if model.reference else np.ones(model.dim)
    scale = np.maximum(np.abs(x), 1.0)
    x0 = x + spread * scale * rng.standard_normal((m, model.dim))
    omega = model.omega0_paper or 1.0
    period = 2.0 * np.pi / omega
    return x0, model.parameter_vector(), omega, period


def _run(model, x0, params, omega, t_end, t_window, integrator, lanes, radius=None):
    return ode_fourier_averages(model, x0, params, omega=omega,
                                observable=model.index(model.observable), t_end=t_end,
                                t_window=t_window, integrator=integrator, radius=radius,
                                lanes=lanes)


def _assert_same(a, b):
    np.testing.assert_array_equal(a.average, b.average)
    np.testing.assert_array_equal(a.status, b.status)
    np.testing.assert_array_equal(a.nfev, b.nfev)
    np.testing.assert_array_equal(a.final_state, b.final_state)


@pytest.mark.parametrize("name", ODE_MODELS)
def test_lanes_equal_scalar_on_every_builtin_ode(name, rng):
    """Both windows and both methods, 8 lanes, bitwise equal to the scalar kernels."""
    model = get_model(name)
    x0, params, omega, period = _setup(model, rng)
    for method in METHODS:
        integ = Integrator(method, model.rtol, model.atol)
        for t_window in (0.0, period):
            t_end = 2.0 * period
            ref = _run(model, x0, params, omega, t_end, t_window, integ, 1)
            got = _run(model, x0, params, omega, t_end, t_window, integ, 8)
            assert ref.lanes == 1 and got.lanes == 8
            assert np.all(ref.status == 0), (name, method)
            _assert_same(got, ref)


def test_sixteen_lanes_equal_scalar(rng):
    """lanes = 16 (two AVX-512 registers per step), on 37 rows: two full groups and a partly
    filled third, bitwise the scalar kernels."""
    model = get_model("vdp")
    x0, params, omega, period = _setup(model, rng, m=37)
    integ = Integrator("DOP853", model.rtol, model.atol)
    ref = _run(model, x0, params, omega, 2.0 * period, 0.0, integ, 1)
    got = _run(model, x0, params, omega, 2.0 * period, 0.0, integ, 16)
    assert got.lanes == 16 and np.all(ref.status == 0)
    _assert_same(got, ref)


def test_lanes_equal_scalar_on_a_user_model(rng):
    cfg, _ = load_config(CONFIGS / "user_vdp.toml")
    model, params = resolve_model(cfg)
    x0 = rng.uniform(-3, 3, (21, 2))
    omega = 0.942958
    for method in METHODS:
        integ = Integrator(method, 1e-6, 1e-50)
        for t_window in (0.0, 40.0 - 2 * np.pi / omega):
            ref = _run(model, x0, params, omega, 40.0, t_window, integ, 1)
            for lanes in (4, 8):
                _assert_same(_run(model, x0, params, omega, 40.0, t_window, integ, lanes), ref)


def test_grouping_chunking_and_lane_count_do_not_matter(rng):
    """Permuted rows, split batches and 4 or 8 lanes give the same bits per trajectory."""
    model = get_model("lorenz")
    x0, params, omega, period = _setup(model, rng, m=29, spread=0.2)
    integ = Integrator("DOP853", 1e-9, 1e-300)
    t_end = 6.0 * period
    ref = _run(model, x0, params, omega, t_end, 0.0, integ, 1)
    perm = rng.permutation(len(x0))
    got = _run(model, x0[perm], params, omega, t_end, 0.0, integ, 8)
    np.testing.assert_array_equal(got.average, ref.average[perm])
    np.testing.assert_array_equal(got.nfev, ref.nfev[perm])
    for size in (1, 3, 7, 8, 9):
        parts = [_run(model, x0[i:i + size], params, omega, t_end, 0.0, integ, 4)
                 for i in range(0, len(x0), size)]
        np.testing.assert_array_equal(np.concatenate([p.average for p in parts]), ref.average)
        np.testing.assert_array_equal(np.concatenate([p.nfev for p in parts]), ref.nfev)


def test_mixed_group_with_escapes_failures_and_early_finishers(rng):
    """One lane group holding trajectories that escape at the start or on the way, run out
    of steps, start beyond the horizon's needs, and have wildly different step sizes."""
    model = get_model("vdp")
    params = model.parameter_vector()
    omega = model.omega0_paper
    x0 = np.array([[0.0, 2.17], [1e-9, 0.0], [50.0, 50.0], [np.nan, 0.0], [3.0, -3.0],
                   [9.5, 0.0], [0.1, 0.1], [-2.0, 4.0], [0.0, 2.0], [2.5, 2.5], [1e3, 0.0]])
    for method in METHODS:
        for max_steps in (60, 10_000):
            integ = Integrator(method, 1e-8, 1e-50, max_steps=max_steps)
            ref = _run(model, x0, params, omega, 30.0, 20.0, integ, 1, radius=10.0)
            got = _run(model, x0, params, omega, 30.0, 20.0, integ, 8, radius=10.0)
            _assert_same(got, ref)
            assert {1, 3 if max_steps == 60 else 0} <= set(ref.status.tolist())
    # step underflow next to rows already at the horizon and an escaped one
    cont = FourierContinuation.start(x0[:6])
    cont.t[:] = [1e6, 1e6 + 2.0, 1e6, 1e6 + 0.5, 1e6, 1e6]
    integ = Integrator("RK45", 1e-6, 1e-50, max_step=1e-12)
    res = {lanes: ode_fourier_continue(model, cont, params, omega=omega, observable=1,
                                       t_end=1e6 + 1.0, t_window=0.0, integrator=integ,
                                       radius=10.0, lanes=lanes) for lanes in (1, 8)}
    assert {0, 1, 2} <= set(res[1].status.tolist())
    for field in ("t", "state", "h", "acc", "status", "nfev"):
        np.testing.assert_array_equal(getattr(res[8], field), getattr(res[1], field))


def test_continuation_with_lanes_equals_scalar(rng):
    model = get_model("fitzhugh_rinzel")
    x0, params, omega, period = _setup(model, rng, m=11)
    integ = Integrator("DOP853", 1e-6, 1e-300)
    obs = model.index(model.observable)
    out = {}
    for lanes in (1, 8):
        cont = FourierContinuation.start(x0)
        for t_end in (1.5 * period, 3.0 * period):
            cont = ode_fourier_continue(model, cont, params, omega=omega, observable=obs,
                                        t_end=t_end, t_window=period, integrator=integ,
                                        lanes=lanes)
        out[lanes] = cont
    for field in ("t", "state", "h", "acc", "status", "nfev"):
        np.testing.assert_array_equal(getattr(out[8], field), getattr(out[1], field))


def test_lane_selection(monkeypatch):
    monkeypatch.delenv(lanes_mod.ENV_VAR, raising=False)
    assert lanes_mod.resolve_lanes(1) == 1
    assert lanes_mod.resolve_lanes("4") == 4
    assert lanes_mod.resolve_lanes("auto") in (4, 8)
    assert lanes_mod.resolve_lanes("auto", batch_size=1) == 1
    monkeypatch.setenv(lanes_mod.ENV_VAR, "1")
    assert lanes_mod.resolve_lanes("auto") == 1
    assert lanes_mod.resolve_lanes(8) == 8
    with pytest.raises(ValueError):
        lanes_mod.resolve_lanes(3)


@pytest.mark.parametrize("features, expected", [
    ({"avx512f": True, "avx2": True}, 8), ({"avx512f": False, "avx2": True}, 8),
    ({"avx2": False, "sse4.2": True}, 4), ({}, 4)])
def test_auto_lanes_follow_the_measured_table(monkeypatch, features, expected):
    """auto's count by the widest vector extension (lanes.AUTO_LANES, measured with
    benchmarks/bench_lane_count.py)."""
    import llvmlite.binding as llvm

    monkeypatch.setattr(llvm, "get_host_cpu_features", lambda: features)
    lanes_mod.host_lanes.cache_clear()
    try:
        assert lanes_mod.host_lanes() == expected
    finally:
        lanes_mod.host_lanes.cache_clear()
