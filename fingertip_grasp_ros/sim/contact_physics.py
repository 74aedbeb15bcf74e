"""pybullet's contact and solver settings for a grasp scene, and what a rigid body's mass and
turn are: shared by the hold test, the disturbance protocol and the MuJoCo judge."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull

from fingertip_grasp_ros.core.geometry.mesh import TriangleMesh


@dataclass(frozen=True)
class ContactPhysics:
    """pybullet's contact and solver settings for a grasp scene.

    Attributes
    ----------
    friction : float
        Coulomb coefficient between hand and object (bullet multiplies the two bodies'
        coefficients; the hand's are set to 1, so this is the pair's).
    spinning_friction : float
        Torsional friction (m) on the object: bullet's combined value is this times the
        hand's lateral friction (1), and a contact resists turning about its normal with up to
        this times the normal force. 0.001 m is a contact patch of about 3 mm radius at
        mu = 0.5 (the torsional limit of a uniformly pressed disc of radius a is 2/3 mu a).
    rolling_friction : float
        Rolling friction (m) on the object, bullet's default 0.
    restitution : float
        On the object; bullet's default 0.
    time_step : float
        Seconds per step.
    solver_iterations : int
        Too few let the contacts overpower the light distal links' motors and the worm
        drives' locks; 1000 gives the verdicts of 3000 iterations and of 1 ms steps
        (docs/hold.md).
    contact_stiffness, contact_damping : float, optional
        N/m and N s/m of the object's contacts; None keeps bullet's rigid contacts corrected
        by ERP (pybullet's contact ERP is 0.08).
    """

    friction: float = 0.5
    spinning_friction: float = 0.001
    rolling_friction: float = 0.0
    restitution: float = 0.0
    time_step: float = 1.0 / 240.0
    solver_iterations: int = 1000
    contact_stiffness: float | None = None
    contact_damping: float | None = None

    def __post_init__(self):
        if not self.friction >= 0:
            raise ValueError(f'friction must be >= 0, got {self.friction}')
        if not 0 < self.time_step <= 0.05:
            raise ValueError(f'time_step must be in (0, 0.05] s, got {self.time_step}')
        if self.solver_iterations < 1:
            raise ValueError(f'solver_iterations must be >= 1, got {self.solver_iterations}')
        if (self.contact_stiffness is None) != (self.contact_damping is None):
            raise ValueError('give contact_stiffness and contact_damping together')


def turned_degrees(quat_from, quat_to) -> float:
    """Degrees between two orientations (x, y, z, w)."""
    dot = abs(float(np.dot(quat_from, quat_to)))
    return float(np.degrees(2 * np.arccos(min(dot, 1.0))))


def mass_properties(mesh: TriangleMesh, density: float) -> tuple[float, np.ndarray]:
    """The object's mass (kg) over its convex hull at ``density`` (kg/m^3), and its centre of
    mass (3,) in the object frame: the centroid of the solid the mesh encloses, or of the hull
    when the mesh encloses no volume (an open or inconsistently wound surface)."""
    hull = ConvexHull(mesh.vertices)
    mass = float(density * hull.volume)
    a, b, c = (mesh.vertices[mesh.triangles[:, k]] for k in range(3))
    signed = np.einsum('ij,ij->i', a, np.cross(b, c))  # 6 x tetrahedron volumes
    if abs(signed.sum()) / 6 > 0.5 * hull.volume:
        centre = (signed[:, None] * (a + b + c)).sum(axis=0) / (4 * signed.sum())
    else:
        points = hull.points[hull.vertices]
        origin = points.mean(axis=0)
        tetra = [(origin, hull.points[s[0]], hull.points[s[1]], hull.points[s[2]])
                 for s in hull.simplices]
        volumes = np.array([abs(np.dot(p1 - p0, np.cross(p2 - p0, p3 - p0)))
                            for p0, p1, p2, p3 in tetra])
        centroids = np.array([(p0 + p1 + p2 + p3) / 4 for p0, p1, p2, p3 in tetra])
        centre = (volumes[:, None] * centroids).sum(axis=0) / volumes.sum()
    return mass, np.asarray(centre, dtype=float)
