"""fractaliso: asymptotic phases, isochrons and phase sensitivity of limit-cycle systems."""

__version__ = "0.1.0"
