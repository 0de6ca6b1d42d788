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

from ..commands import COMMANDS, load
from ..io.hdf5 import read_attrs
from .catalog import BY_ID, JOBS, OVERLAYS, SECTIONS, Job
from .ledger import Cost, Ledger, fingerprint
from .report import Figure, Row

EXPECTATIONS = Path(__file__).with_name("quick_expected.json")


def platforms_path() -> Path:
    """The descriptions of the platforms the expectations were recorded on, beside them."""
    return EXPECTATIONS.with_name("quick_platforms.json")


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


def _result_path(job: Job, out: Path, quick: bool, root: Path = Path(".")) -> Path:
    command = COMMANDS[job.command]
    cfg, _ = load(command, root / job.config, _profile(job, quick))
    return out / f"{cfg.name}{command.suffix}"


def _reusable(path: Path, config_text: str, profile: str | None,
              inputs: tuple[Path, ...] = ()) -> bool:
    """``path`` holds the result of this config and profile, computed by this code (its
    fingerprint), newer than every input it read."""
    from ..fingerprint import code_fingerprint

    if not path.exists():
        return False
    if any(not p.exists() or p.stat().st_mtime > path.stat().st_mtime for p in inputs):
        return False
    try:
        a = read_attrs(path)
    except OSError:
        return False
    return (a.get("config") == config_text and a.get("profile") == (profile or "default")
            and a.get("code_fingerprint") == code_fingerprint())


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
            scheduler: str | None = None, env: dict[str, str] | None = None) -> JobRun:
    """Run one job unless its result is already in ``out`` (``dry``: never run);
    ``on_start(log_path)`` is called when it starts computing.  ``workers`` and
    ``scheduler`` go to the commands that integrate batches (results do not depend on them);
    ``env`` is added to the job's environment (the spread run's settings).

    The seconds it took are added to ``ledger`` (default: the one in ``out``), also when it is
    interrupted, which raises KeyboardInterrupt, the caller's SIGTERM exception or
    :class:`JobInterrupted` after the job has exited.
    """
    from ..config import ConfigError

    ledger = ledger or Ledger(out)
    profile = _profile(job, quick)
    log = out / "logs" / f"{job.id.replace(':', '_')}.log"
    try:
        result = _result_path(job, out, quick, root)
        inputs = tuple(_result_path(BY_ID[n], out, quick, root) for n in job.needs)
    except ConfigError as exc:  # the job fails (its row says why); the others still run
        if not dry:  # a dry run writes nothing
            log.parent.mkdir(parents=True, exist_ok=True)
            log.write_text(f"{exc}\n")
        return JobRun(job, out / f"{job.id.replace(':', '_')}.invalid", False, 0.0, False, log,
                      skipped=dry)
    text = (root / job.config).read_text()
    key = fingerprint(text, profile)
    figure_missing = bool(job.caption) and not result.with_suffix(".png").exists()
    if _reusable(result, text, profile, inputs) and not figure_missing:
        return JobRun(job, result, True, 0.0, True, log, cost=ledger.cost(job.id, key))
    if dry:
        return JobRun(job, result, False, 0.0, False, log, skipped=True)
    if on_start is not None:
        on_start(log)
    t0, cpu0 = time.perf_counter(), _cpu_of_children()
    log.parent.mkdir(parents=True, exist_ok=True)
    with open(log, "w") as fh:
        proc = subprocess.Popen(_command(job, out, quick, workers, scheduler), cwd=root,
                                stdout=fh,
                                stderr=subprocess.STDOUT,
                                env={**os.environ, **(env or {}), "PYTHONUNBUFFERED": "1"})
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
        rows = [Row(job.id, sec, f"{job.id} (not computed: no result for this config in the "
                    "output folder)", None)]
        figures = []
    elif not run.ok or not run.result.exists():
        rows = [Row(job.id, sec, f"{job.id} (run failed: see {run.log})", None)]
        figures = []
    else:
        figures = []
        png = run.result.with_suffix(".png")
        if job.caption and png.exists():
            figures.append(Figure(sec, job.caption, png.name))
        declared = COMMANDS[job.command].rows
        rows = declared(job, run.result, read_attrs(run.result), sec) if declared else []
    for r in rows:
        r.job = job.id
    for f in figures:
        f.job = job.id
    return rows, figures


def overlay_figures(runs: list[JobRun], out: Path) -> list[Figure]:
    """The combined figures (catalog.OVERLAYS) of the psc results among ``runs``: each drawn
    into ``out`` from the results of its jobs that are there (at least two)."""
    from ..commands.overlay import draw_overlay

    done = {r.job.id: r.result for r in runs
            if not r.skipped and r.ok and r.result.exists()}
    figures = []
    for ov in OVERLAYS:
        results = [done[j] for j in ov.jobs if j in done]
        if len(results) < 2:
            continue
        draw_overlay(results, out / ov.file)
        caption = ov.caption + ("" if len(results) == len(ov.jobs) else
                                f" ({len(results)} of its {len(ov.jobs)} results)")
        figures.append(Figure(SECTIONS[ov.section], caption, ov.file, job=ov.id))
    return figures


# --quick: the runs are seeded and independent of the chunking and the number of cores, so
# the same platform (reproduce/platform.py) reproduces every quick number to the last few bits.
# There a row may move by rtol |expected| + atol (per row kind: the command, or "beta2" for the
# second estimator).  On another platform the row's measured spread (the spread run, which
# moves every CPU-dependent input and each phase by one ulp) is added to that band.
QUICK_TOLERANCE: dict[str, tuple[float, float]] = {
    "default": (1e-9, 1e-12),
    "cycle": (1e-9, 1e-12),
    "phase": (1e-9, 1e-12),
    "trajectories": (1e-9, 1e-12),
    "ftle": (1e-9, 1e-12),
    "psc": (1e-9, 1e-12),
    "beta2": (1e-9, 1e-12),
    "study": (1e-9, 1e-12),
    "prc": (1e-9, 1e-12),
    "network": (1e-9, 1e-12),
}


def row_kind(row_id: str) -> str:
    if row_id.endswith(":beta2") or row_id == "psc:lorenz:alpha2":
        return "beta2"
    kind = row_id.split(":", 1)[0]
    return kind if kind in QUICK_TOLERANCE else "default"


def quick_tolerance(row_id: str, expected: float) -> float:
    rtol, atol = QUICK_TOLERANCE[row_kind(row_id)]
    return rtol * abs(expected) + atol


def _value(v):
    return None if v is None or (isinstance(v, float) and math.isnan(v)) else float(v)


def cross_platform_tolerance(row_id: str, entry: dict) -> float:
    """The band half-width of a row on a platform other than the one that recorded it: the
    determinism band plus the row's spread measured by the spread run (0 if never
    measured)."""
    return quick_tolerance(row_id, entry["value"]) + float(entry.get("spread") or 0.0)


def apply_expectations(rows: list[Row], expected: dict, here: str | None = None,
                       platforms: dict | None = None) -> None:
    """--quick: the band of every row is its stored expectation within the quick tolerance
    (reduced sizes cannot reproduce the paper's numbers, but must not move).  A row without an
    expectation fails; an n/a row is expected to stay n/a (and a value to stay a value).

    ``here`` is this platform's id: a row recorded on it gets the determinism band, a row
    recorded elsewhere (or ``here`` None) the cross-platform band; the evidence says which and
    why (``platforms``: the stored descriptions, for the platform's name).  A row compared
    with a closed form keeps that band, which holds at every size."""
    from .platform import summary

    platforms = platforms or {}
    for r in rows:
        if r.closed_form:  # its band holds at the quick sizes too
            continue
        r.band, r.evidence, r.expected = None, "", None
        e = expected.get(r.id)
        v = _value(r.value)
        if e is None:
            r.optional = False
            r.required = True
            r.note = ("no stored expectation: record one with `fractaliso reproduce --quick "
                      "--record`" + (f"; {r.note}" if r.note else ""))
            continue
        ev = e.get("value")
        if ev is None:  # stored as n/a
            if v is not None:
                r.band, r.required = (math.nan, math.nan), True  # no value is inside
                r.note = f"expected n/a (count {e.get('count')}), got a value; {r.note}"
            continue
        r.expected = ev
        rtol, atol = QUICK_TOLERANCE[row_kind(r.id)]
        recorded_on = e.get("platform")
        base = (f"quick_expected.json[{r.id}] ± ({rtol:g} rel + {atol:g}), kind "
                f"{row_kind(r.id)!r}")
        if here is not None and recorded_on == here:
            tol = quick_tolerance(r.id, ev)
            r.evidence = f"{base}; recorded on this platform ({here}): determinism band"
        else:
            tol = cross_platform_tolerance(r.id, e)
            where = platforms.get(recorded_on)
            name = f"{recorded_on} ({summary(where)})" if where else (recorded_on or "unknown")
            spread = e.get("spread")
            r.evidence = (f"{base} + measured spread {spread:.3g}" if spread is not None else
                          f"{base} (no spread measured)")
            r.evidence += (f"; recorded on platform {name}, not this one"
                           f"{f' ({here})' if here else ''}: cross-platform band")
        r.band = (ev - tol, ev + tol)
        r.optional = False  # a value that was there must stay


def expectation_of(r: Row, platform: str | None = None) -> dict:
    v = _value(r.value)
    return {"value": v, "job": r.job, **({"count": r.count} if r.count is not None else {}),
            **({"platform": platform} if platform else {})}


def record_expectations(rows: list[Row], path: Path | None = None,
                        accept: list[str] | None = None,
                        jobs_run: set[str] | None = None,
                        platform: str | None = None) -> tuple[list[str], list[str]]:
    """Diff these rows against the stored expectations and store them unless a row moved
    beyond its quick tolerance (or appeared, vanished, or changed between a value and n/a)
    and is not named in ``accept`` (row ids or fnmatch patterns such as ``psc:*``).

    Returns (the diff, one line per row that changed; the ids refused).  Nothing is written
    when a change is refused.  Rows of jobs not run now are kept as stored; rows of jobs run now
    that no longer exist are removed (a change that needs accepting too).  A row that
    changed records ``platform`` (its id) and no spread; a row with the same bits keeps its
    entry as stored, the platform that recorded it and the spread measured there included
    (the value is the same here, so they still describe it)."""
    import fnmatch

    path = path or EXPECTATIONS
    accept = accept or []
    old = json.loads(path.read_text()) if path.exists() else {}
    new = dict(old)
    jobs_run = jobs_run if jobs_run is not None else {r.job for r in rows}
    diff, refused = [], []

    def named(row_id):
        return any(fnmatch.fnmatchcase(row_id, p) for p in accept)

    seen = set()
    for r in rows:
        if r.closed_form:  # judged by its closed form, quick or not: nothing to store
            continue
        seen.add(r.id)
        e = expectation_of(r, platform)
        o = old.get(r.id)
        if o is not None and o.get("value") == e["value"]:
            kept = {k: v for k, v in o.items() if k != "count"}
            new[r.id] = {**kept, **{k: e[k] for k in ("job", "count") if k in e}}
            continue
        if o is None:
            line, beyond = f"+ {r.id}: {e['value']!r} (new row)", True
        elif o.get("value") is None or e["value"] is None:
            line, beyond = f"~ {r.id}: {o.get('value')!r} -> {e['value']!r}", True
        else:
            delta = e["value"] - o["value"]
            tol = quick_tolerance(r.id, o["value"])
            beyond = abs(delta) > tol
            line = (f"~ {r.id}: {o['value']!r} -> {e['value']!r} (change {delta:+.3g}, limit "
                    f"{tol:.2g})")
        if beyond and not named(r.id):
            refused.append(r.id)
            line += "  REFUSED: beyond the limit; name it with --accept to record"
        new[r.id] = e
        diff.append(line)
    for rid in sorted(old):
        if rid not in seen and old[rid].get("job") in jobs_run:
            line = f"- {rid}: {old[rid].get('value')!r} (row gone)"
            if named(rid):
                new.pop(rid)
            else:
                refused.append(rid)
                line += "  REFUSED: name it with --accept to remove"
            diff.append(line)
    if not refused:
        path.write_text(json.dumps(new, indent=1, sort_keys=True) + "\n")
    return diff, refused


def record_spread(rows: list[Row], here: str, path: Path | None = None) -> list[str]:
    """Store, per row recorded on this platform, the spread run's distance from the stored
    value as the row's ``spread`` (0 when the bits are the same).  Returns one line per row
    with a nonzero spread, and per row the spread run could not compare."""
    path = path or EXPECTATIONS
    stored = json.loads(path.read_text()) if path.exists() else {}
    lines = []
    for r in rows:
        e = stored.get(r.id)
        if e is None or e.get("platform") != here:
            lines.append(f"  {r.id}: not recorded on this platform; no spread stored")
            continue
        v, ev = _value(r.value), e.get("value")
        if v is None or ev is None:
            if (v is None) != (ev is None):
                lines.append(f"  {r.id}: {ev!r} -> {v!r} in the spread run; no spread stored")
            continue
        e["spread"] = abs(v - ev)
        if e["spread"]:
            lines.append(f"  {r.id}: spread {e['spread']:.3g} "
                         f"({e['spread'] / max(abs(ev), 1e-300):.2g} relative)")
    path.write_text(json.dumps(stored, indent=1, sort_keys=True) + "\n")
    return lines


def select(only: list[str] | None) -> list[Job]:
    """The jobs of the ``only`` sections (all without), with the jobs they need, each after
    its inputs."""
    if only:
        unknown = [s for s in only if s not in SECTIONS]
        if unknown:
            raise ValueError(f"unknown section {unknown[0]!r}; choose from {', '.join(SECTIONS)}")
        chosen = {j.id for j in JOBS if j.section in only}
    else:
        chosen = {j.id for j in JOBS}
    stack = list(chosen)
    while stack:
        for n in BY_ID[stack.pop()].needs:
            if n not in chosen:
                chosen.add(n)
                stack.append(n)
    ordered, done = [], set()

    def visit(job_id):
        if job_id in done:
            return
        done.add(job_id)
        for n in BY_ID[job_id].needs:
            visit(n)
        ordered.append(BY_ID[job_id])

    for j in JOBS:
        if j.id in chosen:
            visit(j.id)
    return ordered
