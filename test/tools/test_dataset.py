"""The dataset command on the local backend: files a learning pipeline reads, resume, refusals."""
import os

import numpy as np
import pyarrow.parquet as parquet
import pytest

from fingertip_grasp_ros.tools.cli import main
from fingertip_grasp_ros.tools.dataset import (
    DatasetSettings, build_dataset, object_seed, read_object_file, resolve_objects)
from fingertip_grasp_ros.tools.progress import ProgressBar, format_seconds


def test_dataset_writes_one_judged_file_per_object_and_resumes(tmp_path, capsys, manifold):
    out = tmp_path / 'dataset'
    out.mkdir()
    # a file cut short by an interrupted run never counts: it has the temporary name
    (out / '.milk_box.parquet.99.partial').write_bytes(b'PAR1 half')
    args = ['dataset', '--objects', 'milk_box', '--grasps', '2', '--out', str(out),
            '--max-rounds', '10', '--judges', 'stable,held']
    assert main(args) == 0
    assert '1 objects written, 0 already there' in capsys.readouterr().out
    path = out / 'milk_box.parquet'
    rows, metadata = read_object_file(str(path))
    assert metadata['object'] == 'milk_box' and len(metadata['mesh_sha1']) == 40
    assert metadata['scale'] == 1.0 and metadata['extent_m'] == pytest.approx([0.07, 0.07, 0.2])
    assert metadata['plan_seed'] == [0, object_seed('milk_box')]
    assert metadata['settings']['grasps'] == 2 and metadata['settings']['judges'] == [
        'stable', 'held']
    assert 1 <= len(rows) <= 2
    # distinct grasps, each judged
    contacts = [tuple(np.round(r['contacts'], 4)) for r in rows]
    assert len(set(contacts)) == len(rows)
    for row in rows:
        assert len(row['joint_positions']) == 8 and len(row['quat_xyzw']) == 4
        assert isinstance(row['stable'], bool) and isinstance(row['held_pybullet'], bool)
        assert row['mass_pybullet'] > 0 and row['plan_time'] > 0
        if row['held_pybullet']:
            assert row['held_phase_pybullet'] == ''
    # a pipeline reads the folder as one table
    assert parquet.read_table(str(out)).num_rows == len(rows)

    # resume: nothing planned again, the file untouched
    stamp = os.stat(path).st_mtime_ns
    assert main(args) == 0
    assert '0 objects written, 1 already there' in capsys.readouterr().out
    assert os.stat(path).st_mtime_ns == stamp
    # ... but not with other settings, whose rows would mix with these
    assert main(args[:-2] + ['--judges', 'stable']) == 2
    assert 'choose another --out' in capsys.readouterr().err


def test_dataset_refuses_unknown_objects_and_settings_before_any_work(tmp_path, capsys):
    assert main(['dataset', '--objects', 'milk_box,no_such_thing', '--out',
                 str(tmp_path / 'a')]) == 2
    assert 'unknown object' in capsys.readouterr().err
    assert not (tmp_path / 'a').exists()
    with pytest.raises(ValueError, match='--grasps'):
        DatasetSettings(grasps=0)
    with pytest.raises(ValueError, match='unknown judges'):
        DatasetSettings(judges=('stable', 'shaken'))
    with pytest.raises(ValueError, match='share a file name'):
        resolve_objects('a/bunny.obj,b/bunny.obj')
    capsys.readouterr()
    assert main(['dataset', '--objects', 'milk_box', '--out', str(tmp_path / 'b'),
                 '--ray-address', 'auto']) == 2
    assert '--ray-address needs --backend ray' in capsys.readouterr().err


def test_objects_from_a_folder_or_a_list(tmp_path):
    (tmp_path / 'b.obj').write_text('')
    (tmp_path / 'a.stl').write_text('')
    (tmp_path / 'notes.md').write_text('')
    assert resolve_objects(str(tmp_path)) == [str(tmp_path / 'a.stl'), str(tmp_path / 'b.obj')]
    listing = tmp_path / 'objects.txt'
    listing.write_text('# built-ins\nmug\n\nrandom_7\n')
    assert resolve_objects(str(listing)) == ['mug', 'random_7']
    assert resolve_objects(' mug, duck ,') == ['mug', 'duck']


def test_no_objects_means_nothing_to_do(tmp_path):
    run = build_dataset([], str(tmp_path), DatasetSettings())
    assert run.written == () and run.skipped == ()


def test_progress_bar_shows_time_left_from_this_runs_rate():
    class Stream:
        text = ''

        def write(self, text):
            self.text += text

        def flush(self):
            pass

    stream = Stream()
    bar = ProgressBar('dataset', stream=stream, enabled=True)
    bar(5, 10)  # resumed with half done: no rate yet
    assert 'ETA' not in stream.text
    bar.started -= 10.0  # one more object in 10 s: 4 left, 40 s
    bar(6, 10)
    assert '6/10' in stream.text and 'ETA 40 s' in stream.text
    assert format_seconds(3725) == '1:02:05' and format_seconds(65) == '1:05'
