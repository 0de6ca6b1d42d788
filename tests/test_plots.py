"""Figures: titles, colour bars, line styles, legends and text that does not overlap.

The results are small stand-ins built here (the plot functions read only their attributes), so
these tests compile no kernels.
"""

from __future__ import annotations

import math
from itertools import combinations
from pathlib import Path
from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402
from matplotlib.text import Text  # noqa: E402

from fractaliso_cli.config import ConfigError, PlotSpec, load_config  # noqa: E402
from fractaliso_cli.models import get_model  # noqa: E402
from fractaliso_cli.plots.ftle import plot_ftle  # noqa: E402
from fractaliso_cli.plots.phase import plot_phase  # noqa: E402
from fractaliso_cli.plots.prc import plot_prc  # noqa: E402
from fractaliso_cli.plots.psc import plot_overlay  # noqa: E402

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
PHASE_LABELS = ["0", "π/2", "π", "3π/2", "2π"]


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _overlapping(texts, renderer) -> list[tuple[str, str]]:
    """Pairs of visible, non-empty texts whose rendered bounding boxes overlap (the text
    itself: an annotation's leader line is left out)."""
    shown = [t for t in texts if t.get_visible() and t.get_text()]
    boxes = [Text.get_window_extent(t, renderer) for t in shown]
    return [(shown[a].get_text(), shown[b].get_text())
            for a, b in combinations(range(len(shown)), 2) if boxes[a].overlaps(boxes[b])]


def _tick_labels(axis):
    return axis.get_ticklabels(which="both")


def _phase_result(model_name: str, coords: dict, phase: np.ndarray, cycle_points=None,
                  fixed=None):
    model = get_model(model_name)
    cycle = SimpleNamespace(points=cycle_points) if cycle_points is not None else None
    return SimpleNamespace(problem=SimpleNamespace(model=model), coords=coords,
                           fixed=fixed or {}, phase=phase, cycle=cycle)


def _map_result():
    """fig1b_map's analytic phase on the unit square, and its attractor x = ν0 in phase order
    (starting mid-square, so y wraps through 1 → 0 once)."""
    xs, ys = np.linspace(0, 1, 40), np.linspace(0, 1, 40)
    x, y = np.meshgrid(xs, ys, indexing="ij")
    phase = (2 * np.pi * (y + (x - 0.5613) / (1 - 0.0612))) % (2 * np.pi)
    t = (0.3 + np.arange(400) / 400) % 1.0
    points = np.column_stack([np.full_like(t, 0.5613), t])
    return _phase_result("fig1b_map", {"x": xs, "y": ys}, phase, points)


def _lorenz_result():
    xs, ys = np.linspace(-60, 60, 30), np.linspace(-160, 160, 30)
    x, y = np.meshgrid(xs, ys, indexing="ij")
    phase = np.arctan2(y / 100, x / 50) % (2 * np.pi)
    s = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    points = np.column_stack([48 * np.cos(s), 97 * np.sin(s), np.full_like(s, 319.0)])
    return _phase_result("lorenz", {"x": xs, "y": ys}, phase, points, fixed={"z": 319.0})


# --- Fig. 1(b), 2(c), 5(a): phase portraits -------------------------------------------------

def test_map_attractor_dashed_black_with_legend():
    fig = plot_phase(_map_result(), isochrons=2)
    ax = fig.axes[0]
    cycle = [ln for ln in ax.get_lines() if ln.get_label() == "attractor Γ"]
    assert len(cycle) == 1
    line = cycle[0]
    assert line.get_linestyle() == "--"
    assert matplotlib.colors.to_hex(line.get_color()) == "#000000"
    # The wrap of y through 1 → 0 is a break of the curve, not a line across the square.
    y = line.get_ydata()
    assert np.isnan(y).sum() == 1
    assert np.nanmax(np.abs(np.diff(y))) < 0.05
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["attractor Γ"]


def test_ode_cycle_dashed_black_isochrons_black_cyclic_colormap():
    fig = plot_phase(_lorenz_result(), isochrons=3)
    ax = fig.axes[0]
    line, = [ln for ln in ax.get_lines() if ln.get_label() == "limit cycle Γ"]
    assert line.get_linestyle() == "--"
    assert matplotlib.colors.to_hex(line.get_color()) == "#000000"
    assert np.allclose(line.get_xydata()[0], line.get_xydata()[-1])  # closed
    for cs in ax.collections[1:]:  # the isochrons
        assert np.allclose(cs.get_edgecolor()[:, :3], 0.0)
    mesh = ax.collections[0]
    cmap = mesh.get_cmap()
    assert np.allclose(cmap(0.0), cmap(1.0), atol=0.1)  # cyclic: Θ = 0 and 2π look alike
    assert mesh.get_clim() == (0.0, 2 * np.pi)
    cbar = fig.axes[1]
    assert [t.get_text() for t in cbar.get_yticklabels()] == PHASE_LABELS


def test_closeup_regions_drawn_as_labelled_rectangles():
    spec = PlotSpec(closeups=[{"x": [-50.5, -47.0], "y": [98.0, 102.0], "label": "Fig. 2(d)"}])
    fig = plot_phase(_lorenz_result(), isochrons=0, closeups=spec.closeups)
    ax = fig.axes[0]
    rects = [p for p in ax.patches if isinstance(p, Rectangle)]
    assert len(rects) == 1
    r = rects[0]
    assert (r.get_x(), r.get_y()) == (-50.5, 98.0)
    assert (r.get_width(), r.get_height()) == pytest.approx((3.5, 4.0))
    assert "Fig. 2(d)" in [t.get_text() for t in ax.texts]
    # The rectangle does not change the view.
    assert ax.get_xlim() == (-60.0, 60.0) and ax.get_ylim() == (-160.0, 160.0)


def test_closeup_region_needs_increasing_bounds(tmp_path):
    cfg = tmp_path / "bad.toml"
    cfg.write_text('name = "bad"\n[model]\nname = "vdp"\n[plot]\n'
                   'closeups = [{ x = [1.0, 0.0], y = [0.0, 1.0] }]\n')
    with pytest.raises(ConfigError, match="plot.closeups"):
        load_config(cfg)


@pytest.mark.parametrize("overview, closeup", [("lorenz_z319", "lorenz_closeup"),
                                                ("mezic_map", "mezic_map_closeup")])
def test_shipped_overviews_mark_their_closeup_windows(overview, closeup):
    over, _ = load_config(CONFIGS / f"{overview}.toml")
    close, _ = load_config(CONFIGS / f"{closeup}.toml")
    (name_x, ax_x), (name_y, ax_y) = close.grid.axes.items()
    assert list(over.grid.axes) == [name_x, name_y]
    region, = over.plot.closeups
    assert region.x == [ax_x.start, ax_x.stop] and region.y == [ax_y.start, ax_y.stop]
    assert region.label


# --- Figs. 4 and 7: FTLE ------------------------------------------------------------------

def _ftle_result(model_name, fixed):
    xs, ys = np.linspace(0, 1, 20), np.linspace(0, 1, 20)
    x, y = np.meshgrid(xs, ys, indexing="ij")
    return SimpleNamespace(model=get_model(model_name), horizon=35.0, threshold=0.1,
                           coords={"x": xs, "y": ys}, fixed=fixed, ftle=0.2 * x * y)


def test_ftle_title_has_no_empty_parentheses_without_fixed_variables():
    fig = plot_ftle(_ftle_result("mezic_map", {}))
    title = fig._suptitle.get_text()
    assert "()" not in title and title.endswith("finite-time Lyapunov exponent")
    fig = plot_ftle(_ftle_result("lorenz", {"z": 319.0}))
    assert fig._suptitle.get_text().endswith("finite-time Lyapunov exponent (z = 319)")


def test_ftle_comparison_phase_colorbar_in_multiples_of_pi():
    res = _ftle_result("lorenz", {"z": 319.0})
    phase = {"coords": [res.coords["x"], res.coords["y"]],
             "phase": (7.0 * res.ftle) % (2 * np.pi)}
    fig = plot_ftle(res, phase=phase)
    bars = [a for a in fig.axes if a.get_ylabel() == "asymptotic phase Θ"]
    assert len(bars) == 1
    assert [t.get_text() for t in bars[0].get_yticklabels()] == PHASE_LABELS
    assert bars[0].get_yticks() == pytest.approx([0, math.pi / 2, math.pi, 1.5 * math.pi,
                                                  2 * math.pi])


# --- Fig. 12: PRC -------------------------------------------------------------------------

def _box(columns, dimension):
    columns = np.asarray(columns)
    return SimpleNamespace(columns=columns, counts=3.0 * columns.astype(float) ** dimension,
                           dimension=dimension, stderr=0.03, fit=(0, len(columns) - 1))


def _prc_curve(start, stop, n, columns, dimension, rng):
    theta = np.linspace(start, stop, n)
    states = np.column_stack([np.sin(5 * theta), np.cos(theta)])
    return SimpleNamespace(theta=theta, z=rng.uniform(-1, 1, (1, n)), states=states,
                           window=(start, stop), box=[_box(columns, dimension)])


@pytest.mark.parametrize("columns", [[4, 8, 16, 32, 64], [3, 5, 9, 17, 33, 65, 129, 257, 513]])
def test_prc_box_counting_tick_labels_do_not_overlap(rng, columns):
    res = SimpleNamespace(
        full=_prc_curve(0, 2 * np.pi, 300, columns, 1.58, rng),
        closeup=_prc_curve(1.0, 1.5, 100, columns[:-1], 1.1, rng),
        problem=SimpleNamespace(model=SimpleNamespace(title="ML (E)", variables=["V", "w"])),
        amplitudes=np.array([1.0]), direction=np.array([1.0, 0.0]), direction_label="V",
        beta=0.31, beta_source="paper (Fig. 11)", omega0_source="computed", check_error=3e-9)
    fig = plot_prc(res)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    panel_c = [a for a in fig.axes if a.get_title().startswith("(c)")][0]
    labels = _tick_labels(panel_c.xaxis)
    assert sum(bool(t.get_text()) for t in labels) >= 3
    assert _overlapping(labels, renderer) == []
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            assert _overlapping(_tick_labels(axis), renderer) == []


# --- Figs. 10 and 11: overlay ---------------------------------------------------------------

def _fig11_curves():
    eps = np.logspace(-10, -5, 11)
    out = []
    for name, alpha in (("Plant (P)", 1.0), ("HR (SW)", 0.99), ("ML (P)", 0.99),
                        ("ML (SW)", 0.85), ("ML (E)", 0.69), ("FR (E)", 0.38)):
        out.append(dict(label=f"{name}: phase sensitivity coefficient (Fig. 11)",
                        epsilon=eps, mean_f=2e-3 * eps ** alpha, alpha=alpha,
                        alpha_stderr=0.01, beta=1 - alpha, fit_range=(1e-10, 1e-6),
                        beta_paper=round(1 - alpha, 2)))
    return out


def test_overlay_one_legend_entry_per_curve_with_its_beta():
    curves = _fig11_curves()
    fig = plot_overlay(curves)
    texts = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert len(texts) == len(curves) == len(set(texts))
    for c, text in zip(curves, texts):
        name = c["label"].split(":")[0]
        assert text.startswith(f"{name}: β = {c['beta']:.2f}")
        assert "phase sensitivity coefficient" not in text  # the shared part is said once
    assert "phase sensitivity coefficient (Fig. 11)" in fig.axes[0].get_title()


def test_overlay_slope_labels_do_not_overlap():
    curves = _fig11_curves()
    fig = plot_overlay(curves)
    fig.canvas.draw()
    ax = fig.axes[0]
    slopes = [t for t in ax.texts if t.get_text().startswith("α = ")]
    assert sorted(t.get_text() for t in slopes) == sorted(f"α = {c['alpha']:.2f}"
                                                          for c in curves)
    renderer = fig.canvas.get_renderer()
    assert _overlapping(slopes, renderer) == []
    inside = ax.get_window_extent(renderer)
    for t in slopes:
        box = Text.get_window_extent(t, renderer)
        assert inside.x0 <= box.x0 and box.x1 <= inside.x1 + 1
        assert inside.y0 - 1 <= box.y0 and box.y1 <= inside.y1 + 1
