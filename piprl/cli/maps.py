"""``piprl maps``: list and draw the bundled floor plans."""

from __future__ import annotations

import argparse
from pathlib import Path


def _maps_list(args: argparse.Namespace) -> int:
    from piprl.world import BUNDLED_MAPS, load_bundled

    print(f"{'label':<6}{'name':<12}{'split':<7}{'free area (m²)':>15}  {'extent (m)':>14}")
    for e in BUNDLED_MAPS:
        plan = load_bundled(e.scene)
        X, Y = plan.cell_centres_m
        xs, ys = X[plan.free], Y[plan.free]
        extent = f"{xs.max() - xs.min():.1f} × {ys.max() - ys.min():.1f}"
        print(f"{e.label:<6}{e.scene:<12}{e.split:<7}{plan.navigable_area_m2:>15.2f}  {extent:>14}")
    return 0


def _maps_show(args: argparse.Namespace) -> int:
    from piprl.experiments.figures import save_map_figure
    from piprl.world import load_bundled, load_floorplan, map_entry

    source = Path(args.name)
    if source.exists():
        plan, title = load_floorplan(source), source.name
    else:
        entry = map_entry(args.name)
        plan, title = load_bundled(entry.scene), f"{entry.label} {entry.scene} ({entry.split})"
    out = Path(args.out or f"{plan.slug}.png")
    save_map_figure(plan, out, title)
    walls, furniture = plan.obstacle_polygons("wall"), plan.obstacle_polygons("furniture")
    print(f"{plan.name}: {plan.shape[0]} × {plan.shape[1]} cells of {plan.resolution_m * 100:g} cm, "
          f"navigable {plan.navigable_area_m2:.2f} m², {len(walls)} wall and {len(furniture)} furniture "
          f"polygons")
    print(f"wrote {out}")
    return 0


def register(groups) -> None:
    maps = groups.add_parser("maps", help="bundled floor plans").add_subparsers(dest="cmd", required=True)
    maps.add_parser("list", help="label, name, split, free area and extent of every bundled map"
                    ).set_defaults(func=_maps_list)
    show = maps.add_parser("show", help="draw a floor plan with its wall polygons and a scale bar")
    show.add_argument("name", help="bundled map label or name (A, Bowlus) or a floor-plan file")
    show.add_argument("--out", help="PNG to write (default NAME.png)")
    show.set_defaults(func=_maps_show)

