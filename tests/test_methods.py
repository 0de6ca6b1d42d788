"""Runge–Kutta methods as data: every tableau integrates to its order, Tsitouras 5(4) gives
the reference phases, and the kernels' buffers follow the largest tableau."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from fractaliso_cli.analysis.phase import PhaseProblem, compute_phases, geodesic_distance
from fractaliso_cli.config import load_config
from fractaliso_cli.experiments.common import resolve_model
from fractaliso_cli.integrate import api, tableaus
from fractaliso_cli.integrate.api import Integrator, sample_trajectories
from fractaliso_cli.models import get_model
from fractaliso_cli.models.observable import observable_of

from . import naive

CONFIGS = Path(__file__).resolve().parent.parent / "configs"


def test_dormand_prince_coefficients_are_scipys_bit_for_bit():
    """The tableaus module writes them out (so that it does not import scipy); they are
    scipy's doubles, every one."""
    from scipy.integrate._ivp import dop853_coefficients as dop
    from scipy.integrate._ivp.rk import RK45

    n = dop.N_STAGES
    d, r = tableaus.DOP853, tableaus.RK45
    for ours, theirs in ((d.A, dop.A[:n, :n]), (d.B, dop.B), (d.C, dop.C[:n]), (d.E, dop.E5),
                         (d.E3, dop.E3), (r.A[:, :RK45.A.shape[1]], RK45.A), (r.B, RK45.B),
                         (r.C, RK45.C), (r.E, RK45.E)):
        assert ours.dtype == np.float64 and np.array_equal(ours, theirs)
    assert np.all(r.A[:, RK45.A.shape[1]:] == 0.0)


@pytest.mark.parametrize("name", tableaus.METHODS)
def test_tableau_is_consistent(name):
    """Row sums of A are the nodes c, the weights sum to 1, the error weights to 0."""
    tab = tableaus.TABLEAUS[name]
    np.testing.assert_allclose(tab.A.sum(axis=1), tab.C, atol=1e-14)
    assert abs(tab.B.sum() - 1.0) < 1e-14
    assert abs(tab.E.sum()) < 1e-14
    assert tab.A.shape[0] == tab.n_stages and len(tab.E) == tab.n_stages + 1
    assert np.all(np.triu(tab.A) == 0.0)  # explicit


@pytest.mark.parametrize("name", tableaus.METHODS)
def test_observed_order_on_the_harmonic_oscillator(name):
    """Van der Pol at mu = 0 is x' = y, y' = -x, x(t) = x0 cos t + y0 sin t.  With fixed steps
    (max_step = first_step = h, a tolerance every step passes) halving h divides the error at
    t = 10 by 2^order."""
    tab = tableaus.TABLEAUS[name]
    m = get_model("vdp")
    x0 = np.array([[1.0, 0.5]])
    t = 10.0
    exact = np.array([np.cos(t) + 0.5 * np.sin(t), -np.sin(t) + 0.5 * np.cos(t)])
    steps = (10, 20, 40) if tab.order > 6 else (40, 80, 160)
    errors = []
    for k in steps:
        h = t / k
        integ = Integrator(name, 1e3, 1e3, first_step=h, max_step=h)
        states, status = sample_trajectories(m, x0, np.array([0.0]), [t], integrator=integ,
                                             lanes=1)
        assert status[0] == 0
        errors.append(np.max(np.abs(states[0, -1] - exact)))
    observed = np.log2(errors[-2] / errors[-1])
    assert abs(observed - tab.order) < 0.3, (errors, observed)


def _tsit5_against_scipy(model, params, x0, horizon, observable, window_start=0.0):
    pb = PhaseProblem(model, tuple(params), model.omega0_paper or 1.0, observable, horizon,
                      "full" if window_start == 0.0 else "last_period",
                      Integrator("Tsit5", 1e-13, 1e-300), model.domain_radius)
    ours = compute_phases(pb, x0).phase
    ref = [naive.ode_phase(model, x, np.asarray(params), omega=pb.omega0,
                           observable=observable, t_end=horizon, t_window=pb.window_start,
                           rtol=1e-13) for x in x0]
    return np.max(geodesic_distance(ours, ref))


@pytest.mark.parametrize("name, horizon", [
    ("lorenz", 20.0), pytest.param("fitzhugh_rinzel", 400.0, marks=pytest.mark.slow)])
def test_tsit5_phases_match_solve_ivp(name, horizon, rng):
    """Within 1e-10 rad of scipy's DOP853 at rtol 1e-13 (the same tolerance for both)."""
    m = get_model(name)
    base = np.array(m.reference.point)
    x0 = base + 0.02 * np.maximum(np.abs(base), 0.1) * rng.standard_normal((2, m.dim))
    assert _tsit5_against_scipy(m, m.parameter_vector(), x0, horizon,
                                m.index(m.observable)) < 1e-10


@pytest.mark.slow
def test_tsit5_phases_of_a_user_model(rng):
    cfg, _ = load_config(CONFIGS / "user_vdp.toml")
    model, params = resolve_model(cfg)
    x0 = rng.uniform(-2.0, 2.0, (2, 2))
    model = dataclasses.replace(model, omega0_paper=0.942958) \
        if model.omega0_paper is None else model
    assert _tsit5_against_scipy(model, params, x0, 60.0, model.index("y")) < 1e-10


def _four_rk4_substeps() -> tableaus.Tableau:
    """A 16-stage method: four classical RK4 steps of h/4 as one tableau, with the four
    Euler substeps as its (first-order) error estimate."""
    a4 = np.array([[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1, 0]])
    b4 = np.array([1, 2, 2, 1]) / 6.0
    c4 = np.array([0, 0.5, 0.5, 1.0])
    A = np.zeros((16, 16))
    for q in range(4):
        for r in range(4):
            i = 4 * q + r
            for qq in range(q):
                A[i, 4 * qq:4 * qq + 4] = b4 / 4.0
            A[i, 4 * q:4 * q + 4] = a4[r] / 4.0
    B = np.tile(b4, 4) / 4.0
    C = np.concatenate([(q + c4) / 4.0 for q in range(4)])
    euler = np.zeros(16)
    euler[::4] = 0.25
    E = np.concatenate([B - euler, [0.0]])
    return tableaus.Tableau("Rk4x4", 4, 1, A, B, C, E, np.zeros(17))


def test_the_stage_buffer_follows_the_largest_tableau(monkeypatch):
    """A complex observable (Im g stored after the real parts of every stage) on a 16-stage
    method: the phases are DOP853's, so no stage overwrote another's imaginary part."""
    fake = _four_rk4_substeps()
    monkeypatch.setitem(tableaus.TABLEAUS, fake.name, fake)
    monkeypatch.setattr(api, "METHODS", (*tableaus.METHODS, fake.name))
    m = get_model("vdp")
    g = observable_of(m, "x + 1j*y")
    x0 = np.array([[1.0, 0.5], [-2.0, 1.5], [0.3, -2.2]])
    kw = dict(omega=m.omega0_paper, observable=g, t_end=30.0, t_window=0.0, lanes=1)
    ref = api.ode_fourier_averages(m, x0, m.parameter_vector(),
                                   integrator=Integrator("DOP853", 1e-12, 1e-300), **kw)
    got = api.ode_fourier_averages(m, x0, m.parameter_vector(),
                                   integrator=Integrator(fake.name, 1e-9, 1e-300), **kw)
    assert api.kernels(m, fake.name, 1, g).STRIDE == 16
    assert np.all(got.status == 0)
    np.testing.assert_allclose(np.angle(got.average), np.angle(ref.average), atol=1e-6)
    assert np.all(np.abs(got.average.imag) > 1e-3)  # Im g counted
