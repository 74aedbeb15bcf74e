"""What a typed request asks (target, approach constraint, up), read from its fields, checked,
and moved into the planned cloud's frame; and the scene an answer reports in its frame. The
policy, without DDS."""
import math
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from fingertip_grasp_interfaces.srv import PlanGrasp
from fingertip_grasp_ros.core.geometry.cloud import PointCloud
from fingertip_grasp_ros.core.geometry.transform_buffer import (
    RigidTransform, UnknownFrameError)
from fingertip_grasp_ros.core.perception.scene import Scene, SceneObject, SupportPlane
from fingertip_grasp_ros.ros.options_in_cloud import (
    approach_settings_problem, options_in_cloud)
from fingertip_grasp_ros.ros.plan_jobs import BAD_REQUEST, NO_TRANSFORM, Refusal
from fingertip_grasp_ros.ros.plan_options import NO_OPTIONS, options_of_request
from fingertip_grasp_ros.core.perception.scene_report import scene_report, taken_reason

NONE = (math.nan,) * 3
SETTINGS = {'approach_frame': '', 'approach_direction': NONE, 'approach_half_angle': 90.0,
            'palm_box_frame': '', 'palm_box_min': NONE, 'palm_box_max': NONE}
#: The table frame in the camera's: turned and shifted, so a frame mix-up shows.
TABLE = RigidTransform(Rotation.from_euler('xyz', [2.2, 0.1, -0.4]).as_matrix(),
                       np.array([0.1, -0.2, 0.7]))


def cloud():
    points = np.random.default_rng(0).random((60, 3)) * 0.1 + [0, 0, 0.5]
    return PointCloud(points, viewpoint=np.zeros(3), frame_id='camera_optical')


def lookup(target, source, stamp_ns):
    assert stamp_ns == 7 * 10 ** 9  # the cloud's stamp
    if (target, source) == ('camera_optical', 'table'):
        return TABLE
    raise UnknownFrameError(f'unknown frame {source}')


def request(**fields):
    message = PlanGrasp.Request()
    for name, value in fields.items():
        target = message
        *path, last = name.split('__')
        for part in path:
            target = getattr(target, part)
        setattr(target, last, value)
    return message


def test_an_old_request_asks_for_nothing():
    assert options_of_request(PlanGrasp.Request()) == NO_OPTIONS
    inputs = options_in_cloud(NO_OPTIONS, SETTINGS, cloud(), 7 * 10 ** 9, lookup)
    assert inputs.target is None and inputs.approach is None and inputs.cloud.up is None
    assert inputs.note == ''


def test_framed_fields_move_into_the_cloud_frame():
    options = options_of_request(request(
        target_point__header__frame_id='table', target_point__point__x=0.3,
        approach_direction__header__frame_id='table', approach_direction__vector__z=-2.0,
        approach_half_angle=30.0, palm_box_frame='table',
        palm_box_min__x=-0.5, palm_box_min__y=-0.5, palm_box_min__z=0.05,
        palm_box_max__x=0.5, palm_box_max__y=0.5, palm_box_max__z=0.6,
        up__header__frame_id='table', up__vector__z=3.0))
    inputs = options_in_cloud(options, SETTINGS, cloud(), 7 * 10 ** 9, lookup)
    assert_allclose(inputs.target.point, TABLE.apply(np.array([0.3, 0.0, 0.0])), atol=1e-12)
    assert_allclose(inputs.cloud.up, TABLE.rotation[:, 2], atol=1e-12)
    approach = inputs.approach
    assert_allclose(approach.direction, -TABLE.rotation[:, 2], atol=1e-12)
    assert approach.half_angle == 30.0
    # the box is axis-aligned in the table frame: a palm 10 cm above the table's origin is in
    # it, the same palm 10 cm below it is not (however the table is turned in the camera)
    above, below = TABLE.apply(np.array([[0, 0, 0.1], [0, 0, -0.1]]))
    assert_allclose(approach.box_excess(np.array([above, below])), [0.0, 0.15], atol=1e-9)
    assert "the request's approach_direction" in inputs.note and "'table'" in inputs.note


def test_parts_the_request_does_not_give_are_the_nodes():
    settings = dict(SETTINGS, approach_frame='table', approach_direction=(0.0, 0.0, -1.0),
                    approach_half_angle=45.0, palm_box_min=(-1.0, -1.0, 0.0),
                    palm_box_max=(1.0, 1.0, 1.0))
    default = options_in_cloud(NO_OPTIONS, settings, cloud(), 7 * 10 ** 9, lookup)
    assert_allclose(default.approach.direction, -TABLE.rotation[:, 2], atol=1e-12)
    assert default.approach.half_angle == 45.0 and default.approach.palm_min == (-1, -1, 0)
    assert "the node's approach_direction" in default.note
    own_cone = options_of_request(request(approach_direction__vector__x=1.0,
                                          approach_half_angle=20.0))
    mixed = options_in_cloud(own_cone, settings, cloud(), 7 * 10 ** 9, lookup)
    assert mixed.approach.direction == (1.0, 0.0, 0.0) and mixed.approach.half_angle == 20.0
    assert mixed.approach.palm_min == (-1, -1, 0)  # the node's box still holds
    assert approach_settings_problem(settings) == ''
    assert 'both set or both NaN' in approach_settings_problem(
        dict(settings, palm_box_max=NONE))
    assert 'not be (0, 0, 0)' in approach_settings_problem(
        dict(settings, approach_direction=(0.0, 0.0, 0.0)))


@pytest.mark.parametrize('fields, words', [
    ({'target_point__point__x': 0.1, 'target_indices': [1, 2]}, 'at most one target'),
    ({'approach_direction__vector__z': 1.0}, 'approach_half_angle must be in (0, 180]'),
    ({'approach_direction__vector__z': 1.0, 'approach_half_angle': 181.0}, '(0, 180]'),
    ({'palm_box_min__x': 0.2, 'palm_box_max__x': 0.1}, 'below palm_box_max'),
    ({'up__vector__x': math.nan}, 'up must be finite'),
    ({'up__vector__x': 1e300}, 'up must be finite, at most 1e+06'),
    ({'target_point__header__frame_id': '/table'}, "without a leading '/'"),
])
def test_bad_fields_are_refused_with_what_is_wrong(fields, words):
    with pytest.raises(ValueError, match=re.escape(words)):
        options_of_request(request(**fields))


def test_unknown_frames_and_regions_without_pixels_are_refused():
    options = options_of_request(request(up__header__frame_id='nowhere', up__vector__z=1.0))
    with pytest.raises(Refusal) as refused:
        options_in_cloud(options, SETTINGS, cloud(), 7 * 10 ** 9, lookup)
    assert refused.value.code == NO_TRANSFORM and "'nowhere' (the request's up)" in str(
        refused.value)
    region = options_of_request(request(target_roi__width=10, target_roi__height=10))
    with pytest.raises(Refusal) as refused:
        options_in_cloud(region, SETTINGS, cloud(), 7 * 10 ** 9, lookup)
    assert refused.value.code == BAD_REQUEST and 'organised cloud' in str(refused.value)


def test_the_scene_is_reported_in_the_answers_frame():
    normal = np.array([0.0, -0.6, -0.8])
    plane = SupportPlane(normal, 0.5, 1000)
    objects = [SceneObject(np.array([0.0, 0.0, 0.62]), np.array([0.1, 0.05, 0.2]), 500,
                           np.array([-0.05, -0.1, 0.55]), np.array([0.05, 0.1, 0.7]), False),
               SceneObject(np.array([0.2, 0.0, 0.6]), np.array([0.06, 0.06, 0.12]), 300,
                           np.array([0.17, -0.06, 0.57]), np.array([0.23, 0.06, 0.63]), True)]
    scene = Scene(None, np.zeros((0, 3)), plane, objects, 1)
    why = taken_reason(scene, "the request's target_point (0.2, 0, 0.6)", 'nearest')
    assert why == "object 2 is the one the request's target_point (0.2, 0, 0.6) names"
    assert 'nearest the camera' in taken_reason(scene, '', 'nearest')
    moved = TABLE.inverse()  # the camera's frame into the table's
    report = scene_report(scene, why, 'table', moved)
    assert report.frame == 'table' and report.taken == 1 and report.objects[1].cut_by_border
    # a point on the plane stays on the reported plane
    on_plane = -0.5 * normal + np.cross(normal, [1.0, 0, 0]) * 0.3
    assert abs(report.plane_normal @ moved.apply(on_plane) + report.plane_offset) < 1e-12
    for reported, item in zip(report.objects, objects):
        assert_allclose(reported.centroid, moved.apply(item.centroid), atol=1e-12)
        corners = moved.apply(np.array(np.meshgrid(*zip(item.box_min, item.box_max)))
                              .reshape(3, -1).T)
        assert np.all(corners >= reported.box_min - 1e-12)
        assert np.all(corners <= reported.box_max + 1e-12)
        assert_allclose(reported.size_on_plane, item.extent)
    same = scene_report(scene, why, 'camera_optical')
    assert_allclose(same.objects[0].box_min, objects[0].box_min)
    assert same.plane_offset == 0.5


_NUMBERS = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.just(0.0),
                     st.floats(-2.0, 2.0))
_FRAMES = st.sampled_from(['', 'table', 'camera_optical', 'nowhere', '/table'])


@st.composite
def random_requests(draw):
    """Requests with any mix of the optional fields, sane or not."""
    message = PlanGrasp.Request()
    for stamped, value in ((message.target_point, 'point'), (message.approach_direction,
                           'vector'), (message.up, 'vector')):
        if draw(st.booleans()):
            stamped.header.frame_id = draw(_FRAMES)
            target = getattr(stamped, value)
            target.x, target.y, target.z = (draw(_NUMBERS) for _ in range(3))
    if draw(st.booleans()):
        roi = message.target_roi
        roi.x_offset, roi.y_offset, roi.width, roi.height = (
            draw(st.integers(0, 2 ** 32 - 1)) for _ in range(4))
    if draw(st.booleans()):
        message.target_indices = draw(st.lists(st.integers(0, 2 ** 32 - 1), max_size=20))
    message.approach_half_angle = draw(_NUMBERS)
    if draw(st.booleans()):
        message.palm_box_frame = draw(_FRAMES)
        for corner in (message.palm_box_min, message.palm_box_max):
            corner.x, corner.y, corner.z = (draw(_NUMBERS) for _ in range(3))
    return message


@settings(max_examples=500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_requests())
def test_any_request_is_planned_or_refused_with_a_reason(message):
    """Whatever a client sends: options, or a ValueError (BAD_REQUEST); then inputs, or a
    Refusal with its code. Nothing else escapes."""
    try:
        options = options_of_request(message)
    except ValueError as error:
        assert str(error)
        return
    try:
        inputs = options_in_cloud(options, SETTINGS, cloud(), 7 * 10 ** 9, lookup)
    except Refusal as refusal:
        assert refusal.code in (BAD_REQUEST, NO_TRANSFORM) and refusal.message
        return
    if inputs.cloud.up is not None:
        assert abs(np.linalg.norm(inputs.cloud.up) - 1.0) < 1e-9
    if inputs.approach is not None:  # made only when it constrains something
        assert inputs.approach.active
