"""Another kept hypothesis of a completed object's hidden side, as the checks see it: its
surface with normals, and the centre of mass and mass it implies.

One view is completed under several hypotheses (mirror planes, the shadow volume:
:mod:`~fingertip_grasp_ros.core.perception.completion`). The grasp is realised on the first;
the ``hypotheses`` check asks for force closure on each other one, and the ``hold on each
hypothesis`` check for the squeeze balance and the loads on each, with the contacts taken to
that hypothesis's nearest surface (where the closing finger would meet it instead) and the
object's centre and mass as that hypothesis makes them.

A mirror plane completes only what it mirrors: an object with two planes of symmetry (a
cylinder lying on its side seen near end-on) is completed by each of them with a hole where
the other puts the far side. A contact in such a hole, inside the hypothesis's hull but with
none of its surface facing the finger anywhere along the finger's line through the contact,
is one the hypothesis says nothing about: it stays where the grasp put it, rather than
being taken to a surface the finger would never meet.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from fingertip_grasp_ros.core.grasp.disturbance import hull_mass
from fingertip_grasp_ros.core.grasp.surface_normals import SurfaceNormals


class MovedContacts(NamedTuple):
    """Contacts taken onto a hypothesis's surface.

    Attributes
    ----------
    points, outward : ndarray, shape (k, 3)
        The nearest surface points and their outward normals, object frame.
    distance : ndarray, shape (k,)
        How far (m) each contact moved (0 where the hypothesis is silent).
    silent : ndarray of bool, shape (k,)
        Contacts in a hole of the hypothesis, left where they were (see the module
        docstring).
    """

    points: np.ndarray
    outward: np.ndarray
    distance: np.ndarray
    silent: np.ndarray


#: A surface point within this distance (m) of the finger's line through a contact, its
#: normal within 60 degrees of the contact's, is a surface the closing finger would meet.
FINGER_LINE_RADIUS = 0.01
_FACING_COS = 0.5


@dataclass(frozen=True, eq=False)
class ShapeHypothesis:
    """One completion hypothesis for the checks.

    Attributes
    ----------
    surface : SurfaceNormals
        Its observed and completed points with outward normals, object frame.
    centre : ndarray, shape (3,)
        The centre of mass it implies (its points' mean, as the planner takes the first's).
    mass : float
        kg (its points' convex hull at the hold test's density, or the mass given).
    kind : str
        The completion's kind ('mirror', 'shadow').
    """

    surface: SurfaceNormals
    centre: np.ndarray
    mass: float
    kind: str = 'mirror'
    hull: np.ndarray | None = field(default=None, repr=False)  # (F, 4) facets a.x + b <= 0

    @classmethod
    def of(cls, points, normals, kind: str = 'mirror', mass: float = 0.0) -> ShapeHypothesis:
        """From a hypothesis's points (n, 3) and outward normals (n, 3); ``mass`` 0 takes
        the points' hull mass."""
        points = np.asarray(points, dtype=float)
        if len(points) < 4:
            raise ValueError(f'a shape hypothesis needs at least 4 points, got {len(points)}')
        try:
            hull = ConvexHull(points).equations
        except QhullError:  # flat or degenerate: no hole can be told from a miss
            hull = None
        return cls(SurfaceNormals(points, np.asarray(normals, dtype=float)),
                   points.mean(axis=0), float(mass) or hull_mass(points), kind, hull)

    def moved(self, contacts, outward=None, reach: float = 0.0) -> MovedContacts:
        """``contacts`` (k, 3) taken to the nearest points of this surface; with their
        ``outward`` normals (k, 3), a contact farther than ``reach`` (m) from this surface
        that lies within ``reach`` of its hull and has none of it facing the finger along the
        finger's line (the contact's normal) stays where it is, with its normal."""
        contacts = np.atleast_2d(np.asarray(contacts, dtype=float))
        index = self.surface.nearest(contacts)
        points = self.surface.points[index].copy()
        normals = self.surface.normals[index].copy()
        distance = self.surface.distance(contacts)
        silent = np.zeros(len(contacts), dtype=bool)
        if outward is not None and self.hull is not None:
            outward = np.atleast_2d(np.asarray(outward, dtype=float))
            for i in np.flatnonzero(distance > reach):
                silent[i] = self._silent_about(contacts[i], outward[i], reach)
            points[silent], normals[silent], distance[silent] = (
                contacts[silent], outward[silent], 0.0)
        return MovedContacts(points, normals, distance, silent)

    def _silent_about(self, contact, outward, reach: float) -> bool:
        """Whether ``contact`` (3,) is in a hole of this surface: within ``reach`` of its
        hull, and none of it faces the finger along the line through it along ``outward``."""
        if np.max(self.hull[:, :3] @ contact + self.hull[:, 3]) > reach:
            return False  # outside the hypothesis's object: the finger would miss it
        offset = self.surface.points - contact
        across = offset - np.outer(offset @ outward, outward)
        near = np.einsum('ij,ij->i', across, across) < FINGER_LINE_RADIUS ** 2
        return not np.any(self.surface.normals[near] @ outward > _FACING_COS)
