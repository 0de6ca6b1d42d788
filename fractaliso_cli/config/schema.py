"""Experiment configs: the Pydantic schemas (every table of a config) and ConfigError.

Every problem is reported as :class:`ConfigError` naming the field and the allowed values.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    NonNegativeFloat,
    PositiveFloat,
    field_validator,
    model_validator,
)

from ..integrate.tableaus import METHODS

ObservablePair = Annotated[list[str], Field(min_length=2, max_length=2)]
"""An observable as [real part, imaginary part]."""

Method = Literal[METHODS]
"""A Runge–Kutta method: one of the tableaus of integrate/tableaus.py."""
METHOD_HELP = ("the embedded Runge–Kutta pair: \"RK45\" (Dormand–Prince 5(4), MATLAB's ode45, "
               "the paper's), \"DOP853\" (Hairer's 8(5,3)) or \"Tsit5\" (Tsitouras 5(4))")

class ConfigError(ValueError):
    """A config problem: ``field`` the dotted path of the offending entry, ``message`` what is
    wrong with it, ``path`` where the config came from (a file, or a description of it)."""

    def __init__(self, field: str, message: str, path: str | None = None):
        self.field, self.message, self.path = field, message, path
        where = f" in {path}" if path else ""
        super().__init__(f"config error{where}: field '{field}': {message}")

    def located(self, path: str | None) -> ConfigError:
        """The same problem in the config at ``path``."""
        return ConfigError(self.field, self.message, path)


# Bounds on sizes (a typo such as num = 10000000000 is refused at load time, not by a
# MemoryError after the integration started); the number of trajectories a run integrates is
# bounded by [execution] max_points (config/checks.py: check_sizes).
MAX_STEPS = 10**12
MAX_EPSILONS = 1000
MAX_BOOTSTRAP = 100_000
MAX_DPI = 1200
MAX_NAME = 100
DEFAULT_MAX_POINTS = 100_000_000


class _Strict(BaseModel):
    """Unknown fields are refused; numbers are not coerced ("20" and true are not numbers);
    every float is finite unless its field says that infinity means "no limit"."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


class ModelSpec(_Strict):
    """A built-in model by ``name`` (``parameters`` override its defaults), or, with ``kind``,
    a user-defined model whose ``parameters`` are its own (fractaliso_cli/models/user.py)."""

    name: str = Field(description="a registered model (see `fractaliso models`), or the name "
                                  "of a user-defined model")
    parameters: dict[str, float] = Field(default_factory=dict)
    # User-defined models only; defaults are documented in models/user/.
    kind: Literal["ode", "map"] | None = None
    title: str | None = None
    variables: list[str] | None = None
    equations: dict[str, str | float] | None = None
    auxiliary: dict[str, str | float] | None = None
    moduli: dict[str, PositiveFloat] | None = None
    observable: str | ObservablePair | None = None
    omega0: PositiveFloat | None = None
    horizon: PositiveFloat | None = None
    rtol: PositiveFloat | None = None
    atol: PositiveFloat | None = None
    window: Literal["full", "last_period"] | None = None
    start: list[float] | None = None
    domain_radius: PositiveFloat | None = Field(None, allow_inf_nan=True,
                                                description="inf: never escape")


class PhaseSpec(_Strict):
    """How Θ is computed; unset fields take the model's paper defaults."""

    observable: str | ObservablePair | None = Field(
        None, description="g of the Fourier average: a state variable (\"y\"), an expression "
        "of the variables and parameters, complex allowed (\"exp(2j*pi*y)\"), or a pair "
        "[\"real part\", \"imaginary part\"]; unset: the model's (the paper's table of "
        "simulation parameters)")
    omega0: Literal["paper", "computed"] | PositiveFloat = "paper"
    horizon: PositiveFloat | None = None
    window: Literal["full", "last_period"] | None = None
    method: Method = Field("DOP853", description=METHOD_HELP)
    rtol: PositiveFloat | None = None
    atol: PositiveFloat | None = None
    max_steps: int = Field(50_000_000, ge=1, le=MAX_STEPS)
    first_step: NonNegativeFloat = 0.0
    max_step: PositiveFloat | None = Field(None, allow_inf_nan=True, description="inf: no limit")
    domain_radius: PositiveFloat | None = Field(None, allow_inf_nan=True,
                                                description="inf: never escape")
    adaptive: bool = Field(False, description="last-period window only: stop each trajectory "
                                              "once its per-period phase has settled; horizon "
                                              "is then the maximum T_max")
    settle_tol: PositiveFloat = 1e-8
    settle_periods: int = Field(2, ge=1, le=10_000)
    min_horizon: NonNegativeFloat = 0.0
    gradient: bool = Field(False, description="`fractaliso phase` on an ODE: also ∇Θ at every "
                           "grid point, Im(∇A / A) from the Fourier averages of the variational "
                           "system over the same fixed horizon and window (g a state variable or "
                           "a differentiable expression; not with adaptive)")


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
    num: int = Field(ge=2, description="points along the axis (at least 2)")

    _increasing = field_validator("stop")(classmethod(_stop_after_start))


class GridSpec(_Strict):
    """The initial conditions: a uniform 1-D line or 2-D cross-section (varied ``axes`` by
    variable, the others ``fixed``), or explicit states (``points`` in the config, or
    ``points_file``: a .npy or .csv file of one state per row)."""

    axes: dict[str, Axis] = Field(default_factory=dict)
    fixed: dict[str, float] = Field(default_factory=dict)
    points: list[list[float]] | None = Field(
        None, description="explicit initial states, one list of every variable per point")
    points_file: str | None = Field(
        None, description="a .npy or .csv file of initial states, one per row (relative "
                          "paths: from the current folder)")

    @field_validator("axes")
    @classmethod
    def _one_or_two(cls, axes):
        if len(axes) > 2:
            raise ValueError(f"give 1 or 2 varied axes, not {len(axes)}")
        return axes

    @model_validator(mode="after")
    def _one_kind(self):
        given = [k for k, v in (("axes", self.axes), ("points", self.points),
                                ("points_file", self.points_file)) if v]
        if len(given) != 1:
            raise ValueError("give exactly one of axes (a line or a cross-section), points or "
                             f"points_file, not {' and '.join(given) or 'none'}")
        if given[0] != "axes" and self.fixed:
            raise ValueError("explicit points give every variable: leave out fixed")
        return self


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
    num: int = Field(ge=4, le=MAX_EPSILONS)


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
    fit_range: Literal["auto", "small_epsilon"] | list[PositiveFloat] = Field(
        "auto", description="`auto`: the largest linear region (the longest run of ε whose "
        "local slope of ln⟨f⟩ stays within fit_tolerance); `small_epsilon`: the run that "
        "reaches the smallest resolved ε (at least 3 values) with its local slope within "
        "fit_tolerance, for β as the limit ε → 0 (Sec. IV); or [ε_min, ε_max]")
    fit_tolerance: PositiveFloat = Field(0.15, description="max spread of the local slope "
                                                           "within the automatic fit range")
    bootstrap: int = Field(200, ge=0, le=MAX_BOOTSTRAP,
                           description="bootstrap resamples of the sample points")
    reference: float | Literal["paper"] | None = Field(
        None, description="the paper's beta, shown beside ours: \"paper\" (its value for this "
                          "model, from fractaliso_cli/paper.py) or a number")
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
            if len(eps) > MAX_EPSILONS:
                raise ValueError(f"give at most {MAX_EPSILONS} values of epsilon, not "
                                 f"{len(eps)}")
            if len(set(eps)) != len(eps):
                raise ValueError("epsilon values must be distinct")
        elif not eps.stop > eps.start:
            raise ValueError("epsilon.stop must be greater than epsilon.start")
        return eps

    @field_validator("fit_range")
    @classmethod
    def _fit_pair(cls, fr):
        if isinstance(fr, list) and (len(fr) != 2 or not fr[1] > fr[0]):
            raise ValueError("fit_range is \"auto\", \"small_epsilon\" or [epsilon_min, "
                             "epsilon_max] increasing")
        return fr

    @property
    def epsilons(self) -> list[float]:
        import numpy as np

        if isinstance(self.epsilon, list):
            return sorted(self.epsilon)
        return list(np.geomspace(self.epsilon.start, self.epsilon.stop, self.epsilon.num))


class StudySpec(_Strict):
    """β at several settings: ``horizon`` (T continued from stored end states),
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
    reuse: str | None = Field(None, description="`sample_size`: a psc result (.psc.h5) whose "
                                                "phases the levels take instead of integrating "
                                                "them, when its model, phase settings, ε, "
                                                "direction and set A are the study's; a "
                                                "relative path is looked for in --out first, "
                                                "then beside the config")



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
    samples: int = Field(4000, ge=2, le=10_000_000)
    variable: str | None = None


class CycleSpec(_Strict):
    """Settings of the limit-cycle search (``fractaliso cycle``, and ``omega0 = "computed"``)."""

    start: list[float] | None = None
    transient_periods: PositiveFloat = 100.0
    returns: int = Field(5, ge=1, le=10_000)
    method: Method = Field("DOP853", description=METHOD_HELP)
    rtol: PositiveFloat = 1e-11
    atol: PositiveFloat = 1e-12
    n_points: int = Field(1000, ge=1, le=10_000_000)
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
    """Finite phase response curve Z_e(θ) = Θ(x^γ(θ) + e) − θ (eq. PRC, Fig. 12), or the
    infinitesimal one Z(θ) = ∇Θ(x^γ(θ)) (``kind = "infinitesimal"``)."""

    kind: Literal["finite", "infinitesimal"] = Field(
        "finite", description="`finite`: Z_e(θ) for the pulses e = amplitude × direction; "
                              "`infinitesimal`: ∇Θ on the cycle by the adjoint equation and by "
                              "the gradient of the Fourier average (ODEs)")
    direction: str | list[float] | None = Field(
        None, description="a variable name or a vector (the finite PRC needs it; with "
                          "`infinitesimal`, the finite PRC Z_e/|e| at each amplitude is "
                          "compared with Z · ê)")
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
                                                 "dimension (default: from psc_result)")
    psc_result: str | None = Field(None, description="a psc result file (.psc.h5) to take β "
                                                     "from, looked for in --out first; a "
                                                     "missing one is an error")

    @property
    def amplitudes(self) -> list[float]:
        return list(self.amplitude) if isinstance(self.amplitude, list) else [self.amplitude]

    @field_validator("amplitude")
    @classmethod
    def _some(cls, amp):
        if isinstance(amp, list) and not amp:
            raise ValueError("give at least one amplitude")
        return amp


class IsostableSpec(_Strict):
    """The slowest isostable coordinate ψ on cfg.grid (`fractaliso isostable`; ODEs and
    two-dimensional maps with an invariant circle)."""

    points: int = Field(1024, ge=64, le=1_000_000, description="cycle points carrying the left "
                        "Floquet vector w(θ) and γ(θ) (interpolated between them)")
    distance: PositiveFloat | Literal["auto"] = Field(
        "auto", description="each point is followed until |P| = |w · (x − γ)|, its distance "
                            "from the cycle in ψ's units, is below this; auto: (cycle.rtol / "
                            "r)^(1/3), where the bias left by the extrapolation and the "
                            "amplified integration error are of one size (a map's circle: the "
                            "square root of its error, where the first-order bias and the "
                            "amplified error are)")


class NetworkSpec(_Strict):
    """The network reliability experiment (Sec. V, Fig. 13, Appendix D) for one model."""

    neurons: int = Field(100, ge=1, le=10_000_000)
    pulse_fractions: list[PositiveFloat] = Field(
        default_factory=lambda: [0.01, 0.05, 0.1, 0.15, 0.2, 0.5],
        min_length=1, description="pulse sizes ‖e‖ in units of the direction's range on the "
                                  "cycle (V_range)")
    noise: NonNegativeFloat = Field(1e-6, description="standard deviation of ξ_k in units of "
                                                      "V_range")
    direction: str | None = Field(None, description="the pulse's variable (default: the first)")
    thresholds: list[PositiveFloat] = Field(default_factory=lambda: [1e-5, 1e-4, 1e-3],
                                            min_length=1)
    repetitions: int = Field(1, ge=1, le=100_000,
                             description="independent draws (seeds) of the network")
    phases: Literal["shared", "per_pulse"] = Field(
        "shared", description="one draw of the neurons' phases for every pulse size, or one "
                              "per pulse size")
    label: str | None = Field(None, description="column heading (default: the model name)")
    beta: float | None = Field(None, description="the model's β (default: the paper's value)")
    sort: Literal["beta", "config"] = "beta"


class CloseupRegion(_Strict):
    """A region of a 2-D phase portrait drawn as a rectangle (the window of a close-up): ``x``
    on the horizontal axis (the grid's first axis), ``y`` on the vertical one."""

    x: list[float] = Field(min_length=2, max_length=2, description="[low, high]")
    y: list[float] = Field(min_length=2, max_length=2, description="[low, high]")
    label: str = ""

    @field_validator("x", "y")
    @classmethod
    def _ordered(cls, v):
        if not v[0] < v[1]:
            raise ValueError(f"give [low, high] with low < high, not {list(v)}")
        return v


class PlotSpec(_Strict):
    isochrons: int = Field(5, ge=0, le=64)
    show_cycle: bool = True
    cmap: str = "hsv"
    title: str | None = None
    markers: list[float] = Field(default_factory=list)
    closeups: list[CloseupRegion] = Field(
        default_factory=list, description="regions to mark with a rectangle on a 2-D phase "
                                          "portrait, e.g. the window of a close-up config")
    dpi: int = Field(150, ge=10, le=MAX_DPI)


class ClusterSpec(_Strict):
    """A batch-system Dask cluster started through dask-jobqueue; other keys go to its class."""

    model_config = ConfigDict(extra="allow", frozen=True)
    kind: Literal["slurm", "pbs", "sge", "lsf"]
    jobs: int = Field(1, ge=1, le=100_000)


class ExecutionSpec(_Strict):
    chunk_size: int = Field(0, ge=0, le=100_000_000, description="trajectories per chunk; 0 "
                            "sizes chunks by time (chunk_seconds)")
    chunk_seconds: float = Field(20.0, ge=0.5, le=3600.0, description="with chunk_size = 0: "
                                 "the wall time one chunk should take (the first chunks are "
                                 "small, later ones sized from the measured rate), so that an "
                                 "interrupt loses at most about this much work")
    workers: int = Field(0, ge=0, le=100_000, description="0 uses every core")
    max_points: int = Field(DEFAULT_MAX_POINTS, ge=1, description="the most trajectories one "
                            "run may integrate (a bound against typos in sizes); raise it for "
                            "a larger run")
    progress: bool = True
    scheduler: str | None = Field(None, description="address of a running dask scheduler")
    cluster: ClusterSpec | None = None
    lanes: Literal["auto", 1, 4, 8, 16] = Field(
        "auto", description="trajectories advanced in lockstep per vector register by the "
                            "phase kernels (ODEs with a fixed or adaptive horizon, maps; any "
                            "observable), the FTLE and trajectory-sampling kernels (1: one at "
                            "a time; the numbers are the same for every count); auto: 8 "
                            "with AVX2 or AVX-512 (the fastest measured, 16 aside), else 4; "
                            "16 runs the phase 1.1-1.4x faster per core but compiles each "
                            "kernel module about twice as slowly: for long runs")


class SweepSpec(_Strict):
    """A parameter sweep (`fractaliso sweep`): the command ``of`` at every value of one model
    parameter, given as ``values`` or as ``start``/``stop``/``num`` (evenly spaced)."""

    of: Literal["cycle", "phase", "psc"] = Field(description="the command swept")
    parameter: str = Field(description="the model parameter varied")
    values: list[float] | None = Field(None, description="the values, in order")
    start: float | None = None
    stop: float | None = None
    num: int | None = Field(None, ge=2, le=100_000)

    @model_validator(mode="after")
    def _values_or_range(self):
        ranged = (self.start, self.stop, self.num)
        if (self.values is None) == all(v is None for v in ranged):
            raise ValueError("give values, or start, stop and num")
        if self.values is None and any(v is None for v in ranged):
            raise ValueError("a range needs start, stop and num")
        if self.values is not None and not 1 <= len(self.values) <= 100_000:
            raise ValueError("give between 1 and 100000 values")
        return self

    @property
    def grid(self) -> list[float]:
        if self.values is not None:
            return list(self.values)
        return [self.start + (self.stop - self.start) * k / (self.num - 1)
                for k in range(self.num)]


class Config(_Strict):
    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$", min_length=1, max_length=MAX_NAME)
    description: str = Field("", max_length=10_000)
    seed: int = Field(0, ge=0, le=2**63 - 1)
    model: ModelSpec
    phase: PhaseSpec = PhaseSpec()
    grid: GridSpec | None = None
    psc: PscSpec | None = None
    study: StudySpec | None = None
    prc: PrcSpec | None = None
    isostable: IsostableSpec | None = None
    network: NetworkSpec | None = None
    ftle: FtleSpec | None = None
    trajectories: TrajectorySpec | None = None
    sweep: SweepSpec | None = None
    cycle: CycleSpec = CycleSpec()
    check: CheckSpec = CheckSpec()
    plot: PlotSpec = PlotSpec()
    execution: ExecutionSpec = ExecutionSpec()
    profiles: dict[str, dict[str, Any]] = Field(default_factory=dict)

    @model_validator(mode="before")
    @classmethod
    def _paper_reference(cls, data):
        """``psc.reference = "paper"``: the paper's β of the config's model (paper.py)."""
        psc = data.get("psc") if isinstance(data, dict) else None
        if isinstance(psc, dict) and psc.get("reference") == "paper":
            from ..paper import BETA

            name = (data.get("model") or {}).get("name")
            if name not in BETA:
                raise ValueError(f"psc.reference = \"paper\": the paper gives no beta for "
                                 f"model {name!r} (it does for {', '.join(BETA)})")
            data = {**data, "psc": {**psc, "reference": BETA[name]}}
        return data


_SCHEMA_CLASSES = {name for name, obj in list(globals().items())
                   if isinstance(obj, type) and issubclass(obj, BaseModel)}
