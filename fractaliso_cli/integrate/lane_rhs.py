"""A model's right-hand side over all lanes at once: ``rhs(x, p, dx)`` rewritten as one loop.

The lane kernels hold the lanes' states as the columns of ``Y`` (n × LANES, C order).  Calling
``rhs(Y[:, l], p, K[:, l])`` lane by lane leaves LLVM a call per lane, or, inlined, eight
copies it does not pack.  :func:`lane_source` instead rewrites the function's body inside
``for l in range(LANES)`` with ``x[k]`` and ``dx[k]`` turned into the entries k L + l and
(n + k) L + l of a work array on the stack, which the states are copied into and the
derivatives out of.  The lane index is innermost and every access is at a constant distance
within one array, so LLVM's loop vectorizer packs the lanes into vector registers without
runtime alias checks (it skips loops of fewer than 16 iterations that would need them).  With
branch-free math (``vmath``) that includes exp, tanh and cosh.  The same operations in the
same order per lane: the same bits as the lane-by-lane calls.

Only a body that indexes ``x`` and ``dx`` by integer literals, writes every dx[k] for k < n
and does nothing else with them is rewritten; :func:`lane_source` returns None for any other
(the variational system slices its state), and the kernels keep the lane-by-lane calls.
"""

from __future__ import annotations

import ast
import inspect
import textwrap

from numba import carray, njit

from ..models.stack import stack_doubles

LANE = "_lane_l"
WORK = "_lane_w"
"""The loop variable and the work array of the rewritten body."""


class _Rewrite(ast.NodeTransformer):
    """``x[k]`` -> ``W[k L + l]``, ``dx[k]`` -> ``W[(N + k) L + l]`` once N is known; records
    the indices and whether any other use of x or dx was seen."""

    def __init__(self, x: str, dx: str, lanes: int):
        self.x, self.dx, self.lanes = x, dx, lanes
        self.read, self.written = set(), set()
        self.ok = True
        self.n = 0

    def visit_Subscript(self, node):
        if isinstance(node.value, ast.Name) and node.value.id in (self.x, self.dx):
            index = node.slice
            if not (isinstance(index, ast.Constant) and type(index.value) is int
                    and index.value >= 0):
                self.ok = False
                return node
            k = index.value
            if node.value.id == self.x:
                self.read.add(k)
                offset = ("x", k)
            else:
                if not isinstance(node.ctx, ast.Store):
                    self.ok = False
                self.written.add(k)
                offset = ("dx", k)
            slot = ast.Name(f"__slot_{offset[0]}_{offset[1]}", ast.Load())
            return ast.copy_location(ast.Subscript(ast.Name(WORK, ast.Load()), slot, node.ctx),
                                     node)
        return self.generic_visit(node)

    def visit_Name(self, node):
        if node.id in (self.x, self.dx):  # any use other than a constant subscript
            self.ok = False
        return node


def lane_source(rhs, lanes: int) -> str | None:
    """The text of ``<name>_lanes(X, p, DX)``, or None where ``rhs``'s body cannot be
    rewritten (see the module docstring)."""
    py = getattr(rhs, "py_func", None)
    try:
        source = textwrap.dedent(inspect.getsource(py))
    except (OSError, TypeError):
        return None
    fn = ast.parse(source).body[0]
    if not isinstance(fn, ast.FunctionDef) or len(fn.args.args) != 3 or fn.args.vararg:
        return None
    x, p, dx = (a.arg for a in fn.args.args)
    rewrite = _Rewrite(x, dx, lanes)
    body = [rewrite.visit(stmt) for stmt in fn.body
            if not (isinstance(stmt, ast.Expr) and isinstance(stmt.value, ast.Constant))]
    forbidden = (ast.Return, ast.Yield, ast.YieldFrom, ast.Global, ast.Nonlocal, ast.Lambda,
                 ast.FunctionDef)
    n = 1 + max(rewrite.read | rewrite.written, default=-1)
    if (not rewrite.ok or not body or rewrite.written != set(range(n))
            or any(isinstance(node, forbidden) for stmt in body for node in ast.walk(stmt))):
        return None
    text = ast.unparse(ast.Module(body, type_ignores=[]))
    for k in range(n):
        text = text.replace(f"__slot_x_{k}]", f"{k * lanes} + {LANE}]")
        text = text.replace(f"__slot_dx_{k}]", f"{(n + k) * lanes} + {LANE}]")
    size = 2 * n * lanes
    return "\n".join([
        f"def {fn.name}_lanes(_lane_X, {p}, _lane_DX):",
        f"    {WORK} = _lane_carray(_lane_stack_doubles({size}), ({size},))",
        f"    for _lane_k in range({n}):",
        f"        for {LANE} in range({lanes}):",
        f"            {WORK}[_lane_k * {lanes} + {LANE}] = _lane_X[_lane_k, {LANE}]",
        f"    for {LANE} in range({lanes}):",
        textwrap.indent(text, " " * 8),
        f"    for _lane_k in range({n}):",
        f"        for {LANE} in range({lanes}):",
        f"            _lane_DX[_lane_k, {LANE}] = {WORK}[{n * lanes} + _lane_k * {lanes} + {LANE}]",
        ""])


def lane_rhs(rhs, lanes: int):
    """``f(X, p, DX)``: ``rhs`` (a numba dispatcher of ``rhs(x, p, dx)``) applied to every
    column of X, DX (n × lanes, C order), inlined by numba into its caller."""
    py = rhs.py_func
    text = lane_source(rhs, lanes)
    namespace = {**py.__globals__, "_lane_carray": carray, "_lane_stack_doubles": stack_doubles}
    exec(compile(text, f"<lanes of {py.__module__}.{py.__name__}>", "exec"), namespace)
    return njit(inline="always", nogil=True, error_model="numpy")(
        namespace[f"{py.__name__}_lanes"])
