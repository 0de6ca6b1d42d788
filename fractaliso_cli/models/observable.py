"""The observable g of the Fourier average (paper eq. Fourier_av): a state variable or an
expression, real or complex.

The paper uses one state variable (Table table_simu).  Any function g with a non-zero first
Fourier coefficient on the cycle gives the same isochrons; the choice changes only the phase
origin and how the average behaves numerically.  On a circle variable y (mod 1) the paper's
g = y jumps at y = 0, while g = e^{2πiy} is smooth, so a complex observable can remove the
small-ε noise of the map of Sec. III.A (Fig. 10).

Written in a config as

- ``"y"``: the state variable y (the compiled kernels read x[index]; no extra code);
- an expression of the variables and parameters, real (``"x**2 + y"``) or complex through an
  imaginary literal (``"exp(2j*pi*y)"``: sympy splits it into real and imaginary parts);
- a pair ``["cos(2*pi*y)", "sin(2*pi*y)"]``: the real and imaginary parts.

An expression becomes a small generated module with one compiled function
``observe(x, p, obs, g, k)`` that writes Re g to ``g[k]`` and Im g to ``g[k + len(g) // 2]``
(a kernel's stage buffer holds the real parts of its method's stages, then the imaginary
parts); the kernel generator imports it in place of the default x[obs], so kernels compile
once per observable (cached on disk by the module's content hash).
"""

from __future__ import annotations

import ast
import hashlib
import json
import threading
from dataclasses import dataclass, field

import numpy as np

from .user.checking import parse_expression
from .user.errors import UserModelError
from .user.lowering import kernel_code
from .user.source import HELPERS

OBSERVE_NAME = "observe"

_LOCK = threading.RLock()
_COMPILED: dict[str, Observable] = {}
_BY_SPEC: dict[str, Observable] = {}


@dataclass(frozen=True)
class Observable:
    """g as the kernels see it.

    ``text``: as written in the config (a pair is joined as "re, im"); ``index``: the state
    variable's position, or -1 for an expression; ``is_complex``: whether Im g can be non-zero;
    ``module``: the generated module defining ``observe`` ("" for a state variable);
    ``parts``: numba source of Re g and Im g (empty for a state variable); ``source``: the
    generated module's text, so that another process (a worker) can load it again; ``spec``:
    the expression as the config gives it (a string, or a pair as a tuple), for its
    derivatives (:func:`derivative_parts`); ``count``: how many complex values ``observe``
    writes (several: :func:`compiled_observables`, whose Fourier averages one integration
    accumulates together).
    """

    text: str
    index: int
    is_complex: bool = False
    module: str = ""
    parts: tuple[str, ...] = ()
    source: str = field(default="", repr=False)
    spec: str | tuple[str, str] | None = field(default=None, repr=False, compare=False)
    count: int = 1

    @property
    def is_variable(self) -> bool:
        return not self.module

    def load(self):
        """Import the generated module (a no-op once imported in this process); the module,
        None for a state variable."""
        if self.module:
            from .generated import load_generated

            return load_generated(self.module, lambda: self.source)
        return None

    def values(self, states: np.ndarray, params: np.ndarray) -> np.ndarray:
        """g at each row of ``states`` (k, n), (k,) complex ((k, count) for several),
        computed as the kernels do (an expression by its compiled ``observe``, so NaN and inf
        as in a run)."""
        states = np.ascontiguousarray(states, dtype=np.float64)
        if self.is_variable:
            return states[:, self.index].astype(np.complex128)
        observe = getattr(self.load(), OBSERVE_NAME)
        p = np.ascontiguousarray(params, dtype=np.float64)
        buffer = np.zeros(2 * self.count)
        out = np.empty((len(states), self.count), dtype=np.complex128)
        for k, x in enumerate(states):
            observe(x, p, 0, buffer, 0)
            out[k] = buffer[0::2] + 1j * buffer[1::2]
        return out[:, 0] if self.count == 1 else out

    def __str__(self) -> str:
        return self.text


def variable_observable(model, name: str) -> Observable:
    """g = the state variable ``name`` of ``model``."""
    return Observable(text=name, index=model.index(name))


def configured_observable(model, phase_observable) -> Observable:
    """g of a config: its ``phase.observable``, else the model's own (``model.observable``),
    errors naming the field that holds it."""
    if phase_observable is not None:
        return observable_of(model, phase_observable, "phase.observable")
    return observable_of(model, model.observable, "model.observable")


def observable_of(model, spec, field: str = "phase.observable") -> Observable:
    """The observable of ``spec`` (None: the model's default variable) for ``model``, built
    once per model and spec in a process (a complex one is split by sympy).

    Raises :class:`UserModelError` naming ``field`` for an expression that does not check.
    """
    if spec is None:
        spec = model.observable
    key = json.dumps([model.variables, list(model.parameters), spec, field], default=repr)
    with _LOCK:
        found = _BY_SPEC.get(key)
        if found is None:
            found = _BY_SPEC[key] = _build(model, spec, field)
    return found


def _build(model, spec, field: str) -> Observable:
    if isinstance(spec, str) and spec.strip() in model.variables:
        return variable_observable(model, spec.strip())
    scope = _scope(model)
    if isinstance(spec, str) and spec.strip().isidentifier() and spec.strip() not in scope:
        raise UserModelError(field, f"unknown variable {spec.strip()!r}; allowed: "
                                    f"{', '.join(model.variables)}")
    if isinstance(spec, (list, tuple)):
        if len(spec) != 2:
            raise UserModelError(field, f"a pair [real part, imaginary part] has two "
                                        f"expressions, not {len(spec)}")
        checked = [parse_expression(f"{field}[{i}]", t, scope) for i, t in enumerate(spec)]
        parts = tuple(kernel_code(c.tree) for c in checked)
        text = ", ".join(c.text for c in checked)
        return compiled_observable(model, text, parts, is_complex=True, spec=tuple(spec))
    checked = parse_expression(field, spec, scope, allow_complex=True)
    if not _has_imaginary(checked.tree):
        return compiled_observable(model, checked.text, (kernel_code(checked.tree),),
                                   is_complex=False, spec=spec)
    return compiled_observable(model, checked.text, _split_complex(field, checked, model),
                               is_complex=True, spec=spec)


def _scope(model) -> dict[str, str]:
    return {**{v: "variable" for v in model.variables},
            **{p: "parameter" for p in model.parameters}}


def _has_imaginary(tree) -> bool:
    return any(isinstance(n, ast.Constant) and type(n.value) is complex for n in ast.walk(tree))


def _real_symbols(model) -> dict:
    """name -> a real sympy symbol, for every variable and parameter of ``model``."""
    from .user.symbolic import namespace

    sp = namespace().sp
    return {n: sp.Symbol(n, real=True) for n in (*model.variables, *model.parameters)}


def _real_imag(expr) -> tuple:
    """(Re, Im) of a sympy expression over real symbols."""
    from .user.symbolic import namespace

    return namespace().sp.expand_complex(expr).as_real_imag()


def _split_complex(field: str, checked, model) -> tuple[str, str]:
    """numba source of Re g and Im g of a complex expression (all names real)."""
    from .user.symbolic import _NotCompilable, namespace, sym_code, to_sympy

    sp = namespace().sp
    syms = _real_symbols(model)
    try:
        re, im = (sp.simplify(part) for part in _real_imag(to_sympy(checked.tree, syms)))
        code = {s: n for n, s in syms.items()}
        return sym_code(re, code), sym_code(im, code)
    except (_NotCompilable, TypeError, ValueError) as exc:
        raise UserModelError(field, f"cannot split {checked.text!r} into real and imaginary "
                                    f"parts ({type(exc).__name__}); give them as a pair "
                                    "[\"real part\", \"imaginary part\"]") from None


def derivative_parts(model, spec, field: str = "phase.observable") -> list[tuple[str, str]]:
    """numba source of (Re, Im) of ∂g/∂x_j for each state variable x_j of ``model``, g the
    expression or pair ``spec`` (sympy's derivatives; Re and Im split as for g itself).

    Raises :class:`UserModelError` naming ``field`` where a derivative cannot be compiled.
    """
    from .user.symbolic import _blame, namespace, sym_code, to_sympy

    sp = namespace().sp
    scope = _scope(model)
    syms = _real_symbols(model)
    if isinstance(spec, (list, tuple)):
        checked = [parse_expression(f"{field}[{i}]", t, scope) for i, t in enumerate(spec)]
        with _blame(checked[0]):
            re = to_sympy(checked[0].tree, syms)
        with _blame(checked[1]):
            im = to_sympy(checked[1].tree, syms)
    else:
        checked = [parse_expression(field, spec, scope, allow_complex=True)]
        with _blame(checked[0]):
            g = to_sympy(checked[0].tree, syms)
            re, im = _real_imag(g) if _has_imaginary(checked[0].tree) else (g, sp.Integer(0))
    code = {s: n for n, s in syms.items()}
    out = []
    for v in model.variables:
        with _blame(checked[0], v):
            d_re = sym_code(sp.diff(re, syms[v]), code)
        with _blame(checked[-1], v):
            d_im = sym_code(sp.diff(im, syms[v]), code)
        out.append((d_re, d_im))
    return out


def _observe_module(model, header: str, doc: str, body: list[str]) -> str:
    """Text of a generated module defining ``observe(_x, _p, _obs, _g, _k)``: the variables
    and parameters unpacked, then ``body``."""
    unpack = [f"    {v} = _x[{i}]" for i, v in enumerate(model.variables)]
    unpack += [f"    {p} = _p[{i}]" for i, p in enumerate(model.parameters)]
    deco = '@_njit(cache=True, nogil=True, error_model="numpy")'
    lines = [header + HELPERS, "", deco, f"def {OBSERVE_NAME}(_x, _p, _obs, _g, _k):",
             f'    """{doc}"""', *unpack, *body, ""]
    return "\n".join(lines)


def module_source(model, parts: tuple[str, ...], text: str) -> str:
    """Text of the generated module: ``observe(_x, _p, _obs, _g, _k)``."""
    imaginary = parts[1] if len(parts) > 1 else "0.0"
    body = [f"    _g[_k] = {parts[0]}", f"    _g[_k + _g.shape[0] // 2] = {imaginary}"]
    header = ("# Generated by fractaliso from an observable of a config (phase.observable).\n"
              f"# g = {' '.join(text.split())}\n# noqa\n")
    return _observe_module(model, header, "Re g to _g[_k], Im g to _g[_k + len(_g) // 2].",
                           body)


def several_module_source(model, parts: tuple[str, ...], text: str) -> str:
    """Text of the generated module of len(parts) // 2 observables, parts (Re g_0, Im g_0, Re
    g_1, ...): ``observe`` writes g_j's at stage _k to _g[_k + 2 j S] and _g[_k + (2 j + 1) S],
    S = len(_g) // len(parts) (the stride of the kernel's stage buffer)."""
    body = [f"    _s = _g.shape[0] // {len(parts)}"]
    body += [f"    _g[_k + {j} * _s] = {part}" for j, part in enumerate(parts)]
    header = ("# Generated by fractaliso: several observables accumulated together.\n"
              f"# {' '.join(text.split())}\n# noqa\n")
    return _observe_module(model, header, "Re g_j to _g[_k + 2 j S], Im g_j to "
                                          "_g[_k + (2 j + 1) S].", body)


def compiled_observables(model, text: str, parts: list[tuple[str, str]]) -> Observable:
    """One observable writing the complex values (Re, Im) of ``parts`` (numba source over
    ``model``'s variables and parameters): the kernels accumulate the Fourier average of each,
    on the same steps of one integration; real (each Im "0.0") when every value is."""
    flat = tuple(p for pair in parts for p in pair)
    is_complex = any(im != "0.0" for _, im in parts)
    return _compiled("fractaliso_observables", several_module_source(model, flat, text),
                     text=text, is_complex=is_complex, parts=flat, count=len(parts))


def compiled_observable(model, text: str, parts: tuple[str, ...], *, is_complex: bool,
                        spec=None) -> Observable:
    """The expression observable of numba source ``parts`` (Re g, and Im g if complex) over
    ``model``'s variables and parameters, its module generated and imported once per text."""
    return _compiled("fractaliso_observable", module_source(model, parts, text), text=text,
                     is_complex=is_complex, parts=parts, spec=spec)


def _compiled(prefix: str, source: str, **fields) -> Observable:
    """The :class:`Observable` of a generated module's ``source`` (named ``prefix`` and a hash
    of it), imported once per process."""
    module = f"{prefix}_{hashlib.sha256(source.encode()).hexdigest()[:16]}"
    with _LOCK:
        found = _COMPILED.get(module)
        if found is None:
            found = Observable(index=-1, module=module, source=source, **fields)
            found.load()
            _COMPILED[module] = found
    return found
