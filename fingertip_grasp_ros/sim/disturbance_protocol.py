"""The field's common physics check of a grasp: resist an external force along each axis.

The protocol of DexGraspBench (``src/task/eval_func/fc_mocap.py``, the benchmark of BODex,
Chen et al., ICRA 2025), in pybullet on our hand (the scene of
:class:`~fingertip_grasp_ros.sim.grasp_scene.GraspScene`, shared with the hold test). For
each of the six directions +-x, +-y, +-z of the object frame, from a fresh start:

1. the hand, fixed in space, takes the pre-grasp, the object floats free where it was
   planned; gravity is off throughout and nothing supports the object;
2. the fingers move from the pre-grasp to the planned grasp (0.4 s of linearly interpolated
   position targets, DexGraspBench's 10 x 10 steps of 4 ms);
3. *squeeze*: DexGraspBench drives the fingers on to a "squeeze pose" beyond the grasp that
   BODex plans so that its position controllers press with the planned contact forces; the
   Barrett presses with its stall torques instead, so here the fingers close on towards their
   limits under the drive's torque caps (:class:`~fingertip_grasp_ros.sim.finger_drive.
   FingerDrive`) for 0.4 s;
4. a force of ``force_per_kg`` (10) N per kg of the object's mass is applied at its centre of
   mass along the direction for 2 s, the fingers still pressing.

The direction passes when, at every check (each 0.2 s, DexGraspBench's early stop) and at the
end, the object is within ``translation_tolerance`` (5 cm) and ``rotation_tolerance`` (15
degrees) of its pose before the pre-grasp; the grasp passes when all six do. DexGraspBench
stops at the first failure; here every direction is run, to report each, and every check
of it, to tell what the load did from what the approach and squeeze did, unless
``stop_at_failure`` ends a direction at its first failed check (the same verdict and failed
directions in less time: what ``evaluate`` and ``dataset`` record).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fingertip_grasp_ros.core.geometry.mesh import TriangleMesh
from fingertip_grasp_ros.sim.contact_physics import ContactPhysics, turned_degrees
from fingertip_grasp_ros.sim.finger_drive import BH8_282_DRIVE, FingerDrive
from fingertip_grasp_ros.sim.grasp_scene import GraspScene

#: -x, +x, -y, +y, -z, +z: the loads of DexGraspBench, in its order.
DIRECTIONS = np.array([[-1.0, 0, 0], [1.0, 0, 0], [0, -1.0, 0], [0, 1.0, 0], [0, 0, -1.0],
                       [0, 0, 1.0]])
DIRECTION_NAMES = ('-x', '+x', '-y', '+y', '-z', '+z')


@dataclass(frozen=True)
class DirectionOutcome:
    """One direction of the test.

    Attributes
    ----------
    name : str
    passed : bool
    translation : float
        Metres the object moved from its initial pose: at the first failed check, else at
        the end.
    rotation : float
        Degrees it turned, likewise.
    squeeze_translation, squeeze_rotation : float
        Metres and degrees it had moved when the force came on (the approach and squeeze).
    load_translation, load_rotation : float
        The most it moved and turned at the checks from where it was when the force came on:
        what the load, and the squeeze still settling, did after that (not the protocol's
        measure).
    """

    name: str
    passed: bool
    translation: float
    rotation: float
    squeeze_translation: float
    squeeze_rotation: float
    load_translation: float
    load_rotation: float


@dataclass(frozen=True)
class DisturbanceVerdict:
    """All six directions.

    Attributes
    ----------
    held : bool
        Every direction passed.
    outcomes : tuple of DirectionOutcome
    mass : float
        kg.
    force : float
        N applied.
    """

    held: bool
    outcomes: tuple
    mass: float
    force: float

    @property
    def failed(self) -> list[str]:
        return [o.name for o in self.outcomes if not o.passed]

    def held_under_load(self, translation_tolerance: float = 0.05,
                        rotation_tolerance: float = 15.0) -> bool:
        """Whether, in every direction, the object stayed within the tolerances of where the
        squeeze left it (the protocol measures from before the pre-grasp)."""
        return all(o.load_translation < translation_tolerance
                   and o.load_rotation < rotation_tolerance for o in self.outcomes)


def disturbance_test(mesh: TriangleMesh, joint_positions, position, quat_xyzw, *,
                     preshape_positions=None, preshape_opening: float = 0.25,
                     density: float = 400.0, physics: ContactPhysics = ContactPhysics(),
                     drive: FingerDrive = BH8_282_DRIVE,
                     force_per_kg: float = 10.0, seconds: float = 2.0,
                     translation_tolerance: float = 0.05, rotation_tolerance: float = 15.0,
                     centre_of_mass=None, urdf_path: str | None = None,
                     directions=DIRECTIONS, names=DIRECTION_NAMES,
                     scene_type=GraspScene, stop_at_failure: bool = False) -> DisturbanceVerdict:
    """Pre-grasp, grasp, squeeze, then a force along each axis (see the module docstring).

    Parameters
    ----------
    mesh : TriangleMesh
        The true object, object frame.
    joint_positions : array-like, shape (8,)
        The planned grasp's joints.
    position, quat_xyzw : array-like
        The planned palm pose in the object frame.
    preshape_positions : array-like, shape (8,), optional
        The pre-grasp; without it, the grasp with every finger opened by ``preshape_opening``.
    density : float
        kg/m^3 over the convex hull.
    physics : ContactPhysics
    drive : FingerDrive
        How the fingers squeeze; default the BH8-282's
        (:data:`~fingertip_grasp_ros.sim.finger_drive.BH8_282_DRIVE`).
    force_per_kg : float
        N per kg of the object's mass.
    seconds : float
        How long each force acts.
    translation_tolerance, rotation_tolerance : float
        Metres and degrees from the initial pose.
    centre_of_mass : array-like, shape (3,), optional
        Object frame; default :func:`~fingertip_grasp_ros.sim.contact_physics.mass_properties`'.
    scene_type : type
        The engine's scene, as in :func:`~fingertip_grasp_ros.sim.held.held_test`.
    stop_at_failure : bool
        End a direction at its first failed check, as DexGraspBench does: the verdict and
        the failed directions are the same, but a failed direction's ``load_translation``
        and ``load_rotation`` then cover its checks up to that one only.
    """
    outcomes, checks = [], 10  # DexGraspBench: 10 checks of 50 steps in 2 s
    options = dict(preshape_positions=preshape_positions, preshape_opening=preshape_opening,
                   density=density, physics=physics, drive=drive, supported=False,
                   centre_of_mass=centre_of_mass, urdf_path=urdf_path)
    mass = 0.0
    for direction, name in zip(np.asarray(directions, dtype=float), names):
        with scene_type(mesh, joint_positions, position, quat_xyzw, **options) as scene:
            mass = scene.mass
            initial = scene.object_pose()
            scene.move_fingers(joint_positions, 0.4)
            scene.start_closing()
            scene.step(0.4)
            outcomes.append(_load_direction(scene, initial, force_per_kg * mass * direction,
                                            name, seconds, checks, stop_at_failure,
                                            translation_tolerance, rotation_tolerance))
    return DisturbanceVerdict(all(o.passed for o in outcomes), tuple(outcomes), mass,
                              force_per_kg * mass)


def _load_direction(scene, initial, force, name: str, seconds: float, checks: int,
                    stop_at_failure: bool, translation_tolerance: float,
                    rotation_tolerance: float) -> DirectionOutcome:
    """Step 4 of the protocol in one direction, from the squeeze ``scene`` is at."""
    def moved():
        here, quat = scene.object_pose()
        return (float(np.linalg.norm(here - initial[0])), turned_degrees(initial[1], quat))

    squeeze = moved()
    squeezed = scene.object_pose()
    scene.set_external_force(force)
    passed, result, load = True, squeeze, (0.0, 0.0)
    for _ in range(checks):
        scene.step(seconds / checks)
        here, quat = scene.object_pose()
        load = (max(load[0], float(np.linalg.norm(here - squeezed[0]))),
                max(load[1], turned_degrees(squeezed[1], quat)))
        if passed:
            result = moved()
            passed = result[0] < translation_tolerance and result[1] < rotation_tolerance
        if not passed and stop_at_failure:
            break
    return DirectionOutcome(name, passed, *result, *squeeze, *load)
