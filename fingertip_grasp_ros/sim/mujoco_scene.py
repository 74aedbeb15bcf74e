"""A planned grasp in a MuJoCo physics world: the same hand, drive and object as
:class:`~fingertip_grasp_ros.sim.grasp_scene.GraspScene`, in the other engine.

:class:`MujocoGraspScene` has the methods the hold test and the disturbance protocol call on a
pybullet scene, so :func:`~fingertip_grasp_ros.sim.held.held_test` and
:func:`~fingertip_grasp_ros.sim.disturbance_protocol.disturbance_test` run unchanged on it
(``scene_type``). What is the same as in pybullet:

* the hand: our URDF (``urdf/barrett_hand.urdf``) compiled by MuJoCo's URDF import into an
  MJCF model (:func:`~fingertip_grasp_ros.sim.mujoco_hand.hand_spec`), palm fixed at the
  planned pose; its links do not collide with each other (pybullet's default);
* the drive: :class:`~fingertip_grasp_ros.sim.finger_drive.FingerDrive` (by default the
  BH8-282's TorqueSwitch, 2 / 1 N m stall torques, worm drives that do not backdrive),
  run by the same control update each step, with MuJoCo position actuators capped at the
  stall torques and the ratchets as moving joint limits;
* the object: the V-HACD convex pieces of the true mesh (the pybullet scene's), one mesh
  geom each, the same mass (hull volume at a density) and centre of mass, and an inertia of
  the pieces' bounding box (what bullet gives a compound of convex pieces).

What differs is MuJoCo's contact model and DexGraspBench's settings for it
(:class:`~fingertip_grasp_ros.sim.mujoco_hand.MujocoPhysics`): soft contacts, an elliptic
friction cone with mu 0.6 and 0.02 torsional friction, 4 ms steps; docs/hold.md compares.
Frames: the object frame of the grasp is the world, as in the pybullet scene.
"""
from __future__ import annotations

import numpy as np

from fingertip_grasp_ros.core.geometry.mesh import TriangleMesh
from fingertip_grasp_ros.core.hand.barrett import (
    DISTAL_LIMITS, DISTAL_RATIO, FINGERS, FINGERTIP_LINKS, JOINT_NAMES, PROXIMAL_LIMITS,
    coupled_joints, preshape_joints)
from fingertip_grasp_ros.sim.contact_physics import mass_properties
from fingertip_grasp_ros.sim.finger_drive import BREAKAWAY_SECONDS, FingerDrive
from fingertip_grasp_ros.sim.mujoco_hand import (
    HAND_URDF_EFFORTS, MujocoPhysics, build_grasp_model, require_mujoco)


class MujocoGraspScene:
    """A hand fixed at a planned grasp and a free object, in their own MuJoCo model.

    Parameters are those of :class:`~fingertip_grasp_ros.sim.grasp_scene.GraspScene`;
    ``physics`` is a :class:`MujocoPhysics` (a pybullet ``ContactPhysics`` is refused), and a
    ``table`` is not supported here (a ValueError).
    """

    def __init__(self, mesh: TriangleMesh, joint_positions, position, quat_xyzw, *,
                 preshape_positions=None, preshape_opening: float = 0.25,
                 density: float = 400.0, physics: MujocoPhysics | None = None,
                 drive: FingerDrive = FingerDrive(), supported: bool = True,
                 centre_of_mass=None, urdf_path: str | None = None, table=None):
        mujoco = require_mujoco()
        physics = physics or MujocoPhysics()
        if not isinstance(physics, MujocoPhysics):
            raise ValueError('a MuJoCo scene takes MujocoPhysics, not '
                             f'{type(physics).__name__}')
        if table is not None:
            raise ValueError('the MuJoCo scene has no table; judge tabletop grasps in pybullet')
        self._mujoco, self.physics, self.drive = mujoco, physics, drive
        self.mass, self.centre_of_mass = mass_properties(mesh, density)
        if centre_of_mass is not None:
            self.centre_of_mass = np.asarray(centre_of_mass, dtype=float)
        self.joint_positions_planned = np.asarray(joint_positions, dtype=float)
        self.model = build_grasp_model(mesh, position, quat_xyzw, self.mass,
                                       self.centre_of_mass, physics, drive,
                                       supported=supported, urdf_path=urdf_path)
        self.data = mujoco.MjData(self.model)
        model = self.model
        self._qpos = {n: model.jnt_qposadr[model.joint(n).id] for n in JOINT_NAMES}
        self._dof = {n: model.jnt_dofadr[model.joint(n).id] for n in JOINT_NAMES}
        self._joint = {n: model.joint(n).id for n in JOINT_NAMES}
        self._actuator = {n: model.actuator(n).id for n in JOINT_NAMES}
        self._object = model.body('object').id
        self._object_qpos = model.jnt_qposadr[model.joint('object_free').id]
        self._hand_bodies = {model.geom_bodyid[g] for g in range(model.ngeom)
                             if model.geom_bodyid[g] != self._object}
        self._supported = supported
        self.start = preshape_joints(joint_positions, preshape_opening, preshape_positions)
        for name, value in zip(JOINT_NAMES, self.start):
            self.data.qpos[self._qpos[name]] = value
            self.data.ctrl[self._actuator[name]] = value
        for name in JOINT_NAMES:
            self._set_effort(name, self.effort(name))
        mujoco.mj_forward(model, self.data)
        self.time = 0.0
        self._external_force = np.zeros(3)
        self._breakaway = [False, False, False]
        self._over_breakaway = [0, 0, 0]
        self._ratchet = {}
        self._closing = False

    # -- life cycle (nothing to free: the model is plain memory) ------------------------------
    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- efforts -----------------------------------------------------------------------------
    def effort(self, joint: str) -> float:
        """The stall torque (N m) the drive gives ``joint`` (as the pybullet scene)."""
        return self.drive.stall_torque(joint, HAND_URDF_EFFORTS[joint])

    def _set_effort(self, joint: str, effort: float) -> None:
        self.model.actuator_forcerange[self._actuator[joint]] = (-effort, effort)

    def _target(self, joint: str, value: float) -> None:
        self.data.ctrl[self._actuator[joint]] = value

    def _q(self, joint: str) -> float:
        return float(self.data.qpos[self._qpos[joint]])

    # -- closing -----------------------------------------------------------------------------
    def move_fingers(self, joint_positions, seconds: float) -> None:
        """Drive all joints to ``joint_positions`` (8,) along straight lines of position
        targets over ``seconds``, updated every 10 steps (DexGraspBench's 10 x 10 steps)."""
        joint_positions = np.asarray(joint_positions, dtype=float)
        start = self.joint_positions()
        updates = max(int(round(seconds / (10 * self.physics.time_step))), 1)
        for k in range(1, updates + 1):
            for name, value in zip(JOINT_NAMES, start + (joint_positions - start) * k / updates):
                self._target(name, value)
            self.step(seconds / updates)

    def start_closing(self) -> None:
        """Drive the fingers towards their closed limits (the spread holds its angle)."""
        closed = coupled_joints(self.start[0], np.full(3, PROXIMAL_LIMITS[1]))
        for name, value in zip(JOINT_NAMES, closed):
            if 'spread' in name:
                self._target(name, self._q(name))
            elif self.drive.model == 'independent':
                self._target(name, value)
        self._closing = True
        self._closing_from = {name: self._q(name) for name in JOINT_NAMES}
        self._closing_time = 0.0
        if self.drive.model == 'torque_switch':
            self._drive_torque_switch()

    def _hold_open(self, joint: str, angle: float, upper: float | None = None) -> None:
        """Ratchet: ``joint`` may not open below ``angle`` (nor close past ``upper``)."""
        last = self._ratchet.get(joint)
        if upper is None and last is not None and angle < last + 1e-3:
            return
        limit = DISTAL_LIMITS[1] if 'distal' in joint else PROXIMAL_LIMITS[1]
        self.model.jnt_range[self._joint[joint]] = (angle, limit if upper is None else upper)
        self._ratchet[joint] = angle

    def _drive_torque_switch(self) -> None:
        """One control update of the TorqueSwitch model, as the pybullet scene's."""
        speed, ratchet = self.drive.closing_speed, self.drive.non_backdrivable
        for k, finger in enumerate(FINGERS):
            proximal, distal = f'{finger}_proximal_joint', f'{finger}_distal_joint'
            q_p, q_d = self._q(proximal), self._q(distal)
            tau_p = float(self.data.actuator_force[self._actuator[proximal]])
            if ratchet:
                self._hold_open(distal, q_d - 2e-3)
                if not self._breakaway[k]:
                    self._hold_open(proximal, q_p - 2e-3)
            if not self._breakaway[k]:
                over = abs(tau_p) > self.drive.breakaway_torque
                self._over_breakaway[k] = self._over_breakaway[k] + 1 if over else 0
                if (self._over_breakaway[k] * self.physics.time_step >= BREAKAWAY_SECONDS
                        or q_p >= PROXIMAL_LIMITS[1] - 1e-3):
                    self._breakaway[k] = True
                    self._target(proximal, q_p)
                    self._set_effort(proximal, self.drive.locked_effort
                                     or HAND_URDF_EFFORTS[proximal])
                    if ratchet:
                        self._hold_open(proximal, q_p - 1e-3, q_p + 1e-3)
                else:
                    # the motor's target runs ahead at the closing speed (pybullet's velocity
                    # limit); the distal follows the coupling
                    lead = self._closing_from[proximal] + speed * self._closing_time
                    self._target(proximal, min(max(lead, q_p), PROXIMAL_LIMITS[1]))
                    self._target(distal, min(q_p * DISTAL_RATIO + speed * DISTAL_RATIO * 0.05,
                                             DISTAL_LIMITS[1]))
                    continue
            self._target(distal, DISTAL_LIMITS[1])

    # -- stepping ----------------------------------------------------------------------------
    def set_external_force(self, force) -> None:
        """A force (3,) N at the object's centre of mass from now on (zeros to stop)."""
        self._external_force = np.asarray(force, dtype=float)

    def step(self, seconds: float, gravity=None, on_step=None) -> bool:
        """Simulate ``seconds``; ``gravity(t)`` -> (3,) m/s^2 and ``on_step(t)`` as in
        :meth:`GraspScene.step`. Returns whether ``on_step`` stopped it."""
        mujoco, model, data = self._mujoco, self.model, self.data
        dt = self.physics.time_step
        for k in range(int(round(seconds / dt))):
            if gravity is not None:
                model.opt.gravity[:] = gravity(k * dt)
            if self._closing and self.drive.model == 'torque_switch':
                self._drive_torque_switch()
            data.xfrc_applied[self._object, :3] = self._external_force
            mujoco.mj_step(model, data)
            self.time += dt
            if self._closing:
                self._closing_time += dt
            if on_step is not None and on_step((k + 1) * dt):
                return True
        return False

    def links_on_table(self) -> set[str]:
        return set()

    def release_support(self) -> None:
        """Switch off the weld that holds the object."""
        if self._supported:
            self.data.eq_active[0] = 0
            self._supported = False

    # -- reading the state -------------------------------------------------------------------
    def object_pose(self):
        """``(position (3,), quat_xyzw (4,))`` of the object frame in the world."""
        q = self.data.qpos[self._object_qpos:self._object_qpos + 7]
        return np.array(q[:3]), np.array([q[4], q[5], q[6], q[3]])

    def touching_links(self) -> set[str]:
        """Names of the hand links in contact with the object."""
        model, names = self.model, set()
        for contact in self.data.contact[:self.data.ncon]:
            bodies = {model.geom_bodyid[contact.geom1], model.geom_bodyid[contact.geom2]}
            if self._object in bodies and contact.dist <= 1e-4:
                bodies.discard(self._object)
                names.update(model.body(b).name or 'palm_link' for b in bodies)
        return {'palm_link' if n == 'world' else n for n in names}

    def fingertips_touching(self) -> int:
        return len(self.touching_links() & set(FINGERTIP_LINKS))

    def joint_positions(self) -> np.ndarray:
        """The hand's joints now, (8,) in JOINT_NAMES order."""
        return np.array([self._q(name) for name in JOINT_NAMES])

    @property
    def breakaway(self) -> tuple:
        return tuple(self._breakaway)
