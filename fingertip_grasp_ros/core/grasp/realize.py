"""Grasp realisation (paper Sec. IV-D, V-A): hand pose and joints that put the pads on chosen
contacts, checked in pybullet.

Given synthesised contacts C* (positions and outward normals, fingers 1, 2, 3) and the nearest
reachability contact samples (configurations with each finger touching with its pad or its
tip, :mod:`~fingertip_grasp_ros.core.hand.reachability`); "pad" below means the point of the finger
a sample touches with and its normal:

1-2. *Alignment and descent* (:mod:`~fingertip_grasp_ros.core.grasp.descent`): the palm pose and
   joints that put the pads on C*.
3. *Pre-shape and closing.* If the palm or knuckles then touch the object, the palm withdraws
   along its approach axis (up to ``back_off``), or else the hand goes back to its start.
   Every finger opens by ``preshape_opening`` radians, fingers that still touch the object
   open further until free, then all fingers close until contact
   (:meth:`BarrettHand.close_until_contact`, with breakaway). The distal links' touching
   points are the realised contacts C+; the joints the closing started from are the grasp's
   pre-shape, which a robot (and the evaluation) approaches in and closes from.
4. *Checks* (:mod:`~fingertip_grasp_ros.core.grasp.checks`): (a) every finger touches with
   its distal link, then (b), (e), (c), (d). A hypothesis whose reachability residual exceeds
   ``max_residual`` is refused before any of this.
5. *Contact correction* (the paper's contact-position optimisation, with the closing inside
   the loop). When the checks fail with all three fingers touching, the descent aims each pad
   past its contact by the error of the closing (C* - C+, summed over corrections) and the
   hand pre-shapes and closes again, up to ``corrections`` times. The closing is not
   differentiable (first touch), so this fixed-point step stands in for the gradient.

Steps 2-5 run from up to ``attempts`` clear starts whose descents end on different hands.
Samples of one contact mode (which fingers touch with their tips) descend to one and the
same hand, which would close to the same failure; so the starts come nearest first but each
mode once before any mode again, and a start whose descent ends on a hand already tried is
skipped.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.hand.barrett import FINGERS, opened_flex
from fingertip_grasp_ros.core.grasp.descent import PadDescent, same_pose
from fingertip_grasp_ros.core.grasp.checks import GraspChecks
from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
from fingertip_grasp_ros.core.hand.pad_kinematics import PadKinematics
from fingertip_grasp_ros.core.hand.reachability import ReachabilityManifold
from fingertip_grasp_ros.core.stopping import StopCheck
from fingertip_grasp_ros.core.grasp.surface_normals import SurfaceNormals
from fingertip_grasp_ros.core.tunables import tunable, validate_tunables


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
        checks before the hypothesis is given up; the first failure is the reason. A second
        start matters on thin parts, where the descent's compromise depends on its start.
        Range [1, 100].
    perturbation_radius : float
        Check (d): how far (m) each realised contact may move on the cloud and the grasp must
        stay force closure. Range [0, 0.05] m.
    perturbation_samples : int
        Check (d): perturbed grasps drawn (0 turns the check off). Range [0, 1000].
    corrections : int
        Contact corrections after a failed closing (step 5 of the module docstring): each
        costs a closing, and beyond a few they rarely turn a failure into a grasp.
        Range [0, 20].
    edge_margin : float
        Check (e): how near (m) a distal link may come to surface facing away from its contact,
        and (plus the cloud's spacing) the contact to cloud points facing away (0 turns the
        check off). Range [0, 0.05] m.
    edge_angle_deg : float
        Check (e): the angle between that surface's normal and the contact's beyond which it is
        an edge; a box's is 90, and much below 75 a curved object's sharper curves count too.
        Range [0, 180] deg.
    spread_window : float
        How far (radians) the descent may move the spread from its start's. Unbounded, the
        descent takes blade grasps (fingers 1 and 2 round a long edge, the thumb between them
        on the other face) to a spread near pi, all three pads on one face. Range [0, 3.15]
        rad.
    back_off : float
        When the descended, pre-shaped hand's palm or knuckles touch the object, how far (m)
        the palm may withdraw along its approach axis to clear it, keeping the descent's
        joints, before the attempt falls back to its undescended start. 0 turns it off.
        Range [0, 0.1] m.
    back_off_step : float
        Step (m) of that withdrawal. Range (0, 0.1] m.
    max_unbalanced : float
        Check (h): the most the closing torques may leave unbalanced, in object weights. The
        balance at first touch predicts the physics poorly (the fingertips keep closing past
        it and the object settles: spatula grasps 5-46 weights out of balance there hold), so
        only an absurd imbalance refuses a grasp; it ranks the rest. Range [0, 1000].
    disturbance_friction : float
        Check (h): the share of mu the cones against the loads get. BODex takes a half, for
        margin; against our physics test a half refused a third of the bunny's grasps that
        hold (docs/hold.md), so the check takes the hand's mu. Range (0, 1].
    disturbance_torque_factor : float
        Check (h): how many times its stall torque a joint holds against a load (the worm
        drives hold more than the motors press with). Range (0, 100].
    disturbance_load : float
        Check (h): the loads, in object weights. Range (0, 100].
    disturbance_tolerance : float
        Check (h): the share of a load that may stay unresisted. Range [0, 1].
    object_mass : float
        Check (h): the object's mass (kg); 0 takes its convex hull's volume at 400 kg/m^3.
        Range [0, 100] kg.
    """

    normal_weight: float = tunable(0.02, 0, 1, unit='m',
                                   doc='metres of pad error that weigh like one unit of normal '
                                       'error')
    descent_iterations: int = tunable(20, 1, 1000,
                                      doc='realisation descent evaluations per variable')
    preshape_opening: float = tunable(0.25, 0, 2.44, unit='rad',
                                      doc='flexion each finger opens by before closing')
    close_step: float = tunable(0.05, 0, 0.5, low_open=True, unit='rad',
                                doc='joint increment when closing')
    max_residual: float = tunable(1.0, 0, 100, low_open=True,
                                  doc='largest reachability residual accepted')
    squeeze: float = tunable(0.005, 0, 0.05, unit='m',
                             doc='how far inside the surface the descent aims the pads')
    squeeze_share: float = tunable(0.25, 0, 1,
                                   doc='the squeeze at most this share of the thickness behind '
                                       'the contact')
    thickness_width: float = tunable(0.002, 0, 0.05, low_open=True, unit='m',
                                     doc='radius of the line along which that thickness is '
                                         'measured')
    closing_reserve: float = tunable(0.3, 0, 1, unit='rad',
                                     doc='flexion kept free below the joint limit in the descent')
    candidate_samples: int = tunable(16, 1, 1000,
                                     doc='reachability samples tried when aligning the hand')
    min_quality: float = tunable(1e-3, 0, 1, doc='Q the realised contacts must exceed')
    body_clearance: float = tunable(1e-3, 0, 0.05, unit='m',
                                    doc='distance palm, knuckles and proximal links must keep '
                                        'from the object')
    attempts: int = tunable(2, 1, 100,
                            doc='hand starts taken through descent, closing and checks per '
                                'hypothesis')
    perturbation_radius: float = tunable(0.003, 0, 0.05, unit='m',
                                         doc='how far realised contacts may move and the grasp '
                                             'stay force closure')
    perturbation_samples: int = tunable(16, 0, 1000,
                                        doc='perturbed contact sets checked (0: no check)')
    corrections: int = tunable(4, 0, 20,
                               doc='closings re-aimed by the realised contact error after a '
                                   'failed one')
    edge_margin: float = tunable(0.002, 0, 0.05, unit='m',
                                 doc='check (e): nearest a distal link or a contact may come to '
                                     'an edge (0: off)')
    edge_angle_deg: float = tunable(75.0, 0, 180, unit='deg',
                                    doc="check (e): normal angle from the contact's that makes "
                                        'an edge')
    spread_window: float = tunable(0.5, 0, 3.15, unit='rad',
                                   doc='how far the descent may move the spread from its start '
                                       "sample's")
    back_off: float = tunable(0.02, 0, 0.1, unit='m',
                              doc='how far the palm may withdraw along its approach to clear the'
                                  ' object')
    back_off_step: float = tunable(0.002, 0, 0.1, low_open=True, unit='m',
                                   doc="step of the palm's withdrawal when it touches the object"
                                       ' (back_off)')
    max_unbalanced: float = tunable(100.0, 0, 1000,
                                    doc='most object weights the closing torques may leave '
                                        'unbalanced')
    disturbance_friction: float = tunable(1.0, 0, 1, low_open=True,
                                          doc='share of mu the friction cones get against the '
                                              'weight-sized loads')
    disturbance_torque_factor: float = tunable(2.0, 0, 100, low_open=True,
                                               doc='times its stall torque a joint holds against'
                                                   ' a load')
    disturbance_load: float = tunable(1.0, 0, 100, low_open=True,
                                      doc='the loads of the resistance check, in object weights')
    disturbance_tolerance: float = tunable(0.01, 0, 1,
                                           doc='share of a load that may stay unresisted')
    object_mass: float = tunable(0.0, 0, 100, unit='kg',
                                 doc="the object's mass for the load checks (0: its hull at 400 "
                                     'kg/m^3)')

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
        Joint values in :data:`~fingertip_grasp_ros.core.hand.pybullet_hand.JOINT_NAMES` order, after closing.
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
    unbalanced : float
        Check (h): the wrench the closing torques leave unbalanced, in object weights (NaN
        when the check did not run).
    load_residual : float
        Check (h): the largest share of a weight-sized load left unresisted (NaN likewise).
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
    unbalanced: float = float('nan')
    load_residual: float = float('nan')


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
        As for :func:`~fingertip_grasp_ros.core.grasp.quality.l1_quality`.
    config : RealizationConfig
    alternatives : sequence of SurfaceNormals
        Other hypotheses of a completed object's hidden side a grasp must hold on too.
    stop : StopCheck, optional
        Checked before each closing.
    mass : float
        The object's mass (kg) for check (h).
    """

    def __init__(self, hand: BarrettHand, manifold: ReachabilityManifold,
                 surface_normals: SurfaceNormals, centre,
                 friction: float, torque_scale: float, cone_edges: int,
                 config: RealizationConfig = RealizationConfig(), alternatives=(),
                 stop: StopCheck | None = None, mass: float = 0.5):
        self.stop = stop
        self.hand = hand
        self.manifold = manifold
        self.config = config
        self.descent = PadDescent(PadKinematics(hand.urdf_path), surface_normals, config)
        self.checks = GraspChecks(hand, surface_normals, centre, friction, torque_scale,
                                  cone_edges, config, alternatives, mass)
        self.surface_normals = surface_normals
        self._palm_links = [name for name in self.checks.body_links
                            if 'proximal' not in name]

    # -- step 3 ------------------------------------------------------------------------------
    def _open_colliding_fingers(self, actuated) -> np.ndarray:
        flex = self._preshape(actuated)
        for finger, name in enumerate(FINGERS):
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
        """Palm and knuckles off the object (proximal links are freed by opening), and the
        whole hand above the support plane's margin."""
        return (not self.hand.object_contacts(0.0, self._palm_links)
                and not self.hand.support_contacts())

    def _preshape(self, actuated) -> np.ndarray:
        return opened_flex(actuated[1:], self.config.preshape_opening)

    def _clear_starts(self, contacts, normals, samples):
        """The contact samples whose aligned, pre-shaped hand keeps the palm and knuckles off
        the object, nearest first: yields ``(position, rotation, actuated, contact_frames)``
        (see :meth:`PadDescent.descend`)."""
        manifold = self.manifold
        for index in samples:
            actuated = manifold.joints(index)
            position, rotation = self.descent.align(contacts, normals,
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
            descended = self.descent.descend(contacts, normals, *start)
            if any(same_pose(descended, other) for other in descents):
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
        of one mode ends on one and the same hand."""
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
            moved = self.descent.descend(contacts, normals, *descended, start[3],
                                         offset=offset + step, spread_centre=start[2][0])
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
        if self.stop is not None:
            self.stop.check()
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
        self.checks.loads = None
        if np.all(touching):
            reason, quality = self.checks.failure(realised, outward)
            error = float(np.max(np.linalg.norm(realised - contacts, axis=1)))
        else:
            missing = np.flatnonzero(~touching)
            stopped = [i for i in missing if i in self.hand.stopped_at_support]
            if stopped:
                reason = ', '.join(f'finger {i + 1}' for i in stopped) + ' stopped at the table'
            else:
                reason = (', '.join(f'finger {i + 1}' for i in missing)
                          + ' closed without touching the object')
            quality, error = 0.0, float('inf')
        loads = self.checks.loads or (float('nan'), np.full(1, np.nan))
        return Realization(reason == '', reason, self.hand.joint_positions(), position,
                           rotation.as_quat(), realised, outward, quality, error, preshape,
                           float(loads[0]), float(np.max(loads[1])))
