"""A camera driver in a venv finds the shipped Fast DDS profile and planner.yaml without
``ros2 pkg prefix``: ``fingertip-grasp config-path`` and ``env`` print them, and the data files
are installed under the venv's ``share/`` as a ROS install has them."""
import subprocess
import sys
from pathlib import Path

from fingertip_grasp_ros.ros import shipped_files

ROOT = Path(__file__).resolve().parents[2]
COMMAND = str(Path(sys.executable).with_name('fingertip-grasp'))


def run(*arguments, **options):
    return subprocess.run(list(arguments), capture_output=True, text=True, timeout=120,
                          **options)


def test_config_path_prints_the_shipped_files():
    profile = run(COMMAND, 'config-path', 'fastdds')
    assert profile.returncode == 0, profile.stderr
    path = Path(profile.stdout.strip())
    assert path.is_absolute() and path.name == 'fastdds_large_clouds.xml'
    assert path.read_text() == (ROOT / 'config' / 'fastdds_large_clouds.xml').read_text()
    planner = run(COMMAND, 'config-path', 'planner')
    assert planner.returncode == 0, planner.stderr
    assert Path(planner.stdout.strip()).read_text() == (ROOT / 'config' / 'planner.yaml') \
        .read_text()
    assert run(COMMAND, 'config-path', 'nothing').returncode == 2


def test_env_exports_the_profile_to_a_shell():
    shell = run('sh', '-c', f'eval "$("{COMMAND}" env)" && echo "$FASTRTPS_DEFAULT_PROFILES_FILE" '
                            '&& echo "$FASTDDS_DEFAULT_PROFILES_FILE"')
    assert shell.returncode == 0, shell.stderr
    fastdds2, fastdds3 = shell.stdout.split()
    assert fastdds2 == fastdds3 and Path(fastdds2).name == 'fastdds_large_clouds.xml'
    assert '<profiles' in Path(fastdds2).read_text()


def test_the_data_files_install_under_a_prefix_share_and_are_found_there(tmp_path,
                                                                        monkeypatch):
    result = run(sys.executable, str(ROOT / 'scripts' / 'install_share.py'), '--prefix',
                 str(tmp_path), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    share = tmp_path / 'share' / 'fingertip_grasp_ros'
    for installed in ('package.xml', 'urdf/barrett_hand.urdf', 'msg_docs/planner_node.md',
                      'config/planner.yaml', 'config/fastdds_large_clouds.xml'):
        assert (share / installed).is_file(), installed
    assert (tmp_path / 'share/ament_index/resource_index/packages/fingertip_grasp_ros').is_file()
    # A venv whose prefix has the share folder: found there before the source checkout.
    monkeypatch.setattr(sys, 'prefix', str(tmp_path))
    monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)
    assert shipped_files.config_path('fastdds') == str(share / 'config' /
                                                       'fastdds_large_clouds.xml')
