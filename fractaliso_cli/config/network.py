"""The network suite loader: configs of `fractaliso network`, one model (a usual config
with a [network] table) or a suite of several models in one
file (Fig. 13 and Appendix D compare six bursting neurons).

A suite holds the shared tables at top level and one ``[[members]]`` entry per model::

    name = "network_bursting"
    seed = 2018
    [network]                      # NetworkSpec, shared by every member
    neurons = 100
    [phase]                        # merged under each member's own [members.phase]
    omega0 = "computed"            # ([cycle] and [check] likewise shared)
    [[members]]
    label = "ML (P)"               # column heading
    beta = 0.01                    # optional: the model's β (default: the paper's)
    model = { name = "ml_parabolic" }
    phase = { rtol = 1e-6 }        # optional overrides for this member

A profile changes shared tables as usual; its ``members`` is a list (replacing the members)
or a table keyed by label patching single members: ``[profiles.paper.members."ML (E)".phase]``.

Each member becomes an ordinary :class:`~fractaliso_cli.config.schema.Config` (validated against its
model like any config), so a member behaves exactly as the same model's one-model config.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import Field, ValidationError

from .loading import (
    _format_validation_error,
    apply_profiles,
    deep_merge,
    load_config,
    read_config_text,
    validate_config,
)
from .schema import (
    MAX_NAME,
    CheckSpec,
    Config,
    ConfigError,
    CycleSpec,
    ExecutionSpec,
    ModelSpec,
    NetworkSpec,
    PhaseSpec,
    PlotSpec,
    _Strict,
)


class NetworkMember(_Strict):
    label: str | None = Field(None, description="column heading (default: the paper's label "
                                                "or the model name)")
    beta: float | None = None
    direction: str | None = None
    model: ModelSpec
    phase: dict[str, Any] = Field(default_factory=dict)
    cycle: dict[str, Any] = Field(default_factory=dict)


class NetworkSuite(_Strict):
    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$", min_length=1, max_length=MAX_NAME)
    description: str = Field("", max_length=10_000)
    seed: int = Field(0, ge=0, le=2**63 - 1)
    network: dict[str, Any] = Field(default_factory=dict)
    phase: dict[str, Any] = Field(default_factory=dict)
    cycle: dict[str, Any] = Field(default_factory=dict)
    check: dict[str, Any] = Field(default_factory=dict)
    plot: PlotSpec = PlotSpec()
    execution: ExecutionSpec = ExecutionSpec()
    members: list[NetworkMember] = Field(min_length=1)
    profiles: dict[str, dict[str, Any]] = Field(default_factory=dict)


@dataclass
class NetworkRun:
    """What `fractaliso network` runs: one validated Config per member (same network table)."""

    name: str
    description: str
    seed: int
    members: list[Config]
    plot: PlotSpec
    execution: ExecutionSpec

    @property
    def network(self) -> NetworkSpec:
        return self.members[0].network


def _prefixed(exc: ConfigError, prefix: str, path: str) -> ConfigError:
    return ConfigError(f"{prefix}{exc.field}", exc.message, path)


def _validate_part(cls, data: dict, prefix: str, path: str):
    try:
        return cls.model_validate(data)
    except ValidationError as err:
        raise _prefixed(_format_validation_error(err, path), prefix, path) from None


def _raw_label(member) -> str:
    """A member's label before validation: its own, else the paper's, else the model name."""
    return member.get("label") or _default_label((member.get("model") or {}).get("name", ""))


def _suite(raw: dict, profile: str | None, path: str) -> NetworkRun:
    """Validate a suite with ``profile`` merged over it ("paper+quick": paper, then quick)."""
    data = apply_profiles(raw, profile, path, keyed={"members": _raw_label})
    if "model" in data:
        raise ConfigError("model", "a suite (a config with [[members]]) gives each member its "
                          "own model: move [model] into the members", path)
    suite = _validate_part(NetworkSuite, data, "", path)
    for key in ("label", "beta"):
        if key in suite.network:
            raise ConfigError(f"network.{key}", f"give {key} per member, in [[members]]", path)
    _validate_part(NetworkSpec, suite.network, "network.", path)
    _validate_part(PhaseSpec, suite.phase, "phase.", path)
    _validate_part(CycleSpec, suite.cycle, "cycle.", path)
    _validate_part(CheckSpec, suite.check, "check.", path)
    members, labels = [], set()
    for i, (m, m_raw) in enumerate(zip(suite.members, data["members"])):
        network = dict(suite.network)
        for key in ("label", "beta", "direction"):
            if getattr(m, key) is not None:
                network[key] = getattr(m, key)
        member = {"name": suite.name, "description": suite.description, "seed": suite.seed,
                  "model": m_raw["model"], "phase": deep_merge(suite.phase, m.phase),
                  "cycle": deep_merge(suite.cycle, m.cycle), "check": suite.check,
                  "network": network,
                  "execution": data.get("execution", {})}
        try:
            cfg = validate_config(member, None, path)
        except ConfigError as exc:
            raise _prefixed(exc, f"members.{i}.", path) from None
        label = member_label(cfg)
        if label in labels:
            raise ConfigError(f"members.{i}.label", f"two members are labelled {label!r}; give "
                              "each a distinct label", path)
        labels.add(label)
        members.append(cfg)
    return NetworkRun(suite.name, suite.description, suite.seed, members, suite.plot,
                      suite.execution)


def _default_label(model_name: str) -> str:
    from ..paper import LABELS

    return LABELS.get(model_name, model_name)


def member_label(cfg: Config) -> str:
    if cfg.network is not None and cfg.network.label:
        return cfg.network.label
    return _default_label(cfg.model.name)


def load_network(path: str | Path, profile: str | None = None) -> tuple[NetworkRun, str]:
    """A one-model config with [network], or a suite with [[members]]; (run, file text).

    Every profile of a suite is validated up front, as :func:`config.loading.load_config` does.
    """
    text, raw = read_config_text(path)
    path = str(path)
    if "members" not in raw:
        cfg, text = load_config(path, profile)
        if cfg.network is None:
            raise ConfigError("network", "the network command needs a [network] table (one "
                              "model) or [[members]] entries (several models)", path)
        return NetworkRun(cfg.name, cfg.description, cfg.seed, [cfg], cfg.plot,
                          cfg.execution), text
    _suite(raw, None, path)
    for name in (raw.get("profiles") or {}):
        try:
            _suite(raw, name, path)
        except ConfigError as exc:
            if exc.field.startswith("profiles"):
                raise
            raise _prefixed(exc, f"profiles.{name}.", path) from None
    return _suite(raw, profile, path), text
