"""One episode recorded for a report to play back decision by decision: the path, each decision's waypoint and
link-state estimate, and a small picture of the floor plan under the transmitter's radio map."""

from __future__ import annotations

import io
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from piprl.files import read_json, write_atomically
from piprl.navigation.simulator import SimConfig
from piprl.navigation.tasks import Task

REPLAY_VERSION = 1
_MARGIN_M = 0.5


@dataclass(frozen=True)
class Replay:
    """An episode as a report plays it.

    Attributes:
        agent, task, seed: whose episode, of which target, with which seed.
        success, actions, fewest_actions, npl: how it ended (a failure counts the horizon).
        extent_m: (x0, x1, y0, y1) of the background picture, world metres.
        start_xy_m, target_xy_m: the start and the transmitter, world metres.
        path_xy_m: the true pose after every low-level action, the start first; shape (actions + 1, 2), cm-rounded.
        decisions: per decision: ``at`` (index into ``path_xy_m`` where it ended), ``waypoint`` (x, y) m,
            ``link_state`` (the estimate after it, 0–3), ``why`` (the program's reason).
    """

    agent: str
    task: str
    seed: int
    success: bool
    actions: int
    fewest_actions: int
    npl: float
    extent_m: tuple[float, float, float, float]
    start_xy_m: tuple[float, float]
    target_xy_m: tuple[float, float]
    path_xy_m: list
    decisions: list


def record_replay(agent: str, task: Task, seed: int, config: SimConfig, checkpoint: str | Path | None = None,
                  cache_dir: Path | None = None) -> tuple[Replay, bytes]:
    """Run one episode of ``agent`` on ``task`` with ``seed`` and return it with its background picture (PNG
    bytes: the floor plan, the strongest path's SNR at every receiver, no path drawn)."""
    from piprl.agents.registry import make_agent
    from piprl.experiments.evaluate import run_episode
    from piprl.jobs import one_core
    from piprl.navigation.envs import WinOptionEnv

    one_core()
    env = WinOptionEnv(task, cache_dir=cache_dir, config=config)
    record: list[dict] = []
    episode = run_episode(env, make_agent(agent, checkpoint), seed, record)
    sim = env.sim
    path = np.round(np.array([(p.x_m, p.y_m) for p in sim.path]), 2)
    decisions = [{"at": min(int(r["actions"]), len(path) - 1), "waypoint": [round(float(v), 2) for v in r["waypoint"]],
                  "link_state": int(r["link_state"]), "why": str(r["why"])}
                 for r in record if r["waypoint"] is not None]
    extent = _extent(sim.plan, path)
    replay = Replay(agent, task.id, seed, episode.success, episode.actions, episode.fewest_actions,
                    round(episode.npl, 3), extent, (round(task.start.x_m, 2), round(task.start.y_m, 2)),
                    tuple(round(float(v), 2) for v in sim.target_xy), path.tolist(), decisions)
    return replay, background_png(sim, extent)


def _extent(plan, path: np.ndarray) -> tuple[float, float, float, float]:
    """The free floor and the path, with a margin, clipped to the grid."""
    X, Y = plan.cell_centres_m
    xs, ys = np.concatenate([X[plan.free], path[:, 0]]), np.concatenate([Y[plan.free], path[:, 1]])
    x0, x1, y0, y1 = plan.extent_m
    return (round(float(max(x0, xs.min() - _MARGIN_M)), 2), round(float(min(x1, xs.max() + _MARGIN_M)), 2),
            round(float(max(y0, ys.min() - _MARGIN_M)), 2), round(float(min(y1, ys.max() + _MARGIN_M)), 2))


def background_png(sim, extent: tuple[float, float, float, float], pixels_per_m: float = 32.0) -> bytes:
    """The floor plan and the radio map's strongest-path SNR, filling the picture edge to edge over ``extent``
    (so a page can lay its drawing over it in world metres); a 64-colour PNG of a few tens of kB."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from PIL import Image

    from piprl.world.figures import draw_floorplan

    x0, x1, y0, y1 = extent
    dpi = 100
    fig = plt.figure(figsize=((x1 - x0) * pixels_per_m / dpi, (y1 - y0) * pixels_per_m / dpi), dpi=dpi)
    ax = fig.add_axes((0, 0, 1, 1))
    draw_floorplan(ax, sim.plan, polygons=False)
    rm = sim.radio_map
    xy = rm.paths.rx_xy_m
    snr = rm.strongest_snr_db
    spacing_m = sim.config.radio.rx_spacing_cells * sim.plan.resolution_m
    side_pt = spacing_m * pixels_per_m * 72 / dpi  # one receiver's square fills its lattice cell
    ax.scatter(xy[:, 0], xy[:, 1], c=snr, s=side_pt**2, marker="s", cmap="magma", alpha=0.7, linewidths=0,
               vmin=np.nanpercentile(snr, 2))
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("auto")
    ax.axis("off")
    raw = io.BytesIO()
    fig.savefig(raw, format="png", dpi=dpi)
    plt.close(fig)
    out = io.BytesIO()
    Image.open(raw).convert("RGB").quantize(64).save(out, format="PNG", optimize=True)
    return out.getvalue()


def save_replay(replay: Replay, background: bytes, folder: Path) -> None:
    """``folder/TASK.json`` and ``folder/TASK.png``, each written whole (a stopped run leaves no half file)."""
    folder.mkdir(parents=True, exist_ok=True)
    text = (json.dumps({"version": REPLAY_VERSION, **asdict(replay)}) + "\n").encode()
    write_atomically(folder / f"{replay.task}.png", lambda f: f.write(background))
    write_atomically(folder / f"{replay.task}.json", lambda f: f.write(text))  # last: it marks the pair done


def load_replay(path: Path) -> Replay | None:
    """A stored replay, or None when there is none or it is not one of this version (it is then recorded again)."""
    if not path.is_file():
        return None
    try:
        d = read_json(path)
        if not isinstance(d, dict) or d.pop("version", None) != REPLAY_VERSION:
            return None
        replay = Replay(**{**d, "extent_m": tuple(d["extent_m"]), "start_xy_m": tuple(d["start_xy_m"]),
                           "target_xy_m": tuple(d["target_xy_m"])})
    except (ValueError, TypeError, KeyError):
        return None
    return replay if path.with_suffix(".png").is_file() else None


def record_missing(agent: str, tasks: list[Task], seed: int, config: SimConfig, folder: Path,
                   checkpoint: str | Path | None = None, backend=None, deadline: float | None = None,
                   progress: bool = True) -> int:
    """Record ``agent``'s episode with ``seed`` for every task that ``folder`` holds no replay of yet, tasks in
    parallel; past ``deadline`` (``time.monotonic()``) no new one starts. Returns how many are still missing."""
    import time

    from tqdm import tqdm

    from piprl.jobs import Backend, run_jobs

    todo = [t for t in tasks if load_replay(folder / f"{t.id}.json") is None]
    if not todo or (deadline is not None and time.monotonic() >= deadline):
        return len(todo)
    jobs = [(agent, t, seed, config, str(checkpoint) if checkpoint else None) for t in todo]
    left = len(todo)
    with tqdm(total=len(jobs), unit="episode", desc=f"replays of {agent}", disable=not progress) as bar:
        for _, (replay, png) in run_jobs(record_replay, jobs, backend or Backend()):
            save_replay(replay, png, folder)
            left -= 1
            bar.update(1)
            if deadline is not None and time.monotonic() >= deadline:
                break
    return left
