import numpy as np
from numpy.testing import assert_allclose
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.hand.reachability import contact_codes
from fingertip_grasp_ros.core.grasp.descent import HandPose, PadDescent, same_pose
from fingertip_grasp_ros.core.grasp.checks import GraspChecks
from fingertip_grasp_ros.core.grasp.realization_config import RealizationConfig
from fingertip_grasp_ros.core.grasp.realize import Realization, Realizer, Start
from fingertip_grasp_ros.core.grasp.surface_normals import SurfaceNormals
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.scanner import scan_object


def _realization(contacts, success=False):
    contacts = np.asarray(contacts, dtype=float)
    return Realization(success, '' if success else 'not force closure', np.zeros(8),
                       np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), contacts, contacts, 0.0,
                       float('inf'), np.zeros(8))


def test_contact_correction_re_aims_by_the_error_and_halves_a_step_that_misses():
    """Step 5 against a stand-in descent (whose hand is the aim's offset) and closing, whose
    contacts land 2 cm off in x unless the aim is moved to compensate, and whose finger 3
    misses when it is moved more than 3 cm. Each correction's descent starts from the hand
    of the last one taken."""
    targets = np.array([[0.0, 0.0, 0.0], [0.0, 0.05, 0.0], [0.1, 0.0, 0.0]])
    aimed, started = [], []

    def descent(contacts, normals, hand, frames, offset=None, spread_centre=None):
        started.append(hand.position)
        return HandPose(np.zeros((3, 3)) if offset is None else offset.copy(), None,
                        hand.actuated)

    def closing(contacts, normals, start, offset=None, descended=None):
        offset = descended.position
        aimed.append(offset.copy())
        landed = contacts + offset + [0.02, 0.0, 0.0]
        if np.linalg.norm(offset[2]) > 0.03:
            landed[2] = np.nan
        return _realization(landed, success=np.allclose(landed, contacts, atol=1e-3))

    realizer = object.__new__(Realizer)  # no hand or manifold: only step 5's bookkeeping
    realizer.config = RealizationConfig(corrections=2)
    realizer.descent = object.__new__(PadDescent)
    realizer.descent.descend, realizer._attempt = descent, closing
    start = Start(HandPose(np.zeros((3, 3)), None, np.zeros(4)), None)
    first = closing(targets, None, start, descended=start.hand)
    outcome = realizer._correct(targets, None, start, first, start.hand)
    assert outcome.success
    assert_allclose(aimed[-1], np.tile([-0.02, 0.0, 0.0], (3, 1)))

    # An error of 4 cm: the full step makes finger 3 miss, half of it is taken instead.
    aimed.clear()
    started.clear()
    first = _realization(targets + [0.04, 0.0, 0.0])
    outcome = realizer._correct(targets, None, start, first, start.hand)
    assert_allclose(aimed[0][2], [-0.04, 0.0, 0.0])   # tried, finger 3 missed
    assert_allclose(aimed[1][2], [-0.02, 0.0, 0.0])   # half the step
    assert np.all(np.isfinite(outcome.contacts))       # the missing closing is not returned
    # the missed one is not a start
    assert started[0] is start.hand.position and started[1] is start.hand.position
    realizer.config = RealizationConfig(corrections=0)
    assert realizer._correct(targets, None, start, first, start.hand) is first


def test_the_edges_check_refuses_a_finger_lying_over_a_box_edge():
    """The edges check: a pad 1 mm short of the milk box's top edge, its distal link reaching
    over it, comes within 2 mm of the top face; the same pad in the middle of the side face
    does not. A contact 1.5 mm from the edge is refused on the cloud alone, with no link near (the
    surface's bevel there has the face's normals). On the true box such a finger touches the
    edge, not the face: the evaluation's failures."""
    from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
    mesh = load_object('milk_box')  # 7 x 7 x 20 cm, centred: the side face x = 0.035
    cloud = scan_object(mesh)
    with BarrettHand() as hand:
        hand.load_object(mesh)
        checks = GraspChecks(hand, SurfaceNormals(cloud.points, cloud.normals), np.zeros(3),
                             0.5, 0.1, 8, RealizationConfig())
        hand.set_configuration(0.0, [1.2, 1.2, 1.2])
        pads, pad_normals = hand.pad_frames(in_hand_frame=True)
        link_origin, _ = hand.link_frame('f1_distal_link')
        along = pads[0] - link_origin  # from the distal joint out to the pad
        # The pad faces -x (into the side face), the link points up (+z) towards the pad.
        turn, _ = Rotation.align_vectors([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
                                         [pad_normals[0], along], weights=[100.0, 1.0])
        outward = np.tile([1.0, 0.0, 0.0], (3, 1))
        mid_face = np.tile([0.035, 0.0, 0.0], (3, 1))

        def finger_1_flagged(pad_height, contacts=mid_face):
            pad_at = np.array([0.035 + 0.0005, 0.0, pad_height])
            hand.set_pose(pad_at - turn.apply(pads[0]), turn.as_quat())
            return 1 in checks.fingers_along_edges(contacts, outward)

        assert not finger_1_flagged(0.0)
        assert finger_1_flagged(0.099)  # the link alone: its contact is mid-face
        near_edge = mid_face + [0.0, 0.0, 0.0985]
        assert finger_1_flagged(1.0, near_edge)  # the hand a metre away: the contact alone
        verdict = checks.verdict(near_edge, outward)  # the checks before it pass
        assert (verdict.passed, verdict.failed, verdict.quality) == (False, 'edges', 0.0)
        assert verdict.reason.startswith('edges: finger 1') and np.isnan(verdict.unbalanced)
        assert not finger_1_flagged(1.0, mid_face)
        checks.config = RealizationConfig(edge_margin=0.0)
        assert not finger_1_flagged(0.099, near_edge)  # the check turned off


def test_squeeze_is_capped_at_a_quarter_of_the_thickness_behind_a_contact():
    """5 mm into the spatula's 8 mm blade would put the thumb's aim past the fingers': the
    descent squeezes a quarter of the thickness instead."""
    spatula = scan_object(load_object('spatula'))
    blade = SurfaceNormals(spatula.points, spatula.normals)
    descent = PadDescent(None, blade, RealizationConfig())
    depths = descent.squeeze_depths(np.array([[0.02, 0.0, 0.004], [0.02, 0.0, -0.004]]),
                                      np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]))
    assert_allclose(depths, [0.002, 0.002], atol=3e-4)  # a quarter of 8 mm, not 5 mm


def test_descent_keeps_the_spread_near_its_start_so_the_thumb_still_faces_its_contact(
        manifold):
    """A blade grasp on the spatula: fingers 1 and 2 on the top face 9 cm apart, the thumb
    between them underneath. Unbounded, the descent from one of its nearest samples swings the
    spread (0.16 rad) towards pi, where the thumb's pad turns away from the blade; within
    ``spread_window`` every start keeps its spread and the thumb does not face away. Each
    descent starts with the hand where the last one left it, which must not matter."""
    from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
    mesh = load_object('spatula')
    cloud = scan_object(mesh)
    contacts = np.array([[-0.047, 0.019, 0.004], [0.045, -0.005, 0.004],
                         [-0.023, 0.013, -0.004]])
    normals = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    # the nearest pad-contact samples: mode 0 (all pads) numbers the configurations first
    pads = cKDTree(manifold.codes[:len(manifold.actuated)])
    _, samples = pads.query(contact_codes(contacts, normals, manifold.config.distance_scale), 6)
    assert not manifold.tips[samples].any()

    def descents(config):
        realizer = Realizer(hand, manifold, SurfaceNormals(cloud.points, cloud.normals),
                            np.zeros(3), 0.5, 0.05, 8, config)
        for sample in samples:
            start = manifold.joints(sample)
            points, directions = manifold.config.contact_frames_in_pads(manifold.tips[sample])
            position, rotation = realizer.descent.align(contacts, normals,
                                                manifold.contact_positions[sample],
                                                manifold.contact_normals[sample])
            position, rotation, actuated = realizer.descent.descend(
                contacts, normals, HandPose(position, rotation, start), (points, directions))
            hand.set_pose(position, rotation.as_quat())
            hand.set_configuration(actuated[0], actuated[1:])
            _, thumb_pad = hand.link_frame('f3_pad_link', in_hand_frame=False)
            yield start[0], actuated[0], float((thumb_pad @ directions[2]) @ -normals[2])

    with BarrettHand() as hand:
        hand.load_object(mesh)
        free = list(descents(RealizationConfig(spread_window=3.15)))
        bounded = list(descents(RealizationConfig()))
        hand.set_pose([0.001, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])
        again = list(descents(RealizationConfig()))
    # the descent does not depend on where the hand was left (a millimetre once changed it)
    assert_allclose(again, bounded, atol=1e-12)
    swung = [thumb for start, spread, thumb in free if spread - start > 2.0]
    assert swung and max(swung) < -0.5  # the thumb's contact faces away from the blade
    window = RealizationConfig().spread_window
    assert all(abs(spread - start) <= window + 1e-9 for start, spread, _ in bounded)
    assert all(thumb > -0.2 for _, _, thumb in bounded)


def test_a_palm_pushed_into_the_object_withdraws_along_its_approach_until_clear():
    """The milk box's side face (x = 0.035) and a hand approaching it along -x: pushed 5 mm
    past first touching it, the palm withdraws in 2 mm steps to clear it, no further than
    ``back_off``; with ``back_off`` 0 it does not move (the attempt falls back to its start)."""
    from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
    with BarrettHand() as hand:
        hand.load_object(load_object('milk_box'))
        realizer = Realizer(hand, None, None, np.zeros(3), 0.5, 0.05, 8)  # only the hand
        facing = Rotation.from_rotvec([0.0, -np.pi / 2, 0.0])  # hand z (approach) to -x
        assert_allclose(facing.as_matrix()[:, 2], [-1.0, 0.0, 0.0], atol=1e-12)
        hand.set_configuration(0.0, [0.0, 0.0, 0.0])

        def clear_at(x):
            hand.set_pose([x, 0.0, 0.0], facing.as_quat())
            return realizer._palm_clear()

        x = 0.5
        while clear_at(x):
            x -= 0.001
        pushed = np.array([x - 0.005, 0.0, 0.0])
        assert not clear_at(pushed[0])
        withdrawn = realizer._back_off(pushed, facing)
        assert withdrawn is not None and clear_at(withdrawn[0])
        assert_allclose(withdrawn[1:], 0.0, atol=1e-12)  # along the approach axis only
        assert 0.005 < withdrawn[0] - pushed[0] <= realizer.config.back_off
        realizer.config = RealizationConfig(back_off=0.0)
        assert realizer._back_off(pushed, facing) is None


def test_a_thin_plate_pinch_is_realised_with_the_fingertips(manifold):
    """The spatula's 8 mm blade pinched, fingers 1 and 2 on top 5 cm apart along it, the thumb
    underneath between them: the nearest contact sample touches with the tips, and the
    realised grasp passes every check with each contact on its distal link's front edge."""
    from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
    mesh = load_object('spatula')
    cloud = scan_object(mesh)
    contacts = np.array([[0.025, 0.0, 0.004], [-0.025, 0.0, 0.004], [0.0, 0.0, -0.004]])
    normals = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    _, nearest = manifold.query(contacts, normals)
    assert manifold.tips[nearest].all()
    with BarrettHand() as hand:
        hand.load_object(mesh)
        realizer = Realizer(hand, manifold, SurfaceNormals(cloud.points, cloud.normals),
                            np.zeros(3), 0.5, 0.05, 8)
        outcome = realizer.realize(contacts, normals)
        assert outcome.success, outcome.reason
        assert np.all(np.linalg.norm(outcome.contacts - contacts, axis=1) < 0.02)
        hand.set_pose(outcome.position, outcome.quat_xyzw)
        hand.set_joint_positions(outcome.joint_positions)
        for finger, contact in enumerate(outcome.contacts):
            origin, rotation = hand.link_frame(f'f{finger + 1}_distal_link', in_hand_frame=False)
            along, _, inward = rotation.T @ (contact - origin)
            assert along > 0.053 and inward > 0.005  # the 55 mm link's inner front edge


def test_starts_take_each_contact_mode_once_nearest_first_before_any_again(manifold):
    """On a spatula pinch the 16 nearest samples hold several contact modes: the reordered
    starts are the same samples, each mode's nearest in the order they came, then the rest."""
    contacts = np.array([[0.03, 0.003, -0.004], [-0.03, 0.003, -0.004], [0.0, 0.003, 0.004]])
    normals = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])
    _, nearest = manifold.nearest(contacts, normals, 16)
    realizer = object.__new__(Realizer)  # only the manifold is needed
    realizer.manifold = manifold
    ordered = realizer._modes_first([int(i) for i in nearest])
    modes = [manifold.tips[i].tobytes() for i in ordered]
    distinct = len(set(modes))
    assert sorted(ordered) == sorted(int(i) for i in nearest)
    assert 1 < distinct < 16
    assert len(set(modes[:distinct])) == distinct  # every mode once first ...
    firsts = [next(int(i) for i in nearest if manifold.tips[i].tobytes() == mode)
              for mode in modes[:distinct]]
    assert ordered[:distinct] == firsts  # ... by its nearest sample, in the nearest order
    assert ordered[:distinct] == sorted(firsts, key=list(map(int, nearest)).index)


def test_starts_whose_descents_land_on_the_same_hand_are_closed_once(manifold):
    """Neighbouring contact samples often descend to one and the same hand: closing it again
    would repeat the failure, so each attempt takes a different hand, however many attempts
    are allowed. The hypothesis (the thumb 12 mm off the line of the fingers on the spatula's
    blade) is not force closure."""
    from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
    mesh = load_object('spatula')
    cloud = scan_object(mesh)
    contacts = np.array([[0.03, 0.003, -0.004], [-0.03, 0.003, -0.004], [0.0, 0.015, 0.004]])
    normals = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])
    with BarrettHand() as hand:
        hand.load_object(mesh)
        realizer = Realizer(hand, manifold, SurfaceNormals(cloud.points, cloud.normals),
                            np.zeros(3), 0.5, 0.05, 8,
                            RealizationConfig(corrections=0, attempts=16))
        descents, closed = [], []
        descend, attempt = realizer.descent.descend, realizer._attempt

        def recording_descend(*args, **kwargs):
            descents.append(descend(*args, **kwargs))
            return descents[-1]

        def recording_attempt(*args, descended=None, **kwargs):
            closed.append(descended)
            return attempt(*args, descended=descended, **kwargs)

        realizer.descent.descend, realizer._attempt = recording_descend, recording_attempt
        outcome = realizer.realize(contacts, normals)
    assert not outcome.success and 'not force closure' in outcome.reason
    # 16 starts of three contact modes: each mode's descents end on one hand, closed once
    assert len(closed) == 3 and len(descents) > 3
    for i, first in enumerate(closed):
        assert all(not same_pose(first, second) for second in closed[i + 1:])


def test_a_finger_that_closes_onto_a_neighbour_stops_there_and_the_grasp_is_refused(
        stored_grasps):
    """A stored grasp of the milk box closes with every pad on it. A neighbour's box (its
    shadow in the collision surface) standing in finger 1's way, 2 cm out from its contact:
    the finger stops on the neighbour, the others still on the box, and the checks refuse it
    as a touch of another object, not of the target."""
    from fingertip_grasp_ros.core.geometry.mesh import TriangleMesh, make_box
    from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
    grasp = stored_grasps['milk_box'][0]
    mesh = load_object('milk_box')
    cloud = scan_object(mesh)
    target = SurfaceNormals(cloud.points, cloud.normals)

    def closed_on(collision):
        hand.load_object(collision)
        hand.set_pose(grasp.position, grasp.quat_xyzw)
        hand.set_joint_positions(grasp.preshape_positions)
        touches = hand.close_until_contact(step=RealizationConfig().close_step)
        contacts = np.array([np.full(3, np.nan) if t is None else t.position for t in touches])
        touching = ~np.isnan(contacts[:, 0])
        outward = np.full((3, 3), np.nan)
        outward[touching] = target(contacts[touching])
        checks = GraspChecks(hand, target, np.zeros(3), 0.5, 0.1, 8, RealizationConfig())
        return contacts, checks.verdict(contacts, outward)

    with BarrettHand() as hand:
        alone, _ = closed_on(mesh)
        assert np.all(np.isfinite(alone))
        assert np.all(target.distance(alone) < 0.005)
        out = target(alone[:1])[0]
        box = make_box((0.012, 0.03, 0.03))
        turn = Rotation.align_vectors([out], [[1.0, 0.0, 0.0]])[0].as_matrix()
        neighbour = box.transformed(turn, alone[0] + 0.02 * out)
        beside = TriangleMesh(np.vstack([mesh.vertices, neighbour.vertices]),
                              np.vstack([mesh.triangles, neighbour.triangles + len(mesh.vertices)]))
        contacts, verdict = closed_on(beside)
    assert np.linalg.norm(contacts[0] - alone[0]) > 0.01  # stopped short, on the neighbour
    assert not verdict.passed
    assert verdict.reason.startswith('on the target: finger 1 touches another object'), \
        verdict.reason
