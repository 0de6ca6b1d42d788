"""A sample-size study takes its phases from a psc result of the same problem (study.reuse)."""

import json
import textwrap

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from fractaliso_cli.cli import app

runner = CliRunner()

PROBLEM = """
[model]
name = "vdp"
[phase]
rtol = {rtol}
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
"""
STUDY = """
[study]
kind = "sample_size"
sizes = [10, 20, 40]
"""
# every dataset of a study result that the phases determine (wall_s and nfev are costs)
SAME = ("setting", "beta", "beta_stderr", "beta_subset_stderr", "alpha_mdelta", "fit_lo",
        "mean_f")


def _write(path, text):
    path.write_text(textwrap.dedent(text))
    return path


def _psc(tmp_path, out, rtol="1e-8"):
    cfg = _write(tmp_path / "p.toml", 'name = "p"\n' + PROBLEM.format(rtol=rtol))
    r = runner.invoke(app, ["psc", str(cfg), "--out", str(out), "--workers", "1",
                            "--no-progress"])
    assert r.exit_code == 0, r.output


def _study(tmp_path, out, reuse=None, name="st.toml"):
    extra = f'reuse = "{reuse}"\n' if reuse else ""
    cfg = _write(tmp_path / name, 'name = "st"\n' + PROBLEM.format(rtol="1e-8") + STUDY + extra)
    r = runner.invoke(app, ["study", str(cfg), "--out", str(out), "--workers", "1",
                            "--no-progress"])
    assert r.exit_code == 0, r.output
    return r


def _kernel_calls(monkeypatch) -> list:
    """Every call into the compiled kernels from now on (each integration goes through
    them)."""
    from fractaliso_cli.integrate import api

    calls = []
    real = api.kernels
    monkeypatch.setattr(api, "kernels", lambda *a, **k: calls.append(a) or real(*a, **k))
    return calls


def _datasets(path):
    with h5py.File(path) as f:
        return {k: f[k][()] for k in SAME}, json.loads(f.attrs["how"])


@pytest.fixture(scope="module")
def computed(tmp_path_factory):
    """The study integrated from scratch (no psc result to reuse)."""
    tmp = tmp_path_factory.mktemp("computed")
    _study(tmp, tmp / "out")
    return _datasets(tmp / "out" / "st.study.h5")


def test_reusing_a_psc_result_gives_the_same_study_bitwise_and_integrates_nothing(
        tmp_path, computed, monkeypatch):
    out = tmp_path / "out"
    _psc(tmp_path, out)
    calls = _kernel_calls(monkeypatch)
    r = _study(tmp_path, out, reuse="p.psc.h5")
    assert calls == []
    assert "not reusing" not in r.output and r.output.count("nothing integrated") == 3
    data, how = _datasets(out / "st.study.h5")
    assert all(h == f"reused from {out / 'p.psc.h5'}" for h in how)
    assert computed[1] == ["10 new points", "10 new points", "20 new points"]
    for k in SAME:
        np.testing.assert_array_equal(data[k], computed[0][k], err_msg=k)


def test_the_reused_file_is_also_found_beside_the_config(tmp_path, computed):
    _psc(tmp_path, tmp_path)  # the psc result beside the config, the study in another --out
    r = _study(tmp_path, tmp_path / "elsewhere", reuse="p.psc.h5")
    data, how = _datasets(tmp_path / "elsewhere" / "st.study.h5")
    assert "not reusing" not in r.output and all(h.startswith("reused from") for h in how)
    np.testing.assert_array_equal(data["beta"], computed[0]["beta"])


def test_a_psc_result_at_another_rtol_is_refused_naming_the_field(tmp_path, computed,
                                                                  monkeypatch):
    out = tmp_path / "out"
    _psc(tmp_path, out, rtol="1e-9")
    calls = _kernel_calls(monkeypatch)
    r = _study(tmp_path, out, reuse="p.psc.h5")
    assert calls  # the study integrates (and the counter sees it)
    lines = [ln for ln in r.output.splitlines() if "study.reuse" in ln]
    assert len(lines) == 1 and "phase.rtol differs" in lines[0] and "1e-09" in lines[0]
    data, how = _datasets(out / "st.study.h5")
    assert how == ["10 new points", "10 new points", "20 new points"]
    np.testing.assert_array_equal(data["beta"], computed[0]["beta"])


def test_a_missing_psc_result_is_named_and_the_study_computes(tmp_path, computed):
    r = _study(tmp_path, tmp_path / "out", reuse="absent.psc.h5")
    assert "study.reuse: absent.psc.h5 not found" in r.output
    data, _ = _datasets(tmp_path / "out" / "st.study.h5")
    np.testing.assert_array_equal(data["beta"], computed[0]["beta"])


@pytest.mark.parametrize("sizes,words", [
    ("[10, 15, 40]", "not a multiple of 15"),
    ("[20, 10, 40]", "must increase"),
])
def test_sizes_that_are_not_every_k_th_point_of_the_finest_grid_exit_2(tmp_path, sizes,
                                                                       words):
    text = 'name = "st"\n' + PROBLEM.format(rtol="1e-8") + STUDY.replace("[10, 20, 40]", sizes)
    cfg = _write(tmp_path / "st.toml", text)
    r = runner.invoke(app, ["study", str(cfg), "--out", str(tmp_path), "--no-progress"])
    assert r.exit_code == 2, r.output
    assert "study.sizes" in r.output and words in r.output and "Traceback" not in r.output
    assert len([ln for ln in r.output.splitlines() if ln.strip()]) == 1, r.output


def test_reuse_outside_a_sample_size_study_is_a_config_error(tmp_path):
    text = ('name = "st"\n' + PROBLEM.format(rtol="1e-8")
            + '[study]\nkind = "rtol"\nrtols = [1e-6, 1e-8]\nreuse = "p.psc.h5"\n')
    r = runner.invoke(app, ["study", str(_write(tmp_path / "st.toml", text)), "--out",
                            str(tmp_path)])
    assert r.exit_code == 2 and "study.reuse" in r.output


def test_a_psc_result_of_other_code_is_refused_naming_the_fingerprints(tmp_path, computed):
    out = tmp_path / "out"
    _psc(tmp_path, out)
    with h5py.File(out / "p.psc.h5", "a") as f:
        f.attrs["code_fingerprint"] = "0123456789abcdef"  # as if an edited model made it
    r = _study(tmp_path, out, reuse="p.psc.h5")
    lines = [ln for ln in r.output.splitlines() if "study.reuse" in ln]
    assert len(lines) == 1 and "computed by other code" in lines[0]
    assert "0123456789abcdef" in lines[0]
    data, how = _datasets(out / "st.study.h5")
    assert how == ["10 new points", "10 new points", "20 new points"]
    np.testing.assert_array_equal(data["beta"], computed[0]["beta"])
