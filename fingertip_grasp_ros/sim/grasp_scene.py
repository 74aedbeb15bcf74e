"""A planned grasp in a pybullet physics world: the scene the hold test and the disturbance test
share.

The hand (our BH8-282 URDF) is fixed at the planned palm pose with the planned pre-shape; the
object is a free rigid body made of the V-HACD convex pieces of the true mesh
(:func:`convex_decomposition`, cached per mesh), its mass from the convex hull's volume at a
density (the meshes carry no mass) and its centre of mass at the solid mesh's centroid (or the
hull's, for a mesh that does not enclose a volume). Optionally the object rests on a support
(a fixed constraint, released later) while the fingers close, so the first finger to arrive
does not push it away.

Two things decide what the physics says and are parameters here rather than constants:

* :class:`ContactPhysics`: the contact and solver settings (friction, torsional friction, time
  step, solver iterations, contact stiffness).
* :class:`~fingertip_grasp_ros.sim.finger_drive.FingerDrive`: how the fingers close and press
  (one motor and TorqueSwitch a finger, worm drives; see that module).

Gravity, the hand's acceleration and external forces are applied by the caller through
:meth:`GraspScene.step`. Frames: everything in the object frame of the grasp (the palm pose is
given in it), which is the world frame of the scene.
"""
from __future__ import annotations

import numpy as np

from fingertip_grasp_ros.core.hand.bullet import pybullet
from fingertip_grasp_ros.core.hand.barrett import (
    DISTAL_LIMITS, DISTAL_RATIO, FINGERS, FINGERTIP_LINKS, JOINT_NAMES, PROXIMAL_LIMITS,
    coupled_joints, preshape_joints)
from fingertip_grasp_ros.core.geometry.mesh import TriangleMesh
from fingertip_grasp_ros.core.hand.urdf import default_urdf_path
from fingertip_grasp_ros.sim.contact_physics import ContactPhysics, mass_properties
from fingertip_grasp_ros.sim.convex_pieces import convex_decomposition
from fingertip_grasp_ros.sim.finger_drive import BREAKAWAY_SECONDS, FingerDrive


class GraspScene:
    """A hand fixed at a planned grasp and a free object, in their own pybullet client.

    Parameters
    ----------
    mesh : TriangleMesh
        The true object, object frame (the frame of the grasp pose).
    joint_positions : array-like, shape (8,)
        The planned joints, JOINT_NAMES order.
    position, quat_xyzw : array-like, shapes (3,) and (4,)
        The planned palm pose in the object frame.
    preshape_positions : array-like, shape (8,), optional
        The pre-shape the fingers close from; without it, the planned joints with every
        finger opened by ``preshape_opening`` radians.
    density : float
        kg/m^3 over the convex hull's volume.
    physics : ContactPhysics
    drive : FingerDrive
    supported : bool
        Hold the object with a fixed constraint (up to 200 N) until :meth:`release_support`.
    table : (ndarray (3,), float), optional
        A table ``(normal, offset)`` (``normal . x + offset = 0``, normal up, object frame):
        a static slab the object rests on (under gravity) until :meth:`release_support`
        takes it away, as a hand lifting the object off it would. It replaces ``supported``.
    centre_of_mass : array-like, shape (3,), optional
        Object frame; default: :func:`mass_properties`'.
    urdf_path : str, optional

    Use as a context manager, or call :meth:`close`.
    """

    def __init__(self, mesh: TriangleMesh, joint_positions, position, quat_xyzw, *,
                 preshape_positions=None, preshape_opening: float = 0.25,
                 density: float = 400.0, physics: ContactPhysics = ContactPhysics(),
                 drive: FingerDrive = FingerDrive(), supported: bool = True,
                 centre_of_mass=None, urdf_path: str | None = None, table=None):
        position = np.asarray(position, dtype=float)
        quat = np.asarray(quat_xyzw, dtype=float) / np.linalg.norm(quat_xyzw)
        self.physics, self.drive = physics, drive
        self.mass, self.centre_of_mass = mass_properties(mesh, density)
        if centre_of_mass is not None:
            self.centre_of_mass = np.asarray(centre_of_mass, dtype=float)
        self.joint_positions_planned = np.asarray(joint_positions, dtype=float)
        pieces = convex_decomposition(mesh)
        self.client = client = pybullet.connect(pybullet.DIRECT)
        self.time = 0.0
        self._external_force = np.zeros(3)
        try:
            pybullet.setTimeStep(physics.time_step, physicsClientId=client)
            pybullet.setPhysicsEngineParameter(numSolverIterations=physics.solver_iterations,
                                               physicsClientId=client)
            pybullet.setGravity(0, 0, 0, physicsClientId=client)
            # The palm is fixed in the world; lifting and shaking it is the same, for a hand
            # that only translates, as adding minus its acceleration to the gravity the object
            # feels.
            self.hand = pybullet.loadURDF(urdf_path or default_urdf_path(), position, quat,
                                          useFixedBase=True, physicsClientId=client)
            shape = pybullet.createCollisionShape(pybullet.GEOM_MESH, fileName=pieces,
                                                  physicsClientId=client)
            self.body = pybullet.createMultiBody(
                self.mass, shape, baseInertialFramePosition=self.centre_of_mass.tolist(),
                physicsClientId=client)
            self._support = self._table = None
            if table is not None:
                self._table = self._make_table(*table)
            elif supported:
                self._support = pybullet.createConstraint(
                    self.body, -1, -1, -1, pybullet.JOINT_FIXED, [0, 0, 0], [0, 0, 0],
                    self.centre_of_mass.tolist(), physicsClientId=client)
                pybullet.changeConstraint(self._support, maxForce=200, physicsClientId=client)
            self._joint_index, self._efforts, self._link_name = {}, {}, {-1: 'palm_link'}
            for j in range(pybullet.getNumJoints(self.hand, physicsClientId=client)):
                info = pybullet.getJointInfo(self.hand, j, physicsClientId=client)
                self._joint_index[info[1].decode()] = j
                self._efforts[info[1].decode()] = float(info[10])
                self._link_name[j] = info[12].decode()
            for link in range(-1, pybullet.getNumJoints(self.hand, physicsClientId=client)):
                pybullet.changeDynamics(self.hand, link, lateralFriction=1.0,
                                        physicsClientId=client)
            extra = {}
            if physics.contact_stiffness is not None:
                extra = dict(contactStiffness=physics.contact_stiffness,
                             contactDamping=physics.contact_damping)
            pybullet.changeDynamics(self.body, -1, lateralFriction=physics.friction,
                                    spinningFriction=physics.spinning_friction,
                                    rollingFriction=physics.rolling_friction,
                                    restitution=physics.restitution, physicsClientId=client,
                                    **extra)
            self.start = preshape_joints(joint_positions, preshape_opening, preshape_positions)
            for name, value in zip(JOINT_NAMES, self.start):
                pybullet.resetJointState(self.hand, self._joint_index[name], float(value),
                                         physicsClientId=client)
            self._fingers = [self._finger_joints(f) for f in FINGERS]
            self._breakaway = [False, False, False]
            self._stalled_steps = [0, 0, 0]
            self._over_breakaway = [0, 0, 0]
            self._locked_distal = [False, False, False]
            self._ratchet = {}  # joint index -> the lower limit it was last given
            self._closing = False
        except BaseException:
            pybullet.disconnect(physicsClientId=client)
            raise

    # -- life cycle --------------------------------------------------------------------------
    def close(self) -> None:
        if self.client is not None:
            pybullet.disconnect(physicsClientId=self.client)
            self.client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- efforts -----------------------------------------------------------------------------
    def effort(self, joint: str) -> float:
        """The stall torque (N m) the drive gives ``joint``."""
        return self.drive.stall_torque(joint, self._efforts[joint])

    def _locked_effort(self, joint: str) -> float:
        return self.drive.locked_effort or self._efforts[joint]

    def _finger_joints(self, finger: str):
        return (self._joint_index[f'{finger}_proximal_joint'],
                self._joint_index[f'{finger}_distal_joint'],
                f'{finger}_proximal_joint', f'{finger}_distal_joint')

    def _motor(self, index: int, target: float, force: float, velocity: float) -> None:
        pybullet.setJointMotorControl2(self.hand, index, pybullet.POSITION_CONTROL,
                                       targetPosition=float(target), force=float(force),
                                       maxVelocity=float(velocity), physicsClientId=self.client)

    # -- closing -----------------------------------------------------------------------------
    joint_names = tuple(JOINT_NAMES)

    def command_joints(self, joint_positions) -> None:
        """Position commands (8,) to every joint, each capped at the drive's stall torque, as
        a hand controller sends them; with a non-backdrivable drive the flexion joints keep
        their ratchets (no load opens them). They hold until the next command."""
        for name, value in zip(JOINT_NAMES, np.asarray(joint_positions, dtype=float)):
            index = self._joint_index[name]
            if self.drive.non_backdrivable and 'spread' not in name:
                angle = pybullet.getJointState(self.hand, index,
                                               physicsClientId=self.client)[0]
                self._hold_open(index, angle - 2e-3)
            self._motor(index, value, self.effort(name), 10.0)

    def move_fingers(self, joint_positions, seconds: float) -> None:
        """Drive all joints from where they are to ``joint_positions`` (8,) along straight
        lines of position targets over ``seconds`` (capped at the drive's stall torques), as
        a robot executes a pre-shape to grasp motion."""
        joint_positions = np.asarray(joint_positions, dtype=float)
        start = self.joint_positions()
        updates = max(int(round(seconds / (10 * self.physics.time_step))), 1)
        for k in range(1, updates + 1):
            targets = start + (joint_positions - start) * k / updates
            for name, value in zip(JOINT_NAMES, targets):
                self._motor(self._joint_index[name], value, self.effort(name), 10.0)
            self.step(seconds / updates)

    def start_closing(self) -> None:
        """Drive the fingers towards their closed limits (the spread holds its planned
        angle); :meth:`step` then runs the drive."""
        closed = coupled_joints(self.start[0], np.full(3, PROXIMAL_LIMITS[1]))
        speed = self.drive.closing_speed
        for name, value in zip(JOINT_NAMES, closed):
            index = self._joint_index[name]
            if 'spread' in name:
                self._motor(index, value, self.effort(name), speed)
            elif self.drive.model == 'independent':
                self._motor(index, value, self.effort(name), speed)
        self._closing = True
        if self.drive.model == 'torque_switch':
            self._drive_torque_switch()

    def _hold_open(self, joint: int, angle: float, upper: float | None = None) -> None:
        """Ratchet: ``joint`` may not open below ``angle`` (nor close past ``upper``)."""
        last = self._ratchet.get(joint)
        if upper is None and last is not None and angle < last + 1e-3:
            return
        limits = dict(jointLowerLimit=angle, jointUpperLimit=upper if upper is not None else
                      (DISTAL_LIMITS[1] if joint in [f[1] for f in self._fingers]
                       else PROXIMAL_LIMITS[1]))
        pybullet.changeDynamics(self.hand, joint, physicsClientId=self.client, **limits)
        self._ratchet[joint] = angle

    def _drive_torque_switch(self) -> None:
        """One control update of the TorqueSwitch model (see the module docstring)."""
        speed = self.drive.closing_speed
        ratchet = self.drive.non_backdrivable
        for k, (proximal, distal, p_name, d_name) in enumerate(self._fingers):
            q_p, _, _, tau_p = pybullet.getJointState(self.hand, proximal,
                                                      physicsClientId=self.client)
            q_d, v_d, _, tau_d = pybullet.getJointState(self.hand, distal,
                                                        physicsClientId=self.client)
            if ratchet:
                self._hold_open(distal, q_d - 2e-3)
                if not self._breakaway[k]:
                    self._hold_open(proximal, q_p - 2e-3)
            if not self._breakaway[k]:
                # the clutch slips under a sustained load, not under the one-step torque a
                # position-controlled motor spends to reach its speed (0.1 N m at 240 Hz, but
                # 0.8 N m at 2 kHz)
                over = abs(tau_p) > self.drive.breakaway_torque
                self._over_breakaway[k] = self._over_breakaway[k] + 1 if over else 0
                if (self._over_breakaway[k] * self.physics.time_step >= BREAKAWAY_SECONDS
                        or q_p >= PROXIMAL_LIMITS[1] - 1e-3):
                    self._breakaway[k] = True
                    self._motor(proximal, q_p, self._locked_effort(p_name), speed)
                    if ratchet:
                        self._hold_open(proximal, q_p - 1e-3, q_p + 1e-3)
                else:
                    self._motor(proximal, PROXIMAL_LIMITS[1], self.effort(p_name), speed)
                    # the distal follows the coupling; its motor may not push harder than
                    # its own stall torque
                    target = min(q_p * DISTAL_RATIO + speed * DISTAL_RATIO * 0.05,
                                 DISTAL_LIMITS[1])
                    self._motor(distal, target, self.effort(d_name), speed)
                    continue
            if self._locked_distal[k]:
                continue
            self._motor(distal, DISTAL_LIMITS[1], self.effort(d_name), speed * DISTAL_RATIO * 3)
            if self.drive.lock_when_stalled:
                stalled = abs(v_d) < 1e-3 and abs(tau_d) >= 0.95 * self.effort(d_name)
                self._stalled_steps[k] = self._stalled_steps[k] + 1 if stalled else 0
                if self._stalled_steps[k] * self.physics.time_step >= 0.05:
                    self._locked_distal[k] = True
                    self._motor(distal, q_d, self._locked_effort(d_name), speed)

    # -- stepping ----------------------------------------------------------------------------
    def set_external_force(self, force) -> None:
        """A force (3,) in newtons applied at the object's centre of mass on every step from
        now on (zeros to stop)."""
        self._external_force = np.asarray(force, dtype=float)

    def step(self, seconds: float, gravity=None, on_step=None) -> bool:
        """Simulate ``seconds``.

        Parameters
        ----------
        gravity : callable, optional
            ``gravity(t)`` -> (3,) m/s^2 the object and the hand feel at ``t`` seconds into
            this call; None leaves gravity as it is.
        on_step : callable, optional
            Called after every step with the seconds into this call; returning True stops
            the call early.

        Returns
        -------
        bool
            Whether ``on_step`` stopped it.
        """
        dt = self.physics.time_step
        for k in range(int(round(seconds / dt))):
            if gravity is not None:
                pybullet.setGravity(*gravity(k * dt), physicsClientId=self.client)
            if self._closing and self.drive.model == 'torque_switch':
                self._drive_torque_switch()
            if np.any(self._external_force):
                pybullet.applyExternalForce(self.body, -1, self._external_force.tolist(),
                                            self._com_world().tolist(), pybullet.WORLD_FRAME,
                                            physicsClientId=self.client)
            pybullet.stepSimulation(physicsClientId=self.client)
            self.time += dt
            if on_step is not None and on_step((k + 1) * dt):
                return True
        return False

    def _make_table(self, normal, offset: float) -> int:
        """A static 2 m slab whose top face is the plane ``normal . x + offset = 0``."""
        from scipy.spatial.transform import Rotation
        normal = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
        turn, _ = Rotation.align_vectors([normal], [[0.0, 0.0, 1.0]])
        shape = pybullet.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[1.0, 1.0, 0.02],
                                              physicsClientId=self.client)
        body = pybullet.createMultiBody(0, shape, basePosition=(-offset * normal
                                                                - 0.02 * normal).tolist(),
                                        baseOrientation=turn.as_quat().tolist(),
                                        physicsClientId=self.client)
        pybullet.changeDynamics(body, -1, lateralFriction=0.5, physicsClientId=self.client)
        return body

    @property
    def on_table(self) -> bool:
        """Whether a table still stands under the object."""
        return self._table is not None

    def links_on_table(self) -> set[str]:
        """Names of the hand links touching the table (none without one)."""
        if self._table is None:
            return set()
        return {self._link_name[c[3]] for c in pybullet.getContactPoints(
            self.hand, self._table, physicsClientId=self.client)}

    def release_support(self) -> None:
        """Take the support (the constraint, or the table) away from the object."""
        if self._support is not None:
            pybullet.removeConstraint(self._support, physicsClientId=self.client)
            self._support = None
        if self._table is not None:
            pybullet.removeBody(self._table, physicsClientId=self.client)
            self._table = None

    # -- reading the state -------------------------------------------------------------------
    def object_pose(self):
        """``(position (3,), quat_xyzw (4,))`` of the object frame in the world (the palm never
        moves, so this is relative to the palm)."""
        position, quat = pybullet.getBasePositionAndOrientation(self.body,
                                                                physicsClientId=self.client)
        # pybullet reports the inertial frame; the object frame is at -centre_of_mass in it
        rotation = np.array(pybullet.getMatrixFromQuaternion(quat)).reshape(3, 3)
        return np.array(position) - rotation @ self.centre_of_mass, np.array(quat)

    def _com_world(self) -> np.ndarray:
        return np.array(pybullet.getBasePositionAndOrientation(
            self.body, physicsClientId=self.client)[0])

    def touching_links(self) -> set[str]:
        """Names of the hand links in contact with the object."""
        return {self._link_name[c[3]] for c in
                pybullet.getContactPoints(self.hand, self.body, physicsClientId=self.client)}

    def fingertips_touching(self) -> int:
        return len(self.touching_links() & set(FINGERTIP_LINKS))

    def contact_forces(self) -> dict:
        """Total normal force (N) on the object per touching hand link."""
        forces = {}
        for c in pybullet.getContactPoints(self.hand, self.body, physicsClientId=self.client):
            name = self._link_name[c[3]]
            forces[name] = forces.get(name, 0.0) + float(c[9])
        return forces

    def joint_positions(self) -> np.ndarray:
        """The hand's joints now, (8,) in JOINT_NAMES order."""
        return np.array([pybullet.getJointState(self.hand, self._joint_index[name],
                                                physicsClientId=self.client)[0]
                         for name in JOINT_NAMES])

    def joint_torques(self) -> np.ndarray:
        """The motor torques applied in the last step, (8,) in JOINT_NAMES order."""
        return np.array([pybullet.getJointState(self.hand, self._joint_index[name],
                                                physicsClientId=self.client)[3]
                         for name in JOINT_NAMES])

    @property
    def breakaway(self) -> tuple:
        """``'torque_switch'``: per finger, whether its proximal joint has let go."""
        return tuple(self._breakaway)
