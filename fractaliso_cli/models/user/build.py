"""Building a user-defined model from its ``[model]`` table: check, generate, load.

The generated module (:mod:`.source`) is loaded through
:func:`~fractaliso_cli.models.generated.load_generated` as ``fractaliso_user_model_<hash>``,
the hash being that of its own text, i.e. of the model's content (variables, parameter names,
auxiliaries, equations; not the parameter values, which are passed at run time).  It is written
once; numba's on-disk cache beside it, and the kernel module that imports it, are therefore
reused by every later run of a model with the same content.
"""

from __future__ import annotations

import hashlib
import json
import math
import threading
from dataclasses import dataclass, field, fields
from types import ModuleType

from ..base import Model
from ..generated import generated_path, load_generated
from .checking import CheckedExpression, check_name, parse_expression
from .errors import UserModelError
from .source import JAC_NAME, RHS_NAME, module_source
from .symbolic import jacobian

USER_FIELDS = ("title", "variables", "equations", "auxiliary", "moduli", "observable",
               "omega0", "horizon", "rtol", "atol", "window", "start", "domain_radius")
"""The [model] fields that only a user-defined model (one with ``kind``) has."""

DEFAULT_HORIZON = {"ode": 100.0, "map": 5000}
DEFAULT_RTOL = 1e-6
DEFAULT_ATOL = 1e-300
DEFAULT_RADIUS = 1e8


@dataclass(frozen=True)
class UserModel(Model):
    """A model defined in a config.  ``start`` is the point `cycle` starts from; ``source`` the
    generated module's text (carried so that a pickled model can be rebuilt in another
    process, e.g. a Dask worker); ``details`` what ``fractaliso models --config`` shows."""

    start: tuple[float, ...] | None = None
    source: str = field(default="", repr=False, compare=False)
    details: str = field(default="", repr=False, compare=False)

    @property
    def source_path(self) -> str:
        return str(generated_path(self.module))

    def __reduce__(self):
        return (_restore, (self.module, self.source,
                           {f.name: getattr(self, f.name) for f in fields(self)}))


def _restore(module: str, source: str, kwargs: dict) -> UserModel:
    load_module(module, source)
    return UserModel(**kwargs)


def load_module(mod_name: str, source: str) -> ModuleType:
    """Import the generated module ``mod_name`` (writing ``source`` to the cache if absent)."""
    return load_generated(mod_name, lambda: source)


@dataclass
class _Structure:
    """The content of a model that its compiled code depends on, parsed and generated."""

    kind: str
    variables: tuple[str, ...]
    parameters: tuple[str, ...]
    auxiliary: list[tuple[str, CheckedExpression]]
    equations: list[CheckedExpression]
    module: str
    source: str
    key: str
    text: list[str]  # display lines: auxiliaries, equations, Jacobian
    summary: str  # the equations on one line


_LOCK = threading.RLock()
_STRUCTURES: dict[str, _Structure] = {}
_MODELS: dict[str, UserModel] = {}
_BY_MODULE: dict[str, _Structure] = {}


def structure_of(model: UserModel) -> _Structure:
    """The checked expressions and generated code of a model built in this process."""
    return _BY_MODULE[model.module]


def _as_dict(spec) -> dict:
    if hasattr(spec, "model_dump"):
        return spec.model_dump(mode="python")
    return dict(spec)


def user_model(spec) -> UserModel:
    """The model a ``[model]`` table with ``kind`` defines (``spec``: its ModelSpec or dict).

    Raises UserModelError naming the field.  Built once per content in a process.
    """
    d = _as_dict(spec)
    key = json.dumps(d, default=repr)
    with _LOCK:
        model = _MODELS.get(key)
        if model is None:
            model = _build(d)
            _MODELS[key] = model
        return model


def _build(d: dict) -> UserModel:
    from ..registry import model_names

    name = d.get("name")
    if not isinstance(name, str) or not name:
        raise UserModelError("model.name", "give the model a name")
    if name in model_names():
        raise UserModelError("model.name", f"{name!r} is a built-in model; a user-defined "
                                           "model (one with model.kind) needs another name "
                                           "(or drop kind and the equations to use the "
                                           "built-in one)")
    kind = d.get("kind")
    if kind not in ("ode", "map"):
        raise UserModelError("model.kind", f"kind is \"ode\" or \"map\", not {kind!r}")
    variables = d.get("variables")
    if not variables:
        raise UserModelError("model.variables", "a user-defined model needs its ordered list "
                                                "of variables, e.g. variables = [\"x\", \"y\"]")
    taken: dict[str, str] = {}
    for v in variables:
        taken[check_name("model.variables", v, taken, "variable")] = "variable"
    parameters = dict(d.get("parameters") or {})
    for p, value in parameters.items():
        check_name(f"model.parameters.{p}", p, taken, "parameter")
        taken[p] = "parameter"
        if not isinstance(value, (int, float)) or not math.isfinite(float(value)):
            raise UserModelError(f"model.parameters.{p}", f"value {value!r} is not a finite "
                                                          "number")
    auxiliary = dict(d.get("auxiliary") or {})
    for a in auxiliary:
        check_name(f"model.auxiliary.{a}", a, taken, "auxiliary")
        taken[a] = "auxiliary"
    equations = dict(d.get("equations") or {})
    for v in equations:
        if v not in variables:
            raise UserModelError(f"model.equations.{v}", f"equation for {v!r}, which is not a "
                                 f"variable; the variables are {', '.join(variables)}")
    for v in variables:
        if v not in equations:
            raise UserModelError(f"model.equations.{v}", f"variable {v!r} has no equation; "
                                 f"add {v} = \"...\" to the model's equations")
    structure = _structure(kind, tuple(variables), tuple(parameters), auxiliary,
                           {v: equations[v] for v in variables})
    moduli = dict(d.get("moduli") or {})
    if moduli and kind != "map":
        raise UserModelError("model.moduli", "only a map (kind = \"map\") has moduli")
    for v, period in moduli.items():
        if v not in variables:
            raise UserModelError(f"model.moduli.{v}", f"{v!r} is not a variable; the variables "
                                 f"are {', '.join(variables)}")
        if not (isinstance(period, (int, float)) and math.isfinite(period) and period > 0):
            raise UserModelError(f"model.moduli.{v}", f"the period must be a positive number, "
                                                      f"not {period!r}")
    # a variable or an expression (models/observable.py, checked with the rest of the config)
    observable = d.get("observable") or variables[0]
    if isinstance(observable, list):
        observable = tuple(observable)
    omega0 = d.get("omega0")
    horizon = d.get("horizon")
    if horizon is None:
        horizon = DEFAULT_HORIZON[kind]
    if kind == "map" and horizon != int(horizon):
        raise UserModelError("model.horizon", "a map's horizon is a whole number of iterations")
    start = d.get("start")
    if start is not None:
        if len(start) != len(variables):
            raise UserModelError("model.start", f"needs {len(variables)} values "
                                 f"({', '.join(variables)}), got {len(start)}")
        if not all(math.isfinite(float(s)) for s in start):
            raise UserModelError("model.start", "values must be finite numbers")
        start = tuple(float(s) for s in start)
    return UserModel(
        name=name,
        kind=kind,
        title=d.get("title") or f"{name} (user-defined {kind})",
        summary=structure.summary,
        variables=tuple(variables),
        parameters={p: float(v) for p, v in parameters.items()},
        module=structure.module,
        rhs_name=RHS_NAME,
        jac_name=JAC_NAME,
        observable=observable,
        omega0_paper=float(omega0) if omega0 is not None else math.nan,
        horizon=float(horizon) if kind == "ode" else int(horizon),
        rtol=float(d.get("rtol") or DEFAULT_RTOL),
        atol=float(d.get("atol") or DEFAULT_ATOL),
        window=d.get("window") or "full",
        moduli={v: float(p) for v, p in moduli.items()},
        reference=None,
        domain_radius=float(d.get("domain_radius") or DEFAULT_RADIUS),
        cache_key=structure.key,
        start=start,
        source=structure.source,
        details="\n".join(structure.text),
    )


def _structure(kind, variables, parameters, auxiliary: dict, equations: dict) -> _Structure:
    key = json.dumps([kind, variables, parameters, list(auxiliary.items()),
                      list(equations.items())], default=repr)
    cached = _STRUCTURES.get(key)
    if cached is not None:
        return cached
    scope = {**{v: "variable" for v in variables}, **{p: "parameter" for p in parameters}}
    aux_names = list(auxiliary)
    aux: list[tuple[str, CheckedExpression]] = []
    for i, (a, text) in enumerate(auxiliary.items()):
        aux.append((a, parse_expression(f"model.auxiliary.{a}", text, scope,
                                        later=set(aux_names[i:]))))
        scope[a] = "auxiliary"
    eqs = [parse_expression(f"model.equations.{v}", equations[v], scope) for v in variables]
    try:
        jac_lines, text, summary = jacobian(kind, variables, parameters, aux, eqs)
        source = module_source(variables, parameters, aux, eqs, jac_lines)
    except RecursionError:
        raise UserModelError("model.equations", "the expressions are nested too deeply to "
                             "differentiate; split them with auxiliary definitions") from None
    digest = hashlib.sha256(source.encode()).hexdigest()[:16]
    module = f"fractaliso_user_model_{digest}"
    load_module(module, source)
    structure = _Structure(kind, variables, parameters, aux, eqs, module, source, digest, text,
                           summary)
    _STRUCTURES[key] = structure
    _BY_MODULE[module] = structure
    return structure
