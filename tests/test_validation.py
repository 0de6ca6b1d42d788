"""Refuse before computing: every bad config or option is refused at load time with one
paragraph naming the field (exit 2, no traceback), before any integration."""

import textwrap

import pytest
import yaml
from typer.testing import CliRunner

from fractaliso_cli.cli import app
from fractaliso_cli.config import ConfigError, load_config
from fractaliso_cli.config.options import OptionError, check_out_dir, check_scheduler

from .malformed import BASE, SEMANTIC, dump, setin

runner = CliRunner()


def _yaml(tmp_path, d, name="c.yaml"):
    p = tmp_path / name
    p.write_text(dump(d))
    return p


def test_base_config_is_valid(tmp_path):
    cfg, _ = load_config(_yaml(tmp_path, BASE))
    assert cfg.name == "fz"


@pytest.mark.parametrize("d, field", SEMANTIC, ids=[f for _, f in SEMANTIC])
def test_refused_at_load_naming_the_field(d, field, tmp_path):
    with pytest.raises(ConfigError) as info:
        load_config(_yaml(tmp_path, d))
    assert info.value.field == field, str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("path, value", [
    (("phase", "omega0"), float("inf")), (("phase", "rtol"), float("inf")),
    (("phase", "atol"), float("inf")), (("psc", "segment", "fixed", "y"), float("nan")),
    (("trajectories", "t_end"), float("inf")), (("trajectories", "initial", 0, 1),
                                                 float("nan")),
    (("network", "noise"), float("inf")), (("psc", "epsilon", "stop"), float("inf")),
    (("model", "parameters", "mu"), float("nan")), (("grid", "axes", "x", "stop"),
                                                    float("inf")),
])
def test_nonfinite_refused(path, value, tmp_path):
    with pytest.raises(ConfigError, match="finite"):
        load_config(_yaml(tmp_path, setin(BASE, path, value)))


def test_infinity_where_it_means_no_limit(tmp_path):
    d = setin(setin(BASE, ("phase", "domain_radius"), float("inf")), ("phase", "max_step"),
              float("inf"))
    cfg, _ = load_config(_yaml(tmp_path, d))
    assert cfg.phase.domain_radius == float("inf")


def test_strict_numbers_message(tmp_path):
    with pytest.raises(ConfigError) as info:
        load_config(_yaml(tmp_path, setin(BASE, ("psc", "segment", "num"), "20")))
    assert info.value.field == "psc.segment.num"
    assert "without quotes" in str(info.value)


def test_size_message_gives_memory_and_override(tmp_path):
    d = setin(BASE, ("grid", "axes", "x", "num"), 10**12)
    with pytest.raises(ConfigError) as info:
        load_config(_yaml(tmp_path, d))
    msg = str(info.value)
    assert "max_points" in msg and "TB" in msg
    d = setin(d, ("grid", "axes", "x", "num"), 10**6)
    d = setin(setin(d, ("grid", "axes", "y", "num"), 200), ("execution", "max_points"), 10**9)
    assert load_config(_yaml(tmp_path, d))[0].execution.max_points == 10**9


@pytest.mark.parametrize("text, words", [
    ("name: a\nname: b\n", "duplicate key"),
    ("a: &a [1, 2]\n" + "".join(f"b{k}: *a\n" for k in range(200)), "aliases"),
])
def test_yaml_duplicates_and_aliases(text, words, tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=words):
        load_config(p)


@pytest.mark.parametrize("data, words", [
    ('name = "Pöl"\n'.encode("latin-1"), "not UTF-8"),
    ('name = "x"\n'.encode("utf-16"), "UTF-16"),
    (b'name = "x"\n\x00', "NUL"),
    (b"x = " + b"[" * 10_000 + b"]" * 10_000, "levels"),
])
def test_bad_bytes_and_deep_nesting(data, words, tmp_path):
    p = tmp_path / "c.toml"
    p.write_bytes(data)
    with pytest.raises(ConfigError, match=words) as info:
        load_config(p)
    assert info.value.field == "file"


def test_cli_refuses_before_writing(tmp_path):
    out = tmp_path / "out"
    cfg = _yaml(tmp_path, setin(BASE, ("psc", "segment", "fixed", "x"), 0.0))
    r = runner.invoke(app, ["psc", str(cfg), "--out", str(out), "--no-progress"])
    assert r.exit_code == 2, r.output
    assert "psc.segment.fixed.x" in r.output and "Traceback" not in r.output
    assert not out.exists()


def test_out_option_checks(tmp_path, monkeypatch):
    f = tmp_path / "file"
    f.write_text("x")
    for bad in (f, f / "sub"):
        with pytest.raises(OptionError, match="is a file"):
            check_out_dir(bad)
    assert check_out_dir(tmp_path / "new" / "deeper") == tmp_path / "new" / "deeper"
    monkeypatch.setattr("os.access", lambda *a: False)
    with pytest.raises(OptionError, match="not writable"):
        check_out_dir(tmp_path / "x")


def test_out_is_a_file_exits_2(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    cfg = tmp_path / "c.toml"
    cfg.write_text(textwrap.dedent("""
        name = "o"
        [model]
        name = "vdp"
        [phase]
        horizon = 10.0
        [grid.axes.x]
        start = -1.0
        stop = 1.0
        num = 2
        [grid.axes.y]
        start = -1.0
        stop = 1.0
        num = 2
    """))
    r = runner.invoke(app, ["phase", str(cfg), "--out", str(f), "--no-progress"])
    assert r.exit_code == 2 and "--out" in r.output, r.output


def test_unreachable_scheduler_refused_quickly():
    import socket
    import time

    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nothing listens there now
    t0 = time.perf_counter()
    with pytest.raises(OptionError, match="no Dask scheduler"):
        check_scheduler(f"tcp://127.0.0.1:{port}", timeout=2)
    assert time.perf_counter() - t0 < 3
    with pytest.raises(OptionError, match="not a scheduler address"):
        check_scheduler("http://", timeout=1)


def test_yaml_load_is_a_plain_mapping(tmp_path):
    p = _yaml(tmp_path, BASE)
    assert yaml.safe_load(p.read_text())["name"] == "fz"


def test_a_bad_profile_names_its_field_whatever_the_path(tmp_path):
    """The profile's field and message come from the error's attributes: a folder whose name
    holds "': " (which splitting the message at the first "': " cut wrongly) changes nothing."""
    folder = tmp_path / "it's': here"
    folder.mkdir()
    d = dict(BASE, profiles={"quick": {"phase": {"horizn": 1.0}}})
    with pytest.raises(ConfigError) as info:
        load_config(_yaml(folder, d))
    err = info.value
    assert err.field == "profiles.quick.phase.horizn"
    assert err.message.startswith("unknown field") and str(folder) not in err.message
    assert str(err) == f"config error in {err.path}: field '{err.field}': {err.message}"
