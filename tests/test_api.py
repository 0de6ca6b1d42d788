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


def test_a_bad_dict_config_is_named_as_passed(tmp_path):
    """A dict that fails validation (or a run-time check) is reported as the config passed to
    the function, not under the file the API writes it to."""
    import tomllib

    from fractaliso_cli.commands import CommandError
    from fractaliso_cli.config import ConfigError

    raw = tomllib.loads(textwrap.dedent(VDP))
    raw["grid"]["axes"]["x"]["num"] = 1
    with pytest.raises(ConfigError) as info:
        fi.phase(raw, out=tmp_path)
    assert str(info.value).startswith(
        "config error in the config passed to fractaliso_cli.phase(...): field "
        "'grid.axes.x.num': ")
    assert info.value.field == "grid.axes.x.num" and "api.yaml" not in str(info.value)
    assert info.value.path == "the config passed to fractaliso_cli.phase(...)"
    raw["grid"]["axes"]["x"]["num"] = 3
    raw["phase"]["observable"] = "x**2"  # refused on the cycle, after loading
    with pytest.raises(CommandError) as info:
        fi.psc(raw, out=tmp_path)
    assert info.value.code == 2 and info.value.message.startswith(
        "config error in the config passed to fractaliso_cli.psc(...): field "
        "'phase.observable': ")


def test_overrides_that_fail_are_named_with_the_file(tmp_path, config):
    from fractaliso_cli.config import ConfigError

    with pytest.raises(ConfigError) as info:
        fi.phase(config, grid={"axes": {"x": {"num": 1}}})
    assert info.value.path == f"{config} with the overrides passed to fractaliso_cli.phase(...)"
    assert info.value.field == "grid.axes.x.num"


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


def test_a_finished_result_is_reused_and_force_recomputes(tmp_path, config, monkeypatch):
    from fractaliso_cli.experiments import phase as phase_experiment

    out = tmp_path / "out"
    args = ["phase", str(config), "--out", str(out), "--workers", "1", "--no-progress"]
    assert CliRunner().invoke(app, args).exit_code == 0
    calls = []
    real_run = phase_experiment.run
    monkeypatch.setattr(phase_experiment, "run", lambda *a, **k: calls.append(1) or
                        real_run(*a, **k))
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 0 and "up to date" in r.output and calls == []
    # a comment changes no number: still up to date, and the stored config text follows
    config.write_text("# a comment\n" + config.read_text())
    r = CliRunner().invoke(app, args)
    assert "up to date" in r.output and calls == []
    with h5py.File(out / "api_vdp.h5") as f:
        assert f.attrs["config"].startswith("# a comment")
    r = CliRunner().invoke(app, [*args, "--force"])
    assert r.exit_code == 0 and "up to date" not in r.output and calls == [1]
    # a changed setting recomputes
    config.write_text(config.read_text().replace("horizon = 30.0", "horizon = 31.0"))
    r = CliRunner().invoke(app, args)
    assert "up to date" not in r.output and calls == [1, 1]


def test_the_example_script_runs(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "examples" / "phase_from_python.py"
    r = subprocess.run([sys.executable, str(script), str(tmp_path)], capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "phase on a 40 x 30 grid" in r.stdout and "beta = " in r.stdout
    beta = float(r.stdout.split("beta = ")[1].split()[0])
    assert abs(beta) < 0.05  # Van der Pol: beta = 0 (paper Fig. 8)
    assert (tmp_path / "vdp_phase.png").stat().st_size > 1000


def test_the_config_reference_is_current():
    """docs/config.md is generated: regenerate with `fractaliso schema --markdown >
    docs/config.md` after changing the schema."""
    from pathlib import Path

    from fractaliso_cli.config.reference import markdown

    docs = Path(__file__).resolve().parents[1] / "docs" / "config.md"
    assert docs.read_text() == markdown()


def test_the_schema_command_prints_json_schema():
    import json

    r = CliRunner().invoke(app, ["schema"])
    schema = json.loads(r.output)
    assert set(schema["properties"]) >= {"model", "phase", "grid", "psc", "study"}
    assert schema["additionalProperties"] is False  # a misspelt key is refused


@pytest.mark.parametrize("kind, command", [("ode", "phase"), ("map", "phase"),
                                           ("psc", "psc"), ("study", "study"),
                                           ("reduction", "isostable")])
def test_every_init_template_runs_as_written(tmp_path, kind, command):
    path = tmp_path / f"{kind}.toml"
    r = CliRunner().invoke(app, ["init", kind, str(path)])
    assert r.exit_code == 0 and f"fractaliso {command} {path} --quick" in r.output, r.output
    assert CliRunner().invoke(app, ["init", kind, str(path)]).exit_code == 2  # no overwrite
    r = CliRunner().invoke(app, [command, str(path), "--quick", "--out", str(tmp_path / "out"),
                                 "--workers", "1", "--no-progress"])
    assert r.exit_code == 0, r.output
    assert list((tmp_path / "out").glob("*.h5"))
    if kind == "reduction":  # the template's other commands run as written too
        for other, batch in (("cycle", []), ("prc", ["--workers", "1", "--no-progress"]),
                             ("phase", ["--workers", "1", "--no-progress"])):
            r = CliRunner().invoke(app, [other, str(path), "--quick", "--out",
                                         str(tmp_path / "out"), *batch])
            assert r.exit_code == 0, (other, r.output)


def _without_grid(config):
    import tomllib

    raw = tomllib.loads(config.read_text())
    raw.pop("grid")
    return raw


def test_explicit_points_give_the_phases_of_the_same_states_on_a_grid(tmp_path, config):
    grid = fi.phase(config, progress=False, out=tmp_path / "grid")
    picks = [(0, 0), (3, 2), (6, 1)]  # (x index, y index)
    states = [[float(grid.x[i]), float(grid.y[j])] for i, j in picks]
    raw = _without_grid(config)
    pts = fi.phase(raw, progress=False, out=tmp_path / "pts", grid={"points": states})
    assert pts.phase.dims == ("point",)
    np.testing.assert_array_equal(pts.phase.values,
                                  [grid.phase.values[j, i] for i, j in picks])
    np.testing.assert_array_equal(pts.initial.values, states)
    np.save(tmp_path / "states.npy", np.array(states))
    from_file = fi.phase(raw, progress=False,
                         grid={"points_file": str(tmp_path / "states.npy")})
    np.testing.assert_array_equal(from_file.phase.values, pts.phase.values)
    # the FTLE takes the same initial conditions
    ftle = fi.ftle(raw, progress=False, grid={"points": states})
    assert ftle.ftle.dims == ("point",) and np.all(np.isfinite(ftle.ftle.values))


@pytest.mark.parametrize("grid, field", [
    ({"points": [[1.0, 0.5, 2.0]]}, "grid.points.0"),
    ({"points": [[1.0, float("nan")]]}, "grid.points"),
    ({"points_file": "missing.npy"}, "grid.points_file"),
])
def test_bad_points_are_refused_naming_the_field(tmp_path, config, grid, field):
    from fractaliso_cli.config import ConfigError

    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        fi.phase(_without_grid(config), progress=False, grid=grid)


SWEEP = """
name = "sweep_vdp"
[model]
name = "vdp"
[phase]
horizon = 30.0
rtol = 1e-8
[grid.axes.x]
start = -2.0
stop = 2.0
num = 5
[grid.axes.y]
start = -1.0
stop = 1.0
num = 3
[sweep]
of = "{of}"
parameter = "mu"
values = {values}
"""


def _sweep_config(tmp_path, of, values):
    p = tmp_path / f"sweep_{of}.toml"
    p.write_text(textwrap.dedent(SWEEP.format(of=of, values=values)))
    return p


def test_a_cycle_sweep_reproduces_separate_cycle_runs(tmp_path):
    ds = fi.sweep(_sweep_config(tmp_path, "cycle", [0.5, 1.0, 2.0]), progress=False,
                  workers=2)
    assert ds.omega0.dims == ("mu",)
    for mu in (0.5, 1.0, 2.0):
        one = fi.cycle({"name": "c", "model": {"name": "vdp", "parameters": {"mu": mu}}})
        assert ds.omega0.sel(mu=mu).item() == one.attrs["omega0"]
        assert ds.period.sel(mu=mu).item() == one.attrs["period"]
        leading = abs(one.floquet_multipliers.values[1])
        assert ds.floquet_modulus.sel(mu=mu).item() == leading < 1.0


def test_a_phase_sweep_keeps_finished_values_and_resumes(tmp_path):
    out = tmp_path / "out"
    first = fi.sweep(_sweep_config(tmp_path, "phase", [0.5, 1.0]), out=out, progress=False)
    assert first.phase.dims == ("mu", "y", "x") and first.attrs["how"] == '["computed", ' \
        '"computed"]'
    # more values (or a rerun after an interruption): only the missing ones are computed
    more = fi.sweep(_sweep_config(tmp_path, "phase", [0.5, 1.0, 1.5]), out=out, progress=False)
    assert more.attrs["how"] == '["reused", "reused", "computed"]'
    np.testing.assert_array_equal(more.phase.values[:2], first.phase.values)
    alone = fi.phase(_sweep_config(tmp_path, "phase", [1.5]), progress=False,
                     model={"parameters": {"mu": 1.5}}, sweep=None)
    np.testing.assert_array_equal(more.phase.values[2], alone.phase.values)


def test_a_sweep_of_an_unknown_parameter_is_refused(tmp_path):
    from fractaliso_cli.config import ConfigError

    p = _sweep_config(tmp_path, "cycle", [1.0])
    p.write_text(p.read_text().replace('parameter = "mu"', 'parameter = "nu"'))
    with pytest.raises(ConfigError, match="sweep.parameter.*unknown parameter 'nu'"):
        fi.sweep(p)


def test_plot_redraws_a_phase_result_without_computing(tmp_path, config, monkeypatch):
    from fractaliso_cli.experiments import phase as phase_experiment

    out = tmp_path / "out"
    args = ["phase", str(config), "--out", str(out), "--workers", "1", "--no-progress"]
    assert CliRunner().invoke(app, args).exit_code == 0
    monkeypatch.setattr(phase_experiment, "run", lambda *a, **k: pytest.fail("computed"))
    r = CliRunner().invoke(app, ["plot", str(out / "api_vdp.h5"), "-o",
                                 str(tmp_path / "again.png"), "--cmap", "twilight",
                                 "--isochrons", "2"])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "again.png").stat().st_size > 1000
    # a result whose figure was deleted is redrawn, not recomputed
    (out / "api_vdp.png").unlink()
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 0 and "up to date" in r.output and (out / "api_vdp.png").exists()
    r = CliRunner().invoke(app, ["plot", str(out / "api_vdp.h5"), "--cmap", "no_such_map"])
    assert r.exit_code == 2 and "--cmap" in r.output


LINE = """
name = "line"
[model]
name = "vdp"
[phase]
omega0 = "computed"
horizon = 30.0
rtol = 1e-8
[grid]
fixed = { y = 0.5 }
[grid.axes.x]
start = -1.0
stop = 1.0
num = 5
"""


def test_fixed_values_and_the_cycle_are_coordinates_h5py_and_xarray_see(tmp_path):
    import xarray as xr

    cfg = tmp_path / "line.toml"
    cfg.write_text(textwrap.dedent(LINE))
    ds = fi.phase(cfg, progress=False, out=tmp_path)
    path = tmp_path / "line.h5"
    with h5py.File(path) as f:
        assert f["y"].shape == () and f["y"][()] == 0.5
        assert f["y"].attrs["long_name"] == "state variable y" and "units" in f["y"].attrs
        assert f["phase"].attrs["coordinates"] == "y"
        assert [d.label for d in f["cycle/points"].dims] == ["time", "variable"]
        t = f["cycle/time"][()]
        assert np.allclose(t * f.attrs["omega0"], f["cycle/phases"][()])
    plain = xr.open_dataset(path, engine="h5netcdf")
    assert "y" in plain.coords and plain.y.item() == 0.5 and plain.phase.dims == ("x",)
    assert plain.y.attrs["long_name"] == "state variable y"
    cycle = xr.open_dataset(path, engine="h5netcdf", group="cycle")
    assert cycle.points.dims == ("time", "variable") and cycle.time.attrs["units"]
    assert ds.y.item() == 0.5 and ds["cycle.points"].dims == ("cycle.time", "cycle.variable")
    assert "cycle.time" in ds.coords


def test_files_with_the_fixed_attribute_are_still_read(tmp_path):
    cfg = tmp_path / "line.toml"
    cfg.write_text(textwrap.dedent(LINE))
    fi.phase(cfg, progress=False, out=tmp_path)
    path = tmp_path / "line.h5"
    with h5py.File(path, "a") as f:  # as files were written before scalar coordinates
        del f["y"], f.attrs["fixed_coordinates"]
        for name in ("phase", "status", "nfev", "horizon_used", "converged"):
            del f[name].attrs["coordinates"]
        f.attrs["fixed"] = "y=0.5"
    assert fi.open_result(path).y.item() == 0.5
