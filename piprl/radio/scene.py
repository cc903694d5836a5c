"""Radio scenes: floor-plan obstacles extruded to closed 3-D prisms, as meshes and Sionna RT scenes."""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry.polygon import orient

from piprl.radio.config import FIXED_MATERIALS, RadioConfig
from piprl.radio.llvm import import_sionna
from piprl.world.floorplan import FloorPlan


def extrude(polygons: list[shapely.Polygon], z0_m: float, z1_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Closed prisms from polygons (holes allowed): ``(V, 3)`` float32 vertices and ``(F, 3)`` uint32 faces.

    Side walls are two triangles per ring edge; caps come from a constrained Delaunay triangulation.
    Faces are wound so their normals point out of the solid, and coincident vertices are shared, so the
    ray tracer sees every vertical corner and door jamb as a wedge that can diffract.
    """
    verts: list[np.ndarray] = []
    faces: list[np.ndarray] = []
    n = 0
    for poly in polygons:
        poly = orient(poly, sign=1.0)  # exterior counter-clockwise, holes clockwise
        for ring in [poly.exterior, *poly.interiors]:
            p = np.asarray(ring.coords)[:-1]
            q = np.roll(p, -1, axis=0)
            k = len(p)
            quad = np.concatenate([np.c_[p, np.full(k, z0_m)], np.c_[q, np.full(k, z0_m)],
                                   np.c_[q, np.full(k, z1_m)], np.c_[p, np.full(k, z1_m)]])
            i = np.arange(k)
            verts.append(quad)
            faces.append(n + np.concatenate([np.c_[i, i + k, i + 2 * k], np.c_[i, i + 2 * k, i + 3 * k]]))
            n += 4 * k
        tris = shapely.get_parts(shapely.constrained_delaunay_triangles(poly))
        corners = np.stack([np.asarray(orient(t, 1.0).exterior.coords)[:3] for t in tris])  # (T, 3, 2)
        t = len(corners)
        flat = corners.reshape(-1, 2)
        verts.append(np.c_[flat, np.full(3 * t, z1_m)])
        faces.append(n + np.arange(3 * t).reshape(t, 3))  # top cap, normal up
        n += 3 * t
        verts.append(np.c_[flat, np.full(3 * t, z0_m)])
        faces.append(n + np.arange(3 * t).reshape(t, 3)[:, ::-1])  # bottom cap, normal down
        n += 3 * t
    welded, index = np.unique(np.concatenate(verts).astype(np.float32), axis=0, return_inverse=True)
    return welded, index.ravel()[np.concatenate(faces)].astype(np.uint32)


def slab(extent_m: tuple[float, float, float, float], z_m: float, thickness_m: float
         ) -> tuple[np.ndarray, np.ndarray]:
    """A horizontal slab over ``extent_m`` (x_min, x_max, y_min, y_max) from ``z_m`` up by ``thickness_m``."""
    x0, x1, y0, y1 = extent_m
    return extrude([shapely.box(x0, y0, x1, y1)], z_m, z_m + thickness_m)


def scene_meshes(plan: FloorPlan, config: RadioConfig) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The triangle meshes of a floor plan's radio scene, by object name.

    Walls (and furniture, if ``config.furniture``) are prisms from ``-config.wall_overhang_m`` to
    ``config.ceiling_height_m + config.wall_overhang_m``, so their top and bottom edges are buried in the
    floor and ceiling slabs when those are present; paths touching a point outside the floor-to-ceiling
    band are discarded by the tracer either way.
    """
    z0, z1 = -config.wall_overhang_m, config.ceiling_height_m + config.wall_overhang_m
    meshes = {}
    walls = plan.obstacle_polygons("wall", config.polygon_tolerance_m)
    if walls:
        meshes["walls"] = extrude(walls, z0, z1)
    if config.furniture:
        furniture = plan.obstacle_polygons("furniture", config.polygon_tolerance_m)
        if furniture:
            meshes["furniture"] = extrude(furniture, z0, z1)
    if config.floor_and_ceiling:
        meshes["floor"] = slab(plan.extent_m, -0.2, 0.2)
        meshes["ceiling"] = slab(plan.extent_m, config.ceiling_height_m, 0.2)
    return meshes


def sionna_scene(plan: FloorPlan, config: RadioConfig):
    """A Sionna RT scene of the floor plan at ``config.frequency_hz`` with isotropic single antennas.

    Materials: walls ``config.wall_material`` and furniture ``config.furniture_material`` (an ITU material, or one
    of fixed permittivity and conductivity), floor ITU concrete, ceiling ITU ceiling board. Transmitters and
    receivers are added by the caller.
    """
    mi, rt = import_sionna()
    materials = {"walls": config.wall_material, "furniture": config.furniture_material,
                 "floor": "concrete", "ceiling": "ceiling_board"}
    scene = rt.load_scene()
    scene.frequency = config.frequency_hz
    objects = []
    for name, (v, f) in scene_meshes(plan, config).items():
        mesh = mi.Mesh(name, vertex_count=len(v), face_count=len(f))
        params = mi.traverse(mesh)
        params["vertex_positions"] = mi.Float(v.ravel())
        params["faces"] = mi.UInt32(f.ravel())
        params.update()
        thickness = config.furniture_thickness_m if name == "furniture" else config.wall_thickness_m
        if materials[name] in FIXED_MATERIALS:
            permittivity, conductivity_s_m = FIXED_MATERIALS[materials[name]]
            material = rt.RadioMaterial(f"{name}-{materials[name]}", thickness=thickness,
                                        relative_permittivity=permittivity, conductivity=conductivity_s_m)
        else:
            material = rt.ITURadioMaterial(f"{name}-{materials[name]}", materials[name], thickness=thickness)
        objects.append(rt.SceneObject(mi_mesh=mesh, name=name, radio_material=material))
    scene.add(objects)
    scene.tx_array = rt.PlanarArray(num_rows=1, num_cols=1, pattern="iso", polarization="V")
    scene.rx_array = rt.PlanarArray(num_rows=1, num_cols=1, pattern="iso", polarization="V")
    return scene
