"""The checks a closed hand must pass to be a grasp (realisation's step 4), in order:

(a) every finger touches with its distal link (the realiser knows this from the closing);
(b) no other link (palm, knuckles, proximal links) touches or comes within
    ``body_clearance`` of the object, and no link comes nearer the support plane (a table)
    than its margin;
(f) every contact is on the object to grasp, not on another object near it (whose surface the
    hand also avoids);
(e) no distal link comes within ``edge_margin`` of surface facing more than
    ``edge_angle_deg`` away from its contact's normal, nor does the contact come within
    ``edge_margin`` plus the cloud's spacing of a cloud point facing so. The surface pivoted
    over the cloud rounds a box's edges off by a few millimetres, so a finger that clears an
    edge there touches it on the true box; the contact's own test catches a pad on the bevel
    the pivoted surface leaves at an edge, whose normals are the face's;
(c) the grasp on the realised contacts C+ is force closure, Q > ``min_quality``, with the
    object's surface normals at C+ (from the cloud, which is more reliable than a mesh's
    closest-point normal at zero distance);
(d) it stays force closure when every contact moves to cloud points within
    ``perturbation_radius`` (``perturbation_samples`` seeded draws). This refuses contacts on an
    edge, a ridge or a thin part, where a millimetre decides the normal;
(g) with shape completion, it is force closure on every other kept hypothesis of the hidden
    side too: each contact taken to that hypothesis's nearest surface point (within
    ``hypothesis_reach``, where a closing finger would meet it instead) with its normal;
(h) the hand's own closing torques leave the object balanced to within ``max_unbalanced``
    times its weight (:func:`~fingertip_grasp_ros.core.grasp.equilibrium.barrett_equilibrium`, the
    BH8-282's TorqueSwitch model), and contact forces in cones at ``disturbance_friction``
    times mu, with every joint holding at most ``disturbance_torque_factor`` times its stall
    torque, resist a load of its weight along each of +-x, +-y, +-z
    (:func:`~fingertip_grasp_ros.core.grasp.disturbance.barrett_disturbance_resistance`).

The first failed check is the reason.
"""
from __future__ import annotations

import numpy as np

from fingertip_grasp_ros.core.hand.barrett import FINGERTIP_LINKS
from fingertip_grasp_ros.core.grasp.disturbance import barrett_disturbance_resistance
from fingertip_grasp_ros.core.grasp.equilibrium import BH8_282_STALL_TORQUES, barrett_equilibrium
from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
from fingertip_grasp_ros.core.grasp.quality import l1_quality
from fingertip_grasp_ros.core.grasp.surface_normals import SurfaceNormals, fragile_share

#: A realised contact farther than this (m) from every point of the object to grasp is on
#: something else (a neighbour in the collision surface).
_ON_TARGET_DISTANCE = 0.005
_GRAVITY = 9.81
#: Check (g): how far (m) a contact may be from another hypothesis's surface, which the
#: closing finger would meet a little earlier or later along its sweep.
_HYPOTHESIS_REACH = 0.02


class GraspChecks:
    """Checks (b)-(e) of a hand closed on one object.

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
        ``perturbation_radius`` and ``perturbation_samples``.
    alternatives : sequence of SurfaceNormals
        The other kept hypotheses of a completed object's hidden side (check (g)).
    mass : float
        The object's mass (kg), for check (h).
    """

    def __init__(self, hand: BarrettHand, surface_normals: SurfaceNormals, centre,
                 friction: float, torque_scale: float, cone_edges: int, config,
                 alternatives=(), mass: float = 0.5):
        self.alternatives = list(alternatives)
        self.mass = float(mass)
        self.loads = None  # the last check (h): (unbalanced share of the weight, residuals)
        self.hand = hand
        self.surface_normals = surface_normals
        self.centre = np.asarray(centre, dtype=float)
        self.friction, self.torque_scale, self.cone_edges = friction, torque_scale, cone_edges
        self.config = config
        # Links that must stay off the object: all but the distal links (and the frame-only
        # pad links, which have no collision shape).
        self.body_links = [name for name in hand.link_names
                           if name not in FINGERTIP_LINKS and not name.endswith('_pad_link')]

    def failure(self, contacts, outward) -> tuple[str, float]:
        """Checks (b), (e), (c), (d) of the hand as it is, on realised contacts (3, 3) with
        their outward normals (3, 3): why the grasp fails ('' when it passes), and Q (0 when a
        check before (c) fails)."""
        others = self.touching_body_links()
        if others:
            return 'hand touches the object with ' + ', '.join(others), 0.0
        table = sorted({c.link for c in self.hand.support_contacts()})
        if table:
            return (f'hand within {self.hand.support_margin * 1000:g} mm of the table with '
                    + ', '.join(table)), 0.0
        elsewhere = np.flatnonzero(self.surface_normals.distance(contacts)
                                   > _ON_TARGET_DISTANCE)
        if len(elsewhere):
            return (f'finger {", ".join(str(f + 1) for f in elsewhere)} touches another '
                    'object'), 0.0
        edged = self.fingers_along_edges(contacts, outward)
        if edged:
            return (f'finger {", ".join(map(str, edged))} runs within '
                    f'{self.config.edge_margin * 1000:g} mm of an edge'), 0.0
        reason, quality = self.stability_failure(contacts, outward)
        if reason:
            return f'realised contacts are {reason}', quality
        for number, alternative in enumerate(self.alternatives, start=2):
            distance = alternative.distance(contacts)
            if np.any(distance > _HYPOTHESIS_REACH):
                return (f'a contact has no surface within {_HYPOTHESIS_REACH * 1000:g} mm if '
                        f'the hidden side is as completion hypothesis {number} says'), quality
            moved = alternative.points[alternative.nearest(contacts)]
            other = l1_quality(moved, -alternative(moved), self.centre, self.friction,
                               self.torque_scale, self.cone_edges)
            if not other > self.config.min_quality:
                return (f'not force closure (Q = {other:.3g}) if the hidden side is as '
                        f'completion hypothesis {number} says'), quality
        return self.load_failure(contacts, outward), quality

    def load_failure(self, contacts, outward) -> str:
        """Check (h) on the hand as it is; why it fails ('' when it passes). Keeps the
        unbalanced wrench (a share of the weight) and the loads' unresisted shares in
        :attr:`loads`."""
        config = self.config
        joints = self.hand.joint_positions()
        position, quat = self.hand.pose()
        weight = self.mass * _GRAVITY
        balance = barrett_equilibrium(contacts, outward, joints, position, quat, self.centre,
                                      self.friction, cone_edges=self.cone_edges,
                                      torque_scale=self.torque_scale)
        unbalanced = balance.unbalanced_share(weight)
        limits = {name: config.disturbance_torque_factor * torque
                  for name, torque in BH8_282_STALL_TORQUES.items()}
        resistance = barrett_disturbance_resistance(
            contacts, outward, joints, position, quat, self.centre, self.friction, self.mass,
            friction_share=config.disturbance_friction, joint_limits=limits,
            acceleration=config.disturbance_load * _GRAVITY,
            cone_edges=self.cone_edges, torque_scale=self.torque_scale,
            tolerance=config.disturbance_tolerance)
        self.loads = (unbalanced, resistance.residual)
        if unbalanced > config.max_unbalanced:
            return (f'the closing torques leave {unbalanced:.2g} times its weight unbalanced '
                    f'(at most {config.max_unbalanced:g})')
        if not resistance.all_resisted:
            return (f'it does not resist {config.disturbance_load:g} times its weight along '
                    f'{", ".join(resistance.failed)} (cones at {config.disturbance_friction:g} '
                    'mu)')
        return ''

    def touching_body_links(self) -> list[str]:
        """Check (b): links other than the distal ones within ``body_clearance``, sorted."""
        return sorted({c.link for c in self.hand.object_contacts(
            self.config.body_clearance, self.body_links)})

    def fingers_along_edges(self, contacts, outward) -> list[int]:
        """Check (e): fingers (1-based) whose distal link, or whose contact, comes too near
        surface facing away from the contact's normal (see the module docstring)."""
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

    def stability_failure(self, points, normals) -> tuple[str, float]:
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
