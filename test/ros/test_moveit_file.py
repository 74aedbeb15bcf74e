"""``fingertip-grasp plan --moveit FILE`` holds, field by field, the moveit_msgs/msg/Grasp the
ROS layer makes of the same grasps (the real message, where moveit_msgs imports)."""
import json

import pytest
import yaml
from std_msgs.msg import Header

moveit_msgs = pytest.importorskip(
    'moveit_msgs.msg', reason='moveit_msgs is not importable: build it into the venv with '
    'scripts/build_interfaces.py --packages moveit_msgs, or source a workspace that has it')

from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from fingertip_grasp_ros import moveit_grasps  # noqa: E402
from fingertip_grasp_ros.core.planner import GraspPlanner  # noqa: E402
from fingertip_grasp_ros.ros.moveit_grasp import grasp_id, moveit_grasp  # noqa: E402
from fingertip_grasp_ros.tools.cli import main  # noqa: E402
from fingertip_grasp_ros.tools.moveit_file import moveit_text  # noqa: E402

from node_helpers import assert_same_fields, fixed_grasp, message_fields  # noqa: E402


def documents(text: str) -> list:
    """The grasps of a YAML file as ``ros2 topic echo`` prints them (the empty last document
    after the closing ``---`` dropped)."""
    return [record for record in yaml.safe_load_all(text) if record is not None]


def test_a_grasps_file_record_is_its_message_field_by_field():
    grasps = [fixed_grasp(), fixed_grasp(lift=0.0)]  # the second retreats the way it came
    messages = [moveit_grasp(g, Header(frame_id='world'), grasp_id(Header(), rank, 2),
                             allowed_touch_objects=['mug'])
                for rank, g in enumerate(grasps, start=1)]
    # what a subscriber gets: the message through serialisation
    expected = [message_fields(deserialize_message(serialize_message(m), moveit_msgs.Grasp))
                for m in messages]
    from_yaml = documents(moveit_text(grasps, 'yaml', allowed_touch_objects=['mug']))
    from_json = json.loads(moveit_text(grasps, 'json', allowed_touch_objects=['mug']))
    for records in (from_yaml, from_json):
        assert len(records) == 2
        for record, fields in zip(records, expected):
            assert_same_fields(record, fields)
    assert [r['id'] for r in from_yaml] == ['0.000000000:1/2', '0.000000000:2/2']
    # the Python API gives the same
    assert_same_fields(moveit_grasps(grasps, allowed_touch_objects=['mug'])[0].to_dict(),
                       expected[0])


def test_the_plan_commands_moveit_file_holds_the_plans_grasps_as_messages(
        tmp_path, capsys, manifold, monkeypatch):
    planned = []
    plan = GraspPlanner.plan

    def keep(self, *args, **kwargs):
        planned.append(plan(self, *args, **kwargs))
        return planned[-1]
    monkeypatch.setattr(GraspPlanner, 'plan', keep)
    path, record = tmp_path / 'out' / 'grasps.yaml', tmp_path / 'plan.json'
    code = main(['plan', '--object', 'milk_box', '--radius', 'r2', '--seed', '3',
                 '--max-rounds', '40', '--time-budget', '600', '--grasps', '2',
                 '--moveit', str(path), '--json', str(record)])
    out = capsys.readouterr().out
    assert code == 0, out
    grasps = planned[-1].grasps
    written = documents(path.read_text())
    assert len(written) == len(grasps) >= 1
    assert f'moveit_msgs/Grasp: {path} ({len(grasps)} grasp' in out
    for rank, (grasp, fields) in enumerate(zip(grasps, written), start=1):
        message = moveit_grasp(grasp, Header(frame_id=grasp.frame_id),
                               grasp_id(Header(), rank, len(grasps)))
        assert_same_fields(fields, message_fields(message))
    # the file and --json describe the same grasps
    for fields, typed in zip(written, json.loads(record.read_text())['grasps']):
        pose = fields['grasp_pose']
        assert pose['header']['frame_id'] == typed['pose']['frame_id'] == 'object'
        assert [pose['pose']['position'][a] for a in 'xyz'] == typed['pose']['position']
        assert (fields['pre_grasp_posture']['points'][0]['positions']
                == typed['preshape_positions'])
        assert fields['grasp_posture']['points'][0]['positions'] == typed['joint_positions']
