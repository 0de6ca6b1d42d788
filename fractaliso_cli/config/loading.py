"""Experiment configs: ``load_config(path)`` (TOML or YAML), profiles, ``resolved_json``.

A config names a model, the phase settings (defaults: the paper's, Table table_simu), the set
of initial conditions, and optional named profiles (``[profiles.quick]`` is what ``--quick``
selects) merged over the config before validation by one rule (:func:`deep_merge`), which the
network suite loader (config/network.py) uses too.

Every problem is reported as :class:`ConfigError` naming the field and the allowed values.
"""

from __future__ import annotations

import copy
import json
import sys
from pathlib import Path

import yaml
from pydantic import ValidationError

from .checks import check_against_model
from .schema import _SCHEMA_CLASSES, Config, ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def deep_merge(base: dict, over: dict, keyed: dict | None = None, where: str = "",
               path: str = "") -> dict:
    """The one merge rule of profiles: a table merges into a table key by key (recursively);
    anything else (a value, a list) replaces.  ``keyed`` names lists of tables that a table
    may patch entry by entry: ``{"members": label_of}`` lets ``members = {"ML (E)" = {...}}``
    deep-merge into the member whose ``label_of(member)`` is "ML (E)"."""
    keyed = keyed or {}
    out = copy.deepcopy(base)
    for key, value in over.items():
        here = f"{where}.{key}" if where else str(key)
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_merge(out[key], value, None, here, path)
        elif key in keyed and isinstance(value, dict):
            out[key] = _patch_keyed(out.get(key) or [], value, keyed[key], here, path)
        elif key in keyed and value is not None and not isinstance(value, list):
            raise ConfigError(here, f"give a list of {key} (replacing them) or a table keyed "
                              "by label patching single entries", path)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _patch_keyed(entries: list, patches: dict, key_of, where: str, path: str) -> list:
    entries = [dict(e) if isinstance(e, dict) else e for e in entries]
    index = {key_of(e): i for i, e in enumerate(entries) if isinstance(e, dict)}
    for label, patch in patches.items():
        if label not in index:
            raise ConfigError(f"{where}.{label}", f"no {where.rsplit('.', 1)[-1].rstrip('s')} "
                              f"labelled {label!r} (labels: "
                              f"{', '.join(map(str, index))})", path)
        if not isinstance(patch, dict):
            raise ConfigError(f"{where}.{label}", "give a table of the "
                              f"{where.rsplit('.', 1)[-1].rstrip('s')}'s fields to change", path)
        entries[index[label]] = deep_merge(entries[index[label]], patch)
    return entries


def apply_profiles(raw: dict, profile: str | None, path: str = "",
                   keyed: dict | None = None) -> dict:
    """``raw`` with ``profile`` merged over it; "paper+quick" merges paper, then quick."""
    data = raw
    profiles = raw.get("profiles") or {}
    for name in (profile.split("+") if profile else []):
        if not isinstance(profiles, dict) or name not in profiles:
            known = ", ".join(sorted(profiles)) if isinstance(profiles, dict) else ""
            raise ConfigError("profiles", f"no profile '{name}' (this config has: "
                              f"{known or 'none'})", path)
        if not isinstance(profiles[name], dict):
            raise ConfigError(f"profiles.{name}", "a profile is a table of fields", path)
        data = deep_merge(data, profiles[name], keyed, f"profiles.{name}", path)
    return data


_deep_merge = deep_merge  # the name used before the config became a package


def _is_union_tag(part) -> bool:
    """pydantic names the member of a union it tried inside ``loc`` (e.g.
    'list[constrained-float]', 'EpsilonRange'): not a field of the config."""
    return isinstance(part, str) and ("[" in part or part in _SCHEMA_CLASSES)


def _format_validation_error(err: ValidationError, path: str) -> ConfigError:
    errors = err.errors()
    # For a union, prefer the member whose error is about the value, not about the type.
    specific = [e for e in errors if e["type"] not in ("model_type", "dict_type", "list_type",
                                                       "literal_error", "string_type")]
    first = (specific or errors)[0]
    field = ".".join(str(p) for p in first["loc"] if not _is_union_tag(p)) or "(top level)"
    msg = first["msg"]
    if first["type"] == "extra_forbidden":
        msg = "unknown field (misspelt?)"
    elif first["type"] == "missing":
        msg = "required field is missing"
    elif "input" in first and first["type"] not in ("model_type", "dict_type"):
        msg = f"{msg} (got {first['input']!r})"
    more = len({tuple(p for p in e["loc"] if not _is_union_tag(p))[:2] for e in errors}) - 1
    if more > 0:
        msg += f"; and {more} more problem{'s' if more > 1 else ''}"
    return ConfigError(field, msg, path)


def read_config_text(path: str | Path) -> tuple[str, dict]:
    """The file's text and its parsed mapping (TOML by default, YAML for .yaml/.yml)."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise ConfigError("file", f"cannot read {p}: {exc.strerror or exc}") from None
    try:
        if p.suffix.lower() in (".yaml", ".yml"):
            raw = yaml.safe_load(text)
        else:
            raw = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, yaml.YAMLError) as exc:
        raise ConfigError("file", f"{p} is not valid {p.suffix.lstrip('.') or 'TOML'}: {exc}",
                          str(p)) from None
    if not isinstance(raw, dict):
        raise ConfigError("file", f"{p} must hold a table of fields at top level", str(p))
    return text, raw


def validate_config(raw: dict, profile: str | None = None, path: str = "") -> Config:
    """Validate a parsed config with ``profile`` merged over it; "paper+quick" merges the
    profiles paper and then quick."""
    data = apply_profiles(raw, profile, path)
    try:
        cfg = Config.model_validate(data)
    except ValidationError as err:
        raise _format_validation_error(err, path) from None
    check_against_model(cfg, path)
    return cfg


def load_config(path: str | Path, profile: str | None = None) -> tuple[Config, str]:
    """Read, merge ``profile`` and validate; returns (config, file text)."""
    text, raw = read_config_text(path)
    base = validate_config(raw, None, str(path))
    # Validate every profile up front so a typo in [profiles.quick] shows without --quick.
    for name in (raw.get("profiles") or {}):
        try:
            validate_config(raw, name, str(path))
        except ConfigError as exc:
            raise ConfigError(f"profiles.{name}.{exc.field}", str(exc).split("': ", 1)[1],
                              str(path)) from None
    return (base if profile is None else validate_config(raw, profile, str(path))), text


def resolved_json(cfg: Config) -> str:
    """The validated config with defaults filled in, as JSON (stored in result files).

    How the work is executed (cores, chunking, Dask) does not change the numbers, so the
    ``execution`` table is left out: a checkpoint made on a laptop resumes on a cluster.
    """
    return json.dumps(cfg.model_dump(mode="json", exclude={"profiles", "execution"}),
                      sort_keys=True)
