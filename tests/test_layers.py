"""Dependencies run one way (ARCHITECTURE.md): every import inside the package goes to a lower
layer or stays in its own package, and no package's modules import each other in a circle.

Imports are read with ``ast`` (relative ones resolved against the importing module), at module
level and inside functions alike: a lazy import is still a dependency.
"""

import ast
import textwrap
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "fractaliso_cli"

# Higher layers may import lower ones; packages on the same layer may not import each other.
LAYERS = {
    "__main__": 10,
    "cli": 9, "api": 9,
    "reproduce": 8,
    "commands": 7,
    "experiments": 6,
    "io": 5, "plots": 5,
    "results": 4,
    "config": 3,
    "execution": 2.5,
    "analysis": 2,
    "integrate": 1,
    "models": 0.5,
    "portable": 0.25, "fingerprint": 0.25,
    "paper": 0, "closed_forms": 0, "__init__": 0,
}
# Modules that import nothing of the package, on a layer of their own below their folder's:
# vmath is the kernels' math and the models' (which sit below integrate) too.
LEAF_MODULES = {"integrate.vmath": 0.25}
LAYERS.update(LEAF_MODULES)
# Compute packages take arrays and return dataclasses: no CLI, schema, file or figure library.
COMPUTE = ["models", "integrate", "analysis"]
FORBIDDEN_THIRD_PARTY = {"typer", "pydantic", "h5py", "matplotlib", "yaml"}


def _unit(module: str) -> str:
    """The layer unit of a dotted module name inside the package: a leaf module, or its first
    component."""
    leaf = next((m for m in LEAF_MODULES if module == m or module.startswith(m + ".")), None)
    return leaf or module.split(".")[0]


def module_name(path: Path, root: Path = PKG) -> str:
    rel = path.relative_to(root).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__" and len(parts) > 1:
        parts = parts[:-1]
    return ".".join(parts)


def imports(path: Path, root: Path = PKG, top_level_only: bool = False):
    """(target, is_internal, lineno) for every import in ``path``; internal targets are dotted
    names relative to the package root, relative imports resolved."""
    tree = ast.parse(path.read_text())
    here = module_name(path, root).split(".")
    is_pkg = path.name == "__init__.py"
    nodes = tree.body if top_level_only else ast.walk(tree)
    for node in nodes:
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith(root.name + "."):
                    yield a.name.split(".", 1)[1], True, node.lineno
                else:
                    yield a.name, False, node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                name = node.module or ""
                if name == root.name or name.startswith(root.name + "."):
                    base = name.split(".", 1)[1] if "." in name else ""
                    for a in node.names:
                        yield (f"{base}.{a.name}" if base else a.name), True, node.lineno
                else:
                    yield name, False, node.lineno
                continue
            package = here if is_pkg else here[:-1]
            up = package[:len(package) - (node.level - 1)] if node.level > 1 else package
            base = ".".join([*up, *(node.module.split(".") if node.module else [])])
            for a in node.names:
                yield (f"{base}.{a.name}" if base else a.name), True, node.lineno


def layer_violations(root: Path = PKG, layers: dict = LAYERS) -> list[str]:
    problems = []
    for path in sorted(root.rglob("*.py")):
        source = module_name(path, root)
        src_unit = _unit(source)
        if src_unit not in layers:
            problems.append(f"{path.relative_to(root)}: package {src_unit!r} has no layer")
            continue
        for target, internal, line in imports(path, root):
            if not internal:
                continue
            dst_unit = _unit(target)
            path_of = dst_unit.replace(".", "/")
            if not (root / path_of).is_dir() and not (root / f"{path_of}.py").exists():
                dst_unit = "__init__"  # "from .. import __version__": the package itself
            if dst_unit == src_unit:
                continue
            if dst_unit not in layers:
                problems.append(f"{path.relative_to(root)}:{line} imports {target}, which has "
                                "no layer")
            elif layers[dst_unit] >= layers[src_unit]:
                problems.append(f"{path.relative_to(root)}:{line} imports {target}: "
                                f"{src_unit} (layer {layers[src_unit]}) may not import "
                                f"{dst_unit} (layer {layers[dst_unit]})")
    return problems


def import_cycles(root: Path = PKG) -> list[list[str]]:
    """Circles among module-level imports (those that run at import time)."""
    modules = {module_name(p, root): p for p in root.rglob("*.py")}
    graph = {}
    for name, path in modules.items():
        targets = set()
        for target, internal, _ in imports(path, root, top_level_only=True):
            if not internal:
                continue
            # "from .x import y": y may be a module of package x or a name in module x
            while target and target not in modules:
                target = target.rpartition(".")[0]
            if target and target != name:
                targets.add(target)
        graph[name] = targets
    cycles, state = [], {}

    def visit(node, stack):
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                cycles.append(stack[stack.index(nxt):] + [nxt])
            elif nxt not in state:
                visit(nxt, stack)
        stack.pop()
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [])
    return cycles


def test_no_upward_imports():
    assert layer_violations() == []


def test_no_import_circles():
    assert import_cycles() == []


@pytest.mark.parametrize("package", COMPUTE)
def test_compute_packages_import_no_cli_schema_files_or_figures(package):
    for path in (PKG / package).rglob("*.py"):
        for name, internal, line in imports(path):
            if not internal:
                assert name.split(".")[0] not in FORBIDDEN_THIRD_PARTY, f"{path}:{line} {name}"


def _plant(tmp_path, files: dict[str, str]) -> Path:
    root = tmp_path / "fractaliso_cli"
    for rel, text in files.items():
        p = root / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(textwrap.dedent(text))
    return root


def test_a_planted_upward_import_is_found(tmp_path):
    root = _plant(tmp_path, {
        "__init__.py": "",
        "models/__init__.py": "",
        "models/base.py": "from .. import paper\n",
        "models/bad.py": "def f():\n    from ..integrate import api\n",
        "integrate/__init__.py": "",
        "integrate/api.py": "from ..models.base import x\n",
        "plots/x.py": "from fractaliso_cli.experiments import phase\n",
        "experiments/__init__.py": "",
        "experiments/phase.py": "",
        "paper.py": "",
    })
    found = layer_violations(root)
    assert any("models/bad.py:2 imports integrate.api" in p for p in found), found
    assert any("plots/x.py:1 imports experiments.phase" in p for p in found), found
    assert not any("integrate/api.py" in p or "models/base.py" in p for p in found), found


def test_a_planted_circle_is_found(tmp_path):
    root = _plant(tmp_path, {
        "__init__.py": "",
        "analysis/__init__.py": "",
        "analysis/a.py": "from .b import g\n",
        "analysis/b.py": "from . import a\n",
    })
    assert import_cycles(root) == [["analysis.a", "analysis.b", "analysis.a"]]
