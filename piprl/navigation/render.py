"""An episode as a picture: the frame an environment's ``render()`` returns and ``piprl demo --animate`` plays."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from piprl.radio.figures import LINK_STATE_COLOURS
from piprl.world.figures import crop_to_free, draw_floorplan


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
