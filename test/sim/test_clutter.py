"""Clutter layouts: objects 3-15 cm apart on the table, the same layout from the same seed,
and a depth frame that says which object each pixel saw."""
import numpy as np
import pytest

from fingertip_grasp_ros.sim.clutter import (
    MAX_GAP, MIN_GAP, TABLE_LABEL, ClutterScene, clutter_layout, footprint_gap)


def square(x, y, side=1.0):
    return np.array([[x, y], [x + side, y], [x + side, y + side], [x, y + side]])


def test_footprint_gap_is_the_distance_between_polygons_and_negative_where_they_overlap():
    assert footprint_gap(square(0, 0), square(3, 0)) == pytest.approx(2.0)
    assert footprint_gap(square(0, 0), square(2, 2)) == pytest.approx(np.sqrt(2))
    assert footprint_gap(square(0, 0), square(0.5, 0)) == pytest.approx(-0.5)
    assert footprint_gap(square(0, 0), square(1, 0)) == pytest.approx(0.0)


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_every_object_stands_3_to_15_cm_from_its_nearest_and_at_least_3_cm_from_all(seed):
    layout = clutter_layout(['mug', 'milk_box', 'cylinder', 'bunny'],
                            np.random.default_rng(seed))
    gaps = layout.gaps()
    assert np.all(gaps >= MIN_GAP - 1e-3)
    assert np.all(gaps.min(axis=1) <= MAX_GAP + 1e-3)
    for placed in layout.objects:  # standing on the table, not in it
        assert placed.mesh.vertices[:, 2].min() == pytest.approx(0.0, abs=1e-6)


def test_a_seed_gives_the_same_layout_and_another_seed_another():
    names = ['mug', 'milk_box', 'duck']
    first = clutter_layout(names, np.random.default_rng(7))
    again = clutter_layout(names, np.random.default_rng(7))
    other = clutter_layout(names, np.random.default_rng(8))
    for a, b in zip(first.objects, again.objects):
        np.testing.assert_allclose(a.translation, b.translation, atol=1e-9)
    assert max(np.linalg.norm(a.translation - b.translation)
               for a, b in zip(first.objects, other.objects)) > 0.01


def test_the_frame_sees_every_object_and_labels_its_pixels():
    layout = clutter_layout(['mug', 'milk_box', 'cylinder'], np.random.default_rng(3))
    view = ClutterScene(layout).view(rng=np.random.default_rng(0))
    assert np.count_nonzero(view.labels == TABLE_LABEL) > 50_000
    for index, placed in enumerate(layout.objects):
        points = view.object_points(index)
        assert len(points) > 500, placed.name
        # the labelled points lie on that object: within the noise of its bounding box
        lower, upper = placed.mesh.vertices.min(axis=0), placed.mesh.vertices.max(axis=0)
        rotation, origin = view.camera_pose
        world = points @ rotation.T + origin
        inside = np.all((world > lower - 0.005) & (world < upper + 0.005), axis=1)
        assert inside.mean() > 0.99, placed.name


def test_bad_layouts_are_refused():
    with pytest.raises(ValueError, match='gaps'):
        clutter_layout(['mug', 'duck'], np.random.default_rng(0), min_gap=0.2, max_gap=0.1)
    with pytest.raises(ValueError, match='at least one'):
        clutter_layout([], np.random.default_rng(0))


def test_the_judge_finds_a_hand_in_a_neighbour_and_none_beside_a_far_one(stored_grasps):
    """A stored grasp of the milk box on the table: a small box far away leaves it stable and
    untouched; the same box where the palm is counts as touched and hit, about as deep as the
    box reaches into the palm."""
    from fingertip_grasp_ros.core.geometry.mesh import make_box
    from fingertip_grasp_ros.sim.clutter_judge import ClutterJudge
    from fingertip_grasp_ros.sim.objects import load_object
    from fingertip_grasp_ros.sim.tabletop import TabletopScene
    grasp, = stored_grasps['milk_box_on_table']
    box = TabletopScene(load_object('milk_box')).mesh
    verdicts = {}
    for name, centre in (('far', grasp.position + [0.5, 0.5, 0.0]), ('palm', grasp.position)):
        other = make_box((0.03, 0.03, 0.03)).transformed(translation=centre)
        with ClutterJudge([box, other]) as judge:
            verdicts[name] = judge.judge(0, grasp.joint_positions, grasp.position,
                                         grasp.quat_xyzw,
                                         preshape_positions=grasp.preshape_positions)
    far, palm = verdicts['far'], verdicts['palm']
    assert far.stable and not far.wrong_object_touched and not far.neighbour_hit
    assert palm.touched == (1,) and palm.hit == (1,) and 0.005 < palm.hit_depth < 0.05
    assert 'palm_link' in palm.execution.other_links
