"""evaluate --physics: the hold test and the protocol in pybullet, MuJoCo or both, a column per
engine in results.csv and the engines' agreement on the same grasps."""
import csv
import json

import pytest

from fingertip_grasp_ros.tools.cli import main

pytest.importorskip('mujoco', reason='mujoco is not installed (pip install -r '
                    'requirements-cluster.txt): --physics mujoco is not tested')


def test_evaluate_judges_in_both_engines_and_reports_each(tmp_path, capsys, manifold):
    out = tmp_path / 'both'
    assert main(['evaluate', '--objects', 'milk_box', '--runs', '1', '--radius', 'r2',
                 '--methods', 'hfts', '--max-rounds', '10', '--out', str(out), '--protocol',
                 '--physics', 'both']) == 0
    assert '| Held, MuJoCo % | DexGraspBench, MuJoCo % | engines agree % |' in (
        capsys.readouterr().out)
    record, = [json.loads(line) for line in (out / 'runs.jsonl').read_text().splitlines()]
    assert record['planned']
    assert isinstance(record['held_mujoco'], bool) and isinstance(record['held'], bool)
    assert isinstance(record['protocol_held_mujoco'], bool) and 'protocol_held' in record
    row, = csv.DictReader((out / 'results.csv').open())
    assert float(row['held_mujoco_pct']) == 100 * record['held_mujoco']
    assert float(row['engines_agree_pct']) == 100 * (record['held_mujoco'] == record['held'])


def test_mujoco_judges_no_tabletop_grasps(tmp_path, capsys):
    assert main(['evaluate', '--objects', 'milk_box', '--runs', '1', '--table',
                 '--physics', 'mujoco', '--out', str(tmp_path / 'x')]) == 2
    assert 'without a table' in capsys.readouterr().err
