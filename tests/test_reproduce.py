"""The reproduction report: verdict logic on synthetic rows, and `reproduce --quick --only II`."""

import json
import math
from pathlib import Path

import pytest
from typer.testing import CliRunner

from fractaliso_cli.cli import app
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
    ])
    assert [r.verdict for r in rows] == ["ok", "off", "missing", "missing", "explained", "ok",
                                         "info"]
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
    assert (tmp_path / "report.html").stat().st_size > 10_000
    # A second run reuses every result.
    r = runner.invoke(app, ["reproduce", "--quick", "--only", "II", "--out", str(tmp_path),
                            "--root", str(ROOT)])
    assert r.exit_code == 0 and r.output.count("reused") == len(ids)


def test_reproduce_rejects_unknown_section(tmp_path):
    r = runner.invoke(app, ["reproduce", "--only", "VII", "--out", str(tmp_path), "--root",
                            str(ROOT)])
    assert r.exit_code == 2 and "unknown section 'VII'" in r.output
