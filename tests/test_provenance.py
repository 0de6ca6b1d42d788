"""Provenance: the project's own revision, never that of a repository it is installed in."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from fractaliso_cli.io import provenance as prov

ROOT = Path(__file__).resolve().parents[1]


def _git(cwd, *args):
    subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True,
                   env={"GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t",
                        "GIT_COMMITTER_NAME": "t", "GIT_COMMITTER_EMAIL": "t@t",
                        "PATH": "/usr/bin:/bin:/usr/local/bin", "HOME": str(cwd)})


@pytest.fixture
def foreign_repo(tmp_path):
    if shutil.which("git") is None:
        pytest.skip("git is not installed")
    repo = tmp_path / "other"
    pkg = repo / "site-packages" / "fractaliso_cli"
    pkg.mkdir(parents=True)
    (repo / "pyproject.toml").write_text('[project]\nname = "someone-else"\n')
    (pkg / "__init__.py").write_text("")
    _git(repo, "init", "-q")
    _git(repo, "add", "-A")
    _git(repo, "commit", "-qm", "x")
    return repo, pkg


def test_installed_inside_another_repository_is_not_its_head(foreign_repo):
    repo, pkg = foreign_repo
    head = subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True,
                          text=True).stdout.strip()
    rev = prov.revision_of(pkg)
    assert head not in rev and rev == "unknown"
    (pkg / "_revision.txt").write_text("abc123 (recorded at install)\n")
    assert prov.revision_of(pkg) == "abc123 (recorded at install)"


def test_a_repo_named_fractaliso_but_not_holding_the_package_is_refused(foreign_repo):
    repo, pkg = foreign_repo
    (repo / "pyproject.toml").write_text('[project]\nname = "fractaliso"\n')
    assert prov.revision_of(pkg) == "unknown"  # the package is not at the repo's top level


def test_this_checkout_and_environment_are_recorded():
    p = prov.provenance("phase")
    for key in ("fractaliso_version", "git_revision", "python_version", "numpy_version",
                "numba_version", "platform", "cpu_count", "command", "created"):
        assert isinstance(p[key], str) and p[key], key
    if (ROOT / ".git").exists() and shutil.which("git"):
        head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"],
                              capture_output=True, text=True).stdout.strip()
        assert prov.revision_of(ROOT / "fractaliso_cli").startswith(head)


def test_the_code_fingerprint_follows_the_source_and_the_libraries(tmp_path):
    fp = prov.code_fingerprint()
    assert len(fp) == 16 and int(fp, 16) >= 0
    copy = tmp_path / "fractaliso_cli"
    shutil.copytree(prov.PACKAGE_DIR, copy, ignore=shutil.ignore_patterns("__pycache__"))
    script = ("import sys; sys.path.insert(0, sys.argv[1]); "
              "from fractaliso_cli.io.provenance import code_fingerprint, PACKAGE_DIR; "
              "print(PACKAGE_DIR, code_fingerprint())")

    def fingerprint_of_copy():
        out = subprocess.run([sys.executable, "-c", script, str(tmp_path)], check=True,
                             capture_output=True, text=True).stdout.split()
        assert Path(out[0]) == copy
        return out[1]

    assert fingerprint_of_copy() == fp  # the same bytes, wherever they are
    (copy / "models" / "maps.py").write_text((copy / "models" / "maps.py").read_text()
                                             + "\n# a comment\n")
    assert fingerprint_of_copy() != fp


_FIG1B = """name = "fp_map"
# {comment}
[model]
name = "fig1b_map"
[phase]
horizon = 400
[grid.axes.x]
start = 0.1
stop = 0.9
num = 4
[grid.axes.y]
start = 0.0
stop = 1.0
num = 5
"""


def test_an_uncommitted_edit_of_a_model_recomputes_and_a_comment_does_not(tmp_path):
    """A copy of the package outside any checkout (revision "unknown", as an installed
    copy): a result is reused after a comment-only edit of the config, and recomputed, with
    other phases, after an edit of the model's source."""
    import h5py
    import numpy as np

    pkg = tmp_path / "pkg"
    shutil.copytree(prov.PACKAGE_DIR, pkg / "fractaliso_cli",
                    ignore=shutil.ignore_patterns("__pycache__"))
    cfg, out = tmp_path / "fp.toml", tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(pkg)}

    def run():
        r = subprocess.run([sys.executable, "-m", "fractaliso_cli", "phase", str(cfg), "--out",
                            str(out), "--no-progress", "--workers", "1"], env=env,
                           capture_output=True, text=True, cwd=tmp_path)
        assert r.returncode == 0, r.stdout + r.stderr
        with h5py.File(out / "fp_map.h5") as f:
            assert f.attrs["git_revision"] == "unknown"
            return r.stdout + r.stderr, f["phase"][()], f.attrs["code_fingerprint"]

    cfg.write_text(_FIG1B.format(comment="first"))
    _, first, fp1 = run()
    cfg.write_text(_FIG1B.format(comment="a comment edited"))
    said, again, _ = run()
    assert "up to date" in said and fp1 in said and np.array_equal(first, again)
    maps = pkg / "fractaliso_cli" / "models" / "maps.py"
    text = maps.read_text()
    assert "    dx[1] = x[1] + x[0]\n" in text
    maps.write_text(text.replace("    dx[1] = x[1] + x[0]\n",
                                 "    dx[1] = x[1] + x[0] + 1e-3 * (x[0] - nu0)\n"))
    said, edited, fp2 = run()
    assert "up to date" not in said and fp2 != fp1
    assert np.nanmax(np.abs(edited - first)) > 1e-4
