"""Matplotlib drawings of floor plans: cells, wall and furniture polygons, a metre scale bar."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # figures are written to files; no display on the machines piprl runs on
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap
from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

from piprl.world.floorplan import CellClass, FloorPlan

# one colour per CellClass value: wall, navigable, border, furniture, unknown
_CELL_COLOURS = ListedColormap(["#3b3b3b", "#ffffff", "#d9d9d9", "#c49a6c", "#9fb3c8"])


def draw_floorplan(ax: Axes, plan: FloorPlan, polygons: bool = True) -> None:
    """Draw the grid in world metres, optionally outlining wall (black) and furniture (brown) polygons."""
    x0, x1, y0, y1 = plan.extent_m
    ax.imshow(plan.cells, cmap=_CELL_COLOURS, vmin=-0.5, vmax=len(CellClass) - 0.5,
              extent=(x0, x1, y0, y1), interpolation="nearest", origin="upper")
    if polygons:
        for kind, colour in (("wall", "#000000"), ("furniture", "#7a4b1f")):
            for poly in plan.obstacle_polygons(kind):
                for ring in [poly.exterior, *poly.interiors]:
                    xy = np.asarray(ring.coords)
                    ax.plot(xy[:, 0], xy[:, 1], color=colour, lw=0.8)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")


def crop_to_free(ax: Axes, plan: FloorPlan, margin_m: float = 1.0) -> None:
    """Zoom the axes onto the free region of the plan."""
    X, Y = plan.cell_centres_m
    xs, ys = X[plan.free], Y[plan.free]
    if xs.size:
        x0, x1, y0, y1 = plan.extent_m
        ax.set_xlim(max(x0, xs.min() - margin_m), min(x1, xs.max() + margin_m))
        ax.set_ylim(max(y0, ys.min() - margin_m), min(y1, ys.max() + margin_m))


def add_scale_bar(ax: Axes, length_m: float = 2.0) -> None:
    ax.add_artist(AnchoredSizeBar(ax.transData, length_m, f"{length_m:g} m", "lower right", pad=0.5,
                                  frameon=True, size_vertical=length_m / 40))


def save_map_figure(plan: FloorPlan, out: str | Path, title: str | None = None) -> Path:
    """Write a PNG of the floor plan with its wall/furniture polygons and a scale bar; returns its path."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7, 7))
    draw_floorplan(ax, plan)
    crop_to_free(ax, plan)
    add_scale_bar(ax)
    ax.set_title(title or plan.name)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
