"""The reproduction report: verdict logic on synthetic rows, and `reproduce --quick --only II`."""

import json
import math
import os
import re
import signal
import sys
import threading
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from fractaliso_cli.cli import app
from fractaliso_cli.io.hdf5 import read_attrs
from fractaliso_cli.reproduce import evidence
from fractaliso_cli.reproduce import runner as job_runner
from fractaliso_cli.reproduce.catalog import BY_ID, JOBS
from fractaliso_cli.reproduce.ledger import Ledger, fingerprint
from fractaliso_cli.reproduce.report import (
    Check,
    Figure,
    Row,
    judge_all,
    merge,
    to_json,
    to_markdown,
)
from fractaliso_cli.reproduce.runner import apply_expectations
from fractaliso_cli.results.rows import band_around

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()


def test_verdicts_inside_outside_missing_info_na_and_figures():
    rows = judge_all([
        Row("a", "S", "inside", 0.66, stderr=0.01, band=band_around(0.65, 0.0, stderr=0.01)),
        Row("b", "S", "outside", 0.80, stderr=0.01, band=band_around(0.65, 0.05, stderr=0.01)),
        Row("c", "S", "missing", None, band=(0.0, 1.0)),
        Row("d", "S", "nan", math.nan, band=(0.0, 1.0)),
        Row("f", "S", "relative", 1.0 + 4e-8, band=band_around(1.0, tol_rel=5e-8)),
        Row("g", "S", "not printed by the paper", 3.0, stderr=0.1),
        Row("h", "S", "estimator undefined here", None, optional=True),
        Row("i", "S", "figure", 0.9, kind="figure", checks=[Check("written", True)]),
        Row("j", "S", "figure", 0.9, kind="figure", checks=[Check("written", False)]),
    ])
    assert [r.verdict for r in rows] == ["ok", "failed", "missing", "missing", "ok", "info",
                                         "n/a", "ok", "failed"]
    assert [r.id for r in rows if r.failed] == ["b", "c", "d", "j"]
    md = to_markdown(rows, [Figure("S", "Fig. X", "x.png")], title="T", preamble="P")
    assert "**failed**" in md and "4 failed (b, c, d, j)" in md and "![Fig. X](x.png)" in md
    assert "| band |" in md and "[0.58, 0.72]" in md
    data = json.loads(to_json(rows, [], quick=False))
    assert data["failed"] == ["b", "c", "d", "j"]
    assert data["rows"][1]["band"] == pytest.approx([0.58, 0.72])


def test_a_row_outside_its_band_fails_whatever_its_note_says():
    """No verdict lets a number far from its band pass: a known disagreement with the paper is
    a band from the project's own measurement, and the tool's number must stay in it."""
    row = Row("psc:fitzhugh_rinzel", "V", "β FR (E)", 0.5, stderr=0.006, paper=0.62,
              note="the paper's T = 4000 does not converge the phases")
    evidence.apply([row], {"psc:fitzhugh_rinzel": {
        "quantity": "beta", "value": 0.782, "error": 0.006, "config": "c", "profile": "default",
        "revision": "r", "date": "d", "command": "x", "why": "horizon"}})
    assert row.judge() == "failed" and row.failed
    assert row.band == pytest.approx((0.782 - 2 * 0.006 * 2 ** 0.5, 0.782 + 2 * 0.006 * 2 ** 0.5))
    assert "evidence.json[psc:fitzhugh_rinzel]" in row.evidence
    assert row.note.startswith("differs from the paper: 0.62 vs 0.5")
    row.value = 0.78
    assert row.judge() == "ok"


def test_every_full_size_row_with_stored_evidence_names_its_provenance():
    stored = evidence.load()
    assert stored, "evidence.json is empty"
    for key, e in stored.items():
        assert {"value", "error", "config", "profile", "revision", "date", "command",
                "why"} <= set(e), key
        assert (ROOT / e["config"]).exists(), key


def _fake_psc_result(path: Path, beta=0.6, counts=(0, 10, 100, 400, 900)):
    eps = np.geomspace(1e-5, 1e-1, len(counts))
    with h5py.File(path, "w") as f:
        f.attrs.update({"beta": beta, "alpha_stderr": 0.01, "alpha_mdelta": np.array([0.35]),
                        "alpha_mdelta_stderr": np.array([0.02]), "delta_theta": np.array([0.5]),
                        "n_valid": 1000, "horizon": 50.0, "rtol": 1e-9,
                        "config_resolved": json.dumps({"psc": {"fit_range": [1e-4, 1e-1]}})})
        f["epsilon"] = eps
        f["frac_above"] = np.array([counts], dtype=float) / 1000


def test_changing_a_paper_value_in_the_one_declaration_changes_every_row_and_figure(
        tmp_path, monkeypatch):
    """One edit of paper.PAPER: the psc rows, the study rows and the config's reference (the
    figure's "paper β") all follow."""
    from fractaliso_cli import paper
    from fractaliso_cli.commands import COMMANDS
    from fractaliso_cli.config import load_config

    monkeypatch.setitem(paper.PAPER, "beta:lorenz", paper.Value(0.5, "edited"))
    monkeypatch.setitem(paper.PAPER, "D:lorenz", paper.Value(2.5, "edited"))
    res = tmp_path / "lorenz.psc.h5"
    _fake_psc_result(res, beta=0.62)
    job = BY_ID["psc:lorenz"]
    rows = {r.id: r for r in COMMANDS["psc"].rows(job, res, read_attrs(res), "IV")}
    assert rows["psc:lorenz"].paper == 0.5 and "0.5" not in rows["psc:lorenz"].quantity
    assert rows["psc:lorenz"].band == pytest.approx((0.5 - 0.05 - 0.02, 0.5 + 0.05 + 0.02))
    assert rows["psc:lorenz:D"].paper == 2.5
    cfg, _ = load_config(ROOT / "configs/lorenz.toml")
    assert cfg.psc.reference == 0.5  # what plots/psc.py and psc's summary show as "paper"
    cfg, _ = load_config(ROOT / "configs/study_lorenz_segments.toml")
    assert cfg.psc.reference == 0.5


def test_no_paper_number_is_typed_outside_paper_py():
    from fractaliso_cli import paper

    numbers = {repr(v.value) for k, v in paper.PAPER.items()
               if not k.startswith("beta:") and v.value not in (0.0, 1.0)}
    numbers |= {"0.34573", "0.34623", "0.24482525", "0.2448251956"}
    offenders = []
    for path in (ROOT / "fractaliso_cli").rglob("*.py"):
        if path.name == "paper.py" or "user" in path.relative_to(ROOT).parts \
                or path.name.startswith("user"):  # a user model's example config
            continue
        text = path.read_text()
        offenders += [f"{path.name}: {n}" for n in numbers
                      if re.search(rf"(?<![\d.]){re.escape(n)}(?!\d)", text)]
    for path in (ROOT / "configs").glob("*.toml"):
        offenders += [f"{path.name}: {line}" for line in path.read_text().splitlines()
                      if re.match(r"\s*reference\s*=\s*[-\d.]", line)]
    assert not offenders, offenders


def test_second_estimator_on_few_counted_points_is_na_with_the_count(tmp_path):
    from fractaliso_cli.commands import COMMANDS

    res = tmp_path / "x.psc.h5"
    _fake_psc_result(res, counts=(0, 1, 2, 8, 30))  # 41 points over the fitted epsilon
    rows = {r.id: r for r in COMMANDS["psc"].rows(BY_ID["psc:vdp"], res, read_attrs(res),
                                                  "IV")}
    r = rows["psc:vdp:beta2"]
    assert r.value is None and r.count == 41 and r.judge() == "n/a"
    assert "rests on 41 counted points" in r.note
    _fake_psc_result(res, counts=(0, 10, 100, 400, 900))
    rows = {r.id: r for r in COMMANDS["psc"].rows(BY_ID["psc:vdp"], res, read_attrs(res),
                                                  "IV")}
    assert rows["psc:vdp:beta2"].value == pytest.approx(0.65) and rows["psc:vdp:beta2"].count \
        == 1410


def test_quick_rows_are_judged_against_expectations_and_a_row_without_one_fails():
    rows = [Row("psc:x", "S", "β", 0.4, stderr=0.1, paper=0.62, band=(0.5, 0.7)),
            Row("psc:y", "S", "β", 0.4 + 1e-6),
            Row("psc:new", "S", "β", 0.3),
            Row("psc:x:beta2", "S", "β2", None, optional=True),
            Row("psc:z:beta2", "S", "β2", 0.2, optional=True)]
    apply_expectations(rows, {"psc:x": {"value": 0.4}, "psc:y": {"value": 0.4},
                              "psc:x:beta2": {"value": None, "count": 9},
                              "psc:z:beta2": {"value": None, "count": 9}})
    judge_all(rows)
    assert rows[0].band == pytest.approx((0.4, 0.4), abs=1e-9) and rows[0].verdict == "ok"
    assert rows[0].paper == 0.62 and rows[0].expected == 0.4  # the paper stays in the report
    assert rows[1].verdict == "failed"  # 1e-6 is far beyond a deterministic rerun
    assert rows[2].verdict == "missing" and "no stored expectation" in rows[2].note
    assert rows[3].verdict == "n/a"
    assert rows[4].verdict == "failed"  # was n/a, now a value: a change to look at


def test_recording_prints_a_diff_and_refuses_a_change_beyond_the_limit(tmp_path):
    path = tmp_path / "expected.json"
    first = [Row("psc:a", "S", "β", 0.5, job="psc:a"), Row("cycle:b", "S", "ω0", 1.0,
                                                             job="cycle:b")]
    diff, refused = job_runner.record_expectations(first, path, accept=["*"])
    assert refused == [] and len(diff) == 2 and all(d.startswith("+") for d in diff)
    stored = path.read_text()
    moved = [Row("psc:a", "S", "β", 0.52, job="psc:a"), Row("cycle:b", "S", "ω0",
                                                              1.0 + 1e-13, job="cycle:b")]
    diff, refused = job_runner.record_expectations(moved, path)
    assert refused == ["psc:a"] and path.read_text() == stored  # nothing written
    assert any("psc:a: 0.5 -> 0.52" in d and "REFUSED" in d for d in diff)
    assert any("cycle:b" in d and "REFUSED" not in d for d in diff)
    diff, refused = job_runner.record_expectations(moved, path, accept=["psc:a"])
    assert refused == [] and json.loads(path.read_text())["psc:a"]["value"] == 0.52
    # a new row is a change too: refused unless named
    diff, refused = job_runner.record_expectations(
        moved + [Row("psc:c", "S", "β", 0.1, job="psc:c")], path)
    assert refused == ["psc:c"]


def test_a_row_recorded_elsewhere_gets_its_measured_spread_and_says_so():
    """Same platform: the determinism band.  Another platform: that band plus the row's
    measured spread, and the evidence names both platforms and the band that applied."""
    e = {"psc:ml": {"value": -0.0228628124, "platform": "aaaa", "spread": 1e-10},
         "cycle:v": {"value": 0.94, "platform": "aaaa", "spread": 0.0}}
    platforms = {"aaaa": {"vendor": "GenuineIntel", "cpu": "Xeon", "features": ["AVX512F"]}}

    def judged(value, here):
        rows = [Row("psc:ml", "S", "β", value), Row("cycle:v", "S", "ω0", 0.94)]
        apply_expectations(rows, e, here=here, platforms=platforms)
        judge_all(rows)
        return rows

    moved = -0.0228628124 + 5e-11  # 2e-9 relative: beyond determinism, inside the spread
    same = judged(moved, "aaaa")
    assert same[0].verdict == "failed" and "determinism band" in same[0].evidence
    other = judged(moved, "bbbb")
    assert other[0].verdict == "ok" and other[1].verdict == "ok"
    assert "cross-platform band" in other[0].evidence and "Xeon" in other[0].evidence
    assert "measured spread 1e-10" in other[0].evidence
    assert other[0].band[1] - other[0].band[0] == pytest.approx(
        2 * (job_runner.quick_tolerance("psc:ml", -0.0228628124) + 1e-10))
    assert judged(-0.0228628124 + 2e-10, "bbbb")[0].verdict == "failed"  # beyond the spread


def test_recording_stores_the_platform_and_the_spread_run_stores_the_spread(tmp_path):
    path = tmp_path / "expected.json"
    rows = [Row("psc:a", "S", "β", 0.5, job="psc:a"), Row("cycle:b", "S", "ω0", 1.0,
                                                            job="cycle:b")]
    job_runner.record_expectations(rows, path, accept=["*"], platform="p1")
    stored = json.loads(path.read_text())
    assert stored["psc:a"]["platform"] == "p1" and "spread" not in stored["psc:a"]
    spread_run = [Row("psc:a", "S", "β", 0.5 + 3e-12), Row("cycle:b", "S", "ω0", 1.0)]
    lines = job_runner.record_spread(spread_run, "p1", path)
    stored = json.loads(path.read_text())
    assert stored["psc:a"]["spread"] == pytest.approx(3e-12) and stored["cycle:b"]["spread"] == 0
    assert len(lines) == 1 and "psc:a" in lines[0]
    # recorded again with the same bits: the spread stays; a moved value drops it
    job_runner.record_expectations(rows, path, platform="p1")
    assert json.loads(path.read_text())["psc:a"]["spread"] == pytest.approx(3e-12)
    job_runner.record_expectations([Row("psc:a", "S", "β", 0.5 + 1e-12, job="psc:a"),
                                    rows[1]], path, platform="p1")
    assert "spread" not in json.loads(path.read_text())["psc:a"]
    # recorded on another platform with the same bits: the entry, its platform and spread
    # with it, stays as it was; a row that moved there is this platform's, without a spread
    job_runner.record_spread(spread_run, "p1", path)  # 2e-12 from the moved value
    same = [Row("psc:a", "S", "β", 0.5 + 1e-12, job="psc:a"), rows[1]]
    job_runner.record_expectations(same + [Row("cycle:c", "S", "ω0", 2.5, job="cycle:c")], path,
                                   platform="p0", accept=["*"])
    job_runner.record_expectations(same + [Row("cycle:c", "S", "ω0", 2.6, job="cycle:c")], path,
                                   platform="p2", accept=["*"])
    stored = json.loads(path.read_text())
    assert stored["psc:a"]["platform"] == "p1"
    assert stored["psc:a"]["spread"] == pytest.approx(2e-12)
    assert stored["cycle:c"] == {"value": 2.6, "job": "cycle:c", "platform": "p2"}
    # a spread run on another platform stores nothing
    assert "not recorded on this platform" in job_runner.record_spread(spread_run, "p2",
                                                                        path)[0]


def test_the_platform_id_follows_what_changes_bits_not_the_cpu_name():
    from fractaliso_cli.reproduce import platform

    pid, d = platform.here()
    assert len(pid) == 12 and d["numpy"] and d["numba"]
    assert platform.platform_id({**d, "cpu": "another name"}) == pid
    assert platform.platform_id({**d, "features": [*d["features"], "AVX512F"]}) != pid
    env = platform.perturbed_environment()
    assert env["NUMBA_CPU_NAME"] == "generic" and env[platform.PERTURB_ULPS_ENV] == "1"


def test_the_quick_gate_fails_a_new_row_without_expectation(tmp_path, monkeypatch):
    """A job whose row has no stored expectation makes `reproduce --quick` exit 1."""
    expected = json.loads(job_runner.EXPECTATIONS.read_text())
    path = tmp_path / "expected.json"
    path.write_text(json.dumps({k: v for k, v in expected.items() if k != "cycle:vdp"}))
    monkeypatch.setattr(job_runner, "EXPECTATIONS", path)
    out = tmp_path / "out"
    r = runner.invoke(app, ["cycle", str(ROOT / "configs/vdp.toml"), "--quick", "--out",
                            str(out)])
    assert r.exit_code == 0, r.output
    monkeypatch.setattr(job_runner, "select", lambda only: [BY_ID["cycle:vdp"]])
    r = runner.invoke(app, ["reproduce", "--quick", "--report-only", "--out", str(out),
                            "--root", str(ROOT)])
    assert r.exit_code == 1, r.output
    row = json.loads((out / "report.quick.json").read_text())["rows"][0]
    assert row["verdict"] == "missing" and "no stored expectation" in row["note"]


def test_record_command_prints_the_diff_and_refuses_unless_the_row_is_named(tmp_path,
                                                                           monkeypatch):
    out = tmp_path / "out"
    r = runner.invoke(app, ["cycle", str(ROOT / "configs/vdp.toml"), "--quick", "--out",
                            str(out)])
    assert r.exit_code == 0, r.output
    path = tmp_path / "expected.json"
    path.write_text(json.dumps({"cycle:vdp": {"value": 0.9, "job": "cycle:vdp"}}))
    stored = path.read_text()
    monkeypatch.setattr(job_runner, "EXPECTATIONS", path)
    monkeypatch.setattr(job_runner, "select", lambda only: [BY_ID["cycle:vdp"]])
    args = ["reproduce", "--quick", "--report-only", "--record", "--out", str(out), "--root",
            str(ROOT)]
    r = runner.invoke(app, args)
    assert r.exit_code == 1, r.output
    assert "~ cycle:vdp: 0.9 -> 0.94295" in r.output and "REFUSED" in r.output
    assert path.read_text() == stored
    r = runner.invoke(app, args + ["--accept", "cycle:vdp"])
    assert r.exit_code == 0, r.output
    assert json.loads(path.read_text())["cycle:vdp"]["value"] == pytest.approx(0.9429558, 1e-6)


def test_report_only_without_matching_results_exits_2_and_keeps_the_reports(tmp_path):
    out = tmp_path / "quick"
    r = runner.invoke(app, ["cycle", str(ROOT / "configs/vdp.toml"), "--quick", "--out",
                            str(out)])
    assert r.exit_code == 0, r.output
    reports = {}
    for name in ("report.md", "report.html", "report.json", "report.quick.md"):
        (out / name).write_bytes(f"previous {name}".encode())
        reports[name] = (out / name).read_bytes()
    r = runner.invoke(app, ["reproduce", "--report-only", "--out", str(out), "--root",
                            str(ROOT)])
    assert r.exit_code == 2, r.output
    assert "holds no full-size results" in r.output and "give --quick" in r.output
    assert {n: (out / n).read_bytes() for n in reports} == reports
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "report.md").write_text("kept")
    r = runner.invoke(app, ["reproduce", "--quick", "--report-only", "--out", str(empty),
                            "--root", str(ROOT)])
    assert r.exit_code == 2 and "holds no quick results" in r.output
    assert (empty / "report.md").read_text() == "kept"
    assert sorted(p.name for p in empty.iterdir() if p.is_file()) == ["report.md"]


def test_report_only_on_an_empty_folder_writes_nothing(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    for quick in ([], ["--quick"]):
        r = runner.invoke(app, ["reproduce", *quick, "--report-only", "--out", str(empty),
                                "--root", str(ROOT)])
        assert r.exit_code == 2, r.output
        assert list(empty.iterdir()) == []  # no logs/, no ledger, no report


def test_report_only_works_from_any_directory(tmp_path, monkeypatch):
    """Without --root, the configs are found in the project the package was installed from."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "out").mkdir()
    r = runner.invoke(app, ["reproduce", "--report-only", "--out", "out"])
    assert r.exit_code == 2 and "holds no full-size results" in r.output, r.output
    assert "no configs/ folder" not in r.output


def test_a_job_whose_config_does_not_load_fails_alone(tmp_path, monkeypatch):
    from fractaliso_cli.reproduce.catalog import Job

    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\n[model]\nname = "no_such_model"\n')
    job = Job("cycle:bad", "II", "cycle", str(bad))
    run = job_runner.run_job(job, tmp_path, True, ROOT)
    assert not run.ok and "no_such_model" in run.log.read_text()
    rows, _ = job_runner.rows_for(run)
    assert judge_all(rows)[0].failed


def test_only_updates_its_rows_within_the_existing_report():
    previous = json.loads(to_json([Row("cycle:vdp", "II", "ω0", 1.0, job="cycle:vdp"),
                                   Row("psc:vdp", "IV", "β", 0.0, band=(-0.1, 0.1),
                                       job="psc:vdp")], [Figure("IV", "f", "f.png", "psc:vdp")]))
    now = [Row("cycle:vdp", "II", "ω0", 2.0, job="cycle:vdp")]
    rows, figures = merge(previous, now, [], {"cycle:vdp"}, [j.id for j in JOBS])
    assert [(r.id, r.value) for r in rows] == [("cycle:vdp", 2.0), ("psc:vdp", 0.0)]
    assert rows[1].band == (-0.1, 0.1) and [f.path for f in figures] == ["f.png"]


def test_prc_needs_the_psc_job_first_and_reruns_when_it_changes(tmp_path):
    ids = [j.id for j in job_runner.select(["V"])]
    assert ids.index("psc:ml_elliptic") < ids.index("prc:fig12")
    assert BY_ID["prc:fig12"].needs == ("psc:ml_elliptic",)
    older, newer = tmp_path / "a", tmp_path / "b"
    older.write_text("x")
    newer.write_text("y")
    os.utime(older, (1, 1))
    assert not job_runner._reusable(older, "", None, (newer,))


def test_reproduce_quick_section_two_end_to_end(tmp_path):
    r = runner.invoke(app, ["reproduce", "--quick", "--only", "II", "--out", str(tmp_path),
                            "--root", str(ROOT)])
    assert r.exit_code == 0, r.output
    report = json.loads((tmp_path / "report.quick.json").read_text())
    assert not (tmp_path / "report.json").exists()  # the full-size report has its own name
    ids = {row["id"]: row for row in report["rows"]}
    assert all(row["band"] is not None or row["verdict"] == "n/a" for row in report["rows"])
    assert ids["cycle:mezic_map"]["paper"] is not None and ids["cycle:mezic_map"]["expected"]
    assert ids["cycle:lorenz"]["verdict"] == "ok"
    assert ids["cycle:mezic_map"]["verdict"] == "ok"
    assert ids["cycle:ml_square_wave"]["value"] == pytest.approx(0.008906246616, rel=5e-8)
    assert len(report["figures"]) == 9
    # Fig. 6 window of the quick profile: the smallest pattern is 2.0e-5 wide (measured on the
    # full-size line at 6.67e-8 resolution), the paper's "of the order of 3e-5".
    assert ids["phase:fig6:delta_star"]["value"] == pytest.approx(1.97e-5, rel=0.05)
    assert (tmp_path / "report.quick.html").stat().st_size > 10_000
    cost = report["section_costs"]["II"]
    assert cost["recorded"] == cost["jobs"] == 19
    assert cost["wall_s"] == pytest.approx(cost["this_run_s"], rel=1e-6) and cost["cpu_s"] > 0
    # A second run reuses every result and still reports what they cost.
    r = runner.invoke(app, ["reproduce", "--quick", "--only", "II", "--out", str(tmp_path),
                            "--root", str(ROOT)])
    assert r.exit_code == 0 and r.output.count("reused") == cost["jobs"]
    again = json.loads((tmp_path / "report.quick.json").read_text())["section_costs"]["II"]
    assert again["this_run_s"] == 0.0 and again["wall_s"] == pytest.approx(cost["wall_s"])
    assert "## Compute time" in (tmp_path / "report.quick.md").read_text()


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


def test_workers_and_scheduler_reach_the_batch_commands_only(tmp_path):
    by_id = {j.id: j for j in JOBS}
    psc = job_runner._command(by_id["psc:lorenz"], tmp_path, False, 4, "tcp://head:8786")
    assert psc[-5:] == ["--no-progress", "--workers", "4", "--scheduler", "tcp://head:8786"]
    cycle = job_runner._command(by_id["cycle:lorenz"], tmp_path, True, 4, "tcp://head:8786")
    assert "--workers" not in cycle and "--scheduler" not in cycle and cycle[-1] == "--quick"


def _curve_file(path: Path, model: str, beta: float):
    """A psc result holding what an overlay draws: ⟨f⟩ ~ ε^(1 − β)."""
    eps = np.geomspace(1e-6, 1e-2, 6)
    with h5py.File(path, "w") as f:
        f.attrs.update({"model": model, "alpha": 1 - beta, "alpha_stderr": 0.01, "beta": beta,
                        "fit_range": np.array([1e-6, 1e-2]),
                        "config_resolved": json.dumps({"description": f"{model}: psc"})})
        f["epsilon"] = eps
        f["mean_f"] = eps ** (1 - beta)


def test_reproduce_draws_the_combined_figures_10_and_11(tmp_path):
    from fractaliso_cli.reproduce.catalog import OVERLAYS

    fig11 = next(o for o in OVERLAYS if o.id == "overlay:fig11")
    runs = []
    for k, job_id in enumerate(fig11.jobs[:3]):
        path = tmp_path / f"{job_id.split(':')[1]}.psc.h5"
        _curve_file(path, job_id.split(":")[1], 0.1 * (k + 1))
        runs.append(job_runner.JobRun(BY_ID[job_id], path, False, 0.0, True, tmp_path / "l"))
    # one of Fig. 10's maps only: no overlay of a single curve
    one = tmp_path / "x2.psc.h5"
    _curve_file(one, "mezic_map", 0.5)
    runs.append(job_runner.JobRun(BY_ID["psc:mezic_x2"], one, False, 0.0, True, tmp_path / "l"))
    figures = job_runner.overlay_figures(runs, tmp_path)
    assert [(f.job, f.path) for f in figures] == [("overlay:fig11", fig11.file)]
    assert f"(3 of its {len(fig11.jobs)} results)" in figures[0].caption
    assert figures[0].section.startswith("V.")
    assert (tmp_path / fig11.file).stat().st_size > 1000
    md = to_markdown([], figures, title="t", preamble="", costs=[], quick=True)
    assert fig11.file in md and "Fig. 11" in md
