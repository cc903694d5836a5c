"""Read and write floor plans: WAN/Gibson top-down grids, ROS map_server maps, JSON wall polygons."""

from __future__ import annotations

import gzip
import math
import re
from pathlib import Path

import numpy as np
import yaml
from PIL import Image, UnidentifiedImageError
from skimage.draw import polygon as raster_polygon

from piprl.files import MAX_TEXT_BYTES, InputFileError, brief, clip, parse_json, read_text, read_yaml, regular_file
from piprl.world.edit import reclassify
from piprl.world.floorplan import CellClass, FloorPlan, classify_obstacles

GIBSON_RESOLUTION_M = 0.05
MAX_CELLS = 16_000_000  # a floor plan of more cells (4,000 × 4,000: 200 m square at 5 cm) is refused
MIN_RESOLUTION_M, MAX_RESOLUTION_M = 1e-3, 10.0
_ROS_FREE, _ROS_OCCUPIED, _ROS_UNKNOWN = 254, 0, 205


class MapFormatError(InputFileError):
    """A map file that cannot be read as the format it claims; the message names the file and the fault."""


def _check_size(path: Path, h: float, w: float) -> None:
    if not (math.isfinite(h) and math.isfinite(w)) or h * w > MAX_CELLS:
        raise MapFormatError(path, f"the floor plan would have {h:.0f} × {w:.0f} cells; at most {MAX_CELLS:,} "
                             "are supported (crop it, or use coarser cells)")


# ---------------------------------------------------------------------------------- WAN / Gibson
def load_gibson_grid(path: str | Path, name: str | None = None) -> FloorPlan:
    """Load a WAN/Gibson top-down grid (``.out`` or ``.out.gz``): comma-separated integers, one row a line.

    Cells: 0 outside / not navigable, 1 navigable, 2 border; 5 cm cells, ``x = col * 0.05``,
    ``y = -row * 0.05``. Non-navigable cells are split into walls and furniture by
    :func:`~piprl.world.floorplan.classify_obstacles`.
    """
    path = Path(path)
    try:
        regular_file(path)
    except InputFileError as e:
        raise MapFormatError(path, e.detail) from None
    try:
        with (gzip.open(path) if path.suffix == ".gz" else open(path, "rb")) as f:
            raw = f.read(MAX_TEXT_BYTES + 1)  # a capped read: a small .gz can inflate to gigabytes
    except (OSError, EOFError) as e:
        raise MapFormatError(path, f"cannot read the file ({e})") from e
    if len(raw) > MAX_TEXT_BYTES:
        raise MapFormatError(path, f"larger than {MAX_TEXT_BYTES // (1024 * 1024)} MiB of text")
    try:
        text = raw.decode("ascii")
    except UnicodeDecodeError as e:
        raise MapFormatError(path, "not a text grid of comma-separated integers") from e
    first = next((line for line in text.splitlines() if line.strip()), "")
    _check_size(path, text.count("\n") + 1, first.count(",") + 1)  # before a row is parsed: rows cost memory
    rows = []
    for i, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        fields = line.strip().rstrip(",").split(",")
        try:
            rows.append(np.array([int(f) for f in fields], dtype=np.int16))
        except ValueError:
            bad = next((f for f in fields if re.fullmatch(r"\s*-?\d+\s*", f) is None), fields[0])
            raise MapFormatError(path, f"{brief(bad)} is not an integer cell value", line=i) from None
        except OverflowError:
            bad = next(f for f in fields if abs(int(f)) > 32767)
            raise MapFormatError(path, f"cell value {bad} is not 0, 1 or 2", line=i) from None
        if len(rows[-1]) != len(rows[0]):
            raise MapFormatError(path, f"row has {len(rows[-1])} cells, the first row has {len(rows[0])}",
                                 line=i)
        _check_size(path, len(rows), len(rows[0]))
    if not rows:
        raise MapFormatError(path, "the grid is empty")
    grid = np.stack(rows)
    unknown = sorted(set(np.unique(grid).tolist()) - {0, 1, 2})
    if unknown:
        r, c = np.argwhere(~np.isin(grid, [0, 1, 2]))[0]
        raise MapFormatError(path, f"unknown cell value {grid[r, c]} at column {c + 1} (values allowed: "
                             f"0 outside, 1 navigable, 2 border)", line=int(r) + 1)
    cells = classify_obstacles(grid == 0)
    cells[grid == 1] = CellClass.NAVIGABLE
    cells[grid == 2] = CellClass.BORDER
    return FloorPlan(cells, GIBSON_RESOLUTION_M, (0.0, 0.0), name or path.name.split(".")[0])


# ------------------------------------------------------------------------------- ROS map_server
def load_ros_map(yaml_path: str | Path, name: str | None = None) -> FloorPlan:
    """Load a ROS ``map_server`` map: a YAML file and the PGM/PNG image it names.

    Keys: ``image``, ``resolution`` (m/cell, > 0), ``origin`` ``[x, y, yaw]`` (world pose of the image's
    lower-left corner; yaw must be 0), ``negate`` (0/1), ``occupied_thresh`` and ``free_thresh``
    (0 ≤ free < occupied ≤ 1), optional ``mode`` (``trinary`` or ``scale``; both are read trinary).
    A pixel's occupancy is ``p = (255 - v) / 255`` (or ``v / 255`` with ``negate: 1``): ``p >
    occupied_thresh`` occupied, ``p < free_thresh`` free, otherwise unknown. Free cells become
    navigable; occupied cells become walls or furniture as in :func:`~piprl.world.edit.reclassify` (unmapped
    space counts as the outside, so the building's outer walls are walls).
    """
    yaml_path = Path(yaml_path)
    try:
        meta = read_yaml(yaml_path)
    except InputFileError as e:
        raise MapFormatError(yaml_path, e.detail, line=e.line) from None
    if not isinstance(meta, dict):
        raise MapFormatError(yaml_path, "expected a YAML mapping with keys image, resolution, origin, ...")
    required = ("image", "resolution", "origin", "occupied_thresh", "free_thresh")
    missing = [k for k in required if k not in meta]
    if missing:
        raise MapFormatError(yaml_path, f"missing key(s): {', '.join(missing)}")

    def number(key: str) -> float:
        v = meta[key]
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise MapFormatError(yaml_path, f"{key} must be a finite number, got {brief(v)}")
        return float(v)

    resolution = number("resolution")
    if not MIN_RESOLUTION_M <= resolution <= MAX_RESOLUTION_M:
        raise MapFormatError(yaml_path, f"resolution must be {MIN_RESOLUTION_M} to {MAX_RESOLUTION_M} m per cell, "
                             f"got {resolution}")
    occ, free_t = number("occupied_thresh"), number("free_thresh")
    if not 0 <= free_t < occ <= 1:
        raise MapFormatError(yaml_path, f"need 0 <= free_thresh < occupied_thresh <= 1, got {free_t}, {occ}")
    origin = meta["origin"]
    if (not isinstance(origin, list) or len(origin) != 3
            or not all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in origin)
            or max(abs(v) for v in origin[:2]) > 1e6):
        raise MapFormatError(yaml_path, f"origin must be a list [x, y, yaw] of finite numbers (|x|, |y| <= 1e6 m), "
                             f"got {brief(origin)}")
    if abs(origin[2]) > 1e-9:
        raise MapFormatError(yaml_path, f"rotated maps are not supported (origin yaw {origin[2]})")
    negate = meta.get("negate", 0)
    if negate not in (0, 1):
        raise MapFormatError(yaml_path, f"negate must be 0 or 1, got {brief(negate)}")
    mode = meta.get("mode", "trinary")
    if mode not in ("trinary", "scale"):
        raise MapFormatError(yaml_path, f"mode {brief(mode)} is not supported (use trinary or scale)")
    if not isinstance(meta["image"], str):
        raise MapFormatError(yaml_path, f"image must be a file name, got {brief(meta['image'])}")
    image_path = (yaml_path.parent / meta["image"]).resolve()
    if image_path.exists() and not image_path.is_file():
        raise MapFormatError(yaml_path, f"image {brief(meta['image'])} is not a regular file")
    try:
        with Image.open(image_path) as im:
            _check_size(image_path, im.size[1], im.size[0])  # before decoding: a small file can be huge
            pixels = np.asarray(im.convert("L"), dtype=float)
    except FileNotFoundError:
        raise MapFormatError(yaml_path, f"image {brief(meta['image'])} not found at {image_path}") from None
    except Image.DecompressionBombError:
        raise MapFormatError(image_path, f"the image has more than {MAX_CELLS:,} pixels") from None
    except (UnidentifiedImageError, OSError) as e:
        raise MapFormatError(image_path, f"unreadable image ({e})") from e

    p = pixels / 255.0 if negate else (255.0 - pixels) / 255.0
    occupied, free = p > occ, p < free_t
    if not occupied.any():
        # grey walls (e.g. 153, occupancy 0.40) read "unknown" by ROS's default thresholds: say so, rather than
        # give a building without walls that every ray crosses
        grey = ~occupied & ~free
        hint = ""
        if grey.any():
            values, counts = np.unique(np.round(p[grey], 3), return_counts=True)
            hint = (f"; {grey.mean():.0%} of the pixels are grey (occupancy between free_thresh and "
                    f"occupied_thresh, most often {values[np.argmax(counts)]:.3f}): if those are walls, set "
                    f"occupied_thresh below that in {yaml_path.name}")
        raise MapFormatError(yaml_path, f"no pixel is occupied at occupied_thresh {occ}, so the map has no walls"
                             + hint)
    # a SLAM map's outer walls meet unmapped space, not the image's edge (reclassify counts it as the outside)
    cells = np.full(occupied.shape, CellClass.UNKNOWN, dtype=np.int8)
    cells[occupied], cells[free] = CellClass.WALL, CellClass.NAVIGABLE
    cells = reclassify(cells)
    h = cells.shape[0]
    origin_m = (origin[0] + resolution / 2, origin[1] + (h - 0.5) * resolution)
    return FloorPlan(cells, resolution, origin_m, name or yaml_path.stem)


def save_ros_map(plan: FloorPlan, yaml_path: str | Path) -> Path:
    """Write ``plan`` as a ROS ``map_server`` map: ``<stem>.yaml`` and ``<stem>.pgm`` side by side.

    Free cells (navigable and border) are written free, walls and furniture occupied, unknown cells
    unknown (trinary, negate 0). Returns the YAML path.
    """
    yaml_path = Path(yaml_path)
    yaml_path.parent.mkdir(parents=True, exist_ok=True)
    pixels = np.full(plan.shape, _ROS_OCCUPIED, dtype=np.uint8)
    pixels[plan.free] = _ROS_FREE
    pixels[plan.cells == CellClass.UNKNOWN] = _ROS_UNKNOWN
    image_path = yaml_path.with_suffix(".pgm")
    Image.fromarray(pixels, mode="L").save(image_path)
    h = plan.shape[0]
    r = plan.resolution_m
    meta = {
        "image": image_path.name,
        "mode": "trinary",
        "resolution": r,
        "origin": [plan.origin_m[0] - r / 2, plan.origin_m[1] - (h - 0.5) * r, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    yaml_path.write_text(yaml.safe_dump(meta, sort_keys=False))
    return yaml_path


# ------------------------------------------------------------------------------ JSON wall polygons
def load_wall_json(path: str | Path, name: str | None = None) -> FloorPlan:
    """Rasterise a JSON plan of obstacle polygons in metres.

    Format::

        {"resolution_m": 0.05,                      # optional, default 0.05
         "bounds_m": [x_min, y_min, x_max, y_max],  # optional, default: the polygons' bounding box
         "walls": [[[x, y], [x, y], [x, y], ...], ...],
         "furniture": [[[x, y], ...], ...]}         # optional

    Each polygon is a closed region (at least 3 vertices, metres, world frame); cells whose centre lies
    inside a wall polygon become walls, inside a furniture polygon furniture, everything else within the
    bounds navigable.
    """
    path = Path(path)
    try:
        doc = parse_json(read_text(path), path)
    except InputFileError as e:
        raise MapFormatError(path, e.detail, line=e.line) from None
    if not isinstance(doc, dict) or "walls" not in doc:
        raise MapFormatError(path, "expected a JSON object with a 'walls' list of polygons")
    unknown_keys = set(doc) - {"resolution_m", "bounds_m", "walls", "furniture", "name"}
    if unknown_keys:
        raise MapFormatError(path, f"unknown key(s): {clip(', '.join(sorted(unknown_keys)))}")
    _plan_name(path, doc)
    res = doc.get("resolution_m", GIBSON_RESOLUTION_M)
    if (isinstance(res, bool) or not isinstance(res, int | float) or not math.isfinite(res)
            or not MIN_RESOLUTION_M <= res <= MAX_RESOLUTION_M):
        raise MapFormatError(path, f"resolution_m must be a number from {MIN_RESOLUTION_M} to {MAX_RESOLUTION_M} "
                             f"m, got {brief(res)}")

    def polygons(key: str) -> list[np.ndarray]:
        value = doc.get(key, [])
        if not isinstance(value, list):
            raise MapFormatError(path, f"'{key}' must be a list of polygons")
        out = []
        for i, poly in enumerate(value):
            try:
                arr = np.asarray(poly, dtype=float)
            except (TypeError, ValueError):
                arr = np.empty(0)
            if arr.ndim != 2 or arr.shape[1] != 2 or len(arr) < 3 or not np.isfinite(arr).all():
                raise MapFormatError(path, f"{key}[{i}] must be a list of at least 3 [x, y] number pairs")
            out.append(arr)
        return out

    walls, furniture = polygons("walls"), polygons("furniture")
    if not walls and not furniture:
        raise MapFormatError(path, "the plan has no polygons")
    if "bounds_m" in doc:
        b = doc["bounds_m"]
        if (not isinstance(b, list) or len(b) != 4
                or not all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in b)
                or not (b[0] < b[2] and b[1] < b[3])):
            raise MapFormatError(path, f"bounds_m must be [x_min, y_min, x_max, y_max], got {brief(b)}")
        x_min, y_min, x_max, y_max = map(float, b)
    else:
        allv = np.concatenate(walls + furniture)
        (x_min, y_min), (x_max, y_max) = allv.min(0), allv.max(0)
    _check_size(path, (y_max - y_min) / res + 1, (x_max - x_min) / res + 1)
    w = round((x_max - x_min) / res) + 1
    h = round((y_max - y_min) / res) + 1
    origin = (x_min, y_max)
    cells = np.full((h, w), CellClass.NAVIGABLE, dtype=np.int8)
    for kind, polys in ((CellClass.FURNITURE, furniture), (CellClass.WALL, walls)):
        for poly in polys:
            cols = (poly[:, 0] - origin[0]) / res
            rows = (origin[1] - poly[:, 1]) / res
            rr, cc = raster_polygon(rows, cols, shape=(h, w))
            cells[rr, cc] = kind
    return FloorPlan(cells, float(res), origin, name or doc.get("name") or path.stem)


def _plan_name(path: Path, doc: dict) -> str | None:
    named = doc.get("name")
    if named is not None and (not isinstance(named, str) or len(named) > 200):
        raise MapFormatError(path, f"name must be a text of at most 200 characters, got {brief(named)}")
    return named


def load_floorplan(path: str | Path, name: str | None = None) -> FloorPlan:
    """Load a floor-plan file of any supported format, chosen by suffix.

    ``.out``/``.out.gz`` (WAN/Gibson grid), ``.yaml``/``.yml`` (ROS map_server), ``.json`` (wall polygons).
    """
    p = Path(path)
    suffixes = "".join(p.suffixes[-2:]) if p.suffix == ".gz" else p.suffix
    if suffixes in (".out", ".out.gz"):
        return load_gibson_grid(p, name)
    if p.suffix in (".yaml", ".yml"):
        return load_ros_map(p, name)
    if p.suffix == ".json":
        return load_wall_json(p, name)
    raise MapFormatError(p, "unknown floor-plan format; expected .out, .out.gz, .yaml/.yml (ROS) or .json")
