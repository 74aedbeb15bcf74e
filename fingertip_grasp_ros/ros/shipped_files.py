"""Where the files the package ships are: ``config/planner.yaml`` (the node's defaults, for
``--params-file``) and ``config/fastdds_large_clouds.xml`` (the Fast DDS profile for whole
depth frames), installed to ``share/fingertip_grasp_ros/config/``.

Looked up, in order: the ament index (a ROS workspace's ``install/``, ``ros2 pkg prefix``),
the share folder of this Python's prefix (a venv: ``make`` installs the data files there), and
the source checkout's ``config/`` (an editable install run from the tree).
"""
from __future__ import annotations

import sys
from pathlib import Path

PACKAGE = 'fingertip_grasp_ros'
#: The shipped configuration files by short name.
CONFIG_FILES = {'fastdds': 'fastdds_large_clouds.xml', 'planner': 'planner.yaml'}


def config_folders() -> list[Path]:
    """The folders a shipped ``config/`` file may be in, first choice first."""
    folders = []
    try:
        from ament_index_python.packages import get_package_share_directory
        folders.append(Path(get_package_share_directory(PACKAGE)) / 'config')
    except Exception:  # noqa: BLE001 - no ament index (a venv) or the package not in it
        pass
    folders.append(Path(sys.prefix) / 'share' / PACKAGE / 'config')
    folders.append(Path(__file__).resolve().parents[2] / 'config')
    return folders


def config_path(name: str) -> str | None:
    """The absolute path of the shipped config file ``name`` (a file name or a key of
    :data:`CONFIG_FILES`), or None when no install has it."""
    name = CONFIG_FILES.get(name, name)
    for folder in config_folders():
        if (folder / name).is_file():
            return str(folder / name)
    return None
