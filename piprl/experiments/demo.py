"""The main job: one agent finds one transmitter on a bundled test map, drawn as a picture."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from piprl.agents.registry import make_agent
from piprl.errors import BadValue
from piprl.experiments.evaluate import Episode, run_episode
from piprl.navigation.envs import WinOptionEnv
from piprl.navigation.simulator import Mode, SimConfig
from piprl.navigation.tasks import Task, check_task_radio, task_by_id
from piprl.radio.classifier import CLASS_NAMES
from piprl.radio.config import RadioConfig
from piprl.radio.figures import LINK_STATE_COLOURS
from piprl.world.figures import add_scale_bar, crop_to_free, draw_floorplan
from piprl.world.robot import Pose

AGENT_TITLES = {"piprl": "PiPRL", "nprl": "NPRL", "wan": "WAN", "wan-arrival": "WAN (goal at each arrival)",
                "vslam": "V-SLAM", "oracle": "Known-target oracle"}


def best_agent() -> str:
    """PiPRL when its trained policy ships with this installation, else WAN (needs no weights)."""
    from piprl.agents.policy_agent import shipped_policy

    try:
        shipped_policy("piprl")
    except FileNotFoundError:
        return "wan"
    return "piprl"


def run_demo(task_id: str = "R4", agent: str | None = None, mode: Mode | None = None, seed: int = 0,
             out: str | Path = "demo.png", cache_dir: Path | None = None,
             checkpoint: str | Path | None = None, tasks_file: str | Path | None = None,
             animate: str | Path | None = None, task: Task | None = None,
             config: SimConfig | None = None) -> tuple[Episode, Path]:
    """One episode of ``task_id`` (or of ``task``, e.g. :func:`one_off_task`), drawn into ``out`` (PNG);
    ``animate`` also writes it decision by decision as a GIF. ``config`` holds the simulator and radio settings
    (default :class:`SimConfig`'s, full mode); ``mode``, when given, replaces its mode."""
    agent_name = agent or best_agent()
    config = config or SimConfig()
    config = replace(config, mode=mode) if mode is not None else config
    if task is None:
        task = task_by_id(task_id, tasks_file, config.radio)
        check_task_radio(tasks_file, config.radio)
    env = WinOptionEnv(task, cache_dir=cache_dir, config=config,
                       render_mode="rgb_array" if animate else None)
    record: list[dict] = []
    frames: list[np.ndarray] | None = [] if animate else None
    episode = run_episode(env, make_agent(agent_name, checkpoint), seed, record, frames)
    path = Path(out)
    if not path.suffix:  # matplotlib would add ".png" itself, and the caller would name a file that is not there
        path = path.with_suffix(".png")
    save_demo_figure(env, episode, record, agent_name, path)
    if animate:
        save_animation(frames, Path(animate))
    return episode, path


def one_off_task(floor_plan: str | Path, tx_xy_m: tuple[float, float], start: Pose | None = None, seed: int = 0,
                 cache_dir: Path | None = None, radio: RadioConfig = RadioConfig()) -> Task:
    """A task without a task file: a transmitter on a floor plan (a file, or a bundled map's name), and a start
    (given, or drawn with ``seed`` among open-floor points at least 3 m along the floor from it). The link state
    seen from the start is read off the transmitter's radio map, traced here if it is not cached."""
    from piprl.navigation.task_generator import TaskGenerator
    from piprl.navigation.tasks import Target, label_for
    from piprl.radio.cache import check_transmitter, load_or_build
    from piprl.world.maps import is_bundled, load_scene, map_entry

    scene = map_entry(str(floor_plan)).scene if is_bundled(str(floor_plan)) else str(Path(floor_plan).resolve())
    plan = load_scene(scene)
    tx = check_transmitter(plan, tx_xy_m)
    gen = TaskGenerator()
    geo = plan.geodesic_distance_m(*tx)  # raises when the transmitter stands too close to an obstacle
    if start is None:
        ok = plan.traversable(gen.start_clearance_m) & np.isfinite(geo) & (geo >= gen.min_geodesic_m)
        if not ok.any():
            raise BadValue(f"no open floor {gen.min_geodesic_m} m or more along the floor from the transmitter "
                             f"({tx[0]:.2f}, {tx[1]:.2f}); give --start X,Y,HEADING")
        rows, cols = np.nonzero(ok)
        i = int(np.random.default_rng(seed).integers(len(rows)))
        x, y = plan.cell_to_world(rows[i], cols[i])
        start = Pose(float(x), float(y), float(np.random.default_rng(seed + 1).integers(-17, 19) * 10))
    row, col = plan.world_to_cell(start.x_m, start.y_m)
    if not (plan.inside(row, col) and plan.traversable()[row, col] and np.isfinite(geo[row, col])):
        raise BadValue(f"the start ({start.x_m:.2f}, {start.y_m:.2f}) is not open floor the robot can drive "
                         f"from to the transmitter")
    state = load_or_build(plan, tx, radio, cache_dir).link_state_at(start.x_m, start.y_m)
    label = label_for(scene) if not is_bundled(scene) else map_entry(scene).label
    return Task(label, scene, start, Target(f"{label}1", *tx, int(state), round(float(geo[row, col]), 3)))


def save_animation(frames: list[np.ndarray], out: Path, seconds_per_frame: float = 0.4) -> Path:
    """A GIF of the frames (the last one held for two seconds), looping."""
    from PIL import Image

    out.parent.mkdir(parents=True, exist_ok=True)
    images = [Image.fromarray(f) for f in frames]
    durations = [int(seconds_per_frame * 1000)] * (len(images) - 1) + [2000]
    images[0].save(out, save_all=True, append_images=images[1:], duration=durations, loop=0)
    return out


def save_demo_figure(env: WinOptionEnv, ep: Episode, record: list[dict], agent: str, out: Path) -> None:
    sim, task = env.sim, env.task
    rm = sim.radio_map
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(15, 7), gridspec_kw={"width_ratios": [1.6, 1]})
    draw_floorplan(ax, sim.plan, polygons=False)
    crop_to_free(ax, sim.plan, margin_m=0.5)
    xy = rm.paths.rx_xy_m
    sc = ax.scatter(xy[:, 0], xy[:, 1], c=rm.strongest_snr_db, s=5, marker="s", cmap="magma", alpha=0.55,
                    linewidths=0, vmin=np.nanpercentile(rm.strongest_snr_db, 2))
    fig.colorbar(sc, ax=ax, shrink=0.7, label="strongest-path SNR, beamformed (dB)")
    path = np.array([(p.x_m, p.y_m) for p in sim.path])
    ax.plot(path[:, 0], path[:, 1], color="#1f77b4", lw=1.6, label="path taken")
    decisions = [r for r in record if r["waypoint"] is not None]
    wps = np.array([r["waypoint"] for r in decisions])
    if len(wps):
        ax.scatter(wps[:, 0], wps[:, 1], c=[r["link_state"] for r in decisions], cmap=LINK_STATE_COLOURS,
                   vmin=-0.5, vmax=3.5, s=28, edgecolors="white", linewidths=0.6, zorder=4,
                   label="waypoints (colour: link-state estimate)")
    ax.plot(task.start.x_m, task.start.y_m, "o", color="#2ca02c", ms=11, mec="white", label="start")
    ax.plot(*sim.target_xy, "*", color="#d62728", ms=18, mec="white", label="transmitter")
    add_scale_bar(ax)
    # below the map, where it can cover neither the transmitter nor the path
    # along the figure's foot, where it covers neither the transmitter nor the path on maps of any shape
    fig.legend(*ax.get_legend_handles_labels(), loc="lower left", bbox_to_anchor=(0.02, 0.0), ncols=4, fontsize=8,
               frameon=False)
    verdict = "found" if ep.success else "not found"
    ax.set_title(f"{AGENT_TITLES.get(agent, agent)} on {Path(task.scene).name} ({task.label})\ntarget {task.id} "
                 f"({CLASS_NAMES[task.target.link_state]} from the start): {verdict}, NPL {ep.npl:.2f}")
    # the estimate from action 0 (the start's) and after each decision; distances at each decision's start
    ax2.step([r["actions"] for r in record], [r["link_state"] for r in record], where="post", color="#444444",
             lw=1.5)
    steps = [0] + [r["actions"] for r in decisions]
    dists = [sim.distance_to_target_m(task.start.x_m, task.start.y_m)] + [
        sim.distance_to_target_m(*r["from"]) for r in decisions[1:]] + [sim.distance_to_target_m(*path[-1])]
    ax2.set_yticks(range(4), CLASS_NAMES)
    ax2.set_ylim(-0.5, 3.5)
    ax2.set_xlabel("low-level actions")
    ax2.set_ylabel("link-state estimate")
    twin = ax2.twinx()
    twin.plot(steps[: len(dists)], dists[: len(steps)], color="#1f77b4", lw=1.2)
    twin.set_ylabel("geodesic distance to the transmitter (m)", color="#1f77b4")
    ax2.set_title(f"{ep.actions} actions, fewest possible {ep.fewest_actions}")
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
