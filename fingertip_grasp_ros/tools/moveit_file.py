"""``fingertip-grasp plan --moveit FILE``: a plan's grasps as ``moveit_msgs/msg/Grasp``, in a file.

Each grasp is laid out field by field as the message is
(:meth:`~fingertip_grasp_ros.core.hand.moveit_grasp.MoveItGrasp.to_dict`), best first, its
``id`` the rank and count as on the node's ``grasp/moveit`` topic (``'0.000000000:1/3'``: a
file's cloud has no stamp). ``.yaml``/``.yml``: each grasp as ``ros2 topic echo`` prints a
message, followed by a ``---`` line (``yaml.safe_load_all`` reads them, the last document
empty); ``.json``: a list of them. No ROS is needed to write it.
"""
from __future__ import annotations

import json
import os

from fingertip_grasp_ros.core.hand.moveit_grasp import moveit_grasps

FORMATS = {'.yaml': 'yaml', '.yml': 'yaml', '.json': 'json'}


def moveit_format(path: str) -> str:
    """'yaml' or 'json', from ``path``'s suffix; any other is refused (ValueError)."""
    kind = FORMATS.get(os.path.splitext(path)[1].lower())
    if kind is None:
        raise ValueError(f'--moveit takes a .yaml, .yml or .json file, got {path!r}')
    return kind


def moveit_text(grasps, kind: str, stamp: tuple[int, int] = (0, 0), **options) -> str:
    """The file's text for a plan's ``grasps`` (best first; none gives an empty YAML file or
    ``[]``); ``options`` go to :func:`~fingertip_grasp_ros.core.hand.moveit_grasp.moveit_grasp`."""
    records = [grasp.to_dict(stamp) for grasp in moveit_grasps(grasps, stamp, **options)]
    if kind == 'json':
        return json.dumps(records, indent=2) + '\n'
    import yaml  # PyYAML: installed with rclpy (and python3-yaml with ROS)
    return ''.join(yaml.safe_dump(record, sort_keys=False, default_flow_style=False,
                                  allow_unicode=True) + '---\n' for record in records)


def write_moveit_file(path: str, grasps, **options) -> int:
    """Write ``grasps`` to ``path`` (its suffix says the format, :func:`moveit_format`);
    returns how many. The text is made before the file is opened, so a grasp that cannot be
    converted leaves no half-written file.

    Raises
    ------
    ValueError
        A bad suffix, or a grasp that cannot be converted.
    OSError
        The file cannot be written.
    """
    text = moveit_text(grasps, moveit_format(path), **options)
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    with open(path, 'w') as out:
        out.write(text)
    return len(grasps)
