"""fractaliso: asymptotic phases, isochrons and phase sensitivity of limit-cycle systems.

The commands are functions returning an ``xarray.Dataset`` (:mod:`fractaliso_cli.api`):
``fractaliso_cli.phase(config, profile=None, out=None, workers=None, **overrides)`` and
likewise ``cycle``, ``psc``, ``place``, ``study``, ``sweep``, ``ftle``, ``trajectories``, ``prc``,
``network``; ``open_result(path)`` reads any result file back.  They are imported on first
use, so ``import fractaliso_cli`` stays light.
"""

__version__ = "0.1.0"

_API = ("cycle", "ftle", "network", "open_result", "phase", "place", "prc", "psc", "study",
        "sweep", "trajectories")


def __getattr__(name: str):
    if name in _API:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'fractaliso_cli' has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *_API])
