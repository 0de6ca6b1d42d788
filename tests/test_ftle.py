"""Finite-time Lyapunov exponents against closed forms, finite differences and a published
value; the Fig. 3 pair against the independent reference."""

import numpy as np
import pytest
from scipy.linalg import expm
from typer.testing import CliRunner

from fractaliso_cli.cli import app
from fractaliso_cli.integrate.api import Integrator, ftle, sample_trajectories
from fractaliso_cli.integrate.lanes import host_lanes
from fractaliso_cli.models import get_model

runner = CliRunner()


@pytest.mark.parametrize("params", [
    {"a": -1.0, "b": 0.0, "c": 0.0, "d": 0.5},  # diagonal
    {"a": -1.0, "b": 2.0, "c": 0.0, "d": 0.5},  # non-normal: finite-T FTLE != eigenvalue
    {"a": 0.2, "b": -1.0, "c": 1.0, "d": 0.2},  # rotation with growth
])
def test_linear_system_matches_singular_value_of_the_exponential(params):
    m = get_model("linear")
    p = m.parameter_vector(params)
    A = p.reshape(2, 2)
    for T in (0.5, 3.0):
        got = ftle(m, np.array([[0.3, -0.7]]), p, horizon=T,
                   integrator=Integrator("DOP853", 1e-12)).ftle[0]
        exact = np.log(np.linalg.svd(expm(A * T), compute_uv=False)[0]) / T
        assert got == pytest.approx(exact, rel=1e-7, abs=1e-9)


@pytest.mark.parametrize("params", [
    {"a": -1.0, "b": 0.0, "c": 0.0, "d": -0.2},
    {"a": -1.0, "b": 2.0, "c": 0.0, "d": -0.25},
    {"a": -0.1, "b": -1.0, "c": 1.0, "d": -0.1},
])
def test_linear_system_long_horizon_gives_largest_real_part(params):
    """Stable systems (the state must stay representable); M is rescaled on the way."""
    m = get_model("linear")
    p = m.parameter_vector(params)
    long = ftle(m, np.array([[0.3, -0.7]]), p, horizon=1000.0,
                integrator=Integrator("DOP853", 1e-10)).ftle[0]
    assert long == pytest.approx(np.max(np.linalg.eigvals(p.reshape(2, 2)).real), abs=3e-3)


@pytest.mark.parametrize("name,T", [("vdp", 3.0), ("lorenz", 1.0), ("fitzhugh_rinzel", 50.0),
                                    ("ml_square_wave", 40.0)])
def test_variational_ftle_matches_finite_difference_flow_jacobian(name, T, rng):
    m = get_model(name)
    p = m.parameter_vector()
    base = np.array(m.reference.point)
    for x in base + 0.01 * np.maximum(np.abs(base), 0.1) * rng.standard_normal((2, m.dim)):
        got = ftle(m, x[None, :], p, horizon=T, integrator=Integrator("DOP853", 1e-12)).ftle[0]
        cols = []
        for j in range(m.dim):
            h = 1e-6 * max(abs(x[j]), 1.0)
            e = np.zeros(m.dim)
            e[j] = h
            s, _ = sample_trajectories(m, np.vstack([x + e, x - e]), p, [T],
                                       integrator=Integrator("DOP853", 1e-13, 1e-14))
            cols.append((s[0, 0] - s[1, 0]) / (2 * h))
        fd = np.log(np.linalg.svd(np.array(cols).T, compute_uv=False)[0]) / T
        assert got == pytest.approx(fd, abs=1e-5)


def test_lorenz_classic_parameters_converge_to_published_exponent():
    """Lorenz at r = 28: largest Lyapunov exponent 0.9056 (Sprott, "Chaos and Time-Series
    Analysis", 2003, Table A.1); a band of 0.02 for a single finite trajectory."""
    m = get_model("lorenz")
    p = m.parameter_vector({"r": 28.0})
    got = ftle(m, np.array([[1.0, 1.0, 20.0]]), p, horizon=2000.0,
               integrator=Integrator("DOP853", 1e-9)).ftle[0]
    assert got == pytest.approx(0.9056, abs=0.02)


@pytest.mark.parametrize("name", ["mezic_map", "fig1b_map"])
def test_map_jacobian_product_matches_finite_differences(name, rng):
    m = get_model(name)
    p = m.parameter_vector()
    rhs, _ = m.compiled()
    mod = m.modulus_vector()

    def iterate(x, T):
        x = x.copy()
        out = np.empty(2)
        for _ in range(T):
            rhs(x, p, out)
            # Lifted (unreduced) map for the derivative; reduction is locally the identity.
            x = out.copy()
        return x

    for x in np.column_stack([rng.uniform(0.3, 2.0, 3), rng.uniform(0, 1, 3)]):
        T = 8
        got = ftle(m, x[None, :], p, horizon=T).ftle[0]
        cols = []
        for j in range(2):
            h = 1e-7
            e = np.zeros(2)
            e[j] = h
            cols.append((iterate(x + e, T) - iterate(x - e, T)) / (2 * h))
        fd = np.log(np.linalg.svd(np.array(cols).T, compute_uv=False)[0]) / T
        assert got == pytest.approx(fd, abs=1e-5)
    assert mod.any()


def test_ftle_command_writes_field_and_threshold(tmp_path, lanes_compiled_first):
    cfg = tmp_path / "f.toml"
    cfg.write_text("""
name = "t_ftle"
[model]
name = "vdp"
[ftle]
horizon = 5.0
threshold = 0.1
[grid]
fixed = {}
[grid.axes.x]
start = -2.0
stop = 2.0
num = 6
[grid.axes.y]
start = -2.0
stop = 2.0
num = 5
""")
    r = runner.invoke(app, ["ftle", str(cfg), "--out", str(tmp_path), "--no-progress"])
    assert r.exit_code == 0, r.output
    import h5py

    with h5py.File(tmp_path / "t_ftle.ftle.h5") as f:
        assert f["ftle"].shape == (6, 5)
        assert f.attrs["horizon"] == 5.0 and f.attrs["threshold"] == 0.1
        assert f.attrs["lanes"] == str(host_lanes())  # the lane kernels ran every chunk
        x = np.array([f["x"][2], f["y"][3]])
        direct = ftle(get_model("vdp"), x[None, :], get_model("vdp").parameter_vector(),
                      horizon=5.0, integrator=Integrator("DOP853", 1e-6, 1e-50)).ftle[0]
        assert f["ftle"][2, 3] == pytest.approx(direct, rel=1e-12)
    # a one-row chunk runs on the scalar kernels: the file says both counts, and the numbers
    # are the same bits
    with open(cfg, "a") as fh:
        fh.write('[execution]\nchunk_size = 29\n')
    r = runner.invoke(app, ["ftle", str(cfg), "--out", str(tmp_path / "c"), "--no-progress"])
    assert r.exit_code == 0, r.output
    with h5py.File(tmp_path / "c" / "t_ftle.ftle.h5") as f, \
            h5py.File(tmp_path / "t_ftle.ftle.h5") as g:
        assert f.attrs["lanes"] == f"1,{host_lanes()}"
        assert np.array_equal(f["ftle"][()], g["ftle"][()])


def test_lorenz_pair_of_fig3_ends_on_different_phases(tmp_path):
    """Errata sheet (scipy DOP853 rtol 1e-11): Θ(−48.7810) = 1.014282, Θ(−48.7812) =
    −2.079126 rad (4.204059), with T = 50, g = x and the paper's ω0."""
    r = runner.invoke(app, ["trajectories", "configs/lorenz_split.toml", "--quick", "--out",
                            str(tmp_path)])
    assert r.exit_code == 0, r.output
    import h5py

    with h5py.File(tmp_path / "fig3_lorenz_split.traj.h5") as f:
        phase = f["phase"][()]
        assert f["states"].shape == (2, 2000, 3)
    assert phase[0] == pytest.approx(1.014282, abs=1e-3)
    assert phase[1] == pytest.approx(4.204059, abs=1e-3)


@pytest.mark.parametrize("kind", ["missing", "text", "not a phase result"])
def test_unreadable_compare_is_refused_before_computing(tmp_path, monkeypatch, kind):
    import h5py

    from fractaliso_cli.experiments import ftle as ftle_experiment

    def refuse(*args, **kwargs):
        raise AssertionError("the FTLE was computed before --compare was read")

    monkeypatch.setattr(ftle_experiment, "run", refuse)
    cfg = tmp_path / "f.toml"
    cfg.write_text('name = "t_cmp"\n[model]\nname = "vdp"\n[ftle]\nhorizon = 5.0\n'
                   '[grid.axes.x]\nstart = -2.0\nstop = 2.0\nnum = 3\n'
                   '[grid.axes.y]\nstart = -2.0\nstop = 2.0\nnum = 3\n')
    compare = tmp_path / "phase.h5"
    if kind == "text":
        compare.write_text("not HDF5")
    elif kind == "not a phase result":
        with h5py.File(compare, "w") as f:
            f["ftle"] = np.zeros(3)
    out = tmp_path / "out"
    r = runner.invoke(app, ["ftle", str(cfg), "--out", str(out), "--compare", str(compare)])
    assert r.exit_code == 2, r.output
    assert f"option --compare: cannot read the phase result {compare}" in r.output
    assert "Traceback" not in r.output
    assert not (out / "t_cmp.ftle.h5").exists()
