"""Batches on one lane while their lane kernels compile in the background (warmup)."""

from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys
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


class _GatedChild:
    """A background compile that runs in this process, from the pickled request a real
    child gets, once ``gate`` is set; until then it is running (poll() is None)."""

    def __init__(self, payload: bytes, gate: threading.Event):
        self.request = pickle.loads(payload)
        self.done = threading.Event()
        threading.Thread(target=self._compile, args=(gate,), daemon=True).start()

    def _compile(self, gate):
        gate.wait(60)
        warmup.compile_request(*self.request)
        self.done.set()

    def poll(self):
        return 0 if self.done.is_set() else None


@pytest.fixture
def cold(monkeypatch):
    """Lane kernels "not compiled" until their background compile has started; that compile
    finishes once ``gate`` is set (the real readiness check afterwards)."""
    monkeypatch.delenv(ENV_VAR, raising=False)
    monkeypatch.setattr(warmup, "_CHILDREN", {})
    gate = threading.Event()
    real_ready = warmup.ready
    monkeypatch.setattr(warmup, "_spawn", lambda payload: _GatedChild(payload, gate))
    monkeypatch.setattr(warmup, "ready", lambda k: k in warmup._CHILDREN and real_ready(k))
    yield gate
    gate.set()
    warmup.wait(60)


def test_auto_lanes_start_on_one_lane_then_switch(cold):
    x0 = _x0()
    ref = _averages(x0, host_lanes())
    first = _averages(x0, "auto")
    assert first.lanes == 1 and len(warmup._CHILDREN) == 1
    (child,) = warmup._CHILDREN.values()
    assert child.request[1:3] == (INTEG.method, host_lanes())
    _same(first, ref)
    t0 = time.perf_counter()
    assert _averages(x0, "auto").lanes == 1  # still compiling: no second child
    assert time.perf_counter() - t0 < 30
    assert len(warmup._CHILDREN) == 1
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
    assert not warmup._CHILDREN


def test_chunks_record_the_lanes_they_ran(cold, monkeypatch):
    """The first chunks run on one lane, the later on the lanes: per-row counts tell, the
    phases are the lane run's bits."""
    calls = []

    def ready(kernel):
        calls.append(kernel)
        if len(calls) == 3:
            cold.set()
            warmup.wait(60)
        return kernel in warmup._CHILDREN and warmup._CHILDREN[kernel].poll() is not None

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


def test_a_detached_child_compiles_the_lane_kernel_into_the_disk_cache(tmp_path):
    """End to end, in a fresh process with empty caches: a map batch runs on one lane and
    starts the child; the run does not wait for it; once the child has finished, the lane
    kernel loads from the disk cache and gives the same bits."""
    script = """
import json, numpy as np
from fractaliso_cli.integrate import api, warmup
from fractaliso_cli.integrate.lanes import host_lanes
from fractaliso_cli.models import get_model
m = get_model("mezic_map")
x0 = np.column_stack([np.linspace(0.05, 0.9, 40), np.linspace(0.1, 0.95, 40)])
run = lambda: api.map_fourier_averages(m, x0, m.parameter_vector(), omega=1.0,
                                       observable=0, n_iter=300)
first = run()
kernel = api.kernels(m, api.MAP_METHOD, host_lanes()).map_fourier_batch
running = not warmup.ready(kernel)
assert warmup.wait(300)
later = run()
print(json.dumps({"first": first.lanes, "running": running, "later": later.lanes,
                   "same": bool(np.array_equal(first.average, later.average)),
                   "on_disk": warmup.cached_on_disk(kernel)}))
"""
    env = {**os.environ, "FRACTALISO_CACHE_DIR": str(tmp_path / "kernels"),
           "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    env.pop(ENV_VAR, None)
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                         text=True, timeout=600, check=True)
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got == {"first": 1, "running": True, "later": host_lanes(), "same": True,
                   "on_disk": True}
    assert "ready in" in (tmp_path / "kernels" / "kernels" / "warmup.log").read_text()


def test_a_child_loads_a_request_whose_model_is_generated():
    """A gradient's variational model lives in a generated module that only the parent has
    imported: unpickled in a fresh process, it builds that module again."""
    from fractaliso_cli.analysis.variational import variational_model

    model = variational_model(MODEL)
    payload = pickle.dumps((model, "DOP853", host_lanes(), None, "fourier_batch", ()))
    script = ("import pickle, sys; from fractaliso_cli.integrate import api; "
              "r = pickle.loads(sys.stdin.buffer.read()); "
              "print(r[0].name, api.kernels(r[0], r[1], r[2]).__name__)")
    out = subprocess.run([sys.executable, "-c", script], input=payload, capture_output=True,
                         timeout=300, check=True)
    kernel_module = api.kernels(model, "DOP853", host_lanes()).__name__
    assert out.stdout.decode().split() == [model.name, kernel_module]
