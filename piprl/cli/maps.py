"""``piprl maps``: list and draw floor plans (bundled or files), crop a part of a SLAM map."""

from __future__ import annotations

import argparse
from pathlib import Path

from piprl.cli.args import box, command_group, positive_float


def _maps_list(args: argparse.Namespace) -> int:
    from piprl.world.maps import ALL_MAPS, load_bundled

    entries = [e for e in ALL_MAPS if args.split in (None, e.split)]
    width = max(len(e.label) for e in entries) + 2
    print(f"{'label':<{width}}{'name':<14}{'split':<8}{'free area (m²)':>15}  {'extent (m)':>14}")
    for e in entries:
        plan = load_bundled(e.label)
        X, Y = plan.cell_centres_m
        xs, ys = X[plan.free], Y[plan.free]
        extent = f"{xs.max() - xs.min():.1f} × {ys.max() - ys.min():.1f}"
        print(f"{e.label:<{width}}{e.scene:<14}{e.split:<8}{plan.navigable_area_m2:>15.2f}  {extent:>14}")
    return 0


def _maps_show(args: argparse.Namespace) -> int:
    from piprl.world import load_bundled, load_floorplan, map_entry
    from piprl.world.figures import save_map_figure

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
    _warn(plan)
    print(f"wrote {out}")
    return 0


def _warn(plan) -> None:
    import sys

    from piprl.world.edit import inspect

    for w in inspect(plan):
        print(f"warning: {plan.name}: {w}", file=sys.stderr)


def _maps_crop(args: argparse.Namespace) -> int:
    from piprl.world import load_floorplan, save_ros_map
    from piprl.world.edit import close_gaps, crop, drop_narrow_floor, drop_specks

    plan = load_floorplan(args.file, name=Path(args.out).name.split(".")[0])
    if args.crop is not None:
        plan = crop(plan, *args.crop)
    if args.close_gaps is not None:  # first, so the dots of a wall join before specks are dropped
        plan = close_gaps(plan, args.close_gaps)
    if args.drop_specks is not None:
        plan = drop_specks(plan, args.drop_specks)
    if args.min_width is not None:
        plan = drop_narrow_floor(plan, args.min_width)
    out = save_ros_map(plan, args.out)
    x0, x1, y0, y1 = plan.extent_m
    print(f"{out}: {plan.shape[0]} × {plan.shape[1]} cells, x {x0:.2f} to {x1:.2f} m, y {y0:.2f} to {y1:.2f} m, "
          f"navigable {plan.navigable_area_m2:.2f} m², {len(plan.obstacle_polygons('wall'))} wall and "
          f"{len(plan.obstacle_polygons('furniture'))} furniture polygons")
    _warn(plan)
    return 0


def register(groups) -> None:
    maps = command_group(groups, "maps", "bundled floor plans")
    ls = maps.add_parser("list", help="label, name, split, free area and extent of every bundled map")
    ls.add_argument("--split", choices=("train", "test", "unseen"),
                    help="only this split: the paper's training maps A–O, its test maps P–U, or the unseen benchmark")
    ls.set_defaults(func=_maps_list)
    show = maps.add_parser("show", help="draw a floor plan with its wall polygons and a scale bar")
    show.add_argument("name", help="bundled map label or name (A, Bowlus) or a floor-plan file")
    show.add_argument("--out", help="PNG to write (default NAME.png)")
    show.set_defaults(func=_maps_show)
    c = maps.add_parser("crop", help="cut a part out of a floor-plan file (and close dotted walls) into a ROS map")
    c.add_argument("file", help="a floor-plan file (.out, .out.gz, .yaml, .json)")
    c.add_argument("--crop", type=box, help="X0,Y0,X1,Y1: the part to keep, world metres")
    c.add_argument("--close-gaps", type=positive_float, metavar="M",
                   help="fill gaps up to M metres wide between obstacle cells (dotted laser walls)")
    c.add_argument("--drop-specks", type=positive_float, metavar="M2",
                   help="obstacle islands under M2 square metres become floor (laser speckle), after --close-gaps")
    c.add_argument("--min-width", type=positive_float, metavar="M",
                   help="floor narrower than M metres becomes unknown (laser streaks into unmapped space)")
    c.add_argument("--out", required=True, help="ROS map to write (NAME.yaml and NAME.pgm)")
    c.set_defaults(func=_maps_crop)

