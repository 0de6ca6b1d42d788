"""Kernels are keyed on what they compute: an edited model never runs its old compiled code.

numba's on-disk cache checks only the file of the function it compiles (the generated kernel
module), not the model module whose ``rhs`` is compiled into it, so the kernel module's name
must change with the model's source.
"""

import dataclasses
import importlib
import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from fractaliso_cli.analysis.phase import PhaseProblem, compute_phases
from fractaliso_cli.integrate import codegen
from fractaliso_cli.integrate.api import Integrator
from fractaliso_cli.models import get_model

PACKAGE = "fi_copied_models"
BUILTIN = "fractaliso_cli.models.continuous"  # not imported here: the registry loads it
X0 = np.array([[1.0, 0.5], [-2.0, 1.5]])


@pytest.fixture
def copied_vdp(tmp_path, monkeypatch):
    """The module of the built-in Van der Pol model, copied to a package of its own (with
    registration switched off), and a function writing it back after an edit."""
    monkeypatch.setenv("FRACTALISO_CACHE_DIR", str(tmp_path / "cache"))
    (tmp_path / PACKAGE).mkdir()
    (tmp_path / PACKAGE / "__init__.py").write_text("")
    source = Path(importlib.util.find_spec(BUILTIN).origin).read_text()
    source = source.replace("from .base import", "from fractaliso_cli.models.base import")
    source = source.replace("from ..paper import", "from fractaliso_cli.paper import")
    source = source.replace("from .registry import register",
                            "def register(model):\n    return model")
    path = tmp_path / PACKAGE / "continuous.py"
    path.write_text(source)
    monkeypatch.syspath_prepend(str(tmp_path))

    loaded_before = set(sys.modules)

    def forget():
        """A fresh process, as far as loading the copy goes: neither it nor the kernel
        modules made since the fixture started are imported."""
        for ident in [i for i in codegen._BY_KEY if i[0].startswith(PACKAGE)]:
            del codegen._BY_KEY[ident]
        for name in [n for n in sys.modules if n not in loaded_before
                     and n.startswith((PACKAGE, "_fractaliso_kernels_"))]:
            del sys.modules[name]
        importlib.invalidate_caches()

    yield path, source, forget
    forget()


def _phases(module: str) -> np.ndarray:
    model = dataclasses.replace(get_model("vdp"), module=module)
    importlib.import_module(module)
    problem = PhaseProblem(model, tuple(model.parameter_vector()), model.omega0_paper,
                           model.index("y"), 20.0, "full", Integrator("DOP853", 1e-8, 1e-300),
                           model.domain_radius)
    return compute_phases(problem, X0).phase


def test_the_key_follows_the_model_source(copied_vdp):
    path, source, forget = copied_vdp
    module = f"{PACKAGE}.continuous"
    importlib.import_module(module)
    key = codegen.kernel_key(module, "vdp_rhs", "vdp_jac")
    assert codegen.kernel_key(module, "vdp_rhs", "vdp_jac") == key  # stable
    assert set(codegen.model_sources(module)) >= {module, "fractaliso_cli.models.base"}
    path.write_text(source.replace("    mu = p[0]\n", "    mu = p[0]  # edited\n", 1))
    forget()
    importlib.import_module(module)
    assert codegen.kernel_key(module, "vdp_rhs", "vdp_jac") != key


def test_an_edited_model_gives_new_phases(copied_vdp):
    """Doubling a term of the Van der Pol right-hand side changes the phases, even with
    the first version's kernels compiled and cached on disk."""
    path, source, forget = copied_vdp
    module = f"{PACKAGE}.continuous"
    before = _phases(module)

    term = "dx[1] = mu * (1.0 - x[0] * x[0]) * x[1] - x[0]\n"
    assert term in source
    path.write_text(source.replace(term, term.replace("- x[0]\n", "- 2.0 * x[0]\n"), 1))
    forget()
    after = _phases(module)
    assert np.all(np.isfinite(after))
    assert np.max(np.abs(after - before)) > 1e-3

    forget()  # and the edited version is itself cached: the same numbers again
    np.testing.assert_array_equal(_phases(module), after)
