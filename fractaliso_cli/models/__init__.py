"""Models: the registry and one module per family (continuous, neurons, maps)."""

from .base import Model, ReferenceCycle
from .registry import all_models, get_model, model_names, register

__all__ = ["Model", "ReferenceCycle", "all_models", "get_model", "model_names", "register"]
