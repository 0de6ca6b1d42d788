"""Cross-field checks of a validated config and checks against its model (variables,
dimensions, parameters): what Pydantic alone cannot say."""

from __future__ import annotations

from .schema import Config, ConfigError, GridSpec, SegmentSpec


def check_against_model(cfg: Config, path: str) -> None:
    from ..models import get_model
    from ..models.user import USER_FIELDS, UserModelError, check_user_config, user_model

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
    var = cfg.cycle.section_variable
    if var is not None and var not in model.variables:
        raise ConfigError("cycle.section_variable", f"unknown variable {var!r}; allowed: "
                          f"{allowed}", path)
    _check_observable(cfg, model, path)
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
    if cfg.phase.gradient:
        _check_phase_gradient(cfg, model, path)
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
    if cfg.sweep is not None:
        _check_sweep(cfg, model, path)
    if cfg.model.kind is not None:
        try:
            check_user_config(cfg, model)
        except UserModelError as exc:
            raise ConfigError(exc.field, exc.message, path) from None
    _check_window(cfg, model, path)
    _check_plot(cfg, path)
    if cfg.ftle is not None and cfg.ftle.compare_phase is not None:
        _check_compare_phase(cfg.ftle.compare_phase, path)
    check_sizes(cfg, model, path)


def _check_window(cfg: Config, model, path: str) -> None:
    if model.kind != "map":
        return
    for field, value in (("phase.window", cfg.phase.window), ("model.window", cfg.model.window)):
        if value == "last_period":
            raise ConfigError(field, "the last-period window is meaningless for a map (a map "
                              "has no continuous period to average over: Θ is the average over "
                              "every iteration); allowed: \"full\", or leave it unset", path)


# Colormaps of matplotlib that need no look-up (the registry is checked for any other name).
_KNOWN_CMAPS = {"hsv", "twilight", "twilight_shifted", "viridis", "plasma", "inferno",
                "magma", "cividis", "gray", "grey", "jet", "turbo", "rainbow"}


def _check_plot(cfg: Config, path: str) -> None:
    name = cfg.plot.cmap
    if name in _KNOWN_CMAPS or (name.endswith("_r") and name[:-2] in _KNOWN_CMAPS):
        return
    import matplotlib  # the registry only: pyplot (and a GUI backend) is not imported

    names = set(matplotlib.colormaps)
    if name not in names:
        import difflib

        close = difflib.get_close_matches(name, sorted(names), n=3)
        hint = f"did you mean {', '.join(close)}? " if close else ""
        raise ConfigError("plot.cmap", f"unknown colormap {name!r}; {hint}allowed: any "
                          "matplotlib colormap name, e.g. hsv, twilight, viridis", path)


def _check_compare_phase(value: str, path: str) -> None:
    from pathlib import Path

    p = Path(value)
    if not value.strip() or p.suffix != ".h5":
        raise ConfigError("ftle.compare_phase", f"give the path of a phase result (a .h5 file "
                          f"written by `fractaliso phase`), not {value!r}", path)
    if p.is_dir():
        raise ConfigError("ftle.compare_phase", f"{value!r} is a folder; give the path of a "
                          "phase result (.h5) written by `fractaliso phase`", path)
    for parent in p.parents:
        if parent.exists() and not parent.is_dir():
            raise ConfigError("ftle.compare_phase", f"{str(parent)!r} is a file, so {value!r} "
                              "cannot exist; give the path of a phase result (.h5)", path)


def _bytes(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if n < 1000:
            return f"{n:.0f} {unit}"
        n /= 1000
    return f"{n:.0e} EB"


def _product(values) -> int:
    out = 1
    for v in values:
        out *= int(v)
    return out


def _grid_count(grid: GridSpec, model) -> tuple[str, int, str]:
    if grid.axes:
        return ("grid.axes", _product(a.num for a in grid.axes.values()),
                "the product of the axes' num")
    if grid.points is not None:
        return ("grid.points", len(grid.points), "the number of points")
    from .points import read_points

    return ("grid.points_file", len(read_points(grid, model.dim)), "the rows of the file")


def check_sizes(cfg: Config, model, path: str) -> None:
    """Refuse a run whose number of trajectories exceeds ``execution.max_points``, naming the
    field and the estimated memory of its inputs and results."""
    limit = cfg.execution.max_points
    per_point = 8 * model.dim + 48  # initial state, phase, status, counts, horizon
    counts: list[tuple[str, int, str]] = []
    if cfg.grid is not None:
        counts.append(_grid_count(cfg.grid, model))
    if cfg.psc is not None:
        ps = cfg.psc
        m = ps.epsilon.num if not isinstance(ps.epsilon, list) else len(ps.epsilon)
        if isinstance(ps.segment, SegmentSpec):
            counts.append(("psc.segment.num", ps.segment.num * (1 + 2 * m),
                           f"num x (1 + 2 x {m} epsilon)"))
        if ps.placement is not None:
            pl = ps.placement
            counts.append(("psc.placement.grid.axes",
                           _product(a.num for a in pl.grid.axes.values()),
                           "the product of the axes' num"))
            counts.append(("psc.placement.num", pl.num * (1 + 2 * m),
                           f"num x (1 + 2 x {m} epsilon)"))
        if cfg.study is not None:
            st = cfg.study
            for k, seg in enumerate(st.segments):
                counts.append((f"study.segments.{k}.num", seg.num * (1 + 2 * m),
                               f"num x (1 + 2 x {m} epsilon)"))
            if st.sizes:
                counts.append(("study.sizes", max(st.sizes) * (1 + 2 * m),
                               f"the largest size x (1 + 2 x {m} epsilon)"))
    if cfg.ftle is not None and cfg.grid is not None:
        field, n, _ = _grid_count(cfg.grid, model)
        counts.append((field, n * (model.dim + 1),
                       f"grid points x {model.dim + 1} (state and tangents)"))
    if cfg.phase.gradient and cfg.grid is not None:
        field, n, _ = _grid_count(cfg.grid, model)
        counts.append((field, n * (model.dim + 1) * (model.dim + 1),
                       f"grid points x {model.dim + 1} averages x {model.dim + 1} (state and "
                       "tangents) for phase.gradient"))
    if cfg.trajectories is not None:
        tr = cfg.trajectories
        counts.append(("trajectories.samples", tr.samples * len(tr.initial) * model.dim,
                       "samples x initial conditions x variables"))
    if cfg.prc is not None:
        pr = cfg.prc
        if pr.kind == "infinitesimal":
            counts.append(("prc.points", pr.points * (model.dim + 1) * (model.dim + 1),
                           f"points x {model.dim + 1} averages x {model.dim + 1} (state and "
                           "tangents)"))
        else:
            counts.append(("prc.points", pr.points * len(pr.amplitudes),
                           "points x amplitudes"))
        if pr.closeup is not None:
            counts.append(("prc.closeup.points", pr.closeup.points * len(pr.amplitudes),
                           "points x amplitudes"))
    if cfg.network is not None:
        nw = cfg.network
        counts.append(("network.neurons", nw.neurons * len(nw.pulse_fractions)
                       * nw.repetitions, "neurons x pulse_fractions x repetitions"))
    counts.append(("check.sample", cfg.check.sample, "the sample"))
    counts.append(("cycle.n_points", cfg.cycle.n_points * model.dim, "points x variables"))
    for field, n, what in counts:
        if n > limit:
            raise ConfigError(field, f"{n:.3g} trajectories ({what}; about "
                              f"{_bytes(float(n) * per_point)} of memory for their states and "
                              f"results) exceed [execution] max_points = {limit:.3g}; reduce "
                              "the size, or raise max_points in [execution] if the machine "
                              "has the memory", path)
    ps = cfg.psc
    if ps is not None and isinstance(ps.segment, SegmentSpec):
        draws = ps.bootstrap * ps.segment.num
        if draws > 50 * limit:
            raise ConfigError("psc.bootstrap", f"{ps.bootstrap} resamples of "
                              f"{ps.segment.num} points draw {draws:.2g} indices (about "
                              f"{_bytes(8.0 * draws)} of work); allowed: bootstrap x num up "
                              f"to {50 * limit:.2g} ([execution] max_points x 50)", path)


def _check_segment(seg: SegmentSpec, model, field: str, path: str) -> None:
    allowed = ", ".join(model.variables)
    if seg.variable not in model.variables:
        raise ConfigError(f"{field}.variable", f"unknown variable {seg.variable!r}; allowed: "
                          f"{allowed}", path)
    for var in seg.fixed:
        if var not in model.variables:
            raise ConfigError(f"{field}.fixed.{var}", f"unknown variable {var!r}; allowed: "
                              f"{allowed}", path)
    if seg.variable in seg.fixed:
        raise ConfigError(f"{field}.fixed.{seg.variable}", f"{seg.variable!r} is the segment's "
                          "own variable (it runs from start to stop): remove it from fixed, "
                          "which holds the other variables", path)
    missing = [v for v in model.variables if v != seg.variable and v not in seg.fixed]
    if missing:
        raise ConfigError(f"{field}.fixed", f"give a value for {', '.join(missing)}", path)


def _check_grid(grid: GridSpec, model, field: str, path: str) -> None:
    if not grid.axes:  # explicit points
        from .points import read_points

        read_points(grid, model.dim, field, path)
        return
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
    eps = ps.epsilons
    if isinstance(ps.fit_range, list) and not (
            min(eps) * (1 - 1e-9) <= ps.fit_range[0] and ps.fit_range[1] <= max(eps) * (1 + 1e-9)):
        raise ConfigError("psc.fit_range", f"[{ps.fit_range[0]:g}, {ps.fit_range[1]:g}] is not "
                          f"inside the epsilon range [{min(eps):g}, {max(eps):g}]; allowed: "
                          "\"auto\", \"small_epsilon\" or two increasing values within the "
                          "epsilon range", path)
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
    from ..analysis.study import nested_sizes_valid

    st = cfg.study
    if cfg.psc is None:
        raise ConfigError("study", "a study runs psc at several settings: add a [psc] table",
                          path)
    if st.reuse and st.kind != "sample_size":
        raise ConfigError("study.reuse", "only a sample_size study takes its phases from a psc "
                          "result", path)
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


def _check_sweep(cfg: Config, model, path: str) -> None:
    sw = cfg.sweep
    if sw.parameter not in model.parameters:
        raise ConfigError("sweep.parameter", f"unknown parameter {sw.parameter!r}; model "
                          f"'{model.name}' has {', '.join(model.parameters) or 'none'}", path)
    if sw.parameter in cfg.model.parameters and cfg.model.kind is None:
        raise ConfigError("sweep.parameter", f"{sw.parameter!r} is also set in "
                          "model.parameters: the sweep gives its values", path)
    needs = {"phase": ("grid", cfg.grid), "psc": ("psc", cfg.psc)}.get(sw.of)
    if needs is not None and needs[1] is None:
        raise ConfigError("sweep.of", f"a sweep of {sw.of} needs a [{needs[0]}] table", path)
    if sw.of == "psc" and not isinstance(cfg.psc.segment, SegmentSpec):
        raise ConfigError("psc.segment", "a sweep of psc needs one set A given as a segment",
                          path)


def _check_prc_network(cfg: Config, model, path: str) -> None:
    allowed = ", ".join(model.variables)
    if cfg.prc is not None and cfg.prc.kind == "infinitesimal":
        _check_iprc(cfg, model, path)
    elif cfg.prc is not None:
        if cfg.prc.direction is None:
            raise ConfigError("prc.direction", "the finite PRC (prc.kind = \"finite\") needs "
                              f"the pulse's direction: a variable ({allowed}) or a vector of "
                              f"{model.dim} numbers", path)
        _check_direction(cfg.prc.direction, model, path)
    if cfg.network is not None:
        d = cfg.network.direction
        if d is not None and d not in model.variables:
            raise ConfigError("network.direction", f"unknown variable {d!r}; allowed: "
                              f"{allowed}", path)


def _check_direction(d, model, path: str) -> None:
    """prc.direction: a variable of the model or a non-zero vector of its dimension."""
    allowed = ", ".join(model.variables)
    if isinstance(d, str):
        if d not in model.variables:
            raise ConfigError("prc.direction", f"unknown variable {d!r}; give one of "
                              f"{allowed} or a vector of {model.dim} numbers", path)
    elif len(d) != model.dim:
        raise ConfigError("prc.direction", f"a vector needs {model.dim} components "
                          f"({allowed}), got {len(d)}", path)
    elif not any(v != 0.0 for v in d):
        raise ConfigError("prc.direction", "the direction has zero length", path)


def cycle_start_point(cfg: Config, model) -> list[float] | None:
    """Where the cycle search starts: cycle.start, a user-defined model's start, or the
    model's reference point; None if it has none."""
    if cfg.cycle.start is not None:
        return list(cfg.cycle.start)
    if getattr(model, "start", None) is not None:  # a user-defined model's start
        return list(model.start)
    return list(model.reference.point) if model.reference is not None else None


def has_cycle_start(cfg: Config, model) -> bool:
    """Whether the cycle search has a place to start (:func:`cycle_start_point`)."""
    return cycle_start_point(cfg, model) is not None


def _require_differentiable_observable(cfg: Config, model, what: str, hint: str,
                                       path: str) -> None:
    """``what`` differentiates the Fourier average of g through the variational system, which
    needs the derivatives of an expression g (phase.observable, or model.observable) to
    compile."""
    from ..models.observable import configured_observable, derivative_parts
    from ..models.user import UserModelError

    field = "phase.observable" if cfg.phase.observable is not None else "model.observable"
    observable = configured_observable(model, cfg.phase.observable)
    if observable.is_variable:
        return
    try:
        derivative_parts(model, observable.spec, field)
    except UserModelError as exc:
        raise ConfigError(exc.field, f"{what} differentiates the Fourier average of g through "
                          f"the variational system, and {exc.message}: give g as a state "
                          f"variable ({', '.join(model.variables)}) or a differentiable "
                          f"expression{hint}", path) from None


def _check_iprc(cfg: Config, model, path: str) -> None:
    """kind = "infinitesimal": an ODE with a cycle to start from, g differentiable, no
    close-up."""
    if model.kind != "ode":
        raise ConfigError("prc.kind", f"the infinitesimal PRC ∇Θ is for ODEs; model "
                          f"'{model.name}' is a map: use kind = \"finite\" (the default)",
                          path)
    if not has_cycle_start(cfg, model):
        raise ConfigError("cycle.start", f"the infinitesimal PRC needs the limit cycle, and "
                          f"model '{model.name}' has no point on or near a cycle to start the "
                          "cycle search from: give cycle.start (one value per variable: "
                          f"{', '.join(model.variables)})", path)
    _require_differentiable_observable(cfg, model, "the infinitesimal PRC", "", path)
    if cfg.prc.closeup is not None:
        raise ConfigError("prc.closeup", "only the finite PRC has a close-up; remove it "
                          "(or use kind = \"finite\")", path)
    if cfg.prc.direction is not None:  # the finite PRC's approach to Z · ê
        _check_direction(cfg.prc.direction, model, path)
        if len(cfg.prc.amplitudes) < 2:
            raise ConfigError("prc.amplitude", "with a direction, the infinitesimal PRC is "
                              "compared with the finite PRC Z_e/|e| at each amplitude, and "
                              "the order of the approach needs at least two: give a list, "
                              "e.g. [1e-4, 1e-3, 1e-2] (or remove prc.direction)", path)


def _check_phase_gradient(cfg: Config, model, path: str) -> None:
    """phase.gradient: an ODE, g differentiable, the fixed horizon."""
    if model.kind != "ode":
        raise ConfigError("phase.gradient", f"the phase gradient ∇Θ integrates the variational "
                          f"system of an ODE; model '{model.name}' is a map: set gradient = "
                          "false (allowed: true for ODE models only)", path)
    _require_differentiable_observable(cfg, model, "phase.gradient = true",
                                       ", or set gradient = false", path)
    if cfg.phase.adaptive:
        raise ConfigError("phase.gradient", "the phase gradient averages over one fixed "
                          "horizon for every point, and phase.adaptive = true stops each "
                          "trajectory at its own: set adaptive = false (with the horizon "
                          "wanted in phase.horizon) or gradient = false", path)
    if cfg.sweep is not None and cfg.sweep.of == "phase":
        raise ConfigError("phase.gradient", "a sweep of phase keeps Θ only, so the gradient "
                          "would be computed and dropped: set gradient = false (allowed: true "
                          "for `fractaliso phase` runs)", path)


def _check_observable(cfg: Config, model, path: str) -> None:
    """phase.observable (or a user model's model.observable): a variable or an expression
    that parses, checks and, if complex, splits into real and imaginary parts."""
    from ..models.observable import configured_observable
    from ..models.user import UserModelError

    try:
        configured_observable(model, cfg.phase.observable)
    except UserModelError as exc:
        raise ConfigError(exc.field, f"{exc.message} (an observable is a variable of the model "
                          f"({', '.join(model.variables)}), an expression of its variables "
                          "and parameters such as \"exp(2j*pi*y)\", or a pair [\"real part\", "
                          "\"imaginary part\"])", path) from None
