"""Dependencies run one way: compute packages never import the CLI, config, IO or plotting."""

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "fractaliso_cli"
COMPUTE = ["models", "integrate", "analysis"]
FORBIDDEN = {"typer", "pydantic", "h5py", "matplotlib", "yaml"}
FORBIDDEN_LOCAL = {"cli", "config", "io", "plots", "experiments", "execution"}


def _imports(path: Path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, 0
        elif isinstance(node, ast.ImportFrom):
            yield node.module or "", node.level


@pytest.mark.parametrize("package", COMPUTE)
def test_compute_layer_imports(package):
    for path in (PKG / package).rglob("*.py"):
        for name, level in _imports(path):
            top = name.split(".")[0]
            assert top not in FORBIDDEN, f"{path.name} imports {name}"
            local = name.split(".")[0] if level == 2 else (
                name.split(".")[1] if name.startswith("fractaliso_cli.") else "")
            assert local not in FORBIDDEN_LOCAL, f"{path.name} imports {name}"


def _absolute(path: Path, name: str, level: int) -> str:
    """The absolute module name of an import in ``path`` (resolving ``from ..x import``)."""
    if level == 0:
        return name
    package = list(path.relative_to(PKG.parent).with_suffix("").parts[:-1])
    base = package[:len(package) - (level - 1)]
    return ".".join([*base, name] if name else base)


def test_models_import_nothing_above_them():
    """models is the bottom layer: it never imports integrate (which imports models) nor
    anything above it, at any depth of its sub-packages."""
    above = {"integrate", "analysis", "execution", "experiments", "commands", "cli", "config",
             "io", "plots", "reproduce"}
    for path in (PKG / "models").rglob("*.py"):
        for name, level in _imports(path):
            parts = _absolute(path, name, level).split(".")
            if parts[0] == "fractaliso_cli" and len(parts) > 1:
                assert parts[1] not in above, f"{path.relative_to(PKG)} imports {name}"
