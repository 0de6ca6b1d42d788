"""fractaliso: asymptotic phases, isochrons and phase sensitivity of limit-cycle systems.

Every declared command (:data:`fractaliso_cli.commands.COMMANDS`: ``cycle``, ``phase``,
``psc``, ...) is a function returning an ``xarray.Dataset`` (:mod:`fractaliso_cli.api`):
``fractaliso_cli.phase(config, profile=None, out=None, workers=None, **overrides)``;
``open_result(path)`` reads any result file back.  They are imported on first use, so
``import fractaliso_cli`` stays light.
"""

__version__ = "0.1.0"



def _api_names() -> list[str]:
    from .api import __all__

    return __all__


def _is_submodule(name: str) -> bool:
    import pkgutil

    return any(m.name == name for m in pkgutil.iter_modules(__path__))


def __getattr__(name: str):
    # A submodule not yet imported is not an API function (`from . import portable`).
    if not name.startswith("_") and not _is_submodule(name) and name in _api_names():
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'fractaliso_cli' has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *_api_names()])
