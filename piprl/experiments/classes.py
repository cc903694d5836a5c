"""The classes a target counts under in every report: the paper's three, from its link state at the start."""

from __future__ import annotations

CLASSES = ("LOS", "1-NLOS", "2+-NLOS")


def report_class(link_state: int) -> str:
    """The class a target counts under: its link state at the start, and a start in outage (a target carried into a
    radio world where nothing is heard there: ``piprl tasks relabel``) with the higher-order ones. The robot must
    first find a path it can hear, so the task is at least as hard as higher-order NLOS, and the target keeps its
    place beside the same target in other worlds."""
    return CLASSES[2] if link_state in (0, 3) else CLASSES[link_state - 1]
