"""The package's layers: every import points down the data flow, never up, and no modules import one another in a
circle (imports inside functions count too). The layers, bottom first:

    errors, checks, files, jobs   the neutral base every layer may use
    programs                      the RLang-compatible language
    world                         floor plans, the robot, its sensors
    radio, perception             Sionna RT radio maps, measurement, classifier; SLAM, the detector
    navigation                    tasks, the simulator, the Option, the environments
    agents                        PPO, programs' guidance, the learner, baselines, the registry
    experiments                   training protocol, evaluation, reproduction, the demo
    cli                           the command line
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "piprl"
LAYERS = [("errors", "checks", "files", "jobs"), ("programs",), ("world",), ("radio", "perception"),
          ("navigation",), ("agents",), ("experiments",), ("cli",)]
LAYER = {part: i for i, parts in enumerate(LAYERS) for part in parts}


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        name = ".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)
        out[name] = path
    return out


def _imports(path: Path, modules: set[str]) -> set[str]:
    """The piprl modules ``path`` imports, at the top or inside functions."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        for n in names:
            if n.startswith("piprl"):
                while n not in modules and "." in n:
                    n = n.rsplit(".", 1)[0]
                if n in modules:
                    out.add(n)
    return out


def _layer(module: str) -> int | None:
    parts = module.split(".")
    return LAYER.get(parts[1]) if len(parts) > 1 else None  # the package's own __init__ stands outside


def test_every_import_points_down_the_layers():
    modules = _modules()
    up = []
    for name, path in modules.items():
        here = _layer(name)
        for dep in _imports(path, set(modules)):
            there = _layer(dep)
            if here is not None and there is not None and there > here:
                up.append(f"{name} -> {dep}")
    assert not up, "imports from a lower layer to a higher one:\n" + "\n".join(sorted(up))


def test_no_modules_import_one_another_in_a_circle():
    modules = _modules()
    graph = {name: _imports(path, set(modules)) - {name} for name, path in modules.items()}
    graph = {n: {d for d in deps if not n.startswith(d + ".") and d != "piprl"} for n, deps in graph.items()}
    state: dict[str, int] = {}
    circles = []

    def visit(n: str, stack: list[str]) -> None:
        state[n] = 1
        for d in graph.get(n, ()):
            if state.get(d) == 1:
                circles.append(" -> ".join([*stack[stack.index(d):], d]))
            elif d not in state:
                visit(d, [*stack, d])
        state[n] = 2

    for n in sorted(graph):
        if n not in state:
            visit(n, [n])
    assert not circles, "circles:\n" + "\n".join(circles)
