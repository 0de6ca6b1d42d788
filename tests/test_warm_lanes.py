"""Batches on one lane while their lane kernels compile in the background (warmup)."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from fractaliso_cli.analysis.phase import PhaseProblem
from fractaliso_cli.execution.phases import run_phases
from fractaliso_cli.integrate import api, warmup
from fractaliso_cli.integrate.api import Integrator, ode_fourier_averages
from fractaliso_cli.integrate.lanes import ENV_VAR, auto_lanes, host_lanes
from fractaliso_cli.models import get_model

MODEL = get_model("vdp")
INTEG = Integrator("DOP853", 1e-6, 1e-50)


def _x0(n=13):
    return np.column_stack([np.linspace(-2.0, 2.0, n), np.linspace(1.5, -1.0, n)])


def _averages(x0, lanes):
    return ode_fourier_averages(MODEL, x0, MODEL.parameter_vector(), omega=0.942958,
                                observable=1, t_end=20.0, t_window=0.0, integrator=INTEG,
                                lanes=lanes)


def _same(a, b):
    for field in ("average", "status", "nfev", "final_state"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))


@pytest.fixture
def cold(monkeypatch):
    """Lane kernels "not compiled" until their background compile has started; the compile
    holds numba's compiler lock, as a real one does, until ``gate`` is set (the real
    readiness check afterwards)."""
    from numba.core.compiler_lock import global_compiler_lock

    monkeypatch.delenv(ENV_VAR, raising=False)
    monkeypatch.setattr(warmup, "_THREADS", {})
    real_ready, real_compile = warmup.ready, warmup._compile
    gate = threading.Event()

    def gated(*args):
        with global_compiler_lock:
            gate.wait(60)
            real_compile(*args)

    monkeypatch.setattr(warmup, "ready", lambda k: k in warmup._THREADS and real_ready(k))
    monkeypatch.setattr(warmup, "_compile", gated)
    yield gate
    gate.set()
    warmup.wait(60)


def test_auto_lanes_start_on_one_lane_then_switch(cold):
    x0 = _x0()
    ref = _averages(x0, host_lanes())
    first = _averages(x0, "auto")
    assert first.lanes == 1 and len(warmup._THREADS) == 1
    _same(first, ref)
    t0 = time.perf_counter()
    assert _averages(x0, "auto").lanes == 1  # still compiling: no second thread
    assert time.perf_counter() - t0 < 30  # nor a wait for the compiler lock
    assert len(warmup._THREADS) == 1
    cold.set()
    assert warmup.wait(60)
    later = _averages(x0, "auto")
    assert later.lanes == ref.lanes == host_lanes()
    _same(later, ref)


def test_explicit_lanes_and_env_never_start_on_one_lane(cold, monkeypatch):
    x0 = _x0()
    assert _averages(x0, 8).lanes == 8
    monkeypatch.setenv(ENV_VAR, "4")
    assert not auto_lanes("auto")
    assert _averages(x0, "auto").lanes == 4
    monkeypatch.setenv(ENV_VAR, "auto")
    assert auto_lanes("auto") and not auto_lanes(8)
    assert not warmup._THREADS


def test_chunks_record_the_lanes_they_ran(cold, monkeypatch):
    """The first chunks run on one lane, the later on the lanes: per-row counts tell, the
    phases are the lane run's bits."""
    calls = []

    def ready(kernel):
        calls.append(kernel)
        if len(calls) == 3:
            cold.set()
            warmup.wait(60)
        return kernel in warmup._THREADS and not warmup._THREADS[kernel].is_alive()

    monkeypatch.setattr(warmup, "ready", ready)
    pb = PhaseProblem(MODEL, tuple(MODEL.parameter_vector()), 0.942958, 1, 20.0, "full",
                      INTEG, MODEL.domain_radius)
    x0 = _x0(20)
    got, stats = run_phases(pb, x0, workers=1, chunk_size=5, progress=False)
    ref, _ = run_phases(pb, x0, workers=1, chunk_size=20, progress=False)
    assert list(got.lanes) == [1] * 10 + [host_lanes()] * 10
    assert stats.lanes == (1, host_lanes())
    np.testing.assert_array_equal(got.phase, ref.phase)
    np.testing.assert_array_equal(got.nfev, ref.nfev)


def test_a_compiled_lane_kernel_is_seen_on_disk():
    """The readiness check reads numba's cache index for this numba version: a kernel that
    ran (and so was compiled or loaded, and saved) is found there."""
    _averages(_x0(), host_lanes())
    kernel = api.kernels(MODEL, INTEG.method, host_lanes()).fourier_batch
    assert kernel.signatures and warmup.cached_on_disk(kernel)
    assert warmup.ready(kernel)


def test_exit_waits_for_a_compile_in_progress(monkeypatch, capsys):
    done = threading.Event()
    worker = threading.Thread(target=lambda: (time.sleep(0.3), done.set()), daemon=True)
    monkeypatch.setattr(warmup, "_THREADS", {"kernel": worker})
    worker.start()
    warmup._finish_at_exit()
    assert done.is_set() and "finishing the background compile" in capsys.readouterr().err
    warmup._finish_at_exit()  # nothing running: silent
    assert capsys.readouterr().err == ""
