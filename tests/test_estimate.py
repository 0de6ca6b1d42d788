"""`--estimate`: a run's trajectories counted from the config alone, its cost scaled from a
timed sample, nothing computed or written.  (How close the time comes to a real run is
measured by benchmarks/bench_estimate.py, not asserted here: this machine is shared.)"""

import math
import textwrap

import pytest
from typer.testing import CliRunner

from fractaliso_cli.cli import app
from fractaliso_cli.experiments.estimate import CostEstimate

runner = CliRunner()

PSC = """
name = "est"
[model]
name = "vdp"
[phase]
horizon = 60.0
method = "RK45"
[psc]
direction = "x"
epsilon = {{ start = 1e-6, stop = 1e-2, num = 5 }}
{sampling}
[psc.segment]
variable = "x"
start = -0.5
stop = 0.5
num = 40
fixed = {{ y = 0.0 }}
[check]
sample = {check}
rtol_factor = 0.1
"""


def _estimate(tmp_path, sampling="", check=0):
    config = tmp_path / "est.toml"
    config.write_text(textwrap.dedent(PSC.format(sampling=sampling, check=check)))
    out = tmp_path / "o"
    r = runner.invoke(app, ["psc", str(config), "--estimate", "--out", str(out),
                            "--workers", "1"])
    assert r.exit_code == 0, r.output
    assert not out.exists()  # nothing computed into --out
    return r.output


def test_psc_estimate_counts_the_runs_trajectories(tmp_path):
    """40 points and 5 epsilon: 40 (1 + 2·5) = 440 phases; the check's 8 points at rtol / 10
    and twice the horizon cost 8 · 2 · 10^(1/5) trajectories (RK45: steps scale as
    rtol^(-1/5))."""
    output = _estimate(tmp_path, check=8)
    check = 8 * 2 * 10 ** (1 / 5)
    assert f"trajectories: 440 + {check:.0f} for the convergence check" in output
    per_core = float(output.split("measured: ")[1].split(" ms")[0]) * 1e-3
    hours = float(output.split("here, ")[1].split(" CPU-hours")[0])
    assert hours == pytest.approx((440 + check) * per_core / 3600, rel=2e-2)


def test_stratified_estimate_counts_its_budget(tmp_path):
    output = _estimate(tmp_path, sampling='sampling = "stratified"\nbudget = 1234')
    assert "trajectories: 1234\n" in output


def test_phase_estimate_counts_the_grid(tmp_path):
    config = tmp_path / "grid.toml"
    config.write_text('name = "g"\n[model]\nname = "vdp"\n[phase]\nhorizon = 30.0\n'
                      '[grid.axes.x]\nstart = -1.0\nstop = 1.0\nnum = 12\n'
                      '[grid.axes.y]\nstart = -1.0\nstop = 1.0\nnum = 5\n')
    r = runner.invoke(app, ["phase", str(config), "--estimate", "--out", str(tmp_path / "o")])
    assert r.exit_code == 0, r.output
    assert "trajectories: 60\n" in r.output
    assert not (tmp_path / "o").exists()


def test_phase_estimate_times_the_gradient(tmp_path):
    config = tmp_path / "grid.toml"
    config.write_text('name = "g"\n[model]\nname = "vdp"\n[phase]\nhorizon = 30.0\n'
                      'gradient = true\n'
                      '[grid.axes.x]\nstart = -1.0\nstop = 1.0\nnum = 6\n'
                      '[grid.axes.y]\nstart = -1.0\nstop = 1.0\nnum = 5\n')
    r = runner.invoke(app, ["phase", str(config), "--estimate", "--out", str(tmp_path / "o")])
    assert r.exit_code == 0, r.output
    per_point = float(r.output.split("variational system): ")[1].split(" ms")[0])
    per_row = float(r.output.split("measured: ")[1].split(" ms")[0])
    hours = float(r.output.split("here, ")[1].split(" CPU-hours")[0])
    assert hours * 3.6e6 == pytest.approx(30 * (per_point + per_row), rel=0.01)
    assert "(30 points timed" in r.output and not (tmp_path / "o").exists()


def test_cost_arithmetic():
    cost = CostEstimate(trajectories=1000, check_trajectories=50.0,
                        core_s_per_trajectory=0.02, workers=4, sample=64, compile_s=1.0,
                        peak_memory_mb=300.0)
    assert cost.core_seconds == pytest.approx(21.0)
    assert cost.wall_s == pytest.approx(21.0 / 4)
    assert cost.cpu_hours == pytest.approx(21.0 / 3600)
    assert cost.wall_on(64) == pytest.approx(21.0 / 64)
    assert math.isclose(float(cost.lines()[1].split("measured: ")[1].split(" ms")[0]), 20.0)
    with_gradient = CostEstimate(1000, 50.0, 0.02, 4, 64, 1.0, 300.0, (("gradient", 0.5, 32),))
    assert with_gradient.core_seconds == pytest.approx(21.0 + 500.0)
    assert with_gradient.lines()[2] == "gradient: 500 ms per point per core (32 points timed)"


def test_isostable_estimate_times_psi_after_the_phases(tmp_path):
    from .closed_forms import stuart_landau

    config = tmp_path / "iso.toml"
    config.write_text(stuart_landau("t_iso_est") + '[grid.axes.x]\nstart = -1.5\nstop = 1.5\n'
                      'num = 8\n[grid.axes.y]\nstart = -1.5\nstop = 1.5\nnum = 6\n')
    r = runner.invoke(app, ["isostable", str(config), "--estimate", "--out",
                            str(tmp_path / "o")])
    assert r.exit_code == 0, r.output
    assert "trajectories: 48\n" in r.output
    per_point = float(r.output.split("close to the cycle): ")[1].split(" ms")[0])
    per_row = float(r.output.split("measured: ")[1].split(" ms")[0])
    hours = float(r.output.split("here, ")[1].split(" CPU-hours")[0])
    assert hours * 3.6e6 == pytest.approx(48 * (per_point + per_row), rel=0.01)
    assert not (tmp_path / "o").exists()
