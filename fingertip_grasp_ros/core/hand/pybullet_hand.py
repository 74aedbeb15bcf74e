"""The Barrett BH8-282 on pybullet: joints, coupling, fingertip pads, collisions, closing.

Each :class:`BarrettHand` owns its own pybullet client in DIRECT mode (no GUI, nothing global),
so many hands can live in one process. The hand is kinematic: joint values are set, never
simulated; collision queries use pybullet's closest-point computation.

Frames: the hand frame is ``palm_link`` (origin at the wrist, z the approach direction); the
world frame is the object's frame. Joint order, limits and coupling are
:mod:`~fingertip_grasp_ros.core.hand.barrett`'s.
"""
from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass

import numpy as np

from fingertip_grasp_ros.core.hand.bullet import pybullet
from fingertip_grasp_ros.core.hand.barrett import (
    DISTAL_LIMITS, DISTAL_RATIO, FINGER_JOINTS, FINGERS, JOINT_LOWER, JOINT_NAMES,
    JOINT_UPPER, PROXIMAL_LIMITS, coupled_joints)
from fingertip_grasp_ros.core.geometry.mesh import TriangleMesh
from fingertip_grasp_ros.core.hand.urdf import default_urdf_path

#: Slack (m) beyond the margin asked of ``getClosestPoints``: pybullet drops penetrating pairs
#: when asked with distance 0. It reports a point per mesh triangle within reach, so the slack
#: is kept small: a larger one only makes realisation slower.
_SEARCH_DISTANCE = 0.001


@dataclass(frozen=True)
class Contact:
    """One contact between a hand link and the object, in the world (object) frame.

    Attributes
    ----------
    link : str
        The hand link's name.
    position : ndarray, shape (3,)
        The closest point on the object.
    normal : ndarray, shape (3,)
        Unit normal on the object, pointing from the object towards the hand.
    distance : float
        Signed distance (negative: penetration), metres.
    """

    link: str
    position: np.ndarray
    normal: np.ndarray
    distance: float


def _matrix(quat_xyzw) -> np.ndarray:
    return np.array(pybullet.getMatrixFromQuaternion(quat_xyzw)).reshape(3, 3)


class BarrettHand:
    """A kinematic Barrett hand in its own pybullet client.

    Parameters
    ----------
    urdf_path : str, optional
        Defaults to :func:`default_urdf_path`.

    Use as a context manager, or call :meth:`close`, to free the pybullet client.
    """

    def __init__(self, urdf_path: str | None = None):
        self.urdf_path = urdf_path or default_urdf_path()
        self._client = pybullet.connect(pybullet.DIRECT)
        self._body = pybullet.loadURDF(self.urdf_path, useFixedBase=False,
                                       physicsClientId=self._client)
        self._object = None
        self._support = None  # the table's body, when there is one
        self.support_margin = 0.0
        self.stopped_at_support = set()  # fingers the last closing stopped at the table
        self._link_index = {'palm_link': -1}
        self._joint_index = {}
        for j in range(pybullet.getNumJoints(self._body, physicsClientId=self._client)):
            info = pybullet.getJointInfo(self._body, j, physicsClientId=self._client)
            self._link_index[info[12].decode()] = j
            self._joint_index[info[1].decode()] = j
        self._joints = [self._joint_index[name] for name in JOINT_NAMES]
        self._pads = [self._link_index[f'{f}_pad_link'] for f in FINGERS]
        self._link_names = {index: name for name, index in self._link_index.items()}
        self._joint_values = np.full(len(JOINT_NAMES), np.nan)  # unknown: the first set resets all
        self.set_joint_positions(coupled_joints(0.0, np.zeros(3)))
        self.set_pose(np.zeros(3), (0.0, 0.0, 0.0, 1.0))
        # Link pairs checked for self-collision (links of different fingers, distal-palm).
        self._self_pairs = self._self_collision_pairs()

    # -- life cycle ------------------------------------------------------------------------
    def close(self) -> None:
        if self._client is not None:
            pybullet.disconnect(physicsClientId=self._client)
            self._client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # interpreter shutdown: pybullet may already be gone
            pass

    # -- state -----------------------------------------------------------------------------
    @property
    def client(self) -> int:
        """The pybullet client id (for rendering and extra bodies)."""
        return self._client

    @property
    def link_names(self) -> list[str]:
        return list(self._link_index)

    def set_joint_positions(self, values) -> None:
        """Set all joints, (8,) in :data:`JOINT_NAMES` order, clipped to the URDF limits."""
        values = np.asarray(values, dtype=float)
        if values.shape != (len(JOINT_NAMES),) or not np.all(np.isfinite(values)):
            raise ValueError(f'joint values must be 8 finite numbers, got {values!r}')
        values = np.clip(values, JOINT_LOWER, JOINT_UPPER)
        # Only the joints that move: a closing finger changes 2 of the 8, many times a round.
        for index, value, old in zip(self._joints, values.tolist(), self._joint_values.tolist()):
            if value != old:
                pybullet.resetJointState(self._body, index, value, physicsClientId=self._client)
        self._joint_values = values

    def set_configuration(self, spread: float, flex) -> None:
        """Set the 4 actuated DoF; distal joints follow the coupling."""
        self.set_joint_positions(coupled_joints(spread, flex))

    def joint_positions(self) -> np.ndarray:
        """Current joint values, (8,) in :data:`JOINT_NAMES` order."""
        return self._joint_values.copy()

    def set_pose(self, position, quat_xyzw) -> None:
        """Place the palm frame at ``position`` (3,) with orientation ``quat_xyzw`` (4,) in the
        world (object) frame."""
        quat = np.asarray(quat_xyzw, dtype=float)
        quat = quat / np.linalg.norm(quat)
        pybullet.resetBasePositionAndOrientation(self._body, np.asarray(position, float), quat,
                                                 physicsClientId=self._client)

    def pose(self):
        """``(position (3,), quat_xyzw (4,))`` of the palm frame in the world frame."""
        position, quat = pybullet.getBasePositionAndOrientation(self._body,
                                                                physicsClientId=self._client)
        return np.array(position), np.array(quat)

    def _link_frame_world(self, link: int):
        if link == -1:
            return self.pose()
        state = pybullet.getLinkState(self._body, link, computeForwardKinematics=True,
                                      physicsClientId=self._client)
        return np.array(state[4]), np.array(state[5])

    def link_frame(self, name: str, in_hand_frame: bool = True):
        """``(position (3,), rotation (3, 3))`` of a link's URDF frame."""
        position, quat = self._link_frame_world(self._link_index[name])
        rotation = _matrix(quat)
        if in_hand_frame:
            base_position, base_quat = self.pose()
            base = _matrix(base_quat)
            return base.T @ (position - base_position), base.T @ rotation
        return position, rotation

    def pad_frames(self, in_hand_frame: bool = True):
        """Fingertip pads of fingers 1, 2, 3.

        Returns
        -------
        positions : ndarray, shape (3, 3)
            Pad centres, one row per finger, in the hand frame (or world frame).
        normals : ndarray, shape (3, 3)
            Unit pad normals pointing out of the pad, into the grasp.
        """
        positions, normals = [], []
        for finger in FINGERS:
            position, rotation = self.link_frame(f'{finger}_pad_link', in_hand_frame)
            positions.append(position)
            normals.append(rotation[:, 2])
        return np.array(positions), np.array(normals)

    # -- the object --------------------------------------------------------------------------
    def load_object(self, mesh: TriangleMesh) -> None:
        """Make ``mesh`` (world frame) the static collision object, replacing any previous."""
        if self._object is not None:
            pybullet.removeBody(self._object, physicsClientId=self._client)
        # Through a temporary OBJ file, not vertex lists: pybullet's Python binding keeps the
        # memory of list-given meshes for the life of the process (about 1 MiB per cloud
        # surface, which a long-running node would accumulate).
        handle, path = tempfile.mkstemp(prefix='fingertip_grasp_', suffix='.obj')
        try:
            with os.fdopen(handle, 'w') as obj:
                mesh.write_obj(obj)
            shape = pybullet.createCollisionShape(
                pybullet.GEOM_MESH, fileName=path, flags=pybullet.GEOM_FORCE_CONCAVE_TRIMESH,
                physicsClientId=self._client)
        finally:
            os.unlink(path)
        if shape < 0:
            raise ValueError('pybullet could not make a collision shape of the mesh')
        self._object = pybullet.createMultiBody(0, shape, physicsClientId=self._client)

    def load_support_plane(self, normal, offset: float, margin: float = 0.0) -> None:
        """Make the plane ``normal . x + offset = 0`` (world frame, ``normal`` pointing up) a
        table the hand must stay ``margin`` metres above: a static slab 4 m wide below it.
        Closing stops a finger that comes nearer (:meth:`close_until_contact`), and
        :meth:`support_contacts` reports the links that do. Replaces any previous plane."""
        from scipy.spatial.transform import Rotation
        if self._support is not None:
            pybullet.removeBody(self._support, physicsClientId=self._client)
        normal = np.asarray(normal, dtype=float)
        normal = normal / np.linalg.norm(normal)
        thickness = 0.2
        turn, _ = Rotation.align_vectors([normal], [[0.0, 0.0, 1.0]])
        centre = -offset * normal - 0.5 * thickness * normal
        shape = pybullet.createCollisionShape(pybullet.GEOM_BOX,
                                              halfExtents=[2.0, 2.0, thickness / 2],
                                              physicsClientId=self._client)
        self._support = pybullet.createMultiBody(0, shape, basePosition=centre.tolist(),
                                                 baseOrientation=turn.as_quat().tolist(),
                                                 physicsClientId=self._client)
        self.support_margin = float(margin)

    def support_contacts(self, margin: float | None = None, links=None) -> list[Contact]:
        """Hand links within ``margin`` (the plane's own margin by default) of the support
        plane; none without one. ``position`` lies on the plane."""
        if self._support is None:
            return []
        margin = self.support_margin if margin is None else margin
        return self._closest(self._support, margin, links)

    def load_object_cloud(self, cloud) -> None:
        """Make a surface reconstructed from ``cloud`` (a PointCloud with normals) the object;
        partial views give an open surface, which is all a collision check needs."""
        from fingertip_grasp_ros.core.geometry.surface import reconstruct_surface
        self.load_object(reconstruct_surface(cloud))

    def object_contacts(self, margin: float = 0.0, links=None) -> list[Contact]:
        """Hand links within ``margin`` metres of the object (negative distance: penetrating).

        Parameters
        ----------
        margin : float
        links : iterable of str, optional
            Only these links; all by default.
        """
        if self._object is None:
            raise RuntimeError('no object loaded: call load_object first')
        return self._closest(self._object, margin, links)

    def _closest(self, body: int, margin: float, links) -> list[Contact]:
        search = max(margin, 0.0) + _SEARCH_DISTANCE  # see self_collisions
        if links is None:
            points = pybullet.getClosestPoints(self._body, body, search,
                                               physicsClientId=self._client)
        else:
            points = [c for name in links for c in pybullet.getClosestPoints(
                self._body, body, search, linkIndexA=self._link_index[name],
                physicsClientId=self._client)]
        # pybullet: point[6] lies on B (the object), point[7] is the normal from B to A.
        return [Contact(self._link_names[point[3]], np.array(point[6]), np.array(point[7]),
                        float(point[8])) for point in points if point[8] <= margin]

    def colliding_links(self, margin: float = 0.0) -> set[str]:
        """Names of hand links that penetrate the object (distance < -``margin``)."""
        return {c.link for c in self.object_contacts(0.0) if c.distance < -margin}

    # -- self-collision ----------------------------------------------------------------------
    def _self_collision_pairs(self):
        finger_links = {f: [self._link_index[f'{f}_{part}_link'] for part in
                            (('knuckle', 'proximal', 'distal') if f != 'f3' else
                             ('proximal', 'distal')) if f'{f}_{part}_link' in self._link_index]
                        for f in FINGERS}
        pairs = []
        for a in range(3):
            for b in range(a + 1, 3):
                pairs += [(i, j) for i in finger_links[FINGERS[a]]
                          for j in finger_links[FINGERS[b]]]
        # The distal links must not reach into the palm either.
        pairs += [(-1, self._link_index[f'{f}_distal_link']) for f in FINGERS]
        return pairs

    def self_collisions(self, margin: float = 0.0) -> list[tuple[str, str]]:
        """Pairs of links of different fingers (or a distal link and the palm) closer than
        ``margin``. Links of one chain (palm–knuckle–proximal–distal) are not checked: their
        boxes meet at the joints by construction."""
        hits = []
        # pybullet drops penetrating pairs of one body when asked with distance 0: ask with a
        # search distance and filter on the reported signed distance instead.
        search = max(margin, 0.0) + _SEARCH_DISTANCE
        for a, b in self._self_pairs:
            points = pybullet.getClosestPoints(self._body, self._body, search, linkIndexA=a,
                                               linkIndexB=b, physicsClientId=self._client)
            if any(point[8] < margin for point in points):
                hits.append((self._link_names[a], self._link_names[b]))
        return hits

    # -- closing -----------------------------------------------------------------------------
    def close_until_contact(self, step: float = 0.02, tolerance: float = 1e-3,
                            fingers=(0, 1, 2)):
        """Close the fingers from the current joints until they touch the object.

        Each finger closes its proximal joint (distal coupled) in ``step`` radian increments.
        A finger whose distal link touches stops. A finger whose proximal link touches first
        breaks away: the proximal stops and the distal keeps closing alone until it touches or
        reaches its limit. The final touching step is refined by bisection to ``tolerance``
        radians. With a support plane (:meth:`load_support_plane`), a finger that would come
        nearer to it than its margin stops before, without a contact; :attr:`stopped_at_support`
        then holds it.

        Returns
        -------
        list of (Contact or None)
            Per finger, the distal link's contact with the object (None when it closed
            without touching).
        """
        joints = self.joint_positions()
        result = [None, None, None]
        self.stopped_at_support = set()
        for finger in fingers:
            prox_i, dist_i = FINGER_JOINTS[finger]
            name = FINGERS[finger]

            def touching(link):
                return any(c.distance <= 0 for c in self.object_contacts(0.0, [link]))

            def set_finger(prox, dist):
                joints[prox_i], joints[dist_i] = prox, dist
                self.set_joint_positions(joints)

            distal_link, proximal_link = f'{name}_distal_link', f'{name}_proximal_link'
            prox, dist = joints[prox_i], joints[dist_i]
            breakaway = False
            while True:
                if not breakaway:
                    new_prox = min(prox + step, PROXIMAL_LIMITS[1])
                    new_dist = min(new_prox * DISTAL_RATIO, DISTAL_LIMITS[1])
                    if new_prox == prox:
                        break
                else:
                    new_prox, new_dist = prox, min(dist + step, DISTAL_LIMITS[1])
                    if new_dist == dist:
                        break
                set_finger(new_prox, new_dist)
                if self._support is not None and self.support_contacts(
                        links=(proximal_link, distal_link)):
                    set_finger(prox, dist)  # the table: stop short of it
                    self.stopped_at_support.add(finger)
                    break
                if touching(distal_link):
                    lo, hi = 0.0, 1.0  # bisect between the free and the touching step
                    while (hi - lo) * step > tolerance:
                        mid = 0.5 * (lo + hi)
                        set_finger(prox + mid * (new_prox - prox), dist + mid * (new_dist - dist))
                        lo, hi = (lo, mid) if touching(distal_link) else (mid, hi)
                    set_finger(prox + hi * (new_prox - prox), dist + hi * (new_dist - dist))
                    result[finger] = min(self.object_contacts(0.0, [distal_link]),
                                         key=lambda c: c.distance)
                    break
                if not breakaway and touching(proximal_link):
                    set_finger(prox, dist)  # back to the free step, then only the distal moves
                    breakaway = True
                    continue
                prox, dist = new_prox, new_dist
        return result
