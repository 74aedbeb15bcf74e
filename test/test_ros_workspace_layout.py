"""The ROS-workspace route: colcon builds the package and its interfaces package, `ros2 run`
finds planner_node, and the generated types import from the install tree.

The repository is cloned into ``src/fingertip_grasp_ros``; colcon does not look for packages
inside a package, so the interfaces folder is a second base path (docs/interfaces.md):
``colcon build --base-paths src src/fingertip_grasp_ros/interfaces``. interfaces/tf2_msgs and
interfaces/moveit_msgs have a COLCON_IGNORE: the workspace uses the installed ones.

The venv stands in for the ROS installation (``source /opt/ros/jazzy/setup.bash``): its prefix is
AMENT_PREFIX_PATH and CMAKE_PREFIX_PATH, and its bin/ comes first on PATH. colcon builds once
per run of this module (about 30-60 s on 2 cores).

ros2cli is not installable here, so the test resolves the executable exactly as
``ros2 run fingertip_grasp_ros planner_node`` does: the package prefix from the ament index
(AMENT_PREFIX_PATH), then the executable file in ``<prefix>/lib/<package>/``.
"""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = 'fingertip_grasp_ros'
INTERFACES = 'fingertip_grasp_interfaces'
SOURCE = Path(__file__).resolve().parents[1]
UNDERLAY = Path(sys.prefix)  # the venv, standing in for /opt/ros/jazzy


def underlay_environment() -> dict:
    """The environment of a shell that sourced the ROS installation (here: the venv)."""
    env = {key: value for key, value in os.environ.items()
           if key not in ('PYTHONPATH', 'LD_LIBRARY_PATH', '_ROS_WHEELS_BOOTSTRAP_COMPLETE')}
    env['AMENT_PREFIX_PATH'] = str(UNDERLAY)
    env['CMAKE_PREFIX_PATH'] = str(UNDERLAY)
    env['PATH'] = os.pathsep.join([str(UNDERLAY / 'bin'), env.get('PATH', '')])
    return env


@pytest.fixture(scope='module')
def install_tree(tmp_path_factory):
    colcon = Path(sys.executable).with_name('colcon')
    if not colcon.exists():
        pytest.fail(f'colcon is not installed next to {sys.executable}: run `make test`')
    workspace = tmp_path_factory.mktemp('ros_ws')
    source = workspace / 'src' / PACKAGE
    shutil.copytree(SOURCE, source, ignore=shutil.ignore_patterns(
        '.venv', '.git', 'build', 'install', 'log', 'out', '*.egg-info', '__pycache__',
        '.pytest_cache', '.hypothesis'))
    # The documented command, run in the workspace (relative base paths).
    result = subprocess.run(
        [str(colcon), 'build', '--base-paths', 'src', f'src/{PACKAGE}/interfaces'],
        cwd=workspace, env=underlay_environment(), capture_output=True, text=True,
        timeout=600)
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-4000:]
    return workspace / 'install'


def ros2_run_resolve(install: Path, package: str, executable: str) -> Path:
    """What `ros2 run` does: ament index → package prefix → lib/<package>/<executable>."""
    from ament_index_python.packages import get_package_prefix
    old = os.environ.get('AMENT_PREFIX_PATH')
    os.environ['AMENT_PREFIX_PATH'] = str(install / package)
    try:
        prefix = Path(get_package_prefix(package))
    finally:
        if old is None:
            del os.environ['AMENT_PREFIX_PATH']
        else:
            os.environ['AMENT_PREFIX_PATH'] = old
    candidate = prefix / 'lib' / package / executable
    assert candidate.is_file() and os.access(candidate, os.X_OK), f'{candidate} not executable'
    return candidate


def sourced_environment(install: Path) -> dict:
    """The variables `source install/setup.bash` sets for this package."""
    prefix = install / PACKAGE
    site = next((prefix / 'lib').glob('python3*/site-packages'))
    env = dict(os.environ)
    env['AMENT_PREFIX_PATH'] = str(prefix)
    env['PYTHONPATH'] = os.pathsep.join([str(site), env.get('PYTHONPATH', '')])
    return env


def test_install_tree_has_the_ament_layout(install_tree):
    prefix = install_tree / PACKAGE
    assert (prefix / 'share/ament_index/resource_index/packages' / PACKAGE).is_file()
    assert (prefix / 'share' / PACKAGE / 'package.xml').is_file()
    assert (prefix / 'share' / PACKAGE / 'urdf' / 'barrett_hand.urdf').is_file()
    for executable in ('planner_node', 'fingertip-grasp'):
        assert (prefix / 'lib' / PACKAGE / executable).is_file()


def test_ros2_run_finds_and_starts_planner_node(install_tree):
    executable = ros2_run_resolve(install_tree, PACKAGE, 'planner_node')
    result = subprocess.run([str(executable), '--help'], env=sourced_environment(install_tree),
                            cwd=install_tree, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert 'planner_node' in result.stdout and 'plan_grasp' in result.stdout
    # It ran the installed copy, not the source tree.
    assert str(SOURCE) not in result.stderr


def test_ros2_run_finds_the_command_line(install_tree):
    executable = ros2_run_resolve(install_tree, PACKAGE, 'fingertip-grasp')
    result = subprocess.run([str(executable), 'objects'], env=sourced_environment(install_tree),
                            cwd=install_tree, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert 'bunny' in result.stdout and 'milk_box' in result.stdout


def setup_sh_environment(install: Path) -> dict:
    """The environment after ``source install/setup.sh`` on top of the underlay, from the real
    script; LD_LIBRARY_PATH then ends with the underlay's libraries, as a sourced ROS
    installation's would (the venv's start-up hook, which adds them in an arbitrary order, is
    told it has already run)."""
    result = subprocess.run(['sh', '-c', f'. "{install}/setup.sh" && env -0'],
                            env=underlay_environment(), capture_output=True, timeout=60)
    assert result.returncode == 0, result.stderr
    env = dict(item.split('=', 1) for item in result.stdout.decode().split('\0') if '=' in item)
    site = UNDERLAY / 'lib' / f'python{sys.version_info.major}.{sys.version_info.minor}' / \
        'site-packages'
    libraries = [entry for entry in env.get('LD_LIBRARY_PATH', '').split(os.pathsep) if entry]
    libraries += [str(UNDERLAY / 'lib'), *(str(path) for path in sorted(site.glob('ros_*.libs')))]
    env['LD_LIBRARY_PATH'] = os.pathsep.join(libraries)
    env['_ROS_WHEELS_BOOTSTRAP_COMPLETE'] = '1'
    return env


def test_colcon_builds_the_interfaces_package_and_skips_tf2_and_moveit_msgs(install_tree):
    prefix = install_tree / INTERFACES
    assert (prefix / 'share/ament_index/resource_index/packages' / INTERFACES).is_file()
    assert (prefix / 'share/ament_index/resource_index/rosidl_interfaces' / INTERFACES).is_file()
    for interface in ('msg/Grasp.msg', 'srv/PlanGrasp.srv', 'action/PlanGrasp.action'):
        assert (prefix / 'share' / INTERFACES / interface).is_file(), interface
    for ignored in ('tf2_msgs', 'moveit_msgs'):  # COLCON_IGNORE: the system's are used
        assert not (install_tree / ignored).exists(), ignored


IMPORT_FROM_INSTALL = """
import fingertip_grasp_interfaces
from fingertip_grasp_interfaces.srv import PlanGrasp
from fingertip_grasp_interfaces.action import PlanGrasp as PlanGraspAction
from rclpy.serialization import deserialize_message, serialize_message
request = PlanGrasp.Request(max_grasps=3, target_frame='world')
again = deserialize_message(serialize_message(request), PlanGrasp.Request)
assert (again.max_grasps, again.target_frame) == (3, 'world')
assert PlanGraspAction.Result.CANCELLED == PlanGrasp.Response.CANCELLED == 7
print(fingertip_grasp_interfaces.__file__)
with open('/proc/self/maps') as maps:
    print('\\n'.join(sorted({line.split()[-1] for line in maps if 'fingertip_grasp_interfaces' in line})))
"""


def test_sourced_install_tree_imports_the_generated_types(install_tree):
    result = subprocess.run([sys.executable, '-c', IMPORT_FROM_INSTALL],
                            env=setup_sh_environment(install_tree), cwd=install_tree,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    loaded = result.stdout.split()
    prefix = str(install_tree / INTERFACES) + os.sep
    # The Python package and every generated library it loaded come from the install tree.
    assert loaded[0].startswith(prefix), loaded[0]
    libraries = loaded[1:]
    assert any('rosidl_generator_c' in path for path in libraries), libraries
    assert all(path.startswith(prefix) for path in libraries), libraries
