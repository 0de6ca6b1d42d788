"""The reproduction report: verdict logic on synthetic rows, and `reproduce --quick --only II`."""

import json
import math
import os
import signal
import sys
import threading
from pathlib import Path

import pytest
from typer.testing import CliRunner

from fractaliso_cli.cli import app
from fractaliso_cli.reproduce import runner as job_runner
from fractaliso_cli.reproduce.catalog import JOBS
from fractaliso_cli.reproduce.ledger import Ledger, fingerprint
from fractaliso_cli.reproduce.report import Figure, Row, judge_all, to_html, to_json, to_markdown
from fractaliso_cli.reproduce.runner import apply_expectations

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()


def test_verdicts_within_outside_missing_explained_info():
    rows = judge_all([
        Row("a", "S", "within", 0.66, stderr=0.01, target=0.65, tol_abs=0.0),  # 0.01 <= 2σ
        Row("b", "S", "outside", 0.80, stderr=0.01, target=0.65, tol_abs=0.05),
        Row("c", "S", "missing", None, target=1.0),
        Row("d", "S", "nan", math.nan, target=1.0),
        Row("e", "S", "explained", 0.80, target=0.62, tol_abs=0.05, explained=True),
        Row("f", "S", "relative", 1.0 + 4e-8, target=1.0, tol_rel=5e-8),
        Row("g", "S", "no target", 3.0),
        Row("h", "S", "estimator undefined here", None, optional=True),
    ])
    assert [r.verdict for r in rows] == ["ok", "off", "missing", "missing", "explained", "ok",
                                         "info", "n/a"]
    assert [r.id for r in rows if r.failed] == ["b", "c", "d"]
    md = to_markdown(rows, [Figure("S", "Fig. X", "x.png")], title="T", preamble="P")
    assert "**off**" in md and "3 failed (b, c, d)" in md and "![Fig. X](x.png)" in md
    data = json.loads(to_json(rows, [], quick=False))
    assert data["failed"] == ["b", "c", "d"]


def test_html_embeds_figures(tmp_path):
    (tmp_path / "x.png").write_bytes(b"\x89PNG fake")
    page = to_html([Row("a", "S", "q", 1.0)], [Figure("S", "cap", "x.png")], title="T",
                   preamble="P", root=tmp_path)
    assert "data:image/png;base64," in page and "<figcaption>cap</figcaption>" in page


def test_quick_rows_use_expectations_unless_an_independent_reference_exists():
    rows = [Row("psc:x", "S", "β", 0.4, stderr=0.1, paper=0.62, target=0.62, tol_abs=0.1),
            Row("cycle:y", "S", "ω0", 1.0, reference=1.0, target=1.0, tol_rel=1e-8),
            Row("psc:new", "S", "β", 0.3, target=0.5)]
    apply_expectations(rows, {"psc:x": {"value": 0.45, "tol_abs": 0.1}})
    judge_all(rows)
    assert rows[0].target == 0.45 and rows[0].verdict == "ok"
    assert rows[1].target == 1.0 and rows[1].verdict == "ok"
    assert rows[2].verdict == "info"  # no stored expectation: reported, not judged


def test_reproduce_quick_section_two_end_to_end(tmp_path):
    r = runner.invoke(app, ["reproduce", "--quick", "--only", "II", "--out", str(tmp_path),
                            "--root", str(ROOT)])
    assert r.exit_code == 0, r.output
    report = json.loads((tmp_path / "report.json").read_text())
    ids = {row["id"]: row for row in report["rows"]}
    assert ids["cycle:lorenz"]["verdict"] == "ok"
    assert ids["cycle:mezic_map"]["verdict"] == "ok"
    assert ids["cycle:ml_square_wave"]["value"] == pytest.approx(0.008906246616, rel=5e-8)
    assert len(report["figures"]) == 9
    # Fig. 6 window of the quick profile: the smallest pattern is 2.0e-5 wide (measured on the
    # full-size line at 6.67e-8 resolution), the paper's "of the order of 3e-5".
    assert ids["phase:fig6:delta_star"]["value"] == pytest.approx(1.97e-5, rel=0.05)
    assert (tmp_path / "report.html").stat().st_size > 10_000
    cost = report["section_costs"]["II"]
    assert cost["recorded"] == cost["jobs"] == 19
    assert cost["wall_s"] == pytest.approx(cost["this_run_s"], rel=1e-6) and cost["cpu_s"] > 0
    # A second run reuses every result and still reports what they cost.
    r = runner.invoke(app, ["reproduce", "--quick", "--only", "II", "--out", str(tmp_path),
                            "--root", str(ROOT)])
    assert r.exit_code == 0 and r.output.count("reused") == cost["jobs"]
    again = json.loads((tmp_path / "report.json").read_text())["section_costs"]["II"]
    assert again["this_run_s"] == 0.0 and again["wall_s"] == pytest.approx(cost["wall_s"])
    assert "## Compute time" in (tmp_path / "report.md").read_text()


def test_ledger_adds_invocations_until_finished_and_restarts_for_a_new_config(tmp_path):
    ledger, key = Ledger(tmp_path), fingerprint("a = 1", None)
    ledger.add("psc:x", key, 10.0, 19.0, finished=False)  # interrupted
    cost = ledger.add("psc:x", key, 5.0, 9.0, finished=True)  # resumed to the end
    assert (cost.wall_s, cost.cpu_s, cost.invocations, cost.finished) == (15.0, 28.0, 2, True)
    assert Ledger(tmp_path).cost("psc:x", key) == cost  # saved
    assert Ledger(tmp_path).cost("psc:x", fingerprint("a = 2", None)) is None
    assert Ledger(tmp_path).cost("psc:x", fingerprint("a = 1", "quick")) is None
    rerun = ledger.add("psc:x", key, 1.0, 1.0, finished=True)  # e.g. after --fresh
    assert (rerun.wall_s, rerun.invocations) == (1.0, 1)


def _job_command(monkeypatch, code: str):
    monkeypatch.setattr(job_runner, "_command",
                        lambda job, out, quick, *options: [sys.executable, "-c", code])


def test_an_interrupted_job_keeps_its_seconds_and_stops_the_run(tmp_path, monkeypatch):
    job = JOBS[0]
    _job_command(monkeypatch, "import sys, time; time.sleep(0.3); sys.exit(130)")
    with pytest.raises(job_runner.JobInterrupted):
        job_runner.run_job(job, tmp_path, True, ROOT)
    _job_command(monkeypatch, "import time; time.sleep(0.1)")
    run = job_runner.run_job(job, tmp_path, True, ROOT)
    assert run.ok and run.cost.invocations == 2 and run.cost.finished
    assert run.cost.wall_s >= 0.4 and run.cost.wall_s > run.seconds


def test_a_signal_to_reproduce_is_passed_to_the_running_job(tmp_path, monkeypatch):
    """SIGINT sent to the reproduce process alone (not its group) reaches the job, which can
    then save its chunks; the interrupted invocation's seconds are recorded."""
    marker = tmp_path / "job_saw_sigint"
    _job_command(monkeypatch, "import signal, sys, time\n"
                 "def stop(*_):\n"
                 f"    open({str(marker)!r}, 'w').close(); sys.exit(130)\n"
                 "signal.signal(signal.SIGINT, stop)\ntime.sleep(60)")
    # A shell's background job starts with SIGINT ignored; make it raise here as in a terminal.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
    try:
        timer.start()
        with pytest.raises(KeyboardInterrupt):
            job_runner.run_job(JOBS[0], tmp_path, True, ROOT)
    finally:
        timer.join()
        signal.signal(signal.SIGINT, previous)
    assert marker.exists()
    cost = Ledger(tmp_path).cost(JOBS[0].id, fingerprint((ROOT / JOBS[0].config).read_text(),
                                                         "quick"))
    assert cost.invocations == 1 and not cost.finished and 0.4 <= cost.wall_s < 30.0


def test_reproduce_reports_an_interrupted_job_and_exits_130(tmp_path, monkeypatch):
    _job_command(monkeypatch, "import sys; sys.exit(130)")
    r = runner.invoke(app, ["reproduce", "--quick", "--only", "D", "--out", str(tmp_path),
                            "--root", str(ROOT)])
    assert r.exit_code == 130
    assert "interrupted in job 1 of" in r.output and "run the same command again" in r.output


def test_reproduce_rejects_unknown_section(tmp_path):
    r = runner.invoke(app, ["reproduce", "--only", "VII", "--out", str(tmp_path), "--root",
                            str(ROOT)])
    assert r.exit_code == 2 and "unknown section 'VII'" in r.output


def test_recorded_tolerances_follow_the_quantity(tmp_path):
    rows = [Row("phase:fig6:delta_star", "S", "Δ*", 2e-5),
            Row("network:fig13:frac1e-04:ML (E)", "S", "fraction", 0.03),
            Row("psc:x:beta2", "S", "β₂", 0.2, stderr=0.1),
            Row("psc:y:beta2", "S", "β₂ undefined", None, optional=True)]
    path = tmp_path / "expected.json"
    job_runner.record_expectations(rows, path)
    got = json.loads(path.read_text())
    assert got["phase:fig6:delta_star"]["tol_abs"] == pytest.approx(2e-6)
    assert got["network:fig13:frac1e-04:ML (E)"]["tol_abs"] == 0.05
    assert got["psc:x:beta2"]["tol_abs"] == 0.05  # not 3 bootstrap errors: runs are seeded
    assert "psc:y:beta2" not in got


def test_workers_and_scheduler_reach_the_batch_commands_only(tmp_path):
    by_id = {j.id: j for j in JOBS}
    psc = job_runner._command(by_id["psc:lorenz"], tmp_path, False, 4, "tcp://head:8786")
    assert psc[-5:] == ["--no-progress", "--workers", "4", "--scheduler", "tcp://head:8786"]
    cycle = job_runner._command(by_id["cycle:lorenz"], tmp_path, True, 4, "tcp://head:8786")
    assert "--workers" not in cycle and "--scheduler" not in cycle and cycle[-1] == "--quick"
