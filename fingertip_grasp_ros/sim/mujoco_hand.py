"""The Barrett hand and a grasped object as a MuJoCo model (MjSpec), with DexGraspBench's
contact settings.

The hand is our URDF (``urdf/barrett_hand.urdf``) read by MuJoCo's URDF import (its fixed pad
links fused into the distal links), the palm welded to the world at the planned pose (the
URDF's root is the palm), a position actuator on every joint whose force range is the drive's
stall torque (changed at run time by the scene's drive), and a rotor inertia (armature) on
the flexion joints: the motor reflected through the 125:1 worm drive, which also keeps
position control of the 41 g links stable at 4 ms steps. :func:`hand_mjcf` writes the hand as
MJCF text.

The object is a free body whose geoms are the V-HACD convex pieces of the true mesh (those
the pybullet scene uses, :func:`~fingertip_grasp_ros.sim.convex_pieces.convex_decomposition`),
held by a weld to the world until the scene releases it.

DexGraspBench (``src/util/hand_util.py``, ``config/task/eval.yaml``) sets: 4 ms steps, the
implicit-fast integrator, an elliptic friction cone, ``impratio`` 10, 2 no-slip iterations,
``condim`` 4 with friction (0.6, 0.02) (tangential, torsional), and on the hand's geoms
``solimp`` (0.5, 0.99, 0.0001) and ``solref`` (0.005, 1): stiff contacts with little
penetration. :class:`MujocoPhysics` holds them.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from fingertip_grasp_ros.core.geometry.mesh import TriangleMesh
from fingertip_grasp_ros.core.hand.barrett import JOINT_NAMES
from fingertip_grasp_ros.core.hand.urdf import default_urdf_path
from fingertip_grasp_ros.sim.convex_pieces import convex_decomposition

MUJOCO_MISSING = ('the MuJoCo judge needs the mujoco wheel, which is not installed: '
                  'pip install .[mujoco] (or pip install -r requirements-cluster.txt)')


def require_mujoco():
    """The ``mujoco`` module, or a ValueError that says how to install it."""
    try:
        import mujoco
    except ImportError as error:
        raise ValueError(MUJOCO_MISSING) from error
    return mujoco


def _urdf_efforts(path: str) -> dict:
    """Joint name -> the URDF's effort (N m)."""
    with open(path) as urdf:
        text = urdf.read()
    efforts = {}
    for joint in re.finditer(r'<joint name="([^"]+)".*?</joint>', text, re.S):
        effort = re.search(r'effort="([^"]+)"', joint.group(0))
        if effort:
            efforts[joint.group(1)] = float(effort.group(1))
    return efforts


#: The URDF's efforts, which the drive falls back on (as the pybullet scene reads them).
HAND_URDF_EFFORTS = _urdf_efforts(default_urdf_path())


@dataclass(frozen=True)
class MujocoPhysics:
    """MuJoCo's contact and solver settings for a grasp scene (DexGraspBench's by default).

    Attributes
    ----------
    friction, torsional_friction : float
        Tangential coefficient and torsional friction (m) of every geom (``condim`` 4).
    time_step : float
        Seconds per step.
    impratio : float
        Ratio of frictional to normal constraint impedance (elliptic cones).
    noslip_iterations : int
    hand_solimp, hand_solref : tuple
        The hand geoms' constraint impedance and reference.
    armature : float
        kg m^2 of rotor inertia on each flexion joint.
    kp, kv : float
        Position actuators' gain (N m/rad) and damping (N m s/rad), before the force caps.
    """

    friction: float = 0.6
    torsional_friction: float = 0.02
    time_step: float = 0.004
    impratio: float = 10.0
    noslip_iterations: int = 2
    hand_solimp: tuple = (0.5, 0.99, 0.0001)
    hand_solref: tuple = (0.005, 1.0)
    armature: float = 0.01
    kp: float = 50.0
    kv: float = 1.0

    def __post_init__(self):
        if not self.friction >= 0 or not self.torsional_friction >= 0:
            raise ValueError('friction and torsional_friction must be >= 0')
        if not 0 < self.time_step <= 0.05:
            raise ValueError(f'time_step must be in (0, 0.05] s, got {self.time_step}')
        if not self.kp > 0 or not self.kv >= 0 or not self.armature >= 0:
            raise ValueError('kp must be > 0, kv and armature >= 0')


def convex_pieces(mesh: TriangleMesh) -> list[np.ndarray]:
    """The V-HACD convex pieces of ``mesh`` (the pybullet scene's), each its vertices (n, 3),
    object frame."""
    vertices, pieces, current = [], [], None
    with open(convex_decomposition(mesh)) as obj:
        for line in obj:
            if line.startswith('o '):
                current = set()
                pieces.append(current)
            elif line.startswith('v '):
                vertices.append([float(v) for v in line.split()[1:4]])
            elif line.startswith('f '):
                if current is None:
                    current = set()
                    pieces.append(current)
                current.update(int(item.split('/')[0]) - 1 for item in line.split()[1:])
    vertices = np.asarray(vertices, dtype=float)
    return [vertices[sorted(piece)] for piece in pieces if len(piece) >= 4]


def hand_spec(position=(0.0, 0.0, 0.0), quat_xyzw=(0.0, 0.0, 0.0, 1.0), *,
              physics: MujocoPhysics | None = None, urdf_path: str | None = None):
    """The hand as an ``mujoco.MjSpec``: palm at the pose, actuators, contact settings."""
    mujoco = require_mujoco()
    physics = physics or MujocoPhysics()
    spec = mujoco.MjSpec.from_file(urdf_path or default_urdf_path())
    quat = np.asarray(quat_xyzw, dtype=float) / np.linalg.norm(quat_xyzw)
    palm = spec.body('palm_link')
    palm.pos = np.asarray(position, dtype=float)
    palm.quat = [quat[3], quat[0], quat[1], quat[2]]
    spec.option.timestep = physics.time_step
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = physics.impratio
    spec.option.noslip_iterations = physics.noslip_iterations
    spec.option.gravity = [0.0, 0.0, 0.0]
    for geom in spec.geoms:
        # the hand's links touch the object, not each other (pybullet's default)
        geom.contype, geom.conaffinity = 1, 2
        geom.condim = 4
        geom.friction = [physics.friction, physics.torsional_friction, 0.0]
        geom.solimp[:3] = physics.hand_solimp
        geom.solref[:2] = physics.hand_solref
    for name in JOINT_NAMES:
        joint = spec.joint(name)
        if 'spread' not in name:
            joint.armature = physics.armature
        actuator = spec.add_actuator(name=name, target=name,
                                     trntype=mujoco.mjtTrn.mjTRN_JOINT)
        actuator.set_to_position(kp=physics.kp, kv=physics.kv)
        actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator.forcerange = [-HAND_URDF_EFFORTS[name], HAND_URDF_EFFORTS[name]]
    return spec


def hand_mjcf(urdf_path: str | None = None) -> str:
    """The hand, palm at the origin, as MJCF text (what the scenes compile)."""
    return hand_spec(urdf_path=urdf_path).to_xml()


def build_grasp_model(mesh: TriangleMesh, position, quat_xyzw, mass: float, centre_of_mass,
                      physics: MujocoPhysics, drive, *, supported: bool = True,
                      urdf_path: str | None = None):
    """The compiled ``mujoco.MjModel`` of the hand at the palm pose and the free object.

    Parameters
    ----------
    mesh : TriangleMesh
        The true object, object frame (the world of the model).
    position, quat_xyzw : array-like, shapes (3,) and (4,)
        The palm pose in the object frame.
    mass : float
        kg.
    centre_of_mass : array-like, shape (3,)
        Object frame.
    physics : MujocoPhysics
    drive : FingerDrive
        Unused by the model itself (the scene sets the force caps); kept for the signature's
        symmetry with the pybullet scene.
    supported : bool
        Weld the object to the world (equality 0) until the scene releases it.
    """
    mujoco = require_mujoco()
    spec = hand_spec(position, quat_xyzw, physics=physics, urdf_path=urdf_path)
    body = spec.worldbody.add_body(name='object')
    body.add_freejoint(name='object_free')
    pieces = convex_pieces(mesh)
    if not pieces:
        raise ValueError('no convex pieces of the object for MuJoCo')
    for index, vertices in enumerate(pieces):
        spec.add_mesh(name=f'piece_{index}', uservert=vertices.ravel().tolist())
        geom = body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f'piece_{index}')
        geom.contype, geom.conaffinity = 2, 1
        geom.condim = 4
        geom.friction = [physics.friction, physics.torsional_friction, 0.0]
        geom.density = 0.0
    everything = np.vstack(pieces)
    size = everything.max(axis=0) - everything.min(axis=0)
    body.explicitinertial = True
    body.mass = float(mass)
    body.ipos = np.asarray(centre_of_mass, dtype=float)
    # a box of the pieces' bounds: bullet's inertia for a compound of convex pieces
    body.inertia = mass / 12.0 * np.array([size[1] ** 2 + size[2] ** 2,
                                           size[0] ** 2 + size[2] ** 2,
                                           size[0] ** 2 + size[1] ** 2])
    weld = spec.add_equality(type=mujoco.mjtEq.mjEQ_WELD, name1='object',
                             objtype=mujoco.mjtObj.mjOBJ_BODY)
    weld.active = bool(supported)
    return spec.compile()
