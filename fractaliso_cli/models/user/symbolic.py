"""The symbolic Jacobian of a user-defined model (sympy), printed as numba source.

The checked trees are converted to sympy and differentiated: auxiliaries by the chain rule
(dA_k/dx_j = ∂A_k/∂x_j + Σ_m ∂A_k/∂A_m dA_m/dx_j), ``where``/``minimum``/``maximum`` as
piecewise functions (the derivative of where(c, a, b) is where(c, a', b')), abs' = sign.
sympy is imported on first use (it takes a second), never on a warm start.
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from types import SimpleNamespace

from .errors import UserModelError
from .lowering import INT_EXPONENT_MAX
from .visitor import ExpressionFold
from .vocabulary import FUNCTIONS

_NS = SimpleNamespace()


def namespace() -> SimpleNamespace:
    """sympy (``.sp``), the sympy objects named in the vocabulary (``.resolve(name)``), the
    numba spelling of each sympy function (``.code``) and display renames (``.renames``)."""
    if vars(_NS):
        return _NS
    import sympy as sp
    from sympy.codegen.cfunctions import expm1, log1p

    class sign_(sp.Function):  # derivative of abs; its own derivative is 0 (piecewise)
        nargs = 1

        @classmethod
        def eval(cls, arg):
            if arg.is_Number:
                return sp.sign(arg)

        def fdiff(self, argindex=1):
            return sp.Integer(0)

    class abs_(sp.Function):
        nargs = 1

        @classmethod
        def eval(cls, arg):
            if arg.is_Number:
                return sp.Abs(arg)

        def fdiff(self, argindex=1):
            return sign_(self.args[0])

    sign_.__name__ = "sign"
    abs_.__name__ = "abs"

    def minimum(a, b):
        return sp.Piecewise((a, sp.Le(a, b)), (b, True))

    def maximum(a, b):
        return sp.Piecewise((a, sp.Ge(a, b)), (b, True))

    def where(c, a, b):
        return sp.Piecewise((a, c), (b, True))

    own = {"abs": abs_, "log1p": log1p, "expm1": expm1, "minimum": minimum,
           "maximum": maximum, "where": where}

    def resolve(name):
        return own[name] if name in own else getattr(sp, name)

    classes = {f: resolve(f.sympy) for f in FUNCTIONS.values()}
    classes = {f: c for f, c in classes.items() if isinstance(c, type)}  # not Piecewise makers
    code = {c: f.code for f, c in classes.items() if isinstance(f.code, str)}
    code[sign_] = "_sign"
    renames = {c.__name__: f.name for f, c in classes.items() if c.__name__ != f.name}
    _NS.__dict__.update(sp=sp, resolve=resolve, code=code, renames=renames)
    return _NS


class _Sympy(ExpressionFold):
    def __init__(self, syms: dict):
        self.syms = syms
        self.ns = namespace()
        self.sp = self.ns.sp

    def number(self, value):
        if type(value) is complex:  # an observable's imaginary literal, e.g. 2j
            re, im = (int(v) if v.is_integer() else v for v in (value.real, value.imag))
            return self.number(re) + self.sp.I * self.number(im)
        if type(value) is int and abs(value) <= 2 ** 53:
            return self.sp.Integer(value)
        return self.sp.Float(float(value))

    def constant(self, constant):
        return self.ns.resolve(constant.sympy)

    def name(self, name):
        return self.syms[name]

    def binary(self, op, a, b, node):
        if op.symbol == "**" and a.is_Number and b.is_Number and not (
                a.is_Integer and b.is_Integer and abs(int(b)) <= 64 and abs(int(a)) <= 2 ** 53):
            # numeric power: in floating point (an exact 9**9**9 would not finish)
            try:
                v = float(a) ** float(b)
            except (OverflowError, ZeroDivisionError):
                v = math.inf
            return self.sp.Float(v) if isinstance(v, float) and math.isfinite(v) else self.sp.nan
        return op.sympy(a, b)

    def unary(self, op, operand):
        return (op.sympy if callable(op.sympy) else self.ns.resolve(op.sympy))(operand)

    def compare(self, ops, operands):
        terms = [self.ns.resolve(op.sympy)(operands[i], operands[i + 1])
                 for i, op in enumerate(ops)]
        return self.sp.And(*terms) if len(terms) > 1 else terms[0]

    def boolean(self, op, values):
        return self.ns.resolve(op.sympy)(*values)

    def call(self, function, args):
        return self.ns.resolve(function.sympy)(*args)

    def bool_as_number(self, value):
        return self.sp.Piecewise((self.sp.Integer(1), value), (self.sp.Integer(0), True))


def to_sympy(node, syms: dict, want: str = "num"):
    """The sympy form of a checked expression (``syms``: name -> Symbol)."""
    return _Sympy(syms)(node, want)


class _NotCompilable(Exception):
    def __init__(self, ex):
        super().__init__(str(ex))
        self.ex = ex


@contextmanager
def _blame(expr, variable: str | None = None):
    """Report a failure to differentiate or compile against the expression's own field."""
    try:
        yield
    except _NotCompilable as exc:
        ns = namespace()
        if exc.ex is ns.sp.zoo:
            raise UserModelError(expr.field, _division_by_zero(expr, variable)) from None
        raise UserModelError(expr.field, f"the derivative of the expression {expr.text!r} "
                             f"contains {exc.ex.func.__name__}(), which cannot be compiled "
                             f"(in {exc.ex})") from None
    except TypeError as exc:  # sympy refuses e.g. a comparison with complex infinity
        if "zoo" in str(exc):
            raise UserModelError(expr.field, _division_by_zero(expr, variable)) from None
        raise UserModelError(expr.field, f"cannot differentiate the expression "
                             f"{expr.text!r}: {exc}") from None


def _division_by_zero(expr, variable) -> str:
    wrt = f" with respect to {variable}" if variable else ""
    return (f"the expression {expr.text!r} divides by zero, so its derivative{wrt} is "
            "infinite and the Jacobian cannot be compiled; check the denominators")


def jacobian(kind, variables, parameters, aux, eqs):
    """Code lines of the Jacobian (after the auxiliaries) and the display lines."""
    sp = namespace().sp
    X = [sp.Symbol(v, real=True) for v in variables]
    syms = {v: s for v, s in zip(variables, X)}
    syms.update({p: sp.Symbol(p, real=True) for p in parameters})
    A = []
    for a, _ in aux:
        syms[a] = sp.Symbol(a, real=True)
        A.append(syms[a])
    names = {s: str(s) for s in syms.values()}
    aux_sym, eq_sym = [], []
    for _, e in aux:
        with _blame(e):
            aux_sym.append(to_sympy(e.tree, syms))
    for e in eqs:
        with _blame(e):
            eq_sym.append(to_sympy(e.tree, syms))

    code, shown = [], []
    # dA_k/dx_j by the chain rule through the earlier auxiliaries: a symbol where not zero
    D = []
    for k, Ek in enumerate(aux_sym):
        partial_a = [sp.diff(Ek, A[m]) for m in range(k)]
        row = []
        for j, xj in enumerate(X):
            with _blame(aux[k][1], variables[j]):
                d = sp.diff(Ek, xj) + sum((partial_a[m] * D[m][j] for m in range(k)
                                           if D[m][j] != 0 and partial_a[m] != 0),
                                          sp.Integer(0))
                if d == 0:
                    row.append(0)
                    continue
                entry = sym_code(d, names)
            s = sp.Symbol(f"d({aux[k][0]})/d{variables[j]}", real=True)
            names[s] = f"_d{k}_{j}"
            code.append(f"    _d{k}_{j} = {entry}")
            shown.append(f"        {s} = {display(d)}")
            row.append(s)
        D.append(row)
    for i, Fi in enumerate(eq_sym):
        partial_a = [sp.diff(Fi, a) for a in A]
        for j, xj in enumerate(X):
            with _blame(eqs[i], variables[j]):
                d = sp.diff(Fi, xj) + sum((partial_a[k] * D[k][j] for k in range(len(A))
                                           if D[k][j] != 0 and partial_a[k] != 0),
                                          sp.Integer(0))
                code.append(f"    _J[{i}, {j}] = {sym_code(d, names)}")
            if d != 0:
                shown.append(f"        J[{variables[i]}, {variables[j]}] = {display(d)}")
    text = []
    if aux:
        text.append("  auxiliary (in order):")
        text += [f"    {a} = {display(s)}" for (a, _), s in zip(aux, aux_sym)]
    text.append("  equations (as understood):")
    eq_text = []
    for v, s in zip(variables, eq_sym):
        lhs = f"{v}'" if kind == "map" else f"d{v}/dt"
        eq_text.append(f"{lhs} = {display(s)}")
    text += [f"    {line}" for line in eq_text]
    text.append("  derived Jacobian J[i, j] = dF_i/dx_j (entries not shown are 0):")
    text += shown
    return code, text, ";  ".join(eq_text)


def _num_literal(value: float) -> str:
    if math.isnan(value):
        return "_NAN"
    if math.isinf(value):
        return "_INF" if value > 0 else "(-_INF)"
    return repr(value)


def sym_code(ex, names: dict) -> str:
    """numba source for a sympy expression (``names``: Symbol -> local variable name)."""
    ns = namespace()
    sp = ns.sp
    if ex.is_Symbol:
        return names[ex]
    if ex is sp.true or ex is sp.false:
        return "True" if ex is sp.true else "False"
    if ex.is_Number or ex.is_NumberSymbol:
        if ex is sp.nan or ex is sp.zoo:
            return "_NAN"
        try:
            return _num_literal(float(ex))
        except (OverflowError, TypeError):
            return "_INF" if ex.is_positive else "_NAN"
    if ex.is_Add:
        return "(" + " + ".join(sym_code(a, names) for a in ex.args) + ")"
    if ex.is_Mul:
        return "(" + " * ".join(sym_code(a, names) for a in ex.args) + ")"
    if ex.is_Pow:
        base, expo = ex.args
        b = sym_code(base, names)
        if expo.is_Integer and abs(int(expo)) <= INT_EXPONENT_MAX:
            return f"({b} ** {int(expo)})"
        if expo == sp.Rational(1, 2):
            return f"_math.sqrt({b})"
        if expo == sp.Rational(-1, 2):
            return f"(1.0 / _math.sqrt({b}))"
        return f"({b} ** {sym_code(expo, names)})"
    if isinstance(ex, sp.Piecewise):
        out = "_NAN"
        for value, cond in reversed(ex.args):
            v = sym_code(value, names)
            out = v if cond is sp.true else f"({v} if {sym_code(cond, names)} else {out})"
        return out
    if isinstance(ex, sp.core.relational.Relational):
        return f"({sym_code(ex.lhs, names)} {ex.rel_op} {sym_code(ex.rhs, names)})"
    if isinstance(ex, (sp.And, sp.Or)):
        word = " and " if isinstance(ex, sp.And) else " or "
        return "(" + word.join(sym_code(a, names) for a in ex.args) + ")"
    if isinstance(ex, sp.Not):
        return f"(not {sym_code(ex.args[0], names)})"
    func = ns.code.get(ex.func)
    if func is not None:
        return f"{func}({', '.join(sym_code(a, names) for a in ex.args)})"
    raise _NotCompilable(ex)


def display(ex) -> str:
    """Readable form of a sympy expression, in the config's vocabulary."""
    ns = namespace()
    sp = ns.sp
    from sympy.printing.str import StrPrinter

    renames = ns.renames

    class Printer(StrPrinter):
        def _print_Float(self, e):
            return repr(float(e))

        def _print_Exp1(self, e):
            return "e"

        def _print_Function(self, e):
            name = renames.get(e.func.__name__, e.func.__name__)
            return f"{name}({', '.join(self._print(a) for a in e.args)})"

        def _print_Piecewise(self, e):
            out = "nan"
            for value, cond in reversed(e.args):
                v = self._print(value)
                out = v if cond is sp.true else f"where({self._print(cond)}, {v}, {out})"
            return out

        def _print_And(self, e):
            return " and ".join(f"({self._print(a)})" for a in e.args)

        def _print_Or(self, e):
            return " or ".join(f"({self._print(a)})" for a in e.args)

        def _print_Not(self, e):
            return f"not ({self._print(e.args[0])})"

    return Printer({"order": "none"}).doprint(ex)
