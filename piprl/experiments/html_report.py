"""The browsable HTML report of a reproduction or a benchmark: its ``report.md`` as a page, and one page per target
that plays a recorded episode decision by decision. Static files that open from disk, no server, no script from
elsewhere."""

from __future__ import annotations

import json
import math
import re
import shutil
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path

from piprl.files import write_atomically
from piprl.navigation.tasks import Task

_STYLE, _PLAYER = "style.css", "player.js"


@dataclass(frozen=True)
class TargetRow:
    """One agent's figures on one target, as its page's table shows them (already formatted)."""

    agent: str
    npl: str
    oracle_npl: str
    found: str


@dataclass(frozen=True)
class TargetPage:
    """A target's page: the task, every agent's row, and the replay to play (``replays/TASK.json`` and ``.png``
    that :func:`piprl.experiments.replay.save_replay` wrote; None: nothing to play)."""

    task: Task
    rows: tuple[TargetRow, ...]
    repeats: int
    replay_json: Path | None = None


def target_link(task_id: str) -> str:
    """Where a target's page lies, relative to the report's folder (for the report's own links to it)."""
    return f"targets/{task_id}.html"


def target_section(title: str, tasks: list[Task], evaluations: dict, repeats: int, replays: Path,
                   replay_agent: str | None, seed: int) -> tuple[list[str], list[TargetPage]]:
    """A report's table of every target (each agent's mean NPL on it, the target linked to its page) as Markdown
    lines, and the pages, from ``{agent: evaluation_figures(...)}``; ``replays`` is the folder of the episodes of
    ``replay_agent`` with ``seed`` (``TASK.json``) that the pages play."""
    from piprl.experiments.classes import report_class

    note = (f"Each target's page plays {replay_agent}'s episode with seed {seed}." if replay_agent
            else "No episode is recorded for the targets' pages.")
    lines = [f"## {title}", "", note, "", "| target | class | " + " | ".join(evaluations) + " |",
             "|---|---|" + "---|" * len(evaluations)]
    pages = []
    for t in tasks:
        cls = report_class(t.target.link_state)
        cells = [f"{v:.2f}" if (v := d["per_target"].get(cls, {}).get(t.id)) is not None else "-"
                 for d in evaluations.values()]
        lines.append(f"| [{t.id}]({target_link(t.id)}) | {cls} | " + " | ".join(cells) + " |")
        replay = replays / f"{t.id}.json"
        pages.append(TargetPage(t, tuple(_rows(evaluations, t.id, cls)), repeats, replay if replay.exists() else None))
    return [*lines, ""], pages


def _rows(evaluations: dict, task_id: str, cls: str) -> list[TargetRow]:
    """Every agent's figures on one target, formatted for its page."""
    rows = []
    for agent, d in evaluations.items():
        npl = d["per_target"].get(cls, {}).get(task_id)
        over = d["per_target_oracle"].get(cls, {}).get(task_id)
        found = d.get("found_per_target", {}).get(task_id)
        rows.append(TargetRow(agent, f"{npl:.2f}" if npl is not None else "-",
                              f"{over:.2f}" if over is not None else "-",
                              f"{found[0]} of {found[1]}" if found else "-"))
    return rows


def write_report(folder: Path, title: str, lines: list[str], targets: list[TargetPage] = ()) -> Path:
    """``folder/report.md`` from the report's Markdown lines, and the same as HTML (:func:`write_html_report`,
    stamped with the piprl that wrote it); the path of ``report.md``."""
    from piprl.experiments.provenance import code_version

    text = "\n".join(lines) + "\n"
    path = folder / "report.md"
    path.write_text(text)
    write_html_report(folder, title, text, targets, code_version())
    return path


def write_html_report(folder: Path, title: str, markdown_text: str, targets: list[TargetPage] = (),
                      code: str = "piprl") -> Path:
    """``folder/index.html`` from the report's Markdown, ``folder/targets/TASK.html`` per target, and the style
    sheet and player beside them. Every table header is marked as one, every picture keeps its alt text."""
    import markdown

    folder.mkdir(parents=True, exist_ok=True)
    for name in (_STYLE, _PLAYER) if targets else (_STYLE,):  # the player only where a page plays an episode
        write_atomically(folder / name, lambda f, n=name: f.write(_asset(n).encode()))
    body = _accessible(markdown.markdown(markdown_text, extensions=["tables"], output_format="html"))
    index = folder / "index.html"
    _write(index, _render("page.html", title=title, report_title=title, crumb=None, root="", body=body, code=code,
                          script=None))
    for page in targets:
        _write_target(folder, title, page, code)
    return index


def _write_target(folder: Path, report_title: str, page: TargetPage, code: str) -> None:
    from piprl.experiments.replay import load_replay
    from piprl.radio.classifier import CLASS_NAMES
    from piprl.radio.figures import LINK_STATE_COLOURS

    t = page.task
    replay = load_replay(page.replay_json) if page.replay_json is not None else None
    context = {"task": {"id": t.id, "label": t.label, "scene_name": Path(t.scene).name.split(".")[0],
                        "link_state": CLASS_NAMES[t.target.link_state], "geodesic_m": t.target.geodesic_m},
               "rows": [asdict(r) for r in page.rows], "repeats": page.repeats, "replay": replay is not None}
    if replay is not None:
        from piprl.experiments.demo import AGENT_TITLES

        targets = folder / "targets"
        targets.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(page.replay_json.with_suffix(".png"), targets / f"{t.id}.png")
        x0, x1, y0, y1 = replay.extent_m
        scale = min(40.0, 720.0 / max(x1 - x0, 1e-6))  # pixels per metre on the page
        who = AGENT_TITLES.get(replay.agent, replay.agent)
        verdict = "found the transmitter" if replay.success else "did not find the transmitter"
        episode = {**asdict(replay), "colours": [_hex(c) for c in LINK_STATE_COLOURS.colors],
                   "class_names": list(CLASS_NAMES)}
        context.update(
            replay_title=f"{who}'s episode, seed {replay.seed}",
            replay_text=f"{who} {verdict} after {replay.actions} actions (fewest possible {replay.fewest_actions}, "
                        f"NPL {replay.npl:.2f}) in {len(replay.decisions)} decisions. Play it, or move the slider "
                        "through its decisions.",
            caption=f"The floor plan of {context['task']['scene_name']} shaded by the strongest path's SNR from the "
                    "transmitter (red star); the start (green dot), the path taken so far (blue line), the robot "
                    "(blue dot), and each waypoint coloured by the link state read after it (green LOS, orange "
                    "1-NLOS, red 2+-NLOS, black outage).",
            view_box=f"{x0} {-y1} {x1 - x0:.2f} {y1 - y0:.2f}", width_px=round((x1 - x0) * scale),
            height_px=round((y1 - y0) * scale), background=f"{t.id}.png", x0=x0, x1=x1, y0=y0, y1=y1,
            start=replay.start_xy_m, star=_star(*replay.target_xy_m, 0.35), decisions=len(replay.decisions),
            # "</" cannot end the script element early: JSON allows the escaped slash
            episode_json=json.dumps(episode, separators=(",", ":")).replace("</", "<\\/"))
    body = _render("target.html", **context)
    _write(folder / target_link(t.id), _render("page.html", title=f"{t.id}: {report_title}", report_title=report_title,
                                               crumb=f"target {t.id}", root="../", body=body, code=code,
                                               script=_PLAYER if replay is not None else None))


def _star(x: float, y: float, r: float) -> str:
    """An SVG path of a five-pointed star at world (x, y), y pointing up the page."""
    points = []
    for k in range(10):
        a = math.pi / 2 + k * math.pi / 5
        rk = r if k % 2 == 0 else r * 0.45
        points.append(f"{x + rk * math.cos(a):.3f},{-(y + rk * math.sin(a)):.3f}")
    return "M" + " L".join(points) + " Z"


def _hex(colour: str | tuple) -> str:
    from matplotlib.colors import to_hex

    return to_hex(colour)


def _accessible(html: str) -> str:
    """Header cells of the Markdown tables scoped to their column, so a screen reader reads each cell with it."""
    return re.sub(r"<th(?=[ >])(?![^>]*scope=)", '<th scope="col"', html)


def _asset(name: str) -> str:
    return (resources.files("piprl.experiments") / "html" / name).read_text(encoding="utf-8")


def _render(template: str, **context) -> str:
    """A template of ``html/`` with everything escaped but our own HTML (a page's body) and the episode's JSON."""
    from jinja2 import Environment, StrictUndefined
    from markupsafe import Markup

    env = Environment(autoescape=True, undefined=StrictUndefined, keep_trailing_newline=True)
    ours = {k: Markup(v) for k, v in context.items() if k in ("body", "episode_json")}
    return env.from_string(_asset(template)).render(**{**context, **ours})


def _write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomically(path, lambda f: f.write(text.encode()))
