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
    return isinstance(part, str) and ("[" in part or part in _SCHEMA_CLASSES
                                      or part in _UNION_TAGS or part.startswith("function-"))


_UNION_TAGS = {"constrained-float", "constrained-int", "constrained-str", "float", "int",
               "str", "bool"}


def _format_validation_error(err: ValidationError, path: str) -> ConfigError:
    """One ConfigError naming the first problem's field; every other problem is listed after
    it ("also field 'b': ...")."""
    errors = err.errors()
    # For a union, prefer the member whose error is about the value, not about the type.
    specific = [e for e in errors if e["type"] not in ("model_type", "dict_type", "list_type",
                                                       "literal_error", "string_type")]
    first = (specific or errors)[0]
    by_field = {}
    for e in [first, *errors]:
        field = ".".join(str(p) for p in e["loc"] if not _is_union_tag(p)) or "(top level)"
        top = tuple(p for p in e["loc"] if not _is_union_tag(p))[:2]
        if top not in {k[:2] for k in by_field}:
            by_field[tuple(p for p in e["loc"] if not _is_union_tag(p))] = (field, e)
    (field, _), *others = by_field.values()
    msg = _problem(first)
    if others:
        msg += "; also " + "; ".join(f"field '{f}': {_problem(e)}" for f, e in others)
    return ConfigError(field, msg, path)


def _problem(e: dict) -> str:
    """One validation problem in words."""
    msg = e["msg"].removeprefix("Value error, ")
    if e["type"] == "extra_forbidden":
        return "unknown field (misspelt?)"
    if e["type"] == "missing":
        return "required field is missing"
    if "input" in e and e["type"] not in ("model_type", "dict_type", "value_error"):
        got = repr(e["input"])
        msg = f"{msg} (got {got if len(got) <= 80 else got[:77] + '...'})"
        if e["type"] in ("int_type", "float_type", "bool_type") and isinstance(
                e["input"], (str, bool)):
            msg += ("; numbers are written without quotes, and true/false are not numbers"
                    if e["type"] != "bool_type" else "; write true or false")
    return msg


MAX_FILE_BYTES = 1 << 20  # a config is a few kB
MAX_DEPTH = 24  # tables and lists nested deeper than any config needs
MAX_NODES = 200_000  # values after YAML aliases are expanded
MAX_ALIASES = 100


class _YamlLoader(yaml.SafeLoader):
    """safe_load that refuses duplicate keys (the later would silently win) and counts
    aliases (a few nested aliases can expand to billions of values)."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            self._aliases = getattr(self, "_aliases", 0) + 1
            if self._aliases > MAX_ALIASES:
                mark = self.peek_event().start_mark
                raise yaml.YAMLError(f"more than {MAX_ALIASES} aliases (*name), at line "
                                     f"{mark.line + 1}")
        # Stop at once on deep nesting (the parser is lazy: nothing deeper is read).
        self._depth = getattr(self, "_depth", 0) + 1
        try:
            if self._depth > MAX_DEPTH:
                raise RecursionError
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                duplicate = key in seen
            except TypeError:  # an unhashable key: the base class reports it
                break
            if duplicate:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r} (each key may appear once)",
                    key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep)


def _bracket_depth(text: str, limit: int) -> int:
    """The nesting of [ and { outside quotes and comments, stopping once above ``limit``
    (both parsers are slow or recursive on thousands of nested brackets)."""
    depth, quote, comment = 0, "", False
    for ch in text:
        if comment:
            comment = ch != "\n"
        elif quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            comment = True
        elif ch in "[{":
            depth += 1
            if depth > limit:
                return depth
        elif ch in "]}":
            depth -= 1
    return depth


def _check_shape(raw, p: Path) -> None:
    """Refuse nesting deeper than MAX_DEPTH or more than MAX_NODES values (iteratively, so
    a hostile file cannot exhaust the stack here or in the validation after)."""
    stack, nodes = [(raw, 0)], 0
    while stack:
        value, depth = stack.pop()
        nodes += 1
        if depth > MAX_DEPTH:
            raise ConfigError("file", f"{p} nests tables or lists more than {MAX_DEPTH} levels "
                              "deep; a config needs a few", str(p))
        if nodes > MAX_NODES:
            raise ConfigError("file", f"{p} holds more than {MAX_NODES} values (after YAML "
                              "aliases are expanded); a config needs a few hundred", str(p))
        if isinstance(value, dict):
            stack.extend((v, depth + 1) for v in value.values())
        elif isinstance(value, list):
            stack.extend((v, depth + 1) for v in value)


def read_config_text(path: str | Path) -> tuple[str, dict]:
    """The file's text and its parsed mapping (TOML by default, YAML for .yaml/.yml).

    The file must be UTF-8 text of at most 1 MiB; YAML duplicate keys, many aliases and deep
    nesting are refused (ConfigError, field 'file')."""
    p = Path(path)
    kind = "YAML" if p.suffix.lower() in (".yaml", ".yml") else "TOML"
    try:
        if p.is_dir():
            raise ConfigError("file", f"{p} is a folder; give a .toml, .yaml or .yml file",
                              str(p))
        if p.stat().st_size > MAX_FILE_BYTES:
            raise ConfigError("file", f"{p} is larger than {MAX_FILE_BYTES >> 20} MiB; a "
                              "config is a few kB of text", str(p))
        data = p.read_bytes()
    except OSError as exc:
        raise ConfigError("file", f"cannot read {p}: {exc.strerror or exc}") from None
    try:
        text = data.decode("utf-8-sig" if data.startswith(b"\xef\xbb\xbf") else "utf-8")
    except UnicodeDecodeError as exc:
        utf16 = data[:2] in (b"\xff\xfe", b"\xfe\xff")
        raise ConfigError("file", f"{p} is not UTF-8 text (byte 0x{data[exc.start]:02x} at "
                          f"position {exc.start}{'; it looks like UTF-16' if utf16 else ''}); "
                          "save it as UTF-8", str(p)) from None
    if "\x00" in text:
        raise ConfigError("file", f"{p} contains NUL bytes: it is not a text file; save the "
                          "config as UTF-8 text", str(p))
    return text, parse_config_text(text, kind, p)


def parse_config_text(text: str, kind: str, p: str | Path) -> dict:
    """The mapping of a config's ``text`` (``kind`` "TOML" or "YAML"; ``p`` names it in
    messages), with the nesting, duplicate-key, alias and shape limits of a config file."""
    if ("[" * 8 in text or "{" * 8 in text) and _bracket_depth(text, MAX_DEPTH) > MAX_DEPTH:
        raise ConfigError("file", f"{p} nests tables or lists more than {MAX_DEPTH} levels "
                          "deep; a config needs a few", str(p))
    try:
        if kind == "YAML":
            raw = yaml.load(text, Loader=_YamlLoader)  # noqa: S506 (a SafeLoader)
        else:
            raw = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, yaml.YAMLError) as exc:
        mark = getattr(exc, "problem_mark", None)
        if isinstance(exc, yaml.MarkedYAMLError) and exc.problem and mark is not None:
            msg = f"{exc.problem} (line {mark.line + 1}, column {mark.column + 1})"
        else:
            msg = " ".join(str(exc).split())
        raise ConfigError("file", f"{p} is not valid {kind}: {msg}", str(p)) from None
    except RecursionError:
        raise ConfigError("file", f"{p} nests tables or lists more than {MAX_DEPTH} levels "
                          "deep; a config needs a few", str(p)) from None
    except (ValueError, OverflowError) as exc:  # e.g. YAML dates or numbers out of range
        raise ConfigError("file", f"{p} is not valid {kind}: {exc}", str(p)) from None
    if not isinstance(raw, dict):
        raise ConfigError("file", f"{p} must hold a table of fields at top level", str(p))
    _check_shape(raw, p)
    return raw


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
            raise ConfigError(f"profiles.{name}.{exc.field}", exc.message, str(path)) from None
    return (base if profile is None else validate_config(raw, profile, str(path))), text


def resolved_json(cfg: Config) -> str:
    """The validated config with defaults filled in, as JSON (stored in result files).

    How the work is executed (cores, chunking, Dask) does not change the numbers, so the
    ``execution`` table is left out: a checkpoint made on a laptop resumes on a cluster.
    """
    return json.dumps(cfg.model_dump(mode="json", exclude={"profiles", "execution"}),
                      sort_keys=True)
