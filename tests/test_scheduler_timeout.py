"""A Dask scheduler address that accepts connections and never answers is refused within the
connect timeout, naming the option and the address, with exit code 2 and no traceback."""

import socket
import textwrap
import threading
import time

import pytest
from typer.testing import CliRunner

from fractaliso_cli.cli import app
from fractaliso_cli.config.options import OptionError, check_scheduler

runner = CliRunner()

CONFIG = """
name = "sch"
[model]
name = "vdp"
[phase]
horizon = 5.0
[grid.axes.x]
start = -1.0
stop = 1.0
num = 2
[grid.axes.y]
start = -1.0
stop = 1.0
num = 2
[plot]
show_cycle = false
{execution}
"""


@pytest.fixture
def silent_address():
    """tcp://HOST:PORT of a socket that accepts every connection and never reads or
    writes."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    held = []
    stop = threading.Event()

    def accept_and_hold():
        server.settimeout(0.1)
        while not stop.is_set():
            try:
                held.append(server.accept()[0])
            except OSError:
                continue

    thread = threading.Thread(target=accept_and_hold, daemon=True)
    thread.start()
    yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    stop.set()
    thread.join(1.0)
    for conn in held:
        conn.close()
    server.close()


def _config(tmp_path, execution=""):
    p = tmp_path / "sch.toml"
    p.write_text(textwrap.dedent(CONFIG.format(execution=execution)))
    return p


def test_a_silent_scheduler_is_refused_within_the_timeout(silent_address):
    t0 = time.perf_counter()
    with pytest.raises(OptionError, match="sent no Dask handshake within 1 s") as refused:
        check_scheduler(silent_address, timeout=1)
    assert time.perf_counter() - t0 < 4
    assert silent_address in str(refused.value) and refused.value.option == "--scheduler"


def test_the_command_line_names_the_option_and_address(tmp_path, silent_address):
    t0 = time.perf_counter()
    r = runner.invoke(app, ["phase", str(_config(tmp_path)), "--out", str(tmp_path / "o"),
                            "--scheduler", silent_address, "--no-progress"])
    elapsed = time.perf_counter() - t0
    assert r.exit_code == 2, r.output
    text = " ".join(r.output.split())
    assert "--scheduler" in text and silent_address in text and "handshake" in text, text
    assert "Traceback" not in r.output and r.exception is None or isinstance(
        r.exception, SystemExit)
    assert elapsed < 10, elapsed  # the check waits 5 s; the Dask client would never return


def test_a_config_scheduler_names_its_field(tmp_path, silent_address):
    cfg = _config(tmp_path, f'[execution]\nscheduler = "{silent_address}"')
    t0 = time.perf_counter()
    r = runner.invoke(app, ["phase", str(cfg), "--out", str(tmp_path / "o"), "--no-progress"])
    elapsed = time.perf_counter() - t0
    assert r.exit_code == 2, r.output
    assert "field 'execution.scheduler'" in r.output and silent_address in r.output, r.output
    assert "Traceback" not in r.output
    assert elapsed < 15, elapsed


def test_a_running_scheduler_passes():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, processes=False, protocol="tcp",
                                  dashboard_address=None) as cluster:
        t0 = time.perf_counter()
        assert check_scheduler(cluster.scheduler_address, timeout=2) == \
            cluster.scheduler_address
        assert time.perf_counter() - t0 < 2
