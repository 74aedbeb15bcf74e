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
4. *Checks* (:mod:`~fingertip_grasp_ros.core.grasp.checks`, in the order of its ``CHECKS``):
   distal contacts, body and table clearance, on the target, edges, force closure,
   perturbation, hypotheses, balance, loads and hold on each hypothesis; the first that
   fails names the reason, and a grasp that passes says whether it is under the margin of
   one on inferred surface (``Realization.margin``). A hypothesis whose reachability
   residual exceeds ``max_residual`` is refused before any of this.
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
from typing import NamedTuple

import numpy as np
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.hand.approach import ApproachConstraint
from fingertip_grasp_ros.core.hand.barrett import FINGERS, opened_flex
from fingertip_grasp_ros.core.grasp.descent import HandPose, PadDescent, same_pose
from fingertip_grasp_ros.core.grasp.checks import GraspChecks
from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
from fingertip_grasp_ros.core.hand.pad_kinematics import PadKinematics
from fingertip_grasp_ros.core.hand.reachability import ReachabilityManifold
from fingertip_grasp_ros.core.stopping import StopCheck
from fingertip_grasp_ros.core.grasp.surface_normals import SurfaceNormals
from fingertip_grasp_ros.core.grasp.realization_config import RealizationConfig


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
        The balance check: the wrench the closing torques leave unbalanced, in object weights
        (NaN when the check did not run).
    load_residual : float
        The loads check: the largest share of a weight-sized load left unresisted (NaN
        likewise).
    margin : str
        Why a grasp with a contact on inferred surface is under the margin such a grasp is
        wanted to have ('' when within it; :meth:`~fingertip_grasp_ros.core.grasp.checks.
        GraspChecks.margin`).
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
    margin: str = ''


class Start(NamedTuple):
    """A clear start of realisation (:meth:`Realizer._clear_starts`).

    Attributes
    ----------
    hand : HandPose
        The hand aligned from one reachability sample; pre-shaped there, its palm and knuckles
        clear the object. A failed descent falls back to it.
    contact_frames : tuple of ndarray, shape (3, 3) each
        Where the sample's fingers touch: points and normals in the pad links' frames
        (``ReachabilityConfig.contact_frames_in_pads`` of
        :mod:`~fingertip_grasp_ros.core.hand.reachability`).
    """

    hand: HandPose
    contact_frames: tuple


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
    alternatives : sequence of ShapeHypothesis
        Other hypotheses of a completed object's hidden side a grasp must hold on too.
    stop : StopCheck, optional
        Checked before each closing.
    mass : float
        The object's mass (kg) for the balance and loads checks.
    approach : ApproachConstraint, optional
        Where the hand may come from: only hands inside it start, and a grasp whose final
        hand is outside it fails, naming it.
    inferred : ndarray of bool, shape (N,), optional
        Which points of ``surface_normals`` are inferred, not observed (None: a complete
        scan).
    """

    def __init__(self, hand: BarrettHand, manifold: ReachabilityManifold,
                 surface_normals: SurfaceNormals, centre,
                 friction: float, torque_scale: float, cone_edges: int,
                 config: RealizationConfig = RealizationConfig(), alternatives=(),
                 stop: StopCheck | None = None, mass: float = 0.5,
                 approach: ApproachConstraint | None = None, inferred=None):
        self.stop = stop
        self.approach = approach if approach is not None and approach.active else None
        self.hand = hand
        self.manifold = manifold
        self.config = config
        self.descent = PadDescent(PadKinematics(hand.urdf_path), surface_normals, config)
        self.checks = GraspChecks(hand, surface_normals, centre, friction, torque_scale,
                                  cone_edges, config, alternatives, mass, inferred)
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
        the object (and is inside the approach constraint), nearest first, as
        :class:`Start`."""
        manifold = self.manifold
        # what blocked the starts, for the round's reason
        self._blocked = {'the object': 0, 'the table': 0}
        for index in samples:
            actuated = manifold.joints(index)
            position, rotation = self.descent.align(contacts, normals,
                                                    manifold.contact_positions[index],
                                                    manifold.contact_normals[index])
            if self.approach is not None and not self.approach.admits(rotation.as_matrix(),
                                                                      position):
                continue
            self.hand.set_pose(position, rotation.as_quat())
            self.hand.set_configuration(actuated[0], self._preshape(actuated))
            if self._palm_clear():
                yield Start(HandPose(position, rotation, actuated),
                            manifold.config.contact_frames_in_pads(manifold.tips[index]))
                continue
            self._blocked['the object'] += bool(self.hand.object_contacts(0.0,
                                                                          self._palm_links))
            self._blocked['the table'] += bool(self.hand.support_contacts())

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
            descended = self.descent.descend(contacts, normals, start.hand,
                                             start.contact_frames)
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
            within = '' if self.approach is None else f' within {self.approach.describe()}'
            hit = ' or '.join(name for name, count in self._blocked.items() if count) or \
                'the object'
            return self._failure(f'none of the {len(samples)} nearest hand configurations '
                                 f'aligns{within} without the hand hitting {hit}')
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

    def _correct(self, contacts, normals, start: Start, outcome: Realization,
                 descended: HandPose) -> Realization:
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
            moved = self.descent.descend(contacts, normals, descended, start.contact_frames,
                                         offset=offset + step,
                                         spread_centre=start.hand.actuated[0])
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
        return Realization(success=False, reason=reason, joint_positions=joints,
                           position=position, quat_xyzw=quat, contacts=nowhere,
                           contact_normals=nowhere, quality=0.0, contact_error=float('inf'),
                           preshape_positions=joints)

    def _attempt(self, contacts, normals, start: Start, descended: HandPose) -> Realization:
        """Steps 3-4 from one clear start with the hand its descent (step 2, aims moved by any
        correction of step 5) ended on; the start's hand is where it falls back to."""
        if self.stop is not None:
            self.stop.check()
        realised = np.full((3, 3), np.nan)
        outward = np.full((3, 3), np.nan)
        position, rotation, actuated = descended
        self.hand.set_pose(position, rotation.as_quat())
        self.hand.set_configuration(actuated[0], self._preshape(actuated))
        position = self._back_off(position, rotation)
        if position is None:  # the descent pushed the hand into the object: undo it
            position, rotation, actuated = start.hand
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
        verdict = self.checks.verdict(realised, outward)
        error = (float(np.max(np.linalg.norm(realised - contacts, axis=1)))
                 if np.all(touching) else float('inf'))
        passed, reason = verdict.passed, verdict.reason
        if passed and self.approach is not None and not self.approach.admits(
                rotation.as_matrix(), position):  # the descent turned it out
            passed, reason = False, f'the hand ends outside {self.approach.describe()}'
        return Realization(success=passed, reason=reason,
                           joint_positions=self.hand.joint_positions(), position=position,
                           quat_xyzw=rotation.as_quat(), contacts=realised,
                           contact_normals=outward, quality=verdict.quality,
                           contact_error=error, preshape_positions=preshape,
                           unbalanced=verdict.unbalanced, load_residual=verdict.load_residual,
                           margin=verdict.margin)
