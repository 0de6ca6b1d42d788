"""The closed forms of the report's Section R (`fractaliso_cli/closed_forms.py`) checked on
their own, by finite differences along the Stuart–Landau vector field, and the section's rows
end to end: `reproduce --quick --only R` judges each against them, which --quick keeps."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from fractaliso_cli import closed_forms as cf
from fractaliso_cli.cli import app
from fractaliso_cli.reproduce.report import Row, judge_all
from fractaliso_cli.reproduce.runner import apply_expectations, record_expectations

ROOT = Path(__file__).resolve().parents[1]
MU, W, B = 0.7, 5.0, -0.8  # not the shipped config's, so that no constant is hard-wired


def _field(x, y):
    r2 = x * x + y * y
    return (MU * x - W * y - (x - B * y) * r2, W * x + MU * y - (B * x + y) * r2)


def _theta(x, y):
    return np.arctan2(y, x) - B * np.log(np.sqrt(x * x + y * y) / math.sqrt(MU))


def _points():
    rng = np.random.default_rng(3)
    r, a = rng.uniform(0.3, 2.0, 40), rng.uniform(0, 2 * math.pi, 40)
    return r * np.cos(a), r * np.sin(a)


def test_the_iprc_is_the_gradient_of_the_phase_and_the_phase_advances_at_omega0():
    x, y = _points()
    h = 1e-6
    numeric = np.column_stack([(_theta(x + h, y) - _theta(x - h, y)) / (2 * h),
                               (_theta(x, y + h) - _theta(x, y - h)) / (2 * h)])
    z = cf.stuart_landau_iprc(np.column_stack([x, y]), B)
    np.testing.assert_allclose(z, numeric, rtol=1e-7, atol=1e-8)
    fx, fy = _field(x, y)  # dΘ/dt = ∇Θ · F = ω0 everywhere, not only on the cycle
    np.testing.assert_allclose(z[:, 0] * fx + z[:, 1] * fy, cf.stuart_landau_omega0(MU, W, B),
                               rtol=1e-12)


def test_the_isostable_shape_is_an_eigenfunction_with_the_floquet_exponent():
    x, y = _points()
    h = 1e-6

    def shape(px, py):
        return np.array([cf.stuart_landau_isostable_shape(np.array([a]), np.array([b]), MU)[0, 0]
                         for a, b in zip(px, py)])

    gx = (shape(x + h, y) - shape(x - h, y)) / (2 * h)
    gy = (shape(x, y + h) - shape(x, y - h)) / (2 * h)
    fx, fy = _field(x, y)  # the Koopman generator: ∇ψ · F = λ ψ
    np.testing.assert_allclose(gx * fx + gy * fy,
                               cf.stuart_landau_floquet_exponent(MU) * shape(x, y),
                               rtol=1e-6, atol=1e-8)
    assert math.isnan(cf.stuart_landau_isostable_shape(np.array([0.0]), np.array([0.0]), MU)[0, 0])


def test_closed_form_rows_keep_their_band_in_quick_mode_and_are_not_recorded(tmp_path):
    rows = [Row("cycle:sl:omega0", "R", "ω0", 1.0, band=(0.9, 1.1), evidence="closed form",
                closed_form=True),
            Row("cycle:other", "R", "ω0", 1.0)]
    apply_expectations(rows, {"cycle:other": {"value": 1.0}})
    judge_all(rows)
    assert rows[0].band == (0.9, 1.1) and rows[0].evidence == "closed form"
    assert rows[0].verdict == rows[1].verdict == "ok"
    path = tmp_path / "expected.json"
    path.write_text("{}")
    rows[1].job = rows[0].job = "cycle:sl"
    diff, refused = record_expectations(rows, path, accept=["*"])
    assert set(json.loads(path.read_text())) == {"cycle:other"} and not refused


def test_section_r_is_judged_against_the_closed_forms_end_to_end(tmp_path):
    r = CliRunner().invoke(app, ["reproduce", "--quick", "--only", "R", "--out", str(tmp_path),
                                 "--root", str(ROOT)])
    assert r.exit_code == 0, r.output
    rows = {row["id"]: row for row in json.loads(
        (tmp_path / "report.quick.json").read_text())["rows"]}
    assert set(rows) == {"cycle:stuart_landau:omega0", "cycle:stuart_landau:floquet",
                         "prc:stuart_landau:adjoint", "prc:stuart_landau:gradient",
                         "isostable:stuart_landau:eigenvalue", "isostable:stuart_landau:psi"}
    assert all(row["verdict"] == "ok" and row["evidence"].startswith("closed form")
               for row in rows.values()), rows
    # the shipped config's parameters: ω0 = 2π − 0.5, λ = −2
    assert rows["cycle:stuart_landau:omega0"]["value"] == pytest.approx(2 * math.pi - 0.5,
                                                                       rel=1e-10)
    assert rows["isostable:stuart_landau:eigenvalue"]["value"] == pytest.approx(-2.0, rel=1e-9)
    assert rows["prc:stuart_landau:gradient"]["value"] < 1e-8
