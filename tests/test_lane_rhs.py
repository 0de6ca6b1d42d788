"""A right-hand side rewritten over all lanes (integrate/lane_rhs.py): which bodies are
rewritten, the same bits as lane-by-lane calls, and vector instructions in its machine code."""

import numpy as np
import pytest
from numba import njit

from fractaliso_cli.analysis.variational import variational_model
from fractaliso_cli.integrate.lane_rhs import lane_rhs, lane_source
from fractaliso_cli.integrate.lanes import vector_ops
from fractaliso_cli.models import all_models, get_model
from fractaliso_cli.models.user import user_model

ODES = [m.name for m in all_models() if m.kind == "ode"]
LANES = 8


def _functions(model):
    rhs, _ = model.compiled()
    return rhs


def _all_lanes(rhs):
    """The rewritten right-hand side of ``rhs``, called from a compiled caller as the lane
    kernels call it (numba inlines it there)."""
    together = lane_rhs(rhs, LANES)

    @njit(nogil=True, error_model="numpy")
    def all_lanes(X, p, DX):
        together(X, p, DX)

    return all_lanes


@pytest.mark.parametrize("name", ODES)
def test_every_builtin_ode_is_rewritten_and_gives_the_same_bits(name, rng):
    model = get_model(name)
    rhs = _functions(model)
    assert lane_source(rhs, LANES) is not None
    all_lanes = _all_lanes(rhs)
    n = len(model.variables)
    p = model.parameter_vector()
    start = np.array(model.reference.point) if model.reference else np.ones(n)
    X = np.ascontiguousarray(start[:, None] * (1.0 + rng.normal(0.0, 0.3, (n, LANES))))
    DX, one = np.zeros((n, LANES)), np.zeros((n, LANES))
    all_lanes(X, p, DX)
    for lane in range(LANES):
        column = np.empty(n)
        rhs(np.ascontiguousarray(X[:, lane]), p, column)
        one[:, lane] = column
    assert np.array_equal(DX.view(np.int64), one.view(np.int64))


def test_bodies_that_index_the_state_otherwise_are_left_lane_by_lane():
    """The variational system slices its state (y[:n]): no rewrite, the kernels keep their
    per-lane calls."""
    var = variational_model(get_model("vdp"))
    rhs = _functions(var)
    assert lane_source(rhs, LANES) is None

    @njit
    def loop_index(x, p, dx):
        for k in range(2):
            dx[k] = x[k]

    @njit
    def passes_x(x, p, dx):
        dx[0] = np.sum(x)

    @njit
    def misses_a_component(x, p, dx):
        dx[1] = x[0]

    for f in (loop_index, passes_x, misses_a_component):
        assert lane_source(f, LANES) is None, f.py_func.__name__


def test_a_user_model_is_rewritten():
    model = user_model(dict(name="t_lanes", kind="ode", variables=["u", "v"],
                            parameters={"c": 0.5}, equations={"u": "v", "v": "-tanh(u / c)"},
                            start=[1.0, 0.0]))
    text = lane_source(_functions(model), LANES)
    assert text is not None and "_vmath.tanh" in text


@pytest.mark.parametrize("name", ["ml_elliptic", "plant"])
def test_neuron_right_hand_sides_vectorize_across_lanes(name):
    """exp/tanh/cosh from vmath and the lanes innermost: LLVM packs the lanes (almost no
    scalar arithmetic left), which is what makes the lanes pay on these models."""
    model = get_model(name)
    all_lanes = _all_lanes(_functions(model))
    n = len(model.variables)
    all_lanes(np.ones((n, LANES)), model.parameter_vector(), np.zeros((n, LANES)))
    packed, scalar = vector_ops(all_lanes)
    assert packed > 100 and scalar < packed / 10, (packed, scalar)
