"""Several reproductions side by side (one radio world each): their orderings, NPL by class and the change."""

from __future__ import annotations

from pathlib import Path

from piprl.errors import BadValue
from piprl.experiments.compare import verdict
from piprl.experiments.stats import Interval, mean_interval
from piprl.experiments.summary import CLASSES
from piprl.files import InputFileError, read_json

AGENTS = ("oracle", "wan", "vslam", "piprl", "nprl", "piprl-no-snr", "piprl-no-link-state")


def read_reproduction(path: str | Path) -> dict:
    """The ``results.json`` of a reproduction: a run folder (``piprl reproduce --out``), its exported copy
    (``results/reproduce``) or its ``report`` folder.

    Raises:
        BadValue: no report there (a run whose report was never written: run ``piprl reproduce`` on it again).
        InputFileError: the file is not a reproduction's results.
    """
    path = Path(path)
    for doc in (path / "report" / "results.json", path / "results.json"):
        if doc.is_file():
            res = read_json(doc)
            if not isinstance(res, dict) or not {"config", "evaluation", "orderings"} <= set(res):
                raise InputFileError(doc, "not the results of `piprl reproduce` (it needs config, evaluation and "
                                          "orderings)")
            return res
    raise BadValue(f"{path}: no report/results.json (give the run folder of `piprl reproduce --out`, or its "
                   "--export folder)")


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


def change(a: dict, b: dict, seed: int = 0) -> Interval | None:
    """``b − a`` of one agent's NPL, paired by target over the targets both evaluations hold, with its interval."""
    pa, pb = _pooled(a), _pooled(b)
    common = sorted(set(pa) & set(pb))
    return mean_interval({t: pb[t] - pa[t] for t in common}, seed) if common else None


def side_by_side(runs: list[dict], labels: list[str], sources: list[str]) -> list[str]:
    """The Markdown lines of the comparison: a column per reproduction, in the order given."""
    from piprl.experiments.reproduce import _settings_text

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
                  "Each agent's NPL in a column minus its NPL in the first, paired by target over every target both "
                  "runs hold (whatever class each counts it under): *lower* or *higher* when the interval lies "
                  "wholly on one side of 0.", "",
                  "| agent | " + " | ".join(labels[1:]) + " |", "|---|" + "---|" * (len(labels) - 1)]
        for a in agents:
            cells = []
            for r in runs[1:]:
                d = (change(runs[0]["evaluation"][a], r["evaluation"][a])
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
    names = _labels(runs, labels)
    if len(set(names)) < len(names):
        raise BadValue(f"two columns share a label ({', '.join(names)}): give --label for each")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return write_report(out, "Reproductions side by side", side_by_side(runs, names, [str(p) for p in paths]))
