"""A triangle surface from a point cloud (open3d ball pivoting), for collision checks.

Ball pivoting keeps the surface where the cloud is, so a single partial view gives an open
sheet over what was seen instead of a closed guess at what was not. The pivoted surface is then
simplified by quadric edge collapse: pybullet's closest-point query reports (and so pays for)
every triangle within reach of a link, and the closing, clearance and edge checks of
realisation make hundreds of those queries a round.
"""
from __future__ import annotations

import numpy as np

from fingertip_grasp_ros.core.geometry.cloud import PointCloud, estimate_normals, voxel_downsample
from fingertip_grasp_ros.core.geometry.mesh import TriangleMesh


def reconstruct_surface(cloud: PointCloud, spacing: float = 0.003,
                        decimation: float = 1e-11) -> TriangleMesh:
    """Ball-pivoting surface of ``cloud`` thinned to ``spacing`` metres, simplified.

    Parameters
    ----------
    cloud : PointCloud
        The object's points (and normals, estimated when missing), in the world frame.
    spacing : float
        Voxel size (m) the cloud is thinned to before pivoting.
    decimation : float
        Largest quadric error (open3d's ``maximum_error``: squared distance to the merged
        triangles' planes, weighted by their areas, m^4) an edge collapse may add; 0 keeps the
        pivoted surface. At 3 mm spacing, 1e-11 keeps every vertex within about half a
        millimetre of the true surface with several times fewer triangles.

    Returns
    -------
    TriangleMesh
        In the cloud's frame.

    Raises
    ------
    ValueError
        When no triangle could be made (too few or too scattered points).
    """
    import open3d as o3d
    from fingertip_grasp_ros.core.geometry.cloud import to_open3d
    thin = voxel_downsample(cloud, spacing)
    if not thin.has_normals:
        thin = estimate_normals(thin, radius=3 * spacing)
    radii = o3d.utility.DoubleVector([1.5 * spacing, 3 * spacing, 6 * spacing])
    mesh = o3d.geometry.TriangleMesh.create_from_point_cloud_ball_pivoting(to_open3d(thin), radii)
    if len(mesh.triangles) == 0:
        raise ValueError(f'could not reconstruct a surface from {len(cloud)} points')
    if decimation > 0:
        mesh = mesh.simplify_quadric_decimation(0, maximum_error=decimation)
    return TriangleMesh(np.asarray(mesh.vertices), np.asarray(mesh.triangles))
