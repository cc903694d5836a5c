"""Matplotlib drawings shared by the command line: floor plans, their polygons and a metre scale bar."""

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


LINK_STATE_COLOURS = ListedColormap(["#000000", "#2ca02c", "#ff7f0e", "#d62728"])


def scatter_field(ax: Axes, plan: FloorPlan, xy_m: np.ndarray, values: np.ndarray, **kw):
    """Draw per-receiver values as square markers one lattice cell wide."""
    return ax.scatter(xy_m[:, 0], xy_m[:, 1], c=values, s=kw.pop("s", 6), marker="s", linewidths=0, **kw)


def save_radio_figure(plan: FloorPlan, radio_map, out: str | Path, title: str = "") -> Path:
    """Three panels: strongest-path power (dBm), true link state, strongest-path AoA arrows."""
    from piprl.radio.classifier import CLASS_NAMES

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    xy = radio_map.paths.rx_xy_m
    tx = radio_map.tx_xy_m
    fig, axs = plt.subplots(1, 3, figsize=(18, 6.5))
    for ax in axs:
        draw_floorplan(ax, plan, polygons=False)
        crop_to_free(ax, plan)
    power = radio_map.paths.power_dbm[:, 0]
    sc = scatter_field(axs[0], plan, xy, power, cmap="viridis", vmin=np.nanpercentile(power, 2))
    fig.colorbar(sc, ax=axs[0], shrink=0.7, label="strongest path (dBm)")
    axs[0].set_title("received power, isotropic antennas")
    sc = scatter_field(axs[1], plan, xy, radio_map.link_state, cmap=LINK_STATE_COLOURS, vmin=-0.5, vmax=3.5)
    cb = fig.colorbar(sc, ax=axs[1], shrink=0.7, ticks=range(4))
    cb.ax.set_yticklabels(CLASS_NAMES)
    axs[1].set_title("true link state")
    step = max(1, len(xy) // 400)
    sel = np.flatnonzero(np.isfinite(power))[::step]
    aoa = np.radians(radio_map.paths.aoa_deg[sel, 0])
    axs[2].quiver(xy[sel, 0], xy[sel, 1], np.cos(aoa), np.sin(aoa), radio_map.link_state[sel],
                  cmap=LINK_STATE_COLOURS, clim=(-0.5, 3.5), scale=40, width=0.003)
    axs[2].set_title("strongest path: angle of arrival")
    for ax in axs:
        ax.plot(*tx, marker="*", color="#1f77b4", ms=16, mec="white")
    add_scale_bar(axs[0])
    fig.suptitle(title or f"{plan.name}: transmitter at ({tx[0]:.2f}, {tx[1]:.2f}) m")
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def episode_frame(sim, link_state: int, waypoint_xy_m=None, size_px: tuple[int, int] = (640, 520)) -> np.ndarray:
    """``(H, W, 3)`` uint8 picture of an episode so far: the floor plan, the true path, the robot and its
    heading, the start, the transmitter and the last waypoint; the title gives actions and link-state
    estimate (an environment's ``render()``, a frame of ``piprl demo --animate``)."""
    from piprl.radio.classifier import CLASS_NAMES

    dpi = 80
    fig, ax = plt.subplots(figsize=(size_px[0] / dpi, size_px[1] / dpi), dpi=dpi)
    draw_floorplan(ax, sim.plan, polygons=False)
    crop_to_free(ax, sim.plan, margin_m=0.5)
    path = np.array([(p.x_m, p.y_m) for p in sim.path]) if sim.path else np.empty((0, 2))
    if len(path):
        ax.plot(path[:, 0], path[:, 1], color="#1f77b4", lw=1.4)
    task = sim.task
    ax.plot(task.start.x_m, task.start.y_m, "o", color="#2ca02c", ms=8, mec="white")
    ax.plot(*sim.target_xy, "*", color="#d62728", ms=15, mec="white")
    if waypoint_xy_m is not None:
        ax.plot(*waypoint_xy_m, "x", color=LINK_STATE_COLOURS(int(link_state)), ms=9, mew=2)
    pose = sim.robot.pose
    h = np.radians(pose.heading_deg)
    ax.add_patch(plt.Circle((pose.x_m, pose.y_m), 0.1, color="#1f77b4", zorder=5))
    ax.arrow(pose.x_m, pose.y_m, 0.35 * np.cos(h), 0.35 * np.sin(h), width=0.03, color="#1f77b4", zorder=5)
    ax.set_title(f"{task.id}: {sim.actions} actions, link-state estimate {CLASS_NAMES[int(link_state)]}"
                 + (", found" if sim.success else ""), fontsize=10)
    fig.tight_layout()
    fig.canvas.draw()
    frame = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return frame
