"""Issue 10: convergence and invariance studies, heavy-tail diagnostics, placement of A."""

import math
import textwrap

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from fractaliso_cli.analysis.placement import high_variation_set, propose_segments
from fractaliso_cli.analysis.sensitivity import estimate_sensitivity
from fractaliso_cli.analysis.study import (
    drift_verdict,
    invariance_verdict,
    level_rows,
    nested_size_study,
    new_indices,
    size_grid,
)
from fractaliso_cli.cli import app
from fractaliso_cli.integrate import api
from fractaliso_cli.models import get_model

from .test_sensitivity import CANTOR_D, cantor_parity_phase

runner = CliRunner()


def _synthetic(theta, xs, eps):
    return theta(xs), theta(xs[:, None] - eps[None, :]), theta(xs[:, None] + eps[None, :])


# --- continuation of a horizon ---------------------------------------------------------------

@pytest.mark.parametrize("window", ["full", "last_period"])
def test_continuing_a_horizon_matches_integrating_it_from_scratch(window):
    model = get_model("vdp")
    p = model.parameter_vector({})
    omega = model.omega0_paper
    period = 2 * math.pi / omega
    x0 = np.array([[0.5, 0.3], [1.0, -1.0], [2.0, 0.0], [-0.2, 2.5]])
    integ = api.Integrator(rtol=1e-11)

    def window_start(T):
        return 0.0 if window == "full" else T - period

    ref = api.ode_fourier_averages(model, x0, p, omega=omega, observable=0, t_end=100.0,
                                   t_window=window_start(100.0), integrator=integ)
    state = api.FourierContinuation.start(x0)
    for T in (30.0, 60.0, 100.0):
        if window != "full":  # the new window starts after the old horizon: nothing carried
            state.acc[:] = 0.0
        state = api.ode_fourier_continue(model, state, p, omega=omega, observable=0, t_end=T,
                                         t_window=window_start(T), integrator=integ)
    cont = (state.acc[:, 0] + 1j * state.acc[:, 1]) / (100.0 - window_start(100.0))
    assert np.all(state.t == 100.0) and np.all(state.status == 0)
    np.testing.assert_allclose(state.state, ref.final_state, atol=1e-8)
    dphi = np.angle(cont / ref.average)
    assert np.max(np.abs(dphi)) < 1e-8


# --- verdicts ---------------------------------------------------------------------------------

def test_drift_verdict():
    v = drift_verdict([4000, 12000, 24000], [0.59, 0.74, 0.81], [0.03, 0.01, 0.02])
    assert v.status == "still drifting" and "rising" in v.text
    v = drift_verdict([1, 2, 3], [0.40, 0.36, 0.365], [0.02, 0.02, 0.02])
    assert v.status == "converged"
    assert drift_verdict([1, 2], [0.3, 0.5], [0.2, 0.2]).status == "undetermined"
    assert drift_verdict([1, 2], [0.6, 0.6001], [np.nan, np.nan]).status == "undetermined"


def test_invariance_verdict():
    v, stats = invariance_verdict([0.64, 0.66, 0.65], [0.02, 0.02, 0.02])
    assert v.status == "consistent" and abs(stats["weighted_mean"] - 0.65) < 1e-9
    v, stats = invariance_verdict([0.3, 0.65], [0.02, 0.02])
    assert v.status == "inconsistent" and abs(stats["spread"] - 0.35) < 1e-12


# --- nested sample sizes ----------------------------------------------------------------------

def test_nested_grids_contain_each_other():
    sizes = [100, 200, 800]
    fine = size_grid(0.0, 1.0, 800)
    np.testing.assert_array_equal(fine, np.linspace(0.0, 1.0, 800))  # a psc run's grid
    seen = np.concatenate(new_indices(sizes))
    assert sorted(seen) == list(range(800))
    for n in sizes:
        np.testing.assert_array_equal(fine[level_rows(800, n)], fine[::800 // n])
        assert len(level_rows(800, n)) == n


def test_size_study_on_a_known_fractal_converges_and_the_tails_stay_quiet():
    eps = np.geomspace(1e-6, 1e-2, 13)
    xs = size_grid(0.0, 1.0, 64_000)
    calls = []

    def phases_of(idx):
        calls.append(len(idx))
        return _synthetic(cantor_parity_phase, xs[idx], eps)

    levels = nested_size_study(
        phases_of, [16_000, 32_000, 64_000],
        lambda c, lo, hi: estimate_sensitivity(c, lo, hi, eps, n_boot=50,
                                               rng=np.random.default_rng(0)))
    assert calls == [16_000, 16_000, 32_000]  # each level integrates only the points it adds
    betas = [s.beta for _, s, _ in levels]
    errors = [s.fit.stderr for _, s, _ in levels]
    assert drift_verdict([16_000, 32_000, 64_000], betas, errors).status == "converged"
    assert abs(betas[-1] - CANTOR_D) < max(3 * errors[-1], 0.03)
    for _, s, _ in levels:
        assert s.tails.warnings == []
        assert np.all(s.tails.top10_share[s.fit.lo:s.fit.hi + 1] < 0.2)
        assert abs(s.alpha - np.mean(s.tails.alpha_subsets)) < 0.05


def test_heavy_tail_warning_when_one_point_carries_the_average():
    """One jump at x = 0.5 and a point 1e-9 from it: at small ε only that point sees it."""
    xs = np.append(np.linspace(0.0, 0.45, 999), 0.5 - 1e-9)
    eps = np.geomspace(1e-8, 1e-3, 11)
    center, minus, plus = _synthetic(lambda x: np.where(np.asarray(x) > 0.5, np.pi, 0.0),
                                     xs, eps)
    s = estimate_sensitivity(center, minus, plus, eps, n_boot=20,
                             rng=np.random.default_rng(0))
    assert s.tails.warnings and "rests on few sample points" in s.tails.warnings[0]
    assert np.nanmax(s.tails.top10_share) == pytest.approx(1.0)
    assert np.all(s.tails.n_effective[np.isfinite(s.mean_f) & (s.mean_f > 0)] <= 1.0 + 1e-9)
    assert s.tails.n_needed[0] > 10 * len(xs)


# --- placement --------------------------------------------------------------------------------

def test_placement_finds_the_fractal_region_not_the_smooth_one():
    x = np.linspace(0.0, 1.0, 300)
    y = np.linspace(0.0, 1.0, 60)
    X, Y = np.meshgrid(x, y, indexing="ij")
    smooth = np.mod(2 * np.pi * 0.3 * X + Y, 2 * np.pi)
    theta = np.where(Y > 0.6, cantor_parity_phase(X), smooth)
    theta[:, 0] = np.nan  # a strip outside the basin is part of the set too (its border)
    mask = high_variation_set(theta, 0.5)
    assert not mask[:, 5:int(0.6 * 59) - 1].any()  # nothing in the smooth region
    proposals, _ = propose_segments({"x": x, "y": y}, theta, length=0.3, variable="x",
                                    count=3)
    best = proposals[0]
    assert best.variable == "x" and best.fixed["y"] > 0.6 and best.density > 0.3
    assert all(p.fixed["y"] > 0.6 for p in proposals)


# --- the command ------------------------------------------------------------------------------

STUDY = """
name = "st"
[model]
name = "vdp"
[phase]
rtol = 1e-10
window = "last_period"
[psc]
direction = "x"
epsilon = {{ start = 1e-6, stop = 1e-2, num = 5 }}
bootstrap = 20
[psc.segment]
variable = "x"
start = -0.5
stop = 0.5
num = 40
fixed = {{ y = 0.0 }}
[study]
{study}
"""


def _study_cfg(tmp_path, study, name="st.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(STUDY.format(study=study)))
    return p


def test_horizon_study_continues_stored_levels_and_matches_scratch(tmp_path):
    out = tmp_path / "out"
    cfg = _study_cfg(tmp_path, 'kind = "horizon"\nhorizons = [20.0, 40.0]')
    r = runner.invoke(app, ["study", str(cfg), "--out", str(out), "--no-progress"])
    assert r.exit_code == 0, r.output
    assert "continued from T = 20" in r.output
    # Extend the list: the stored levels are reused and T = 80 continues from T = 40.
    cfg = _study_cfg(tmp_path, 'kind = "horizon"\nhorizons = [20.0, 40.0, 80.0]')
    r = runner.invoke(app, ["study", str(cfg), "--out", str(out), "--no-progress"])
    assert r.exit_code == 0, r.output
    assert r.output.count("[reused") == 2 and "continued from T = 40" in r.output
    with h5py.File(out / "st.study.h5") as f:
        assert list(f["setting"][()]) == [20.0, 40.0, 80.0]
        assert f.attrs["verdict"] in ("converged", "still drifting", "undetermined")
        beta80 = f["beta"][2]
    # The same study point from scratch with psc at T = 80.
    psc = tmp_path / "psc.toml"
    psc.write_text(cfg.read_text().split("[study]")[0].replace("window =",
                                                               "horizon = 80.0\nwindow ="))
    r = runner.invoke(app, ["psc", str(psc), "--out", str(out), "--no-progress"])
    assert r.exit_code == 0, r.output
    with h5py.File(out / "st.psc.h5") as f:
        assert abs(f.attrs["beta"] - beta80) < 1e-3
        assert abs(f.attrs["beta"]) < 0.03  # Van der Pol: no fractal sensitivity


def test_segments_study_of_a_smooth_system_is_consistent_with_zero(tmp_path):
    segs = "\n".join(f"""[[study.segments]]
variable = "x"
start = {a}
stop = {b}
num = 40
fixed = {{ y = {y} }}""" for a, b, y in ((-0.5, 0.5, 0.0), (0.5, 1.5, 0.5)))
    cfg = _study_cfg(tmp_path, 'kind = "segments"\n' + segs)
    # a segments study needs no [psc.segment] (the shipped FR one has none)
    text = cfg.read_text()
    cfg.write_text(text[:text.index("[psc.segment]")] + text[text.index("[study]"):])
    r = runner.invoke(app, ["study", str(cfg), "--out", str(tmp_path), "--no-progress"])
    assert r.exit_code == 0, r.output
    with h5py.File(tmp_path / "st.study.h5") as f:
        assert f.attrs["verdict"] == "consistent"
        assert np.all(np.abs(f["beta"][()]) < 0.03)


@pytest.mark.parametrize("study,field,words", [
    ('kind = "horizon"\nhorizons = [40.0, 20.0]', "study.horizons", "increasing"),
    ('kind = "sample_size"\nsizes = [100, 250]', "study.sizes", "not a multiple of 100"),
    ('kind = "sample_size"\nsizes = [40, 20]', "study.sizes", "must increase"),
    ('kind = "segments"', "study.segments", "at least two"),
    ('kind = "segments"\nauto_segments = 2', "study.auto_segments", "[psc.placement]"),
    ('kind = "sideways"', "study.kind", "horizon"),
    ('kind = "sample_size"\nsizes = [0, 10]', "study.sizes", "at least 2"),
    ('kind = "rtol"\nrtols = [1e-9, 1e-6]', "study.rtols", "decreasing"),
])
def test_bad_study_input_exits_2(study, field, words, tmp_path):
    cfg = _study_cfg(tmp_path, study)
    r = runner.invoke(app, ["study", str(cfg), "--out", str(tmp_path), "--no-progress"])
    assert r.exit_code == 2, r.output
    assert field in r.output and words in r.output and "Traceback" not in r.output


def test_auto_segment_without_placement_is_a_config_error(tmp_path):
    p = tmp_path / "a.toml"
    p.write_text('name = "a"\n[model]\nname = "vdp"\n[psc]\ndirection = "x"\nsegment = "auto"\n')
    r = runner.invoke(app, ["psc", str(p), "--out", str(tmp_path)])
    assert r.exit_code == 2 and "psc.placement" in r.output


def test_rtol_study_runs_each_tolerance(tmp_path):
    cfg = _study_cfg(tmp_path, 'kind = "rtol"\nrtols = [1e-8, 1e-10]')
    r = runner.invoke(app, ["study", str(cfg), "--out", str(tmp_path), "--no-progress"])
    assert r.exit_code == 0, r.output
    with h5py.File(tmp_path / "st.study.h5") as f:
        np.testing.assert_allclose(f["setting"][()], [1e-8, 1e-10])
        assert np.all(np.abs(f["beta"][()]) < 0.05)  # Van der Pol at either tolerance


def test_a_steep_but_smooth_phase_does_not_raise_the_heavy_tail_warning():
    """A steep stretch concentrates ⟨f⟩ on few points too, but every f̃ scales like ε there."""
    xs = np.linspace(0.0, 1.0, 2000)
    eps = np.geomspace(1e-9, 1e-4, 11)
    center, minus, plus = _synthetic(lambda x: np.mod(3 * np.tanh(1e4 * (np.asarray(x) - 0.5)),
                                                      2 * np.pi), xs, eps)
    s = estimate_sensitivity(center, minus, plus, eps, n_boot=20,
                             rng=np.random.default_rng(0))
    assert np.min(s.tails.n_effective) < 30  # concentrated...
    assert s.tails.warnings == []  # ...but no jump: no warning
    assert abs(s.beta) < 0.02


PLACE = """
name = "pl"
[model]
name = "vdp"
[phase]
rtol = 1e-8
[psc]
direction = "x"
segment = "auto"
epsilon = { start = 1e-6, stop = 1e-2, num = 5 }
bootstrap = 10
[psc.placement]
num = 30
length = 0.4
[psc.placement.grid]
fixed = {}
[psc.placement.grid.axes]
x = { start = -1.0, stop = 1.0, num = 21 }
y = { start = -1.0, stop = 1.0, num = 21 }
"""


def test_place_and_psc_with_an_automatic_segment(tmp_path):
    """Van der Pol's phase winds around the unstable focus at the origin: the only place where
    neighbouring phases of a coarse grid jump, so the proposals pass next to it."""
    import json

    cfg = tmp_path / "pl.toml"
    cfg.write_text(PLACE)
    r = runner.invoke(app, ["place", str(cfg), "--out", str(tmp_path), "--no-progress"])
    assert r.exit_code == 0, r.output
    with h5py.File(tmp_path / "pl.place.h5") as f:
        best = json.loads(f.attrs["proposals"])[0]
        assert f["high_variation"][()].any()
    other = "y" if best["variable"] == "x" else "x"
    assert abs(best["fixed"][other]) <= 0.2 and best["start"] <= 0.0 <= best["stop"]
    r = runner.invoke(app, ["psc", str(cfg), "--out", str(tmp_path), "--no-progress"])
    assert r.exit_code == 0, r.output
    assert "set A placed automatically" in r.output
    with h5py.File(tmp_path / "pl.psc.h5") as f:
        seg = json.loads(f.attrs["segment"])
        assert f.attrs["segment_placed"] == 1 and seg["num"] == 30
        assert seg["variable"] == best["variable"] and seg["start"] == best["start"]
    assert (tmp_path / "pl.place.png").exists()


def test_a_slow_steady_drift_is_not_called_converged():
    """FR (E) measured here: each doubling of T moves β by less than 2 errors, but steadily."""
    v = drift_verdict([4000, 8000, 12000, 24000], [0.620, 0.710, 0.757, 0.790],
                      [0.020, 0.011, 0.014, 0.012])
    assert v.status == "still drifting" and "rising" in v.text


def test_study_rows_put_the_paper_value_beside_its_setting(tmp_path):
    from fractaliso_cli.reproduce.catalog import Job
    from fractaliso_cli.reproduce.report import judge_all
    from fractaliso_cli.reproduce.runner import JobRun, rows_for

    cfg = _study_cfg(tmp_path, 'kind = "horizon"\nhorizons = [20.0, 40.0]')
    r = runner.invoke(app, ["study", str(cfg), "--out", str(tmp_path), "--no-progress"])
    assert r.exit_code == 0, r.output
    job = Job("study:vdp", "IV", "study", str(cfg), paper="beta:vdp", tol=0.05,
              paper_setting=40.0)
    rows, _ = rows_for(JobRun(job, tmp_path / "st.study.h5", False, 0.0, True, tmp_path / "l"))
    judge_all(rows)
    assert [r.id for r in rows] == ["study:vdp:20", "study:vdp:40", "study:vdp:verdict"]
    assert rows[0].paper is None and rows[0].verdict == "info"
    assert rows[1].paper == 0.0 and rows[1].verdict == "ok"  # Van der Pol: β = 0 at T = 40
    assert rows[1].band[0] < 0.0 < rows[1].band[1] and "beta:vdp" in rows[1].evidence
    assert rows[2].verdict == "info" and rows[2].note


def test_a_plateau_carried_by_one_point_is_named_heavy_tails_not_noise():
    """One sample point 1e-9 from a jump keeps ⟨f⟩ flat at small ε; above, a smooth slope."""
    xs = np.append(np.linspace(0.0, 0.45, 3999), 0.5 - 1e-9)
    eps = np.geomspace(1e-8, 1e-2, 13)

    def theta(x):
        x = np.asarray(x)
        return np.mod(40.0 * x + np.where(x > 0.5, np.pi, 0.0), 2 * np.pi)

    s = estimate_sensitivity(*_synthetic(theta, xs, eps), eps, n_boot=10,
                             rng=np.random.default_rng(0))
    assert s.noise_floor > 0
    assert any("heavy tails, or integration noise" in w for w in s.fit.warnings)
    assert not any("(integration noise)" in w for w in s.fit.warnings)
