"""Provenance: the project's own revision, never that of a repository it is installed in."""

import shutil
import subprocess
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
