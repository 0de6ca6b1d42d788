"""Phase-gradient fields (phase.gradient = true): ∇Θ on the radial isochron clock against its
closed form, on Van der Pol against central differences of the tool's own phases, the command
end to end with `fractaliso plot`, checkpointing, and its bad input."""

import math
import re
import textwrap

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

import fractaliso_cli as fi
from fractaliso_cli.cli import app
from fractaliso_cli.config import validate_config
from fractaliso_cli.experiments import phase
from fractaliso_cli.portable import wrap_angle

runner = CliRunner()

# r' = r (1 − r²), θ' = ω: the isochrons are rays, Θ = atan2(y, x) + const, so
# ∇Θ = (−y, x) / r² and |∇Θ| = 1 / r; the grid keeps away from r = 0.
RADIAL = """
name = "rc"
[model]
name = "radial_clock"
[phase]
gradient = true
rtol = 1e-12
[grid.axes.x]
start = 0.3
stop = 1.5
num = 4
[grid.axes.y]
start = 0.2
stop = 1.4
num = 3
"""


def _radial_exact(x, y):
    xx, yy = np.meshgrid(x, y, indexing="ij")
    r2 = xx * xx + yy * yy
    return np.stack([-yy / r2, xx / r2], axis=-1)


def _number(text: str, before: str) -> float:
    return float(re.search(re.escape(before) + r"\s*([-+0-9.e]+)", text).group(1))


def test_radial_clock_gradient_field_end_to_end_and_redrawn(tmp_path, monkeypatch):
    cfg = tmp_path / "rc.toml"
    cfg.write_text(textwrap.dedent(RADIAL))
    out = tmp_path / "out"
    r = runner.invoke(app, ["phase", str(cfg), "--out", str(out), "--workers", "1",
                            "--no-progress"])
    assert r.exit_code == 0, r.output
    path = out / "rc.h5"
    with h5py.File(path) as f:
        x, y, grad = f["x"][()], f["y"][()], f["gradient"][()]
        dims = [d.label for d in f["gradient"].dims]
        assert f["gradient_status"].shape == (4, 3) and not f["gradient_status"][()].any()
        assert f["gradient"].attrs["units"] == "rad / model units"
        a = dict(f.attrs)
    assert grad.shape == (4, 3, 2) and dims == ["x", "y", "variable"]
    exact = _radial_exact(x, y)
    assert np.abs(grad - exact).max() <= 1e-8, np.abs(grad - exact).max()
    assert not (out / ".rc.h5.gradient.chunks").exists()  # the result holds its chunks

    # the summary's range of |∇Θ| against 1 / r at the grid's farthest and nearest points
    r_max, r_min = math.hypot(x[-1], y[-1]), math.hypot(x[0], y[0])
    assert a["gradient_failed"] == 0
    assert a["gradient_norm_min"] == pytest.approx(1 / r_max, rel=1e-8)
    assert a["gradient_norm_max"] == pytest.approx(1 / r_min, rel=1e-8)
    assert "phase gradient: 12/12 points" in r.output
    assert _number(r.output, "|grad Theta| from") == pytest.approx(1 / r_max, rel=1e-5)
    assert _number(r.output, f"{_number(r.output, '|grad Theta| from'):.6g} to") == \
        pytest.approx(1 / r_min, rel=1e-5)
    norms = np.hypot(exact[..., 0], exact[..., 1])
    assert _number(r.output, "(median") == pytest.approx(np.median(norms), rel=1e-5)

    # the Python API's Dataset; `fractaliso plot` redraws both panels without integrating
    ds = fi.phase(cfg, out=out)
    assert ds.gradient.dims == ("y", "x", "variable")
    assert "phase gradient" in ds.gradient.attrs["long_name"]
    np.testing.assert_array_equal(ds.gradient.transpose("x", "y", "variable").values, grad)
    from fractaliso_cli.integrate import api

    calls = []
    real = api.kernels
    monkeypatch.setattr(api, "kernels", lambda *a, **k: calls.append(a) or real(*a, **k))
    drawn = (out / "rc.png").read_bytes()
    (out / "rc.png").unlink()
    r = runner.invoke(app, ["plot", str(path)])
    assert r.exit_code == 0, r.output
    assert (out / "rc.png").read_bytes() == drawn and calls == []

    from matplotlib.colors import LogNorm

    from fractaliso_cli.io.results import read_phase
    from fractaliso_cli.models import get_model
    from fractaliso_cli.plots.phase import plot_phase

    fig = plot_phase(read_phase(path, get_model("radial_clock")))
    panel = next(a for a in fig.axes if "|∇Θ|" in a.get_title())
    assert isinstance(panel.collections[0].norm, LogNorm)
    assert panel.collections[0].norm.vmin == pytest.approx(1 / r_max, rel=1e-8)


def test_phases_with_a_gradient_are_those_without_bitwise_and_resume(tmp_path):
    raw = {"name": "rc", "model": {"name": "radial_clock"},
           "phase": {"rtol": 1e-12, "gradient": True},
           "grid": {"axes": {"x": {"start": 0.3, "stop": 1.5, "num": 5}},
                    "fixed": {"y": 0.4}}}
    with_gradient = phase.run(validate_config(raw), workers=1, progress=False,
                              checkpoint_for=tmp_path / "rc.h5")
    plain = phase.run(validate_config({**raw, "phase": {"rtol": 1e-12}}), workers=1,
                      progress=False)
    np.testing.assert_array_equal(with_gradient.phase, plain.phase)
    assert plain.gradient is None and with_gradient.gradient.shape == (5, 2)
    exact = _radial_exact(np.linspace(0.3, 1.5, 5), [0.4])[:, 0]
    assert np.abs(with_gradient.gradient - exact).max() <= 1e-8
    # the gradient's chunks were kept beside the result: a re-run takes them back
    assert (tmp_path / ".rc.h5.gradient.chunks").is_dir()
    again = phase.run(validate_config(raw), workers=1, progress=False,
                      checkpoint_for=tmp_path / "rc.h5")
    np.testing.assert_array_equal(again.gradient, with_gradient.gradient)


def test_a_point_without_a_phase_has_no_gradient_and_the_summary_counts_it(tmp_path):
    """At the fixed point r = 0 of the clock A = 0: no phase, no gradient; |∇Θ| = 1 / r = 2
    at x = ±0.5."""
    cfg = tmp_path / "z.toml"
    cfg.write_text('name = "z"\n[model]\nname = "radial_clock"\n[phase]\ngradient = true\n'
                   'rtol = 1e-12\n[grid.axes.x]\nstart = -0.5\nstop = 0.5\nnum = 3\n'
                   '[grid.fixed]\ny = 0.0\n')
    r = runner.invoke(app, ["phase", str(cfg), "--out", str(tmp_path), "--workers", "1",
                            "--no-progress"])
    assert r.exit_code == 0, r.output
    with h5py.File(tmp_path / "z.h5") as f:
        grad, status = f["gradient"][()], f["gradient_status"][()]
    assert np.isnan(grad[1]).all() and status[1] != 0 and not status[[0, 2]].any()
    np.testing.assert_allclose(grad[[0, 2]], [[0.0, -2.0], [0.0, 2.0]], rtol=0, atol=1e-8)
    assert "phase gradient: 2/3 points" in r.output
    assert "; 1 had a zero Fourier average" in r.output.split("phase gradient:")[1]
    assert _number(r.output, "|grad Theta| from") == pytest.approx(2.0, rel=1e-6)
    from fractaliso_cli.commands import COMMANDS

    kept = COMMANDS["phase"].kept_folders(tmp_path / "z.h5", None)
    assert [p.name for p in kept] == [".z.h5.chunks", ".z.h5.gradient.chunks"]


VDP_PHASE = {"omega0": "computed", "window": "last_period", "horizon": 60.0, "rtol": 1e-12}


def test_vdp_gradient_against_central_differences_of_the_phases():
    """∂Θ/∂x_k against (Θ(x + h e_k) − Θ(x − h e_k)) / 2h from separate phase runs: the
    difference falls like h² (Θ''' h² / 6) down to the phases' accuracy over h."""
    grid = {"axes": {"x": {"start": -2.5, "stop": 2.5, "num": 4},
                     "y": {"start": -2.5, "stop": 2.5, "num": 3}}}
    common = {"model": {"name": "vdp"}, "plot": {"show_cycle": False}}
    ds = fi.phase({"name": "g", **common, "phase": {**VDP_PHASE, "gradient": True},
                   "grid": grid}, workers=1, progress=False)
    grad = ds.gradient.transpose("x", "y", "variable").values.reshape(-1, 2)
    assert np.isfinite(grad).all() and np.abs(grad).max() > 1.0
    xx, yy = np.meshgrid(ds.x.values, ds.y.values, indexing="ij")
    points = np.column_stack([xx.ravel(), yy.ravel()])
    errors = {}
    for h in (1e-3, 1e-4):
        shifted = np.vstack([points + [h, 0], points - [h, 0], points + [0, h],
                             points - [0, h]])
        theta = fi.phase({"name": "fd", **common, "phase": VDP_PHASE,
                          "grid": {"points": shifted.tolist()}}, workers=1,
                         progress=False).phase.values.reshape(4, -1)
        fd = np.column_stack([wrap_angle(theta[0] - theta[1]),
                              wrap_angle(theta[2] - theta[3])]) / (2 * h)
        errors[h] = np.abs(fd - grad).max()
    assert errors[1e-4] <= 1e-7, errors
    assert errors[1e-3] <= 1e-5, errors
    assert 50 <= errors[1e-3] / errors[1e-4] <= 200, errors  # O(h²)


def test_a_gradient_along_a_line_has_the_variable_dimension(tmp_path):
    ds = fi.phase({"name": "line", "model": {"name": "radial_clock"},
                   "phase": {"rtol": 1e-12, "gradient": True},
                   "grid": {"axes": {"y": {"start": 0.5, "stop": 1.5, "num": 6}},
                            "fixed": {"x": -0.3}}}, out=tmp_path, workers=1, progress=False)
    assert ds.gradient.dims == ("y", "variable")
    exact = _radial_exact([-0.3], ds.y.values)[0]
    assert np.abs(ds.gradient.values - exact).max() <= 1e-8
    assert (tmp_path / "line.png").stat().st_size > 1000


BAD = {  # model, [phase] lines besides gradient = true, other tables, the field, words said
    "map": ("mezic_map", "", "", "phase.gradient", "map"),
    "expression": ("vdp", 'observable = "x / 0 + y"\n', "", "phase.observable",
                   "divides by zero"),
    "adaptive": ("vdp", 'adaptive = true\nwindow = "last_period"\n', "", "phase.gradient",
                 "adaptive = false"),
    "sweep": ("vdp", "", '[sweep]\nof = "phase"\nparameter = "mu"\nvalues = [1.0, 2.0]\n',
              "phase.gradient", "sweep of phase"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_gradient_input_exits_2_naming_the_field(case, tmp_path):
    model, lines, tables, field, words = BAD[case]
    cfg = tmp_path / "bad.toml"
    cfg.write_text(f'name = "t_bad"\n[model]\nname = "{model}"\n[phase]\ngradient = true\n'
                   f'{lines}[grid.axes.x]\nstart = 0.1\nstop = 0.9\nnum = 3\n'
                   f'[grid.fixed]\ny = 0.2\n{tables}')
    r = runner.invoke(app, ["phase", str(cfg), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2, r.output
    assert field in r.output and words in r.output, r.output
    assert "Traceback" not in r.output
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("name", ["vdp", "lorenz"])
def test_the_variational_system_takes_the_model_s_own_steps(name):
    """The gradient's integration weighs x only in its step control: its steps, x at the
    end and A (its first value) are bitwise those of the model integrated alone, on 1 and
    8 lanes; Φ rides on those steps."""
    from fractaliso_cli.analysis.variational import gradient_observable, variational_model
    from fractaliso_cli.integrate import api
    from fractaliso_cli.integrate.api import Integrator
    from fractaliso_cli.models import get_model
    from fractaliso_cli.models.observable import Observable

    m = get_model(name)
    p, n = m.parameter_vector(), m.dim
    x0 = np.asarray(m.reference.point) + np.random.default_rng(7).normal(0.0, 0.5, (9, n))
    aug = variational_model(m)
    y0 = np.hstack([x0, np.tile(np.eye(n).ravel(), (len(x0), 1))])
    kw = dict(omega=m.omega0_paper, t_end=3.0, t_window=1.0,
              integrator=Integrator("DOP853", 1e-10))
    several = gradient_observable(m, Observable(text=m.variables[0], index=0))
    for lanes in (1, 8):
        alone = api.ode_fourier_averages(m, x0, p, observable=0, lanes=lanes, **kw)
        both = api.ode_fourier_averages(aug, y0, p, observable=several, lanes=lanes,
                                        radius=math.inf, **kw)
        assert np.array_equal(both.average[:, 0], alone.average), lanes
        assert np.array_equal(both.nfev, alone.nfev), lanes
        assert np.array_equal(both.final_state[:, :n], alone.final_state), lanes
        assert np.isfinite(both.average).all()
    # the iPRC's check weighs Φ too: shorter steps, the same derivatives to the tolerance
    full = api.ode_fourier_averages(variational_model(m, state_control=False), y0, p,
                                    observable=several, lanes=8, radius=math.inf, **kw)
    assert full.nfev.sum() > alone.nfev.sum()
    np.testing.assert_allclose(full.average, both.average, rtol=1e-6,
                               atol=1e-7 * np.abs(both.average).max())
