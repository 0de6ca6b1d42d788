"""Run the catalog's jobs through the CLI, reuse results already in --out, extract the rows."""

from __future__ import annotations

import json
import math
import os
import resource
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import h5py

from ..commands import COMMANDS, load
from ..commands.network import NETWORK_DECADES
from ..io.hdf5 import read_attrs
from .catalog import JOBS, SECTIONS, Job
from .ledger import Cost, Ledger, fingerprint
from .report import Figure, Row

EXPECTATIONS = Path(__file__).with_name("quick_expected.json")


@dataclass
class JobRun:
    job: Job
    result: Path
    reused: bool
    seconds: float
    ok: bool
    log: Path
    skipped: bool = False  # --report-only and no reusable result
    cost: Cost | None = None  # recorded over every invocation that worked on the result


class JobInterrupted(Exception):
    """A job's process was stopped by SIGINT or SIGTERM (exit code 130 or 143)."""

    def __init__(self, job: Job, returncode: int):
        super().__init__(f"{job.id} was interrupted (exit {returncode})")
        self.job, self.returncode = job, returncode


# exit codes of a job stopped by SIGINT or SIGTERM: its own (130, 143) or the signal's
INTERRUPTED = (130, 143, -signal.SIGINT, -signal.SIGTERM)
GRACE_S = 60.0  # how long an interrupted job may take to save its chunks and exit


def _profile(job: Job, quick: bool) -> str | None:
    names = [p for p in (job.profile, "quick" if quick else None) if p]
    return "+".join(names) or None


def _result_path(job: Job, out: Path, quick: bool) -> Path:
    command = COMMANDS[job.command]
    cfg, _ = load(command, job.config, _profile(job, quick))
    return out / f"{cfg.name}{command.suffix}"


def _reusable(path: Path, config_text: str, profile: str | None) -> bool:
    if not path.exists():
        return False
    try:
        with h5py.File(path, "r") as f:
            return (f.attrs.get("config") == config_text
                    and f.attrs.get("profile") == (profile or "default"))
    except OSError:
        return False


def _command(job: Job, out: Path, quick: bool, workers: int | None = None,
             scheduler: str | None = None) -> list[str]:
    cmd = [sys.executable, "-m", "fractaliso_cli", job.command, job.config, "--out", str(out)]
    if job.profile:
        cmd += ["--profile", job.profile]
    if quick:
        cmd.append("--quick")
    if COMMANDS[job.command].batch:  # --no-progress, --workers and --scheduler
        cmd.append("--no-progress")
        if workers is not None:
            cmd += ["--workers", str(workers)]
        if scheduler is not None:
            cmd += ["--scheduler", scheduler]
    return cmd


def _cpu_of_children() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _stop(proc: subprocess.Popen, sig: int) -> None:
    """Let an interrupted job save its chunks: a terminal's Ctrl-C reaches it directly; a
    signal sent to this process alone is passed on.  Killed if it does not exit in time."""
    try:
        proc.wait(timeout=2.0)
        return
    except subprocess.TimeoutExpired:
        proc.send_signal(sig)
    try:
        proc.wait(timeout=GRACE_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def run_job(job: Job, out: Path, quick: bool, root: Path, dry: bool = False,
            ledger: Ledger | None = None, on_start=None, workers: int | None = None,
            scheduler: str | None = None) -> JobRun:
    """Run one job unless its result is already in ``out`` (``dry``: never run);
    ``on_start(log_path)`` is called when it starts computing.  ``workers`` and
    ``scheduler`` go to the commands that integrate batches (results do not depend on them).

    The seconds it took are added to ``ledger`` (default: the one in ``out``), also when it is
    interrupted, which raises KeyboardInterrupt, the caller's SIGTERM exception or
    :class:`JobInterrupted` after the job has exited.
    """
    ledger = ledger or Ledger(out)
    profile = _profile(job, quick)
    result = _result_path(job, out, quick)
    log = out / "logs" / f"{job.id.replace(':', '_')}.log"
    log.parent.mkdir(parents=True, exist_ok=True)
    text = (root / job.config).read_text()
    key = fingerprint(text, profile)
    figure_missing = bool(job.caption) and not result.with_suffix(".png").exists()
    if _reusable(result, text, profile) and not figure_missing:
        return JobRun(job, result, True, 0.0, True, log, cost=ledger.cost(job.id, key))
    if dry:
        return JobRun(job, result, False, 0.0, False, log, skipped=True)
    if on_start is not None:
        on_start(log)
    t0, cpu0 = time.perf_counter(), _cpu_of_children()
    with open(log, "w") as fh:
        proc = subprocess.Popen(_command(job, out, quick, workers, scheduler), cwd=root,
                                stdout=fh,
                                stderr=subprocess.STDOUT,
                                env={**os.environ, "PYTHONUNBUFFERED": "1"})
        try:
            rc = proc.wait()
        except BaseException as exc:
            # recorded first: a second signal may cut the wait for the job short
            ledger.add(job.id, key, time.perf_counter() - t0, _cpu_of_children() - cpu0, False)
            _stop(proc, signal.SIGINT if isinstance(exc, KeyboardInterrupt) else signal.SIGTERM)
            raise
    seconds = time.perf_counter() - t0
    cost = ledger.add(job.id, key, seconds, _cpu_of_children() - cpu0, rc == 0)
    if rc in INTERRUPTED:
        raise JobInterrupted(job, rc)
    return JobRun(job, result, False, seconds, rc == 0, log, cost=cost)


def rows_for(run: JobRun) -> tuple[list[Row], list[Figure]]:
    """The report rows of a job's result (from its command's declaration) and its figure."""
    job = run.job
    sec = SECTIONS[job.section]
    if run.skipped:
        return [Row(job.id, sec, f"{job.id} (not computed: no result for this config in the "
                    "output folder)", None)], []
    if not run.ok or not run.result.exists():
        return [Row(job.id, sec, f"{job.id} (run failed: see {run.log})", None)], []
    figures = []
    png = run.result.with_suffix(".png")
    if job.caption and png.exists():
        figures.append(Figure(sec, job.caption, png.name))
    rows = COMMANDS[job.command].rows
    return (rows(job, run.result, read_attrs(run.result), sec) if rows else []), figures


def apply_expectations(rows: list[Row], expected: dict) -> None:
    """--quick: judge against stored expectations instead of the paper (reduced sizes cannot
    reproduce the paper's numbers, but must not regress)."""
    for r in rows:
        if r.reference is not None:
            continue  # an independent reference does not depend on the run's size
        e = expected.get(r.id)
        if e is None:
            r.target = None
            continue
        r.target, r.tol_abs, r.tol_rel, r.explained = e["value"], e["tol_abs"], 0.0, False
        r.stderr = None


def record_expectations(rows: list[Row], path: Path = EXPECTATIONS) -> None:
    """Store these rows' values as expectations, keeping those of rows not run now."""
    out = json.loads(path.read_text()) if path.exists() else {}
    for r in rows:
        if r.value is None or (isinstance(r.value, float) and math.isnan(r.value)):
            continue
        if r.id.endswith(":delta_star"):
            tol = 0.1 * abs(r.value)
        elif ":frac" in r.id:  # a fraction of the neurons
            tol = 0.05
        elif r.id.startswith(("psc:", "study:")):
            # A quick run is deterministic (seeded, independent of the chunking), so this
            # guards the numerics; the bootstrap error of 100-200 points would not.
            tol = 0.05
        elif r.id.startswith("cycle:"):
            tol = 1e-7 * abs(r.value)
        elif r.id.startswith("trajectories:"):
            tol = 2e-3
        elif r.id.startswith(("ftle:", "prc:")):
            tol = 0.05 if r.id.startswith("ftle:") else 0.1
        elif r.id.startswith("network:"):
            tol = NETWORK_DECADES
        else:
            tol = max(1.0, 0.01 * abs(r.value))
        out[r.id] = {"value": r.value, "tol_abs": tol}
    path.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")


def select(only: list[str] | None) -> list[Job]:
    if not only:
        return list(JOBS)
    unknown = [s for s in only if s not in SECTIONS]
    if unknown:
        raise ValueError(f"unknown section {unknown[0]!r}; choose from {', '.join(SECTIONS)}")
    return [j for j in JOBS if j.section in only]
