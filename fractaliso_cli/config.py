"""Experiment configs: Pydantic schemas and ``load_config(path)`` (TOML or YAML).

A config names a model, the phase settings (defaults: the paper's, Table table_simu), the set
of initial conditions, and optional named profiles (``[profiles.quick]`` is what ``--quick``
selects) whose tables are deep-merged over the config before validation.

Every problem is reported as :class:`ConfigError` naming the field and the allowed values.
"""

from __future__ import annotations

import copy
import json
import sys
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    NonNegativeFloat,
    PositiveFloat,
    PositiveInt,
    ValidationError,
    field_validator,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


class ConfigError(ValueError):
    """A config problem; ``field`` is the dotted path of the offending entry."""

    def __init__(self, field: str, message: str, path: str | None = None):
        self.field = field
        self.path = path
        where = f" in {path}" if path else ""
        super().__init__(f"config error{where}: field '{field}': {message}")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ModelSpec(_Strict):
    """A built-in model by ``name`` (``parameters`` override its defaults), or, with ``kind``,
    a user-defined model whose ``parameters`` are its own (fractaliso_cli/models/user.py)."""

    name: str = Field(description="a registered model (see `fractaliso models`), or the name "
                                  "of a user-defined model")
    parameters: dict[str, float] = Field(default_factory=dict)
    # User-defined models only (issue 4); defaults are documented in models/user.py.
    kind: Literal["ode", "map"] | None = None
    title: str | None = None
    variables: list[str] | None = None
    equations: dict[str, str | float] | None = None
    auxiliary: dict[str, str | float] | None = None
    moduli: dict[str, PositiveFloat] | None = None
    observable: str | None = None
    omega0: PositiveFloat | None = None
    horizon: PositiveFloat | None = None
    rtol: PositiveFloat | None = None
    atol: PositiveFloat | None = None
    window: Literal["full", "last_period"] | None = None
    start: list[float] | None = None
    domain_radius: PositiveFloat | None = None


class PhaseSpec(_Strict):
    """How Θ is computed; unset fields take the model's paper defaults."""

    observable: str | None = None
    omega0: Literal["paper", "computed"] | PositiveFloat = "paper"
    horizon: PositiveFloat | None = None
    window: Literal["full", "last_period"] | None = None
    method: Literal["RK45", "DOP853"] = "DOP853"
    rtol: PositiveFloat | None = None
    atol: PositiveFloat | None = None
    max_steps: PositiveInt = 50_000_000
    first_step: NonNegativeFloat = 0.0
    max_step: PositiveFloat | None = None
    domain_radius: PositiveFloat | None = None
    adaptive: bool = Field(False, description="last-period window only: stop each trajectory "
                                              "once its per-period phase has settled; horizon "
                                              "is then the maximum T_max")
    settle_tol: PositiveFloat = 1e-8
    settle_periods: PositiveInt = 2
    min_horizon: NonNegativeFloat = 0.0


class CheckSpec(_Strict):
    """Convergence check: re-run a random sample at a tighter tolerance and a longer horizon."""

    sample: int = Field(0, ge=0, description="points to re-run (0: no check)")
    rtol_factor: PositiveFloat = Field(0.01, description="the check's rtol = rtol x this")
    horizon_factor: PositiveFloat = Field(2.0, description="the check's T = T x this")
    threshold: PositiveFloat = Field(1e-3, description="rad: a point moved by more fails")
    max_fraction: float = Field(0.01, ge=0, le=1, description="warn above this failed share")


def _stop_after_start(cls, stop, info):
    start = info.data.get("start")
    if start is not None and not stop > start:
        raise ValueError(f"stop ({stop}) must be greater than start ({start})")
    return stop


class Axis(_Strict):
    start: float
    stop: float
    num: PositiveInt

    _increasing = field_validator("stop")(classmethod(_stop_after_start))


class GridSpec(_Strict):
    """A uniform 1-D line or 2-D cross-section: varied axes by variable, the others fixed."""

    axes: dict[str, Axis]
    fixed: dict[str, float] = Field(default_factory=dict)

    @field_validator("axes")
    @classmethod
    def _one_or_two(cls, axes):
        if not 1 <= len(axes) <= 2:
            raise ValueError(f"give 1 or 2 varied axes, not {len(axes)}")
        return axes


class SegmentSpec(_Strict):
    """The set A of the sensitivity study: n_pt equally spaced points of a segment along one
    variable, the others fixed (Table table_simu2)."""

    variable: str
    start: float
    stop: float
    num: int = Field(ge=2, description="n_pt, the number of sample points")
    fixed: dict[str, float] = Field(default_factory=dict)

    _increasing = field_validator("stop")(classmethod(_stop_after_start))


class EpsilonRange(_Strict):
    """Log-spaced ε from ``start`` to ``stop`` (both > 0), ``num`` values."""

    start: PositiveFloat
    stop: PositiveFloat
    num: int = Field(ge=4)


class PlacementSpec(_Strict):
    """Automatic placement of the set A: a coarse 2-D phase field on ``grid``, its
    high-phase-variation set (neighbouring phases more than ``delta_theta`` apart), and the
    segments of ``length`` (a fraction of the varied axis) along either grid axis that run
    closest to that set, ranked by the fraction of their points within ``radius`` cells of it."""

    grid: GridSpec
    num: int = Field(2500, ge=2, description="n_pt of the chosen segment")
    length: float = Field(0.5, gt=0.0, le=1.0, description="segment length / axis range")
    delta_theta: PositiveFloat = 0.5
    radius: int = Field(1, ge=0, description="cells; distance counted as 'near' the set")
    variable: str | None = Field(None, description="only segments along this axis")
    rank: int = Field(1, ge=1, description="use the rank-th proposal (1 = the best)")
    candidates: int = Field(5, ge=1, description="how many proposals to report")


class PscSpec(_Strict):
    """Phase sensitivity coefficient (Sec. IV, Appendix C)."""

    segment: SegmentSpec | Literal["auto"] | None = Field(
        None, description="the set A; \"auto\" places it ([psc.placement]); a segments study "
                          "gives its own")
    placement: PlacementSpec | None = None
    direction: str | list[float] = Field(description="a variable name or a vector")
    epsilon: list[PositiveFloat] | EpsilonRange = EpsilonRange(start=1e-9, stop=1e-1, num=17)
    delta_theta: list[PositiveFloat] = Field(default_factory=lambda: [0.5])
    fit_range: Literal["auto"] | list[PositiveFloat] = "auto"
    fit_tolerance: PositiveFloat = Field(0.15, description="max spread of the local slope "
                                                           "within the automatic fit range")
    bootstrap: int = Field(200, ge=0, description="bootstrap resamples of the sample points")
    reference: float | None = Field(None, description="the paper's beta, shown beside ours")
    sampling: Literal["uniform", "stratified"] = Field(
        "uniform", description="\"uniform\": segment.num equally spaced points; \"stratified\": "
                               "adaptive stratified sampling of the segment (analysis.stratified)")
    budget: int | None = Field(None, ge=1, description="phase evaluations for stratified "
                                                       "sampling (default: what the uniform "
                                                       "grid of segment.num points costs)")

    @field_validator("epsilon")
    @classmethod
    def _enough_eps(cls, eps):
        if isinstance(eps, list):
            if len(eps) < 4:
                raise ValueError(f"give at least 4 values of epsilon, not {len(eps)}")
            if len(set(eps)) != len(eps):
                raise ValueError("epsilon values must be distinct")
        elif not eps.stop > eps.start:
            raise ValueError("epsilon.stop must be greater than epsilon.start")
        return eps

    @field_validator("fit_range")
    @classmethod
    def _fit_pair(cls, fr):
        if isinstance(fr, list) and (len(fr) != 2 or not fr[1] > fr[0]):
            raise ValueError("fit_range is \"auto\" or [epsilon_min, epsilon_max] increasing")
        return fr

    @property
    def epsilons(self) -> list[float]:
        import numpy as np

        if isinstance(self.epsilon, list):
            return sorted(self.epsilon)
        return list(np.geomspace(self.epsilon.start, self.epsilon.stop, self.epsilon.num))


class StudySpec(_Strict):
    """β at several settings (issue 10): ``horizon`` (T continued from stored end states),
    ``rtol`` (integration tolerance), ``sample_size`` (nested n_pt on the segment), or
    ``segments`` (several sets A: the paper's claim that β does not depend on A)."""

    kind: Literal["horizon", "rtol", "sample_size", "segments"]
    horizons: list[PositiveFloat] = Field(default_factory=list)
    rtols: list[PositiveFloat] = Field(default_factory=list)
    sizes: list[int] = Field(default_factory=list)
    segments: list[SegmentSpec] = Field(default_factory=list)
    auto_segments: int = Field(0, ge=0, description="add this many placed segments "
                                                    "(needs [psc.placement])")
    sigma: PositiveFloat = Field(2.0, description="agreement within this many standard errors")



class FtleSpec(_Strict):
    """Largest finite-time Lyapunov exponent on cfg.grid (Sec. III, Figs. 4 and 7)."""

    horizon: PositiveFloat
    threshold: float | None = Field(None, description="draw FTLE above this in black")
    rtol: PositiveFloat | None = None
    compare_phase: str | None = Field(None, description="a phase result (.h5) of the same grid "
                                                        "to draw beside the FTLE field")


class TrajectorySpec(_Strict):
    """A few named trajectories with their asymptotic phases (Fig. 3)."""

    initial: list[list[float]] = Field(min_length=1)
    labels: list[str] = Field(default_factory=list)
    t_end: PositiveFloat
    samples: int = Field(4000, ge=2)
    variable: str | None = None


class CycleSpec(_Strict):
    """Settings of the limit-cycle search (``fractaliso cycle``, and ``omega0 = "computed"``)."""

    start: list[float] | None = None
    transient_periods: PositiveFloat = 100.0
    returns: PositiveInt = 5
    method: Literal["RK45", "DOP853"] = "DOP853"
    rtol: PositiveFloat = 1e-11
    atol: PositiveFloat = 1e-12
    n_points: PositiveInt = 1000
    section_variable: str | None = None


class PrcWindow(_Strict):
    """A close-up of the PRC (Fig. 12(b)): ``points`` phases evenly spaced on [start, stop]."""

    start: float
    stop: float
    points: int = Field(10_000, ge=16)

    @field_validator("stop")
    @classmethod
    def _increasing(cls, stop, info):
        import math

        start = info.data.get("start")
        if start is not None and not stop > start:
            raise ValueError(f"stop ({stop}) must be greater than start ({start})")
        if start is not None and stop - start > 2 * math.pi:
            raise ValueError("the close-up spans more than one turn (stop - start > 2 pi)")
        return stop


class PrcSpec(_Strict):
    """Finite phase response curve Z_e(θ) = Θ(x^γ(θ) + e) − θ (eq. PRC, Fig. 12)."""

    direction: str | list[float] = Field(description="a variable name or a vector")
    amplitude: PositiveFloat | list[PositiveFloat] = Field(
        1.0, description="‖e‖ in the state's units (the paper: 1 mV along V); a list gives "
                         "one curve per value")
    points: int = Field(10_000, ge=16, description="phases θ_k = 2πk/points on the cycle")
    closeup: PrcWindow | None = None
    reference: Literal["theta", "computed"] = Field(
        "theta", description="subtract θ (eq. PRC) or the computed Θ(x^γ(θ)) (twice the work)")
    check_points: int = Field(64, ge=0, description="cycle points whose computed phase is "
                                                    "compared with θ (consistency check)")
    beta: float | None = Field(None, description="β for the 1 + β shown beside the box-counting "
                                                 "dimension (default: psc_result, else the "
                                                 "paper's value for the model)")
    psc_result: str | None = Field(None, description="a psc result file (.psc.h5) to take β from")

    @property
    def amplitudes(self) -> list[float]:
        return list(self.amplitude) if isinstance(self.amplitude, list) else [self.amplitude]

    @field_validator("amplitude")
    @classmethod
    def _some(cls, amp):
        if isinstance(amp, list) and not amp:
            raise ValueError("give at least one amplitude")
        return amp


class NetworkSpec(_Strict):
    """The network reliability experiment (Sec. V, Fig. 13, Appendix D) for one model."""

    neurons: PositiveInt = 100
    pulse_fractions: list[PositiveFloat] = Field(
        default_factory=lambda: [0.01, 0.05, 0.1, 0.15, 0.2, 0.5],
        min_length=1, description="pulse sizes ‖e‖ in units of the direction's range on the "
                                  "cycle (V_range)")
    noise: NonNegativeFloat = Field(1e-6, description="standard deviation of ξ_k in units of "
                                                      "V_range")
    direction: str | None = Field(None, description="the pulse's variable (default: the first)")
    thresholds: list[PositiveFloat] = Field(default_factory=lambda: [1e-5, 1e-4, 1e-3],
                                            min_length=1)
    repetitions: PositiveInt = Field(1, description="independent draws (seeds) of the network")
    phases: Literal["shared", "per_pulse"] = Field(
        "shared", description="one draw of the neurons' phases for every pulse size, or one "
                              "per pulse size")
    label: str | None = Field(None, description="column heading (default: the model name)")
    beta: float | None = Field(None, description="the model's β (default: the paper's value)")
    sort: Literal["beta", "config"] = "beta"


class PlotSpec(_Strict):
    isochrons: int = Field(5, ge=0, le=64)
    show_cycle: bool = True
    cmap: str = "hsv"
    title: str | None = None
    markers: list[float] = Field(default_factory=list)
    dpi: PositiveInt = 150


class ClusterSpec(_Strict):
    """A batch-system Dask cluster started through dask-jobqueue; other keys go to its class."""

    model_config = ConfigDict(extra="allow", frozen=True)
    kind: Literal["slurm", "pbs", "sge", "lsf"]
    jobs: PositiveInt = 1


class ExecutionSpec(_Strict):
    chunk_size: int = Field(0, ge=0, description="0 chooses automatically")
    workers: int = Field(0, ge=0, description="0 uses every core")
    progress: bool = True
    scheduler: str | None = Field(None, description="address of a running dask scheduler")
    cluster: ClusterSpec | None = None


class Config(_Strict):
    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$")
    description: str = ""
    seed: int = 0
    model: ModelSpec
    phase: PhaseSpec = PhaseSpec()
    grid: GridSpec | None = None
    psc: PscSpec | None = None
    study: StudySpec | None = None
    prc: PrcSpec | None = None
    network: NetworkSpec | None = None
    ftle: FtleSpec | None = None
    trajectories: TrajectorySpec | None = None
    cycle: CycleSpec = CycleSpec()
    check: CheckSpec = CheckSpec()
    plot: PlotSpec = PlotSpec()
    execution: ExecutionSpec = ExecutionSpec()
    profiles: dict[str, dict[str, Any]] = Field(default_factory=dict)


_SCHEMA_CLASSES = {name for name, obj in list(globals().items())
                   if isinstance(obj, type) and issubclass(obj, BaseModel)}


def _deep_merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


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
    data = raw
    profiles = raw.get("profiles") or {}
    for name in (profile.split("+") if profile else []):
        if name not in profiles:
            known = ", ".join(sorted(profiles)) or "none"
            raise ConfigError("profiles", f"no profile '{name}' (this config has: {known})",
                              path)
        data = _deep_merge(data, profiles[name])
    try:
        cfg = Config.model_validate(data)
    except ValidationError as err:
        raise _format_validation_error(err, path) from None
    _check_against_model(cfg, path)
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


def _check_against_model(cfg: Config, path: str) -> None:
    from .models import get_model
    from .models.user import USER_FIELDS, UserModelError, check_user_config, user_model

    if cfg.model.kind is not None:
        try:
            model = user_model(cfg.model)
        except UserModelError as exc:
            raise ConfigError(exc.field, exc.message, path) from None
    else:
        for name in USER_FIELDS:
            if getattr(cfg.model, name) is not None:
                raise ConfigError(f"model.{name}", "only a user-defined model has this field: "
                                  "add kind = \"ode\" or \"map\" to [model] to define one, or "
                                  "remove it to use the built-in model", path)
        try:
            model = get_model(cfg.model.name)
        except KeyError as exc:
            raise ConfigError("model.name", exc.args[0], path) from None
        unknown = sorted(set(cfg.model.parameters) - set(model.parameters))
        if unknown:
            raise ConfigError("model.parameters", f"unknown parameter {unknown[0]!r}; model "
                              f"'{model.name}' has {', '.join(model.parameters)}", path)
    allowed = ", ".join(model.variables)
    for field, var in (("phase.observable", cfg.phase.observable),
                       ("cycle.section_variable", cfg.cycle.section_variable)):
        if var is not None and var not in model.variables:
            raise ConfigError(field, f"unknown variable {var!r}; allowed: {allowed}", path)
    if cfg.cycle.start is not None and len(cfg.cycle.start) != model.dim:
        raise ConfigError("cycle.start", f"needs {model.dim} values ({allowed}), "
                          f"got {len(cfg.cycle.start)}", path)
    if model.kind == "map" and cfg.phase.horizon is not None and cfg.phase.horizon != int(
            cfg.phase.horizon):
        raise ConfigError("phase.horizon", "a map's horizon is a whole number of iterations",
                          path)
    if cfg.phase.adaptive and (model.kind != "ode" or (cfg.phase.window or model.window)
                               != "last_period"):
        raise ConfigError("phase.adaptive", "the adaptive horizon needs an ODE model and "
                          "window = \"last_period\"", path)
    if cfg.psc is not None:
        _check_psc(cfg, model, path)
    if cfg.prc is not None or cfg.network is not None:
        _check_prc_network(cfg, model, path)
    if cfg.ftle is not None and model.kind == "map" and cfg.ftle.horizon != int(
            cfg.ftle.horizon):
        raise ConfigError("ftle.horizon", "a map's horizon is a whole number of iterations",
                          path)
    if cfg.trajectories is not None:
        tr = cfg.trajectories
        for k, x in enumerate(tr.initial):
            if len(x) != model.dim:
                raise ConfigError(f"trajectories.initial.{k}", f"needs {model.dim} values "
                                  f"({allowed}), got {len(x)}", path)
        if tr.labels and len(tr.labels) != len(tr.initial):
            raise ConfigError("trajectories.labels", f"give one label per initial condition "
                              f"({len(tr.initial)}), not {len(tr.labels)}", path)
        if tr.variable is not None and tr.variable not in model.variables:
            raise ConfigError("trajectories.variable", f"unknown variable {tr.variable!r}; "
                              f"allowed: {allowed}", path)
    if cfg.grid is not None:
        _check_grid(cfg.grid, model, "grid", path)
    if cfg.study is not None:
        _check_study(cfg, model, path)
    if cfg.model.kind is not None:
        try:
            check_user_config(cfg, model)
        except UserModelError as exc:
            raise ConfigError(exc.field, exc.message, path) from None


def _check_segment(seg: SegmentSpec, model, field: str, path: str) -> None:
    allowed = ", ".join(model.variables)
    if seg.variable not in model.variables:
        raise ConfigError(f"{field}.variable", f"unknown variable {seg.variable!r}; allowed: "
                          f"{allowed}", path)
    for var in seg.fixed:
        if var not in model.variables:
            raise ConfigError(f"{field}.fixed.{var}", f"unknown variable {var!r}; allowed: "
                              f"{allowed}", path)
    missing = [v for v in model.variables if v != seg.variable and v not in seg.fixed]
    if missing:
        raise ConfigError(f"{field}.fixed", f"give a value for {', '.join(missing)}", path)


def _check_grid(grid: GridSpec, model, field: str, path: str) -> None:
    allowed = ", ".join(model.variables)
    for table in ("axes", "fixed"):
        for var in getattr(grid, table):
            if var not in model.variables:
                raise ConfigError(f"{field}.{table}.{var}", f"unknown variable {var!r}; "
                                  f"allowed: {allowed}", path)
    both = set(grid.axes) & set(grid.fixed)
    if both:
        raise ConfigError(f"{field}.fixed", f"{sorted(both)[0]!r} is also a varied axis", path)
    missing = [v for v in model.variables if v not in grid.axes and v not in grid.fixed]
    if missing:
        raise ConfigError(f"{field}.fixed", f"give a value for {', '.join(missing)} (every "
                          "variable is either a varied axis or fixed)", path)


def _check_psc(cfg: Config, model, path: str) -> None:
    ps = cfg.psc
    allowed = ", ".join(model.variables)
    if ps.segment is None:
        if cfg.study is None or cfg.study.kind != "segments":
            raise ConfigError("psc.segment", "required: give [psc.segment] (variable, start, "
                              "stop, num, fixed) or segment = \"auto\" with [psc.placement]",
                              path)
    elif ps.segment == "auto":
        if ps.placement is None:
            raise ConfigError("psc.placement", "segment = \"auto\" needs a [psc.placement] "
                              "table with a coarse 2-D [psc.placement.grid]", path)
    else:
        _check_segment(ps.segment, model, "psc.segment", path)
    if ps.placement is not None:
        pl = ps.placement
        _check_grid(pl.grid, model, "psc.placement.grid", path)
        if len(pl.grid.axes) != 2:
            raise ConfigError("psc.placement.grid.axes", "placement needs a 2-D grid (two "
                              "varied axes)", path)
        for var, axis in pl.grid.axes.items():
            if axis.num < 2:
                raise ConfigError(f"psc.placement.grid.axes.{var}.num", "a placement axis "
                                  "needs at least 2 points", path)
        if pl.variable is not None and pl.variable not in pl.grid.axes:
            raise ConfigError("psc.placement.variable", f"must be one of the grid's axes: "
                              f"{', '.join(pl.grid.axes)}", path)
    if isinstance(ps.direction, str):
        if ps.direction not in model.variables:
            raise ConfigError("psc.direction", f"unknown variable {ps.direction!r}; give one of "
                              f"{allowed} or a vector of {model.dim} numbers", path)
    else:
        if len(ps.direction) != model.dim:
            raise ConfigError("psc.direction", f"a vector needs {model.dim} components "
                              f"({allowed}), got {len(ps.direction)}", path)
        if not any(v != 0.0 for v in ps.direction):
            raise ConfigError("psc.direction", "the direction has zero length", path)


def _check_study(cfg: Config, model, path: str) -> None:
    from .analysis.study import nested_sizes_valid

    st = cfg.study
    if cfg.psc is None:
        raise ConfigError("study", "a study runs psc at several settings: add a [psc] table",
                          path)
    if st.kind == "horizon":
        h = st.horizons
        if len(h) < 2 or any(b <= a for a, b in zip(h, h[1:])):
            raise ConfigError("study.horizons", "give at least two increasing horizons, e.g. "
                              "[4000, 8000, 12000, 24000]", path)
        if model.kind == "map" and any(v != int(v) for v in h):
            raise ConfigError("study.horizons", "a map's horizons are whole numbers of "
                              "iterations", path)
    elif st.kind == "rtol":
        r = st.rtols
        if len(r) < 2 or any(b >= a for a, b in zip(r, r[1:])):
            raise ConfigError("study.rtols", "give at least two decreasing tolerances, e.g. "
                              "[1e-6, 1e-8, 1e-10]", path)
        if model.kind == "map":
            raise ConfigError("study.kind", "a map has no integration tolerance: use "
                              "\"horizon\", \"sample_size\" or \"segments\"", path)
    elif st.kind == "sample_size":
        why = nested_sizes_valid(st.sizes)
        if why:
            raise ConfigError("study.sizes", f"{why} (e.g. [1250, 2500, 5000, 10000])", path)
        if cfg.psc.segment == "auto":
            raise ConfigError("psc.segment", "a sample-size study needs a given segment, not "
                              "\"auto\"", path)
    else:
        if len(st.segments) + st.auto_segments < 2:
            raise ConfigError("study.segments", "give at least two segments, or auto_segments "
                              "with [psc.placement]", path)
        if st.auto_segments and cfg.psc.placement is None:
            raise ConfigError("study.auto_segments", "automatic segments need a "
                              "[psc.placement] table", path)
        for k, seg in enumerate(st.segments):
            _check_segment(seg, model, f"study.segments.{k}", path)


def _check_prc_network(cfg: Config, model, path: str) -> None:
    allowed = ", ".join(model.variables)
    if cfg.prc is not None:
        d = cfg.prc.direction
        if isinstance(d, str):
            if d not in model.variables:
                raise ConfigError("prc.direction", f"unknown variable {d!r}; give one of "
                                  f"{allowed} or a vector of {model.dim} numbers", path)
        elif len(d) != model.dim:
            raise ConfigError("prc.direction", f"a vector needs {model.dim} components "
                              f"({allowed}), got {len(d)}", path)
        elif not any(v != 0.0 for v in d):
            raise ConfigError("prc.direction", "the direction has zero length", path)
    if cfg.network is not None:
        d = cfg.network.direction
        if d is not None and d not in model.variables:
            raise ConfigError("network.direction", f"unknown variable {d!r}; allowed: "
                              f"{allowed}", path)


def resolved_json(cfg: Config) -> str:
    """The validated config with defaults filled in, as JSON (stored in result files).

    How the work is executed (cores, chunking, Dask) does not change the numbers, so the
    ``execution`` table is left out: a checkpoint made on a laptop resumes on a cluster.
    """
    return json.dumps(cfg.model_dump(mode="json", exclude={"profiles", "execution"}),
                      sort_keys=True)
