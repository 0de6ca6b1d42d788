"""Several psc results in one figure (paper Figs. 10 and 11): `fractaliso overlay` and the
combined figures of `fractaliso reproduce`."""

from __future__ import annotations

from pathlib import Path

from .base import CommandError


def draw_overlay(results: list[Path], output: Path, *, title: str | None = None) -> list[dict]:
    """Draw the ⟨f⟩(ε) curves of the psc ``results`` in one figure at ``output``; the curves
    drawn (label, β, its error, the paper's β), by increasing β.  CommandError (exit 2) for a
    file that is not a readable psc result."""
    from ..io.results import read_psc_curve
    from ..plots.figure import save
    from ..plots.psc import plot_overlay

    curves = []
    for path in results:
        try:
            curves.append(read_psc_curve(path))
        except (OSError, KeyError) as exc:
            raise CommandError(f"{path} is not a readable psc result file ({exc})", 2) from None
    curves.sort(key=lambda c: c["beta"])
    output.parent.mkdir(parents=True, exist_ok=True)
    save(plot_overlay(curves, title=title), output)
    return curves
