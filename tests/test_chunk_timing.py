"""Chunks sized by time: their sizes, bitwise independence of the chunking (time-sized, fixed,
interrupted and resumed in other sizes, on Dask), checkpoints named by rows, and an interrupt
that loses about one chunk per worker."""

import json
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
from functools import partial
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from fractaliso_cli.analysis.phase import PhaseProblem
from fractaliso_cli.cli import app
from fractaliso_cli.execution.checkpoint import (
    CheckpointOfOldFormat,
    checkpoint_folder,
)
from fractaliso_cli.execution.chunks import (
    GROWTH,
    MAX_AUTO_CHUNK,
    MIN_AUTO_CHUNK,
    ChunkPlan,
    timed_chunk_size,
)
from fractaliso_cli.execution.engine import missing_rows, run_chunked
from fractaliso_cli.execution.phases import PHASE_FIELDS, phase_arrays
from fractaliso_cli.integrate.api import Integrator
from fractaliso_cli.models import get_model

ROOT = Path(__file__).resolve().parents[1]
RESOLVED = {"name": "t", "model": {"name": "lorenz"}, "phase": {"horizon": 5.0}}


def _problem():
    m = get_model("lorenz")
    return PhaseProblem(m, tuple(m.parameter_vector()), m.omega0_paper, 0, 5.0, "full",
                        Integrator("DOP853", 1e-9), m.domain_radius)


def _x0(n):
    return np.column_stack([np.linspace(-48.8, -48.75, n), np.full(n, 100.0),
                            np.full(n, 319.0)])


def _rows_on_disk(folder):
    """(start, stop) of the whole chunk files in a checkpoint folder."""
    found = []
    for p in folder.glob("*.npz"):
        m = re.fullmatch(r"(\d+)-(\d+)", p.stem)
        if m:
            found.append((int(m[1]), int(m[2])))
    return sorted(found)


def test_first_chunks_are_small_then_sized_from_the_rate():
    assert timed_chunk_size(None, 20.0, 0, 10_000, 4) == MIN_AUTO_CHUNK
    # 100 rows/s for 20 s: 2000 rows, but at most GROWTH times the largest finished chunk
    assert timed_chunk_size(100.0, 20.0, 8, 10**6, 4) == GROWTH * 8
    assert timed_chunk_size(100.0, 20.0, 4096, 10**6, 4) == 2000
    assert timed_chunk_size(1e9, 20.0, 10**6, 10**9, 4) == MAX_AUTO_CHUNK
    assert timed_chunk_size(0.01, 20.0, 8, 10**6, 4) == MIN_AUTO_CHUNK  # a slow row
    assert timed_chunk_size(float("inf"), 1.0, 8, 10**6, 1) == GROWTH * 8
    # the end of the batch: at most the remaining rows' share per worker
    assert timed_chunk_size(100.0, 20.0, 4096, 400, 4) == 96
    assert timed_chunk_size(100.0, 20.0, 4096, 5, 4) == 5
    assert timed_chunk_size(100.0, 20.0, 4096, 12, 4) == MIN_AUTO_CHUNK


def test_a_plan_covers_its_gaps_once_in_order():
    plan = ChunkPlan([(0, 10), (30, 95)], workers=2)
    chunks = []
    while (chunk := plan.take()) is not None:
        chunks.append(chunk)
        plan.finished(chunk, chunk.rows / 50.0)  # 50 rows/s, 1 s wanted: 48 rows
    rows = [r for c in chunks for r in range(c.start, c.stop)]
    assert rows == [*range(10), *range(30, 95)]
    assert [c.index for c in chunks] == list(range(len(chunks)))
    assert plan.remaining == 0
    fixed = ChunkPlan([(0, 23)], workers=4, chunk_size=5)
    sizes = [(c.start, c.stop) for c in iter(fixed.take, None)]
    assert sizes == [(0, 5), (5, 10), (10, 15), (15, 20), (20, 23)]


def test_time_sized_chunks_grow_to_the_target_and_balance_the_end():
    plan = ChunkPlan([(0, 5000)], workers=2, chunk_seconds=1.0)
    sizes = []
    while (chunk := plan.take()) is not None:
        sizes.append(chunk.rows)
        plan.finished(chunk, chunk.rows / 200.0)  # 200 rows/s per worker
    assert sizes[:3] == [8, 32, 128]  # small first, then grown by GROWTH at most
    assert 200 in sizes and max(sizes) == 200  # a chunk takes chunk_seconds
    assert sizes[-1] <= 8 and sizes[-2] <= sizes[-3]  # the tail is shared out
    assert missing_rows(10, [(0, 3), (5, 7)]) == [(3, 5), (7, 10)]
    assert missing_rows(10, []) == [(0, 10)]
    assert missing_rows(10, [(0, 10)]) == []


class Stop(Exception):
    pass


def _interrupted(path, x0, after):
    """A time-sized run stopped by an exception once ``after`` chunks are saved."""
    compute = partial(phase_arrays, _problem())
    calls = []

    def stopping(rows):
        calls.append(len(rows))
        if len(calls) > after + 1:  # +1: the compile call on one row
            raise Stop()
        return compute(rows)

    with pytest.raises(Stop):
        run_chunked(stopping, x0, PHASE_FIELDS, workers=1, chunk_seconds=0.5,
                    checkpoint_for=path, resolved=RESOLVED, progress=False)


def test_time_sized_resumed_and_fixed_runs_are_bitwise_equal(tmp_path):
    x0 = _x0(300)
    compute = partial(phase_arrays, _problem())
    fixed, _ = run_chunked(compute, x0, PHASE_FIELDS, workers=1, chunk_size=300,
                           progress=False)
    timed, stats = run_chunked(compute, x0, PHASE_FIELDS, workers=2, chunk_seconds=0.5,
                               progress=False)
    assert stats.chunks_total > 3

    path = tmp_path / "r.h5"
    _interrupted(path, x0, after=3)
    saved = _rows_on_disk(checkpoint_folder(path))
    assert len(saved) == 3 and len({b - a for a, b in saved}) > 1  # sizes grew
    assert saved[-1][1] < 300
    manifest = json.loads((checkpoint_folder(path) / "manifest.json").read_text())
    assert "chunk_size" not in manifest
    resumed, rstats = run_chunked(compute, x0, PHASE_FIELDS, workers=2, chunk_size=7,
                                  checkpoint_for=path, resolved=RESOLVED, progress=False)
    assert rstats.chunks_resumed == 3
    assert rstats.chunks_computed == -(-(300 - saved[-1][1]) // 7)  # only the missing rows
    for name in PHASE_FIELDS:
        assert np.array_equal(timed[name], fixed[name], equal_nan=True), name
        assert np.array_equal(resumed[name], fixed[name], equal_nan=True), name


def test_time_sized_dask_run_equals_local():
    distributed = pytest.importorskip("distributed")
    x0 = _x0(60)
    compute = partial(phase_arrays, _problem())
    local, _ = run_chunked(compute, x0, PHASE_FIELDS, workers=1, chunk_size=60,
                           progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        remote, stats = run_chunked(compute, x0, PHASE_FIELDS, chunk_seconds=0.5,
                                    scheduler=cluster.scheduler_address, progress=False)
    assert stats.backend.startswith("dask") and stats.chunks_total > 2
    for name in PHASE_FIELDS:
        assert np.array_equal(local[name], remote[name], equal_nan=True), name


def test_a_checkpoint_of_the_old_format_is_refused_naming_fresh(tmp_path):
    x0 = _x0(16)
    path = tmp_path / "r.h5"
    folder = checkpoint_folder(path)
    folder.mkdir(parents=True)
    (folder / "manifest.json").write_text(json.dumps(
        {"format": 2, "fingerprint": "0" * 64, "config": RESOLVED, "n_items": 16,
         "chunk_size": 8}))
    compute = partial(phase_arrays, _problem())
    with pytest.raises(CheckpointOfOldFormat, match="--fresh") as refused:
        run_chunked(compute, x0, PHASE_FIELDS, checkpoint_for=path, resolved=RESOLVED,
                    progress=False)
    assert "older version" in str(refused.value) and str(folder) in str(refused.value)
    out, stats = run_chunked(compute, x0, PHASE_FIELDS, checkpoint_for=path,
                             resolved=RESOLVED, progress=False, fresh=True)
    assert stats.chunks_resumed == 0 and np.isfinite(out["phase"]).all()


CONFIG = """
name = "tm"
[model]
name = "lorenz"
[phase]
horizon = 500.0
[grid]
fixed = {{ y = 100.0, z = 319.0 }}
[grid.axes.x]
start = -48.8
stop = -48.75
num = {num}
[plot]
show_cycle = false
[execution]
chunk_seconds = {seconds}
"""


def _datasets(path):
    with h5py.File(path) as f:
        return {k: f[k][()] for k in ("phase", "status", "nfev", "x")}


def test_sigterm_loses_about_one_chunk_per_worker_and_resume_is_bitwise(tmp_path):
    """A real `fractaliso phase` run with chunks of about 1 s on 2 workers: SIGTERM once a
    few chunks are saved ends it with 143, the work it abandons is at most about one
    chunk_seconds per worker, and the same command resumes to the uninterrupted result."""
    # enough rows that the run cannot finish between the sixth saved chunk and the signal
    # (a quiet machine does 240 of them in about 3 s)
    seconds, workers, rows = 1.0, 2, 720
    cfg = tmp_path / "tm.toml"
    cfg.write_text(textwrap.dedent(CONFIG.format(num=rows, seconds=seconds)))
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "fractaliso_cli", "phase", str(cfg), "--out", str(out),
           "--workers", str(workers), "--no-progress"]
    env = {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env)
    folder = checkpoint_folder(out / "tm.h5")
    deadline = time.time() + 120
    # past the small first chunks: chunks of about chunk_seconds are running
    while time.time() < deadline and len(_rows_on_disk(folder)) < 6 and proc.poll() is None:
        time.sleep(0.05)
    time.sleep(0.7 * seconds)  # the running chunks near their end: the most there is to lose
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert "Traceback" not in err and "run the same command again to resume" in err
    saved = _rows_on_disk(folder)
    rows_saved = sum(b - a for a, b in saved)
    assert len(saved) >= 6 and rows_saved < rows, err
    lost = re.search(r"\((\d+) trajectories, ([\d.]+) s of work\) abandoned", err)
    assert lost, err
    rows_lost, seconds_lost = int(lost[1]), float(lost[2])
    # what ran when the signal came: at most one chunk per worker, each of about
    # chunk_seconds (generous: the rate of a loaded machine varies)
    assert seconds_lost <= workers * seconds * 2.0 + 0.5, err
    assert rows_lost <= workers * max(b - a for a, b in saved) * 2, err

    r = CliRunner().invoke(app, cmd[3:])
    assert r.exit_code == 0, r.output
    m = re.search(r"chunks: (\d+) computed, (\d+) from checkpoint", r.output)
    assert int(m[2]) == len(saved), r.output
    assert not folder.exists()
    r = CliRunner().invoke(app, ["phase", str(cfg), "--out", str(tmp_path / "whole"),
                                 "--no-progress"])
    assert r.exit_code == 0, r.output
    got, ref = _datasets(out / "tm.h5"), _datasets(tmp_path / "whole" / "tm.h5")
    for k in ref:
        assert np.array_equal(got[k], ref[k], equal_nan=True), k
