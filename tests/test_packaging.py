"""A wheel carries what a checkout gives: the shipped configs and the commit it was built from.

The wheel is built from a temporary clone of this repository (its HEAD: what is committed) and
installed into a folder of its own, which is put first on the path of a process started in an
empty folder: no checkout, no configs/ around it.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def installed_wheel(tmp_path_factory):
    """(the folder the wheel is installed in, the clone's commit)."""
    tmp = tmp_path_factory.mktemp("wheel")
    clone = tmp / "clone"
    subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
    commit = subprocess.run(["git", "-C", str(clone), "rev-parse", "HEAD"], check=True,
                            capture_output=True, text=True).stdout.strip()
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w",
                    str(tmp / "dist"), str(clone)], check=True, capture_output=True)
    wheel = next((tmp / "dist").glob("fractaliso-*.whl"))
    site = tmp / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target",
                    str(site), str(wheel)], check=True, capture_output=True)
    return site, commit


def _run_installed(site: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "fractaliso_cli", *args], cwd=cwd,
                          env={**os.environ, "PYTHONPATH": str(site)},
                          capture_output=True, text=True)


def test_the_wheel_knows_its_commit_and_carries_the_configs(installed_wheel, tmp_path):
    site, commit = installed_wheel
    assert (site / "fractaliso_cli" / "configs" / "lorenz_z319.toml").exists()
    assert (site / "fractaliso_cli" / "reproduce" / "quick_expected.json").exists()
    r = _run_installed(site, tmp_path, "--version")
    assert r.returncode == 0 and commit in r.stdout, r.stdout + r.stderr
    probe = subprocess.run([sys.executable, "-c", "import fractaliso_cli; print("
                            "fractaliso_cli.__file__)"], cwd=tmp_path, capture_output=True,
                           text=True, env={**os.environ, "PYTHONPATH": str(site)})
    assert probe.stdout.strip().startswith(str(site))  # the installed copy, not the checkout


@pytest.mark.slow
def test_the_wheel_reproduces_section_iv_from_an_empty_folder(installed_wheel, tmp_path):
    site, _ = installed_wheel
    empty = tmp_path / "empty"
    empty.mkdir()
    r = _run_installed(site, empty, "reproduce", "--quick", "--only", "IV", "--out",
                       str(tmp_path / "out"))
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "0 failed" in r.stdout + r.stderr
    assert list(empty.iterdir()) == []  # nothing written where it ran
