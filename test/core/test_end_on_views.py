"""The tabletop views that failed most: the cylinder lying on its side seen near end-on.

Two things made most of its rounds fail there. The depth camera loses pixels at grazing rays
beside the silhouette, and the completion's visibility map took those holes for "seen past
the object": mirror images hidden behind the silhouette contradicted an exact plane, the
shadow hypothesis was kept beside it. And each of the cylinder's two mirror planes leaves a
hole where the other puts the far side: a contact there was refused as having "no surface
within 20 mm" on the other hypothesis.
"""
import numpy as np
import pytest

from fingertip_grasp_ros.core.geometry.mesh import make_box, sample_surface
from fingertip_grasp_ros.core.grasp.checks import HYPOTHESIS_REACH
from fingertip_grasp_ros.core.grasp.shape_hypotheses import ShapeHypothesis
from fingertip_grasp_ros.core.perception.completion import VisibilityMap


def test_a_hole_of_a_few_pixels_hides_what_is_behind_it_a_wide_gap_does_not():
    # a wall 1 m ahead, 1 mm grid, with a 3 mm hole in it and nothing right of x = 0.05
    x, y = np.meshgrid(np.arange(-0.1, 0.05, 0.001), np.arange(-0.1, 0.1, 0.001))
    wall = np.column_stack([x.ravel(), y.ravel(), np.ones(x.size)])
    hole = np.hypot(wall[:, 0], wall[:, 1]) < 0.0015
    seen = VisibilityMap(wall[~hole], np.zeros(3), view_axis=[0, 0, 1.0])
    behind_hole, in_front = [0.0, 0.0, 1.2], [0.0, 0.0, 0.8]
    behind_gap = [0.09 * 1.2, 0.0, 1.2]  # on the ray through the empty right side
    verdict = seen.contradicts(np.array([behind_hole, in_front, behind_gap]), 0.006)
    assert verdict.tolist() == [False, True, True]


@pytest.fixture(scope='module')
def end_on_view():
    """The cylinder's tabletop frame from azimuth 218.7, 40 degrees down (noise 1 mm), the
    planner's completion of it, and the true mesh in the camera's frame."""
    from fingertip_grasp_ros.core.planner import GraspPlanner
    from fingertip_grasp_ros.core.planner_config import PlannerConfig
    from fingertip_grasp_ros.sim.objects import object_mesh
    from fingertip_grasp_ros.sim.tabletop import TabletopScene

    scene = TabletopScene(object_mesh('cylinder'))
    frame = scene.view(218.7, 40.0, 0.001, np.random.default_rng(0))
    with GraspPlanner(PlannerConfig(fingertip_radius=0.0115)) as planner:
        prepared, _ = planner.prepare(frame.optical_cloud())
    rotation, translation = frame.camera_pose
    truth = scene.mesh.transformed(rotation.T, -rotation.T @ translation)
    return prepared.completion, truth


def test_the_cylinder_seen_end_on_is_completed_by_its_mirror_planes_alone(end_on_view):
    completion, truth = end_on_view
    from scipy.spatial import cKDTree

    kinds = [h.kind for h in completion.hypotheses]
    assert kinds and set(kinds) == {'mirror'}, completion.describe()
    # an exact plane: almost no mirrored point is seen through (0.22 when holes counted)
    assert completion.hypotheses[0].score < 0.05, completion.describe()
    surface = cKDTree(sample_surface(truth, 20000, np.random.default_rng(1))[0])
    for hypothesis in completion.hypotheses:
        inferred = hypothesis.cloud.points[~hypothesis.cloud.observed_mask]
        assert np.median(surface.query(inferred)[0]) < 0.004


def test_a_contact_in_the_other_planes_hole_is_left_where_it_is(end_on_view):
    completion, _ = end_on_view
    assert len(completion.hypotheses) >= 2, completion.describe()
    first, second = completion.hypotheses[:2]
    other = ShapeHypothesis.of(second.cloud.points, second.cloud.normals)
    # the first hypothesis's far side where the second has no surface within reach
    points, normals = first.cloud.points, first.cloud.normals
    far = other.surface.distance(points) > HYPOTHESIS_REACH
    sides = far & (np.abs(normals @ normals[far].mean(axis=0)) > 0.9)
    assert np.count_nonzero(sides) > 20
    pick = np.flatnonzero(sides)[np.argmin(np.linalg.norm(
        points[sides] - np.median(points[sides], axis=0), axis=1))]
    contact, outward = points[pick], normals[pick]
    moved = other.moved(contact[None], outward[None], HYPOTHESIS_REACH)
    assert moved.silent.tolist() == [True] and moved.distance[0] == 0
    np.testing.assert_allclose(moved.points[0], contact)
    # out beyond the hypothesis's object the finger would close on nothing: refused
    away = other.moved((contact + 0.05 * outward)[None], outward[None], HYPOTHESIS_REACH)
    assert not away.silent[0] and away.distance[0] > HYPOTHESIS_REACH


def test_a_contact_with_the_surface_elsewhere_on_the_fingers_line_is_moved(rng):
    """A box hypothesis and contacts 3 cm inside its faces: the finger would meet the face
    first, so the contact moves there (it is not a hole), and without normals nothing is
    left in place."""
    box = make_box((0.1, 0.1, 0.1))
    points, normals = sample_surface(box, 6000, rng)
    hypothesis = ShapeHypothesis.of(points, normals)
    inside = np.array([[0.02, 0.0, 0.0], [0.0, -0.02, 0.0]])
    outward = np.array([[1.0, 0, 0], [0, -1.0, 0]])
    moved = hypothesis.moved(inside, outward, 0.02)
    assert not np.any(moved.silent) and np.all(moved.distance > 0.025)
    np.testing.assert_allclose(moved.outward, outward, atol=1e-9)
    assert not np.any(hypothesis.moved(inside).silent)
    # with the face around the line cut out, the same contact is in a hole
    kept = ~((points[:, 0] > 0.049) & (np.abs(points[:, 1]) < 0.03)
             & (np.abs(points[:, 2]) < 0.03))
    holed = ShapeHypothesis.of(points[kept], normals[kept])
    assert holed.moved(inside[:1], outward[:1], 0.02).silent.tolist() == [True]
