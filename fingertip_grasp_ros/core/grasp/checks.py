"""The checks a closed hand must pass to be a grasp (realisation's step 4), in the order of
:data:`CHECKS`; the first that fails gives the :class:`Verdict` and the reason, which starts
with its name:

``distal contacts``
    every finger touches the object, with its distal link (a finger the table stopped says so);
``body clearance``
    no other link (palm, knuckles, proximal links) touches or comes within ``body_clearance``
    of the object;
``table clearance``
    no link comes nearer the support plane (a table) than its margin;
``on the target``
    every contact is on the object to grasp, not on another object near it (whose surface the
    hand also avoids);
``edges``
    no distal link comes within ``edge_margin`` of surface facing more than ``edge_angle_deg``
    away from its contact's normal, nor does the contact come within ``edge_margin`` plus the
    cloud's spacing of a cloud point facing so. The surface pivoted over the cloud rounds a
    box's edges off by a few millimetres, so a finger that clears an edge there touches it on
    the true box; the contact's own test catches a pad on the bevel the pivoted surface leaves
    at an edge, whose normals are the face's;
``force closure``
    the grasp on the realised contacts C+ is force closure, Q > ``min_quality``, with the
    object's surface normals at C+ (from the cloud, which is more reliable than a mesh's
    closest-point normal at zero distance);
``perturbation``
    it stays force closure when every contact moves to cloud points within
    ``perturbation_radius`` (``perturbation_samples`` seeded draws). This refuses contacts on an
    edge, a ridge or a thin part, where a millimetre decides the normal;
``hypotheses``
    with shape completion, it is force closure on every other kept hypothesis of the hidden
    side too: each contact taken to that hypothesis's nearest surface point (within
    :data:`HYPOTHESIS_REACH`, where a closing finger would meet it instead) with its normal,
    or left as it is where that hypothesis has a hole (nothing of it on the finger's way);
``balance``
    the hand's own closing torques leave the object balanced to within ``max_unbalanced``
    times its weight (:func:`~fingertip_grasp_ros.core.grasp.equilibrium.barrett_equilibrium`,
    the BH8-282's TorqueSwitch model);
``loads``
    contact forces in cones at ``disturbance_friction`` times mu, with every joint holding at
    most ``disturbance_torque_factor`` times its stall torque, resist a load of its weight
    along each of +-x, +-y, +-z
    (:func:`~fingertip_grasp_ros.core.grasp.disturbance.barrett_disturbance_resistance`);
``hold on each hypothesis``
    with shape completion, ``balance`` and ``loads`` pass on every other kept hypothesis
    too, the contacts taken to its surface as for ``hypotheses``, with the centre and mass
    it implies (:mod:`~fingertip_grasp_ros.core.grasp.shape_hypotheses`).

A grasp that passes them all with a contact on inferred (completed) surface is also measured
against the *margin* such a grasp is wanted to have, where the shape is a guess
(:meth:`GraspChecks.margin`): Q above ``inferred_min_quality``. A grasp under the margin is
still a grasp: the planner prefers those within it, and searches on for one while its rounds
and time last.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, NamedTuple

import numpy as np

from fingertip_grasp_ros.core.hand.barrett import FINGERTIP_LINKS
from fingertip_grasp_ros.core.grasp.disturbance import GRAVITY, barrett_disturbance_resistance
from fingertip_grasp_ros.core.grasp.equilibrium import BH8_282_STALL_TORQUES, barrett_equilibrium
from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
from fingertip_grasp_ros.core.grasp.quality import l1_quality
from fingertip_grasp_ros.core.grasp.surface_normals import SurfaceNormals, fragile_share

#: A realised contact farther than this (m) from every point of the object to grasp is on
#: something else (a neighbour in the collision surface).
_ON_TARGET_DISTANCE = 0.005
#: The ``hypotheses`` check: how far (m) a contact may be from another hypothesis's surface,
#: which the closing finger would meet a little earlier or later along its sweep.
HYPOTHESIS_REACH = 0.02

#: The checks' names, in the order they run.
CHECKS = ('distal contacts', 'body clearance', 'table clearance', 'on the target', 'edges',
          'force closure', 'perturbation', 'hypotheses', 'balance', 'loads',
          'hold on each hypothesis')


@dataclass(frozen=True)
class Verdict:
    """What the checks found on one closed hand.

    Attributes
    ----------
    failed : str
        The name (one of :data:`CHECKS`) of the first check that failed; '' when all passed.
    reason : str
        ``'<name>: <why>'`` of that check; '' when all passed.
    quality : float
        Q of the realised contacts (0 when a check before ``force closure`` failed).
    unbalanced : float
        The wrench the closing torques leave unbalanced, in object weights (NaN when the
        ``balance`` check did not run).
    load_residual : float
        The largest share of a weight-sized load left unresisted (NaN likewise).
    margin : str
        Why a grasp that passed is under the margin of a grasp on inferred surface
        (:meth:`GraspChecks.margin`); '' when within it, on a complete scan, or failed.
    """

    failed: str = ''
    reason: str = ''
    quality: float = 0.0
    unbalanced: float = math.nan
    load_residual: float = math.nan
    margin: str = ''

    @property
    def passed(self) -> bool:
        return not self.failed


@dataclass
class _Measures:
    """What the checks measure on the way, for the verdict and the checks after them."""

    quality: float = 0.0
    unbalanced: float = math.nan
    load_residual: float = math.nan
    resistance: object = None


class Check(NamedTuple):
    """One named check: ``run(contacts, outward, measures)`` says why it fails ('' passes)."""

    name: str
    run: Callable[[np.ndarray, np.ndarray, _Measures], str]


class GraspChecks:
    """The :data:`CHECKS` of a hand closed on one object.

    Parameters
    ----------
    hand : BarrettHand
        With the object loaded, posed and closed as the grasp.
    surface_normals : SurfaceNormals
    centre : array-like, shape (3,)
        Centre of mass for Q.
    friction, torque_scale, cone_edges
        As for :func:`~fingertip_grasp_ros.core.grasp.quality.l1_quality`.
    config : RealizationConfig
        Reads ``body_clearance``, ``edge_margin``, ``edge_angle_deg``, ``min_quality``,
        ``perturbation_radius``, ``perturbation_samples`` and the ``disturbance_*`` and
        ``max_unbalanced`` fields.
    alternatives : sequence of ShapeHypothesis
        The other kept hypotheses of a completed object's hidden side (the ``hypotheses``
        and ``hold on each hypothesis`` checks).
    mass : float
        The object's mass (kg), for the ``balance`` and ``loads`` checks.
    inferred : ndarray of bool, shape (N,), optional
        Which points of ``surface_normals`` are inferred (completed), not observed; None for
        a complete scan.
    """

    def __init__(self, hand: BarrettHand, surface_normals: SurfaceNormals, centre,
                 friction: float, torque_scale: float, cone_edges: int, config,
                 alternatives=(), mass: float = 0.5, inferred=None):
        self.inferred = None if inferred is None else np.asarray(inferred, dtype=bool)
        self.alternatives = list(alternatives)
        self.mass = float(mass)
        self.hand = hand
        self.surface_normals = surface_normals
        self.centre = np.asarray(centre, dtype=float)
        self.friction, self.torque_scale, self.cone_edges = friction, torque_scale, cone_edges
        self.config = config
        # Links that must stay off the object: all but the distal links (and the frame-only
        # pad links, which have no collision shape).
        self.body_links = [name for name in hand.link_names
                           if name not in FINGERTIP_LINKS and not name.endswith('_pad_link')]
        runs = (self._distal_contacts, self._body_clearance, self._table_clearance,
                self._on_the_target, self._edges, self._force_closure, self._perturbation,
                self._hypotheses, self._balance, self._loads, self._hold_on_each_hypothesis)
        self.checks = [Check(name, run) for name, run in zip(CHECKS, runs)]

    def verdict(self, contacts, outward) -> Verdict:
        """The checks, in order, on the hand as it is and its realised contacts (3, 3; a NaN
        row for a finger that touched nothing) with their outward normals (3, 3)."""
        contacts = np.asarray(contacts, dtype=float)
        outward = np.asarray(outward, dtype=float)
        measures = _Measures()
        for check in self.checks:
            why = check.run(contacts, outward, measures)
            if why:
                return Verdict(check.name, f'{check.name}: {why}', measures.quality,
                               measures.unbalanced, measures.load_residual)
        return Verdict('', '', measures.quality, measures.unbalanced, measures.load_residual,
                       self.margin(contacts, outward, measures))

    # -- the checks, in the order of CHECKS -------------------------------------------------
    def _distal_contacts(self, contacts, outward, measures) -> str:
        missing = np.flatnonzero(np.isnan(contacts[:, 0]))
        if not len(missing):
            return ''
        stopped = [i for i in missing if i in self.hand.stopped_at_support]
        if stopped:
            return ', '.join(f'finger {i + 1}' for i in stopped) + ' stopped at the table'
        return (', '.join(f'finger {i + 1}' for i in missing)
                + ' closed without touching the object')

    def _body_clearance(self, contacts, outward, measures) -> str:
        others = self.touching_body_links()
        return 'hand touches the object with ' + ', '.join(others) if others else ''

    def _table_clearance(self, contacts, outward, measures) -> str:
        table = sorted({c.link for c in self.hand.support_contacts()})
        if not table:
            return ''
        return (f'hand within {self.hand.support_margin * 1000:g} mm of the table with '
                + ', '.join(table))

    def _on_the_target(self, contacts, outward, measures) -> str:
        elsewhere = np.flatnonzero(self.surface_normals.distance(contacts)
                                   > _ON_TARGET_DISTANCE)
        if not len(elsewhere):
            return ''
        return f'finger {", ".join(str(f + 1) for f in elsewhere)} touches another object'

    def _edges(self, contacts, outward, measures) -> str:
        edged = self.fingers_along_edges(contacts, outward)
        if not edged:
            return ''
        return (f'finger {", ".join(map(str, edged))} runs within '
                f'{self.config.edge_margin * 1000:g} mm of an edge')

    def _force_closure(self, contacts, outward, measures) -> str:
        measures.quality = l1_quality(contacts, -outward, self.centre, self.friction,
                                      self.torque_scale, self.cone_edges)
        if measures.quality > self.config.min_quality:
            return ''
        return f'realised contacts are not force closure (Q = {measures.quality:.3g})'

    def _perturbation(self, contacts, outward, measures) -> str:
        fragile = fragile_share(self.surface_normals, contacts, self.centre, self.friction,
                                self.torque_scale, self.cone_edges,
                                self.config.perturbation_radius,
                                self.config.perturbation_samples)
        if not fragile:
            return ''
        return (f'realised contacts are fragile: {fragile:.0%} of the grasps with contacts '
                f'moved by up to {self.config.perturbation_radius * 1000:g} mm are not force '
                'closure')

    def _hypotheses(self, contacts, outward, measures) -> str:
        for number, alternative in enumerate(self.alternatives, start=2):
            moved = alternative.moved(contacts, outward, HYPOTHESIS_REACH)
            if np.any(moved.distance > HYPOTHESIS_REACH):
                return (f'a contact has no surface within {HYPOTHESIS_REACH * 1000:g} mm if '
                        f'the hidden side is as completion hypothesis {number} says')
            other = l1_quality(moved.points, -moved.outward, self.centre, self.friction,
                               self.torque_scale, self.cone_edges)
            if not other > self.config.min_quality:
                return (f'not force closure (Q = {other:.3g}) if the hidden side is as '
                        f'completion hypothesis {number} says')
        return ''

    def _balance(self, contacts, outward, measures) -> str:
        """Also measures the loads' resistance, so a verdict reports both once either ran."""
        unbalanced, measures.resistance = self.hold(contacts, outward, self.centre, self.mass)
        measures.unbalanced = unbalanced
        measures.load_residual = float(np.max(measures.resistance.residual))
        return self._unbalanced_reason(unbalanced)

    def _loads(self, contacts, outward, measures) -> str:
        return self._unresisted_reason(measures.resistance)

    def _hold_on_each_hypothesis(self, contacts, outward, measures) -> str:
        for number, alternative in enumerate(self.alternatives, start=2):
            moved = alternative.moved(contacts, outward, HYPOTHESIS_REACH)
            unbalanced, resistance = self.hold(moved.points, moved.outward, alternative.centre,
                                               alternative.mass)
            why = self._unbalanced_reason(unbalanced) or self._unresisted_reason(resistance)
            if why:
                return (f'{why}, if the hidden side is as completion hypothesis {number} '
                        f'({alternative.kind}) says')
        return ''

    def margin(self, contacts, outward, measures) -> str:
        """Why a grasp that passed the checks is under the margin of a grasp with a contact
        on inferred surface, Q above ``inferred_min_quality`` ('' when within it, or when no
        contact is inferred)."""
        if self.inferred is None or not np.any(
                self.inferred[self.surface_normals.nearest(contacts)]):
            return ''
        if measures.quality > self.config.inferred_min_quality:
            return ''
        return (f'Q = {measures.quality:.3g}, not above {self.config.inferred_min_quality:g}, '
                'with a contact on inferred surface')

    def _unbalanced_reason(self, unbalanced: float) -> str:
        if unbalanced <= self.config.max_unbalanced:
            return ''
        return (f'the closing torques leave {unbalanced:.2g} times its weight '
                f'unbalanced (at most {self.config.max_unbalanced:g})')

    def _unresisted_reason(self, resistance) -> str:
        config = self.config
        if resistance.all_resisted:
            return ''
        return (f'it does not resist {config.disturbance_load:g} times its weight along '
                f'{", ".join(resistance.failed)} (cones at {config.disturbance_friction:g} mu)')

    # -- parts the checks share, and tests use ----------------------------------------------
    def hold(self, contacts, outward, centre, mass: float):
        """Check (h) on contacts (3, 3) with outward normals (3, 3), a centre of mass (3,)
        and a mass (kg), the hand as it is: the squeeze's imbalance in weights, and the
        loads' :class:`~fingertip_grasp_ros.core.grasp.disturbance.DisturbanceResistance`
        (a load of ``disturbance_load`` weights along each axis)."""
        config = self.config
        joints = self.hand.joint_positions()
        position, quat = self.hand.pose()
        balance = barrett_equilibrium(contacts, outward, joints, position, quat, centre,
                                      self.friction, cone_edges=self.cone_edges,
                                      torque_scale=self.torque_scale)
        limits = {name: config.disturbance_torque_factor * torque
                  for name, torque in BH8_282_STALL_TORQUES.items()}
        resistance = barrett_disturbance_resistance(
            contacts, outward, joints, position, quat, centre, self.friction, mass,
            friction_share=config.disturbance_friction, joint_limits=limits,
            acceleration=config.disturbance_load * GRAVITY,
            cone_edges=self.cone_edges, torque_scale=self.torque_scale,
            tolerance=config.disturbance_tolerance)
        return float(balance.unbalanced_share(mass * GRAVITY)), resistance

    def touching_body_links(self) -> list[str]:
        """Links other than the distal ones within ``body_clearance``, sorted."""
        return sorted({c.link for c in self.hand.object_contacts(
            self.config.body_clearance, self.body_links)})

    def fingers_along_edges(self, contacts, outward) -> list[int]:
        """Fingers (1-based) whose distal link, or whose contact, comes too near surface facing
        away from the contact's normal (the ``edges`` check; see the module docstring)."""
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
