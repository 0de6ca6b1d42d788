"""The config reference (docs/config.md), generated from the schema: every table and field
with its type, default and meaning (the field's description, else its trailing comment in
schema.py).  ``fractaliso schema --markdown`` prints it; a test keeps docs/config.md current.
"""

from __future__ import annotations

import inspect
import io
import tokenize
import types
import typing
from pathlib import Path

from pydantic import BaseModel
from pydantic_core import PydanticUndefined

from . import schema
from .schema import Config

# Tables of a config: the field of Config (or of a table) that holds them, in reading order.
_HEADER = """# Config reference

Generated from the schema (`fractaliso schema --markdown`); `fractaliso schema` prints the
JSON Schema for editors.  A config is TOML (or YAML with the same structure).  Unset fields take
the default shown; "model" means the model's own (paper) default.  Profiles (`[profiles.NAME]`,
e.g. `quick`, `paper`) are tables of the same fields merged over the config (a table merges
key by key, anything else replaces) when the command is given `--profile NAME` or `--quick`.
"""


# What a field means where the schema gives no description (the schema's own wins).
MEANINGS = {
    "Config": {
        "name": "file stem of the results (`<name>.h5`, `<name>.png`, ...)",
        "description": "one line shown in reports", "seed": "seed of every random draw",
        "model": "the system", "phase": "how Θ is computed", "grid": "initial conditions "
        "of `phase` and `ftle`", "psc": "the phase sensitivity coefficient (`psc`, `study`)",
        "study": "β at several settings (`study`)", "prc": "finite or infinitesimal PRC (`prc`)",
        "network": "network reliability (`network`)", "ftle": "finite-time Lyapunov "
        "exponents (`ftle`)", "trajectories": "a few trajectories (`trajectories`)",
        "cycle": "the search for the limit cycle / invariant circle", "check": "convergence "
        "check of the phases", "plot": "figure options", "execution": "cores, chunks, Dask "
        "(never changes a number)", "profiles": "named tables merged over the config "
        "(`--profile NAME`; `--quick` is `quick`)"},
    "ModelSpec": {
        "parameters": "parameter values (built-in: overrides of the paper's)",
        "kind": "a user-defined model: `ode` (x' = f(x)) or `map` (x_{t+1} = f(x_t))",
        "title": "display name", "variables": "state variable names, in order",
        "equations": "one expression per variable: x' (ode) or the next value (map)",
        "auxiliary": "named sub-expressions the equations may use",
        "moduli": "variables taken modulo a period after each map step",
        "observable": "g: a variable name (default: the first), or an expression or a "
                      "[real, imaginary] pair as for phase.observable",
        "omega0": "the cycle's angular frequency if known (else computed)",
        "horizon": "default T", "rtol": "default relative tolerance",
        "atol": "default absolute tolerance", "window": "default Fourier window",
        "start": "a point in the basin of the cycle (for the cycle search)"},
    "PhaseSpec": {
        "observable": "g: the variable whose Fourier average gives Θ",
        "omega0": "`paper`, `computed` (from the cycle) or a number",
        "horizon": "T: the averaging horizon (iterations for maps)",
        "window": "`full`: average over [0, T]; `last_period`: over [T − T0, T] (Appendix C)",
        "method": "`RK45` (ode45, the paper's), `DOP853` or `Tsit5`",
        "rtol": "relative tolerance",
        "atol": "absolute tolerance (the paper: pure relative control)",
        "max_steps": "steps per trajectory before status max_steps",
        "first_step": "0: Hairer's heuristic", "settle_tol": "rad per period: settled",
        "settle_periods": "consecutive settled periods needed",
        "min_horizon": "never stop before this T"},
    "GridSpec": {"axes": "one or two varied variables", "fixed": "values of the others"},
    "Axis": {"start": "first value", "stop": "last value (> start)"},
    "SegmentSpec": {"variable": "the varied variable", "start": "first point",
                    "stop": "last point", "fixed": "values of the other variables"},
    "EpsilonRange": {"start": "smallest ε", "stop": "largest ε", "num": "values, log-spaced"},
    "PscSpec": {"placement": "automatic placement of A (with `segment = \"auto\"`)",
                "epsilon": "ε values: a list or a log-spaced range",
                "delta_theta": "δθ of the second estimator (fraction of jumps above it)",
                "fit_range": "`auto` (largest linear region), `small_epsilon` (the flat run "
                             "reaching the smallest resolved ε: β as ε → 0) or [ε_min, ε_max]"},
    "PlacementSpec": {"grid": "the coarse 2-D grid", "delta_theta": "rad: a jump between "
                      "neighbours marks the phaseless set"},
    "StudySpec": {"kind": "what varies: `horizon`, `rtol`, `sample_size` or `segments`",
                  "horizons": "T of each level (`horizon`)", "rtols": "rtol of each level",
                  "sizes": "n_pt of each level, increasing; the largest (the grid "
                           "linspace(start, stop, n) of A) a multiple of each",
                  "segments": "the sets A (`segments`)"},
    "PrcWindow": {"start": "first phase (rad)", "stop": "last phase (rad)",
                  "points": "phases in the window"},
    "PrcSpec": {"closeup": "a window of phases drawn at a higher resolution (Fig. 12(b); "
                           "finite PRC only)"},
    "NetworkSpec": {"neurons": "neurons per network", "thresholds": "Δθ thresholds of the "
                    "fractions (Fig. 13(b))", "sort": "order of the neurons in the figure"},
    "FtleSpec": {"horizon": "T of the exponent", "rtol": "relative tolerance (default: "
                 "the phase's)"},
    "TrajectorySpec": {"initial": "initial conditions, one list per trajectory",
                       "labels": "one per trajectory", "t_end": "end time",
                       "samples": "stored points per trajectory",
                       "variable": "the variable drawn against time"},
    "CycleSpec": {"start": "where the search starts (default: the model's reference)",
                  "transient_periods": "periods integrated before measuring",
                  "returns": "Poincaré returns averaged", "method": "integrator",
                  "rtol": "relative tolerance", "atol": "absolute tolerance",
                  "n_points": "points on the cycle, equally spaced in phase",
                  "section_variable": "variable of the Poincaré section"},
    "PlotSpec": {"isochrons": "equally spaced isochrons drawn", "show_cycle": "draw the "
                 "cycle", "cmap": "a matplotlib colormap (cyclic: `hsv`, `twilight`)",
                 "title": "figure title", "markers": "points to mark", "dpi": "resolution"},
    "ExecutionSpec": {"progress": "show progress on long runs",
                      "cluster": "start a batch-system Dask cluster (dask-jobqueue)"},
    "ClusterSpec": {"kind": "`slurm`, `pbs`, `sge` or `lsf`", "jobs": "batch jobs"},
}


def _comments() -> dict[tuple[str, str], str]:
    """(class, field) → the comment at the end of the field's line in schema.py."""
    source = Path(inspect.getsourcefile(schema)).read_text()
    comments, lines = {}, source.splitlines()
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            comments[tok.start[0]] = tok.string.lstrip("# ").strip()
    out, cls = {}, None
    for number, line in enumerate(lines, 1):
        stripped = line.strip()
        if line.startswith("class "):
            cls = line.split()[1].split("(")[0].rstrip(":")
        elif cls and line.startswith("    ") and not line.startswith("     ") \
                and ":" in stripped and not stripped.startswith(("#", "def ", "@", '"')):
            name = stripped.split(":")[0].strip()
            if name.isidentifier() and number in comments:
                out[(cls, name)] = comments[number]
    return out


def _type(annotation) -> str:
    origin = typing.get_origin(annotation)
    if origin is typing.Literal:
        return " \\| ".join(f'`"{a}"`' if isinstance(a, str) else f"`{a}`"
                            for a in typing.get_args(annotation))
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        return " \\| ".join(_type(a) for a in args)
    if origin is typing.Annotated:
        return _type(typing.get_args(annotation)[0])
    if origin in (list, tuple):
        args = typing.get_args(annotation)
        return f"list of {_type(args[0])}" if args else "list"
    if origin is dict:
        key, value = typing.get_args(annotation)
        return f"table of {_type(value)}"
    if inspect.isclass(annotation) and issubclass(annotation, BaseModel):
        return f"table `{annotation.__name__}`"
    return getattr(annotation, "__name__", str(annotation)).replace("NoneType", "none")


def _default(field) -> str:
    if field.default_factory is not None:
        value = field.default_factory()
        return "`{}`" if value == {} else "`[]`" if value == [] else f"`{value!r}`"
    if field.default is PydanticUndefined:
        return "required"
    if field.default is None:
        return "model / unset"
    if isinstance(field.default, BaseModel):
        return "its defaults"
    return f"`{field.default!r}`"


def _tables(cls, prefix: str, seen: set) -> list[tuple[str, type]]:
    """(dotted table name, class) for cls and every table below it, depth first."""
    out = [(prefix, cls)]
    for name, field in cls.model_fields.items():
        for sub in _models_in(field.annotation):
            key = f"{prefix}.{name}" if prefix else name
            if dict in (typing.get_origin(field.annotation),) or _is_dict_of(field.annotation):
                key += ".<name>"
            if sub not in seen:
                seen.add(sub)
                out += _tables(sub, key, seen)
    return out


def _is_dict_of(annotation) -> bool:
    return any(typing.get_origin(a) is dict for a in (annotation, *typing.get_args(annotation)))


def _models_in(annotation):
    if inspect.isclass(annotation) and issubclass(annotation, BaseModel):
        yield annotation
        return
    for arg in typing.get_args(annotation):
        yield from _models_in(arg)


def markdown() -> str:
    """The reference as Markdown."""
    comments = _comments()
    parts = [_HEADER]
    for table, cls in _tables(Config, "", {Config}):
        title = f"[{table}]" if table else "Top level"
        doc = inspect.cleandoc(cls.__doc__ or "").replace("\n", " ")
        parts.append(f"\n## {title}\n\n{doc}\n\n| field | type | default | meaning |\n"
                     "|---|---|---|---|")
        for name, field in cls.model_fields.items():
            meaning = (field.description or MEANINGS.get(cls.__name__, {}).get(name)
                       or comments.get((cls.__name__, name), ""))
            parts.append(f"| `{name}` | {_type(field.annotation)} | {_default(field)} | "
                         f"{meaning.replace('|', '/')} |")
    return "\n".join(parts) + "\n"
