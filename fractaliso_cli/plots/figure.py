"""Writing a figure: every command's PNGs go through :func:`save`."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def save(fig, path, dpi: int = 150) -> None:
    """Write ``fig`` to ``path`` at ``dpi`` and free it."""
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
