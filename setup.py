"""Build step of the package (everything else is in pyproject.toml).

A built package carries what a checkout would give it: the shipped experiment configs
(``configs/`` → ``fractaliso_cli/configs/``, so ``fractaliso reproduce`` runs from any folder)
and the commit it was built from (``fractaliso_cli/_revision.txt``, which results record as
their ``git_revision`` when no checkout holds the package).
"""

import shutil
import subprocess
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent


def _revision() -> str:
    """HEAD of the checkout being built (with '-dirty' if tracked files changed), or ''."""
    try:
        def git(*args):
            return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True,
                                  text=True, timeout=10, check=True).stdout.strip()
        if Path(git("rev-parse", "--show-toplevel")).resolve() != ROOT:
            return ""
        dirty = git("status", "--porcelain", "--untracked-files=no")
        return git("rev-parse", "HEAD") + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return ""


class BuildWithConfigsAndRevision(build_py):
    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return  # an editable install reads configs/ and the revision from the checkout
        package = Path(self.build_lib) / "fractaliso_cli"
        configs = ROOT / "configs"
        if configs.is_dir():
            shutil.copytree(configs, package / "configs", dirs_exist_ok=True)
        revision = _revision()
        if revision:
            (package / "_revision.txt").write_text(revision + "\n")


setup(cmdclass={"build_py": BuildWithConfigsAndRevision})
