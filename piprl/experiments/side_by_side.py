"""Several reproductions side by side (one radio world each): their orderings, NPL by class and the change."""

from __future__ import annotations

from pathlib import Path

from piprl.errors import BadValue
from piprl.experiments.compare import verdict
from piprl.experiments.stats import Interval, mean_interval
from piprl.experiments.summary import CLASSES
from piprl.files import InputFileError, read_json

AGENTS = ("oracle", "wan", "vslam", "piprl", "nprl", "piprl-no-snr", "piprl-no-link-state")


def results_file(path: str | Path) -> Path:
    """A reproduction's ``report/results.json`` at ``path``: a run folder (``piprl reproduce --out``), its exported
    copy (``results/reproduce``) or its ``report`` folder. The run's folder is the file's grandparent.

    Raises:
        BadValue: no report there (a run whose report was never written: run ``piprl reproduce`` on it again).
    """
    path = Path(path)
    for doc in (path / "report" / "results.json", path / "results.json"):
        if doc.is_file():
            return doc
    raise BadValue(f"{path}: no report/results.json (give the run folder of `piprl reproduce --out`, or its "
                   "--export folder)")


def read_reproduction(path: str | Path) -> dict:
    """The ``results.json`` of a reproduction at ``path`` (:func:`results_file`).

    Raises:
        BadValue: no report there.
        InputFileError: the file is not a reproduction's results.
    """
    doc = results_file(path)
    res = read_json(doc)
    if not isinstance(res, dict) or not {"config", "evaluation", "orderings"} <= set(res):
        raise InputFileError(doc, "not the results of `piprl reproduce` (it needs config, evaluation and orderings)")
    return res


def task_prints(path: str | Path, agent: str) -> dict[str, str]:
    """The fingerprints of the tasks ``agent`` ran in the reproduction at ``path``, by task id (its evaluation's
    ``run.json``); empty for an evaluation from before fingerprints, or a report without its evaluations."""
    from piprl.experiments.evaluate import read_evaluation_stamp

    folder = results_file(path).parent.parent / "eval" / agent
    return read_evaluation_stamp(folder).get("tasks", {}) if (folder / "run.json").is_file() else {}


def world_of(res: dict) -> str:
    """The radio world a reproduction ran in: a bundled world's name (``wan``, the default's), or ``own settings``."""
    from piprl.experiments.settings import radio_world_of, settings_as_run

    return radio_world_of(settings_as_run(res["config"].get("sim"), "the reproduction's settings").radio) \
        or "own settings"


def _labels(runs: list[dict], given: list[str] | None) -> list[str]:
    if given:
        if len(given) != len(runs):
            raise BadValue(f"--label was given {len(given)} times for {len(runs)} reproductions: give one each or "
                           "none")
        return list(given)
    labels = [world_of(r) for r in runs]
    return [f"{w} ({i + 1})" if labels.count(w) > 1 else w for i, w in enumerate(labels)]


def _pooled(ev: dict) -> dict[str, float]:
    """Each target's mean NPL, whatever class it counts under in its run."""
    return {t: v for per in ev["per_target"].values() for t, v in per.items()}


def change(a: dict, b: dict, prints_a: dict[str, str] | None = None, prints_b: dict[str, str] | None = None,
           seed: int = 0) -> Interval | None:
    """``b − a`` of one agent's NPL, paired by target over the targets both evaluations hold, with its interval.
    Where both keep their tasks' fingerprints (:func:`task_prints`), only tasks with the same start, target and
    class pair: two task sets may give one id to different targets (each radio world's own set does)."""
    pa, pb = _pooled(a), _pooled(b)
    common = sorted(set(pa) & set(pb))
    if prints_a and prints_b:
        common = [t for t in common if t in prints_a and prints_a[t] == prints_b.get(t)]
    return mean_interval({t: pb[t] - pa[t] for t in common}, seed) if common else None


def side_by_side(runs: list[dict], labels: list[str], sources: list[str],
                 prints: list[dict[str, dict[str, str]]] | None = None) -> list[str]:
    """The Markdown lines of the comparison: a column per reproduction, in the order given; ``prints``, each run's
    task fingerprints by agent (:func:`task_prints`), pair only the same tasks in the last table."""
    from piprl.experiments.reproduce import _settings_text

    prints = prints or [{} for _ in runs]

    lines = ["# Reproductions side by side", "",
             "Each column is one `piprl reproduce` run. A claim *holds* when its whole interval lies below 0, *does "
             "not hold* when it lies above, and is *not told apart* otherwise; intervals are 95 % bootstrap "
             "intervals over targets. A target's class is the one its own run's task set gives it, so a class's "
             "count may differ between columns.", ""]
    for label, res, src in zip(labels, runs, sources, strict=True):
        code = "; ".join(sorted({r["code"] for r in res.get("log", []) if r.get("left")})) or "unrecorded"
        missing = f" **Not complete:** {'; '.join(res['missing'])}." if res.get("missing") else ""
        lines.append(f"- **{label}**: `{src}`; settings: {_settings_text(res['config'].get('sim'))}; run by {code}."
                     + missing)
    lines += ["", "## The orderings the paper's claims rest on", "",
              "| claim | " + " | ".join(labels) + " |", "|---|" + "---|" * len(labels)]
    claims = list(dict.fromkeys(o["claim"] for r in runs for o in r["orderings"]))
    for claim in claims:
        cells = []
        for r in runs:
            o = next((o for o in r["orderings"] if o["claim"] == claim), None)
            cells.append(f"{o['estimate']:.2f} [{o['low']:.2f}, {o['high']:.2f}]: {o['verdict']}" if o else "-")
        lines.append(f"| {claim} | " + " | ".join(cells) + " |")
    lines += ["", "## NPL by link-state class over the test targets", "",
              "Mean over targets [95 % interval] (targets).", "",
              "| agent | class | " + " | ".join(labels) + " |", "|---|---|" + "---|" * len(labels)]
    agents = [a for a in AGENTS if any(a in r["evaluation"] for r in runs)]
    agents += sorted({a for r in runs for a in r["evaluation"]} - set(agents))
    for a in agents:
        for c in CLASSES:
            cells = []
            for r in runs:
                m = r["evaluation"].get(a, {}).get("class_mean", {}).get(c)
                cells.append(f"{Interval(**m)} ({m['n']})" if m else "-")
            lines.append(f"| {a} | {c} | " + " | ".join(cells) + " |")
    if len(runs) > 1:
        lines += ["", f"## What the radio changes, against {labels[0]}", "",
                  "Each agent's NPL in a column minus its NPL in the first, paired by target over every task both "
                  "runs ran: the same start, target and class where both runs' evaluations keep the tasks' "
                  "fingerprints (`eval/AGENT/run.json`), by id alone where one is from before fingerprints (whatever "
                  "class each counts it under); (n) counts the targets paired. *lower* or *higher* when the "
                  "interval lies wholly on one side of 0.", "",
                  "| agent | " + " | ".join(labels[1:]) + " |", "|---|" + "---|" * (len(labels) - 1)]
        for a in agents:
            cells = []
            for r, p in zip(runs[1:], prints[1:], strict=True):
                d = (change(runs[0]["evaluation"][a], r["evaluation"][a], prints[0].get(a), p.get(a))
                     if a in runs[0]["evaluation"] and a in r["evaluation"] else None)
                cells.append(f"{d} ({d.n}): {verdict(d.low, d.high)}" if d else "-")
            lines.append(f"| {a} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def write_side_by_side(paths: list[str | Path], out: str | Path, labels: list[str] | None = None) -> Path:
    """``out/report.md`` and ``out/index.html``: the reproductions at ``paths`` side by side; the report's path."""
    from piprl.experiments.html_report import write_report

    if not paths:
        raise BadValue("give at least one reproduction")
    runs = [read_reproduction(p) for p in paths]
    prints = [{a: task_prints(p, a) for a in r["evaluation"]} for p, r in zip(paths, runs, strict=True)]
    names = _labels(runs, labels)
    if len(set(names)) < len(names):
        raise BadValue(f"two columns share a label ({', '.join(names)}): give --label for each")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return write_report(out, "Reproductions side by side", side_by_side(runs, names, [str(p) for p in paths], prints))
