"""``fingertip-grasp plan --moveit FILE`` refuses what it cannot write, clearly and without
losing the plan; ``--json`` carries the scene (plane, objects, which was taken and why)."""
import json

from fingertip_grasp_ros.tools.cli import main


def test_a_moveit_file_of_another_kind_is_refused_before_planning(tmp_path, capsys):
    path = tmp_path / 'grasps.txt'
    assert main(['plan', '--object', 'milk_box', '--moveit', str(path)]) == 2
    printed = capsys.readouterr()
    assert printed.out == ''  # nothing planned
    assert printed.err.strip() == (f"fingertip-grasp: error: --moveit takes a .yaml, .yml or "
                                   f".json file, got '{path}'")
    assert not path.exists()


def test_an_unwritable_moveit_file_exits_2_keeping_the_plans_output(tmp_path, capsys, manifold):
    blocker = tmp_path / 'plain_file'
    blocker.write_text('a file, not a folder\n')
    record = tmp_path / 'plan.json'
    code = main(['plan', '--object', 'mug', '--table', '--radius', 'r1', '--max-rounds', '2',
                 '--time-budget', '600', '--json', str(record),
                 '--moveit', str(blocker / 'grasps.yaml')])
    printed = capsys.readouterr()
    assert code == 2  # whether or not the two rounds found a grasp
    err = printed.err.strip().splitlines()[-1]
    assert err.startswith(f'fingertip-grasp: error: --moveit: cannot write {blocker}')
    # The plan's output is all there: the summary, the JSON.
    assert 'scene: support plane' in printed.out and f'result: {record}' in printed.out
    plan = json.loads(record.read_text())
    assert plan['rounds'] >= 1 and plan['success'] == bool(plan['grasps'])
    if plan['success']:
        assert 'grasp 1: Q' in printed.out
    scene = plan['scene_objects']
    assert scene['frame_id'] == plan['frame_id'] and scene['has_plane']
    assert len(scene['plane_normal']) == 3 and scene['plane_points'] > 0
    assert len(scene['objects']) == 1 and scene['taken'] == 0
    assert scene['taken_reason'] == 'object 1 is the only object found'
    mug = scene['objects'][0]
    assert all(low < high for low, high in zip(mug['box_min'], mug['box_max']))
    assert 0.05 < max(mug['size_on_plane']) < 0.2 and mug['points'] > 100


def test_the_moveit_file_of_a_plan_without_grasps_is_empty(tmp_path, capsys, manifold):
    # a palm box out of reach: no grasp (exit 1), and the file says so rather than keeping an
    # older plan's grasps
    path = tmp_path / 'grasps.json'
    path.write_text('["an older plan"]\n')
    assert main(['plan', '--object', 'milk_box', '--radius', 'r2', '--max-rounds', '1',
                 '--palm-box=5,5,5,6,6,6', '--moveit', str(path)]) == 1
    assert json.loads(path.read_text()) == []
    assert f'moveit_msgs/Grasp: {path} (0 grasps)' in capsys.readouterr().out
