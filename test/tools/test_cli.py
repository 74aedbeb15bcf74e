import subprocess
import sys
from pathlib import Path

from fingertip_grasp_ros.tools.cli import main


def test_space_command_prints_counts_and_writes_a_picture(tmp_path, capsys):
    image = tmp_path / 'space.png'
    assert main(['space', '--object', 'milk_box', '--radius', 'r2', '--image', str(image)]) == 0
    out = capsys.readouterr().out
    assert 'fingertip units at r = 26.0 mm' in out and 'cells per level' in out
    assert image.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_partial_view_has_fewer_units_than_the_full_cloud(capsys):
    def units(args):
        assert main(['space', '--object', 'milk_box'] + args) == 0
        line = capsys.readouterr().out.splitlines()[0]
        return int(line.split(' candidates, ')[1].split()[0])
    assert 0 < units(['--partial']) < units([])


def test_bad_input_exits_2_with_one_line(tmp_path, capsys):
    assert main(['space', '--object', 'bunny', '--radius', 'huge']) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith('fingertip-grasp: error:') and 'radius' in err and '\n' not in err
    assert main(['space', '--cloud', str(tmp_path / 'missing.ply')]) == 2
    assert 'missing.ply' in capsys.readouterr().err
    assert main(['space', '--object', 'no_such_thing']) == 2


def test_console_script_is_installed():
    script = Path(sys.executable).with_name('fingertip-grasp')
    result = subprocess.run([str(script), '--help'], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0 and 'space' in result.stdout and 'demo' in result.stdout
