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
* :class:`FingerDrive`: how the fingers close and press. ``'independent'`` drives every flexion
  joint by its own position-controlled motor towards its closed limit, capped at the joint's
  effort (what the hold test did first). ``'torque_switch'`` drives each finger as the
  BH8-282's one motor and TorqueSwitch do: proximal and distal close together (distal =
  proximal / 3) until the proximal joint's torque passes the breakaway torque; then the
  proximal joint stays where it is (its worm drive is not backdrivable) and only the distal
  joint closes, pressing with at most its stall torque. With ``lock_when_stalled`` a stalled
  distal joint is held where it stopped too (the worm holds it with the motor off); a held
  joint resists up to ``locked_effort``. With ``non_backdrivable`` the worm drives are
  modelled as ratchets: a flexion joint's lower limit follows it as it closes, so no load can
  open it again, while the distal motor keeps pressing with its stall torque; the proximal
  joint, once it has let go, is held both ways.

Gravity, the hand's acceleration and external forces are applied by the caller through
:meth:`GraspScene.step`. Frames: everything in the object frame of the grasp (the palm pose is
given in it), which is the world frame of the scene.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull

from fingertip_grasp_ros.core.hand.bullet import pybullet
from fingertip_grasp_ros.core.hand.barrett import (
    DISTAL_LIMITS, DISTAL_RATIO, FINGERS, FINGERTIP_LINKS, JOINT_NAMES, PROXIMAL_LIMITS,
    coupled_joints, preshape_joints)
from fingertip_grasp_ros.core.geometry.mesh import TriangleMesh
from fingertip_grasp_ros.core.hand.urdf import default_urdf_path
from fingertip_grasp_ros.sim.convex_pieces import convex_decomposition

DRIVE_MODELS = ('independent', 'torque_switch')
#: Seconds the proximal joint's torque must stay above the breakaway torque for the
#: TorqueSwitch to let go.
_BREAKAWAY_SECONDS = 0.01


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


@dataclass(frozen=True)
class FingerDrive:
    """How the simulated fingers close and press (see the module docstring).

    Attributes
    ----------
    model : str
        ``'independent'`` or ``'torque_switch'``.
    proximal_effort, distal_effort : float, optional
        Stall torques (N m) of the flexion joints; None takes the URDF's efforts.
    spread_effort : float, optional
        What holds the spread at its planned angle (N m); None: 10 times the URDF's.
    breakaway_torque : float
        ``'torque_switch'``: proximal joint torque (N m) at which the TorqueSwitch lets go of
        the proximal link (GraspIt!'s Barrett model: 0.5 N m).
    locked_effort : float, optional
        ``'torque_switch'``: the torque (N m) a joint that the worm drive holds resists;
        None takes the URDF's effort.
    lock_when_stalled : bool
        ``'torque_switch'``: hold a stalled distal joint where it stopped.
    non_backdrivable : bool
        ``'torque_switch'``: no load opens a flexion joint (worm drives), see the module
        docstring.
    closing_speed : float
        rad/s of the proximal joints while they close (the distal at a third of it).
    """

    model: str = 'independent'
    proximal_effort: float | None = None
    distal_effort: float | None = None
    spread_effort: float | None = None
    breakaway_torque: float = 0.5
    locked_effort: float | None = None
    lock_when_stalled: bool = False
    non_backdrivable: bool = False
    closing_speed: float = 1.0

    def __post_init__(self):
        if self.model not in DRIVE_MODELS:
            raise ValueError(f'model must be one of {DRIVE_MODELS}, got {self.model!r}')
        for name in ('proximal_effort', 'distal_effort', 'spread_effort', 'locked_effort'):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise ValueError(f'{name} must be > 0, got {value}')
        if not self.breakaway_torque > 0:
            raise ValueError(f'breakaway_torque must be > 0, got {self.breakaway_torque}')


#: The BH8-282 closing in a fingertip grasp (docs/hold.md): the TorqueSwitch lets go of the
#: proximal link, the distal presses with its 1 N m stall torque (Barrett: 20 N at 5 cm), the
#: proximal with 2 N m until it lets go, and the worm drives do not backdrive.
BH8_282_DRIVE = FingerDrive(model='torque_switch', proximal_effort=2.0, distal_effort=1.0,
                            non_backdrivable=True)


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
        drive = self.drive
        if 'spread' in joint:
            return drive.spread_effort or 10 * self._efforts[joint]
        if 'proximal' in joint:
            return drive.proximal_effort or self._efforts[joint]
        return drive.distal_effort or self._efforts[joint]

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
                if (self._over_breakaway[k] * self.physics.time_step >= _BREAKAWAY_SECONDS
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
