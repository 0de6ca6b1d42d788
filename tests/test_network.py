"""The network reliability experiment: exact zeros without noise, linear scaling with the noise
for a non-sensitive model, seeded draws independent of how the work is split, the tables, and
bad input."""

import csv
import io
import json
import textwrap

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from fractaliso_cli.cli import app
from fractaliso_cli.config.network import load_network
from fractaliso_cli.experiments import network
from fractaliso_cli.paper import (
    BETA,
    LABELS,
    NETWORK_MAX,
    NETWORK_MEAN,
    PULSE_FRACTIONS,
    paper_row,
)

runner = CliRunner()

SUITE = """
name = "t_net"
seed = 7
[network]
neurons = {neurons}
pulse_fractions = [0.01, 0.1]
noise = {noise}
sort = "{sort}"
[phase]
omega0 = "computed"
rtol = 1e-10
window = "last_period"
horizon = 40.0
[execution]
chunk_size = {chunk}
[[members]]
label = "clock"
beta = 0.5
model = {{ name = "radial_clock" }}
[[members]]
label = "VdP"
beta = 0.0
model = {{ name = "vdp" }}
direction = "{direction}"
[profiles.quick.network]
neurons = 3
[profiles.paper.members."VdP".phase]
rtol = 1e-6
"""

SINGLE = """
name = "t_single"
seed = 7
[model]
name = "radial_clock"
[network]
neurons = {neurons}
pulse_fractions = [0.01, 0.1]
noise = {noise}
label = "clock"
[phase]
omega0 = "computed"
rtol = 1e-10
window = "last_period"
horizon = 40.0
"""


def _write(tmp_path, text=SUITE, name="net.toml", **kw):
    args = dict(neurons=8, noise=1e-6, sort="config", chunk=0, direction="x")
    args.update(kw)
    p = tmp_path / name
    p.write_text(textwrap.dedent(text.format(**args)))
    return p


def _run(path, profile=None, workers=2):
    spec, _ = load_network(path, profile)
    return network.run(spec, workers=workers, progress=False)


def test_paper_tables_are_transcribed_consistently():
    for model in LABELS:
        means, maxima = NETWORK_MEAN[model], NETWORK_MAX[model]
        assert len(means) == len(maxima) == len(PULSE_FRACTIONS) + 1
        assert np.mean(means[:-1]) == pytest.approx(means[-1], rel=0.03)  # the "Mean" row
        assert max(maxima[:-1]) == maxima[-1]  # the "Maximum" row
        assert model in BETA
    assert paper_row(NETWORK_MEAN, "ml_elliptic", 0.01) == 2.37e-03
    assert paper_row(NETWORK_MAX, "fitzhugh_rinzel", None) == 7.78e-01
    assert paper_row(NETWORK_MEAN, "vdp", 0.01) is None
    assert paper_row(NETWORK_MEAN, "plant", 0.3) is None


def test_draws_are_keyed_by_seed_model_and_repetition():
    a = network.draw(3, "vdp", 2, 4, 10, per_pulse=False)
    b = network.draw(3, "vdp", 2, 4, 10, per_pulse=False)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert np.all(a[0][:, 0] == a[0][:, 3])  # shared phases across pulse sizes
    assert not np.array_equal(a[0][0], a[0][1])  # repetitions differ
    c = network.draw(3, "plant", 2, 4, 10, per_pulse=False)
    assert not np.array_equal(a[1], c[1])
    # One repetition alone is the same draw as within several.
    one = network.draw(3, "vdp", 1, 4, 10, per_pulse=False)
    np.testing.assert_array_equal(one[1][0], a[1][0])


def test_zero_perturbation_gives_the_same_state_bit_for_bit():
    rng = np.random.default_rng(0)
    base = rng.normal(size=(5, 3))
    e = np.zeros((5, 3))
    e[:, 0] = 0.37
    x, x_tilde = network.pulse_pair(base, e, np.zeros(5))
    assert np.array_equal(x, x_tilde)
    assert np.array_equal(x, base + e)


def test_no_noise_gives_exactly_zero_errors(tmp_path):
    res = _run(_write(tmp_path, noise=0.0))
    for m in res.members:
        assert m.error.shape == (1, 2, 8)
        assert np.all(m.error == 0.0), m.label
        assert np.all(m.status == 0)


def test_errors_scale_linearly_with_the_noise_for_non_sensitive_models(tmp_path):
    small = _run(_write(tmp_path, noise=1e-6, name="a.toml"))
    large = _run(_write(tmp_path, noise=1e-5, name="b.toml"))
    for s, g in zip(small.members, large.members):
        np.testing.assert_array_equal(s.theta, g.theta)  # the same neurons
        np.testing.assert_allclose(g.xi, 10 * s.xi, rtol=1e-12)
        assert np.all(s.error > 0)
        ratio = g.error / s.error
        np.testing.assert_allclose(ratio, 10.0, rtol=0.02, err_msg=s.label)


def test_same_seed_same_table_however_the_work_is_split(tmp_path):
    a = _run(_write(tmp_path, chunk=3, name="a.toml"), workers=1)
    b = _run(_write(tmp_path, chunk=0, name="b.toml"), workers=2)
    single = _run(_write(tmp_path, text=SINGLE, name="c.toml"))
    for ma, mb in zip(a.members, b.members):
        np.testing.assert_array_equal(ma.error, mb.error)
    # The radial clock alone draws the same neurons and gets the same errors as in the suite.
    np.testing.assert_array_equal(single.members[0].theta, a.members[0].theta)
    np.testing.assert_array_equal(single.members[0].error, a.members[0].error)
    assert network.markdown_tables(a) == network.markdown_tables(b)


def test_sorting_by_beta_and_profile_patching_a_member(tmp_path):
    res = _run(_write(tmp_path, sort="beta"), profile="quick")
    assert [m.label for m in res.members] == ["VdP", "clock"]
    assert res.members[0].error.shape == (1, 2, 3)
    spec, _ = load_network(_write(tmp_path), "paper+quick")
    vdp = [c for c in spec.members if c.model.name == "vdp"][0]
    assert vdp.phase.rtol == 1e-6 and vdp.network.neurons == 3
    assert [c for c in spec.members if c.model.name != "vdp"][0].phase.rtol == 1e-10


def test_network_command_writes_tables_and_figure(tmp_path):
    cfg = _write(tmp_path)
    out = tmp_path / "out"
    r = runner.invoke(app, ["network", str(cfg), "--out", str(out), "--no-progress"])
    assert r.exit_code == 0, r.output
    assert "Mean phase error" in r.output
    with h5py.File(out / "t_net.network.h5") as f:
        assert f["error"].shape == (2, 1, 2, 8)
        assert f["mean_error"].shape == (2, 1, 2)
        assert f["frac_above"].shape == (2, 1, 2, 3)
        assert json.loads(f.attrs["labels"]) == ["clock", "VdP"]
        assert np.all(np.isnan(f["paper_mean"][()]))  # no paper values for these models
        assert f.attrs["config"] == cfg.read_text()
        np.testing.assert_allclose(f["mean_error"][0, 0], np.mean(f["error"][0, 0], axis=-1))
    md = (out / "t_net.network.md").read_text()
    assert "| 0.01 × V_range |" in md and "| Maximum |" in md
    rows = list(csv.DictReader(io.StringIO((out / "t_net.network.csv").read_text())))
    stats = {r["statistic"] for r in rows}
    assert {"mean_error", "max_error", "frac_above_1e-05"} <= stats
    assert len([r for r in rows if r["statistic"] == "mean_error"]) == 2 * 3  # 2 models x (2+1)
    assert (out / "t_net.network.png").stat().st_size > 1000


def test_repetitions_report_the_spread(tmp_path):
    p = _write(tmp_path, neurons=4)
    p.write_text(p.read_text().replace("noise = 1e-06", "noise = 1e-06\nrepetitions = 3"))
    res = _run(p)
    assert res.mean_error().shape == (2, 3, 2)
    md = network.markdown_tables(res)
    assert "Spread over 3 repetitions" in md and "median over repetitions" in md
    rows = network.csv_rows(res)
    assert any(",median," in r for r in rows) and any(",2," in r for r in rows)


@pytest.mark.parametrize("edit,field,words", [
    (("noise = 1e-06", "noise = -1.0"), "network.noise", "greater than or equal to 0"),
    (("pulse_fractions = [0.01, 0.1]", "pulse_fractions = []"), "network.pulse_fractions",
     "at least 1"),
    (('direction = "x"', 'direction = "V"'), "members.1.network.direction",
     "unknown variable"),
    (('name = "vdp"', 'name = "nope"'), "members.1.model.name", "unknown model"),
    (("horizon = 40.0", "horizon = -4.0"), "phase.horizon", "greater than 0"),
    (('label = "clock"', 'label = "VdP"'), "members.1.label", "distinct"),
    (('[profiles.paper.members."VdP".phase]', '[profiles.paper.members."X".phase]'),
     "profiles.paper.members.X", "no member labelled"),
    (("sort = \"config\"", "sort = \"random\""), "network.sort", "'beta' or 'config'"),
    (("seed = 7", "seed = 7\n[model]\nname = \"vdp\""), "model", "own model"),
])
def test_bad_network_input_exits_2_naming_the_field(edit, field, words, tmp_path):
    p = _write(tmp_path)
    text = p.read_text()
    assert edit[0] in text
    p.write_text(text.replace(edit[0], edit[1], 1))
    r = runner.invoke(app, ["network", str(p), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2, r.output
    assert f"field '{field}'" in r.output and words in r.output, r.output
    assert "Traceback" not in r.output
    assert not (tmp_path / "o").exists()


def test_network_on_a_config_without_network_table_exits_2(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text('name = "x"\n[model]\nname = "vdp"\n')
    r = runner.invoke(app, ["network", str(p), "--out", str(tmp_path)])
    assert r.exit_code == 2 and "field 'network'" in r.output
