"""The execution layer: Dask equals local, kill-and-resume equals uninterrupted, refusals."""

import json
import os
import re
import signal
import subprocess
import sys
import textwrap
import time

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from fractaliso_cli.analysis.phase import PhaseProblem
from fractaliso_cli.cli import app
from fractaliso_cli.config import load_config, resolved_json
from fractaliso_cli.execution.checkpoint import Checkpoint, checkpoint_folder
from fractaliso_cli.execution.phases import run_phases
from fractaliso_cli.integrate.api import Integrator
from fractaliso_cli.models import get_model

runner = CliRunner()

CONFIG = """
name = "ckpt"
[model]
name = "lorenz"
[phase]
horizon = {horizon}
[grid]
fixed = {{ y = 100.0, z = 319.0 }}
[grid.axes.x]
start = -48.8
stop = -48.75
num = {num}
[plot]
show_cycle = false
[execution]
chunk_size = 4
"""


def _problem():
    m = get_model("lorenz")
    return PhaseProblem(m, tuple(m.parameter_vector()), m.omega0_paper, 0, 5.0, "full",
                        Integrator("DOP853", 1e-9), m.domain_radius)


def _x0(n=24):
    return np.column_stack([np.linspace(-48.8, -48.75, n), np.full(n, 100.0),
                            np.full(n, 319.0)])


def test_dask_local_cluster_is_bit_identical_to_local():
    distributed = pytest.importorskip("distributed")
    pb, x0 = _problem(), _x0()
    local, _ = run_phases(pb, x0, workers=2, chunk_size=5, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        remote, stats = run_phases(pb, x0, chunk_size=3, scheduler=cluster.scheduler_address,
                                   progress=False)
    assert stats.backend.startswith("dask")
    assert np.array_equal(local.phase, remote.phase, equal_nan=True)
    assert np.array_equal(local.nfev, remote.nfev)


def test_chunk_sizes_and_checkpointing_do_not_change_numbers(tmp_path):
    pb, x0 = _problem(), _x0()
    results = []
    for size in (1, 5, 24):
        res, stats = run_phases(pb, x0, workers=2, chunk_size=size, progress=False,
                                checkpoint_for=tmp_path / f"r{size}.h5", resolved={"a": 1})
        assert stats.chunks_total == -(-24 // size)
        results.append(res.phase)
    assert all(np.array_equal(results[0], r) for r in results[1:])


def _write(tmp_path, **kw):
    p = tmp_path / "ckpt.toml"
    p.write_text(textwrap.dedent(CONFIG.format(**kw)))
    return p


def _datasets(path):
    with h5py.File(path) as f:
        return ({k: f[k][()] for k in ("phase", "status", "nfev", "x")},
                {k: f.attrs[k] for k in ("config", "config_resolved", "omega0")})


def _finished(folder):
    """Whole chunk files (a kill during a save can leave a hidden temporary beside them)."""
    return [p for p in folder.glob("*.npz") if not p.name.startswith(".")]


def test_killed_run_resumes_and_equals_uninterrupted(tmp_path):
    cfg = _write(tmp_path, horizon=500.0, num=48)  # 12 chunks of about 0.1 s each
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "fractaliso_cli", "phase", str(cfg), "--out", str(out),
           "--workers", "1", "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    folder = checkpoint_folder(out / "ckpt.h5")
    deadline = time.time() + 120
    while time.time() < deadline and len(_finished(folder)) < 3 \
            and proc.poll() is None:
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    saved = len(_finished(folder))
    assert 3 <= saved < 12, err
    assert "run the same command again to resume" in err
    assert not (out / "ckpt.h5").exists()

    r = runner.invoke(app, ["phase", str(cfg), "--out", str(out), "--workers", "2",
                            "--no-progress"])
    assert r.exit_code == 0, r.output
    m = re.search(r"chunks: (\d+) computed, (\d+) from checkpoint, of (\d+)", r.output)
    computed, resumed, total = map(int, m.groups())
    assert resumed == saved and computed == total - saved and total == 12
    assert not folder.exists()

    r = runner.invoke(app, ["phase", str(cfg), "--out", str(tmp_path / "whole"),
                            "--no-progress"])
    assert r.exit_code == 0, r.output
    got, got_attrs = _datasets(out / "ckpt.h5")
    ref, ref_attrs = _datasets(tmp_path / "whole" / "ckpt.h5")
    for k in ref:
        assert np.array_equal(got[k], ref[k], equal_nan=True), k
    assert got_attrs == ref_attrs


def test_resume_with_changed_config_is_refused(tmp_path):
    cfg = _write(tmp_path, horizon=5.0, num=8)
    out = tmp_path / "o"
    folder = checkpoint_folder(out / "ckpt.h5")
    folder.mkdir(parents=True)
    # A checkpoint left by an interrupted run with another horizon.
    cfg_other, _ = load_config(_write(tmp_path, horizon=6.0, num=8))
    Checkpoint.open(out / "ckpt.h5", json.loads(resolved_json(cfg_other)), n_items=8)
    cfg = _write(tmp_path, horizon=5.0, num=8)
    r = runner.invoke(app, ["phase", str(cfg), "--out", str(out), "--no-progress"])
    assert r.exit_code == 2
    assert "field 'phase.horizon'" in r.output and "6.0" in r.output and "--fresh" in r.output
    r = runner.invoke(app, ["phase", str(cfg), "--out", str(out), "--no-progress", "--fresh"])
    assert r.exit_code == 0, r.output


def test_progress_is_drawn_in_a_notebook(monkeypatch):
    """A Jupyter kernel's stderr is no terminal: the bar is redrawn with carriage returns (no
    ANSI codes, which a notebook shows as text), at the terminal's rate, then cleared."""
    import io
    import sys
    import types

    from fractaliso_cli.execution import progress

    class ZMQInteractiveShell:  # what a notebook's get_ipython() returns
        pass

    shell = ZMQInteractiveShell()
    monkeypatch.setitem(sys.modules, "IPython", types.SimpleNamespace(get_ipython=lambda: shell))
    assert progress.in_notebook()
    monkeypatch.setattr(progress, "BAR_INTERVAL_S", 0.0)  # every update, as a slow run's
    stream = io.StringIO()  # isatty() is False, as for the kernel's stream
    bar = progress.Progress(100, "phases", stream=stream)
    bar.update(40)  # a plain log would wait PLAIN_INTERVAL_S for its first line
    bar.update(60)
    summary = bar.close(workers=1)
    text = stream.getvalue()
    assert text.count("\r[") == 2 and "40/100" in text and "100/100" in text
    assert "\033" not in text and text.endswith("\r") and "\n" not in text
    assert summary.startswith("phases: 100 traj")
    monkeypatch.setitem(sys.modules, "IPython", types.SimpleNamespace(get_ipython=lambda: None))
    assert not progress.in_notebook()
