"""The README's test command is what CI runs."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_ci_runs_the_readme_test_command():
    readme = (ROOT / "README.md").read_text()
    ci_lines = [ln for ln in (ROOT / ".ci" / "run").read_text().splitlines()
                if ln and not ln.startswith(("#", "set ", "cd "))]
    assert ci_lines[0] in readme  # the test command, verbatim
    assert ci_lines[1] == "python -m pytest -q -m slow"  # the slow tests as their own step
    assert "`python -m pytest -q -m slow`" in readme
    assert ci_lines[2].startswith("fractaliso reproduce --quick")
