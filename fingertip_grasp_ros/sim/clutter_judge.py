"""Judging a grasp in clutter on the true meshes: did the hand take the object it was asked
for, and did it keep off the others?

The grasp is executed as :func:`~fingertip_grasp_ros.sim.execute.execute_grasp` executes it
(the hand placed at the planned pose and pre-shape, the fingers closed until contact, with the
table), but the fingers close on *every* object of the layout: a finger that meets a neighbour
stops there, as it would. Then, on the true meshes:

* *Stable*: all three fingertips touch the target (none of them on another object) and their
  contacts, with the target's true normals, are force closure.
* *Wrong object touched*: a link of the closed hand touches another object (within
  :data:`TOUCH_DISTANCE`).
* *Neighbour hit*: the hand is *in* another object, at the pre-shape or closed: pybullet finds
  a link penetrating its true mesh by more than :data:`HIT_DEPTH`.

Frames: everything in the table frame of the layout.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fingertip_grasp_ros.core.geometry.mesh import TriangleMesh
from fingertip_grasp_ros.core.hand.barrett import preshape_joints
from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
from fingertip_grasp_ros.sim.execute import Execution, TrueObject, execute_grasp

#: A link this near (m) another object touches it.
TOUCH_DISTANCE = 5e-4
#: A link deeper than this (m) in another object's mesh is in it.
HIT_DEPTH = 1e-3
#: The table of a layout: ``(normal, offset)``, table frame.
TABLE = (np.array([0.0, 0.0, 1.0]), 0.0)


@dataclass(frozen=True)
class ClutterExecution:
    """A grasp of one object of a layout, judged on the true meshes.

    Attributes
    ----------
    execution : Execution
        The closing on all the objects (its ``stable`` judged as if every contact were on the
        target).
    stable : bool
        Stable on the target (see the module docstring).
    touched : tuple of int
        The other objects (layout indices) a link of the closed hand touches.
    hit : tuple of int
        The other objects the hand is in, at the pre-shape or closed.
    hit_depth : float
        The deepest penetration (m) of the hand in another object (0 when none).
    fingertips_on_others : int
        Fingertip contacts on another object.
    """

    execution: Execution
    stable: bool
    touched: tuple
    hit: tuple
    hit_depth: float
    fingertips_on_others: int

    @property
    def wrong_object_touched(self) -> bool:
        return bool(self.touched)

    @property
    def neighbour_hit(self) -> bool:
        return bool(self.hit)

    def to_dict(self) -> dict:
        return {'stable': self.stable, 'reason': self.execution.reason,
                'quality': self.execution.quality, 'touched': list(self.touched),
                'hit': list(self.hit), 'hit_depth': self.hit_depth,
                'fingertips_on_others': self.fingertips_on_others,
                'hand_in_table': self.execution.hand_in_table}


def _union(meshes) -> TriangleMesh:
    vertices, triangles, count = [], [], 0
    for mesh in meshes:
        vertices.append(mesh.vertices)
        triangles.append(mesh.triangles + count)
        count += len(mesh.vertices)
    return TriangleMesh(np.vstack(vertices), np.vstack(triangles))


class ClutterJudge:
    """The true meshes of a layout, loaded for judging grasps of each object in turn.

    Parameters
    ----------
    meshes : sequence of TriangleMesh
        The layout's objects, table frame.
    """

    def __init__(self, meshes):
        import open3d as o3d
        self.meshes = list(meshes)
        self._closing = BarrettHand()  # closes on every object, and the table
        self._probe = BarrettHand()    # holds the other objects of the target asked for
        self._truths = {}
        self._distance = []
        for mesh in self.meshes:
            scene = o3d.t.geometry.RaycastingScene()
            scene.add_triangles(o3d.core.Tensor(mesh.vertices.astype(np.float32)),
                                o3d.core.Tensor(mesh.triangles.astype(np.uint32)))
            self._distance.append(scene)
        self._all = _union(self.meshes)

    def close(self) -> None:
        self._closing.close()
        self._probe.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _truth(self, index: int) -> TrueObject:
        if index not in self._truths:  # its normals and centre; the hand then gets them all
            self._truths[index] = TrueObject(self.meshes[index], self._closing, support=TABLE)
        return self._truths[index]

    def _nearest_object(self, points, among) -> np.ndarray:
        """Per point (n, 3), the layout index (one of ``among``) of the true mesh nearest
        to it."""
        import open3d as o3d
        query = o3d.core.Tensor(np.asarray(points, dtype=np.float32).reshape(-1, 3))
        distances = np.array([self._distance[k].compute_distance(query).numpy()
                              for k in among])
        return np.asarray(among)[np.argmin(distances, axis=0)]

    def judge(self, index: int, joint_positions, position, quat_xyzw, *,
              preshape_positions=None, close_step: float = 0.05,
              friction: float = 0.5) -> ClutterExecution:
        """Execute a grasp of object ``index`` (pose in the table frame) and judge it."""
        truth = self._truth(index)
        self._closing.load_object(self._all)
        execution = execute_grasp(truth, joint_positions, position, quat_xyzw,
                                  preshape_positions=preshape_positions,
                                  close_step=close_step, friction=friction)
        closed = self._closing.joint_positions()
        others = [k for k in range(len(self.meshes)) if k != index]
        touched, hit, depth = set(), set(), 0.0
        fingertips_on_others = 0
        if others:
            contacts = execution.contacts[np.all(np.isfinite(execution.contacts), axis=1)]
            if len(contacts):
                owners = self._nearest_object(contacts, range(len(self.meshes)))
                fingertips_on_others = int(np.sum(owners != index))
            self._probe.load_object(_union([self.meshes[k] for k in others]))
            self._probe.set_pose(position, quat_xyzw)
            opened = preshape_joints(joint_positions, 0.25, preshape_positions)
            for joints, judged_touch in ((opened, False), (closed, True)):
                self._probe.set_joint_positions(joints)
                near = self._probe.object_contacts(TOUCH_DISTANCE)
                if not near:
                    continue
                owners = self._nearest_object([c.position for c in near], others)
                for contact, owner in zip(near, owners):
                    if judged_touch or contact.distance < -HIT_DEPTH:
                        touched.add(int(owner))
                    if contact.distance < -HIT_DEPTH:
                        hit.add(int(owner))
                        depth = max(depth, -contact.distance)
        stable = execution.stable and fingertips_on_others == 0
        return ClutterExecution(execution, stable, tuple(sorted(touched)), tuple(sorted(hit)),
                                float(depth), fingertips_on_others)
