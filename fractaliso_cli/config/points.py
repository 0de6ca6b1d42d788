"""Explicit initial states of a ``[grid]``: ``points`` in the config or ``points_file``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .schema import ConfigError, GridSpec


def read_points(grid: GridSpec, dim: int, field: str = "grid", path: str = "") -> np.ndarray:
    """The (n, dim) initial states of ``grid`` (it has ``points`` or ``points_file``); a
    ConfigError names the field when they cannot be read, have the wrong width or are not
    finite."""
    if grid.points is not None:
        where, rows = f"{field}.points", grid.points
        bad = next((i for i, r in enumerate(rows) if len(r) != dim), None)
        if bad is not None:
            raise ConfigError(f"{where}.{bad}", f"a point gives every variable: {dim} values, "
                              f"not {len(rows[bad])}", path)
        states = np.array(rows, dtype=np.float64).reshape(-1, dim)
    else:
        where, file = f"{field}.points_file", Path(grid.points_file)
        try:
            if file.suffix.lower() == ".npy":
                states = np.load(file, allow_pickle=False)
            elif file.suffix.lower() == ".csv":
                states = np.loadtxt(file, delimiter=",", comments="#", ndmin=2)
            else:
                raise ConfigError(where, f"{file} is neither .npy nor .csv", path)
        except (OSError, ValueError) as exc:
            raise ConfigError(where, f"cannot read {file} ({exc})", path) from None
        states = np.asarray(states, dtype=np.float64)
        if states.ndim == 1 and states.size == dim:
            states = states[None, :]
        if states.ndim != 2 or states.shape[1] != dim:
            raise ConfigError(where, f"{file} must hold one state of {dim} values per row, "
                              f"not an array of shape {states.shape}", path)
    if states.shape[0] == 0:
        raise ConfigError(where, "give at least one point", path)
    if not np.all(np.isfinite(states)):
        row = int(np.flatnonzero(~np.all(np.isfinite(states), axis=1))[0])
        raise ConfigError(where, f"point {row} is not finite: {list(states[row])}", path)
    return np.ascontiguousarray(states)
