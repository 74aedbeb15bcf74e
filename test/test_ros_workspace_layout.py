"""The ROS-workspace route: colcon builds the package and `ros2 run` finds planner_node.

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
SOURCE = Path(__file__).resolve().parents[1]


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
    result = subprocess.run(
        [str(colcon), '--log-base', str(workspace / 'log'), 'build',
         '--base-paths', str(workspace / 'src'),
         '--build-base', str(workspace / 'build'), '--install-base', str(workspace / 'install')],
        cwd=workspace, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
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
