"""A stratified psc run is checkpointed round by round: interrupted in its third round, the
same command resumes (the first rounds from their checkpoints) and gives the bits of an
uninterrupted run; a finished run leaves no round checkpoint behind."""

import h5py
import numpy as np
from typer.testing import CliRunner

from fractaliso_cli.cli import app
from fractaliso_cli.experiments import psc as psc_experiment

from .test_sensitivity import _cfg

runner = CliRunner()
ARRAYS = ("x", "phase_center", "phase_minus", "phase_plus", "mean_f", "mean_f_stderr")


def _config(tmp_path):
    cfg = _cfg(tmp_path, num=120)
    cfg.write_text(cfg.read_text().replace("[psc]\n", "[psc]\nsampling = \"stratified\"\n"
                                                      "budget = 1900\n"))
    return cfg


def _psc(cfg, out):
    return runner.invoke(app, ["psc", str(cfg), "--out", str(out), "--no-progress"])


def test_an_interrupted_stratified_run_resumes_bitwise(tmp_path, monkeypatch):
    cfg = _config(tmp_path)
    whole = _psc(cfg, tmp_path / "whole")
    assert whole.exit_code == 0, whole.output

    calls = {"n": 0}
    real = psc_experiment.run_phases

    def interrupted_in_round_three(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    out = tmp_path / "resumed"
    with monkeypatch.context() as m:
        m.setattr(psc_experiment, "run_phases", interrupted_in_round_three)
        stopped = _psc(cfg, out)
    assert stopped.exit_code == 130, stopped.output
    assert len(psc_experiment.round_folders(out / "t_psc.psc.h5")) == 2  # rounds 1 and 2 kept

    resumed = _psc(cfg, out)
    assert resumed.exit_code == 0, resumed.output
    assert not psc_experiment.round_folders(out / "t_psc.psc.h5")  # the result holds them
    with h5py.File(tmp_path / "whole" / "t_psc.psc.h5") as a, \
            h5py.File(out / "t_psc.psc.h5") as b:
        for name in ARRAYS:
            np.testing.assert_array_equal(a[name][()], b[name][()], err_msg=name)
        assert a.attrs["beta"] == b.attrs["beta"]
