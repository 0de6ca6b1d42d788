"""Checkpoints that protect themselves (checksums, foreign and corrupted chunks, plot-only
edits, a run lock), signals honoured within seconds, and a status for every NaN phase."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from fractaliso_cli import __version__
from fractaliso_cli.execution.checkpoint import (
    Checkpoint,
    CheckpointLocked,
    CheckpointMismatch,
    checkpoint_folder,
    lock_path,
)
from fractaliso_cli.execution.engine import run_chunked

ROOT = Path(__file__).resolve().parents[1]
FIELDS = {"y": (np.float64, np.nan), "status": (np.int8, 0)}
RESOLVED = {"name": "r", "model": {"name": "vdp", "title": None}, "phase": {"horizon": 5.0},
            "plot": {"cmap": "hsv"}, "description": ""}


def _compute(x):
    return {"y": x[:, 0] ** 2, "status": np.zeros(len(x), dtype=np.int8)}


class Stop(Exception):
    pass


def _partial_run(path, stop_after=3, resolved=RESOLVED):
    x0 = np.arange(40, dtype=float)[:, None]
    calls = []

    def compute(x):
        calls.append(1)
        if len(calls) > stop_after + 1:  # +1: the compile call on one row
            raise Stop()
        return _compute(x)

    with pytest.raises(Stop):
        run_chunked(compute, x0, FIELDS, workers=1, chunk_size=8, checkpoint_for=path,
                    resolved=resolved, progress=False)
    return x0


def test_corrupted_truncated_empty_and_foreign_chunks_are_recomputed(tmp_path, capsys):
    path = tmp_path / "r.h5"
    x0 = _partial_run(path, stop_after=4)
    folder = checkpoint_folder(path)
    names = [f"{8 * k}-{8 * k + 8}.npz" for k in range(4)]
    assert sorted(p.name for p in folder.glob("*.npz")) == sorted(names)
    data = (folder / names[1]).read_bytes()
    (folder / names[1]).write_bytes(data[: len(data) // 2])  # truncated
    (folder / names[2]).write_bytes(b"")  # empty
    (folder / names[3]).write_bytes((folder / names[0]).read_bytes())  # other rows' chunk
    other = Checkpoint.open(tmp_path / "other.h5", {"name": "other"}, n_items=40)
    other.save(0, 8, _compute(x0[:8]))
    other.close()
    (folder / names[0]).write_bytes((checkpoint_folder(tmp_path / "other.h5") / names[0])
                                    .read_bytes())  # same rows, another config
    capsys.readouterr()
    out, stats = run_chunked(_compute, x0, FIELDS, workers=1, chunk_size=8,
                             checkpoint_for=path, resolved=RESOLVED, progress=False)
    err = capsys.readouterr().err
    for name in names:
        assert str(folder / name) in err, err
    assert "another config" in err and "holds rows 0-8, not 24-32" in err
    assert stats.chunks_resumed == 0 and stats.chunks_computed == 5
    np.testing.assert_array_equal(out["y"], x0[:, 0] ** 2)


def test_resume_keeps_good_chunks_and_manifest_is_clean(tmp_path):
    path = tmp_path / "r.h5"
    x0 = _partial_run(path, stop_after=2)
    manifest = json.loads((checkpoint_folder(path) / "manifest.json").read_text())
    assert manifest["version"] == __version__
    assert "title" not in manifest["config"]["model"]  # unset fields are not recorded
    edited = dict(RESOLVED, plot={"cmap": "twilight", "dpi": 300}, description="new words")
    out, stats = run_chunked(_compute, x0, FIELDS, workers=1, chunk_size=8,
                             checkpoint_for=path, resolved=edited, progress=False)
    assert stats.chunks_resumed == 2 and stats.chunks_computed == 3
    changed = dict(RESOLVED, phase={"horizon": 6.0})
    with pytest.raises(CheckpointMismatch, match="phase.horizon"):
        Checkpoint.open(path, changed, n_items=40)


def test_chunks_of_other_code_are_never_resumed(tmp_path):
    """The manifest records the code fingerprint; a checkpoint of other code (an edited model,
    another numba) is refused naming both, and --fresh (fresh=True) starts afresh."""
    from fractaliso_cli.execution.checkpoint import CheckpointOfOtherCode
    from fractaliso_cli.fingerprint import code_fingerprint

    path = tmp_path / "r.h5"
    x0 = _partial_run(path, stop_after=2)
    manifest_path = checkpoint_folder(path) / "manifest.json"
    manifest = json.loads(manifest_path.read_text())
    assert manifest["code_fingerprint"] == code_fingerprint()
    manifest["code_fingerprint"] = "0123456789abcdef"
    manifest_path.write_text(json.dumps(manifest))
    with pytest.raises(CheckpointOfOtherCode, match="0123456789abcdef") as refused:
        run_chunked(_compute, x0, FIELDS, workers=1, chunk_size=8, checkpoint_for=path,
                    resolved=RESOLVED, progress=False)
    assert code_fingerprint() in str(refused.value) and "--fresh" in str(refused.value)
    out, stats = run_chunked(_compute, x0, FIELDS, workers=1, chunk_size=8,
                             checkpoint_for=path, resolved=RESOLVED, progress=False,
                             fresh=True)
    assert stats.chunks_resumed == 0 and stats.chunks_computed == 5
    np.testing.assert_array_equal(out["y"], x0[:, 0] ** 2)


def test_a_live_lock_refuses_and_a_stale_one_is_taken_over(tmp_path, capsys):
    path = tmp_path / "r.h5"
    lock = lock_path(path)
    other = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        import socket

        lock.write_text(json.dumps({"pid": other.pid, "host": socket.gethostname(),
                                    "started": "2026-01-01T00:00:00+00:00"}))
        with pytest.raises(CheckpointLocked) as info:
            Checkpoint.open(path, RESOLVED, n_items=8)
        assert str(other.pid) in str(info.value) and str(lock) in str(info.value)
    finally:
        other.kill()
        other.wait()
    ck = Checkpoint.open(path, RESOLVED, n_items=8)  # the owner is dead now
    assert f"process {other.pid}" in capsys.readouterr().err
    assert json.loads(lock.read_text())["pid"] == os.getpid()
    ck.close()
    assert not lock.exists()


def _long_config(tmp_path):
    cfg = tmp_path / "long.toml"
    cfg.write_text(textwrap.dedent("""
        name = "long"
        [model]
        name = "vdp"
        [phase]
        horizon = 2000000.0
        rtol = 1e-8
        [grid.axes.x]
        start = -2.0
        stop = 2.0
        num = 2
        [grid.axes.y]
        start = -2.0
        stop = 2.0
        num = 4
        [plot]
        show_cycle = false
        [execution]
        chunk_size = 4
    """))
    return cfg


def test_sigterm_during_a_long_chunk_stops_within_seconds(tmp_path):
    """Each chunk here takes far longer than the test: the run must stop on SIGTERM with
    exit 143 soon after, saying what it abandoned, and leave its checkpoint resumable."""
    cfg = _long_config(tmp_path)
    out = tmp_path / "o"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    p = subprocess.Popen([sys.executable, "-m", "fractaliso_cli", "phase", str(cfg), "--out",
                          str(out), "--workers", "1", "--no-progress"], env=env,
                         stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 60
        while not (checkpoint_folder(out / "long.h5") / "manifest.json").exists():
            assert p.poll() is None and time.time() < deadline
            time.sleep(0.1)
        time.sleep(1.5)  # inside the first chunk's kernels now
        t0 = time.perf_counter()
        p.send_signal(signal.SIGTERM)
        err = p.communicate(timeout=30)[1]
        latency = time.perf_counter() - t0
    finally:
        p.kill()
    assert p.returncode == 143, err
    assert "Traceback" not in err
    assert "interrupted" in err
    assert latency < 10.0, latency  # generous: about 1 s on an idle machine
    assert not lock_path(out / "long.h5").exists()


def test_every_nan_phase_has_a_status(tmp_path):
    from fractaliso_cli.analysis.phase import compute_phases
    from fractaliso_cli.config import validate_config
    from fractaliso_cli.execution.engine import status_summary
    from fractaliso_cli.experiments.common import phase_problem, resolve_model
    from fractaliso_cli.integrate.api import STATUS_NAMES

    cfg = validate_config({"name": "v", "model": {"name": "vdp"}, "phase": {"horizon": 30.0}})
    model, params = resolve_model(cfg)
    problem, _ = phase_problem(cfg, model, params, None)
    res = compute_phases(problem, np.array([[0.0, 0.0], [1.0, np.nan], [1.0, 1.0]]))
    assert [STATUS_NAMES[int(s)] for s in res.status] == ["zero_average", "nonfinite_input",
                                                         "ok"]
    assert np.isnan(res.phase[:2]).all() and np.isfinite(res.phase[2])
    assert np.all(np.isnan(res.phase) == (res.status != 0))
    assert status_summary(res.status) == "; status: 1 zero_average, 1 nonfinite_input"


def test_interleaved_subsets_are_not_mirror_images():
    from fractaliso_cli.analysis.tails import subset_labels, subset_slopes

    rng = np.random.default_rng(3)
    eps = np.geomspace(1e-6, 1e-2, 6)
    n = 400
    half = rng.random((n // 2, 1)) * eps[None, :] ** rng.uniform(0.3, 0.9, (n // 2, 1))
    f = np.vstack([half, half[::-1]])  # symmetric about the centre of A
    alphas = subset_slopes(f, eps, 0, 5)
    assert len({round(a, 12) for a in alphas}) == 4  # no two subsets are mirror images
    labels = subset_labels(n)
    assert np.all(labels == labels[::-1]) and np.bincount(labels).min() == n // 4


def test_heavy_tail_warning_names_both_causes():
    from fractaliso_cli.analysis.tails import tail_diagnostics

    eps = np.geomspace(1e-6, 1e-2, 6)
    f = np.zeros((1000, 6))
    f[:3] = 1.0
    d = tail_diagnostics(f, eps, [0.5], 0, 5)
    assert d.warnings and "integration noise" in d.warnings[0] and "points" in d.warnings[0]


def test_second_run_into_a_locked_output_exits_2(tmp_path):
    import socket

    from typer.testing import CliRunner

    from fractaliso_cli.cli import app

    cfg = tmp_path / "c.toml"
    cfg.write_text(textwrap.dedent("""
        name = "lk"
        [model]
        name = "vdp"
        [phase]
        horizon = 5.0
        [grid.axes.x]
        start = -1.0
        stop = 1.0
        num = 2
        [grid.axes.y]
        start = -1.0
        stop = 1.0
        num = 2
        [plot]
        show_cycle = false
    """))
    out = tmp_path / "o"
    out.mkdir()
    other = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        lock_path(out / "lk.h5").write_text(json.dumps({"pid": other.pid,
                                                        "host": socket.gethostname()}))
        r = CliRunner().invoke(app, ["phase", str(cfg), "--out", str(out), "--no-progress"])
    finally:
        other.kill()
        other.wait()
    assert r.exit_code == 2, r.output
    assert "another fractaliso run" in r.output and str(other.pid) in r.output
    assert not (out / "lk.h5").exists()
