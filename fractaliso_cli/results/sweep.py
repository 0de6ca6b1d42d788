"""A command at every value of one model parameter (`fractaliso sweep`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class SweepResult:
    """``values`` (k,) of ``parameter``; ``data``: name → array whose first axis is the
    parameter (cycle: period, omega0; psc: beta, beta_stderr; phase: phase (k, *grid));
    ``coords``: the other axes (phase: the grid's); ``status`` (k,) 0 ok, 1 no result."""

    of: str
    parameter: str
    model: str
    values: np.ndarray
    data: dict[str, np.ndarray]
    status: np.ndarray
    coords: dict[str, np.ndarray] = field(default_factory=dict)
    variables: tuple[str, ...] = ()  # the model's state variables
    how: list[str] = field(default_factory=list)  # per value: "computed" or "reused"
    wall_s: float = 0.0
