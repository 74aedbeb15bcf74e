"""Built-in objects: meshes that pybullet_data ships, at sizes a Barrett hand can grasp.

Every object comes back as a :class:`TriangleMesh` in metres, in its own frame: z up, the
bounding-box centre at the origin.

pybullet_data's bunny and mug are coarse polyhedra (902 and 864 triangles, facets 14 and 10 mm
across), stand-ins for smooth objects: the paper's bunny is the 35 000-vertex Stanford scan.
With an 11.5 mm pad, a facet edge then decides whether a grasp is force closure, so those two
are smoothed with Loop subdivision (open3d) before scaling; the limit surface stays within a few
millimetres of the original.
"""
from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass

import numpy as np
import pybullet_data

from fingertip_grasp_ros.core.geometry.mesh import TriangleMesh, load_mesh, make_box
from fingertip_grasp_ros.core.hand.urdf import parse_floats, rpy_rotation

#: The mesh files' own "up" is y for the bunny (Stanford convention); this turns y up into z up.
_Y_UP_TO_Z_UP = ((1.0, 0.0, 0.0), (0.0, 0.0, -1.0), (0.0, 1.0, 0.0))


@dataclass(frozen=True)
class ObjectSpec:
    """How a built-in object is made.

    Parameters
    ----------
    description : str
        What it is and how big, for ``fingertip-grasp objects``.
    mesh_file : str, optional
        Path under ``pybullet_data``; None for a generated shape.
    urdf_file : str, optional
        Path under ``pybullet_data`` of a URDF whose first visual mesh (with its scale and
        origin) is used.
    rotation : tuple of tuples, shape (3, 3)
        Applied after the URDF transform, to put the object's up along z.
    height : float, optional
        Scale uniformly so the z extent is this many metres (when the file's units are not).
    box_size : tuple of float, optional
        Make a box of these x, y, z sizes (m) instead of reading a file.
    smoothing : int
        Rounds of Loop subdivision (each splits a triangle into four), before scaling.
    """

    description: str
    mesh_file: str | None = None
    urdf_file: str | None = None
    rotation: tuple = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    height: float | None = None
    box_size: tuple | None = None
    smoothing: int = 0


BUILTIN_OBJECTS = {
    'bunny': ObjectSpec('Stanford bunny, 15 cm tall (bunny.obj, smoothed)',
                        mesh_file='bunny.obj', rotation=_Y_UP_TO_Z_UP, height=0.15,
                        smoothing=2),
    'mug': ObjectSpec('mug with handle, 10 cm tall (objects/mug.urdf, smoothed): the '
                      'paper\'s Cup', urdf_file='objects/mug.urdf', smoothing=2),
    'duck': ObjectSpec('rubber duck, 8 cm long (duck_vhacd.urdf visual mesh)',
                       urdf_file='duck_vhacd.urdf'),
    'teddy': ObjectSpec('teddy bear, 9 cm (teddy_vhacd.urdf convex pieces)',
                        urdf_file='teddy_vhacd.urdf'),
    'cylinder': ObjectSpec('toy cylinder, 12 cm long (toys/cylinder.obj)',
                           mesh_file='toys/cylinder.obj'),
    'prism': ObjectSpec('toy triangular prism, 12 cm tall (toys/prism.obj)',
                        mesh_file='toys/prism.obj'),
    'milk_box': ObjectSpec('milk-carton box, 7 x 7 x 20 cm (generated)',
                           box_size=(0.07, 0.07, 0.20)),
    'spatula': ObjectSpec('thin flat blade, 18 x 6 x 0.8 cm (generated): our stand-in for '
                          'the paper\'s Spoon', box_size=(0.18, 0.06, 0.008)),
}

_RANDOM_URDF = re.compile(r'^random_?(\d{1,3})$')


def object_names() -> list[str]:
    """Names accepted by :func:`load_object`; ``random_<n>`` (0 … 999) is accepted too."""
    return sorted(BUILTIN_OBJECTS) + ['random_<0-999>']


def object_mesh(name_or_path: str) -> TriangleMesh:
    """A built-in object (:func:`load_object`), or a mesh file (``.obj .stl .off .gltf .glb
    .ply``) in metres, centred on its bounding box.

    Raises
    ------
    ValueError
        For an unknown object, or a mesh whose largest side is not an object's size in metres
        (a file in millimetres, say).
    FileNotFoundError
        For a mesh path that does not exist.
    """
    from fingertip_grasp_ros.core.geometry.cloud import (
        MAX_OBJECT_EXTENT, MESH_SUFFIXES, MIN_OBJECT_EXTENT)

    if os.path.splitext(name_or_path)[1].lower() not in MESH_SUFFIXES + ('.ply',):
        return load_object(name_or_path)
    mesh = load_mesh(name_or_path).centred()
    size = float(np.max(mesh.extent))
    if not MIN_OBJECT_EXTENT <= size <= MAX_OBJECT_EXTENT:
        raise ValueError(f'{name_or_path}: largest side {size:g}, not within '
                         f'[{MIN_OBJECT_EXTENT}, {MAX_OBJECT_EXTENT}] m; a mesh file must be '
                         'in metres')
    return mesh


def mesh_from_urdf(urdf_path: str) -> TriangleMesh:
    """The first visual mesh of a URDF, with the scale and origin the URDF gives it."""
    root = ElementTree.parse(urdf_path).getroot()
    visual = root.find('.//visual')
    mesh_tag = visual.find('geometry/mesh') if visual is not None else None
    if mesh_tag is None:
        raise ValueError(f'{urdf_path}: no visual mesh')
    origin = visual.find('origin')
    xyz = parse_floats(origin.get('xyz') if origin is not None else None, (0, 0, 0))
    rpy = parse_floats(origin.get('rpy') if origin is not None else None, (0, 0, 0))
    scale = parse_floats(mesh_tag.get('scale'), (1, 1, 1))
    mesh = load_mesh(os.path.join(os.path.dirname(urdf_path), mesh_tag.get('filename')))
    return mesh.transformed(rpy_rotation(rpy), xyz, scale)


def loop_subdivided(mesh: TriangleMesh, rounds: int) -> TriangleMesh:
    """``mesh`` smoothed by ``rounds`` of Loop subdivision (4**rounds times the triangles);
    coincident vertices are merged first, so the surface is one connected piece."""
    o3d_mesh = mesh.to_open3d()
    o3d_mesh.merge_close_vertices(1e-9)
    o3d_mesh.remove_degenerate_triangles()
    smooth = o3d_mesh.subdivide_loop(number_of_iterations=rounds)
    return TriangleMesh(np.asarray(smooth.vertices, dtype=float),
                        np.asarray(smooth.triangles, dtype=np.int32))


def load_object(name: str) -> TriangleMesh:
    """A built-in object's mesh, z up, centred, in metres.

    Parameters
    ----------
    name : str
        One of :data:`BUILTIN_OBJECTS`, or ``random_<n>`` for ``pybullet_data/random_urdfs``.

    Raises
    ------
    ValueError
        For an unknown name, listing the known ones.
    """
    data = pybullet_data.getDataPath()
    match = _RANDOM_URDF.match(name)
    if match:
        number = int(match.group(1))
        urdf = os.path.join(data, 'random_urdfs', f'{number:03d}', f'{number:03d}.urdf')
        if not os.path.isfile(urdf):
            raise ValueError(f'no random_urdfs object number {number} (0 … 999)')
        return mesh_from_urdf(urdf).centred()
    if name not in BUILTIN_OBJECTS:
        raise ValueError(f'unknown object {name!r}; known: {", ".join(object_names())}')
    spec = BUILTIN_OBJECTS[name]
    if spec.box_size is not None:
        return make_box(spec.box_size)
    if spec.urdf_file is not None:
        mesh = mesh_from_urdf(os.path.join(data, spec.urdf_file))
    else:
        mesh = load_mesh(os.path.join(data, spec.mesh_file))
    mesh = mesh.transformed(spec.rotation)
    if spec.smoothing:
        mesh = loop_subdivided(mesh, spec.smoothing)
    if spec.height is not None:
        mesh = mesh.transformed(scale=spec.height / mesh.extent[2])
    return mesh.centred()
