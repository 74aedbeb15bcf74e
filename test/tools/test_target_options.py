"""``plan --target-indices FILE`` and ``--target-roi X,Y,W,H``: the object named by its
row-major indices or an image region of the table frame, and clear refusals."""
import numpy as np
import pytest

from fingertip_grasp_ros.tools.cli import main
from fingertip_grasp_ros.tools.request_options import read_indices

TABLE = ['plan', '--object', 'milk_box', '--table', '--radius', 'r2', '--max-rounds', '1']


def test_indices_of_the_whole_image_or_a_region_over_it_take_the_object(tmp_path, capsys,
                                                                        manifold):
    every = tmp_path / 'every.npy'
    np.save(every, np.arange(640 * 480))
    assert main(TABLE + ['--target-indices', str(every)]) in (0, 1)
    assert 'took object 1' in capsys.readouterr().out
    text = tmp_path / 'every.txt'
    text.write_text(' '.join(map(str, range(0, 640 * 480, 3))))
    assert main(TABLE + ['--target-indices', str(text)]) in (0, 1)
    assert 'took object 1' in capsys.readouterr().out
    assert main(TABLE + ['--target-roi', '0,0,640,480']) in (0, 1)
    assert 'took object 1' in capsys.readouterr().out


def test_a_region_of_nothing_but_table_names_no_object(capsys, manifold):
    assert main(TABLE + ['--target-roi', '0,470,4,4']) == 1
    assert 'holds no point of an object' in capsys.readouterr().err


def test_bad_index_files_and_two_targets_are_refused(tmp_path, capsys):
    bad = tmp_path / 'bad.txt'
    bad.write_text('1 2 x')
    assert main(TABLE + ['--target-indices', str(bad)]) == 2
    assert 'cannot read' in capsys.readouterr().err
    bad.write_text('1 2.5')
    assert main(TABLE + ['--target-indices', str(bad)]) == 2
    assert 'whole numbers' in capsys.readouterr().err
    assert main(TABLE + ['--target-indices', str(tmp_path / 'missing.npy')]) == 2
    assert main(TABLE + ['--target', '0,0,1', '--target-roi', '0,0,5,5']) == 2
    assert 'a target is one of' in capsys.readouterr().err
    assert main(TABLE + ['--target-roi', '0,0,0,5']) == 2
    assert '--target-roi' in capsys.readouterr().err
    assert main(TABLE + ['--target-roi', '0.5,0,5,5']) == 2
    assert 'whole pixels' in capsys.readouterr().err
    assert main(['plan', '--object', 'milk_box', '--target-roi', '0,0,5,5']) == 2
    assert 'organised' in capsys.readouterr().err  # a merged scan has no pixels


def test_read_indices_keeps_whole_numbers(tmp_path):
    path = tmp_path / 'i.txt'
    path.write_text('3, 5\n7')
    assert read_indices(str(path)) == (3, 5, 7)
    with pytest.raises(ValueError, match='non-negative'):
        path.write_text('-1')
        read_indices(str(path))
