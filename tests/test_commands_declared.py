"""Commands are declared once: a new module in fractaliso_cli/commands/ is a CLI command, an API
function and an attribute of the package with no other edit; and a run refused as bad input
while computing leaves nothing behind."""

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

from typer.testing import CliRunner

import fractaliso_cli
from fractaliso_cli import api
from fractaliso_cli.cli import app
from fractaliso_cli.commands import COMMANDS

PACKAGE = Path(fractaliso_cli.__file__).parent
runner = CliRunner()

GREETING = '''
"""`fractaliso greet`: a command added by one module (test)."""

from .base import Command, _echo


def run(ctx, path):
    return f"hello {ctx.cfg.name}"


def write(path, res, ctx):
    path.write_text(res)


def show(res, ctx):
    _echo(res)


COMMAND = Command(name="greet", suffix=".greet.txt", run=run, write=write, show=show,
                  batch=False, help="Say hello to a config.")
'''


def test_every_declared_command_is_in_the_cli_the_api_and_the_package():
    listed = {c.name for c in app.registered_commands}
    assert set(COMMANDS) <= listed
    assert set(COMMANDS) | {"open_result"} == set(api.__all__)
    for name in COMMANDS:
        assert getattr(fractaliso_cli, name) is getattr(api, name)
        assert name in dir(fractaliso_cli)
    # listed first, in their declared order
    assert [c.name for c in app.registered_commands][:len(COMMANDS)] == list(COMMANDS)


def test_a_new_command_module_appears_everywhere(tmp_path):
    """A copy of the package with one more module in commands/: the CLI lists and runs it,
    the API and the package have it, with no other file edited."""
    copy = tmp_path / "fractaliso_cli"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__", "configs"))
    (copy / "commands" / "greet.py").write_text(GREETING)
    config = tmp_path / "hello.toml"
    config.write_text('name = "hello"\n[model]\nname = "vdp"\n')
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}

    def python(*args):
        return subprocess.run([sys.executable, *args], cwd=tmp_path, env=env,
                              capture_output=True, text=True, timeout=120)

    listed = python("-m", "fractaliso_cli", "--help")
    assert listed.returncode == 0, listed.stderr
    assert "greet" in listed.stdout and "Say hello to a config." in listed.stdout
    ran = python("-m", "fractaliso_cli", "greet", str(config), "--out", str(tmp_path / "o"))
    assert ran.returncode == 0, ran.stderr
    assert "hello hello" in ran.stdout
    assert (tmp_path / "o" / "hello.greet.txt").read_text() == "hello hello"
    found = python("-c", "import fractaliso_cli as f, fractaliso_cli.api as a; "
                         "print(f.greet is a.greet, 'greet' in a.__all__, 'greet' in dir(f), "
                         "f.greet.__doc__.splitlines()[0])")
    assert found.returncode == 0, found.stderr
    assert found.stdout.split()[:3] == ["True", "True", "True"]
    assert "Say hello to a config." in found.stdout


PSC_OUTSIDE = """
name = "outside"
[model]
name = "vdp"
[phase]
horizon = 60.0
domain_radius = 10.0
[psc]
direction = "x"
epsilon = {{ start = 1e-7, stop = 1e-3, num = 5 }}
[psc.segment]
variable = "x"
start = 50.0
stop = 60.0
num = {num}
fixed = {{ y = 0.0 }}
[execution]
chunk_size = 2
"""


def test_a_run_refused_while_computing_leaves_nothing_behind(tmp_path):
    """Every sample point outside the basin is found only after the chunks are computed (and
    checkpointed): exit 2 naming the field, and no chunk, lock or empty folder is left."""
    config = tmp_path / "outside.toml"
    config.write_text(textwrap.dedent(PSC_OUTSIDE.format(num=6)))
    out = tmp_path / "o"
    r = runner.invoke(app, ["psc", str(config), "--out", str(out), "--no-progress"])
    assert r.exit_code == 2, r.output
    assert "psc.segment" in r.output and "outside the basin" in r.output
    assert "Traceback" not in r.output
    assert not out.exists(), sorted(p.name for p in out.rglob("*"))


def test_a_refused_run_keeps_what_was_there_before(tmp_path):
    """Files already in --out (other results) are not removed by a refused run."""
    config = tmp_path / "outside.toml"
    config.write_text(textwrap.dedent(PSC_OUTSIDE.format(num=4)))
    out = tmp_path / "o"
    out.mkdir()
    (out / "other.h5").write_bytes(b"kept")
    r = runner.invoke(app, ["psc", str(config), "--out", str(out), "--no-progress"])
    assert r.exit_code == 2, r.output
    assert sorted(p.name for p in out.iterdir()) == ["other.h5"]


LINEAR = """
name = "lin"
[model]
name = "linear"
{phase}
[grid.axes.x]
start = -1.0
stop = 1.0
num = 4
[grid.axes.y]
start = -1.0
stop = 1.0
num = 4
"""


def test_a_model_without_a_cycle_start(tmp_path):
    """The linear test model has no reference point: its phase portrait runs (no cycle drawn,
    although plot.show_cycle is on by default); a run that needs the cycle, and `cycle`
    itself, exit 2 naming cycle.start, without a traceback."""
    drawn = tmp_path / "drawn.toml"
    drawn.write_text(LINEAR.format(phase=""))
    r = runner.invoke(app, ["phase", str(drawn), "--out", str(tmp_path / "a"), "--no-progress"])
    assert r.exit_code == 0, r.output
    needed = tmp_path / "needed.toml"
    needed.write_text(LINEAR.format(phase='[phase]\nomega0 = "computed"'))
    for command in ("phase", "cycle"):
        r = runner.invoke(app, [command, str(needed), "--out", str(tmp_path / command)])
        assert r.exit_code == 2, r.output
        assert "cycle.start" in r.output and "Traceback" not in r.output
        assert not (tmp_path / command).exists()
