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

from ..config import load_config
from ..models import get_model
from .catalog import (
    FIG3_PHASES,
    FIG6_DELTA_STAR,
    JOBS,
    LORENZ_ALPHA,
    LORENZ_D,
    NETWORK_DECADES,
    SECTIONS,
    Job,
)
from .ledger import Cost, Ledger, fingerprint
from .report import Figure, Row

EXPECTATIONS = Path(__file__).with_name("quick_expected.json")
# commands that integrate batches: they take --no-progress, --workers and --scheduler
BATCH_COMMANDS = {"phase", "psc", "ftle", "prc", "network", "study"}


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
    if job.command == "network":
        from ..config.network import load_network

        run, _ = load_network(job.config, _profile(job, quick))
        return out / f"{run.name}{job.suffix}"
    cfg, _ = load_config(job.config, _profile(job, quick))
    return out / f"{cfg.name}{job.suffix}"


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
    if job.command in BATCH_COMMANDS:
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


def _attrs(path: Path) -> dict:
    with h5py.File(path, "r") as f:
        return dict(f.attrs)


def _settings(a: dict) -> str:
    parts = [f"T = {float(a['horizon']):g}" if "horizon" in a else "",
             f"rtol {float(a['rtol']):g}" if "rtol" in a and a.get("method") != "map" else "",
             "adaptive" if int(a.get("adaptive", 0)) else "",
             f"ω0 {a['omega0_source']}" if "omega0_source" in a else "",
             f"profile {a['profile']}" if a.get("profile", "default") != "default" else ""]
    return ", ".join(p for p in parts if p)


def rows_for(run: JobRun) -> tuple[list[Row], list[Figure]]:
    job = run.job
    sec = SECTIONS[job.section]
    if run.skipped:
        return [Row(job.id, sec, f"{job.id} (not computed: no result for this config in the "
                    "output folder)", None)], []
    if not run.ok or not run.result.exists():
        return [Row(job.id, sec, f"{job.id} (run failed: see {run.log})", None)], []
    a = _attrs(run.result)
    figures = []
    png = run.result.with_suffix(".png")
    if job.caption and png.exists():
        figures.append(Figure(sec, job.caption, png.name))
    if job.command == "cycle":
        model = get_model(str(a["model"]))
        ref = model.reference.omega0 if model.reference else None
        if model.kind == "map":
            nu = 1.0 / float(a["period"])
            return [Row(job.id, sec, f"ν0 {model.title}", nu,
                        paper=model.omega0_paper / (2 * math.pi),
                        reference=ref / (2 * math.pi) if ref else None,
                        target=ref / (2 * math.pi) if ref else None, tol_abs=1e-9,
                        note="9 digits; the paper's 0.24482525 is off in the 8th"
                        if model.name == "mezic_map" else "")], figures
        return [Row(job.id, sec, f"ω0 {model.title}", float(a["omega0"]),
                    paper=model.omega0_paper, reference=ref, target=ref, tol_rel=5e-8,
                    note="7 significant digits against the accurate value"
                    + ("; the printed parameters do not give the paper's ω0 (+0.41%)"
                       if model.name == "ml_square_wave" else ""))], figures
    if job.command == "phase":
        n, bad = int(a["n_total"]), int(a["n_failed"])
        rows = [Row(job.id, sec, f"{job.caption.split(':')[0]}: phases in the basin",
                    float(n - bad), settings=_settings(a), note=f"{n} initial conditions")]
        if job.id == "phase:fig6":
            rows.append(_delta_star_row(job, run, a, sec))
        return rows, figures
    if job.command == "trajectories":
        with h5py.File(run.result, "r") as f:
            phase = f["phase"][()]
        labels = str(a["labels"]).split(",")
        return [Row(f"{job.id}:{k}", sec, f"Fig. 3 Θ, {label}", float(phase[k]),
                    reference=FIG3_PHASES.get(label), target=FIG3_PHASES.get(label),
                    tol_abs=2e-3, settings=_settings(a),
                    note="scipy DOP853 rtol 1e-11 reference")
                for k, label in enumerate(labels)], figures
    if job.command == "ftle":
        with h5py.File(run.result, "r") as f:
            ftle = f["ftle"][()]
        thr = float(a.get("threshold", math.nan))
        import numpy as np

        frac = float(np.nanmean(ftle > thr))
        return [Row(job.id, sec, f"{job.caption.split(':')[0]}: share of the grid with FTLE "
                    f"> {thr:g}", frac, settings=_settings(a))], figures
    if job.command == "psc":
        beta, se = float(a["beta"]), float(a["alpha_stderr"])
        label = job.caption.split(": ", 1)[-1] if job.caption else job.id
        if job.profile:
            label = f"{label} (paper settings)"
        rows = [Row(job.id, sec, f"β {label}", beta, stderr=se, paper=job.beta_paper,
                    target=job.beta_paper, tol_abs=job.beta_tol, settings=_settings(a),
                    explained=bool(job.explained), note=job.explained
                    or str(a.get("fit_warnings", "")))]
        alpha2 = float(a["alpha_mdelta"][0])
        se2 = float(a["alpha_mdelta_stderr"][0])
        if job.id == "psc:lorenz":  # the paper's α pair and D
            rows += [
                Row("psc:lorenz:alpha1", sec, "α Lorenz, first estimator", 1 - beta, stderr=se,
                    paper=LORENZ_ALPHA[0], target=LORENZ_ALPHA[0], tol_abs=0.05,
                    settings=_settings(a)),
                Row("psc:lorenz:alpha2", sec, "α Lorenz, second estimator (δθ = 0.5)", alpha2,
                    stderr=se2, paper=LORENZ_ALPHA[1], target=LORENZ_ALPHA[1], tol_abs=0.05,
                    settings=_settings(a)),
                Row("psc:lorenz:D", sec, "D Lorenz = N − α", 3 - (1 - beta), stderr=se,
                    paper=LORENZ_D, target=LORENZ_D, tol_abs=0.05, settings=_settings(a)),
            ]
        else:
            delta = float(a["delta_theta"][0])
            rows.append(Row(f"{job.id}:beta2", sec, f"β {label}, second estimator "
                            f"(1 − N + D, δθ = {delta:g})",
                            1 - alpha2 if math.isfinite(alpha2) else None,
                            stderr=se2 if math.isfinite(se2) else None, settings=_settings(a),
                            optional=True,
                            note="" if math.isfinite(alpha2) else
                            f"undefined: no sample point has a phase jump above {delta:g} rad"
                            " at the fitted epsilon"))
        return rows, figures
    if job.command == "study":
        return _study_rows(job, run, a, sec), figures
    if job.command == "prc":
        dim = float(a["box_dimension"][0])
        return [Row(job.id, sec, "Fig. 12: box-counting dimension of the PRC graph, ML (E)",
                    dim, stderr=float(a["box_dimension_stderr"][0]), paper=1.31,
                    target=float(a["one_plus_beta"]), tol_abs=0.1, settings=_settings(a),
                    note=f"target 1 + β with β from {a['beta_source']}; the paper: 1 + 0.31")
                ], figures
    if job.command == "network":
        import numpy as np

        labels = json.loads(a["labels"])
        with h5py.File(run.result, "r") as f:
            ours_mean, ours_max = f["overall_mean"][()][:, 0], f["overall_max"][()][:, 0]
            paper_mean, paper_max = f["paper_overall_mean"][()], f["paper_overall_max"][()]
            fractions, thresholds = f["overall_frac_above"][()][:, 0, :], f["threshold"][()]
        rows = []
        for k, label in enumerate(labels):
            rows += [Row(f"{job.id}:frac{thr:.0e}:{label}", sec,
                         f"Fig. 13(b): fraction of neurons with Δθ > {thr:.0e}, {label}",
                         float(fractions[k, j]),
                         note="the paper gives this as a bar chart, not numbers")
                     for j, thr in enumerate(thresholds)]
            for what, ours, paper in (("mean", ours_mean, paper_mean),
                                      ("max", ours_max, paper_max)):
                ok = ours[k] > 0 and np.isfinite(paper[k])
                rows.append(Row(f"{job.id}:{what}:{label}", sec,
                                f"log10 {what} phase error, {label}",
                                float(np.log10(ours[k])) if ours[k] > 0 else None,
                                paper=float(np.log10(paper[k])) if ok else None,
                                target=float(np.log10(paper[k])) if ok else None,
                                tol_abs=NETWORK_DECADES,
                                note="one draw of 100 neurons; paper value "
                                     f"{paper[k]:.2e}, ours {ours[k]:.2e}"))
        return rows, figures
    return [], figures


def _delta_star_row(job: Job, run: JobRun, a: dict, sec: str) -> Row:
    """Fig. 6: Δ*, the smallest complete self-similar pattern on the line."""
    from ..analysis.patterns import smallest_pattern

    with h5py.File(run.result, "r") as f:
        axis = next(k for k in ("y", "x") if k in f)
        coord, phase = f[axis][()], f["phase"][()]
    delta, resolution, widths = smallest_pattern(coord, phase)
    return Row(f"{job.id}:delta_star", sec, "Fig. 6: Δ*, the smallest self-similar pattern "
               "on x = 2", delta if math.isfinite(delta) else None, paper=FIG6_DELTA_STAR,
               target=FIG6_DELTA_STAR, tol_rel=0.5, settings=_settings(a),
               note=f"{len(widths)} complete patterns between the wraps of Θ through 0, "
                    f"widths {widths.min():.2g} to {widths.max():.2g}; resolution "
                    f"{resolution:.2g}; the paper: \"of the order of 3e-5\""
               if len(widths) else "fewer than two wraps of Θ through 0 on the line")


def _study_rows(job: Job, run: JobRun, a: dict, sec: str) -> list[Row]:
    """One row per level of a study (the paper's value beside the level it applies to) and
    one for the verdict."""
    with h5py.File(run.result, "r") as f:
        setting, beta = f["setting"][()], f["beta"][()]
        err, sub = f["beta_stderr"][()], f["beta_subset_stderr"][()]
    labels = json.loads(a["labels"])
    title = job.caption.split(":")[0]
    rows = []
    for k, label in enumerate(labels):
        at_paper = job.paper_setting is not None and float(setting[k]) == job.paper_setting
        rows.append(Row(f"{job.id}:{k}", sec, f"β {title}, {label}", float(beta[k]),
                        stderr=float(err[k]), paper=job.beta_paper if at_paper else None,
                        target=job.beta_paper if at_paper else None,
                        tol_abs=job.beta_tol, settings=_settings(a),
                        explained=bool(job.explained),
                        note=f"error from 4 subsets of A: {sub[k]:.3f}"
                             + (f"; {job.explained}" if at_paper and job.explained else "")))
    spread = json.loads(a.get("spread", "{}") or "{}")
    if a["kind"] == "segments":  # the sets A together: their weighted mean
        value, se = spread.get("weighted_mean", float("nan")), None
    else:  # the last (largest) setting
        value, se = float(beta[-1]), float(err[-1])
    matched = job.paper_setting is not None and job.paper_setting in set(map(float, setting))
    note = str(a["verdict_text"])
    if job.beta_paper is not None and not matched:
        note += f"; the paper's beta is at {job.paper_setting:g}, not among the levels"
    rows.append(Row(f"{job.id}:verdict", sec, f"{title}: verdict ({a['verdict']})", value,
                    stderr=se, settings=_settings(a), note=note,
                    paper=None if matched else job.beta_paper))
    return rows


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
