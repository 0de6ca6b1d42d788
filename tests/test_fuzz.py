"""Fuzz: a few hundred seeded malformed configs (non-finite and mistyped numbers, huge sizes,
unknown keys, cross-field mistakes, deep nesting, bad bytes, YAML duplicates and alias bombs,
bad profiles, broken syntax) are each refused by load_config with a ConfigError, quickly; a
sample through the CLI exits 2 without a traceback and writes nothing to --out."""

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fractaliso_cli.config import ConfigError, load_config

from .malformed import generate

CASES = generate(330, seed=2018)
ROOT = Path(__file__).resolve().parents[1]


def test_every_malformed_config_is_refused(tmp_path):
    categories = {}
    for k, (category, suffix, data) in enumerate(CASES):
        p = tmp_path / f"c{k}{suffix}"
        p.write_bytes(data)
        t0 = time.perf_counter()
        try:
            load_config(p)
        except ConfigError as exc:
            msg = str(exc)
            assert "\n" not in msg.strip() and len(msg) < 1500, (category, msg)
            assert "field '" in msg, (category, msg)
        else:
            pytest.fail(f"case {k} ({category}) was accepted:\n{data[:400]!r}")
        assert time.perf_counter() - t0 < 2.0, (k, category)
        categories[category] = categories.get(category, 0) + 1
    assert len(categories) >= 10 and sum(categories.values()) >= 300


@pytest.mark.parametrize("k", [34 * j for j in range(10)])  # ten different categories
def test_cli_exits_2_without_traceback_or_output(k, tmp_path):
    category, suffix, data = CASES[k]
    p = tmp_path / f"c{suffix}"
    p.write_bytes(data)
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "fractaliso_cli", "psc", str(p), "--out",
                        str(out), "--no-progress", "--workers", "1"], capture_output=True,
                       text=True, timeout=60, env=env, cwd=tmp_path)
    assert r.returncode == 2, (category, r.stdout, r.stderr)
    assert "Traceback" not in r.stderr + r.stdout, (category, r.stderr)
    assert "field '" in r.stderr, (category, r.stderr)
    assert not out.exists() or not any(out.iterdir())
    assert time.perf_counter() - t0 < 15
