"""The object's surface as the cloud gives it, for judging contacts: the outward normal at any
point, the thickness behind a contact, and whether force closure survives moving the contacts
a little (realisation's perturbation check, the evaluation's tolerance, paper Fig. 9).
"""
from __future__ import annotations

from functools import cached_property

import numpy as np
from scipy.spatial import cKDTree

from fingertip_grasp_ros.core.geometry.cloud import median_spacing
from fingertip_grasp_ros.core.grasp.quality import is_force_closure


class SurfaceNormals:
    """Outward normals of the object at arbitrary points: those of the nearest surface point.

    Parameters
    ----------
    points, normals : ndarray, shape (N, 3)
        Surface points and their outward unit normals, object frame.
    """

    def __init__(self, points: np.ndarray, normals: np.ndarray):
        self._tree = cKDTree(points)
        self.points, self.normals = self._tree.data, normals

    @cached_property
    def spacing(self) -> float:
        """The points' median nearest-neighbour distance, metres (computed when first asked:
        only the edges check needs it)."""
        return median_spacing(self.points, self._tree)

    def __call__(self, positions: np.ndarray) -> np.ndarray:
        _, index = self._tree.query(np.atleast_2d(positions))
        return self.normals[index]

    def nearest(self, positions) -> np.ndarray:
        """Index of the nearest surface point of each of ``positions`` (k, 3), (k,)."""
        return self._tree.query(np.atleast_2d(positions))[1]

    def distance(self, positions) -> np.ndarray:
        """Distance (m) from each of ``positions`` (k, 3) to the nearest surface point, (k,)."""
        return self._tree.query(np.atleast_2d(positions))[0]

    def normals_within(self, position, radius: float) -> np.ndarray:
        """Outward normals, shape (k, 3), of the surface points within ``radius`` metres of
        ``position`` (3,); k may be 0."""
        return self.normals[np.asarray(self._tree.query_ball_point(position, radius), int)]

    def thickness(self, contacts, normals, width: float) -> np.ndarray:
        """How thick the object is behind each contact: the distance inwards (along minus the
        outward normal) to the nearest surface point facing the other way within ``width``
        of that line; inf when there is none (an open, partial view).

        Parameters
        ----------
        contacts, normals : array-like, shape (k, 3)
            Points on the surface and their outward unit normals.

        Returns
        -------
        ndarray, shape (k,)
            Metres.
        """
        result = []
        for contact, normal in zip(np.atleast_2d(contacts), np.atleast_2d(normals)):
            offset = self.points - contact
            depth = offset @ -normal
            across = np.linalg.norm(offset + np.outer(depth, normal), axis=1)
            behind = (depth > width) & (across < width) & (self.normals @ normal < 0)
            result.append(float(depth[behind].min()) if np.any(behind) else np.inf)
        return np.array(result)

    def perturbed_contacts(self, contacts, radius: float, samples: int,
                           rng: np.random.Generator):
        """Random nearby contact sets: each contact moved to a surface point within
        ``radius`` of it (the nearest point when none is).

        Parameters
        ----------
        contacts : array-like, shape (k, 3)

        Returns
        -------
        points, normals : ndarray, shape (samples, k, 3)
            Positions and outward normals of the perturbed contacts.
        """
        contacts = np.atleast_2d(np.asarray(contacts, dtype=float))
        _, nearest = self._tree.query(contacts)
        choices = []
        for contact, closest in zip(contacts, nearest):
            found = np.asarray(self._tree.query_ball_point(contact, radius), dtype=int)
            found = found if len(found) else np.array([closest])
            choices.append(found[rng.integers(len(found), size=samples)])
        index = np.stack(choices, axis=1)
        return self.points[index], self.normals[index]


def perturbed_force_closure(surface: SurfaceNormals, contacts, centre, friction: float,
                            torque_scale: float, cone_edges: int, radius: float, samples: int,
                            rng: np.random.Generator) -> int:
    """How many of ``samples`` perturbed contact sets
    (:meth:`SurfaceNormals.perturbed_contacts`, within ``radius`` m) are force closure,
    Q > 0 (:func:`~fingertip_grasp_ros.core.grasp.quality.is_force_closure`). The perturbation
    check and the evaluation's tolerance (paper Fig. 9) both count this. Other parameters as for
    :func:`~fingertip_grasp_ros.core.grasp.quality.l1_quality`."""
    points, normals = surface.perturbed_contacts(contacts, radius, samples, rng)
    return sum(is_force_closure(p, -n, centre, friction, torque_scale, cone_edges)
               for p, n in zip(points, normals))


def fragile_share(surface: SurfaceNormals, contacts, centre, friction: float,
                  torque_scale: float, cone_edges: int, radius: float, samples: int) -> float:
    """The perturbation check: the share of ``samples`` perturbed contact sets that are not
    force closure (:func:`perturbed_force_closure`); 0 when ``samples`` is 0. The draws are
    seeded, so a grasp always gets the same verdict."""
    if samples == 0:
        return 0.0
    closed = perturbed_force_closure(surface, contacts, centre, friction, torque_scale,
                                     cone_edges, radius, samples, np.random.default_rng(0))
    return (samples - closed) / samples
