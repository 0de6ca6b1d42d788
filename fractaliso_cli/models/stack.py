"""Scratch arrays on the stack for generated right-hand sides.

A right-hand side that needs a small work array (the variational system's J(x), n × n) would
allocate it on the heap at every evaluation with ``np.empty``: a call into numba's allocator
per stage and lane, which also keeps LLVM from vectorizing the lanes.  :func:`stack_doubles`
reserves the space in the caller's stack frame instead (LLVM's ``alloca``, placed in the entry
block, so a loop does not grow the stack); with a literal size LLVM can keep the entries in
registers.  The array lives as long as the function that calls it: never return it.
"""

from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


@intrinsic
def stack_doubles(typingctx, count):
    """A pointer to ``count`` uninitialised float64 on the stack; ``count`` must be an
    integer literal.  Use as ``numba.carray(stack_doubles(4), (2, 2))``."""
    if not isinstance(count, types.IntegerLiteral):
        return None

    def codegen(context, builder, signature, args):
        return cgutils.alloca_once(builder, context.get_value_type(types.float64),
                                   size=count.literal_value)

    return types.CPointer(types.float64)(count), codegen
