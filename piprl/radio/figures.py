"""Matplotlib drawings of radio maps: received power, true link state and angles of arrival over the floor."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap

from piprl.world.figures import add_scale_bar, crop_to_free, draw_floorplan
from piprl.world.floorplan import FloorPlan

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
