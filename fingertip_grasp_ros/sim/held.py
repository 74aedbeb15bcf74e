"""Does the grasp hold the object? A physics test in pybullet, stricter than force closure.

The planned grasp is replayed with dynamics (:class:`~fingertip_grasp_ros.sim.grasp_scene.
GraspScene`): the object, a free rigid body, rests on a support while the hand, fixed at the
planned pose with the planned pre-shape, closes its fingers under position control capped at
their stall torques (:class:`~fingertip_grasp_ros.sim.finger_drive.FingerDrive`), so they stall
on the object and press with at most that torque. Then the support goes, gravity comes on,
the hand lifts the object by ``lift`` metres, and shakes it along x, y and z in turn
(sinusoids with a peak acceleration of ``shake_g`` g). The hand itself stays put: for a hand
that only translates, its acceleration a is the same to the object as gravity g - a, which is
what the test applies (and it spares the solver a driven floating base). The object is *held*
when it has moved less than ``drift_tolerance`` metres relative to the palm from where it
settled after the release to the end, and still touches the hand.

The verdict names the phase that failed: ``close`` (fewer than three fingertips touch),
``release`` (the support goes, no gravity yet), ``gravity``, ``lift``, ``shake x``,
``shake y``, ``shake z`` or ``end`` (the last rest): the first in which the object was more
than ``drift_tolerance`` from where it settled or touched the hand nowhere. Each phase's
record says how far the object had moved and turned at its end.

The mass comes from the convex hull's volume at ``density`` (a stand-in: the meshes carry no
mass). The friction between hand and object is the planner's mu.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fingertip_grasp_ros.core.geometry.mesh import TriangleMesh
from fingertip_grasp_ros.core.grasp.disturbance import GRAVITY
from fingertip_grasp_ros.sim.contact_physics import ContactPhysics, turned_degrees
from fingertip_grasp_ros.sim.finger_drive import BH8_282_DRIVE, FingerDrive
from fingertip_grasp_ros.sim.grasp_scene import GraspScene

#: The phases of the test, in order (on a table, a hand in the table fails in phase 'table',
#: between 'close' and 'release').
PHASES = ('close', 'release', 'gravity', 'lift', 'shake x', 'shake y', 'shake z', 'end')
#: Steps between checks of the object's drift and contacts.
_CHECK_EVERY = 4
#: Seconds a played trajectory's last point is held before the support goes (the fingers
#: settle on the object, as in the drive's own 1 s closing).
TRAJECTORY_SETTLE = 0.5


@dataclass(frozen=True)
class PhaseRecord:
    """The object at the end of one phase of the test.

    Attributes
    ----------
    name : str
        One of :data:`PHASES`.
    drift : float
        Metres from where the object settled after the release (for ``close`` and
        ``release``: from where it was when the fingers had closed).
    rotation : float
        Degrees it turned, from the same reference.
    max_drift : float
        The largest drift during the phase.
    fingertips : int
        Fingertips (distal links) touching it.
    """

    name: str
    drift: float
    rotation: float
    max_drift: float
    fingertips: int

    def to_dict(self) -> dict:
        return {'name': self.name, 'drift': self.drift, 'rotation': self.rotation,
                'max_drift': self.max_drift, 'fingertips': self.fingertips}


@dataclass(frozen=True)
class HeldResult:
    """The physics test's verdict.

    Attributes
    ----------
    held : bool
    reason : str
        Why not ('' when held).
    drift : float
        How far (m) the object moved relative to the palm from where it settled after the
        release to the end (NaN when fewer than three fingertips touched after closing).
    mass : float
        The object's mass in the test, kg.
    phase : str
        The phase that failed (see the module docstring); '' when held.
    failure_drift, failure_rotation : float
        Metres and degrees the object had moved and turned from where it settled when the
        failure was seen (NaN when held or failed on closing).
    rotation : float
        Degrees the object turned from where it settled to the end.
    phases : tuple of PhaseRecord
        The phases run, in order.
    """

    held: bool
    reason: str
    drift: float
    mass: float
    phase: str = ''
    failure_drift: float = float('nan')
    failure_rotation: float = float('nan')
    rotation: float = float('nan')
    phases: tuple = field(default=())


def held_test(mesh: TriangleMesh, joint_positions, position, quat_xyzw, *,
              preshape_positions=None,
              friction: float = 0.5, preshape_opening: float = 0.25, density: float = 400.0,
              lift: float = 0.1, shake_g: float = 2.0, shake_hz: float = 4.0,
              drift_tolerance: float = 0.03, urdf_path: str | None = None,
              physics: ContactPhysics | None = None, drive: FingerDrive = BH8_282_DRIVE,
              centre_of_mass=None, table=None, scene_type=GraspScene,
              trajectory=None) -> HeldResult:
    """Close, lift and shake in pybullet (see the module docstring).

    Parameters
    ----------
    mesh : TriangleMesh
        The true object, object frame (the frame of the grasp pose).
    joint_positions : array-like, shape (8,)
        The planned joints, JOINT_NAMES order.
    position, quat_xyzw : array-like, shapes (3,) and (4,)
        The planned palm pose in the object frame.
    preshape_positions : array-like, shape (8,), optional
        The planned pre-shape the fingers close from (:attr:`Grasp.preshape_positions`).
    friction : float
        Coulomb coefficient between hand and object (ignored when ``physics`` is given).
    preshape_opening : float
        Without ``preshape_positions``: radians every finger opens by from the planned
        flexion before closing.
    density : float
        kg/m^3 over the convex hull's volume.
    lift : float
        Metres the hand rises (world z) after closing.
    shake_g, shake_hz : float
        Peak acceleration (in g) and frequency of the shaking, two cycles per axis.
    drift_tolerance : float
        Metres the object may move relative to the palm.
    physics : ContactPhysics, optional
        Contact and solver settings; default ``ContactPhysics(friction=friction)``.
    drive : FingerDrive
        How the fingers close and press: by default as the BH8-282 does
        (:data:`~fingertip_grasp_ros.sim.finger_drive.BH8_282_DRIVE`: one motor a finger
        through the TorqueSwitch, the fingertip pressing after the inner link lets go, worm
        drives that do not backdrive). ``FingerDrive()`` drives every flexion joint by its own
        motor at the URDF's effort, a squeeze no hand applies (docs/hold.md).
    centre_of_mass : array-like, shape (3,), optional
        Object frame; default the centroid of the convex pieces' volume.
    table : (ndarray (3,), float), optional
        The table the object stands on, ``(normal, offset)`` in the object frame: the fingers
        close on it resting there under gravity, a hand that touches the table fails
        (phase ``table``), and the lift takes it off the table.
    scene_type : type
        The physics engine's scene: :class:`GraspScene` (pybullet) or
        :class:`~fingertip_grasp_ros.sim.mujoco_scene.MujocoGraspScene` (then ``physics`` is a
        :class:`~fingertip_grasp_ros.sim.mujoco_hand.MujocoPhysics`).
    trajectory : HandTrajectory, optional
        Close by playing this hand trajectory as a controller plays it
        (:func:`~fingertip_grasp_ros.sim.trajectory_playback.play_trajectory`: position
        commands at the controller's rate, then its last point held for
        :data:`TRAJECTORY_SETTLE` s) instead of the drive's own closing for 1 s; pybullet
        only.
    """
    physics = physics or ContactPhysics(friction=friction)
    with scene_type(mesh, joint_positions, position, quat_xyzw,
                    preshape_positions=preshape_positions, preshape_opening=preshape_opening,
                    density=density, physics=physics, drive=drive, supported=True,
                    centre_of_mass=centre_of_mass, urdf_path=urdf_path, table=table) as scene:
        mass = scene.mass
        down = None if table is None else -np.asarray(table[0], float) / np.linalg.norm(table[0])
        resting = None if table is None else (lambda t: GRAVITY * down)
        if trajectory is None:
            scene.start_closing()
            scene.step(1.0, resting)  # close on the supported object
        else:
            from fingertip_grasp_ros.sim.trajectory_playback import play_trajectory
            play_trajectory(scene, trajectory, gravity=resting, hold=TRAJECTORY_SETTLE)
        touching = scene.fingertips_touching()
        records = []
        on_table = sorted(scene.links_on_table())
        if on_table:
            records.append(PhaseRecord('table', 0.0, 0.0, 0.0, touching))
            return HeldResult(False, 'the hand hits the table with ' + ', '.join(on_table),
                              float('nan'), mass, phase='table', phases=tuple(records))
        closed_pose = scene.object_pose()
        if touching < 3:
            records.append(PhaseRecord('close', 0.0, 0.0, 0.0, touching))
            return HeldResult(False, f'{touching} of 3 fingertips touch after closing',
                              float('nan'), mass, phase='close', phases=tuple(records))
        records.append(PhaseRecord('close', 0.0, 0.0, 0.0, touching))
        failure = {}
        reference = {'pose': closed_pose}

        def run_phase(name, seconds, gravity=None, judge_drift=True):
            state = {'max': 0.0, 'count': 0}

            def check(_t):
                state['count'] += 1
                if state['count'] % _CHECK_EVERY:
                    return False
                here, quat = scene.object_pose()
                drift = float(np.linalg.norm(here - reference['pose'][0]))
                state['max'] = max(state['max'], drift)
                if not failure and ((judge_drift and drift > drift_tolerance)
                                    or not scene.touching_links()):
                    failure.update(phase=name, drift=drift,
                                   rotation=turned_degrees(reference['pose'][1], quat))
                return False

            scene.step(seconds, gravity, check)
            here, quat = scene.object_pose()
            drift = float(np.linalg.norm(here - reference['pose'][0]))
            records.append(PhaseRecord(name, drift, turned_degrees(reference['pose'][1], quat),
                                       max(state['max'], drift), scene.fingertips_touching()))

        scene.release_support()
        # the release is recorded from the closed pose; only losing the hand fails it there,
        # since the verdict measures drift from where the object settles
        run_phase('release', 0.25, judge_drift=False)
        reference['pose'] = scene.object_pose()
        still = np.array([0.0, 0.0, -GRAVITY])
        run_phase('gravity', 0.5, lambda t: still)
        # lift: accelerate up for half the time, decelerate for the other half (and the rest
        # after it)
        lift_time = 1.0
        peak = 4 * lift / lift_time ** 2
        run_phase('lift', lift_time + 0.25, lambda t: still - np.array(
            [0, 0, peak if t < lift_time / 2 else -peak]))
        omega = 2 * np.pi * shake_hz
        for axis, label in zip(np.eye(3), 'xyz'):  # two cycles, peak acceleration shake_g g
            run_phase(f'shake {label}', 2.0 / shake_hz,
                      lambda t, a=axis: still - a * shake_g * GRAVITY * np.sin(omega * t))
        run_phase('end', 0.25, lambda t: still)
        here, quat = scene.object_pose()
        drift = float(np.linalg.norm(here - reference['pose'][0]))
        rotation = turned_degrees(reference['pose'][1], quat)
        in_contact = bool(scene.touching_links())
        if in_contact and drift <= drift_tolerance:
            return HeldResult(True, '', drift, mass, rotation=rotation, phases=tuple(records))
        if not failure:  # failed on the very last steps, between two checks
            failure.update(phase='end', drift=drift, rotation=rotation)
        reason = ('dropped' if not in_contact else
                  f'slipped {drift * 100:.1f} cm in the hand')
        return HeldResult(False, reason, drift, mass, phase=failure['phase'],
                          failure_drift=failure['drift'],
                          failure_rotation=failure['rotation'], rotation=rotation,
                          phases=tuple(records))
