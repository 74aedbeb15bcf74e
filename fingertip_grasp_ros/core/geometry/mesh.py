"""Triangle meshes as plain arrays: loading (open3d), transforming, sampling the surface.

The planner never needs a mesh (it works on clouds), but objects, the virtual sensor and
pybullet collision bodies do; one array type serves them all.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class TriangleMesh:
    """A triangle mesh.

    Parameters
    ----------
    vertices : array-like, shape (V, 3)
        Vertex positions in metres, in the object's frame.
    triangles : array-like, shape (T, 3)
        Vertex indices of each triangle, counter-clockwise seen from outside.
    """

    vertices: np.ndarray
    triangles: np.ndarray

    def __post_init__(self):
        vertices = np.ascontiguousarray(self.vertices, dtype=float)
        triangles = np.ascontiguousarray(self.triangles, dtype=np.int32)
        if vertices.ndim != 2 or vertices.shape[1] != 3 or vertices.shape[0] < 3:
            raise ValueError(f'vertices must have shape (V >= 3, 3), got {vertices.shape}')
        if triangles.ndim != 2 or triangles.shape[1] != 3 or triangles.shape[0] == 0:
            raise ValueError(f'triangles must have shape (T >= 1, 3), got {triangles.shape}')
        if not np.all(np.isfinite(vertices)):
            raise ValueError('mesh vertices are not all finite')
        if triangles.min() < 0 or triangles.max() >= vertices.shape[0]:
            raise ValueError('triangle indices point outside the vertex array')
        object.__setattr__(self, 'vertices', vertices)
        object.__setattr__(self, 'triangles', triangles)

    @property
    def extent(self) -> np.ndarray:
        """Axis-aligned bounding-box side lengths, shape (3,)."""
        return self.vertices.max(axis=0) - self.vertices.min(axis=0)

    def triangle_areas_and_normals(self):
        """Areas, shape (T,), and unit face normals, shape (T, 3), from the winding."""
        a, b, c = (self.vertices[self.triangles[:, k]] for k in range(3))
        cross = np.cross(b - a, c - a)
        double_area = np.linalg.norm(cross, axis=1)
        normals = cross / np.maximum(double_area, 1e-300)[:, None]
        return 0.5 * double_area, normals

    def transformed(self, rotation=np.eye(3), translation=np.zeros(3), scale=1.0) -> TriangleMesh:
        """``rotation @ (scale * v) + translation`` for every vertex; a negative-determinant
        (mirroring) scale flips the winding so normals stay outward."""
        scale = np.broadcast_to(np.asarray(scale, dtype=float), (3,))
        vertices = (self.vertices * scale) @ np.asarray(rotation, dtype=float).T + translation
        triangles = self.triangles if np.prod(scale) > 0 else self.triangles[:, ::-1]
        return TriangleMesh(vertices, triangles)

    def centred(self) -> TriangleMesh:
        """The mesh moved so its bounding-box centre is at the origin."""
        centre = 0.5 * (self.vertices.max(axis=0) + self.vertices.min(axis=0))
        return TriangleMesh(self.vertices - centre, self.triangles)

    def write_obj(self, stream) -> None:
        """Write the mesh as Wavefront OBJ text (vertices, 1-based triangles) to ``stream``."""
        # one format over the whole array: np.savetxt formats row by row, several times slower
        stream.write(('v %.9g %.9g %.9g\n' * len(self.vertices))
                     % tuple(self.vertices.ravel().tolist()))
        stream.write(('f %d %d %d\n' * len(self.triangles))
                     % tuple((self.triangles + 1).ravel().tolist()))

    def to_open3d(self):
        import open3d as o3d
        return o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(self.vertices),
                                         o3d.utility.Vector3iVector(self.triangles))


def load_mesh(path) -> TriangleMesh:
    """Read a mesh file with open3d's model reader (assimp: it triangulates quads, which the
    plain OBJ reader silently drops), merging all its parts into one mesh.

    Raises
    ------
    ValueError
        When the file holds no triangles.
    """
    import open3d as o3d
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f'no such file: {path}')
    model = o3d.io.read_triangle_model(path, print_progress=False)
    vertices, triangles, offset = [], [], 0
    for part in model.meshes:
        v = np.asarray(part.mesh.vertices)
        t = np.asarray(part.mesh.triangles)
        if t.size:
            vertices.append(v)
            triangles.append(t + offset)
            offset += v.shape[0]
    if triangles:
        merged = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(np.vstack(vertices)),
                                           o3d.utility.Vector3iVector(np.vstack(triangles)))
    else:  # assimp reads no PLY here; open3d's own reader does
        merged = o3d.io.read_triangle_mesh(path)
    if len(merged.triangles) == 0:
        raise ValueError(f'{path}: no triangles could be read')
    merged.merge_close_vertices(1e-9)
    merged.remove_degenerate_triangles()
    merged.remove_unreferenced_vertices()
    return TriangleMesh(np.asarray(merged.vertices), np.asarray(merged.triangles))


def make_box(size) -> TriangleMesh:
    """A closed box centred at the origin, side lengths ``size`` (3,) in metres."""
    import open3d as o3d
    sx, sy, sz = (float(s) for s in size)
    box = o3d.geometry.TriangleMesh.create_box(sx, sy, sz)
    box.translate((-sx / 2, -sy / 2, -sz / 2))
    return TriangleMesh(np.asarray(box.vertices), np.asarray(box.triangles))


def sample_surface(mesh: TriangleMesh, count: int, rng: np.random.Generator | None = None):
    """Sample points uniformly by area over the surface.

    Parameters
    ----------
    mesh : TriangleMesh
    count : int
        Number of points.
    rng : numpy.random.Generator, optional

    Returns
    -------
    points : ndarray, shape (count, 3)
    normals : ndarray, shape (count, 3)
        The face normals, turned so most point away from the mesh centroid (files with the
        opposite winding convention come out outward too).
    """
    if count < 1:
        raise ValueError(f'sample count must be at least 1, got {count}')
    rng = np.random.default_rng() if rng is None else rng
    areas, normals = mesh.triangle_areas_and_normals()
    if not areas.sum() > 0:
        raise ValueError('mesh has zero surface area')
    faces = rng.choice(areas.size, size=count, p=areas / areas.sum())
    u, v = rng.random(count), rng.random(count)
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    a, b, c = (mesh.vertices[mesh.triangles[faces, k]] for k in range(3))
    points = a + u[:, None] * (b - a) + v[:, None] * (c - a)
    point_normals = normals[faces]
    centre = points.mean(axis=0)
    if np.sum(np.einsum('ij,ij->i', point_normals, points - centre)) < 0:
        point_normals = -point_normals
    return points, point_normals
