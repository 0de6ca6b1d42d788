"""The model registry: every command asks here, none keeps its own copy of an equation."""

from __future__ import annotations

from .base import Model

_REGISTRY: dict[str, Model] = {}


def register(model: Model) -> Model:
    """Add ``model`` to the registry; a duplicate name is an error."""
    if model.name in _REGISTRY:
        raise ValueError(f"model '{model.name}' is already registered")
    _REGISTRY[model.name] = model
    return model


def _load_builtin() -> None:
    """Import every built-in family (each registers its models on import); importing one of
    them directly first must not hide the others."""
    from . import continuous, maps, neurons  # noqa: F401


def get_model(name: str) -> Model:
    """The registered model called ``name`` (KeyError naming the choices if unknown)."""
    _load_builtin()
    try:
        return _REGISTRY[name]
    except KeyError:
        raise KeyError(
            f"unknown model '{name}'; available models: {', '.join(sorted(_REGISTRY))}"
        ) from None


def model_names() -> list[str]:
    _load_builtin()
    return sorted(_REGISTRY)


def all_models() -> list[Model]:
    _load_builtin()
    return [_REGISTRY[k] for k in sorted(_REGISTRY)]
