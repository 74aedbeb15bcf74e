"""Export a grasp dataset (``fingertip-grasp dataset``'s Parquet files) to DexGraspBench's
format, so that its evaluator can score our grasps.

DexGraspBench (github.com/JYChen18/DexGraspBench) reads one ``.npy`` file per grasp, a pickled
dict (``np.load(path, allow_pickle=True).item()``), from
``<save_root>/<exp_name>_<hand_name>/graspdata/**/*.npy``, with the keys of its
``src/task/convert_format.py``:

``obj_path`` (str)
    The object's folder: ``info/simplified.json`` (mass, density, scale, gravity_center,
    obb), ``urdf/meshes/convex_piece_NNN.obj`` (the collision pieces its MuJoCo scene loads)
    and ``mesh/simplified.obj``.
``obj_scale`` (float)
    Multiplies the object folder's meshes.
``obj_pose`` (ndarray (7,))
    The object's free-joint pose in the world: x, y, z, then the quaternion w, x, y, z.
``pregrasp_qpos``, ``grasp_qpos``, ``squeeze_qpos`` (ndarray (7 + 8,))
    For a floating ("mocap") hand: the palm's position x, y, z and orientation w, x, y, z in
    the world, then the hand's joints in its MJCF order (ours:
    :data:`~fingertip_grasp_ros.core.hand.barrett.JOINT_NAMES`).

What this writes under ``OUT``:

* ``grasp_barrett/graspdata/<object>/scale100_pose000/<k>.npy``: grasp k of the object (the
  row ``grasp == k`` of its Parquet file), ``obj_pose`` the identity (the grasp is in the
  object frame), ``obj_scale`` 1 (the exported meshes are in metres already);
  ``pregrasp_qpos`` the planned pre-shape, ``grasp_qpos`` the planned joints and
  ``squeeze_qpos`` the planned joints with each flexion joint ``squeeze`` radians further
  closed (clipped to its limit): DexGraspBench's position-controlled fingers press by
  being driven past the contact, where the Barrett presses with its stall torques;
* ``objects/<object>/``: the folder ``obj_path`` names (absolute), with the mesh, its V-HACD
  convex pieces and ``info/simplified.json`` (``mass`` at ``density`` 400 kg/m^3 over the
  convex hull, as our tests, ``scale`` 1);
* ``hand/barrett.xml`` (the hand's MJCF, :func:`~fingertip_grasp_ros.sim.mujoco_hand.hand_mjcf`)
  and ``hand/barrett.yaml``, a hand config for DexGraspBench's ``config/hand/`` (``xml_path``,
  ``mocap: true``, finger prefixes, body names).

DexGraspBench fixes the object's mass (0.1 kg, ``config/task/eval.yaml``) and sets its own
contact parameters on every geom when it evaluates; ``hand_name`` is ``barrett``.
"""
from __future__ import annotations

import json
import os

import numpy as np

from fingertip_grasp_ros.core.hand.barrett import JOINT_LOWER, JOINT_NAMES, JOINT_UPPER
from fingertip_grasp_ros.tools.dataset import SUFFIX, mesh_sha1, read_object_file

HAND_NAME = 'barrett'
FLEXION = np.array(['spread' not in name for name in JOINT_NAMES])


def squeeze_joints(joint_positions, squeeze: float) -> np.ndarray:
    """The grasp's joints (8,) with each flexion joint ``squeeze`` rad further closed."""
    closed = np.asarray(joint_positions, dtype=float) + squeeze * FLEXION
    return np.clip(closed, JOINT_LOWER, JOINT_UPPER)


def hand_qpos(position, quat_xyzw, joint_positions) -> np.ndarray:
    """DexGraspBench's floating-hand qpos (15,): palm x y z, quaternion w x y z, joints."""
    x, y, z, w = np.asarray(quat_xyzw, dtype=float) / np.linalg.norm(quat_xyzw)
    return np.concatenate([np.asarray(position, float), [w, x, y, z],
                           np.asarray(joint_positions, float)])


def _write_object(folder: str, mesh) -> None:
    from fingertip_grasp_ros.sim.contact_physics import mass_properties
    from fingertip_grasp_ros.sim.mujoco_hand import convex_pieces

    os.makedirs(os.path.join(folder, 'info'), exist_ok=True)
    os.makedirs(os.path.join(folder, 'urdf', 'meshes'), exist_ok=True)
    os.makedirs(os.path.join(folder, 'mesh'), exist_ok=True)
    with open(os.path.join(folder, 'mesh', 'simplified.obj'), 'w') as obj:
        mesh.write_obj(obj)
    from scipy.spatial import ConvexHull
    for index, vertices in enumerate(convex_pieces(mesh)):
        hull = ConvexHull(vertices)
        with open(os.path.join(folder, 'urdf', 'meshes', f'convex_piece_{index:03d}.obj'),
                  'w') as obj:
            obj.writelines(f'v {x:.6f} {y:.6f} {z:.6f}\n' for x, y, z in vertices)
            obj.writelines(f'f {a + 1} {b + 1} {c + 1}\n' for a, b, c in hull.simplices)
    density = 400.0
    mass, centre = mass_properties(mesh, density)
    info = {'gravity_center': centre.tolist(), 'obb': [float(v) for v in mesh.extent],
            'scale': 1.0, 'density': density, 'mass': mass}
    with open(os.path.join(folder, 'info', 'simplified.json'), 'w') as out:
        json.dump(info, out, indent=1)


def _hand_config(xml_path: str) -> str:
    bodies = ['palm_link'] + [f'{f}_{link}_link' for f in ('f1', 'f2') for link in
                              ('knuckle', 'proximal', 'distal')] + [
        'f3_proximal_link', 'f3_distal_link']
    return (f'xml_path: {xml_path}\nmocap: True\nexclude_table_contact:\n'
            "color: [0.25, 0.25, 0.28, 1.0]\nfinger_prefix: ['f1', 'f2', 'f3']\n"
            f'valid_body_name: {bodies}\n'
            "tip_body_name: ['f1_distal_link', 'f2_distal_link', 'f3_distal_link']\n")


def export_dataset(dataset_dir: str, out_dir: str, squeeze: float = 0.1) -> int:
    """Write every grasp of the dataset in DexGraspBench's layout; returns how many.

    Raises
    ------
    ValueError
        When the folder holds no dataset file, or an object's mesh is no longer the one its
        grasps were planned on (its hash differs).
    """
    from fingertip_grasp_ros.sim.mujoco_hand import hand_mjcf
    from fingertip_grasp_ros.sim.objects import object_mesh

    if not squeeze >= 0:
        raise ValueError(f'--squeeze must be >= 0 rad, got {squeeze}')
    files = sorted(f for f in os.listdir(dataset_dir) if f.endswith(SUFFIX)
                   and not f.startswith('.'))
    if not files:
        raise ValueError(f'{dataset_dir}: no {SUFFIX} files of a grasp dataset')
    out_dir = os.path.abspath(out_dir)
    os.makedirs(os.path.join(out_dir, 'hand'), exist_ok=True)
    xml_path = os.path.join(out_dir, 'hand', f'{HAND_NAME}.xml')
    with open(xml_path, 'w') as xml:
        xml.write(hand_mjcf())
    with open(os.path.join(out_dir, 'hand', f'{HAND_NAME}.yaml'), 'w') as config:
        config.write(_hand_config(xml_path))
    count = 0
    for name in files:
        rows, metadata = read_object_file(os.path.join(dataset_dir, name))
        mesh = object_mesh(metadata['object'])
        if mesh_sha1(mesh) != metadata['mesh_sha1']:
            raise ValueError(f'{name}: the mesh of {metadata["object"]!r} is not the one its '
                             'grasps were planned on (its hash differs)')
        label = name[:-len(SUFFIX)]
        object_dir = os.path.join(out_dir, 'objects', label)
        _write_object(object_dir, mesh)
        grasp_dir = os.path.join(out_dir, f'grasp_{HAND_NAME}', 'graspdata', label,
                                 'scale100_pose000')
        os.makedirs(grasp_dir, exist_ok=True)
        for row in rows:
            pose = (row['position'], row['quat_xyzw'])
            record = {'obj_path': object_dir, 'obj_scale': 1.0,
                      'obj_pose': np.array([0.0, 0, 0, 1, 0, 0, 0]),
                      'pregrasp_qpos': hand_qpos(*pose, row['preshape_positions']),
                      'grasp_qpos': hand_qpos(*pose, row['joint_positions']),
                      'squeeze_qpos': hand_qpos(*pose, squeeze_joints(row['joint_positions'],
                                                                      squeeze)),
                      'hand_name': HAND_NAME}
            np.save(os.path.join(grasp_dir, f'{row["grasp"]}.npy'), record)
            count += 1
    return count


def add_export_command(commands) -> None:
    """The ``export-dexgraspbench`` sub-command."""
    parser = commands.add_parser('export-dexgraspbench',
                                 help="a grasp dataset in DexGraspBench's format")
    parser.add_argument('dataset', help='a folder written by fingertip-grasp dataset')
    parser.add_argument('--out', required=True, help='the folder to write')
    parser.add_argument('--squeeze', type=float, default=0.1, metavar='RAD',
                        help='squeeze pose: flexion joints this much past the grasp')
    parser.set_defaults(handler=_command_export)


def _command_export(args) -> int:
    count = export_dataset(args.dataset, args.out, args.squeeze)
    print(f'{count} grasps in {os.path.join(args.out, "grasp_" + HAND_NAME, "graspdata")}; '
          f'hand config {os.path.join(args.out, "hand", HAND_NAME + ".yaml")}')
    return 0
