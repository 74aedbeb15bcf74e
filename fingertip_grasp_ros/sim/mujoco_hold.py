"""The hold test and DexGraspBench's disturbance protocol in MuJoCo.

The same procedures as in pybullet (:func:`~fingertip_grasp_ros.sim.held.held_test`: close,
release, gravity, lift, shake; :func:`~fingertip_grasp_ros.sim.disturbance_protocol.
disturbance_test`: pre-grasp, grasp, squeeze, then 10 N per kg for 2 s along each of +-x, +-y,
+-z, held when moved < 5 cm and turned < 15 degrees), run on
:class:`~fingertip_grasp_ros.sim.mujoco_scene.MujocoGraspScene`: the same hand, drive and
convex pieces, MuJoCo's contacts with DexGraspBench's settings
(:class:`~fingertip_grasp_ros.sim.mujoco_hand.MujocoPhysics`).
"""
from __future__ import annotations

from fingertip_grasp_ros.sim.disturbance_protocol import DisturbanceVerdict, disturbance_test
from fingertip_grasp_ros.sim.held import HeldResult, held_test
from fingertip_grasp_ros.sim.mujoco_hand import MujocoPhysics, require_mujoco
from fingertip_grasp_ros.sim.mujoco_scene import MujocoGraspScene

__all__ = ['MujocoPhysics', 'mujoco_disturbance_test', 'mujoco_held_test', 'require_mujoco']


def mujoco_held_test(mesh, joint_positions, position, quat_xyzw, *,
                     physics: MujocoPhysics | None = None, **options) -> HeldResult:
    """:func:`~fingertip_grasp_ros.sim.held.held_test` in MuJoCo (same options; no
    ``table``)."""
    return held_test(mesh, joint_positions, position, quat_xyzw,
                     physics=physics or MujocoPhysics(), scene_type=MujocoGraspScene,
                     **options)


def mujoco_disturbance_test(mesh, joint_positions, position, quat_xyzw, *,
                            physics: MujocoPhysics | None = None,
                            **options) -> DisturbanceVerdict:
    """:func:`~fingertip_grasp_ros.sim.disturbance_protocol.disturbance_test` in MuJoCo (same
    options)."""
    return disturbance_test(mesh, joint_positions, position, quat_xyzw,
                            physics=physics or MujocoPhysics(), scene_type=MujocoGraspScene,
                            **options)
