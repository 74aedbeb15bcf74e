"""``evaluate --execute trajectory``: every planned grasp held two ways, the trajectory played
as a controller plays it and the drive's own closing, paired per object; a resumed
evaluation keeps its way of executing."""
import json

import pytest

from fingertip_grasp_ros.tools.cli import main
from fingertip_grasp_ros.tools.execution_comparison import paired_holds, paired_table


def test_the_pairs_count_each_way_and_the_discordant_grasps():
    records = [{'object': 'a', 'held': True, 'held_joints': True},
               {'object': 'a', 'held': False, 'held_joints': True},
               {'object': 'b', 'held': True, 'held_joints': False},
               {'object': 'b', 'held': False},  # not planned: no pair
               {'object': 'b', 'held': False, 'held_joints': None}]
    rows = paired_holds(records)
    assert [r['object'] for r in rows] == ['a', 'b', 'all']
    a, b, every = rows
    assert (a['grasps'], a['trajectory'], a['joints'], a['only_joints']) == (2, 1, 2, 1)
    assert (b['grasps'], b['only_trajectory'], b['only_joints']) == (1, 1, 0)
    assert (every['grasps'], every['trajectory'], every['joints']) == (3, 2, 2)
    assert '| all | 3 | 67 (21–94) | 67 (21–94) | 1 | 1 |' in paired_table(rows)


def test_evaluate_execute_trajectory_holds_each_grasp_both_ways(tmp_path, capsys, manifold):
    out = tmp_path / 'evaluation'
    args = ['evaluate', '--objects', 'milk_box', '--runs', '2', '--radius', 'r2',
            '--methods', 'hfts', '--max-rounds', '10', '--out', str(out)]
    assert main(args + ['--execute', 'trajectory']) == 0
    printed = capsys.readouterr().out
    assert 'Held % trajectory' in printed and (out / 'execution.md').exists()
    records = [json.loads(line) for line in (out / 'runs.jsonl').read_text().splitlines()]
    assert all(r['execute'] == 'trajectory' for r in records)
    for record in records:
        if record['planned']:
            assert isinstance(record['held'], bool) and isinstance(record['held_joints'], bool)
    assert any(r['planned'] for r in records)
    assert main(args) == 2  # the same folder, executed by the joints: refused
    assert 'execute' in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(args + ['--execute', 'teleport'])
