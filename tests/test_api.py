"""The Python API: the same numbers as the CLI, every result kind read back as a Dataset, and
2-D fields oriented as the figures draw them."""

import textwrap

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

import fractaliso_cli as fi
from fractaliso_cli.cli import app

pytest.importorskip("xarray")

VDP = """
name = "api_vdp"
[model]
name = "vdp"
[phase]
horizon = 30.0
rtol = 1e-8
[grid]
fixed = {}
[grid.axes.x]
start = -2.0
stop = 2.0
num = 7
[grid.axes.y]
start = -1.5
stop = 1.5
num = 4
[ftle]
horizon = 5.0
[trajectories]
initial = [[1.0, 0.5], [-0.3, 0.2]]
t_end = 5.0
samples = 50
[psc]
direction = "x"
epsilon = { start = 1e-6, stop = 1e-2, num = 5 }
[psc.segment]
variable = "x"
start = -0.5
stop = 0.5
num = 30
fixed = { y = 0.0 }
[plot]
show_cycle = false
"""


@pytest.fixture
def config(tmp_path):
    p = tmp_path / "api.toml"
    p.write_text(textwrap.dedent(VDP))
    return p


def test_api_and_cli_give_identical_phases(tmp_path, config):
    out = tmp_path / "cli"
    r = CliRunner().invoke(app, ["phase", str(config), "--out", str(out), "--workers", "1",
                                 "--no-progress"])
    assert r.exit_code == 0, r.output
    with h5py.File(out / "api_vdp.h5") as f:
        cli_phase = f["phase"][()]
    ds = fi.phase(config, workers=2, progress=False, out=tmp_path / "api")
    # the Dataset is ordered (y, x) so that ds.phase.plot() draws x across, as the PNG does
    assert ds.phase.dims == ("y", "x")
    np.testing.assert_array_equal(ds.phase.values.T, cli_phase)
    assert ds.phase.attrs["units"] == "rad"
    assert ds.status.attrs["flag_meanings"].split()[0] == "ok"
    assert ds.attrs["command"] == "phase"


def test_orientation_on_a_non_square_grid(tmp_path, config):
    ds = fi.phase(config, progress=False, out=tmp_path)
    with h5py.File(tmp_path / "api_vdp.h5") as f:
        stored = f["phase"][()]  # (x, y) as computed
    assert stored.shape == (7, 4) and ds.phase.shape == (4, 7)
    i, j = 5, 1
    assert ds.phase.sel(x=ds.x[i], y=ds.y[j]).item() == stored[i, j]


def test_overrides_win_over_the_profile(tmp_path, config):
    text = config.read_text() + "[profiles.quick.grid.axes.x]\nnum = 3\n"
    config.write_text(text)
    assert fi.phase(config, profile="quick", progress=False).phase.shape == (4, 3)
    small = fi.phase(config, profile="quick", progress=False,
                     grid={"axes": {"x": {"num": 5}}})
    assert small.phase.shape == (4, 5)
    assert small.attrs["profile"] == "quick"


def test_config_as_a_dict(tmp_path):
    import tomllib

    raw = tomllib.loads(textwrap.dedent(VDP))
    ds = fi.phase(raw, progress=False, grid={"axes": {"y": {"num": 2}}})
    assert ds.phase.shape == (2, 7)


@pytest.mark.parametrize("command, suffix, variable", [
    ("cycle", ".cycle.h5", "points"), ("ftle", ".ftle.h5", "ftle"),
    ("trajectories", ".traj.h5", "phase"), ("psc", ".psc.h5", "epsilon")])
def test_open_result_round_trips(tmp_path, config, command, suffix, variable):
    ds = getattr(fi, command)(config, progress=False, out=tmp_path)
    again = fi.open_result(tmp_path / f"api_vdp{suffix}")
    assert set(ds.variables) == set(again.variables)
    with h5py.File(tmp_path / f"api_vdp{suffix}") as f:
        raw = f[variable][()]
        for key in ("config", "git_revision", "fractaliso_version"):
            assert ds.attrs[key] == f.attrs[key]
    values = again[variable].values
    np.testing.assert_array_equal(values.T if values.shape != raw.shape else values, raw)


def test_a_bad_config_type_is_refused():
    with pytest.raises(TypeError, match="give a path, a dict"):
        fi.phase(42)


def test_import_is_light():
    import subprocess
    import sys

    code = ("import sys, fractaliso_cli; heavy = [m for m in ('numba', 'matplotlib', 'dask', "
            "'sympy', 'scipy') if m in sys.modules]; print(','.join(heavy))")
    heavy = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True).stdout.strip()
    assert heavy == ""
