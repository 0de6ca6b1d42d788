import numpy as np
import pytest


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)


@pytest.fixture
def lanes_compiled_first(monkeypatch):
    """Auto-lane batches compile their lane kernels before running, as on a warm cache,
    instead of starting on one lane while they compile (integrate/warmup.py): for tests that
    assert which lane count ran."""
    from fractaliso_cli.integrate import warmup

    monkeypatch.setattr(warmup, "ready", lambda kernel: True)
