"""The numbers that enter results do not depend on the CPU (fractaliso_cli/portable.py).

The elementwise functions must be the C library's, bit for bit (Python's ``math`` module is the
independent reference: it calls the same library); the fits must agree with numpy's BLAS
least squares to rounding; and a computation run with numpy's CPU dispatch and OpenBLAS's
kernel forced to other code paths must give the same bits.
"""

import math
import os
import subprocess
import sys

import numpy as np
import pytest

from fractaliso_cli import portable
from fractaliso_cli.integrate.kernel_template import _log_largest_singular_value

RNG = np.random.default_rng(20261218)


def _bits_equal(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return np.array_equal(a.view(np.uint64), b.view(np.uint64))


def test_angle_is_the_c_librarys_atan2_bitwise():
    z = RNG.normal(size=4000) * 10.0 ** RNG.uniform(-300, 300, 4000) \
        + 1j * RNG.normal(size=4000) * 10.0 ** RNG.uniform(-300, 300, 4000)
    special = np.array([0j, complex(-0.0, 0.0), complex(0.0, -0.0), complex(-1, -0.0),
                        complex(np.inf, 1), complex(-np.inf, np.inf), complex(np.nan, 1),
                        complex(1e-320, -1e-320)])
    z = np.concatenate([z, special])
    ref = np.array([math.atan2(v.imag, v.real) for v in z])
    got = portable.angle(z)
    assert _bits_equal(np.nan_to_num(got, nan=7.0), np.nan_to_num(ref, nan=7.0))
    assert portable.angle(complex(0.0, 1.0)) == math.pi / 2  # a scalar stays a scalar


@pytest.mark.parametrize("name, domain", [("log", (1e-300, 1e300)), ("exp", (-700.0, 700.0)),
                                          ("log10", (1e-300, 1e300))])
def test_elementwise_functions_are_the_c_librarys_bitwise(name, domain):
    lo, hi = domain
    if lo > 0:
        x = 10.0 ** RNG.uniform(math.log10(lo), math.log10(hi), 20000)
    else:
        x = RNG.uniform(lo, hi, 20000)
    ref = np.array([getattr(math, name)(v) for v in x])
    assert _bits_equal(getattr(portable, name)(x), ref)


def test_special_values_as_the_c_library():
    with np.errstate(divide="ignore", invalid="ignore"):
        assert portable.log(0.0) == -math.inf
        assert math.isnan(portable.log(-1.0))
        assert portable.exp(1000.0) == math.inf
        assert portable.exp(-1000.0) == 0.0


def test_power_is_the_c_librarys_pow_bitwise():
    x = 10.0 ** RNG.uniform(-50, 50, 5000)
    y = RNG.uniform(-3, 3, 5000)
    assert _bits_equal(portable.power(x, y), np.array([math.pow(a, b) for a, b in zip(x, y)]))


def test_line_fit_agrees_with_blas_least_squares():
    for n in (2, 3, 5, 15, 200):
        x = np.sort(RNG.uniform(-18, 0, n))
        y = 0.7 * x + 0.3 + RNG.normal(scale=0.05, size=n)
        slope, intercept, se = portable.line_fit(x, y)
        ref = np.polyfit(x, y, 1)
        assert slope == pytest.approx(ref[0], rel=1e-12, abs=1e-14)
        assert intercept == pytest.approx(ref[1], rel=1e-12, abs=1e-14)
        if n > 2:
            _, cov = np.polyfit(x, y, 1, cov=True)
            assert se == pytest.approx(math.sqrt(cov[0, 0]), rel=1e-10)
        else:
            assert math.isnan(se)


def test_weighted_line_fit_agrees_with_weighted_lstsq():
    x = RNG.uniform(0, 3, 12)
    y = 2.0 - 0.5 * x + RNG.normal(scale=0.1, size=12)
    s = RNG.uniform(0.05, 0.3, 12)
    slope, intercept, _ = portable.line_fit(x, y, weights=1 / s ** 2)
    A = np.column_stack([x, np.ones_like(x)]) / s[:, None]
    ref, *_ = np.linalg.lstsq(A, y / s, rcond=None)
    assert (slope, intercept) == pytest.approx(tuple(ref), rel=1e-12)


def test_products_without_blas_agree_with_numpy():
    M, v = RNG.normal(size=(7, 5)), RNG.normal(size=5)
    d = RNG.normal(size=(9, 4))
    C = d.T @ d
    assert np.allclose(portable.matvec(M, v), M @ v, rtol=1e-13, atol=1e-14)
    assert np.allclose(portable.gram(d), C, rtol=1e-13, atol=1e-14)
    g = RNG.normal(size=4)
    assert portable.quadratic_form(g, C) == pytest.approx(g @ C @ g, rel=1e-12)
    assert portable.norm([3.0, 4.0]) == 5.0


def test_wrap_angle_is_the_signed_distance_on_the_circle():
    d = RNG.uniform(-40, 40, 1000)
    ref = np.angle(np.exp(1j * d))
    assert np.allclose(portable.wrap_angle(d), ref, atol=1e-13)
    assert np.all((portable.wrap_angle(d) >= -math.pi) & (portable.wrap_angle(d) < math.pi))


@pytest.mark.parametrize("n", [1, 2, 3, 4, 7])
def test_ftle_singular_value_against_numpy_svd(n):
    """The FTLE's σ_max by Jacobi rotations of MᵀM, against LAPACK's SVD, including the nearly
    rank-one matrices of long horizons."""
    for k in range(100):
        M = RNG.normal(size=(n, n)) * 10.0 ** RNG.uniform(-8, 8)
        if k % 2:
            M = np.outer(RNG.normal(size=n), RNG.normal(size=n)) * 1e25 + M * 1e-4
        ref = math.log(np.linalg.svd(M, compute_uv=False)[0])
        assert _log_largest_singular_value(M) == pytest.approx(ref, rel=1e-14, abs=1e-14)
    assert _log_largest_singular_value(np.zeros((n, n))) == -math.inf


def test_perturbed_angles_move_by_one_ulp(monkeypatch):
    z = np.exp(1j * RNG.uniform(-3, 3, 1000))
    plain = portable.angle(z)
    monkeypatch.setenv(portable.PERTURB_ULPS_ENV, "1")
    moved = portable.angle(z)
    steps = np.abs(moved - plain) / np.spacing(np.abs(plain))
    assert np.all((steps > 0.4) & (steps <= 1.0))
    assert 0.3 < np.mean(moved > plain) < 0.7  # up and down about equally


_PHASES = """
import sys
import numpy as np
from fractaliso_cli.analysis.phase import PhaseProblem, compute_phases
from fractaliso_cli.analysis.sensitivity import estimate_sensitivity
from fractaliso_cli.integrate.api import Integrator
from fractaliso_cli.models import get_model
m = get_model("vdp")
prob = PhaseProblem(m, tuple(m.parameter_vector()), 0.94296, 0, 60.0, "full",
                    Integrator(rtol=1e-8, atol=1e-10), 1e6, lanes=1)
rng = np.random.default_rng(3)
x = np.column_stack([rng.uniform(-3, 3, 24), rng.uniform(-3, 3, 24)])
eps = np.array([1e-6, 1e-5, 1e-4, 1e-3, 1e-2])
e = np.array([1.0, 0.0])
center = compute_phases(prob, x).phase
minus = np.stack([compute_phases(prob, x - s * e).phase for s in eps], axis=1)
plus = np.stack([compute_phases(prob, x + s * e).phase for s in eps], axis=1)
res = estimate_sensitivity(center, minus, plus, eps, n_boot=50)
np.save(sys.argv[1], np.concatenate([center, minus.ravel(), [res.beta, res.fit.stderr]]))
"""


def test_results_do_not_follow_numpy_or_blas_cpu_dispatch(tmp_path):
    """Phases and β computed with numpy's CPU-dispatched loops and OpenBLAS's kernel moved to
    their baseline code (as another CPU would run them) are the same bits."""
    script = tmp_path / "phases.py"
    script.write_text(_PHASES)
    outs = []
    for k, extra in enumerate([{}, {"NPY_DISABLE_CPU_FEATURES": "X86_V3",
                                    "OPENBLAS_CORETYPE": "Prescott"}]):
        env = {**os.environ, **extra}
        if k == 1:
            from numpy._core import _multiarray_umath as mu
            if not mu.__cpu_features__.get("X86_V3"):
                env.pop("NPY_DISABLE_CPU_FEATURES")
        out = tmp_path / f"out{k}.npy"
        subprocess.run([sys.executable, str(script), str(out)], env=env, check=True,
                       capture_output=True)
        outs.append(np.load(out))
    assert np.isfinite(outs[0]).sum() > 100
    assert _bits_equal(np.nan_to_num(outs[0], nan=9.0), np.nan_to_num(outs[1], nan=9.0))
