import subprocess
import sys
from pathlib import Path

import pytest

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


def test_view_moves_the_camera_of_a_partial_view(capsys):
    def camera_line(args):
        assert main(['space', '--object', 'milk_box', '--radius', 'r2', '--partial'] + args) == 0
        return capsys.readouterr().out.splitlines()[0]
    assert camera_line(['--view', '90,30']) != camera_line([])
    assert 'view from 90, 30 degrees' in camera_line(['--view', '90,30'])
    for bad in (['--view', '90'], ['--view', '0,95'], ['--view', 'left,up']):
        with pytest.raises(SystemExit) as exit_info:
            main(['space', '--object', 'milk_box', '--partial'] + bad)
        assert exit_info.value.code == 2 and 'AZ,EL' in capsys.readouterr().err
    assert main(['space', '--object', 'milk_box', '--view', '90,30']) == 2  # no --partial
    assert 'add --partial' in capsys.readouterr().err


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


def test_plan_writes_json_picture_and_trace(tmp_path, capsys, manifold):
    import json
    paths = {name: tmp_path / f'{name}.{ext}' for name, ext in
             (('json', 'json'), ('image', 'png'), ('trace', 'png'))}
    code = main(['plan', '--object', 'milk_box', '--radius', 'r2', '--seed', '3',
                 '--max-rounds', '40', '--time-budget', '60',
                 *[item for name, path in paths.items() for item in (f'--{name}', str(path))]])
    out = capsys.readouterr().out
    assert code == 0, out
    record = json.loads(paths['json'].read_text())
    assert record['success'] and record['rounds'] >= 1 and record['fingertip_units'] > 3
    grasp = record['grasps'][0]
    assert len(grasp['joint_names']) == len(grasp['joint_positions']) == 8
    assert len(grasp['pose']['orientation_xyzw']) == 4 and grasp['pose']['frame_id'] == 'object'
    assert grasp['quality'] > 0 and len(grasp['contacts']) == 3
    last = grasp['trajectory']['points'][-1]  # closed plus the squeeze, at rest
    assert last['time_from_start'] > 0 and last['velocities'] == [0.0] * 8
    assert set(grasp['palm_path']) == {'pregrasp', 'grasp', 'lift'}
    for name in ('image', 'trace'):
        assert paths[name].read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert 'grasp 1: Q' in out


def test_plan_exit_status_1_without_units_and_2_on_bad_input(capsys):
    assert main(['plan', '--object', 'milk_box', '--radius', '0.09']) == 1
    err = capsys.readouterr().err
    assert 'no fingertip units' in err
    assert main(['plan', '--object', 'milk_box', '--noise', '-1']) == 2


def test_plan_target_names_the_object_or_answers_no_object(tmp_path, capsys, manifold):
    """``--target``: a point beside everything on the table names no object (exit 1, the
    nearest object's distance said); one at the object takes it; a malformed one exits 2."""
    import json
    table = ['plan', '--object', 'milk_box', '--table', '--radius', 'r2', '--max-rounds', '1']
    record = tmp_path / 'miss.json'
    assert main(table + ['--target', '3,3,3', '--json', str(record)]) == 1
    err = capsys.readouterr().err
    assert 'no object: the point (3.000, 3.000, 3.000) names no object' in err
    assert ' m from it' in err
    assert json.loads(record.read_text())['target'] == {'point': [3.0, 3.0, 3.0]}
    assert main(table + ['--json', str(record)]) in (0, 1)  # where the object is
    centre = json.loads(record.read_text())['grasps'] or None
    out = capsys.readouterr().out
    assert 'took object 1' in out
    if centre:  # the palm is near the object: a point there names it
        point = ','.join(f'{v:.4f}' for v in centre[0]['contacts'][0])
        assert main(table + [f'--target={point}']) in (0, 1)  # '=': it may start with '-'
        assert 'took object 1' in capsys.readouterr().out
    with pytest.raises(SystemExit) as refused:
        main(table + ['--target', '1,2'])
    assert refused.value.code == 2
    assert '--target takes 3 comma-separated numbers' in capsys.readouterr().err


def test_plan_approach_and_palm_box_are_kept_or_named(tmp_path, capsys, manifold):
    """A palm box out of reach answers no grasp naming it (exit 1, the JSON says what was
    asked); a zero direction is refused naming its option (exit 2)."""
    import json
    record = tmp_path / 'boxed.json'
    args = ['plan', '--object', 'milk_box', '--radius', 'r2', '--max-rounds', '3',
            '--approach=0,0,-1,60', '--palm-box=5,5,5,6,6,6', '--json', str(record)]
    assert main(args) == 1
    err = capsys.readouterr().err
    assert 'no grasp: ' in err and 'the palm box (5.000, 5.000, 5.000)' in err
    assert 'approach cone of 60 degrees' in err
    asked = json.loads(record.read_text())['approach']
    assert asked['half_angle'] == 60 and asked['palm_box'] == [[5, 5, 5], [6, 6, 6]]
    assert main(['plan', '--object', 'milk_box', '--approach=0,0,0,30']) == 2
    assert '--approach: an approach direction' in capsys.readouterr().err


def test_demo_plans_the_bunny_and_writes_its_three_outputs(tmp_path, capsys, manifold):
    # The README's first command: every option the plan command reads must be set by the demo.
    status = main(['demo', '--out', str(tmp_path)])
    printed = capsys.readouterr()
    assert status == 0, printed.err
    for name in ('bunny_grasp.png', 'bunny_trace.png', 'bunny_grasp.json'):
        assert (tmp_path / name).stat().st_size > 0, name
