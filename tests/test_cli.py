"""The command line end to end: results, provenance, and bad input (exit 2, nothing written)."""

import json
import textwrap

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from fractaliso_cli.cli import app

runner = CliRunner()

GOOD = """
name = "t_vdp"
[model]
name = "vdp"
[phase]
horizon = 40.0
rtol = 1e-8
[grid]
fixed = {}
[grid.axes.x]
start = -2.0
stop = 2.0
num = 9
[grid.axes.y]
start = -2.0
stop = 2.0
num = 8
[plot]
isochrons = 3
[profiles.quick.grid.axes.x]
num = 4
"""


def _write(tmp_path, text, name="c.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def test_phase_writes_contract(tmp_path):
    cfg = _write(tmp_path, GOOD)
    out = tmp_path / "out"
    r = runner.invoke(app, ["phase", str(cfg), "--out", str(out), "--workers", "2"])
    assert r.exit_code == 0, r.output
    with h5py.File(out / "t_vdp.h5") as f:
        for key in ("config", "fractaliso_version", "git_revision", "command", "created",
                    "model", "omega0"):
            assert key in f.attrs
        assert f.attrs["config"] == cfg.read_text()
        assert json.loads(f.attrs["config_resolved"])["phase"]["horizon"] == 40.0
        phase = f["phase"][()]
        assert phase.shape == (9, 8)
        assert np.all((phase >= 0) & (phase < 2 * np.pi))
        np.testing.assert_allclose(f["x"][()], np.linspace(-2, 2, 9))
        assert f.attrs["omega0"] == pytest.approx(0.942958)
        assert "cycle" in f
    assert (out / "t_vdp.png").stat().st_size > 1000


def test_phase_summary_counts_each_failure_by_name(tmp_path):
    """Van der Pol's fixed point (0, 0) stays where g = y = 0 (a zero Fourier average); two
    points start outside a domain of radius 4 (escaped); (1, 1) has a phase."""
    cfg = _write(tmp_path, """
        name = "t_fail"
        [model]
        name = "vdp"
        [phase]
        horizon = 20.0
        domain_radius = 4.0
        [grid]
        points = [[0.0, 0.0], [10.0, 0.0], [0.0, -10.0], [1.0, 1.0]]
        [plot]
        show_cycle = false
        """)
    r = runner.invoke(app, ["phase", str(cfg), "--out", str(tmp_path), "--no-progress"])
    assert r.exit_code == 0, r.output
    assert "1/4 phases: 2 escaped the domain, 1 had a zero Fourier average" in r.output
    assert "outside the basin or failed" not in r.output


def test_result_opens_in_xarray_with_named_coordinates(tmp_path):
    xr = pytest.importorskip("xarray")
    pytest.importorskip("h5netcdf")
    cfg = _write(tmp_path, GOOD)
    r = runner.invoke(app, ["phase", str(cfg), "--out", str(tmp_path), "--quick"])
    assert r.exit_code == 0, r.output
    ds = xr.open_dataset(tmp_path / "t_vdp.h5", engine="h5netcdf", phony_dims="sort")
    assert ds["phase"].dims == ("x", "y")
    assert ds["phase"].shape == (4, 8)
    np.testing.assert_allclose(ds["x"].values, np.linspace(-2, 2, 4))


def test_cycle_prints_paper_value_beside_computed(tmp_path):
    cfg = _write(tmp_path, GOOD)
    r = runner.invoke(app, ["cycle", str(cfg), "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    assert "omega0 computed  = 0.94295584" in r.output
    assert "omega0 paper     = 0.942958" in r.output
    with h5py.File(tmp_path / "t_vdp.cycle.h5") as f:
        assert f.attrs["omega0"] == pytest.approx(0.9429558474, rel=1e-8)
        assert f["points"].shape == (1000, 2)


def test_models_lists_every_model():
    r = runner.invoke(app, ["models"])
    assert r.exit_code == 0
    for name in ("vdp", "lorenz", "ml_square_wave", "ml_elliptic", "ml_parabolic",
                 "hindmarsh_rose", "fitzhugh_rinzel", "plant", "mezic_map", "fig1b_map"):
        assert name in r.output


BAD = {
    "unknown model": (GOOD.replace('name = "vdp"', 'name = "vanderpol"'), "model.name",
                      "available models"),
    "misspelt field": (GOOD.replace("horizon = 40.0", "horizn = 40.0"), "phase.horizn",
                       "unknown field"),
    "missing field": (GOOD.replace("start = -2.0\nstop = 2.0\nnum = 9", "start = -2.0\nnum = 9"),
                      "grid.axes.x.stop", "required"),
    "wrong type": (GOOD.replace("num = 9", 'num = "nine"'), "grid.axes.x.num", "integer"),
    "negative tolerance": (GOOD.replace("rtol = 1e-8", "rtol = -1e-8"), "phase.rtol",
                           "greater than 0"),
    "zero horizon": (GOOD.replace("horizon = 40.0", "horizon = 0.0"), "phase.horizon",
                     "greater than 0"),
    "empty grid": (GOOD.replace("num = 9", "num = 0"), "grid.axes.x.num",
                   "greater than or equal to 2"),
    "unknown variable": (GOOD.replace("[grid.axes.y]", "[grid.axes.q]"), "grid.axes.q",
                         "allowed: x, y"),
    "bad observable": (GOOD.replace("rtol = 1e-8", 'rtol = 1e-8\nobservable = "z"'),
                       "phase.observable", "allowed: x, y"),
    "bad window": (GOOD.replace("rtol = 1e-8", 'rtol = 1e-8\nwindow = "last"'), "phase.window",
                   "'full' or 'last_period'"),
    "bad method": (GOOD.replace("rtol = 1e-8", 'rtol = 1e-8\nmethod = "euler"'),
                   "phase.method", "'RK45', 'DOP853' or 'Tsit5'"),
    "bad profile": (GOOD.replace("num = 4", "nm = 4"), "profiles.quick.grid.axes.x.nm",
                    "unknown field"),
    "bad parameter": (GOOD.replace('name = "vdp"', 'name = "vdp"\nparameters = {eta = 1.0}'),
                      "model.parameters", "unknown parameter 'eta'"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_config_exits_2_naming_the_field(case, tmp_path):
    text, field, words = BAD[case]
    cfg = _write(tmp_path, text)
    out = tmp_path / "out"
    r = runner.invoke(app, ["phase", str(cfg), "--out", str(out)])
    assert r.exit_code == 2, r.output
    assert f"field '{field}'" in r.output
    assert words in r.output
    assert "Traceback" not in r.output
    assert not out.exists() or not any(out.iterdir())


def test_unreadable_and_invalid_files_exit_2(tmp_path):
    r = runner.invoke(app, ["phase", str(tmp_path / "missing.toml")])
    assert r.exit_code == 2 and "cannot read" in r.output
    bad = _write(tmp_path, "name = [unclosed", "bad.toml")
    r = runner.invoke(app, ["phase", str(bad)])
    assert r.exit_code == 2 and "not valid" in r.output


def test_yaml_config_is_accepted(tmp_path):
    cfg = _write(tmp_path, """
        name: t_yaml
        model: {name: fig1b_map}
        phase: {horizon: 200}
        grid:
          axes:
            y: {start: 0.0, stop: 1.0, num: 50}
          fixed: {x: 0.3}
        plot: {show_cycle: false}
        """, "c.yaml")
    r = runner.invoke(app, ["phase", str(cfg), "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    with h5py.File(tmp_path / "t_yaml.h5") as f:
        assert f["phase"].shape == (50,)


@pytest.mark.parametrize("args", [["phase", "--help"], ["--help"], ["reproduce", "--help"],
                                  ["plot", "--help"]])
def test_help_shows_no_value_type_for_flags(args):
    """--quick, --force, --fresh, --progress/--no-progress, --help take no value: no <bool>
    beside them; options that take one keep their type."""
    r = runner.invoke(app, args, terminal_width=200)
    assert r.exit_code == 0, r.output
    assert "<bool>" not in r.output
    if args[0] == "phase":
        assert "--quick" in r.output and "--force" in r.output and "--no-progress" in r.output
        assert "<path>" in r.output and "<str>" in r.output
