"""Grasp realisation (paper Sec. IV-D, V-A): hand pose and joints that put the pads on chosen
contacts, checked in pybullet.

Given synthesised contacts C* (positions and outward normals, fingers 1, 2, 3) and the nearest
reachability contact sample g (a configuration with each finger touching with its pad or its
tip, :mod:`~fingertip_grasp_ros.core.reachability`); "pad" below means the point of the finger
g touches with and its normal:

1. *Alignment.* The hand takes g's joints, and the rigid transform that best maps g's pads onto
   C* (Kabsch on the pad centres plus points ``normal_weight`` metres along the pad normals, so
   pads face their contacts) places the palm.
2. *Descent.* A least-squares descent (analytic Jacobian) on the palm pose
   and the 4 actuated joints brings the pad centres onto C* and the pad normals against the
   contact normals, within the joint limits and ``spread_window`` of the sample's spread.
3. *Pre-shape and closing.* If the palm or knuckles then touch the object, the palm withdraws
   along its approach axis (up to ``back_off``), or else the hand goes back to its start.
   Every finger opens by ``preshape_opening`` radians, fingers that still touch the object
   open further until free, then all fingers close until contact
   (:meth:`BarrettHand.close_until_contact`, with breakaway). The distal links' touching
   points are the realised contacts C+; the joints the closing started from are the grasp's
   pre-shape, which a robot (and the evaluation) approaches in and closes from.
4. *Checks.* (a) every finger touches with its distal link; (b) no other link (palm, knuckles,
   proximal links) touches or penetrates the object; (c) the grasp on C+ is force closure,
   Q > 0, with the object's surface normals at C+ (from the cloud, which is more reliable than
   a mesh's closest-point normal at zero distance); (d) it stays force closure when every
   contact moves to cloud points within ``perturbation_radius`` (``perturbation_samples``
   seeded draws, each contact taking a random such point and its normal). (d) refuses
   contacts on an edge, a ridge or a thin part, where a millimetre decides the normal: on the
   noise-free evaluation scans half of the planned bunny grasps and a third of the milk box's
   failed on the true object for that reason. Before (c): (e) no distal link comes within
   ``edge_margin`` of surface facing more than ``edge_angle_deg`` away from its contact's
   normal. The surface pivoted over the cloud rounds a box's edges off by a few millimetres, so
   a finger that clears an edge there touches it on the true box: every one of the milk box's
   7 unstable grasps in 200 evaluation runs had a finger within 2 mm of an edge (90 degrees),
   against 1 in 12 of its stable ones; nor does a contact come within ``edge_margin`` plus
   the cloud's spacing of a cloud point facing so (the bevel has the face's normals). The
   first failed check is the reason.
   A hypothesis whose reachability residual exceeds ``max_residual`` is refused before any of
   this.
5. *Contact correction* (the paper's contact-position optimisation, with the closing inside
   the loop). When the checks fail with all three fingers touching, the descent aims each pad
   past its contact by the error of the closing (C* - C+, summed over corrections) and the
   hand pre-shapes and closes again, up to ``corrections`` times. The closing is not
   differentiable (first touch), so this fixed-point step stands in for the gradient: on
   the bunny at r1 (with the pad frame then at the distal link's middle) two corrections cut
   the mean rounds from 12.3 to 5.9 and planned 20 of 20 seeds instead of 13, at 0.42
   instead of 0.26 s a round.

Steps 2-5 run from up to ``attempts`` clear starts whose descents end on different hands.
Samples of one contact mode (which fingers touch with their tips) descend to one and the
same hand, which would close to the same failure: on the spatula at r2 the ten nearest
samples of 16 did, and the second attempt repeated the first every time. So the starts come
nearest first but each mode once before any mode again, and a start whose descent ends on a
hand already tried is skipped (the spatula at r2: 2.70 rounds at 0.28 s a round before, 1.63
at 0.18 s after, 30 and 60 seeds).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.clearance import align_pads
from fingertip_grasp_ros.core.hand import (
    FINGERTIP_LINKS, PROXIMAL_LIMITS, SPREAD_LIMITS, BarrettHand, opened_flex)
from fingertip_grasp_ros.core.pad_kinematics import PadKinematics, skew_matrices
from fingertip_grasp_ros.core.quality import l1_quality
from fingertip_grasp_ros.core.reachability import ReachabilityManifold
from fingertip_grasp_ros.core.surface_normals import SurfaceNormals, fragile_share
from fingertip_grasp_ros.core.tunables import tunable, validate_tunables


def _rotvec_matrix(rotvec: np.ndarray) -> np.ndarray:
    """Rotation matrix of a rotation vector (Rodrigues); scipy's Rotation object costs tens of
    microseconds to build, and the descent builds one per residual evaluation."""
    angle = float(np.sqrt(rotvec @ rotvec))
    if angle < 1e-12:
        return np.eye(3)
    x, y, z = rotvec / angle
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def _rotvec_left_jacobian(rotvec: np.ndarray) -> np.ndarray:
    """Left Jacobian (3, 3) of SO(3) at ``rotvec``: exp(v + d) = exp(J_l(v) d) exp(v) to
    first order in d."""
    angle = float(np.sqrt(rotvec @ rotvec))
    x, y, z = rotvec
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    if angle < 1e-6:
        return np.eye(3) + 0.5 * k
    return (np.eye(3) + (1.0 - np.cos(angle)) / angle ** 2 * k
            + (angle - np.sin(angle)) / angle ** 3 * (k @ k))


#: The descent stops when an iteration changes the cost or the variables by less than this share:
#: 1e-4 takes 9 instead of 17 function evaluations on the spatula. Its palm then ends within
#: 0.2 mm (median) and 0.7 mm (9 in 10) of where scipy's default 1e-8 takes it, the worst of 118
#: 12 mm off in a flat valley (bunny r1: 0.01, 0.14 and 7.5 mm); the closing decides anyway.
_DESCENT_TOLERANCE = 1e-4


def _same_pose(first, second, metres=4e-3, radians=4e-2) -> bool:
    """Whether two descents' ``(position, rotation, actuated)`` are the same hand to within
    ``metres`` and ``radians``."""
    return bool(np.max(np.abs(first[0] - second[0])) < metres
                and (first[1].inv() * second[1]).magnitude() < radians
                and np.max(np.abs(first[2] - second[2])) < radians)


@dataclass(frozen=True)
class RealizationConfig:
    """Tunables of realisation.

    Attributes
    ----------
    normal_weight : float
        Metres of pad-centre error that weigh like a unit of normal error, in alignment and
        descent. Range [0, 1] m.
    descent_iterations : int
        Function evaluations of the descent, per free variable. Range [1, 1000].
    preshape_opening : float
        Flexion (radians) every finger opens by before closing. Range [0, 2.44] rad.
    close_step : float
        Joint increment when closing, radians. Range (0, 0.5] rad.
    max_residual : float
        Largest reachability residual R(C*) accepted, code units. Range (0, 100].
    squeeze : float
        The descent aims the pad centres this far inside the surface, so that closing meets
        the surface before the joints reach the aimed configuration. Range [0, 0.05] m.
    squeeze_share : float
        ... but no deeper than this share of the object's thickness behind the contact: 5 mm
        into the spatula's 8 mm blade put the thumb's aim past the fingers', and the thumb
        closed on their side. Range [0, 1].
    thickness_width : float
        Radius (m) of the line inwards from a contact along which the thickness is measured
        (about the cloud's spacing). Range (0, 0.05] m.
    closing_reserve : float
        Flexion kept free below the joint limit in the descent, so the fingers can still close.
        Range [0, 1] rad.
    candidate_samples : int
        Nearest reachability samples tried, nearest first, until one aligns with the palm,
        knuckles and proximal links clear of the object. Range [1, 1000].
    min_quality : float
        Q the realised contacts must exceed to count as stable; a small margin above 0 so a
        grasp does not pass on rounding. Range [0, 1].
    body_clearance : float
        In the final check, the palm, knuckles and proximal links must stay this far from the
        object. Range [0, 0.05] m.
    attempts : int
        Clear starts (of the ``candidate_samples``) taken through descent, closing and the
        checks before the hypothesis is given up; the first failure is the reason. On the
        spatula's blade, where no pair of Barrett pads can face each other 8 mm apart and the
        descent's compromise depends on its start, 2 planned 30 of 30 seeds at r1 against 17
        with 1; on the bunny and the mug it changes nothing but 15 % longer rounds.
        Range [1, 100].
    perturbation_radius : float
        Check (d): how far (m) each realised contact may move on the cloud and the grasp must
        stay force closure. Range [0, 0.05] m.
    perturbation_samples : int
        Check (d): perturbed grasps drawn (0 turns the check off). Range [0, 1000].
    corrections : int
        Contact corrections after a failed closing (step 5 of the module docstring). 5
        instead of 2 took the bunny at r1 from 2.25 to 1.60 rounds and the mug from 1.95 to
        1.80 (40 seeds each), at 0.48 instead of 0.38 s a round; 7 gained nothing more. With
        distinct second attempts (session 12), 4 took the spatula at r2 from 1.57 to 1.69
        rounds and 0.19 to 0.16 s a round (100 runs; 3: 2.06 and 0.15 s), the bunny at r1
        from 1.23 to 1.32 rounds and the spatula at r1 from 1.25 to 1.38 (40 runs), the mug and
        the milk box unchanged. Range [0, 20].
    edge_margin : float
        Check (e): how near (m) a distal link may come to surface facing away from its contact,
        and (plus the cloud's spacing) the contact to cloud points facing away (0 turns the
        check off). Range [0, 0.05] m.
    edge_angle_deg : float
        Check (e): the angle between that surface's normal and the contact's beyond which it is
        an edge; a box's is 90, and at 60 the bunny's sharper curves counted too (10 % more
        rounds). Range [0, 180] deg.
    spread_window : float
        How far (radians) the descent may move the spread from its start's. Unbounded, it
        took the spatula's blade grasps (fingers 1 and 2 wrapped round its long edge 8-9 cm
        apart, the thumb between them on the other face) to a spread near pi, all three pads
        on one face; 0.5 took the spatula from 8.75 to 6.45 rounds at r1 and 6.60 to 3.15 at
        r2, the mug at r1 from 2.00 to 1.67 (20 and 30 seeds), the bunny and milk box
        unchanged; 0.2 was too tight (10.75 and 12.15). Range [0, 3.15] rad.
    back_off : float
        When the descended, pre-shaped hand's palm or knuckles touch the object, how far (m)
        the palm may withdraw along its approach axis to clear it, keeping the descent's
        joints, before the attempt falls back to its undescended start. On the bunny at r1 it
        cleared 5 of 29 such descents and took the mean rounds from 1.83 to 1.60 (60 seeds;
        1.60 to 1.43 on 40 others), at 10 % longer rounds; the mug unchanged. 0 turns it off.
        Range [0, 0.1] m.
    back_off_step : float
        Step (m) of that withdrawal. Range (0, 0.1] m.
    """

    normal_weight: float = tunable(0.02, 0, 1, unit='m')
    descent_iterations: int = tunable(20, 1, 1000)
    preshape_opening: float = tunable(0.25, 0, 2.44, unit='rad')
    close_step: float = tunable(0.05, 0, 0.5, low_open=True, unit='rad')
    max_residual: float = tunable(1.0, 0, 100, low_open=True)
    squeeze: float = tunable(0.005, 0, 0.05, unit='m')
    squeeze_share: float = tunable(0.25, 0, 1)
    thickness_width: float = tunable(0.002, 0, 0.05, low_open=True, unit='m')
    closing_reserve: float = tunable(0.3, 0, 1, unit='rad')
    candidate_samples: int = tunable(16, 1, 1000)
    min_quality: float = tunable(1e-3, 0, 1)
    body_clearance: float = tunable(1e-3, 0, 0.05, unit='m')
    attempts: int = tunable(2, 1, 100)
    perturbation_radius: float = tunable(0.003, 0, 0.05, unit='m')
    perturbation_samples: int = tunable(16, 0, 1000)
    corrections: int = tunable(4, 0, 20)
    edge_margin: float = tunable(0.002, 0, 0.05, unit='m')
    edge_angle_deg: float = tunable(75.0, 0, 180, unit='deg')
    spread_window: float = tunable(0.5, 0, 3.15, unit='rad')
    back_off: float = tunable(0.02, 0, 0.1, unit='m')
    back_off_step: float = tunable(0.002, 0, 0.1, low_open=True, unit='m')

    def __post_init__(self):
        validate_tunables(self)


@dataclass(frozen=True)
class Realization:
    """The outcome of realising one contact hypothesis.

    Attributes
    ----------
    success : bool
    reason : str
        Why it failed ('' on success).
    joint_positions : ndarray, shape (8,)
        Joint values in :data:`~fingertip_grasp_ros.core.hand.JOINT_NAMES` order, after closing.
    position : ndarray, shape (3,)
        Palm frame origin in the object (cloud) frame, metres.
    quat_xyzw : ndarray, shape (4,)
        Palm frame orientation in the object frame, (x, y, z, w).
    contacts : ndarray, shape (3, 3)
        Realised contact points C+ (NaN rows for fingers that did not touch), object frame.
    contact_normals : ndarray, shape (3, 3)
        Outward object normals at C+ (NaN rows likewise).
    quality : float
        Q of C+ (0 when a finger does not touch).
    contact_error : float
        Largest distance between a realised and its synthesised contact, metres (inf when a
        finger does not touch).
    preshape_positions : ndarray, shape (8,)
        The joints the fingers closed from (the pre-shape, opened further where a finger
        touched the object in it); the joints as they are for a failure before any closing.
    """

    success: bool
    reason: str
    joint_positions: np.ndarray
    position: np.ndarray
    quat_xyzw: np.ndarray
    contacts: np.ndarray
    contact_normals: np.ndarray
    quality: float
    contact_error: float
    preshape_positions: np.ndarray


class Realizer:
    """Realises contact hypotheses on one object with one hand.

    Parameters
    ----------
    hand : BarrettHand
        With the object already loaded (:meth:`BarrettHand.load_object`).
    manifold : ReachabilityManifold
        Of the same hand.
    surface_normals : SurfaceNormals
    centre : array-like, shape (3,)
        Centre of mass for Q.
    friction, torque_scale, cone_edges
        As for :func:`~fingertip_grasp_ros.core.quality.l1_quality`.
    config : RealizationConfig
    """

    def __init__(self, hand: BarrettHand, manifold: ReachabilityManifold,
                 surface_normals: SurfaceNormals, centre,
                 friction: float, torque_scale: float, cone_edges: int,
                 config: RealizationConfig = RealizationConfig()):
        self.hand = hand
        self.kinematics = PadKinematics(hand.urdf_path)
        self.manifold = manifold
        self.surface_normals = surface_normals
        self.centre = np.asarray(centre, dtype=float)
        self.friction, self.torque_scale, self.cone_edges = friction, torque_scale, cone_edges
        self.config = config
        # Links that must stay off the object: all but the distal links (and the frame-only
        # pad links, which have no collision shape).
        self._body_links = [name for name in hand.link_names
                            if name not in FINGERTIP_LINKS and not name.endswith('_pad_link')]
        self._palm_links = [name for name in self._body_links if 'proximal' not in name]
        self._depths = (None, None)  # see _squeeze_depths

    # -- steps 1 and 2 -------------------------------------------------------------------------
    def align(self, contacts, normals, pad_positions, pad_normals):
        """Palm pose ``(position, Rotation)`` that maps a sample's pads onto the contacts."""
        rotations, translations = align_pads(contacts, normals, pad_positions[None],
                                             pad_normals[None], self.config.normal_weight)
        return translations[0], Rotation.from_matrix(rotations[0])

    def descend(self, contacts, normals, position, rotation: Rotation, actuated,
                contact_frames=None, offset=None, spread_centre=None):
        """Least squares on (palm translation, palm rotation vector, spread, 3 flexions) with
        the analytic Jacobian; returns the improved ``(position, rotation, actuated)``.

        ``contact_frames`` are the touching points and normals (3, 3) each in the pad links'
        frames (:meth:`ReachabilityConfig.contact_frames_in_pads`; the pads by default). The
        spread stays within ``spread_window`` of ``spread_centre`` (the start's spread by
        default).

        The pads come from :class:`PadKinematics` in the hand frame and the palm pose is
        applied in numpy, so the descent does not touch pybullet (nor depend on where the hand
        was left). Under cProfile on the spatula a descent took 51 ms with finite differences
        through pybullet's forward kinematics, 20 ms so.
        """
        w = self.config.normal_weight
        lower = np.r_[[-np.inf] * 6, SPREAD_LIMITS[0], [PROXIMAL_LIMITS[0]] * 3]
        upper = np.r_[[np.inf] * 6, SPREAD_LIMITS[1],
                      [PROXIMAL_LIMITS[1] - self.config.closing_reserve] * 3]
        aims = contacts - self._squeeze_depths(contacts, normals)[:, None] * normals
        if offset is not None:
            aims = aims + offset
        start = np.r_[np.zeros(6), np.clip(actuated, lower[6:], upper[6:])]
        centre = start[6] if spread_centre is None else spread_centre
        lower[6] = max(lower[6], centre - self.config.spread_window)
        upper[6] = min(upper[6], centre + self.config.spread_window)
        start[6] = np.clip(start[6], lower[6], upper[6])
        base = rotation.as_matrix()
        touching = (None, None) if contact_frames is None else contact_frames
        frames = {}  # the Jacobian is asked at the point the residuals were just evaluated

        def pads_and_turn(x):
            """The pads (positions, normals and their Jacobians) and the palm's rotation."""
            key = x.tobytes()
            if key not in frames:
                frames.clear()
                frames[key] = (*self.kinematics.pad_frames(x[6:], True, *touching),
                               _rotvec_matrix(x[3:6]) @ base)
            return frames[key]

        def residuals(x):
            pad_positions, pad_normals, _, _, turn = pads_and_turn(x)
            world_pads = pad_positions @ turn.T + (position + x[:3])
            world_normals = pad_normals @ turn.T
            return np.concatenate([(world_pads - aims).ravel(),
                                   w * (world_normals + normals).ravel()])

        def jacobian(x):
            pad_positions, pad_normals, position_rates, normal_rates, turn = pads_and_turn(x)
            left = _rotvec_left_jacobian(x[3:6])
            # d(turn a)/d(rotvec) = -[turn a]x J_l(rotvec); joints turn in the hand frame
            rows = np.zeros((2, 3, 3, 10))  # [position/normal, finger, coordinate, variable]
            rows[0, :, :, :3] = np.eye(3)
            rows[0, :, :, 3:6] = -skew_matrices(pad_positions @ turn.T) @ left
            rows[1, :, :, 3:6] = -w * skew_matrices(pad_normals @ turn.T) @ left
            rows[0, :, :, 6:] = turn @ position_rates
            rows[1, :, :, 6:] = w * (turn @ normal_rates)
            return rows.reshape(18, 10)

        solution = least_squares(residuals, start, jac=jacobian, bounds=(lower, upper),
                                 max_nfev=self.config.descent_iterations * len(start),
                                 ftol=_DESCENT_TOLERANCE, xtol=_DESCENT_TOLERANCE,
                                 x_scale=np.r_[[0.01] * 3, [0.1] * 3, [0.1] * 4])
        x = solution.x
        return position + x[:3], Rotation.from_rotvec(x[3:6]) * rotation, x[6:]

    def _squeeze_depths(self, contacts, normals) -> np.ndarray:
        """``squeeze``, capped by ``squeeze_share`` of the thickness behind each contact; the
        last hypothesis's are kept, as its corrections descend again."""
        key = (contacts.tobytes(), normals.tobytes())
        if self._depths[0] != key:
            thickness = self.surface_normals.thickness(contacts, normals,
                                                       self.config.thickness_width)
            self._depths = key, np.minimum(self.config.squeeze,
                                           self.config.squeeze_share * thickness)
        return self._depths[1]

    # -- steps 3 and 4 -------------------------------------------------------------------------
    def _open_colliding_fingers(self, actuated) -> np.ndarray:
        flex = self._preshape(actuated)
        for finger, name in enumerate(('f1', 'f2', 'f3')):
            links = [f'{name}_proximal_link', f'{name}_distal_link']
            while True:
                self.hand.set_configuration(actuated[0], flex)
                if not self.hand.object_contacts(0.0, links) or flex[finger] <= 0.0:
                    break
                flex[finger] = max(flex[finger] - self.config.close_step, 0.0)
        return flex

    def _back_off(self, position, rotation: Rotation):
        """The palm position nearest ``position`` along the approach axis, withdrawn by whole
        ``back_off_step`` steps up to ``back_off`` metres (none when it is clear already), at
        which the pre-shaped hand's palm and knuckles clear the object; None if none does.
        Leaves the hand at the last position tried."""
        approach = rotation.as_matrix()[:, 2]
        steps = int(round(self.config.back_off / self.config.back_off_step))
        for step in range(steps + 1):
            withdrawn = position - step * self.config.back_off_step * approach
            self.hand.set_pose(withdrawn, rotation.as_quat())
            if self._palm_clear():
                return withdrawn
        return None

    def _palm_clear(self) -> bool:
        """Palm and knuckles off the object (proximal links are freed by opening)."""
        return not self.hand.object_contacts(0.0, self._palm_links)

    def _preshape(self, actuated) -> np.ndarray:
        return opened_flex(actuated[1:], self.config.preshape_opening)

    def _clear_starts(self, contacts, normals, samples):
        """The contact samples whose aligned, pre-shaped hand keeps the palm and knuckles off
        the object, nearest first: yields ``(position, rotation, actuated, contact_frames)``
        (see :meth:`descend`)."""
        manifold = self.manifold
        for index in samples:
            actuated = manifold.joints(index)
            position, rotation = self.align(contacts, normals,
                                            manifold.contact_positions[index],
                                            manifold.contact_normals[index])
            self.hand.set_pose(position, rotation.as_quat())
            self.hand.set_configuration(actuated[0], self._preshape(actuated))
            if self._palm_clear():
                yield (position, rotation, actuated,
                       manifold.config.contact_frames_in_pads(manifold.tips[index]))

    def realize(self, contacts, normals, first_sample: int | None = None) -> Realization:
        """Realise contact hypothesis C* (see the module docstring).

        Parameters
        ----------
        contacts : array-like, shape (3, 3)
            Synthesised contact points, fingers 1, 2, 3, object frame.
        normals : array-like, shape (3, 3)
            Outward object normals at them.
        first_sample : int, optional
            The reachability sample to try first (the one the search chose); then the nearest.
        """
        contacts = np.asarray(contacts, dtype=float)
        normals = np.asarray(normals, dtype=float)
        residuals, samples = self.manifold.nearest(contacts, normals,
                                                   self.config.candidate_samples)
        residual = float(residuals[0])
        if residual > self.config.max_residual:
            return self._failure(f'reachability residual {residual:.3g} above '
                                 f'{self.config.max_residual:g}')
        samples = [int(i) for i in samples]
        if first_sample is not None:
            samples = [int(first_sample)] + [i for i in samples if i != first_sample]
        samples = self._modes_first(samples)
        failures, descents = [], []
        for start in self._clear_starts(contacts, normals, samples):
            descended = self.descend(contacts, normals, *start)
            if any(_same_pose(descended, other) for other in descents):
                continue  # the same hand as a start already tried: it would close the same
            descents.append(descended)
            outcome = self._attempt(contacts, normals, start, descended=descended)
            outcome = self._correct(contacts, normals, start, outcome, descended)
            if outcome.success:
                return outcome
            failures.append(outcome)
            if len(failures) >= self.config.attempts:
                break
        if not failures:
            return self._failure(f'none of the {len(samples)} nearest hand configurations '
                                 'aligns without the palm or inner links hitting the object')
        return failures[0]

    def _modes_first(self, samples) -> list[int]:
        """``samples`` reordered so that each contact mode (which fingers touch with their
        tips) comes in once, nearest first, before any comes again: the descent from samples
        of one mode ends on one and the same hand (on the spatula at r2 the ten nearest of
        16 did, and the next mode's was the first different hand)."""
        seen, rank = {}, []
        for position, index in enumerate(samples):
            mode = self.manifold.tips[index].tobytes()
            earlier = seen.get(mode, 0)
            rank.append((earlier, position))
            seen[mode] = earlier + 1
        return [samples[position] for _, position in sorted(rank)]

    def _correct(self, contacts, normals, start, outcome: Realization,
                 descended) -> Realization:
        """Step 5: re-aim by the closing's contact error, up to ``corrections`` closings. A
        correction after which a finger misses the object is not taken, and the next one
        tries half the step (large errors otherwise overshoot off the object). Each
        correction's descent starts from the last one taken (``descended``, the start's
        first), which is near: it converges in fewer steps than from the start."""
        offset = np.zeros((3, 3))
        step = contacts - outcome.contacts
        for _ in range(self.config.corrections):
            if outcome.success or not np.all(np.isfinite(step)):
                break
            moved = self.descend(contacts, normals, *descended, start[3], offset=offset + step,
                                 spread_centre=start[2][0])
            trial = self._attempt(contacts, normals, start, descended=moved)
            if not np.all(np.isfinite(trial.contacts)):
                step = step / 2
                continue
            offset, outcome, descended = offset + step, trial, moved
            step = contacts - outcome.contacts
        return outcome

    def _failure(self, reason: str) -> Realization:
        """A failure before any closing: the hand as it is, no contacts."""
        position, quat = self.hand.pose()
        nowhere = np.full((3, 3), np.nan)
        joints = self.hand.joint_positions()
        return Realization(False, reason, joints, position, quat, nowhere, nowhere, 0.0,
                           float('inf'), joints)

    def _attempt(self, contacts, normals, start, descended) -> Realization:
        """Steps 3-4 from one clear start (see :meth:`_clear_starts`) with the hand its
        descent (step 2, aims moved by any correction of step 5) ended on, ``descended`` =
        ``(position, rotation, actuated)``; the start is where the hand falls back to."""
        realised = np.full((3, 3), np.nan)
        outward = np.full((3, 3), np.nan)
        position, rotation, actuated = descended
        self.hand.set_pose(position, rotation.as_quat())
        self.hand.set_configuration(actuated[0], self._preshape(actuated))
        position = self._back_off(position, rotation)
        if position is None:  # the descent pushed the hand into the object: undo it
            position, rotation, actuated, _ = start
            self.hand.set_pose(position, rotation.as_quat())
        flex = self._open_colliding_fingers(actuated)
        self.hand.set_configuration(actuated[0], flex)
        preshape = self.hand.joint_positions()
        touches = self.hand.close_until_contact(step=self.config.close_step)

        for finger, touch in enumerate(touches):
            if touch is not None:
                realised[finger] = touch.position
        touching = ~np.isnan(realised[:, 0])
        if np.any(touching):
            outward[touching] = self.surface_normals(realised[touching])

        def result(reason, quality=0.0):
            error = (float(np.max(np.linalg.norm(realised - contacts, axis=1)))
                     if np.all(touching) else float('inf'))
            return Realization(reason == '', reason, self.hand.joint_positions(), position,
                               rotation.as_quat(), realised, outward, quality, error,
                               preshape)

        if not np.all(touching):
            missing = ', '.join(f'finger {i + 1}' for i in np.flatnonzero(~touching))
            return result(f'{missing} closed without touching the object')
        others = sorted({c.link for c in self.hand.object_contacts(
            self.config.body_clearance, self._body_links)})
        if others:
            return result('hand touches the object with ' + ', '.join(others))
        edged = self._fingers_along_edges(realised, outward)
        if edged:
            return result(f'finger {", ".join(map(str, edged))} runs within '
                          f'{self.config.edge_margin * 1000:g} mm of an edge')
        reason, quality = self._stability_failure(realised, outward)
        return result(reason and f'realised contacts are {reason}', quality)

    def _fingers_along_edges(self, contacts, outward) -> list[int]:
        """Check (e): fingers (1-based) whose distal link comes within ``edge_margin`` of
        surface facing more than ``edge_angle_deg`` away from the contact's normal, or whose
        contact comes within ``edge_margin`` plus the cloud's spacing of a cloud point facing
        so. The contact's own test catches a pad on the bevel the surface pivoted over the
        cloud leaves at a box's edge, whose normals are the face's: the two unstable milk-box
        grasps of 100 had contacts 0.6 and 1.1 mm from an edge, the side face's nearest
        points 2-3 mm away."""
        if self.config.edge_margin == 0:
            return []
        limit = np.cos(np.radians(self.config.edge_angle_deg))
        edged = []
        for finger, (contact, normal) in enumerate(zip(contacts, outward)):
            near = self.hand.object_contacts(self.config.edge_margin,
                                             [FINGERTIP_LINKS[finger]])
            around = [self.surface_normals.normals_within(
                contact, self.config.edge_margin + self.surface_normals.spacing)]
            if near:
                around.append(self.surface_normals(np.array([c.position for c in near])))
            facing = np.concatenate(around) @ normal
            if len(facing) and np.min(facing) < limit:
                edged.append(finger + 1)
        return edged

    def _stability_failure(self, points, normals) -> tuple[str, float]:
        """Checks (c) and (d) on contact points (3, 3) with their outward normals (3, 3):
        why they fail ('' when they pass), and Q."""
        quality = l1_quality(points, -normals, self.centre, self.friction, self.torque_scale,
                             self.cone_edges)
        if not quality > self.config.min_quality:
            return f'not force closure (Q = {quality:.3g})', quality
        fragile = fragile_share(self.surface_normals, points, self.centre, self.friction,
                                self.torque_scale, self.cone_edges,
                                self.config.perturbation_radius,
                                self.config.perturbation_samples)
        if fragile:
            return (f'fragile: {fragile:.0%} of the grasps with contacts moved by up to '
                    f'{self.config.perturbation_radius * 1000:g} mm are not force closure',
                    quality)
        return '', quality
