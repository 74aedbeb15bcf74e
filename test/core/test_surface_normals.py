import functools

import numpy as np
from numpy.testing import assert_allclose

from fingertip_grasp_ros.core.grasp.surface_normals import SurfaceNormals, fragile_share
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.scanner import scan_object


def _box_edge_surface(spacing=0.001):
    """Two faces of a box meeting at the edge x = 0, z = 0: the top (z = 0, x <= 0, normal +z)
    and the side (x = 0, z <= 0, normal +x), each 5 cm deep along y."""
    ticks = np.arange(-0.05, 1e-9, spacing)
    a, y = [g.ravel() for g in np.meshgrid(ticks, np.arange(-0.025, 0.025 + 1e-9, spacing))]
    top = np.column_stack([a, y, np.zeros_like(a)])
    side = np.column_stack([np.zeros_like(a), y, a])
    points = np.vstack([top, side])
    normals = np.vstack([np.tile([0.0, 0.0, 1.0], (len(top), 1)),
                         np.tile([1.0, 0.0, 0.0], (len(side), 1))])
    return SurfaceNormals(points, normals)


def test_perturbed_contacts_stay_near_and_see_both_faces_at_an_edge(rng):
    surface = _box_edge_surface()
    contacts = np.array([[-0.02, 0.0, 0.0], [0.0, 0.0, 0.0]])  # mid-face, on the edge
    points, normals = surface.perturbed_contacts(contacts, 0.003, 64, rng)
    assert points.shape == normals.shape == (64, 2, 3)
    assert np.all(np.linalg.norm(points - contacts, axis=2) <= 0.003 + 1e-12)
    assert np.all(normals[:, 0] == [0.0, 0.0, 1.0])  # the face: one normal
    edge_normals = {tuple(n) for n in normals[:, 1]}
    assert edge_normals == {(0.0, 0.0, 1.0), (1.0, 0.0, 0.0)}  # the edge: either face's


def test_fragile_share_refuses_a_box_grasp_with_a_contact_on_an_edge():
    """Face-centre contacts on a milk box keep force closure when moved by 3 mm; moving one
    contact onto a vertical edge makes the grasp depend on which face the millimetre picks."""
    cloud = scan_object(load_object('milk_box'))
    surface = SurfaceNormals(cloud.points, cloud.normals)
    faces = np.array([[-0.035, -0.015, 0.0], [-0.035, 0.015, 0.0], [0.035, 0.0, 0.0]])
    on_edge = faces.copy()
    on_edge[2] = [0.035, 0.035, 0.0]
    share = functools.partial(fragile_share, surface, centre=np.zeros(3), friction=0.5,
                              torque_scale=0.1, cone_edges=8, radius=0.003, samples=32)
    assert share(faces) == 0.0
    assert share(on_edge) > 0.2
    assert share(on_edge, samples=0) == 0.0  # the check turned off


def test_thickness_behind_a_contact_is_the_distance_to_the_opposite_face():
    """The spatula's blade is 8 mm thick, the milk box 7 cm across; an open sheet has no
    opposite face."""
    spatula, box = (scan_object(load_object(name)) for name in ('spatula', 'milk_box'))
    blade = SurfaceNormals(spatula.points, spatula.normals)
    on_top = np.array([[0.02, 0.0, 0.004]])
    assert_allclose(blade.thickness(on_top, [[0.0, 0.0, 1.0]], 0.002), [0.008], atol=1e-3)
    sides = SurfaceNormals(box.points, box.normals)
    assert_allclose(sides.thickness([[0.035, 0.0, 0.0]], [[1.0, 0.0, 0.0]], 0.002), [0.07],
                    atol=1e-3)
    top_only = box.points[:, 2] > 0.099
    sheet = SurfaceNormals(box.points[top_only], box.normals[top_only])
    assert sheet.thickness([[0.0, 0.0, 0.1]], [[0.0, 0.0, 1.0]], 0.002)[0] == np.inf
