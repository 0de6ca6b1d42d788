"""The observable and a configured ω0 checked on the cycle before anything is integrated.

g must have a first harmonic on the cycle (:mod:`..analysis.harmonic`): otherwise every phase
is noise, so the run is refused as bad input.  A configured ω0 that differs from the cycle's
frequency by Δω moves every phase by up to |Δω| T over the horizon T, which is only warned of.
The cycle is sampled without the observable's kernels (:func:`.cycles.cycle_sample`), so a
refused observable costs no compilation.
"""

from __future__ import annotations

import json
import logging

import numpy as np

from ..analysis.cycle import CycleNotFound, CycleSample
from ..analysis.harmonic import MIN_FIRST_HARMONIC, first_harmonic
from ..config import Config, ConfigError
from ..models import Model
from .cycles import configured_omega0, cycle_sample, observable_of_config

LOG = logging.getLogger("fractaliso")

_DONE: set[str] = set()  # the configs checked in this process (a psc run asks twice)


def check_observable(cfg: Config, model: Model, params: np.ndarray) -> None:
    """Raise ConfigError if g (phase.observable, else model.observable) is not finite on the
    cycle or has no first harmonic there; warn if a configured ω0 moves the phases by more
    than check.threshold over the horizon (once per process and config).  Where no cycle is
    found from the start, warn that g is not checked."""
    key = json.dumps([model.name, getattr(model, "cache_key", ""), [float(v) for v in params],
                      cfg.cycle.model_dump(), cfg.phase.model_dump(), cfg.check.threshold],
                     default=repr)
    if key in _DONE:
        return
    try:
        sample = cycle_sample(cfg, model, params)
    except (CycleNotFound, ValueError) as exc:
        # No cycle to check g on (a map without an invariant circle, a model without a start
        # point): the run goes on, and says itself what fails.
        why = f"{exc.field}: {exc.message}" if isinstance(exc, ConfigError) else str(exc)
        LOG.warning(f"warning: the observable is not checked on the cycle ({why})")
        _DONE.add(key)
        return
    _judge(cfg, model, params, sample)
    omega0, source = configured_omega0(cfg, model)
    if source in ("config", "model.omega0"):
        horizon = cfg.phase.horizon if cfg.phase.horizon is not None else model.horizon
        _warn_drift(omega0, sample.omega0, float(horizon), source, cfg.check.threshold)
    _DONE.add(key)


def _judge(cfg: Config, model: Model, params: np.ndarray, sample: CycleSample) -> None:
    observable = observable_of_config(cfg, model)
    field = "phase.observable" if cfg.phase.observable is not None else "model.observable"
    variables = ", ".join(model.variables)
    check = first_harmonic(observable.values(sample.points, params), sample.phases,
                           sample.weights)
    if check.nonfinite >= 0:
        x = sample.points[check.nonfinite]
        at = ", ".join(f"{v} = {x[i]:.6g}" for i, v in enumerate(model.variables))
        raise ConfigError(field, f"g = {observable.text} is not finite on the cycle (at {at}), "
                          "so no Fourier average of it is; give an observable that is finite "
                          f"on the cycle, such as a variable of the model ({variables})")
    if not check.passed:
        constant = " (g is constant on the cycle)" if check.constant else ""
        raise ConfigError(field, f"g = {observable.text} has no first harmonic on the cycle"
                          f"{constant}: |c1| / rms(g - <g>) = {check.ratio:.2e}, below "
                          f"{MIN_FIRST_HARMONIC:g}, where c1 is the first Fourier coefficient "
                          "of g along the cycle; the Fourier average at omega0 then is "
                          "integration error and every phase would be noise.  A cycle "
                          "symmetric under a map that leaves the first harmonic of g zero "
                          "(Van der Pol's (x, y) -> (-x, -y) and g = x**2) needs an observable "
                          f"without that symmetry, such as a variable of the model ({variables})")


def _warn_drift(omega0: float, measured: float, horizon: float, source: str,
                threshold: float) -> None:
    drift = abs(omega0 - measured) * horizon
    if drift <= threshold:
        return
    name = "phase.omega0" if source == "config" else "model.omega0"
    LOG.warning(f"warning: {name} = {omega0:.10g} differs from the cycle's measured frequency "
                f"{measured:.10g}: over the horizon T = {horizon:g} every phase moves by up to "
                f"|d omega0| T = {drift:.2e} rad, more than check.threshold = {threshold:g} rad; "
                f"set phase.omega0 = \"computed\" (or {measured:.12g}) to use the cycle's")
