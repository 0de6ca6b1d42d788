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
