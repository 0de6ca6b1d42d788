"""Finite phase response curves: closed form (radial clock), the infinitesimal PRC of Van der
Pol from the adjoint equation (scipy), box counting, the command and its bad input."""

import math
import textwrap

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from fractaliso_cli.analysis.prc import finite_prc, graph_box_dimension, wrap_pi
from fractaliso_cli.cli import app
from fractaliso_cli.config import validate_config
from fractaliso_cli.experiments import prc

from .naive import vdp_adjoint

runner = CliRunner()
TWO_PI = 2 * math.pi


def _cfg(model, prc_table, phase=None):
    return validate_config({"name": "t_prc", "model": {"name": model},
                            "phase": phase or {"omega0": "computed"}, "prc": prc_table})


def test_wrap_pi_is_half_open_at_minus_pi():
    w = wrap_pi([math.pi, -math.pi, 3 * math.pi, 0.1, -0.1 - TWO_PI])
    np.testing.assert_allclose(w, [math.pi, math.pi, math.pi, 0.1, -0.1], atol=1e-15)
    assert np.isnan(finite_prc([np.nan], [0.0])[0])


def test_box_dimension_of_smooth_and_weierstrass_graphs():
    x = np.linspace(0.0, 1.0, 2**16, endpoint=False)
    assert graph_box_dimension(x, np.sin(TWO_PI * x), y_period=None).dimension == \
        pytest.approx(1.0, abs=0.01)
    # A circle-valued graph winding three times: unwrapped, still a smooth curve.
    th = TWO_PI * x
    assert graph_box_dimension(th, wrap_pi(3 * th + 0.3 * np.sin(th)),
                               x_range=(0, TWO_PI)).dimension == pytest.approx(1.0, abs=0.01)
    # Weierstrass function: box dimension 2 + ln a / ln b (here 1.5); finite sampling gives a
    # slight underestimate.
    a, b = 2 ** -0.5, 2
    w = sum(a**k * np.cos(TWO_PI * b**k * x + k) for k in range(20))
    d = graph_box_dimension(x, w, y_period=None).dimension
    assert 1.4 < d < 1.55, d


def test_radial_clock_prc_matches_closed_form_for_small_and_large_e():
    """Θ = atan2(y, x): Z_e(θ) = atan2(sin θ + e_y, cos θ + e_x) − θ exactly."""
    cfg = _cfg("radial_clock", {"direction": [1.0, 1.0], "amplitude": [1e-3, 0.6],
                                "points": 96, "closeup": {"start": 2.0, "stop": 2.5,
                                                          "points": 32}})
    res = prc.run(cfg, workers=2, progress=False)
    assert res.check_error < 1e-8
    e_unit = np.array([1.0, 1.0]) / math.sqrt(2)
    for curve in (res.full, res.closeup):
        th = curve.theta
        np.testing.assert_allclose(curve.states, np.column_stack([np.cos(th), np.sin(th)]),
                                   atol=1e-8)
        for k, a in enumerate(res.amplitudes):
            exact = wrap_pi(np.arctan2(np.sin(th) + a * e_unit[1],
                                       np.cos(th) + a * e_unit[0]) - th)
            np.testing.assert_allclose(curve.z[k], exact, atol=1e-7)
    assert np.abs(res.full.z[1]).max() > 0.3  # the large pulse moves phases a lot


def test_vdp_finite_prc_over_amplitude_matches_adjoint_prc():
    cfg = _cfg("vdp", {"direction": "x", "amplitude": [1e-3, 1e-2], "points": 64,
                       "check_points": 8},
               phase={"omega0": "computed", "window": "last_period", "horizon": 60.0,
                      "rtol": 1e-10})
    res = prc.run(cfg, workers=2, progress=False)
    assert res.check_error < 1e-8
    th = res.full.theta
    z_inf = vdp_adjoint(1.0, res.full.states[0], res.cycle.period, th / res.cycle.omega0,
                        periods=12)[1][:, 0]
    assert np.abs(z_inf).max() > 0.5
    errs = [np.abs(res.full.z[k] / a - z_inf).max() for k, a in enumerate(res.amplitudes)]
    # O(‖e‖): about 10 times smaller for a 10 times smaller pulse, and small.
    assert errs[0] < 2e-3 * np.abs(z_inf).max(), errs
    assert 5 < errs[1] / errs[0] < 15, errs


PRC_TOML = """
name = "t_prc"
[model]
name = "vdp"
[phase]
omega0 = "computed"
window = "last_period"
horizon = 40.0
rtol = 1e-8
[prc]
direction = {direction}
amplitude = {amplitude}
points = 256
{extra}
[profiles.quick.prc]
points = 64
"""


def _write(tmp_path, **kw):
    args = dict(direction='"x"', amplitude="0.5", extra='closeup = { start = 1.0, stop = 2.0, '
                                                          'points = 64 }')
    args.update(kw)
    p = tmp_path / "prc.toml"
    p.write_text(textwrap.dedent(PRC_TOML.format(**args)))
    return p


def test_prc_command_writes_result_and_figure(tmp_path):
    cfg = _write(tmp_path)
    r = runner.invoke(app, ["prc", str(cfg), "--out", str(tmp_path), "--no-progress"])
    assert r.exit_code == 0, r.output
    assert "box-counting dimension" in r.output
    with h5py.File(tmp_path / "t_prc.prc.h5") as f:
        assert f["z"].shape == (1, 256)
        assert f["z_closeup"].shape == (1, 64)
        z = f["z"][()]
        assert np.all((z > -math.pi) & (z <= math.pi))
        assert f.attrs["omega0_source"] == "computed"
        assert f.attrs["box_dimension"][0] == pytest.approx(1.0, abs=0.05)
        assert f.attrs["check_error"] < 1e-5
        assert "cycle" in f and f["states"].shape == (256, 2)
        assert f.attrs["config"] == cfg.read_text()
    assert (tmp_path / "t_prc.prc.png").stat().st_size > 1000


@pytest.mark.parametrize("kw,field,words", [
    (dict(direction='"q"'), "prc.direction", "unknown variable"),
    (dict(direction="[1.0, 0.0, 0.0]"), "prc.direction", "needs 2 components"),
    (dict(direction="[0.0, 0.0]"), "prc.direction", "zero length"),
    (dict(amplitude="-1.0"), "prc.amplitude", "greater than 0"),
    (dict(amplitude="[]"), "prc.amplitude", "at least one"),
    (dict(extra="closeup = { start = 2.0, stop = 1.0 }"), "prc.closeup.stop", "greater than"),
    (dict(extra="points = 4"), "prc.points", "greater than or equal to 16"),
    (dict(extra="bogus = 1"), "prc.bogus", "unknown field"),
])
def test_bad_prc_input_exits_2_naming_the_field(kw, field, words, tmp_path):
    if "points = 4" in kw.get("extra", ""):
        cfg = tmp_path / "prc.toml"
        cfg.write_text(textwrap.dedent(PRC_TOML.format(direction='"x"', amplitude="0.5",
                                                       extra="")).replace("points = 256",
                                                                          "points = 4"))
    else:
        cfg = _write(tmp_path, **kw)
    r = runner.invoke(app, ["prc", str(cfg), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2, r.output
    assert field in r.output and words in r.output, r.output
    assert "Traceback" not in r.output
    assert not (tmp_path / "o").exists()


def test_prc_command_without_prc_table_exits_2(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text('name = "x"\n[model]\nname = "vdp"\n')
    r = runner.invoke(app, ["prc", str(cfg), "--out", str(tmp_path)])
    assert r.exit_code == 2 and "field 'prc'" in r.output


def _fake_psc(path, beta):
    import json

    with h5py.File(path, "w") as f:
        f.attrs.update({"config_resolved": json.dumps({"description": "fake"}), "model": "vdp",
                        "alpha": 1 - beta, "alpha_stderr": 0.01, "beta": beta,
                        "fit_range": np.array([1e-6, 1e-2])})
        f["epsilon"] = np.geomspace(1e-6, 1e-2, 5)
        f["mean_f"] = np.geomspace(1e-6, 1e-2, 5)


def test_prc_reads_beta_from_the_psc_result_in_out_and_fails_naming_a_missing_one(tmp_path):
    """The psc input is looked for in --out (not a fixed path); missing, it is an error, never
    the paper's value in its place."""
    cfg = _write(tmp_path, extra='psc_result = "fake.psc.h5"')
    out = tmp_path / "out"
    r = runner.invoke(app, ["prc", str(cfg), "--out", str(out), "--no-progress"])
    assert r.exit_code == 2, r.output
    assert "prc.psc_result" in r.output and "fake.psc.h5 is missing" in r.output
    assert not (out / "t_prc.prc.h5").exists()
    out.mkdir(exist_ok=True)
    _fake_psc(out / "fake.psc.h5", 0.25)
    r = runner.invoke(app, ["prc", str(cfg), "--out", str(out), "--no-progress"])
    assert r.exit_code == 0, r.output
    with h5py.File(out / "t_prc.prc.h5") as f:
        assert f.attrs["beta"] == 0.25 and str(out) in f.attrs["beta_source"]
        assert f.attrs["one_plus_beta"] == 1.25
