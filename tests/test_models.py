"""Conformance over the registry: every model's rhs, Jacobian and limit cycle."""

import numpy as np
import pytest

from fractaliso_cli.analysis.cycle import map_circle, ode_cycle
from fractaliso_cli.integrate.api import Integrator
from fractaliso_cli.models import all_models, get_model, register

MODELS = [m.name for m in all_models()]
CYCLIC = [m.name for m in all_models() if m.reference is not None]
ODES = [m.name for m in all_models() if m.kind == "ode" and m.reference is not None]

# Paper's printed frequencies (Table table_simu) and the accurate values (DOP853 rtol 1e-11,
# Poincaré sections; team errata sheet).  Copied here so the test does not trust the registry.
ACCURATE_OMEGA0 = {
    "vdp": 0.9429558474, "lorenz": 15.45463607, "ml_square_wave": 0.008906246616,
    "ml_elliptic": 0.003701192794, "ml_parabolic": 0.07513273223,
    "hindmarsh_rose": 0.01458574983, "fitzhugh_rinzel": 0.008218037381,
    "plant": 0.0005822172974, "radial_clock": 1.0,
}
PAPER_OMEGA0 = {
    "vdp": 0.942958, "lorenz": 15.4547, "ml_square_wave": 0.008870246, "ml_elliptic": 0.0037015,
    "ml_parabolic": 0.075131, "hindmarsh_rose": 0.014586, "fitzhugh_rinzel": 0.008218,
    "plant": 0.00058225, "mezic_map": 1.53828241, "fig1b_map": 3.52690624,
}


def _near_cycle_states(model, rng, k=10):
    base = np.array(model.reference.point) if model.reference else np.ones(model.dim)
    scale = np.maximum(np.abs(base), 1e-2)
    return base + 0.05 * scale * rng.standard_normal((k, model.dim))


@pytest.mark.parametrize("name", CYCLIC)
def test_rhs_finite_at_reference_point(name):
    m = get_model(name)
    rhs, _ = m.compiled()
    dx = np.empty(m.dim)
    rhs(np.array(m.reference.point), m.parameter_vector(), dx)
    assert np.all(np.isfinite(dx))


@pytest.mark.parametrize("name", MODELS)
def test_jacobian_matches_central_differences(name, rng):
    m = get_model(name)
    rhs, jac = m.compiled()
    p = m.parameter_vector()
    n = m.dim
    for x in _near_cycle_states(m, rng):
        J = np.empty((n, n))
        jac(x, p, J)
        Jfd = np.empty((n, n))
        for j in range(n):
            h = 1e-6 * max(abs(x[j]), 1.0)
            fp, fm = np.empty(n), np.empty(n)
            xp, xm = x.copy(), x.copy()
            xp[j] += h
            xm[j] -= h
            rhs(xp, p, fp)
            rhs(xm, p, fm)
            Jfd[:, j] = (fp - fm) / (2 * h)
        row_scale = np.maximum(np.abs(Jfd).max(axis=1, keepdims=True), 1e-12)
        np.testing.assert_array_less(np.abs(J - Jfd) / row_scale, 1e-5)


@pytest.mark.parametrize("name", ODES)
def test_cycle_frequency_matches_accurate_value(name):
    m = get_model(name)
    c = ode_cycle(m, m.parameter_vector(), np.array(m.reference.point),
                  period_guess=2 * np.pi / m.omega0_paper, observable=m.index(m.observable),
                  integrator=Integrator("DOP853", 1e-11, 1e-12), n_points=50,
                  range_samples=20_000)
    # 7 significant digits (the requirement); the method gives about 10.
    assert c.omega0 == pytest.approx(ACCURATE_OMEGA0[name], rel=5e-8)
    # The cycle points really lie on the cycle: one period maps each onto itself.
    assert c.return_error < 1e-8


@pytest.mark.parametrize("name", sorted(PAPER_OMEGA0))
def test_paper_frequencies_recorded(name):
    assert get_model(name).omega0_paper == PAPER_OMEGA0[name]


def test_mezic_map_rotation_number_to_nine_digits():
    """Errata 13: nu0 = 0.2448251956; the paper's 0.24482525 is off in the 8th digit."""
    m = get_model("mezic_map")
    c = map_circle(m, m.parameter_vector(), np.array([0.24, 0.7]), observable=1,
                   angle_variable=1, n_transient=100_000, n_average=2_000_000)
    assert 1.0 / c.period == pytest.approx(0.2448251956, abs=5e-10)
    assert 0.23717 - 1e-4 < c.ranges[0, 0] and c.ranges[0, 1] < 0.25272 + 1e-4


def test_fig1b_map_rotation_number_is_nu0():
    m = get_model("fig1b_map")
    c = map_circle(m, m.parameter_vector(), np.array([0.1, 0.3]), observable=1,
                   angle_variable=1, n_transient=1000, n_average=200_000)
    assert 1.0 / c.period == pytest.approx(0.5613245623, abs=1e-10)


def test_registry_refuses_duplicates():
    with pytest.raises(ValueError, match="already registered"):
        register(get_model("vdp"))


def test_unknown_model_names_the_choices():
    with pytest.raises(KeyError, match="available models: .*lorenz"):
        get_model("lorentz")


def test_unknown_parameter_override_is_refused():
    with pytest.raises(ValueError, match="no parameter 'rr'"):
        get_model("lorenz").parameter_vector({"rr": 28})
