"""evaluate --segmented: a table frame's object pixels only (camera frame), planned with up
given (the truth) or estimated; the records say which up was taken and how far it is from the
truth, and the hand never reaches into the table it cannot see."""
import json

import pytest

from fingertip_grasp_ros.tools.cli import main


@pytest.mark.parametrize('up', [['--up', 'truth'], []])
def test_segmented_evaluation_records_the_up_it_took(tmp_path, capsys, manifold, up):
    out = tmp_path / 'segmented'
    assert main(['evaluate', '--objects', 'milk_box', '--runs', '1', '--radius', 'r1',
                 '--methods', 'hfts', '--segmented', *up, '--max-rounds', '10',
                 '--out', str(out)]) == 0
    capsys.readouterr()
    (record,) = [json.loads(line) for line in (out / 'runs.jsonl').read_text().splitlines()]
    assert record['segmented'] and record['table'] and record['partial']
    assert record['up_source'] == ('given' if up else 'estimated')
    assert record['up_error_deg'] < (1e-6 if up else 10.0)
    assert 'support under the object' in record['scene']
    assert record['completion'] == 'mirror'
    assert not record['hand_in_table']


def test_up_without_segmented_is_refused(tmp_path, capsys):
    assert main(['evaluate', '--objects', 'mug', '--runs', '1', '--up', '0,0,1',
                 '--out', str(tmp_path / 'x')]) == 2
    assert '--segmented' in capsys.readouterr().err
