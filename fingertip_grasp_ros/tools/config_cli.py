"""``fingertip-grasp config-path`` and ``fingertip-grasp env``: where the shipped
configuration files are, and the environment a cloud publisher exports to use the Fast DDS
profile (a venv has no ``ros2 pkg prefix``)."""
from __future__ import annotations



def add_config_commands(commands) -> None:
    """Add ``config-path`` and ``env`` to the ``fingertip-grasp`` sub-command parsers."""
    from fingertip_grasp_ros.ros.shipped_files import CONFIG_FILES

    where = commands.add_parser(
        'config-path', help='print the path of a shipped config file: fastdds (the Fast DDS '
                            'profile for whole depth frames) or planner (planner.yaml)')
    where.add_argument('name', choices=sorted(CONFIG_FILES))
    where.set_defaults(handler=command_config_path)
    environment = commands.add_parser(
        'env', help='print the export lines that make a process (a camera driver) load the '
                    'shipped Fast DDS profile: eval "$(fingertip-grasp env)"')
    environment.set_defaults(handler=command_env)


def _shipped(name: str) -> str:
    from fingertip_grasp_ros.ros.shipped_files import CONFIG_FILES, config_folders, config_path

    path = config_path(name)
    if path is None:
        raise FileNotFoundError(f'{CONFIG_FILES[name]} is in none of ' + ', '.join(
            str(folder) for folder in config_folders()))
    return path


def command_config_path(args) -> int:
    print(_shipped(args.name))
    return 0


def command_env(args) -> int:
    from fingertip_grasp_ros.ros.dds_profile import export_lines

    for line in export_lines(_shipped('fastdds')):
        print(line)
    print('# the node\'s defaults, for --params-file: ' + _shipped('planner'))
    return 0
