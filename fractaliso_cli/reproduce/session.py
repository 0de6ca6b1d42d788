"""One `fractaliso reproduce`: run the selected jobs (reusing results already there), judge
their rows against the paper's bands or the quick expectations, and write the reports.

The command line (``cli.py``) only declares the options and maps the outcome to an exit code:
:class:`~fractaliso_cli.commands.CommandError` for a clean failure, :class:`Interrupted` for
SIGINT/SIGTERM, and :func:`reproduce`'s return value (the rows outside their band).
"""

from __future__ import annotations

import json
import signal
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

from ..commands import CommandError, Interrupted
from ..commands.signals import Terminated
from . import evidence, runner
from . import platform as platforms
from .catalog import JOBS, SECTIONS
from .ledger import Ledger
from .report import (
    SectionCost,
    judge_all,
    merge,
    report_stem,
    summary,
    to_html,
    to_json,
    to_markdown,
)

PACKAGE_DIR = Path(__file__).resolve().parents[1]  # fractaliso_cli/
TITLE = ("fractaliso: Mauroy & Mezić, \"Extreme phase sensitivity in systems with fractal "
         "isochrons\", reproduced")


@dataclass(frozen=True)
class Request:
    """The options of one `fractaliso reproduce` (see its --help)."""

    quick: bool = False
    only: tuple[str, ...] | None = None
    out: Path | None = None
    root: Path | None = None
    record: bool = False
    accept: tuple[str, ...] | None = None
    measure_spread: bool = False
    report_only: bool = False
    workers: int | None = None
    scheduler: str | None = None

    def check(self) -> None:
        """Refuse option combinations that mean nothing (exit 2), before anything runs."""
        if self.record and not self.quick:
            raise CommandError("option --record: expectations are recorded from a --quick run",
                               2)
        if self.accept and not self.record:
            raise CommandError("option --accept: only with --record", 2)
        if self.measure_spread and (not self.quick or self.record or self.report_only):
            raise CommandError("option --measure-spread: with --quick, after the expectations "
                               "are recorded (not with --record or --report-only)", 2)

    @property
    def default_out(self) -> Path:
        name = "reproduce-quick-spread" if self.measure_spread else \
            "reproduce-quick" if self.quick else "reproduce"
        return Path("outputs") / name


def project_root(root: Path | None) -> Path:
    """--root, else the working directory when it holds configs/, else the project folder the
    package was installed from (an editable install) when that holds configs/, else the
    configs installed with the package (a wheel carries them: setup.py)."""
    if root is not None:
        if not (root / "configs").is_dir():
            raise CommandError(f"option --root: no configs/ folder in {root.resolve()}", 2)
        return root.resolve()
    for candidate in (Path.cwd(), PACKAGE_DIR.parent, PACKAGE_DIR):
        if (candidate / "configs").is_dir():
            return candidate
    raise CommandError("no configs/ folder here, in the project the package was installed "
                       "from, nor installed with the package: run from the project folder (the "
                       "checkout holding configs/) or give --root DIR", 2)


def reproduce(req: Request, echo: Callable[..., None]) -> list:
    """Run ``req``; the rows outside their band (empty when every row is within it).
    ``echo(text, err=False)`` prints."""
    req.check()
    root = project_root(req.root)
    try:
        jobs = runner.select(list(req.only) if req.only else None)
    except ValueError as exc:
        raise CommandError(f"option --only: {exc}", 2) from None
    out = (req.out or req.default_out).resolve()
    if req.report_only and not out.is_dir():
        raise CommandError(f"--report-only: no folder {out}", 2)
    here, description = platforms.here()
    spread_settings = platforms.perturbed_environment() if req.measure_spread else None
    job_env = {**spread_settings, "FRACTALISO_CACHE_DIR": str(out / "kernels")} \
        if req.measure_spread else None
    out.mkdir(parents=True, exist_ok=True)
    ledger = Ledger(out)
    t0 = time.perf_counter()
    runs = _run_jobs(jobs, out, root, req, ledger, job_env, echo)
    if req.report_only and all(r.skipped for r in runs):
        _refuse_empty_report(jobs, out, root, req, ledger)
    costs = _section_costs(runs)
    rows, figures = [], []
    for run in runs:
        r, f = runner.rows_for(run)
        rows += r
        figures += f
    overlays = runner.overlay_figures(runs, out)
    figures += overlays
    if req.record:
        _record(rows, runs, jobs, req, here, description, echo)
    if req.measure_spread:
        _record_spread(rows, here, description, spread_settings, echo)
    _judge(rows, req, here)
    stem = report_stem(req.quick)
    merged = False
    if req.only:
        rows, figures, costs, merged = _merge_previous(out / f"{stem}.json", rows, figures,
                                                       costs, jobs, overlays)
    wall = time.perf_counter() - t0
    _write_reports(out, stem, rows, figures, list(costs.values()), req, wall, merged)
    failed = [r for r in rows if r.failed]
    echo(f"{summary(rows)}; wrote {out / (stem + '.md')}, {stem}.html, {stem}.json "
         f"({wall:.0f} s)")
    if failed:
        echo("outside their band: " + ", ".join(r.id for r in failed), err=True)
    return failed


def _run_jobs(jobs, out, root, req, ledger, job_env, echo) -> list:
    """Run (or reuse, or with --report-only look up) every job, one line per job on stderr;
    Interrupted, naming what is kept, on SIGINT/SIGTERM."""
    runs = []
    for k, job in enumerate(jobs, 1):
        try:
            run = runner.run_job(job, out, req.quick, root, dry=req.report_only, ledger=ledger,
                                 on_start=lambda log, k=k, job=job: echo(
                                     f"[{k}/{len(jobs)}] {job.id}: running (log: {log})",
                                     err=True), workers=req.workers, scheduler=req.scheduler,
                                 env=job_env)
        except (KeyboardInterrupt, Terminated, runner.JobInterrupted) as exc:
            code = 143 if isinstance(exc, Terminated) or \
                getattr(exc, "returncode", 0) in (143, -signal.SIGTERM) else 130
            raise Interrupted(f"\nfractaliso: interrupted in job {k} of {len(jobs)} ({job.id}); "
                              f"the {k - 1} finished jobs, the finished chunks of this one and "
                              f"their compute time ({ledger.path}) are kept in {out}; run the "
                              "same command again to resume", code) from None
        runs.append(run)
        if req.report_only and run.skipped:
            continue
        state = ("reused" if run.reused else "not computed" if run.skipped else
                 "ok" if run.ok else f"FAILED (log: {run.log})")
        echo(f"[{k}/{len(jobs)}] {job.id}: {state} {run.seconds:.1f} s", err=True)
    return runs


def _refuse_empty_report(jobs, out, root, req, ledger) -> None:
    """--report-only on a folder with none of the selected results: exit 2, naming the other
    size when the folder holds that one's."""
    other = "a quick run (give --quick)" if not req.quick else \
        "a full-size run (leave out --quick)"
    holds_other = any(not r.skipped for r in (
        runner.run_job(j, out, not req.quick, root, dry=True, ledger=ledger) for j in jobs))
    hint = f"; it holds the results of {other}" if holds_other else ""
    raise CommandError(f"--report-only: {out} holds no {'quick' if req.quick else 'full-size'} "
                       f"results of the selected jobs{hint}; the reports there are left as "
                       "they are", 2)


def _section_costs(runs) -> dict[str, SectionCost]:
    """Per section: this run's seconds and the recorded compute cost of its results."""
    costs: dict[str, SectionCost] = {}
    for run in runs:
        c = costs.setdefault(run.job.section, SectionCost(run.job.section))
        c.this_run_s += run.seconds
        c.jobs += 1
        if run.cost is not None:
            c.recorded += 1
            c.wall_s += run.cost.wall_s
            c.cpu_s += run.cost.cpu_s
    return costs


def _record(rows, runs, jobs, req, here, description, echo) -> None:
    """Store this quick run's rows as the expectations (before they replace the rows' bands),
    printing a diff per row; refuse rows that moved beyond their limit unless accepted."""
    incomplete = [r.job.id for r in runs if r.skipped or not r.ok]
    if incomplete:
        raise CommandError(f"not recorded: {len(incomplete)} jobs have no result "
                           f"({', '.join(incomplete)}); expectations are recorded from a "
                           "complete run", 1)
    accept = list(req.accept) if req.accept else None
    diff, refused = runner.record_expectations(rows, accept=accept,
                                               jobs_run={j.id for j in jobs}, platform=here)
    for line in diff:
        echo(line, err=True)
    if refused:
        raise CommandError(f"not recorded: {len(refused)} rows changed beyond their limit "
                           "(above); check them and name them with --accept ROW (or a "
                           "pattern) to record", 1)
    platforms.save_platform(here, description, runner.platforms_path())
    echo(f"recorded {len(rows)} rows in {runner.EXPECTATIONS} ({len(diff)} changed) on "
         f"platform {here}: {platforms.summary(description)}", err=True)


def _record_spread(rows, here, description, spread_settings, echo) -> None:
    rows = [r for r in rows if not r.closed_form]  # judged by their closed forms
    lines = runner.record_spread(rows, here)
    for line in lines:
        echo(line, err=True)
    platforms.save_platform(here, description, runner.platforms_path(),
                            spread_settings=spread_settings)
    nonzero = sum(": spread " in x for x in lines)
    skipped = sum("no spread stored" in x for x in lines)
    echo(f"spread stored for the {len(rows) - skipped} of {len(rows)} rows recorded on {here} "
         f"({nonzero} nonzero); the rows below are judged with the cross-platform band",
         err=True)


def _judge(rows, req, here) -> None:
    """Give every row its band (quick: the stored expectations; full size: the evidence) and
    judge it."""
    if req.quick:
        expected = json.loads(runner.EXPECTATIONS.read_text()) \
            if runner.EXPECTATIONS.exists() else {}
        runner.apply_expectations(rows, expected, None if req.measure_spread else here,
                                  platforms.load_platforms(runner.platforms_path()))
    else:
        evidence.apply(rows, evidence.load())
    judge_all(rows)


def _merge_previous(previous_json: Path, rows, figures, costs, jobs, overlays):
    """With --only: this run's rows within the previous report's (rows, figures, costs,
    whether there was a previous report)."""
    if not previous_json.exists():
        return rows, figures, costs, False
    try:
        previous = json.loads(previous_json.read_text())
    except ValueError:
        return rows, figures, costs, False
    rows, figures = merge(previous, rows, figures,
                          {j.id for j in jobs} | {f.job for f in overlays},
                          [j.id for j in JOBS])
    for sec, d in (previous.get("section_costs") or {}).items():
        if sec not in costs:
            costs[sec] = SectionCost(**d)
            costs[sec].this_run_s = 0.0
    return rows, figures, {s: costs[s] for s in SECTIONS if s in costs}, bool(previous)


def _preamble(cost_list, req, wall: float, merged: bool) -> str:
    recorded = sum(c.wall_s for c in cost_list)
    n_recorded, n_jobs = sum(c.recorded for c in cost_list), sum(c.jobs for c in cost_list)
    judged = ("Quick rows are judged against stored expectations "
              "(fractaliso_cli/reproduce/quick_expected.json) within the quick tolerance "
              "(quick runs are deterministic); the paper's value is shown beside them."
              if req.quick else "Each row is judged against its band: the paper's value or an "
              "independent reference within the tolerance the method allows, or where the tool "
              "is known to differ from the paper, a stored measurement of the project "
              "(evidence.json); the evidence column says which.")
    return (f"Generated by `fractaliso reproduce{' --quick' if req.quick else ''}` in "
            f"{wall:.0f} s ({', '.join(f'{c.section}: {c.this_run_s:.0f} s' for c in cost_list)}"
            f"); the results took {recorded:.0f} s to compute"
            + (" in all" if n_recorded == n_jobs else
               f" ({n_recorded} of {n_jobs} jobs have a record)")
            + " (Compute time, below). " + judged
            + (f" Sections {', '.join(req.only)} were updated in this run; the other rows "
               "are those of the previous report." if merged else ""))


def _write_reports(out, stem, rows, figures, cost_list, req, wall, merged) -> None:
    title = TITLE + (" (quick profile)" if req.quick else "")
    preamble = _preamble(cost_list, req, wall, merged)
    (out / f"{stem}.md").write_text(to_markdown(rows, figures, title=title, preamble=preamble,
                                                costs=cost_list, quick=req.quick))
    (out / f"{stem}.html").write_text(to_html(rows, figures, title=title, preamble=preamble,
                                              root=out, costs=cost_list, quick=req.quick))
    (out / f"{stem}.json").write_text(to_json(
        rows, figures, quick=req.quick, wall_s=wall,
        sections={c.section: SECTIONS[c.section] for c in cost_list},
        section_seconds={c.section: c.this_run_s for c in cost_list},
        section_costs={c.section: asdict(c) for c in cost_list}))
