"""The Fast DDS profile for whole depth frames between processes.

The profile is ``config/fastdds_large_clouds.xml``, installed to
``share/fingertip_grasp_ros/config/``.

Fast DDS reads its XML profiles once, when a process creates its first participant, from the
file named by ``FASTRTPS_DEFAULT_PROFILES_FILE`` (Fast DDS 2, ROS 2 Jazzy) or
``FASTDDS_DEFAULT_PROFILES_FILE`` (Fast DDS 3). :func:`use_large_cloud_profile` sets both to
the shipped profile, before ``rclpy.init``, unless the user set either or chose an RMW other
than Fast DDS.
"""
from __future__ import annotations

import os
import shlex

from fingertip_grasp_ros.ros.shipped_files import CONFIG_FILES, config_path

PROFILE_NAME = CONFIG_FILES['fastdds']
PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def profile_path() -> str | None:
    """The installed profile (:func:`~fingertip_grasp_ros.ros.shipped_files.config_path`: the
    package's share folder by the ament index, then this Python's prefix, else the source
    checkout's ``config/``); None when none exists."""
    return config_path(PROFILE_NAME)


def export_lines(path: str) -> list[str]:
    """The shell lines that point Fast DDS 2 and 3 at the profile ``path``, for the process
    that publishes the clouds (a camera driver)."""
    return [f'export {name}={shlex.quote(path)}' for name in PROFILE_VARIABLES]


def use_large_cloud_profile(environ=None) -> str | None:
    """Point Fast DDS at the shipped profile; returns its path, or None when left alone (a
    profile file already set, another RMW, or no profile installed). Call it before
    ``rclpy.init``."""
    environ = os.environ if environ is None else environ
    if any(environ.get(name) for name in PROFILE_VARIABLES):
        return None
    rmw = environ.get('RMW_IMPLEMENTATION', '')
    if rmw and not rmw.startswith('rmw_fastrtps'):
        return None
    path = profile_path()
    if path is not None:
        for name in PROFILE_VARIABLES:
            environ[name] = path
    return path
