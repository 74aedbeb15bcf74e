"""TransformBuffer: known-answer lookups through static and dynamic chains, interpolation,
latest-time lookups, errors that name the frames, bounded memory, and concurrent use."""
import threading

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.geometry.transform_buffer import (
    ConnectivityError, ExtrapolationError, ExtrapolationFutureError, ExtrapolationPastError,
    RigidTransform, TransformBuffer, TransformError, UnknownFrameError)

S = 1_000_000_000  # nanoseconds per second


def yaw_xyzw(degrees: float) -> np.ndarray:
    return Rotation.from_euler('z', degrees, degrees=True).as_quat()


@pytest.fixture
def robot():
    """world -> base (static, 1 m along x), base -> camera (dynamic, turning about z from
    0 to 90 degrees between t = 10 s and t = 12 s while moving 0.2 m up), base -> tool
    (static, 0.5 m along y)."""
    buffer = TransformBuffer()
    buffer.set_transform('world', 'base', 0, [1.0, 0.0, 0.0], [0, 0, 0, 1], static=True)
    buffer.set_transform('base', 'camera', 10 * S, [0.0, 0.0, 1.0], yaw_xyzw(0))
    buffer.set_transform('base', 'camera', 12 * S, [0.0, 0.0, 1.2], yaw_xyzw(90))
    buffer.set_transform('base', 'tool', 0, [0.0, 0.5, 0.0], [0, 0, 0, 1], static=True)
    return buffer


def test_static_then_dynamic_chain_at_a_sample(robot):
    # At t = 12 s the camera is turned 90 degrees: its x axis is the base's y axis.
    transform = robot.lookup('world', 'camera', 12 * S)
    assert_allclose(transform.apply([1.0, 0.0, 0.0]), [1.0, 1.0, 1.2], atol=1e-12)
    assert_allclose(transform.apply([0.0, 0.0, 0.0]), [1.0, 0.0, 1.2], atol=1e-12)


def test_interpolation_at_the_midpoint_of_a_90_degree_turn(robot):
    transform = robot.lookup('world', 'camera', 11 * S)
    half = np.sqrt(0.5)
    # Slerp: 45 degrees; translation: halfway up.
    assert_allclose(transform.apply([1.0, 0.0, 0.0]), [1.0 + half, half, 1.1], atol=1e-12)
    assert_allclose(transform.quat_xyzw, yaw_xyzw(45), atol=1e-12)
    # A quarter of the way: 22.5 degrees.
    quarter = robot.lookup('base', 'camera', 10 * S + S // 2)
    assert_allclose(quarter.quat_xyzw, yaw_xyzw(22.5), atol=1e-12)
    assert_allclose(quarter.translation, [0.0, 0.0, 1.05], atol=1e-12)


def test_slerp_takes_the_short_way_whatever_the_quaternion_sign():
    buffer = TransformBuffer()
    buffer.set_transform('a', 'b', 0, [0, 0, 0], yaw_xyzw(0))
    buffer.set_transform('a', 'b', 2 * S, [0, 0, 0], -yaw_xyzw(90))  # the same rotation
    assert_allclose(buffer.lookup('a', 'b', S).quat_xyzw, yaw_xyzw(45), atol=1e-12)


def test_inverse_direction_undoes_the_forward_lookup(robot):
    forward = robot.lookup('world', 'camera', 11 * S)
    backward = robot.lookup('camera', 'world', 11 * S)
    points = np.array([[0.3, -0.2, 0.9], [1.0, 2.0, 3.0]])
    assert_allclose(backward.apply(forward.apply(points)), points, atol=1e-12)
    assert_allclose(backward.rotation, forward.inverse().rotation, atol=1e-12)
    assert_allclose(backward.translation, forward.inverse().translation, atol=1e-12)


def test_siblings_chain_through_their_common_parent(robot):
    # tool origin is 0.5 m along base y; camera at t = 10 s is 1 m up, unturned.
    transform = robot.lookup('camera', 'tool', 10 * S)
    assert_allclose(transform.apply([0.0, 0.0, 0.0]), [0.0, 0.5, -1.0], atol=1e-12)
    # At 12 s the camera's x axis is the base's y axis: the tool is 0.5 m along camera x.
    transform = robot.lookup('camera', 'tool', 12 * S)
    assert_allclose(transform.apply([0.0, 0.0, 0.0]), [0.5, 0.0, -1.2], atol=1e-12)


def test_random_tree_matches_composed_matrices(rng):
    """A seeded random chain world -> f0 -> ... -> f4 plus a branch: lookups equal the
    product of the homogeneous matrices."""
    buffer = TransformBuffer()
    matrices = {}
    parents = {'f0': 'world', 'f1': 'f0', 'f2': 'f1', 'f3': 'f2', 'f4': 'f3', 'g0': 'f1'}
    for child, parent in parents.items():
        translation = rng.normal(size=3)
        quat = Rotation.random(random_state=rng).as_quat()
        buffer.set_transform(parent, child, 5 * S, translation, quat, static=child in ('f0',
                                                                                        'f3'))
        matrix = np.eye(4)
        matrix[:3, :3] = Rotation.from_quat(quat).as_matrix()
        matrix[:3, 3] = translation
        matrices[child] = matrix

    def in_world(frame):
        matrix = np.eye(4)
        while frame != 'world':
            matrix = matrices[frame] @ matrix
            frame = parents[frame]
        return matrix

    expected = np.linalg.inv(in_world('g0')) @ in_world('f4')
    transform = buffer.lookup('g0', 'f4', 5 * S)
    assert_allclose(transform.rotation, expected[:3, :3], atol=1e-12)
    assert_allclose(transform.translation, expected[:3, 3], atol=1e-12)
    assert_allclose(buffer.lookup('f2', 'f2', 5 * S).rotation, np.eye(3))


def test_latest_uses_the_newest_stamp_every_dynamic_link_has():
    buffer = TransformBuffer()
    buffer.set_transform('map', 'odom', 0, [0, 0, 0], [0, 0, 0, 1], static=True)
    for second in range(1, 5):  # odom -> base at 1..4 s: x = seconds
        buffer.set_transform('odom', 'base', second * S, [second, 0, 0], [0, 0, 0, 1])
    for second in (1, 2, 3):  # base -> arm at 1..3 s: y = seconds
        buffer.set_transform('base', 'arm', second * S, [0, second, 0], [0, 0, 0, 1])
    assert buffer.latest_common_stamp_ns('map', 'arm') == 3 * S
    assert_allclose(buffer.lookup('map', 'arm').translation, [3, 3, 0])
    # Only odom -> base in the chain: its newest sample.
    assert_allclose(buffer.lookup('map', 'base').translation, [4, 0, 0])
    # Static throughout: no stamp needed, any stamp works.
    buffer.set_transform('map', 'dock', 0, [0, 0, 2], [0, 0, 0, 1], static=True)
    assert buffer.latest_common_stamp_ns('map', 'dock') is None
    assert_allclose(buffer.lookup('dock', 'map', 10**12).translation, [0, 0, -2])


def test_extrapolation_names_the_link_and_the_available_range(robot):
    with pytest.raises(ExtrapolationPastError,
                       match=r"'world'.*past.*'base' -> 'camera'.*data from 10\.0+ s to "
                             r"12\.0+ s"):
        robot.lookup('world', 'camera', 9 * S)
    with pytest.raises(ExtrapolationFutureError,
                       match=r"future.*by 6\.000 ms; data from 10\.0+ s to 12\.0+ s"):
        robot.lookup('camera', 'world', 12 * S + 6_000_000)
    # Within the documented 5 ms tolerance the newest sample is used.
    assert_allclose(robot.lookup('world', 'camera', 12 * S + 5_000_000).translation,
                    [1.0, 0.0, 1.2], atol=1e-12)
    assert issubclass(ExtrapolationPastError, ExtrapolationError)
    assert issubclass(ExtrapolationError, TransformError)
    assert issubclass(TransformError, LookupError)


def test_unknown_and_unconnected_frames_are_named(robot):
    with pytest.raises(UnknownFrameError, match=r"source_frame 'gripper' is not a known "
                                                r"frame \(known: base, camera, tool, world\)"):
        robot.lookup('world', 'gripper', 11 * S)
    with pytest.raises(UnknownFrameError, match="target_frame 'map'"):
        robot.lookup('map', 'camera')
    robot.set_transform('map', 'odom', 0, [0, 0, 0], [0, 0, 0, 1], static=True)
    with pytest.raises(ConnectivityError, match=r"'odom' and 'camera' are not connected: "
                                                r"'odom' is in the tree rooted at 'map', "
                                                r"'camera' in the one rooted at 'world'"):
        robot.lookup('odom', 'camera', 11 * S)
    assert not robot.can_transform('odom', 'camera')
    assert robot.can_transform('world', 'camera', 11 * S)


@pytest.mark.parametrize('parent, child, stamp, translation, quat, match', [
    ('', 'b', 0, [0, 0, 0], [0, 0, 0, 1], 'non-empty'),
    ('a', '', 0, [0, 0, 0], [0, 0, 0, 1], 'non-empty'),
    ('a', 'a', 0, [0, 0, 0], [0, 0, 0, 1], 'own parent'),
    ('a', 'b', -1, [0, 0, 0], [0, 0, 0, 1], 'stamp_ns must be >= 0'),
    ('a', 'b', 0, [np.nan, 0, 0], [0, 0, 0, 1], "non-finite transform 'a' -> 'b'"),
    ('a', 'b', 0, [0, 0, 0], [0, 0, np.inf, 1], 'non-finite'),
    ('a', 'b', 0, [0, 0, 0], [0, 0, 0, 0], "zero quaternion in transform 'a' -> 'b'"),
    ('a', 'b', 0, [0, 0], [0, 0, 0, 1], r'translation must have shape \(3,\)'),
    ('a', 'b', 0, [0, 0, 0], [0, 0, 1], r'quat_xyzw must have shape \(4,\)'),
])
def test_bad_transforms_are_refused_and_leave_the_buffer_unchanged(parent, child, stamp,
                                                                   translation, quat, match):
    buffer = TransformBuffer()
    with pytest.raises(ValueError, match=match):
        buffer.set_transform(parent, child, stamp, translation, quat)
    assert buffer.frames() == []


def test_a_loop_is_refused():
    buffer = TransformBuffer()
    buffer.set_transform('a', 'b', 0, [0, 0, 0], [0, 0, 0, 1])
    buffer.set_transform('b', 'c', 0, [0, 0, 0], [0, 0, 0, 1])
    with pytest.raises(ValueError, match="'c' -> 'a' would make a loop"):
        buffer.set_transform('c', 'a', 0, [0, 0, 0], [0, 0, 0, 1])
    assert buffer.frames() == ['a', 'b', 'c']
    assert_allclose(buffer.lookup('a', 'c', 0).translation, [0, 0, 0])


def test_quaternions_are_normalised():
    buffer = TransformBuffer()
    buffer.set_transform('a', 'b', 0, [0, 0, 0], 3.0 * yaw_xyzw(90), static=True)
    assert_allclose(buffer.lookup('a', 'b').apply([1, 0, 0]), [0, 1, 0], atol=1e-12)


def test_reparenting_replaces_the_frames_history(caplog):
    buffer = TransformBuffer()
    buffer.set_transform('a', 'x', 1 * S, [1, 0, 0], [0, 0, 0, 1])
    buffer.set_transform('b', 'x', 2 * S, [2, 0, 0], [0, 0, 0, 1])
    assert 'now dynamic of' in caplog.text
    with pytest.raises(UnknownFrameError, match="target_frame 'a'"):  # 'a' only parented x
        buffer.lookup('a', 'x', 1 * S)
    assert_allclose(buffer.lookup('b', 'x', 2 * S).translation, [2, 0, 0])
    with pytest.raises(ExtrapolationPastError):  # the 1 s sample went with the old parent
        buffer.lookup('b', 'x', 1 * S)


def test_old_samples_are_pruned_to_the_cache_window():
    buffer = TransformBuffer(cache_ns=2 * S)
    for tenth in range(101):  # 0 .. 10 s at 10 Hz, x = seconds
        buffer.set_transform('a', 'b', tenth * S // 10, [tenth / 10, 0, 0], [0, 0, 0, 1])
    assert_allclose(buffer.lookup('a', 'b', 9 * S).translation, [9, 0, 0], atol=1e-12)
    assert_allclose(buffer.lookup('a', 'b', 8 * S).translation, [8, 0, 0], atol=1e-12)
    with pytest.raises(ExtrapolationPastError, match=r'data from 8\.0+ s to 10\.0+ s'):
        buffer.lookup('a', 'b', 8 * S - 1)
    # A sample older than the window is dropped at once, and says so.
    assert buffer.set_transform('a', 'b', 7 * S, [0, 0, 0], [0, 0, 0, 1]) is False
    # Out of order within the window is fine; the same stamp replaces.
    assert buffer.set_transform('a', 'b', 9 * S + S // 20, [5, 0, 0], [0, 0, 0, 1]) is True
    assert_allclose(buffer.lookup('a', 'b', 9 * S + S // 20).translation, [5, 0, 0])
    buffer.set_transform('a', 'b', 10 * S, [7, 0, 0], [0, 0, 0, 1])
    assert_allclose(buffer.lookup('a', 'b').translation, [7, 0, 0])


def test_samples_per_frame_are_bounded():
    buffer = TransformBuffer(cache_ns=100 * S, max_samples_per_frame=50)
    for millisecond in range(1000):
        buffer.set_transform('a', 'b', millisecond * 1_000_000, [millisecond, 0, 0],
                             [0, 0, 0, 1])
    with pytest.raises(ExtrapolationPastError, match=r'data from 0\.950000000 s to '
                                                     r'0\.999000000 s'):
        buffer.lookup('a', 'b', 949 * 1_000_000)


def test_clear_forgets_everything(robot):
    robot.clear()
    assert robot.frames() == []
    with pytest.raises(UnknownFrameError):
        robot.lookup('world', 'camera')


def test_concurrent_writer_and_readers_see_consistent_transforms():
    """A writer adds samples x = t (seconds) at 1 kHz stamps while readers look up: every
    answer is exact for its stamp, and no reader sees an exception other than extrapolation
    past the pruned window."""
    buffer = TransformBuffer(cache_ns=S // 10)
    buffer.set_transform('world', 'base', 0, [0, 0, 0], [0, 0, 0, 1], static=True)
    buffer.set_transform('base', 'arm', 0, [0, 0, 0], [0, 0, 0, 1])
    count = 3000
    errors = []
    done = threading.Event()

    def write():
        for millisecond in range(1, count):
            buffer.set_transform('base', 'arm', millisecond * 1_000_000,
                                 [millisecond / 1000, 0, 0], yaw_xyzw(millisecond % 360))
        done.set()

    def read():
        checked = 0
        while not done.is_set() or checked == 0:
            try:
                stamp = buffer.latest_common_stamp_ns('world', 'arm')
                transform = buffer.lookup('world', 'arm', stamp - 500_000)
            except ExtrapolationError:
                continue
            except Exception as error:  # noqa: BLE001 - any other error is the failure
                errors.append(error)
                return
            expected = (stamp - 500_000) / S
            if abs(transform.translation[0] - expected) > 1e-9:
                errors.append(f'x = {transform.translation[0]} at {expected} s')
                return
            checked += 1

    readers = [threading.Thread(target=read) for _ in range(2)]
    writer = threading.Thread(target=write)
    for thread in readers + [writer]:
        thread.start()
    for thread in readers + [writer]:
        thread.join(timeout=60)
    assert not any(thread.is_alive() for thread in readers + [writer])
    assert not errors, errors[:3]
    assert buffer.latest_common_stamp_ns('world', 'arm') == (count - 1) * 1_000_000


def test_rigid_transform_apply_inverse_and_compose(rng):
    first = RigidTransform.from_quat_xyzw(rng.normal(size=3), Rotation.random(
        random_state=rng).as_quat())
    second = RigidTransform.from_quat_xyzw(rng.normal(size=3), Rotation.random(
        random_state=rng).as_quat())
    points = rng.normal(size=(5, 3))
    assert_allclose((first @ second).apply(points), first.apply(second.apply(points)),
                    atol=1e-12)
    assert_allclose(first.inverse().apply(first.apply(points)), points, atol=1e-12)
    assert first.apply(points[0]).shape == (3,)
    assert first.quat_xyzw[3] >= 0
    assert_allclose(RigidTransform.from_quat_xyzw(first.translation, first.quat_xyzw).rotation,
                    first.rotation, atol=1e-12)
    with pytest.raises(ValueError, match=r'points must have shape \(N, 3\) or \(3,\)'):
        first.apply(np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r'rotation must have shape \(3, 3\)'):
        RigidTransform(np.eye(2), np.zeros(3))
    with pytest.raises(ValueError, match='read-only'):
        first.translation[0] = 1.0
