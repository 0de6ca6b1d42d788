"""The observable checked on the cycle before anything is integrated with it: an observable
without a first harmonic there, or not finite there, is bad input (exit 2) for every command
that computes phases, and the ratio |c1| / rms(g - <g>) matches closed forms."""

import logging
import math
import textwrap

import numpy as np
import pytest
from typer.testing import CliRunner

from fractaliso_cli.analysis.harmonic import MIN_FIRST_HARMONIC, first_harmonic
from fractaliso_cli.cli import app
from fractaliso_cli.config import load_config
from fractaliso_cli.experiments.common import resolve_model
from fractaliso_cli.experiments.cycles import cycle_sample
from fractaliso_cli.integrate import api
from fractaliso_cli.models.observable import observable_of

runner = CliRunner()

VDP = """
name = "obs"
[model]
name = "vdp"
[phase]
observable = {observable}
horizon = 30.0
rtol = 1e-6
[grid.axes.x]
start = -2.0
stop = 2.0
num = 3
[grid.axes.y]
start = 0.5
stop = 1.0
num = 2
[plot]
show_cycle = false
[psc]
direction = "x"
epsilon = {{ start = 1e-6, stop = 1e-2, num = 5 }}
[psc.segment]
variable = "x"
start = -0.5
stop = 0.5
num = 4
fixed = {{ y = 0.0 }}
[trajectories]
initial = [[0.5, 0.5]]
t_end = 10.0
samples = 10
[prc]
direction = "x"
amplitude = [0.1]
points = 16
check_points = 0
[sweep]
of = "phase"
parameter = "mu"
values = [1.0]
"""


def _config(tmp_path, observable: str):
    path = tmp_path / "obs.toml"
    path.write_text(textwrap.dedent(VDP.format(observable=f'"{observable}"')))
    return path


@pytest.fixture
def no_fourier_average(monkeypatch):
    """Any Fourier average (a batch, or the phase origin of the cycle) fails the test."""
    def refuse(*args, **kwargs):
        raise AssertionError("a Fourier average was computed before the observable was checked")

    for name in ("ode_fourier_averages", "map_fourier_averages", "ode_adaptive_averages",
                 "ode_fourier_continue"):
        monkeypatch.setattr(api, name, refuse)


def _refused(tmp_path, command: str, observable: str):
    out = tmp_path / "out"
    r = runner.invoke(app, [command, str(_config(tmp_path, observable)), "--out", str(out)])
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output
    assert "field 'phase.observable'" in r.output and f"g = {observable}" in r.output
    assert not out.exists() or not any(out.iterdir())  # no result, no checkpoint
    return r.output


@pytest.mark.parametrize("command", ["cycle", "phase", "psc", "trajectories", "prc", "sweep"])
def test_even_observable_on_a_symmetric_cycle_is_refused(tmp_path, no_fourier_average, command):
    """Van der Pol's cycle is symmetric under (x, y) -> (-x, -y), so x**2 has only even
    harmonics: its first Fourier coefficient on the cycle is zero up to round-off."""
    output = _refused(tmp_path, command, "x**2")
    ratio = float(output.split("|c1| / rms(g - <g>) = ")[1].split(",")[0])
    assert ratio < 1e-9
    assert "symmetric" in output


@pytest.mark.parametrize("observable", ["2j", "exp(2j*pi*y)*exp(2j*pi*y)**-1"])
def test_constant_observable_is_refused(tmp_path, no_fourier_average, observable):
    output = _refused(tmp_path, "phase", observable)
    assert "constant on the cycle" in output and "= 0.00e+00" in output


@pytest.mark.parametrize("observable", ["x**1000000", "sqrt(-1 - x**2)", "1e308*1e308*x"])
def test_nonfinite_observable_is_refused(tmp_path, no_fourier_average, observable):
    output = _refused(tmp_path, "phase", observable)
    assert "is not finite on the cycle" in output


def test_default_observable_runs(tmp_path):
    """Van der Pol's g = y (unset: the model's) passes and the phases are computed."""
    path = tmp_path / "obs.toml"
    path.write_text(textwrap.dedent(VDP.format(observable='"y"')).replace(
        'observable = "y"\n', ""))
    out = tmp_path / "out"
    r = runner.invoke(app, ["phase", str(path), "--out", str(out), "--no-progress"])
    assert r.exit_code == 0, r.output
    assert "6/6 phases" in r.output and (out / "obs.h5").exists()


MAP = """
name = "map_obs"
[model]
name = "mezic_map"
[phase]
observable = {observable}
horizon = 500
[grid.axes.x]
start = 0.2
stop = 0.3
num = 2
[grid.axes.y]
start = 0.0
stop = 0.5
num = 2
[plot]
show_cycle = false
"""


@pytest.mark.parametrize("observable", ['"x"', '"exp(2j*pi*y)"'])
def test_map_observables_run(tmp_path, observable):
    """On the invariant circle of the map of Sec. III.B (Fig. 10) x = h(y) varies with y, and
    exp(2 pi i y) is the circle's first harmonic itself."""
    path = tmp_path / "m.toml"
    path.write_text(textwrap.dedent(MAP.format(observable=observable)))
    r = runner.invoke(app, ["phase", str(path), "--out", str(tmp_path / "out"),
                            "--no-progress"])
    assert r.exit_code == 0, r.output
    assert "4/4 phases" in r.output


def _sample(tmp_path, model: str, parameters: str = ""):
    path = tmp_path / "s.toml"
    path.write_text(f'name = "s"\n[model]\nname = "{model}"\n{parameters}\n')
    cfg, _ = load_config(path)
    m, params = resolve_model(cfg)
    return m, params, cycle_sample(cfg, m, params)


# The radial clock's cycle is the unit circle, x = cos(omega t), y = sin(omega t).  With
# theta = omega t: c1 = <g e^{-i theta}>, and rms(g - <g>) from the Fourier series of g:
#   x:             c1 = 1/2,  rms = 1/sqrt(2)                         -> 1/sqrt(2)
#   x**3:          (3 cos + cos 3 theta)/4: c1 = 3/8, rms^2 = (9 + 1)/32 -> 3/(2 sqrt(5))
#   x + x**2/2:    c1 = 1/2, rms^2 = 1/2 + 1/32                         -> 1/2 / sqrt(17/32)
#   x + 1j*y:      e^{i theta}: c1 = 1, rms = 1                          -> 1
#   x - 1j*y:      e^{-i theta} has no e^{+i theta} component            -> 0
RADIAL = [("x", 1 / math.sqrt(2)), ("x**3", 3 / (2 * math.sqrt(5))),
          ("x + 0.5*x**2", 0.5 / math.sqrt(17 / 32)), ("x + 1j*y", 1.0), ("x - 1j*y", 0.0)]


@pytest.mark.parametrize("omega", [1.0, 2.5])
def test_ratio_matches_closed_form_on_the_radial_clock(tmp_path, omega):
    m, params, sample = _sample(tmp_path, "radial_clock",
                                f"parameters = {{ omega = {omega} }}")
    assert sample.omega0 == pytest.approx(omega, rel=1e-9)
    for text, expected in RADIAL:
        g = observable_of(m, text).values(sample.points, params)
        assert first_harmonic(g, sample.phases, sample.weights).ratio == pytest.approx(
            expected, abs=1e-6), text


def test_ratio_matches_closed_form_on_a_map(tmp_path):
    """Fig. 1(b)'s attractor is x = nu0 with y rotating by nu0: g = y is a sawtooth in the
    phase, c1 = 1/(2 pi) and rms = 1/sqrt(12), so the ratio is sqrt(3)/pi; x is constant."""
    m, params, sample = _sample(tmp_path, "fig1b_map")
    checks = {text: first_harmonic(observable_of(m, text).values(sample.points, params),
                                   sample.phases, sample.weights)
              for text in ("y", "exp(2j*pi*y)", "x")}
    assert checks["y"].ratio == pytest.approx(math.sqrt(3) / math.pi, abs=1e-6)
    assert checks["exp(2j*pi*y)"].ratio == pytest.approx(1.0, abs=1e-6)
    assert checks["x"].constant and not checks["x"].passed


def test_first_harmonic_of_samples():
    """The trapezoid rule on evenly spaced samples of one period: exact for a trigonometric
    polynomial of low degree; NaN and constants are caught."""
    theta = 2 * np.pi * np.arange(64) / 64
    assert first_harmonic(3 + np.cos(theta), theta).ratio == pytest.approx(1 / np.sqrt(2))
    assert first_harmonic(np.cos(2 * theta), theta).ratio < 1e-14
    assert first_harmonic(np.full(64, 1e-300), theta).constant
    g = np.sin(theta)
    g[5] = np.inf
    assert first_harmonic(g, theta).nonfinite == 5 and not first_harmonic(g, theta).passed
    assert MIN_FIRST_HARMONIC == 1e-3


@pytest.fixture
def warnings_seen():
    """The lines of the ``fractaliso`` logger (the CLI prints them on stderr)."""
    lines = []
    handler = logging.Handler()
    handler.emit = lambda record: lines.append(record.getMessage())
    log = logging.getLogger("fractaliso")
    log.addHandler(handler)
    yield lines
    log.removeHandler(handler)


def test_configured_omega0_far_from_the_cycle_warns(tmp_path, warnings_seen):
    """phase.omega0 = 0.95 on Van der Pol (cycle 0.9429558...): over T = 30 the phases move
    by up to 30 x 0.0070 = 0.21 rad, far above check.threshold; the run still completes."""
    path = _config(tmp_path, "y")
    path.write_text(path.read_text().replace("horizon = 30.0", "horizon = 30.0\nomega0 = 0.95"))
    r = runner.invoke(app, ["phase", str(path), "--out", str(tmp_path / "out"),
                            "--no-progress"])
    assert r.exit_code == 0, r.output
    drift = [w for w in warnings_seen if "phase.omega0 = 0.95 differs" in w]
    assert len(drift) == 1 and "0.94295584" in drift[0] and "2.11e-01 rad" in drift[0]


def test_configured_omega0_close_to_the_cycle_is_quiet(tmp_path, warnings_seen):
    path = _config(tmp_path, "y")
    path.write_text(path.read_text().replace("horizon = 30.0",
                                             "horizon = 30.0\nomega0 = 0.94295585"))
    r = runner.invoke(app, ["phase", str(path), "--out", str(tmp_path / "out"),
                            "--no-progress"])
    assert r.exit_code == 0, r.output
    assert not [w for w in warnings_seen if "differs" in w]


def test_without_a_cycle_the_observable_is_not_checked_once(tmp_path, warnings_seen):
    """The linear test system has no cycle and no start point: the run goes on (its phases
    are whatever they are) with one warning that g was not checked."""
    path = tmp_path / "lin.toml"
    path.write_text('name = "lin"\n[model]\nname = "linear"\n[phase]\nhorizon = 5.0\n'
                    '[grid.axes.x]\nstart = 0.5\nstop = 1.0\nnum = 2\n[grid.fixed]\ny = 0.5\n'
                    '[plot]\nshow_cycle = false\n')
    r = runner.invoke(app, ["phase", str(path), "--out", str(tmp_path / "out"),
                            "--no-progress"])
    assert r.exit_code == 0, r.output
    skipped = [w for w in warnings_seen if "not checked on the cycle" in w]
    assert len(skipped) == 1 and "give cycle.start" in skipped[0]
