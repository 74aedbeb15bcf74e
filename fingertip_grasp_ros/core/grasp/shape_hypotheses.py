"""Another kept hypothesis of a completed object's hidden side, as the checks see it: its
surface with normals, and the centre of mass and mass it implies.

One view is completed under several hypotheses (mirror planes, the shadow volume:
:mod:`~fingertip_grasp_ros.core.perception.completion`). The grasp is realised on the first;
the ``hypotheses`` check asks for force closure on each other one, and the ``hold on each
hypothesis`` check for the squeeze balance and the loads on each, with the contacts taken to
that hypothesis's nearest surface (where the closing finger would meet it instead) and the
object's centre and mass as that hypothesis makes them.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from fingertip_grasp_ros.core.grasp.disturbance import hull_mass
from fingertip_grasp_ros.core.grasp.surface_normals import SurfaceNormals


class MovedContacts(NamedTuple):
    """Contacts taken onto a hypothesis's surface.

    Attributes
    ----------
    points, outward : ndarray, shape (k, 3)
        The nearest surface points and their outward normals, object frame.
    distance : ndarray, shape (k,)
        How far (m) each contact moved.
    """

    points: np.ndarray
    outward: np.ndarray
    distance: np.ndarray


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

    @classmethod
    def of(cls, points, normals, kind: str = 'mirror', mass: float = 0.0) -> ShapeHypothesis:
        """From a hypothesis's points (n, 3) and outward normals (n, 3); ``mass`` 0 takes
        the points' hull mass."""
        points = np.asarray(points, dtype=float)
        if len(points) < 4:
            raise ValueError(f'a shape hypothesis needs at least 4 points, got {len(points)}')
        return cls(SurfaceNormals(points, np.asarray(normals, dtype=float)),
                   points.mean(axis=0), float(mass) or hull_mass(points), kind)

    def moved(self, contacts) -> MovedContacts:
        """``contacts`` (k, 3) taken to the nearest points of this surface."""
        contacts = np.atleast_2d(np.asarray(contacts, dtype=float))
        index = self.surface.nearest(contacts)
        return MovedContacts(self.surface.points[index], self.surface.normals[index],
                             self.surface.distance(contacts))
