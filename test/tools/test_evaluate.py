"""A smoke evaluation: the machinery (scan, plan, execute on the true mesh, baselines, tables,
resume), not the figures."""
import json

import numpy as np
import pytest

from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand
from fingertip_grasp_ros.sim.execute import TrueObject, contact_tolerance, execute_grasp
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.tools.cli import main
from fingertip_grasp_ros.tools.evaluate import markdown_table, summarise


def test_evaluate_writes_tables_and_resumes(tmp_path, capsys, manifold):
    out = tmp_path / 'evaluation'
    args = ['evaluate', '--objects', 'milk_box', '--runs', '2', '--radius', 'r2',
            '--out', str(out), '--max-rounds', '10', '--plot']
    assert main(args) == 0
    printed = capsys.readouterr().out
    header = next(line for line in printed.splitlines() if line.startswith('| Object |'))
    columns = [cell.strip() for cell in header.strip('|').split('|')]
    assert columns[:8] == ['Object', 'r', 'method', '#units', 'Stable %', 'Rounds',
                           'Time/Round', 'Held %']
    assert {'Held, DexGraspBench %', 'prepare'} <= set(columns)
    records = [json.loads(line) for line in (out / 'runs.jsonl').read_text().splitlines()]
    assert len(records) == 6
    assert {r['method'] for r in records} == {'hfts', 'flat', 'random'}
    hfts = [r for r in records if r['method'] == 'hfts']
    budget = {r['budget'] for r in records if r['method'] != 'hfts'}
    assert len(budget) == 1 and budget.pop() > 0  # the baselines got Algorithm 1's budget
    for record in records:
        assert record['units'] > 3 and record['rounds'] >= 1
        # Time/Round leaves out preparing the cloud, which the cache spares later runs
        assert 0 <= record['prepare_time'] < record['time']
        assert record['time_per_round'] * record['rounds'] == pytest.approx(
            record['time'] - record['prepare_time'])
        if record['stable']:
            assert record['planned'] and record['true_quality'] > 0
        if record['planned']:  # the physics verdict, with its reason when not held
            assert record['held'] == (record['held_reason'] == '') and record['mass'] > 0
        else:
            assert not record['held']
    assert any(r['planned'] for r in hfts)
    assert any(r['prepare_time'] > 0 for r in hfts) and any(r['prepare_time'] == 0 for r in hfts)
    assert all(0 <= r['tolerance_1r'] <= 1 for r in hfts if r['planned'])
    csv_lines = (out / 'results.csv').read_text().splitlines()
    assert csv_lines[0].startswith('object,radius,method,units,stable_pct') and len(csv_lines) == 4
    assert (out / 'tolerance.png').read_bytes()[:4] == b'\x89PNG'

    # Resume: nothing to do, the same records, the same table; asked for one method, the
    # table still holds every method with records there.
    assert main(args[:-1]) == 0
    assert main(args[:-1] + ['--methods', 'hfts']) == 0
    assert len((out / 'runs.jsonl').read_text().splitlines()) == 6
    assert (out / 'results.csv').read_text().splitlines() == csv_lines
    # ... but not with another scan, whose runs would mix with these in one table
    assert all((r['partial'], r['view'], r['noise']) == (False, None, 0.0) for r in records)
    capsys.readouterr()
    assert main(args[:-1] + ['--partial', '--view', '90,30']) == 2
    assert 'choose another --out' in capsys.readouterr().err
    assert len((out / 'runs.jsonl').read_text().splitlines()) == 6

    # A run killed while writing its record leaves half a line: the rerun runs it again and
    # appends whole lines, so no other record is lost with it.
    text = (out / 'runs.jsonl').read_text()
    (out / 'runs.jsonl').write_text(text[:len(text) - len(text.splitlines()[-1]) // 2 - 1])
    assert main(args[:-1]) == 0
    lines = (out / 'runs.jsonl').read_text().splitlines()
    assert len(lines) == 6 and all(json.loads(line) for line in lines)


def test_execution_judges_on_the_true_mesh():
    box = load_object('milk_box')
    with BarrettHand() as hand:
        truth = TrueObject(box, hand)
        # Far away: the fingers close on nothing.
        missed = execute_grasp(truth, np.zeros(8), [0, 0, 1.0], [0, 0, 0, 1.0])
        assert not missed.stable and 'missed' in missed.reason
        # Three contacts around the box's middle are force closure, perturbed or not.
        contacts = np.array([[0.035, 0.0, 0.0], [-0.035, 0.01, 0.0], [-0.035, -0.01, 0.0]])
        rng = np.random.default_rng(0)
        assert contact_tolerance(truth, contacts, 0.01, 50, rng) > 0.5
        same_face = np.array([[0.035, 0.0, 0.0], [0.035, 0.01, 0.02], [0.035, -0.01, -0.02]])
        assert contact_tolerance(truth, same_face, 0.005, 20, rng) == 0.0


def test_evaluations_over_all_runs_count_a_failure_as_not_reached():
    """The hierarchy-vs-baseline comparison: a method that fails often must not look cheap
    because its few successes were easy runs."""
    def run(method, planned, evaluations):
        return {'object': 'bunny', 'radius': 'r1', 'method': method, 'planned': planned,
                'evaluations': evaluations, 'units': 10, 'stable': planned, 'rounds': 1,
                'time': 1.0, 'time_per_round': 1.0}
    records = [run('hfts', True, 500), run('hfts', True, 700), run('hfts', False, 4000),
               run('flat', True, 100), run('flat', False, 4000), run('flat', False, 4000)]
    hfts, flat = summarise(records, ['bunny'], ['r1'], ['hfts', 'flat'])
    assert flat['evaluations_to_grasp'] < hfts['evaluations_to_grasp']  # successes only
    assert hfts['evaluations_all_runs'] == 700
    assert flat['evaluations_all_runs'] == float('inf')
    table = markdown_table([hfts, flat])
    assert '| 700 |' in table and '| not reached |' in table
    # each share of runs with its n's 95 % Wilson interval: 2 of 3 and 1 of 3 stable
    assert hfts['counts']['stable_pct'] == 3 and hfts['counts']['executed_stable_pct'] == 2
    hfts_row, flat_row = table.splitlines()[2:]
    assert hfts_row.split(' | ')[4] == '67 (21–94)' and flat_row.split(' | ')[4] == '33 (6–79)'


def test_a_one_view_evaluation_plans_on_the_chosen_view(tmp_path, manifold):
    """The bunny from the side (``--view 90,30``) shows surfaces a grasp can oppose; each run
    records the view it planned on, and its cloud is a single view (fewer units). About 7 runs
    in 8 find a stable grasp there in 10 rounds (which ones depends on the CPU), so of three
    runs at least one must (all three failing: about 1 in 500)."""
    out = tmp_path / 'side'
    args = ['evaluate', '--objects', 'bunny', '--runs', '3', '--radius', 'r2', '--methods',
            'hfts', '--max-rounds', '10', '--out', str(out), '--partial', '--view', '90,30']
    assert main(args) == 0
    records = [json.loads(line) for line in (out / 'runs.jsonl').read_text().splitlines()]
    assert len(records) == 3
    for record in records:
        assert (record['partial'], record['view']) == (True, [90.0, 30.0])
        assert 10 < record['units'] < 100  # the full bunny has 157 at r2
        assert record['planned'] or not record['stable']
    assert any(r['planned'] and r['stable'] for r in records), [r['reason'] for r in records]


def test_a_mesh_file_is_evaluated_like_a_built_in_object(tmp_path, capsys, manifold):
    from fingertip_grasp_ros.core.geometry.mesh import make_box
    from fingertip_grasp_ros.sim.objects import object_mesh

    box = tmp_path / 'tea_box.obj'
    with open(box, 'w') as stream:
        make_box((0.05, 0.07, 0.12)).transformed(translation=[0.3, 0.0, 0.1]).write_obj(stream)
    assert np.allclose(object_mesh(str(box)).vertices.mean(axis=0), 0, atol=1e-9)  # centred
    out = tmp_path / 'evaluation'
    assert main(['evaluate', '--objects', str(box), '--runs', '1', '--radius', 'r2',
                 '--methods', 'hfts', '--max-rounds', '10', '--out', str(out), '--plot']) == 0
    record, = [json.loads(line) for line in (out / 'runs.jsonl').read_text().splitlines()]
    assert record['object'] == str(box) and record['planned'] and record['stable']
    assert (out / 'grasp_tea_box_r2.png').read_bytes()[:4] == b'\x89PNG'

    millimetres = tmp_path / 'box_mm.obj'
    with open(millimetres, 'w') as stream:
        make_box((50.0, 70.0, 120.0)).write_obj(stream)
    capsys.readouterr()
    assert main(['evaluate', '--objects', str(millimetres), '--out', str(out / 'mm')]) == 2
    assert 'must be in metres' in capsys.readouterr().err
    assert not (out / 'mm' / 'runs.jsonl').exists()
