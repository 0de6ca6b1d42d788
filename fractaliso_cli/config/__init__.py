"""Experiment configs: schema (Pydantic specs), loading (text, TOML/YAML, profiles), checks
(cross-field and against the model) and network (the suite loader of `fractaliso network`).

Every name importable from ``fractaliso_cli.config`` before it became a package still is.
"""

from .checks import check_against_model
from .loading import (
    _deep_merge,
    _format_validation_error,
    apply_profiles,
    deep_merge,
    load_config,
    read_config_text,
    resolved_json,
    validate_config,
)
from .network import NetworkMember, NetworkRun, NetworkSuite, load_network, member_label
from .schema import (
    Axis,
    CheckSpec,
    ClusterSpec,
    Config,
    ConfigError,
    CycleSpec,
    EpsilonRange,
    ExecutionSpec,
    FtleSpec,
    GridSpec,
    IsostableSpec,
    ModelSpec,
    NetworkSpec,
    PhaseSpec,
    PlacementSpec,
    PlotSpec,
    PrcSpec,
    PrcWindow,
    PscSpec,
    SegmentSpec,
    StudySpec,
    SweepSpec,
    TrajectorySpec,
)

__all__ = [
    "Axis", "CheckSpec", "ClusterSpec", "Config", "ConfigError", "CycleSpec", "EpsilonRange",
    "ExecutionSpec", "FtleSpec", "GridSpec", "IsostableSpec", "ModelSpec", "NetworkMember",
    "NetworkRun", "NetworkSpec", "NetworkSuite", "PhaseSpec", "PlacementSpec", "PlotSpec",
    "PrcSpec", "SweepSpec", "PrcWindow", "PscSpec", "SegmentSpec", "StudySpec", "TrajectorySpec",
    "_deep_merge",
    "_format_validation_error", "apply_profiles", "check_against_model", "deep_merge",
    "load_config", "load_network", "member_label", "read_config_text", "resolved_json",
    "validate_config",
]
