"""`fractaliso plot`: every result kind redrawn from its file, nothing integrated; a file that is
not a result refused with exit 2."""

import textwrap

import h5py
import pytest
from typer.testing import CliRunner

from fractaliso_cli.cli import app

runner = CliRunner()

VDP = """
name = "{name}"
seed = 3
[model]
name = "vdp"
[phase]
omega0 = "computed"
window = "last_period"
horizon = 30.0
rtol = 1e-8
[plot]
show_cycle = false
"""

TABLES = {
    "cycle": "",
    "phase": """
        [grid.axes.x]
        start = -2.0
        stop = 2.0
        num = 6
        [grid.axes.y]
        start = -1.5
        stop = 1.5
        num = 4
        [plot]
        closeups = [{ x = [-1.0, 0.0], y = [-0.5, 0.5] }]
        """,
    "ftle": """
        [ftle]
        horizon = 5.0
        threshold = 0.5
        [grid.axes.x]
        start = -2.0
        stop = 2.0
        num = 5
        [grid.axes.y]
        start = -1.5
        stop = 1.5
        num = 3
        """,
    "trajectories": """
        [trajectories]
        initial = [[1.0, 0.5], [-0.3, 0.2]]
        t_end = 5.0
        samples = 40
        """,
    "psc": """
        [psc]
        direction = "x"
        epsilon = { start = 1e-6, stop = 1e-2, num = 5 }
        bootstrap = 10
        [psc.segment]
        variable = "x"
        start = -0.5
        stop = 0.5
        num = 20
        fixed = { y = 0.0 }
        """,
    "place": """
        [psc]
        direction = "x"
        segment = "auto"
        epsilon = { start = 1e-6, stop = 1e-2, num = 5 }
        [psc.placement]
        num = 20
        length = 0.4
        [psc.placement.grid]
        fixed = {}
        [psc.placement.grid.axes]
        x = { start = -1.0, stop = 1.0, num = 9 }
        y = { start = -1.0, stop = 1.0, num = 9 }
        """,
    "study": """
        [psc]
        direction = "x"
        epsilon = { start = 1e-6, stop = 1e-2, num = 5 }
        bootstrap = 10
        [psc.segment]
        variable = "x"
        start = -0.5
        stop = 0.5
        num = 20
        fixed = { y = 0.0 }
        [study]
        kind = "sample_size"
        sizes = [10, 20]
        """,
    "sweep": """
        [grid.axes.x]
        start = -2.0
        stop = 2.0
        num = 4
        [grid.axes.y]
        start = -1.0
        stop = 1.0
        num = 3
        [sweep]
        of = "phase"
        parameter = "mu"
        values = [0.5, 1.0]
        """,
    "prc": """
        [prc]
        direction = "x"
        amplitude = 0.5
        points = 32
        closeup = { start = 1.0, stop = 2.0, points = 16 }
        """,
}

NETWORK = """
name = "net"
seed = 7
[network]
neurons = 3
pulse_fractions = [0.01, 0.1]
noise = 1e-6
[phase]
omega0 = "computed"
rtol = 1e-8
window = "last_period"
horizon = 30.0
[[members]]
label = "clock"
beta = 0.5
model = { name = "radial_clock" }
[[members]]
label = "VdP"
beta = 0.0
model = { name = "vdp" }
"""

SUFFIX = {"cycle": ".cycle", "phase": "", "ftle": ".ftle", "trajectories": ".traj",
          "psc": ".psc", "place": ".place", "study": ".study", "sweep": ".sweep", "prc": ".prc",
          "network": ".network"}


def _config(tmp_path, command):
    text = NETWORK if command == "network" else (
        textwrap.dedent(VDP.format(name=command)) + textwrap.dedent(TABLES[command]))
    if command == "phase":  # one [plot] table
        text = text.replace("[plot]\nshow_cycle = false\n", "").replace(
            "[plot]\n", "[plot]\nshow_cycle = false\n")
    path = tmp_path / f"{command}.toml"
    path.write_text(text)
    return path


def _kernel_calls(monkeypatch) -> list:
    """Every call into the compiled kernels from now on (each integration goes through
    them)."""
    from fractaliso_cli.integrate import api

    calls = []
    real = api.kernels
    monkeypatch.setattr(api, "kernels", lambda *a, **k: calls.append(a) or real(*a, **k))
    return calls


@pytest.mark.parametrize("command", list(SUFFIX))
def test_plot_redraws_every_result_kind_without_integrating(tmp_path, command, monkeypatch):
    out = tmp_path / "out"
    args = [command, str(_config(tmp_path, command)), "--out", str(out)]
    if command not in ("cycle", "trajectories"):
        args += ["--workers", "1", "--no-progress"]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    name = "net" if command == "network" else command
    result = out / f"{name}{SUFFIX[command]}.h5"
    calls = _kernel_calls(monkeypatch)
    again = tmp_path / "again" / "figure.png"
    r = runner.invoke(app, ["plot", str(result), "-o", str(again)])
    assert r.exit_code == 0, r.output
    assert again.stat().st_size > 1000 and calls == []
    # without -o: beside the result, named as the command names it
    png = next(p for p in out.iterdir() if p.suffix == ".png" and p.name.startswith(name)
               and ".horizon" not in p.name)
    drawn = png.read_bytes()
    png.unlink()
    r = runner.invoke(app, ["plot", str(result)])
    assert r.exit_code == 0 and png.exists() and calls == [], r.output
    assert png.read_bytes() == drawn  # the same figure as the run drew


def test_plot_options_change_the_phase_portrait(tmp_path):
    out = tmp_path / "out"
    r = runner.invoke(app, ["phase", str(_config(tmp_path, "phase")), "--out", str(out),
                            "--workers", "1", "--no-progress"])
    assert r.exit_code == 0, r.output
    sizes = {}
    for opts in ([], ["--no-closeups"], ["--cmap", "twilight", "--isochrons", "0"]):
        png = tmp_path / f"p{len(sizes)}.png"
        r = runner.invoke(app, ["plot", str(out / "phase.h5"), "-o", str(png), *opts])
        assert r.exit_code == 0, r.output
        sizes[" ".join(opts)] = png.read_bytes()
    assert len(set(sizes.values())) == 3


def test_plot_refuses_a_file_that_is_not_a_result(tmp_path):
    text = tmp_path / "notes.h5"
    text.write_text("not HDF5")
    r = runner.invoke(app, ["plot", str(text)])
    assert r.exit_code == 2 and "not a fractaliso result file" in r.output
    assert "Traceback" not in r.output and len(r.output.strip().splitlines()) == 1
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = [1.0, 2.0]
    r = runner.invoke(app, ["plot", str(other)])
    assert r.exit_code == 2 and "not a fractaliso result file" in r.output
    r = runner.invoke(app, ["plot", str(tmp_path / "absent.h5")])
    assert r.exit_code == 2 and "no file" in r.output
