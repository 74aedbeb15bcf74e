"""The hand's URDF: where it is, and its joints, links and collision primitives in numpy.

The package installs ``urdf/barrett_hand.urdf`` as data next to its Python modules' install
prefix (``<prefix>/share/fingertip_grasp_ros/urdf``, for pip and colcon installs alike), and a
source checkout has it at the top of the tree; :func:`default_urdf_path` finds it from this
module's location, with no ROS package index.

:class:`UrdfModel` reads what the numpy kinematics (pad kinematics, markers of the hand at a
grasp) and the physics tests need, so none of them has to ask pybullet.
"""
from __future__ import annotations

import os
import sys
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.geometry.rigid import rotvec_matrix

PACKAGE = 'fingertip_grasp_ros'
URDF_NAME = 'barrett_hand.urdf'


def rpy_rotation(rpy) -> np.ndarray:
    """Rotation matrix (3, 3) of a URDF ``rpy`` (3,): fixed-axis roll about x, then pitch about
    y, then yaw about z (scipy's extrinsic 'xyz')."""
    return Rotation.from_euler('xyz', np.asarray(rpy, dtype=float)).as_matrix()


def default_urdf_path() -> str:
    """``barrett_hand.urdf`` of this package: in the source tree, or in the ``share`` folder
    of the prefix the package is installed in.

    Raises
    ------
    FileNotFoundError
        Naming the places looked in.
    """
    package_dir = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    candidates = [os.path.join(package_dir, '..', 'urdf')]
    # <prefix>/lib/pythonX.Y/site-packages/fingertip_grasp_ros -> <prefix>
    prefix = os.path.normpath(os.path.join(package_dir, '..', '..', '..', '..'))
    for root in (prefix, sys.prefix):
        candidates.append(os.path.join(root, 'share', PACKAGE, 'urdf'))
    for folder in candidates:
        path = os.path.normpath(os.path.join(folder, URDF_NAME))
        if os.path.isfile(path):
            return path
    raise FileNotFoundError(f'{URDF_NAME} not found in ' + ', '.join(
        os.path.normpath(folder) for folder in candidates))


def parse_floats(text: str | None, default) -> np.ndarray:
    """The numbers of a URDF attribute (``"0 0.1 0"``), or ``default`` when it is absent."""
    return np.array([float(v) for v in text.split()]) if text else np.asarray(default, float)


def origin_transform(element) -> np.ndarray:
    """The (4, 4) transform of an element's ``<origin xyz rpy>`` (identity when absent)."""
    origin = None if element is None else element.find('origin')
    transform = np.eye(4)
    if origin is not None:
        transform[:3, :3] = rpy_rotation(parse_floats(origin.get('rpy'), (0, 0, 0)))
        transform[:3, 3] = parse_floats(origin.get('xyz'), (0, 0, 0))
    return transform


@dataclass(frozen=True)
class UrdfJoint:
    """One joint: its parent-to-joint transform (4, 4), unit axis (3,) (zeros when fixed),
    limits (radians) and effort (N·m)."""

    name: str
    kind: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray
    lower: float
    upper: float
    effort: float


@dataclass(frozen=True)
class CollisionShape:
    """A collision primitive of a link, in the link's frame.

    ``kind`` is 'box' (``dimensions`` are the full extents (3,)), 'cylinder' (length, radius)
    or 'sphere' (radius,); ``origin`` is its (4, 4) pose in the link frame (a cylinder's axis
    is its z)."""

    link: str
    kind: str
    dimensions: np.ndarray
    origin: np.ndarray


class UrdfModel:
    """Joints, links and collision primitives of a URDF, with forward kinematics in numpy.

    Parameters
    ----------
    path : str, optional
        Defaults to :func:`default_urdf_path`.
    """

    def __init__(self, path: str | None = None):
        self.path = path or default_urdf_path()
        root = ElementTree.parse(self.path).getroot()
        self.joints = {}
        for joint in root.iter('joint'):
            limit = joint.find('limit')
            axis = joint.find('axis')
            kind = joint.get('type')
            direction = (np.zeros(3) if kind == 'fixed' else
                         parse_floats(None if axis is None else axis.get('xyz'), (1, 0, 0)))
            if np.linalg.norm(direction) > 0:
                direction = direction / np.linalg.norm(direction)
            self.joints[joint.get('name')] = UrdfJoint(
                joint.get('name'), kind, joint.find('parent').get('link'),
                joint.find('child').get('link'), origin_transform(joint), direction,
                float(limit.get('lower', 0)) if limit is not None else 0.0,
                float(limit.get('upper', 0)) if limit is not None else 0.0,
                float(limit.get('effort', 0)) if limit is not None else 0.0)
        self.links = [link.get('name') for link in root.iter('link')]
        self.shapes = []
        for link in root.iter('link'):
            for collision in link.findall('collision'):
                geometry = collision.find('geometry')
                for kind in ('box', 'cylinder', 'sphere'):
                    shape = geometry.find(kind)
                    if shape is None:
                        continue
                    dimensions = {'box': lambda s: parse_floats(s.get('size'), (0, 0, 0)),
                                  'cylinder': lambda s: np.array([float(s.get('length')),
                                                                  float(s.get('radius'))]),
                                  'sphere': lambda s: np.array([float(s.get('radius'))])
                                  }[kind](shape)
                    self.shapes.append(CollisionShape(link.get('name'), kind, dimensions,
                                                      origin_transform(collision)))
        children = {joint.child for joint in self.joints.values()}
        roots = [link for link in self.links if link not in children]
        if len(roots) != 1:
            raise ValueError(f'{self.path}: expected one root link, found {roots}')
        self.root = roots[0]
        self._joint_of_child = {joint.child: joint for joint in self.joints.values()}

    def chain(self, link: str) -> list[UrdfJoint]:
        """The joints from the root to ``link``, root first."""
        joints = []
        while link != self.root:
            joint = self._joint_of_child[link]
            joints.append(joint)
            link = joint.parent
        return joints[::-1]

    def link_frames(self, joint_positions: dict) -> dict:
        """Every link's (4, 4) pose in the root link's frame for joint values by name
        (radians; joints not given are at 0)."""
        frames = {self.root: np.eye(4)}
        pending = list(self.joints.values())
        while pending:
            waiting = []
            for joint in pending:
                if joint.parent not in frames:
                    waiting.append(joint)
                    continue
                turn = np.eye(4)
                angle = float(joint_positions.get(joint.name, 0.0))
                if joint.kind != 'fixed' and angle:
                    turn[:3, :3] = rotvec_matrix(angle * joint.axis)
                frames[joint.child] = frames[joint.parent] @ joint.origin @ turn
            if len(waiting) == len(pending):
                raise ValueError(f'{self.path}: joints not connected to the root: '
                                 + ', '.join(j.name for j in waiting))
            pending = waiting
        return frames

    def posed_shapes(self, joint_positions: dict, position, quat_xyzw) -> list:
        """The collision primitives with the root link at ``position`` (3,) and ``quat_xyzw``
        (4,) and the joints at ``joint_positions`` (by name, radians).

        Returns
        -------
        list of (link, kind, dimensions, position (3,), quat_xyzw (4,))
            As :class:`CollisionShape`, posed in the frame ``position`` is given in.
        """
        base = np.eye(4)
        base[:3, :3] = Rotation.from_quat(np.asarray(quat_xyzw, dtype=float)).as_matrix()
        base[:3, 3] = np.asarray(position, dtype=float)
        frames = self.link_frames(joint_positions)
        posed = []
        for shape in self.shapes:
            pose = base @ frames[shape.link] @ shape.origin
            posed.append((shape.link, shape.kind, shape.dimensions, pose[:3, 3],
                          Rotation.from_matrix(pose[:3, :3]).as_quat()))
        return posed
